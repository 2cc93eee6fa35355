//! Shock front and post-shock plateau from a time series of slab profiles
//! along the piston axis (issue #8: piston-driven shocks).
//!
//! Method, per profile sample at time t (bins counted from the piston):
//! 1. the profile is smoothed by a 3-bin running mean (for the front only);
//! 2. plateau: the mean solid fraction ν₁ of the bins from the piston to
//!    the front zone (the front bin less [`FRONT_ZONE_BINS`] bins and
//!    [`FRONT_ZONE_PATHS`] mean free paths λ₀), starting from a first front
//!    estimate (the first bin back below [`FRONT_GUESS`] ν₀), iterated three times with
//!    the front of step 3; while that leaves fewer than 2 bins, the half of
//!    the column next to the piston; a sample with ν₁ < [`MIN_COMPRESSION`]
//!    ν₀ shows no shock and is skipped. Steps 1–4 run on merged bins when a
//!    bin at ν₀ would hold fewer than [`MIN_PARTICLES_PER_BIN`] particles
//!    (dilute gas in a narrow box: at ν₀ = 0.001 a 10-diameter box holds
//!    0.4 particles per bin of 4R); the plateau temperature pools the
//!    original bins;
//! 3. front: the first position beyond the plateau where ν falls below the
//!    half-way value (ν₀ + ν₁)/2, linearly interpolated between bins;
//! 4. samples count only while the front is clear of both walls (at least
//!    2 [`CLEARANCE`] bins from the piston, [`CLEARANCE`] from the far wall).
//!
//! The shock speed U_s is the least-squares slope of front(t) with its
//! standard error from the residuals; ρ₁/ρ₀ = ν₁/ν₀ and the post-shock
//! temperature ratio 3 T₁/u_w² are averaged over the samples, with standard
//! errors from their scatter.
//!
//! **Why the whole column.** The shocked column is not uniform: the gas next
//! to the piston was compressed while the front was still forming and stays
//! colder and denser at the same pressure (an entropy layer, fixed in the
//! piston frame), the gas next to the front hotter and less dense. In
//! `strong_shock_dilute.toml` (ν₀ = 0.021) the piston quarter of the column
//! has ρ/ρ₀ ≈ 3.35, 3T/u_w² ≈ 0.98, the front side 3.15 and 1.04; at
//! ν₀ = 0.1, E = 1e7 the piston side is 3 % colder than the front side.
//! Mass and energy conservation fix the *column averages* (ρ₁/ρ₀ =
//! U_s/(U_s − u_w) and e₁ = u_w²/2, Eqs. 30–34), not the local values, so
//! the plateau is the whole column short of the front's relaxation zone.
//! The earlier window (piston to half-way to the front) sampled only the
//! cold side: 3T₁/u_w² was 0.94 where the theory gives 1.00.
//!
//! **Temperature of the plateau.** A slab's temperature is the variance
//! about the slab's own mean velocity, so with n particles in it its
//! expectation is (n − 1)/n × T, not T (one mean per bin is fitted from the
//! same particles: the sample-variance bias). Bins of 4R in a narrow box
//! hold few particles behind a dilute shock (about 25 at ν₀ = 0.021 in a
//! 10-diameter box), where the plain mean of bin temperatures was 4 % low.
//! The plateau temperature is therefore the pooled unbiased variance
//! T₁ = Σ nₖTₖ / Σ (nₖ − 1) over the plateau bins.

use super::profile::Slab;

/// Bins the front must stay away from both walls [–].
pub const CLEARANCE: usize = 5;

/// Minimum compression ν₁/ν₀ for a sample to count as showing a shock [–]
/// (a strong shock at ν₀ = 0.4, E = 1e9 Pa compresses by 1.27).
pub const MIN_COMPRESSION: f64 = 1.2;

/// First front estimate: the first bin back below this × ν₀ [–].
pub const FRONT_GUESS: f64 = 1.1;

/// Fewest particles a bin at ν₀ should hold on average; thinner profiles
/// are analysed on merged bins [–].
pub const MIN_PARTICLES_PER_BIN: f64 = 10.0;

/// Bins behind the front always left out of the plateau [–].
pub const FRONT_ZONE_BINS: usize = 2;

/// Mean free paths λ₀ behind the front left out of the plateau [–].
pub const FRONT_ZONE_PATHS: f64 = 2.0;

/// The fitted shock.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ShockFit {
    /// ρ₁/ρ₀ [–].
    pub density_ratio: f64,
    /// Standard error of ρ₁/ρ₀ [–].
    pub density_ratio_stderr: f64,
    /// U_s/u_w [–].
    pub shock_speed_ratio: f64,
    /// Standard error of U_s/u_w [–].
    pub shock_speed_ratio_stderr: f64,
    /// 3 T₁/u_w² [–] (pooled unbiased plateau variance, module docs).
    pub temperature_ratio: f64,
    /// Standard error of 3 T₁/u_w² over the samples [–].
    pub temperature_ratio_stderr: f64,
    /// ν₁ [–].
    pub post_shock_volume_fraction: f64,
    /// [first, last] sample time of the fit \[s].
    pub fit_window: [f64; 2],
    /// Samples used [–].
    pub samples: usize,
}

fn mean_stderr(values: &[f64]) -> (f64, f64) {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    if values.len() < 2 {
        return (mean, f64::NAN);
    }
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

/// Pooled unbiased temperature Σ nₖTₖ / Σ (nₖ − 1) of `bins` [m² s⁻²]
/// (module docs); NaN when no bin holds two particles.
pub fn pooled_temperature(bins: &[Slab]) -> f64 {
    let (sum, dof) = bins
        .iter()
        .filter(|s| s.particles >= 2)
        .fold((0.0, 0.0), |(s, d), b| {
            let n = b.particles as f64;
            (s + n * b.temperature, d + n - 1.0)
        });
    if dof > 0.0 { sum / dof } else { f64::NAN }
}

/// One analysed profile sample.
#[derive(Debug, Clone, Copy)]
struct Front {
    /// Plateau ν₁ [–].
    nu1: f64,
    /// Plateau 3T₁/u_w² [–].
    temperature: f64,
    /// Front position along the axis (the profile's coordinate) [m].
    z: f64,
}

fn smoothed(profile: &[Slab]) -> Vec<f64> {
    (0..profile.len())
        .map(|k| {
            let lo = k.saturating_sub(1);
            let hi = (k + 1).min(profile.len() - 1);
            profile[lo..=hi]
                .iter()
                .map(|s| s.volume_fraction)
                .sum::<f64>()
                / (hi - lo + 1) as f64
        })
        .collect()
}

/// Bins behind the front left out of the plateau: [`FRONT_ZONE_BINS`] plus
/// [`FRONT_ZONE_PATHS`] λ₀ (the relaxation zone of a dilute front is a few
/// mean free paths thick).
fn front_zone(width: f64, nu0: f64) -> usize {
    // Bins are 4R wide, so R = width/4.
    let lambda0 = crate::units::mean_free_path(0.25 * width, nu0);
    FRONT_ZONE_BINS + (FRONT_ZONE_PATHS * lambda0 / width).ceil() as usize
}

/// The plateau window [lo, hi) for a front at bin `k`: the whole shocked
/// column from the piston to the front zone (module docs); the half-column
/// next to the piston when that leaves fewer than 2 bins.
fn plateau(start: usize, k: usize, zone: usize) -> (usize, usize) {
    let hi = k.saturating_sub(zone);
    if hi >= start + 2 {
        (start, hi)
    } else {
        (start, (start + k) / 2 + 1)
    }
}

/// Fine bins merged per coarse bin so that a bin at ν₀ holds
/// [`MIN_PARTICLES_PER_BIN`] particles on average (at least 1) [–].
fn merge_factor(profile: &[Slab], nu0: f64) -> usize {
    // Particles per unit solid fraction are the same for every full bin
    // (the last may be cut by the far wall).
    let full = &profile[..profile.len().saturating_sub(1)];
    let particles: usize = full.iter().map(|s| s.particles).sum();
    let nu: f64 = full.iter().map(|s| s.volume_fraction).sum();
    if particles == 0 || nu <= 0.0 {
        return 1;
    }
    let at_nu0 = nu0 * particles as f64 / nu;
    ((MIN_PARTICLES_PER_BIN / at_nu0).ceil() as usize).max(1)
}

/// `profile` with every `m` consecutive bins merged (a trailing remainder
/// dropped): mean centre and ν, particle-weighted mean velocity and
/// temperature, summed particles.
fn coarsen(profile: &[Slab], m: usize) -> Vec<Slab> {
    profile
        .chunks_exact(m)
        .map(|c| {
            let n: usize = c.iter().map(|s| s.particles).sum();
            let weight = |f: fn(&Slab) -> f64| {
                if n == 0 {
                    0.0
                } else {
                    c.iter().map(|s| s.particles as f64 * f(s)).sum::<f64>() / n as f64
                }
            };
            Slab {
                center: c.iter().map(|s| s.center).sum::<f64>() / m as f64,
                volume_fraction: c.iter().map(|s| s.volume_fraction).sum::<f64>() / m as f64,
                mean_velocity: weight(|s| s.mean_velocity),
                temperature: weight(|s| s.temperature),
                particles: n,
            }
        })
        .collect()
}

/// Plateau and front of one sample (module docs, steps 1–4); None when the
/// sample shows no clear front. A profile thinner than
/// [`MIN_PARTICLES_PER_BIN`] per bin ahead of the shock is analysed on
/// merged bins; the plateau temperature always pools the original bins.
fn analyse(fine: &[Slab], nu0: f64, piston_speed: f64) -> Option<Front> {
    if fine.len() < 2 {
        return None;
    }
    let m = merge_factor(fine, nu0);
    let profile = coarsen(fine, m);
    // Bin 0 touches the piston: its density is cut by the wall layer.
    let start = 1;
    if profile.len() < start + 4 * CLEARANCE {
        return None;
    }
    let zone = front_zone(profile[1].center - profile[0].center, nu0);
    let nu = smoothed(&profile);
    // First estimate of the front: the first bin beyond the piston region
    // back near the undisturbed density.
    let mut k = (start + CLEARANCE..nu.len()).find(|&k| nu[k] < FRONT_GUESS * nu0)?;
    let mut result = None;
    for _ in 0..3 {
        let (lo, hi) = plateau(start, k, zone);
        if hi <= lo + 1 {
            return None;
        }
        let bins = &profile[lo..hi];
        let nu1 = bins.iter().map(|s| s.volume_fraction).sum::<f64>() / bins.len() as f64;
        if nu1 < MIN_COMPRESSION * nu0 {
            return None;
        }
        let t1 = pooled_temperature(&fine[lo * m..hi * m]);
        let half = 0.5 * (nu0 + nu1);
        k = (hi.max(start + 1)..nu.len()).find(|&k| nu[k] < half)?;
        let (za, zb) = (profile[k - 1].center, profile[k].center);
        // nu[k − 1] ≥ half > nu[k] except when the search starts at k = hi.
        let z = if nu[k - 1] > nu[k] {
            za + ((nu[k - 1] - half) / (nu[k - 1] - nu[k])).clamp(0.0, 1.0) * (zb - za)
        } else {
            zb
        };
        result = Some((
            k,
            Front {
                nu1,
                temperature: 3.0 * t1 / (piston_speed * piston_speed),
                z,
            },
        ));
    }
    let (k, front) = result?;
    if k < 2 * CLEARANCE || k + CLEARANCE >= profile.len() {
        return None;
    }
    Some(front)
}

/// Fits the shock to `samples` of (time \[s], profile) of a piston run into
/// a gas at rest of solid fraction `nu0` with piston speed `piston_speed`
/// [m/s]. The profiles' bins are counted from the piston (as
/// `observe::profile::slab_profile` gives them). None if fewer than 3
/// samples have a clear front.
pub fn fit_shock(samples: &[(f64, Vec<Slab>)], nu0: f64, piston_speed: f64) -> Option<ShockFit> {
    let points: Vec<(f64, Front)> = samples
        .iter()
        .filter(|(t, _)| *t > 0.0)
        .filter_map(|(t, p)| analyse(p, nu0, piston_speed).map(|f| (*t, f)))
        .collect();
    if points.len() < 3 {
        return None;
    }
    let n = points.len() as f64;
    let tm = points.iter().map(|p| p.0).sum::<f64>() / n;
    let zm = points.iter().map(|p| p.1.z).sum::<f64>() / n;
    let stt = points.iter().map(|p| (p.0 - tm).powi(2)).sum::<f64>();
    let slope = points
        .iter()
        .map(|p| (p.0 - tm) * (p.1.z - zm))
        .sum::<f64>()
        / stt;
    let residual = points
        .iter()
        .map(|p| (p.1.z - zm - slope * (p.0 - tm)).powi(2))
        .sum::<f64>()
        / (n - 2.0).max(1.0);
    let slope_err = (residual / stt).sqrt();
    let ratios: Vec<f64> = points.iter().map(|p| p.1.nu1 / nu0).collect();
    let temps: Vec<f64> = points.iter().map(|p| p.1.temperature).collect();
    let (density_ratio, density_ratio_stderr) = mean_stderr(&ratios);
    let (temperature_ratio, temperature_ratio_stderr) = mean_stderr(&temps);
    Some(ShockFit {
        density_ratio,
        density_ratio_stderr,
        shock_speed_ratio: slope / piston_speed,
        shock_speed_ratio_stderr: slope_err / piston_speed,
        temperature_ratio,
        temperature_ratio_stderr,
        post_shock_volume_fraction: density_ratio * nu0,
        fit_window: [points[0].0, points[points.len() - 1].0],
        samples: points.len(),
    })
}

/// One bin of the profile seen from the shock front, averaged over samples.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct FrontBin {
    /// Distance of the bin centre ahead of the front \[m] (negative: behind,
    /// towards the piston).
    pub offset: f64,
    /// ν/ν₀ [–].
    pub density_ratio: f64,
    /// 3T/u_w² [–] (pooled unbiased variance over the samples).
    pub temperature_ratio: f64,
    /// Mean velocity along the axis over u_w [–].
    pub velocity_ratio: f64,
    /// Samples that had a bin at this offset [–].
    pub samples: usize,
}

/// The average profile in the frame of the front over the samples that
/// [`fit_shock`] uses: each sample's bins are placed by their distance to
/// that sample's front and gathered into bins of the profile's width. Shows
/// the relaxation zone behind the front and the front's thickness.
pub fn front_frame_profile(
    samples: &[(f64, Vec<Slab>)],
    nu0: f64,
    piston_speed: f64,
) -> Vec<FrontBin> {
    #[derive(Default, Clone, Copy)]
    struct Acc {
        nu: f64,
        nt: f64,
        dof: f64,
        velocity: f64,
        particles: f64,
        samples: usize,
    }
    let mut acc: std::collections::BTreeMap<i64, Acc> = Default::default();
    let mut width = f64::NAN;
    for (_, profile) in samples.iter().filter(|(t, _)| *t > 0.0) {
        let Some(front) = analyse(profile, nu0, piston_speed) else {
            continue;
        };
        width = profile[1].center - profile[0].center;
        for s in profile {
            // Bin k holds the offsets closest to k widths from the front.
            let key = ((s.center - front.z) / width).round() as i64;
            let a = acc.entry(key).or_default();
            let n = s.particles as f64;
            a.nu += s.volume_fraction;
            a.nt += n * s.temperature;
            a.dof += (n - 1.0).max(0.0);
            a.velocity += n * s.mean_velocity;
            a.particles += n;
            a.samples += 1;
        }
    }
    acc.into_iter()
        .map(|(key, a)| FrontBin {
            offset: key as f64 * width,
            density_ratio: a.nu / a.samples as f64 / nu0,
            temperature_ratio: if a.dof > 0.0 {
                3.0 * a.nt / a.dof / (piston_speed * piston_speed)
            } else {
                0.0
            },
            velocity_ratio: if a.particles > 0.0 {
                a.velocity / a.particles / piston_speed
            } else {
                0.0
            },
            samples: a.samples,
        })
        .collect()
}

/// Front thickness \[m]: the distance over which the front-frame density
/// (`profile` from [`front_frame_profile`]) rises from 10 % to 90 % of the
/// jump from ν₀ to the plateau ν₁ (ρ₁/ρ₀ = `density_ratio`), each crossing
/// linearly interpolated, searched outwards from the front. None without
/// both crossings.
pub fn front_thickness(profile: &[FrontBin], density_ratio: f64) -> Option<f64> {
    let level = |f: f64| 1.0 + f * (density_ratio - 1.0);
    let centre = profile.iter().position(|b| b.offset >= 0.0)?;
    // Ahead: first bin below the 10 % level; behind: first bin above 90 %.
    let crossing = |target: f64, ahead: bool| -> Option<f64> {
        if ahead {
            let k = (centre..profile.len()).find(|&k| profile[k].density_ratio < target)?;
            let (a, b) = (profile[k.checked_sub(1)?], profile[k]);
            Some(
                a.offset
                    + (a.density_ratio - target) / (a.density_ratio - b.density_ratio)
                        * (b.offset - a.offset),
            )
        } else {
            let k = (0..centre)
                .rev()
                .find(|&k| profile[k].density_ratio > target)?;
            let (a, b) = (profile[k], profile[k + 1]);
            Some(
                a.offset
                    + (a.density_ratio - target) / (a.density_ratio - b.density_ratio)
                        * (b.offset - a.offset),
            )
        }
    };
    Some(crossing(level(0.1), true)? - crossing(level(0.9), false)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A synthetic sample: bins of 2 mm from the piston at `piston`,
    /// density ν₁ up to the front at `front`, ν₀ beyond; plateau bins hold
    /// `n1` particles whose bin variance is the biased (n − 1)/n × T₁, bins
    /// ahead 10 (keep n1/ν₁ = 10/ν₀ for a consistent profile).
    fn sample(piston: f64, front: f64, nu0: f64, nu1: f64, t1: f64, n1: usize) -> Vec<Slab> {
        let width = 2e-3;
        (0..80)
            .map(|k| {
                let center = piston + (k as f64 + 0.5) * width;
                let behind = center < front;
                Slab {
                    center,
                    volume_fraction: if behind { nu1 } else { nu0 },
                    mean_velocity: if behind { 2.5 } else { 0.0 },
                    temperature: if behind {
                        t1 * (n1 as f64 - 1.0) / n1 as f64
                    } else {
                        0.0
                    },
                    particles: if behind { n1 } else { 10 },
                }
            })
            .collect()
    }

    #[test]
    fn a_step_moving_at_a_known_speed_is_fitted_exactly() {
        let (nu0, u_w, us) = (0.05, 2.5, 3.4);
        let t1 = 6.25 / 3.0 * 0.97;
        // Piston at u_w t, front at U_s t.
        let samples: Vec<(f64, Vec<Slab>)> = (1..=8)
            .map(|k| {
                let t = 0.02 + 0.005 * k as f64;
                (t, sample(u_w * t, us * t, nu0, 0.2, t1, 40))
            })
            .collect();
        let fit = fit_shock(&samples, nu0, u_w).expect("fitted");
        assert_eq!(fit.samples, 8);
        assert!((fit.density_ratio - 4.0).abs() < 1e-12);
        // The front is interpolated between bin centres at the half-way
        // level: a step sits within one bin of the truth in every sample, so
        // the slope is exact to one bin over the time span.
        assert!((fit.shock_speed_ratio - us / u_w).abs() < 2e-3 / 0.035 / u_w);
        // The pooled estimator removes the (n − 1)/n bias exactly.
        assert!((fit.temperature_ratio - 0.97).abs() < 1e-12);
    }

    #[test]
    fn a_thin_profile_is_merged_and_still_fitted() {
        // 2 particles per bin ahead (ν₀ = 0.01): merged by 5; front at
        // U_s t = 1.4 u_w t, ρ₁/ρ₀ = 3.5.
        let (nu0, u_w) = (0.01, 2.5);
        let width = 2e-3;
        let samples: Vec<(f64, Vec<Slab>)> = (1..=8)
            .map(|k| {
                let t = 0.1 + 0.02 * k as f64;
                let (piston, front) = (u_w * t, 1.4 * u_w * t);
                let p = (0..400)
                    .map(|b| {
                        let center = piston + (b as f64 + 0.5) * width;
                        let behind = center < front;
                        Slab {
                            center,
                            volume_fraction: if behind { 3.5 * nu0 } else { nu0 },
                            mean_velocity: if behind { u_w } else { 0.0 },
                            temperature: if behind { 2.0 * 6.0 / 7.0 } else { 0.0 },
                            particles: if behind { 7 } else { 2 },
                        }
                    })
                    .collect();
                (t, p)
            })
            .collect();
        assert_eq!(merge_factor(&samples[0].1, nu0), 5);
        let fit = fit_shock(&samples, nu0, u_w).expect("fitted");
        assert!((fit.density_ratio - 3.5).abs() < 1e-12);
        assert!(
            (fit.shock_speed_ratio - 1.4).abs() < 0.01,
            "{}",
            fit.shock_speed_ratio
        );
        // Pooled over the original bins of 7: (7 × 12/7) / 6 = 2.
        assert!((fit.temperature_ratio - 3.0 * 2.0 / 6.25).abs() < 1e-12);
    }

    #[test]
    fn no_compression_means_no_fit() {
        let samples: Vec<(f64, Vec<Slab>)> = (1..=8)
            .map(|k| (0.01 * k as f64, sample(0.0, 0.05, 0.1, 0.11, 1.0, 20)))
            .collect();
        assert!(fit_shock(&samples, 0.1, 2.5).is_none());
    }

    #[test]
    fn a_linear_ramp_has_its_10_to_90_width() {
        // Density ramp from 4 (behind) to 1 (ahead) over 10 mm, centred on 0.
        let profile: Vec<FrontBin> = (-20..=20)
            .map(|k| {
                let offset = k as f64 * 1e-3;
                let x = ((offset + 5e-3) / 10e-3).clamp(0.0, 1.0);
                FrontBin {
                    offset,
                    density_ratio: 4.0 - 3.0 * x,
                    temperature_ratio: 0.0,
                    velocity_ratio: 0.0,
                    samples: 1,
                }
            })
            .collect();
        let w = front_thickness(&profile, 4.0).unwrap();
        assert!((w - 8e-3).abs() < 1e-12, "{w}");
    }
}

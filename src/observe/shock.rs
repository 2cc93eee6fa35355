//! Shock front and post-shock plateau from a time series of slab profiles
//! along the piston axis (issue: piston-driven shocks).
//!
//! Method, per profile sample at time t (piston at z_p(t) = u_w t):
//! 1. the profile is smoothed by a 3-bin running mean;
//! 2. plateau: the mean solid fraction ν₁ of the bins from the piston to
//!    half-way to the front, starting from a first front estimate (the first
//!    bin back below 1.15 ν₀), iterated three times with the front of step 3;
//!    a sample with ν₁ < 1.3 ν₀ shows no shock and is skipped;
//! 3. front: the first position beyond the plateau where ν falls below the
//!    half-way value (ν₀ + ν₁)/2, linearly interpolated between bins;
//! 4. samples count only while the front is clear of both walls (at least
//!    2 `CLEARANCE` bins from the piston, `CLEARANCE` from the far wall).
//!
//! The shock speed U_s is the least-squares slope of front(t) with its
//! standard error from the residuals; ρ₁/ρ₀ = ν₁/ν₀ and the post-shock
//! temperature ratio 3 T₁/u_w² are averaged over the samples, with standard
//! errors from their scatter.

use super::profile::Slab;

/// Bins the front must stay away from both walls [–].
pub const CLEARANCE: usize = 5;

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
    /// 3 T₁/u_w² [–].
    pub temperature_ratio: f64,
    /// ν₁ [–].
    pub post_shock_volume_fraction: f64,
    /// [first, last] sample time of the fit [s].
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

/// Minimum compression ν₁/ν₀ for a sample to count as showing a shock [–].
pub const MIN_COMPRESSION: f64 = 1.3;

/// One sample: (plateau ν₁, mean 3T/u² over the plateau, front position [m]).
/// The profile is smoothed by a 3-bin running mean first (a bin of 4R holds
/// only a few particles in a narrow box).
fn analyse(profile: &[Slab], nu0: f64, piston_speed: f64) -> Option<(f64, f64, f64)> {
    let start = 1;
    if profile.len() < start + 4 * CLEARANCE {
        return None;
    }
    let nu: Vec<f64> = (0..profile.len())
        .map(|k| {
            let lo = k.saturating_sub(1);
            let hi = (k + 1).min(profile.len() - 1);
            profile[lo..=hi]
                .iter()
                .map(|s| s.volume_fraction)
                .sum::<f64>()
                / (hi - lo + 1) as f64
        })
        .collect();
    // First estimate of the front: the first bin beyond the piston region
    // back at the undisturbed density.
    let first = (start + CLEARANCE..nu.len()).find(|&k| nu[k] < 1.15 * nu0)?;
    let mut end = (start + first) / 2 + 1;
    let mut result = None;
    for _ in 0..3 {
        if end <= start + 1 {
            return None;
        }
        let bins = &profile[start..end];
        let n = bins.len() as f64;
        let nu1 = bins.iter().map(|s| s.volume_fraction).sum::<f64>() / n;
        if nu1 < MIN_COMPRESSION * nu0 {
            return None;
        }
        let t1 = bins.iter().map(|s| s.temperature).sum::<f64>() / n;
        let half = 0.5 * (nu0 + nu1);
        let k = (end..nu.len()).find(|&k| nu[k] < half)?;
        let (za, zb) = (profile[k - 1].center, profile[k].center);
        let z = za + (nu[k - 1] - half) / (nu[k - 1] - nu[k]) * (zb - za);
        result = Some((k, nu1, 3.0 * t1 / (piston_speed * piston_speed), z));
        end = (start + k) / 2 + 1;
    }
    let (k, nu1, temperature, z) = result?;
    if k < 2 * CLEARANCE || k + CLEARANCE >= profile.len() {
        return None;
    }
    Some((nu1, temperature, z))
}

/// Fits the shock to `samples` of (time [s], profile) of a piston run into
/// a gas at rest of solid fraction `nu0` with piston speed `piston_speed`
/// [m/s]. None if fewer than 3 samples have a clear front.
pub fn fit_shock(samples: &[(f64, Vec<Slab>)], nu0: f64, piston_speed: f64) -> Option<ShockFit> {
    let points: Vec<(f64, f64, f64, f64)> = samples
        .iter()
        .filter(|(t, _)| *t > 0.0)
        .filter_map(|(t, p)| analyse(p, nu0, piston_speed).map(|(nu1, tr, z)| (*t, nu1, tr, z)))
        .collect();
    if points.len() < 3 {
        return None;
    }
    let n = points.len() as f64;
    let tm = points.iter().map(|p| p.0).sum::<f64>() / n;
    let zm = points.iter().map(|p| p.3).sum::<f64>() / n;
    let stt = points.iter().map(|p| (p.0 - tm).powi(2)).sum::<f64>();
    let slope = points.iter().map(|p| (p.0 - tm) * (p.3 - zm)).sum::<f64>() / stt;
    let residual = points
        .iter()
        .map(|p| (p.3 - zm - slope * (p.0 - tm)).powi(2))
        .sum::<f64>()
        / (n - 2.0).max(1.0);
    let slope_err = (residual / stt).sqrt();
    let ratios: Vec<f64> = points.iter().map(|p| p.1 / nu0).collect();
    let temps: Vec<f64> = points.iter().map(|p| p.2).collect();
    let (density_ratio, density_ratio_stderr) = mean_stderr(&ratios);
    let (temperature_ratio, _) = mean_stderr(&temps);
    Some(ShockFit {
        density_ratio,
        density_ratio_stderr,
        shock_speed_ratio: slope / piston_speed,
        shock_speed_ratio_stderr: slope_err / piston_speed,
        temperature_ratio,
        post_shock_volume_fraction: density_ratio * nu0,
        fit_window: [points[0].0, points[points.len() - 1].0],
        samples: points.len(),
    })
}

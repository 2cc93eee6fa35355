//! Theory curves of the paper's Figs. 2, 3, 5–10, as CSV and PNG under
//! `results/theory/`.
//!
//! Run: `cargo run --release --example theory_figures` (takes well under a
//! second of compute).
//!
//! Solid lines are where the Eq. 13 polynomial is within 1 % of the exact PY
//! g(x) on [1, 1/ζ_m] at ν_h (sheet §8, Fig. 2); dashed lines where it is
//! not (for the shock figures, judged at the post-shock state). Hard-sphere
//! (PY, Eq. 15/47/56) and Goldshtein (Eqs. 49–51) curves are drawn solid.
//! Every CSV also carries the paper's 1 % forward-difference values.

use std::path::{Path, PathBuf};

use softgran::plot::{Chart, Series, write_csv};
use softgran::theory::eos::{self, Derivative};
use softgran::theory::{hard_sphere, shock, sound};

/// T* values of the EOS and sound figures (Fig. 3 adds the DEM's 1e-5, 1e-6).
const T_STARS: [f64; 5] = [1e-4, 1e-3, 1e-2, 3e-2, 1e-1];
const T_STARS_PSI: [f64; 7] = [1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 3e-2, 1e-1];
/// The paper's strong-shock parameters Π = m u_w²/Γ (E = 1e6, 1e7, 1e9 Pa at 2.5 m/s).
const PIS: [f64; 3] = [5.58e-2, 5.58e-3, 5.58e-5];

fn label_t(t: f64) -> String {
    format!("T* = {t:.0e}")
}

/// Splits one curve into solid pieces (flag true) and dashed pieces (flag
/// false) of the same colour; neighbouring pieces share their end point so
/// the curve stays continuous. Only the first piece carries the legend name.
fn split(name: &str, color: usize, points: &[(f64, f64)], ok: &[bool]) -> Vec<Series> {
    let mut out = Vec::new();
    let mut start = 0;
    while start < points.len() {
        let flag = ok[start];
        let mut end = start;
        while end + 1 < points.len() && ok[end + 1] == flag {
            end += 1;
        }
        let hi = (end + 1).min(points.len() - 1);
        let piece = points[start..=hi].to_vec();
        let label = if out.is_empty() {
            name.to_string()
        } else {
            String::new()
        };
        let s = if flag {
            Series::line(label, piece)
        } else {
            Series::dashed(label, piece)
        };
        out.push(s.with_color(color));
        start = end + 1;
    }
    out
}

fn volume_fractions() -> Vec<f64> {
    (1..=128).map(|i| 0.005 * i as f64).collect()
}

fn initial_volume_fractions() -> Vec<f64> {
    // 1e-3 .. 0.6, logarithmic (Figs. 7–9 use a log ν0 axis).
    let n = 60;
    (0..=n)
        .map(|i| 1e-3 * (0.6f64 / 1e-3).powf(i as f64 / n as f64))
        .collect()
}

fn eos_figures(dir: &Path) -> softgran::Result<()> {
    let nus = volume_fractions();
    let mut rows = Vec::new();
    let mut fig2 = Chart::new(
        "Fig. 2: compressibility factor (dashed: Eq. 13 off exact PY by > 1 %)",
        "solid fraction nu [-]",
        "z = p/(n m T) [-]",
    )
    .x_range(0.0, 0.64)
    .y_range(0.0, 30.0);
    let mut fig3 = Chart::new(
        "Fig. 3: energy ratio psi = e/T (dashed: Eq. 13 off by > 1 %)",
        "solid fraction nu [-]",
        "psi [-]",
    )
    .x_range(0.0, 0.64)
    .y_range(1.0, 3.0);
    let mut fig10 = Chart::new(
        "Fig. 10: speed of sound (dashed: Eq. 13 off by > 1 %)",
        "solid fraction nu [-]",
        "a / sqrt(T) [-]",
    )
    .x_range(0.0, 0.64)
    .y_range(0.0, 30.0);
    for (k, &t) in T_STARS_PSI.iter().enumerate() {
        let (mut z, mut psi, mut a, mut ok) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for &nu in &nus {
            let p = eos::state_point(nu, t, Derivative::Envelope)?;
            let f = eos::state_point(nu, t, Derivative::PaperForward)?;
            let s = sound::sound_speed(nu, t, Derivative::Envelope)?;
            let dev = p.polynomial_rdf_deviation();
            rows.push(vec![
                nu,
                t,
                p.reduced_density(),
                p.zeta,
                p.reference_packing,
                p.excess_free_energy,
                p.compressibility_factor,
                p.energy_ratio,
                f.compressibility_factor,
                f.energy_ratio,
                s.a_over_sqrt_t,
                p.hard_sphere_compressibility_factor(),
                sound::hard_sphere_sound_speed(nu),
                dev,
                f64::from(u8::from(dev < 0.01)),
            ]);
            z.push((nu, p.compressibility_factor));
            psi.push((nu, p.energy_ratio));
            a.push((nu, s.a_over_sqrt_t));
            ok.push(dev < 0.01);
        }
        let name = label_t(t);
        fig3.series.extend(split(&name, k, &psi, &ok));
        if T_STARS.contains(&t) {
            fig2.series.extend(split(&name, k, &z, &ok));
            fig10.series.extend(split(&name, k, &a, &ok));
        }
    }
    let hs_z: Vec<(f64, f64)> = nus
        .iter()
        .map(|&nu| (nu, hard_sphere::compressibility_factor(nu)))
        .collect();
    let hs_a: Vec<(f64, f64)> = nus
        .iter()
        .map(|&nu| (nu, sound::hard_sphere_sound_speed(nu)))
        .collect();
    fig2 = fig2.series(Series::line("hard spheres z0 (Eq. 15)", hs_z).with_color(9));
    fig3 =
        fig3.series(Series::line("hard spheres 3/2", vec![(0.0, 1.5), (0.64, 1.5)]).with_color(9));
    fig10 = fig10.series(Series::line("hard spheres (Eq. 56)", hs_a).with_color(9));
    write_csv(
        &dir.join("eos_sound.csv"),
        &[
            "nu",
            "t_star",
            "n_star",
            "zeta_min",
            "nu_h",
            "a_excess",
            "z",
            "psi",
            "z_paper_fd",
            "psi_paper_fd",
            "a_over_sqrt_t",
            "z0_hard_sphere",
            "a_over_sqrt_t_hard_sphere",
            "g13_max_rel_dev",
            "g13_within_1pct",
        ],
        &rows,
    )?;
    fig2.write_png(&dir.join("fig2_z.png"))?;
    fig3.write_png(&dir.join("fig3_psi.png"))?;
    fig10.write_png(&dir.join("fig10_sound.png"))?;
    Ok(())
}

fn shock_figures(dir: &Path) -> softgran::Result<()> {
    let nu0s = initial_volume_fractions();
    let mut rows = Vec::new();
    let mut fig7 = Chart::new(
        "Fig. 7: strong-shock density ratio (dashed: Eq. 13 off by > 1 %)",
        "initial solid fraction nu0 [-]",
        "rho1 / rho0 [-]",
    )
    .log_x()
    .x_range(1e-3, 0.64)
    .y_range(1.0, 4.5);
    let mut fig8 = Chart::new(
        "Fig. 8: strong-shock speed (dashed: Eq. 13 off by > 1 %)",
        "initial solid fraction nu0 [-]",
        "U_s / u_w [-]",
    )
    .log_x()
    .x_range(1e-3, 0.64)
    .y_range(1.0, 5.5);
    let mut fig9 = Chart::new(
        "Fig. 9: kinetic share behind the shock (dashed: Eq. 13 off by > 1 %)",
        "initial solid fraction nu0 [-]",
        "3 T1 / u_w^2 [-]",
    )
    .log_x()
    .x_range(1e-3, 0.64)
    .y_range(0.0, 1.2);
    for (k, &pi) in PIS.iter().enumerate() {
        let (mut r, mut u, mut t, mut ok) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for &nu0 in &nu0s {
            // Past close packing the Newton iteration may find no state: such
            // points are left out (and said so on stderr), not invented.
            let s = match shock::strong_shock(nu0, pi, Derivative::Envelope) {
                Ok(s) => s,
                Err(e) => {
                    eprintln!("theory_figures: Pi = {pi}, nu0 = {nu0:.4}: {e}");
                    continue;
                }
            };
            let f = shock::strong_shock(nu0, pi, Derivative::PaperForward).ok();
            let dev = s.polynomial_rdf_deviation();
            rows.push(vec![
                pi,
                nu0,
                s.volume_fraction,
                s.t_star,
                s.density_ratio(),
                s.shock_speed_ratio(),
                s.temperature_ratio(),
                s.elastic_energy_fraction(),
                f.map_or(f64::NAN, |f| f.density_ratio()),
                f.map_or(f64::NAN, |f| f.shock_speed_ratio()),
                f.map_or(f64::NAN, |f| f.temperature_ratio()),
                dev,
                f64::from(u8::from(dev < 0.01)),
            ]);
            r.push((nu0, s.density_ratio()));
            u.push((nu0, s.shock_speed_ratio()));
            t.push((nu0, s.temperature_ratio()));
            ok.push(dev < 0.01);
        }
        let name = format!("Pi = {pi:.2e}");
        fig7.series.extend(split(&name, k, &r, &ok));
        fig8.series.extend(split(&name, k, &u, &ok));
        fig9.series.extend(split(&name, k, &t, &ok));
    }
    let mut hs_rows = Vec::new();
    let (mut hr, mut hu, mut gr, mut gu) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for &nu0 in &nu0s {
        let hs = shock::hard_sphere_shock(nu0)?;
        let gs = shock::goldshtein_shock(nu0)?;
        hs_rows.push(vec![
            nu0,
            hs.density_ratio,
            hs.shock_speed_ratio,
            gs.density_ratio,
            gs.shock_speed_ratio,
        ]);
        hr.push((nu0, hs.density_ratio));
        hu.push((nu0, hs.shock_speed_ratio));
        gr.push((nu0, gs.density_ratio));
        gu.push((nu0, gs.shock_speed_ratio));
    }
    fig7 = fig7
        .series(Series::line("hard spheres PY (Eq. 47)", hr).with_color(9))
        .series(Series::line("Goldshtein (Eq. 49)", gr).with_color(7));
    fig8 = fig8
        .series(Series::line("hard spheres PY (Eq. 48)", hu).with_color(9))
        .series(Series::line("Goldshtein (Eq. 50)", gu).with_color(7));
    fig9 = fig9.series(
        Series::line(
            "hard spheres (T1 = u_w^2/3)",
            vec![(1e-3, 1.0), (0.64, 1.0)],
        )
        .with_color(9),
    );
    write_csv(
        &dir.join("shock.csv"),
        &[
            "pi",
            "nu0",
            "nu1",
            "t1_star",
            "density_ratio",
            "shock_speed_ratio",
            "temperature_ratio",
            "elastic_energy_fraction",
            "density_ratio_paper_fd",
            "shock_speed_ratio_paper_fd",
            "temperature_ratio_paper_fd",
            "g13_max_rel_dev",
            "g13_within_1pct",
        ],
        &rows,
    )?;
    write_csv(
        &dir.join("shock_hard_sphere.csv"),
        &[
            "nu0",
            "density_ratio_py",
            "shock_speed_ratio_py",
            "density_ratio_goldshtein",
            "shock_speed_ratio_goldshtein",
        ],
        &hs_rows,
    )?;
    fig7.write_png(&dir.join("fig7_density_ratio.png"))?;
    fig8.write_png(&dir.join("fig8_shock_speed.png"))?;
    fig9.write_png(&dir.join("fig9_temperature.png"))?;
    Ok(())
}

fn ideal_gas_figures(dir: &Path) -> softgran::Result<()> {
    // Solid lines of Figs. 5–6: ideal-gas piston shock against M_p0 (Eq. 27).
    let machs: Vec<f64> = (1..=160).map(|i| 0.05 * i as f64).collect();
    let mut rows = Vec::new();
    let (mut r, mut u) = (Vec::new(), Vec::new());
    for &m in &machs {
        let s = shock::ideal_gas_piston_shock(m)?;
        rows.push(vec![m, s.density_ratio, s.shock_speed_ratio]);
        r.push((m, s.density_ratio));
        u.push((m, s.shock_speed_ratio));
    }
    let strong = shock::ideal_gas_strong_shock();
    rows.push(vec![
        f64::INFINITY,
        strong.density_ratio,
        strong.shock_speed_ratio,
    ]);
    write_csv(
        &dir.join("ideal_gas_piston.csv"),
        &["piston_mach", "density_ratio", "shock_speed_ratio"],
        &rows,
    )?;
    Chart::new(
        "Fig. 5 (line): ideal-gas piston shock, gamma = 5/3",
        "piston Mach number M_p0 [-]",
        "rho1 / rho0 [-]",
    )
    .x_range(0.0, 8.0)
    .y_range(1.0, 4.5)
    .series(Series::line("Rankine-Hugoniot", r))
    .series(Series::dashed("strong shock, 4 (Eq. 28)", vec![(0.0, 4.0), (8.0, 4.0)]).with_color(7))
    .write_png(&dir.join("fig5_ideal_density_ratio.png"))?;
    Chart::new(
        "Fig. 6 (line): ideal-gas piston shock, gamma = 5/3",
        "piston Mach number M_p0 [-]",
        "U_s / u_w [-]",
    )
    .x_range(0.0, 8.0)
    .y_range(1.0, 4.0)
    .series(Series::line("Rankine-Hugoniot", u))
    .series(
        Series::dashed(
            "strong shock, 4/3 (Eq. 29)",
            vec![(0.0, 4.0 / 3.0), (8.0, 4.0 / 3.0)],
        )
        .with_color(7),
    )
    .write_png(&dir.join("fig6_ideal_shock_speed.png"))?;
    Ok(())
}

fn main() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("results/theory");
    let started = std::time::Instant::now();
    let result = std::fs::create_dir_all(&dir)
        .map_err(|source| softgran::Error::Io {
            path: dir.clone(),
            source,
        })
        .and_then(|()| eos_figures(&dir))
        .and_then(|()| shock_figures(&dir))
        .and_then(|()| ideal_gas_figures(&dir));
    match result {
        Ok(()) => println!(
            "theory_figures: wrote CSV and PNG to {} in {:.2} s",
            dir.display(),
            started.elapsed().as_secs_f64()
        ),
        Err(e) => {
            eprintln!("theory_figures: {e}");
            std::process::exit(e.exit_code());
        }
    }
}

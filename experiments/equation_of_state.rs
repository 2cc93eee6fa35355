//! `cargo run --release --example equation_of_state`: the compressibility
//! factor z and the energy ratio ψ = e/T of the Hertz fluid against ν for the
//! T* of the paper's Figs. 2 and 3, measured by simulation and set over the
//! perturbation theory (`theory::eos`, Eqs. 19–20).
//!
//! Three kinds of run per state point:
//!
//! * **hybrid, direct**: MB start at T*₀, equilibrate, rescale to T*₀
//!   (`initial.rescale = true`), then z and ψ as block time averages
//!   (`engine::event_driver`: virial route for z, ψ = 3/2 + ⟨U⟩/(N m ⟨T⟩)).
//! * **hybrid, paper protocol** (sheet §1, Section IV.A): same start, fixed
//!   volume, *no* rescale, so the energy per mass stays (3/2) T₀ (the start
//!   has no overlap: random placement, or a lattice melted by a hard-sphere
//!   run, which conserves T exactly). After the kinetic energy levels off,
//!   ψ_paper = (3/2) T₀ / T_final with T_final the measured mean temperature
//!   of the measured stretch. The state point is then T*_final, not T*₀.
//! * **hard**: z of hard spheres at the same ν, against the
//!   Kolafa–Labík–Malijevský z = (1+ν+ν²−(2/3)ν³(1+ν))/(1−ν)³ and the paper's
//!   z0 of Eq. 15.
//!
//! Default (about a minute on 2 cores): ν ∈ {0.1, 0.2, 0.3, 0.4} ×
//! T* ∈ {1e-4, 1e-3, 1e-2}, N = 1000. `--full`: ν up to 0.55, T* from 1e-6
//! (Fig. 3's DEM points) to 1e-2, N = 4000, longer runs. Random placement up
//! to ν = 0.36, a melted FCC lattice above. Above the hard-sphere freezing
//! point (ν = 0.494) the 5-collision melt does not give a fluid: the
//! `--full` rows at ν = 0.5 and 0.55 are (defective) crystals, see
//! `notes/equation_of_state.md`.
//!
//! Table columns: z ± standard error over blocks, the theory z at the
//! measured T*, z/th, dz/m_z = (z_theory − z)/m_z with m_z the theory's
//! expected overestimate of z from its low-density error (sheet §9 caveat 3,
//! [`known_theory_error`]); ψ ± error, theory ψ, dpsi/th = (ψ − 3/2)/(ψ_theory
//! − 3/2) next to R_psi, the same ratio exact/theory in the limit ν → 0
//! (sheet §7.4); then the paper protocol: T*_final, ψ_paper, theory at
//! T*_final, dpsi/th, and the run's relative energy drift (ψ_paper carries
//! it in full, the time average does not).
//!
//! Writes `results/eos/` (or `--out DIR`): `eos.csv` (one row per run),
//! `z.png` and `psi.png`. Files are written atomically.

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Parser;
use rayon::prelude::*;
use softgran::derived::Derived;
use softgran::engine::event_driver::{EventSummary, MELT_COLLISIONS, melt, run_event};
use softgran::plot::{Chart, Series, write_csv};
use softgran::scene::{RANDOM_PLACEMENT_MAX_VOLUME_FRACTION, Scene};
use softgran::theory::eos::{self, Derivative};
use softgran::theory::hard_sphere;

const FILE: &str = "<built-in equation_of_state scene>";

/// Hard-sphere freezing packing fraction [–] (Hoover & Ree 1968: fluid 0.494,
/// solid 0.545 at coexistence). Above it a lattice start may stay a crystal.
const HARD_SPHERE_FREEZING: f64 = 0.494;

#[derive(Debug, Parser)]
#[command(about = "Measure z(ν, T*) and ψ(ν, T*) against the perturbation theory")]
struct Args {
    /// More state points (ν to 0.55, T* to 1e-6), N = 4000, longer runs.
    #[arg(long)]
    full: bool,
    /// Particles per run (default 1000, 4000 with --full).
    #[arg(long)]
    n: Option<usize>,
    /// Measured free times per hybrid run (default 40, 150 with --full);
    /// hard-mode runs (cheap) measure five times as long.
    #[arg(long, value_name = "FREE_TIMES")]
    measure: Option<f64>,
    /// Seed of every run.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output directory.
    #[arg(long, value_name = "DIR", default_value = "results/eos")]
    out: PathBuf,
}

/// Which run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Kind {
    /// Hybrid, rescaled to the target T*, time averages.
    Direct,
    /// Hybrid, fixed energy from the MB start (the paper's ψ protocol).
    Paper,
    /// Hard spheres.
    Hard,
}

/// One run.
struct Point {
    nu: f64,
    /// T*₀ of the start [–].
    target_t_star: f64,
    kind: Kind,
    /// T₀ of the MB start [m² s⁻²] (exact: the draw is scaled to it).
    initial_temperature: f64,
    summary: EventSummary,
    seconds: f64,
}

impl Point {
    /// ψ_paper = (3/2) T₀ / T_final [–] (meaningful for [`Kind::Paper`]).
    fn psi_paper(&self) -> f64 {
        1.5 * self.initial_temperature / self.summary.temperature
    }
}

/// Theory (envelope derivatives) z and ψ at (ν, T*), NaN outside its domain.
fn theory(nu: f64, t_star: f64) -> (f64, f64) {
    eos::compressibility_and_energy_ratio(nu, t_star, Derivative::Envelope)
        .unwrap_or((f64::NAN, f64::NAN))
}

/// Kolafa–Labík–Malijevský hard-sphere z [–] (Mol. Phys. 102, 1937 (2004)
/// simplified form; within 0.1 % of simulation up to the freezing density).
fn z_klm(nu: f64) -> f64 {
    (1.0 + nu + nu * nu - 2.0 / 3.0 * nu.powi(3) * (1.0 + nu)) / (1.0 - nu).powi(3)
}

/// ∫₀¹ f(s, u) ds with u = (1−s)^{5/2}, over 1 − s = y² so that the
/// Hertz kernels (functions of u = y⁵) are analytic in y.
fn over_s(f: impl Fn(f64, f64) -> f64) -> f64 {
    softgran::quadrature::GaussLegendre::order24()
        .integrate_composite(0.0, 1.0, 200, |y| 2.0 * y * f(1.0 - y * y, y.powi(5)))
}

/// Exact low-density slopes (sheet §7.4) (B_z, B_ψ) [–]: (z − 1)/ν →
/// 12∫₀¹(1 − e^{−u/T*}) s² ds and (ψ − 3/2)/ν → 12∫₀¹(u/T*) e^{−u/T*} s² ds.
fn exact_dilute_slopes(t_star: f64) -> (f64, f64) {
    (
        over_s(|s, u| 12.0 * (1.0 - (-u / t_star).exp()) * s * s),
        over_s(|s, u| 12.0 * (u / t_star) * (-u / t_star).exp() * s * s),
    )
}

/// The theory's low-density slopes (B_z, B_ψ) [–]: (z−1)/ν and (ψ−3/2)/ν at
/// ν = 1e-6 and 2e-6, extrapolated linearly to ν = 0 (removes the third-virial term).
fn theory_dilute_slopes(t_star: f64) -> (f64, f64) {
    let slopes = |nu: f64| {
        let (z, psi) = theory(nu, t_star);
        ((z - 1.0) / nu, (psi - 1.5) / nu)
    };
    let (a, b) = (slopes(1e-6), slopes(2e-6));
    (2.0 * a.0 - b.0, 2.0 * a.1 - b.1)
}

/// The theory's known low-density error carried to ν (sheet §9 caveat 3):
/// R_ψ = B_ψ / B_ψ,theory, the factor by which the theory's ψ − 3/2 is too
/// small as ν → 0, and m_z = ν g_PY(ν) (B_z,theory − B_z), the estimated
/// overestimate of z (the dilute deficit scaled by the PY contact value).
fn known_theory_error(nu: f64, t_star: f64) -> (f64, f64) {
    let (bz, bpsi) = exact_dilute_slopes(t_star);
    let (tz, tpsi) = theory_dilute_slopes(t_star);
    (
        bpsi / tpsi,
        nu * hard_sphere::contact_value_py(nu) * (tz - bz),
    )
}

fn scene_for(
    nu: f64,
    t_star: f64,
    n: usize,
    kind: Kind,
    measure: f64,
    seed: u64,
) -> softgran::Result<Scene> {
    let mode = if kind == Kind::Hard { "hard" } else { "hybrid" };
    let placement = if nu > RANDOM_PLACEMENT_MAX_VOLUME_FRACTION {
        "lattice"
    } else {
        "random"
    };
    let overrides = [
        format!("initial.placement=\"{placement}\""),
        format!("box.n_particles={n}"),
        format!("box.volume_fraction={nu}"),
        format!("initial.temperature_star={t_star}"),
        format!("initial.seed={seed}"),
        format!("initial.rescale={}", kind == Kind::Direct),
        format!("engine.mode=\"{mode}\""),
        "run.equilibrate={ free_times = 5 }".to_string(),
        format!("run.duration={{ free_times = {measure} }}"),
    ];
    Ok(Scene::from_toml_str("version = 1", FILE, &overrides)?)
}

fn run(
    nu: f64,
    t_star: f64,
    kind: Kind,
    n: usize,
    measure: f64,
    seed: u64,
) -> softgran::Result<Point> {
    let measure = if kind == Kind::Hard {
        5.0 * measure
    } else {
        measure
    };
    let scene = scene_for(nu, t_star, n, kind, measure, seed)?;
    let derived = Derived::new(&scene);
    let clock = Instant::now();
    let system = softgran::init::initial_state(&scene, &derived, FILE)?;
    let initial_temperature = system.temperature();
    let system = if softgran::init::needs_melting(&scene) {
        melt(system, MELT_COLLISIONS)?
    } else {
        system
    };
    let summary = run_event(&scene, &derived, system, FILE, None)?;
    Ok(Point {
        nu,
        target_t_star: t_star,
        kind,
        initial_temperature,
        summary,
        seconds: clock.elapsed().as_secs_f64(),
    })
}

fn fail(e: softgran::Error) -> ! {
    eprintln!("equation_of_state: {e}");
    std::process::exit(e.exit_code());
}

fn main() {
    let args = Args::parse();
    let (nus, t_stars, n, measure): (Vec<f64>, Vec<f64>, usize, f64) = if args.full {
        (
            vec![0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.55],
            vec![1e-6, 1e-5, 1e-4, 1e-3, 1e-2],
            4000,
            150.0,
        )
    } else {
        (vec![0.1, 0.2, 0.3, 0.4], vec![1e-4, 1e-3, 1e-2], 1000, 40.0)
    };
    let n = args.n.unwrap_or(n);
    let measure = args.measure.unwrap_or(measure);
    if !(measure.is_finite() && measure > 0.0) {
        eprintln!("equation_of_state: --measure must be a positive number of free times");
        std::process::exit(2);
    }
    let mut jobs: Vec<(f64, f64, Kind)> = Vec::new();
    for &nu in &nus {
        for &t in &t_stars {
            jobs.push((nu, t, Kind::Direct));
            jobs.push((nu, t, Kind::Paper));
        }
        jobs.push((nu, t_stars[0], Kind::Hard));
    }
    // Dense, soft points are the slowest: start them first so the cores
    // stay busy to the end.
    jobs.sort_by(|a, b| (b.0 * b.1.powf(0.4)).total_cmp(&(a.0 * a.1.powf(0.4))));
    let clock = Instant::now();
    let bar = progress(jobs.len() as u64);
    let mut points: Vec<Point> = jobs
        .par_iter()
        .map(|&(nu, t, kind)| {
            let p = run(nu, t, kind, n, measure, args.seed).unwrap_or_else(|e| fail(e));
            bar.inc(1);
            p
        })
        .collect();
    bar.finish_and_clear();
    let wall = clock.elapsed().as_secs_f64();
    points.sort_by(|a, b| {
        a.kind
            .cmp(&b.kind)
            .then(a.nu.total_cmp(&b.nu))
            .then(a.target_t_star.total_cmp(&b.target_t_star))
    });
    print_tables(&points);
    if nus.iter().any(|&nu| nu > HARD_SPHERE_FREEZING) {
        println!(
            "\nwarning: lattice starts above the hard-sphere freezing point nu = \
             {HARD_SPHERE_FREEZING} need not melt (the stable hard-sphere phase is the \
             crystal from nu = 0.545): compare the hard rows with KLM before reading the \
             soft rows there as fluid states"
        );
    }
    println!(
        "\n{} runs (N = {n}, {measure} measured free times per hybrid run, {} per hard run) in \
         {wall:.1} s wall time",
        points.len(),
        5.0 * measure
    );
    if let Err(e) = write_outputs(&args.out, &points, &t_stars) {
        fail(e);
    }
    println!("wrote {}/eos.csv, z.png, psi.png", args.out.display());
}

fn progress(len: u64) -> indicatif::ProgressBar {
    use std::io::IsTerminal;
    if std::io::stderr().is_terminal() {
        let bar = indicatif::ProgressBar::new(len);
        if let Ok(style) =
            indicatif::ProgressStyle::with_template("[{elapsed_precise}] {bar:40} {pos}/{len} runs")
        {
            bar.set_style(style);
        }
        bar
    } else {
        indicatif::ProgressBar::hidden()
    }
}

fn print_tables(points: &[Point]) {
    println!(
        "Hybrid: direct time averages (rescaled to T*0), and the paper's psi protocol (no rescale)"
    );
    println!(
        "{:>5} {:>9} {:>17} {:>8} {:>7} {:>6} {:>17} {:>7} {:>7} {:>6} {:>9} {:>17} {:>7} {:>7} {:>9}",
        "nu",
        "T*",
        "z",
        "theory",
        "z/th",
        "dz/m_z",
        "psi",
        "theory",
        "dpsi/th",
        "R_psi",
        "T*final",
        "psi_paper",
        "theory",
        "dpsi/th",
        "drift"
    );
    for p in points.iter().filter(|p| p.kind == Kind::Direct) {
        let s = &p.summary;
        let (z_th, psi_th) = theory(p.nu, s.t_star);
        let (r_psi, m_z) = known_theory_error(p.nu, s.t_star);
        let paper = points
            .iter()
            .find(|q| q.kind == Kind::Paper && q.nu == p.nu && q.target_t_star == p.target_t_star);
        let paper_text = match paper {
            Some(q) => {
                let (_, psi_q) = theory(q.nu, q.summary.t_star);
                format!(
                    "{:>9.3e} {:>8.5} ± {:>6.5} {:>7.5} {:>7.3} {:>9.1e}",
                    q.summary.t_star,
                    q.psi_paper(),
                    q.summary.psi_stderr,
                    psi_q,
                    (q.psi_paper() - 1.5) / (psi_q - 1.5),
                    q.summary.energy_relative_drift
                )
            }
            None => String::new(),
        };
        println!(
            "{:>5} {:>9.3e} {:>8.4} ± {:>6.4} {:>8.4} {:>7.4} {:>6.2} {:>8.5} ± {:>6.5} {:>7.5} {:>7.3} {:>6.3} {}",
            p.nu,
            s.t_star,
            s.z,
            s.z_stderr,
            z_th,
            s.z / z_th,
            (z_th - s.z) / m_z,
            s.psi,
            s.psi_stderr,
            psi_th,
            (s.psi - 1.5) / (psi_th - 1.5),
            r_psi,
            paper_text
        );
    }
    println!("\nHard spheres: z against Kolafa-Labik-Malijevsky (KLM) and the paper's z0 (Eq. 15)");
    println!(
        "{:>5} {:>17} {:>8} {:>8} {:>8} {:>8} {:>8} {:>9}",
        "nu", "z", "KLM", "z/KLM", "(z-KLM)/err", "z0", "z/z0", "collisions"
    );
    for p in points.iter().filter(|p| p.kind == Kind::Hard) {
        let s = &p.summary;
        let klm = z_klm(p.nu);
        println!(
            "{:>5} {:>8.4} ± {:>6.4} {:>8.4} {:>8.4} {:>11.2} {:>8.4} {:>8.4} {:>9}",
            p.nu,
            s.z,
            s.z_stderr,
            klm,
            s.z / klm,
            (s.z - klm) / s.z_stderr,
            hard_sphere::compressibility_factor(p.nu),
            s.z / hard_sphere::compressibility_factor(p.nu),
            s.contact.contacts
        );
    }
}

fn write_outputs(out: &Path, points: &[Point], t_stars: &[f64]) -> softgran::Result<()> {
    let rows: Vec<Vec<f64>> = points
        .iter()
        .map(|p| {
            let s = &p.summary;
            let (z_th, psi_th) = theory(p.nu, s.t_star);
            let (_, psi_th_initial) = theory(p.nu, p.target_t_star);
            vec![
                p.kind as usize as f64,
                p.nu,
                p.target_t_star,
                s.t_star,
                s.z,
                s.z_stderr,
                z_th,
                s.psi,
                s.psi_stderr,
                psi_th,
                if p.kind == Kind::Paper {
                    p.psi_paper()
                } else {
                    f64::NAN
                },
                psi_th_initial,
                p.nu * exact_dilute_slopes(s.t_star).1,
                known_theory_error(p.nu, s.t_star).0,
                known_theory_error(p.nu, s.t_star).1,
                z_klm(p.nu),
                hard_sphere::compressibility_factor(p.nu),
                s.energy_relative_drift,
                s.contact.contacts as f64,
                s.contact.multibody_fraction.unwrap_or(f64::NAN),
                s.n_particles as f64,
                p.seconds,
            ]
        })
        .collect();
    write_csv(
        &out.join("eos.csv"),
        &[
            "kind_0direct_1paper_2hard",
            "nu",
            "target_t_star",
            "t_star",
            "z",
            "z_stderr",
            "z_theory",
            "psi",
            "psi_stderr",
            "psi_theory",
            "psi_paper",
            "psi_theory_at_target_t_star",
            "psi_minus_1.5_dilute_exact",
            "r_psi_dilute_exact_over_theory",
            "m_z_estimated_theory_z_excess",
            "z_hard_sphere_klm",
            "z0_eq15",
            "energy_relative_drift",
            "contacts",
            "multibody_fraction",
            "n_particles",
            "wall_seconds",
        ],
        &rows,
    )?;
    let nu_max = points.iter().map(|p| p.nu).fold(0.0f64, f64::max) + 0.05;
    let grid: Vec<f64> = (1..=60).map(|k| nu_max * k as f64 / 60.0).collect();

    // z against ν.
    let mut chart = Chart::new(
        "compressibility factor: simulation vs perturbation theory",
        "nu",
        "z = p / (n m T)",
    );
    chart = chart.series(
        Series::line(
            "hard spheres, Eq. 15 (z0)",
            grid.iter()
                .map(|&nu| (nu, hard_sphere::compressibility_factor(nu)))
                .collect(),
        )
        .with_color(7),
    );
    chart = chart.series(
        Series::dashed(
            "hard spheres, KLM",
            grid.iter().map(|&nu| (nu, z_klm(nu))).collect(),
        )
        .with_color(7),
    );
    let hard: Vec<&Point> = points.iter().filter(|p| p.kind == Kind::Hard).collect();
    chart = chart.series(
        Series::points(
            "hard mode",
            hard.iter().map(|p| (p.nu, p.summary.z)).collect(),
        )
        .with_errors(
            hard.iter()
                .map(|p| finite_or_zero(p.summary.z_stderr))
                .collect(),
        )
        .with_color(7),
    );
    for (c, &t) in t_stars.iter().enumerate() {
        chart = chart.series(
            Series::line(
                format!("theory, T* = {t:.0e}"),
                grid.iter().map(|&nu| (nu, theory(nu, t).0)).collect(),
            )
            .with_color(c),
        );
        let pts: Vec<&Point> = points
            .iter()
            .filter(|p| p.kind == Kind::Direct && p.target_t_star == t)
            .collect();
        chart = chart.series(
            Series::points(
                format!("hybrid, T* = {t:.0e}"),
                pts.iter().map(|p| (p.nu, p.summary.z)).collect(),
            )
            .with_errors(
                pts.iter()
                    .map(|p| finite_or_zero(p.summary.z_stderr))
                    .collect(),
            )
            .with_color(c),
        );
    }
    chart.write_png(&out.join("z.png"))?;

    // ψ against ν.
    let mut chart = Chart::new(
        "energy ratio psi = e/T: time average and paper protocol vs theory",
        "nu",
        "psi",
    );
    for (c, &t) in t_stars.iter().enumerate() {
        chart = chart.series(
            Series::line(
                format!("theory, T* = {t:.0e}"),
                grid.iter().map(|&nu| (nu, theory(nu, t).1)).collect(),
            )
            .with_color(c),
        );
        let direct: Vec<&Point> = points
            .iter()
            .filter(|p| p.kind == Kind::Direct && p.target_t_star == t)
            .collect();
        chart = chart.series(
            Series::points(
                format!("time average, T* = {t:.0e}"),
                direct.iter().map(|p| (p.nu, p.summary.psi)).collect(),
            )
            .with_errors(
                direct
                    .iter()
                    .map(|p| finite_or_zero(p.summary.psi_stderr))
                    .collect(),
            )
            .with_color(c),
        );
        // Paper protocol, drawn 0.006 to the right so both markers show.
        let paper: Vec<&Point> = points
            .iter()
            .filter(|p| p.kind == Kind::Paper && p.target_t_star == t)
            .collect();
        chart = chart.series(
            Series::points(
                format!("paper protocol (3/2)T0/T, T*0 = {t:.0e}"),
                paper
                    .iter()
                    .map(|p| (p.nu + 0.006, p.psi_paper()))
                    .collect(),
            )
            .with_errors(
                paper
                    .iter()
                    .map(|p| finite_or_zero(p.summary.psi_stderr))
                    .collect(),
            )
            .with_color(c + 5),
        );
    }
    chart.write_png(&out.join("psi.png"))
}

fn finite_or_zero(x: f64) -> f64 {
    if x.is_finite() { x } else { 0.0 }
}

//! `cargo run --release --example contact_time`: the paper's contact-time
//! argument, t_c/t_f = 21.0 ν g(ν) T*^{2/5} (Eq. 26), tested by direct
//! measurement in hybrid mode.
//!
//! Default: ν ∈ {0.1, 0.3} × T* ∈ {1e-8, 1e-6, 1e-4, 1e-2}, N = 2000, the
//! paper's material, 5 free times of equilibration (then a rescale to the
//! target T*) and 50 measured free times per point, points run in parallel.
//! `--full`: ν from 0.05 to 0.45, T* from 1e-9 to 1e-2, N = 8000, and a
//! fixed-step DEM cross-check (n = 50) at the points where DEM is affordable
//! (T* ≥ 1e-4). `--scene FILE`: one user scene (any mode), its row only.
//!
//! Writes `results/contact_time/` (or `--out DIR`): `contact_time.csv`,
//! `tc_over_tf.png` (measured points with error bars, Eq. 26 lines and a
//! slope-2/5 guide) and `durations.png` (the contact-duration distribution of
//! isolated pairs at ν = 0.1, T* = 1e-4 against the exact Maxwell–Boltzmann
//! prediction). Files are written atomically. While the sweep runs,
//! `contact_time.partial.csv` holds every finished state point, so that a
//! run stopped part-way (Ctrl-C) keeps its rows; at the end the full table
//! is written to `contact_time.csv` and the partial file removed. A
//! point the model cannot run (an impact faster than the Hertz law can
//! stop, which the engine refuses) is reported as not measured and the
//! sweep goes on; the exit code is then 1.

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Parser;
use rayon::prelude::*;
use softgran::derived::Derived;
use softgran::engine::event_driver::{EventSummary, run_event};
use softgran::engine::{ContactModel, EventEngine};
use softgran::plot::{Chart, Series, write_csv};
use softgran::scene::Scene;

#[derive(Debug, Parser)]
#[command(about = "Measure t_c/t_f against the paper's Eq. 26")]
struct Args {
    /// The full sweep (about an hour on 2 cores) with a DEM cross-check.
    #[arg(long)]
    full: bool,
    /// Run one scene file instead of the sweep.
    #[arg(long, value_name = "FILE")]
    scene: Option<PathBuf>,
    /// Output directory.
    #[arg(long, value_name = "DIR", default_value = "results/contact_time")]
    out: PathBuf,
}

/// One measured state point.
#[derive(Clone)]
struct Point {
    nu: f64,
    t_star: f64,
    mode: &'static str,
    summary: EventSummaryLike,
    seconds: f64,
}

/// The part of a summary the table needs, from either driver.
#[derive(Clone)]
struct EventSummaryLike {
    t_star: f64,
    tc: f64,
    tf: f64,
    ratio: f64,
    ratio_err: f64,
    eq26: f64,
    eq26_exact: f64,
    flux: f64,
    multibody: f64,
    contacts: u64,
}

impl From<&EventSummary> for EventSummaryLike {
    fn from(s: &EventSummary) -> Self {
        Self {
            t_star: s.t_star,
            tc: s.contact.mean_contact_duration,
            tf: s.contact.mean_free_time,
            ratio: s.contact.tc_over_tf,
            ratio_err: s.contact.tc_over_tf_stderr,
            eq26: s.tc_over_tf_eq26,
            eq26_exact: s.tc_over_tf_eq26_exact_constant,
            flux: s.tc_over_tf_flux_averaged,
            multibody: s.contact.multibody_fraction.unwrap_or(f64::NAN),
            contacts: s.contact.contacts,
        }
    }
}

fn scene_for(nu: f64, t_star: f64, n: usize, mode: &str, measured: f64) -> Scene {
    let overrides = [
        format!("box.n_particles={n}"),
        format!("box.volume_fraction={nu}"),
        format!("initial.temperature_star={t_star}"),
        format!("engine.mode=\"{mode}\""),
        "run.equilibrate={ free_times = 5 }".to_string(),
        format!("run.duration={{ free_times = {measured} }}"),
        // Random placement jams above this; a lattice is melted by the
        // equilibration instead.
        if nu > softgran::scene::RANDOM_PLACEMENT_MAX_VOLUME_FRACTION {
            "initial.placement=\"lattice\"".to_string()
        } else {
            "initial.placement=\"random\"".to_string()
        },
    ];
    Scene::from_toml_str("version = 1", "<built-in contact_time scene>", &overrides)
        .unwrap_or_else(|e| fail(e.into()))
}

fn fail(e: softgran::Error) -> ! {
    eprintln!("contact_time: {e}");
    std::process::exit(e.exit_code());
}

fn measure(scene: &Scene, file: &str) -> softgran::Result<(EventSummaryLike, f64)> {
    let derived = Derived::new(scene);
    let system = softgran::init::initial_state(scene, &derived, file)?;
    let clock = Instant::now();
    let summary = match scene.engine.mode {
        softgran::scene::Mode::Dem => {
            let s = softgran::engine::driver::run_dem(
                scene,
                &derived,
                system,
                file,
                softgran::engine::driver::RunOptions {
                    threads: Some(1),
                    progress: false,
                    output: None,
                },
            )?;
            let eq26 = softgran::theory::contact_time::ratios(scene.volume_fraction(), s.t_star);
            EventSummaryLike {
                t_star: s.t_star,
                tc: s.contact.mean_contact_duration,
                tf: s.contact.mean_free_time,
                ratio: s.contact.tc_over_tf,
                ratio_err: f64::NAN,
                eq26: eq26.paper,
                eq26_exact: eq26.exact_constant,
                flux: eq26.flux_averaged,
                multibody: f64::NAN,
                contacts: s.contact.contacts,
            }
        }
        _ => {
            let system = if softgran::init::needs_melting(scene) {
                softgran::engine::event_driver::melt(
                    system,
                    softgran::engine::event_driver::MELT_COLLISIONS,
                )?
            } else {
                system
            };
            EventSummaryLike::from(&run_event(scene, &derived, system, file, None)?)
        }
    };
    Ok((summary, clock.elapsed().as_secs_f64()))
}

fn main() {
    let args = Args::parse();
    if let Some(path) = &args.scene {
        let file = path.display().to_string();
        let scene = Scene::load(path, &[]).unwrap_or_else(|e| fail(e.into()));
        let (s, seconds) = measure(&scene, &file).unwrap_or_else(|e| fail(e));
        let point = Point {
            nu: scene.volume_fraction(),
            t_star: s.t_star,
            mode: scene.engine.mode.name(),
            summary: s,
            seconds,
        };
        print_table(&[point]);
        return;
    }
    let (nus, t_stars, n, measured): (Vec<f64>, Vec<f64>, usize, f64) = if args.full {
        (
            vec![0.05, 0.1, 0.2, 0.3, 0.45],
            // T* = 1e-1 is past the model: the tail of the impact speeds
            // would overlap by more than a diameter (the engine refuses).
            (0..8).map(|k| 10f64.powi(k - 9)).collect(),
            8000,
            200.0,
        )
    } else {
        (vec![0.1, 0.3], vec![1e-8, 1e-6, 1e-4, 1e-2], 2000, 50.0)
    };
    let mut jobs: Vec<(f64, f64, &'static str)> = Vec::new();
    for &nu in &nus {
        for &t in &t_stars {
            jobs.push((nu, t, "hybrid"));
            if args.full && t >= 1e-4 {
                jobs.push((nu, t, "dem"));
            }
        }
    }
    // Every job is independent: run them in parallel, cheapest last so the
    // two cores stay busy to the end.
    let clock = Instant::now();
    let bar = softgran::engine::event_driver::progress_bar(jobs.len() as u64, "state points");
    // The CSV is rewritten (atomically) after every finished point, so a
    // run stopped part-way keeps the rows it has measured.
    let finished = std::sync::Mutex::new(Vec::<Point>::new());
    let failed = std::sync::Mutex::new(Vec::new());
    let mut points: Vec<Point> = jobs
        .par_iter()
        .map(|&(nu, t_star, mode)| {
            let scene = scene_for(
                nu,
                t_star,
                n,
                mode,
                if mode == "dem" { 20.0 } else { measured },
            );
            // A point the model cannot run (an impact too fast for the
            // Hertz law) is reported and skipped; the sweep goes on.
            let (s, seconds) = match measure(&scene, "<built-in contact_time scene>") {
                Ok(x) => x,
                Err(e) => {
                    eprintln!("contact_time: {mode} nu = {nu}, T* = {t_star:e}: {e}");
                    failed
                        .lock()
                        .unwrap_or_else(|e| e.into_inner())
                        .push((nu, t_star, mode, e));
                    bar.inc(1);
                    return None;
                }
            };
            let point = Point {
                nu,
                t_star,
                mode,
                summary: s,
                seconds,
            };
            {
                let mut done = finished.lock().unwrap_or_else(|e| e.into_inner());
                done.push(point.clone());
                sort_points(&mut done);
                let partial = args.out.join(PARTIAL);
                if let Err(e) = write_table(&partial, &done) {
                    eprintln!("contact_time: {e} (the sweep goes on)");
                }
            }
            bar.inc(1);
            Some(point)
        })
        .flatten()
        .collect();
    bar.finish_and_clear();
    sort_points(&mut points);
    print_table(&points);
    println!(
        "\n{} state points in {:.1} s wall time",
        points.len(),
        clock.elapsed().as_secs_f64()
    );
    let failed = failed.into_inner().unwrap_or_else(|e| e.into_inner());
    let any_failed = !failed.is_empty();
    for (nu, t_star, mode, e) in &failed {
        println!("not measured: {mode} nu = {nu}, T* = {t_star:e}: {e}");
    }
    if points.is_empty() {
        if let Some((_, _, _, e)) = failed.into_iter().next() {
            fail(e);
        }
        return;
    }
    if let Err(e) = write_outputs(&args.out, &points) {
        fail(e);
    }
    if let Err(e) = duration_distribution(&args.out) {
        fail(e);
    }
    println!(
        "wrote {}/contact_time.csv, tc_over_tf.png, durations.png",
        args.out.display()
    );
    if any_failed {
        std::process::exit(1);
    }
}

fn print_table(points: &[Point]) {
    println!(
        "{:>6} {:>5} {:>8} {:>11} {:>11} {:>22} {:>11} {:>11} {:>9} {:>9} {:>9} {:>7}",
        "mode",
        "nu",
        "T*",
        "t_c [s]",
        "t_f [s]",
        "t_c/t_f",
        "Eq.26",
        "flux avg",
        "meas/26",
        "meas/flux",
        "exponent",
        "multi"
    );
    for (k, p) in points.iter().enumerate() {
        let s = &p.summary;
        // Local exponent d ln(t_c/t_f) / d ln T* to the previous T* of this ν.
        let exponent = k
            .checked_sub(1)
            .map(|j| &points[j])
            .filter(|q| q.nu == p.nu && q.mode == p.mode)
            .map(|q| (s.ratio / q.summary.ratio).ln() / (s.t_star / q.summary.t_star).ln());
        println!(
            "{:>6} {:>5} {:>8.1e} {:>11.4e} {:>11.4e} {:>11.4e} ± {:>8.1e} {:>11.4e} {:>11.4e} {:>9.4} {:>9.4} {:>9} {:>7.4}",
            p.mode,
            p.nu,
            s.t_star,
            s.tc,
            s.tf,
            s.ratio,
            s.ratio_err,
            s.eq26,
            s.flux,
            s.ratio / s.eq26,
            s.ratio / s.flux,
            exponent.map_or("–".to_string(), |e| format!("{e:.4}")),
            s.multibody
        );
    }
}

/// Hybrid rows first, then by ν and T*.
fn sort_points(points: &mut [Point]) {
    points.sort_by(|a, b| {
        b.mode
            .cmp(a.mode)
            .then(a.nu.total_cmp(&b.nu))
            .then(a.t_star.total_cmp(&b.t_star))
    });
}

/// The rows measured so far, while a sweep runs (removed once
/// `contact_time.csv` is written at its end, so a stopped run leaves the
/// previous complete table in place).
const PARTIAL: &str = "contact_time.partial.csv";

/// The table of `points` as CSV at `path` (atomic).
fn write_table(path: &Path, points: &[Point]) -> softgran::Result<()> {
    let rows: Vec<Vec<f64>> = points
        .iter()
        .map(|p| {
            let s = &p.summary;
            vec![
                if p.mode == "dem" { 1.0 } else { 0.0 },
                p.nu,
                p.t_star,
                s.t_star,
                s.tc,
                s.tf,
                s.ratio,
                s.ratio_err,
                s.eq26,
                s.eq26_exact,
                s.flux,
                s.multibody,
                s.contacts as f64,
                p.seconds,
            ]
        })
        .collect();
    write_csv(
        path,
        &[
            "dem",
            "nu",
            "target_t_star",
            "t_star",
            "tc",
            "tf",
            "tc_over_tf",
            "tc_over_tf_stderr",
            "eq26_21.0",
            "eq26_exact_constant",
            "eq26_flux_averaged",
            "multibody_fraction",
            "contacts",
            "wall_seconds",
        ],
        &rows,
    )
}

/// The CSV and `tc_over_tf.png` under `out` (atomic).
fn write_outputs(out: &Path, points: &[Point]) -> softgran::Result<()> {
    write_table(&out.join("contact_time.csv"), points)?;
    let partial = out.join(PARTIAL);
    if partial.exists() {
        std::fs::remove_file(&partial).map_err(|source| softgran::Error::Io {
            path: partial.clone(),
            source,
        })?;
    }
    let mut chart = Chart::new("t_c/t_f: hybrid measurement vs Eq. 26", "T*", "t_c / t_f")
        .log_x()
        .log_y();
    let mut nus: Vec<f64> = points.iter().map(|p| p.nu).collect();
    nus.dedup();
    nus.sort_by(f64::total_cmp);
    nus.dedup();
    let (t_lo, t_hi) = points.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), p| {
        (lo.min(p.t_star), hi.max(p.t_star))
    });
    for (c, &nu) in nus.iter().enumerate() {
        let line: Vec<(f64, f64)> = (0..=40)
            .map(|k| {
                let t = t_lo * (t_hi / t_lo).powf(k as f64 / 40.0);
                (t, softgran::theory::contact_time::ratios(nu, t).paper)
            })
            .collect();
        chart = chart.series(Series::line(format!("Eq. 26, nu = {nu}"), line).with_color(c));
        for mode in ["hybrid", "dem"] {
            let pts: Vec<&Point> = points
                .iter()
                .filter(|p| p.nu == nu && p.mode == mode)
                .collect();
            if pts.is_empty() {
                continue;
            }
            let xy = pts
                .iter()
                .map(|p| (p.summary.t_star, p.summary.ratio))
                .collect();
            let err = pts
                .iter()
                .map(|p| {
                    if p.summary.ratio_err.is_finite() {
                        p.summary.ratio_err
                    } else {
                        0.0
                    }
                })
                .collect();
            chart = chart.series(
                Series::points(format!("{mode}, nu = {nu}"), xy)
                    .with_errors(err)
                    .with_color(c + if mode == "dem" { 5 } else { 0 }),
            );
        }
    }
    // Slope-2/5 guide through the first point.
    if let Some(p) = points.first() {
        let guide = vec![
            (
                t_lo,
                p.summary.ratio * (t_lo / p.summary.t_star).powf(0.4) * 0.5,
            ),
            (
                t_hi,
                p.summary.ratio * (t_hi / p.summary.t_star).powf(0.4) * 0.5,
            ),
        ];
        chart = chart.series(Series::dashed("slope 2/5", guide).with_color(9));
    }
    chart.write_png(&out.join("tc_over_tf.png"))
}

/// Durations of isolated pair contacts at ν = 0.1, T* = 1e-4 against the
/// exact prediction: colliding pairs have normal speeds distributed as
/// f(v) = v e^{−v²/4T}/(2T), and t = t_c(v) = D v^{−1/5}, so the duration
/// density is f(v(t)) |dv/dt| with v = (D/t)⁵.
fn duration_distribution(out: &Path) -> softgran::Result<()> {
    let scene = scene_for(0.1, 1e-4, 2000, "hybrid", 50.0);
    let derived = Derived::new(&scene);
    let system = softgran::init::initial_state(&scene, &derived, "<durations>")?;
    let temperature = system.temperature();
    let law = system.constants.pair;
    let mut engine: EventEngine = EventEngine::new(
        system,
        ContactModel::Hybrid {
            substeps: scene.engine.substeps,
        },
    )?;
    engine.run_until(5.0 * derived.mean_free_time)?;
    engine.take_records();
    engine.run_until(55.0 * derived.mean_free_time)?;
    let durations: Vec<f64> = engine
        .take_records()
        .into_iter()
        .filter(|r| !r.wall && r.largest_cluster == 2)
        .map(|r| r.end - r.start)
        .collect();
    let t_mean = law.duration(softgran::units::mean_impact_speed(temperature));
    let (lo, hi) = (0.5 * t_mean, 2.0 * t_mean);
    let bins = 40;
    let width = (hi - lo) / bins as f64;
    let mut counts = vec![0usize; bins];
    for &d in &durations {
        if d >= lo && d < hi {
            counts[((d - lo) / width) as usize] += 1;
        }
    }
    let total = durations.len() as f64;
    let d_coeff = law.duration(1.0); // t = D v^{-1/5} with v in m/s
    let exact = |t: f64| {
        let v = (d_coeff / t).powi(5);
        let f = v * (-v * v / (4.0 * temperature)).exp() / (2.0 * temperature);
        f * 5.0 * v / t
    };
    let measured: Vec<(f64, f64)> = counts
        .iter()
        .enumerate()
        .map(|(k, &c)| (lo + (k as f64 + 0.5) * width, c as f64 / (total * width)))
        .collect();
    let errors: Vec<f64> = counts
        .iter()
        .map(|&c| (c as f64).sqrt() / (total * width))
        .collect();
    let theory: Vec<(f64, f64)> = (0..=200)
        .map(|k| {
            let t = lo + (hi - lo) * k as f64 / 200.0;
            (t, exact(t))
        })
        .collect();
    Chart::new(
        format!(
            "contact durations, nu = 0.1, T* = 1e-4 ({} isolated pairs)",
            durations.len()
        ),
        "duration t [s]",
        "probability density [1/s]",
    )
    .series(
        Series::points("hybrid (isolated pairs)", measured)
            .with_errors(errors)
            .with_color(0),
    )
    .series(
        Series::line(
            "exact: t_c(v_n), flux-weighted Maxwell-Boltzmann v_n",
            theory,
        )
        .with_color(1),
    )
    .write_png(&out.join("durations.png"))
}

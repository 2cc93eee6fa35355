//! `cargo run --release --example speed_vs_error`: hybrid against
//! fixed-step DEM, cost against error, per state point (DESIGN.md §6).
//!
//! For each state (ν, T*): DEM at n ∈ {10, 20, 50, 100, 200, 500} steps per
//! contact time and hybrid at n_sub ∈ {5, 10, 20, 50, 100, 200}, each on the
//! same scene and initial state, one thread, in one process. Cost: wall
//! seconds per particle per Enskog mean free time. Errors: |e − 1| and the
//! duration error of an isolated head-on contact at the mean impact speed,
//! the relative-speed error |v'/v − 1| averaged over the collision flux
//! (impact parameters with b² uniform; `compare`), energy drift per free
//! time, z and ψ. Prints the speed-up of the hybrid at equal flux-averaged
//! per-contact accuracy 1e-4 (interpolated log-log along each mode's
//! points; until session 3 the head-on |e − 1|, the hybrid's best case) and
//! writes `results/speed_vs_error/` (CSV, one Pareto PNG per state).
//!
//! Default: T* ∈ {1e-8, 1e-6, 1e-4, 1e-2} × ν ∈ {0.1, 0.3}, N = 1000, 10
//! measured free times (about 5 minutes). `--quick`: ν = 0.1, T* = 1e-6 only,
//! three knobs per mode (under a minute). `--points 0.3:1e-4,...` runs
//! chosen states. The runs of a state alternate between the modes (DEM n,
//! hybrid n_sub, next DEM n, ...), and `--repeats K` runs that sequence K
//! times and takes each point's median cost: the machine's speed drifts
//! within minutes, and one sequential pass measures the drift as much as the
//! codes. The repeats must agree on every observable (same seed), or the run
//! stops. `--binary stepped` runs the hybrid with `engine.binary =
//! "stepped"` (isolated pairs integrated ahead by the same rule: the same
//! per-contact errors, another cost).

use std::path::PathBuf;

use clap::Parser;
use softgran::compare::{ModeRun, cost_at_error, run_mode};
use softgran::plot::{Chart, Series, write_csv};
use softgran::scene::{Mode, Scene};

#[derive(Debug, Parser)]
#[command(about = "Hybrid against DEM: cost against error")]
struct Args {
    /// One state point, three knobs per mode.
    #[arg(long)]
    quick: bool,
    /// State points `nu:T*`, comma-separated (instead of the default sweep).
    #[arg(long, value_delimiter = ',', value_parser = parse_point)]
    points: Vec<(f64, f64)>,
    /// Runs of every (mode, knob) point, alternated; the cost is their median.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=20))]
    repeats: u32,
    /// The hybrid's isolated pairs: `resolved` (cluster sub-steps, the
    /// default) or `stepped` (the same rule integrated ahead at the touch,
    /// `engine.binary = "stepped"`: the same per-contact error). `exact` has
    /// no error to put on this axis and is refused.
    #[arg(long, default_value = "resolved", value_parser = ["resolved", "stepped"])]
    binary: String,
    /// Output directory.
    #[arg(long, value_name = "DIR", default_value = "results/speed_vs_error")]
    out: PathBuf,
}

/// `nu:T*` → (ν, T*), both finite and positive.
fn parse_point(text: &str) -> Result<(f64, f64), String> {
    let (nu, t) = text
        .split_once(':')
        .ok_or_else(|| format!("{text:?}: expected nu:T*, e.g. 0.3:1e-4"))?;
    let number = |x: &str, what: &str| -> Result<f64, String> {
        match x.trim().parse::<f64>() {
            Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
            _ => Err(format!("{text:?}: {what} {x:?} is not a positive number")),
        }
    };
    Ok((number(nu, "nu")?, number(t, "T*")?))
}

fn fail(e: softgran::Error) -> ! {
    eprintln!("speed_vs_error: {e}");
    std::process::exit(e.exit_code());
}

fn main() {
    let args = Args::parse();
    // (states, DEM knobs, hybrid knobs, measured free times)
    type Plan = (Vec<(f64, f64)>, Vec<u32>, Vec<u32>, f64);
    let plan: Plan = if args.quick {
        (vec![(0.1, 1e-6)], vec![10, 20, 50], vec![10, 20, 50], 5.0)
    } else {
        let mut s = Vec::new();
        for nu in [0.1, 0.3] {
            for t in [1e-8, 1e-6, 1e-4, 1e-2] {
                s.push((nu, t));
            }
        }
        (
            s,
            vec![10, 20, 50, 100, 200, 500],
            vec![5, 10, 20, 50, 100, 200],
            10.0,
        )
    };
    let (mut states, dem_knobs, hybrid_knobs, free_times) = plan;
    if !args.points.is_empty() {
        states = args.points.clone();
    }
    let mut rows: Vec<Vec<f64>> = Vec::new();
    println!(
        "{:>5} {:>8} {:>7} {:>5} {:>12} {:>10} {:>10} {:>10} {:>11} {:>16} {:>16}",
        "nu",
        "T*",
        "mode",
        "n",
        "cost [s]",
        "|e-1|",
        "flux err",
        "dur err",
        "drift/t_f",
        "z",
        "psi"
    );
    for &(nu, t_star) in &states {
        let overrides = [
            "box.n_particles=1000".to_string(),
            format!("box.volume_fraction={nu}"),
            format!("initial.temperature_star={t_star}"),
            "run.equilibrate={ free_times = 2 }".to_string(),
            format!("run.duration={{ free_times = {free_times} }}"),
            format!("engine.binary={}", args.binary),
        ];
        let scene = Scene::from_toml_str("version = 1", "<speed_vs_error>", &overrides)
            .unwrap_or_else(|e| fail(e.into()));
        // DEM at very small dt is slow at low T*: skip what would take minutes.
        let dem_jobs = dem_knobs.iter().copied().filter(|&n| {
            let steps_per_tf =
                f64::from(n) / softgran::theory::contact_time::ratios(nu, t_star).exact_constant;
            steps_per_tf * free_times * 1000.0 <= 4e9
        });
        let dem_jobs: Vec<(Mode, u32)> = dem_jobs.map(|n| (Mode::Dem, n)).collect();
        let hybrid_jobs: Vec<(Mode, u32)> =
            hybrid_knobs.iter().map(|&n| (Mode::Hybrid, n)).collect();
        let mut jobs = Vec::new();
        for k in 0..dem_jobs.len().max(hybrid_jobs.len()) {
            jobs.extend(dem_jobs.get(k));
            jobs.extend(hybrid_jobs.get(k));
        }
        let mut runs: Vec<Vec<ModeRun>> = vec![Vec::new(); jobs.len()];
        for _ in 0..args.repeats {
            for (k, &(mode, n)) in jobs.iter().enumerate() {
                runs[k].push(run_mode(&scene, mode, n).unwrap_or_else(|e| fail(e)));
            }
        }
        let (mut dem, mut hybrid): (Vec<ModeRun>, Vec<ModeRun>) = (Vec::new(), Vec::new());
        for repeats in runs {
            let mut run = repeats[0].clone();
            let same = |r: &ModeRun| {
                r.z.0.to_bits() == run.z.0.to_bits()
                    && r.psi.0.to_bits() == run.psi.0.to_bits()
                    && r.contact_time.to_bits() == run.contact_time.to_bits()
            };
            if !repeats.iter().all(same) {
                fail(softgran::Error::Internal(format!(
                    "nu {nu} T* {t_star:e} {} {}: repeated runs of one seed differ",
                    run.mode, run.knob
                )));
            }
            let mut costs: Vec<f64> = repeats.iter().map(|r| r.cost).collect();
            costs.sort_by(f64::total_cmp);
            let half = costs.len() / 2;
            run.cost = if costs.len() % 2 == 1 {
                costs[half]
            } else {
                0.5 * (costs[half - 1] + costs[half])
            };
            if run.mode == "dem" {
                dem.push(run);
            } else {
                hybrid.push(run);
            }
        }
        for r in dem.iter().chain(&hybrid) {
            let row = vec![
                nu,
                t_star,
                if r.mode == "dem" { 1.0 } else { 0.0 },
                f64::from(r.knob),
                r.cost,
                r.binary.restitution_error,
                r.binary.duration_error,
                r.drift_per_free_time,
                r.z.0,
                r.z.1,
                r.psi.0,
                r.psi.1,
                r.binary.flux_speed_error,
            ];
            println!(
                "{:>5} {:>8.0e} {:>7} {:>5} {:>12.3e} {:>10.2e} {:>10.2e} {:>10.2e} {:>11.2e} {:>8.4}±{:<7.4} {:>8.5}±{:<7.5}",
                row[0],
                row[1],
                r.mode,
                r.knob,
                row[4],
                row[5],
                row[12],
                row[6],
                row[7],
                row[8],
                row[9],
                row[10],
                row[11]
            );
            rows.push(row);
        }
        let target = 1e-4;
        match (cost_at_error(&dem, target), cost_at_error(&hybrid, target)) {
            (Some(d), Some(h)) => println!(
                "  nu {nu} T* {t_star:.0e}: at flux-averaged |v'/v - 1| = {target:.0e}: DEM {d:.3e} s, hybrid {h:.3e} s per particle per t_f: speed-up {:.1}x",
                d / h
            ),
            (d, h) => println!(
                "  nu {nu} T* {t_star:.0e}: flux-averaged error {target:.0e} outside the measured range (DEM {d:?}, hybrid {h:?})"
            ),
        }
        let series = |runs: &[ModeRun], name: &str, color: usize| {
            Series::points(
                name,
                runs.iter()
                    .map(|r| (r.cost, r.binary.flux_speed_error))
                    .collect(),
            )
            .with_color(color)
        };
        let chart = Chart::new(
            format!("speed vs error, nu = {nu}, T* = {t_star:.0e}"),
            "wall seconds per particle per free time",
            "|v'/v - 1| over the collision flux",
        )
        .log_x()
        .log_y()
        .series(series(&dem, "DEM (n = 10 ... 500)", 1))
        .series(series(&hybrid, "hybrid (n_sub = 5 ... 200)", 0));
        if let Err(e) = chart.write_png(
            &args
                .out
                .join(format!("pareto_nu{nu}_tstar{t_star:.0e}.png")),
        ) {
            fail(e);
        }
    }
    if let Err(e) = write_csv(
        &args.out.join("speed_vs_error.csv"),
        &[
            "nu",
            "t_star",
            "dem",
            "knob",
            "cost_s",
            "restitution_error",
            "duration_error",
            "drift_per_tf",
            "z",
            "z_stderr",
            "psi",
            "psi_stderr",
            "flux_speed_error",
        ],
        &rows,
    ) {
        fail(e);
    }
    println!("wrote {}", args.out.display());
}

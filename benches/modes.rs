//! The three modes side by side (issue #7, parts 3 and 5), one core.
//!
//! * `sweep/nu=…,T*=…/{hard,hybrid,dem}`: the scenes of `speed_vs_error`
//!   (T* ∈ {1e-8, 1e-6, 1e-4, 1e-2} × ν ∈ {0.1, 0.3}, N = 2000, random
//!   placement, seed 11), the same initial state for every mode. Hybrid
//!   n_sub = 50, DEM dt = t_c(v_ref)/50 (`Derived::dem_dt`, one thread).
//!   The figure is the cost per particle per Enskog mean free time t_f
//!   (on-CPU ns), measured on a stretch of the run after an untimed
//!   calibration (hard/hybrid: chunks of doubling length from 0.002 t_f,
//!   then iterations of a fraction of t_f sized to ~30 ms; DEM: a number of steps, converted with t_f / dt steps per
//!   t_f, the DEM cost per step being stationary).
//! * `scaling/N=…/{hard,hybrid,dem}`: ν = 0.3, T* = 1e-6, N = 1e3 … 1e6:
//!   cost per event (hard, hybrid) and per particle-step (DEM), and the
//!   heap bytes per particle the engine holds at its peak (a counting
//!   global allocator: peak live bytes while the engine is built, warmed
//!   up and run for three untimed iterations, minus the live bytes before;
//!   criterion's own analysis comes later), with the process's peak RSS
//!   (`VmHWM`).
//! * part 5, "model only what a scene needs": `walls/…` the same scene
//!   periodic and with walls on z (cost per event and the wall events per
//!   pair touch); `profiles/…` a whole hybrid `run_event` with and without
//!   slab profiles (`output.profile_axis`); and the hybrid's event counters
//!   of the sweep (sub-steps per contact, share of sub-step events).
//!
//! Every case starts with an untimed warm-up of 3 t_c at the mean impact
//! speed (no contact is open at t = 0). Seeded, flat sampling, 10 samples.
//! Criterion reports wall-clock times; the summary printed at the end uses
//! on-CPU time of all the process's threads
//! (`/proc/self/task/*/schedstat`), since the machine is shared. Speed is
//! never asserted. Run:
//! `CARGO_TARGET_DIR=/work/target-hard cargo bench --bench modes`
//! (`-- sweep`, `-- scaling`, `-- walls`, `-- profiles` for one part;
//! results: `notes/modes_bench.md`).

use std::time::{Duration, Instant};

use criterion::{Criterion, SamplingMode};
use softgran::derived::Derived;
use softgran::engine::dem::{Dem, DemConfig};
use softgran::engine::event_driver::run_event;
use softgran::engine::{ContactModel, EventEngine};
use softgran::scene::Scene;
use softgran::system::System;

#[global_allocator]
static ALLOCATOR: softgran::alloc_stats::CountingAllocator =
    softgran::alloc_stats::CountingAllocator;

/// Starts a peak-memory window; returns the live bytes now.
fn memory_window() -> usize {
    softgran::alloc_stats::start_peak_window()
}

/// Peak live bytes since the window started, above its start.
fn memory_peak(start: usize) -> usize {
    softgran::alloc_stats::peak_since(start)
}

/// The process's peak resident set [MiB] (`VmHWM`).
fn peak_rss_mib() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok())
        })
        .map_or(f64::NAN, |kib| kib / 1024.0)
}

/// Nanoseconds every live thread of this process has spent on a CPU
/// (`/proc/self/task/*/schedstat`): DEM runs its force loop on a rayon
/// pool thread, so the calling thread's own time would miss it.
fn on_cpu_ns() -> u64 {
    let Ok(tasks) = std::fs::read_dir("/proc/self/task") else {
        return 0;
    };
    tasks
        .flatten()
        .filter_map(|t| std::fs::read_to_string(t.path().join("schedstat")).ok())
        .filter_map(|s| s.split_whitespace().next()?.parse::<u64>().ok())
        .sum()
}

/// Target length of one timed iteration [s].
const ITERATION: f64 = 0.03;

#[derive(Clone, Copy, PartialEq)]
enum Mode {
    Hard,
    Hybrid,
    Dem,
}

impl Mode {
    fn name(self) -> &'static str {
        match self {
            Mode::Hard => "hard",
            Mode::Hybrid => "hybrid",
            Mode::Dem => "dem",
        }
    }
}

/// What one timed case measured, summed over its iterations.
#[derive(Default, Clone)]
struct Tally {
    seconds: f64,
    cpu_seconds: f64,
    particle_free_times: f64,
    /// Events (hard, hybrid) or particle-steps (DEM).
    work: f64,
    pair_touches: u64,
    substeps: u64,
    quiet_steps: u64,
    wall_events: u64,
    /// Engine heap bytes per particle at the peak of build + run.
    bytes_per_particle: f64,
}

impl Tally {
    /// On-CPU ns per particle per t_f.
    fn per_free_time(&self) -> f64 {
        self.cpu_seconds / self.particle_free_times * 1e9
    }

    /// On-CPU ns per event (hard, hybrid) or per particle-step (DEM).
    fn per_work(&self) -> f64 {
        self.cpu_seconds / self.work * 1e9
    }
}

/// A seeded scene (TOML body after `version = 1`), its constants and state.
fn scene(body: &str) -> (Scene, Derived, System) {
    let text = format!("version = 1\n{body}");
    let scene = Scene::from_toml_str(&text, "bench.toml", &[]).expect("scene");
    let derived = Derived::new(&scene);
    let system = softgran::init::initial_state(&scene, &derived, "bench.toml").expect("state");
    (scene, derived, system)
}

fn gas(n: usize, nu: f64, t_star: f64, boundary: &str) -> (Scene, Derived, System) {
    scene(&format!(
        "[box]\nn_particles = {n}\nvolume_fraction = {nu}\nboundary = {boundary}\n[initial]\ntemperature_star = {t_star:e}\nseed = 11"
    ))
}

const PERIODIC: &str = "[\"periodic\", \"periodic\", \"periodic\"]";
const WALLS_Z: &str = "[\"periodic\", \"periodic\", \"walls\"]";

fn group<'a>(
    c: &'a mut Criterion,
    name: &str,
) -> criterion::BenchmarkGroup<'a, criterion::measurement::WallTime> {
    let mut g = c.benchmark_group(name);
    g.sample_size(10)
        .sampling_mode(SamplingMode::Flat)
        .warm_up_time(Duration::from_millis(200))
        .measurement_time(Duration::from_secs(1));
    g
}

/// Times `mode` on `system` under criterion; returns the on-CPU tally.
fn time_mode(
    c: &mut Criterion,
    group_name: &str,
    mode: Mode,
    derived: &Derived,
    system: &System,
) -> Tally {
    let t_f = derived.mean_free_time;
    let n = system.len() as f64;
    let mut tally = Tally::default();
    let window = memory_window();
    match mode {
        Mode::Hard | Mode::Hybrid => {
            let model = match mode {
                Mode::Hard => ContactModel::Hard,
                _ => ContactModel::Hybrid { substeps: 50 },
            };
            let mut engine: EventEngine = EventEngine::new(system.clone(), model).expect("engine");
            // Untimed warm-up of 3 t_c(v̄): a run starts with no contact
            // open, and open clusters reach their steady number after ~t_c.
            let warm = 3.0 * derived.contact_time;
            engine.run_until(engine.time() + warm).expect("warm-up");
            drop(engine.take_records());
            // Calibration (untimed): chunks of doubling length until one
            // takes a third of an iteration, then size the iteration.
            let mut chunk = 0.002;
            let span = loop {
                let cpu = on_cpu_ns();
                engine.run_until(engine.time() + chunk * t_f).expect("run");
                drop(engine.take_records());
                let taken = (on_cpu_ns() - cpu) as f64 * 1e-9;
                if taken > ITERATION / 3.0 || chunk >= 4.0 {
                    break (chunk * ITERATION / taken.max(1e-9)).clamp(0.001, 4.0);
                }
                chunk *= 2.0;
            };
            // Three more iterations untimed, so that the memory peak is read
            // before criterion's own analysis allocates.
            engine
                .run_until(engine.time() + 3.0 * span * t_f)
                .expect("run");
            drop(engine.take_records());
            tally.bytes_per_particle = memory_peak(window) as f64 / n;
            let mut g = group(c, group_name);
            g.bench_function(mode.name(), |b| {
                b.iter_custom(|iters| {
                    let s0 = engine.statistics().clone();
                    let cpu = on_cpu_ns();
                    let start = Instant::now();
                    for _ in 0..iters {
                        engine.run_until(engine.time() + span * t_f).expect("run");
                        drop(engine.take_records());
                    }
                    let elapsed = start.elapsed();
                    let s1 = engine.statistics();
                    tally.seconds += elapsed.as_secs_f64();
                    tally.cpu_seconds += (on_cpu_ns() - cpu) as f64 * 1e-9;
                    tally.particle_free_times += n * span * iters as f64;
                    tally.work += (s1.events() - s0.events()) as f64;
                    tally.pair_touches += s1.pair_touches - s0.pair_touches;
                    tally.substeps += s1.substeps - s0.substeps;
                    tally.quiet_steps += s1.quiet_steps - s0.quiet_steps;
                    tally.wall_events +=
                        s1.wall_touches + s1.piston_touches - s0.wall_touches - s0.piston_touches;
                    elapsed
                })
            });
            g.finish();
        }
        Mode::Dem => {
            let config = DemConfig {
                threads: Some(1),
                ..DemConfig::new(derived.dem_dt, system.constants.radius)
            };
            let mut dem = Dem::new(system.clone(), config).expect("dem");
            // Untimed warm-up of 3 t_c(v̄) (the contacts' steady state; lists
            // rebuilt a few times), then calibration.
            let warm = (3.0 * derived.contact_time / dem.dt()).ceil() as u64;
            dem.run_steps(warm.clamp(10, 1000)).expect("warm-up");
            let cpu = on_cpu_ns();
            dem.run_steps(5).expect("steps");
            let per_step = ((on_cpu_ns() - cpu) as f64 * 1e-9 / 5.0).max(1e-9);
            let steps = ((ITERATION / per_step).round() as u64).max(1);
            dem.run_steps(3 * steps).expect("steps");
            tally.bytes_per_particle = memory_peak(window) as f64 / n;
            let mut g = group(c, group_name);
            g.bench_function(mode.name(), |b| {
                b.iter_custom(|iters| {
                    let started = dem.counters().pair_contacts_started;
                    let cpu = on_cpu_ns();
                    let start = Instant::now();
                    for _ in 0..iters {
                        dem.run_steps(steps).expect("steps");
                    }
                    let elapsed = start.elapsed();
                    let taken = (steps * iters) as f64;
                    tally.seconds += elapsed.as_secs_f64();
                    tally.cpu_seconds += (on_cpu_ns() - cpu) as f64 * 1e-9;
                    tally.particle_free_times += n * taken * dem.dt() / t_f;
                    tally.work += n * taken;
                    tally.pair_touches += dem.counters().pair_contacts_started - started;
                    elapsed
                })
            });
            g.finish();
        }
    }
    tally
}

fn sweep(c: &mut Criterion, lines: &mut Vec<String>) {
    lines.push(
        "| ν | T* | t_c/t_f | hard ns/(particle t_f) | hybrid | DEM | hybrid/hard | DEM/hybrid | hybrid sub-steps per contact | sub-step share of hybrid events | quiet share of sub-steps | on-CPU |".into(),
    );
    lines.push("|---|---|---|---|---|---|---|---|---|---|---|---|".into());
    for nu in [0.1, 0.3] {
        for t_star in [1e-8, 1e-6, 1e-4, 1e-2] {
            let (_, derived, system) = gas(2000, nu, t_star, PERIODIC);
            let name = format!("sweep/nu={nu},T*={t_star:e}");
            if !c_filter_matches(&name) {
                continue;
            }
            let hard = time_mode(c, &name, Mode::Hard, &derived, &system);
            let soft = time_mode(c, &name, Mode::Hybrid, &derived, &system);
            let dem = time_mode(c, &name, Mode::Dem, &derived, &system);
            let on_cpu = (hard.cpu_seconds + soft.cpu_seconds + dem.cpu_seconds)
                / (hard.seconds + soft.seconds + dem.seconds);
            lines.push(format!(
                "| {nu} | {t_star:.0e} | {:.2e} | {:.0} | {:.0} | {:.0} | {:.1} | {:.2} | {:.1} | {:.2} | {:.2} | {on_cpu:.2} |",
                derived.tc_over_tf,
                hard.per_free_time(),
                soft.per_free_time(),
                dem.per_free_time(),
                soft.per_free_time() / hard.per_free_time(),
                dem.per_free_time() / soft.per_free_time(),
                soft.substeps as f64 / soft.pair_touches.max(1) as f64,
                soft.substeps as f64 / soft.work,
                soft.quiet_steps as f64 / soft.substeps.max(1) as f64,
            ));
        }
    }
}

fn scaling(c: &mut Criterion, lines: &mut Vec<String>) {
    lines.push(
        "| N | hard ns/event | hybrid ns/event | DEM ns/particle-step | hard ns/(particle t_f) | hybrid | DEM | hard B/particle | hybrid B/particle | DEM B/particle | peak RSS MiB |".into(),
    );
    lines.push("|---|---|---|---|---|---|---|---|---|---|---|".into());
    for n in [1_000usize, 10_000, 100_000, 1_000_000] {
        let name = format!("scaling/N={n}");
        if !c_filter_matches(&name) {
            continue;
        }
        let (_, derived, system) = gas(n, 0.3, 1e-6, PERIODIC);
        let hard = time_mode(c, &name, Mode::Hard, &derived, &system);
        let soft = time_mode(c, &name, Mode::Hybrid, &derived, &system);
        let dem = time_mode(c, &name, Mode::Dem, &derived, &system);
        lines.push(format!(
            "| {n} | {:.0} | {:.0} | {:.1} | {:.0} | {:.0} | {:.0} | {:.0} | {:.0} | {:.0} | {:.0} |",
            hard.per_work(),
            soft.per_work(),
            dem.per_work(),
            hard.per_free_time(),
            soft.per_free_time(),
            dem.per_free_time(),
            hard.bytes_per_particle,
            soft.bytes_per_particle,
            dem.bytes_per_particle,
            peak_rss_mib(),
        ));
    }
}

/// Part 5: the same scene periodic and with walls on z.
fn walls(c: &mut Criterion, lines: &mut Vec<String>) {
    lines.push("| boundary | mode | ns/event | ns/(particle t_f) | wall events per pair touch | events per pair touch |".into());
    lines.push("|---|---|---|---|---|---|".into());
    for (label, boundary) in [("periodic", PERIODIC), ("walls on z", WALLS_Z)] {
        let name = format!("walls/{}", label.replace(' ', "_"));
        if !c_filter_matches(&name) {
            continue;
        }
        let (_, derived, system) = gas(4000, 0.1, 1e-6, boundary);
        for mode in [Mode::Hard, Mode::Hybrid] {
            let t = time_mode(c, &name, mode, &derived, &system);
            lines.push(format!(
                "| {label} | {} | {:.0} | {:.0} | {:.4} | {:.2} |",
                mode.name(),
                t.per_work(),
                t.per_free_time(),
                t.wall_events as f64 / t.pair_touches.max(1) as f64,
                t.work / t.pair_touches.max(1) as f64,
            ));
        }
    }
}

/// Part 5: a whole hybrid run with and without slab profiles.
fn profiles(c: &mut Criterion, lines: &mut Vec<String>) {
    let mut results = Vec::new();
    for axis in [None, Some("z")] {
        let label = axis.unwrap_or("none");
        let name = format!("profiles/{label}");
        if !c_filter_matches(&name) {
            continue;
        }
        let profile = axis.map_or(String::new(), |a| format!("profile_axis = \"{a}\"\n"));
        let (scene, derived, system) = scene(&format!(
            "[box]\nn_particles = 2000\nvolume_fraction = 0.1\n[initial]\ntemperature_star = 1e-6\nseed = 11\n[run]\nequilibrate = {{ free_times = 0.5 }}\nduration = {{ free_times = 2 }}\n[output]\nsample_every = {{ free_times = 0.02 }}\n{profile}"
        ));
        let mut cpu_seconds = 0.0;
        let mut runs = 0u64;
        let mut g = group(c, "profiles");
        g.bench_function(label, |b| {
            b.iter_custom(|iters| {
                let cpu = on_cpu_ns();
                let start = Instant::now();
                for _ in 0..iters {
                    let summary = run_event(&scene, &derived, system.clone(), "bench.toml", None)
                        .expect("run");
                    std::hint::black_box(summary);
                }
                cpu_seconds += (on_cpu_ns() - cpu) as f64 * 1e-9;
                runs += iters;
                start.elapsed()
            })
        });
        g.finish();
        results.push((label, cpu_seconds / runs as f64));
    }
    if let [(_, without), (_, with)] = results[..] {
        lines.push(format!(
            "hybrid run_event, N = 2000, ν = 0.1, T* = 1e-6, 2.5 t_f, 125 samples: without profiles {:.1} ms, with profiles on z {:.1} ms on-CPU per run (ratio {:.3})",
            without * 1e3,
            with * 1e3,
            with / without
        ));
    }
}

/// The name filter criterion was given (`cargo bench --bench modes -- X`),
/// applied before a case's untimed set-up so that a filtered-out part
/// costs nothing.
fn c_filter_matches(name: &str) -> bool {
    let filter = std::env::args()
        .skip(1)
        .find(|a| !a.starts_with('-') && a != "--bench");
    filter.is_none_or(|f| name.contains(&f) || f.contains(name))
}

fn main() {
    let mut c = Criterion::default().configure_from_args();
    let mut sections: Vec<(&str, Vec<String>)> = Vec::new();
    for (title, part) in [
        (
            "Sweep (N = 2000)",
            sweep as fn(&mut Criterion, &mut Vec<String>),
        ),
        ("Scaling (ν = 0.3, T* = 1e-6)", scaling),
        ("Walls (N = 4000, ν = 0.1, T* = 1e-6)", walls),
        ("Profiles", profiles),
    ] {
        let mut lines = Vec::new();
        part(&mut c, &mut lines);
        if lines.len() > 2 || (title == "Profiles" && !lines.is_empty()) {
            sections.push((title, lines));
        }
    }
    c.final_summary();
    println!("\nSummary (on-CPU time, summed over every timed iteration):");
    for (title, lines) in sections {
        println!("\n{title}\n");
        for line in lines {
            println!("{line}");
        }
    }
}

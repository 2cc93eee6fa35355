//! `cargo run --release --example event_speed`: speed and memory of the
//! event-driven engine in hard mode, against the published event-driven MD
//! figures of Smallenburg (2022), Eur. Phys. J. E 45, 22 (best of three
//! variants, one core, N = 32 000 and 97 556).
//!
//! For every (N, ν) the scene is built, melted (lattice, ν = 0.45) or
//! equilibrated (random placement) by `--melt` collisions per particle
//! (untimed), then `--measure` collisions per particle are timed, for both
//! calendar designs in the same process (so their ratio is not spoiled by the
//! load of a shared machine). Each (N, ν) runs in a child process of its
//! own, so that its peak RSS (`VmHWM` of `/proc/self/status`) is its own.
//!
//! Printed per row: collisions/s, events/s by kind (`statistics()`),
//! predictions per collision, the fraction of predictions that the calendar
//! dropped as stale, memory per particle, the fraction of the timed wall
//! time the thread was on a CPU (`/proc/thread-self/schedstat`; below 1 the
//! machine was shared), and the ratio to the published figure.
//!
//! Memory, two ways: `heap B/N` is the peak of live heap bytes from a
//! counting global allocator while the engine exists, minus the live bytes
//! before it was built (exact, and unaffected by memory the allocator kept
//! from an earlier engine); `HWM B/N` is the rise of `VmHWM` over `VmRSS`
//! just before the build (reset with `/proc/self/clear_refs`), which is
//! exact for the first calendar of a process and can undercount the second
//! (pages freed by the first engine are reused). `HWM MB` is the process's
//! whole peak RSS, the figure to set against the published 15–65 MB.
//!
//! Options (`--help`): `--sizes 32000,97556`, `--densities 0.1,0.3,0.45`,
//! `--melt K` (collisions per particle, default 10), `--measure K`
//! (collisions per particle timed, default 6), `--calendars lazy,minima`,
//! `--skin S` (hard-mode shell thickness in 2R, 0 for the 27-cell block)
//! and `--storage all|earliest` (every prediction stored, or each
//! particle's earliest only) to pick a hard-mode scheme
//! other than the engine's default for the density (`HardScheme`).
//! `--sort-by-cell` renumbers the particles in cell order before the build
//! (memory-locality experiment, `notes/event_speed.md`).
//! `--hybrid` instead measures hybrid mode (n_sub = 50) against hard mode on
//! the same scene (`--densities`, default 0.1; T* = 1e-8 and 1e-4, `--sizes`,
//! one process per (ν, T*)), as cost per particle per mean free time and per
//! contact; `cost / hard` is the ratio of on-CPU times. `--modes
//! hard,resolved,exact,stepped` picks the rows: hard mode, the hybrid with
//! isolated pairs in sub-steps, with `engine.binary = "exact"`, and with
//! `engine.binary = "stepped"`. `--interleave K`
//! runs the chosen modes side by side in one process instead, alternating
//! K rounds of 8/K t_f each, and reports each mode's cost over the first
//! mode's (the machine's speed drifts between runs; alternation cancels it).
//!
//! Speed is measured and reported, never asserted.

use std::process::Command;
use std::time::Instant;

use softgran::derived::Derived;
use softgran::engine::{ContactModel, EventEngine, HardScheme};
use softgran::event::{Calendar, LazyHeap, ParticleMinima};
use softgran::scene::{Binary, Scene};
use softgran::system::System;

#[global_allocator]
static ALLOCATOR: softgran::alloc_stats::CountingAllocator =
    softgran::alloc_stats::CountingAllocator;

/// Published collisions/s, Smallenburg (2022), best of three variants.
fn published(n: usize, nu: f64) -> Option<f64> {
    let table = [
        (32_000, 0.1, 6.5e5),
        (32_000, 0.3, 5.3e5),
        (32_000, 0.45, 7.9e5),
        (97_556, 0.1, 3.5e5),
        (97_556, 0.3, 4.3e5),
        (97_556, 0.45, 6.9e5),
    ];
    table
        .iter()
        .find(|(m, v, _)| *m == n && (v - nu).abs() < 1e-9)
        .map(|t| t.2)
}

/// A `kB` field of `/proc/self/status` [bytes].
fn status_bytes(field: &str) -> u64 {
    let text = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    text.lines()
        .find_map(|l| l.strip_prefix(field))
        .and_then(|rest| {
            rest.trim()
                .trim_end_matches("kB")
                .trim()
                .parse::<u64>()
                .ok()
        })
        .map_or(0, |kb| kb * 1024)
}

/// Resets `VmHWM` to the current RSS (Linux ≥ 4.0); false if refused.
fn reset_peak_rss() -> bool {
    std::fs::write("/proc/self/clear_refs", "5").is_ok()
}

/// Nanoseconds this thread has spent on a CPU.
fn on_cpu_ns() -> u64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse().ok())
        .unwrap_or(0)
}

fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_default()
}

fn scene(n: usize, nu: f64, mode: &str, t_star: f64) -> (Scene, Derived, System) {
    let placement = if nu > 0.36 { "lattice" } else { "random" };
    let text = format!(
        "version = 1\n[box]\nn_particles = {n}\nvolume_fraction = {nu}\n[initial]\nplacement = \"{placement}\"\ntemperature_star = {t_star:e}\nseed = 11\n[engine]\nmode = \"{mode}\""
    );
    let scene = Scene::from_toml_str(&text, "bench.toml", &[]).expect("scene");
    let derived = Derived::new(&scene);
    let system = softgran::init::initial_state(&scene, &derived, "bench.toml").expect("state");
    (scene, derived, system)
}

/// Runs `collisions` pair touches in chunks, dropping the contact records
/// (an observer would take them), and returns (wall s, on-CPU s).
fn timed_collisions<C: Calendar>(engine: &mut EventEngine<C>, collisions: u64) -> (f64, f64) {
    let cpu0 = on_cpu_ns();
    let start = Instant::now();
    run_collisions(engine, collisions);
    let wall = start.elapsed().as_secs_f64();
    (wall, (on_cpu_ns() - cpu0) as f64 * 1e-9)
}

/// Runs `collisions` pair collisions in chunks of 50 000, dropping the
/// contact records after each, as an observer would (so that they never set
/// the memory peak).
fn run_collisions<C: Calendar>(engine: &mut EventEngine<C>, collisions: u64) {
    const CHUNK: u64 = 50_000;
    let mut left = collisions;
    while left > 0 {
        let k = left.min(CHUNK);
        engine.run_pair_touches(k).expect("run");
        drop(engine.take_records());
        left -= k;
    }
}

/// One calendar on one scene: prints a row, returns collisions/s.
fn hard_row<C: Calendar>(name: &str, system: &System, nu: f64, melt: u64, measure: u64) -> f64 {
    let n = system.len();
    let heap_before = softgran::alloc_stats::start_peak_window();
    let reset = reset_peak_rss();
    let rss_before = status_bytes("VmRSS:");
    let build = Instant::now();
    let mut engine: EventEngine<C> =
        EventEngine::with_scheme(system.clone(), ContactModel::Hard, scheme(nu)).expect("engine");
    let build_s = build.elapsed().as_secs_f64();
    run_collisions(&mut engine, melt * n as u64 / 2);
    let s0 = engine.statistics().clone();
    let stale0 = engine.stale_dropped();
    let (wall, cpu) = timed_collisions(&mut engine, measure * n as u64 / 2);
    let d = engine.statistics().since(&s0);
    let stale = engine.stale_dropped() - stale0;
    let heap_peak = softgran::alloc_stats::peak_since(heap_before);
    let hwm = status_bytes("VmHWM:");
    let hwm_rise = hwm.saturating_sub(rss_before);
    drop(engine);
    let rate = d.pair_touches as f64 / wall;
    let per = |x: u64| x as f64 / wall;
    let target = published(n, nu);
    println!(
        "| {n} | {nu} | {name} | {:.3e} | {:.3e} | {:.3e} | {:.3e} | {:.2} | {:.1} | {:.3} | {:.0} | {} | {:.0} | {:.2} | {:.2} | {} |",
        rate,
        per(d.events() + d.rejected),
        per(d.cell_crossings + d.shell_exits),
        per(d.rejected),
        (d.cell_crossings + d.shell_exits) as f64 / d.pair_touches as f64,
        d.predictions as f64 / d.pair_touches as f64,
        stale as f64 / d.predictions as f64,
        heap_peak as f64 / n as f64,
        if reset {
            format!("{:.0}", hwm_rise as f64 / n as f64)
        } else {
            "n/a".into()
        },
        hwm as f64 / 1048576.0,
        cpu / wall,
        build_s,
        target.map_or("–".into(), |t| format!("{:.2}", rate / t)),
    );
    rate
}

/// Renumbers the particles in the order of σ-wide cells (x-major), so that
/// particles close in space are close in memory (a locality experiment
/// made outside the engine; ids carry no meaning in these scenes).
fn sort_by_cell(system: &mut System) {
    let sigma = 2.0 * system.constants.radius;
    let l = system.boundaries.lengths;
    let cells: [u64; 3] = std::array::from_fn(|a| ((l[a] / sigma).floor() as u64).max(1));
    let key = |p: &softgran::Vec3| {
        let c: [u64; 3] = std::array::from_fn(|a| {
            ((p[a].rem_euclid(l[a]) / l[a] * cells[a] as f64) as u64).min(cells[a] - 1)
        });
        (c[0] * cells[1] + c[1]) * cells[2] + c[2]
    };
    let mut order: Vec<usize> = (0..system.len()).collect();
    order.sort_by_key(|&i| key(&system.positions[i]));
    system.positions = order.iter().map(|&i| system.positions[i]).collect();
    system.velocities = order.iter().map(|&i| system.velocities[i]).collect();
}

fn run_scene(n: usize, nu: f64, melt: u64, measure: u64, calendars: &[String], sort: bool) {
    let (_, _, mut system) = scene(n, nu, "hard", 1e-4);
    if sort {
        sort_by_cell(&mut system);
    }
    eprintln!("# N = {n}, nu = {nu}: load average {}", load_average());
    let mut rates = Vec::new();
    for c in calendars {
        let rate = match c.as_str() {
            "lazy" => hard_row::<LazyHeap>("LazyHeap", &system, nu, melt, measure),
            "minima" => hard_row::<ParticleMinima>("ParticleMinima", &system, nu, melt, measure),
            other => unreachable!("calendar {other} refused at parsing"),
        };
        rates.push((c.clone(), rate));
    }
    if let [(a, ra), (b, rb)] = rates.as_slice() {
        eprintln!("# N = {n}, nu = {nu}: {a}/{b} speed ratio {:.2}", ra / rb);
    }
}

/// Hybrid (n_sub = 50) and hard mode on one scene, advanced by `span` mean
/// free times each after `warm` untimed ones.
/// The modes of the hybrid table: (name, model, isolated pairs).
fn hybrid_modes() -> [(&'static str, ContactModel, Binary); 4] {
    let soft = ContactModel::Hybrid { substeps: 50 };
    [
        ("hard", ContactModel::Hard, Binary::Resolved),
        ("resolved", soft, Binary::Resolved),
        ("exact", soft, Binary::Exact),
        ("stepped", soft, Binary::Stepped),
    ]
}

/// The modes of `modes` on one scene, alternated in `rounds` rounds of
/// `span / rounds` mean free times each (after `warm` t_f), so that every
/// mode sees the same machine state: wall ns per particle per t_f summed
/// over the rounds, and the median over rounds of each mode's cost over
/// the first mode's.
fn run_interleaved(
    n: usize,
    nu: f64,
    t_star: f64,
    warm: f64,
    span: f64,
    modes: &[String],
    rounds: usize,
) {
    let (_, derived, system) = scene(n, nu, "hybrid", t_star);
    let t_f = derived.mean_free_time;
    let all = hybrid_modes();
    let mut engines: Vec<(&str, EventEngine)> = Vec::new();
    for (key, model, binary) in all {
        if modes.iter().any(|m| m == key) {
            let mut e: EventEngine =
                EventEngine::with_scheme(system.clone(), model, scheme(nu)).expect("engine");
            e.set_binary(binary).expect("hybrid engine");
            e.run_until(e.time() + warm * t_f).expect("warm");
            drop(e.take_records());
            engines.push((key, e));
        }
    }
    let chunk = span / rounds.max(1) as f64;
    // Wall time per chunk (the scheduler's on-CPU counter ticks too
    // coarsely for chunks of milliseconds); the on-CPU fraction of the
    // whole is printed to show the wall time was not shared.
    let mut costs = vec![Vec::new(); engines.len()];
    let (cpu0, wall0) = (on_cpu_ns(), Instant::now());
    for _ in 0..rounds.max(1) {
        for (k, (_, e)) in engines.iter_mut().enumerate() {
            let start = Instant::now();
            e.run_until(e.time() + chunk * t_f).expect("run");
            drop(e.take_records());
            costs[k].push(start.elapsed().as_secs_f64() * 1e9 / (n as f64 * chunk));
        }
    }
    let on_cpu = (on_cpu_ns() - cpu0) as f64 * 1e-9 / wall0.elapsed().as_secs_f64();
    let total = |c: &[f64]| c.iter().sum::<f64>() / c.len() as f64;
    for (k, (key, _)) in engines.iter().enumerate() {
        let mut ratios: Vec<f64> = costs[k].iter().zip(&costs[0]).map(|(a, b)| a / b).collect();
        ratios.sort_by(f64::total_cmp);
        println!(
            "| {n} | {nu} | {t_star:e} | {key} | {rounds} | {:.1} | {:.3} | {:.3} ({:.3}–{:.3}) | {on_cpu:.2} |",
            total(&costs[k]),
            total(&costs[k]) / total(&costs[0]),
            ratios[ratios.len() / 2],
            ratios[0],
            ratios[ratios.len() - 1],
        );
    }
}

fn run_hybrid(n: usize, nu: f64, t_star: f64, warm: f64, span: f64, modes: &[String]) {
    let (_, derived, system) = scene(n, nu, "hybrid", t_star);
    let t_f = derived.mean_free_time;
    eprintln!(
        "# hybrid N = {n}, nu = {nu}, T* = {t_star:e}: t_c/t_f = {:.3e}, load average {}",
        derived.tc_over_tf,
        load_average()
    );
    let mut hard_cost = f64::NAN;
    let all = hybrid_modes();
    for (key, model, binary) in all {
        if !modes.iter().any(|m| m == key) {
            continue;
        }
        let exact = binary != Binary::Resolved;
        let mut engine: EventEngine =
            EventEngine::with_scheme(system.clone(), model, scheme(nu)).expect("engine");
        engine.set_binary(binary).expect("hybrid engine");
        if model != ContactModel::Hard {
            eprintln!(
                "# {key}: drift margin {:.4} x 2R",
                engine.drift_margin() / (2.0 * system.constants.radius)
            );
        }
        engine.run_until(engine.time() + warm * t_f).expect("warm");
        drop(engine.take_records());
        let s0 = engine.statistics().clone();
        let t0 = engine.time();
        let cpu0 = on_cpu_ns();
        let start = Instant::now();
        let steps = (span * 4.0).ceil().max(1.0) as usize;
        for k in 1..=steps {
            engine
                .run_until(t0 + span * t_f * k as f64 / steps as f64)
                .expect("run");
            drop(engine.take_records());
        }
        let wall = start.elapsed().as_secs_f64();
        let cpu = (on_cpu_ns() - cpu0) as f64 * 1e-9;
        let d = engine.statistics().since(&s0);
        let per_particle_tf = wall / (n as f64 * span);
        let name = match model {
            ContactModel::Hard => "hard".to_string(),
            ContactModel::Hybrid { .. } if exact => {
                format!("hybrid n_sub=50, binary {}", binary.name())
            }
            ContactModel::Hybrid { .. } => "hybrid n_sub=50".to_string(),
        };
        if model == ContactModel::Hard {
            hard_cost = cpu;
        } else {
            eprintln!(
                "# {key}: {}: {} sub-steps, {} of them quiet; {} failed quiet tries; {} pair checks, {} skipped by near-miss tables",
                name,
                d.substeps,
                d.quiet_steps,
                d.quiet_failed,
                d.pair_checks,
                d.pair_checks_skipped
            );
        }
        if exact {
            let per = |x: u64| x as f64 / d.pair_touches as f64 * 100.0;
            eprintln!(
                "# {key}: per 100 touches not exact: cluster {:.2}, margin {:.2}, crowded {:.2}, window {:.2}, wall {:.2}, path {:.2}, orbit {:.2}; demoted {:.2}; exact beside a cluster {:.2}",
                per(d.exact_refused_cluster),
                per(d.exact_refused_margin),
                per(d.exact_refused_crowded),
                per(d.exact_refused_window),
                per(d.exact_refused_wall),
                per(d.exact_refused_path),
                per(d.exact_refused_orbit),
                per(d.exact_demoted),
                per(d.exact_beside_cluster),
            );
        }
        println!(
            "| {n} | {nu} | {t_star:e} | {name} | {:.1} | {:.1} | {:.3} | {:.2} | {:.1} | {:.2} | {:.1} | {:.1} | {:.1} | {} | {:.2} | {:.2} |",
            per_particle_tf * 1e9,
            cpu / (n as f64 * span) * 1e9,
            wall / d.pair_touches as f64 * 1e6,
            2.0 * d.pair_touches as f64 / (n as f64 * span),
            d.substeps as f64 / d.pair_touches as f64,
            d.predictions as f64 / d.pair_touches as f64,
            d.clusters_formed as f64 / d.pair_touches as f64 * 100.0,
            d.quiet_clusters as f64 / d.pair_touches as f64 * 100.0,
            d.exact_contacts as f64 / d.pair_touches as f64 * 100.0,
            d.largest_cluster,
            cpu / hard_cost,
            cpu / wall,
        );
    }
}

/// Command line (`--help` lists it).
#[derive(clap::Parser, Debug)]
#[command(
    about = "Event-engine speed and memory: hard mode against Smallenburg (2022), or hybrid against hard"
)]
struct Args {
    /// Particle numbers, comma-separated.
    #[arg(long, value_delimiter = ',', default_values_t = [32_000usize, 97_556])]
    sizes: Vec<usize>,
    /// Volume fractions, comma-separated (default 0.1,0.3,0.45; hybrid 0.1).
    #[arg(long, value_delimiter = ',')]
    densities: Vec<f64>,
    /// Reduced temperatures of the hybrid table, comma-separated.
    #[arg(long = "t-stars", value_delimiter = ',', default_values_t = [1e-8, 1e-4])]
    t_stars: Vec<f64>,
    /// Collisions per particle before the timing (untimed).
    #[arg(long, default_value_t = 10)]
    melt: u64,
    /// Collisions per particle timed.
    #[arg(long, default_value_t = 6)]
    measure: u64,
    /// Calendar designs: lazy, minima.
    #[arg(long, value_delimiter = ',', default_values_t = ["lazy".to_string(), "minima".to_string()])]
    calendars: Vec<String>,
    /// Hard-mode neighbour-shell thickness [2R]; 0 = the 27-cell block
    /// (default: the engine's choice for the density).
    #[arg(long)]
    skin: Option<f64>,
    /// Hard-mode event storage: every prediction, or only each particle's
    /// earliest (default: the engine's choice for the density).
    #[arg(long, value_enum)]
    storage: Option<Storage>,
    /// Internal: run one scene in this process.
    #[arg(long, hide = true)]
    child: bool,
    /// Measure hybrid (n_sub = 50) against hard mode instead.
    #[arg(long)]
    hybrid: bool,
    /// Modes of the hybrid table: hard, resolved (isolated pairs in
    /// sub-steps), exact (`engine.binary = "exact"`).
    #[arg(long, value_delimiter = ',', default_values_t = ["hard".to_string(), "resolved".to_string(), "exact".to_string()])]
    modes: Vec<String>,
    /// With `--hybrid`: alternate the modes in this many rounds inside one
    /// process (same machine state for all) instead of running them one
    /// after the other; 0 = off.
    #[arg(long, default_value_t = 0)]
    interleave: usize,
    /// Renumber the particles in cell order before the build.
    #[arg(long)]
    sort_by_cell: bool,
}

/// `--storage` values.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq)]
enum Storage {
    /// Every prediction stored.
    All,
    /// Only each particle's earliest event.
    Earliest,
}

/// The hard-mode choices asked for on the command line (skin, storage).
static SCHEME: std::sync::OnceLock<(Option<f64>, Option<Storage>)> = std::sync::OnceLock::new();

/// The scheme for a hard engine at `nu`.
fn scheme(nu: f64) -> HardScheme {
    let mut s = HardScheme::for_density(nu);
    if let Some((skin, storage)) = SCHEME.get() {
        if let Some(skin) = skin {
            s.shell_skin = (*skin > 0.0).then_some(*skin);
        }
        if let Some(storage) = storage {
            s.earliest_only = *storage == Storage::Earliest;
        }
    }
    s
}

fn main() {
    use clap::Parser;
    let args = Args::parse();
    let Args {
        sizes,
        mut densities,
        t_stars,
        melt,
        measure,
        calendars,
        skin,
        storage,
        child,
        hybrid,
        modes,
        interleave,
        sort_by_cell: sort,
    } = args;
    if sizes.is_empty() || t_stars.is_empty() || calendars.is_empty() {
        eprintln!("error: --sizes, --t-stars and --calendars need at least one value");
        std::process::exit(2);
    }
    if let Some(c) = calendars
        .iter()
        .find(|c| !matches!(c.as_str(), "lazy" | "minima"))
    {
        eprintln!("error: --calendars: unknown design {c:?} (lazy, minima)");
        std::process::exit(2);
    }
    SCHEME.set((skin, storage)).expect("set once");
    let mut scheme_args: Vec<String> = Vec::new();
    if let Some(skin) = skin {
        scheme_args.extend(["--skin".to_string(), skin.to_string()]);
    }
    if let Some(storage) = storage {
        let value = match storage {
            Storage::All => "all",
            Storage::Earliest => "earliest",
        };
        scheme_args.extend(["--storage".to_string(), value.to_string()]);
    }
    if densities.is_empty() {
        densities = if hybrid {
            vec![0.1]
        } else {
            vec![0.1, 0.3, 0.45]
        };
    }
    if child {
        if hybrid && interleave > 0 {
            run_interleaved(
                sizes[0],
                densities[0],
                t_stars[0],
                2.0,
                8.0,
                &modes,
                interleave,
            );
        } else if hybrid {
            run_hybrid(sizes[0], densities[0], t_stars[0], 2.0, 4.0, &modes);
        } else {
            run_scene(sizes[0], densities[0], melt, measure, &calendars, sort);
        }
        return;
    }
    let exe = std::env::current_exe().expect("current exe");
    let spawn = |extra: Vec<String>| {
        let status = Command::new(&exe)
            .args(extra)
            .args(&scheme_args)
            .status()
            .expect("child process");
        assert!(status.success(), "child failed: {status}");
    };
    if hybrid {
        if interleave > 0 {
            println!(
                "| N | ν | T* | mode | rounds | ns per particle per t_f | / first mode (sums) | / first mode, median of rounds (min–max) | on-CPU |"
            );
            println!("|---|---|---|---|---|---|---|---|---|");
        } else {
            println!(
                "| N | ν | T* | mode | ns per particle per t_f | on-CPU ns per particle per t_f | µs per contact | contacts per particle per t_f | sub-steps per contact | predictions per contact | clusters per 100 contacts | quiet per 100 contacts | exact per 100 contacts | largest cluster | cost / hard | on-CPU |"
            );
            println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
        }
        for &n in &sizes {
            for &nu in &densities {
                for &t in &t_stars {
                    let mut args: Vec<String> = vec![
                        "--child".into(),
                        "--hybrid".into(),
                        "--sizes".into(),
                        n.to_string(),
                        "--densities".into(),
                        nu.to_string(),
                        "--t-stars".into(),
                        format!("{t:e}"),
                        "--modes".into(),
                        modes.join(","),
                    ];
                    if interleave > 0 {
                        args.extend(["--interleave".into(), interleave.to_string()]);
                    }
                    spawn(args);
                }
            }
        }
        return;
    }
    println!(
        "| N | ν | calendar | collisions/s | events/s (all popped current) | cell crossings + shell exits /s | rejected/s | crossings + exits per collision | predictions per collision | stale / prediction | heap B/N | HWM B/N | HWM MB | on-CPU | build s | / published |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for &n in &sizes {
        for &nu in &densities {
            let mut extra = Vec::new();
            if sort {
                extra.push("--sort-by-cell".to_string());
            }
            spawn(
                vec![
                    "--child".into(),
                    "--sizes".into(),
                    n.to_string(),
                    "--densities".into(),
                    nu.to_string(),
                    "--melt".into(),
                    melt.to_string(),
                    "--measure".into(),
                    measure.to_string(),
                    "--calendars".into(),
                    calendars.join(","),
                ]
                .into_iter()
                .chain(extra)
                .collect(),
            );
        }
    }
}

//! Speed of the event-driven engine, one core.
//!
//! * `hard/nu=…/<calendar>`: hard-mode collisions per second at N = 32 000,
//!   ν = 0.1, 0.3 (random placement) and 0.45 (FCC lattice), after an untimed
//!   melt of 10 collisions per particle; one iteration is 200 000 collisions,
//!   so criterion's `elem/s` is collisions/s. Both calendar designs
//!   (`LazyHeap`, `ParticleMinima`) on the same initial state, one after the
//!   other in the same process.
//! * `hybrid/T*=…/<mode>`: ν = 0.1, N = 32 000, hybrid mode (n_sub = 50)
//!   against hard mode on the same scene and initial state; one iteration
//!   advances a quarter of a mean free time t_f (`Derived::mean_free_time`;
//!   two t_f for hard mode, whose iterations are otherwise too short),
//!   and the throughput is counted in particle·t_f, so `elem/s` is the
//!   inverse of the cost per particle per mean free time. The cost per
//!   contact and the hybrid/hard ratio are printed at the end. The hybrid
//!   runs three times: isolated pairs resolved (`hybrid_nsub50`), taken by
//!   their exact outcome (`hybrid_exact`, `engine.binary = "exact"`), and
//!   stepped ahead at the touch (`hybrid_stepped`, `engine.binary =
//!   "stepped"`).
//!
//! Seeded scenes (seed 11), flat sampling, 10 samples: the whole bench takes
//! a few minutes. Run:
//! `CARGO_TARGET_DIR=/work/target-bench cargo bench --bench event`
//! (results and their discussion: `notes/event_speed.md`).

use std::time::{Duration, Instant};

use criterion::{Criterion, SamplingMode, Throughput};
use softgran::derived::Derived;
use softgran::engine::{ContactModel, EventEngine};
use softgran::event::{Calendar, LazyHeap, ParticleMinima};
use softgran::scene::{Binary, Scene};
use softgran::system::System;

const PARTICLES: usize = 32_000;
/// Collisions per timed iteration.
const CHUNK: u64 = 200_000;
/// Untimed collisions per particle before measuring.
const MELT: u64 = 10;
/// Mean free times per timed iteration of the hybrid comparison, hybrid
/// and hard mode.
const HYBRID_SPAN: f64 = 0.25;
const HARD_SPAN: f64 = 2.0;

/// Nanoseconds this thread has spent on a CPU (`/proc/thread-self/schedstat`;
/// updated by the kernel at least every scheduler tick). The machine is
/// shared, so the summaries give on-CPU rates beside criterion's wall-clock
/// ones.
fn on_cpu_ns() -> u64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse().ok())
        .unwrap_or(0)
}

/// Wall and on-CPU time and pair touches accumulated over every timed
/// iteration of one case.
#[derive(Default)]
struct Tally {
    seconds: f64,
    cpu_seconds: f64,
    contacts: u64,
    particle_free_times: f64,
}

impl Tally {
    fn rate(&self) -> f64 {
        self.contacts as f64 / self.seconds
    }

    fn cpu_rate(&self) -> f64 {
        self.contacts as f64 / self.cpu_seconds
    }
}

/// A seeded scene: its derived constants and its initial state.
fn scene(nu: f64, mode: &str, t_star: f64) -> (Derived, System) {
    let placement = if nu > 0.36 { "lattice" } else { "random" };
    let text = format!(
        "version = 1\n[box]\nn_particles = {PARTICLES}\nvolume_fraction = {nu}\n[initial]\nplacement = \"{placement}\"\ntemperature_star = {t_star:e}\nseed = 11\n[engine]\nmode = \"{mode}\""
    );
    let scene = Scene::from_toml_str(&text, "bench.toml", &[]).expect("scene");
    let derived = Derived::new(&scene);
    let system = softgran::init::initial_state(&scene, &derived, "bench.toml").expect("state");
    (derived, system)
}

fn hard_case<C: Calendar>(c: &mut Criterion, nu: f64, name: &str, system: &System) -> Tally {
    let mut engine: EventEngine<C> =
        EventEngine::new(system.clone(), ContactModel::Hard).expect("engine");
    engine
        .run_pair_touches(MELT * PARTICLES as u64 / 2)
        .expect("melt");
    drop(engine.take_records());
    let mut group = c.benchmark_group(format!("hard/nu={nu}"));
    group
        .sample_size(10)
        .sampling_mode(SamplingMode::Flat)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(5))
        .throughput(Throughput::Elements(CHUNK));
    let mut tally = Tally::default();
    group.bench_function(name, |b| {
        b.iter_custom(|iters| {
            let cpu = on_cpu_ns();
            let start = Instant::now();
            for _ in 0..iters {
                engine.run_pair_touches(CHUNK).expect("run");
                // An observer would take the records; they are not timed
                // apart, dropping them is part of the engine's cost.
                drop(engine.take_records());
            }
            let elapsed = start.elapsed();
            tally.seconds += elapsed.as_secs_f64();
            tally.cpu_seconds += (on_cpu_ns() - cpu) as f64 * 1e-9;
            tally.contacts += CHUNK * iters;
            elapsed
        })
    });
    group.finish();
    tally
}

fn hard(c: &mut Criterion) -> Vec<String> {
    let mut lines = Vec::new();
    for nu in [0.1, 0.3, 0.45] {
        let (_, system) = scene(nu, "hard", 1e-4);
        let lazy = hard_case::<LazyHeap>(c, nu, "LazyHeap", &system);
        let minima = hard_case::<ParticleMinima>(c, nu, "ParticleMinima", &system);
        lines.push(format!(
            "nu = {nu}: LazyHeap {:.3e} collisions/s wall, {:.3e} on-CPU (on-CPU {:.2}); \
             ParticleMinima {:.3e} wall, {:.3e} on-CPU (on-CPU {:.2}); \
             LazyHeap / ParticleMinima = {:.2} wall, {:.2} on-CPU",
            lazy.rate(),
            lazy.cpu_rate(),
            lazy.cpu_seconds / lazy.seconds,
            minima.rate(),
            minima.cpu_rate(),
            minima.cpu_seconds / minima.seconds,
            lazy.rate() / minima.rate(),
            lazy.cpu_rate() / minima.cpu_rate(),
        ));
    }
    lines
}

fn hybrid_case(
    c: &mut Criterion,
    t_star: f64,
    model: ContactModel,
    binary: Binary,
    tally: &mut Tally,
) {
    let (derived, system) = scene(0.1, "hybrid", t_star);
    let t_f = derived.mean_free_time;
    let mut engine: EventEngine = EventEngine::new(system, model).expect("engine");
    engine.set_binary(binary).expect("engine");
    let span = match model {
        ContactModel::Hard => HARD_SPAN,
        ContactModel::Hybrid { .. } => HYBRID_SPAN,
    };
    engine.run_until(engine.time() + t_f).expect("warm-up");
    drop(engine.take_records());
    let name = match model {
        ContactModel::Hard => "hard",
        ContactModel::Hybrid { .. } => match binary {
            Binary::Resolved => "hybrid_nsub50",
            Binary::Exact => "hybrid_exact",
            Binary::Stepped => "hybrid_stepped",
        },
    };
    let mut group = c.benchmark_group(format!("hybrid/T*={t_star:e}"));
    group
        .sample_size(10)
        .sampling_mode(SamplingMode::Flat)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3))
        .throughput(Throughput::Elements(
            (PARTICLES as f64 * span).round() as u64
        ));
    group.bench_function(name, |b| {
        b.iter_custom(|iters| {
            let touches = engine.statistics().pair_touches;
            let cpu = on_cpu_ns();
            let start = Instant::now();
            for _ in 0..iters {
                engine.run_until(engine.time() + span * t_f).expect("run");
                drop(engine.take_records());
            }
            let elapsed = start.elapsed();
            tally.seconds += elapsed.as_secs_f64();
            tally.cpu_seconds += (on_cpu_ns() - cpu) as f64 * 1e-9;
            tally.contacts += engine.statistics().pair_touches - touches;
            tally.particle_free_times += PARTICLES as f64 * span * iters as f64;
            elapsed
        })
    });
    group.finish();
}

fn hybrid(c: &mut Criterion) -> Vec<String> {
    let mut lines = Vec::new();
    for t_star in [1e-8, 1e-4] {
        let mut hard = Tally::default();
        let mut soft = Tally::default();
        let mut exact = Tally::default();
        let mut stepped = Tally::default();
        let soft_model = ContactModel::Hybrid { substeps: 50 };
        hybrid_case(c, t_star, ContactModel::Hard, Binary::Resolved, &mut hard);
        hybrid_case(c, t_star, soft_model, Binary::Resolved, &mut soft);
        hybrid_case(c, t_star, soft_model, Binary::Exact, &mut exact);
        hybrid_case(c, t_star, soft_model, Binary::Stepped, &mut stepped);
        let per_tf = |t: &Tally| t.cpu_seconds / t.particle_free_times * 1e9;
        let per_contact = |t: &Tally| t.cpu_seconds / t.contacts as f64 * 1e6;
        lines.push(format!(
            "nu = 0.1, T* = {t_star:e} (on-CPU time): hard {:.0} ns per particle per t_f, \
             {:.2} µs per collision; hybrid {:.0} ns per particle per t_f, {:.1} µs per \
             contact; hybrid / hard = {:.1} (per t_f), {:.1} (per contact); on-CPU {:.2}, {:.2}",
            per_tf(&hard),
            per_contact(&hard),
            per_tf(&soft),
            per_contact(&soft),
            per_tf(&soft) / per_tf(&hard),
            per_contact(&soft) / per_contact(&hard),
            hard.cpu_seconds / hard.seconds,
            soft.cpu_seconds / soft.seconds,
        ));
        for (name, t) in [("exact", &exact), ("stepped", &stepped)] {
            lines.push(format!(
                "nu = 0.1, T* = {t_star:e}, engine.binary = \"{name}\": {:.0} ns per particle per t_f, \
                 {:.2} µs per contact; {name} / hard = {:.2} (per t_f); on-CPU {:.2}",
                per_tf(t),
                per_contact(t),
                per_tf(t) / per_tf(&hard),
                t.cpu_seconds / t.seconds,
            ));
        }
    }
    lines
}

fn main() {
    let mut c = Criterion::default().configure_from_args();
    let mut lines = hard(&mut c);
    lines.extend(hybrid(&mut c));
    c.final_summary();
    println!("\nSummary (collisions counted over every timed iteration):");
    for line in lines {
        println!("{line}");
    }
}

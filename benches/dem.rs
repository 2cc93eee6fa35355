//! DEM throughput in particle-steps per second: N = 32 000, ν = 0.1 and 0.3,
//! T* = 1e-4, dt = t_c(v_c)/50 (the scene defaults), seeded. Groups:
//! `threads` (1 and 2 workers, default knobs), `skin` (Verlet skin in
//! diameters, 0 = cell-grid search at every step; 1 thread) and `sort`
//! (particles sorted by cell at each list rebuild or never; 1 thread).
//! Each engine is warmed up for 300 steps (contacts in steady state) first.
//!
//! `CARGO_TARGET_DIR=/work/target-dem2 cargo bench --bench dem`
//!
//! For A/B runs of two builds on a shared machine, `DEM_QUICK=5,200` runs
//! the bench binary as a plain timing loop instead (see [`quick`]): wall and
//! on-CPU rates, CPU/wall, and a hash of the final state (equal hashes =
//! bit-identical runs).

use criterion::{Criterion, Throughput, criterion_group};
use softgran::derived::Derived;
use softgran::engine::dem::{Dem, DemConfig};
use softgran::scene::Scene;

const N: usize = 32_000;
const STEPS_PER_ITER: u64 = 10;

fn engine(nu: f64, threads: usize, skin_diameters: f64, sort_every: u32) -> (Dem, usize) {
    let text = format!(
        "version = 1\n[box]\nn_particles = {N}\nvolume_fraction = {nu}\n\
         [initial]\ntemperature_star = 1e-4\nseed = 1\n[engine]\nmode = \"dem\"\n"
    );
    let scene = Scene::from_toml_str(&text, "bench.toml", &[]).expect("bench scene");
    let derived = Derived::new(&scene);
    let system = softgran::init::initial_state(&scene, &derived, "bench.toml").expect("placement");
    let mut config = DemConfig::new(derived.dem_dt, derived.constants.radius);
    config.threads = Some(threads);
    config.skin = skin_diameters * 2.0 * derived.constants.radius;
    config.sort_every = sort_every;
    let mut dem = Dem::new(system, config).expect("engine");
    dem.run_steps(300).expect("warm-up");
    (dem, N)
}

fn bench_threads(c: &mut Criterion) {
    let mut group = c.benchmark_group("dem/threads");
    group.sample_size(10);
    group.warm_up_time(std::time::Duration::from_secs(1));
    group.measurement_time(std::time::Duration::from_secs(3));
    group.throughput(Throughput::Elements(N as u64 * STEPS_PER_ITER));
    for nu in [0.1, 0.3] {
        for threads in [1, 2] {
            let (mut dem, _) = engine(nu, threads, 0.25, 1);
            group.bench_function(format!("nu{nu}/threads{threads}"), |b| {
                b.iter(|| dem.run_steps(STEPS_PER_ITER).expect("step"))
            });
        }
    }
    group.finish();
}

fn bench_skin(c: &mut Criterion) {
    let mut group = c.benchmark_group("dem/skin");
    group.sample_size(10);
    group.warm_up_time(std::time::Duration::from_secs(1));
    group.measurement_time(std::time::Duration::from_secs(2));
    group.throughput(Throughput::Elements(N as u64 * STEPS_PER_ITER));
    for nu in [0.1, 0.3] {
        for skin in [0.0, 0.1, 0.15, 0.2, 0.3, 0.5] {
            let (mut dem, _) = engine(nu, 1, skin, 1);
            group.bench_function(format!("nu{nu}/skin{skin}"), |b| {
                b.iter(|| dem.run_steps(STEPS_PER_ITER).expect("step"))
            });
        }
    }
    group.finish();
}

fn bench_sort(c: &mut Criterion) {
    let mut group = c.benchmark_group("dem/sort");
    group.sample_size(10);
    group.warm_up_time(std::time::Duration::from_secs(1));
    group.measurement_time(std::time::Duration::from_secs(2));
    group.throughput(Throughput::Elements(N as u64 * STEPS_PER_ITER));
    for nu in [0.1, 0.3] {
        for sort_every in [0, 1] {
            let (mut dem, _) = engine(nu, 1, 0.25, sort_every);
            group.bench_function(format!("nu{nu}/sort_every{sort_every}"), |b| {
                b.iter(|| dem.run_steps(STEPS_PER_ITER).expect("step"))
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench_threads, bench_skin, bench_sort);

/// On-CPU time [s] of every thread of this process so far
/// (`/proc/self/task/*/schedstat`, first field in ns; 0 where unavailable).
fn on_cpu_seconds() -> f64 {
    let Ok(tasks) = std::fs::read_dir("/proc/self/task") else {
        return 0.0;
    };
    tasks
        .filter_map(|t| std::fs::read_to_string(t.ok()?.path().join("schedstat")).ok())
        .filter_map(|s| s.split_whitespace().next()?.parse::<f64>().ok())
        .sum::<f64>()
        * 1e-9
}

/// `DEM_QUICK=reps[,steps]`: a plain timing loop instead of criterion, for
/// A/B runs of two builds: for each (ν, threads), `reps` blocks of `steps`
/// steps (default 5 × 200) after the warm-up; prints the median wall rate
/// and the rate per on-CPU second of the whole process (all threads).
/// `DEM_THREADS=1,2`, `DEM_SKIN=0.25` (diameters) and `DEM_SORT=1`
/// (`sort_every`) choose the engines.
fn quick(spec: &str) {
    let mut parts = spec
        .split(',')
        .map(|p| p.trim().parse::<u64>().expect("DEM_QUICK=reps[,steps]"));
    let reps = parts.next().unwrap_or(5).max(1);
    let steps = parts.next().unwrap_or(200).max(1);
    let threads: Vec<usize> = std::env::var("DEM_THREADS")
        .map(|t| {
            t.split(',')
                .map(|x| x.trim().parse().expect("DEM_THREADS"))
                .collect()
        })
        .unwrap_or_else(|_| vec![1, 2]);
    let skins: Vec<f64> = std::env::var("DEM_SKIN")
        .map(|t| {
            t.split(',')
                .map(|x| x.trim().parse().expect("DEM_SKIN"))
                .collect()
        })
        .unwrap_or_else(|_| vec![0.25]);
    let sort_every: u32 = std::env::var("DEM_SORT").map_or(1, |s| s.parse().expect("DEM_SORT"));
    for nu in [0.1, 0.3] {
        for (&t, &skin) in threads
            .iter()
            .flat_map(|t| skins.iter().map(move |s| (t, s)))
        {
            let (mut dem, n) = engine(nu, t, skin, sort_every);
            let mut wall = Vec::new();
            let mut cpu = Vec::new();
            for _ in 0..reps {
                let (c0, w0) = (on_cpu_seconds(), std::time::Instant::now());
                dem.run_steps(steps).expect("step");
                let w = w0.elapsed().as_secs_f64();
                let c = on_cpu_seconds() - c0;
                wall.push((n as u64 * steps) as f64 / w);
                cpu.push((n as u64 * steps) as f64 / c);
            }
            let median = |v: &mut Vec<f64>| {
                v.sort_by(f64::total_cmp);
                v[v.len() / 2]
            };
            // FNV-1a of the state's bits: equal across builds iff bit-identical.
            let state = dem.system();
            let hash = state
                .positions
                .iter()
                .chain(&state.velocities)
                .flat_map(|v| [v[0], v[1], v[2]])
                .fold(0xcbf2_9ce4_8422_2325u64, |h, x| {
                    (h ^ x.to_bits()).wrapping_mul(0x0100_0000_01b3)
                });
            println!(
                "nu {nu} threads {t} skin {skin}: {:.3e} particle-steps/s wall, {:.3e} per on-CPU s \
                 (CPU/wall {:.2}), rebuilds {}, state {hash:016x}",
                median(&mut wall),
                median(&mut cpu),
                median(&mut wall) / median(&mut cpu),
                dem.counters().rebuilds
            );
        }
    }
}

fn main() {
    if let Ok(spec) = std::env::var("DEM_QUICK") {
        quick(&spec);
        return;
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}

//! DEM throughput in particle-steps per second: N = 32 000, ν = 0.1 and 0.3,
//! T* = 1e-4, dt = t_c(v_c)/50 (the scene defaults), seeded. Groups:
//! `threads` (1 and 2 workers, default knobs), `skin` (Verlet skin in
//! diameters, 0 = cell-grid search at every step; 1 thread) and `sort`
//! (particles sorted by cell at each list rebuild or never; 1 thread).
//! Each engine is warmed up for 300 steps (contacts in steady state) first.
//!
//! `CARGO_TARGET_DIR=/work/target-dem cargo bench --bench dem`

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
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
criterion_main!(benches);

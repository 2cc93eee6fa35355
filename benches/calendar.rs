//! Cost per event of the two calendar designs under a hard-sphere-like
//! workload: N = 32 000 particles; each event pops the earliest current
//! prediction, invalidates its two particles, and pushes 5–10 new pair
//! predictions for each of them (10–20 per event), at delays drawn from an
//! exponential law of mean 2 t_f (t_f = 1, the mean free time), partners
//! uniform. Seeded (ChaCha8), so every run replays the same workload.
//!
//! The delays come from a pre-drawn table, so the generator costs two
//! `next_u32` per prediction; `workload_only` runs the same draws without a
//! calendar and is subtracted in `notes/event_core.md`.
//!
//! Run: `CARGO_TARGET_DIR=/work/target-event cargo bench --bench calendar`

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rand::{Rng, RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use softgran::event::{Calendar, Event, LazyHeap, ParticleId, ParticleMinima};

const PARTICLES: u32 = 32_000;
const SEED: u64 = 20_240_917;
/// Events run before measuring, so that the stores reach their steady size.
const WARM_UP_EVENTS: usize = 300_000;
const DELAY_TABLE_BITS: u32 = 20;

/// Shared generator: partners and delays [t_f] from one seeded stream.
struct Generator {
    rng: ChaCha8Rng,
    delays: Vec<f64>,
}

impl Generator {
    fn new() -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(SEED);
        let delays = (0..1usize << DELAY_TABLE_BITS)
            .map(|_| -2.0 * (1.0 - rng.random::<f64>()).ln())
            .collect();
        Self { rng, delays }
    }

    #[inline]
    fn prediction_count(&mut self) -> u32 {
        5 + self.rng.next_u32() % 6
    }

    #[inline]
    fn partner(&mut self) -> ParticleId {
        self.rng.next_u32() % PARTICLES
    }

    #[inline]
    fn delay(&mut self) -> f64 {
        self.delays[(self.rng.next_u32() >> (32 - DELAY_TABLE_BITS)) as usize]
    }
}

/// A calendar driven by the workload.
struct Workload<C> {
    calendar: C,
    generator: Generator,
    now: f64,
}

impl<C: Calendar> Workload<C> {
    fn new() -> Self {
        let mut workload = Self {
            calendar: C::with_particles(PARTICLES as usize),
            generator: Generator::new(),
            now: 0.0,
        };
        for particle in 0..PARTICLES {
            workload.predict(particle);
        }
        for _ in 0..WARM_UP_EVENTS {
            workload.step();
        }
        workload
    }

    #[inline]
    fn predict(&mut self, particle: ParticleId) {
        for _ in 0..self.generator.prediction_count() {
            let mut partner = self.generator.partner();
            if partner == particle {
                partner = (partner + 1) % PARTICLES;
            }
            let time = self.now + self.generator.delay();
            let event = Event::pair_touch(
                time,
                particle,
                self.calendar.stamp(particle),
                partner,
                self.calendar.stamp(partner),
            );
            self.calendar.push(event).expect("a valid prediction");
        }
    }

    /// One event: pop, invalidate both particles, re-predict both.
    #[inline]
    fn step(&mut self) {
        let event = self.calendar.pop().expect("the calendar never runs dry");
        self.now = event.time;
        let owner = event.particle.expect("pair events have an owner");
        let (partner, _) = event.kind.partner().expect("pair events have a partner");
        self.calendar.invalidate(owner);
        self.calendar.invalidate(partner);
        self.predict(owner);
        self.predict(partner);
    }
}

/// The same random draws as one event of [`Workload`], with no calendar.
fn workload_only(generator: &mut Generator) {
    for _ in 0..2 {
        for _ in 0..generator.prediction_count() {
            black_box(generator.partner());
            black_box(generator.delay());
        }
    }
}

fn report<C: Calendar>(name: &str, workload: &Workload<C>) {
    eprintln!(
        "{name}: after {WARM_UP_EVENTS} warm-up events, clock {:.3} t_f, {} stored entries \
         ({:.2} per particle), {} stale dropped",
        workload.now,
        workload.calendar.stored(),
        workload.calendar.stored() as f64 / f64::from(PARTICLES),
        workload.calendar.stale_dropped(),
    );
}

fn calendar_per_event(criterion: &mut Criterion) {
    let mut group = criterion.benchmark_group("calendar_per_event");
    group
        .throughput(Throughput::Elements(1))
        .sample_size(30)
        .warm_up_time(Duration::from_secs(2))
        .measurement_time(Duration::from_secs(6));

    let mut lazy_heap = Workload::<LazyHeap>::new();
    report("lazy_heap", &lazy_heap);
    group.bench_function("lazy_heap", |bencher| bencher.iter(|| lazy_heap.step()));

    let mut particle_minima = Workload::<ParticleMinima>::new();
    report("particle_minima", &particle_minima);
    group.bench_function("particle_minima", |bencher| {
        bencher.iter(|| particle_minima.step())
    });

    let mut generator = Generator::new();
    group.bench_function("workload_only", |bencher| {
        bencher.iter(|| workload_only(&mut generator))
    });
    group.finish();
}

criterion_group!(benches, calendar_per_event);
criterion_main!(benches);

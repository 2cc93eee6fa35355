//! Cost of the theory: one equation-of-state point (ζ minimisation plus the
//! envelope z and ψ), a speed of sound and a strong shock.
//!
//! Run: `cargo bench --bench theory`.

use criterion::{Criterion, black_box, criterion_group, criterion_main};
use softgran::theory::eos::{self, Derivative};
use softgran::theory::{shock, sound};

fn bench(c: &mut Criterion) {
    c.bench_function("eos state point nu=0.3 T*=1e-4", |b| {
        b.iter(|| eos::state_point(black_box(0.3), black_box(1e-4), Derivative::Envelope).unwrap())
    });
    c.bench_function("eos state point nu=0.5 T*=1e-2 (paper FD)", |b| {
        b.iter(|| {
            eos::state_point(black_box(0.5), black_box(1e-2), Derivative::PaperForward).unwrap()
        })
    });
    c.bench_function("sound nu=0.3 T*=1e-4", |b| {
        b.iter(|| {
            sound::sound_speed(black_box(0.3), black_box(1e-4), Derivative::Envelope).unwrap()
        })
    });
    c.bench_function("strong shock nu0=0.1 Pi=5.58e-3", |b| {
        b.iter(|| {
            shock::strong_shock(black_box(0.1), black_box(5.58e-3), Derivative::Envelope).unwrap()
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);

//! The lazy heap's time buckets (`event::calendar::lazy_heap`) must not
//! change the pop order: a long hard-sphere-like workload, long enough for
//! the buckets to switch on, to cycle through the ring many times and to
//! re-estimate their width when the event rate changes by 30×, checked pop
//! by pop against a sorted set of events, with exact ties, system events,
//! far-future events and re-basings on the way.

use std::collections::BTreeSet;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use softgran::event::{Calendar, Event, EventKind, LazyHeap, ParticleMinima, Stamp};

/// The reference: every stored event in a sorted set, stale ones skipped at pop.
struct Model {
    events: BTreeSet<Event>,
    counters: Vec<Stamp>,
}

impl Model {
    fn pop(&mut self) -> Option<Event> {
        while let Some(e) = self.events.pop_first() {
            if e.is_current(&self.counters) {
                return Some(e);
            }
        }
        None
    }
}

fn workload<C: Calendar>(seed: u64, steps: usize) {
    const N: u32 = 200;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut calendar = C::with_particles(N as usize);
    let mut model = Model {
        events: BTreeSet::new(),
        counters: vec![0; N as usize],
    };
    let mut push = |calendar: &mut C, model: &mut Model, event: Event| {
        calendar.push(event).unwrap();
        model.events.insert(event);
    };
    let predict = |calendar: &mut C,
                   model: &mut Model,
                   rng: &mut ChaCha8Rng,
                   i: u32,
                   now: f64,
                   scale: f64,
                   push: &mut dyn FnMut(&mut C, &mut Model, Event)| {
        for _ in 0..rng.random_range(4..=9) {
            let j = rng.random_range(0..N);
            // Coarse times: exact ties are common; now and then far out.
            let mut time = now + scale * f64::from(rng.random_range(0u32..64)) / 16.0;
            if rng.random_range(0..50) == 0 {
                time += scale * 1e4;
            }
            let event = if j == i {
                Event::new(
                    time,
                    EventKind::WallTouch { wall: 0 },
                    i,
                    model.counters[i as usize],
                )
            } else {
                Event::pair_touch(
                    time,
                    i,
                    model.counters[i as usize],
                    j,
                    model.counters[j as usize],
                )
            };
            push(calendar, model, event);
        }
    };
    for i in 0..N {
        predict(&mut calendar, &mut model, &mut rng, i, 0.0, 1.0, &mut push);
    }
    let mut scale = 1.0;
    for step in 0..steps {
        if step == steps / 2 {
            scale = 1.0 / 30.0;
        }
        let event = calendar.pop();
        assert_eq!(event, model.pop(), "seed {seed} event {step}");
        let Some(event) = event else { break };
        let Some(owner) = event.particle else {
            continue;
        };
        let partner = event.kind.partner().map(|(p, _)| p);
        for p in std::iter::once(owner).chain(partner) {
            calendar.invalidate(p);
            model.counters[p as usize] = model.counters[p as usize].wrapping_add(1);
        }
        for p in std::iter::once(owner).chain(partner) {
            predict(
                &mut calendar,
                &mut model,
                &mut rng,
                p,
                event.time,
                scale,
                &mut push,
            );
        }
        if step % 97 == 0 {
            let kind = EventKind::ClusterStep {
                cluster: (step % 5) as u32,
            };
            push(
                &mut calendar,
                &mut model,
                Event::system(event.time + scale * 0.5, kind),
            );
        }
        if step % 50_000 == 49_999 {
            calendar.rebase(event.time).unwrap();
            model.events = model
                .events
                .iter()
                .map(|e| Event {
                    time: e.time - event.time,
                    ..*e
                })
                .collect();
        }
    }
}

#[test]
fn buckets_keep_the_total_order() {
    for seed in 0..2 {
        workload::<LazyHeap>(seed, 400_000);
    }
}

#[test]
fn the_model_agrees_with_particle_minima() {
    workload::<ParticleMinima>(5, 50_000);
}

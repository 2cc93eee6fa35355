//! Both calendar designs against a brute-force model: a plain list of events
//! and counters, whose pop scans for the least current event under the total
//! order. Random pushes (many exact ties), invalidations by counter bump,
//! pops, peeks and re-basings; every answer must match the model exactly,
//! ties included (DynamO's habit: every queue tested against a sorted
//! reference).

use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use softgran::event::{
    Calendar, CalendarError, Event, EventKind, LazyHeap, ParticleId, ParticleMinima, Side, Stamp,
};

/// The reference: every pushed event in a list, popped by a linear scan.
struct Model {
    events: Vec<Event>,
    counters: Vec<Stamp>,
}

impl Model {
    fn new(particle_count: usize) -> Self {
        Self {
            events: Vec::new(),
            counters: vec![0; particle_count],
        }
    }

    fn current(&self, event: &Event) -> bool {
        let owner = event
            .particle
            .is_none_or(|p| self.counters.get(p as usize) == Some(&event.stamp));
        let partner = event
            .kind
            .partner()
            .is_none_or(|(p, s)| self.counters.get(p as usize) == Some(&s));
        owner && partner
    }

    fn push(&mut self, event: Event) -> Result<(), CalendarError> {
        if !event.time.is_finite() {
            return Err(CalendarError::NonFiniteTime { time: event.time });
        }
        let mut involved = Vec::new();
        if let Some(p) = event.particle {
            involved.push((p, event.stamp));
        }
        involved.extend(event.kind.partner());
        for (particle, stamp) in involved {
            match self.counters.get(particle as usize) {
                None => return Err(CalendarError::UnknownParticle { particle }),
                Some(&c) if c != stamp => return Err(CalendarError::StaleStamp { particle }),
                Some(_) => {}
            }
        }
        self.events.push(event);
        Ok(())
    }

    fn earliest(&self) -> Option<usize> {
        (0..self.events.len())
            .filter(|&k| self.current(&self.events[k]))
            .min_by(|&a, &b| self.events[a].cmp(&self.events[b]))
    }

    fn pop(&mut self) -> Option<Event> {
        self.earliest().map(|k| self.events.swap_remove(k))
    }

    fn peek(&self) -> Option<Event> {
        self.earliest().map(|k| self.events[k])
    }

    fn invalidate(&mut self, particle: ParticleId) {
        self.counters[particle as usize] = self.counters[particle as usize].wrapping_add(1);
    }

    fn rebase(&mut self, offset: f64) {
        for event in &mut self.events {
            event.time -= offset;
        }
    }
}

/// One step of a random scenario; stamps are filled in from the model's
/// counters when the step runs (optionally one behind, to test refusal).
#[derive(Debug, Clone)]
enum Step {
    Push {
        time: f64,
        kind: u8,
        owner: ParticleId,
        partner: ParticleId,
        stale: bool,
    },
    Invalidate(ParticleId),
    Pop,
    Peek,
    Rebase(f64),
}

fn build_event(
    model: &Model,
    time: f64,
    kind: u8,
    owner: ParticleId,
    partner: ParticleId,
) -> Event {
    let stamp_of = |p: ParticleId| model.counters.get(p as usize).copied().unwrap_or(0);
    let (owner_stamp, partner_stamp) = (stamp_of(owner), stamp_of(partner));
    let kind = match kind % 9 {
        0 => EventKind::PairTouch {
            partner,
            partner_stamp,
        },
        1 => EventKind::ContactEnd {
            partner,
            partner_stamp,
        },
        2 => EventKind::WallTouch { wall: partner % 2 },
        3 => EventKind::PistonTouch { wall: 0 },
        4 => EventKind::CellCrossing {
            axis: (partner % 3) as u8,
            side: if partner % 2 == 0 {
                Side::Low
            } else {
                Side::High
            },
        },
        5 => EventKind::ClusterStep { cluster: partner },
        6 => EventKind::WallContactEnd { wall: 1 },
        7 => return Event::system(time, EventKind::Sample),
        _ => return Event::system(time, EventKind::Stop),
    };
    Event::new(time, kind, owner, owner_stamp)
}

fn run_against_model<C: Calendar>(particle_count: usize, steps: &[Step]) {
    let mut calendar = C::with_particles(particle_count);
    let mut model = Model::new(particle_count);
    for (index, step) in steps.iter().enumerate() {
        match *step {
            Step::Push {
                time,
                kind,
                owner,
                partner,
                stale,
            } => {
                let mut event = build_event(&model, time, kind, owner, partner);
                if stale {
                    event.stamp = event.stamp.wrapping_sub(1);
                }
                assert_eq!(
                    calendar.push(event),
                    model.push(event),
                    "step {index}: {step:?}"
                );
            }
            Step::Invalidate(particle) => {
                calendar.invalidate(particle);
                model.invalidate(particle);
            }
            Step::Pop => assert_eq!(calendar.pop(), model.pop(), "step {index}"),
            Step::Peek => assert_eq!(calendar.peek(), model.peek(), "step {index}"),
            Step::Rebase(offset) => {
                calendar.rebase(offset).unwrap();
                model.rebase(offset);
            }
        }
        assert_eq!(calendar.counters(), &model.counters[..]);
    }
    // Drain: the rest must come out in the model's order too.
    loop {
        let expected = model.pop();
        assert_eq!(calendar.pop(), expected);
        if expected.is_none() {
            break;
        }
    }
}

const PARTICLES: u32 = 6;

fn step_strategy() -> impl Strategy<Value = Step> {
    // Times on a coarse grid so that exact ties are common (and −0 beside
    // +0); ids up to PARTICLES inclusive, so one is out of range.
    let time = prop_oneof![
        4 => (0u32..12).prop_map(|k| f64::from(k) * 0.25),
        1 => 0.0f64..3.0,
        1 => Just(-0.0),
    ];
    let push = (
        time,
        any::<u8>(),
        0..=PARTICLES,
        0..=PARTICLES,
        prop::bool::weighted(0.05),
    )
        .prop_map(|(time, kind, owner, partner, stale)| Step::Push {
            time,
            kind,
            owner,
            partner,
            stale,
        });
    let offset = prop_oneof![Just(0.1), Just(0.25), Just(1.0 / 3.0), Just(-0.7)];
    prop_oneof![
        8 => push,
        3 => (0..PARTICLES).prop_map(Step::Invalidate),
        4 => Just(Step::Pop),
        1 => Just(Step::Peek),
        1 => offset.prop_map(Step::Rebase),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn lazy_heap_matches_the_model(steps in prop::collection::vec(step_strategy(), 1..200)) {
        run_against_model::<LazyHeap>(PARTICLES as usize, &steps);
    }

    #[test]
    fn particle_minima_match_the_model(steps in prop::collection::vec(step_strategy(), 1..200)) {
        run_against_model::<ParticleMinima>(PARTICLES as usize, &steps);
    }
}

/// Pushes 5–10 predictions for `particle` at quantised delays after `now`
/// (plenty of exact ties), to the calendar and to the model.
fn predict<C: Calendar>(
    calendar: &mut C,
    model: &mut Model,
    rng: &mut ChaCha8Rng,
    particle: ParticleId,
    now: f64,
) {
    let count = model.counters.len() as u32;
    for _ in 0..rng.random_range(5..=10) {
        let partner = rng.random_range(0..count);
        let time = now + f64::from(rng.random_range(0u32..64)) / 16.0;
        let kind = if partner == particle {
            4
        } else {
            rng.random_range(0..3)
        };
        let event = build_event(model, time, kind, particle, partner);
        assert_eq!(calendar.push(event), model.push(event));
    }
}

/// A hard-sphere-like workload (each pop invalidates the owner and partner
/// and re-predicts 5–10 events each), long enough to trigger the lazy
/// heap's compaction and many stale drops, checked event by event against
/// the model, with a re-basing every 1000 events.
fn workload_against_model<C: Calendar>(seed: u64) {
    const N: u32 = 300;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut calendar = C::with_particles(N as usize);
    let mut model = Model::new(N as usize);
    for particle in 0..N {
        predict(&mut calendar, &mut model, &mut rng, particle, 0.0);
    }
    for step in 0..3000 {
        let event = calendar.pop();
        assert_eq!(event, model.pop(), "event {step}");
        let Some(event) = event else { break };
        let owner = event.particle.expect("the workload has no system events");
        let partner = event.kind.partner().map(|(partner, _)| partner);
        for particle in std::iter::once(owner).chain(partner) {
            calendar.invalidate(particle);
            model.invalidate(particle);
        }
        for particle in std::iter::once(owner).chain(partner) {
            predict(&mut calendar, &mut model, &mut rng, particle, event.time);
        }
        if step % 1000 == 999 {
            calendar.rebase(event.time).unwrap();
            model.rebase(event.time);
        }
    }
    assert!(calendar.stale_dropped() > 0);
}

#[test]
fn lazy_heap_follows_a_hard_sphere_workload() {
    for seed in 0..3 {
        workload_against_model::<LazyHeap>(seed);
    }
}

#[test]
fn particle_minima_follow_a_hard_sphere_workload() {
    for seed in 0..3 {
        workload_against_model::<ParticleMinima>(seed);
    }
}

fn refuses_bad_events<C: Calendar>() {
    let mut calendar = C::with_particles(2);
    assert!(matches!(
        calendar.push(Event::pair_touch(f64::NAN, 0, 0, 1, 0)),
        Err(CalendarError::NonFiniteTime { .. })
    ));
    assert_eq!(
        calendar.push(Event::pair_touch(f64::INFINITY, 0, 0, 1, 0)),
        Err(CalendarError::NonFiniteTime {
            time: f64::INFINITY
        })
    );
    assert_eq!(
        calendar.push(Event::pair_touch(1.0, 0, 0, 2, 0)),
        Err(CalendarError::UnknownParticle { particle: 2 })
    );
    calendar.invalidate(1);
    assert_eq!(
        calendar.push(Event::pair_touch(1.0, 0, 0, 1, 0)),
        Err(CalendarError::StaleStamp { particle: 1 })
    );
    assert!(calendar.rebase(f64::NAN).is_err());
    assert_eq!(calendar.stored(), 0);
    assert_eq!(calendar.pop(), None);
}

#[test]
fn both_refuse_bad_events() {
    refuses_bad_events::<LazyHeap>();
    refuses_bad_events::<ParticleMinima>();
}

fn partner_invalidation_drops_the_pair_event<C: Calendar>() {
    let mut calendar = C::with_particles(3);
    calendar.push(Event::pair_touch(1.0, 0, 0, 1, 0)).unwrap();
    calendar
        .push(Event::new(2.0, EventKind::WallTouch { wall: 0 }, 0, 0))
        .unwrap();
    calendar
        .push(Event::system(1.5, EventKind::Sample))
        .unwrap();
    calendar.invalidate(1);
    assert_eq!(calendar.pop(), Some(Event::system(1.5, EventKind::Sample)));
    assert_eq!(calendar.peek().map(|e| e.time), Some(2.0));
    assert_eq!(
        calendar.pop().map(|e| e.kind),
        Some(EventKind::WallTouch { wall: 0 })
    );
    assert_eq!(calendar.pop(), None);
    assert_eq!(calendar.stale_dropped(), 1);
}

#[test]
fn both_drop_a_pair_event_when_the_partner_moves_on() {
    partner_invalidation_drops_the_pair_event::<LazyHeap>();
    partner_invalidation_drops_the_pair_event::<ParticleMinima>();
}

/// Sterbenz: t − o is exact for o ≤ t ≤ 2 o, so re-basing at the current
/// time loses nothing of a near-future event.
fn rebasing_is_exact_near_the_offset<C: Calendar>() {
    let mut calendar = C::with_particles(1);
    let offset = 1.0e4 + 1.0 / 3.0;
    let time = offset + 1.0e-9 * std::f64::consts::PI;
    calendar
        .push(Event::new(time, EventKind::WallTouch { wall: 0 }, 0, 0))
        .unwrap();
    calendar.rebase(offset).unwrap();
    let rebased = calendar.pop().unwrap().time;
    assert_eq!(rebased, time - offset);
    assert_eq!(rebased + offset, time);
}

#[test]
fn both_rebase_exactly_near_the_offset() {
    rebasing_is_exact_near_the_offset::<LazyHeap>();
    rebasing_is_exact_near_the_offset::<ParticleMinima>();
}

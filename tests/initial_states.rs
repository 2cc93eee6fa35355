//! Initial states: no overlap, exact ν, zero momentum, exact T, walls
//! respected, and the seed contract (same seed, same state, bit for bit).

mod common;

use common::rel;
use softgran::Vec3;
use softgran::derived::Derived;
use softgran::init;
use softgran::scene::Scene;
use softgran::system::System;

fn build(text: &str) -> (Scene, System) {
    let scene = Scene::from_toml_str(text, "test.toml", &[]).expect("valid scene");
    let derived = Derived::new(&scene);
    let system = init::initial_state(&scene, &derived, "test.toml").expect("placement");
    (scene, system)
}

fn check_state(scene: &Scene, system: &System) {
    let n = scene.domain.n_particles;
    assert_eq!(system.len(), n);
    // No overlap (all pairs, minimum image).
    let closest = system.min_pair_distance_ratio();
    assert!(
        closest >= 1.0,
        "overlap: closest pair at {closest} diameters"
    );
    // Exact ν: the box volume is derived from it.
    let l = system.boundaries.lengths;
    let nu =
        n as f64 * softgran::units::particle_volume(system.constants.radius) / (l[0] * l[1] * l[2]);
    if let Some(target) = scene.domain.volume_fraction {
        assert!(rel(nu, target) < 1e-12, "nu {nu} vs {target}");
    }
    // Inside the box; at least R from every wall.
    let r = system.constants.radius;
    for p in &system.positions {
        for axis in 0..3 {
            if system.boundaries.periodic[axis] {
                assert!(p[axis] >= 0.0 && p[axis] < l[axis]);
            } else {
                assert!(p[axis] >= r * (1.0 - 1e-12) && p[axis] <= (l[axis] - r) * (1.0 + 1e-12));
            }
        }
    }
    // Zero momentum and the exact temperature.
    let derived = Derived::new(scene);
    let speed_scale = derived.temperature.sqrt().max(1e-300);
    let p = system.velocities.iter().sum::<Vec3>() / n as f64;
    assert!(p.norm() <= 1e-14 * speed_scale, "mean velocity {p:?}");
    if derived.temperature > 0.0 {
        assert!(rel(system.temperature(), derived.temperature) < 1e-13);
    } else {
        assert!(system.velocities.iter().all(|v| *v == Vec3::zeros()));
    }
}

#[test]
fn random_placement_dilute_periodic() {
    let (s, sys) = build("version = 1\n[box]\nn_particles = 1500\nvolume_fraction = 0.1");
    check_state(&s, &sys);
}

#[test]
fn random_placement_at_its_limit() {
    let (s, sys) = build(
        "version = 1\n[box]\nn_particles = 1500\nvolume_fraction = 0.35\n[initial]\ntemperature_star = 1e-3",
    );
    check_state(&s, &sys);
}

#[test]
fn random_placement_with_walls_and_piston() {
    let (s, sys) = build(
        "version = 1\n[box]\nn_particles = 1200\nvolume_fraction = 0.2\naspect = [0.3, 0.3, 1.0]\n\
         boundary = [\"periodic\", \"walls\", \"walls\"]\n[piston]\naxis = \"z\"\nspeed = 2.5\n\
         [initial]\nat_rest = true",
    );
    check_state(&s, &sys);
}

#[test]
fn lattice_placement_dense_periodic_and_walled() {
    for text in [
        "version = 1\n[box]\nn_particles = 2048\nvolume_fraction = 0.6\n[initial]\nplacement = \"lattice\"",
        "version = 1\n[box]\nn_particles = 2000\nvolume_fraction = 0.55\n[initial]\nplacement = \"lattice\"",
        "version = 1\n[box]\nn_particles = 1500\nvolume_fraction = 0.45\naspect = [1.0, 1.0, 2.0]\n\
         boundary = [\"walls\", \"walls\", \"walls\"]\n[initial]\nplacement = \"lattice\"\ntemperature = 0.5",
    ] {
        let (s, sys) = build(text);
        check_state(&s, &sys);
        assert!(init::needs_melting(&s));
    }
}

#[test]
fn perfect_fcc_is_at_the_expected_spacing() {
    // 4·8³ = 2048 sites in a cube at ν = 0.6: every site used, nearest
    // neighbours at a/√2 with a = L/8.
    let (s, sys) = build(
        "version = 1\n[box]\nn_particles = 2048\nvolume_fraction = 0.6\n[initial]\nplacement = \"lattice\"",
    );
    let a = s.box_lengths()[0] / 8.0;
    let expected = a / 2f64.sqrt() / (2.0 * sys.constants.radius);
    assert!(rel(sys.min_pair_distance_ratio(), expected) < 1e-12);
}

#[test]
fn same_seed_same_state_bit_for_bit() {
    let text =
        "version = 1\n[box]\nn_particles = 800\nvolume_fraction = 0.25\n[initial]\nseed = 42";
    let (_, a) = build(text);
    let (_, b) = build(text);
    let bits = |s: &System| -> Vec<u64> {
        s.positions
            .iter()
            .chain(&s.velocities)
            .flat_map(|v| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>())
            .collect()
    };
    assert_eq!(bits(&a), bits(&b));
    let (_, c) = build(&text.replace("seed = 42", "seed = 43"));
    assert_ne!(bits(&a), bits(&c));
}

#[test]
fn velocity_stream_is_independent_of_placement() {
    // Positions and velocities come from separate RNG streams.
    let random =
        "version = 1\n[box]\nn_particles = 500\nvolume_fraction = 0.2\n[initial]\nseed = 9";
    let lattice = "version = 1\n[box]\nn_particles = 500\nvolume_fraction = 0.2\n[initial]\nseed = 9\nplacement = \"lattice\"";
    let (_, a) = build(random);
    let (_, b) = build(lattice);
    assert_eq!(a.velocities, b.velocities);
    assert_ne!(a.positions, b.positions);
}

#[test]
fn first_draws_of_the_seeded_generator_are_pinned() {
    // ChaCha8 is value-stable across platforms and rand_chacha releases; pin
    // the first numbers so that a dependency change that breaks reproducibility
    // fails here rather than silently changing results.
    use rand::Rng;
    let mut rng = init::stream_rng(1, 1);
    let draws: Vec<u64> = (0..3).map(|_| rng.random::<u64>()).collect();
    let again: Vec<u64> = {
        let mut rng = init::stream_rng(1, 1);
        (0..3).map(|_| rng.random::<u64>()).collect()
    };
    assert_eq!(draws, again);
    assert_eq!(draws, PINNED.to_vec());
}

/// First three u64 draws of ChaCha8 (seed_from_u64(1), stream 1).
const PINNED: [u64; 3] = [
    15715005604373573095,
    939185832570518534,
    10307165283572921510,
];

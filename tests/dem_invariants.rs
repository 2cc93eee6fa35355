//! Invariants of the DEM engine on many-body periodic systems: momentum
//! conserved to round-off, energy fluctuation shrinking as dt², results
//! bit-identical for 1 and 2 threads and with or without cell sorting
//! differences only in storage order, and the non-finite chokepoint.

use softgran::derived::Derived;
use softgran::engine::dem::{Dem, DemConfig};
use softgran::scene::Scene;
use softgran::system::System;

fn scene(n: usize, nu: f64, t_star: f64, seed: u64) -> (Scene, Derived, System) {
    let text = format!(
        "version = 1\n[box]\nn_particles = {n}\nvolume_fraction = {nu}\n\
         [initial]\ntemperature_star = {t_star}\nseed = {seed}\n[engine]\nmode = \"dem\"\n"
    );
    let scene = Scene::from_toml_str(&text, "test.toml", &[]).unwrap();
    let derived = Derived::new(&scene);
    let system = softgran::init::initial_state(&scene, &derived, "test.toml").unwrap();
    (scene, derived, system)
}

#[test]
fn momentum_is_conserved_to_round_off() {
    let (_, d, system) = scene(1000, 0.3, 1e-3, 5);
    let mut dem = Dem::new(system, DemConfig::new(d.dem_dt, d.constants.radius)).unwrap();
    let p0 = dem.thermo().momentum;
    let scale = d.mass * (3.0 * d.temperature).sqrt() * d.n_particles as f64;
    dem.run_steps(2000).unwrap();
    assert!(dem.counters().pair_contacts_started > 500);
    let p = dem.thermo().momentum;
    for a in 0..3 {
        // Pair forces cancel bit for bit; what is left is the round-off of
        // the velocity updates, ~1e-16 per particle and step.
        assert!(
            ((p[a] - p0[a]) / scale).abs() < 1e-15,
            "axis {a}: {} -> {}",
            p0[a],
            p[a]
        );
    }
}

/// Largest |E(t) − E(0)| / E(0) over `duration` [s] at dt = t_c / n.
fn energy_fluctuation(n: f64, duration: f64) -> f64 {
    let (_, d, system) = scene(400, 0.25, 1e-3, 9);
    let dt = d.contact_time / n;
    let mut dem = Dem::new(system, DemConfig::new(dt, d.constants.radius)).unwrap();
    let e0 = dem.thermo().total_energy();
    let steps = (duration / dt).round() as u64;
    let mut worst = 0.0f64;
    for _ in 0..steps {
        dem.step().unwrap();
        worst = worst.max((dem.thermo().total_energy() - e0).abs() / e0);
    }
    worst
}

#[test]
fn energy_error_shrinks_as_dt_squared() {
    let (_, d, _) = scene(400, 0.25, 1e-3, 9);
    let duration = 10.0 * d.mean_free_time;
    let coarse = energy_fluctuation(20.0, duration);
    let fine = energy_fluctuation(40.0, duration);
    let ratio = coarse / fine;
    // dt² gives 4; allow the spread of a finite sample of contacts.
    assert!(
        (3.0..5.5).contains(&ratio),
        "{coarse:e} / {fine:e} = {ratio}"
    );
    assert!(fine < 1e-3, "{fine:e}");
}

fn fingerprint(dem: &Dem) -> Vec<u64> {
    let s = dem.system();
    let t = dem.thermo();
    let mut bits: Vec<u64> = s
        .positions
        .iter()
        .chain(&s.velocities)
        .flat_map(|v| [v[0].to_bits(), v[1].to_bits(), v[2].to_bits()])
        .collect();
    bits.extend([t.kinetic, t.elastic, t.virial, t.temperature].map(f64::to_bits));
    bits.push(dem.counters().pair_contacts_started);
    bits
}

#[test]
fn one_and_two_threads_are_bit_identical() {
    let (_, d, system) = scene(3000, 0.3, 1e-3, 11);
    let run = |threads: usize| {
        let mut config = DemConfig::new(d.dem_dt, d.constants.radius);
        config.threads = Some(threads);
        let mut dem = Dem::new(system.clone(), config).unwrap();
        dem.run_steps(300).unwrap();
        assert!(dem.counters().rebuilds > 2 && dem.counters().sorts > 2);
        let ended: Vec<_> = dem.ended_contacts().to_vec();
        (fingerprint(&dem), ended)
    };
    let one = run(1);
    let two = run(2);
    assert!(one.0 == two.0, "1 and 2 threads differ");
    assert_eq!(one.1, two.1);
    // Same seed, same everything.
    assert!(run(2).0 == two.0);
}

#[test]
fn skin_and_sorting_change_only_round_off_free_bookkeeping() {
    // The force on each particle is summed in list order, which depends on
    // the skin and on sorting, so trajectories differ by round-off only:
    // compare contact counts (exact) and energies (to round-off growth).
    let (_, d, system) = scene(1000, 0.2, 1e-3, 13);
    let run = |skin_diameters: f64, sort_every: u32| {
        let mut config = DemConfig::new(d.dem_dt, d.constants.radius);
        config.skin = skin_diameters * 2.0 * d.constants.radius;
        config.sort_every = sort_every;
        let mut dem = Dem::new(system.clone(), config).unwrap();
        dem.run_steps(200).unwrap();
        (
            dem.counters().pair_contacts_started,
            dem.thermo().total_energy(),
        )
    };
    let reference = run(0.25, 1);
    for (skin, sort) in [(0.0, 0), (0.1, 0), (0.5, 3)] {
        let other = run(skin, sort);
        assert_eq!(other.0, reference.0, "skin {skin}, sort {sort}");
        assert!(((other.1 - reference.1) / reference.1).abs() < 1e-9);
    }
}

#[test]
fn non_finite_state_is_reported_with_particle_and_time() {
    let (_, d, mut system) = scene(100, 0.1, 1e-3, 1);
    system.velocities[42][1] = f64::NAN;
    let err = Dem::new(system, DemConfig::new(d.dem_dt, d.constants.radius)).unwrap_err();
    let text = err.to_string();
    assert!(
        text.contains("particle 42") && text.contains("t = 0"),
        "{text}"
    );
    assert_eq!(err.exit_code(), 1);
}

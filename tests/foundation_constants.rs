//! Derived constants against the independent reference table
//! `shared/physics/primitives.csv` (the `dem_*` rows use the paper's DEM
//! material: R = 0.5 mm, ρ_p = 2500 kg/m³, σ = 0.3, u_w = 2.5 m/s).

mod common;

use common::{primitives, rel};
use softgran::hertz::{self, ContactLaw};
use softgran::material::Material;
use softgran::theory::hard_sphere;
use softgran::units;

fn paper_material(youngs_modulus: f64) -> Material {
    Material {
        radius: 0.5e-3,
        density: 2500.0,
        youngs_modulus,
        poisson_ratio: 0.3,
    }
}

#[test]
fn dem_material_rows_match_to_1e_10() {
    let mut checked = 0;
    for (quantity, parameter, _, value) in primitives() {
        if !quantity.starts_with("dem_") {
            continue;
        }
        let e: f64 = parameter.parse().unwrap();
        let c = paper_material(e).constants();
        let got = if quantity == "dem_Pi" {
            c.piston_parameter(2.5)
        } else if quantity == "dem_m_p" {
            c.mass
        } else if quantity == "dem_Gamma" {
            c.gamma
        } else if let Some(v) = quantity.strip_prefix("dem_tc_v") {
            c.pair.duration(v.parse().unwrap())
        } else if let Some(v) = quantity.strip_prefix("dem_deltam_over_R_v") {
            c.pair.peak_overlap(v.parse().unwrap()) / c.radius
        } else {
            panic!("unexpected row {quantity}");
        };
        assert!(
            rel(got, value) < 1e-10,
            "{quantity} (E = {e}): {got} vs {value}, rel {}",
            rel(got, value)
        );
        checked += 1;
    }
    assert_eq!(checked, 27, "all dem_* rows of primitives.csv");
}

#[test]
fn duration_constant_and_eq23_constant_match() {
    let rows = primitives();
    let find = |name: &str| rows.iter().find(|r| r.0 == name).unwrap().3;
    assert!(rel(hertz::DURATION_CONSTANT, find("C_HERTZ")) < 1e-10);
    // Eq. 23: t_c(v_c) = C23 R [(1 − σ²) ρ_p / E]^{2/5} ⟨c⟩^{-1/5}.
    let c23 = find("C23");
    for e in [1e6, 1e7, 1e9] {
        let m = paper_material(e);
        let c = m.constants();
        for t in [0.01, 0.112, 1.119] {
            let got = units::contact_time_at_mean_impact(&c.pair, t);
            let want = c23
                * m.radius
                * ((1.0 - 0.09) * m.density / e).powf(0.4)
                * units::mean_speed(t).powf(-0.2);
            assert!(rel(got, want) < 1e-10, "E = {e}, T = {t}: {got} vs {want}");
        }
    }
}

#[test]
fn py_contact_values_match() {
    let mut checked = 0;
    for (quantity, nu, _, value) in primitives() {
        if quantity == "g_contact_py" {
            let nu: f64 = nu.parse().unwrap();
            assert!(rel(hard_sphere::contact_value_py(nu), value) < 1e-10);
            checked += 1;
        }
    }
    assert_eq!(checked, 5);
}

#[test]
fn eq26_from_the_time_scales_uses_the_exact_constant() {
    // t_c(v_c)/t_f(Eq. 25) must equal C26B ν g(ν) T*^{2/5} with C26B = 21.094266.
    let rows = primitives();
    let c26b = rows.iter().find(|r| r.0 == "C26B").unwrap().3;
    let m = paper_material(1e7);
    let c = m.constants();
    for nu in [0.05, 0.1, 0.3] {
        for t_star in [1e-8, 1e-4, 1e-2] {
            let t = c.temperature(t_star);
            let ratio = units::contact_time_at_mean_impact(&c.pair, t)
                / units::mean_free_time(m.radius, nu, t);
            let want = c26b * nu * hard_sphere::contact_value_py(nu) * t_star.powf(0.4);
            assert!(
                rel(ratio, want) < 1e-10,
                "nu {nu} T* {t_star}: {ratio} vs {want}"
            );
        }
    }
}

#[test]
fn reduced_quantities_round_trip() {
    let c = paper_material(1e7).constants();
    // T* = (5π/4) ρ_p (1 − σ²) T / E (sheet §0), e.g. T = 0.112 → 1.0006e-4.
    let t_star = c.t_star(0.112);
    let want = 1.25 * std::f64::consts::PI * 2500.0 * 0.91 * 0.112 / 1e7;
    assert!(rel(t_star, want) < 1e-12);
    assert!(rel(c.temperature(t_star), 0.112) < 1e-14);
    let nu = 0.3;
    let n = units::number_density(nu, 0.5e-3);
    assert!(rel(units::volume_fraction(n, 0.5e-3), nu) < 1e-14);
    assert!(
        rel(
            units::reduced_density(n, 0.5e-3),
            units::reduced_density_from_volume_fraction(nu)
        ) < 1e-14
    );
    assert!(
        rel(
            units::volume_fraction_from_reduced_density(6.0 * nu / std::f64::consts::PI),
            nu
        ) < 1e-14
    );
    // λ₀ = 1 / (√2 π n (2R)²).
    let lambda = 1.0 / (2f64.sqrt() * std::f64::consts::PI * n * 1e-6);
    assert!(rel(units::mean_free_path(0.5e-3, nu), lambda) < 1e-12);
    // M_p0 = u_w / sqrt(5T/3).
    assert!(rel(units::piston_mach_number(2.5, 0.6), 2.5 / 1.0f64) < 1e-14);
}

#[test]
fn wall_law_is_the_infinite_radius_limit() {
    // k_wall/k = 2 sqrt(R) / sqrt(2R) = √2, μ_wall = 2 μ_pair.
    let c = paper_material(1e7).constants();
    assert!(rel(c.wall.stiffness / c.pair.stiffness, 2f64.sqrt()) < 1e-14);
    assert!(rel(c.wall.reduced_mass, 2.0 * c.pair.reduced_mass) < 1e-14);
    // Energy balance at the peak: ½ μ v² = (2/5) k δ_m^{5/2}.
    for law in [c.pair, c.wall] {
        let v = 1.7;
        let peak = law.peak_overlap(v);
        assert!(rel(law.energy(peak), 0.5 * law.reduced_mass * v * v) < 1e-12);
    }
}

#[test]
fn exact_profile_integrates_the_equation_of_motion() {
    // The universal curve against an independent high-resolution RK4
    // integration of μ δ'' = −k δ^{3/2}, δ(0) = 0, δ'(0) = v.
    let law = ContactLaw::pair(0.5e-3, 1.308996939e-6, 1e7, 0.3);
    let v = 2.0;
    let t_c = law.duration(v);
    let steps = 200_000;
    let dt = t_c / steps as f64;
    let accel = |d: f64| -law.force(d) / law.reduced_mass;
    let (mut d, mut u) = (0.0f64, v);
    let mut worst = 0.0f64;
    let peak = law.peak_overlap(v);
    for step in 1..=steps {
        let k1 = (u, accel(d));
        let k2 = (u + 0.5 * dt * k1.1, accel(d + 0.5 * dt * k1.0));
        let k3 = (u + 0.5 * dt * k2.1, accel(d + 0.5 * dt * k2.0));
        let k4 = (u + dt * k3.1, accel(d + dt * k3.0));
        d += dt / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
        u += dt / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
        if step % 10_000 == 0 && step < steps {
            let exact = law.overlap_at(v, step as f64 * dt);
            worst = worst.max((d - exact).abs() / peak);
        }
    }
    assert!(worst < 1e-9, "profile vs RK4: {worst}");
    // The RK4 trajectory leaves at t_c with speed −v (to its own accuracy).
    assert!(d.abs() / peak < 1e-7, "overlap at t_c: {}", d / peak);
    assert!(rel(-u, v) < 1e-7);
}

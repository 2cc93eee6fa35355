//! Binary contacts in hybrid mode against the exact Hertz solution
//! (DESIGN.md §3): duration t_c = C_H δ_m / v and restitution 1, with
//! second-order convergence in the number of sub-steps; touch and
//! separation at zero overlap.

mod common_hybrid;

use common_hybrid::pair_in_box;
use softgran::Vec3;
use softgran::engine::{ContactModel, EventEngine};
use softgran::material::Material;

pub struct Binary {
    pub duration_error: f64,
    pub restitution_error: f64,
    pub speed_error: f64,
    pub substeps: u64,
}

/// Two spheres approaching at relative speed `speed` [m/s] with impact
/// parameter `offset` [m].
pub fn binary(substeps: u32, speed: f64, offset: f64) -> Binary {
    let (system, touch) = pair_in_box(speed, offset, 0.0);
    let constants = system.constants;
    let (p1, p2) = (system.positions[0], system.positions[1]);
    let gap = touch * speed;
    let normal = (p2 - p1 - Vec3::new(gap, 0.0, 0.0)).normalize();
    let v_n = speed * normal.x;
    let exact = constants.pair.duration(v_n);
    let mut engine: EventEngine =
        EventEngine::new(system, ContactModel::Hybrid { substeps }).unwrap();
    engine.run_until(touch * 1.5 + 3.0 * exact).unwrap();
    let records = engine.take_records();
    assert_eq!(records.len(), 1, "one contact");
    let rec = records[0];
    let s = engine.snapshot();
    let d = s.boundaries.minimum_image(s.positions[1] - s.positions[0]);
    let v = s.velocities[1] - s.velocities[0];
    let outgoing_normal = d.dot(&v) / d.norm();
    assert_eq!(engine.live_clusters(), 0);
    Binary {
        duration_error: (rec.end - rec.start) / exact - 1.0,
        restitution_error: outgoing_normal / v_n - 1.0,
        speed_error: v.norm() / speed - 1.0,
        substeps: engine.statistics().substeps,
    }
}

#[test]
fn head_on_converges_at_second_order() {
    let mut previous: Option<Binary> = None;
    for n in [10u32, 20, 40, 80, 160] {
        let b = binary(n, 2.0, 0.0);
        eprintln!(
            "n = {n}: duration {:+.3e}, e-1 {:+.3e}, steps {}",
            b.duration_error, b.restitution_error, b.substeps
        );
        if let Some(p) = previous {
            let order = (p.duration_error.abs() / b.duration_error.abs()).log2();
            assert!(order > 1.8, "duration order {order} at n = {n}");
        }
        previous = Some(b);
    }
    let b = binary(50, 2.0, 0.0);
    eprintln!(
        "n = 50: duration {:+.3e}, e-1 {:+.3e}",
        b.duration_error, b.restitution_error
    );
    assert!(
        b.duration_error.abs() < 5e-4,
        "duration error at n = 50: {}",
        b.duration_error
    );
    assert!(
        b.restitution_error.abs() < 1e-5,
        "|e - 1| at n = 50: {}",
        b.restitution_error
    );
}

#[test]
fn oblique_impacts_conserve_energy_at_second_order() {
    // Frictionless spheres scatter elastically: |v₁₂| is conserved. The
    // contact normal turns during an oblique contact, so the error is larger
    // than head-on at the same n, but it converges at second order too.
    let r = Material::default().radius;
    for offset in [0.5 * r, 1.0 * r, 1.6 * r] {
        let coarse = binary(50, 2.0, offset);
        let fine = binary(200, 2.0, offset);
        eprintln!(
            "offset {:.1} R: |v| error {:+.3e} (n = 50), {:+.3e} (n = 200); duration {:+.3e}",
            offset / r,
            coarse.speed_error,
            fine.speed_error,
            coarse.duration_error
        );
        let order = (coarse.speed_error.abs() / fine.speed_error.abs()).log(4.0);
        assert!(order > 1.8, "offset {offset}: order {order}");
        assert!(
            coarse.speed_error.abs() < 1e-4,
            "offset {offset}: {}",
            coarse.speed_error
        );
    }
}

//! `cargo run --release --example contact_time`: measure the contact time
//! t_c, the mean free time t_f and their ratio against the paper's Eq. 26,
//! t_c/t_f = 21.0 ν g(ν) T*^{2/5}.
//!
//! The measurement needs the hybrid engine, which has not landed yet. Until
//! it does, this prints the default sweep and, for every state point, the
//! time scales the run will be compared with (from `softgran::units`).

use softgran::derived::Derived;
use softgran::scene::Scene;

/// The default sweep: ν × T* (the quick default of the finished experiment).
const VOLUME_FRACTIONS: [f64; 2] = [0.1, 0.3];
const T_STARS: [f64; 4] = [1e-8, 1e-6, 1e-4, 1e-2];

fn main() {
    println!("contact_time: the hybrid engine has not landed yet; no measurement is made.");
    println!("Default sweep and the predictions it will be compared with (paper material,");
    println!("R = 0.5 mm, rho_p = 2500 kg/m^3, E = 1e7 Pa, sigma = 0.3, N = 4000):\n");
    println!(
        "{:>5} {:>8} {:>12} {:>12} {:>12} {:>12} {:>12} {:>12}",
        "nu", "T*", "T [m2/s2]", "t_c [s]", "t_f [s]", "tc/tf", "Eq.26(21.0)", "DEM dt [s]"
    );
    for nu in VOLUME_FRACTIONS {
        for t_star in T_STARS {
            let overrides = [
                format!("box.volume_fraction={nu}"),
                format!("initial.temperature_star={t_star}"),
            ];
            let scene = match Scene::from_toml_str("version = 1", "<built-in scene>", &overrides) {
                Ok(s) => s,
                Err(e) => {
                    eprintln!("contact_time: {e}");
                    std::process::exit(2);
                }
            };
            let d = Derived::new(&scene);
            println!(
                "{:>5} {:>8.0e} {:>12.4e} {:>12.4e} {:>12.4e} {:>12.4e} {:>12.4e} {:>12.4e}",
                nu,
                t_star,
                d.temperature,
                d.contact_time,
                d.mean_free_time,
                d.tc_over_tf,
                d.tc_over_tf_eq26,
                d.dem_dt
            );
        }
    }
}

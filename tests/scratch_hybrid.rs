use softgran::derived::Derived;
use softgran::engine::{ContactModel, EventEngine};
use softgran::scene::Scene;

#[test]
#[ignore]
fn scratch_bulk() {
    for (nu, tstar) in [(0.1, 1e-4), (0.3, 1e-4), (0.3, 1e-2)] {
        let text = format!(
            "version = 1\n[box]\nn_particles = 4000\nvolume_fraction = {nu}\n[initial]\ntemperature_star = {tstar}\nseed = 3"
        );
        let scene = Scene::from_toml_str(&text, "s.toml", &[]).unwrap();
        let d = Derived::new(&scene);
        let system = softgran::init::initial_state(&scene, &d, "s.toml").unwrap();
        let m = system.constants.mass;
        let e0 = system.kinetic_energy();
        let mut engine: EventEngine =
            EventEngine::new(system, ContactModel::Hybrid { substeps: 50 }).unwrap();
        let start = std::time::Instant::now();
        let tf = d.mean_free_time;
        for k in 1..=20 {
            engine.run_until(k as f64 * tf).unwrap();
        }
        let wall = start.elapsed().as_secs_f64();
        engine.check_finite().unwrap();
        let s = engine.snapshot();
        let e = s.kinetic_energy() + engine.elastic_energy();
        let recs = engine.take_records();
        let n = 4000.0;
        let pairs = recs.iter().filter(|r| !r.wall).count() as f64;
        let mean_tc = recs.iter().map(|r| r.end - r.start).sum::<f64>() / recs.len() as f64;
        let t = engine.time();
        let tf_meas = n * t / (2.0 * pairs);
        let st = engine.statistics().clone();
        eprintln!(
            "nu {nu} T* {tstar}: wall {wall:.2}s, dE/E {:.2e}, contacts {}, tc {:.4e} (pred {:.4e}), tf {:.4e} (pred {:.4e}), tc/tf {:.4e} eq26 {:.4e}, substeps {}, largest {}, merges {}, rejected {}, T now {:.4e} T0 {:.4e}",
            (e - e0) / e0,
            recs.len(),
            mean_tc,
            d.contact_time,
            tf_meas,
            tf,
            mean_tc / tf_meas,
            d.tc_over_tf,
            st.substeps,
            st.largest_cluster,
            st.cluster_merges,
            st.rejected,
            s.temperature(),
            d.temperature
        );
        let _ = m;
    }
}

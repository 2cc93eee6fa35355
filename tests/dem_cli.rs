//! `softgran run` with mode = "dem", end to end through the binary.

use std::path::Path;
use std::process::Command;

fn softgran(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_softgran"))
        .args(args)
        .output()
        .expect("the softgran binary runs")
}

fn write_scene(dir: &Path, body: &str) -> String {
    let path = dir.join("scene.toml");
    std::fs::write(&path, format!("version = 1\n{body}")).unwrap();
    path.display().to_string()
}

const TINY: &str = "[box]\nn_particles = 60\nvolume_fraction = 0.15\n\
    [initial]\ntemperature_star = 1e-4\nseed = 4\n[engine]\nmode = \"dem\"\n\
    [run]\nequilibrate = { free_times = 1 }\nduration = { free_times = 10 }\n";

#[test]
fn dem_run_writes_a_complete_summary() {
    let dir = tempfile::tempdir().unwrap();
    let scene = write_scene(dir.path(), TINY);
    let out = dir.path().join("nested/out");
    let result = softgran(&[
        "run",
        &scene,
        "--threads",
        "2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        result.status.success(),
        "{}",
        String::from_utf8_lossy(&result.stderr)
    );
    let text = std::fs::read_to_string(out.join("summary.json")).unwrap();
    let summary: serde_json::Value = serde_json::from_str(&text).unwrap();
    for key in [
        "mode",
        "n_particles",
        "volume_fraction",
        "t_star",
        "temperature",
        "dt",
        "steps",
        "simulated_time",
        "wall_seconds",
        "energy_relative_drift",
        "z",
        "z_stderr",
        "psi",
        "psi_stderr",
        "contacts",
        "mean_contact_duration",
        "seed",
        "version",
        "block_samples",
        "events",
        "substeps",
        "mean_free_time",
        "tc_over_tf",
        "tc_over_tf_stderr",
        "tc_over_tf_eq26",
        "tc_over_tf_flux_averaged",
        "multibody_fraction",
        "duration_histogram",
        "mean_time_between_contacts",
    ] {
        assert!(
            summary.get(key).is_some(),
            "summary.json lacks {key}: {text}"
        );
    }
    assert_eq!(summary["mode"], "dem");
    assert_eq!(summary["n_particles"], 60);
    assert_eq!(summary["seed"], 4);
    assert!(summary["contacts"].as_u64().unwrap() > 0);
    let z = summary["z"].as_f64().unwrap();
    assert!(z > 1.0 && z < 3.0, "z = {z}");
    let psi = summary["psi"].as_f64().unwrap();
    assert!(psi > 1.5 && psi < 1.6, "psi = {psi}");
    // Steps and simulated time cover the same stretch.
    let steps = summary["steps"].as_f64().unwrap();
    let dt = summary["dt"].as_f64().unwrap();
    let time = summary["simulated_time"].as_f64().unwrap();
    assert!((steps * dt / time - 1.0).abs() < 1e-9);
    assert_eq!(summary["substeps"], summary["steps"]);
    // DEM tracks no clusters: the multi-body fraction is unknown (null).
    assert!(summary["multibody_fraction"].is_null());
    // mean_free_time is the measured one, N τ / (2 contacts), as in every mode.
    let n = 60.0;
    let tf = summary["mean_free_time"].as_f64().unwrap();
    let measured = summary["measured_time"].as_f64().unwrap();
    let contacts = summary["contacts"].as_f64().unwrap();
    assert!((tf / (n * measured / (2.0 * contacts)) - 1.0).abs() < 1e-12);
    // The same run files as the event-driven modes, and nothing else.
    let mut files: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    assert_eq!(files, ["manifest.json", "summary.json", "timeseries.csv"]);
    let series = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    assert!(series.starts_with("time_s,phase,"));
    assert!(series.lines().count() > 3, "{series}");
}

#[test]
fn collisions_per_particle_spans_count_contacts() {
    let dir = tempfile::tempdir().unwrap();
    let scene = write_scene(dir.path(), TINY);
    let out = dir.path().join("out");
    let result = softgran(&[
        "run",
        &scene,
        "--set",
        "run.duration={ collisions_per_particle = 5 }",
        "--set",
        "run.equilibrate={ seconds = 0 }",
        "--set",
        "initial.rescale=false",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        result.status.success(),
        "{}",
        String::from_utf8_lossy(&result.stderr)
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    // 5 per particle = 150 pair contacts started; those still open at the
    // end are not counted as finished.
    let contacts = summary["contacts"].as_u64().unwrap();
    assert!((140..=150).contains(&contacts), "{contacts}");
    assert_eq!(summary["equilibration_steps"], 0);
}

#[test]
fn a_piston_run_reaching_the_far_wall_is_refused_before_anything_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let scene = write_scene(
        dir.path(),
        "[box]\nn_particles = 200\nvolume_fraction = 0.1\naspect = [0.3, 0.3, 1.0]\n\
         boundary = [\"periodic\", \"periodic\", \"walls\"]\n[piston]\naxis = \"z\"\nspeed = 2.5\n\
         [initial]\nat_rest = true\n[engine]\nmode = \"dem\"\n\
         [run]\nequilibrate = { seconds = 0 }\nduration = { seconds = 1.0 }\n",
    );
    let out = dir.path().join("out");
    let result = softgran(&["run", &scene, "--out", out.to_str().unwrap()]);
    assert_eq!(result.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&result.stderr);
    assert!(
        stderr.contains("run.duration") && stderr.contains("far wall"),
        "{stderr}"
    );
    assert!(!out.exists());
}

#[test]
fn a_short_piston_run_accounts_for_the_piston_work() {
    let dir = tempfile::tempdir().unwrap();
    let scene = write_scene(
        dir.path(),
        "[box]\nn_particles = 200\nvolume_fraction = 0.1\naspect = [0.3, 0.3, 1.0]\n\
         boundary = [\"periodic\", \"periodic\", \"walls\"]\n[piston]\naxis = \"z\"\nspeed = 2.5\n\
         [initial]\nat_rest = true\n[engine]\nmode = \"dem\"\n\
         [run]\nequilibrate = { seconds = 0 }\nduration = { seconds = 2e-3 }\n",
    );
    let out = dir.path().join("out");
    let result = softgran(&["run", &scene, "--out", out.to_str().unwrap()]);
    assert!(
        result.status.success(),
        "{}",
        String::from_utf8_lossy(&result.stderr)
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert!(summary["wall_contacts"].as_u64().unwrap() > 0);
    // E − W_piston is conserved to the integrator's accuracy at n = 50.
    let drift = summary["energy_relative_drift"].as_f64().unwrap();
    assert!(drift.abs() < 1e-3, "drift {drift}");
}

//! `softgran run` in hybrid and hard modes, end to end: the summary keys
//! scripts rely on, the files written beside it, the seed contract.

use std::process::Command;

const SCENE: &str = "version = 1
[box]
n_particles = 400
volume_fraction = 0.2
[initial]
temperature_star = 1e-4
seed = 5
[run]
equilibrate = { free_times = 2 }
duration = { free_times = 6 }
[output]
sample_every = { free_times = 2 }
trajectory = true
profile_axis = \"x\"
";

fn run(dir: &std::path::Path, mode: &str) -> serde_json::Value {
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, SCENE).unwrap();
    let out = dir.join(format!("out-{mode}"));
    let status = Command::new(env!("CARGO_BIN_EXE_softgran"))
        .arg("run")
        .arg(&scene)
        .args(["--mode", mode, "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    for file in [
        "summary.json",
        "manifest.json",
        "timeseries.csv",
        "profiles.csv",
        "trajectory/frame_000000.xyz",
    ] {
        assert!(out.join(file).exists(), "{mode}: missing {file}");
    }
    let leftovers: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains("tmp") || n.contains("partial"))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn hybrid_summary_has_the_contract_keys_and_is_reproducible() {
    let dir = tempfile::tempdir().unwrap();
    let a = run(dir.path(), "hybrid");
    for key in [
        "mode",
        "n_particles",
        "volume_fraction",
        "t_star",
        "temperature",
        "z",
        "z_stderr",
        "psi",
        "psi_stderr",
        "contacts",
        "mean_contact_duration",
        "mean_free_time",
        "tc_over_tf",
        "tc_over_tf_stderr",
        "tc_over_tf_eq26",
        "tc_over_tf_flux_averaged",
        "multibody_fraction",
        "energy_relative_drift",
        "simulated_time",
        "wall_seconds",
        "events",
        "substeps",
        "seed",
        "version",
    ] {
        assert!(!a[key].is_null(), "missing {key}");
    }
    assert_eq!(a["mode"], "hybrid");
    assert!(a["contacts"].as_u64().unwrap() > 500);
    // Same seed, same numbers (only wall-clock fields may differ).
    let dir2 = tempfile::tempdir().unwrap();
    let mut b = run(dir2.path(), "hybrid");
    let mut a = a;
    for v in [&mut a, &mut b] {
        v["wall_seconds"] = serde_json::Value::Null;
        v["statistics"]["loop_seconds"] = serde_json::Value::Null;
    }
    assert_eq!(a, b);
}

#[test]
fn hard_mode_runs_and_reports_psi_three_halves() {
    let dir = tempfile::tempdir().unwrap();
    let s = run(dir.path(), "hard");
    assert_eq!(s["mode"], "hard");
    assert_eq!(s["psi"].as_f64().unwrap(), 1.5);
    assert!(s["energy_relative_drift"].as_f64().unwrap().abs() < 1e-12);
}

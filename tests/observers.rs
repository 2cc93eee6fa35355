//! The observer interface end to end (issue: observers): every mode writes
//! the same files and summary keys; event-driven samples fall exactly on
//! their due times; a DEM summary does not depend on the thread count; a
//! run killed mid-way leaves only complete files.

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

const SCENE: &str = r#"
version = 1
[box]
n_particles = 300
volume_fraction = 0.15
[initial]
temperature_star = 1e-4
seed = 21
[engine]
substeps = 30
dem_steps_per_contact = 30
[run]
equilibrate = { free_times = 2 }
duration = { free_times = 6 }
[output]
sample_every = { free_times = 0.5 }
profile_axis = "z"
trajectory = true
contacts = true
"#;

fn softgran(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_softgran"))
        .args(args)
        .output()
        .unwrap()
}

fn run(dir: &Path, mode: &str, extra: &[&str]) -> (std::path::PathBuf, serde_json::Value) {
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, SCENE).unwrap();
    let out = dir.join(format!("out-{mode}-{}", extra.len()));
    let mut args = vec![
        "run",
        scene.to_str().unwrap(),
        "--mode",
        mode,
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let result = softgran(&args);
    assert!(
        result.status.success(),
        "{mode}: {}",
        String::from_utf8_lossy(&result.stderr)
    );
    let summary =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    (out, summary)
}

fn files(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

fn rows(path: &Path) -> Vec<Vec<String>> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect()
}

#[test]
fn every_mode_writes_the_same_files_and_keys() {
    let dir = tempfile::tempdir().unwrap();
    let (dem_out, dem) = run(dir.path(), "dem", &[]);
    let (hyb_out, hybrid) = run(dir.path(), "hybrid", &[]);
    let expected = [
        "contacts.csv",
        "manifest.json",
        "profiles.csv",
        "summary.json",
        "timeseries.csv",
        "trajectory",
    ];
    assert_eq!(files(&dem_out), expected);
    assert_eq!(files(&hyb_out), expected);
    for name in ["timeseries.csv", "profiles.csv", "contacts.csv"] {
        let header = |d: &Path| {
            std::fs::read_to_string(d.join(name))
                .unwrap()
                .lines()
                .next()
                .unwrap()
                .to_string()
        };
        assert_eq!(header(&dem_out), header(&hyb_out), "{name}");
    }
    // The same top-level keys, apart from the mode extras.
    let keys = |v: &serde_json::Value| {
        let mut k: Vec<String> = v.as_object().unwrap().keys().cloned().collect();
        k.sort();
        k
    };
    let dem_only = [
        "dt",
        "dt_rule",
        "steps_per_contact_time",
        "steps",
        "equilibration_steps",
        "particle_steps_per_second",
        "threads",
        "energy_max_relative_deviation",
        "enskog_mean_free_time",
        "contact_time",
        "skin",
        "neighbour_rebuilds",
    ];
    let event_only = ["statistics", "stale_events"];
    let common = |v: &serde_json::Value| {
        keys(v)
            .into_iter()
            .filter(|k| !dem_only.contains(&k.as_str()) && !event_only.contains(&k.as_str()))
            .collect::<Vec<_>>()
    };
    assert_eq!(common(&dem), common(&hybrid));
    // Both measure the same gas: t_f and t_c/t_f agree within 4 σ (two
    // independent runs from one seed diverge quickly at this density).
    for key in ["mean_free_time", "tc_over_tf", "z"] {
        let (a, b) = (dem[key].as_f64().unwrap(), hybrid[key].as_f64().unwrap());
        let sa = dem[format!("{key}_stderr")].as_f64().unwrap();
        let sb = hybrid[format!("{key}_stderr")].as_f64().unwrap();
        assert!(
            (a - b).abs() < 4.0 * (sa * sa + sb * sb).sqrt(),
            "{key}: {a} ± {sa} vs {b} ± {sb}"
        );
    }
    // Every contact row names both bodies and lies in the measured stretch;
    // the log holds exactly the summary's pair and wall contacts.
    for (out, s) in [(&dem_out, &dem), (&hyb_out, &hybrid)] {
        let log = rows(&out.join("contacts.csv"));
        let pairs = log.iter().filter(|r| !r[1].starts_with("wall")).count() as u64;
        assert_eq!(pairs, s["contacts"].as_u64().unwrap());
        assert_eq!(
            log.len() as u64 - pairs,
            s["wall_contacts"].as_u64().unwrap()
        );
        for r in &log {
            assert_eq!(r.len(), 8);
            let (start, end): (f64, f64) = (r[2].parse().unwrap(), r[3].parse().unwrap());
            assert!(end >= start);
        }
        // Histograms count every pair contact once.
        let h = &s["duration_histogram"];
        let total: u64 = h["counts"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c.as_u64().unwrap())
            .sum::<u64>()
            + h["overflow"].as_u64().unwrap();
        assert_eq!(total, s["contacts"].as_u64().unwrap());
    }
}

#[test]
fn event_driven_samples_fall_on_their_due_times() {
    let dir = tempfile::tempdir().unwrap();
    let (out, summary) = run(dir.path(), "hybrid", &[]);
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    let every = 0.5 * manifest["derived"]["mean_free_time"].as_f64().unwrap();
    let measured: Vec<f64> = rows(&out.join("timeseries.csv"))
        .iter()
        .filter(|r| r[1] == "1")
        .map(|r| r[0].parse().unwrap())
        .collect();
    assert!(measured.len() >= 12, "{}", measured.len());
    for w in measured.windows(2) {
        assert!(
            ((w[1] - w[0]) / every - 1.0).abs() < 1e-9,
            "{} vs {every}",
            w[1] - w[0]
        );
    }
    // The measured stretch is exactly the requested six free times.
    let tau = summary["measured_time"].as_f64().unwrap();
    assert!((tau / (12.0 * every) - 1.0).abs() < 1e-12, "{tau}");
}

#[test]
fn a_dem_summary_does_not_depend_on_the_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let (_, mut one) = run(dir.path(), "dem", &["--threads", "1"]);
    let (_, mut two) = run(
        dir.path(),
        "dem",
        &["--threads", "2", "--set", "output.trajectory=false"],
    );
    for v in [&mut one, &mut two] {
        for key in ["wall_seconds", "particle_steps_per_second", "threads"] {
            v[key] = serde_json::Value::Null;
        }
    }
    assert_eq!(one, two);
}

#[test]
fn a_killed_run_leaves_only_complete_files() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("long.toml");
    // A run of several seconds that checkpoints its files every twentieth.
    std::fs::write(
        &scene,
        SCENE
            .replace("n_particles = 300", "n_particles = 3000")
            .replace(
                "duration = { free_times = 6 }",
                "duration = { free_times = 400 }",
            ),
    )
    .unwrap();
    let out = dir.path().join("out");
    let mut child = Command::new(env!("CARGO_BIN_EXE_softgran"))
        .args([
            "run",
            scene.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let clock = Instant::now();
    // Wait for the first measured checkpoint (rows of phase 1), then kill.
    loop {
        std::thread::sleep(Duration::from_millis(50));
        let series = std::fs::read_to_string(out.join("timeseries.csv")).unwrap_or_default();
        if series.lines().any(|l| l.split(',').nth(1) == Some("1")) {
            break;
        }
        assert!(
            clock.elapsed() < Duration::from_secs(120),
            "no checkpoint after two minutes"
        );
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended too soon"
        );
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(!out.join("summary.json").exists());
    for name in files(&out) {
        if name.starts_with('.') || name == "trajectory" {
            continue; // a temporary of the write in progress, never a result
        }
        let text = std::fs::read_to_string(out.join(&name)).unwrap();
        assert!(text.ends_with('\n'), "{name} ends mid-line");
        if name.ends_with(".json") {
            serde_json::from_str::<serde_json::Value>(&text).unwrap();
        } else {
            let width = text.lines().next().unwrap().split(',').count();
            for line in text.lines() {
                assert_eq!(line.split(',').count(), width, "{name}: {line}");
            }
        }
    }
    for frame in files(&out.join("trajectory")) {
        if frame.starts_with('.') {
            continue;
        }
        let text = std::fs::read_to_string(out.join("trajectory").join(&frame)).unwrap();
        let n: usize = text.lines().next().unwrap().trim().parse().unwrap();
        assert_eq!(text.lines().count(), n + 2, "{frame}");
    }
}

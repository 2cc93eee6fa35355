//! `softgran check` on the paper's parameters.

use std::process::Command;

fn check(args: &[&str]) -> (i32, String, String) {
    let scene = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/good/paper_piston.toml"
    );
    let out = Command::new(env!("CARGO_BIN_EXE_softgran"))
        .arg("check")
        .arg(scene)
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn paper_piston_parameter_to_three_digits() {
    let (code, text, _) = check(&[]);
    assert_eq!(code, 0);
    let line = text
        .lines()
        .find(|l| l.contains("m u_w^2/Gamma"))
        .expect("piston line");
    let value: f64 = line.rsplit('=').next().unwrap().trim().parse().unwrap();
    assert_eq!(format!("{value:.2e}"), "5.58e-3", "{line}");
    assert!(text.contains("DEM time step"));
    assert!(text.contains("start at rest"));
}

#[test]
fn json_output_has_the_derived_constants() {
    let (code, text, _) = check(&["--json", "--set", "engine.dem_steps_per_contact=100"]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let d = &v["derived"];
    for key in [
        "mass",
        "stiffness",
        "wall_stiffness",
        "gamma",
        "box_lengths",
        "volume_fraction",
        "reduced_density",
        "temperature",
        "t_star",
        "mean_impact_speed",
        "peak_overlap_over_diameter",
        "contact_time",
        "mean_free_time",
        "tc_over_tf",
        "tc_over_tf_eq26",
        "dem_dt",
        "dem_dt_rule",
        "piston_parameter",
        "estimated_memory_bytes",
    ] {
        assert!(!d[key].is_null(), "missing {key}");
    }
    assert_eq!(v["scene"]["engine"]["dem_steps_per_contact"], 100);
    assert_eq!(d["dem_dt_rule"], "twice_piston_speed");
    let pi = d["piston_parameter"].as_f64().unwrap();
    assert!((pi - 5.5836900679e-3).abs() < 1e-12);
}

#[test]
fn help_is_available_everywhere() {
    for args in [
        vec!["--help"],
        vec!["check", "--help"],
        vec!["run", "--help"],
        vec!["theory", "--help"],
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_softgran"))
            .args(&args)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(0), "{args:?}");
        assert!(
            String::from_utf8_lossy(&out.stdout).contains("Usage"),
            "{args:?}"
        );
    }
}

//! `softgran theory …` end to end: the built binary, its JSON keys and
//! values, and exit code 2 on bad input (never a panic).

use std::process::{Command, Output};

fn softgran(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_softgran"))
        .args(args)
        .output()
        .expect("run softgran")
}

fn json(args: &[&str]) -> serde_json::Value {
    let out = softgran(args);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{args:?}: stderr {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).expect("utf-8 stdout");
    assert_eq!(
        text.trim().lines().count(),
        1,
        "one JSON object per call: {text}"
    );
    serde_json::from_str(text.trim()).expect("valid JSON")
}

fn f(v: &serde_json::Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("key {key} missing or not a number in {v}"))
}

fn close(got: f64, want: f64, tol: f64) {
    assert!(((got - want) / want).abs() < tol, "{got} vs {want}");
}

#[test]
fn eos_keys_and_values() {
    let v = json(&["theory", "eos", "--nu", "0.3", "--tstar", "1e-4"]);
    for key in [
        "nu",
        "t_star",
        "zeta",
        "z",
        "psi",
        "a_excess",
        "z_hard_sphere",
    ] {
        assert!(v[key].is_number(), "missing {key}");
    }
    // Reference row nu = 0.3, T* = 1e-4 of shared/physics/eos.csv.
    close(f(&v, "zeta"), 0.974171144411, 1e-10);
    close(f(&v, "z"), 3.61415865407, 1e-10);
    close(f(&v, "psi"), 1.55895862883, 1e-10);
    close(f(&v, "a_excess"), 1.7340922388, 1e-10);
    close(f(&v, "z_hard_sphere"), 3.93440233236, 1e-10);
    assert!(v.get("z_paper_fd").is_none());
    let p = json(&[
        "theory",
        "eos",
        "--nu",
        "0.3",
        "--tstar",
        "1e-4",
        "--paper-fd",
    ]);
    close(f(&p, "z_paper_fd"), 3.62712171482, 1e-9);
    close(f(&p, "psi_paper_fd"), 1.5587726161, 1e-9);
}

#[test]
fn shock_keys_and_values() {
    let v = json(&["theory", "shock", "--nu0", "0.1", "--param", "5.58e-3"]);
    // Reference row Pi = 0.00558, nu0 = 0.1 of shock.csv.
    close(f(&v, "nu0"), 0.1, 1e-15);
    close(f(&v, "param"), 5.58e-3, 1e-15);
    close(f(&v, "nu1"), 0.235609783309, 1e-9);
    close(f(&v, "t1_star"), 0.00174335905336, 1e-9);
    close(f(&v, "density_ratio"), 2.35609783309, 1e-9);
    close(f(&v, "shock_speed_ratio"), 1.73740992397, 1e-9);
    close(f(&v, "temperature_ratio"), 0.937289813634, 1e-9);
    close(f(&v, "elastic_energy_fraction"), 0.0627101863662, 1e-9);
    close(f(&v["hard_sphere"], "density_ratio"), 2.15924072254, 1e-9);
    close(
        f(&v["hard_sphere"], "shock_speed_ratio"),
        1.86263360194,
        1e-9,
    );
    close(f(&v["goldshtein"], "density_ratio"), 2.20907835704, 1e-9);
    close(
        f(&v["goldshtein"], "shock_speed_ratio"),
        1.82707625538,
        1e-9,
    );
}

#[test]
fn goldshtein_is_null_past_its_close_packing() {
    let v = json(&["theory", "shock", "--nu0", "0.65", "--param", "5.58e-5"]);
    assert!(v["goldshtein"]["density_ratio"].is_null());
    assert!(v["hard_sphere"]["density_ratio"].is_number());
}

#[test]
fn sound_keys_and_values() {
    let v = json(&["theory", "sound", "--nu", "0.3", "--tstar", "1e-4"]);
    close(f(&v, "a_over_sqrt_t"), 4.06590321674, 1e-9);
    close(f(&v, "a_hard_sphere_over_sqrt_t"), 4.51196080026, 1e-10);
    close(f(&v, "nu"), 0.3, 1e-15);
    close(f(&v, "t_star"), 1e-4, 1e-15);
}

#[test]
fn contact_time_keys_and_values() {
    let v = json(&["theory", "contact-time", "--nu", "0.1", "--tstar", "1e-4"]);
    close(f(&v, "eq26"), 0.0683791306355, 1e-10);
    close(f(&v, "eq26_exact_constant"), 0.0686860748216, 1e-10);
    close(f(&v, "flux_averaged"), 0.0693375182688, 1e-10);
    close(f(&v, "nu"), 0.1, 1e-15);
    close(f(&v, "t_star"), 1e-4, 1e-15);
}

#[test]
fn bad_input_exits_with_code_2_and_says_why() {
    let cases: &[&[&str]] = &[
        &["theory", "eos", "--nu", "0.8", "--tstar", "1e-4"],
        &["theory", "eos", "--nu", "0", "--tstar", "1e-4"],
        &["theory", "eos", "--nu", "-0.1", "--tstar", "1e-4"],
        &["theory", "eos", "--nu", "nan", "--tstar", "1e-4"],
        &["theory", "eos", "--nu", "0.3", "--tstar", "0"],
        &["theory", "eos", "--nu", "0.3", "--tstar", "-1e-4"],
        &["theory", "eos", "--nu", "0.3", "--tstar", "inf"],
        &["theory", "eos", "--nu", "abc", "--tstar", "1e-4"],
        &["theory", "eos", "--nu", "0.3"],
        &["theory", "sound", "--nu", "0.74", "--tstar", "1e-4"],
        &["theory", "contact-time", "--nu", "0.1", "--tstar", "NaN"],
        &["theory", "shock", "--nu0", "0.1", "--param", "0"],
        &["theory", "shock", "--nu0", "1.5", "--param", "1e-3"],
        &["theory", "shock", "--nu0", "0.1", "--param", "x"],
        &["theory", "nonsense"],
    ];
    for args in cases {
        let out = softgran(args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
        assert!(out.stdout.is_empty(), "{args:?}: wrote to stdout");
    }
    let out = softgran(&["theory", "eos", "--nu", "0.8", "--tstar", "1e-4"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("--nu") && stderr.contains("must be in (0, 0.74), got 0.8"),
        "{stderr}"
    );
}

#[test]
fn solver_failure_is_an_error_not_a_panic() {
    // Valid input where the theory has no answer: exit 1 with a message.
    let out = softgran(&["theory", "eos", "--nu", "0.7", "--tstar", "1e3"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("no minimum"), "{stderr}");
    assert!(!stderr.contains("panicked"));
}

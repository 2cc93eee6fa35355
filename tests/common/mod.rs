//! Shared helpers of the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// Path of a reference table: `../shared/physics/NAME` beside the checkout
/// when present, else the identical copy under `tests/data/physics/`.
pub fn physics_table(name: &str) -> PathBuf {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let shared = root.join("../shared/physics").join(name);
    if shared.exists() {
        shared
    } else {
        root.join("tests/data/physics").join(name)
    }
}

/// Rows of `primitives.csv` as (quantity, parameter, x, value).
pub fn primitives() -> Vec<(String, String, String, f64)> {
    let mut reader =
        csv::Reader::from_path(physics_table("primitives.csv")).expect("primitives.csv");
    reader
        .records()
        .map(|r| {
            let r = r.expect("csv record");
            (
                r[0].to_string(),
                r[1].to_string(),
                r[2].to_string(),
                r[3].parse::<f64>().expect("value"),
            )
        })
        .collect()
}

/// Relative difference |a − b| / |b| (absolute when b = 0).
pub fn rel(a: f64, b: f64) -> f64 {
    if b == 0.0 {
        a.abs()
    } else {
        ((a - b) / b).abs()
    }
}

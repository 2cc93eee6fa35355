//! Shared helpers of the theory tests: loading the reference CSV files.
//!
//! The reference values live in `shared/physics/` beside the crate
//! (`CARGO_MANIFEST_DIR/../shared/physics`); a verbatim copy is kept under
//! `tests/data/physics/` so the tests also run from a lone checkout.

#![allow(dead_code)]

use std::collections::HashMap;
use std::path::PathBuf;

/// The shared reference directory, if present.
pub fn shared_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/physics")
}

/// The in-repository copy.
pub fn copy_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/physics")
}

/// Path of reference file `name`: the shared one when it exists, else the copy.
pub fn reference_path(name: &str) -> PathBuf {
    let shared = shared_dir().join(name);
    if shared.exists() {
        shared
    } else {
        copy_dir().join(name)
    }
}

/// One CSV row, column name -> raw text.
pub type Row = HashMap<String, String>;

/// All rows of reference file `name`.
pub fn rows(name: &str) -> Vec<Row> {
    let path = reference_path(name);
    let mut reader = csv::Reader::from_path(&path)
        .unwrap_or_else(|e| panic!("cannot open {}: {e}", path.display()));
    let headers = reader.headers().expect("CSV headers").clone();
    let rows: Vec<Row> = reader
        .records()
        .map(|r| {
            let r = r.expect("CSV record");
            headers
                .iter()
                .zip(r.iter())
                .map(|(h, v)| (h.to_string(), v.to_string()))
                .collect()
        })
        .collect();
    assert!(!rows.is_empty(), "{} has no rows", path.display());
    rows
}

/// Column `key` of `row` as f64.
pub fn num(row: &Row, key: &str) -> f64 {
    let text = row
        .get(key)
        .unwrap_or_else(|| panic!("missing column {key}"));
    text.trim()
        .parse()
        .unwrap_or_else(|_| panic!("column {key}: not a number: {text:?}"))
}

/// Relative difference |a − b| / |b| (absolute when b = 0).
pub fn rel(a: f64, b: f64) -> f64 {
    if b == 0.0 {
        a.abs()
    } else {
        ((a - b) / b).abs()
    }
}

/// Tracks the worst relative error of one named quantity over a file.
#[derive(Debug)]
pub struct Worst {
    pub name: &'static str,
    pub tolerance: f64,
    pub worst: f64,
    pub at: String,
    pub count: usize,
}

impl Worst {
    pub fn new(name: &'static str, tolerance: f64) -> Self {
        Self {
            name,
            tolerance,
            worst: 0.0,
            at: String::new(),
            count: 0,
        }
    }

    /// Records `got` against `want` at `label`.
    pub fn check(&mut self, got: f64, want: f64, label: impl Into<String>) {
        let e = rel(got, want);
        self.count += 1;
        assert!(
            got.is_finite(),
            "{}: non-finite at {}",
            self.name,
            label.into()
        );
        if e > self.worst || e.is_nan() {
            self.worst = e;
            self.at = label.into();
        }
    }

    /// Prints the summary and fails if the worst error is above tolerance.
    pub fn finish(&self) {
        println!(
            "{:<34} n = {:>3}  worst rel = {:.2e}  (tol {:.0e})  at {}",
            self.name, self.count, self.worst, self.tolerance, self.at
        );
        assert!(self.count > 0, "{}: nothing compared", self.name);
        assert!(
            self.worst <= self.tolerance,
            "{}: worst relative error {:e} > {:e} at {}",
            self.name,
            self.worst,
            self.tolerance,
            self.at
        );
    }
}

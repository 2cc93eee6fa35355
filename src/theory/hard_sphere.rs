//! Hard-sphere reference quantities (Percus–Yevick).

/// PY contact value g(1) = (1 + ν/2) / (1 − ν)² [–] (Eq. 24 with Eq. 13 at x = 1).
pub fn contact_value_py(volume_fraction: f64) -> f64 {
    let nu = volume_fraction;
    (1.0 + 0.5 * nu) / ((1.0 - nu) * (1.0 - nu))
}

//! Validation of `softgran::theory` against the independent reference values
//! of `shared/physics/*.csv`, read from `CARGO_MANIFEST_DIR/../shared/physics`
//! or, when that is absent, from the verbatim copy in `tests/data/physics/`.
//! Every row of every file is compared.
//!
//! Tolerances (relative): z, ψ, ζ_m, A^e* 1e-7; shock 1e-6; sound 1e-6;
//! contact time 1e-9; primitives 1e-9 (the files carry 12 significant
//! digits). The paper-FD columns are reproduced with the paper's 1 %
//! forward differences to 1e-9: A^e* of the two implementations agrees to
//! ~4e-12 relative (12 printed digits), and a forward difference with step
//! 0.01 divides that error by 0.01, so ~1e-9 is what agreement can mean
//! (measured: 2e-11 at worst). The central 1 % columns likewise (1e-8).

use softgran::material::Material;
use softgran::theory::eos::{self, Derivative};
use softgran::theory::{contact_time, hard_sphere, perturbation, shock, sound};
use std::collections::HashMap;
use std::path::PathBuf;

#[test]
fn data_copy_is_identical_to_the_shared_files() {
    let names = [
        "eos.csv",
        "shock.csv",
        "sound.csv",
        "contact_time.csv",
        "primitives.csv",
    ];
    let shared = shared_dir();
    let copy = copy_dir();
    for name in names {
        let local = std::fs::read(copy.join(name)).expect("tests/data/physics copy exists");
        if let Ok(reference) = std::fs::read(shared.join(name)) {
            assert_eq!(
                local, reference,
                "tests/data/physics/{name} differs from shared/physics"
            );
        }
    }
}

#[test]
fn equation_of_state_rows() {
    let mut zeta = Worst::new("eos zeta_min", 1e-7);
    let mut nu_h = Worst::new("eos nu_h", 1e-7);
    let mut a = Worst::new("eos A_e_star", 1e-7);
    let mut z = Worst::new("eos z (envelope)", 1e-7);
    let mut psi = Worst::new("eos psi (envelope)", 1e-7);
    let mut z0 = Worst::new("eos z0_hardsphere_at_nu", 1e-10);
    let mut zc = Worst::new("eos z central 1% FD", 1e-8);
    let mut psic = Worst::new("eos psi central 1% FD", 1e-8);
    let mut zf = Worst::new("eos z paper FD", 1e-9);
    let mut psif = Worst::new("eos psi paper FD", 1e-9);
    let mut zh = Worst::new("eos z central 2e-5 vs exact", 1e-9);
    let mut psih = Worst::new("eos psi central 2e-5 vs exact", 1e-9);
    for row in rows("eos.csv") {
        let (n, t) = (num(&row, "nu"), num(&row, "Tstar"));
        let label = format!("nu={n} T*={t}");
        let p = eos::state_point(n, t, Derivative::Envelope).unwrap();
        zeta.check(p.zeta, num(&row, "zeta_min"), &label);
        nu_h.check(p.reference_packing, num(&row, "nu_h"), &label);
        a.check(p.excess_free_energy, num(&row, "A_e_star"), &label);
        z.check(p.compressibility_factor, num(&row, "z"), &label);
        psi.check(p.energy_ratio, num(&row, "psi"), &label);
        z0.check(
            p.hard_sphere_compressibility_factor(),
            num(&row, "z0_hardsphere_at_nu"),
            &label,
        );
        let c = eos::state_point(
            n,
            t,
            Derivative::Central {
                relative_step: 0.01,
            },
        )
        .unwrap();
        zc.check(
            c.compressibility_factor,
            num(&row, "z_FD_central1pct"),
            &label,
        );
        psic.check(c.energy_ratio, num(&row, "psi_FD_central1pct"), &label);
        let f = eos::state_point(n, t, Derivative::PaperForward).unwrap();
        zf.check(
            f.compressibility_factor,
            num(&row, "z_paperFD_fwd1pct"),
            &label,
        );
        psif.check(f.energy_ratio, num(&row, "psi_paperFD_fwd1pct"), &label);
        let h = eos::state_point(
            n,
            t,
            Derivative::Central {
                relative_step: eos::CENTRAL_STEP,
            },
        )
        .unwrap();
        zh.check(h.compressibility_factor, p.compressibility_factor, &label);
        psih.check(h.energy_ratio, p.energy_ratio, &label);
    }
    for w in [
        &zeta, &nu_h, &a, &z, &psi, &z0, &zc, &psic, &zf, &psif, &zh, &psih,
    ] {
        w.finish();
    }
}

#[test]
fn polynomial_rdf_flag_rows() {
    // The 1 % flag of Fig. 2: every row's flag must agree, and the deviation
    // itself must match where it is large enough to be meaningful.
    let mut dev = Worst::new("eos g13_maxreldev (>1e-8)", 1e-4);
    for row in rows("eos.csv") {
        let (n, t) = (num(&row, "nu"), num(&row, "Tstar"));
        let p = eos::state_point(n, t, Derivative::Envelope).unwrap();
        let want = num(&row, "g13_maxreldev_vs_exactPY");
        let got = p.polynomial_rdf_deviation();
        if want > 1e-8 {
            dev.check(got, want, format!("nu={n} T*={t}"));
        }
        let flag = num(&row, "g13_within_1pct") == 1.0;
        assert_eq!(got < 0.01, flag, "nu={n} T*={t}: deviation {got}");
    }
    dev.finish();
}

#[test]
fn shock_rows() {
    let tol = 1e-6;
    let mut w = [
        Worst::new("shock nu1", tol),
        Worst::new("shock T1star", tol),
        Worst::new("shock z1", tol),
        Worst::new("shock psi1", tol),
        Worst::new("shock rho1/rho0", tol),
        Worst::new("shock Us/uw", tol),
        Worst::new("shock 3T1/uw^2", tol),
        Worst::new("shock elastic fraction", tol),
        Worst::new("shock zeta1", tol),
        Worst::new("shock HS PY rho ratio", tol),
        Worst::new("shock HS PY Us/uw", tol),
        Worst::new("shock Goldshtein rho ratio", tol),
        Worst::new("shock Goldshtein Us/uw", tol),
        Worst::new("shock paper FD rho ratio", 1e-9),
        Worst::new("shock paper FD Us/uw", 1e-9),
        Worst::new("shock paper FD 3T1/uw^2", 1e-9),
    ];
    for row in rows("shock.csv") {
        let (pi, nu0) = (num(&row, "Pi_mpuw2_over_Gamma"), num(&row, "nu0"));
        let label = format!("Pi={pi} nu0={nu0}");
        let s = shock::strong_shock(nu0, pi, Derivative::Envelope).unwrap();
        let hs = shock::hard_sphere_shock(nu0).unwrap();
        let gs = shock::goldshtein_shock(nu0).unwrap();
        let fd = shock::strong_shock(nu0, pi, Derivative::PaperForward).unwrap();
        let pairs = [
            (s.volume_fraction, "nu1"),
            (s.t_star, "T1star"),
            (s.compressibility_factor, "z1"),
            (s.energy_ratio, "psi1"),
            (s.density_ratio(), "rho1_over_rho0"),
            (s.shock_speed_ratio(), "Us_over_uw"),
            (s.temperature_ratio(), "three_T1_over_uw2"),
            (s.elastic_energy_fraction(), "elastic_energy_fraction"),
            (s.zeta, "zeta1"),
            (hs.density_ratio, "rho1_over_rho0_HS_PY"),
            (hs.shock_speed_ratio, "Us_over_uw_HS_PY"),
            (gs.density_ratio, "rho1_over_rho0_Goldshtein"),
            (gs.shock_speed_ratio, "Us_over_uw_Goldshtein"),
            (fd.density_ratio(), "rho1_over_rho0_paperFD"),
            (fd.shock_speed_ratio(), "Us_over_uw_paperFD"),
            (fd.temperature_ratio(), "three_T1_over_uw2_paperFD"),
        ];
        for (k, (got, key)) in pairs.into_iter().enumerate() {
            w[k].check(got, num(&row, key), &label);
        }
        let flag = num(&row, "g13_within_1pct") == 1.0;
        assert_eq!(s.polynomial_rdf_deviation() < 0.01, flag, "{label}");
    }
    for x in &w {
        x.finish();
    }
}

#[test]
fn sound_rows() {
    let tol = 1e-6;
    let mut a = Worst::new("sound a/sqrtT", tol);
    let mut hs = Worst::new("sound HS eq56", 1e-10);
    let mut ndz = Worst::new("sound nu dz/dnu", tol);
    let mut tdz = Worst::new("sound T dz/dT", tol);
    let mut tdp = Worst::new("sound T dpsi/dT", tol);
    let mut y = Worst::new("sound Y", tol);
    let mut fd = Worst::new("sound a/sqrtT paper FD", 1e-9);
    for row in rows("sound.csv") {
        let (n, t) = (num(&row, "nu"), num(&row, "Tstar"));
        let label = format!("nu={n} T*={t}");
        let s = sound::sound_speed(n, t, Derivative::Envelope).unwrap();
        a.check(s.a_over_sqrt_t, num(&row, "a_over_sqrtT"), &label);
        hs.check(
            sound::hard_sphere_sound_speed(n),
            num(&row, "a_over_sqrtT_HS_eq56"),
            &label,
        );
        ndz.check(s.nu_dz_dnu, num(&row, "nu_dz_dnu"), &label);
        tdz.check(s.t_dz_dt, num(&row, "T_dz_dT"), &label);
        tdp.check(s.t_dpsi_dt, num(&row, "T_dpsi_dT"), &label);
        y.check(s.y, num(&row, "Y_eq55"), &label);
        let f = sound::sound_speed(n, t, Derivative::PaperForward).unwrap();
        fd.check(f.a_over_sqrt_t, num(&row, "a_over_sqrtT_paperFD"), &label);
    }
    for w in [&a, &hs, &ndz, &tdz, &tdp, &y, &fd] {
        w.finish();
    }
}

#[test]
fn contact_time_rows() {
    let tol = 1e-9;
    let mut g = Worst::new("contact g_PY_contact", tol);
    let mut p = Worst::new("contact eq26 21.0", tol);
    let mut e = Worst::new("contact eq26 exact constant", tol);
    let mut f = Worst::new("contact flux averaged", tol);
    let mut cs = Worst::new("contact 21.0 with CS contact", tol);
    for row in rows("contact_time.csv") {
        let (n, t) = (num(&row, "nu"), num(&row, "Tstar"));
        let label = format!("nu={n} T*={t}");
        let r = contact_time::ratios(n, t);
        g.check(
            hard_sphere::contact_value_py(n),
            num(&row, "g_PY_contact"),
            &label,
        );
        p.check(r.paper, num(&row, "tc_over_tf_eq26_21.0"), &label);
        e.check(
            r.exact_constant,
            num(&row, "tc_over_tf_exact_const_21.094266"),
            &label,
        );
        f.check(
            r.flux_averaged,
            num(&row, "tc_over_tf_fluxweighted_21.294332"),
            &label,
        );
        let cs_value = contact_time::PAPER_CONSTANT
            * n
            * hard_sphere::contact_value_carnahan_starling(n)
            * t.powf(0.4);
        cs.check(cs_value, num(&row, "tc_over_tf_21.0_CS_contact"), &label);
    }
    for w in [&g, &p, &e, &f, &cs] {
        w.finish();
    }
}

/// Parses `T*=<value>` out of a primitives.csv quantity name.
fn t_star_in(name: &str) -> f64 {
    let start = name.find("T*=").expect("T*= in name") + 3;
    let rest = &name[start..];
    let end = rest.find(')').unwrap_or(rest.len());
    rest[..end].parse().expect("T* value")
}

#[test]
fn primitive_rows() {
    let mut w = Worst::new("primitives (all theory rows)", 1e-9);
    let mut seen = std::collections::BTreeSet::new();
    for row in rows("primitives.csv") {
        let q = row["quantity"].clone();
        let col2 = row["eta_or_nu_or_E"].trim().to_string();
        let col3 = row["x_or_zeta"].trim().to_string();
        let a: f64 = col2.parse().unwrap_or(f64::NAN);
        let b: f64 = col3.parse().unwrap_or(f64::NAN);
        let want = num(&row, "value");
        let label = format!("{q} [{col2}; {col3}]");
        let family = q.split(['(', '_']).next().unwrap_or("").to_string();
        let got = match q.as_str() {
            "z0" => hard_sphere::compressibility_factor(a),
            "dz0" => hard_sphere::compressibility_factor_slope(a),
            "A_hs" => hard_sphere::excess_free_energy(a),
            "g_contact_py" => hard_sphere::contact_value_py(a),
            "g13" => hard_sphere::rdf_polynomial(b, a),
            "g_py_exact" => hard_sphere::rdf_exact_py(b, a).unwrap(),
            "M2" => perturbation::moment(2, b),
            "M3" => perturbation::moment(3, b),
            "M5" => perturbation::moment(5, b),
            "J(zeta;eta)" => perturbation::reduced_integral(b, a).value,
            "I(zeta;eta)=J/zeta^3" => perturbation::integral(b, a),
            "C_HERTZ" => softgran::hertz::DURATION_CONSTANT,
            "C23" => contact_time::impact_constant(),
            "C26A" => contact_time::dimensional_constant(),
            "C26B" => contact_time::exact_constant(),
            "KAPPA_FLUX" => contact_time::flux_average_factor(),
            _ if q.starts_with("F_trial") => perturbation::trial(a, t_star_in(&q), b).free_energy,
            _ if q.starts_with("dF_trial") => perturbation::trial(a, t_star_in(&q), b).slope,
            _ if q.starts_with("zeta_min") => {
                perturbation::minimise(a, t_star_in(&q)).unwrap().zeta()
            }
            _ if q.starts_with("A_e_star") => perturbation::minimise(a, t_star_in(&q))
                .unwrap()
                .excess_free_energy(),
            _ if q.starts_with("dem_") => {
                let material = Material {
                    youngs_modulus: a,
                    ..Material::default()
                };
                let c = material.constants();
                match q.as_str() {
                    "dem_Pi" => c.piston_parameter(2.5),
                    "dem_m_p" => c.mass,
                    "dem_Gamma" => c.gamma,
                    _ if q.starts_with("dem_tc_v") => c.pair.duration(q[8..].parse().unwrap()),
                    _ if q.starts_with("dem_deltam_over_R_v") => {
                        c.pair.peak_overlap(q[19..].parse().unwrap()) / c.radius
                    }
                    _ => panic!("unknown primitive {q}"),
                }
            }
            _ => panic!("unknown primitive {q}"),
        };
        seen.insert(family);
        w.check(got, want, label);
    }
    println!("families compared: {seen:?}");
    w.finish();
}

#[test]
fn shock_solution_satisfies_the_conservation_laws() {
    // Eqs. 30–32 in units u_w = 1, ρ_p = 1 (so T₁ = T₁*/Π): every shock row.
    for row in rows("shock.csv") {
        let (pi, nu0) = (num(&row, "Pi_mpuw2_over_Gamma"), num(&row, "nu0"));
        let s = shock::strong_shock(nu0, pi, Derivative::Envelope).unwrap();
        let [mass, momentum, energy] = s.conservation_residuals();
        for (name, r) in [("mass", mass), ("momentum", momentum), ("energy", energy)] {
            assert!(r.abs() < 1e-10, "Pi={pi} nu0={nu0}: {name} residual {r:e}");
        }
    }
}

// ---- helpers: loading the reference CSV files ----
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

//! `softgran theory …`: the paper's theory on the command line, JSON on stdout.
//!
//! One JSON object per call. The key names are a contract with scripts:
//!
//! * `theory eos --nu ν --tstar T*` → `nu, t_star, zeta, z, psi, a_excess,
//!   z_hard_sphere` (+ `n_star, nu_h, elastic_energy_fraction,
//!   g13_max_rel_dev, g13_within_1pct`; with `--paper-fd` also
//!   `z_paper_fd, psi_paper_fd`);
//! * `theory shock --nu0 ν₀ --param Π` → `nu0, param, nu1, t1_star,
//!   density_ratio, shock_speed_ratio, temperature_ratio (= 3T₁/u_w²),
//!   elastic_energy_fraction, hard_sphere{density_ratio, shock_speed_ratio},
//!   goldshtein{…}` (+ `z1, psi1, zeta1, g13_within_1pct, newton_iterations`;
//!   `--paper-fd` adds `paper_fd{…}`; Goldshtein's values are null for
//!   ν₀ ≥ 0.64, where his g(ν) is not defined);
//! * `theory sound --nu ν --tstar T*` → `nu, t_star, a_over_sqrt_t,
//!   a_hard_sphere_over_sqrt_t` (+ `z, psi, y`; `--paper-fd` adds
//!   `a_over_sqrt_t_paper_fd`);
//! * `theory contact-time --nu ν --tstar T*` → `nu, t_star, eq26,
//!   eq26_exact_constant, flux_averaged` (+ `g_contact_py`).
//!
//! Every quantity is dimensionless. Bad arguments (ν outside (0, 0.74),
//! T* or Π not a finite positive number) are input errors (exit code 2);
//! a solver that fails is an internal error (exit code 1).

use serde_json::{Value, json};

use crate::error::InputError;
use crate::theory::eos::{self, Derivative};
use crate::theory::{contact_time, shock, sound};

/// Largest volume fraction accepted on the command line (just above random
/// close packing; the theory is meaningless past it).
pub const MAX_VOLUME_FRACTION: f64 = 0.74;

/// Arguments of `softgran theory`.
#[derive(Debug, clap::Args)]
pub struct TheoryArgs {
    #[command(subcommand)]
    command: TheoryCommand,
}

#[derive(Debug, clap::Subcommand)]
enum TheoryCommand {
    /// Equation of state: zeta_m, z, psi, A^e* (Eqs. 12-20).
    Eos(StateArgs),
    /// Strong piston shock into gas at rest (Eqs. 30-51).
    Shock(ShockArgs),
    /// Speed of sound a/sqrt(T) (Eqs. 52-56).
    Sound(StateArgs),
    /// Contact time over free time t_c/t_f (Eq. 26).
    ContactTime(StateArgs),
}

#[derive(Debug, clap::Args)]
struct StateArgs {
    /// Solid fraction nu [-], in (0, 0.74).
    #[arg(long, allow_hyphen_values = true)]
    nu: f64,
    /// Reduced temperature T* = m T / Gamma [-], > 0.
    #[arg(long = "tstar", allow_hyphen_values = true)]
    t_star: f64,
    /// Also report the paper's 1 % forward-difference values.
    #[arg(long)]
    paper_fd: bool,
}

#[derive(Debug, clap::Args)]
struct ShockArgs {
    /// Solid fraction ahead of the shock nu0 [-], in (0, 0.74).
    #[arg(long, allow_hyphen_values = true)]
    nu0: f64,
    /// Strong-shock parameter Pi = m u_w^2 / Gamma [-], > 0.
    #[arg(long, allow_hyphen_values = true)]
    param: f64,
    /// Also report the solution with the paper's 1 % forward differences.
    #[arg(long)]
    paper_fd: bool,
}

fn volume_fraction(key: &str, value: f64) -> Result<f64, InputError> {
    if value > 0.0 && value < MAX_VOLUME_FRACTION {
        Ok(value)
    } else {
        Err(InputError::new(
            "<command line>",
            key,
            format!("must be in (0, {MAX_VOLUME_FRACTION}), got {value}"),
        ))
    }
}

fn positive(key: &str, value: f64) -> Result<f64, InputError> {
    if value > 0.0 && value.is_finite() {
        Ok(value)
    } else {
        Err(InputError::new(
            "<command line>",
            key,
            format!("must be a finite number > 0, got {value}"),
        ))
    }
}

/// Runs `softgran theory`.
pub fn run(args: TheoryArgs) -> crate::Result<()> {
    let value = match args.command {
        TheoryCommand::Eos(a) => eos_json(&a)?,
        TheoryCommand::Shock(a) => shock_json(&a)?,
        TheoryCommand::Sound(a) => sound_json(&a)?,
        TheoryCommand::ContactTime(a) => contact_time_json(&a)?,
    };
    println!("{value}");
    Ok(())
}

fn eos_json(a: &StateArgs) -> crate::Result<Value> {
    let nu = volume_fraction("--nu", a.nu)?;
    let t_star = positive("--tstar", a.t_star)?;
    let p = eos::state_point(nu, t_star, Derivative::Envelope)?;
    let deviation = p.polynomial_rdf_deviation();
    let mut out = json!({
        "nu": nu,
        "t_star": t_star,
        "n_star": p.reduced_density(),
        "zeta": p.zeta,
        "nu_h": p.reference_packing,
        "z": p.compressibility_factor,
        "psi": p.energy_ratio,
        "a_excess": p.excess_free_energy,
        "elastic_energy_fraction": p.elastic_energy_fraction(),
        "z_hard_sphere": p.hard_sphere_compressibility_factor(),
        "g13_max_rel_dev": deviation,
        "g13_within_1pct": deviation < 0.01,
    });
    if a.paper_fd {
        let f = eos::state_point(nu, t_star, Derivative::PaperForward)?;
        out["z_paper_fd"] = json!(f.compressibility_factor);
        out["psi_paper_fd"] = json!(f.energy_ratio);
    }
    Ok(out)
}

fn ratios_json(r: Result<shock::ShockRatios, crate::theory::TheoryError>) -> Value {
    match r {
        Ok(r) => json!({
            "nu1": r.volume_fraction,
            "density_ratio": r.density_ratio,
            "shock_speed_ratio": r.shock_speed_ratio,
        }),
        Err(_) => json!({"nu1": null, "density_ratio": null, "shock_speed_ratio": null}),
    }
}

fn shock_json(a: &ShockArgs) -> crate::Result<Value> {
    let nu0 = volume_fraction("--nu0", a.nu0)?;
    let pi = positive("--param", a.param)?;
    let s = shock::strong_shock(nu0, pi, Derivative::Envelope)?;
    let mut out = json!({
        "nu0": nu0,
        "param": pi,
        "nu1": s.volume_fraction,
        "t1_star": s.t_star,
        "z1": s.compressibility_factor,
        "psi1": s.energy_ratio,
        "zeta1": s.zeta,
        "density_ratio": s.density_ratio(),
        "shock_speed_ratio": s.shock_speed_ratio(),
        "temperature_ratio": s.temperature_ratio(),
        "elastic_energy_fraction": s.elastic_energy_fraction(),
        "g13_within_1pct": s.polynomial_rdf_deviation() < 0.01,
        "newton_iterations": s.iterations,
        "hard_sphere": ratios_json(shock::hard_sphere_shock(nu0)),
        "goldshtein": ratios_json(shock::goldshtein_shock(nu0)),
    });
    if a.paper_fd {
        let f = shock::strong_shock(nu0, pi, Derivative::PaperForward)?;
        out["paper_fd"] = json!({
            "density_ratio": f.density_ratio(),
            "shock_speed_ratio": f.shock_speed_ratio(),
            "temperature_ratio": f.temperature_ratio(),
        });
    }
    Ok(out)
}

fn sound_json(a: &StateArgs) -> crate::Result<Value> {
    let nu = volume_fraction("--nu", a.nu)?;
    let t_star = positive("--tstar", a.t_star)?;
    let s = sound::sound_speed(nu, t_star, Derivative::Envelope)?;
    let mut out = json!({
        "nu": nu,
        "t_star": t_star,
        "a_over_sqrt_t": s.a_over_sqrt_t,
        "a_hard_sphere_over_sqrt_t": sound::hard_sphere_sound_speed(nu),
        "z": s.compressibility_factor,
        "psi": s.energy_ratio,
        "y": s.y,
    });
    if a.paper_fd {
        let f = sound::sound_speed(nu, t_star, Derivative::PaperForward)?;
        out["a_over_sqrt_t_paper_fd"] = json!(f.a_over_sqrt_t);
    }
    Ok(out)
}

fn contact_time_json(a: &StateArgs) -> crate::Result<Value> {
    let nu = volume_fraction("--nu", a.nu)?;
    let t_star = positive("--tstar", a.t_star)?;
    let r = contact_time::ratios(nu, t_star);
    Ok(json!({
        "nu": nu,
        "t_star": t_star,
        "g_contact_py": crate::theory::hard_sphere::contact_value_py(nu),
        "eq26": r.paper,
        "eq26_exact_constant": r.exact_constant,
        "flux_averaged": r.flux_averaged,
    }))
}

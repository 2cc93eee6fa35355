//! `softgran check SCENE`: validate and print the derived constants.

use crate::derived::Derived;
use crate::scene::Scene;

/// Arguments of `softgran check`.
#[derive(Debug, clap::Args)]
pub struct CheckArgs {
    #[command(flatten)]
    scene: super::SceneArgs,
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
}

/// Runs `softgran check`.
pub fn run(args: CheckArgs) -> crate::Result<()> {
    let scene = Scene::load(&args.scene.scene, &args.scene.overrides)?;
    let derived = Derived::new(&scene);
    if args.json {
        let value = serde_json::json!({ "scene": scene, "derived": derived });
        println!(
            "{}",
            serde_json::to_string_pretty(&value)
                .map_err(|e| crate::Error::Internal(e.to_string()))?
        );
    } else {
        print!("{}", report(&scene, &derived));
    }
    Ok(())
}

/// Human-readable report of a scene's derived constants.
pub fn report(scene: &Scene, d: &Derived) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let l = d.box_lengths;
    let _ = writeln!(s, "mode                      {}", scene.engine.mode.name());
    let _ = writeln!(s, "particles                 N = {}", d.n_particles);
    let _ = writeln!(s, "mass                      m = {:.6e} kg", d.mass);
    let _ = writeln!(
        s,
        "pair stiffness            k = {:.6e} N/m^1.5",
        d.stiffness
    );
    let _ = writeln!(
        s,
        "wall stiffness       k_wall = {:.6e} N/m^1.5",
        d.wall_stiffness
    );
    let _ = writeln!(s, "potential amplitude       Gamma = {:.6e} J", d.gamma);
    let _ = writeln!(
        s,
        "box lengths               {:.6e} x {:.6e} x {:.6e} m",
        l[0], l[1], l[2]
    );
    let _ = writeln!(s, "volume fraction           nu = {:.6}", d.volume_fraction);
    let _ = writeln!(s, "reduced density           n* = {:.6}", d.reduced_density);
    let _ = writeln!(
        s,
        "temperature               T = {:.6e} m^2/s^2",
        d.temperature
    );
    let _ = writeln!(s, "reduced temperature       T* = {:.6e}", d.t_star);
    if d.reference_temperature != d.temperature {
        let _ = writeln!(
            s,
            "time-unit temperature     T_ref = {:.6e} m^2/s^2 (u_w^2/3, start at rest)",
            d.reference_temperature
        );
    }
    let _ = writeln!(
        s,
        "mean impact speed (Eq.23) v_c = {:.6e} m/s",
        d.mean_impact_speed
    );
    let _ = writeln!(
        s,
        "peak overlap at v_c       delta_m/2R = {:.6e}",
        d.peak_overlap_over_diameter
    );
    let _ = writeln!(
        s,
        "contact time at v_c       t_c = {:.6e} s",
        d.contact_time
    );
    let _ = writeln!(
        s,
        "mean free time (Eq.25)    t_f = {:.6e} s",
        d.mean_free_time
    );
    let _ = writeln!(
        s,
        "t_c/t_f                   {:.6e} (exact constant 21.094)",
        d.tc_over_tf
    );
    let _ = writeln!(s, "t_c/t_f, Eq. 26 with 21.0 {:.6e}", d.tc_over_tf_eq26);
    let _ = writeln!(
        s,
        "mean free path            lambda_0 = {:.6e} m",
        d.mean_free_path
    );
    if let (Some(pi), Some(mach)) = (d.piston_parameter, d.piston_mach_number) {
        let _ = writeln!(s, "piston parameter          m u_w^2/Gamma = {pi:.3e}");
        let _ = writeln!(s, "piston Mach number        M_p0 = {mach:.6}");
    }
    let rule = match d.dem_dt_rule {
        crate::derived::DtRule::Explicit => "engine.dt".to_string(),
        crate::derived::DtRule::ReferenceSpeed => format!(
            "t_c(engine.reference_speed = {:.4e} m/s) / {}",
            d.dem_reference_speed, scene.engine.dem_steps_per_contact
        ),
        crate::derived::DtRule::MeanImpactSpeed => format!(
            "t_c(v_c = {:.4e} m/s) / {}",
            d.dem_reference_speed, scene.engine.dem_steps_per_contact
        ),
        crate::derived::DtRule::TwicePistonSpeed => format!(
            "t_c(2 u_w = {:.4e} m/s) / {} (start at rest)",
            d.dem_reference_speed, scene.engine.dem_steps_per_contact
        ),
    };
    let _ = writeln!(
        s,
        "DEM time step             dt = {:.6e} s  [{rule}]",
        d.dem_dt
    );
    let _ = writeln!(
        s,
        "estimated memory          {:.1} MiB",
        d.estimated_memory_bytes as f64 / (1u64 << 20) as f64
    );
    s
}

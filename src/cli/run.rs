//! `softgran run SCENE`: validate, build the initial state, run an engine.

use std::path::{Path, PathBuf};

use crate::derived::Derived;
use crate::engine::driver::RunOptions;
use crate::observe::writer::write_json_atomic;
use crate::scene::{Mode, Scene};

/// Arguments of `softgran run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    #[command(flatten)]
    scene: super::SceneArgs,
    /// Engine mode, overriding `engine.mode`.
    #[arg(long, value_enum)]
    mode: Option<ModeArg>,
    /// Output directory, overriding `output.dir`.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Worker threads (default: one per core); results do not depend on it.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=1024))]
    threads: Option<u32>,
}

/// Modes on the command line.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
enum ModeArg {
    Hybrid,
    Dem,
    Hard,
}

/// Runs `softgran run`.
pub fn run(args: RunArgs) -> crate::Result<()> {
    let mut overrides = args.scene.overrides.clone();
    if let Some(mode) = args.mode {
        let name = match mode {
            ModeArg::Hybrid => "hybrid",
            ModeArg::Dem => "dem",
            ModeArg::Hard => "hard",
        };
        overrides.push(format!("engine.mode=\"{name}\""));
    }
    if let Some(out) = &args.out {
        overrides.push(format!(
            "output.dir={}",
            toml::Value::String(out.display().to_string())
        ));
    }
    let scene = Scene::load(&args.scene.scene, &overrides)?;
    let file = args.scene.scene.display().to_string();
    let derived = Derived::new(&scene);
    let system = crate::init::initial_state(&scene, &derived, &file)?;
    let options = RunOptions {
        threads: args.threads.map(|t| t as usize),
        progress: true,
        output: Some(scene.output.dir.clone().into()),
    };
    if scene.engine.mode == Mode::Dem {
        let summary = crate::engine::driver::run_dem(&scene, &derived, system, &file, options)?;
        // Written only now, after a complete run: a failed run leaves nothing half-way.
        write_json_atomic(Path::new(&scene.output.dir), "summary.json", &summary)?;
        return Ok(());
    }
    let system = if crate::init::needs_melting(&scene) {
        crate::engine::event_driver::melt(system, crate::engine::event_driver::MELT_COLLISIONS)?
    } else {
        system
    };
    let summary = crate::engine::event_driver::run_event(
        &scene,
        &derived,
        system,
        &file,
        Some(Path::new(&scene.output.dir)),
    )?;
    // Written only now, after a complete run: a failed run leaves nothing half-way.
    write_json_atomic(Path::new(&scene.output.dir), "summary.json", &summary)?;
    Ok(())
}

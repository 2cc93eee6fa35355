//! `cargo run --release --example shock`: piston-driven shocks (issue #8,
//! Section IV.B–C of the paper, Figs. 4–9).
//!
//! Every point is the paper's box (`experiments/scenes/paper_strong_shock.toml`
//! with overrides): periodic in x and y, a piston at z = 0 moving in at
//! u_w = 2.5 m/s, a fixed wall at L_z, ρ_p = 2500 kg/m³, R = 0.5 mm,
//! σ = 0.3. L_z = 100 diameters as in the paper, lengthened to 80 mean free
//! paths λ₀ where that is longer (ν₀ < 0.094: a shock needs many λ₀ to form;
//! the paper's 0.1 m is 0.85 λ₀ at ν₀ = 0.001). L_x = L_y follow from N and
//! ν₀: the paper's N = 90 000 with `--full`, a 10-diameter-wide box by
//! default (N = ν₀ L_x² L_z / (4/3 π R³)).
//!
//! Studies (points run on one worker thread per core; the cost pair runs alone
//! at the end, one after the other):
//! - Fig. 4: space-time map of ν (z/λ₀ against t u_w/λ₀) for ν₀ = 0.105,
//!   E = 1e7 Pa, M_p0 ∈ {1.24, 3.71, 6.18}, run until the piston has crossed
//!   75 % of the box (reflections between piston and wall), 120 samples;
//! - Figs. 5–6: ρ₁/ρ₀ and U_s/u_w against M_p0 ∈ {1.24, 2.5, 3.71, 6.18, ∞}
//!   for ν₀ ∈ {0.0065, 0.0486, 0.105, 0.291}, E = 1e7 Pa, with the ideal-gas
//!   Rankine–Hugoniot lines (`theory::shock::ideal_gas_piston_shock`);
//! - Figs. 7–9: strong shocks (T₀ = 0) against ν₀ for E ∈ {1e6, 1e7, 1e9} Pa,
//!   with the soft perturbation theory (`theory::shock::strong_shock`,
//!   dashed where Eq. 13 is off by more than 1 %) and the hard-sphere PY line;
//! - cost: one strong-shock point (ν₀ = 0.1, E = 1e7) in hybrid and in DEM
//!   from the same initial state, in this process.
//!
//! Each run stops when the front (at the theory's U_s, or the ideal gas's at
//! finite M_p0) is 12 mm from the far wall, samples the slab profile 40
//! times, and is fitted by `observe::shock::fit_shock`. Mode per point
//! (`--mode auto`): hybrid for ν₀ < 0.03, or E = 1e9 Pa and ν₀ ≤ 0.1; DEM
//! otherwise — the cheaper one measured on this machine (`notes/shock.md`). DEM at dt =
//! t_c(2 u_w)/50, hybrid at 30 sub-steps per contact, as the scene says.
//!
//! Writes `results/shock/` (or `--out DIR`), atomically, `points.csv`
//! rewritten after every finished point (an interrupted `--full` keeps what
//! has finished), `front_profiles.csv`, `piston_pressure.csv`,
//! `spacetime_M*.csv` and the PNGs `fig4_spacetime_M*.png`,
//! `fig5_density_mach.png`, `fig6_speed_mach.png`, `fig7_density_strong.png`,
//! `fig8_speed_strong.png`, `fig9_temperature_strong.png`,
//! `piston_pressure.png`, `front_profile.png`; prints the table of
//! simulation against theory with the run time of each point.
//!
//! `--only fig4|mach|strong|cost` and `--nu0 X`, `--youngs E` select
//! points (e.g. the 90 000-particle point: `--full --only strong --nu0 0.1
//! --youngs 1e7`); `--scene FILE` runs one user piston scene and prints its
//! row; `--refit DIR` re-fits the `profiles.csv` of a `softgran run`.

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

use clap::{Parser, ValueEnum};
use softgran::derived::Derived;
use softgran::engine::dem::{Dem, DemConfig};
use softgran::engine::{ContactModel, EventEngine};
use softgran::observe::profile::{Slab, slab_profile};
use softgran::observe::shock::{
    FrontBin, ShockFit, fit_shock, front_frame_profile, front_thickness,
};
use softgran::plot::{Chart, Series, write_csv};
use softgran::scene::{Mode, Scene};
use softgran::system::System;
use softgran::theory::shock as theory;

/// u_w [m/s] of every point (the paper's).
const PISTON_SPEED: f64 = 2.5;
/// L_z of the paper [m] (100 diameters).
const PAPER_LENGTH: f64 = 0.1;
/// Smallest L_z in mean free paths λ₀ [–].
const MIN_PATHS: f64 = 80.0;
/// Width of the quick box [m] (10 diameters).
const QUICK_WIDTH: f64 = 0.010;
/// The paper's N.
const PAPER_N: usize = 90_000;
/// The run stops when the expected front is this far from the far wall [m]
/// (6 bins of 4R: the fit wants 5 clear).
const WALL_MARGIN: f64 = 0.012;
/// Profile samples per run [–].
const SAMPLES: usize = 40;
/// Profile samples of a Fig. 4 run [–] (its map needs the time resolution).
const MAP_SAMPLES: usize = 120;
/// A Fig. 4 run ends when the piston has crossed this fraction of L_z [–]
/// (then ν averages 0.42 at ν₀ = 0.105).
const MAP_TRAVEL: f64 = 0.75;
/// Mach numbers of Fig. 4 and Figs. 5–6 (the paper's three, plus 2.5).
const MACHS: [f64; 4] = [1.24, 2.5, 3.71, 6.18];
/// Where M_p0 = ∞ is drawn on the Mach axis [–].
const INFINITE_MACH_AT: f64 = 9.0;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Only {
    Fig4,
    Mach,
    Strong,
    Cost,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum ModeChoice {
    /// Hybrid for ν₀ < 0.03, or E = 1e9 Pa and ν₀ ≤ 0.1; DEM otherwise.
    Auto,
    Hybrid,
    Dem,
}

#[derive(Debug, Parser)]
#[command(about = "Piston-driven shocks: the paper's Figs. 4-9 against the theory")]
struct Args {
    /// The paper's N = 90 000 per point and a finer sweep (hours; select
    /// points with --only/--nu0/--youngs).
    #[arg(long)]
    full: bool,
    /// Only one study.
    #[arg(long, value_enum)]
    only: Option<Only>,
    /// Only points with this ν₀.
    #[arg(long)]
    nu0: Option<f64>,
    /// Only points with this Young's modulus [Pa].
    #[arg(long)]
    youngs: Option<f64>,
    /// Engine mode per point.
    #[arg(long, value_enum, default_value = "auto")]
    mode: ModeChoice,
    /// Run one piston scene file instead of the sweep.
    #[arg(long, value_name = "FILE")]
    scene: Option<PathBuf>,
    /// Re-fit the profiles.csv of a `softgran run` output directory.
    #[arg(long, value_name = "DIR")]
    refit: Option<PathBuf>,
    /// Output directory.
    #[arg(long, value_name = "DIR", default_value = "results/shock")]
    out: PathBuf,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Study {
    Fig4,
    Mach,
    Strong,
    Cost,
}

impl Study {
    fn name(self) -> &'static str {
        match self {
            Study::Fig4 => "fig4",
            Study::Mach => "mach",
            Study::Strong => "strong",
            Study::Cost => "cost",
        }
    }
}

/// One point to run.
#[derive(Debug, Clone, Copy)]
struct Job {
    study: Study,
    nu0: f64,
    youngs: f64,
    /// M_p0 [–], infinite for T₀ = 0.
    mach: f64,
    mode: Mode,
    full: bool,
}

/// What a run measured.
struct Outcome {
    job: Job,
    n: usize,
    length: f64,
    fit: Option<ShockFit>,
    /// Soft theory (strong shocks only).
    theory: Option<theory::StrongShock>,
    /// Ideal-gas ratios at this M_p0.
    ideal: theory::ShockRatios,
    front: Vec<FrontBin>,
    thickness_diameters: f64,
    /// E_elastic/(E_elastic + peculiar kinetic) at the end [–] (T₀ = 0).
    elastic_fraction: f64,
    /// Mean piston pressure over the fit window [Pa].
    piston_pressure: f64,
    /// (t [s], piston pressure averaged over the sample interval [Pa]).
    pressure: Vec<(f64, f64)>,
    profiles: Vec<(f64, Vec<Slab>)>,
    energy_drift: f64,
    seconds: f64,
    lambda0: f64,
    /// DEM run after the hybrid failed on this point.
    fallback: bool,
}

fn fail(e: softgran::Error) -> ! {
    eprintln!("shock: {e}");
    std::process::exit(e.exit_code());
}

fn base_scene_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments/scenes/paper_strong_shock.toml")
}

/// Box of a point: (N, L_x = L_y, L_z).
fn box_for(nu0: f64, full: bool) -> (usize, f64, f64) {
    let radius = 0.5e-3;
    let lambda0 = softgran::units::mean_free_path(radius, nu0);
    let lz = PAPER_LENGTH.max(MIN_PATHS * lambda0);
    let vp = softgran::units::particle_volume(radius);
    if full {
        let lx = (PAPER_N as f64 * vp / (nu0 * lz)).sqrt();
        (PAPER_N, lx, lz)
    } else {
        let n = (nu0 * QUICK_WIDTH * QUICK_WIDTH * lz / vp).round() as usize;
        let lx = (n as f64 * vp / (nu0 * lz)).sqrt();
        (n, lx, lz)
    }
}

fn scene_for(job: &Job, seed: u64) -> softgran::Result<Scene> {
    let (n, lx, lz) = box_for(job.nu0, job.full);
    let mut o = vec![
        format!("material.youngs_modulus={:e}", job.youngs),
        format!("box.n_particles={n}"),
        format!("box.aspect=[{:e}, {:e}, 1.0]", lx / lz, lx / lz),
        format!("box.volume_fraction={}", job.nu0),
        format!("engine.mode=\"{}\"", job.mode.name()),
        format!("initial.seed={seed}"),
    ];
    if job.mach.is_finite() {
        let t0 = 3.0 * PISTON_SPEED * PISTON_SPEED / (5.0 * job.mach * job.mach);
        o.push("initial.at_rest=false".into());
        o.push(format!("initial.temperature={t0:e}"));
    }
    if job.nu0 > softgran::scene::RANDOM_PLACEMENT_MAX_VOLUME_FRACTION {
        o.push("initial.placement=\"lattice\"".into());
    }
    Ok(Scene::load(&base_scene_path(), &o)?)
}

/// The expected U_s/u_w of a point: the soft theory at T₀ = 0, else the
/// hard-sphere strong shock scaled by the ideal gas's finite-Mach factor.
fn expected_speed_ratio(job: &Job, pi: f64) -> f64 {
    let strong = theory::strong_shock(job.nu0, pi, Default::default())
        .map(|s| s.shock_speed_ratio())
        .or_else(|_| theory::hard_sphere_shock(job.nu0).map(|s| s.shock_speed_ratio))
        .unwrap_or(4.0 / 3.0);
    if job.mach.is_finite() {
        let ideal = theory::ideal_gas_piston_shock(job.mach)
            .map(|s| s.shock_speed_ratio)
            .unwrap_or(4.0 / 3.0);
        strong * ideal / (4.0 / 3.0)
    } else {
        strong
    }
}

/// The engine of one run, either kind.
enum Engine {
    Event(Box<EventEngine>),
    Dem(Box<Dem>),
}

impl Engine {
    fn advance(&mut self, t: f64) -> softgran::Result<()> {
        match self {
            Engine::Event(e) => e.run_until(t),
            Engine::Dem(d) => {
                let steps = ((t - d.time()) / d.dt()).round().max(0.0) as u64;
                d.run_steps(steps)
            }
        }
    }
    fn system(&self) -> System {
        match self {
            Engine::Event(e) => e.snapshot(),
            Engine::Dem(d) => d.system(),
        }
    }
    /// Work done by the piston so far [J].
    fn piston_work(&self) -> f64 {
        match self {
            Engine::Event(e) => match e.boundaries().piston {
                Some(p) => -p.speed * e.wall_impulse()[2 * p.axis],
                None => 0.0,
            },
            Engine::Dem(d) => d.thermo().piston_work,
        }
    }
    fn elastic(&self) -> f64 {
        match self {
            Engine::Event(e) => e.elastic_energy(),
            Engine::Dem(d) => d.thermo().elastic,
        }
    }
}

/// Melts a dense lattice start (ν₀ > 0.36, beyond random placement) by a
/// hard-sphere run at u_w²/3, then stops every particle: a disordered start
/// at rest.
fn disordered_at_rest(mut system: System) -> softgran::Result<System> {
    let mut rng = softgran::init::stream_rng(17, 99);
    let v = softgran::init::maxwell_boltzmann(
        system.len(),
        PISTON_SPEED * PISTON_SPEED / 3.0,
        &mut rng,
    );
    system.velocities = v;
    let mut melted = softgran::engine::event_driver::melt(system, 20.0)?;
    for v in &mut melted.velocities {
        *v = softgran::Vec3::zeros();
    }
    Ok(melted)
}

fn initial(scene: &Scene, derived: &Derived, file: &str) -> softgran::Result<System> {
    let system = softgran::init::initial_state(scene, derived, file)?;
    if softgran::init::needs_melting(scene) {
        if scene.initial.at_rest {
            disordered_at_rest(system)
        } else {
            softgran::engine::event_driver::melt(
                system,
                softgran::engine::event_driver::MELT_COLLISIONS,
            )
        }
    } else {
        Ok(system)
    }
}

fn engine_for(
    scene: &Scene,
    derived: &Derived,
    system: System,
    mode: Mode,
) -> softgran::Result<Engine> {
    Ok(match mode {
        Mode::Dem => {
            let mut config = DemConfig::new(derived.dem_dt, derived.constants.radius);
            config.threads = Some(1);
            Engine::Dem(Box::new(Dem::new(system, config)?))
        }
        Mode::Hybrid => Engine::Event(Box::new(EventEngine::new(
            system,
            ContactModel::Hybrid {
                substeps: scene.engine.substeps,
            },
        )?)),
        Mode::Hard => Engine::Event(Box::new(EventEngine::new(system, ContactModel::Hard)?)),
    })
}

/// Runs one point from `system` to `end` [s] with [`SAMPLES`] profile
/// samples ([`MAP_SAMPLES`] for Fig. 4).
fn run(
    job: Job,
    scene: &Scene,
    derived: &Derived,
    system: System,
    end: f64,
) -> softgran::Result<Outcome> {
    let nu0 = derived.volume_fraction;
    let l = derived.box_lengths;
    let area = l[0] * l[1];
    let clock = Instant::now();
    let mut engine = engine_for(scene, derived, system, job.mode)?;
    let energy0 = engine.system().kinetic_energy() + engine.elastic();
    let samples = if job.study == Study::Fig4 {
        MAP_SAMPLES
    } else {
        SAMPLES
    };
    let every = end / samples as f64;
    let mut profiles = Vec::with_capacity(samples + 1);
    let mut work = vec![(0.0, 0.0)];
    for k in 1..=samples {
        let t = every * k as f64;
        engine.advance(t)?;
        let s = engine.system();
        profiles.push((s.time, slab_profile(&s, 2)));
        work.push((s.time, engine.piston_work()));
    }
    let seconds = clock.elapsed().as_secs_f64();
    let last = engine.system();
    let elastic = engine.elastic();
    let energy_drift = (last.kinetic_energy() + elastic - engine.piston_work() - energy0)
        / engine
            .piston_work()
            .abs()
            .max(energy0)
            .max(f64::MIN_POSITIVE);
    let fit = fit_shock(&profiles, nu0, PISTON_SPEED);
    let front = front_frame_profile(&profiles, nu0, PISTON_SPEED);
    let thickness_diameters = fit
        .as_ref()
        .and_then(|f| front_thickness(&front, f.density_ratio))
        .map(|w| w / (2.0 * derived.constants.radius))
        .unwrap_or(f64::NAN);
    // Peculiar kinetic energy about each slab's mean, unbiased (n/(n − 1)).
    let mass = derived.mass;
    let peculiar: f64 = profiles
        .last()
        .map(|(_, p)| {
            p.iter()
                .filter(|s| s.particles >= 2)
                .map(|s| {
                    let n = s.particles as f64;
                    1.5 * mass * n * s.temperature * n / (n - 1.0)
                })
                .sum()
        })
        .unwrap_or(0.0);
    let pressure: Vec<(f64, f64)> = work
        .windows(2)
        .map(|w| {
            (
                0.5 * (w[0].0 + w[1].0),
                (w[1].1 - w[0].1) / (PISTON_SPEED * area * (w[1].0 - w[0].0)),
            )
        })
        .collect();
    let piston_pressure = fit
        .as_ref()
        .map(|f| {
            let at = |t: f64| work.iter().find(|(s, _)| *s >= t - 1e-12).copied();
            match (at(f.fit_window[0]), at(f.fit_window[1])) {
                (Some(a), Some(b)) if b.0 > a.0 => {
                    (b.1 - a.1) / (PISTON_SPEED * area * (b.0 - a.0))
                }
                _ => f64::NAN,
            }
        })
        .unwrap_or(f64::NAN);
    let pi = derived.piston_parameter.unwrap_or(f64::NAN);
    let strong = !job.mach.is_finite();
    Ok(Outcome {
        job,
        n: derived.n_particles,
        length: l[2],
        fit,
        theory: if strong {
            theory::strong_shock(nu0, pi, Default::default()).ok()
        } else {
            None
        },
        ideal: theory::ideal_gas_piston_shock(job.mach)
            .unwrap_or_else(|_| theory::ideal_gas_strong_shock()),
        front,
        thickness_diameters,
        elastic_fraction: if strong && elastic + peculiar > 0.0 {
            elastic / (elastic + peculiar)
        } else {
            f64::NAN
        },
        piston_pressure,
        pressure,
        profiles,
        energy_drift,
        seconds,
        lambda0: derived.mean_free_path,
        fallback: false,
    })
}

/// Runs a job from its scene (seed from the point, so each point has its own start).
///
/// A hybrid run that fails inside the engine (an internal error, not bad
/// input) is run again in DEM from the same start, and says so on stderr
/// and in `fallback` (`notes/shock.md` lists the failing points).
fn run_job(job: Job, seed: u64) -> softgran::Result<Outcome> {
    let scene = scene_for(&job, seed)?;
    let file = "<built-in shock scene>";
    let derived = Derived::new(&scene);
    let system = initial(&scene, &derived, file)?;
    let end = end_time(&job, &derived);
    match run(job, &scene, &derived, system.clone(), end) {
        Err(softgran::Error::Internal(message)) if job.mode == Mode::Hybrid => {
            eprintln!(
                "shock: hybrid failed at nu0 = {}, E = {:e}, M_p0 = {}: {message}; running DEM instead",
                job.nu0, job.youngs, job.mach
            );
            let job = Job {
                mode: Mode::Dem,
                ..job
            };
            let mut o = run(job, &scene, &derived, system, end)?;
            o.fallback = true;
            Ok(o)
        }
        other => other,
    }
}

fn end_time(job: &Job, derived: &Derived) -> f64 {
    let lz = derived.box_lengths[2];
    if job.study == Study::Fig4 {
        return MAP_TRAVEL * lz / PISTON_SPEED;
    }
    let pi = derived.piston_parameter.unwrap_or(1e-3);
    let us = expected_speed_ratio(job, pi) * PISTON_SPEED;
    ((lz - WALL_MARGIN) / us).min(0.9 * lz / PISTON_SPEED)
}

fn auto_mode(nu0: f64, youngs: f64, choice: ModeChoice) -> Mode {
    match choice {
        ModeChoice::Hybrid => Mode::Hybrid,
        ModeChoice::Dem => Mode::Dem,
        ModeChoice::Auto => {
            if nu0 < 0.03 || (youngs >= 1e9 && nu0 <= 0.1) {
                Mode::Hybrid
            } else {
                Mode::Dem
            }
        }
    }
}

fn jobs(args: &Args) -> Vec<Job> {
    let full = args.full;
    let mut jobs = Vec::new();
    let mut push = |study, nu0, youngs, mach| {
        jobs.push(Job {
            study,
            nu0,
            youngs,
            mach,
            mode: auto_mode(nu0, youngs, args.mode),
            full,
        })
    };
    for m in [MACHS[0], MACHS[2], MACHS[3]] {
        push(Study::Fig4, 0.105, 1e7, m);
    }
    for nu0 in [0.0065, 0.0486, 0.105, 0.291] {
        for m in MACHS.into_iter().chain([f64::INFINITY]) {
            push(Study::Mach, nu0, 1e7, m);
        }
    }
    let nus: Vec<f64> = if full {
        vec![0.001, 0.003, 0.01, 0.03, 0.05, 0.1, 0.15, 0.2, 0.3, 0.4]
    } else {
        vec![0.001, 0.01, 0.03, 0.1, 0.2, 0.3, 0.4]
    };
    for youngs in [1e6, 1e7, 1e9] {
        for &nu0 in &nus {
            push(Study::Strong, nu0, youngs, f64::INFINITY);
        }
    }
    let only = args.only.map(|o| match o {
        Only::Fig4 => Study::Fig4,
        Only::Mach => Study::Mach,
        Only::Strong => Study::Strong,
        Only::Cost => Study::Cost,
    });
    jobs.retain(|j| {
        only.is_none_or(|s| s == j.study)
            && args.nu0.is_none_or(|v| (v - j.nu0).abs() < 1e-12)
            && args
                .youngs
                .is_none_or(|v| (v / j.youngs - 1.0).abs() < 1e-9)
    });
    jobs
}

fn main() {
    let args = Args::parse();
    if let Some(dir) = &args.refit {
        refit(dir).unwrap_or_else(|e| fail(e));
        return;
    }
    if let Some(path) = &args.scene {
        one_scene(path).unwrap_or_else(|e| fail(e));
        return;
    }
    let list = jobs(&args);
    let clock = Instant::now();
    let bar = softgran::engine::event_driver::progress_bar(list.len() as u64, "points");
    let done: Mutex<Vec<Outcome>> = Mutex::new(Vec::new());
    // Most expensive last in the vector (popped first), so the cores stay busy.
    let mut order: Vec<(usize, Job)> = list.iter().copied().enumerate().collect();
    order.sort_by(|a, b| {
        (a.1.nu0 * a.1.youngs.powf(-0.2)).total_cmp(&(b.1.nu0 * b.1.youngs.powf(-0.2)))
    });
    let out = args.out.clone();
    // Plain worker threads pulling from a queue, not a rayon sweep: the DEM
    // engine runs each step inside its own one-thread rayon pool, and
    // `install` called from a worker of another pool steals that pool's
    // work while it waits, so one point's wall time would include other
    // points (measured: 220 s instead of ~5 s for a DEM point).
    let queue = Mutex::new(order);
    let workers = std::thread::available_parallelism().map_or(2, |n| n.get());
    let work = || loop {
        let next = queue.lock().unwrap_or_else(|p| p.into_inner()).pop();
        let Some((k, job)) = next else { break };
        let outcome = run_job(job, 100 + k as u64).unwrap_or_else(|e| fail(e));
        bar.inc(1);
        bar.suspend(|| {
            eprintln!(
                "done: {} nu0 = {} E = {:e} M_p0 = {} {} N = {} in {:.1} s",
                job.study.name(),
                job.nu0,
                job.youngs,
                job.mach,
                outcome.job.mode.name(),
                outcome.n,
                outcome.seconds
            )
        });
        let mut all = done.lock().unwrap_or_else(|p| p.into_inner());
        all.push(outcome);
        if let Err(e) = write_points(&out, &all) {
            fail(e);
        }
    };
    std::thread::scope(|scope| {
        for _ in 0..workers {
            scope.spawn(work);
        }
    });
    bar.finish_and_clear();
    let mut all = done.into_inner().unwrap_or_else(|p| p.into_inner());
    // The cost pair: same scene, same initial state, one after the other.
    if args.only.is_none_or(|o| o == Only::Cost)
        && args.nu0.is_none_or(|v| (v - 0.1).abs() < 1e-12)
        && args.youngs.is_none_or(|v| (v / 1e7 - 1.0).abs() < 1e-9)
    {
        let pair = cost_pair(args.full).unwrap_or_else(|e| fail(e));
        all.extend(pair);
    }
    all.sort_by(|a, b| {
        (a.job.study as u8)
            .cmp(&(b.job.study as u8))
            .then(a.job.youngs.total_cmp(&b.job.youngs))
            .then(a.job.nu0.total_cmp(&b.job.nu0))
            .then(a.job.mach.total_cmp(&b.job.mach))
            .then(a.job.mode.name().cmp(b.job.mode.name()))
    });
    print_table(&all);
    println!(
        "\n{} points in {:.1} s wall time",
        all.len(),
        clock.elapsed().as_secs_f64()
    );
    if let Err(e) = write_all(&args.out, &all) {
        fail(e);
    }
    println!("wrote {}/", args.out.display());
}

fn cost_pair(full: bool) -> softgran::Result<Vec<Outcome>> {
    let mut out = Vec::new();
    let job = Job {
        study: Study::Cost,
        nu0: 0.1,
        youngs: 1e7,
        mach: f64::INFINITY,
        mode: Mode::Hybrid,
        full,
    };
    let scene = scene_for(&job, 7)?;
    let derived = Derived::new(&scene);
    let file = "<built-in shock scene>";
    let system = initial(&scene, &derived, file)?;
    let end = end_time(&job, &derived);
    for mode in [Mode::Hybrid, Mode::Dem] {
        let job = Job { mode, ..job };
        let mut scene = scene.clone();
        scene.engine.mode = mode;
        out.push(run(job, &scene, &derived, system.clone(), end)?);
    }
    Ok(out)
}

fn one_scene(path: &Path) -> softgran::Result<()> {
    let file = path.display().to_string();
    let scene = Scene::load(path, &[])?;
    let Some(piston) = scene.piston else {
        return Err(softgran::InputError::new(
            &file,
            "piston",
            "the shock experiment needs a [piston] table",
        )
        .into());
    };
    if piston.axis != softgran::scene::Axis::Z || (piston.speed - PISTON_SPEED).abs() > 1e-12 {
        return Err(softgran::InputError::new(
            &file,
            "piston",
            format!(
                "the shock experiment needs the paper's piston (axis \"z\", speed = {PISTON_SPEED})"
            ),
        )
        .into());
    }
    let derived = Derived::new(&scene);
    let system = initial(&scene, &derived, &file)?;
    let t0 = derived.temperature;
    let job = Job {
        study: Study::Strong,
        nu0: derived.volume_fraction,
        youngs: scene.material.youngs_modulus,
        mach: softgran::units::piston_mach_number(PISTON_SPEED, t0),
        mode: scene.engine.mode,
        full: false,
    };
    let end = match derived.span_seconds(scene.run.duration) {
        Some(s) if s > 0.0 => s,
        _ => end_time(&job, &derived),
    };
    let o = run(job, &scene, &derived, system, end)?;
    print_table(std::slice::from_ref(&o));
    Ok(())
}

/// Re-fits a `softgran run` output directory (manifest.json + profiles.csv).
fn refit(dir: &Path) -> softgran::Result<()> {
    // The directory is the user's input: a missing file is an input error.
    let io = |path: PathBuf| {
        move |e: std::io::Error| {
            softgran::Error::from(softgran::InputError::new(
                path.display().to_string(),
                "<file>",
                format!("cannot read: {e}"),
            ))
        }
    };
    let manifest_path = dir.join("manifest.json");
    let text = std::fs::read_to_string(&manifest_path).map_err(io(manifest_path.clone()))?;
    let manifest: serde_json::Value = serde_json::from_str(&text).map_err(|e| {
        softgran::InputError::new(
            manifest_path.display().to_string(),
            "<file>",
            format!("not JSON: {e}"),
        )
    })?;
    let bad = |key: &str| {
        softgran::InputError::new(
            manifest_path.display().to_string(),
            key,
            "missing or not a number",
        )
    };
    let nu0 = manifest["derived"]["volume_fraction"]
        .as_f64()
        .ok_or_else(|| bad("derived.volume_fraction"))?;
    let speed = manifest["scene"]["piston"]["speed"]
        .as_f64()
        .ok_or_else(|| bad("scene.piston.speed"))?;
    let pi = manifest["derived"]["piston_parameter"]
        .as_f64()
        .ok_or_else(|| bad("derived.piston_parameter"))?;
    let radius = manifest["scene"]["material"]["radius"]
        .as_f64()
        .ok_or_else(|| bad("scene.material.radius"))?;
    let profiles_path = dir.join("profiles.csv");
    let text = std::fs::read_to_string(&profiles_path).map_err(io(profiles_path.clone()))?;
    let mut samples: Vec<(f64, Vec<Slab>)> = Vec::new();
    for (line_no, line) in text.lines().enumerate().skip(1) {
        let v: Vec<f64> = line
            .split(',')
            .filter_map(|x| x.trim().parse().ok())
            .collect();
        if v.len() != 6 {
            return Err(softgran::InputError::new(
                profiles_path.display().to_string(),
                format!("line {}", line_no + 1),
                "expected 6 numbers",
            )
            .into());
        }
        let slab = Slab {
            center: v[1],
            volume_fraction: v[2],
            mean_velocity: v[3],
            temperature: v[4],
            particles: v[5] as usize,
        };
        match samples.last_mut() {
            Some((t, p)) if *t == v[0] => p.push(slab),
            _ => samples.push((v[0], vec![slab])),
        }
    }
    let fit = fit_shock(&samples, nu0, speed);
    let th = theory::strong_shock(nu0, pi, Default::default()).ok();
    println!(
        "refit of {} (nu0 = {nu0:.4}, Pi = {pi:.3e}):",
        dir.display()
    );
    match (fit, th) {
        (Some(f), Some(t)) => {
            let front = front_frame_profile(&samples, nu0, speed);
            let w = front_thickness(&front, f.density_ratio).map(|w| w / (2.0 * radius));
            println!(
                "  rho1/rho0 = {:.4} ± {:.4} (theory {:.4}, {:+.2} %)\n  Us/uw = {:.4} ± {:.4} (theory {:.4}, {:+.2} %)\n  3T1/uw^2 = {:.4} ± {:.4} (theory {:.4})\n  fit window {:.4}-{:.4} s, {} samples, front 10-90 % thickness {:.1} diameters",
                f.density_ratio,
                f.density_ratio_stderr,
                t.density_ratio(),
                100.0 * (f.density_ratio / t.density_ratio() - 1.0),
                f.shock_speed_ratio,
                f.shock_speed_ratio_stderr,
                t.shock_speed_ratio(),
                100.0 * (f.shock_speed_ratio / t.shock_speed_ratio() - 1.0),
                f.temperature_ratio,
                f.temperature_ratio_stderr,
                t.temperature_ratio(),
                f.fit_window[0],
                f.fit_window[1],
                f.samples,
                w.unwrap_or(f64::NAN)
            );
            println!(
                "  front-frame profile (offset [diameters], rho/rho0, 3T/uw^2, u/uw, samples):"
            );
            for b in front.iter().filter(|b| b.samples * 2 >= f.samples) {
                println!(
                    "  {:7.1} {:7.3} {:7.3} {:7.3} {:4}",
                    b.offset / (2.0 * radius),
                    b.density_ratio,
                    b.temperature_ratio,
                    b.velocity_ratio,
                    b.samples
                );
            }
        }
        (None, _) => println!("  no shock front found"),
        (_, None) => println!("  the theory has no solution here"),
    }
    Ok(())
}

fn pct(a: f64, b: f64) -> f64 {
    100.0 * (a / b - 1.0)
}

fn print_table(points: &[Outcome]) {
    println!(
        "{:>6} {:>6} {:>7} {:>5} {:>6} {:>6} {:>6} {:>17} {:>7} {:>6} {:>17} {:>7} {:>6} {:>13} {:>6} {:>6} {:>6} {:>6} {:>5} {:>8} {:>8} {:>8}",
        "study",
        "mode",
        "nu0",
        "E",
        "M_p0",
        "N",
        "Lz/l0",
        "rho1/rho0",
        "theory",
        "dev%",
        "Us/uw",
        "theory",
        "dev%",
        "3T1/uw2",
        "theory",
        "el.fr",
        "theory",
        "width",
        "fitN",
        "p_pist",
        "p1_th",
        "seconds"
    );
    for o in points {
        let f = o.fit.as_ref();
        let (rt, ut, tt, et, pt) = match (&o.theory, o.job.mach.is_finite()) {
            (Some(t), false) => (
                t.density_ratio(),
                t.shock_speed_ratio(),
                t.temperature_ratio(),
                t.elastic_energy_fraction(),
                // p1 = ρ0 U_s u_w (Eq. 33)
                2500.0 * o.job.nu0 * t.shock_speed_ratio() * PISTON_SPEED * PISTON_SPEED,
            ),
            _ => (
                o.ideal.density_ratio,
                o.ideal.shock_speed_ratio,
                f64::NAN,
                f64::NAN,
                f64::NAN,
            ),
        };
        let g = |v: Option<f64>| v.unwrap_or(f64::NAN);
        let (r, re) = (
            g(f.map(|f| f.density_ratio)),
            g(f.map(|f| f.density_ratio_stderr)),
        );
        let (u, ue) = (
            g(f.map(|f| f.shock_speed_ratio)),
            g(f.map(|f| f.shock_speed_ratio_stderr)),
        );
        let (t, te) = (
            g(f.map(|f| f.temperature_ratio)),
            g(f.map(|f| f.temperature_ratio_stderr)),
        );
        println!(
            "{:>6} {:>6} {:>7.4} {:>5.0e} {:>6} {:>6} {:>6.1} {:>8.4}±{:<8.4} {:>7.4} {:>+6.1} {:>8.4}±{:<8.4} {:>7.4} {:>+6.1} {:>6.3}±{:<6.3} {:>6.3} {:>6.3} {:>6.3} {:>6.1} {:>5} {:>8.1} {:>8.1} {:>8.1}",
            o.job.study.name(),
            o.job.mode.name(),
            o.job.nu0,
            o.job.youngs,
            if o.job.mach.is_finite() {
                format!("{:.2}", o.job.mach)
            } else {
                "inf".into()
            },
            o.n,
            o.length / o.lambda0,
            r,
            re,
            rt,
            pct(r, rt),
            u,
            ue,
            ut,
            pct(u, ut),
            t,
            te,
            tt,
            o.elastic_fraction,
            et,
            o.thickness_diameters,
            f.map(|f| f.samples).unwrap_or(0),
            o.piston_pressure,
            pt,
            o.seconds
        );
    }
}

const POINT_HEADER: [&str; 25] = [
    "study",
    "mode_dem",
    "nu0",
    "youngs_pa",
    "mach",
    "n",
    "lz_m",
    "lambda0_m",
    "rho_ratio",
    "rho_ratio_stderr",
    "rho_ratio_theory",
    "us_ratio",
    "us_ratio_stderr",
    "us_ratio_theory",
    "three_t1_over_uw2",
    "three_t1_over_uw2_stderr",
    "three_t1_over_uw2_theory",
    "elastic_fraction",
    "elastic_fraction_theory",
    "front_thickness_diameters",
    "piston_pressure_pa",
    "fit_samples",
    "energy_drift",
    "seconds",
    "hybrid_failed",
];

fn point_row(o: &Outcome) -> Vec<f64> {
    let f = o.fit.as_ref();
    let g = |v: Option<f64>| v.unwrap_or(f64::NAN);
    let th = o.theory.as_ref();
    let ideal = o.job.mach.is_finite();
    vec![
        o.job.study as u8 as f64,
        if o.job.mode == Mode::Dem { 1.0 } else { 0.0 },
        o.job.nu0,
        o.job.youngs,
        o.job.mach,
        o.n as f64,
        o.length,
        o.lambda0,
        g(f.map(|f| f.density_ratio)),
        g(f.map(|f| f.density_ratio_stderr)),
        if ideal {
            o.ideal.density_ratio
        } else {
            g(th.map(|t| t.density_ratio()))
        },
        g(f.map(|f| f.shock_speed_ratio)),
        g(f.map(|f| f.shock_speed_ratio_stderr)),
        if ideal {
            o.ideal.shock_speed_ratio
        } else {
            g(th.map(|t| t.shock_speed_ratio()))
        },
        g(f.map(|f| f.temperature_ratio)),
        g(f.map(|f| f.temperature_ratio_stderr)),
        g(th.map(|t| t.temperature_ratio())),
        o.elastic_fraction,
        g(th.map(|t| t.elastic_energy_fraction())),
        o.thickness_diameters,
        o.piston_pressure,
        f.map(|f| f.samples as f64).unwrap_or(0.0),
        o.energy_drift,
        o.seconds,
        if o.fallback { 1.0 } else { 0.0 },
    ]
}

fn write_points(out: &Path, all: &[Outcome]) -> softgran::Result<()> {
    let rows: Vec<Vec<f64>> = all.iter().map(point_row).collect();
    write_csv(&out.join("points.csv"), &POINT_HEADER, &rows)
}

fn write_all(out: &Path, all: &[Outcome]) -> softgran::Result<()> {
    write_points(out, all)?;
    // Space-time maps (Fig. 4).
    for o in all.iter().filter(|o| o.job.study == Study::Fig4) {
        let tag = format!("M{:.2}", o.job.mach);
        let mut rows = Vec::new();
        for (t, p) in &o.profiles {
            for s in p {
                rows.push(vec![*t, s.center, s.volume_fraction]);
            }
        }
        write_csv(
            &out.join(format!("spacetime_{tag}.csv")),
            &["time_s", "z_m", "volume_fraction"],
            &rows,
        )?;
        heat_map(
            &out.join(format!("fig4_spacetime_{tag}.png")),
            &format!(
                "Fig. 4: nu(z, t), nu0 = 0.105, E = 1e7 Pa, M_p0 = {:.2}, N = {}",
                o.job.mach, o.n
            ),
            o,
        )?;
    }
    // Front profiles and piston pressure histories.
    let mut rows = Vec::new();
    let mut prows = Vec::new();
    for o in all
        .iter()
        .filter(|o| matches!(o.job.study, Study::Strong | Study::Cost))
    {
        for b in &o.front {
            rows.push(vec![
                o.job.nu0,
                o.job.youngs,
                if o.job.mode == Mode::Dem { 1.0 } else { 0.0 },
                b.offset / 1e-3,
                b.density_ratio,
                b.temperature_ratio,
                b.velocity_ratio,
                b.samples as f64,
            ]);
        }
        for &(t, p) in &o.pressure {
            prows.push(vec![
                o.job.nu0,
                o.job.youngs,
                if o.job.mode == Mode::Dem { 1.0 } else { 0.0 },
                t,
                p,
            ]);
        }
    }
    write_csv(
        &out.join("front_profiles.csv"),
        &[
            "nu0",
            "youngs_pa",
            "mode_dem",
            "offset_diameters",
            "rho_ratio",
            "three_t_over_uw2",
            "u_over_uw",
            "samples",
        ],
        &rows,
    )?;
    write_csv(
        &out.join("piston_pressure.csv"),
        &["nu0", "youngs_pa", "mode_dem", "time_s", "pressure_pa"],
        &prows,
    )?;
    let strong_e7: Vec<&Outcome> = all
        .iter()
        .filter(|o| o.job.study == Study::Strong && o.job.youngs == 1e7 && o.fit.is_some())
        .collect();
    if !strong_e7.is_empty() {
        let mut chart = Chart::new(
            "Piston pressure over the theory's p1 = rho0 Us uw, E = 1e7 Pa, T0 = 0",
            "t uw / Lz [-]",
            "p_piston / p1 [-]",
        );
        let mut front = Chart::new(
            "Front-frame profiles, E = 1e7 Pa, T0 = 0 (dashed: 3T/uw^2)",
            "distance ahead of the front [diameters]",
            "(rho - rho0)/(rho1 - rho0), 3T/uw^2 [-]",
        )
        .x_range(-30.0, 15.0)
        .y_range(-0.2, 1.6);
        for (i, o) in strong_e7.iter().enumerate() {
            let p1 = o
                .theory
                .map(|t| 2500.0 * o.job.nu0 * t.shock_speed_ratio() * PISTON_SPEED * PISTON_SPEED)
                .unwrap_or(f64::NAN);
            chart = chart.series(
                Series::line(
                    format!("nu0 = {}", o.job.nu0),
                    o.pressure
                        .iter()
                        .map(|&(t, p)| (t * PISTON_SPEED / o.length, p / p1))
                        .collect(),
                )
                .with_color(i),
            );
            // Fronts of ν₀ < 0.03 are tens of diameters thick (the table
            // gives their widths); this frame shows the dense ones.
            if let (Some(f), true) = (&o.fit, o.job.nu0 >= 0.03) {
                let rr = f.density_ratio;
                let keep: Vec<&FrontBin> = o
                    .front
                    .iter()
                    .filter(|b| b.samples * 2 >= f.samples)
                    .collect();
                front = front
                    .series(
                        Series::line(
                            format!("nu0 = {}", o.job.nu0),
                            keep.iter()
                                .map(|b| (b.offset / 1e-3, (b.density_ratio - 1.0) / (rr - 1.0)))
                                .collect(),
                        )
                        .with_color(i),
                    )
                    .series(
                        Series::dashed(
                            "",
                            keep.iter()
                                .map(|b| (b.offset / 1e-3, b.temperature_ratio))
                                .collect(),
                        )
                        .with_color(i),
                    );
            }
        }
        chart
            .y_range(0.0, 2.0)
            .write_png(&out.join("piston_pressure.png"))?;
        front.write_png(&out.join("front_profile.png"))?;
    }
    mach_figures(out, all)?;
    strong_figures(out, all)?;
    Ok(())
}

fn mach_figures(out: &Path, all: &[Outcome]) -> softgran::Result<()> {
    let pts: Vec<&Outcome> = all.iter().filter(|o| o.job.study == Study::Mach).collect();
    if pts.is_empty() {
        return Ok(());
    }
    let ms: Vec<f64> = (0..=80).map(|k| 1.0 + 0.1 * k as f64).collect();
    let ideal: Vec<theory::ShockRatios> = ms
        .iter()
        .map(|&m| {
            theory::ideal_gas_piston_shock(m).unwrap_or_else(|_| theory::ideal_gas_strong_shock())
        })
        .collect();
    let strong = theory::ideal_gas_strong_shock();
    let x = |m: f64| if m.is_finite() { m } else { INFINITE_MACH_AT };
    for (file, title, ylabel, pick, range) in [
        (
            "fig5_density_mach.png",
            "Fig. 5: rho1/rho0 against M_p0, E = 1e7 Pa (M_p0 = inf drawn at 9)",
            "rho1/rho0 [-]",
            0usize,
            (1.0, 5.0),
        ),
        (
            "fig6_speed_mach.png",
            "Fig. 6: Us/uw against M_p0, E = 1e7 Pa (M_p0 = inf drawn at 9)",
            "Us/uw [-]",
            1,
            (1.0, 4.0),
        ),
    ] {
        let value = |r: &theory::ShockRatios| {
            if pick == 0 {
                r.density_ratio
            } else {
                r.shock_speed_ratio
            }
        };
        let mut chart = Chart::new(title, "M_p0 [-]", ylabel)
            .x_range(0.0, 10.0)
            .y_range(range.0, range.1)
            .series(
                Series::line(
                    "ideal gas (Rankine-Hugoniot)",
                    ms.iter().zip(&ideal).map(|(&m, r)| (m, value(r))).collect(),
                )
                .with_color(0),
            )
            .series(Series::points("", vec![(INFINITE_MACH_AT, value(&strong))]).with_color(0));
        for (i, nu0) in [0.0065, 0.0486, 0.105, 0.291].into_iter().enumerate() {
            let set: Vec<&&Outcome> = pts
                .iter()
                .filter(|o| o.job.nu0 == nu0 && o.fit.is_some())
                .collect();
            let (p, e): (Vec<(f64, f64)>, Vec<f64>) = set
                .iter()
                .map(|o| {
                    let f = o
                        .fit
                        .as_ref()
                        .unwrap_or_else(|| unreachable!("filtered on fit"));
                    let (v, err) = if pick == 0 {
                        (f.density_ratio, f.density_ratio_stderr)
                    } else {
                        (f.shock_speed_ratio, f.shock_speed_ratio_stderr)
                    };
                    ((x(o.job.mach), v), err)
                })
                .unzip();
            chart = chart.series(
                Series::points(format!("simulation nu0 = {nu0}"), p)
                    .with_errors(e)
                    .with_color(i + 1),
            );
        }
        chart.write_png(&out.join(file))?;
    }
    Ok(())
}

fn strong_figures(out: &Path, all: &[Outcome]) -> softgran::Result<()> {
    let pts: Vec<&Outcome> = all
        .iter()
        .filter(|o| o.job.study == Study::Strong)
        .collect();
    if pts.is_empty() {
        return Ok(());
    }
    let nus: Vec<f64> = (0..=60)
        .map(|k| 0.001 * 400f64.powf(k as f64 / 60.0))
        .collect();
    let youngs = [1e6, 1e7, 1e9];
    let pi_of = |e: f64| {
        5.0 * std::f64::consts::PI / 4.0 * 2500.0 * (1.0 - 0.09) * PISTON_SPEED * PISTON_SPEED / e
    };
    for (file, title, ylabel, pick, range) in [
        (
            "fig7_density_strong.png",
            "Fig. 7: rho1/rho0, strong shock (T0 = 0); dashed: Eq. 13 off > 1 %",
            "rho1/rho0 [-]",
            0usize,
            (1.0, 4.5),
        ),
        (
            "fig8_speed_strong.png",
            "Fig. 8: Us/uw, strong shock (T0 = 0)",
            "Us/uw [-]",
            1,
            (1.0, 5.5),
        ),
        (
            "fig9_temperature_strong.png",
            "Fig. 9: 3 T1/uw^2, strong shock (T0 = 0)",
            "3 T1/uw^2 [-]",
            2,
            (0.0, 1.2),
        ),
    ] {
        let mut chart = Chart::new(title, "nu0 [-]", ylabel)
            .log_x()
            .x_range(0.001, 0.45)
            .y_range(range.0, range.1);
        if pick < 2 {
            let hs: Vec<(f64, f64)> = nus
                .iter()
                .filter_map(|&n| {
                    theory::hard_sphere_shock(n).ok().map(|s| {
                        (
                            n,
                            if pick == 0 {
                                s.density_ratio
                            } else {
                                s.shock_speed_ratio
                            },
                        )
                    })
                })
                .collect();
            chart = chart.series(Series::line("hard spheres (PY)", hs).with_color(0));
        }
        for (i, &e) in youngs.iter().enumerate() {
            let pi = pi_of(e);
            let mut solid = Vec::new();
            let mut dashed = Vec::new();
            for &n in &nus {
                if let Ok(s) = theory::strong_shock(n, pi, Default::default()) {
                    let v = match pick {
                        0 => s.density_ratio(),
                        1 => s.shock_speed_ratio(),
                        _ => s.temperature_ratio(),
                    };
                    if s.polynomial_rdf_deviation() <= 0.01 {
                        solid.push((n, v));
                    } else {
                        if dashed.is_empty() {
                            if let Some(&last) = solid.last() {
                                dashed.push(last);
                            }
                        }
                        dashed.push((n, v));
                    }
                }
            }
            chart = chart
                .series(
                    Series::line(format!("theory E = {e:.0e} Pa (Pi = {pi:.2e})"), solid)
                        .with_color(i + 1),
                )
                .series(Series::dashed("", dashed).with_color(i + 1));
            let (p, err): (Vec<(f64, f64)>, Vec<f64>) = pts
                .iter()
                .filter(|o| o.job.youngs == e)
                .filter_map(|o| {
                    o.fit.as_ref().map(|f| match pick {
                        0 => ((o.job.nu0, f.density_ratio), f.density_ratio_stderr),
                        1 => ((o.job.nu0, f.shock_speed_ratio), f.shock_speed_ratio_stderr),
                        _ => ((o.job.nu0, f.temperature_ratio), f.temperature_ratio_stderr),
                    })
                })
                .unzip();
            chart = chart.series(
                Series::points(format!("simulation E = {e:.0e} Pa"), p)
                    .with_errors(err)
                    .with_color(i + 1),
            );
        }
        chart.write_png(&out.join(file))?;
    }
    Ok(())
}

/// Fig. 4 as a heat map: ν of each slab at each sample, z/λ₀ across, t u_w/λ₀
/// up; white below the piston. Drawn into a temporary file, then renamed.
fn heat_map(path: &Path, title: &str, o: &Outcome) -> softgran::Result<()> {
    use plotters::prelude::*;
    softgran::plot::register_fonts();
    let fail = |e: String| softgran::Error::Io {
        path: path.to_path_buf(),
        source: std::io::Error::other(e),
    };
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent).map_err(|e| fail(e.to_string()))?;
    }
    let partial = path.with_extension("partial.png");
    {
        let root = BitMapBackend::new(&partial, (900, 700)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
        let (main, bar) = root.split_horizontally(800);
        let lam = o.lambda0;
        let x_max = o.length / lam;
        let t_max = o.profiles.last().map(|p| p.0).unwrap_or(1.0) * PISTON_SPEED / lam;
        let mut chart = ChartBuilder::on(&main)
            .caption(title, ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..x_max, 0.0..t_max)
            .map_err(|e| fail(e.to_string()))?;
        chart
            .configure_mesh()
            .x_desc("z / lambda0")
            .y_desc("t uw / lambda0")
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(|e| fail(e.to_string()))?;
        let nu_max = 0.65;
        let dt = o.profiles.first().map(|p| p.0).unwrap_or(1.0) * PISTON_SPEED / lam;
        let cells = o.profiles.iter().flat_map(|(t, p)| {
            let y = t * PISTON_SPEED / lam;
            // The last bin is cut by the far wall (a noisy sliver): left out.
            let full = &p[..p.len().saturating_sub(1)];
            full.iter().map(move |s| {
                let w = if p.len() > 1 {
                    (p[1].center - p[0].center) / lam
                } else {
                    0.0
                };
                let x = s.center / lam;
                let c = colour(s.volume_fraction / nu_max);
                Rectangle::new(
                    // Rows overlap by 2 % so that pixel rounding leaves no gaps.
                    [(x - 0.5 * w, y - 0.51 * dt), (x + 0.5 * w, y + 0.51 * dt)],
                    c.filled(),
                )
            })
        });
        chart.draw_series(cells).map_err(|e| fail(e.to_string()))?;
        // Colour bar.
        let steps = 50;
        let h = 560.0;
        for k in 0..steps {
            let f = k as f64 / steps as f64;
            let y0 = 60 + (h * (1.0 - f - 1.0 / steps as f64)) as i32;
            let y1 = 60 + (h * (1.0 - f)) as i32;
            bar.draw(&Rectangle::new([(10, y0), (40, y1)], colour(f).filled()))
                .map_err(|e| fail(e.to_string()))?;
        }
        for v in [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6] {
            let y = 60 + (h * (1.0 - v / nu_max)) as i32;
            bar.draw(&Text::new(
                format!("{v:.1}"),
                (45, y - 7),
                ("sans-serif", 13),
            ))
            .map_err(|e| fail(e.to_string()))?;
        }
        bar.draw(&Text::new("nu", (15, 35), ("sans-serif", 16)))
            .map_err(|e| fail(e.to_string()))?;
        root.present().map_err(|e| fail(e.to_string()))?;
    }
    std::fs::rename(&partial, path).map_err(|e| fail(e.to_string()))
}

/// A blue-to-red colour scale for f ∈ [0, 1].
fn colour(f: f64) -> plotters::style::RGBColor {
    let f = f.clamp(0.0, 1.0);
    let stops = [
        (0.0, [48, 18, 59]),
        (0.25, [40, 140, 230]),
        (0.5, [60, 220, 120]),
        (0.75, [250, 190, 40]),
        (1.0, [180, 20, 10]),
    ];
    let k = stops
        .iter()
        .rposition(|s| s.0 <= f)
        .unwrap_or(0)
        .min(stops.len() - 2);
    let (a, b) = (stops[k], stops[k + 1]);
    let x = (f - a.0) / (b.0 - a.0);
    let mix = |i: usize| (a.1[i] as f64 + x * (b.1[i] as f64 - a.1[i] as f64)).round() as u8;
    plotters::style::RGBColor(mix(0), mix(1), mix(2))
}

//! Initial states: random non-overlapping placement (cell grid, O(N)), FCC
//! lattice, Maxwell–Boltzmann velocities rescaled to the exact target T with
//! zero total momentum, or all at rest.
//!
//! Determinism: everything is drawn from ChaCha8 (value-stable across
//! platforms and rand_chacha releases) seeded by `initial.seed`, positions on
//! stream 1 and velocities on stream 2, so changing the placement does not
//! change the velocity draw. Same seed, same state, bit for bit.
//!
//! A lattice start is dense and ordered; the engines melt it with a short
//! hard-sphere run before the main run ([`needs_melting`]).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use crate::Vec3;
use crate::derived::Derived;
use crate::error::InputError;
use crate::scene::{Placement, Scene};
use crate::system::{Boundaries, System};

/// RNG stream of the placement.
const PLACEMENT_STREAM: u64 = 1;
/// RNG stream of the velocities.
const VELOCITY_STREAM: u64 = 2;

/// Attempts per particle before random placement gives up.
pub const MAX_ATTEMPTS_PER_PARTICLE: u64 = 200_000;

/// The seeded generator of one stream of a run.
pub fn stream_rng(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng
}

/// Whether the initial state must be melted by a hard-sphere run before the
/// main run (lattice starts).
pub fn needs_melting(scene: &Scene) -> bool {
    scene.initial.placement == Placement::Lattice
}

/// Builds the initial state of a validated scene. `file` names the scene in
/// errors (a placement that cannot be achieved is an input error).
pub fn initial_state(scene: &Scene, derived: &Derived, file: &str) -> Result<System, InputError> {
    let boundaries = Boundaries::from_scene(scene);
    let radius = derived.constants.radius;
    let n = scene.domain.n_particles;
    let seed = scene.initial.seed;
    let mut rng = stream_rng(seed, PLACEMENT_STREAM);
    let positions = match scene.initial.placement {
        Placement::Random => place_random(&boundaries, radius, n, &mut rng)
            .map_err(|reason| InputError::new(file, "initial.placement", reason))?,
        Placement::Lattice => place_lattice(&boundaries, radius, n, &mut rng)
            .map_err(|reason| InputError::new(file, "initial.placement", reason))?,
    };
    let mut rng = stream_rng(seed, VELOCITY_STREAM);
    let velocities = if derived.temperature > 0.0 {
        maxwell_boltzmann(n, derived.temperature, &mut rng)
    } else {
        vec![Vec3::zeros(); n]
    };
    Ok(System {
        constants: derived.constants,
        boundaries,
        positions,
        velocities,
        time: 0.0,
    })
}

/// Range of allowed centre coordinates along an axis: the whole period, or
/// [R, L − R] between walls.
fn axis_range(boundaries: &Boundaries, axis: usize, radius: f64) -> (f64, f64) {
    let l = boundaries.lengths[axis];
    if boundaries.periodic[axis] {
        (0.0, l)
    } else {
        (radius, l - radius)
    }
}

/// Random sequential addition of `n` non-overlapping spheres with a cell grid
/// of cells at least 2R wide: each trial checks the 27 cells around it, so
/// the cost is O(1) per trial. Fails (with the reason) after
/// [`MAX_ATTEMPTS_PER_PARTICLE`] rejected trials for one particle.
pub fn place_random(
    boundaries: &Boundaries,
    radius: f64,
    n: usize,
    rng: &mut impl Rng,
) -> Result<Vec<Vec3>, String> {
    let sigma = 2.0 * radius;
    let sigma2 = sigma * sigma;
    // Cells at least 2R wide (so the 27 neighbours hold every possible
    // overlap) and no more cells than about 2 per particle (so a very dilute
    // box does not allocate an astronomically large grid).
    let volume: f64 = boundaries.lengths.iter().product();
    let min_width = sigma.max((volume / (2.0 * n as f64)).cbrt());
    let cells: [usize; 3] =
        std::array::from_fn(|a| ((boundaries.lengths[a] / min_width).floor() as usize).max(1));
    let width: [f64; 3] = std::array::from_fn(|a| boundaries.lengths[a] / cells[a] as f64);
    let n_cells = cells[0] * cells[1] * cells[2];
    // Linked cell lists: head per cell, next per particle.
    let mut head = vec![u32::MAX; n_cells];
    let mut next: Vec<u32> = Vec::with_capacity(n);
    let mut positions: Vec<Vec3> = Vec::with_capacity(n);
    let ranges: [(f64, f64); 3] = std::array::from_fn(|a| axis_range(boundaries, a, radius));
    let cell_of = |p: &Vec3| -> [usize; 3] {
        std::array::from_fn(|a| ((p[a] / width[a]) as usize).min(cells[a] - 1))
    };
    for index in 0..n {
        let mut attempts = 0u64;
        loop {
            attempts += 1;
            if attempts > MAX_ATTEMPTS_PER_PARTICLE {
                return Err(format!(
                    "random placement could not place particle {} of {n} after \
                     {MAX_ATTEMPTS_PER_PARTICLE} attempts (too close to jamming); use \
                     placement = \"lattice\"",
                    index + 1
                ));
            }
            let p = Vec3::new(
                rng.random_range(ranges[0].0..ranges[0].1),
                rng.random_range(ranges[1].0..ranges[1].1),
                rng.random_range(ranges[2].0..ranges[2].1),
            );
            let c = cell_of(&p);
            let mut free = true;
            'search: for dx in -1i64..=1 {
                for dy in -1i64..=1 {
                    for dz in -1i64..=1 {
                        let mut neighbour = [0usize; 3];
                        for (a, d) in [dx, dy, dz].into_iter().enumerate() {
                            let k = c[a] as i64 + d;
                            let m = cells[a] as i64;
                            neighbour[a] = if boundaries.periodic[a] {
                                k.rem_euclid(m) as usize
                            } else if k < 0 || k >= m {
                                usize::MAX
                            } else {
                                k as usize
                            };
                        }
                        if neighbour.contains(&usize::MAX) {
                            continue;
                        }
                        let cell =
                            (neighbour[0] * cells[1] + neighbour[1]) * cells[2] + neighbour[2];
                        let mut j = head[cell];
                        while j != u32::MAX {
                            let d = boundaries.minimum_image(positions[j as usize] - p);
                            if d.norm_squared() < sigma2 {
                                free = false;
                                break 'search;
                            }
                            j = next[j as usize];
                        }
                    }
                }
            }
            if free {
                let cell = (c[0] * cells[1] + c[1]) * cells[2] + c[2];
                next.push(head[cell]);
                head[cell] = index as u32;
                positions.push(p);
                break;
            }
        }
    }
    Ok(positions)
}

/// Face-centred cubic lattice with n_x × n_y × n_z cubic cells (4 sites each)
/// stretched to the box. On a periodic axis the 2 n_i planes of sites are
/// spaced L_i / (2 n_i); between walls they run from R to L_i − R. When the
/// lattice has more sites than particles, a seeded random subset is kept
/// (vacancies spread evenly, as a melt needs). Fails when neighbouring sites
/// would be closer than 2R.
pub fn place_lattice(
    boundaries: &Boundaries,
    radius: f64,
    n: usize,
    rng: &mut impl Rng,
) -> Result<Vec<Vec3>, String> {
    let sigma = 2.0 * radius;
    let lengths = boundaries.lengths;
    let volume = lengths[0] * lengths[1] * lengths[2];
    let cell_guess = (4.0 * volume / n as f64).cbrt();
    let mut cells: [usize; 3] =
        std::array::from_fn(|a| ((lengths[a] / cell_guess).round() as usize).max(1));
    while 4 * cells[0] * cells[1] * cells[2] < n {
        // Refine the axis whose cells are currently the longest.
        let axis = (0..3)
            .max_by(|&a, &b| {
                (lengths[a] / cells[a] as f64).total_cmp(&(lengths[b] / cells[b] as f64))
            })
            .unwrap_or(0);
        cells[axis] += 1;
    }
    // Plane spacing h_i and first plane position per axis.
    let mut spacing = [0.0; 3];
    let mut origin = [0.0; 3];
    for a in 0..3 {
        let planes = 2 * cells[a];
        if boundaries.periodic[a] {
            spacing[a] = lengths[a] / planes as f64;
            origin[a] = 0.5 * spacing[a];
        } else {
            spacing[a] = if planes > 1 {
                (lengths[a] - 2.0 * radius) / (planes - 1) as f64
            } else {
                0.0
            };
            origin[a] = radius;
        }
    }
    // FCC nearest neighbours differ by one plane spacing on two axes.
    let nearest = (0..3)
        .flat_map(|a| (a + 1..3).map(move |b| (a, b)))
        .map(|(a, b)| (spacing[a] * spacing[a] + spacing[b] * spacing[b]).sqrt())
        .fold(f64::INFINITY, f64::min);
    // On a walled axis with a single cell the only planes are the two walls' sides.
    if nearest.is_nan() || nearest <= sigma {
        return Err(format!(
            "an FCC lattice of {}x{}x{} cells does not fit: neighbouring sites would be \
             {:.4} diameters apart (< 1); use fewer particles, a lower volume fraction or \
             a box aspect closer to the cell counts",
            cells[0],
            cells[1],
            cells[2],
            nearest / sigma
        ));
    }
    let mut sites = Vec::with_capacity(4 * cells[0] * cells[1] * cells[2]);
    for i in 0..2 * cells[0] {
        for j in 0..2 * cells[1] {
            for k in 0..2 * cells[2] {
                // FCC sites: plane indices with an even sum.
                if (i + j + k) % 2 == 0 {
                    sites.push(Vec3::new(
                        origin[0] + i as f64 * spacing[0],
                        origin[1] + j as f64 * spacing[1],
                        origin[2] + k as f64 * spacing[2],
                    ));
                }
            }
        }
    }
    if sites.len() > n {
        // Partial Fisher–Yates: choose n sites, then restore spatial order.
        let mut order: Vec<usize> = (0..sites.len()).collect();
        for i in 0..n {
            let j = rng.random_range(i..order.len());
            order.swap(i, j);
        }
        let mut chosen = order[..n].to_vec();
        chosen.sort_unstable();
        Ok(chosen.into_iter().map(|i| sites[i]).collect())
    } else {
        Ok(sites)
    }
}

/// Maxwell–Boltzmann velocities [m/s] for `n` particles: Gaussian draws, the
/// mean removed (zero total momentum), then scaled so that
/// Σ|v|²/(3n) equals `temperature` [m² s⁻²] exactly (to round-off).
pub fn maxwell_boltzmann(n: usize, temperature: f64, rng: &mut impl Rng) -> Vec<Vec3> {
    let mut velocities: Vec<Vec3> = (0..n)
        .map(|_| {
            Vec3::new(
                rng.sample(StandardNormal),
                rng.sample(StandardNormal),
                rng.sample(StandardNormal),
            )
        })
        .collect();
    let mean = velocities.iter().sum::<Vec3>() / n as f64;
    for v in &mut velocities {
        *v -= mean;
    }
    let measured = crate::units::granular_temperature(&velocities);
    if measured > 0.0 {
        let scale = (temperature / measured).sqrt();
        for v in &mut velocities {
            *v *= scale;
        }
    }
    velocities
}

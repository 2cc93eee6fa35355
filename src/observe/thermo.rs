//! Time averages of the equation of state: z and ψ with blocked errors,
//! the same for every engine.

use super::{BlockAverages, Observer, Phase, Sample};
use crate::Result;

/// Index of each interval quantity in the block sums.
const VIRIAL: usize = 0;
const TEMPERATURE_TIME: usize = 1;
const ELASTIC_TIME: usize = 2;
const KINETIC_TIME: usize = 3;
const TIME: usize = 4;

/// Time averages of the measured stretch (§0, DESIGN.md §5):
/// z = 1 + ΔI_W / (3 N m ∫T dt) from the virial integral I_W and
/// ψ = ∫(K_pec + U) dt / (N m ∫T dt) = 3/2 + ∫U dt / (N m ∫T dt) (K_pec =
/// (3/2) N m T by the definition of T), ratios of time integrals, with
/// standard errors from a blocking analysis ([`BlockAverages`]).
///
/// The first measurement sample is the origin; each later sample closes
/// the interval since the one before, whose ∫T dt and ∫(K_pec + U) dt are
/// taken as the sample's values times the interval (exact for a fixed-step
/// engine sampled every step, the rectangle rule for timed samples).
#[derive(Debug, Clone)]
pub struct ThermoAverages {
    blocks: BlockAverages<5>,
    n_particles: f64,
    mass: f64,
    /// (time [s], virial integral [J s]) of the previous sample.
    last: Option<(f64, f64)>,
}

/// Results of [`ThermoAverages`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EquationOfState {
    /// z [–].
    pub z: f64,
    /// Standard error of z [–] (NaN with fewer than 2 blocks).
    pub z_stderr: f64,
    /// ψ [–].
    pub psi: f64,
    /// Standard error of ψ [–].
    pub psi_stderr: f64,
    /// ⟨T⟩ [m² s⁻²], time average.
    pub temperature: f64,
    /// Standard error of ⟨T⟩ [m² s⁻²].
    pub temperature_stderr: f64,
    /// ⟨K⟩ \[J], lab frame.
    pub kinetic: f64,
    /// ⟨U⟩ \[J].
    pub elastic: f64,
    /// Sample intervals per fine block [–].
    pub block_samples: u64,
    /// Complete fine blocks [–].
    pub blocks: usize,
    /// Blocks at the blocking level that gave z's error [–].
    pub error_blocks: usize,
    /// Sample intervals [–].
    pub samples: u64,
    /// Measured time ΣΔt \[s].
    pub time: f64,
}

impl ThermoAverages {
    /// Averages over fine blocks of `block_samples` sample intervals.
    pub fn new(block_samples: u64) -> Self {
        Self {
            blocks: BlockAverages::new(block_samples),
            n_particles: 0.0,
            mass: 0.0,
            last: None,
        }
    }

    /// The averages so far.
    pub fn result(&self) -> EquationOfState {
        let nm = self.n_particles * self.mass;
        let b = &self.blocks;
        let zx = b.ratio(|v| v[VIRIAL], |v| 3.0 * nm * v[TEMPERATURE_TIME]);
        let elastic = b.ratio(|v| v[ELASTIC_TIME], |v| nm * v[TEMPERATURE_TIME]);
        let temperature = b.ratio(|v| v[TEMPERATURE_TIME], |v| v[TIME]);
        let totals = b.totals();
        EquationOfState {
            z: 1.0 + zx.value,
            z_stderr: zx.stderr,
            psi: 1.5 + elastic.value,
            psi_stderr: elastic.stderr,
            temperature: temperature.value,
            temperature_stderr: temperature.stderr,
            kinetic: totals[KINETIC_TIME] / totals[TIME],
            elastic: totals[ELASTIC_TIME] / totals[TIME],
            block_samples: b.block_len(),
            blocks: b.n_blocks(),
            error_blocks: zx.blocks,
            samples: b.samples(),
            time: totals[TIME],
        }
    }
}

impl Observer for ThermoAverages {
    fn setup(&mut self, info: &super::RunInfo) -> Result<()> {
        self.n_particles = info.n_particles as f64;
        self.mass = info.mass;
        Ok(())
    }

    fn sample(&mut self, sample: &Sample<'_>) -> Result<()> {
        if sample.phase != Phase::Measurement {
            return Ok(());
        }
        let t = sample.thermo;
        if let Some((time, integral)) = self.last {
            let dt = sample.time - time;
            if dt > 0.0 {
                let mut v = [0.0; 5];
                v[VIRIAL] = t.virial_integral - integral;
                v[TEMPERATURE_TIME] = t.temperature * dt;
                v[ELASTIC_TIME] = t.elastic * dt;
                v[KINETIC_TIME] = t.kinetic * dt;
                v[TIME] = dt;
                self.blocks.push(v);
            }
        }
        self.last = Some((sample.time, t.virial_integral));
        Ok(())
    }
}

//! Time averages of the equation of state: z and ψ with blocked errors.

use super::{BlockAverages, Observer, Phase, Sample};
use crate::Result;

/// Index of each averaged quantity in the block sums.
const VIRIAL: usize = 0;
const PECULIAR_KINETIC: usize = 1;
const ELASTIC: usize = 2;
const TEMPERATURE: usize = 3;
const KINETIC: usize = 4;

/// Averages of the measured stretch: z = 1 + ⟨W⟩/(3 N m ⟨T⟩) and
/// ψ = (⟨K_pec⟩ + ⟨U⟩)/(N m ⟨T⟩) (§0, DESIGN.md §5), ratios of time
/// averages, with standard errors from block averages.
#[derive(Debug, Clone)]
pub struct ThermoAverages {
    blocks: BlockAverages<5>,
    n_particles: f64,
    mass: f64,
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
    /// ⟨T⟩ [m² s⁻²].
    pub temperature: f64,
    /// ⟨K⟩ [J], lab frame.
    pub kinetic: f64,
    /// ⟨U⟩ [J].
    pub elastic: f64,
    /// Samples per block [–].
    pub block_samples: u64,
    /// Complete blocks [–].
    pub blocks: usize,
    /// Samples [–].
    pub samples: u64,
}

impl ThermoAverages {
    /// Averages over blocks of `block_samples` samples.
    pub fn new(block_samples: u64) -> Self {
        Self {
            blocks: BlockAverages::new(block_samples),
            n_particles: 0.0,
            mass: 0.0,
        }
    }

    /// The averages so far.
    pub fn result(&self) -> EquationOfState {
        let nm = self.n_particles * self.mass;
        let (z, z_stderr) = self
            .blocks
            .ratio(|v| 1.0 + v[VIRIAL] / (3.0 * nm * v[TEMPERATURE]));
        let (psi, psi_stderr) = self
            .blocks
            .ratio(|v| (v[PECULIAR_KINETIC] + v[ELASTIC]) / (nm * v[TEMPERATURE]));
        let means = self.blocks.means();
        EquationOfState {
            z,
            z_stderr,
            psi,
            psi_stderr,
            temperature: means[TEMPERATURE],
            kinetic: means[KINETIC],
            elastic: means[ELASTIC],
            block_samples: self.blocks.block_len(),
            blocks: self.blocks.n_blocks(),
            samples: self.blocks.samples(),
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
        if sample.phase == Phase::Measurement {
            let t = sample.thermo;
            let mut v = [0.0; 5];
            v[VIRIAL] = t.virial;
            v[PECULIAR_KINETIC] = t.peculiar_kinetic;
            v[ELASTIC] = t.elastic;
            v[TEMPERATURE] = t.temperature;
            v[KINETIC] = t.kinetic;
            self.blocks.push(v);
        }
        Ok(())
    }
}

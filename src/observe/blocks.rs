//! Block averages with standard errors by a blocking analysis
//! (Flyvbjerg & Petersen, J. Chem. Phys. 91, 461 (1989)).
//!
//! A run is cut into consecutive *fine blocks* of a fixed number of samples;
//! each fine block keeps the sums of `K` extensive quantities (for instance
//! the virial integral ΔW and ∫T dt over the block). An estimate is a ratio
//! of two linear forms of the totals, R = a(Σ) / b(Σ), and its standard error
//! at one blocking level (blocks of 2^L fine blocks) is the delta-method
//! value
//!
//! σ_R² = Σ_b (a_b − R b_b)² / (n (n − 1) b̄²),
//!
//! which needs no division by a single block's denominator (a block without
//! contacts is fine). Correlated samples make the small-block levels too
//! optimistic; the levels rise to a plateau once blocks are longer than the
//! correlation time. The reported error is the largest over every level that
//! still has at least [`MIN_BLOCKS`] blocks, a conservative reading of the
//! plateau, and the level it came from is reported with it.

/// Fewest blocks a level may have to count in the error estimate [–].
pub const MIN_BLOCKS: usize = 20;

/// A ratio estimate with its blocked standard error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// R = a(totals) / b(totals), over every sample.
    pub value: f64,
    /// Standard error (NaN with fewer than 2 complete fine blocks).
    pub stderr: f64,
    /// Blocks at the level that gave `stderr` [–].
    pub blocks: usize,
}

/// Running fine-block sums of `K` quantities.
#[derive(Debug, Clone)]
pub struct BlockAverages<const K: usize> {
    block_len: u64,
    in_block: u64,
    current: [f64; K],
    total: [f64; K],
    samples: u64,
    blocks: Vec<[f64; K]>,
}

impl<const K: usize> BlockAverages<K> {
    /// Fine blocks of `block_len` samples (at least 1).
    pub fn new(block_len: u64) -> Self {
        Self {
            block_len: block_len.max(1),
            in_block: 0,
            current: [0.0; K],
            total: [0.0; K],
            samples: 0,
            blocks: Vec::with_capacity(512),
        }
    }

    /// Samples per fine block [–].
    pub fn block_len(&self) -> u64 {
        self.block_len
    }

    /// Complete fine blocks so far [–] (an incomplete last block counts in
    /// the totals, not in the errors).
    pub fn n_blocks(&self) -> usize {
        self.blocks.len()
    }

    /// Samples seen [–].
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// Adds one sample of the `K` quantities.
    pub fn push(&mut self, values: [f64; K]) {
        for (k, value) in values.into_iter().enumerate() {
            self.current[k] += value;
            self.total[k] += value;
        }
        self.samples += 1;
        self.in_block += 1;
        if self.in_block == self.block_len {
            self.blocks.push(self.current);
            self.current = [0.0; K];
            self.in_block = 0;
        }
    }

    /// Sums of every quantity over all samples.
    pub fn totals(&self) -> [f64; K] {
        self.total
    }

    /// Mean of every quantity per sample (NaN before the first).
    pub fn means(&self) -> [f64; K] {
        let n = self.samples as f64;
        self.total.map(|s| s / n)
    }

    /// R = a(Σ)/b(Σ) for linear forms `a`, `b` of the sums, with the blocked
    /// standard error described in the module docs.
    pub fn ratio(&self, a: impl Fn(&[f64; K]) -> f64, b: impl Fn(&[f64; K]) -> f64) -> Estimate {
        let value = a(&self.total) / b(&self.total);
        let mut best = Estimate {
            value,
            stderr: f64::NAN,
            blocks: 0,
        };
        let mut level: Vec<[f64; K]> = self.blocks.clone();
        loop {
            let n = level.len();
            if n < 2 {
                break;
            }
            let ab: Vec<(f64, f64)> = level.iter().map(|s| (a(s), b(s))).collect();
            let mean_b = ab.iter().map(|p| p.1).sum::<f64>() / n as f64;
            let var = ab.iter().map(|(x, y)| (x - value * y).powi(2)).sum::<f64>()
                / (n as f64 * (n as f64 - 1.0));
            let se = var.sqrt() / mean_b.abs();
            // The finest level always counts (so short runs still get an
            // error); coarser ones while they keep MIN_BLOCKS blocks.
            if best.stderr.is_nan() || se > best.stderr {
                best.stderr = se;
                best.blocks = n;
            }
            if n / 2 < MIN_BLOCKS {
                break;
            }
            level = level
                .chunks_exact(2)
                .map(|pair| {
                    let mut s = pair[0];
                    for (k, v) in pair[1].iter().enumerate() {
                        s[k] += v;
                    }
                    s
                })
                .collect();
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};

    /// The mean of AR(1) samples x_k = ρ x_{k−1} + ε_k: its true standard
    /// error is σ_x sqrt((1 + ρ)/((1 − ρ) n)) for n ≫ the correlation time.
    fn ar1(rho: f64, n: usize, seed: u64) -> Vec<f64> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut x = 0.0;
        (0..n)
            .map(|_| {
                let e: f64 = StandardNormal.sample(&mut rng);
                x = rho * x + e;
                x
            })
            .collect()
    }

    #[test]
    fn independent_samples_give_the_textbook_error() {
        let xs = ar1(0.0, 64_000, 1);
        let mut b = BlockAverages::<2>::new(100);
        for &x in &xs {
            b.push([x, 1.0]);
        }
        let est = b.ratio(|v| v[0], |v| v[1]);
        let exact = 1.0 / (xs.len() as f64).sqrt();
        // 640 fine blocks; the max over levels down to 20 blocks is a
        // conservative estimate: within +50 % / −20 % of the exact value.
        assert!(
            est.stderr > 0.8 * exact && est.stderr < 1.5 * exact,
            "{} vs {exact}",
            est.stderr
        );
        assert!(est.value.abs() < 4.0 * exact);
    }

    #[test]
    fn correlated_samples_are_not_underestimated() {
        // ρ = 0.95: correlation time ≈ 20 samples, error 6.2× the naive one.
        let rho: f64 = 0.95;
        let n = 200_000;
        let xs = ar1(rho, n, 7);
        let sigma_x = (1.0 / (1.0 - rho * rho)).sqrt();
        let exact = sigma_x * ((1.0 + rho) / ((1.0 - rho) * n as f64)).sqrt();
        // Fine blocks of 10 samples: shorter than the correlation time, so a
        // single-level error at the finest level is far too small…
        let mut b = BlockAverages::<2>::new(10);
        for &x in &xs {
            b.push([x, 1.0]);
        }
        let finest = {
            let m: Vec<f64> = b.blocks.iter().map(|s| s[0] / s[1]).collect();
            let mean = m.iter().sum::<f64>() / m.len() as f64;
            (m.iter().map(|v| (v - mean).powi(2)).sum::<f64>()
                / (m.len() as f64 * (m.len() as f64 - 1.0)))
                .sqrt()
        };
        assert!(finest < 0.6 * exact, "finest {finest} vs {exact}");
        // …while the blocking analysis reaches the plateau.
        let est = b.ratio(|v| v[0], |v| v[1]);
        assert!(
            est.stderr > 0.8 * exact && est.stderr < 1.6 * exact,
            "{} vs {exact}",
            est.stderr
        );
        assert!(est.blocks < b.n_blocks());
    }

    #[test]
    fn ratio_of_sums_and_short_runs() {
        // Blocks with a zero denominator are fine: R = Σa/Σb.
        let mut b = BlockAverages::<2>::new(1);
        for (x, y) in [(1.0, 0.0), (3.0, 2.0), (2.0, 2.0), (2.0, 0.0)] {
            b.push([x, y]);
        }
        let est = b.ratio(|v| v[0], |v| v[1]);
        assert_eq!(est.value, 2.0);
        assert!(est.stderr.is_finite());
        let short = BlockAverages::<2>::new(1000);
        assert!(short.ratio(|v| v[0], |v| v[1]).stderr.is_nan());
    }
}

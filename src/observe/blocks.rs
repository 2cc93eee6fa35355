//! Block averages with standard errors (Flyvbjerg–Petersen blocking, one level).
//!
//! Samples are grouped into consecutive blocks of a fixed number of samples;
//! each block gives one estimate of each ratio, and the standard error of the
//! mean is the spread of the block estimates over sqrt(number of blocks − 1).
//! Blocks should be longer than the correlation time of the observable (a few
//! mean free times); the caller states the block length it chose.

/// Running block sums of `K` quantities.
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
    /// Blocks of `block_len` samples (at least 1).
    pub fn new(block_len: u64) -> Self {
        Self {
            block_len: block_len.max(1),
            in_block: 0,
            current: [0.0; K],
            total: [0.0; K],
            samples: 0,
            blocks: Vec::with_capacity(64),
        }
    }

    /// Samples per block [–].
    pub fn block_len(&self) -> u64 {
        self.block_len
    }

    /// Complete blocks so far [–] (an incomplete last block is not used for errors).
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
            let n = self.block_len as f64;
            self.blocks.push(self.current.map(|s| s / n));
            self.current = [0.0; K];
            self.in_block = 0;
        }
    }

    /// Mean of every quantity over all samples (NaN before the first).
    pub fn means(&self) -> [f64; K] {
        let n = self.samples as f64;
        self.total.map(|s| s / n)
    }

    /// Estimate f(means) over all samples, and its standard error from the
    /// spread of f over the complete blocks (NaN with fewer than 2 blocks).
    pub fn ratio(&self, f: impl Fn(&[f64; K]) -> f64) -> (f64, f64) {
        let value = f(&self.means());
        let nb = self.blocks.len();
        if nb < 2 {
            return (value, f64::NAN);
        }
        let estimates = self.blocks.iter().map(&f);
        let mean = estimates.clone().sum::<f64>() / nb as f64;
        let var = estimates.map(|e| (e - mean).powi(2)).sum::<f64>() / (nb - 1) as f64;
        (value, (var / nb as f64).sqrt())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn block_error_of_independent_samples_matches_the_textbook_value() {
        // Alternating ±1: every block of 2 averages exactly 0, so the blocked
        // error is 0 while the mean is 0; blocks of 1 give 1/sqrt(n).
        let mut b = BlockAverages::<1>::new(2);
        let mut c = BlockAverages::<1>::new(1);
        for i in 0..100 {
            let x = if i % 2 == 0 { 1.0 } else { -1.0 };
            b.push([x]);
            c.push([x]);
        }
        assert_eq!(b.n_blocks(), 50);
        let (m, e) = b.ratio(|v| v[0]);
        assert_eq!((m, e), (0.0, 0.0));
        let (_, e) = c.ratio(|v| v[0]);
        // Sample variance 100/99 over 100 samples.
        assert!((e - (100.0f64 / 99.0 / 100.0).sqrt()).abs() < 1e-12);
        let short = BlockAverages::<1>::new(1000);
        assert!(short.ratio(|v| v[0]).1.is_nan());
    }
}

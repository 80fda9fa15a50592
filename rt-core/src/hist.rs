//! Fixed-capacity timing histograms (allocated at configure time, updated in the loop):
//! 1 µs bins up to 20 ms, plus the exact maximum.

use alloc::vec;
use alloc::vec::Vec;

const BINS: usize = 20_000;

#[derive(Clone, Debug)]
pub struct Histogram {
    counts: Vec<u64>,
    overflow: u64,
    n: u64,
    max_ns: u64,
}

impl Default for Histogram {
    fn default() -> Self {
        Self::new()
    }
}

/// Percentiles in microseconds.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Percentiles {
    pub p50: f64,
    pub p99: f64,
    pub p999: f64,
    pub max: f64,
}

impl Histogram {
    pub fn new() -> Self {
        Self {
            counts: vec![0; BINS],
            overflow: 0,
            n: 0,
            max_ns: 0,
        }
    }

    #[inline]
    pub fn record_ns(&mut self, ns: u64) {
        let b = (ns / 1000) as usize;
        if b < BINS {
            self.counts[b] += 1;
        } else {
            self.overflow += 1;
        }
        self.n += 1;
        if ns > self.max_ns {
            self.max_ns = ns;
        }
    }

    pub fn count(&self) -> u64 {
        self.n
    }

    /// Width of a bin (µs).
    pub const BIN_US: f64 = 1.0;

    /// Counts per bin (bin `i` holds `[i, i+1)` µs), up to the last non-empty bin.
    pub fn counts(&self) -> &[u64] {
        let end = self
            .counts
            .iter()
            .rposition(|&c| c > 0)
            .map(|i| i + 1)
            .unwrap_or(0);
        &self.counts[..end]
    }

    /// Samples beyond the last bin (≥ 20 ms).
    pub fn overflow(&self) -> u64 {
        self.overflow
    }

    /// Upper edge (µs) of the bin holding quantile `p` (0..1); overflow reports the max.
    pub fn quantile_us(&self, p: f64) -> f64 {
        if self.n == 0 {
            return 0.0;
        }
        let target = crate::math::floor(p * (self.n - 1) as f64) as u64 + 1;
        let mut acc = 0;
        for (i, c) in self.counts.iter().enumerate() {
            acc += c;
            if acc >= target {
                return ((i + 1) as f64).min(self.max_ns as f64 / 1000.0);
            }
        }
        self.max_ns as f64 / 1000.0
    }

    pub fn percentiles(&self) -> Percentiles {
        Percentiles {
            p50: self.quantile_us(0.5),
            p99: self.quantile_us(0.99),
            p999: self.quantile_us(0.999),
            max: self.max_ns as f64 / 1000.0,
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn quantiles_of_a_known_distribution() {
        let mut h = super::Histogram::new();
        for i in 0..1000u64 {
            h.record_ns(i * 1000 + 500); // 0.5 .. 999.5 µs
        }
        let p = h.percentiles();
        assert_eq!(p.p50, 500.0);
        assert_eq!(p.p99, 990.0);
        assert_eq!(p.max, 999.5);
        let c = h.counts();
        assert_eq!(c.len(), 1000);
        assert!(c.iter().all(|&k| k == 1));
        h.record_ns(2_500);
        h.record_ns(25_000_000);
        assert_eq!(
            (h.counts()[2], h.counts().len(), h.overflow()),
            (2, 1000, 1)
        );
        assert_eq!(super::Histogram::new().counts(), &[] as &[u64]);
    }
}

//! Rainflow cycle counting to ASTM E1049-85 (section 5.4.4), the counting every durability
//! tool uses to turn a load history into cycles that an S-N curve can judge.
//!
//! The counter is streaming: samples go in one at a time ([`Rainflow::push`]), turning
//! points are found on the fly, closed cycles are handed to a sink as soon as they are
//! closed, and [`Rainflow::finish`] counts the residue as half cycles (count 0.5). Memory is
//! the residue stack only, so stress recovery can count thousands of planes per node while
//! the stress history streams past in blocks.

/// A counted cycle: stress range (max − min), mean, and count (1 or 0.5).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cycle {
    pub range: f64,
    pub mean: f64,
    pub count: f64,
}

/// Streaming ASTM E1049-85 rainflow counter.
#[derive(Clone, Debug, Default)]
pub struct Rainflow {
    /// Reversals not yet closed (the residue), oldest first.
    stack: Vec<f64>,
    /// The running extreme since the last reversal, and the direction towards it
    /// (+1 rising, −1 falling, 0 not yet known).
    candidate: f64,
    direction: i8,
    started: bool,
}

impl Rainflow {
    pub fn new() -> Self {
        Self::default()
    }

    /// Forgets everything; keeps the allocated stack.
    pub fn reset(&mut self) {
        self.stack.clear();
        self.direction = 0;
        self.started = false;
    }

    /// Feeds one sample; calls `sink(range, mean, count)` for each cycle it closes.
    #[inline]
    pub fn push(&mut self, x: f64, sink: &mut impl FnMut(f64, f64, f64)) {
        if !self.started {
            // The first point of the history is a reversal (ASTM: the start S).
            self.started = true;
            self.candidate = x;
            self.add_reversal(x, sink);
            return;
        }
        let d = x - self.candidate;
        if d == 0.0 {
            return; // plateau: not a reversal
        }
        let dir = if d > 0.0 { 1 } else { -1 };
        if self.direction == 0 {
            // Leaving the start point; the start was already recorded.
            self.direction = dir;
            self.candidate = x;
        } else if dir == self.direction {
            self.candidate = x; // still climbing (or falling): a new extreme
        } else {
            // Turned: the candidate was a peak or valley.
            let r = self.candidate;
            self.add_reversal(r, sink);
            self.direction = dir;
            self.candidate = x;
        }
    }

    /// Ends the history: the last point is a reversal, and what remains on the stack is
    /// counted as half cycles. The counter is reset for reuse.
    pub fn finish(&mut self, sink: &mut impl FnMut(f64, f64, f64)) {
        if self.started && self.direction != 0 {
            let r = self.candidate;
            self.add_reversal(r, sink);
        }
        for w in self.stack.windows(2) {
            sink((w[1] - w[0]).abs(), 0.5 * (w[0] + w[1]), 0.5);
        }
        self.reset();
    }

    #[inline]
    fn add_reversal(&mut self, r: f64, sink: &mut impl FnMut(f64, f64, f64)) {
        self.stack.push(r);
        loop {
            let n = self.stack.len();
            if n < 3 {
                return;
            }
            let x = (self.stack[n - 1] - self.stack[n - 2]).abs();
            let y = (self.stack[n - 2] - self.stack[n - 3]).abs();
            if x < y {
                return;
            }
            let mean = 0.5 * (self.stack[n - 2] + self.stack[n - 3]);
            if n == 3 {
                // Y contains the start point: half a cycle, and the start is discarded.
                sink(y, mean, 0.5);
                self.stack.remove(0);
            } else {
                sink(y, mean, 1.0);
                let last = self.stack[n - 1];
                self.stack.truncate(n - 3);
                self.stack.push(last);
            }
        }
    }
}

/// Counts a whole signal; cycles in the order they are closed, then the residue.
pub fn count(signal: &[f64]) -> Vec<Cycle> {
    let mut rf = Rainflow::new();
    let mut out = Vec::new();
    let mut sink = |range, mean, count| out.push(Cycle { range, mean, count });
    for &x in signal {
        rf.push(x, &mut sink);
    }
    rf.finish(&mut sink);
    out
}

/// The turning points of a signal (first and last point included, plateaus merged).
pub fn reversals(signal: &[f64]) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::new();
    for &x in signal {
        match out.len() {
            0 => out.push(x),
            1 => {
                if x != out[0] {
                    out.push(x)
                }
            }
            n => {
                let (a, b) = (out[n - 2], out[n - 1]);
                if x == b {
                    continue;
                }
                if (b - a) * (x - b) > 0.0 {
                    out[n - 1] = x; // same direction: extend
                } else {
                    out.push(x);
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// Aggregates cycles by range into (range, total count), ranges ascending.
    fn histogram(c: &[Cycle]) -> Vec<(f64, f64)> {
        let mut h: Vec<(f64, f64)> = Vec::new();
        for cy in c {
            match h.iter_mut().find(|(r, _)| *r == cy.range) {
                Some(e) => e.1 += cy.count,
                None => h.push((cy.range, cy.count)),
            }
        }
        h.sort_by(|a, b| a.0.total_cmp(&b.0));
        h
    }

    #[test]
    fn astm_e1049_example_matches_the_standard_table() {
        // ASTM E1049-85 Fig. 6 / Table 4: load -2 1 -3 5 -1 3 -4 4 -2.
        let c = count(&[-2.0, 1.0, -3.0, 5.0, -1.0, 3.0, -4.0, 4.0, -2.0]);
        assert_eq!(
            histogram(&c),
            vec![(3.0, 0.5), (4.0, 1.5), (6.0, 0.5), (8.0, 1.0), (9.0, 0.5)]
        );
        // Means and order as counted (same as the reference `rainflow` package).
        let got: Vec<(f64, f64, f64)> = c.iter().map(|c| (c.range, c.mean, c.count)).collect();
        assert_eq!(
            got,
            vec![
                (3.0, -0.5, 0.5),
                (4.0, -1.0, 0.5),
                (4.0, 1.0, 1.0),
                (8.0, 1.0, 0.5),
                (9.0, 0.5, 0.5),
                (8.0, 0.0, 0.5),
                (6.0, 1.0, 0.5),
            ]
        );
    }

    /// Independent O(n²) reference on the reversal list: rescan from the start after
    /// every removal (ASTM 5.4.4 applied to the whole list rather than a stack).
    fn brute_force(signal: &[f64]) -> Vec<Cycle> {
        let mut r = reversals(signal);
        let mut out = Vec::new();
        'outer: loop {
            for i in 0..r.len().saturating_sub(2) {
                let y = (r[i + 1] - r[i]).abs();
                let x = (r[i + 2] - r[i + 1]).abs();
                if x >= y {
                    let mean = 0.5 * (r[i] + r[i + 1]);
                    if i == 0 {
                        out.push(Cycle {
                            range: y,
                            mean,
                            count: 0.5,
                        });
                        r.remove(0);
                    } else {
                        out.push(Cycle {
                            range: y,
                            mean,
                            count: 1.0,
                        });
                        r.drain(i..i + 2);
                    }
                    continue 'outer;
                }
            }
            break;
        }
        for w in r.windows(2) {
            out.push(Cycle {
                range: (w[1] - w[0]).abs(),
                mean: 0.5 * (w[0] + w[1]),
                count: 0.5,
            });
        }
        out
    }

    fn sorted(mut c: Vec<Cycle>) -> Vec<(f64, f64, f64)> {
        let mut v: Vec<(f64, f64, f64)> = c.drain(..).map(|c| (c.range, c.mean, c.count)).collect();
        v.sort_by(|a, b| a.partial_cmp(b).unwrap());
        v
    }

    #[test]
    fn random_signals_equal_brute_force_reference() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for trial in 0..200 {
            let n = rng.random_range(2..400);
            // Quantized values make plateaus and equal ranges (the tie rules) frequent.
            let q = if trial % 2 == 0 { 1.0 } else { 0.01 };
            let s: Vec<f64> = (0..n)
                .map(|_| (rng.random_range(-50.0f64..50.0) / q).round() * q)
                .collect();
            let a = sorted(count(&s));
            let b = sorted(brute_force(&s));
            assert_eq!(a, b, "trial {trial}");
            // Every reversal-to-reversal excursion is accounted for: sum of counts × 2
            // equals the number of ranges between reversals.
            let nrev = reversals(&s).len();
            let total: f64 = a.iter().map(|c| 2.0 * c.2).sum();
            assert_eq!(total, (nrev.max(1) - 1) as f64, "trial {trial}");
        }
    }

    #[test]
    fn constant_amplitude_sine_counts_full_cycles() {
        // 50 periods, 20 samples each, amplitude 100 about a mean of 30, peak to peak.
        let s: Vec<f64> = (0..=1000)
            .map(|i| 30.0 + 100.0 * (2.0 * std::f64::consts::PI * i as f64 / 20.0).cos())
            .collect();
        let c = count(&s);
        // Equal ranges are counted as pairs of half cycles (ASTM: X >= Y closes the
        // start's half cycle), so the total count is what must come to 50.
        let total: f64 = c.iter().map(|c| c.count).sum();
        assert!((total - 50.0).abs() < 1e-12, "{total}");
        for cy in &c {
            assert!(
                (cy.range - 200.0).abs() < 1e-9 && (cy.mean - 30.0).abs() < 1e-9,
                "{cy:?}"
            );
        }
        assert!(count(&[]).is_empty());
        assert!(count(&[1.0, 1.0, 1.0]).is_empty());
        assert_eq!(
            count(&[0.0, 2.0]),
            vec![Cycle {
                range: 2.0,
                mean: 1.0,
                count: 0.5
            }]
        );
    }
}

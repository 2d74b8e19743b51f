//! Weights with eligibility traces (Section 3.1), updated per tick in time proportional to the
//! active features rather than to all 491.
//!
//! Lines 8-13 touch every feature on every tick: each trace entry decays and the active ones
//! grow, `e <- lambda e + g x(s)`, then every weight moves along its trace, `w <- w + step e`.
//! With one decay for all entries, the two passes over every feature can be carried by two
//! scalars. We keep, per feature, `E = e / c` and `u = w - D E`, where `c` is the product of the
//! decays since the last fold and `D` is the sum of `step * c` over the same ticks. Then:
//! - the decay of every entry, `e <- lambda e`, is `c <- lambda c` (`E` unchanged);
//! - adding `g` to the entry of an active feature is `E_i += g / c` and `u_i -= D g / c`, which
//!   leaves `w_i` as it was;
//! - the update of every weight, `w <- w + step e`, is `D <- D + step c`;
//! - `w_i = u_i + D E_i` and `e_i = c E_i` are read back where they are needed, at the active
//!   features.
//!
//! As `c` shrinks, `E` grows and `u` and `D E` cancel more, so before `c` falls below
//! [`FOLD_BELOW`] (or after [`FOLD_EVERY`] ticks, for decays close to 1) the live entries are
//! folded back into plain values: `u <- u + D E`, `E <- c E`, `D <- 0`, `c <- 1`. That bounds
//! the rounding of every weight increment to a relative `2^-52 / FOLD_BELOW` (about `2e-13`).
//!
//! The fold is also where an entry that has decayed to the threshold or below is set to exactly
//! 0 and forgotten, as RLPark's traces drop theirs: it keeps the list of live entries short
//! (features active in the last few dozen ticks) and the entries out of the slow subnormal
//! range. A threshold of 0 keeps every entry until it underflows.

mod stored;

use acrl_features::ActiveFeatures;

/// The smallest product of decays `c` kept between folds: `2^-10`.
pub const FOLD_BELOW: f64 = 1.0 / 1024.0;

/// The most ticks between folds, whatever the decay.
pub const FOLD_EVERY: u32 = 64;

/// `W` weight vectors over the same features whose traces share one decay: 1 for the critic's
/// `v` and `e_v`, 2 for an actor's `w_mu`, `w_sigma` and `e_mu`, `e_sigma`.
///
/// A state file holds `u` of every feature but the traces of the live features only (see
/// `stored`), as many values as the plain weights and traces had.
#[derive(Debug, Clone, PartialEq)]
pub struct TracedWeights<const W: usize> {
    /// Per feature, its weights and traces, together so that a tick's accesses to one feature
    /// share a cache line.
    features: Vec<Entry<W>>,
    /// Per vector, `D`: the sum of `step * c` since the last fold.
    d: [f64; W],
    /// `c`, the product of the decays since the last fold, and `1 / c`, taken once per tick.
    c: f64,
    inv_c: f64,
    /// Ticks since the last fold.
    since_fold: u32,
    /// The features whose scaled traces may be non-zero; every other feature's are exactly 0.
    live: Vec<u32>,
    threshold: f64,
}

/// One feature's stored values.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Entry<const W: usize> {
    /// `u = w - D E` of each vector.
    u: [f64; W],
    /// The traces divided by `c`.
    scaled_e: [f64; W],
    /// Whether the feature is in the live list.
    live: bool,
}

impl<const W: usize> Entry<W> {
    const ZERO: Self = Self { u: [0.0; W], scaled_e: [0.0; W], live: false };

    /// The weights `w = u + D E`, for the step sums `d`.
    #[inline(always)]
    fn weight(&self, d: &[f64; W]) -> [f64; W] {
        std::array::from_fn(|w| self.u[w] + d[w] * self.scaled_e[w])
    }
}

impl<const W: usize> TracedWeights<W> {
    /// Zero weights and traces over `n` features (Section 4: "initialized to 0"); trace entries
    /// at `threshold` or below are dropped at the folds.
    pub fn new(n: usize, threshold: f64) -> Self {
        Self {
            features: vec![Entry::ZERO; n],
            d: [0.0; W],
            c: 1.0,
            inv_c: 1.0,
            since_fold: 0,
            live: Vec::with_capacity(n),
            threshold,
        }
    }

    /// `w^T x(s)` of each vector for binary `x`: the sum of the active weights, in a fixed order
    /// (see [`interleaved_sum`]), so the same state gives the same value to the bit.
    #[inline]
    pub fn dot(&self, x: &ActiveFeatures) -> [f64; W] {
        self.check(x);
        let (d, features) = (self.d, &self.features[..]);
        // SAFETY: `i < x.end() <= features.len()`, checked above.
        interleaved_sum(x, |i| unsafe { features.get_unchecked(i as usize) }.weight(&d))
    }

    /// Panics unless every index of `x` names a feature. Once per pass, so that the pass
    /// indexes unchecked: a check at every index would add to the few instructions that each
    /// feature takes.
    #[inline(always)]
    fn check(&self, x: &ActiveFeatures) {
        let n = self.features.len();
        assert!(x.end() <= n, "feature index {} is not below the {n} features", x.end() - 1);
    }

    /// `e <- lambda e` for every entry.
    #[inline]
    pub fn decay(&mut self, lambda: f64) {
        let c = self.c * lambda;
        self.since_fold += 1;
        if c >= FOLD_BELOW && self.since_fold < FOLD_EVERY {
            self.c = c;
            self.inv_c = 1.0 / c;
        } else {
            self.fold(lambda);
        }
    }

    /// `e <- e + g` at every feature of `x` (each distinct, as the tile coder's are); `w` is
    /// left as it was.
    #[inline]
    pub fn add(&mut self, x: &ActiveFeatures, g: [f64; W]) {
        let g_scaled: [f64; W] = std::array::from_fn(|w| g[w] * self.inv_c);
        self.change_traces(x, |w, _| g_scaled[w]);
    }

    /// `e <- value` at every feature of `x`. Returns `w^T x(s)`, which the change leaves as it
    /// was.
    #[inline]
    pub fn set(&mut self, x: &ActiveFeatures, value: [f64; W]) -> [f64; W] {
        let inv_c = self.inv_c;
        self.change_traces(x, |w, scaled_e| value[w] * inv_c - scaled_e)
    }

    /// Adds `delta_e(w, E)` to the scaled trace `E` of vector `w` at every feature of `x`,
    /// keeping `w` as it was, and returns `w^T x(s)`.
    #[inline]
    #[allow(clippy::needless_range_loop, reason = "w indexes three arrays and names the vector")]
    fn change_traces(&mut self, x: &ActiveFeatures, delta_e: impl Fn(usize, f64) -> f64) -> [f64; W] {
        self.check(x);
        let d = self.d;
        let (features, live) = (&mut self.features[..], &mut self.live);
        interleaved_sum(x, |i| {
            // SAFETY: `i < x.end() <= features.len()`, checked above.
            let f = unsafe { features.get_unchecked_mut(i as usize) };
            if !f.live {
                f.live = true;
                live.push(i);
            }
            let weight = f.weight(&d);
            for w in 0..W {
                let change = delta_e(w, f.scaled_e[w]);
                f.scaled_e[w] += change;
                f.u[w] -= d[w] * change;
            }
            weight
        })
    }

    /// `w <- w + step e` for every feature, `step` per vector.
    #[inline]
    pub fn step(&mut self, step: [f64; W]) {
        for (d, step) in self.d.iter_mut().zip(step) {
            *d += step * self.c;
        }
    }

    /// `w <- w + dw` at every feature of `x` (each distinct), per vector; the traces are left
    /// as they were. Adding to `u` moves `w = u + D E` by `dw` at once.
    #[inline]
    pub fn add_weights(&mut self, x: &ActiveFeatures, dw: [f64; W]) {
        self.check(x);
        for &i in x.as_slice() {
            // SAFETY: `i < x.end() <= features.len()`, checked above.
            let f = unsafe { self.features.get_unchecked_mut(i as usize) };
            for (u, dw) in f.u.iter_mut().zip(dw) {
                *u += dw;
            }
        }
    }

    /// Sets every trace to 0; the weights are kept.
    pub fn clear_traces(&mut self) {
        self.fold(0.0);
    }

    /// Weight vector `w` over all features.
    pub fn weights(&self, w: usize) -> Vec<f64> {
        self.features.iter().map(|f| f.weight(&self.d)[w]).collect()
    }

    /// Trace `w` over all features.
    pub fn traces(&self, w: usize) -> Vec<f64> {
        self.features.iter().map(|f| self.c * f.scaled_e[w]).collect()
    }

    /// How many features there are.
    pub fn num_features(&self) -> usize {
        self.features.len()
    }

    /// How many features have a trace entry that may be non-zero.
    pub fn live(&self) -> usize {
        self.live.len()
    }

    /// Folds `D` and `c` back into plain weights and traces, with one more decay by `lambda`,
    /// and forgets the entries that have decayed to the threshold.
    #[allow(clippy::needless_range_loop, reason = "w indexes four arrays alike")]
    fn fold(&mut self, lambda: f64) {
        let (c, d, threshold) = (self.c * lambda, self.d, self.threshold);
        let (features, live) = (&mut self.features[..], &mut self.live);
        // The live entries are kept in their order, without a branch on whether each one
        // stays: which do is as good as random, and a mispredicted branch per entry cost more
        // than the fold's arithmetic.
        let mut kept = 0;
        for k in 0..live.len() {
            let i = live[k];
            // SAFETY: a live index was an index of a checked `x`, or was checked against the
            // features when read from a state file.
            let f = unsafe { features.get_unchecked_mut(i as usize) };
            let mut zero = true;
            for w in 0..W {
                f.u[w] += d[w] * f.scaled_e[w];
                let decayed = c * f.scaled_e[w];
                f.scaled_e[w] = if decayed.abs() > threshold { decayed } else { 0.0 };
                zero &= f.scaled_e[w] == 0.0;
            }
            f.live = !zero;
            live[kept] = i;
            kept += usize::from(!zero);
        }
        live.truncate(kept);
        self.d = [0.0; W];
        self.c = 1.0;
        self.inv_c = 1.0;
        self.since_fold = 0;
    }
}

/// The sum of `term(i)` over the features `i` of `x`, as four partial sums of every fourth
/// term, added pairwise at the end. A fixed order, so the same `x` gives the same sum to the
/// bit; and four chains of dependent additions rather than one, which is what the time of a
/// tick's sums is bound by, each addition waiting for the one before.
///
/// The partial sums are four named values, not an array indexed by lane: the compiler keeps
/// those in registers, where the array went through memory, and reading it back whole after
/// writing it in parts waited for the writes.
#[inline(always)]
fn interleaved_sum<const W: usize>(x: &ActiveFeatures, mut term: impl FnMut(u32) -> [f64; W]) -> [f64; W] {
    fn add<const W: usize>(sum: &mut [f64; W], t: [f64; W]) {
        for (s, t) in sum.iter_mut().zip(t) {
            *s += t;
        }
    }
    let [mut a, mut b, mut c, mut d] = [[0.0; W]; 4];
    let (quads, rest) = x.as_slice().as_chunks::<4>();
    for &[i, j, k, l] in quads {
        add(&mut a, term(i));
        add(&mut b, term(j));
        add(&mut c, term(k));
        add(&mut d, term(l));
    }
    if let Some(&i) = rest.first() {
        add(&mut a, term(i));
    }
    if let Some(&j) = rest.get(1) {
        add(&mut b, term(j));
    }
    if let Some(&k) = rest.get(2) {
        add(&mut c, term(k));
    }
    std::array::from_fn(|w| (a[w] + b[w]) + (c[w] + d[w]))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lcg(state: &mut u64) -> u64 {
        *state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        *state >> 33
    }

    /// A random `x(s)`: up to 16 distinct features of `n`.
    fn random_x(st: &mut u64, n: usize) -> ActiveFeatures {
        let mut idx: Vec<u32> = (0..16).map(|_| (lcg(st) % n as u64) as u32).collect();
        idx.sort();
        idx.dedup();
        ActiveFeatures::from_slice(&idx).unwrap()
    }

    fn uniform(st: &mut u64) -> f64 {
        (lcg(st) % 2_000_000) as f64 / 1_000_000.0 - 1.0
    }

    /// Lines 8-13 as written: every entry of `e` and `w`, on every tick.
    struct Dense<const W: usize> {
        w: Vec<[f64; W]>,
        e: Vec<[f64; W]>,
    }

    impl<const W: usize> Dense<W> {
        fn new(n: usize) -> Self {
            Self { w: vec![[0.0; W]; n], e: vec![[0.0; W]; n] }
        }

        /// `e <- min(cap, lambda e + g x)`, then `w <- w + step e`.
        fn tick(&mut self, x: &ActiveFeatures, lambda: f64, g: [f64; W], cap: f64, step: [f64; W]) {
            for (i, (w, e)) in self.w.iter_mut().zip(&mut self.e).enumerate() {
                let xi = if x.as_slice().contains(&(i as u32)) { 1.0 } else { 0.0 };
                for k in 0..W {
                    e[k] = (lambda * e[k] + g[k] * xi).min(cap);
                    w[k] += step[k] * e[k];
                }
            }
        }
    }

    /// The largest difference between `ours` and `reference`, relative to the largest value.
    fn relative_gap(ours: &[f64], reference: &[f64]) -> f64 {
        let scale = reference.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let gap = ours.iter().zip(reference).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        gap / scale
    }

    /// One tick of lines 10-13, through both.
    fn accumulate<const W: usize>(
        ours: &mut TracedWeights<W>,
        dense: &mut Dense<W>,
        x: &ActiveFeatures,
        lambda: f64,
        g: [f64; W],
        step: [f64; W],
    ) {
        ours.decay(lambda);
        ours.add(x, g);
        ours.step(step);
        dense.tick(x, lambda, g, f64::INFINITY, step);
    }

    fn column<const W: usize>(v: &[[f64; W]], k: usize) -> Vec<f64> {
        v.iter().map(|e| e[k]).collect()
    }

    #[test]
    fn accumulating_traces_follow_lines_10_to_13() {
        let (n, lambda) = (491, 0.3);
        let mut st = 1u64;
        let (mut ours, mut dense) = (TracedWeights::<2>::new(n, 0.0), Dense::<2>::new(n));
        for _ in 0..5000 {
            let x = random_x(&mut st, n);
            let g = [uniform(&mut st), uniform(&mut st)];
            let step = [uniform(&mut st) * 1e-3, uniform(&mut st) * 1e-3];
            // The reads of lines 3-4 come before the update.
            for (k, z) in ours.dot(&x).into_iter().enumerate() {
                let want: f64 = x.as_slice().iter().map(|&i| dense.w[i as usize][k]).sum();
                assert!((z - want).abs() <= 1e-12 * want.abs().max(1e-3), "{z} vs {want}");
            }
            accumulate(&mut ours, &mut dense, &x, lambda, g, step);
        }
        for k in 0..2 {
            assert!(relative_gap(&ours.weights(k), &column(&dense.w, k)) < 1e-12);
            assert!(relative_gap(&ours.traces(k), &column(&dense.e, k)) < 1e-12);
        }
    }

    #[test]
    fn replacing_traces_follow_lines_8_and_9() {
        let (n, lambda_gamma) = (491, 0.63);
        let mut st = 2u64;
        let (mut ours, mut dense) = (TracedWeights::<1>::new(n, 0.0), Dense::<1>::new(n));
        for _ in 0..5000 {
            let x = random_x(&mut st, n);
            let step = [uniform(&mut st) * 1e-2];
            ours.decay(lambda_gamma);
            ours.set(&x, [1.0]);
            ours.step(step);
            dense.tick(&x, lambda_gamma, [1.0], 1.0, step);
        }
        assert!(relative_gap(&ours.weights(0), &column(&dense.w, 0)) < 1e-12);
        assert!(relative_gap(&ours.traces(0), &column(&dense.e, 0)) < 1e-12);
    }

    #[test]
    fn decays_of_zero_and_one_are_exact_cases_too() {
        for lambda in [0.0, 1.0] {
            let (n, mut st) = (50, 3u64);
            let (mut ours, mut dense) = (TracedWeights::<1>::new(n, 0.0), Dense::<1>::new(n));
            for _ in 0..500 {
                let x = random_x(&mut st, n);
                let (g, step) = ([uniform(&mut st)], [uniform(&mut st) * 1e-3]);
                accumulate(&mut ours, &mut dense, &x, lambda, g, step);
            }
            assert!(relative_gap(&ours.weights(0), &column(&dense.w, 0)) < 1e-12, "lambda {lambda}");
        }
    }

    #[test]
    fn entries_decayed_to_the_threshold_are_dropped_and_the_weights_kept() {
        let (n, lambda, threshold) = (491, 0.3, 1e-6);
        let mut st = 4u64;
        let (mut ours, mut dense) = (TracedWeights::<2>::new(n, threshold), Dense::<2>::new(n));
        let mut most_live = 0;
        for _ in 0..3000 {
            let x = random_x(&mut st, n);
            let g = [uniform(&mut st), uniform(&mut st)];
            let step = [uniform(&mut st) * 1e-3, uniform(&mut st) * 1e-3];
            accumulate(&mut ours, &mut dense, &x, lambda, g, step);
            most_live = most_live.max(ours.live());
        }
        // 0.3^12 |g| < 1e-6: an entry lives some 12 ticks, and up to one fold interval more.
        assert!(most_live < 20 * 16, "{most_live} live entries");
        for k in 0..2 {
            for (ours, reference) in ours.traces(k).iter().zip(column(&dense.e, k)) {
                // A dropped remnant is at most the threshold, whether the entry was active again
                // since or not.
                assert!((ours - reference).abs() <= threshold + 1e-12 * reference.abs());
            }
            // What the dropped entries would still have added is below the threshold's order.
            assert!(relative_gap(&ours.weights(k), &column(&dense.w, k)) < 1e-6);
        }
    }

    #[test]
    fn clearing_the_traces_keeps_the_weights() {
        let mut t = TracedWeights::<1>::new(10, 0.0);
        let x = ActiveFeatures::from_slice(&[2, 5]).unwrap();
        t.decay(0.5);
        t.set(&x, [1.0]);
        t.step([0.25]);
        t.clear_traces();
        assert_eq!((t.live(), t.traces(0)), (0, vec![0.0; 10]));
        assert_eq!(t.weights(0)[2], 0.25);
        // Later ticks decay nothing that was cleared.
        t.decay(0.5);
        t.step([1.0]);
        assert_eq!(t.weights(0)[5], 0.25);
    }

    #[test]
    fn a_restored_copy_carries_on_to_the_bit() {
        let (n, mut st) = (491, 5u64);
        let mut a = TracedWeights::<2>::new(n, 1e-8);
        let tick = |t: &mut TracedWeights<2>, st: &mut u64| {
            let x = random_x(st, n);
            t.decay(0.3);
            t.add(&x, [uniform(st), uniform(st)]);
            t.step([uniform(st) * 1e-3, uniform(st) * 1e-3]);
        };
        for _ in 0..103 {
            tick(&mut a, &mut st);
        }
        let mut b: TracedWeights<2> = serde_json::from_str(&serde_json::to_string(&a).unwrap()).unwrap();
        assert_eq!(a, b);
        let mut st_b = st;
        for _ in 0..100 {
            tick(&mut a, &mut st);
            tick(&mut b, &mut st_b);
        }
        assert_eq!(a, b);
    }

    #[test]
    fn adding_to_the_weights_leaves_the_traces() {
        let mut t = TracedWeights::<2>::new(10, 0.0);
        let x = ActiveFeatures::from_slice(&[1, 4]).unwrap();
        t.decay(0.5);
        t.add(&x, [1.0, 2.0]);
        t.step([0.25, 0.5]);
        let (w, e) = ([t.weights(0), t.weights(1)], [t.traces(0), t.traces(1)]);
        t.add_weights(&ActiveFeatures::from_slice(&[4, 7]).unwrap(), [0.125, -1.0]);
        assert_eq!([t.traces(0), t.traces(1)], e);
        assert_eq!((t.weights(0)[4], t.weights(1)[4]), (w[0][4] + 0.125, w[1][4] - 1.0));
        assert_eq!((t.weights(0)[7], t.weights(1)[7]), (0.125, -1.0));
        assert_eq!(t.weights(0)[1], w[0][1]);
        assert_eq!(t.live(), 2, "no feature became live");
        // The traces go on moving the weights as before.
        t.step([1.0, 0.0]);
        assert_eq!(t.weights(0)[7], 0.125);
    }

    #[test]
    fn an_index_beyond_the_features_is_refused_before_any_is_read() {
        let mut t = TracedWeights::<1>::new(10, 0.0);
        let beyond = ActiveFeatures::from_slice(&[3, 10]).unwrap();
        let dot = std::panic::catch_unwind(|| t.dot(&beyond)).unwrap_err();
        assert_eq!(dot.downcast_ref::<String>().unwrap(), "feature index 10 is not below the 10 features");
        let mut add = t.clone();
        assert!(std::panic::catch_unwind(move || add.add(&beyond, [1.0])).is_err());
        t.add(&ActiveFeatures::from_slice(&[3, 9]).unwrap(), [1.0]);
        assert_eq!(t.live(), 2);
    }
}

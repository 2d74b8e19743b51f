//! The per-tick loops of Algorithm 1 over the sparse traces: the critic's lines 8-9 and the
//! actor's lines 10-13. Each decays the live trace entries in one pass, adds `x(s)` at the
//! active features, then updates the weights of the live features only: the same arithmetic
//! per entry as the dense loops over all 491 features, which the test below checks bit for bit.

use crate::sparse::SparseTraces;
use crate::traces::decay;
use acrl_features::ActiveFeatures;

/// Lines 8-9: `e_v <- min(1, lambda_v gamma e_v + x)`, `v <- v + (alpha_v delta) e_v`.
///
/// An inactive entry only decays: `e_v` stays in [0, 1] and `lambda_v gamma <= 1`, so the
/// `min` can bind only where `x = 1`.
pub fn critic_update(
    e_v: &mut SparseTraces<1>,
    v: &mut [f64],
    x: &ActiveFeatures,
    lambda_gamma: f64,
    step: f64,
    threshold: f64,
) {
    let dropped = e_v.decay_all(|e| decay(e, lambda_gamma, threshold));
    for &i in x.as_slice() {
        let e = e_v.entry(i);
        e[0] = (e[0] + 1.0).min(1.0);
    }
    e_v.for_each(|i, e| v[i] += step * e[0]);
    if dropped {
        e_v.drop_zeros();
    }
}

/// The actor's per-tick quantities, the same for every feature.
#[derive(Debug, Clone, Copy)]
pub struct ActorStep {
    /// `lambda_w`.
    pub lambda: f64,
    /// `a - mu`, the factor of `x` in line 10.
    pub g_mu: f64,
    /// `(a - mu)^2 - sigma^2`, the factor of `x` in line 12.
    pub g_sigma: f64,
    /// `alpha_mu delta`.
    pub step_mu: f64,
    /// `alpha_sigma delta`.
    pub step_sigma: f64,
    /// The trace threshold.
    pub threshold: f64,
}

/// Lines 10-13: `e_mu <- lambda_w e_mu + (a - mu) x`, `w_mu <- w_mu + (alpha_mu delta) e_mu`,
/// `e_sigma <- lambda_w e_sigma + [(a - mu)^2 - sigma^2] x`,
/// `w_sigma <- w_sigma + (alpha_sigma delta) e_sigma`; `e` holds `[e_mu, e_sigma]`.
pub fn actor_update(
    e: &mut SparseTraces<2>,
    w_mu: &mut [f64],
    w_sigma: &mut [f64],
    x: &ActiveFeatures,
    s: ActorStep,
) {
    let dropped = e.decay_all(|e| decay(e, s.lambda, s.threshold));
    for &i in x.as_slice() {
        let [e_mu, e_sigma] = e.entry(i);
        *e_mu += s.g_mu;
        *e_sigma += s.g_sigma;
    }
    e.for_each(|i, [e_mu, e_sigma]| {
        w_mu[i] += s.step_mu * e_mu;
        w_sigma[i] += s.step_sigma * e_sigma;
    });
    if dropped {
        e.drop_zeros();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::traces::{accumulating, replacing};

    fn lcg(state: &mut u64) -> u64 {
        *state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        *state >> 33
    }

    /// The same random ticks through the sparse loops and through plain dense loops over every
    /// feature, with the per-entry updates of `crate::traces`, give the same bits.
    #[test]
    fn sparse_loops_equal_the_dense_loops_over_every_feature() {
        let n = 491;
        let mut st = 3u64;
        let (mut e_v, mut v) = (SparseTraces::<1>::new(n), vec![0.0; n]);
        let (mut de_v, mut dv) = (vec![0.0; n], vec![0.0; n]);
        let (mut e_a, mut w_mu, mut w_sigma) = (SparseTraces::<2>::new(n), vec![0.0; n], vec![0.0; n]);
        let mut dact: Vec<Vec<f64>> = vec![vec![0.0; n]; 4];
        for tick in 0..3000 {
            let mut idx: Vec<u32> = (0..16).map(|_| (lcg(&mut st) % n as u64) as u32).collect();
            idx.sort();
            idx.dedup();
            let x = ActiveFeatures::from_slice(&idx).unwrap();
            let mut dense = vec![0.0; n];
            for &i in &idx {
                dense[i as usize] = 1.0;
            }
            let r = |st: &mut u64| (lcg(st) % 2000) as f64 / 1000.0 - 1.0;
            // No threshold first (entries decay into the subnormals), then a coarse one, so that
            // entries are dropped.
            let (step, thr) = (r(&mut st) * 1e-3, if tick < 1500 { 0.0 } else { 1e-3 });
            critic_update(&mut e_v, &mut v, &x, 0.63, step, thr);
            for i in 0..n {
                de_v[i] = replacing(de_v[i], 0.63, dense[i], thr);
                dv[i] += step * de_v[i];
            }
            let s = ActorStep {
                lambda: 0.3,
                g_mu: r(&mut st),
                g_sigma: r(&mut st),
                step_mu: r(&mut st) * 1e-3,
                step_sigma: r(&mut st) * 1e-3,
                threshold: thr,
            };
            actor_update(&mut e_a, &mut w_mu, &mut w_sigma, &x, s);
            let [d0, d1, d2, d3] = &mut dact[..] else { unreachable!() };
            for i in 0..n {
                d0[i] = accumulating(d0[i], s.lambda, s.g_mu, dense[i], thr);
                d1[i] += s.step_mu * d0[i];
                d2[i] = accumulating(d2[i], s.lambda, s.g_sigma, dense[i], thr);
                d3[i] += s.step_sigma * d2[i];
            }
        }
        let bits = |v: &[f64]| v.iter().map(|x| (*x + 0.0).to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&e_v.dense(0)), bits(&de_v));
        assert_eq!(bits(&v), bits(&dv));
        assert_eq!(bits(&e_a.dense(0)), bits(&dact[0]));
        assert_eq!(bits(&w_mu), bits(&dact[1]));
        assert_eq!(bits(&e_a.dense(1)), bits(&dact[2]));
        assert_eq!(bits(&w_sigma), bits(&dact[3]));
        // Exactly the non-zero entries are stored.
        assert_eq!(e_v.len(), de_v.iter().filter(|e| **e != 0.0).count());
        let live_a = (0..n).filter(|&i| dact[0][i] != 0.0 || dact[2][i] != 0.0).count();
        assert_eq!(e_a.len(), live_a);
        assert!(e_v.len() > 16 && e_v.len() < n, "the test exercises dropping: {}", e_v.len());
    }
}

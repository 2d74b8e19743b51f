//! The statistics of a study: a sample's mean, standard deviation and 95% confidence interval
//! (Student's t), and Welch's two-sample t-test with an effect size, so that every claim is
//! reported with how large the difference is, how sure, and how likely by chance.

use serde::Serialize;
use statrs::distribution::{ContinuousCDF, StudentsT};

/// The confidence level of every interval.
pub const CONFIDENCE: f64 = 0.95;

/// A sample's size, mean, sample standard deviation and 95% confidence interval of the mean.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Summary {
    pub n: usize,
    pub mean: f64,
    pub sd: f64,
    /// `[low, high]`; the mean itself when there is a single value.
    pub ci95: [f64; 2],
}

/// Summarizes `xs` (an empty sample gives NaNs, which JSON writes as null).
pub fn summarize(xs: &[f64]) -> Summary {
    let n = xs.len();
    let mean = xs.iter().sum::<f64>() / n as f64;
    let var = if n > 1 { xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64 } else { 0.0 };
    let sd = var.sqrt();
    let half = if n > 1 { t_quantile(n as f64 - 1.0) * sd / (n as f64).sqrt() } else { 0.0 };
    Summary { n, mean, sd, ci95: [mean - half, mean + half] }
}

/// A difference of means tested for being zero.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Comparison {
    /// `mean(a) - mean(b)` (or `mean(a) - bound` for a one-sample test).
    pub diff: f64,
    /// The 95% confidence interval of `diff`.
    pub ci95: [f64; 2],
    /// Welch's t statistic (infinite when both samples are constant and differ).
    pub t: f64,
    /// The Welch-Satterthwaite degrees of freedom.
    pub df: f64,
    /// The two-sided p-value of `diff = 0`.
    pub p: f64,
    /// Cohen's d: `diff` over the root mean of the two variances (infinite for constant samples).
    pub d: f64,
}

/// Welch's two-sample t-test of `mean(a) = mean(b)`, which does not assume equal variances.
pub fn welch(a: &[f64], b: &[f64]) -> Comparison {
    let (sa, sb) = (summarize(a), summarize(b));
    let (va, vb) = (sa.sd * sa.sd / sa.n as f64, sb.sd * sb.sd / sb.n as f64);
    let diff = sa.mean - sb.mean;
    let se = (va + vb).sqrt();
    let df = if se > 0.0 {
        (va + vb).powi(2) / (va * va / (sa.n as f64 - 1.0) + vb * vb / (sb.n as f64 - 1.0))
    } else {
        (sa.n + sb.n) as f64 - 2.0
    };
    let pooled = ((sa.sd * sa.sd + sb.sd * sb.sd) / 2.0).sqrt();
    finish(diff, se, df, ratio(diff, pooled))
}

/// A one-sample t-test of `mean(xs) = bound`.
pub fn one_sample(xs: &[f64], bound: f64) -> Comparison {
    let s = summarize(xs);
    let diff = s.mean - bound;
    let se = s.sd / (s.n as f64).sqrt();
    finish(diff, se, s.n as f64 - 1.0, ratio(diff, s.sd))
}

fn finish(diff: f64, se: f64, df: f64, d: f64) -> Comparison {
    if se > 0.0 && df > 0.0 {
        let t = diff / se;
        let half = t_quantile(df) * se;
        let p = 2.0 * students_t(df).sf(t.abs());
        Comparison { diff, ci95: [diff - half, diff + half], t, df, p, d }
    } else {
        // Constant samples: the difference is exact.
        let p = if diff == 0.0 { 1.0 } else { 0.0 };
        Comparison { diff, ci95: [diff, diff], t: ratio(diff, 0.0), df, p, d }
    }
}

/// `x / y`, with 0/0 read as 0 (no difference, no spread).
fn ratio(x: f64, y: f64) -> f64 {
    if x == 0.0 { 0.0 } else { x / y }
}

fn students_t(df: f64) -> StudentsT {
    StudentsT::new(0.0, 1.0, df).unwrap_or_else(|_| unreachable!("df > 0 is checked by the callers"))
}

/// The two-sided critical value of Student's t at [`CONFIDENCE`].
fn t_quantile(df: f64) -> f64 {
    students_t(df).inverse_cdf(1.0 - (1.0 - CONFIDENCE) / 2.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(got: f64, want: f64, tol: f64) {
        assert!((got - want).abs() <= tol, "{got} != {want}");
    }

    #[test]
    fn summary_with_the_t_interval() {
        let s = summarize(&[1.0, 2.0, 3.0, 4.0, 5.0]);
        assert_eq!((s.n, s.mean), (5, 3.0));
        close(s.sd, 2.5f64.sqrt(), 1e-12);
        // t(0.975, 4) = 2.776445.
        close(s.ci95[1] - 3.0, 2.776445 * 2.5f64.sqrt() / 5f64.sqrt(), 1e-5);
        let one = summarize(&[7.0]);
        assert_eq!((one.sd, one.ci95), (0.0, [7.0, 7.0]));
    }

    #[test]
    fn welch_as_a_statistics_package_computes_it() {
        // Two samples of unequal spread: var 2.5 and 10, n = 5 each. The p-value was integrated
        // numerically from Student's t density.
        let a = [1.0, 2.0, 3.0, 4.0, 5.0];
        let b = [2.0, 4.0, 6.0, 8.0, 0.0].map(|x| x + 1.5);
        let c = welch(&a, &b);
        close(c.diff, -2.5, 1e-12);
        close(c.t, -2.5 / (2.5 / 5.0 + 10.0 / 5.0f64).sqrt(), 1e-12);
        close(c.df, (0.5f64 + 2.0).powi(2) / (0.25 / 4.0 + 4.0 / 4.0), 1e-9);
        close(c.t, -1.5811, 1e-4);
        close(c.df, 5.8824, 1e-4);
        close(c.p, 0.165914, 1e-5);
        close(c.d, -2.5 / ((2.5 + 10.0) / 2.0f64).sqrt(), 1e-12);
        assert!(c.ci95[0] < -2.5 && c.ci95[1] > 0.0, "the interval covers 0 when p > 0.05");
    }

    #[test]
    fn far_apart_samples_give_a_small_p_and_constant_ones_an_exact_answer() {
        let a: Vec<f64> = (0..30).map(|i| 1.0 + (i % 5) as f64 * 0.01).collect();
        let b: Vec<f64> = a.iter().map(|x| x + 0.1).collect();
        let c = welch(&a, &b);
        assert!(c.p < 1e-20 && c.ci95[1] < 0.0, "{c:?}");
        let exact = welch(&[1.0, 1.0], &[2.0, 2.0]);
        assert_eq!((exact.p, exact.ci95), (0.0, [-1.0, -1.0]));
        assert_eq!(welch(&[1.0, 1.0], &[1.0, 1.0]).p, 1.0);
        let below = one_sample(&[10.0, 12.0, 11.0, 13.0], 20.0);
        assert!(below.diff == -8.5 && below.p < 0.001, "{below:?}");
    }
}

//! Steady-state statistics: block averaging (Flyvbjerg & Petersen 1989),
//! ratio estimates, and the end-of-transient test (docs/model.md §8).

use serde::{Deserialize, Serialize};

/// A time average with its standard error (block averaging, Flyvbjerg–Petersen).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Estimate {
    /// Time average over the steady window.
    pub mean: f64,
    /// Standard error of the mean, from the plateau of the blocking analysis.
    pub sem: f64,
}

impl Estimate {
    /// |sem / mean|, or infinity when the mean is zero.
    pub fn rel_err(&self) -> f64 {
        if self.mean == 0.0 {
            f64::INFINITY
        } else {
            (self.sem / self.mean).abs()
        }
    }
}

/// Mean of a series.
pub fn mean(x: &[f64]) -> f64 {
    if x.is_empty() {
        return f64::NAN;
    }
    x.iter().sum::<f64>() / x.len() as f64
}

/// Standard error of the mean of a correlated series by blocking
/// (Flyvbjerg & Petersen, J. Chem. Phys. 91, 461 (1989)).
///
/// The series is repeatedly halved by averaging neighbouring pairs; at each
/// level the naive error `sqrt(var / (n_b − 1))` is computed. The estimate is
/// the largest naive error over the levels that still have at least
/// `MIN_BLOCKS` blocks — the plateau value when one is reached, and an honest
/// lower bound when the series is too short to show a plateau.
pub fn block_sem(x: &[f64]) -> f64 {
    const MIN_BLOCKS: usize = 8;
    let mut data: Vec<f64> = x.to_vec();
    let mut best: f64 = 0.0;
    while data.len() >= MIN_BLOCKS {
        let n = data.len() as f64;
        let m = mean(&data);
        let var = data.iter().map(|v| (v - m).powi(2)).sum::<f64>() / n;
        let se = (var / (n - 1.0)).sqrt();
        if se > best {
            best = se;
        }
        data = data.chunks_exact(2).map(|c| 0.5 * (c[0] + c[1])).collect();
    }
    if x.len() < MIN_BLOCKS {
        return f64::INFINITY;
    }
    best
}

/// The blocking curve behind [`block_sem`]: (block length in samples, naive standard error
/// at that level) for every level with at least eight blocks. A plateau means the blocks are
/// longer than the correlation time and the error is trustworthy.
pub fn blocking_curve(x: &[f64]) -> Vec<(u64, f64)> {
    const MIN_BLOCKS: usize = 8;
    let mut data: Vec<f64> = x.to_vec();
    let mut len = 1u64;
    let mut out = Vec::new();
    while data.len() >= MIN_BLOCKS {
        let n = data.len() as f64;
        let m = mean(&data);
        let var = data.iter().map(|v| (v - m).powi(2)).sum::<f64>() / n;
        out.push((len, (var / (n - 1.0)).sqrt()));
        data = data.chunks_exact(2).map(|c| 0.5 * (c[0] + c[1])).collect();
        len *= 2;
    }
    out
}

/// Mean and blocked standard error.
pub fn estimate(x: &[f64]) -> Estimate {
    Estimate { mean: mean(x), sem: block_sem(x) }
}

/// Ratio of means ⟨a⟩/⟨b⟩ with its standard error by the delta method: the
/// blocked error of the series a − r b, divided by |⟨b⟩|. More robust than
/// averaging a/b sample by sample when b fluctuates near zero.
pub fn ratio(a: &[f64], b: &[f64]) -> Estimate {
    let (ma, mb) = (mean(a), mean(b));
    let r = ma / mb;
    let z: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - r * y).collect();
    Estimate { mean: r, sem: block_sem(&z) / mb.abs() }
}

/// Ratio ⟨a⟩/⟨b⟩ where a and b are sums of several series (e.g. all stress parts).
pub fn ratio_of_sums(a: &[&[f64]], b: &[f64]) -> Estimate {
    let n = b.len();
    let s: Vec<f64> = (0..n).map(|k| a.iter().map(|s| s[k]).sum()).collect();
    ratio(&s, b)
}

/// The end-of-transient test on a series `x` (the first window after the
/// start of shear already dropped): the means of its last two windows of `w`
/// samples differ by less than `tol` relative, or by less than twice the
/// standard error of a difference of two window means. That error comes from
/// blocking the whole series and scaling to one window (σ_w = SE_all·√(n/w)):
/// a single window is too short to estimate its own correlation time. Small
/// systems fluctuate by more than 1 % per unit strain, so the pure relative
/// test alone would never end; the statistical clause keeps it honest.
pub fn windows_agree(x: &[f64], w: usize, tol: f64) -> bool {
    let n = x.len();
    if n < 2 * w || w == 0 {
        return false;
    }
    let (a, b) = (mean(&x[n - 2 * w..n - w]), mean(&x[n - w..]));
    let diff = (a - b).abs();
    if !diff.is_finite() {
        return false;
    }
    let scale = 0.5 * (a.abs() + b.abs());
    let se_w = block_sem(x) * (n as f64 / w as f64).sqrt();
    diff <= tol * scale || (se_w.is_finite() && diff <= 2.0 * std::f64::consts::SQRT_2 * se_w)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn blocking_curve_peaks_at_the_blocked_error() {
        let mut r = Rng::new(5);
        // AR(1) noise, correlation time ≈ 20 samples: the curve rises, then plateaus.
        let mut x = vec![0.0; 4096];
        for k in 1..x.len() {
            x[k] = 0.95 * x[k - 1] + r.normal();
        }
        let c = blocking_curve(&x);
        assert_eq!(c[0].0, 1);
        assert_eq!(c.len(), 10, "4096 samples halve to 8 blocks in 9 steps");
        let top = c.iter().map(|p| p.1).fold(0.0, f64::max);
        assert_eq!(top, block_sem(&x));
        assert!(c[6].1 > 3.0 * c[0].1, "correlated: the curve rises {c:?}");
    }

    #[test]
    fn white_noise_error_is_sigma_over_sqrt_n() {
        let mut r = Rng::new(11);
        let n = 4096;
        let x: Vec<f64> = (0..n).map(|_| r.normal()).collect();
        let se = block_sem(&x);
        let expect = 1.0 / (n as f64).sqrt();
        assert!((se / expect - 1.0).abs() < 0.35, "se {se} expect {expect}");
    }

    #[test]
    fn correlated_series_error_is_larger_than_naive() {
        // AR(1) with ρ = 0.9: true SE ≈ σ_x sqrt((1+ρ)/(1−ρ)/n) ≈ 4.36 × naive.
        let mut r = Rng::new(5);
        let n = 1 << 14;
        let rho: f64 = 0.9;
        let mut x = vec![0.0; n];
        for k in 1..n {
            x[k] = rho * x[k - 1] + (1.0 - rho * rho).sqrt() * r.normal();
        }
        let naive = (x.iter().map(|v| v * v).sum::<f64>() / n as f64 / n as f64).sqrt();
        let se = block_sem(&x);
        let ratio = se / naive;
        assert!(ratio > 3.0 && ratio < 5.5, "blocking/naive = {ratio}");
    }

    #[test]
    fn ratio_estimate_of_exact_proportional_series_has_zero_error() {
        let b: Vec<f64> = (0..64).map(|k| 1.0 + (k as f64).sin()).collect();
        let a: Vec<f64> = b.iter().map(|v| 0.4 * v).collect();
        let e = ratio(&a, &b);
        assert!((e.mean - 0.4).abs() < 1e-14);
        assert!(e.sem < 1e-12);
    }

    #[test]
    fn drifting_windows_disagree_and_flat_ones_agree() {
        let mut r = Rng::new(9);
        let flat: Vec<f64> = (0..400).map(|_| 1.0 + 0.01 * r.normal()).collect();
        let mut step = flat.clone();
        for v in &mut step[300..] {
            *v += 0.1;
        }
        assert!(windows_agree(&flat, 100, 0.001));
        assert!(!windows_agree(&step, 100, 0.01));
        // Noisy but flat: the statistical clause accepts it even with a tiny tolerance.
        let noisy: Vec<f64> = (0..400).map(|_| 1.0 + 0.3 * r.normal()).collect();
        assert!(windows_agree(&noisy, 100, 1e-4));
    }
}

//! Steady-state statistics: block averaging (Flyvbjerg & Petersen 1989),
//! ratio estimates, and the end-of-transient test (physics memo §5).

use crate::outcome::Estimate;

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

/// The end-of-transient test: the means of the last two windows of every
/// watched series differ by less than `tol` relative, or by less than twice
/// their combined standard error (a drift the noise cannot resolve). Small
/// systems fluctuate by more than 1 % per unit strain, so the pure relative
/// test of the memo would never end; the statistical clause keeps it honest.
pub fn windows_agree(prev: &[f64], last: &[f64], tol: f64) -> bool {
    let (a, b) = (estimate(prev), estimate(last));
    let diff = (a.mean - b.mean).abs();
    let scale = 0.5 * (a.mean.abs() + b.mean.abs());
    if !diff.is_finite() {
        return false;
    }
    let se = (a.sem.powi(2) + b.sem.powi(2)).sqrt();
    diff <= tol * scale || (se.is_finite() && diff <= 2.0 * se)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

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
        let flat1: Vec<f64> = (0..100).map(|_| 1.0 + 0.01 * r.normal()).collect();
        let flat2: Vec<f64> = (0..100).map(|_| 1.0 + 0.01 * r.normal()).collect();
        let up: Vec<f64> = (0..100).map(|_| 1.1 + 0.01 * r.normal()).collect();
        assert!(windows_agree(&flat1, &flat2, 0.01));
        assert!(!windows_agree(&flat1, &up, 0.01));
    }
}

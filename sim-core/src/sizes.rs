//! The sizes of the mobile spheres (§II D): radii from a truncated Gaussian
//! of mean 1 (the length unit), and their volume. Used by the preparation
//! and by the slab walls' parent packing.

use crate::rng::Rng;

/// Radii: Gaussian with relative standard deviation `poly`, truncated at ±3σ,
/// then rescaled so the mean radius is exactly 1 (the length unit).
pub fn radii(n: usize, poly: f64, rng: &mut Rng) -> Vec<f64> {
    let mut r: Vec<f64> = (0..n).map(|_| 1.0 + poly * rng.normal().clamp(-3.0, 3.0)).collect();
    let m = r.iter().sum::<f64>() / n as f64;
    for x in &mut r {
        *x /= m;
    }
    r
}

/// Volume of the mobile spheres.
pub fn solid_volume(radii: &[f64]) -> f64 {
    radii.iter().map(|r| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3)).sum()
}

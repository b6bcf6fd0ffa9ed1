//! An order-of-magnitude estimate of a campaign's cost, printed by `sweep launch`
//! as a warning when a campaign or a point is far beyond a workstation's size
//! (the campaign still runs: the numbers are a guess, not a limit).
//!
//! Per point: memory ≈ [`BASE_BYTES`] + n × [`BYTES_PER_SPHERE`]; CPU ≈ n ×
//! `max_strain` × steps per unit strain × [`NS_PER_PARTICLE_STEP`], with
//! ≈ [`STEPS_PER_STRAIN`] steps per unit strain at E/(ηγ̇) = 10⁶ and St = 10⁻²,
//! scaled as √(E/10⁶) √(10⁻²/St) (the elastic time-step bound, docs/model.md §6).
//! The constants are measured (docs/benchmarks.md: ≈ 600 ns per particle-step and
//! ≈ 20 000 steps per strain unit on one AVX2 core; 3.3 kB per sphere from the
//! resident size of `sweep run` at n = 2000 and 8000, cutoff finder). A run that
//! stops early as steady costs less; the Delaunay finder costs more.

use super::Point;

/// Resident memory of a worker besides its spheres (bytes).
pub const BASE_BYTES: f64 = 6e6;
/// Resident memory per sphere (bytes).
pub const BYTES_PER_SPHERE: f64 = 3.3e3;
/// CPU time per sphere and step (ns, one AVX2 core).
pub const NS_PER_PARTICLE_STEP: f64 = 600.0;
/// Steps per unit strain at E/(ηγ̇) = 10⁶, St = 10⁻².
pub const STEPS_PER_STRAIN: f64 = 2e4;
/// A worker's memory above this (bytes) is warned about.
pub const WARN_BYTES: f64 = 4e9;
/// A campaign's CPU time above this (core-hours) is warned about.
pub const WARN_CORE_HOURS: f64 = 500.0;

/// What a campaign may cost, at most (every point to its strain budget).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    /// Core-hours of all points.
    pub core_hours: f64,
    /// The largest point's worker memory (bytes).
    pub max_bytes: f64,
    /// The largest point's n.
    pub max_n: usize,
}

/// Core-seconds of one point run to its strain budget.
pub fn point_core_seconds(p: &sim_core::Params) -> f64 {
    let steps = STEPS_PER_STRAIN * (p.stiffness() / 1e6).max(0.0).sqrt() * (1e-2 / p.stokes.max(1e-12)).sqrt();
    p.n as f64 * p.max_strain * steps * NS_PER_PARTICLE_STEP * 1e-9
}

/// The estimate of `points`.
pub fn campaign(points: &[Point]) -> Estimate {
    let core_hours = points.iter().map(|p| point_core_seconds(&p.params)).sum::<f64>() / 3600.0;
    let max_n = points.iter().map(|p| p.params.n).max().unwrap_or(0);
    Estimate { core_hours, max_bytes: BASE_BYTES + max_n as f64 * BYTES_PER_SPHERE, max_n }
}

impl Estimate {
    /// The warning to print with `workers` workers, if the campaign is beyond
    /// [`WARN_BYTES`] per worker (× workers) or [`WARN_CORE_HOURS`].
    pub fn warning(&self, workers: usize, points: usize) -> Option<String> {
        let big_mem = self.max_bytes > WARN_BYTES;
        let long = self.core_hours > WARN_CORE_HOURS;
        if !big_mem && !long {
            return None;
        }
        let w = workers.max(1);
        Some(format!(
            "this campaign is large: {points} point(s), up to {:.0} core-hours to their strain budgets \
             (≈ {:.0} h on {w} worker(s)), and up to {:.1} GB per worker for n = {} ({:.1} GB for {w}); \
             an estimate from docs/benchmarks.md, not a limit: bound the run with --time-budget or trim the campaign",
            self.core_hours,
            self.core_hours / w as f64,
            self.max_bytes / 1e9,
            self.max_n,
            self.max_bytes * w as f64 / 1e9
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_estimate_scales_with_n_strain_and_stiffness() {
        let p = sim_core::Params { n: 1000, max_strain: 25.0, iv: Some(0.01), ..Default::default() };
        // 1000 × 25 × 20 000 × 600 ns = 300 s.
        assert!((point_core_seconds(&p) - 300.0).abs() < 1e-9);
        let stiff = sim_core::Params { e_over_eta_gd: 1e8, ..p.clone() };
        assert!((point_core_seconds(&stiff) / point_core_seconds(&p) - 10.0).abs() < 1e-9);
        let small = Estimate { core_hours: 2.5, max_bytes: BASE_BYTES + 1000.0 * BYTES_PER_SPHERE, max_n: 1000 };
        assert_eq!(small.warning(2, 53), None);
        let huge = Estimate { core_hours: 1.0, max_bytes: BASE_BYTES + 2e6 * BYTES_PER_SPHERE, max_n: 2_000_000 };
        let w = huge.warning(2, 1).expect("n = 2e6 warns");
        assert!(w.contains("6.6 GB per worker for n = 2000000"), "{w}");
        let many = Estimate { core_hours: 1e5, max_bytes: 1e7, max_n: 1000 };
        assert!(many.warning(4, 1_000_000).unwrap().contains("25000 h on 4 worker(s)"));
    }
}

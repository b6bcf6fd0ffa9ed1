//! What a finished run shows beyond its averages: the sampled time series (compacted) and
//! the profiles across the gap, φ(y), v_x(y) and dv_x/dy, averaged over the averaging window.
//!
//! Profiles use bins of equal width across the gap in the reduced coordinate
//! ξ = (y − y_bottom)/H (H the gap between the plates' reference planes, or L_y for
//! Lees–Edwards), so that a servo that moves the plates does not smear them. Per sample and bin:
//! - φ_k = Σ_i V_ik / (L_x L_z Δy), with V_ik the exact volume of sphere i inside bin k
//!   (sphere–slab intersection; mobile spheres only, so the bins next to a plate also contain
//!   the plate's own spheres' volume as a hole; Lees–Edwards bins wrap periodically);
//! - v_x,k = Σ_i V_ik v_x,i / Σ_i V_ik (volume-weighted mean streamwise velocity);
//! - γ̇_k: the central difference of v_x between bins k − 1 and k + 1 (one-sided at the ends).
//!
//! Samples are grouped into blocks of [`SAMPLES_PER_BLOCK`]; the profile is the mean over blocks
//! and its standard error the blocked error (`stats::block_sem`) of the block means, so it
//! accounts for the correlation of successive samples. Units: a for y, aγ̇ for v_x, γ̇ for the
//! shear rate (γ̇ = 1 is the nominal shear rate).

use serde::{Deserialize, Serialize};

use crate::measure::{Sample, Slab};
use crate::parts::Family;
use crate::stats;

/// Target bin width across the gap (a): half a radius resolves the layering of the
/// first layers next to a wall (period ≈ 2a) with four bins a period.
pub const BIN_WIDTH: f64 = 0.5;

/// Samples averaged into one block before the blocked error analysis.
pub const SAMPLES_PER_BLOCK: usize = 8;

/// Rows kept in a run's compacted time series (longer runs average consecutive samples).
pub const SERIES_ROWS: usize = 1000;

/// Accumulates the profiles over the averaging window (plain data, checkpointed).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ProfileAcc {
    bins: usize,
    /// Partial sums of the current block: φ per bin, Σ V v_x and Σ V per bin.
    cur_phi: Vec<f64>,
    cur_mom: Vec<f64>,
    cur_vol: Vec<f64>,
    cur_n: usize,
    /// Completed blocks: φ, v_x and γ̇ per bin.
    phi: Vec<Vec<f64>>,
    vx: Vec<Vec<f64>>,
    rate: Vec<Vec<f64>>,
    /// Mean gap H over the blocks (to give the bin centres in a).
    gap_sum: f64,
    gap_n: u64,
}

/// A bin-by-bin profile with its standard error.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Profile {
    /// Mean per bin.
    pub mean: Vec<f64>,
    /// Blocked standard error per bin (`None` with fewer than eight blocks).
    pub sem: Vec<Option<f64>>,
}

/// The profiles of a run across the gap.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Profiles {
    /// Bin centres, y − y_bottom in a (the mean gap over the window sets the scale).
    pub y: Vec<f64>,
    /// Solid fraction per bin (mobile spheres).
    pub phi: Profile,
    /// Volume-weighted mean v_x per bin (aγ̇).
    pub vx: Profile,
    /// dv_x/dy per bin (γ̇).
    pub shear_rate: Profile,
    /// Least-squares slope of the mean v_x(y) over the bins inside the bulk slab, relative to
    /// the nominal shear rate (1). The observable `shear_rate_ratio` (an export column) is the
    /// mean of the same slope taken block by block, with its error.
    pub bulk_shear_rate: f64,
    /// Blocks of [`SAMPLES_PER_BLOCK`] samples averaged.
    pub blocks: usize,
}

/// The layering index of a plate run's φ(y) away from the walls ([`Profiles::layering`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Layering {
    /// φ̄: the mean φ_k over the bins used.
    pub mean_phi: f64,
    /// rms of φ_k/φ̄ − 1 over the bins used (modulation and noise together).
    pub rms: f64,
    /// rms of sem_k/φ̄ (the statistical noise of the bins).
    pub noise: f64,
    /// √max(rms² − noise², 0): the density modulation beyond the noise, relative to φ̄.
    pub excess: f64,
    /// Bins used.
    pub bins: usize,
}

/// Fewest bins [`Profiles::layering`] accepts.
pub const LAYERING_MIN_BINS: usize = 4;

impl Profiles {
    /// The mean gap H (a): the last bin centre plus half a bin (bins of equal width from the
    /// bottom reference plane, centres at (k + ½) H/b).
    pub fn gap(&self) -> f64 {
        match self.y.as_slice() {
            [] => 0.0,
            [c] => 2.0 * c,
            [a, b, ..] => self.y[self.y.len() - 1] + 0.5 * (b - a),
        }
    }

    /// Layering of φ(y) in the bulk, beyond `from_wall` (a) from the walls' exclusion layers
    /// (`exclusion`, a: `Params::wall_exclusion`): over the K bins whose centres lie in
    /// [exclusion + from_wall, H − exclusion − from_wall], with φ̄ their mean,
    ///
    /// rms = √(Σ_k (φ_k/φ̄ − 1)² / K),   noise = √(Σ_k (sem_k/φ̄)² / K),
    /// excess = √max(rms² − noise², 0).
    ///
    /// `excess` estimates the rms of the density modulation that the statistical noise does
    /// not explain: a modulation A sin(2πy/λ) gives A/√2, a flat profile ≈ 0. Dimensionless
    /// (a fraction of φ̄). `None` with fewer than [`LAYERING_MIN_BINS`] bins, when a bin used
    /// has no standard error (fewer than eight blocks), or when φ̄ is not positive.
    pub fn layering(&self, exclusion: f64, from_wall: f64) -> Option<Layering> {
        let (lo, hi) = (exclusion + from_wall, self.gap() - exclusion - from_wall);
        let mut used = Vec::new();
        for (k, &y) in self.y.iter().enumerate() {
            if y >= lo && y <= hi {
                used.push((*self.phi.mean.get(k)?, (*self.phi.sem.get(k)?)?));
            }
        }
        if used.len() < LAYERING_MIN_BINS {
            return None;
        }
        let n = used.len() as f64;
        let mean_phi = used.iter().map(|u| u.0).sum::<f64>() / n;
        if !(mean_phi > 0.0 && mean_phi.is_finite()) {
            return None;
        }
        let rms = (used.iter().map(|u| (u.0 / mean_phi - 1.0).powi(2)).sum::<f64>() / n).sqrt();
        let noise = (used.iter().map(|u| (u.1 / mean_phi).powi(2)).sum::<f64>() / n).sqrt();
        let excess = (rms * rms - noise * noise).max(0.0).sqrt();
        Some(Layering { mean_phi, rms, noise, excess, bins: used.len() })
    }
}

impl ProfileAcc {
    /// Adds one sample of the mobile spheres (centre heights `y`, streamwise velocities `vx`,
    /// radii) between `y_bottom` and `y_bottom + gap`, cross-section `area`. With
    /// `periodic = Some(U)` (Lees–Edwards) y is periodic and the image one period up moves
    /// with v_x + U.
    #[allow(clippy::too_many_arguments)]
    pub fn add(
        &mut self,
        y: impl Iterator<Item = f64>,
        vx: impl Iterator<Item = f64>,
        radius: &[f64],
        y_bottom: f64,
        gap: f64,
        area: f64,
        periodic: Option<f64>,
    ) {
        if self.bins == 0 {
            self.bins = ((gap / BIN_WIDTH).round() as usize).max(4);
        }
        let b = self.bins;
        if self.cur_n == 0 {
            self.cur_phi = vec![0.0; b];
            self.cur_mom = vec![0.0; b];
            self.cur_vol = vec![0.0; b];
        }
        let dy = gap / b as f64;
        let mut vol = vec![0.0; b];
        let mut mom = vec![0.0; b];
        for ((yc, v), &r) in y.zip(vx).zip(radius) {
            let yc = yc - y_bottom;
            let images: &[f64] = if periodic.is_some() { &[-1.0, 0.0, 1.0] } else { &[0.0] };
            for &s in images {
                let c = yc + s * gap;
                let v = v + s * periodic.unwrap_or(0.0);
                let lo = ((c - r) / dy).floor().max(0.0) as usize;
                let hi = (((c + r) / dy).floor().max(-1.0) + 1.0).min(b as f64) as usize;
                for k in lo..hi {
                    let slab = Slab { lo: k as f64 * dy, hi: (k + 1) as f64 * dy };
                    let w = slab.sphere_volume(c, r);
                    vol[k] += w;
                    mom[k] += w * v;
                }
            }
        }
        let cell = area * dy;
        for k in 0..b {
            self.cur_phi[k] += vol[k] / cell;
            self.cur_mom[k] += mom[k];
            self.cur_vol[k] += vol[k];
        }
        self.cur_n += 1;
        self.gap_sum += gap;
        self.gap_n += 1;
        if self.cur_n == SAMPLES_PER_BLOCK {
            let n = self.cur_n as f64;
            let phi: Vec<f64> = self.cur_phi.iter().map(|s| s / n).collect();
            let vx: Vec<f64> =
                self.cur_mom.iter().zip(&self.cur_vol).map(|(m, v)| if *v > 0.0 { m / v } else { 0.0 }).collect();
            let mean_dy = self.gap_sum / self.gap_n as f64 / b as f64;
            self.rate.push(gradient(&vx, mean_dy));
            self.phi.push(phi);
            self.vx.push(vx);
            self.cur_n = 0;
        }
    }

    /// The bulk shear rate (least-squares slope of v_x over the bins inside `bulk`) per block,
    /// with its blocked error: [`Profiles::bulk_shear_rate`] with an uncertainty.
    pub fn bulk_shear_rate(&self, bulk: Slab) -> Option<crate::stats::Estimate> {
        if self.vx.is_empty() {
            return None;
        }
        let y = self.centres();
        let per: Vec<f64> = self.vx.iter().map(|v| slope(&y, v, bulk)).collect();
        let e = stats::estimate(&per);
        Some(crate::stats::Estimate { mean: e.mean, sem: if e.sem.is_finite() { e.sem } else { 0.0 } })
    }

    /// Bin centres, y − y_bottom in a, on the mean gap of the samples so far.
    fn centres(&self) -> Vec<f64> {
        let dy = self.gap_sum / self.gap_n as f64 / self.bins as f64;
        (0..self.bins).map(|k| (k as f64 + 0.5) * dy).collect()
    }

    /// Blocks completed so far.
    pub fn blocks(&self) -> usize {
        self.phi.len()
    }

    /// The profiles over the completed blocks, or `None` before the first block. `bulk` is the
    /// slab of the bulk averages in y − y_bottom (the whole gap for Lees–Edwards).
    pub fn profiles(&self, bulk: Slab) -> Option<Profiles> {
        if self.phi.is_empty() {
            return None;
        }
        let b = self.bins;
        let y = self.centres();
        let profile = |blocks: &[Vec<f64>]| {
            let cols: Vec<Vec<f64>> = (0..b).map(|k| blocks.iter().map(|row| row[k]).collect()).collect();
            Profile {
                mean: cols.iter().map(|c| stats::mean(c)).collect(),
                sem: cols.iter().map(|c| Some(stats::block_sem(c)).filter(|s| s.is_finite())).collect(),
            }
        };
        let vx = profile(&self.vx);
        let bulk_shear_rate = slope(&y, &vx.mean, bulk);
        Some(Profiles {
            y,
            phi: profile(&self.phi),
            vx,
            shear_rate: profile(&self.rate),
            bulk_shear_rate,
            blocks: self.phi.len(),
        })
    }
}

/// dv/dy by central differences, one-sided at the ends.
fn gradient(v: &[f64], dy: f64) -> Vec<f64> {
    let b = v.len();
    (0..b)
        .map(|k| {
            if k == 0 {
                (v[1] - v[0]) / dy
            } else if k == b - 1 {
                (v[b - 1] - v[b - 2]) / dy
            } else {
                (v[k + 1] - v[k - 1]) / (2.0 * dy)
            }
        })
        .collect()
}

/// Least-squares slope of v(y) over the points with y inside `slab`.
pub fn slope(y: &[f64], v: &[f64], slab: Slab) -> f64 {
    let pts: Vec<(f64, f64)> =
        y.iter().zip(v).filter(|(y, _)| **y >= slab.lo && **y <= slab.hi).map(|(a, b)| (*a, *b)).collect();
    let n = pts.len() as f64;
    if n < 2.0 {
        return f64::NAN;
    }
    let (sy, sv) = pts.iter().fold((0.0, 0.0), |(a, b), (y, v)| (a + y, b + v));
    let (my, mv) = (sy / n, sv / n);
    let (num, den) = pts.iter().fold((0.0, 0.0), |(a, b), (y, v)| (a + (y - my) * (v - mv), b + (y - my) * (y - my)));
    num / den
}

/// A run's sampled series since the start of shear, compacted to at most [`SERIES_ROWS`] rows
/// (consecutive samples averaged), as f32 to keep the stored result small.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Series {
    /// Strain at the end of each row.
    pub strain: Vec<f32>,
    /// μ = σ_xy / P_p.
    pub mu: Vec<f32>,
    /// Contact part μ_C.
    pub mu_c: Vec<f32>,
    /// Lubrication part μ_L.
    pub mu_l: Vec<f32>,
    /// Bulk solid fraction.
    pub phi: Vec<f32>,
    /// Particle pressure P_p (ηγ̇).
    pub p: Vec<f32>,
    /// Measured viscous number γ̇_measured / P_p.
    pub iv: Vec<f32>,
    /// Asperity contacts per mobile sphere.
    pub z: Vec<f32>,
    /// Samples averaged into one row.
    pub samples_per_row: usize,
    /// Strain at which averaging started (the end of the transient), if it did.
    pub average_from: Option<f64>,
    /// Blocking curve of the standard error of μ over the averaging window:
    /// (block length in samples, naive SE at that level).
    pub mu_blocking: Vec<(u64, f64)>,
    /// The same for φ.
    pub phi_blocking: Vec<(u64, f64)>,
}

impl Series {
    /// Compacts `samples`, taken every `dstrain` of strain, the last at `end_strain`;
    /// `average_from` is the index where averaging started and its strain.
    pub fn of(samples: &[Sample], dstrain: f64, end_strain: f64, average_from: Option<(usize, f64)>) -> Series {
        let per = samples.len().div_ceil(SERIES_ROWS).max(1);
        let mut s = Series { samples_per_row: per, ..Series::default() };
        for (row, chunk) in samples.chunks(per).enumerate() {
            let n = chunk.len() as f64;
            let avg = |f: &dyn Fn(&Sample) -> f64| (chunk.iter().map(f).sum::<f64>() / n) as f32;
            let last = row * per + chunk.len();
            s.strain.push((end_strain - (samples.len() - last) as f64 * dstrain) as f32);
            s.mu.push(avg(&|x| x.tau_total() / x.p_total()));
            s.mu_c.push(avg(&|x| x.tau_family(Family::Contact) / x.p_total()));
            s.mu_l.push(avg(&|x| x.tau_family(Family::Lubrication) / x.p_total()));
            s.phi.push(avg(&|x| x.phi));
            s.p.push(avg(&|x| x.p_total()));
            s.iv.push(avg(&|x| x.gamma_dot / x.p_total()));
            s.z.push(avg(&|x| x.z));
        }
        if let Some((from, strain)) = average_from.filter(|&(f, _)| f <= samples.len()) {
            s.average_from = Some(strain);
            let w = &samples[from..];
            let mu: Vec<f64> = w.iter().map(|x| x.tau_total() / x.p_total()).collect();
            let phi: Vec<f64> = w.iter().map(|x| x.phi).collect();
            s.mu_blocking = stats::blocking_curve(&mu);
            s.phi_blocking = stats::blocking_curve(&phi);
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_spheres_fill_bins_evenly_and_a_linear_flow_has_its_slope() {
        // A regular stack of spheres (one per 2a cube), v_x = γ̇ (y − H/2) with γ̇ = 0.8:
        // every bin sees the same solid fraction π/6 in the mean over offsets, and the
        // measured slope is 0.8.
        let (lx, lz, gap) = (10.0, 10.0, 20.0);
        let mut acc = ProfileAcc::default();
        for s in 0..64 {
            let off = 2.0 * s as f64 / 64.0;
            let mut y = Vec::new();
            for iy in 0..10 {
                for _ in 0..25 {
                    y.push((iy as f64 * 2.0 + off) % gap);
                }
            }
            let v: Vec<f64> = y.iter().map(|y| 0.8 * (y - 0.5 * gap)).collect();
            let r = vec![1.0; y.len()];
            acc.add(y.iter().copied(), v.iter().copied(), &r, 0.0, gap, lx * lz, Some(0.8 * gap));
        }
        let p = acc.profiles(Slab { lo: 3.0, hi: 17.0 }).unwrap();
        assert_eq!(p.blocks, 8);
        let expect = 250.0 * 4.0 / 3.0 * std::f64::consts::PI / (lx * lz * gap);
        for (k, phi) in p.phi.mean.iter().enumerate() {
            assert!((phi / expect - 1.0).abs() < 0.02, "bin {k}: φ {phi} vs {expect}");
        }
        assert!((p.bulk_shear_rate - 0.8).abs() < 0.02, "slope {}", p.bulk_shear_rate);
        let total: f64 = p.phi.mean.iter().sum::<f64>() / p.phi.mean.len() as f64;
        assert!((total / expect - 1.0).abs() < 1e-9, "volume is conserved across bins: {total} vs {expect}");
    }

    #[test]
    fn series_is_compacted_by_averaging() {
        let samples: Vec<Sample> = (0..2500)
            .map(|k| Sample {
                tau: [1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                p: [2.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                phi: k as f64,
                gamma_dot: 1.0,
                ..Sample::default()
            })
            .collect();
        let s = Series::of(&samples, 0.01, 25.0, Some((500, 5.0)));
        assert_eq!(s.samples_per_row, 3);
        assert_eq!(s.strain.len(), 834);
        assert_eq!(s.phi[0], 1.0, "mean of 0, 1, 2");
        assert_eq!(*s.strain.last().unwrap(), 25.0);
        assert_eq!(s.mu[10], 0.5);
        assert_eq!(s.iv[10], 0.5);
        assert_eq!(s.average_from, Some(5.0));
        assert!(!s.phi_blocking.is_empty() && s.phi_blocking[0].0 == 1);
    }

    /// Profiles on `bins` bins of 0.5a with φ_k = phi(y_k) and every sem `sem`.
    fn phi_profile(bins: usize, sem: f64, phi: impl Fn(f64) -> f64) -> Profiles {
        let y: Vec<f64> = (0..bins).map(|k| (k as f64 + 0.5) * 0.5).collect();
        let flat = |v: f64| Profile { mean: vec![v; bins], sem: vec![Some(0.0); bins] };
        Profiles {
            phi: Profile { mean: y.iter().map(|&y| phi(y)).collect(), sem: vec![Some(sem); bins] },
            y,
            vx: flat(0.0),
            shear_rate: flat(1.0),
            bulk_shear_rate: 1.0,
            blocks: 16,
        }
    }

    #[test]
    fn layering_of_a_flat_noisy_profile_is_within_the_noise() {
        // 200 bins (H = 100a), φ = 0.55 + N(0, σ) with σ = 0.01 reported as the sem: the rms
        // is the noise and the excess stays well below it.
        let sigma = 0.01;
        for seed in 1..=10 {
            let mut rng = crate::rng::Rng::new(seed);
            let draws: Vec<f64> = (0..200).map(|_| 0.55 + sigma * rng.normal()).collect();
            let mut p = phi_profile(200, sigma, |_| 0.0);
            p.phi.mean = draws;
            let l = p.layering(0.35, 3.0).expect("enough bins");
            assert_eq!(l.bins, 200 - 2 * 7, "bins with centres in [3.35, 96.65]");
            assert!((l.noise * l.mean_phi / sigma - 1.0).abs() < 1e-12);
            assert!((l.rms / l.noise - 1.0).abs() < 0.2, "seed {seed}: rms {} noise {}", l.rms, l.noise);
            assert!(l.excess < 0.6 * l.noise, "seed {seed}: excess {} noise {}", l.excess, l.noise);
        }
    }

    #[test]
    fn layering_of_a_sinusoidal_modulation_is_its_rms() {
        // φ = φ̄ (1 + A sin(2π y / 2a)): excess = A/√2, with or without noise below it.
        let (phi_bar, a) = (0.55, 0.04);
        let exact = phi_profile(120, 0.0, |y| phi_bar * (1.0 + a * (std::f64::consts::PI * y).sin()));
        let l = exact.layering(0.35, 3.0).unwrap();
        assert!((l.excess / (a / 2f64.sqrt()) - 1.0).abs() < 0.02, "excess {} vs {}", l.excess, a / 2f64.sqrt());
        assert!((l.mean_phi / phi_bar - 1.0).abs() < 0.01);
        let sigma = 0.004;
        let mut rng = crate::rng::Rng::new(7);
        let mut noisy = exact.clone();
        for (m, s) in noisy.phi.mean.iter_mut().zip(noisy.phi.sem.iter_mut()) {
            *m += sigma * rng.normal();
            *s = Some(sigma);
        }
        let l = noisy.layering(0.35, 3.0).unwrap();
        assert!(l.rms > l.excess && l.noise > 0.0);
        assert!((l.excess / (a / 2f64.sqrt()) - 1.0).abs() < 0.1, "excess {} vs {}", l.excess, a / 2f64.sqrt());
    }

    #[test]
    fn layering_leaves_out_the_bins_near_the_walls() {
        // A flat profile with a large first-layer peak and a hole at each wall: with
        // from_wall = 3a the peaks are not counted, with from_wall = 0 they are.
        let wall = |y: f64| {
            let d = y.min(30.0 - y);
            if d < 1.0 {
                0.1
            } else if d < 2.5 {
                0.9
            } else {
                0.55
            }
        };
        let p = phi_profile(60, 0.002, wall);
        let l = p.layering(0.35, 3.0).unwrap();
        assert_eq!(l.excess, 0.0, "{l:?}");
        assert!((l.mean_phi / 0.55 - 1.0).abs() < 1e-12);
        assert_eq!(l.bins, 60 - 2 * 7);
        let near = p.layering(0.35, 0.0).unwrap();
        assert!(near.excess > 0.2, "{near:?}");
        // Too few bins, or a bin without a standard error: no index.
        assert!(p.layering(0.35, 14.0).is_none(), "H = 30a leaves 2 bins in [14.35, 15.65]");
        let mut q = p.clone();
        q.phi.sem[30] = None;
        assert!(q.layering(0.35, 3.0).is_none());
        assert!((p.gap() - 30.0).abs() < 1e-12);
    }
}

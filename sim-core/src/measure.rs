//! The observe stage: stress decomposition, solid fraction and shear rate in a
//! bulk slab away from the plates (docs/model.md §7).
//!
//! Virial stress over pairs (tension positive):
//!   σ = (1/V) Σ_pairs w · F_on_i ⊗ (x_j − x_i) − (1/V) Σ_i m v'_i ⊗ v'_i,
//! with V the slab volume and w the fraction of the branch segment inside the
//! slab (Irving–Kirkwood straight path). The pair sum is split into contact
//! normal, contact tangential, lubrication normal and lubrication shear parts.
//! τ = σ_xy (x flow, y gradient), P_p = −σ_yy of the particle (pair) stress.
//!
//! Lees–Edwards cell: the "slab" is unbounded (every pair has w = 1, the branch
//! x_j − x_i is the minimum image across the sheared boundary), V = L_x L_y L_z,
//! φ = V_solid / V exactly, γ̇ is the imposed rate (1 in internal units) and the
//! peculiar velocity is v' = v − γ̇ (y − L_y/2) x̂, the profile the shear starts from
//! (the cell's centre plane is at rest; see [`crate::boundary::LeesEdwards`]).

use crate::parts::{ByPart, PairParts, Part, N_PARTS};
use crate::state::{Cell, Particles, V3};
use serde::{Deserialize, Serialize};

/// The bulk slab [lo, hi] in y.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Slab {
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
}

impl Slab {
    /// The slab excluding `margin` (plus `exclusion`, the plate spheres' reach,
    /// [`crate::params::Params::wall_exclusion`]) next to each plate; at least
    /// the central 30 % of the open height in tiny cells.
    pub fn bulk(cell: &Cell, exclusion: f64, margin: f64) -> Slab {
        let lo = cell.y_bottom + exclusion;
        let hi = cell.y_top - exclusion;
        let open = hi - lo;
        let m = margin.min(0.35 * open);
        Slab { lo: lo + m, hi: hi - m }
    }

    /// The whole of a Lees–Edwards cell: every segment has fraction 1, every sphere its full volume.
    pub fn unbounded() -> Slab {
        Slab { lo: f64::NEG_INFINITY, hi: f64::INFINITY }
    }

    /// Fraction of the segment from y1 to y2 that lies in the slab.
    #[inline]
    pub fn fraction(&self, y1: f64, y2: f64) -> f64 {
        let (a, b) = if y1 <= y2 { (y1, y2) } else { (y2, y1) };
        if b - a < 1e-12 {
            return if a >= self.lo && a <= self.hi { 1.0 } else { 0.0 };
        }
        ((b.min(self.hi) - a.max(self.lo)).max(0.0)) / (b - a)
    }

    /// Volume of a sphere (centre height yc, radius r) inside the slab.
    pub fn sphere_volume(&self, yc: f64, r: f64) -> f64 {
        let t0 = (self.lo - yc).max(-r);
        let t1 = (self.hi - yc).min(r);
        if t1 <= t0 {
            return 0.0;
        }
        let f = |t: f64| std::f64::consts::PI * (r * r * t - t * t * t / 3.0);
        f(t1) - f(t0)
    }
}

/// Pair-stress sums over one step (before division by the slab volume), by
/// stress part ([`Part`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct VirialAcc {
    /// Σ w F_x l_y per part.
    pub xy: ByPart<f64>,
    /// Σ w F_y l_x per part.
    pub yx: ByPart<f64>,
    /// Σ w F_y l_y per part.
    pub yy: ByPart<f64>,
    /// Number of pairs in asperity contact involving a mobile sphere.
    pub contacts: u64,
    /// Σ over the lubricated pairs (those the laws act on) of the number of
    /// mobile spheres in the pair (2, or 1 for a sphere–plate pair).
    pub lub_ends: u64,
    /// Largest surface gap of a lubricated pair (a).
    pub lub_gap_max: f64,
}

impl VirialAcc {
    /// Adds the pair (forces on i by pair part, branch l = x_j − x_i, weight w).
    #[inline]
    pub fn add(&mut self, parts: &PairParts<V3>, l: &V3, w: f64) {
        for (k, f) in parts.iter().enumerate() {
            self.add_k(k, f, l, w);
        }
    }

    /// Adds the force `f` on i of one part (a force stage of its own).
    #[inline]
    pub fn add_part(&mut self, part: Part, f: &V3, l: &V3, w: f64) {
        self.add_k(part.index(), f, l, w);
    }

    #[inline(always)]
    fn add_k(&mut self, k: usize, f: &V3, l: &V3, w: f64) {
        self.xy[k] += w * f.x * l.y;
        self.yx[k] += w * f.y * l.x;
        self.yy[k] += w * f.y * l.y;
    }
}

/// One sample of the observables (stresses in η γ̇, lengths in a).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// σ_xy per stress part ([`Part::ALL`]).
    pub tau: ByPart<f64>,
    /// −σ_yy per stress part.
    pub p: ByPart<f64>,
    /// σ_yx of the pair stress (all parts).
    pub tau_yx: f64,
    /// Kinetic σ_xy (= −Σ m v'_x v'_y / V).
    pub tau_kin: f64,
    /// Bulk solid fraction.
    pub phi: f64,
    /// Measured shear rate (slope of ⟨v_x⟩(y) in the slab).
    pub gamma_dot: f64,
    /// Wall normal traction.
    pub p_wall: f64,
    /// Wall shear traction.
    pub tau_wall: f64,
    /// Asperity contacts per mobile sphere (2 × contacts / N).
    pub z: f64,
    /// Plate gap H.
    pub gap: f64,
    /// Lubricated pairs per mobile sphere ([`VirialAcc::lub_ends`] / N).
    pub z_lub: f64,
    /// Largest surface gap of a lubricated pair (a).
    pub lub_gap_max: f64,
    /// The pore fluid at this step (zero without `pore_pressure`).
    pub fluid: crate::fluid::FluidSample,
}

impl Sample {
    /// Particle shear stress τ = Σ parts.
    pub fn tau_total(&self) -> f64 {
        self.tau.iter().sum()
    }
    /// Particle pressure P_p = Σ parts.
    pub fn p_total(&self) -> f64 {
        self.p.iter().sum()
    }
    /// σ_xy of the parts of `family`.
    pub fn tau_family(&self, family: crate::parts::Family) -> f64 {
        family.sum(&self.tau)
    }
}

/// Completes a sample from the pair sums of this step and the particle state,
/// in the bulk slab `slab` between plates (the wall tractions are the
/// boundary's, [`crate::boundary::Boundary::sample`]).
pub fn sample_slab(acc: &VirialAcc, parts: &Particles, cell: &Cell, slab: &Slab, n_mobile: usize) -> Sample {
    let vol = cell.area() * (slab.hi - slab.lo);
    let mut s = Sample::default();
    for k in 0..N_PARTS {
        s.tau[k] = acc.xy[k] / vol;
        s.p[k] = -acc.yy[k] / vol;
    }
    s.tau_yx = acc.yx.iter().sum::<f64>() / vol;

    // Linear fit of v_x(y) over mobile spheres in the slab.
    let (mut n, mut sy, mut sv, mut syy, mut syv) = (0.0, 0.0, 0.0, 0.0, 0.0);
    let mut solid = 0.0;
    for k in 0..n_mobile {
        let y = parts.pos[k].y;
        solid += slab.sphere_volume(y, parts.radius[k]);
        if y >= slab.lo && y <= slab.hi {
            let v = parts.vel[k].x;
            n += 1.0;
            sy += y;
            sv += v;
            syy += y * y;
            syv += y * v;
        }
    }
    s.phi = solid / vol;
    let den = n * syy - sy * sy;
    let (slope, icpt) = if n >= 2.0 && den > 0.0 {
        ((n * syv - sy * sv) / den, (sv - (n * syv - sy * sv) / den * sy) / n)
    } else {
        (0.0, 0.0)
    };
    s.gamma_dot = slope;
    let mut kin = 0.0;
    for k in 0..n_mobile {
        let x = &parts.pos[k];
        if x.y >= slab.lo && x.y <= slab.hi {
            let v = parts.vel[k];
            let vx = v.x - (icpt + slope * x.y);
            kin -= vx * v.y / parts.inv_mass[k];
        }
    }
    s.tau_kin = kin / vol;
    pair_counts(&mut s, acc, n_mobile);
    s.gap = cell.gap();
    s
}

/// Contacts and lubricated pairs per mobile sphere, the largest lubricated gap.
fn pair_counts(s: &mut Sample, acc: &VirialAcc, n_mobile: usize) {
    s.z = 2.0 * acc.contacts as f64 / n_mobile as f64;
    s.z_lub = acc.lub_ends as f64 / n_mobile as f64;
    s.lub_gap_max = acc.lub_gap_max;
}

/// [`sample_slab`] for the Lees–Edwards cell: whole-cell virial over V = L_x L_y L_z,
/// φ = Σ 4πr³/3 / V, imposed γ̇ = 1, kinetic σ_xy = −Σ m v'_x v_y / V with
/// v'_x = v_x − (y − L_y/2). `p_wall` and `tau_wall` stay 0 (there are no walls).
pub fn sample_periodic(acc: &VirialAcc, parts: &Particles, cell: &Cell, n_mobile: usize) -> Sample {
    let vol = cell.volume();
    let mut s = Sample::default();
    for k in 0..N_PARTS {
        s.tau[k] = acc.xy[k] / vol;
        s.p[k] = -acc.yy[k] / vol;
    }
    s.tau_yx = acc.yx.iter().sum::<f64>() / vol;
    let half = 0.5 * cell.gap();
    let (mut solid, mut kin) = (0.0, 0.0);
    for k in 0..n_mobile {
        let r = parts.radius[k];
        solid += 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
        let v = parts.vel[k];
        kin -= (v.x - (parts.pos[k].y - half)) * v.y / parts.inv_mass[k];
    }
    s.phi = solid / vol;
    s.gamma_dot = 1.0;
    s.tau_kin = kin / vol;
    pair_counts(&mut s, acc, n_mobile);
    s.gap = cell.gap();
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sphere_slab_volume_is_exact() {
        let s = Slab { lo: 0.0, hi: 10.0 };
        let full = 4.0 / 3.0 * std::f64::consts::PI;
        assert!((s.sphere_volume(5.0, 1.0) - full).abs() < 1e-12);
        assert!((s.sphere_volume(0.0, 1.0) - 0.5 * full).abs() < 1e-12);
        assert_eq!(s.sphere_volume(-2.0, 1.0), 0.0);
        // Cap of height h = 0.5: π h² (3r − h)/3.
        let cap = std::f64::consts::PI * 0.25 * (3.0 - 0.5) / 3.0;
        assert!((s.sphere_volume(-0.5, 1.0) - cap).abs() < 1e-12);
    }

    #[test]
    fn segment_fraction() {
        let s = Slab { lo: 0.0, hi: 1.0 };
        assert_eq!(s.fraction(-1.0, 1.0), 0.5);
        assert_eq!(s.fraction(0.2, 0.8), 1.0);
        assert_eq!(s.fraction(2.0, 3.0), 0.0);
        assert_eq!(s.fraction(0.5, 0.5), 1.0);
        let all = Slab::unbounded();
        assert_eq!(all.fraction(-3.0, 0.7), 1.0);
        assert_eq!(all.fraction(2.0, 2.0), 1.0);
    }
}

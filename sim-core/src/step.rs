//! One time step as an ordered list of named stages, each timed:
//!
//! 1. `neighbours` — rebuild the pair list when some body moved more than skin/2;
//! 2. `pair_forces` — the laws on every listed pair within the cutoff, forces
//!    and torques accumulated in pair order (fixed order: identical bits for
//!    any thread count), plus the virial sums on sampling steps;
//! 3. `boundary` — wall tractions, servo, plate velocities;
//! 4. `observe` — on sampling steps, complete the sample (stresses, φ, γ̇);
//! 5. `integrate` — leapfrog for the mobile spheres (Eq. 1), plates moved kinematically.
//!
//! Forces at step n use positions x(t_n) and velocities v(t_n − dt/2).

use crate::laws::{self, LawParams, PairForces, PairGeom, PairHistory, PairKin, PairShape, StepConsts};
use crate::measure::{Slab, VirialAcc};
use crate::state::{Cell, Pair, Particles, V3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Names of the stages, in order.
pub const STAGES: [&str; 5] = ["neighbours", "pair_forces", "boundary", "observe", "integrate"];

/// Accumulated wall-clock time per stage.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Timers {
    /// Seconds per stage, indexed like [`STAGES`].
    pub seconds: [f64; 5],
}

impl Timers {
    /// Adds the time since `t0` to stage `k` and returns now.
    #[inline]
    pub fn stamp(&mut self, k: usize, t0: Instant) -> Instant {
        let now = Instant::now();
        self.seconds[k] += (now - t0).as_secs_f64();
        now
    }
}

/// Per-step diagnostics of the pair stage.
#[derive(Clone, Copy, Debug)]
pub struct PairStats {
    /// Smallest geometric gap seen (negative: overlap), units of a.
    pub min_gap: f64,
    /// The pair with the smallest gap.
    pub min_pair: (u32, u32),
    /// A force or torque was not finite.
    pub non_finite: bool,
}

/// Laws of one listed pair: `None` beyond the cutoff (the history is reset),
/// else the forces, the separation x_j − x_i and the gap.
#[inline(always)]
fn one_pair(
    parts: &Particles,
    cell: &Cell,
    pair: &mut Pair,
    law: &LawParams,
    sc: &StepConsts,
    cutoff: f64,
) -> Option<(PairForces, V3, f64)> {
    let (i, j) = (pair.i as usize, pair.j as usize);
    let (r1, r2) = (parts.radius[i], parts.radius[j]);
    // dv: velocity of j's Lees–Edwards image relative to j (0 with plates).
    let (d, dv) = cell.delta_shift(&parts.pos[i], &parts.pos[j]);
    let dist2 = d.norm_squared();
    // Cheap rejection before the square root. The margin keeps it conservative
    // under rounding; the exact test on the gap below decides.
    let reach = (cutoff + r1 + r2) * (1.0 + 1e-12);
    if dist2 > reach * reach {
        reset(pair);
        return None;
    }
    let dist = dist2.sqrt();
    let gap = dist - r1 - r2;
    if gap > cutoff {
        reset(pair);
        return None;
    }
    if !pair.shape.is_set() {
        pair.shape = PairShape::new(r1, r2);
    }
    let geom = PairGeom { n: d / dist, gap, r1, r2 };
    let mut kin = PairKin { v1: parts.vel[i], v2: parts.vel[j], w1: parts.spin[i], w2: parts.spin[j] };
    if dv != 0.0 {
        kin.v2.x += dv;
    }
    Some((laws::interact_with(&geom, &kin, &mut pair.hist, law, sc, &pair.shape), d, gap))
}

/// A pair beyond the cutoff forgets its history.
#[inline(always)]
fn reset(pair: &mut Pair) {
    if pair.hist.initialised {
        pair.hist = PairHistory::new();
    }
}

/// Stage 2: all pair forces. `sampling` gets the virial sums of this step.
#[allow(clippy::too_many_arguments)]
pub fn pair_forces(
    parts: &mut Particles,
    cell: &Cell,
    pairs: &mut [Pair],
    law: &LawParams,
    cutoff: f64,
    dt: f64,
    mut sampling: Option<(&Slab, &mut VirialAcc)>,
    pool: Option<&rayon::ThreadPool>,
    buf: &mut Vec<Option<(PairForces, V3, f64)>>,
    n_mobile: usize,
) -> PairStats {
    for f in parts.force.iter_mut() {
        *f = V3::zeros();
    }
    for t in parts.torque.iter_mut() {
        *t = V3::zeros();
    }
    let mut stats = PairStats { min_gap: f64::INFINITY, min_pair: (0, 0), non_finite: false };
    let sc = StepConsts::new(law, dt);
    let mut apply = |parts: &mut Particles, pair: &Pair, r: &(PairForces, V3, f64)| {
        let (f, d, gap) = r;
        let (i, j) = (pair.i as usize, pair.j as usize);
        let tot = f.total();
        parts.force[i] += tot;
        parts.force[j] -= tot;
        parts.torque[i] += f.t1;
        parts.torque[j] += f.t2;
        if *gap < stats.min_gap {
            stats.min_gap = *gap;
            stats.min_pair = (pair.i, pair.j);
        }
        if let Some((slab, acc)) = sampling.as_mut() {
            let yi = parts.pos[i].y;
            let w = slab.fraction(yi, yi + d.y);
            if w > 0.0 {
                acc.add([&f.f_cn, &f.f_ct, &f.f_ln, &f.f_ls], d, w);
            }
            if f.in_contact {
                acc.contacts += 1;
            }
        }
    };
    match pool {
        None => {
            for pair in pairs.iter_mut() {
                if let Some(r) = one_pair(parts, cell, pair, law, &sc, cutoff) {
                    apply(parts, pair, &r);
                }
            }
        }
        Some(pool) => {
            let ro: &Particles = parts;
            buf.resize(pairs.len(), None);
            pool.install(|| {
                pairs.par_iter_mut().zip(buf.par_iter_mut()).with_min_len(256).for_each(|(pair, out)| {
                    *out = one_pair(ro, cell, pair, law, &sc, cutoff);
                });
            });
            for (pair, r) in pairs.iter().zip(buf.iter()) {
                if let Some(r) = r {
                    apply(parts, pair, r);
                }
            }
        }
    }
    stats.non_finite =
        parts.force[..n_mobile].iter().chain(&parts.torque[..n_mobile]).any(|v| !v.iter().all(|c| c.is_finite()));
    stats
}

/// Stage 5: leapfrog (kick then drift) for the mobile spheres `0..n_mobile`;
/// a sphere leaving a Lees–Edwards cell in y re-enters shifted ([`Cell::wrap_y`]).
pub fn integrate(parts: &mut Particles, cell: &Cell, n_mobile: usize, dt: f64) {
    for k in 0..n_mobile {
        let f = parts.force[k];
        let t = parts.torque[k];
        let (im, ii) = (parts.inv_mass[k], parts.inv_inertia[k]);
        parts.vel[k] += f * (im * dt);
        parts.spin[k] += t * (ii * dt);
        let v = parts.vel[k];
        let x = &mut parts.pos[k];
        *x += v * dt;
        cell.wrap_y(x, &mut parts.vel[k]);
        cell.wrap(x);
    }
}

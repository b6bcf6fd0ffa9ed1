//! The pair stage: the laws on every listed pair within the cutoff, forces
//! and torques added to the bodies in list order.
//!
//! - [`store`]: the pair store ([`PairStore`]; records for the neighbour
//!   merge and the checkpoint, the struct of arrays the stage runs on);
//! - [`kernel`]: one chunk of the arrays batch by batch, `V::W` pairs at a time: gather,
//!   laws ([`crate::laws::pair_law`]), history write-back;
//! - [`threaded`]: the chunks of the arrays in parallel, then each body sums
//!   its pairs in list order;
//! - this file: [`pair_forces`], the serial path and the accumulation.
//!
//! Every lane is computed alone and the forces are added in list order, so
//! the bits do not depend on the instruction set ([`Isa`]), the thread count
//! or the placement of the pairs in the lanes. The neighbour finders sit
//! behind [`crate::neighbours::PairFinder`]; the store merges what they find.

pub(crate) mod kernel;
pub(crate) mod store;
mod threaded;

pub use store::{Pair, PairStore};

use crate::laws::{LawParams, PairForces, StepConsts};
use crate::measure::{Slab, VirialAcc};
use crate::real::Isa;
use crate::state::{Cell, Particles, V3};
use kernel::{lane3, run_chunk, Batch, Bodies, StepLaws};
use store::CONTACT_SPLIT;

/// Per-step diagnostics of the pair stage.
#[derive(Clone, Copy, Debug)]
pub struct PairStats {
    /// Smallest geometric gap seen (negative: overlap), units of a.
    pub min_gap: f64,
    /// The pair with the smallest gap.
    pub min_pair: (u32, u32),
    /// A force or torque was not finite.
    pub non_finite: bool,
    /// Σ F_y d_y over the pairs within the cutoff (η γ̇ a³), F the total force
    /// on 1 and d = x₂ − x₁, summed in list order when the caller asks for it
    /// (`want_yy` of [`pair_forces`]), else 0: −1/V times it is the pairs'
    /// part of the virial pressure −σ_yy, which the Lees–Edwards servo reads
    /// at every step.
    pub virial_yy: f64,
}

impl Default for PairStats {
    /// No pair seen yet.
    fn default() -> Self {
        PairStats { min_gap: f64::INFINITY, min_pair: (0, 0), non_finite: false, virial_yy: 0.0 }
    }
}

/// Scratch of the pair stage, reused between steps, and its tuning: the
/// instruction set of the kernel.
pub struct PairStage {
    /// Instruction set of the batches ([`Isa::widest`] by default).
    pub isa: Isa,
    /// The batch of the serial path.
    batch: Box<Batch>,
    /// The threaded path's scratch.
    threaded: threaded::Scratch,
}

impl Default for PairStage {
    fn default() -> Self {
        PairStage::new(Isa::widest())
    }
}

impl PairStage {
    /// The stage's scratch for the instruction set `isa` (the widest
    /// available one is used if the CPU lacks it).
    pub fn new(isa: Isa) -> Self {
        PairStage { isa: isa.or_widest(), batch: Box::default(), threaded: threaded::Scratch::default() }
    }

    /// The pair list changed (neighbour rebuild, renumbering, restore).
    pub fn pairs_changed(&mut self) {
        self.threaded.pairs_changed();
    }
}

/// Adds one pair's total force on 1 (`tot`) and torques to bodies (i, j)
/// (Newton's third law for the force), tracks the smallest gap and, with
/// `YY`, adds tot_y d_y to [`PairStats::virial_yy`].
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn add_ij<const YY: bool>(
    force: &mut [V3],
    torque: &mut [V3],
    stats: &mut PairStats,
    pi: u32,
    pj: u32,
    tot: V3,
    t1: V3,
    t2: V3,
    gap: f64,
    dy: f64,
) {
    let (i, j) = (pi as usize, pj as usize);
    force[i] += tot;
    force[j] -= tot;
    torque[i] += t1;
    torque[j] += t2;
    if gap < stats.min_gap {
        stats.min_gap = gap;
        stats.min_pair = (pi, pj);
    }
    if YY {
        stats.virial_yy += tot.y * dy;
    }
}

/// The forces by part of lane `l` of a batch run with `full`.
fn forces_of(b: &Batch, l: usize) -> PairForces {
    let n = lane3(&b.n, l);
    PairForces {
        f_cn: n * b.f_cn[l],
        f_ct: lane3(&b.f_ct, l),
        f_ln: n * b.f_ln[l],
        f_ls: lane3(&b.f_ls, l),
        t1: lane3(&b.t1, l),
        t2: lane3(&b.t2, l),
        tot: lane3(&b.tot, l),
        in_contact: b.contact[l],
    }
}

/// Stage 2: all pair forces. `sampling` gets the virial sums of this step;
/// `want_yy` asks for [`PairStats::virial_yy`].
///
/// The laws run on the store's struct of arrays with the stage's
/// instruction set; with a thread pool, the chunks of the arrays run in
/// parallel into per-pair totals, then each body sums its pairs in list
/// order ([`threaded`]); sampling steps run serially. The bits do not
/// depend on the thread count or the instruction set.
#[allow(clippy::too_many_arguments)]
pub fn pair_forces(
    parts: &mut Particles,
    cell: &Cell,
    store: &mut PairStore,
    law: &LawParams,
    cutoff: f64,
    dt: f64,
    mut sampling: Option<(&Slab, &mut VirialAcc)>,
    pool: Option<&rayon::ThreadPool>,
    stage: &mut PairStage,
    n_mobile: usize,
    want_yy: bool,
) -> PairStats {
    let Particles { pos, vel, spin, radius, force, torque, .. } = parts;
    for f in force.iter_mut() {
        *f = V3::zeros();
    }
    for t in torque.iter_mut() {
        *t = V3::zeros();
    }
    let bodies = Bodies { pos, radius, vel, spin, cell };
    let mut stats = PairStats::default();
    let sc = StepConsts::new(law, dt);
    let laws = StepLaws { law, consts: &sc, cutoff };
    let isa = stage.isa;
    let soa = store.arrays(CONTACT_SPLIT * law.eps);
    match (pool, sampling.as_mut()) {
        (Some(pool), None) => {
            let t = threaded::pair_forces(pool, isa, &bodies, &laws, soa, &mut stage.threaded, force, torque);
            (stats.min_gap, stats.min_pair, stats.virial_yy) = (t.min_gap, t.min_pair, t.virial_yy);
        }
        (_, Some((slab, acc))) => {
            for chunk in soa.chunks.iter_mut() {
                run_chunk(isa, chunk, &bodies, &laws, &mut stage.batch, true, |_, i, j, b, l| {
                    let f = forces_of(b, l);
                    let d = lane3(&b.d, l);
                    add_ij::<true>(force, torque, &mut stats, i, j, f.tot, f.t1, f.t2, b.gap[l], d.y);
                    let yi = pos[i as usize].y;
                    let w = slab.fraction(yi, yi + d.y);
                    if w > 0.0 {
                        acc.add(&f.parts(), &d, w);
                    }
                    if f.in_contact {
                        acc.contacts += 1;
                    }
                    acc.lub_ends += u64::from((i as usize) < n_mobile) + u64::from((j as usize) < n_mobile);
                    acc.lub_gap_max = acc.lub_gap_max.max(b.gap[l]);
                });
            }
        }
        (None, None) => {
            for chunk in soa.chunks.iter_mut() {
                run_chunk(isa, chunk, &bodies, &laws, &mut stage.batch, false, |_, i, j, b, l| {
                    let (tot, t1, t2) = (lane3(&b.tot, l), lane3(&b.t1, l), lane3(&b.t2, l));
                    if want_yy {
                        add_ij::<true>(force, torque, &mut stats, i, j, tot, t1, t2, b.gap[l], b.d[1][l]);
                    } else {
                        add_ij::<false>(force, torque, &mut stats, i, j, tot, t1, t2, b.gap[l], 0.0);
                    }
                });
            }
        }
    }
    finish(force, torque, stats, n_mobile, want_yy)
}

/// The end of the stage: flags a force or torque on a mobile sphere that is
/// not finite; the virial sum is 0 unless asked for (`want_yy`), whatever the path.
fn finish(force: &[V3], torque: &[V3], mut stats: PairStats, n_mobile: usize, want_yy: bool) -> PairStats {
    if !want_yy {
        stats.virial_yy = 0.0;
    }
    // An OR over all components, no early exit (which kept the scan from vectorising).
    let mut bad = false;
    for v in force[..n_mobile].iter().chain(&torque[..n_mobile]) {
        bad |= !(v.x.is_finite() & v.y.is_finite() & v.z.is_finite());
    }
    stats.non_finite = bad;
    stats
}

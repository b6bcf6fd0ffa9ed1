//! One time step as an ordered list of named stages, each timed:
//!
//! 1. `neighbours` — rebuild the pair list when some body moved more than skin/2;
//! 2. `pair_forces` — the laws on every listed pair within the cutoff, forces
//!    and torques accumulated in pair order (fixed order: identical bits for
//!    any thread count), plus the virial sums on sampling steps; with AVX-512
//!    on the pair store's struct of arrays ([`crate::soa`], `pairs_soa`),
//!    otherwise on its records (`pairs_batched`: gather → kernel → write-back);
//! 3. `boundary` — wall tractions, servo, plate velocities;
//! 4. `observe` — on sampling steps, complete the sample (stresses, φ, γ̇);
//! 5. `integrate` — leapfrog for the mobile spheres (Eq. 1), plates moved kinematically.
//!
//! Forces at step n use positions x(t_n) and velocities v(t_n − dt/2).

use crate::gather;
use crate::laws::batch::{self, Batch};
use crate::laws::{self, LawParams, PairForces, PairGeom, PairHistory, PairKin, PairShape, StepConsts};
use crate::measure::{Slab, VirialAcc};
use crate::state::{Cell, Pair, PairStore, Particles, V3};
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
    /// Σ F_y d_y over the pairs within the cutoff (η γ̇ a³), F the total force
    /// on 1 and d = x₂ − x₁, summed in pair order on every path when the
    /// caller asks for it (`want_yy` of [`pair_forces`]), else 0: −1/V times
    /// it is the pairs' part of the virial pressure −σ_yy, which the
    /// Lees–Edwards servo reads at every step.
    pub virial_yy: f64,
}

/// Read-only particle arrays the pair stage needs (split from the force
/// accumulators so that both can be borrowed at once).
#[derive(Clone, Copy)]
struct View<'a> {
    pos: &'a [V3],
    vel: &'a [V3],
    spin: &'a [V3],
    radius: &'a [f64],
}

/// Result of one pair: the forces on 1 by part and the torques, the separation
/// x_j − x_i and the gap.
pub type PairOut = (PairForces, V3, f64);

/// Scratch space of the pair stage, reused between steps.
#[derive(Default)]
pub struct PairScratch {
    /// Per-pair results of the threaded path on sampling steps, in pair order.
    out: Vec<Option<PairOut>>,
    /// Per-pair totals of the threaded path (force on 1, torques), in pair order.
    lite: Vec<Lite>,
    /// Incidence of the pair list: for body b, `incid[start[b]..start[b+1]]`
    /// are `2·pair + side` (side 0: b is the pair's i, 1: its j) in pair order.
    incid: Vec<u32>,
    start: Vec<u32>,
    /// Number of pairs the incidence was built for; `None` when stale.
    incid_pairs: Option<usize>,
    /// The lanes of the batched kernel (serial path).
    batch: Box<Batch>,
    /// One batch per chunk of the threaded path (kept: a fresh 60 kB batch
    /// per task would cost a memset per chunk and step).
    batches: Vec<Batch>,
}

impl PairScratch {
    /// The pair list changed (neighbour rebuild, renumbering, restore): the
    /// incidence must be rebuilt before the next threaded step.
    pub fn pairs_changed(&mut self) {
        self.incid_pairs = None;
    }

    /// Builds the incidence of the pairs `keys` (bodies i, j, in pair order)
    /// over `bodies` bodies (counting sort, so each body's list is in pair order).
    fn build_incidence(&mut self, keys: &[(u32, u32)], bodies: usize) {
        let n_pairs = keys.len();
        self.start.clear();
        self.start.resize(bodies + 1, 0);
        for &(i, j) in keys {
            self.start[i as usize + 1] += 1;
            self.start[j as usize + 1] += 1;
        }
        for b in 0..bodies {
            self.start[b + 1] += self.start[b];
        }
        self.incid.clear();
        self.incid.resize(2 * n_pairs, 0);
        let mut next: Vec<u32> = self.start[..bodies].to_vec();
        for (idx, &(i, j)) in keys.iter().enumerate() {
            for (side, body) in [(0, i), (1, j)] {
                let slot = &mut next[body as usize];
                self.incid[*slot as usize] = 2 * idx as u32 + side;
                *slot += 1;
            }
        }
        self.incid_pairs = Some(n_pairs);
    }
}

/// What the accumulation needs of one pair: total force on 1, torques on 1
/// and 2, the gap; `active` false for a pair beyond the cutoff.
#[derive(Clone, Copy, Debug, Default)]
struct Lite {
    tot: V3,
    t1: V3,
    t2: V3,
    gap: f64,
    /// d_y = (x₂ − x₁)_y, for [`PairStats::virial_yy`].
    dy: f64,
    active: bool,
}

impl Lite {
    /// The totals of one result.
    #[inline(always)]
    fn of(out: Out) -> Lite {
        match out {
            Out::Lane(b, k) => Lite {
                tot: lane3(&b.tot, k),
                t1: lane3(&b.t1, k),
                t2: lane3(&b.t2, k),
                gap: b.gap[k],
                dy: b.d[1][k],
                active: true,
            },
            Out::Scalar((f, d, gap)) => Lite { tot: f.total(), t1: f.t1, t2: f.t2, gap: *gap, dy: d.y, active: true },
        }
    }
}

/// A listed pair that passed the cheap reach test: indices, radii, the
/// separation x_j − x_i, its square, and `dv`, the velocity of j's
/// Lees–Edwards image relative to j in x (0 with plates).
struct Near {
    i: usize,
    j: usize,
    r1: f64,
    r2: f64,
    d: V3,
    dist2: f64,
    dv: f64,
}

/// The reach test of the scalar path ([`gather::reach_one`], the one the
/// batched path's gather uses): `None` (and the history reset) when |d|
/// exceeds cutoff + r₁ + r₂, before any square root.
#[inline(always)]
fn near(v: View, cell: &Cell, pair: &mut Pair, cutoff: f64) -> Option<Near> {
    let (d, dist2, r1, r2, dv, is_near) = gather::reach_one(pair, v.pos, v.radius, cell, cutoff);
    if !is_near {
        reset(pair);
        return None;
    }
    Some(Near { i: pair.i as usize, j: pair.j as usize, r1, r2, d, dist2, dv })
}

/// Laws of one listed pair with the scalar law: `None` beyond the cutoff (the
/// history is reset), else the forces, the separation x_j − x_i and the gap.
#[inline(always)]
fn one_pair(v: View, cell: &Cell, pair: &mut Pair, law: &LawParams, sc: &StepConsts, cutoff: f64) -> Option<PairOut> {
    let Near { i, j, r1, r2, d, dist2, dv } = near(v, cell, pair, cutoff)?;
    let dist = dist2.sqrt();
    let gap = dist - r1 - r2;
    if gap > cutoff {
        reset(pair);
        return None;
    }
    if !pair.shape.is_set() {
        pair.shape = PairShape::new(r1, r2);
    }
    let geom = PairGeom { n: laws::unit_normal(d, dist), gap, r1, r2 };
    let mut kin = PairKin { v1: v.vel[i], v2: v.vel[j], w1: v.spin[i], w2: v.spin[j] };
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

#[inline(always)]
fn lane3(v: &[[f64; batch::LANES]; 3], k: usize) -> V3 {
    V3::new(v[0][k], v[1][k], v[2][k])
}

/// One result handed out by [`pairs_batched`]: a lane of the batch (read in
/// place, no copy) or the result of the scalar law.
enum Out<'a> {
    Lane(&'a Batch, usize),
    Scalar(&'a PairOut),
}

impl Out<'_> {
    /// The result as [`PairOut`] (forces by part, separation, gap).
    fn to_pair_out(&self) -> PairOut {
        match *self {
            Out::Scalar(r) => *r,
            Out::Lane(b, k) => {
                let n = lane3(&b.n, k);
                let (f_c, f_tot) = (b.f_c[k], b.f_tot[k]);
                let f = PairForces {
                    f_cn: n * (-f_c),
                    f_ct: lane3(&b.f_ct, k),
                    f_ln: n * (f_c - f_tot),
                    f_ls: lane3(&b.f_ls, k),
                    t1: lane3(&b.t1, k),
                    t2: lane3(&b.t2, k),
                    tot: lane3(&b.tot, k),
                    in_contact: b.contact[k],
                };
                (f, lane3(&b.d, k), b.gap[k])
            }
        }
    }
}

/// Receiver of the results of [`pairs_batched`]: `emit(index in pairs, pair,
/// result)`, in pair order. Closures are receivers; the hot path uses
/// [`Accumulate`], whose method is forced inline (a closure called from the
/// batch loop was not inlined, a call per pair).
trait Emit {
    fn emit(&mut self, idx: usize, pair: &Pair, out: Out);
}

impl<F: FnMut(usize, &Pair, Out)> Emit for F {
    #[inline(always)]
    fn emit(&mut self, idx: usize, pair: &Pair, out: Out) {
        self(idx, pair, out)
    }
}

/// The serial accumulation of forces and torques ([`add_ij`]), with the
/// virial sum `YY` (only the Lees–Edwards servo reads it: a load and a
/// dependent add per pair saved elsewhere).
struct Accumulate<'a, const YY: bool> {
    force: &'a mut [V3],
    torque: &'a mut [V3],
    stats: &'a mut PairStats,
}

impl<const YY: bool> Emit for Accumulate<'_, YY> {
    #[inline(always)]
    fn emit(&mut self, idx: usize, pair: &Pair, out: Out) {
        // Lanes are read in place: the kernel summed the total force in the
        // order of `PairForces::total`.
        EmitIj::emit(self, idx, pair.i, pair.j, out)
    }
}

/// The laws on a run of consecutive pairs through the batched kernel
/// ([`batch`]); `emit(index in pairs, pair, result)` is called for every pair
/// within the cutoff, in pair order. Same bits as [`one_pair`] on each pair.
#[allow(clippy::too_many_arguments)]
fn pairs_batched(
    v: View,
    cell: &Cell,
    pairs: &mut [Pair],
    law: &LawParams,
    sc: &StepConsts,
    cutoff: f64,
    b: &mut Batch,
    mut emit: impl Emit,
) {
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn flush(
        v: View,
        cell: &Cell,
        pairs: &mut [Pair],
        law: &LawParams,
        sc: &StepConsts,
        cutoff: f64,
        b: &mut Batch,
        emit: &mut impl Emit,
    ) {
        batch::run(b, law, sc, cutoff);
        // New histories of the kernel's lanes (not of the lanes reset or
        // recomputed below).
        crate::scatter::histories(batch::Isa::chosen(), b, pairs);
        let mut scalar_out: PairOut;
        // In pair order (the summation order), each pair read from its lane.
        for rank in 0..b.len.min(batch::LANES) {
            let k = b.order[rank] as usize;
            let idx = b.pair[k] as usize;
            let pair = &mut pairs[idx];
            if !b.active[k] {
                reset(pair);
                continue;
            }
            let out = if b.scalar[k] {
                match one_pair(v, cell, pair, law, sc, cutoff) {
                    Some(r) => {
                        scalar_out = r;
                        Out::Scalar(&scalar_out)
                    }
                    None => continue,
                }
            } else {
                Out::Lane(b, k)
            };
            // One call site, so that `emit` is inlined here.
            emit.emit(idx, pair, out);
        }
        b.len = 0;
    }
    b.len = 0;
    b.held.len = 0;
    let isa = batch::Isa::chosen();
    let ctx = gather::Reach { pos: v.pos, radius: v.radius, cell, cutoff, split: gather::split_of(law.eps) };
    let mut far = gather::Far::default();
    let mut next = 0;
    while next < pairs.len() {
        // The reach test appends the near pairs to the batch.
        far.len = 0;
        gather::reach(isa, b, &mut far, pairs, &mut next, &ctx);
        for &idx in &far.idx[..far.len] {
            reset(&mut pairs[idx as usize]);
        }
        // A batch is run when it cannot take another eight pairs (its size
        // and the placement of the pairs in it do not change the bits: every
        // lane is computed alone, results are added in pair order).
        let n = b.len + b.held.len;
        if n + 8 > batch::LANES || (next == pairs.len() && n > 0) {
            gather::close(b);
            gather::fill(isa, b, 0, pairs, v.vel, v.spin);
            flush(v, cell, pairs, law, sc, cutoff, b, &mut emit);
        }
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

/// Receiver of the results of [`pairs_soa`]: `emit(rank in the chunk, i, j, result)`, in list order.
trait EmitIj {
    fn emit(&mut self, r: usize, i: u32, j: u32, out: Out);
}

impl<F: FnMut(usize, u32, u32, Out)> EmitIj for F {
    #[inline(always)]
    fn emit(&mut self, r: usize, i: u32, j: u32, out: Out) {
        self(r, i, j, out)
    }
}

impl<const YY: bool> EmitIj for Accumulate<'_, YY> {
    #[inline(always)]
    fn emit(&mut self, _r: usize, i: u32, j: u32, out: Out) {
        match out {
            Out::Lane(b, l) => add_ij::<YY>(
                self.force,
                self.torque,
                self.stats,
                i,
                j,
                lane3(&b.tot, l),
                lane3(&b.t1, l),
                lane3(&b.t2, l),
                b.gap[l],
                b.d[1][l],
            ),
            Out::Scalar((f, d, gap)) => {
                add_ij::<YY>(self.force, self.torque, self.stats, i, j, f.total(), f.t1, f.t2, *gap, d.y)
            }
        }
    }
}

/// The pair stage on one chunk of the struct-of-arrays form of the store
/// ([`crate::soa`]): lanes in list order, every listed pair a lane; `emit` is
/// called for every pair within the cutoff, in list order. Same bits as
/// [`pairs_batched`] on the records.
#[allow(clippy::too_many_arguments)]
fn pairs_soa(
    v: View,
    cell: &Cell,
    soa: &mut crate::soa::SoaChunk,
    law: &LawParams,
    sc: &StepConsts,
    cutoff: f64,
    b: &mut Batch,
    emit: &mut impl EmitIj,
) {
    let n = soa.n;
    let bodies = crate::soa::Bodies { pos: v.pos, radius: v.radius, vel: v.vel, spin: v.spin, cell };
    let mut start = 0;
    while start < n {
        let len = (n - start).min(batch::LANES);
        soa.fill(b, start, len, &bodies);
        if crate::soa::in_place() {
            batch::run_in(b, &soa.hist(start), law, sc, cutoff);
        } else {
            batch::run(b, law, sc, cutoff);
        }
        soa.write_back(b, start, len);
        // In list order (the summation order), each pair read from its lane.
        for r in start..start + len {
            let k = soa.slot_of[r] as usize;
            let l = k - start;
            if !b.active[l] {
                continue;
            }
            if b.scalar[l] {
                let mut p = soa.pair(k);
                let res = one_pair(v, cell, &mut p, law, sc, cutoff);
                soa.set(k, &p);
                if let Some(res) = res {
                    emit.emit(r, p.i, p.j, Out::Scalar(&res));
                }
            } else {
                emit.emit(r, b.body[0][l], b.body[1][l], Out::Lane(b, l));
            }
        }
        start += len;
    }
}

/// The threaded pair stage on the struct-of-arrays form: the chunks in
/// parallel into per-pair totals (list order), then [`sum_threaded`]; the
/// serial path's bits.
#[allow(clippy::too_many_arguments)]
fn pairs_soa_threaded(
    pool: &rayon::ThreadPool,
    view: View,
    cell: &Cell,
    soa: &mut crate::soa::SoaPairs,
    law: &LawParams,
    sc: &StepConsts,
    cutoff: f64,
    scratch: &mut PairScratch,
    force: &mut [V3],
    torque: &mut [V3],
    stats: &mut PairStats,
) {
    use crate::soa::CHUNK;
    let n = soa.n;
    if scratch.incid_pairs != Some(n) {
        let keys: Vec<(u32, u32)> = soa.keys().collect();
        scratch.build_incidence(&keys, force.len());
    }
    scratch.batches.resize_with(soa.chunks.len(), Batch::default);
    scratch.lite.resize(n, Lite::default());
    let (lite, batches) = (&mut scratch.lite, &mut scratch.batches);
    let (incid, start) = (&scratch.incid, &scratch.start);
    // One parallel region for both passes (the workers are woken once per step).
    pool.install(|| {
        let mins: Vec<(f64, usize)> = soa
            .chunks
            .par_iter_mut()
            .zip(lite.par_chunks_mut(CHUNK))
            .zip(batches.par_iter_mut())
            .enumerate()
            .map(|(c, ((chunk, ls), b))| {
                // No clearing pass over all pairs: every chunk marks its entries itself.
                for l in ls.iter_mut() {
                    l.active = false;
                }
                pairs_soa(view, cell, chunk, law, sc, cutoff, b, &mut |r: usize, _: u32, _: u32, out: Out| {
                    ls[r] = Lite::of(out)
                });
                first_min(ls, c * CHUNK)
            })
            .collect();
        let key = |idx: usize| {
            let c = &soa.chunks[idx / CHUNK];
            let k = c.slot_of[idx % CHUNK] as usize;
            (c.i[k], c.j[k])
        };
        sum_threaded(pool, lite, mins, key, incid, start, force, torque, stats);
    });
}

/// Stage 2: all pair forces. `sampling` gets the virial sums of this step;
/// `want_yy` asks for [`PairStats::virial_yy`].
///
/// The laws run through the batched kernel ([`batch`]) when it covers the
/// law parameters (implicit scheme, θ = 1), else pair by pair. With AVX-512
/// ([`crate::soa::on`]) it runs on the store's struct of arrays, else on its
/// records; with a thread pool, runs of pairs are computed in parallel into
/// `scratch` and then accumulated in pair order (sampling steps on the arrays
/// run serially), so the bits do not depend on the thread count or the path.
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
    scratch: &mut PairScratch,
    n_mobile: usize,
    want_yy: bool,
) -> PairStats {
    let Particles { pos, vel, spin, radius, force, torque, .. } = parts;
    // One length for all arrays, so that one bounds check covers them all.
    let nb = pos.len();
    let view = View { pos, vel: &vel[..nb], spin: &spin[..nb], radius: &radius[..nb] };
    for f in force.iter_mut() {
        *f = V3::zeros();
    }
    for t in torque.iter_mut() {
        *t = V3::zeros();
    }
    let mut stats = PairStats { min_gap: f64::INFINITY, min_pair: (0, 0), non_finite: false, virial_yy: 0.0 };
    let sc = StepConsts::new(law, dt);
    let batched = batch::supported(law);
    let sampling_step = sampling.is_some();
    let mut apply = |i: u32, j: u32, out: Out| {
        let (f, d, gap) = out.to_pair_out();
        add_ij::<true>(force, torque, &mut stats, i, j, f.total(), f.t1, f.t2, gap, d.y);
        if let Some((slab, acc)) = sampling.as_mut() {
            let yi = view.pos[i as usize].y;
            let w = slab.fraction(yi, yi + d.y);
            if w > 0.0 {
                acc.add([&f.f_cn, &f.f_ct, &f.f_ln, &f.f_ls], &d, w);
            }
            if f.in_contact {
                acc.contacts += 1;
            }
        }
    };
    if batched && crate::soa::on() {
        let soa = store.arrays(gather::CONTACT_SPLIT * law.eps);
        match pool {
            // Sampling steps (one in `sample_every`) run serially.
            Some(pool) if !sampling_step => {
                pairs_soa_threaded(pool, view, cell, soa, law, &sc, cutoff, scratch, force, torque, &mut stats)
            }
            _ if sampling_step => {
                let mut emit = |_: usize, i: u32, j: u32, out: Out| apply(i, j, out);
                for chunk in soa.chunks.iter_mut() {
                    pairs_soa(view, cell, chunk, law, &sc, cutoff, &mut scratch.batch, &mut emit);
                }
            }
            _ if want_yy => {
                let mut acc = Accumulate::<true> { force: &mut *force, torque: &mut *torque, stats: &mut stats };
                for chunk in soa.chunks.iter_mut() {
                    pairs_soa(view, cell, chunk, law, &sc, cutoff, &mut scratch.batch, &mut acc);
                }
            }
            _ => {
                let mut acc = Accumulate::<false> { force: &mut *force, torque: &mut *torque, stats: &mut stats };
                for chunk in soa.chunks.iter_mut() {
                    pairs_soa(view, cell, chunk, law, &sc, cutoff, &mut scratch.batch, &mut acc);
                }
            }
        }
        return finish(force, torque, stats, n_mobile, want_yy);
    }
    let pairs = store.records();
    match pool {
        None if batched && !sampling_step => {
            let acc = Accumulate::<true> { force, torque, stats: &mut stats };
            pairs_batched(view, cell, pairs, law, &sc, cutoff, &mut scratch.batch, acc);
        }
        None if batched => {
            pairs_batched(view, cell, pairs, law, &sc, cutoff, &mut scratch.batch, |_, pair: &Pair, r: Out| {
                apply(pair.i, pair.j, r)
            });
        }
        None => {
            for pair in pairs.iter_mut() {
                if let Some(r) = one_pair(view, cell, pair, law, &sc, cutoff) {
                    apply(pair.i, pair.j, Out::Scalar(&r));
                }
            }
        }
        Some(pool) if sampling_step => {
            // Sampling steps (one in `sample_every`): results in pair order
            // for the virial, then the serial accumulation.
            use crate::soa::CHUNK;
            let out = &mut scratch.out;
            out.clear();
            out.resize(pairs.len(), None);
            pool.install(|| {
                pairs.par_chunks_mut(CHUNK).zip(out.par_chunks_mut(CHUNK)).for_each_init(
                    || Box::new(Batch::default()),
                    |b, (ps, os)| {
                        if batched {
                            pairs_batched(view, cell, ps, law, &sc, cutoff, b, |idx, _: &Pair, r: Out| {
                                os[idx] = Some(r.to_pair_out())
                            });
                        } else {
                            for (pair, o) in ps.iter_mut().zip(os.iter_mut()) {
                                *o = one_pair(view, cell, pair, law, &sc, cutoff);
                            }
                        }
                    },
                );
            });
            for (pair, r) in pairs.iter().zip(out.iter()) {
                if let Some(r) = r {
                    apply(pair.i, pair.j, Out::Scalar(r));
                }
            }
        }
        Some(pool) => {
            // Other steps: pair totals in parallel, then each body sums its
            // pairs in pair order (the incidence lists), in parallel over
            // bodies: the serial path's order of additions, hence its bits.
            use crate::soa::CHUNK;
            if scratch.incid_pairs != Some(pairs.len()) {
                let keys: Vec<(u32, u32)> = pairs.iter().map(|p| (p.i, p.j)).collect();
                scratch.build_incidence(&keys, force.len());
            }
            scratch.batches.resize_with(pairs.len().div_ceil(CHUNK), Batch::default);
            let batches = &mut scratch.batches;
            let lite = &mut scratch.lite;
            // No clearing pass: every chunk marks its entries itself.
            lite.resize(pairs.len(), Lite::default());
            let (incid, start) = (&scratch.incid, &scratch.start);
            let mins = pool.install(|| {
                // Per chunk: the first pair with the smallest gap (as the serial scan finds it).
                let mins: Vec<(f64, usize)> = pairs
                    .par_chunks_mut(CHUNK)
                    .zip(lite.par_chunks_mut(CHUNK))
                    .zip(batches.par_iter_mut())
                    .enumerate()
                    .map(|(c, ((ps, ls), b))| {
                        for l in ls.iter_mut() {
                            l.active = false;
                        }
                        if batched {
                            pairs_batched(view, cell, ps, law, &sc, cutoff, b, |idx, _: &Pair, out: Out| {
                                ls[idx] = Lite::of(out)
                            });
                        } else {
                            for (pair, l) in ps.iter_mut().zip(ls.iter_mut()) {
                                if let Some(r) = one_pair(view, cell, pair, law, &sc, cutoff) {
                                    *l = Lite::of(Out::Scalar(&r));
                                }
                            }
                        }
                        first_min(ls, c * CHUNK)
                    })
                    .collect();
                mins
            });
            let key = |idx: usize| (pairs[idx].i, pairs[idx].j);
            sum_threaded(pool, &scratch.lite, mins, key, incid, start, force, torque, &mut stats);
        }
    }
    finish(force, torque, stats, n_mobile, want_yy)
}

/// The first pair of `ls` (indices from `base`) with the smallest gap among
/// the active ones, as the serial scan finds it; (+∞, base) if none.
fn first_min(ls: &[Lite], base: usize) -> (f64, usize) {
    let mut m = (f64::INFINITY, base);
    for (o, l) in ls.iter().enumerate() {
        if l.active && l.gap < m.0 {
            m = (l.gap, base + o);
        }
    }
    m
}

/// The end of the threaded path, from the per-pair totals `lite` (in list
/// order) and the per-chunk minima: the smallest gap and its pair (`key`
/// gives the bodies of a list index), the virial sum in list order, then each
/// body sums its pairs in list order (the incidence lists), in parallel over
/// bodies: the serial path's order of additions, hence its bits.
#[allow(clippy::too_many_arguments)]
fn sum_threaded(
    pool: &rayon::ThreadPool,
    lite: &[Lite],
    mins: Vec<(f64, usize)>,
    key: impl Fn(usize) -> (u32, u32),
    incid: &[u32],
    start: &[u32],
    force: &mut [V3],
    torque: &mut [V3],
    stats: &mut PairStats,
) {
    const BODY_CHUNK: usize = 256;
    for (gap, idx) in mins {
        if gap < stats.min_gap {
            stats.min_gap = gap;
            stats.min_pair = key(idx);
        }
    }
    // In pair order, as the serial path adds it.
    for l in lite.iter().filter(|l| l.active) {
        stats.virial_yy += l.tot.y * l.dy;
    }
    // (Inline when already on one of the pool's threads.)
    pool.install(|| {
        force.par_chunks_mut(BODY_CHUNK).zip(torque.par_chunks_mut(BODY_CHUNK)).enumerate().for_each(
            |(c, (fs, ts))| {
                for (o, (f, t)) in fs.iter_mut().zip(ts.iter_mut()).enumerate() {
                    let body = c * BODY_CHUNK + o;
                    for &e in &incid[start[body] as usize..start[body + 1] as usize] {
                        let l = &lite[(e >> 1) as usize];
                        if !l.active {
                            continue;
                        }
                        if e & 1 == 0 {
                            *f += l.tot;
                            *t += l.t1;
                        } else {
                            *f -= l.tot;
                            *t += l.t2;
                        }
                    }
                }
            },
        );
    });
}

/// The end of stage 2: flags a force or torque on a mobile sphere that is not
/// finite; the virial sum is 0 unless asked for (`want_yy`), whatever the path.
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

//! The batched execution of the pair stage: for a batch of at most
//! [`LANES`] slots of a [`SoaChunk`], `V::W` lanes at a time, the body data
//! are gathered (positions, minimum image and Lees–Edwards shift, radii,
//! velocities and spins), the laws run ([`crate::laws::pair_law`], the one
//! copy of every law), the new histories are written back into the arrays
//! (pairs beyond the cutoff reset) and the results go to a [`Batch`], which
//! the caller reads in list order.
//!
//! `V` is `f64` (the portable path), [`F4`](crate::real::avx2::F4) (AVX2 +
//! FMA) or [`F8`](crate::real::avx512::F8) (AVX-512), chosen by the caller's
//! [`Isa`]; each vector entry is compiled with its target features and
//! entered only on a CPU that has them. Every lane is computed alone with
//! the same operations, so every instance gives the same bits
//! (`tests::every_instruction_set_gives_the_portable_bits`).

use super::store::SoaChunk;
pub(crate) use super::store::LANES;
use crate::laws::{self, LawIn, LawParams, PairShape, StepConsts};
use crate::real::{sub, Isa, Real, R3};
use crate::state::{separation, Cell, V3};

type Lanes = [f64; LANES];
type Lanes3 = [[f64; LANES]; 3];

/// Results of one batch, lane l = slot `start + l` of the chunk (plain data,
/// reused between batches). Only `active` is defined for a lane beyond the cutoff.
#[derive(Clone)]
pub(crate) struct Batch {
    /// Within the force cutoff (g ≤ cutoff).
    pub active: [bool; LANES],
    /// Geometric gap (a).
    pub gap: Lanes,
    /// Separation x₂ − x₁ (a), periodic image included.
    pub d: Lanes3,
    /// Total force on 1, torques on 1 and 2.
    pub tot: Lanes3,
    pub t1: Lanes3,
    pub t2: Lanes3,
    /// With `full` only (sampling steps): the unit normal, the normal parts
    /// of the force on 1 along it (contact −F_C, lubrication −F_L), the
    /// tangential parts on 1 and the asperity-contact flag.
    pub n: Lanes3,
    pub f_cn: Lanes,
    pub f_ln: Lanes,
    pub f_ct: Lanes3,
    pub f_ls: Lanes3,
    pub contact: [bool; LANES],
}

impl Default for Batch {
    fn default() -> Self {
        let z = [0.0; LANES];
        let z3 = [z; 3];
        Batch {
            active: [false; LANES],
            gap: z,
            d: z3,
            tot: z3,
            t1: z3,
            t2: z3,
            n: z3,
            f_cn: z,
            f_ln: z,
            f_ct: z3,
            f_ls: z3,
            contact: [false; LANES],
        }
    }
}

/// The lane of a [`Batch`] as a vector.
#[inline(always)]
pub(crate) fn lane3(v: &Lanes3, l: usize) -> V3 {
    V3::new(v[0][l], v[1][l], v[2][l])
}

/// What the batch reads of the bodies and the cell.
#[derive(Clone, Copy)]
pub(crate) struct Bodies<'a> {
    pub pos: &'a [V3],
    pub radius: &'a [f64],
    pub vel: &'a [V3],
    pub spin: &'a [V3],
    pub cell: &'a Cell,
}

/// The laws and the cutoff of one step.
#[derive(Clone, Copy)]
pub(crate) struct StepLaws<'a> {
    pub law: &'a LawParams,
    pub consts: &'a StepConsts,
    /// Lubrication cutoff on the surface gap (a).
    pub cutoff: f64,
}

/// Slots `start .. start + len` of `chunk` (a whole number of lanes of every
/// width: `len` is rounded up within the chunk's padding) into `out`, with
/// the instruction set `isa` (the widest available one if the CPU lacks it).
/// `full` also writes the sampling outputs.
pub(crate) fn run(
    isa: Isa,
    chunk: &mut SoaChunk,
    start: usize,
    len: usize,
    bodies: &Bodies,
    laws: &StepLaws,
    out: &mut Batch,
    full: bool,
) {
    let len = len.div_ceil(8) * 8;
    assert!(len <= LANES && start + len <= chunk.i.len(), "a batch within the chunk's padded arrays");
    let nb = bodies.pos.len();
    assert!(bodies.radius.len() >= nb && bodies.vel.len() >= nb && bodies.spin.len() >= nb);
    match isa.or_widest() {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: the CPU has the features the function is compiled for (`or_widest`).
        Isa::Avx512 => unsafe { run_avx512(chunk, start, len, bodies, laws, out, full) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as above.
        Isa::Avx2 => unsafe { run_avx2(chunk, start, len, bodies, laws, out, full) },
        _ => groups::<f64>(chunk, start, len, bodies, laws, out, full),
    }
}

/// The pair stage on one chunk of the arrays: batch by batch, then
/// `emit(rank in the chunk, i, j, batch, lane)` for every pair within the
/// cutoff, in list order.
#[allow(clippy::too_many_arguments)]
pub(crate) fn run_chunk(
    isa: Isa,
    chunk: &mut SoaChunk,
    bodies: &Bodies,
    laws: &StepLaws,
    b: &mut Batch,
    full: bool,
    mut emit: impl FnMut(usize, u32, u32, &Batch, usize),
) {
    let n = chunk.n;
    let mut start = 0;
    while start < n {
        let len = (n - start).min(LANES);
        run(isa, chunk, start, len, bodies, laws, b, full);
        for r in start..start + len {
            let k = chunk.slot_of[r] as usize;
            let l = k - start;
            if b.active[l] {
                emit(r, chunk.i[k], chunk.j[k], b, l);
            }
        }
        start += len;
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq,avx512vl,avx2,fma")]
unsafe fn run_avx512(c: &mut SoaChunk, s: usize, len: usize, b: &Bodies, l: &StepLaws, o: &mut Batch, full: bool) {
    groups::<crate::real::avx512::F8>(c, s, len, b, l, o, full)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn run_avx2(c: &mut SoaChunk, s: usize, len: usize, b: &Bodies, l: &StepLaws, o: &mut Batch, full: bool) {
    groups::<crate::real::avx2::F4>(c, s, len, b, l, o, full)
}

#[inline(always)]
fn groups<V: Real>(c: &mut SoaChunk, start: usize, len: usize, b: &Bodies, l: &StepLaws, o: &mut Batch, full: bool) {
    let mut lane = 0;
    while lane < len {
        group::<V>(c, start + lane, lane, b, l, o, full);
        lane += V::W;
    }
}

/// Component `comp` of the vectors `v[ix[m]]`, lane m.
#[inline(always)]
fn gather<V: Real>(v: &[V3], ix: &[u32], comp: usize) -> V {
    V::from_fn(
        #[inline(always)]
        |m| v[ix[m] as usize][comp],
    )
}

/// The vectors `v[ix[m]]`, lane m.
#[inline(always)]
fn gather3<V: Real>(v: &[V3], ix: &[u32]) -> R3<V> {
    [gather(v, ix, 0), gather(v, ix, 1), gather(v, ix, 2)]
}

/// `v` where `active`, else 0, into `dst[k..]` (the new history of slots k..).
#[inline(always)]
fn keep<V: Real>(dst: &mut [f64], k: usize, active: V::M, v: V) {
    V::sel(active, v, V::splat(0.0)).store(&mut dst[k..]);
}

#[inline(always)]
fn load3<V: Real>(v: &[Vec<f64>; 3], k: usize) -> R3<V> {
    [V::load(&v[0][k..]), V::load(&v[1][k..]), V::load(&v[2][k..])]
}

#[inline(always)]
fn put3<V: Real>(dst: &mut Lanes3, lane: usize, v: R3<V>) {
    for a in 0..3 {
        v[a].store(&mut dst[a][lane..]);
    }
}

/// Slots `k .. k + V::W` into lanes `lane ..` of `o`.
#[inline(always)]
fn group<V: Real>(ch: &mut SoaChunk, k: usize, lane: usize, b: &Bodies, sl: &StepLaws, o: &mut Batch, full: bool) {
    let c = V::splat;
    let zero = c(0.0);
    let w = V::W;
    let (ii, jj) = (&ch.i[k..k + w], &ch.j[k..k + w]);
    let xi = gather3::<V>(b.pos, ii);
    let xj = gather3::<V>(b.pos, jj);
    let (d, shift) = separation(b.cell, xi, xj);
    let dist = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();

    // Radii: gathered once per set of arrays (radii are positive), then loaded.
    let (mut r1, mut r2) = (V::load(&ch.r1[k..]), V::load(&ch.r2[k..]));
    if V::any(r1.eq(zero)) {
        r1 = V::from_fn(
            #[inline(always)]
            |m| b.radius[ii[m] as usize],
        );
        r2 = V::from_fn(
            #[inline(always)]
            |m| b.radius[jj[m] as usize],
        );
        r1.store(&mut ch.r1[k..]);
        r2.store(&mut ch.r2[k..]);
    }
    let gap = dist - r1 - r2;
    let active = V::not(gap.gt(c(sl.cutoff)));
    V::store_mask(active, &mut o.active[lane..]);

    // The new histories: those of the laws within the cutoff, reset beyond
    // it (a reset history is `PairHistory::new()`: zeros, fresh).
    if !V::any(active) {
        keep::<V>(&mut ch.u, k, active, zero);
        keep::<V>(&mut ch.udot, k, active, zero);
        for a in 0..3 {
            keep::<V>(&mut ch.fs[a], k, active, zero);
            keep::<V>(&mut ch.np[a], k, active, zero);
        }
        V::store_mask(V::not(active), &mut ch.fresh[k..]);
        return;
    }

    // Constants of pairs that have none yet.
    if V::any(V::load(&ch.a[k..]).eq(zero)) {
        for m in 0..w {
            let q = k + m;
            if ch.a[q] == 0.0 {
                let s = PairShape::new(ch.r1[q], ch.r2[q]);
                (ch.a[q], ch.inv_a[q], ch.ln_a[q], ch.trr[q]) = (s.a, s.inv_a, s.ln_a, s.two_r_red);
            }
        }
    }

    // Kinematics: v₂ − v₁ with j's image velocity where it is shifted.
    let mut vj = gather3::<V>(b.vel, jj);
    vj[0] = V::sel(shift.ne(zero), vj[0] + shift, vj[0]);
    let vi = gather3::<V>(b.vel, ii);
    let w1 = gather3::<V>(b.spin, ii);
    let w2 = gather3::<V>(b.spin, jj);

    let n = laws::unit_normal_of(d, dist);
    let x = LawIn {
        n,
        gap,
        r1,
        r2,
        dv: sub(vj, vi),
        w1,
        w2,
        a: V::load(&ch.a[k..]),
        inv_a: V::load(&ch.inv_a[k..]),
        ln_a: V::load(&ch.ln_a[k..]),
        two_r_red: V::load(&ch.trr[k..]),
        u: V::load(&ch.u[k..]),
        udot: V::load(&ch.udot[k..]),
        fs: load3(&ch.fs, k),
        n_prev: load3(&ch.np, k),
        fresh: V::load_mask(&ch.fresh[k..]),
    };
    let r = laws::pair_law(&x, sl.law, sl.consts);

    keep::<V>(&mut ch.u, k, active, r.u);
    keep::<V>(&mut ch.udot, k, active, r.udot);
    for a in 0..3 {
        keep::<V>(&mut ch.fs[a], k, active, r.f_ct[a]);
        keep::<V>(&mut ch.np[a], k, active, n[a]);
    }
    V::store_mask(V::not(active), &mut ch.fresh[k..]);

    gap.store(&mut o.gap[lane..]);
    put3(&mut o.d, lane, d);
    put3(&mut o.tot, lane, r.tot);
    put3(&mut o.t1, lane, r.t1);
    put3(&mut o.t2, lane, r.t2);
    if full {
        put3(&mut o.n, lane, n);
        r.f_cn.store(&mut o.f_cn[lane..]);
        r.f_ln.store(&mut o.f_ln[lane..]);
        put3(&mut o.f_ct, lane, r.f_ct);
        put3(&mut o.f_ls, lane, r.f_ls);
        V::store_mask(r.contact, &mut o.contact[lane..]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::laws::{interact_with, LawParams, NormalScheme, PairGeom, PairHistory, PairKin};
    use crate::pairs::store::{Pair, SoaChunk};
    use crate::rng::Rng;
    use crate::state::LeShift;

    fn v3(rng: &mut Rng, s: f64) -> V3 {
        V3::new(rng.uniform() - 0.5, rng.uniform() - 0.5, rng.uniform() - 0.5) * (2.0 * s)
    }

    /// Bodies in pairs (2k, 2k + 1) at chosen gaps over every branch of the
    /// laws (fresh and old pairs, in and out of asperity contact, films
    /// crossing ε, Coulomb-capped springs, large twists, gaps beyond the
    /// torque range and beyond the cutoff), some across the Lees–Edwards
    /// boundary; every round of 128 pairs once with groups of eight of one
    /// kind, once mixed.
    fn case(rng: &mut Rng, round: usize) -> (Cell, Vec<V3>, Vec<V3>, Vec<V3>, Vec<f64>, Vec<Pair>) {
        let mut cell = Cell::lees_edwards(12.0, 9.0, 11.0);
        cell.shift = LeShift { offset: 3.7, velocity: 9.0, travelled: 0.0 };
        let (mut pos, mut vel, mut spin, mut radius, mut pairs) = (vec![], vec![], vec![], vec![], vec![]);
        for k in 0..LANES {
            let (r1, r2) = (0.9 + 0.2 * rng.uniform(), 0.9 + 0.2 * rng.uniform());
            let kind = if round % 2 == 1 { (k / 8) % 5 } else { k % 5 };
            let g = match kind {
                0 => -0.05 + 0.1 * rng.uniform(),
                1 => 0.03 * rng.uniform(),
                2 => 1.2 * rng.uniform(),
                3 => 0.0195 + 0.001 * rng.uniform(),
                _ => 0.01 * rng.uniform(),
            };
            let n = v3(rng, 1.0).normalize();
            let mut xi = V3::new(12.0 * rng.uniform(), 9.0 * rng.uniform(), 11.0 * rng.uniform());
            if k % 3 == 0 {
                xi.y = 0.3 * rng.uniform(); // near the boundary: j's image across it
            }
            let mut xj = xi + n * (r1 + r2 + g);
            let (vi, mut vj) = (v3(rng, 1.0), v3(rng, 1.0));
            cell.wrap_y(&mut xj, &mut vj);
            cell.wrap(&mut xj);
            cell.wrap(&mut xi);
            let mut wi = v3(rng, 0.5);
            let mut wj = v3(rng, 0.5);
            if kind == 4 {
                // Spin about the normal: a twist per step beyond the Taylor terms.
                wi = n * 3.0;
                wj = n * 2.0;
            }
            let mut h = PairHistory::new();
            if round % 5 != 0 {
                h.initialised = true;
                h.u = (g + 0.02 * (rng.uniform() - 0.3)).max(1e-4);
                h.udot = rng.uniform() - 0.5;
                h.n_prev = (n + v3(rng, 0.05)).normalize();
                let f = v3(rng, 5.0);
                h.fs_contact = f - h.n_prev * h.n_prev.dot(&f);
            }
            let b = pos.len() as u32;
            pos.extend([xi, xj]);
            vel.extend([vi, vj]);
            spin.extend([wi, wj]);
            radius.extend([r1, r2]);
            pairs.push(Pair { i: b, j: b + 1, hist: h, shape: PairShape::UNSET });
        }
        (cell, pos, vel, spin, radius, pairs)
    }

    fn law(theta: f64, normal: NormalScheme) -> LawParams {
        LawParams { theta, normal, ..crate::laws::tests::params(1e4) }
    }

    /// Every instruction set of this CPU gives the portable path's bits
    /// (outputs and new histories), and the portable path gives the bits of
    /// the scalar API [`interact_with`] on the geometry of [`Cell::delta_shift`].
    /// A set the CPU lacks is named on stderr, past the harness's capture.
    #[test]
    fn every_instruction_set_gives_the_portable_bits() {
        use std::io::Write;
        for isa in Isa::ALL {
            if !isa.is_available() {
                // Straight to stderr: the harness captures print!/eprintln! of a passing test.
                let _ = writeln!(
                    std::io::stderr().lock(),
                    "SKIPPED: instruction set {} is not available on this CPU; its lanes were not checked",
                    isa.name()
                );
            }
        }
        let dt = 1e-3;
        let cutoff = 1.0;
        let mut rng = Rng::new(11);
        let mut checked = [0usize; 6];
        for (p, rounds) in [
            (law(1.0, NormalScheme::Implicit), 100),
            (law(0.6, NormalScheme::Implicit), 30),
            (law(1.0, NormalScheme::Explicit), 10),
        ] {
            let sc = StepConsts::new(&p, dt);
            let laws = StepLaws { law: &p, consts: &sc, cutoff };
            for round in 0..rounds {
                let (cell, pos, vel, spin, radius, pairs) = case(&mut rng, round);
                let bodies = Bodies { pos: &pos, radius: &radius, vel: &vel, spin: &spin, cell: &cell };
                let fresh = SoaChunk::from_pairs(&pairs, 0.03);
                let mut reference = SoaChunk::from_pairs(&pairs, 0.03);
                let mut want = Batch::default();
                run(Isa::Portable, &mut reference, 0, LANES, &bodies, &laws, &mut want, true);
                for &isa in Isa::available() {
                    let mut chunk = SoaChunk::from_pairs(&pairs, 0.03);
                    let mut got = Batch::default();
                    run(isa, &mut chunk, 0, LANES, &bodies, &laws, &mut got, true);
                    let mut a = vec![Pair { i: 0, j: 0, hist: PairHistory::new(), shape: PairShape::UNSET }; LANES];
                    let mut b = a.clone();
                    chunk.sync_back(&mut a);
                    reference.sync_back(&mut b);
                    assert!(a == b, "{isa:?}: the new histories differ");
                    for l in 0..LANES {
                        assert_eq!(got.active[l], want.active[l]);
                        if !got.active[l] {
                            continue;
                        }
                        let bits = |v: &Lanes3| [v[0][l], v[1][l], v[2][l]].map(f64::to_bits);
                        for (x, y) in
                            [(&got.tot, &want.tot), (&got.t1, &want.t1), (&got.t2, &want.t2)].into_iter().chain([
                                (&got.d, &want.d),
                                (&got.n, &want.n),
                                (&got.f_ct, &want.f_ct),
                                (&got.f_ls, &want.f_ls),
                            ])
                        {
                            assert_eq!(bits(x), bits(y), "{isa:?}, lane {l}");
                        }
                        for (x, y) in [(&got.gap, &want.gap), (&got.f_cn, &want.f_cn), (&got.f_ln, &want.f_ln)] {
                            assert_eq!(x[l].to_bits(), y[l].to_bits(), "{isa:?}, lane {l}");
                        }
                        assert_eq!(got.contact[l], want.contact[l]);
                    }
                }
                // The portable lanes against the scalar API, pair by pair (in list order).
                for (r, pair) in pairs.iter().enumerate() {
                    let l = fresh.slot_of[r] as usize;
                    let (i, j) = (pair.i as usize, pair.j as usize);
                    let (d, shift) = cell.delta_shift(&pos[i], &pos[j]);
                    let dist = d.norm_squared().sqrt();
                    let gap = dist - radius[i] - radius[j];
                    assert_eq!(want.active[l], gap <= cutoff, "pair {r}");
                    if !want.active[l] {
                        continue;
                    }
                    let geom = PairGeom { n: crate::laws::unit_normal(d, dist), gap, r1: radius[i], r2: radius[j] };
                    let mut kin = PairKin { v1: vel[i], v2: vel[j], w1: spin[i], w2: spin[j] };
                    if shift != 0.0 {
                        kin.v2.x += shift;
                    }
                    let mut h = pair.hist.clone();
                    let f = interact_with(&geom, &kin, &mut h, &p, &sc, &PairShape::new(radius[i], radius[j]));
                    let bits = |v: V3| [v.x, v.y, v.z].map(f64::to_bits);
                    assert_eq!(bits(lane3(&want.tot, l)), bits(f.total()), "total, pair {r}");
                    assert_eq!(bits(lane3(&want.t1, l)), bits(f.t1), "t1, pair {r}");
                    assert_eq!(bits(lane3(&want.t2, l)), bits(f.t2), "t2, pair {r}");
                    assert_eq!(bits(lane3(&want.f_ct, l)), bits(f.f_ct), "f_ct, pair {r}");
                    assert_eq!(bits(lane3(&want.f_ls, l)), bits(f.f_ls), "f_ls, pair {r}");
                    assert_eq!(want.contact[l], f.in_contact);
                    assert!(reference.pair(l).hist == h, "history, pair {r}");
                    checked[0] += 1;
                    checked[1] += f.in_contact as usize;
                    checked[2] += (f.in_contact && f.f_ct.norm() >= 0.999_999 * p.mu_m * -want.f_cn[l]) as usize;
                    checked[3] += !pair.hist.initialised as usize;
                    checked[4] += (shift != 0.0) as usize;
                    let twist = 0.5 * dt * geom.n.dot(&(kin.w1 + kin.w2));
                    checked[5] += (f.in_contact && pair.hist.initialised && twist.abs() >= 1e-3) as usize;
                }
            }
        }
        // Every branch was exercised.
        assert!(checked.iter().all(|&c| c > 50), "{checked:?}");
    }
}

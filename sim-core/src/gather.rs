//! The gather of the pair stage: the inputs of the batched kernel's lanes
//! from the pair list and the body arrays, in two steps.
//!
//! 1. [`reach`]: which listed pairs are within cutoff + r₁ + r₂ this step,
//!    with their separation, compacted into the lanes of a [`Batch`]; then
//!    [`close`];
//! 2. [`fill`]: the rest of those lanes' inputs (relative velocity, spins,
//!    history, pair constants).
//!
//! Placement: the near pairs predicted in asperity contact (gap below
//! [`CONTACT_SPLIT`] ε) take the first lanes, the others the last ones, each
//! part in pair order, and [`Batch::order`] maps pair order to lanes. The
//! kernel skips, per group of eight lanes, the pieces no lane needs (the
//! tangential spring, the contact status's second film root), which a mixed
//! group cannot; the pair stage reads the results back through `order`, so
//! the forces are still added in pair order and the bits do not change.
//!
//! For a listed pair (i, j) with positions x, radii r:
//!
//! d = x_j − x_i (minimum image, Lees–Edwards shift included, [`Cell::delta_shift`]),
//! near ⇔ ¬(|d|² > ((cutoff + r₁ + r₂)(1 + 10⁻¹²))²)   (units of a; NaN counts as near).
//!
//! Two implementations with the same bits: [`reach_scalar`] (any CPU) and,
//! with AVX-512, eight pairs at a time with gathers for the body data and
//! register compresses for the compaction (`reach_avx512`). The test was a
//! quarter of the pair stage in the scalar loop (profile at N = 5000: ~25
//! cycles per listed pair, a data-dependent branch that resolves late, after
//! two dependent position loads); the vector form has no branch on the outcome.
//! Checked lane for lane against the scalar form by `tests::vector_reach_matches_the_scalar_reach`.
//!
//! [`fill`] likewise has a scalar and an AVX-512 form; the vector form
//! gathers eight lanes' values and stores each input array once per eight
//! lanes (the scalar form stores ~25 values per lane into as many cache
//! lines, one line per store). Checked by `tests::vector_fill_matches_the_scalar_fill`.

use crate::laws::batch::{Batch, Isa, LANES};
use crate::laws::{PairHistory, PairShape};
use crate::state::{Cell, Pair, V3};
use std::sync::atomic::{AtomicBool, Ordering};

/// Whether [`reach`] and [`fill`] use their AVX-512 forms where the CPU has
/// them (default). Switched off only by benchmarks, to time the scalar forms
/// in the same run (`sweep bench --ab-gather`); the results are the same.
static VECTOR: AtomicBool = AtomicBool::new(true);

/// Benchmarks: use the vector forms of the gather (`true`, the default) or
/// the scalar ones (same bits).
pub fn set_vector_gather(on: bool) {
    VECTOR.store(on, Ordering::Relaxed);
}

/// Far pairs seen by one call of [`reach`] (indices in the pair slice); the
/// caller resets their histories.
pub struct Far {
    /// Number of entries in use.
    pub len: usize,
    /// Pair indices, in pair order.
    pub idx: [u32; FAR_CAP],
}

/// Capacity of [`Far`].
pub const FAR_CAP: usize = 256;

impl Default for Far {
    fn default() -> Self {
        Far { len: 0, idx: [0; FAR_CAP] }
    }
}

/// What the reach test reads: bodies, cell, cutoff and the contact split.
#[derive(Clone, Copy)]
pub struct Reach<'a> {
    /// Body positions (a).
    pub pos: &'a [V3],
    /// Body radii (a); at least as long as `pos`.
    pub radius: &'a [f64],
    /// The cell (minimum image, Lees–Edwards shift).
    pub cell: &'a Cell,
    /// Lubrication cutoff on the surface gap (a).
    pub cutoff: f64,
    /// A near pair whose geometric gap is below this (a) is predicted in
    /// asperity contact and placed among the first lanes ([`split_of`]).
    pub split: f64,
}

/// The contact split of [`Reach`] for roughness `eps`: [`CONTACT_SPLIT`] ε
/// (+∞, every lane in pair order, when switched off by [`set_contact_split`]).
pub fn split_of(eps: f64) -> f64 {
    if SPLIT.load(Ordering::Relaxed) {
        CONTACT_SPLIT * eps
    } else {
        f64::INFINITY
    }
}

/// Whether [`split_of`] places the predicted contacts first (default).
static SPLIT: AtomicBool = AtomicBool::new(true);

/// Benchmarks: place the lanes by predicted contact (`true`, the default) or
/// in pair order (`false`, as before the split; same bits).
pub fn set_contact_split(on: bool) {
    SPLIT.store(on, Ordering::Relaxed);
}

/// Pairs with a geometric gap below `CONTACT_SPLIT` ε are placed among the
/// "contact" lanes. The prediction only decides where a lane sits, never its
/// result: asperity contact is h < ε on the film gap h at the end of the step,
/// which differs from the gap g by the elastic deflection (~1e-4 a) and the
/// approach in one step (~γ̇ a dt), so a margin of ε/2 catches nearly all.
pub const CONTACT_SPLIT: f64 = 1.5;

/// Marks an entry of [`Batch::order`] that points into [`Batch::held`] until
/// [`close`] (lanes are < 128, so a lane or a held index fits the other 7 bits).
const HELD: u8 = 128;

/// Runs the reach test on `pairs[*next..]`, in order. Near pairs get the next
/// lanes: those predicted in contact (`|d| < r₁ + r₂ + split`) the lanes of
/// `b` from `b.len`, the others the lanes of `b.held` (outputs `pair`, `d`,
/// `dist2`, `r1`, `r2`, `shift`); `b.order` records each near pair's lane in
/// pair order (a held lane marked); far pairs go to `far`. Stops at the end of
/// `pairs`, or when fewer than eight lanes of `b` (both parts) or slots of
/// `far` are free; `*next` is then the first pair not tested. [`close`] then
/// appends the held lanes.
///
/// # Panics
/// If a pair names a body beyond `pos` (or `radius` is shorter than `pos`).
#[inline]
pub fn reach(isa: Isa, b: &mut Batch, far: &mut Far, pairs: &[Pair], next: &mut usize, ctx: &Reach) {
    assert!(ctx.radius.len() >= ctx.pos.len() && b.len + b.held.len <= LANES);
    #[cfg(target_arch = "x86_64")]
    if isa == Isa::Avx512 && VECTOR.load(Ordering::Relaxed) && Isa::available().contains(&Isa::Avx512) {
        // SAFETY: the CPU has the features; indices are checked inside.
        unsafe { reach_avx512(b, far, pairs, next, ctx) };
    }
    let _ = isa;
    reach_scalar(b, far, pairs, next, ctx);
}

/// Closes a batch filled by [`reach`]: the held lanes go after the others, so
/// the kernel's groups of eight are homogeneous in predicted contact, and
/// `b.order[k]` becomes the lane of the k-th near pair in pair order.
pub fn close(b: &mut Batch) {
    let (na, nh) = (b.len, b.held.len);
    assert!(na + nh <= LANES);
    let h = &b.held;
    b.pair[na..na + nh].copy_from_slice(&h.pair[..nh]);
    for c in 0..3 {
        b.d[c][na..na + nh].copy_from_slice(&h.d[c][..nh]);
    }
    b.dist2[na..na + nh].copy_from_slice(&h.dist2[..nh]);
    b.r1[na..na + nh].copy_from_slice(&h.r1[..nh]);
    b.r2[na..na + nh].copy_from_slice(&h.r2[..nh]);
    b.shift[na..na + nh].copy_from_slice(&h.shift[..nh]);
    for o in &mut b.order[..na + nh] {
        *o = if *o >= HELD { *o - HELD + na as u8 } else { *o };
    }
    b.len = na + nh;
    b.held.len = 0;
    // The kernel computes |d| and the gap from the gather's |d|².
    b.pre_gap = false;
}

/// The reach test of one pair: (d, |d|², r₁, r₂, shift, near); shared with
/// the scalar pair path (`step::one_pair`). The margin 10⁻¹² keeps it
/// conservative under rounding; the exact test on the gap decides later.
#[inline(always)]
pub(crate) fn reach_one(
    pair: &Pair,
    pos: &[V3],
    radius: &[f64],
    cell: &Cell,
    cutoff: f64,
) -> (V3, f64, f64, f64, f64, bool) {
    let (i, j) = (pair.i as usize, pair.j as usize);
    // Two checks for the six loads (the arrays have one length).
    assert!(i < pos.len() && j < pos.len());
    let (r1, r2) = (radius[i], radius[j]);
    let (d, shift) = cell.delta_shift(&pos[i], &pos[j]);
    let dist2 = d.norm_squared();
    let reach = (cutoff + r1 + r2) * (1.0 + 1e-12);
    // NaN counts as near (the kernel then flags the lane).
    let far = dist2 > reach * reach;
    (d, dist2, r1, r2, shift, !far)
}

/// [`reach`] one pair at a time (any CPU; the tail of the vector form).
#[inline(always)]
pub fn reach_scalar(b: &mut Batch, far: &mut Far, pairs: &[Pair], next: &mut usize, ctx: &Reach) {
    while *next < pairs.len() && b.len + b.held.len + 8 <= LANES && far.len + 8 <= FAR_CAP {
        let idx = *next;
        *next += 1;
        let (d, dist2, r1, r2, shift, near) = reach_one(&pairs[idx], ctx.pos, ctx.radius, ctx.cell, ctx.cutoff);
        if !near {
            far.idx[far.len] = idx as u32;
            far.len += 1;
            continue;
        }
        let rank = b.len + b.held.len;
        let s = r1 + r2 + ctx.split;
        // The reach outputs go to lane `len` of `b` or of `b.held` (same field names).
        macro_rules! put {
            ($t:expr) => {{
                let k = $t.len;
                $t.pair[k] = idx as u32;
                for c in 0..3 {
                    $t.d[c][k] = d[c];
                }
                ($t.dist2[k], $t.r1[k], $t.r2[k], $t.shift[k]) = (dist2, r1, r2, shift);
                $t.len += 1;
                k as u8
            }};
        }
        b.order[rank] = if dist2 < s * s { put!(b) } else { HELD | put!(b.held) };
    }
}

/// [`reach`] eight pairs at a time with AVX-512 (the tail is left to
/// [`reach_scalar`]). Same operations as [`Cell::delta_shift`] and
/// [`reach_one`], branches replaced by blends, so the same bits.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq,avx512vl,avx2,fma")]
unsafe fn reach_avx512(b: &mut Batch, far: &mut Far, pairs: &[Pair], next: &mut usize, ctx: &Reach) {
    use std::arch::x86_64::*;
    // Byte offsets of the keys inside a pair, and the stride.
    const OFF_I: usize = std::mem::offset_of!(Pair, i);
    const OFF_J: usize = std::mem::offset_of!(Pair, j);
    const STRIDE: i32 = std::mem::size_of::<Pair>() as i32;
    let (pos, radius, cell) = (ctx.pos, ctx.radius, ctx.cell);
    let lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    let offs = _mm256_mullo_epi32(lane, _mm256_set1_epi32(STRIDE));
    let nb = _mm256_set1_epi32(i32::try_from(pos.len()).expect("body count fits in i32"));
    let px = pos.as_ptr() as *const f64;
    let rp = radius.as_ptr();
    let three = _mm256_set1_epi32(3);
    let sp = _mm512_set1_pd;
    let image = Image8::new(cell);
    let (vcut, vsplit) = (sp(ctx.cutoff), sp(ctx.split));
    let margin = sp(1.0 + 1e-12);
    while *next + 8 <= pairs.len() && b.len + b.held.len + 8 <= LANES && far.len + 8 <= FAR_CAP {
        let p0 = *next;
        let base = (pairs.as_ptr() as *const u8).add(p0 * STRIDE as usize);
        let vi = _mm256_i32gather_epi32::<1>(base.add(OFF_I) as *const i32, offs);
        let vj = _mm256_i32gather_epi32::<1>(base.add(OFF_J) as *const i32, offs);
        // Unsigned compare: a key ≥ the body count (or negative as i32) is a bug.
        let bad = _mm256_cmpge_epu32_mask(vi, nb) | _mm256_cmpge_epu32_mask(vj, nb);
        assert!(bad == 0, "pair names a body beyond the {} bodies", pos.len());
        let (i3, j3) = (_mm256_mullo_epi32(vi, three), _mm256_mullo_epi32(vj, three));
        let xi = _mm512_i32gather_pd::<8>(i3, px);
        let yi = _mm512_i32gather_pd::<8>(i3, px.add(1));
        let zi = _mm512_i32gather_pd::<8>(i3, px.add(2));
        let xj = _mm512_i32gather_pd::<8>(j3, px);
        let yj = _mm512_i32gather_pd::<8>(j3, px.add(1));
        let zj = _mm512_i32gather_pd::<8>(j3, px.add(2));
        let r1 = _mm512_i32gather_pd::<8>(vi, rp);
        let r2 = _mm512_i32gather_pd::<8>(vj, rp);
        let [dx, dy, dz, shift] = image.separation(xi, yi, zi, xj, yj, zj);
        // |d|² as nalgebra sums it: (x² + y²) + z².
        let dist2 = _mm512_add_pd(_mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy)), _mm512_mul_pd(dz, dz));
        let reach = _mm512_mul_pd(_mm512_add_pd(_mm512_add_pd(vcut, r1), r2), margin);
        let near = _mm512_cmp_pd_mask::<_CMP_NGT_UQ>(dist2, _mm512_mul_pd(reach, reach));
        // Predicted contact: |d|² < (r₁ + r₂ + split)², as `reach_scalar`.
        let s = _mm512_add_pd(_mm512_add_pd(r1, r2), vsplit);
        let con = near & _mm512_cmp_pd_mask::<_CMP_LT_OQ>(dist2, _mm512_mul_pd(s, s));
        let hold = near & !con;
        let ids = _mm256_add_epi32(_mm256_set1_epi32(p0 as i32), lane);
        // Compressed in registers, stored whole (the room for eight is
        // checked above; lanes past the count are overwritten later).
        let (ka, kh) = (b.len, b.held.len);
        let h = &mut b.held;
        _mm256_storeu_si256(b.pair.as_mut_ptr().add(ka) as *mut _, _mm256_maskz_compress_epi32(con, ids));
        _mm256_storeu_si256(h.pair.as_mut_ptr().add(kh) as *mut _, _mm256_maskz_compress_epi32(hold, ids));
        for (v, c) in [(dx, 0), (dy, 1), (dz, 2)] {
            _mm512_storeu_pd(b.d[c].as_mut_ptr().add(ka), _mm512_maskz_compress_pd(con, v));
            _mm512_storeu_pd(h.d[c].as_mut_ptr().add(kh), _mm512_maskz_compress_pd(hold, v));
        }
        _mm512_storeu_pd(b.dist2.as_mut_ptr().add(ka), _mm512_maskz_compress_pd(con, dist2));
        _mm512_storeu_pd(h.dist2.as_mut_ptr().add(kh), _mm512_maskz_compress_pd(hold, dist2));
        _mm512_storeu_pd(b.r1.as_mut_ptr().add(ka), _mm512_maskz_compress_pd(con, r1));
        _mm512_storeu_pd(h.r1.as_mut_ptr().add(kh), _mm512_maskz_compress_pd(hold, r1));
        _mm512_storeu_pd(b.r2.as_mut_ptr().add(ka), _mm512_maskz_compress_pd(con, r2));
        _mm512_storeu_pd(h.r2.as_mut_ptr().add(kh), _mm512_maskz_compress_pd(hold, r2));
        _mm512_storeu_pd(b.shift.as_mut_ptr().add(ka), _mm512_maskz_compress_pd(con, shift));
        _mm512_storeu_pd(h.shift.as_mut_ptr().add(kh), _mm512_maskz_compress_pd(hold, shift));
        // Lane of each near pair in pair order: its rank among its kind
        // (expand of 0, 1, 2, …) past the lanes of that kind so far.
        let oa = _mm256_add_epi32(_mm256_maskz_expand_epi32(con, lane), _mm256_set1_epi32(ka as i32));
        let oh =
            _mm256_add_epi32(_mm256_maskz_expand_epi32(hold, lane), _mm256_set1_epi32((HELD as usize + kh) as i32));
        let o = _mm256_maskz_compress_epi32(near, _mm256_mask_blend_epi32(con, oh, oa));
        _mm_storel_epi64(b.order.as_mut_ptr().add(ka + kh) as *mut __m128i, _mm256_cvtepi32_epi8(o));
        _mm256_storeu_si256(far.idx.as_mut_ptr().add(far.len) as *mut _, _mm256_maskz_compress_epi32(!near, ids));
        let (n_con, n_near) = (con.count_ones() as usize, near.count_ones() as usize);
        b.len += n_con;
        b.held.len += n_near - n_con;
        far.len += 8 - n_near;
        *next += 8;
    }
}

/// The cell's minimum image and Lees–Edwards shift for eight pairs at a
/// time: the operations of [`Cell::delta_shift`], branches replaced by
/// blends, so the same bits (shared by the reach and `crate::soa`).
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
pub(crate) struct Image8 {
    l: [std::arch::x86_64::__m512d; 2],
    h: [std::arch::x86_64::__m512d; 2],
    nh: [std::arch::x86_64::__m512d; 2],
    /// L_y, L_y/2, −L_y/2, δ, −U, U of the Lees–Edwards images.
    le: Option<[std::arch::x86_64::__m512d; 6]>,
}

#[cfg(target_arch = "x86_64")]
impl Image8 {
    #[target_feature(enable = "avx512f,avx512dq,avx512vl,avx2,fma")]
    pub(crate) unsafe fn new(cell: &Cell) -> Self {
        use std::arch::x86_64::*;
        let sp = _mm512_set1_pd;
        let (lx, lz) = (cell.lx, cell.lz);
        let le = cell.le.map(|le| {
            let ly = cell.gap();
            [sp(ly), sp(0.5 * ly), sp(-0.5 * ly), sp(le.offset), sp(-le.velocity), sp(le.velocity)]
        });
        Image8 { l: [sp(lx), sp(lz)], h: [sp(0.5 * lx), sp(0.5 * lz)], nh: [sp(-0.5 * lx), sp(-0.5 * lz)], le }
    }

    /// (d_x, d_y, d_z, shift) of x_j − x_i: the y image first (x shifted by
    /// ∓δ, `Cell::delta_le`), then x and z (`min_image`: d − L above L/2,
    /// d + L below −L/2).
    #[target_feature(enable = "avx512f,avx512dq,avx512vl,avx2,fma")]
    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub(crate) unsafe fn separation(
        &self,
        xi: std::arch::x86_64::__m512d,
        yi: std::arch::x86_64::__m512d,
        zi: std::arch::x86_64::__m512d,
        xj: std::arch::x86_64::__m512d,
        yj: std::arch::x86_64::__m512d,
        zj: std::arch::x86_64::__m512d,
    ) -> [std::arch::x86_64::__m512d; 4] {
        use std::arch::x86_64::*;
        let zero = _mm512_setzero_pd();
        let mut dx = _mm512_sub_pd(xj, xi);
        let mut dy = _mm512_sub_pd(yj, yi);
        let dz = _mm512_sub_pd(zj, zi);
        let mut shift = zero;
        if let Some([ly, hy, nhy, off, nvel, vel]) = self.le {
            let up = _mm512_cmp_pd_mask::<_CMP_GT_OQ>(dy, hy);
            let dn = _mm512_cmp_pd_mask::<_CMP_LT_OQ>(dy, nhy) & !up;
            dy = _mm512_mask_blend_pd(up, _mm512_mask_blend_pd(dn, dy, _mm512_add_pd(dy, ly)), _mm512_sub_pd(dy, ly));
            dx = _mm512_mask_blend_pd(up, _mm512_mask_blend_pd(dn, dx, _mm512_add_pd(dx, off)), _mm512_sub_pd(dx, off));
            shift = _mm512_mask_blend_pd(up, _mm512_mask_blend_pd(dn, zero, vel), nvel);
        }
        let min_image = |d: __m512d, c: usize| {
            let gt = _mm512_cmp_pd_mask::<_CMP_GT_OQ>(d, self.h[c]);
            let lt = _mm512_cmp_pd_mask::<_CMP_LT_OQ>(d, self.nh[c]) & !gt;
            _mm512_mask_blend_pd(
                gt,
                _mm512_mask_blend_pd(lt, d, _mm512_add_pd(d, self.l[c])),
                _mm512_sub_pd(d, self.l[c]),
            )
        };
        [min_image(dx, 0), dy, min_image(dz, 1), shift]
    }
}

/// Lanes `k..k + 8` (mask `m`) of v₂ − v₁ (j's Lees–Edwards image velocity
/// `shift` added where it is non-zero), ω₁ and ω₂, gathered from the body
/// arrays `vp`, `wp` (3 f64 per body) at `i3`, `j3` = 3 × the bodies.
/// Shared by [`fill`] and `crate::soa`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq,avx512vl,avx2,fma")]
#[inline]
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe fn kinematics8(
    b: &mut Batch,
    k: usize,
    m: u8,
    i3: std::arch::x86_64::__m256i,
    j3: std::arch::x86_64::__m256i,
    shift: std::arch::x86_64::__m512d,
    vp: *const f64,
    wp: *const f64,
) {
    use std::arch::x86_64::*;
    let zd = _mm512_setzero_pd();
    let g = |idx: __m256i, p: *const f64, c: usize| _mm512_mask_i32gather_pd::<8>(zd, m, idx, p.add(c));
    let st = |dst: *mut f64, v: __m512d| _mm512_mask_storeu_pd(dst.add(k), m, v);
    let shifted = _mm512_cmp_pd_mask::<_CMP_NEQ_UQ>(shift, zd);
    for c in 0..3 {
        let mut v2 = g(j3, vp, c);
        if c == 0 {
            v2 = _mm512_mask_add_pd(v2, shifted, v2, shift);
        }
        st(b.dv[c].as_mut_ptr(), _mm512_sub_pd(v2, g(i3, vp, c)));
        st(b.w1[c].as_mut_ptr(), g(i3, wp, c));
        st(b.w2[c].as_mut_ptr(), g(j3, wp, c));
    }
}

/// Fills the inputs of lanes `first..b.len` of `b` that [`reach`] did not:
/// v₂ − v₁ (with the Lees–Edwards image velocity `b.shift`), ω₁, ω₂, the
/// history (u, u̇, tangential force, previous normal, fresh flag) and the pair
/// constants, which are computed first for a pair that has none yet.
///
/// # Panics
/// If a lane names a pair beyond `pairs` or a pair a body beyond `vel`.
#[inline]
pub fn fill(isa: Isa, b: &mut Batch, first: usize, pairs: &mut [Pair], vel: &[V3], spin: &[V3]) {
    assert!(spin.len() >= vel.len() && b.len <= LANES);
    #[cfg(target_arch = "x86_64")]
    if isa == Isa::Avx512
        && VECTOR.load(Ordering::Relaxed)
        && Isa::available().contains(&Isa::Avx512)
        && pairs.len() < (i32::MAX as usize) / PAIR_SIZE
    {
        // SAFETY: the CPU has the features; indices are checked inside.
        unsafe { fill_avx512(b, first, pairs, vel, spin) };
        return;
    }
    let _ = isa;
    fill_scalar(b, first, pairs, vel, spin);
}

const PAIR_SIZE: usize = std::mem::size_of::<Pair>();

/// [`fill`] one lane at a time.
#[inline(always)]
pub fn fill_scalar(b: &mut Batch, first: usize, pairs: &mut [Pair], vel: &[V3], spin: &[V3]) {
    for k in first..b.len.min(LANES) {
        let pair = &mut pairs[b.pair[k] as usize];
        let (i, j) = (pair.i as usize, pair.j as usize);
        assert!(i < vel.len() && j < vel.len());
        if !pair.shape.is_set() {
            pair.shape = PairShape::new(b.r1[k], b.r2[k]);
        }
        // Velocity of j's Lees–Edwards image (as `step::one_pair`).
        let mut v2 = vel[j];
        let shift = b.shift[k];
        if shift != 0.0 {
            v2.x += shift;
        }
        let dv = v2 - vel[i];
        let (w1, w2) = (spin[i], spin[j]);
        let hs = &pair.hist;
        for c in 0..3 {
            b.dv[c][k] = dv[c];
            b.w1[c][k] = w1[c];
            b.w2[c][k] = w2[c];
            b.fs[c][k] = hs.fs_contact[c];
            b.n_prev[c][k] = hs.n_prev[c];
        }
        let sh = &pair.shape;
        b.a[k] = sh.a;
        b.inv_a[k] = sh.inv_a;
        b.ln_a[k] = sh.ln_a;
        b.two_r_red[k] = sh.two_r_red;
        b.u[k] = hs.u;
        b.udot[k] = hs.udot;
        b.init[k] = !hs.initialised;
    }
}

/// [`fill`] eight lanes at a time with AVX-512 gathers (masked on the last
/// group), same values as [`fill_scalar`].
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq,avx512vl,avx2,fma")]
unsafe fn fill_avx512(b: &mut Batch, first: usize, pairs: &mut [Pair], vel: &[V3], spin: &[V3]) {
    use std::arch::x86_64::*;
    use std::mem::offset_of;
    const OFF_I: usize = offset_of!(Pair, i);
    const OFF_J: usize = offset_of!(Pair, j);
    const OFF_H: usize = offset_of!(Pair, hist);
    const OFF_S: usize = offset_of!(Pair, shape);
    const OFF_U: usize = OFF_H + offset_of!(PairHistory, u);
    const OFF_UDOT: usize = OFF_H + offset_of!(PairHistory, udot);
    const OFF_FS: usize = OFF_H + offset_of!(PairHistory, fs_contact);
    const OFF_NP: usize = OFF_H + offset_of!(PairHistory, n_prev);
    const OFF_A: usize = OFF_S + offset_of!(PairShape, a);
    const OFF_INV_A: usize = OFF_S + offset_of!(PairShape, inv_a);
    const OFF_LN_A: usize = OFF_S + offset_of!(PairShape, ln_a);
    const OFF_TRR: usize = OFF_S + offset_of!(PairShape, two_r_red);
    let len = b.len.min(LANES);
    let np = _mm256_set1_epi32(pairs.len() as i32);
    let nb = _mm256_set1_epi32(i32::try_from(vel.len()).expect("body count fits in i32"));
    let stride = _mm256_set1_epi32(PAIR_SIZE as i32);
    let three = _mm256_set1_epi32(3);
    let base = pairs.as_mut_ptr() as *const u8;
    let (vp, wp) = (vel.as_ptr() as *const f64, spin.as_ptr() as *const f64);
    let zd = _mm512_setzero_pd();
    let zi = _mm256_setzero_si256();
    let mut k = first;
    while k < len {
        let m: __mmask8 = if len - k >= 8 { 0xff } else { (1u8 << (len - k)) - 1 };
        let pidx = _mm256_maskz_loadu_epi32(m, b.pair.as_ptr().add(k) as *const i32);
        assert!(_mm256_mask_cmpge_epu32_mask(m, pidx, np) == 0, "lane names a pair beyond the list");
        let offs = _mm256_mullo_epi32(pidx, stride);
        let g32 = |off: usize| _mm256_mmask_i32gather_epi32::<1>(zi, m, offs, base.add(off) as *const i32);
        let (vi, vj) = (g32(OFF_I), g32(OFF_J));
        let bad = _mm256_mask_cmpge_epu32_mask(m, vi, nb) | _mm256_mask_cmpge_epu32_mask(m, vj, nb);
        assert!(bad == 0, "pair names a body beyond the {} bodies", vel.len());
        let (i3, j3) = (_mm256_mullo_epi32(vi, three), _mm256_mullo_epi32(vj, three));
        let gp = |off: usize| _mm512_mask_i32gather_pd::<1>(zd, m, offs, base.add(off) as *const f64);
        let st = |dst: *mut f64, v: __m512d| _mm512_mask_storeu_pd(dst.add(k), m, v);
        let shift = _mm512_maskz_loadu_pd(m, b.shift.as_ptr().add(k));
        kinematics8(b, k, m, i3, j3, shift, vp, wp);
        for c in 0..3 {
            st(b.fs[c].as_mut_ptr(), gp(OFF_FS + 8 * c));
            st(b.n_prev[c].as_mut_ptr(), gp(OFF_NP + 8 * c));
        }
        st(b.u.as_mut_ptr(), gp(OFF_U));
        st(b.udot.as_mut_ptr(), gp(OFF_UDOT));
        let a = gp(OFF_A);
        let unset = _mm512_mask_cmp_pd_mask::<_CMP_EQ_OQ>(m, a, zd);
        st(b.a.as_mut_ptr(), a);
        st(b.inv_a.as_mut_ptr(), gp(OFF_INV_A));
        st(b.ln_a.as_mut_ptr(), gp(OFF_LN_A));
        st(b.two_r_red.as_mut_ptr(), gp(OFF_TRR));
        let end = (k + 8).min(len);
        if unset != 0 {
            // Pairs without constants yet (first time near since listed).
            for l in k..end {
                let pair = &mut pairs[b.pair[l] as usize];
                if !pair.shape.is_set() {
                    pair.shape = PairShape::new(b.r1[l], b.r2[l]);
                    let sh = &pair.shape;
                    (b.a[l], b.inv_a[l], b.ln_a[l], b.two_r_red[l]) = (sh.a, sh.inv_a, sh.ln_a, sh.two_r_red);
                }
            }
        }
        for l in k..end {
            b.init[l] = !pairs[b.pair[l] as usize].hist.initialised;
        }
        k += 8;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::laws::PairHistory;
    use crate::rng::Rng;
    use crate::state::LeShift;

    /// Random bodies in a cell, every pair listed (many far, some across
    /// each periodic boundary), for plates and Lees–Edwards.
    fn case(le: bool, seed: u64) -> (Cell, Vec<V3>, Vec<f64>, Vec<Pair>) {
        let mut rng = Rng::new(seed);
        let (lx, lz, ly) = (9.0, 7.0, 8.0);
        let mut cell = Cell::plates(lx, lz, 0.0, ly);
        if le {
            cell.le = Some(LeShift { offset: 2.3, velocity: 8.0, travelled: 2.3 });
        }
        let n = 60;
        let pos: Vec<V3> =
            (0..n).map(|_| V3::new(rng.uniform() * lx, rng.uniform() * ly, rng.uniform() * lz)).collect();
        let radius: Vec<f64> = (0..n).map(|_| 0.8 + 0.4 * rng.uniform()).collect();
        let mut pairs = vec![];
        for i in 0..n as u32 {
            for j in i + 1..n as u32 {
                pairs.push(Pair { i, j, hist: PairHistory::new(), shape: Default::default() });
            }
        }
        (cell, pos, radius, pairs)
    }

    /// Lanes in pair order (as the pair stage reads them back), far pairs,
    /// and the number of lanes predicted in contact.
    fn run(isa: Isa, ctx: &Reach, pairs: &[Pair]) -> (Vec<[u64; 7]>, Vec<u32>, usize) {
        let (mut lanes, mut fars, mut con) = (vec![], vec![], 0);
        let mut b = Box::new(Batch::default());
        let mut far = Far::default();
        let mut next = 0;
        while next < pairs.len() {
            b.len = 0;
            far.len = 0;
            reach(isa, &mut b, &mut far, pairs, &mut next, ctx);
            con += b.len;
            close(&mut b);
            let mut seen = [false; LANES];
            for rank in 0..b.len {
                let k = b.order[rank] as usize;
                assert!(k < b.len && !seen[k], "order is not a permutation of the lanes");
                seen[k] = true;
                assert!(rank == 0 || b.pair[b.order[rank - 1] as usize] < b.pair[k], "not in pair order");
                let v = [b.pair[k] as f64, b.d[0][k], b.d[1][k], b.d[2][k], b.dist2[k], b.r1[k], b.r2[k]];
                let mut bits = v.map(f64::to_bits);
                bits[0] ^= b.shift[k].to_bits().rotate_left(7);
                lanes.push(bits);
            }
            fars.extend_from_slice(&far.idx[..far.len]);
        }
        (lanes, fars, con)
    }

    #[test]
    fn vector_reach_matches_the_scalar_reach() {
        for le in [false, true] {
            let (cell, pos, radius, pairs) = case(le, 11 + le as u64);
            let ctx = Reach { pos: &pos, radius: &radius, cell: &cell, cutoff: 1.0, split: 0.3 };
            let (lanes, fars, con) = run(Isa::Portable, &ctx, &pairs);
            // Some of each: near (predicted in contact or not), far, across
            // the boundaries, image-shifted.
            assert!(lanes.len() > 100 && fars.len() > 100, "{} near, {} far", lanes.len(), fars.len());
            assert!(con > 20 && lanes.len() - con > 20, "{con} of {} near predicted in contact", lanes.len());
            assert_eq!(lanes.len() + fars.len(), pairs.len());
            for isa in Isa::available() {
                let (l2, f2, c2) = run(*isa, &ctx, &pairs);
                assert_eq!(l2, lanes, "{isa:?}, le = {le}");
                assert_eq!(f2, fars, "{isa:?}, le = {le}");
                assert_eq!(c2, con, "{isa:?}, le = {le}");
            }
            // The lanes agree with the cell's own separation, come in pair
            // order, and the predicted contacts come first.
            let (mut b, mut far, mut next) = (Box::new(Batch::default()), Far::default(), 0);
            reach(Isa::chosen(), &mut b, &mut far, &pairs, &mut next, &ctx);
            let n_con = b.len;
            close(&mut b);
            let mut last = None;
            for rank in 0..b.len {
                let k = b.order[rank] as usize;
                let p = &pairs[b.pair[k] as usize];
                assert!(last < Some(b.pair[k]), "not in pair order");
                last = Some(b.pair[k]);
                let (d, shift) = cell.delta_shift(&pos[p.i as usize], &pos[p.j as usize]);
                assert_eq!([b.d[0][k], b.d[1][k], b.d[2][k], b.shift[k]], [d.x, d.y, d.z, shift]);
                // Lanes 0..n_con: gap below the split (up to rounding at the edge).
                let g = b.dist2[k].sqrt() - b.r1[k] - b.r2[k];
                if (g - 0.3).abs() > 1e-9 {
                    assert_eq!(k < n_con, g < 0.3, "lane {k}, gap {g}");
                }
            }
            if le {
                assert!((0..b.len).any(|k| b.shift[k] != 0.0), "no image-shifted pair tested");
            }
        }
    }

    #[test]
    fn vector_fill_matches_the_scalar_fill() {
        let (cell, pos, radius, mut pairs) = case(true, 5);
        let mut rng = Rng::new(9);
        let n = pos.len();
        let vel: Vec<V3> = (0..n).map(|_| V3::new(rng.normal(), rng.normal(), rng.normal())).collect();
        let spin: Vec<V3> = (0..n).map(|_| V3::new(rng.normal(), rng.normal(), rng.normal())).collect();
        // Some pairs with a history and constants, some fresh.
        for (k, p) in pairs.iter_mut().enumerate() {
            if k % 3 != 0 {
                p.hist = PairHistory {
                    u: rng.uniform(),
                    udot: rng.normal(),
                    fs_contact: V3::new(rng.normal(), rng.normal(), rng.normal()),
                    n_prev: V3::new(rng.normal(), rng.normal(), rng.normal()),
                    initialised: k % 2 == 0,
                };
                p.shape = PairShape::new(radius[p.i as usize], radius[p.j as usize]);
            }
        }
        let all = |b: &Batch, k: usize| {
            let mut v = vec![b.u[k], b.udot[k], b.a[k], b.inv_a[k], b.ln_a[k], b.two_r_red[k], b.init[k] as u8 as f64];
            for c in 0..3 {
                v.extend([b.dv[c][k], b.w1[c][k], b.w2[c][k], b.fs[c][k], b.n_prev[c][k]]);
            }
            v.into_iter().map(f64::to_bits).collect::<Vec<u64>>()
        };
        let mut per_isa = vec![];
        for isa in Isa::available() {
            let mut ps = pairs.clone();
            let (mut b, mut far, mut next) = (Box::new(Batch::default()), Far::default(), 0);
            let ctx = Reach { pos: &pos, radius: &radius, cell: &cell, cutoff: 1.0, split: 0.3 };
            let mut lanes = vec![];
            while next < ps.len() {
                // Start mid-batch (first ≠ 0) and end on partial groups of eight.
                b.len = 0;
                far.len = 0;
                reach(Isa::Portable, &mut b, &mut far, &ps, &mut next, &ctx);
                close(&mut b);
                if b.len < 3 {
                    continue;
                }
                fill(*isa, &mut b, 3, &mut ps, &vel, &spin);
                lanes.extend((3..b.len).map(|k| all(&b, k)));
            }
            assert!(lanes.len() > 100);
            let shapes: Vec<PairShape> = ps.iter().map(|p| p.shape).collect();
            per_isa.push((*isa, lanes, shapes));
        }
        let (_, l0, s0) = &per_isa[0];
        for (isa, l, s) in &per_isa[1..] {
            assert!(l == l0, "{isa:?}: lanes differ from the portable fill");
            assert!(s.iter().zip(s0).all(|(a, b)| a.a.to_bits() == b.a.to_bits()), "{isa:?}: constants differ");
        }
        // Shapes were filled for the near pairs that had none.
        assert!(s0.iter().filter(|s| s.is_set()).count() > pairs.iter().filter(|p| p.shape.is_set()).count());
    }
}

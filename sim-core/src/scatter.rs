//! The write-back of the pair stage: the new history of every lane of a
//! [`Batch`] computed by the kernel, into its pair's record.
//!
//! For a lane k that is within the cutoff and not left to the scalar law
//! (`active[k] && !scalar[k]`):
//!
//! hist = (u_new[k], u̇_new[k], f_ct[k], n[k]), initialised = true.
//!
//! Lanes beyond the cutoff are reset, and scalar lanes are recomputed from
//! their old history, by the pair stage itself (`step::pairs_batched`), so
//! this step does not touch them. The order of the writes does not matter:
//! every pair has one lane.
//!
//! Two forms with the same result: [`histories_scalar`] (nine stores per
//! lane into the pair record) and, with AVX-512, eight lanes at a time: the
//! eight history arrays of the group are transposed in registers (3 × 8
//! shuffles) into one row per lane, stored with one 64-byte store, which
//! relies on the `repr(C)` layout of [`PairHistory`] (checked at compile time).

use crate::laws::batch::{Batch, Isa, LANES};
use crate::laws::PairHistory;
use crate::state::{Pair, V3};
use std::sync::atomic::{AtomicBool, Ordering};

// The eight f64 of the history, in this order, at the start of the record.
const _: () = {
    use std::mem::offset_of;
    assert!(offset_of!(PairHistory, u) == 0);
    assert!(offset_of!(PairHistory, udot) == 8);
    assert!(offset_of!(PairHistory, fs_contact) == 16);
    assert!(offset_of!(PairHistory, n_prev) == 40);
    assert!(offset_of!(PairHistory, initialised) == 64);
    assert!(std::mem::size_of::<V3>() == 24);
};

/// Whether [`histories`] uses its AVX-512 form where the CPU has it
/// (default). Switched off only by benchmarks (`sweep bench --ab-scatter`);
/// the results are the same.
static VECTOR: AtomicBool = AtomicBool::new(true);

/// Benchmarks: use the vector write-back (`true`, the default) or the
/// scalar one (same result).
pub fn set_vector_scatter(on: bool) {
    VECTOR.store(on, Ordering::Relaxed);
}

/// Writes the new history of every active, non-scalar lane of `b` into
/// `pairs[b.pair[k]]`.
///
/// # Panics
/// If a lane names a pair beyond `pairs`.
#[inline]
pub fn histories(isa: Isa, b: &Batch, pairs: &mut [Pair]) {
    #[cfg(target_arch = "x86_64")]
    if isa == Isa::Avx512 && VECTOR.load(Ordering::Relaxed) && Isa::available().contains(&Isa::Avx512) {
        // SAFETY: the CPU has the features; indices are checked inside.
        unsafe { histories_avx512(b, pairs) };
        return;
    }
    let _ = isa;
    histories_scalar(b, pairs);
}

/// [`histories`] one lane at a time (any CPU).
pub fn histories_scalar(b: &Batch, pairs: &mut [Pair]) {
    for k in 0..b.len.min(LANES) {
        if !b.active[k] || b.scalar[k] {
            continue;
        }
        let h = &mut pairs[b.pair[k] as usize].hist;
        h.u = b.u_new[k];
        h.udot = b.udot_new[k];
        h.fs_contact = V3::new(b.f_ct[0][k], b.f_ct[1][k], b.f_ct[2][k]);
        h.n_prev = V3::new(b.n[0][k], b.n[1][k], b.n[2][k]);
        h.initialised = true;
    }
}

/// [`histories`] eight lanes at a time with AVX-512: an 8 × 8 transpose of
/// (u, u̇, f_ct, n) and one masked-off-by-branch 64-byte store per lane.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq,avx512vl,avx2,fma")]
unsafe fn histories_avx512(b: &Batch, pairs: &mut [Pair]) {
    use std::arch::x86_64::*;
    let len = b.len.min(LANES);
    let np = pairs.len();
    let base = pairs.as_mut_ptr();
    let mut k = 0;
    while k < len {
        // Lanes of the group to write: within the batch, active, not scalar.
        let mut m = 0u8;
        for l in 0..(len - k).min(8) {
            m |= ((b.active[k + l] & !b.scalar[k + l]) as u8) << l;
        }
        if m != 0 {
            let ld = |s: &[f64; LANES]| _mm512_loadu_pd(s.as_ptr().add(k));
            let r = [
                ld(&b.u_new),
                ld(&b.udot_new),
                ld(&b.f_ct[0]),
                ld(&b.f_ct[1]),
                ld(&b.f_ct[2]),
                ld(&b.n[0]),
                ld(&b.n[1]),
                ld(&b.n[2]),
            ];
            // Stage 1: pairs of rows within 128-bit blocks.
            let t = [
                _mm512_unpacklo_pd(r[0], r[1]),
                _mm512_unpackhi_pd(r[0], r[1]),
                _mm512_unpacklo_pd(r[2], r[3]),
                _mm512_unpackhi_pd(r[2], r[3]),
                _mm512_unpacklo_pd(r[4], r[5]),
                _mm512_unpackhi_pd(r[4], r[5]),
                _mm512_unpacklo_pd(r[6], r[7]),
                _mm512_unpackhi_pd(r[6], r[7]),
            ];
            // Stages 2 and 3: 128-bit blocks, even (0, 2 | 0, 2) and odd (1, 3 | 1, 3).
            const EV: i32 = 0x88;
            const OD: i32 = 0xdd;
            let u = [
                _mm512_shuffle_f64x2::<EV>(t[0], t[2]),
                _mm512_shuffle_f64x2::<OD>(t[0], t[2]),
                _mm512_shuffle_f64x2::<EV>(t[1], t[3]),
                _mm512_shuffle_f64x2::<OD>(t[1], t[3]),
                _mm512_shuffle_f64x2::<EV>(t[4], t[6]),
                _mm512_shuffle_f64x2::<OD>(t[4], t[6]),
                _mm512_shuffle_f64x2::<EV>(t[5], t[7]),
                _mm512_shuffle_f64x2::<OD>(t[5], t[7]),
            ];
            // Row of lane l: lanes 0, 4 from (u0, u4); 2, 6 from (u1, u5);
            // 1, 5 from (u2, u6); 3, 7 from (u3, u7).
            let row = [
                _mm512_shuffle_f64x2::<EV>(u[0], u[4]),
                _mm512_shuffle_f64x2::<EV>(u[2], u[6]),
                _mm512_shuffle_f64x2::<EV>(u[1], u[5]),
                _mm512_shuffle_f64x2::<EV>(u[3], u[7]),
                _mm512_shuffle_f64x2::<OD>(u[0], u[4]),
                _mm512_shuffle_f64x2::<OD>(u[2], u[6]),
                _mm512_shuffle_f64x2::<OD>(u[1], u[5]),
                _mm512_shuffle_f64x2::<OD>(u[3], u[7]),
            ];
            for (l, v) in row.into_iter().enumerate() {
                if m & (1 << l) != 0 {
                    let idx = b.pair[k + l] as usize;
                    assert!(idx < np, "lane names a pair beyond the list");
                    let h = std::ptr::addr_of_mut!((*base.add(idx)).hist);
                    _mm512_storeu_pd(h as *mut f64, v);
                    (*h).initialised = true;
                }
            }
        }
        k += 8;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// Random lanes (some inactive, some scalar, a partial last group): the
    /// vector write-back leaves every record as the scalar one does.
    #[test]
    fn vector_write_back_matches_the_scalar_one() {
        let mut rng = Rng::new(17);
        let n_pairs = 300;
        let fresh: Vec<Pair> = (0..n_pairs)
            .map(|p| Pair { i: p, j: p + 1, hist: PairHistory::new(), shape: Default::default() })
            .collect();
        let mut checked = 0;
        for len in [LANES, LANES - 3, 13, 8, 1] {
            let mut b = Box::new(Batch::default());
            b.len = len;
            // Distinct pairs, in no particular order.
            let mut ids: Vec<u32> = (0..n_pairs).collect();
            for k in 0..LANES {
                let s = k + (rng.uniform() * (ids.len() - k) as f64) as usize;
                ids.swap(k, s);
                b.pair[k] = ids[k];
                b.active[k] = rng.uniform() < 0.8;
                b.scalar[k] = rng.uniform() < 0.1;
                b.u_new[k] = rng.normal();
                b.udot_new[k] = rng.normal();
                for c in 0..3 {
                    b.f_ct[c][k] = rng.normal();
                    b.n[c][k] = rng.normal();
                }
            }
            let mut want = fresh.clone();
            histories_scalar(&b, &mut want);
            for &isa in Isa::available() {
                let mut got = fresh.clone();
                histories(isa, &b, &mut got);
                assert!(got == want, "{isa:?}, len {len}");
            }
            checked += want.iter().filter(|p| p.hist.initialised).count();
        }
        assert!(checked > 200, "{checked}");
    }
}

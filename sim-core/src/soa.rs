//! The pair stage on the struct-of-arrays form of the pair store
//! ([`SoaPairs`], held by [`crate::state::PairStore`]): the lanes are the
//! listed pairs in list order, 128 at a time; keys and histories are vector
//! loads, body data are gathered, the separation is computed for every lane
//! and the kernel runs on all of them (pairs beyond the cutoff come out
//! inactive and their histories are reset by masked stores). There is no
//! compaction, no held lanes, no history gather and no write-back transpose.
//!
//! Each lane is computed alone and forces are added in list order, so the
//! bits are those of the records path (`tests::soa_path_gives_the_same_bits`).
//! The arrays are authoritative while they exist; the store writes them back
//! into the records ([`SoaPairs::sync_back`]) before anything else reads
//! those (neighbour rebuild and renumbering, clones and checkpoints).
//!
//! On by default where the CPU has AVX-512 (the only form it has: elsewhere
//! the pair stage runs on the records, `step.rs`). The arrays come in chunks
//! of [`CHUNK`] pairs, which the threaded path runs in parallel.
//! `sweep bench --ab-soa` times it against the records path.

use crate::laws::batch::{bits_to_bools, bools_to_bits, Batch, HistRef, LANES};
use crate::laws::{PairHistory, PairShape};
use crate::state::{Cell, Pair, V3};
use std::sync::atomic::{AtomicBool, Ordering};

static ON: AtomicBool = AtomicBool::new(true);

/// Benchmarks and tests: run the pair stage on the arrays (`true`, the
/// default) or on the pair records (`false`).
pub fn set_soa(on: bool) {
    ON.store(on, Ordering::Relaxed);
}

/// Whether the pair stage runs on the arrays: switched on and AVX-512 present.
pub fn on() -> bool {
    ON.load(Ordering::Relaxed) && avx512()
}

fn avx512() -> bool {
    crate::laws::batch::Isa::available().contains(&crate::laws::batch::Isa::Avx512)
}

/// What the fill reads of the bodies and the cell.
#[derive(Clone, Copy)]
pub struct Bodies<'a> {
    pub pos: &'a [V3],
    pub radius: &'a [f64],
    pub vel: &'a [V3],
    pub spin: &'a [V3],
    pub cell: &'a Cell,
}

static IN_PLACE: AtomicBool = AtomicBool::new(true);

/// Benchmarks: the kernel reads the pair constants and histories in place in
/// the arrays (`true`, the default) or from copies in the batch (`false`); same bits.
pub fn set_in_place(on: bool) {
    IN_PLACE.store(on, Ordering::Relaxed);
}

/// Whether the kernel reads the arrays in place ([`set_in_place`]).
pub fn in_place() -> bool {
    IN_PLACE.load(Ordering::Relaxed)
}

static RADII: AtomicBool = AtomicBool::new(true);

/// Benchmarks: the fill loads the radii from the arrays once it has gathered
/// them (`true`, the default) or gathers them at every step (`false`); same bits.
pub fn set_cached_radii(on: bool) {
    RADII.store(on, Ordering::Relaxed);
}

static ORDER: AtomicBool = AtomicBool::new(true);

/// Benchmarks: place the pairs of each batch by predicted contact when the
/// arrays are built (`true`, the default) or keep them in list order (`false`;
/// same bits either way).
pub fn set_contact_order(on: bool) {
    ORDER.store(on, Ordering::Relaxed);
}

/// The pair store as a struct of arrays: consecutive runs of [`CHUNK`] pairs
/// of the list, one [`SoaChunk`] each (the unit of work of the threaded path).
#[derive(Debug, Default)]
pub struct SoaPairs {
    /// Number of pairs.
    pub n: usize,
    /// Pairs `c·CHUNK ..` of the list in chunk c.
    pub chunks: Vec<SoaChunk>,
}

/// Pairs per [`SoaChunk`]: eight batches.
pub const CHUNK: usize = 8 * LANES;

impl SoaPairs {
    /// The arrays of `pairs` (see [`SoaChunk::from_pairs`]).
    pub fn from_pairs(pairs: &[Pair], split: f64) -> Self {
        SoaPairs { n: pairs.len(), chunks: pairs.chunks(CHUNK).map(|c| SoaChunk::from_pairs(c, split)).collect() }
    }

    /// Writes the arrays back into the pair records (in list order).
    pub fn sync_back(&self, pairs: &mut [Pair]) {
        assert_eq!(pairs.len(), self.n);
        for (c, ps) in self.chunks.iter().zip(pairs.chunks_mut(CHUNK)) {
            c.sync_back(ps);
        }
    }

    /// Bodies (i, j) of the listed pairs, in list order.
    pub fn keys(&self) -> impl Iterator<Item = (u32, u32)> + '_ {
        self.chunks.iter().flat_map(|c| c.slot_of[..c.n].iter().map(|&k| (c.i[k as usize], c.j[k as usize])))
    }
}

/// A run of at most [`CHUNK`] consecutive pairs of the store as a struct of
/// arrays, padded to a multiple of [`LANES`].
///
/// Slots are grouped in batches of [`LANES`] consecutive pairs of the list;
/// within a batch the pairs whose film was in asperity contact when the
/// arrays were built come first (`u < split`, see [`SoaChunk::from_pairs`]),
/// then the other pairs with a history, then fresh ones, each group in list
/// order. The kernel skips the tangential contact law in an eight-lane group
/// with no contact, so grouping the contacts saves that work in the other
/// groups. `slot_of[r]` is the slot of the r-th pair of the list: results
/// are added in list order through it, so the placement never changes the bits.
#[derive(Debug, Default)]
pub struct SoaChunk {
    pub n: usize,
    /// Slot of the r-th listed pair (within r's batch).
    pub slot_of: Vec<u32>,
    pub i: Vec<u32>,
    pub j: Vec<u32>,
    pub u: Vec<f64>,
    pub udot: Vec<f64>,
    pub fs: [Vec<f64>; 3],
    pub np: [Vec<f64>; 3],
    /// True for a fresh pair (not initialised).
    pub fresh: Vec<bool>,
    pub a: Vec<f64>,
    pub inv_a: Vec<f64>,
    pub ln_a: Vec<f64>,
    pub trr: Vec<f64>,
    /// Radii of i and j, 0 until the fill first gathers them (not in the
    /// records: rebuilt with the arrays, then read as vectors, not gathers).
    pub r1: Vec<f64>,
    pub r2: Vec<f64>,
}

impl SoaChunk {
    /// The arrays of `pairs`, placed by predicted contact `u < split` (a film
    /// gap, units of a; slots in list order when [`set_contact_order`] is off).
    /// Padding: pair 0 repeated, never used.
    pub fn from_pairs(pairs: &[Pair], split: f64) -> Self {
        let n = pairs.len();
        let cap = n.div_ceil(LANES) * LANES;
        // rank_of: per batch, the ranks of group 0, then 1, then 2 (stable).
        let group = |p: &Pair| match (p.hist.initialised, p.hist.u < split) {
            (true, true) => 0,
            (true, false) => 1,
            (false, _) => 2,
        };
        let mut rank_of: Vec<u32> = (0..cap as u32).collect();
        if ORDER.load(Ordering::Relaxed) {
            for (b, chunk) in pairs.chunks(LANES).enumerate() {
                let base = b * LANES;
                let dst = &mut rank_of[base..base + chunk.len()];
                dst.sort_by_key(|&r| group(&pairs[r as usize]));
            }
        }
        let mut slot_of = vec![0u32; cap];
        for (s, &r) in rank_of.iter().enumerate() {
            slot_of[r as usize] = s as u32;
        }
        let src = |s: usize| {
            let r = rank_of[s] as usize;
            &pairs[if r < n { r } else { 0 }]
        };
        let f = |g: &dyn Fn(&Pair) -> f64| (0..cap).map(|s| g(src(s))).collect::<Vec<f64>>();
        SoaChunk {
            n,
            i: (0..cap).map(|s| src(s).i).collect(),
            j: (0..cap).map(|s| src(s).j).collect(),
            u: f(&|p| p.hist.u),
            udot: f(&|p| p.hist.udot),
            fs: [f(&|p| p.hist.fs_contact.x), f(&|p| p.hist.fs_contact.y), f(&|p| p.hist.fs_contact.z)],
            np: [f(&|p| p.hist.n_prev.x), f(&|p| p.hist.n_prev.y), f(&|p| p.hist.n_prev.z)],
            fresh: (0..cap).map(|s| !src(s).hist.initialised).collect(),
            a: f(&|p| p.shape.a),
            inv_a: f(&|p| p.shape.inv_a),
            ln_a: f(&|p| p.shape.ln_a),
            trr: f(&|p| p.shape.two_r_red),
            r1: vec![0.0; cap],
            r2: vec![0.0; cap],
            slot_of,
        }
    }

    /// Writes the arrays back into the pair records (in list order).
    pub fn sync_back(&self, pairs: &mut [Pair]) {
        assert_eq!(pairs.len(), self.n);
        for (r, p) in pairs.iter_mut().enumerate() {
            let q = self.pair(self.slot_of[r] as usize);
            (p.hist, p.shape) = (q.hist, q.shape);
        }
    }

    /// The pair in slot k as a record (for the scalar law).
    pub fn pair(&self, k: usize) -> Pair {
        Pair {
            i: self.i[k],
            j: self.j[k],
            hist: PairHistory {
                u: self.u[k],
                udot: self.udot[k],
                fs_contact: V3::new(self.fs[0][k], self.fs[1][k], self.fs[2][k]),
                n_prev: V3::new(self.np[0][k], self.np[1][k], self.np[2][k]),
                initialised: !self.fresh[k],
            },
            shape: PairShape { a: self.a[k], inv_a: self.inv_a[k], ln_a: self.ln_a[k], two_r_red: self.trr[k] },
        }
    }

    /// Stores a record's history and shape in slot k.
    pub fn set(&mut self, k: usize, p: &Pair) {
        let h = &p.hist;
        (self.u[k], self.udot[k], self.fresh[k]) = (h.u, h.udot, !h.initialised);
        for c in 0..3 {
            self.fs[c][k] = h.fs_contact[c];
            self.np[c][k] = h.n_prev[c];
        }
        let s = &p.shape;
        (self.a[k], self.inv_a[k], self.ln_a[k], self.trr[k]) = (s.a, s.inv_a, s.ln_a, s.two_r_red);
    }

    /// Fills the kernel inputs of lanes 0..len from slots `start..start + len`:
    /// the body data, and the constants and histories unless the kernel reads
    /// those in place ([`in_place`], [`Self::hist`]).
    ///
    /// # Panics
    /// Without AVX-512 ([`on`] is then false and the pair stage never calls this).
    pub fn fill(&mut self, b: &mut Batch, start: usize, len: usize, bodies: &Bodies) {
        assert!(avx512(), "the SoA pair stage needs AVX-512");
        b.len = len;
        b.pre_gap = true;
        #[cfg(target_arch = "x86_64")]
        // SAFETY: the CPU has the features (checked above).
        unsafe {
            self.fill_bodies_avx512(b, start, len, bodies)
        };
        if !in_place() {
            self.fill_copies(b, start);
        }
    }

    /// The constants and histories of slots `start..` as the kernel reads them in place.
    pub fn hist(&self, start: usize) -> HistRef<'_> {
        HistRef {
            a: &self.a[start..],
            inv_a: &self.inv_a[start..],
            ln_a: &self.ln_a[start..],
            two_r_red: &self.trr[start..],
            u: &self.u[start..],
            udot: &self.udot[start..],
            fs: [&self.fs[0][start..], &self.fs[1][start..], &self.fs[2][start..]],
            n_prev: [&self.np[0][start..], &self.np[1][start..], &self.np[2][start..]],
            init: &self.fresh[start..],
        }
    }

    /// The history and constants of lanes 0..LANES: contiguous copies.
    fn fill_copies(&mut self, b: &mut Batch, start: usize) {
        let m = LANES;
        let r = start..start + m;
        b.a[..m].copy_from_slice(&self.a[r.clone()]);
        b.inv_a[..m].copy_from_slice(&self.inv_a[r.clone()]);
        b.ln_a[..m].copy_from_slice(&self.ln_a[r.clone()]);
        b.two_r_red[..m].copy_from_slice(&self.trr[r.clone()]);
        b.u[..m].copy_from_slice(&self.u[r.clone()]);
        b.udot[..m].copy_from_slice(&self.udot[r.clone()]);
        for c in 0..3 {
            b.fs[c][..m].copy_from_slice(&self.fs[c][r.clone()]);
            b.n_prev[c][..m].copy_from_slice(&self.np[c][r.clone()]);
        }
        b.init[..m].copy_from_slice(&self.fresh[r]);
    }

    /// [`Self::fill`]'s body data, eight lanes at a time (as `gather::reach_avx512` and `gather::fill_avx512`).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512dq,avx512vl,avx2,fma")]
    unsafe fn fill_bodies_avx512(&mut self, b: &mut Batch, start: usize, len: usize, bodies: &Bodies) {
        let Bodies { pos, radius, vel, spin, cell } = *bodies;
        use std::arch::x86_64::*;
        let nb = pos.len();
        assert!(radius.len() >= nb && vel.len() >= nb && spin.len() >= nb);
        let px = pos.as_ptr() as *const f64;
        let (vp, wp) = (vel.as_ptr() as *const f64, spin.as_ptr() as *const f64);
        let rp = radius.as_ptr();
        let three = _mm256_set1_epi32(3);
        let image = crate::gather::Image8::new(cell);
        let zero = _mm512_setzero_pd();
        let vnb = _mm256_set1_epi32(nb as i32);
        let cached = RADII.load(Ordering::Relaxed);
        let mut l = 0;
        while l < len {
            let k = start + l;
            let vi = _mm256_loadu_si256(self.i.as_ptr().add(k) as *const __m256i);
            let vj = _mm256_loadu_si256(self.j.as_ptr().add(k) as *const __m256i);
            let bad = _mm256_cmpge_epu32_mask(vi, vnb) | _mm256_cmpge_epu32_mask(vj, vnb);
            assert!(bad == 0, "pair names a body beyond the {nb} bodies");
            _mm256_storeu_si256(b.body[0].as_mut_ptr().add(l) as *mut __m256i, vi);
            _mm256_storeu_si256(b.body[1].as_mut_ptr().add(l) as *mut __m256i, vj);
            let (i3, j3) = (_mm256_mullo_epi32(vi, three), _mm256_mullo_epi32(vj, three));
            let g = |idx: __m256i, p: *const f64, c: usize| _mm512_i32gather_pd::<8>(idx, p.add(c));
            let [dx, dy, dz, shift] =
                image.separation(g(i3, px, 0), g(i3, px, 1), g(i3, px, 2), g(j3, px, 0), g(j3, px, 1), g(j3, px, 2));
            let dist2 =
                _mm512_add_pd(_mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy)), _mm512_mul_pd(dz, dz));
            let st = |dst: *mut f64, v: __m512d| _mm512_storeu_pd(dst.add(l), v);
            st(b.d[0].as_mut_ptr(), dx);
            st(b.d[1].as_mut_ptr(), dy);
            st(b.d[2].as_mut_ptr(), dz);
            // Radii: gathered once per set of arrays, then loaded (radii are positive).
            let (pr1, pr2) = (self.r1.as_mut_ptr().add(k), self.r2.as_mut_ptr().add(k));
            let (mut r1, mut r2) = (_mm512_loadu_pd(pr1), _mm512_loadu_pd(pr2));
            let new = if cached { _mm512_cmp_pd_mask::<_CMP_EQ_OQ>(r1, zero) } else { 0xff };
            if new != 0 {
                r1 = _mm512_mask_i32gather_pd::<8>(r1, new, vi, rp);
                r2 = _mm512_mask_i32gather_pd::<8>(r2, new, vj, rp);
                _mm512_storeu_pd(pr1, r1);
                _mm512_storeu_pd(pr2, r2);
            }
            st(b.r1.as_mut_ptr(), r1);
            st(b.r2.as_mut_ptr(), r2);
            // |d| and the gap as the kernel computes them (`Batch::pre_gap`).
            let dist = _mm512_sqrt_pd(dist2);
            st(b.dist.as_mut_ptr(), dist);
            st(b.gap.as_mut_ptr(), _mm512_sub_pd(_mm512_sub_pd(dist, r1), r2));
            st(b.shift.as_mut_ptr(), shift);
            crate::gather::kinematics8(b, l, 0xff, i3, j3, shift, vp, wp);
            // Constants of pairs that have none yet.
            let a = _mm512_loadu_pd(self.a.as_ptr().add(k));
            let unset = _mm512_cmp_pd_mask::<_CMP_EQ_OQ>(a, zero);
            if unset != 0 {
                for m in 0..8 {
                    if unset & (1 << m) != 0 {
                        let s = PairShape::new(b.r1[l + m], b.r2[l + m]);
                        let q = k + m;
                        (self.a[q], self.inv_a[q], self.ln_a[q], self.trr[q]) = (s.a, s.inv_a, s.ln_a, s.two_r_red);
                    }
                }
            }
            l += 8;
        }
    }

    /// [`Self::write_back`] eight lanes at a time with masked stores.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512dq,avx512vl,avx2,fma")]
    unsafe fn write_back_avx512(&mut self, b: &Batch, start: usize, len: usize) {
        use std::arch::x86_64::*;
        let zero = _mm512_setzero_pd();
        let mut l = 0;
        while l < len {
            let k = start + l;
            // Lanes of this group below len (the flags beyond it are stale).
            let live = if len - l >= 8 { 0xff } else { (1u8 << (len - l)) - 1 };
            let (act, scal) = (bools_to_bits(&b.active[l..]), bools_to_bits(&b.scalar[l..]));
            let fresh = bools_to_bits(&self.fresh[k..]);
            let (mw, mr) = (act & !scal & live, !act & !fresh & live);
            let put = |dst: &mut Vec<f64>, src: &[f64; LANES]| {
                let p = dst.as_mut_ptr().add(k);
                _mm512_mask_storeu_pd(p, mw, _mm512_loadu_pd(src.as_ptr().add(l)));
                // Resets are rare (a pair that just left the cutoff).
                if mr != 0 {
                    _mm512_mask_storeu_pd(p, mr, zero);
                }
            };
            put(&mut self.u, &b.u_new);
            put(&mut self.udot, &b.udot_new);
            for c in 0..3 {
                put(&mut self.fs[c], &b.f_ct[c]);
                put(&mut self.np[c], &b.n[c]);
            }
            if mw | mr != 0 {
                bits_to_bools((fresh & !(mw | mr)) | mr, &mut self.fresh[k..]);
            }
            l += 8;
        }
    }

    /// New histories of lanes 0..len (active, not scalar); inactive lanes reset.
    ///
    /// # Panics
    /// Without AVX-512.
    pub fn write_back(&mut self, b: &Batch, start: usize, len: usize) {
        assert!(avx512(), "the SoA pair stage needs AVX-512");
        #[cfg(target_arch = "x86_64")]
        // SAFETY: the CPU has the features; the arrays are padded to whole batches.
        unsafe {
            self.write_back_avx512(b, start, len)
        };
    }
}

#[cfg(test)]
mod tests {
    use crate::params::BoundaryKind;
    use crate::{Params, Simulation};

    /// Two copies of one sheared system, one on the records path and one on
    /// the arrays (the default): the same checkpoint bytes, bit for bit (the
    /// positions, velocities, spins, pair histories and every sample, so the
    /// sampling steps' virial too), with the checkpoint, a clone and a
    /// comparison taken while the arrays are live.
    #[test]
    fn soa_path_gives_the_same_bits() {
        if !super::avx512() {
            eprintln!("no AVX-512: the SoA pair stage does not run on this CPU");
            return;
        }
        for boundary in [BoundaryKind::Plates, BoundaryKind::LeesEdwards] {
            let p = Params {
                n: 400,
                lx: 10.0,
                lz: 10.0,
                phi: Some(0.5),
                seed: 5,
                boundary: Some(boundary),
                ..Params::default()
            };
            let mut a = Simulation::new(p.clone()).unwrap();
            // The preparation on the arrays (the Lees–Edwards one reads the virial at every step).
            while a.progress().phase == crate::Phase::Preparing {
                a.advance(200);
            }
            a.advance(300);
            // Both from the same bytes (a restored `Params` spells the default boundary as `None`).
            let bytes = a.checkpoint();
            let (mut a, mut b) = (Simulation::restore(&bytes).unwrap(), Simulation::restore(&bytes).unwrap());
            // The records, serial (a) and threaded (t: the records' threaded path).
            let mut t = Simulation::restore(&bytes).unwrap();
            t.set_threads(2);
            super::set_soa(false);
            a.advance(2000);
            t.advance(2000);
            super::set_soa(true);
            t.set_threads(1); // (the thread count is a parameter, hence in the checkpoint)
            assert!(a.checkpoint() == t.checkpoint(), "{boundary:?}: the records' threaded path differs");
            b.advance(1999);
            let c = b.clone();
            b.advance(1);
            assert!(b.pairs_live(), "the arrays should be live after a serial step");
            let bits = |s: &Simulation| {
                let q = s.particles();
                q.pos
                    .iter()
                    .chain(&q.vel)
                    .chain(&q.spin)
                    .flat_map(|v| [v.x, v.y, v.z])
                    .map(f64::to_bits)
                    .collect::<Vec<_>>()
            };
            assert!(bits(&a) == bits(&b), "{boundary:?}: the SoA path changed the trajectory");
            let (ca, cb) = (a.checkpoint(), b.checkpoint());
            let first = ca.iter().zip(&cb).position(|(x, y)| x != y);
            assert!(
                ca == cb,
                "{boundary:?}: the SoA path changed the state: lengths {} {}, first difference at byte {first:?}",
                ca.len(),
                cb.len()
            );
            let mut c = c;
            c.advance(1);
            assert!(c.checkpoint() == b.checkpoint(), "{boundary:?}: a clone taken on the arrays differs");
        }
    }
}

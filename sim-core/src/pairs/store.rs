//! The pair store ([`PairStore`]): the listed pairs (i < j, sorted) with
//! their histories, in two forms of the same list.
//!
//! - The records (`Vec<Pair>`): what the neighbour merge ([`PairStore::rebuild`]),
//!   the renumbering and the checkpoint read and write.
//! - The struct of arrays ([`SoaPairs`]): the one layout the pair stage runs
//!   on, built from the records after a rebuild and authoritative while it
//!   exists; [`PairStore::records`] writes it back first, and cloning,
//!   comparing and serialising see the records as they would be after that
//!   write-back (the checkpoint bytes do not depend on which form was live).
//!
//! The arrays come in chunks of [`CHUNK`] pairs (the threaded path's unit of
//! work), in batches of [`LANES`] pairs, the pairs predicted in asperity
//! contact first within each batch ([`SoaChunk::from_pairs`]).

use crate::laws::{PairHistory, PairShape};
use crate::state::V3;
use serde::{Deserialize, Serialize};

/// Pairs per batch of the arrays (and lanes of the kernel's outputs, ≈ 30 kB),
/// a multiple of every lane width.
pub(crate) const LANES: usize = 128;
const _: () = assert!(LANES % 8 == 0);

/// A pair whose film gap is below `CONTACT_SPLIT` ε when the arrays are
/// built is placed among its batch's first lanes. The prediction only
/// decides where a lane sits, never its result (results are added in list
/// order), so it cannot change the bits.
pub(crate) const CONTACT_SPLIT: f64 = 1.5;

/// One entry of the pair store: a pair (i < j) within the neighbour reach and its history.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Pair {
    /// Lower index.
    pub i: u32,
    /// Higher index.
    pub j: u32,
    /// History of the laws (film gap, tangential spring …).
    pub hist: PairHistory,
    /// Radius-only constants of the laws, filled by the pair stage on first
    /// use. A cache: not serialised (a restored store refills it with the
    /// same values) and ignored by `==`.
    #[serde(skip)]
    pub shape: PairShape,
}

impl PartialEq for Pair {
    fn eq(&self, other: &Self) -> bool {
        self.i == other.i && self.j == other.j && self.hist == other.hist
    }
}

/// The pair store: sorted by (i, j), rebuilt by the neighbour stage; histories
/// of pairs present before and after a rebuild are carried over (merge on the
/// sorted keys, so the order, and hence the summation order, is canonical).
/// Swapping i and j never happens: i < j always.
///
/// Two forms of the same list: the records (`Vec<Pair>`, what the neighbour
/// merge, the renumbering and the checkpoint use) and, while the pair stage
/// runs on it, a struct of arrays in the same order ([`SoaPairs`]). At most one is
/// authoritative: [`PairStore::records`] writes the arrays back first, and
/// cloning, comparing and serialising see the records as they would be after
/// that write-back (the checkpoint bytes do not depend on which form was live).
#[derive(Debug, Default, Deserialize)]
pub struct PairStore {
    /// Pairs sorted by (i, j); stale while `soa` is `Some`.
    pairs: Vec<Pair>,
    /// The struct-of-arrays form, authoritative when present.
    #[serde(skip)]
    soa: Option<SoaPairs>,
}

impl Clone for PairStore {
    fn clone(&self) -> Self {
        PairStore { pairs: self.synced().into_owned(), soa: None }
    }
}

impl PartialEq for PairStore {
    fn eq(&self, other: &Self) -> bool {
        self.synced() == other.synced()
    }
}

impl Serialize for PairStore {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        // The layout the derive gives a struct with the one field `pairs`.
        #[derive(Serialize)]
        #[serde(rename = "PairStore")]
        struct Wire<'a> {
            pairs: &'a [Pair],
        }
        Wire { pairs: &self.synced() }.serialize(s)
    }
}

impl PairStore {
    /// Number of listed pairs.
    pub fn len(&self) -> usize {
        self.soa.as_ref().map_or(self.pairs.len(), |s| s.n)
    }

    /// Whether no pair is listed.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The records, up to date (the arrays written back and dropped).
    pub fn records(&mut self) -> &mut [Pair] {
        if let Some(s) = self.soa.take() {
            s.sync_back(&mut self.pairs);
        }
        &mut self.pairs
    }

    /// Calls `f(i, j, u, initialised)` for every listed pair, in list order,
    /// from whichever form is live (read only: the arrays stay live). For the
    /// time step's per-body sums ([`crate::timestep`]).
    pub(crate) fn for_each_film(&self, mut f: impl FnMut(u32, u32, f64, bool)) {
        match &self.soa {
            Some(s) => {
                for c in &s.chunks {
                    for &k in &c.slot_of[..c.n] {
                        let k = k as usize;
                        f(c.i[k], c.j[k], c.u[k], !c.fresh[k]);
                    }
                }
            }
            None => self.pairs.iter().for_each(|p| f(p.i, p.j, p.hist.u, p.hist.initialised)),
        }
    }

    /// The struct-of-arrays form, built from the records if it is not live
    /// (pairs with a film gap below `split` placed as contacts, [`SoaPairs::from_pairs`]).
    pub(crate) fn arrays(&mut self, split: f64) -> &mut SoaPairs {
        let pairs = &self.pairs;
        self.soa.get_or_insert_with(|| SoaPairs::from_pairs(pairs, split))
    }

    /// The records as they are after a write-back, without changing the store.
    fn synced(&self) -> std::borrow::Cow<'_, [Pair]> {
        match &self.soa {
            None => std::borrow::Cow::Borrowed(&self.pairs),
            Some(s) => {
                let mut p = self.pairs.clone();
                s.sync_back(&mut p);
                std::borrow::Cow::Owned(p)
            }
        }
    }

    /// Renumbers the bodies of every pair through `new_of_old` (bodies not
    /// renumbered map to themselves), keeping i < j: a swapped pair negates
    /// the vectors of its history that point from 1 to 2 or act on 1
    /// (`PairHistory::swap`). The store is then re-sorted.
    pub fn renumber(&mut self, new_of_old: &[u32]) {
        self.records();
        let map = |k: u32| new_of_old.get(k as usize).copied().unwrap_or(k);
        for p in &mut self.pairs {
            let (i, j) = (map(p.i), map(p.j));
            if i < j {
                (p.i, p.j) = (i, j);
            } else {
                (p.i, p.j) = (j, i);
                p.hist.swap();
            }
        }
        self.pairs.sort_by_key(|p| (p.i, p.j));
    }

    /// Replaces the pair set by `keys` (sorted, unique, i < j), keeping the
    /// histories of pairs already present.
    pub fn rebuild(&mut self, keys: &[(u32, u32)]) {
        self.records();
        let old = std::mem::take(&mut self.pairs);
        let mut it = old.into_iter().peekable();
        let mut out = Vec::with_capacity(keys.len());
        for &(i, j) in keys {
            while let Some(p) = it.peek() {
                if (p.i, p.j) < (i, j) {
                    it.next();
                } else {
                    break;
                }
            }
            let hist = match it.peek() {
                Some(p) if (p.i, p.j) == (i, j) => it.next().map(|p| p.hist).unwrap_or_else(PairHistory::new),
                _ => PairHistory::new(),
            };
            out.push(Pair { i, j, hist, shape: PairShape::UNSET });
        }
        self.pairs = out;
    }
}

/// The pair store as a struct of arrays: consecutive runs of [`CHUNK`] pairs
/// of the list, one [`SoaChunk`] each (the unit of work of the threaded path).
#[derive(Debug, Default)]
pub(crate) struct SoaPairs {
    /// Number of pairs.
    pub n: usize,
    /// Pairs `c·CHUNK ..` of the list in chunk c.
    pub chunks: Vec<SoaChunk>,
}

/// Pairs per [`SoaChunk`]: eight batches.
pub(crate) const CHUNK: usize = 8 * LANES;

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
/// order. The kernel skips the tangential contact law in a group of lanes
/// with no contact, so grouping the contacts saves that work in the other
/// groups. `slot_of[r]` is the slot of the r-th pair of the list: results
/// are added in list order through it, so the placement never changes the bits.
#[derive(Debug, Default)]
pub(crate) struct SoaChunk {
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
    /// gap, units of a).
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
        for (b, chunk) in pairs.chunks(LANES).enumerate() {
            let base = b * LANES;
            let dst = &mut rank_of[base..base + chunk.len()];
            dst.sort_by_key(|&r| group(&pairs[r as usize]));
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

    /// The pair in slot k as a record.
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
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rebuild_keeps_histories_of_surviving_pairs() {
        let mut s = PairStore::default();
        s.rebuild(&[(0, 1), (0, 2), (3, 4)]);
        s.pairs[0].hist.u = 0.5;
        s.pairs[2].hist.u = 0.7;
        s.rebuild(&[(0, 1), (1, 2), (3, 4), (5, 6)]);
        let keys: Vec<_> = s.pairs.iter().map(|p| (p.i, p.j)).collect();
        assert_eq!(keys, vec![(0, 1), (1, 2), (3, 4), (5, 6)]);
        assert_eq!(s.pairs[0].hist.u, 0.5);
        assert_eq!(s.pairs[2].hist.u, 0.7);
        assert_eq!(s.pairs[1].hist, PairHistory::new());
    }

    #[test]
    fn renumbering_keeps_histories_and_swaps_their_vectors() {
        let mut s = PairStore::default();
        s.rebuild(&[(0, 1), (1, 2), (2, 5)]);
        s.pairs[0].hist.fs_contact = V3::new(1.0, 0.0, 0.0);
        s.pairs[0].hist.n_prev = V3::new(0.0, 1.0, 0.0);
        s.pairs[0].hist.u = 0.3;
        s.pairs[2].hist.u = 0.9;
        // 0 ↔ 2 exchanged, 1 stays; 5 is beyond the map (a plate sphere).
        s.renumber(&[2, 1, 0]);
        let keys: Vec<_> = s.pairs.iter().map(|p| (p.i, p.j)).collect();
        assert_eq!(keys, vec![(0, 1), (0, 5), (1, 2)]);
        let swapped = &s.pairs[2].hist; // old (0, 1) is now (2, 1) → (1, 2), swapped
        assert_eq!(swapped.u, 0.3);
        assert_eq!(swapped.fs_contact, V3::new(-1.0, 0.0, 0.0));
        assert_eq!(swapped.n_prev, V3::new(0.0, -1.0, 0.0));
        assert_eq!(s.pairs[1].hist.u, 0.9); // old (2, 5) → (0, 5), not swapped
    }
}

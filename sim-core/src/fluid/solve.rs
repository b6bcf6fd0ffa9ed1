//! The pore-pressure system A p = b by sparse Cholesky
//! ([`super::network::PressureSolver::Cholesky`], the default): assembled and
//! factorised once per triangulation, one forward and back substitution per
//! step. The iterative alternative is [`super::amg`].
//!
//! **Why `faer`.** A is a symmetric M-matrix with at most five non-zeros per
//! row (a pore and its four neighbours), 6–7 pores per sphere. `faer`'s sparse
//! Cholesky takes a fill-reducing ordering and picks a simplicial or
//! supernodal factor; `nalgebra-sparse`'s has no fill-reducing ordering (about
//! 250× slower on 33 000 pores), and `sprs-ldl` is LGPL. `faer` is built
//! without its `rayon` feature: a worker runs one simulation per core, so the
//! factor and the solve are serial.
//!
//! **Ordering.** The pores are a 3D mesh, on which a nested dissection orders
//! with much less fill than minimum degree. [`nested_dissection`] is a
//! geometric one: the pores are split at the median of their centres along the
//! longest extent of the part, the pores of one half adjacent to the other
//! half are the separator (ordered last), recursively down to parts of
//! [`ND_LEAF`] pores. Without coordinates, `faer`'s AMD orders.

use crate::state::V3;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::perm::PermRef;
use faer::sparse::linalg::cholesky::{factorize_symbolic_cholesky, LltRef, SymbolicCholesky, SymmetricOrdering};
use faer::sparse::{SparseColMat, Triplet};
use faer::{Conj, MatMut, Par, Side};

/// Parts of at most this many pores are not split further.
pub const ND_LEAF: usize = 64;

/// Errors of the factorisation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolveError {
    /// The matrix could not be built or analysed.
    #[error("pore-pressure system: {0}")]
    Build(String),
    /// Not positive definite even after the regularisation.
    #[error("pore-pressure system of {0} pores is not positive definite")]
    NotPositive(usize),
}

/// A factorised symmetric positive definite system.
pub struct Factor {
    n: usize,
    symbolic: SymbolicCholesky<u32>,
    values: Vec<f64>,
    solve_mem: std::cell::RefCell<MemBuffer>,
    /// Whether a diagonal shift was needed (see [`Factor::new`]).
    pub regularised: bool,
}

fn build_err(e: impl std::fmt::Debug) -> SolveError {
    SolveError::Build(format!("{e:?}"))
}

impl Factor {
    /// Factorises the n × n matrix with diagonal `diag` and off-diagonal
    /// entries `off` (i, j, value), each unordered pair once (duplicates add),
    /// ordered by [`nested_dissection`] of `coords` when given (else AMD).
    /// If the factorisation fails (a part of the network with no drained or
    /// pinned pore), it is retried once with 10⁻¹⁰ × the mean diagonal added to
    /// every diagonal entry, a fluid compressibility too small to change the
    /// pressures of a connected network, and [`Factor::regularised`] says so.
    pub fn new(diag: &[f64], off: &[(u32, u32, f64)], coords: Option<&[V3]>) -> Result<Factor, SolveError> {
        let n = diag.len();
        let matrix = |shift: f64| -> Result<SparseColMat<u32, f64>, SolveError> {
            let mut t: Vec<Triplet<u32, u32, f64>> = Vec::with_capacity(n + off.len());
            for (i, &d) in diag.iter().enumerate() {
                t.push(Triplet::new(i as u32, i as u32, d + shift));
            }
            for &(i, j, v) in off {
                // The lower triangle (row ≥ column) is the side given.
                t.push(Triplet::new(i.max(j), i.min(j), v));
            }
            SparseColMat::<u32, f64>::try_new_from_triplets(n, n, &t).map_err(build_err)
        };
        let a = matrix(0.0)?;
        let fwd: Vec<u32>;
        let inv: Vec<u32>;
        let ordering = match coords {
            Some(c) if n > ND_LEAF => {
                fwd = nested_dissection(c, off);
                let mut i = vec![0u32; n];
                for (k, &f) in fwd.iter().enumerate() {
                    i[f as usize] = k as u32;
                }
                inv = i;
                SymmetricOrdering::Custom(PermRef::new_checked(&fwd, &inv, n))
            }
            _ => SymmetricOrdering::Amd,
        };
        let symbolic =
            factorize_symbolic_cholesky(a.symbolic(), Side::Lower, ordering, Default::default()).map_err(build_err)?;
        let mut values = vec![0.0; symbolic.len_val()];
        let mut mem = MemBuffer::new(symbolic.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default()));
        let mut numeric = |a: &SparseColMat<u32, f64>, values: &mut [f64]| {
            symbolic
                .factorize_numeric_llt(
                    values,
                    a.as_ref(),
                    Side::Lower,
                    Default::default(),
                    Par::Seq,
                    MemStack::new(&mut mem),
                    Default::default(),
                )
                .is_ok()
        };
        let mut regularised = false;
        if !numeric(&a, &mut values) {
            let mean = diag.iter().sum::<f64>() / n.max(1) as f64;
            if !numeric(&matrix(1e-10 * mean)?, &mut values) {
                return Err(SolveError::NotPositive(n));
            }
            regularised = true;
        }
        let solve_mem = std::cell::RefCell::new(MemBuffer::new(symbolic.solve_in_place_scratch::<f64>(1, Par::Seq)));
        Ok(Factor { n, symbolic, values, solve_mem, regularised })
    }

    /// Entries of the factor L.
    pub fn nnz(&self) -> usize {
        self.values.len()
    }

    /// Solves A x = b in place (`b` becomes x).
    pub fn solve(&self, b: &mut [f64]) {
        assert_eq!(b.len(), self.n);
        let m = MatMut::from_column_major_slice_mut(b, self.n, 1);
        let mut mem = self.solve_mem.borrow_mut();
        LltRef::new(&self.symbolic, &self.values).solve_in_place_with_conj(
            Conj::No,
            m,
            Par::Seq,
            MemStack::new(&mut mem),
        );
    }
}

/// A nested-dissection order of the n = `coords.len()` unknowns of a graph
/// with edges `off` (module docs): `order[k]` is the unknown eliminated k-th.
pub fn nested_dissection(coords: &[V3], off: &[(u32, u32, f64)]) -> Vec<u32> {
    let n = coords.len();
    // Adjacency in compressed rows.
    let mut start = vec![0usize; n + 1];
    for &(i, j, _) in off {
        if i != j {
            start[i as usize + 1] += 1;
            start[j as usize + 1] += 1;
        }
    }
    for k in 0..n {
        start[k + 1] += start[k];
    }
    let mut fill = start.clone();
    let mut adj = vec![0u32; start[n]];
    for &(i, j, _) in off {
        if i != j {
            adj[fill[i as usize]] = j;
            fill[i as usize] += 1;
            adj[fill[j as usize]] = i;
            fill[j as usize] += 1;
        }
    }
    let mut side = vec![0u32; n];
    let mut stamp = 0u32;
    let mut order = Vec::with_capacity(n);
    let mut ids: Vec<u32> = (0..n as u32).collect();
    dissect(&mut ids, coords, &start, &adj, &mut side, &mut stamp, &mut order);
    order
}

/// Orders `ids` into `order` (see [`nested_dissection`]); `side` marks, per
/// unknown, the stamp of the half it was put in (2s: first half, 2s + 1: second).
fn dissect(
    ids: &mut [u32],
    coords: &[V3],
    start: &[usize],
    adj: &[u32],
    side: &mut [u32],
    stamp: &mut u32,
    order: &mut Vec<u32>,
) {
    if ids.len() <= ND_LEAF {
        order.extend_from_slice(ids);
        return;
    }
    let (mut lo, mut hi) = (V3::repeat(f64::INFINITY), V3::repeat(f64::NEG_INFINITY));
    for &i in ids.iter() {
        lo = lo.inf(&coords[i as usize]);
        hi = hi.sup(&coords[i as usize]);
    }
    let axis = (hi - lo).imax();
    let mid = ids.len() / 2;
    ids.select_nth_unstable_by(mid, |&a, &b| coords[a as usize][axis].total_cmp(&coords[b as usize][axis]));
    *stamp += 1;
    let (first, second) = (2 * *stamp, 2 * *stamp + 1);
    for (k, &i) in ids.iter().enumerate() {
        side[i as usize] = if k < mid { first } else { second };
    }
    // Separator: the first half's unknowns with a neighbour in the second half.
    let (a, b) = ids.split_at_mut(mid);
    let mut sep = vec![];
    let mut rest = Vec::with_capacity(a.len());
    for &i in a.iter() {
        let i_ = i as usize;
        if adj[start[i_]..start[i_ + 1]].iter().any(|&j| side[j as usize] == second) {
            sep.push(i);
        } else {
            rest.push(i);
        }
    }
    let mut b = b.to_vec();
    dissect(&mut rest, coords, start, adj, side, stamp, order);
    dissect(&mut b, coords, start, adj, side, stamp, order);
    order.extend_from_slice(&sep);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 1D chain with a grounded end against its exact solution.
    #[test]
    fn chain_with_a_grounded_end() {
        let n = 200;
        // Conductance 1 between neighbours, the last pore coupled to p = 0 by 1.
        let mut diag = vec![2.0; n];
        diag[0] = 1.0;
        let off: Vec<(u32, u32, f64)> = (0..n - 1).map(|i| (i as u32, i as u32 + 1, -1.0)).collect();
        let coords: Vec<V3> = (0..n).map(|i| V3::new(i as f64, 0.0, 0.0)).collect();
        for c in [None, Some(coords.as_slice())] {
            let f = Factor::new(&diag, &off, c).unwrap();
            assert!(!f.regularised);
            // A unit source in the first pore: p_k = n − k.
            let mut b = vec![0.0; n];
            b[0] = 1.0;
            f.solve(&mut b);
            for (k, p) in b.iter().enumerate() {
                assert!((p - (n - k) as f64).abs() < 1e-8, "{k} {p}");
            }
        }
    }

    #[test]
    fn nested_dissection_is_a_permutation() {
        let m = 12;
        let idx = |i: usize, j: usize, k: usize| (i * m + j) * m + k;
        let mut coords = vec![V3::zeros(); m * m * m];
        let mut off = vec![];
        for i in 0..m {
            for j in 0..m {
                for k in 0..m {
                    coords[idx(i, j, k)] = V3::new(i as f64, j as f64, k as f64);
                    if i + 1 < m {
                        off.push((idx(i, j, k) as u32, idx(i + 1, j, k) as u32, -1.0));
                    }
                    if j + 1 < m {
                        off.push((idx(i, j, k) as u32, idx(i, j + 1, k) as u32, -1.0));
                    }
                    if k + 1 < m {
                        off.push((idx(i, j, k) as u32, idx(i, j, k + 1) as u32, -1.0));
                    }
                }
            }
        }
        let mut o = nested_dissection(&coords, &off);
        o.sort_unstable();
        assert_eq!(o, (0..(m * m * m) as u32).collect::<Vec<_>>());
    }

    #[test]
    fn a_floating_network_is_regularised_and_says_so() {
        let diag = vec![1.0, 1.0];
        let f = Factor::new(&diag, &[(0, 1, -1.0)], None).unwrap();
        assert!(f.regularised);
    }
}

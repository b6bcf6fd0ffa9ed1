//! The pore-pressure system A p = b: assembled and factorised once per
//! triangulation, one forward and back substitution per step.
//!
//! **Why `faer`.** A is a symmetric M-matrix with at most five non-zeros per
//! row (a pore and its four neighbours), 6–7 pores per sphere. `faer`'s sparse
//! Cholesky orders it by AMD and picks a simplicial or supernodal factor;
//! `nalgebra-sparse`'s has no fill-reducing ordering (about 250× slower on
//! 33 000 pores), and `sprs-ldl` is LGPL. `faer` is built without its `rayon`
//! feature: a worker runs one simulation per core, so the solve is serial.

use faer::linalg::solvers::SolveCore;
use faer::sparse::linalg::solvers::{Llt, SymbolicLlt};
use faer::sparse::{SparseColMat, Triplet};
use faer::{Conj, MatMut, Side};

/// Errors of the factorisation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolveError {
    /// The matrix could not be built (index out of range).
    #[error("pore-pressure system: {0}")]
    Build(String),
    /// Not positive definite even after the regularisation.
    #[error("pore-pressure system of {0} pores is not positive definite")]
    NotPositive(usize),
}

/// A factorised symmetric positive definite system.
pub struct Factor {
    n: usize,
    llt: Llt<u32, f64>,
    /// Whether a diagonal shift was needed (see [`Factor::new`]).
    pub regularised: bool,
}

impl Factor {
    /// Factorises the n × n matrix with diagonal `diag` and off-diagonal
    /// entries `off` (i, j, value), each unordered pair once (duplicates add).
    /// If the factorisation fails (a part of the network with no drained or
    /// pinned pore), it is retried once with 10⁻¹⁰ × the mean diagonal added to
    /// every diagonal entry, a fluid compressibility too small to change the
    /// pressures of a connected network, and [`Factor::regularised`] says so.
    pub fn new(diag: &[f64], off: &[(u32, u32, f64)]) -> Result<Factor, SolveError> {
        let n = diag.len();
        let attempt = |shift: f64| -> Result<Option<Llt<u32, f64>>, SolveError> {
            let mut t: Vec<Triplet<u32, u32, f64>> = Vec::with_capacity(n + off.len());
            for (i, &d) in diag.iter().enumerate() {
                t.push(Triplet::new(i as u32, i as u32, d + shift));
            }
            for &(i, j, v) in off {
                // The lower triangle (row ≥ column) is the side given.
                t.push(Triplet::new(i.max(j), i.min(j), v));
            }
            let a = SparseColMat::<u32, f64>::try_new_from_triplets(n, n, &t)
                .map_err(|e| SolveError::Build(format!("{e:?}")))?;
            let symbolic =
                SymbolicLlt::try_new(a.symbolic(), Side::Lower).map_err(|e| SolveError::Build(format!("{e:?}")))?;
            Ok(Llt::try_new_with_symbolic(symbolic, a.as_ref(), Side::Lower).ok())
        };
        if let Some(llt) = attempt(0.0)? {
            return Ok(Factor::wrap(n, llt, false));
        }
        let mean = diag.iter().sum::<f64>() / n.max(1) as f64;
        match attempt(1e-10 * mean)? {
            Some(llt) => Ok(Factor::wrap(n, llt, true)),
            None => Err(SolveError::NotPositive(n)),
        }
    }

    fn wrap(n: usize, llt: Llt<u32, f64>, regularised: bool) -> Factor {
        Factor { n, llt, regularised }
    }

    /// Solves A x = b in place (`b` becomes x).
    pub fn solve(&self, b: &mut [f64]) {
        assert_eq!(b.len(), self.n);
        let m = MatMut::from_column_major_slice_mut(b, self.n, 1);
        self.llt.solve_in_place_with_conj(Conj::No, m);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 1D chain with a grounded end against its exact solution.
    #[test]
    fn chain_with_a_grounded_end() {
        let n = 50;
        // Conductance 1 between neighbours, pore 0 coupled to p = 0 by 1.
        let mut diag = vec![2.0; n];
        diag[n - 1] = 1.0;
        let off: Vec<(u32, u32, f64)> = (0..n - 1).map(|i| (i as u32, i as u32 + 1, -1.0)).collect();
        let f = Factor::new(&diag, &off).unwrap();
        assert!(!f.regularised);
        // A unit source in the last pore: p_k = k + 1.
        let mut b = vec![0.0; n];
        b[n - 1] = 1.0;
        f.solve(&mut b);
        for (k, p) in b.iter().enumerate() {
            assert!((p - (k as f64 + 1.0)).abs() < 1e-9, "{k} {p}");
        }
    }

    #[test]
    fn a_floating_network_is_regularised_and_says_so() {
        let diag = vec![1.0, 1.0];
        let f = Factor::new(&diag, &[(0, 1, -1.0)]).unwrap();
        assert!(f.regularised);
    }
}

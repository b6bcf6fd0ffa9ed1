//! Algebraic multigrid (AMG) as the preconditioner of a conjugate gradient
//! (PCG) for the pore-pressure system A p = b: set up once per triangulation,
//! a few iterations per step from the previous step's pressures.
//!
//! **Why an alternative to Cholesky.** The sparse Cholesky factor of a 3D mesh
//! of n pores has O(n^{4/3}) entries even with a nested dissection (10⁷ at
//! 31 000 pores, 80 MB), so one substitution streams it from memory twice and
//! its cost per step grows faster than n, and the factorisation costs more than
//! the rest of the network's build (0.46 s of 0.53 s at N = 5000 spheres). The
//! AMG hierarchy has ≈ 2.4 × the entries of A (≈ 12 per pore), is set up in a
//! tenth of the factor's time. But a PCG iteration costs ≈ 2 ms at 31 000
//! pores (one core), and it takes 15 iterations from zero to 10⁻⁸ and still
//! 10–13 from the previous step's pressures (the warm start removes only the
//! 2–3 decades by which the right-hand side changed), so that per step it is
//! slower than the substitution at N ≤ 5000 (`examples/fluid_rate.rs`, `sweep
//! bench`), which is why [`super::network::PressureSolver`] defaults to
//! Cholesky.
//!
//! **Hierarchy:** classical (Ruge–Stüben) AMG, Ruge & Stüben 1987, *Algebraic
//! multigrid*, in *Multigrid Methods* (SIAM), and Stüben 2001, *A review of
//! algebraic multigrid*, J. Comput. Appl. Math. 128 (§A.7: coarsening, direct
//! interpolation). On each level:
//! 1. *Strength.* j strongly influences i if −a_ij ≥ θ max_{k≠i} (−a_ik),
//!    θ = [`THETA`]: relative to each pore's own largest conductance, so that
//!    a pore follows its well-conducting neighbours whatever the absolute value
//!    of its conductances (they span 10⁶). A row without off-diagonal entries
//!    (the pinned pore) is isolated: an F-point interpolated from nothing,
//!    solved exactly by the smoother.
//! 2. *C/F splitting* (the first pass of Ruge–Stüben): repeatedly the free
//!    point that strongly influences the most free points (λ_i = |S_iᵀ|, F
//!    points counting twice) becomes a C-point, the free points it strongly
//!    influences F-points; every F-point has a strong C-neighbour.
//! 3. *Direct interpolation.* An F-point i takes from its strong C-neighbours
//!    P_i: e_i = Σ_{j∈P_i} w_ij e_j, w_ij = −α_i a_ij / (a_ii + Σ_{k≠i} a_ik⁺),
//!    α_i = Σ_{k≠i} a_ik⁻ / Σ_{j∈P_i} a_ij⁻ (⁻, ⁺: the negative, positive
//!    entries; the positive ones lumped into the diagonal). Weights follow the
//!    conductances, so that a pore joined to another by a clamped 10² × median
//!    facet (a sliver, whose power centres nearly coincide) follows it.
//! 4. *Coarse matrix* A_c = Pᵀ A P (Galerkin): symmetric positive definite
//!    when A is.
//!
//! down to at most [`COARSE_SIZE`] unknowns, where a dense Cholesky solves.
//! Smoothed aggregation (Vaněk, Mandel & Brezina 1996, *Algebraic multigrid by
//! smoothed aggregation for second and fourth order elliptic problems*,
//! Computing 56) is not used: on these networks it needs 28–60 PCG iterations
//! to 10⁻⁸ (strength |a_ij| ≥ θ √(a_ii a_jj) or θ max, θ = 0.04–0.5, one
//! Jacobi step on the filtered matrix; plain aggregation more), against 10–16
//! here: one Jacobi step of the tentative prolongator does not follow
//! conductances that jump by 10³ between neighbouring facets.
//!
//! **Cycle.** A V-cycle with one forward Gauss–Seidel sweep before the coarse
//! correction and one backward sweep after it: the preconditioner is then a
//! symmetric positive definite operator, as CG needs.
//!
//! **Singular parts.** A part of the network with neither a reservoir nor the
//! pinned pore (no row of it has a diagonal above its off-diagonal sum) makes
//! A singular; as [`super::solve::Factor`] does, 10⁻¹⁰ × the mean diagonal is
//! then added to every diagonal entry and [`Amg::regularised`] says so.
//!
//! Units: A in conductance (flux per pressure, [a³/(ηγ̇)·γ̇/ηγ̇] = [a³/η]), b
//! in volume rate [a³γ̇], p in [ηγ̇]; the tolerance is relative and unitless
//! (‖b − A p‖₂ ≤ tol ‖b‖₂).

use super::solve::SolveError;
use std::cell::{Cell, RefCell};

/// The strength threshold θ (0.25 in 2D, 0.5 usual in 3D; 0.5 took 10.5 PCG
/// iterations per warm solve at N = 5000 against 13.7 with 0.25).
pub const THETA: f64 = 0.5;
/// Levels of at most this many unknowns are solved by a dense Cholesky.
pub const COARSE_SIZE: usize = 400;
/// Most levels of the hierarchy.
pub const MAX_LEVELS: usize = 16;
/// Most PCG iterations of one solve.
pub const MAX_ITERATIONS: usize = 300;

const NONE: u32 = u32::MAX;

/// A sparse matrix in compressed rows.
#[derive(Clone, Debug, Default)]
pub struct Csr {
    /// Rows.
    pub rows: usize,
    /// Columns.
    pub cols: usize,
    /// Row i's entries are `col[start[i]..start[i + 1]]`, `val[..]`.
    pub start: Vec<usize>,
    /// Column indices.
    pub col: Vec<u32>,
    /// Values.
    pub val: Vec<f64>,
}

impl Csr {
    /// The symmetric n × n matrix of diagonal `diag` and off-diagonal entries
    /// `off` (i, j, a_ij), each unordered pair once (duplicates add); columns
    /// sorted in each row.
    pub fn symmetric(diag: &[f64], off: &[(u32, u32, f64)]) -> Csr {
        let n = diag.len();
        let mut t: Vec<(u32, u32, f64)> = Vec::with_capacity(n + 2 * off.len());
        t.extend(diag.iter().enumerate().map(|(i, &d)| (i as u32, i as u32, d)));
        for &(i, j, v) in off {
            t.push((i, j, v));
            t.push((j, i, v));
        }
        t.sort_unstable_by_key(|e| (e.0, e.1));
        let mut m = Csr { rows: n, cols: n, start: Vec::with_capacity(n + 1), col: vec![], val: vec![] };
        m.start.push(0);
        let mut k = 0;
        for i in 0..n as u32 {
            let first = m.col.len();
            while k < t.len() && t[k].0 == i {
                let (_, j, v) = t[k];
                if m.col.len() > first && *m.col.last().unwrap() == j {
                    *m.val.last_mut().unwrap() += v;
                } else {
                    m.col.push(j);
                    m.val.push(v);
                }
                k += 1;
            }
            m.start.push(m.col.len());
        }
        m
    }

    /// Stored entries.
    pub fn nnz(&self) -> usize {
        self.col.len()
    }

    #[inline]
    fn row(&self, i: usize) -> (&[u32], &[f64]) {
        let r = self.start[i]..self.start[i + 1];
        (&self.col[r.clone()], &self.val[r])
    }

    /// The diagonal.
    pub fn diagonal(&self) -> Vec<f64> {
        (0..self.rows)
            .map(|i| {
                let (c, v) = self.row(i);
                c.iter().zip(v).filter(|(&j, _)| j as usize == i).map(|(_, v)| v).sum()
            })
            .collect()
    }

    /// Σ_j a_ij x_j (the caller asserts `x.len() >= self.cols` and `i < self.rows`).
    #[inline(always)]
    fn row_dot(&self, i: usize, x: &[f64]) -> f64 {
        debug_assert!(i < self.rows && x.len() >= self.cols);
        // SAFETY: `start` has rows + 1 non-decreasing entries ending at nnz and
        // every column is < cols (the constructors' invariant, `check`), and
        // x has at least cols entries.
        unsafe {
            let (s, e) = (*self.start.get_unchecked(i), *self.start.get_unchecked(i + 1));
            let mut sum = 0.0;
            for k in s..e {
                sum += self.val.get_unchecked(k) * x.get_unchecked(*self.col.get_unchecked(k) as usize);
            }
            sum
        }
    }

    /// Panics unless the structure is valid (what [`Csr::row_dot`] relies on).
    fn check(&self) {
        assert_eq!(self.start.len(), self.rows + 1);
        assert!(self.start[0] == 0 && self.start.windows(2).all(|w| w[0] <= w[1]));
        assert!(self.start[self.rows] == self.col.len() && self.col.len() == self.val.len());
        assert!(self.col.iter().all(|&j| (j as usize) < self.cols));
    }

    /// y = A x.
    pub fn mul(&self, x: &[f64], y: &mut [f64]) {
        assert!(x.len() >= self.cols && y.len() == self.rows);
        for (i, y) in y.iter_mut().enumerate() {
            *y = self.row_dot(i, x);
        }
    }

    /// y += A x.
    fn mul_add(&self, x: &[f64], y: &mut [f64]) {
        assert!(x.len() >= self.cols && y.len() == self.rows);
        for (i, y) in y.iter_mut().enumerate() {
            *y += self.row_dot(i, x);
        }
    }

    /// r = b − A x.
    fn residual(&self, b: &[f64], x: &[f64], r: &mut [f64]) {
        assert!(x.len() >= self.cols && r.len() == self.rows && b.len() == self.rows);
        for (i, r) in r.iter_mut().enumerate() {
            *r = b[i] - self.row_dot(i, x);
        }
    }

    /// One Gauss–Seidel sweep in increasing (`forward`) or decreasing row order.
    fn gauss_seidel(&self, inv_diag: &[f64], b: &[f64], x: &mut [f64], forward: bool) {
        assert!(x.len() >= self.cols && b.len() == self.rows && inv_diag.len() == self.rows);
        let mut relax = |i: usize| {
            let s = self.row_dot(i, x);
            x[i] += (b[i] - s) * inv_diag[i];
        };
        if forward {
            (0..self.rows).for_each(&mut relax);
        } else {
            (0..self.rows).rev().for_each(&mut relax);
        }
    }

    /// The transpose.
    pub fn transpose(&self) -> Csr {
        let mut start = vec![0usize; self.cols + 1];
        for &j in &self.col {
            start[j as usize + 1] += 1;
        }
        for k in 0..self.cols {
            start[k + 1] += start[k];
        }
        let mut fill = start.clone();
        let (mut col, mut val) = (vec![0u32; self.nnz()], vec![0.0; self.nnz()]);
        for i in 0..self.rows {
            let (c, v) = self.row(i);
            for (&j, &a) in c.iter().zip(v) {
                let k = &mut fill[j as usize];
                col[*k] = i as u32;
                val[*k] = a;
                *k += 1;
            }
        }
        Csr { rows: self.cols, cols: self.rows, start, col, val }
    }

    /// The product A B (Gustavson's row-by-row accumulation; columns sorted).
    pub fn matmul(&self, b: &Csr) -> Csr {
        assert_eq!(self.cols, b.rows);
        let mut mark = vec![usize::MAX; b.cols];
        let mut acc = vec![0.0; b.cols];
        let mut m = Csr { rows: self.rows, cols: b.cols, start: vec![0], col: vec![], val: vec![] };
        for i in 0..self.rows {
            let first = m.col.len();
            let (ca, va) = self.row(i);
            for (&k, &aik) in ca.iter().zip(va) {
                let (cb, vb) = b.row(k as usize);
                for (&j, &bkj) in cb.iter().zip(vb) {
                    let j_ = j as usize;
                    if mark[j_] != i {
                        mark[j_] = i;
                        acc[j_] = aik * bkj;
                        m.col.push(j);
                    } else {
                        acc[j_] += aik * bkj;
                    }
                }
            }
            m.col[first..].sort_unstable();
            m.val.extend(m.col[first..].iter().map(|&j| acc[j as usize]));
            m.start.push(m.col.len());
        }
        m
    }
}

/// A dense Cholesky factor L (row-major lower triangle), A = L Lᵀ.
struct Dense {
    n: usize,
    l: Vec<f64>,
}

impl Dense {
    fn new(a: &Csr) -> Option<Dense> {
        let n = a.rows;
        let mut l = vec![0.0; n * n];
        for i in 0..n {
            let (c, v) = a.row(i);
            for (&j, &x) in c.iter().zip(v) {
                if j as usize <= i {
                    l[i * n + j as usize] += x;
                }
            }
        }
        for j in 0..n {
            let (rj, _) = l[j * n..].split_at_mut(n);
            let d = rj[j] - rj[..j].iter().map(|x| x * x).sum::<f64>();
            if !(d > 0.0 && d.is_finite()) {
                return None;
            }
            let d = d.sqrt();
            rj[j] = d;
            let rj = rj[..j].to_vec();
            for i in j + 1..n {
                let ri = &mut l[i * n..i * n + j + 1];
                let s: f64 = ri[..j].iter().zip(&rj).map(|(a, b)| a * b).sum();
                ri[j] = (ri[j] - s) / d;
            }
        }
        Some(Dense { n, l })
    }

    /// x = A⁻¹ b.
    fn solve(&self, b: &[f64], x: &mut [f64]) {
        let n = self.n;
        for i in 0..n {
            let r = &self.l[i * n..i * n + i];
            x[i] = (b[i] - r.iter().zip(&x[..i]).map(|(a, y)| a * y).sum::<f64>()) / self.l[i * n + i];
        }
        for i in (0..n).rev() {
            x[i] /= self.l[i * n + i];
            let xi = x[i];
            let r = &self.l[i * n..i * n + i];
            for (y, a) in x[..i].iter_mut().zip(r) {
                *y -= a * xi;
            }
        }
    }
}

/// Scratch vectors of one level of the cycle.
#[derive(Default)]
struct Work {
    /// Residual on this level.
    res: Vec<f64>,
    /// Right-hand side and correction on the next level.
    bc: Vec<f64>,
    xc: Vec<f64>,
}

/// What the solves of one hierarchy did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SolveCounts {
    /// Solves.
    pub solves: u64,
    /// PCG iterations (V-cycles) over all solves.
    pub iterations: u64,
    /// Most iterations of one solve.
    pub max_iterations: u64,
    /// Solves that stopped at [`MAX_ITERATIONS`] above the tolerance.
    pub unconverged: u64,
    /// Solves from a non-zero initial guess (warm starts), and their iterations.
    pub warm_solves: u64,
    /// See `warm_solves`.
    pub warm_iterations: u64,
}

impl SolveCounts {
    /// Mean iterations per solve.
    pub fn mean(&self) -> f64 {
        self.iterations as f64 / self.solves.max(1) as f64
    }

    /// Mean iterations per warm-started solve.
    pub fn mean_warm(&self) -> f64 {
        self.warm_iterations as f64 / self.warm_solves.max(1) as f64
    }
}

/// The AMG hierarchy of one matrix and its PCG (module docs).
pub struct Amg {
    /// The matrix of each level (the fine one first).
    mats: Vec<Csr>,
    /// 1 / diagonal of each level but the coarsest.
    inv_diag: Vec<Vec<f64>>,
    /// Prolongator and its transpose from level l + 1 to level l.
    p: Vec<Csr>,
    r: Vec<Csr>,
    coarse: Dense,
    /// Whether the diagonal shift was needed (module docs).
    pub regularised: bool,
    work: RefCell<(Vec<Work>, [Vec<f64>; 4])>,
    counts: Cell<SolveCounts>,
}

impl Amg {
    /// The hierarchy of the symmetric matrix of diagonal `diag` and
    /// off-diagonal entries `off` (as [`Csr::symmetric`]).
    pub fn new(diag: &[f64], off: &[(u32, u32, f64)]) -> Result<Amg, SolveError> {
        let mut a = Csr::symmetric(diag, off);
        let regularised = !grounded(&a);
        if regularised {
            let shift = 1e-10 * diag.iter().sum::<f64>() / diag.len().max(1) as f64;
            for i in 0..a.rows {
                for k in a.start[i]..a.start[i + 1] {
                    if a.col[k] as usize == i {
                        a.val[k] += shift;
                    }
                }
            }
        }
        let (mut mats, mut inv_diag, mut ps, mut rs) = (vec![], vec![], vec![], vec![]);
        while a.rows > COARSE_SIZE && mats.len() + 1 < MAX_LEVELS {
            let p = interpolation(&a);
            if p.cols == 0 || p.cols as f64 > 0.9 * a.rows as f64 {
                break;
            }
            let r = p.transpose();
            let ac = r.matmul(&a.matmul(&p));
            inv_diag.push(a.diagonal().iter().map(|d| 1.0 / d).collect());
            mats.push(a);
            ps.push(p);
            rs.push(r);
            a = ac;
        }
        if a.rows > 8 * COARSE_SIZE {
            return Err(SolveError::Build(format!("AMG coarsening stalled at {} unknowns", a.rows)));
        }
        let coarse = Dense::new(&a).ok_or(SolveError::NotPositive(diag.len()))?;
        mats.push(a);
        mats.iter().chain(&ps).chain(&rs).for_each(Csr::check);
        let work = (0..ps.len())
            .map(|l| Work {
                res: vec![0.0; mats[l].rows],
                bc: vec![0.0; mats[l + 1].rows],
                xc: vec![0.0; mats[l + 1].rows],
            })
            .collect();
        let n = diag.len();
        let vecs = [vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]];
        Ok(Amg {
            mats,
            inv_diag,
            p: ps,
            r: rs,
            coarse,
            regularised,
            work: RefCell::new((work, vecs)),
            counts: Cell::new(SolveCounts::default()),
        })
    }

    /// Unknowns of each level.
    pub fn sizes(&self) -> Vec<usize> {
        self.mats.iter().map(|m| m.rows).collect()
    }

    /// Entries of each level.
    pub fn entries(&self) -> Vec<usize> {
        self.mats.iter().map(|m| m.nnz()).collect()
    }

    /// Σ over the levels of their entries / the fine matrix's entries.
    pub fn operator_complexity(&self) -> f64 {
        self.mats.iter().map(|m| m.nnz()).sum::<usize>() as f64 / self.mats[0].nnz().max(1) as f64
    }

    /// The fine matrix.
    pub fn matrix(&self) -> &Csr {
        &self.mats[0]
    }

    /// The solves so far.
    pub fn counts(&self) -> SolveCounts {
        self.counts.get()
    }

    /// z = M⁻¹ r: one V-cycle from zero on level l.
    fn cycle(&self, l: usize, b: &[f64], x: &mut [f64], work: &mut [Work]) {
        if l == self.p.len() {
            self.coarse.solve(b, x);
            return;
        }
        let a = &self.mats[l];
        x.fill(0.0);
        a.gauss_seidel(&self.inv_diag[l], b, x, true);
        let (w, rest) = work.split_first_mut().expect("a level's scratch");
        a.residual(b, x, &mut w.res);
        self.r[l].mul(&w.res, &mut w.bc);
        self.cycle(l + 1, &w.bc, &mut w.xc, rest);
        self.p[l].mul_add(&w.xc, x);
        a.gauss_seidel(&self.inv_diag[l], b, x, false);
    }

    /// Solves A x = b by PCG from the initial guess in `x` to
    /// ‖b − A x‖ ≤ `tol` ‖b‖ (at most [`MAX_ITERATIONS`]); returns the iterations.
    pub fn solve(&self, b: &[f64], x: &mut [f64], tol: f64) -> usize {
        let a = &self.mats[0];
        let n = a.rows;
        assert!(b.len() == n && x.len() == n);
        let mut guard = self.work.borrow_mut();
        let (work, [r, z, d, q]) = &mut *guard;
        let dot = |u: &[f64], v: &[f64]| u.iter().zip(v).map(|(a, b)| a * b).sum::<f64>();
        let b_norm = dot(b, b).sqrt();
        let mut iterations = 0;
        let mut converged = true;
        if b_norm == 0.0 || !x.iter().all(|x| x.is_finite()) {
            x.fill(0.0);
        }
        let warm = x.iter().any(|&x| x != 0.0);
        if b_norm == 0.0 {
            x.fill(0.0);
        } else {
            a.residual(b, x, r);
            let goal = tol * b_norm;
            if dot(r, r).sqrt() > goal {
                converged = false;
                self.cycle(0, r, z, work);
                d.copy_from_slice(z);
                let mut rz = dot(r, z);
                while iterations < MAX_ITERATIONS {
                    iterations += 1;
                    a.mul(d, q);
                    let alpha = rz / dot(d, q);
                    x.iter_mut().zip(d.iter()).for_each(|(x, d)| *x += alpha * d);
                    r.iter_mut().zip(q.iter()).for_each(|(r, q)| *r -= alpha * q);
                    if dot(r, r).sqrt() <= goal {
                        converged = true;
                        break;
                    }
                    self.cycle(0, r, z, work);
                    let rz_new = dot(r, z);
                    let beta = rz_new / rz;
                    rz = rz_new;
                    d.iter_mut().zip(z.iter()).for_each(|(d, z)| *d = z + beta * *d);
                }
            }
        }
        let mut c = self.counts.get();
        c.solves += 1;
        c.iterations += iterations as u64;
        c.max_iterations = c.max_iterations.max(iterations as u64);
        c.unconverged += (!converged) as u64;
        if warm {
            c.warm_solves += 1;
            c.warm_iterations += iterations as u64;
        }
        self.counts.set(c);
        iterations
    }
}

/// Whether every connected part of the graph of `a` has a row whose diagonal
/// exceeds the sum of its off-diagonal magnitudes (module docs, singular parts).
fn grounded(a: &Csr) -> bool {
    let n = a.rows;
    // Union–find of the off-diagonal graph.
    let mut up: Vec<u32> = (0..n as u32).collect();
    fn root(up: &mut [u32], mut i: u32) -> u32 {
        while up[i as usize] != i {
            up[i as usize] = up[up[i as usize] as usize];
            i = up[i as usize];
        }
        i
    }
    let mut excess = vec![false; n];
    for i in 0..n {
        let (c, v) = a.row(i);
        let (mut d, mut s) = (0.0, 0.0);
        for (&j, &x) in c.iter().zip(v) {
            if j as usize == i {
                d += x;
            } else {
                s += x.abs();
                let (ri, rj) = (root(&mut up, i as u32), root(&mut up, j));
                up[ri.max(rj) as usize] = ri.min(rj);
            }
        }
        excess[i] = d - s > 1e-10 * d;
    }
    let mut part_grounded = vec![false; n];
    for i in 0..n {
        let r = root(&mut up, i as u32) as usize;
        part_grounded[r] |= excess[i];
    }
    (0..n).all(|i| part_grounded[root(&mut up, i as u32) as usize])
}

/// The interpolation from the next coarser level of `a` (module docs, steps 1–3).
fn interpolation(a: &Csr) -> Csr {
    use std::cmp::Reverse;
    let n = a.rows;
    // j ∈ S_i (j strongly influences i): −a_ij ≥ θ max_k (−a_ik).
    let mut s = Csr { rows: n, cols: n, start: vec![0], col: vec![], val: vec![] };
    for i in 0..n {
        let (c, v) = a.row(i);
        let m = c.iter().zip(v).filter(|(&j, _)| j as usize != i).fold(0.0f64, |m, (_, &x)| m.max(-x));
        if m > 0.0 {
            for (&j, &x) in c.iter().zip(v) {
                if j as usize != i && -x >= THETA * m {
                    s.col.push(j);
                    s.val.push(0.0);
                }
            }
        }
        s.start.push(s.col.len());
    }
    let st = s.transpose();
    const U: u8 = 0;
    const C: u8 = 1;
    const F: u8 = 2;
    let mut state = vec![U; n];
    let mut lambda: Vec<usize> = (0..n).map(|i| st.row(i).0.len()).collect();
    let mut heap = std::collections::BinaryHeap::with_capacity(2 * n);
    for i in 0..n {
        if s.row(i).0.is_empty() && st.row(i).0.is_empty() {
            state[i] = F;
        } else {
            heap.push((lambda[i], Reverse(i)));
        }
    }
    while let Some((l, Reverse(i))) = heap.pop() {
        if state[i] != U || l != lambda[i] {
            continue;
        }
        state[i] = C;
        for &j in st.row(i).0 {
            let j = j as usize;
            if state[j] == U {
                state[j] = F;
                for &k in s.row(j).0 {
                    let k = k as usize;
                    if state[k] == U {
                        lambda[k] += 1;
                        heap.push((lambda[k], Reverse(k)));
                    }
                }
            }
        }
        for &j in s.row(i).0 {
            let j = j as usize;
            if state[j] == U && lambda[j] > 0 {
                lambda[j] -= 1;
                heap.push((lambda[j], Reverse(j)));
            }
        }
    }
    let mut coarse = vec![NONE; n];
    let mut nc = 0u32;
    for i in 0..n {
        if state[i] == C {
            coarse[i] = nc;
            nc += 1;
        }
    }
    let mut p = Csr { rows: n, cols: nc as usize, start: vec![0], col: vec![], val: vec![] };
    for i in 0..n {
        if state[i] == C {
            p.col.push(coarse[i]);
            p.val.push(1.0);
        } else {
            let (c, v) = a.row(i);
            let (mut d, mut neg, mut pos, mut neg_p) = (0.0, 0.0, 0.0, 0.0);
            for (&j, &x) in c.iter().zip(v) {
                if j as usize == i {
                    d += x;
                } else if x < 0.0 {
                    neg += x;
                } else {
                    pos += x;
                }
            }
            let strong_c = s.row(i).0.iter().map(|&j| j as usize).filter(|&j| state[j] == C);
            let lookup = |j: usize| -> f64 {
                let k = c.iter().position(|&q| q as usize == j).unwrap();
                v[k]
            };
            for j in strong_c.clone() {
                neg_p += lookup(j);
            }
            if neg_p < 0.0 {
                let alpha = neg / neg_p;
                let dd = d + pos;
                for j in strong_c {
                    p.col.push(coarse[j]);
                    p.val.push(-alpha * lookup(j) / dd);
                }
            }
        }
        p.start.push(p.col.len());
    }
    p
}

#[cfg(test)]
#[path = "amg_tests.rs"]
mod tests;

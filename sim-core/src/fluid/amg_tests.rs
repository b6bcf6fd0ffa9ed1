//! The AMG-preconditioned CG against the sparse Cholesky.

use super::*;
use crate::delaunay::Periodic;
use crate::fluid::network::{Network, NetworkConfig, PressureSolver, System, Walls};
use crate::fluid::solve::Factor;
use crate::rng::Rng;
use crate::state::{Cell, Kind, V3};

/// The Laplacian of an m³ grid with conductances log-uniform over
/// [1, 10^decades], every node of the faces x, y, z = 0 coupled to p = 0 by a
/// conductance of the same law: (diag, off).
fn grid(m: usize, decades: f64, seed: u64) -> (Vec<f64>, Vec<(u32, u32, f64)>) {
    let mut rng = Rng::new(seed);
    let idx = |i: usize, j: usize, k: usize| ((i * m + j) * m + k) as u32;
    let mut diag = vec![0.0; m * m * m];
    let mut off = vec![];
    for i in 0..m {
        for j in 0..m {
            for k in 0..m {
                let me = idx(i, j, k);
                for (a, b, c) in [(i + 1, j, k), (i, j + 1, k), (i, j, k + 1)] {
                    if a < m && b < m && c < m {
                        let g = 10f64.powf(decades * rng.uniform());
                        let other = idx(a, b, c);
                        diag[me as usize] += g;
                        diag[other as usize] += g;
                        off.push((me, other, -g));
                    }
                }
                if i == 0 || j == 0 || k == 0 {
                    diag[me as usize] += 10f64.powf(decades * rng.uniform());
                }
            }
        }
    }
    (diag, off)
}

fn random_vec(n: usize, seed: u64) -> Vec<f64> {
    let mut rng = Rng::new(seed);
    (0..n).map(|_| rng.normal()).collect()
}

fn norm(x: &[f64]) -> f64 {
    x.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// max |a − b| / max |a|.
fn rel_diff(a: &[f64], b: &[f64]) -> f64 {
    let scale = a.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    a.iter().zip(b).fold(0.0f64, |m, (x, y)| m.max((x - y).abs())) / scale
}

use crate::fluid::tests::{dense, network, particles};

fn amg_config(tol: f64) -> NetworkConfig {
    NetworkConfig { solver: PressureSolver::Amg { tol }, ..Default::default() }
}

fn cholesky() -> NetworkConfig {
    NetworkConfig { solver: PressureSolver::Cholesky, ..Default::default() }
}

/// Random conductances spanning six decades, grounded on three faces: the
/// residual reaches the tolerance, the solution is Cholesky's, the hierarchy
/// has several levels and the iterations stay few.
#[test]
fn a_grid_with_conductances_over_six_decades_solves_as_cholesky() {
    let (diag, off) = grid(18, 6.0, 3);
    let n = diag.len();
    let amg = Amg::new(&diag, &off).unwrap();
    assert!(!amg.regularised);
    assert!(amg.sizes().len() >= 3, "{:?}", amg.sizes());
    let factor = Factor::new(&diag, &off, None).unwrap();
    let b = random_vec(n, 4);
    let mut exact = b.clone();
    factor.solve(&mut exact);
    for tol in [1e-8, 1e-11] {
        let mut x = vec![0.0; n];
        let iterations = amg.solve(&b, &mut x, tol);
        let mut r = vec![0.0; n];
        amg.matrix().residual(&b, &x, &mut r);
        assert!(norm(&r) <= tol * norm(&b), "{tol}: {} {}", norm(&r), norm(&b));
        assert!(iterations < 40, "{tol}: {iterations} iterations");
        // The error is at most the condition number × the residual.
        let d = rel_diff(&exact, &x);
        assert!(d < 1e3 * tol, "{tol}: {d}");
    }
    let c = amg.counts();
    assert_eq!((c.solves, c.unconverged), (2, 0));
}

/// The real network of a dense periodic packing (pinned: no reservoir),
/// through `Network::solve`: the pressures and forces of Cholesky to the
/// tolerance, bounded iterations from zero, and none or one from the exact
/// solution; an input of another length is no guess.
#[test]
fn a_periodic_packing_pinned_solves_as_cholesky_and_warm_starts() {
    let (mut p, cell) = dense(14.0, 1);
    let mut rng = Rng::new(9);
    for v in &mut p.vel {
        *v = V3::new(rng.normal(), rng.normal(), rng.normal());
    }
    let mut chol = network(&p, &cell, cholesky());
    let mut amg = network(&p, &cell, amg_config(1e-8));
    let levels = match &amg.system {
        System::Amg { amg, .. } => amg.sizes().len(),
        System::Cholesky(_) => 0,
    };
    assert!(amg.stats.pinned && levels >= 3, "{:?}, {levels} levels", amg.stats);
    let mut rates = vec![];
    chol.rates(&p, &cell, &mut rates);
    let (mut exact, mut pr) = (vec![], vec![1.0; 3]);
    chol.solve(&rates, &mut exact);
    amg.rates(&p, &cell, &mut rates);
    amg.solve(&rates, &mut pr);
    let first = amg.solve_counts().unwrap();
    assert!(first.iterations < 30 && first.unconverged == 0, "{first:?}");
    let d = rel_diff(&exact, &pr);
    assert!(d < 1e-6, "pressures differ by {d}");
    // Zero volume-weighted mean, as Cholesky's.
    let mean: f64 = pr.iter().zip(&amg.volume0).map(|(x, v)| x * v).sum::<f64>();
    assert!(mean.abs() < 1e-12 * norm(&pr) * amg.volume0.iter().sum::<f64>());
    let forces = |net: &Network, pr: &[f64]| {
        let (mut fp, mut fv) = (vec![V3::zeros(); p.len()], vec![V3::zeros(); p.len()]);
        net.forces(pr, &mut fp, &mut fv);
        fp.iter().zip(&fv).flat_map(|(a, b)| (a + b).iter().copied().collect::<Vec<_>>()).collect::<Vec<f64>>()
    };
    let df = rel_diff(&forces(&chol, &exact), &forces(&amg, &pr));
    assert!(df < 1e-6, "forces differ by {df}");
    // From the exact pressures, shifted by a constant (the pin is undone).
    let mut warm: Vec<f64> = exact.iter().map(|x| x + 3.0).collect();
    amg.solve(&rates, &mut warm);
    let again = amg.solve_counts().unwrap();
    assert!(again.iterations - first.iterations <= 1, "{again:?}");
    assert!(rel_diff(&exact, &warm) < 1e-6);
    // From the last step's pressures after a small change of the velocities: fewer iterations.
    for v in &mut p.vel {
        *v += V3::new(rng.normal(), rng.normal(), rng.normal()) * 1e-3;
    }
    amg.rates(&p, &cell, &mut rates);
    amg.solve(&rates, &mut warm);
    let step = amg.solve_counts().unwrap();
    assert!(step.iterations - again.iterations < first.iterations, "{step:?}");
}

/// Plates draining into the reservoir (not pinned): the same pressures.
#[test]
fn a_drained_packing_solves_as_cholesky() {
    let (mut p, _) = dense(10.0, 8);
    for k in 0..p.len() {
        if p.pos[k].y < 1.5 {
            p.kind[k] = Kind::Bottom;
        } else if p.pos[k].y > 8.5 {
            p.kind[k] = Kind::Top;
        }
    }
    let mut order: Vec<usize> = (0..p.len()).collect();
    order.sort_by_key(|&k| (p.kind[k] != Kind::Mobile, k));
    let mut q = particles(&order.iter().map(|&k| (p.pos[k], p.radius[k])).collect::<Vec<_>>());
    for (n, &k) in order.iter().enumerate() {
        q.kind[n] = p.kind[k];
    }
    let cell = Cell::plates(10.0, 10.0, 0.5, 9.5);
    let checked: Vec<bool> = q.kind.iter().map(|&k| k == Kind::Mobile).collect();
    let per = Periodic::build(&q.pos, &q.radius, &checked, &cell, crate::delaunay::periodic::DEFAULT_PAD).unwrap();
    let drained = |solver| NetworkConfig { walls: Walls::Drained, solver, ..Default::default() };
    let chol = Network::build(&per, &q, &cell, drained(PressureSolver::Cholesky)).unwrap();
    let amg = Network::build(&per, &q, &cell, drained(PressureSolver::Amg { tol: 1e-10 })).unwrap();
    assert!(!amg.stats.pinned && amg.stats.reservoir_faces > 0 && !amg.stats.regularised);
    let rates: Vec<f64> = random_vec(amg.len(), 5);
    let (mut exact, mut pr) = (vec![], vec![]);
    chol.solve(&rates, &mut exact);
    amg.solve(&rates, &mut pr);
    let d = rel_diff(&exact, &pr);
    assert!(d < 1e-7, "{d}");
    assert!(amg.solve_counts().unwrap().iterations < 40);
}

/// A part with no grounded row makes the matrix singular: it is shifted, as
/// the Cholesky factor is, and the grounded part keeps its solution.
#[test]
fn a_floating_part_is_regularised_and_says_so() {
    // Pores 0–1 grounded (pore 0 to p = 0 by 1), pores 2–3 floating.
    let diag = [2.0, 1.0, 1.0, 1.0];
    let off = [(0, 1, -1.0), (2, 3, -1.0)];
    let amg = Amg::new(&diag, &off).unwrap();
    assert!(amg.regularised);
    let b = [1.0, 1.0, 1.0, -1.0];
    let mut x = vec![0.0; 4];
    let it = amg.solve(&b, &mut x, 1e-12);
    // p_0 = 2, p_1 = 3 (flux 2 to the ground, 1 through 0–1).
    assert!((x[0] - 2.0).abs() < 1e-6 && (x[1] - 3.0).abs() < 1e-6, "{x:?}");
    assert!(it <= 2);
    assert!(!Amg::new(&[2.0, 1.0], &[(0, 1, -1.0)]).unwrap().regularised);
}

/// A system no larger than the coarsest level is one dense solve: one iteration.
#[test]
fn a_small_system_is_solved_directly() {
    let (diag, off) = grid(6, 2.0, 1);
    let amg = Amg::new(&diag, &off).unwrap();
    assert_eq!(amg.sizes(), vec![216]);
    let b = random_vec(216, 2);
    let mut x = vec![0.0; 216];
    assert_eq!(amg.solve(&b, &mut x, 1e-12), 1);
    // From the solution: no iteration; a zero right-hand side gives zero.
    assert_eq!(amg.solve(&b, &mut x, 1e-10), 0);
    let mut y = vec![f64::NAN; 216];
    assert_eq!(amg.solve(&vec![0.0; 216], &mut y, 1e-8), 0);
    assert!(y.iter().all(|&v| v == 0.0));
}

#[test]
fn products_and_transposes_of_the_sparse_rows() {
    let a = Csr::symmetric(&[4.0, 5.0, 6.0], &[(0, 1, -1.0), (1, 2, -2.0), (1, 2, -0.5)]);
    assert_eq!(a.col, vec![0, 1, 0, 1, 2, 1, 2]);
    assert_eq!(a.val, vec![4.0, -1.0, -1.0, 5.0, -2.5, -2.5, 6.0]);
    let t = a.transpose();
    assert_eq!((t.col.clone(), t.val.clone()), (a.col.clone(), a.val.clone()));
    let aa = a.matmul(&a);
    let x = [1.0, -2.0, 0.5];
    let (mut y, mut z, mut w) = ([0.0; 3], [0.0; 3], [0.0; 3]);
    a.mul(&x, &mut y);
    a.mul(&y, &mut z);
    aa.mul(&x, &mut w);
    assert!(z.iter().zip(&w).all(|(a, b)| (a - b).abs() < 1e-12), "{z:?} {w:?}");
}

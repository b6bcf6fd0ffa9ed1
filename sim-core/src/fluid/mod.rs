//! Pore-pressure coupling (the paper's §II C, after Catalano, Chareyre &
//! Barthélémy 2014 and Yade's FlowEngine): a pore-scale finite-volume (PFV)
//! scheme for the incompressible fluid between the spheres, on the regular
//! triangulation the Delaunay finder builds ([`crate::delaunay`]).
//!
//! **Pores.** Each tetrahedron of the periodic regular triangulation (weights
//! r²) is a pore i with one pressure p_i [ηγ̇]; periodic copies are one pore
//! (the copy whose smallest (body, image) vertex is the original image is the
//! real one), Lees–Edwards copies carry the shift in their positions and
//! velocities (an image one period up is at x + δ and moves with v + U x̂).
//!
//! **Continuity.** Σ_j q_ij = −dV_i/dt, q_ij = g_ij (p_i − p_j): V_i is the
//! volume of the tetrahedron of the four sphere centres (Yade's choice: the
//! change of the solid angles inside a pore counts as flux; exact for the
//! whole cell), dV_i/dt = Σ_k v_k·∂V_i/∂x_k.
//!
//! **Conductance** of the facet between pores i and j: g = m A^f R_h² / (2 η L)
//! ([`geometry::Facet`]): A^f the fluid part of the facet triangle, R_h the
//! hydraulic radius of the bipyramid of the facet and the two power centres
//! (void volume over wetted solid area), L the distance of the power centres,
//! m = 1 (Poiseuille in a duct of hydraulic radius R_h). Computed at every
//! triangulation, not in between.
//!
//! **Degenerate facets** (cospherical vertices, whose power centres coincide;
//! flat slivers; overlapping spheres with no positive void): L is floored at
//! 10⁻⁶ · 2ā and every conductance is clamped to [10⁻⁴, 10²] × the median
//! conductance of the network, a window in units of the network's own
//! conductance (Yade's window uses a reference of other units, so it moves with
//! the grain size). The share of facets that needed either is the observable
//! `fluid_treated_share`.
//!
//! **Boundaries.** Plates: the pores with four wall-sphere vertices are the
//! wall; at imposed volume they are impervious (no flux), at imposed pressure
//! drained (a reservoir at p = 0, so the gap can dilate). Without a reservoir
//! (periodic cell, impervious plates) p is defined up to a constant and A is
//! singular: pore 0 is pinned, the sum of the sources is removed in proportion
//! to the pore volumes, and the pressures are returned with zero volume-weighted
//! mean ([`network::Network::solve`]). An incompressible fluid cannot let a
//! fully periodic cell change volume, so `pore_pressure` with the Lees–Edwards
//! servo is refused ([`crate::params::Params::validate`]).
//!
//! **System.** A p = b with A_ii = Σ_j g_ij, A_ij = −g_ij, b_i = −dV_i/dt, an
//! SPD M-matrix (the pin, or the reservoir) with at most five entries per row.
//! [`NetworkConfig::solver`] chooses how it is solved: by default
//! ([`PressureSolver::Cholesky`]) factorised once per triangulation
//! ([`solve::Factor`], sparse Cholesky), one substitution per step; or
//! ([`PressureSolver::Amg`]) an algebraic-multigrid hierarchy set up once per
//! triangulation ([`amg::Amg`], classical Ruge–Stüben AMG) preconditioning a
//! conjugate gradient that starts from the previous step's pressures and stops
//! at a relative residual `tol` (10⁻⁸ suggested: pressures within 2 × 10⁻⁸ of
//! Cholesky's). Both are exact to rounding or to `tol`; Cholesky is the
//! default because its substitution is faster per step at N ≤ 5000.
//!
//! **Forces** on sphere k from pore i (no torque): the pressure on its surface
//! inside the pore, −p_i Σ_f s_{f,k} n_f (s: the disk sector of k in face f,
//! n_f the unit normal into i), and the viscous drag of each conducting face
//! shared by wetted area, (χ_{f,k}/χ_f) A^f_f (p_i − p_j) e_{i→j}; cached per
//! pore and vertex at the build, as Yade does. A uniform pressure gives zero
//! net force on every sphere surrounded by pores.
//!
//! **Stress.** The fluid parts of the stress ([`crate::parts::Part::FluidPressure`],
//! [`crate::parts::Part::FluidDrag`]) are the virial of the forces pore i
//! exerts on its four spheres about its centre c_i: −Σ_k (x_k − c_i) ⊗ F_ik / V.
//!
//! **Time step.** The coupling is explicit: the fluid force is a damping of the
//! velocities, F = −R v, stable for dt < 2/λ with λ the largest rate of M⁻¹R.
//! λ is estimated at every network build by power iteration
//! ([`Network::damping_rate`], [`DAMPING_ITERATIONS`] solves) and the step is
//! kept below `dt_safety`/λ ([`FluidState::dt_bound`]).
//!
//! **Order** in the step ([`crate::step`]): after the pair forces, before the
//! boundary reads the wall forces: rates from x(t_n), v(t_n − dt/2); solve; add
//! the forces. Explicit, with the one-step lag of the velocities.

pub mod amg;
pub mod geometry;
pub mod network;
pub mod solve;

pub use network::{Network, NetworkConfig, NetworkStats, PressureSolver, Walls};
pub use solve::SolveError;

/// Power iterations of the damping rate at each network build.
pub const DAMPING_ITERATIONS: usize = 20;

/// The fluid stage's state between steps (scratch: rebuilt from the
/// triangulation after a restore, not checkpointed).
#[derive(Default)]
pub struct FluidState {
    /// The network of the last triangulation.
    pub net: Option<Network>,
    /// The finder's build count the network was made from.
    pub builds: u64,
    /// Networks built.
    pub rebuilds: u64,
    /// Wall-clock seconds spent building networks (triangulation when the
    /// finder had none, conductances, factor or AMG hierarchy), part of the stage's time.
    pub build_seconds: f64,
    /// dV/dt per pore (scratch).
    pub rates: Vec<f64>,
    /// Pressures per pore of the last step (the initial guess of an iterative
    /// solve; cleared when the network is rebuilt).
    pub pressure: Vec<f64>,
    /// The time step the explicit coupling allows with the last network:
    /// 1/λ of [`Network::damping_rate`] (half the stability limit 2/λ, for the
    /// estimate from a few iterations); the simulation's step is at most
    /// `dt_safety` × this.
    pub dt_bound: Option<f64>,
    /// The last error of a network build (the step then had no fluid forces).
    pub last_error: Option<String>,
}

/// What one step of the fluid stage measured (on sampling steps).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FluidSample {
    /// Volume-weighted mean pore pressure [ηγ̇].
    pub mean: f64,
    /// Volume-weighted rms of the pore pressure about its mean [ηγ̇].
    pub rms: f64,
    /// Share of the conducting facets whose conductance was floored or clamped.
    pub treated_share: f64,
    /// Volume-weighted mean of |∇p| ā over the pores [ηγ̇] (ā: the mean
    /// radius), ∇p_i the least-squares gradient of the pressures of pore i's
    /// neighbours (the reservoir at 0) at their power centres: the local seepage
    /// stress that the paper's Fig. 2 maps and finds 10–20 % of τ.
    pub grad: f64,
}

impl FluidSample {
    /// The statistics of the pressures `p` of `net`, among spheres of mean radius `radius`.
    pub fn of(net: &Network, p: &[f64], radius: f64) -> FluidSample {
        let v: f64 = net.volume0.iter().sum();
        if v <= 0.0 || p.is_empty() {
            return FluidSample::default();
        }
        let mean = p.iter().zip(&net.volume0).map(|(x, w)| x * w).sum::<f64>() / v;
        let var = p.iter().zip(&net.volume0).map(|(x, w)| (x - mean).powi(2) * w).sum::<f64>() / v;
        FluidSample {
            mean,
            rms: var.sqrt(),
            treated_share: net.stats.treated_share(),
            grad: mean_gradient(net, p) * radius,
        }
    }
}

/// The volume-weighted mean of |∇p_i| ([`FluidSample::grad`] over ā): per pore,
/// ∇p_i = M⁻¹ Σ_f b_f (p_j + jump_f − p_i) with M = Σ_f b_f b_fᵀ over its
/// conducting faces (b_f = c_j − c_i); pores whose faces do not span three
/// directions (det M below 10⁻⁶ (tr M / 3)³) are left out.
fn mean_gradient(net: &Network, p: &[f64]) -> f64 {
    use crate::state::V3;
    use nalgebra::Matrix3;
    let n = net.len();
    let mut m = vec![Matrix3::<f64>::zeros(); n];
    let mut r = vec![V3::zeros(); n];
    for f in &net.faces {
        let (i, b) = (f.i as usize, f.branch);
        let pj = if f.j == network::RESERVOIR { 0.0 } else { p[f.j as usize] + f.jump };
        let bb = b * b.transpose();
        m[i] += bb;
        r[i] += b * (pj - p[i]);
        if f.j != network::RESERVOIR {
            // Seen from j the branch is −b and the difference p_i − (p_j + jump).
            let j = f.j as usize;
            m[j] += bb;
            r[j] += b * (pj - p[i]);
        }
    }
    let (mut sum, mut vol) = (0.0, 0.0);
    for i in 0..n {
        let t = m[i].trace() / 3.0;
        if !(t > 0.0) || m[i].determinant() < 1e-6 * t * t * t {
            continue;
        }
        if let Some(inv) = m[i].try_inverse() {
            sum += (inv * r[i]).norm() * net.volume0[i];
            vol += net.volume0[i];
        }
    }
    if vol > 0.0 {
        sum / vol
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests;

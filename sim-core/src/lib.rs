//! `sim-core`: the discrete-element model of dense non-Brownian suspensions of
//! Chèvremont, Chareyre & Bodiguel, Phys. Rev. Fluids 4, 064302 (2019).
//!
//! Public API: [`Params`] → [`Simulation`] → [`RunResult`]. A simulation is
//! advanced in chunks ([`Simulation::advance`]) so that a caller can report
//! progress and checkpoint ([`Simulation::checkpoint`] / [`Simulation::restore`])
//! between chunks. The library does no I/O of its own.
//!
//! Units: see [`params`] (a = η = γ̇ = 1).

pub mod boundary;
pub mod delaunay;
pub mod fastmath;
pub mod finder;
pub mod fluid;
pub mod laws;
pub mod measure;
pub mod neighbours;
pub mod outcome;
pub mod pairs;
pub mod params;
pub mod parts;
pub mod prepare;
pub mod profiles;
pub(crate) mod real;
pub mod rng;
pub mod sim;
pub mod sizes;
pub mod snapshot;
pub mod state;
pub mod stats;
pub mod step;
pub mod timestep;
pub mod walls;

pub use outcome::{Estimate, FinderCounters, Outcome, RunResult};
pub use params::{
    BoundaryKind, Control, DtRule, NeighbourKind, ParamError, Params, RawInputs, RollingKind, StickLubrication,
    TwistingKind, WallKind,
};
pub use real::Isa;
pub use sim::{Simulation, StageTimings, WarmStartError};

/// Version of the physics. Bump it whenever the output of a simulation changes
/// for the same parameters (laws, integration, measurement, statistics): the
/// campaign store keys results on it, and the golden tests in
/// `sim-core/tests/golden.rs` fail until it is bumped.
///
/// 4: the neighbour list's skin bound relative to the mean shear (rebuilds and
/// the spatial sort at other steps) and the unit normal as d·(1/|d|); rounding
/// only (golden numbers within 10⁻¹¹), bumped for the checkpoint layout.
///
/// 5: default skin 0.1 instead of 0.3 (other rebuild and spatial-sort steps,
/// hence another summation order); rounding only, the laws and the pairs
/// within the cutoff are unchanged.
///
/// 6: fused multiply–adds in the pair laws (dot and cross products, the
/// film step's discriminant and target, the lever arms and couples), the
/// logarithm's polynomial economised from 10 to 7 terms (`fastmath`), the
/// twist's Taylor terms as products, backward Euler's c = −r u₀ without the
/// (1 − θ) u̇₀ term, and the total pair force as (F_C,s + F_L,s) − F n;
/// rounding only (the golden numbers of version 5 still pass at 10⁻⁹), the
/// scalar and the batched laws still give the same bits.
///
/// 7: the checkpoint carries the profiles accumulated over the averaging window
/// (`profiles::ProfileAcc`), and results carry the compacted series and the
/// profiles; the trajectory's bits are those of version 6.
///
/// 8: the time step follows the current pairs' stiffness and dashpots per
/// body (`dt_rule = "stiffness"`, the new default, `dt_safety` 0.8; the fixed
/// rule stays as `dt_rule = "fixed"`), time is accumulated step by step, and
/// samples are taken when the strain crosses a multiple of `sample_strain`
/// (no longer every fixed number of steps).
/// Also 8: the parameter `neighbours` (`"cutoff"`, the default, or `"delaunay"`):
/// the checkpoint carries the neighbour finder (the Delaunay finder's edges
/// and rebuild state) and the samples carry the lubricated pairs per sphere
/// and the largest lubricated gap.
///
/// 9: the plates are slabs cut from a random dense packing (`walls = "slab"`,
/// the new default; the former triangular layer stays as `walls = "lattice"`),
/// and the open height between the plates, which sets the plate speed and the
/// nominal φ, is H − 2 × the walls' exclusion (0.35a for slabs, 1a for the lattice).
///
/// 10: the rolling couple of Eq. 8 takes Jeffrey & Onishi's two-sphere value by
/// default, c_r = πηa³ (3/5 + (63/125) h/a) ln(a/h) (`rolling = "exact"`; Eq. 8 as
/// printed, 3/2, is `rolling = "eq8"`, the default of versions ≤ 9), and the
/// parameters `rolling` and `twisting` select the other readings (docs/model.md §3).
///
/// 11: the pore-fluid stage (`pore_pressure = true`, [`fluid`]): the stress has
/// the parts `fluid_pressure` and `fluid_drag`, so samples and checkpoints carry
/// six parts and the fluid's statistics, and the step has a `fluid` stage.
/// Without `pore_pressure` the trajectory's bits are those of version 10.
///
/// 12: the parameter `permeability_factor` (the pore conductances' m) and the
/// fluid sample's mean pressure gradient (`p_pore_grad`) change the layout of
/// parameters, samples and checkpoints; drained plates read their reservoir
/// facets' wall side from the facet's central copy ([`fluid::network`]), which
/// changes coupled runs at imposed pressure. Other trajectories keep the bits
/// of version 11.
pub const MODEL_VERSION: &str = "12";

/// Errors of the simulation library.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A parameter is out of range.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// A checkpoint could not be decoded.
    #[error("checkpoint is unreadable: {0}")]
    Checkpoint(String),
    /// [`Simulation::warm_start`] refused the source state.
    #[error(transparent)]
    WarmStart(#[from] sim::WarmStartError),
    /// A checkpoint written by another model version.
    #[error("checkpoint is from model version {found}, this is {expected}")]
    CheckpointVersion { found: String, expected: String },
}

/// The stage a simulation is in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// Compressing the dilute random packing to the target solid fraction / pressure.
    Preparing,
    /// Shearing, waiting for the end of the transient.
    Transient,
    /// Shearing and accumulating steady-state averages.
    Averaging,
    /// Finished: [`Simulation::result`] is available.
    Done,
}

/// A snapshot of where a run is, for progress bars.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Progress {
    /// Current stage.
    pub phase: Phase,
    /// Strain sheared so far (0 while preparing).
    pub strain: f64,
    /// Strain budget.
    pub max_strain: f64,
    /// Time steps so far.
    pub steps: u64,
    /// Current relative standard error of μ, once averaging.
    pub rel_err_mu: Option<f64>,
    /// Current relative standard error of φ, once averaging.
    pub rel_err_phi: Option<f64>,
}

impl Progress {
    /// Fraction of the work done, in [0, 1], counting preparation as 5 % of the budget.
    pub fn fraction(&self) -> f64 {
        match self.phase {
            Phase::Preparing => 0.0,
            Phase::Done => 1.0,
            _ => (0.05 + 0.95 * self.strain / self.max_strain).clamp(0.0, 1.0),
        }
    }
}

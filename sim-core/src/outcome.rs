//! What a simulation reports: the physics outcome and the steady-state averages.
//!
//! All observables are dimensionless (stresses in units of η γ̇, lengths in a).

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// A time average with its standard error (block averaging, Flyvbjerg–Petersen).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Estimate {
    /// Time average over the steady window.
    pub mean: f64,
    /// Standard error of the mean, from the plateau of the blocking analysis.
    pub sem: f64,
}

impl Estimate {
    /// |sem / mean|, or infinity when the mean is zero.
    pub fn rel_err(&self) -> f64 {
        if self.mean == 0.0 {
            f64::INFINITY
        } else {
            (self.sem / self.mean).abs()
        }
    }
}

/// The physics outcome of a run. It is a result, not a failure: only `Steady`
/// rows enter the fits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Transient detected and over, averages within the target relative error.
    Steady,
    /// Strain budget spent before the target error (averages may still be reported).
    NotSteady,
    /// Blow-up: NaN, particles lost through the walls, runaway overlaps.
    Unstable,
}

impl Outcome {
    /// The name stored in the campaign database.
    pub fn as_str(&self) -> &'static str {
        match self {
            Outcome::Steady => "steady",
            Outcome::NotSteady => "not_steady",
            Outcome::Unstable => "unstable",
        }
    }
}

/// Names of the observables in [`RunResult::observables`] (stable: the store and
/// the fits key on them).
pub mod names {
    /// Macroscopic friction μ = τ/P_p (bulk virial, particle stress).
    pub const MU: &str = "mu";
    /// Contact contribution μ_C = σ^C_xy / P_p (normal + tangential contact).
    pub const MU_C: &str = "mu_c";
    /// Contact normal part of μ_C.
    pub const MU_CN: &str = "mu_cn";
    /// Contact tangential part of μ_C.
    pub const MU_CT: &str = "mu_ct";
    /// Normal lubrication part μ_L^N.
    pub const MU_LN: &str = "mu_ln";
    /// Shear lubrication part μ_L^S.
    pub const MU_LS: &str = "mu_ls";
    /// μ_L = μ_L^N + μ_L^S.
    pub const MU_L: &str = "mu_l";
    /// Bulk solid fraction φ.
    pub const PHI: &str = "phi";
    /// Measured viscous number I_v = η γ̇_measured / P_p.
    pub const IV: &str = "iv";
    /// Relative viscosity η_r = σ_xy / (η γ̇_measured) = μ / I_v.
    pub const ETA_R: &str = "eta_r";
    /// Bulk particle pressure P_p = −σ_yy (units η γ̇).
    pub const P_P: &str = "p_p";
    /// Bulk shear stress τ = σ_xy (units η γ̇).
    pub const TAU: &str = "tau";
    /// Shear stress σ_yx (differs from σ_xy by lubrication torques).
    pub const TAU_YX: &str = "tau_yx";
    /// Measured shear rate in the bulk slab (units of the nominal γ̇).
    pub const GAMMA_DOT: &str = "gamma_dot";
    /// Inertial (kinetic) stress share |σ^K_xy| / |σ_xy|.
    pub const INERTIAL_FRAC: &str = "inertial_frac";
    /// Wall normal traction P_wall (units η γ̇).
    pub const P_WALL: &str = "p_wall";
    /// Wall shear traction τ_wall (units η γ̇).
    pub const TAU_WALL: &str = "tau_wall";
    /// Share of the lubrication shear stress carried by the tangential (shear) lubrication force.
    pub const LUB_SHEAR_SHARE: &str = "lub_shear_share";
    /// Mean number of asperity contacts per mobile particle.
    pub const Z_CONTACT: &str = "z_contact";
    /// Wall gap H (units of a).
    pub const GAP: &str = "gap";
    /// Lubricated pairs (those the laws act on: within `lub_cutoff`, or every
    /// listed pair under `neighbours = "delaunay"`) per mobile sphere, counting a
    /// sphere–plate pair once; mean over the samples.
    pub const Z_LUB: &str = "z_lub";
    /// Largest surface gap of a lubricated pair at a sample (a); mean over the samples.
    pub const LUB_GAP_MAX: &str = "lub_gap_max";
    /// Bulk shear rate over the nominal one, from the v_x(y) profile (slope in the bulk slab
    /// per block of samples; 1 in a Lees–Edwards cell, below 1 where plates slip).
    pub const SHEAR_RATE_RATIO: &str = "shear_rate_ratio";
}

/// Everything one finished simulation reports.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunResult {
    /// [`crate::MODEL_VERSION`] of the code that produced it.
    pub model_version: String,
    /// Physics outcome.
    pub outcome: Outcome,
    /// Human-readable reason for the outcome.
    pub reason: String,
    /// Total strain sheared (after preparation).
    pub strain: f64,
    /// Strain at which the transient was declared over, if it was.
    pub transient_strain: Option<f64>,
    /// Time steps taken, preparation included.
    pub steps: u64,
    /// The last time step taken, in units of 1/γ̇ (`dt_rule = "stiffness"` varies it
    /// along the run).
    pub dt: f64,
    /// Number of samples in the average.
    pub samples: u64,
    /// Steady-state averages with standard errors, keyed by [`names`].
    pub observables: BTreeMap<String, Estimate>,
    /// The sampled series since the start of shear, compacted (absent in results written
    /// before it was recorded). The optional fields are written even when `None` (`null` in
    /// JSON): a finished `Simulation`'s checkpoint holds its result, and the checkpoint's
    /// codec (postcard) is not self-describing, so a skipped field would corrupt it.
    #[serde(default)]
    pub series: Option<crate::profiles::Series>,
    /// φ(y), v_x(y) and dv_x/dy across the gap over the averaging window.
    #[serde(default)]
    pub profiles: Option<crate::profiles::Profiles>,
    /// The Delaunay finder's counters at the end of the run (`neighbours =
    /// "delaunay"` only).
    #[serde(default)]
    pub finder: Option<FinderCounters>,
}

/// What the Delaunay neighbour finder did over a run ([`crate::delaunay::finder`]).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FinderCounters {
    /// Calls of the finder (neighbour-list rebuilds).
    pub calls: u64,
    /// Triangulations built.
    pub builds: u64,
    /// Triangulations that failed (those calls listed the pairs within the reach).
    pub failures: u64,
    /// Edges of the last triangulation joining a body to an image of the other
    /// that is not its minimum image (the laws see the minimum image; 0 in
    /// cells wider than about twice the longest edge).
    pub not_minimum_image: u64,
    /// Edges per sphere of the last triangulation.
    pub edges_per_sphere: f64,
    /// Largest surface gap of an edge of the last triangulation (a).
    pub largest_edge_gap: f64,
    /// The error of the last failed triangulation, if any.
    #[serde(default)]
    pub last_error: Option<String>,
}

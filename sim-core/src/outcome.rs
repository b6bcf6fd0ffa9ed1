//! What a simulation reports: the physics outcome and the steady-state averages.
//!
//! All observables are dimensionless (stresses in units of η γ̇, lengths in a).

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

pub use crate::stats::Estimate;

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

/// The unit of an observable (internal units: a = η = γ̇ = 1).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Unit {
    /// Dimensionless.
    One,
    /// A stress, in η γ̇.
    Stress,
    /// A shear rate, in units of the nominal γ̇.
    ShearRate,
    /// A length, in a.
    Length,
}

impl Unit {
    /// The unit as the exports write it (`[1]`, `[eta*gamma_dot]` …).
    pub const fn symbol(self) -> &'static str {
        match self {
            Unit::One => "1",
            Unit::Stress => "eta*gamma_dot",
            Unit::ShearRate => "gamma_dot_nominal",
            Unit::Length => "a",
        }
    }
}

/// One declared observable of [`RunResult::observables`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Observable {
    /// The stored name (stable: the store and the fits key on it).
    pub name: &'static str,
    /// Its unit.
    pub unit: Unit,
    /// What it is.
    pub doc: &'static str,
}

/// Declares every observable once: its constant in [`names`], its unit and
/// its doc in [`OBSERVABLES`] (the order of the export's columns).
macro_rules! observables {
    ($( #[doc = $doc:literal] $id:ident = $name:expr, $unit:ident; )*) => {
        /// Names of the observables in [`RunResult::observables`] (stable: the store and
        /// the fits key on them); each is declared once, with its unit, in [`OBSERVABLES`].
        pub mod names {
            $( #[doc = $doc] pub const $id: &str = $name; )*
        }
        /// Every observable a result may carry, with its unit, in the order of
        /// the export's columns.
        pub const OBSERVABLES: &[Observable] = &[ $( Observable { name: $name, unit: Unit::$unit, doc: $doc.trim_ascii() } ),* ];
    };
}

observables! {
    /// Measured viscous number I_v = η γ̇_measured / P_p.
    IV = "iv", One;
    /// Bulk solid fraction φ.
    PHI = "phi", One;
    /// Macroscopic friction μ = τ/P_p (bulk virial, particle stress).
    MU = "mu", One;
    /// Relative viscosity η_r = σ_xy / (η γ̇_measured) = μ / I_v.
    ETA_R = "eta_r", One;
    /// Contact contribution μ_C = σ^C_xy / P_p (normal + tangential contact).
    MU_C = crate::parts::Family::Contact.observable(), One;
    /// Contact normal part of μ_C.
    MU_CN = crate::parts::Part::ContactNormal.observable(), One;
    /// Contact tangential part of μ_C.
    MU_CT = crate::parts::Part::ContactTangential.observable(), One;
    /// μ_L = μ_L^N + μ_L^S.
    MU_L = crate::parts::Family::Lubrication.observable(), One;
    /// Normal lubrication part μ_L^N.
    MU_LN = crate::parts::Part::LubNormal.observable(), One;
    /// Shear lubrication part μ_L^S.
    MU_LS = crate::parts::Part::LubShear.observable(), One;
    /// Fluid contribution μ_F = σ^F_xy / P_p (pore pressure + drag; `pore_pressure = true` only).
    MU_F = crate::parts::Family::Fluid.observable(), One;
    /// Pore-pressure part of μ_F (the pressure on the sphere surfaces).
    MU_FP = crate::parts::Part::FluidPressure.observable(), One;
    /// Drag part of μ_F (the viscous force of the pore flow).
    MU_FD = crate::parts::Part::FluidDrag.observable(), One;
    /// Volume-weighted mean pore pressure (units η γ̇; 0 by definition without a drained boundary).
    P_PORE = "p_pore", Stress;
    /// Volume-weighted rms of the pore pressure about its mean (units η γ̇).
    P_PORE_RMS = "p_pore_rms", Stress;
    /// Volume-weighted mean |∇p| ā of the pores (units η γ̇): the local seepage stress of the paper's Fig. 2 (there 10–20 % of τ).
    P_PORE_GRAD = "p_pore_grad", Stress;
    /// Share of the pore network's facets whose conductance was floored or clamped (crate::fluid).
    FLUID_TREATED_SHARE = "fluid_treated_share", One;
    /// Bulk particle pressure P_p = −σ_yy (units η γ̇).
    P_P = "p_p", Stress;
    /// Bulk shear stress τ = σ_xy (units η γ̇).
    TAU = "tau", Stress;
    /// Shear stress σ_yx (differs from σ_xy by lubrication torques).
    TAU_YX = "tau_yx", Stress;
    /// Measured shear rate in the bulk slab (units of the nominal γ̇).
    GAMMA_DOT = "gamma_dot", ShearRate;
    /// Inertial (kinetic) stress share |σ^K_xy| / |σ_xy|.
    INERTIAL_FRAC = "inertial_frac", One;
    /// Wall normal traction P_wall (units η γ̇).
    P_WALL = "p_wall", Stress;
    /// Wall shear traction τ_wall (units η γ̇).
    TAU_WALL = "tau_wall", Stress;
    /// Share of the lubrication shear stress carried by the tangential (shear) lubrication force.
    LUB_SHEAR_SHARE = "lub_shear_share", One;
    /// Mean number of asperity contacts per mobile particle.
    Z_CONTACT = "z_contact", One;
    /// Wall gap H (units of a).
    GAP = "gap", Length;
    /// Lubricated pairs (those the laws act on: within `lub_cutoff`, or every listed pair under `neighbours = "delaunay"`) per mobile sphere, counting a sphere–plate pair once; mean over the samples.
    Z_LUB = "z_lub", One;
    /// Largest surface gap of a lubricated pair at a sample (a); mean over the samples.
    LUB_GAP_MAX = "lub_gap_max", Length;
    /// Bulk shear rate over the nominal one, from the v_x(y) profile (slope in the bulk slab per block of samples; 1 in a Lees–Edwards cell, below 1 where plates slip).
    SHEAR_RATE_RATIO = "shear_rate_ratio", One;
}

/// The declaration of the observable `name`, if it is one.
pub fn observable(name: &str) -> Option<&'static Observable> {
    OBSERVABLES.iter().find(|o| o.name == name)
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

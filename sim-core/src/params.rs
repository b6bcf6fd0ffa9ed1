//! Simulation inputs in the paper's dimensionless groups, and their conversion
//! to internal units.
//!
//! # Internal unit system
//! Every quantity inside `sim-core` is expressed in the units
//! - length: the mean particle radius `a` (so `a = 1`),
//! - viscosity: the fluid viscosity `η_f` (so `η = 1`),
//! - time: the inverse nominal shear rate `1/γ̇` (so `γ̇ = 1`, strain = time).
//!
//! Consequences (Chèvremont et al. 2019, §II E):
//! - stress unit `η γ̇`, so the imposed particle pressure is `P_p = 1 / I_v`;
//! - the normal stiffness `k_n = a E` equals `E/(η γ̇)` in these units;
//! - the density follows from the particle Stokes number `St = ρ a² γ̇ / η`, so `ρ = St`.
//!
//! Conversion happens only here (input) and in [`crate::outcome`] (output, where
//! every observable is dimensionless anyway).

use serde::{Deserialize, Serialize};

/// The plates' spheres of the lattice walls reach about one radius into the
/// gap: the height available to the mobile spheres is H − 2 (H = distance
/// between the plates' reference planes), which defines the nominal solid
/// fraction of a cell ([`Params::wall_exclusion`]; the lattice is built by
/// [`crate::prepare`]).
pub const PLATE_EXCLUSION: f64 = 1.0;

/// Distance from a slab's face (the cut plane) to where the mobile spheres'
/// material starts, on average (units of a; [`Params::wall_exclusion`]; the slab walls are [`crate::walls`]).
/// Mobile spheres fill the holes the cut left, so their φ(y) rises from 0 at the
/// face to the bulk value about 1a above it; the deficit of that first layer,
/// ∫(1 − φ(y)/φ_bulk) dy, is 0.35a (measured at φ = 0.52, μ_m = 0.4, N = 1000:
/// bulk φ 0.5286 against 0.52 nominal with no exclusion, and the same from the profile).
pub const SLAB_EXCLUSION: f64 = 0.35;

/// Random close packing of monodisperse spheres; no imposed-volume run may ask
/// for a solid fraction above it (the paper's φ_m ≤ 0.63, Eq. 13).
pub const PHI_RCP: f64 = 0.64;

/// All inputs of one simulation. Flat, so that a campaign point is a table of
/// key = value overrides on top of the defaults. Every field has a default with
/// its source; [`Params::validate`] names the key and the allowed range of any
/// value out of range.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Params {
    /// Number of mobile spheres. Default 5000 (§II D).
    pub n: usize,
    /// Cell length in the flow direction x, in units of a. Default 30 (§II D).
    pub lx: f64,
    /// Cell length in the vorticity direction z, in units of a. Default 30 (§II D).
    pub lz: f64,
    /// Relative standard deviation of the Gaussian radius distribution. Default 0.05 (§II D).
    pub polydispersity: f64,

    /// Imposed viscous number I_v = η γ̇ / P_p (imposed-pressure run, servo on the wall gap).
    /// Exactly one of `iv` and `phi` must be given.
    pub iv: Option<f64>,
    /// Imposed solid fraction (imposed-volume run, fixed wall gap or fixed periodic cell).
    pub phi: Option<f64>,
    /// Boundary in the gradient direction y: `"plates"` (rough walls, the paper's
    /// set-up, §II D) or `"lees_edwards"` (fully periodic sheared cell, docs/model.md
    /// §7; cubic cell whose side follows from `n` and
    /// `phi` — at imposed pressure from the preparation's φ estimate, then the servo
    /// changes L_y — so `lx`, `lz` and `bulk_margin` are ignored).
    /// Absent = plates. `"plates"` is read as absent, so that the default has
    /// one form only and campaign keys of plate runs do not depend on spelling it out.
    #[serde(deserialize_with = "plates_is_absent")]
    pub boundary: Option<BoundaryKind>,
    /// Which pairs are lubricated: `"cutoff"` (every pair with a surface gap
    /// below `lub_cutoff`, from a cell list; the default) or `"delaunay"` (the
    /// paper's lubrication graph, §II C: the edges of the regular triangulation of
    /// the spheres, each lubricated at its own gap, ∪ the pairs with a gap below
    /// 0.75a; `lub_cutoff` is then not used; [`crate::delaunay::finder`]).
    /// Absent = cutoff; `"cutoff"` is read as absent, so that campaign keys of
    /// existing points do not change.
    #[serde(deserialize_with = "cutoff_is_absent")]
    pub neighbours: Option<NeighbourKind>,
    /// The spheres of the plates: `"slab"` (the default: a frozen slab cut from a
    /// random dense packing of the same polydisperse spheres, `wall_thickness`
    /// thick, the paper's "additional layers of spheres"; walls that grip,
    /// [`crate::walls`]) or `"lattice"` (one triangular layer with small jitter,
    /// close to a flat crystal face, on which the suspension slips). Absent =
    /// slab; `"slab"` is read as absent, so that the default has one form only.
    /// Plates only.
    #[serde(deserialize_with = "slab_is_absent")]
    pub walls: Option<WallKind>,
    /// Thickness of the band that holds the slab walls' sphere centres, units of a.
    /// Absent = [`crate::walls::SLAB_THICKNESS`] (two diameters). Slab walls only.
    pub wall_thickness: Option<f64>,

    /// Microscopic (contact) friction coefficient μ_m of Eq. 5. Default 0.4 (Fig. 1).
    pub mu_m: f64,
    /// Roughness ϵ: asperity contact starts at a lubrication gap h < ε = ϵ a. Default 0.02 (§II E).
    ///
    /// Mapping to Yade's `Lubrication` law (the code the paper ran): Yade makes contact below
    /// a gap of 2·`eps`·a, so Yade's `eps` = ϵ/2 and the paper's ϵ = 0.02 is `roughness = 0.02`
    /// here. The other reading (contact below 0.04a) was measured and not taken: in the
    /// periodic cell it moves φ(I_v) further below Eq. 15 (frictional rms 6.9 % against 4.9 %)
    /// while μ comes closer to Eq. 14 without reaching it (14 % against 18 %), and 0.04a lies
    /// where our η_r(ϵ) has already left the plateau of the paper's Fig. 1 (docs/model.md §4,
    /// docs/validation/README.md).
    pub roughness: f64,
    /// Contact stiffness as E/(η γ̇) (k_n = a E). Default 1e6: Fig. 1 shows the
    /// rigid plateau above 1e6. Ignored when `e_over_pp` is given.
    pub e_over_eta_gd: f64,
    /// Contact stiffness as the elastic number E/P_p (imposed-pressure runs only).
    /// When given, it overrides `e_over_eta_gd` with `E/(ηγ̇) = e_over_pp / I_v`.
    pub e_over_pp: Option<f64>,
    /// Tangential to normal stiffness ratio k_s/k_n. Not given in the paper; Yade's
    /// Lubrication examples use its "poisson" ratio 0.3 for this (docs/model.md §2).
    pub ks_over_kn: f64,
    /// Asperity spring stiffness relative to k_n (docs/model.md §5, Yade's `keps`, default 1).
    pub keps: f64,
    /// Particle Stokes number St = ρ a² γ̇ / η. Default 1e-2: the paper's range is
    /// 1e-5 – 1e-2 with inertial stress below 1 % (§II E).
    pub stokes: f64,
    /// Lubrication neighbour cutoff on the surface gap, in units of a. The paper's
    /// Delaunay graph reaches "order 1.5a" in centre distance (§II C); Yade's pairwise law
    /// uses a gap cutoff of a (docs/model.md §3). Default 1.0. Not used with
    /// `neighbours = "delaunay"` (every edge is lubricated at its own gap).
    pub lub_cutoff: f64,
    /// The rolling lubrication couple (Eq. 8, [`crate::laws::lub_torques`],
    /// docs/model.md §3): `"exact"` (the default, read as absent: Jeffrey &
    /// Onishi's two-sphere value, c_r = πηa³ (3/5 + (63/125) h/a) ln(a/h) for the
    /// relative rotation), `"eq8"` (Eq. 8 as printed, 3/2 + (63/500) h/a),
    /// `"flow_engine"` (Yade's FlowEngine `pumpTorque`, 3/20 + (63/500) h/a) or
    /// `"off"`. Part of the point key when it is not the default.
    #[serde(deserialize_with = "exact_is_absent")]
    pub rolling: Option<RollingKind>,
    /// The twisting lubrication couple (Eq. 9): `"eq9"` (the default, read as
    /// absent) or `"off"`.
    #[serde(deserialize_with = "eq9_is_absent")]
    pub twisting: Option<TwistingKind>,
    /// Shear lubrication (Eq. 7) of a pair in asperity contact that sticks (its
    /// tangential spring below the Coulomb cap): `"on"` (the default, read as
    /// absent: Eq. 7 acts on every lubricated pair) or `"off"` (Yade's
    /// `Lubrication` law: "If no slip: no lubrication!").
    #[serde(deserialize_with = "on_is_absent")]
    pub stick_lubrication: Option<StickLubrication>,
    /// Pore-pressure coupling (§II C, [`crate::fluid`]): `true` solves the
    /// pore-scale finite-volume flow of the fluid between the spheres on the
    /// regular triangulation at every step and applies its pressure and drag
    /// forces (no torque); `false` (the default, read as absent: the paper's
    /// systematic study runs without it, §III A) does not. Needs `neighbours =
    /// "delaunay"`; not with the Lees–Edwards servo (`boundary =
    /// "lees_edwards"` with `iv`: an incompressible fluid keeps a periodic cell's
    /// volume). Plates are impervious at imposed volume and drained at imposed pressure.
    #[serde(deserialize_with = "false_is_absent")]
    pub pore_pressure: Option<bool>,
    /// Yade's `permeabilityFactor` m of the pore conductances g = m A^f R_h²/(2ηL)
    /// ([`crate::fluid`]): absent = 1 (Poiseuille in a duct of the facet's
    /// hydraulic radius); larger m is a more permeable packing, a weaker
    /// coupling (the pressures scale as 1/m). With `pore_pressure` only, in [1e-3, 1e4].
    pub permeability_factor: Option<f64>,
    /// θ of the implicit normal lubrication scheme (docs/model.md §5), in [0.5, 1].
    /// Default 1 (backward Euler: a positive root always exists).
    pub theta: f64,
    /// Time-step rule (docs/model.md §6): `"stiffness"` (the default, read as
    /// absent so that the keys of runs that do not spell it out stay one form):
    /// dt = `dt_safety` × the smallest bound over the bodies of their current
    /// pairs' stiffness and dashpots, updated every
    /// [`crate::timestep::UPDATE_EVERY`] steps; `"fixed"`: dt = `dt_safety` ×
    /// the bound of the smallest sphere with [`crate::timestep::Z_FIXED`]
    /// contacts, fixed at construction (the rule of model versions ≤ 7, whose
    /// step `dt_rule = "fixed"` with `dt_safety = 0.3` gives).
    #[serde(deserialize_with = "stiffness_is_absent")]
    pub dt_rule: Option<DtRule>,
    /// Safety factor C on the bound of `dt_rule` (docs/model.md §6). Default
    /// [`DT_SAFETY_DEFAULT`] (set by the convergence study of docs/benchmarks.md
    /// for the stiffness rule; the fixed rule was run at 0.3).
    pub dt_safety: f64,
    /// Skin of the neighbour list, in units of a: the list is rebuilt when some
    /// particle moved more than skin/2. Default 0.1 (the struct-of-arrays pair
    /// stage runs the kernel on every listed pair, so a thin skin pays; 0.07
    /// and 0.1 measured the same, 0.04–0.05 rebuild too often, 0.3 lists 1.5×
    /// the pairs within the cutoff, measured with `sweep bench`).
    pub skin: f64,

    /// Servo gain G of the wall velocity v_y = −G γ̇ H e (docs/model.md §7 suggests 1e-3–1e-2;
    /// 0.1 measured to settle a 300-sphere cell within ~2 strain units without overshoot
    /// from I_v = 1e-3 to 1). Default 0.1.
    pub servo_gain: f64,
    /// Integral gain of the servo, per unit strain; removes the bias of the
    /// proportional term on a skewed pressure signal. Default 0.05.
    pub servo_integral: f64,
    /// Strain constant of the exponential moving average of the wall pressure. Default 0.05.
    pub servo_filter_strain: f64,
    /// Thickness of the excluded layer next to each wall for bulk averages, in a. Default 3 (docs/model.md §7).
    pub bulk_margin: f64,

    /// Relative standard error of μ and φ at which a run stops as steady. Default 0.02.
    pub target_rel_err: f64,
    /// Strain of each averaging window used to detect the end of the transient. Default 1.
    pub transient_window: f64,
    /// Relative drift between successive windows below which the transient is over. Default 0.01 (docs/model.md §8.1).
    pub transient_tol: f64,
    /// Minimum averaging strain after the transient. Default 5.
    pub min_average_strain: f64,
    /// Strain budget: the run ends `not_steady` when it is spent. Default 30.
    pub max_strain: f64,
    /// Strain between two samples of the observables. Default 0.01.
    pub sample_strain: f64,

    /// Random seed (placement, radii).
    pub seed: u64,
    /// Threads for the pair-force stage (results are identical for any count). Default 1.
    pub threads: usize,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            n: 5000,
            lx: 30.0,
            lz: 30.0,
            polydispersity: 0.05,
            iv: None,
            phi: None,
            boundary: None,
            neighbours: None,
            walls: None,
            wall_thickness: None,
            mu_m: 0.4,
            roughness: 0.02,
            e_over_eta_gd: 1e6,
            e_over_pp: None,
            ks_over_kn: 0.3,
            keps: 1.0,
            stokes: 1e-2,
            lub_cutoff: 1.0,
            rolling: None,
            twisting: None,
            stick_lubrication: None,
            pore_pressure: None,
            permeability_factor: None,
            theta: 1.0,
            dt_rule: None,
            dt_safety: DT_SAFETY_DEFAULT,
            skin: 0.1,
            servo_gain: 0.1,
            servo_integral: 0.05,
            servo_filter_strain: 0.05,
            bulk_margin: 3.0,
            target_rel_err: 0.02,
            transient_window: 1.0,
            transient_tol: 0.01,
            min_average_strain: 5.0,
            max_strain: 30.0,
            sample_strain: 0.01,
            seed: 1,
            threads: 1,
        }
    }
}

/// A parameter outside its allowed range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("parameter `{key}` = {value}: {allowed}")]
pub struct ParamError {
    /// The offending key, as written in a job or campaign file.
    pub key: String,
    /// The value given, as text.
    pub value: String,
    /// The allowed range or the rule broken.
    pub allowed: String,
}

fn err(key: &str, value: impl std::fmt::Display, allowed: &str) -> ParamError {
    ParamError { key: key.into(), value: value.to_string(), allowed: allowed.into() }
}

fn range(key: &str, v: f64, lo: f64, hi: f64, allowed: &str) -> Result<(), ParamError> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err(err(key, v, allowed))
    }
}

/// The boundary in the gradient direction y (the `boundary` key).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BoundaryKind {
    /// Two rough rigid plates (the default).
    Plates,
    /// Fully periodic Lees–Edwards cell: the periodic image above is shifted by
    /// δ(t) = γ̇ L_y t (mod L_x) in x and moves at +γ̇ L_y.
    LeesEdwards,
}

/// The time-step rule (the `dt_rule` key, docs/model.md §6).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DtRule {
    /// dt from the current pairs' stiffness and dashpots, per body (the default).
    Stiffness,
    /// dt from the smallest sphere with a fixed number of contacts, set once.
    Fixed,
}

/// Default `dt_safety` (the stiffness rule; docs/benchmarks.md, convergence study).
pub const DT_SAFETY_DEFAULT: f64 = 0.8;

/// `dt_rule = "stiffness"` is the default: stored as `None`.
fn stiffness_is_absent<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<DtRule>, D::Error> {
    Ok(Option::<DtRule>::deserialize(d)?.filter(|r| *r != DtRule::Stiffness))
}

/// The allowed values of `boundary`, for messages.
pub const BOUNDARY_VALUES: &str = "\"plates\" (default) or \"lees_edwards\"";

/// `boundary = "plates"` is the default: stored as `None`.
fn plates_is_absent<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<BoundaryKind>, D::Error> {
    Ok(Option::<BoundaryKind>::deserialize(d)?.filter(|b| *b != BoundaryKind::Plates))
}

/// How the lubricated pairs are chosen (the `neighbours` key).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NeighbourKind {
    /// Every pair with a surface gap below `lub_cutoff` (the default).
    Cutoff,
    /// The edges of the regular (Delaunay) triangulation ∪ the pairs closer than 0.75a.
    Delaunay,
}

/// `neighbours = "cutoff"` is the default: stored as `None`.
fn cutoff_is_absent<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<NeighbourKind>, D::Error> {
    Ok(Option::<NeighbourKind>::deserialize(d)?.filter(|b| *b != NeighbourKind::Cutoff))
}

/// The rolling lubrication couple (the `rolling` key, Eq. 8; docs/model.md §3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RollingKind {
    /// Jeffrey & Onishi's two-sphere value, c_r = πηa³ (3/5 + (63/125) h/a) ln(a/h) (the default).
    Exact,
    /// Eq. 8 as printed, c_r = πηa³ (3/2 + (63/500) h/a) ln(a/h): 2.5× the exact value.
    Eq8,
    /// Yade's FlowEngine `pumpTorque`, c_r = πηa³ (3/20 + (63/500) h/a) ln(a/h): ¼ of the exact value.
    FlowEngine,
    /// No rolling couple.
    Off,
}

/// `rolling = "exact"` is the default: stored as `None`.
fn exact_is_absent<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<RollingKind>, D::Error> {
    Ok(Option::<RollingKind>::deserialize(d)?.filter(|r| *r != RollingKind::Exact))
}

/// The twisting lubrication couple (the `twisting` key, Eq. 9).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TwistingKind {
    /// Eq. 9, c_t = πηa² h ln(a/h) (the default).
    Eq9,
    /// No twisting couple.
    Off,
}

/// `twisting = "eq9"` is the default: stored as `None`.
fn eq9_is_absent<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<TwistingKind>, D::Error> {
    Ok(Option::<TwistingKind>::deserialize(d)?.filter(|t| *t != TwistingKind::Eq9))
}

/// Shear lubrication of sticking contacts (the `stick_lubrication` key).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StickLubrication {
    /// Eq. 7 on every lubricated pair (the default).
    On,
    /// No Eq. 7 force on a contact that sticks (Yade's `Lubrication` law).
    Off,
}

/// `pore_pressure = false` is the default: stored as `None`.
fn false_is_absent<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<bool>, D::Error> {
    Ok(Option::<bool>::deserialize(d)?.filter(|&t| t))
}

/// `stick_lubrication = "on"` is the default: stored as `None`.
fn on_is_absent<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<StickLubrication>, D::Error> {
    Ok(Option::<StickLubrication>::deserialize(d)?.filter(|t| *t != StickLubrication::On))
}

/// The spheres of the plates (the `walls` key).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WallKind {
    /// A slab cut from a random dense packing (the default; [`crate::walls`]).
    Slab,
    /// One jittered triangular layer per plate ([`crate::prepare`]).
    Lattice,
}

/// `walls = "slab"` is the default: stored as `None`.
fn slab_is_absent<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<WallKind>, D::Error> {
    Ok(Option::<WallKind>::deserialize(d)?.filter(|w| *w != WallKind::Slab))
}

/// Smallest ratio of the Lees–Edwards cell side to the largest centre distance
/// of a listed pair (2 r_max + lub_cutoff + skin): the minimum image must be
/// unique for every pair the laws see, which needs a ratio above 2; 2.2 leaves a margin.
pub const LE_MIN_SIDE_RATIO: f64 = 2.2;

/// How the wall gap is driven.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Control {
    /// Servo on the wall gap to keep P_p = 1/I_v (internal units).
    ImposedPressure { iv: f64 },
    /// Fixed wall gap chosen so that the mobile spheres fill φ of the cell between the walls.
    ImposedVolume { phi: f64 },
}

impl Params {
    /// Checks every value; the first violation names its key and allowed range.
    pub fn validate(&self) -> Result<(), ParamError> {
        if self.n < 20 || self.n > 2_000_000 {
            return Err(err("n", self.n, "must be in [20, 2000000]"));
        }
        range("lx", self.lx, 6.0, 1e4, "must be in [6, 1e4] (units of a)")?;
        range("lz", self.lz, 6.0, 1e4, "must be in [6, 1e4] (units of a)")?;
        range("polydispersity", self.polydispersity, 0.0, 0.2, "must be in [0, 0.2]")?;
        match (self.iv, self.phi) {
            (Some(_), Some(_)) => {
                return Err(err(
                    "iv/phi",
                    "both",
                    "give exactly one of `iv` (imposed pressure) and `phi` (imposed volume)",
                ))
            }
            (None, None) => {
                return Err(err(
                    "iv/phi",
                    "none",
                    "give exactly one of `iv` (imposed pressure) and `phi` (imposed volume)",
                ))
            }
            (Some(iv), None) => range("iv", iv, 1e-6, 100.0, "must be in [1e-6, 100]")?,
            (None, Some(phi)) => range(
                "phi",
                phi,
                0.01,
                PHI_RCP,
                "must be in [0.01, 0.64] (above random close packing no steady shear exists)",
            )?,
        }
        if self.walls.is_some() && self.boundary_kind() == BoundaryKind::LeesEdwards {
            return Err(err("walls", "lattice", "only valid with plates (the Lees–Edwards cell has no walls)"));
        }
        if let Some(t) = self.wall_thickness {
            if self.wall_kind() != WallKind::Slab || self.boundary_kind() == BoundaryKind::LeesEdwards {
                return Err(err(
                    "wall_thickness",
                    t,
                    "only valid with slab walls (plates, `walls` absent or \"slab\")",
                ));
            }
            range("wall_thickness", t, 1.0, 12.0, "must be in [1, 12] (units of a)")?;
        }
        if self.pore_pressure() {
            if self.neighbour_kind() != NeighbourKind::Delaunay {
                return Err(err(
                    "pore_pressure",
                    true,
                    "needs `neighbours = \"delaunay\"` (the pores are the tetrahedra of the regular triangulation)",
                ));
            }
            if self.boundary_kind() == BoundaryKind::LeesEdwards && self.iv.is_some() {
                return Err(err(
                    "pore_pressure",
                    true,
                    "not with `boundary = \"lees_edwards\"` at imposed pressure (`iv`): an incompressible pore fluid keeps the periodic cell's volume; use plates (drained) or `phi`",
                ));
            }
        }
        if let Some(m) = self.permeability_factor {
            if !self.pore_pressure() {
                return Err(err("permeability_factor", m, "only valid with `pore_pressure = true`"));
            }
            range("permeability_factor", m, 1e-3, 1e4, "must be in [1e-3, 1e4]")?;
        }
        range("mu_m", self.mu_m, 0.0, 10.0, "must be in [0, 10]")?;
        range("roughness", self.roughness, 1e-4, 0.5, "must be in [1e-4, 0.5]")?;
        range("e_over_eta_gd", self.e_over_eta_gd, 10.0, 1e12, "must be in [10, 1e12]")?;
        if let Some(e) = self.e_over_pp {
            if self.iv.is_none() {
                return Err(err("e_over_pp", e, "only valid with `iv` (imposed pressure); use `e_over_eta_gd`"));
            }
            range("e_over_pp", e, 10.0, 1e12, "must be in [10, 1e12]")?;
        }
        range("ks_over_kn", self.ks_over_kn, 0.0, 2.0, "must be in [0, 2]")?;
        range("keps", self.keps, 1e-3, 1e3, "must be in [1e-3, 1e3]")?;
        range("stokes", self.stokes, 1e-7, 1.0, "must be in [1e-7, 1]")?;
        range("lub_cutoff", self.lub_cutoff, 0.05, 3.0, "must be in [0.05, 3] (units of a)")?;
        range("theta", self.theta, 0.5, 1.0, "must be in [0.5, 1]")?;
        // Above ≈ √2 the leapfrog is unstable on the bound itself; up to 4 is
        // accepted so that an unstable run can be asked for (it ends `unstable`).
        range("dt_safety", self.dt_safety, 0.01, 4.0, "must be in [0.01, 4]")?;
        range("skin", self.skin, 0.01, 2.0, "must be in [0.01, 2] (units of a)")?;
        range("servo_gain", self.servo_gain, 0.0, 1.0, "must be in [0, 1]")?;
        range("servo_integral", self.servo_integral, 0.0, 1.0, "must be in [0, 1]")?;
        range("servo_filter_strain", self.servo_filter_strain, 1e-4, 10.0, "must be in [1e-4, 10]")?;
        range("bulk_margin", self.bulk_margin, 0.0, 20.0, "must be in [0, 20] (units of a)")?;
        range("target_rel_err", self.target_rel_err, 1e-4, 1.0, "must be in [1e-4, 1]")?;
        range("transient_window", self.transient_window, 0.01, 100.0, "must be in [0.01, 100]")?;
        range("transient_tol", self.transient_tol, 1e-5, 1.0, "must be in [1e-5, 1]")?;
        range("min_average_strain", self.min_average_strain, 0.0, 1e4, "must be in [0, 1e4]")?;
        range("max_strain", self.max_strain, 0.01, 1e5, "must be in [0.01, 1e5]")?;
        range("sample_strain", self.sample_strain, 1e-5, 1.0, "must be in [1e-5, 1]")?;
        if self.sample_strain > self.max_strain {
            return Err(err("sample_strain", self.sample_strain, "must not exceed `max_strain`"));
        }
        if self.threads == 0 || self.threads > 1024 {
            return Err(err("threads", self.threads, "must be in [1, 1024]"));
        }
        if let Some(side) = self.le_side() {
            let r_max = 1.0 + 3.0 * self.polydispersity;
            let need = LE_MIN_SIDE_RATIO * (2.0 * r_max + self.lub_cutoff + self.skin);
            if side < need {
                return Err(err(
                    "n",
                    self.n,
                    &format!(
                        "too few spheres for boundary = \"lees_edwards\": the cubic cell side {side:.2}a \
                         must be ≥ {need:.2}a ({LE_MIN_SIDE_RATIO} × (2 r_max + lub_cutoff + skin)); raise `n` or lower `phi`"
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The boundary control this run uses (after validation).
    pub fn control(&self) -> Control {
        match (self.iv, self.phi) {
            (Some(iv), _) => Control::ImposedPressure { iv },
            (None, Some(phi)) => Control::ImposedVolume { phi },
            (None, None) => Control::ImposedVolume { phi: 0.5 },
        }
    }

    /// The time-step rule (absent = stiffness).
    pub fn dt_rule(&self) -> DtRule {
        self.dt_rule.unwrap_or(DtRule::Stiffness)
    }

    /// The boundary in y (absent = plates).
    pub fn boundary_kind(&self) -> BoundaryKind {
        self.boundary.unwrap_or(BoundaryKind::Plates)
    }

    /// The spheres of the plates (absent = slab).
    pub fn wall_kind(&self) -> WallKind {
        self.walls.unwrap_or(WallKind::Slab)
    }

    /// Distance from each plate's reference plane to where the mobile spheres'
    /// material starts, on average (units of a): the open height is H − 2·this
    /// ([`crate::prepare::PLATE_EXCLUSION`] for the lattice,
    /// [`crate::walls::SLAB_EXCLUSION`] for the slab).
    pub fn wall_exclusion(&self) -> f64 {
        match self.wall_kind() {
            WallKind::Lattice => PLATE_EXCLUSION,
            WallKind::Slab => SLAB_EXCLUSION,
        }
    }

    /// Whether the pore fluid is coupled (`pore_pressure = true`).
    pub fn pore_pressure(&self) -> bool {
        self.pore_pressure == Some(true)
    }

    /// How the lubricated pairs are chosen (absent = cutoff).
    pub fn neighbour_kind(&self) -> NeighbourKind {
        self.neighbours.unwrap_or(NeighbourKind::Cutoff)
    }

    /// Estimated side of the cubic Lees–Edwards cell, L = (N ⟨4πr³/3⟩ / φ)^(1/3) with
    /// ⟨r³⟩ = 1 + 3σ² for unit-mean Gaussian radii, or `None` for plates. The cell
    /// itself is built from the drawn radii (`prepare`), within a fraction of a percent of this.
    pub fn le_side(&self) -> Option<f64> {
        match (self.boundary_kind(), self.control()) {
            (BoundaryKind::LeesEdwards, _) => {
                // At imposed pressure: the preparation's target (the servo then changes L_y only).
                let phi = self.compression_target();
                let s2 = self.polydispersity * self.polydispersity;
                let v = self.n as f64 * 4.0 / 3.0 * std::f64::consts::PI * (1.0 + 3.0 * s2);
                Some((v / phi).cbrt())
            }
            (BoundaryKind::Plates, _) => None,
        }
    }

    /// Target of the compression stage: the imposed φ, or for imposed pressure
    /// 90 % of a first guess from the paper's own laws (Eqs. 13 and 15); the
    /// compression also stops when the wall pressure reaches the target, and the
    /// servo does the rest under shear. The guess only shortens the transient.
    pub fn compression_target(&self) -> f64 {
        match self.control() {
            Control::ImposedVolume { phi } => phi,
            Control::ImposedPressure { iv } => {
                let phi_m = 0.6301 - 0.0794 * (1.0 - (-self.mu_m / 0.4032).exp());
                (0.9 * phi_m / (1.0 + iv.sqrt())).clamp(0.05, 0.58)
            }
        }
    }

    /// E/(η γ̇), i.e. k_n/a in internal units.
    pub fn stiffness(&self) -> f64 {
        match (self.e_over_pp, self.iv) {
            (Some(e), Some(iv)) => e / iv,
            _ => self.e_over_eta_gd,
        }
    }

    /// Parses a job file (TOML or JSON text already decoded into a `serde_json::Value`).
    pub fn from_json(v: &serde_json::Value) -> Result<Self, serde_json::Error> {
        serde_json::from_value(v.clone())
    }
}

/// Dimensional inputs (SI units), converted to the dimensionless groups of
/// [`Params`]: I_v = η γ̇ / P_p, St = ρ a² γ̇ / η, E/(η γ̇). Lengths in the
/// simulation stay in units of the mean radius a.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawInputs {
    /// Fluid viscosity η_f [Pa s].
    pub viscosity: f64,
    /// Nominal shear rate γ̇ [1/s].
    pub shear_rate: f64,
    /// Particle density ρ [kg/m³].
    pub density: f64,
    /// Mean particle radius a [m].
    pub radius: f64,
    /// Contact modulus E [Pa] (k_n = a E).
    pub youngs_modulus: f64,
    /// Imposed particle pressure P_p [Pa]; omit for an imposed-volume run (`phi`).
    pub pressure: Option<f64>,
}

impl RawInputs {
    /// Writes the groups into `p` (iv when a pressure is given, stokes, e_over_eta_gd).
    /// Every raw value must be finite and positive.
    pub fn apply(&self, p: &mut Params) -> Result<(), ParamError> {
        let pos = |k: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(err(&format!("raw.{k}"), v, "must be finite and > 0 (SI units)"))
            }
        };
        pos("viscosity", self.viscosity)?;
        pos("shear_rate", self.shear_rate)?;
        pos("density", self.density)?;
        pos("radius", self.radius)?;
        pos("youngs_modulus", self.youngs_modulus)?;
        let visc_stress = self.viscosity * self.shear_rate;
        if let Some(pp) = self.pressure {
            pos("pressure", pp)?;
            p.iv = Some(visc_stress / pp);
            p.phi = None;
        }
        p.stokes = self.density * self.radius * self.radius * self.shear_rate / self.viscosity;
        p.e_over_eta_gd = self.youngs_modulus / visc_stress;
        p.e_over_pp = None;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_need_a_control() {
        let p = Params::default();
        assert_eq!(p.validate().unwrap_err().key, "iv/phi");
        let p = Params { iv: Some(1e-2), ..Params::default() };
        p.validate().unwrap();
    }

    #[test]
    fn phi_above_rcp_is_rejected_with_its_key() {
        let p = Params { phi: Some(0.7), ..Params::default() };
        let e = p.validate().unwrap_err();
        assert_eq!(e.key, "phi");
        assert!(e.allowed.contains("0.64"));
    }

    #[test]
    fn unknown_keys_are_rejected() {
        let v = serde_json::json!({"iv": 0.1, "viscosity": -1.0});
        let e = Params::from_json(&v).unwrap_err().to_string();
        assert!(e.contains("viscosity"), "{e}");
    }

    #[test]
    fn raw_inputs_convert_to_groups_and_reject_negative_viscosity() {
        let raw = RawInputs {
            viscosity: 1e-3,
            shear_rate: 10.0,
            density: 2500.0,
            radius: 1e-4,
            youngs_modulus: 1e9,
            pressure: Some(1.0),
        };
        let mut p = Params::default();
        raw.apply(&mut p).unwrap();
        assert!((p.iv.unwrap() - 1e-2).abs() < 1e-15);
        assert!((p.stokes - 2500.0 * 1e-8 * 10.0 / 1e-3).abs() < 1e-12);
        assert!((p.e_over_eta_gd - 1e11).abs() < 1.0);
        let bad = RawInputs { viscosity: -1.0, ..raw };
        assert_eq!(bad.apply(&mut p).unwrap_err().key, "raw.viscosity");
    }

    #[test]
    fn lees_edwards_side_at_imposed_volume_and_pressure() {
        let v = serde_json::json!({"phi": 0.5, "boundary": "lees_edwards", "n": 1000});
        let p = Params::from_json(&v).unwrap();
        p.validate().unwrap();
        assert!((p.le_side().unwrap() - 20.3).abs() < 0.2, "{:?}", p.le_side());
        // Imposed pressure: the side at the preparation's target φ.
        let p = Params { iv: Some(0.01), phi: None, ..p };
        p.validate().unwrap();
        let phi = p.compression_target();
        let expect = (1000.0 * 4.0 / 3.0 * std::f64::consts::PI * (1.0 + 3.0 * p.polydispersity.powi(2)) / phi).cbrt();
        assert!((p.le_side().unwrap() - expect).abs() < 1e-9, "{:?} vs {expect}", p.le_side());
    }

    #[test]
    fn lees_edwards_cell_must_hold_the_pair_reach() {
        let p = Params { n: 30, phi: Some(0.5), boundary: Some(BoundaryKind::LeesEdwards), ..Params::default() };
        assert_eq!(p.validate().unwrap_err().key, "n");
    }

    #[test]
    fn boundary_plates_is_the_absent_default_and_unknown_values_are_named() {
        let p = Params::from_json(&serde_json::json!({"phi": 0.5, "boundary": "plates"})).unwrap();
        assert_eq!(p.boundary, None);
        assert_eq!(serde_json::to_value(&p).unwrap()["boundary"], serde_json::Value::Null);
        let e = Params::from_json(&serde_json::json!({"phi": 0.5, "boundary": "periodic"})).unwrap_err().to_string();
        assert!(e.contains("plates") && e.contains("lees_edwards"), "{e}");
    }

    #[test]
    fn walls_slab_is_the_absent_default_and_misuse_is_named() {
        let p = Params::from_json(&serde_json::json!({"phi": 0.5, "walls": "slab"})).unwrap();
        assert_eq!((p.walls, p.wall_kind()), (None, WallKind::Slab));
        assert_eq!(serde_json::to_value(&p).unwrap()["walls"], serde_json::Value::Null);
        assert_eq!(p.wall_exclusion(), crate::walls::SLAB_EXCLUSION);
        let p = Params::from_json(&serde_json::json!({"phi": 0.5, "walls": "lattice"})).unwrap();
        assert_eq!((p.wall_kind(), p.wall_exclusion()), (WallKind::Lattice, crate::prepare::PLATE_EXCLUSION));
        let e = Params::from_json(&serde_json::json!({"phi": 0.5, "walls": "smooth"})).unwrap_err().to_string();
        assert!(e.contains("slab") && e.contains("lattice"), "{e}");
        let bad = |j: serde_json::Value| Params::from_json(&j).unwrap().validate().unwrap_err();
        let e = bad(serde_json::json!({"phi": 0.5, "walls": "lattice", "wall_thickness": 3.0}));
        assert_eq!(e.key, "wall_thickness");
        let e = bad(serde_json::json!({"phi": 0.5, "wall_thickness": 0.5}));
        assert!(e.key == "wall_thickness" && e.allowed.contains("[1, 12]"), "{e}");
        let e = bad(serde_json::json!({"phi": 0.5, "n": 500, "boundary": "lees_edwards", "walls": "lattice"}));
        assert_eq!(e.key, "walls");
        let e = bad(serde_json::json!({"phi": 0.5, "n": 500, "boundary": "lees_edwards", "wall_thickness": 3.0}));
        assert_eq!(e.key, "wall_thickness");
        assert!(Params::from_json(&serde_json::json!({"phi": 0.5, "wall_thickness": 3.0})).unwrap().validate().is_ok());
    }

    #[test]
    fn neighbours_cutoff_is_the_absent_default_and_unknown_values_are_named() {
        let p = Params::from_json(&serde_json::json!({"phi": 0.5, "neighbours": "cutoff"})).unwrap();
        assert_eq!(p.neighbours, None);
        assert_eq!(p.neighbour_kind(), NeighbourKind::Cutoff);
        assert_eq!(serde_json::to_value(&p).unwrap()["neighbours"], serde_json::Value::Null);
        let p = Params::from_json(&serde_json::json!({"phi": 0.5, "neighbours": "delaunay"})).unwrap();
        assert_eq!(p.neighbours, Some(NeighbourKind::Delaunay));
        assert_eq!(serde_json::to_value(&p).unwrap()["neighbours"], "delaunay");
        let e = Params::from_json(&serde_json::json!({"phi": 0.5, "neighbours": "voronoi"})).unwrap_err().to_string();
        assert!(e.contains("cutoff") && e.contains("delaunay"), "{e}");
    }

    #[test]
    fn elastic_number_converts_to_internal_stiffness() {
        let p = Params { iv: Some(1e-3), e_over_pp: Some(1e4), ..Params::default() };
        assert_eq!(p.stiffness(), 1e7);
    }
}

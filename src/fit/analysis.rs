//! The fits of one set of results: φ_m per μ_m group (three methods), Eqs. 13, 14
//! (contact and lubrication parts), 15, and the comparisons of Eqs. 14 and 16 and of
//! Boyer et al.'s experimental μ(I_v) with the data. Pure functions over `&[ResultRow]`;
//! no I/O.

use super::laws::{self, PAPER};
use super::lsq::{self, Fit, ParamSpec, Point};
use crate::store::ResultRow;
use serde::{Deserialize, Serialize};
use sim_core::outcome::names;
use sim_core::profiles::{Layering, Profiles};
use sim_core::{BoundaryKind, Estimate, Outcome};

/// Options of the analysis (the `sweep fit` flags).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FitOptions {
    /// Largest I_v used for φ_m (paper: the power law holds for 10⁻⁴ ≤ I_v ≤ 10⁻¹).
    pub iv_max: f64,
    /// Smallest μ_m counted as frictional for the contact part of Eq. 14 (paper §III E: μ_m ≥ 0.36).
    pub frictional_min: f64,
    /// Relative floor on the standard error of every point (weights of rows with sem = 0).
    pub sem_floor: f64,
    /// Largest I_v of Eq. 15's exponent fit (paper: Fig. 7b shows the power law up to
    /// I_v = 0.1, the range of Boyer et al.'s correlation).
    #[serde(default = "default_eq15_iv_max")]
    pub eq15_iv_max: f64,
}

fn default_eq15_iv_max() -> f64 {
    0.1
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions { iv_max: 0.1, frictional_min: 0.36, sem_floor: 0.01, eq15_iv_max: default_eq15_iv_max() }
    }
}

/// The observables of one steady row that the fits use.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DataPoint {
    /// Row key (the point key, which encodes the replica).
    pub key: String,
    /// Microscopic friction μ_m.
    pub mu_m: f64,
    /// Viscous number: the measured one if reported, else the imposed one (its error is ignored).
    pub iv: f64,
    /// Bulk solid fraction.
    pub phi: Estimate,
    /// μ = τ/P_p.
    pub mu: Option<Estimate>,
    /// Contact part μ_C.
    pub mu_c: Option<Estimate>,
    /// Lubrication part μ_L.
    pub mu_l: Option<Estimate>,
    /// Normal lubrication part μ_L^N.
    pub mu_ln: Option<Estimate>,
    /// Shear lubrication part μ_L^S.
    pub mu_ls: Option<Estimate>,
    /// Relative viscosity η_r.
    pub eta_r: Option<Estimate>,
    /// Inertial (kinetic) share of the shear stress.
    #[serde(default)]
    pub inertial_frac: Option<Estimate>,
    /// Bulk shear rate over the nominal one (profile slope; absent in older results).
    pub shear_rate_ratio: Option<Estimate>,
    /// Whether the row carries its series (so `sweep show` can draw it).
    pub has_series: bool,
    /// The profiles across the gap (absent in older results).
    #[serde(default)]
    pub profiles: Option<Profiles>,
    /// The walls' exclusion (a, `Params::wall_exclusion`) of a plate row; `None` for
    /// Lees–Edwards (no walls).
    #[serde(default)]
    pub wall_exclusion: Option<f64>,
    /// Every average of the row (the report's table of averages, by
    /// `sim_core::outcome::OBSERVABLES`).
    #[serde(default)]
    pub observables: std::collections::BTreeMap<String, Estimate>,
}

/// Distance (a) beyond the walls' exclusion where the layering index of the report starts:
/// the first layers next to a wall (period ≈ 2a) are left out.
pub const LAYERING_FROM_WALL: f64 = 3.0;

impl DataPoint {
    /// The profiles of a plate row with its walls' exclusion (a), if the row carries them.
    pub fn wall_profiles(&self) -> Option<(&Profiles, f64)> {
        Some((self.profiles.as_ref()?, self.wall_exclusion?))
    }
    /// The layering index of φ(y) beyond [`LAYERING_FROM_WALL`] from the exclusion
    /// ([`Profiles::layering`]); `None` without wall profiles.
    pub fn layering(&self) -> Option<Layering> {
        let (p, e) = self.wall_profiles()?;
        p.layering(e, LAYERING_FROM_WALL)
    }
}

/// A fit or comparison that could not be made, and why.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Skipped {
    /// Which fit.
    pub name: String,
    /// Why (what is missing).
    pub why: String,
}

/// A value of φ_m from one method.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MethodValue {
    /// φ_m.
    pub value: f64,
    /// Its statistical standard error.
    pub se: f64,
}

/// φ_m of one μ_m group by each method, and the value retained.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GroupPhiM {
    /// μ_m of the group.
    pub mu_m: f64,
    /// Steady points in the group (all I_v).
    pub n_points: usize,
    /// Points with I_v ≤ `iv_max`, used by the first two methods.
    pub n_low: usize,
    /// Paper's method: φ = φ_m(1 − A I_v^α), i.e. ln(1 − φ/φ_m) = ln A + α ln I_v, fitted jointly
    /// (the residuals are taken on φ, where the standard errors are).
    pub power_law: Option<Fit>,
    /// Boyer's form φ = φ_m/(1 + I_v^½) on the same points.
    pub boyer: Option<Fit>,
    /// Weighted mean φ at the lowest I_v (a lower bound of φ_m).
    pub lowest_iv_mean: Option<MethodValue>,
    /// The lowest I_v of the group.
    pub lowest_iv: f64,
    /// Method retained: "power law", or a fallback when it failed.
    pub method: String,
    /// Retained φ_m.
    pub phi_m: f64,
    /// Statistical standard error of the retained value.
    pub se_stat: f64,
    /// Sample standard deviation of the available methods (0 with one method).
    pub spread: f64,
    /// √(se_stat² + spread²): the uncertainty used downstream (Eq. 13, Fig. 6).
    pub se: f64,
    /// Eq. 15's exponent fitted on this group alone (I_v ≤ `eq15_iv_max`, φ_m retained).
    #[serde(default)]
    pub eq15: Option<Fit>,
}

/// A comparison of a law (no fitted parameter) with data.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    /// What is compared.
    pub name: String,
    /// Which coefficients ("ours" or "paper").
    pub coefficients: String,
    /// Points.
    pub n_points: usize,
    /// χ²/n with the floored standard errors.
    pub chi2_per_point: f64,
    /// √(mean((model − data)/data)²).
    pub rms_rel_dev: f64,
}

/// Code version and inputs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// `sweep::GIT_REVISION`.
    pub git_revision: String,
    /// `sim_core::MODEL_VERSION`.
    pub model_version: String,
    /// Campaign filter, if any.
    pub campaign: Option<String>,
    /// The campaigns the rows come from, with their number of rows (several when no
    /// filter was given and the source holds several: they are fitted together).
    #[serde(default)]
    pub campaigns: Vec<(String, usize)>,
    /// Rows read.
    pub n_rows: usize,
    /// Rows with outcome `steady`.
    pub n_steady: usize,
    /// Steady rows usable (finite I_v > 0 and φ).
    pub n_used: usize,
    /// Model versions found in the rows.
    pub row_model_versions: Vec<String>,
}

/// Everything `sweep fit` computes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Analysis {
    /// Options used.
    pub options: FitOptions,
    /// Code version and input counts.
    pub provenance: Provenance,
    /// The paper's coefficients (printed beside ours).
    pub paper: laws::PaperCoefficients,
    /// φ_m per μ_m group.
    pub groups: Vec<GroupPhiM>,
    /// Successful global fits (Eq. 13, Eq. 15 n, Eq. 14 contact, Eq. 14 lubrication ×2).
    pub fits: Vec<Fit>,
    /// Comparisons of Eq. 14 (total μ) and Eq. 16 (η_r) with the data.
    pub comparisons: Vec<Comparison>,
    /// Fits that could not be made, with the reason.
    pub skipped: Vec<Skipped>,
    /// Data problems that did not stop the analysis (rows ignored, missing observables).
    pub warnings: Vec<String>,
    /// The fidelity checks against Eqs. 13–15 ([`super::claims::checks`]).
    #[serde(default)]
    pub checks: Vec<super::claims::Check>,
    /// The paper's §III statements beside ours ([`super::claims::claims`]).
    #[serde(default)]
    pub claims: Vec<super::claims::Claim>,
    /// The points used (for the figures; not part of the JSON output).
    #[serde(skip)]
    pub data: Vec<DataPoint>,
}

/// Fit names (stable: stored under these).
pub mod fit_names {
    /// Eq. 13.
    pub const EQ13: &str = "eq13_phi_m_of_mu_m";
    /// Eq. 15's exponent.
    pub const EQ15: &str = "eq15_n";
    /// Eq. 14 contact part.
    pub const EQ14_CONTACT: &str = "eq14_contact";
    /// Eq. 14 lubrication part with the measured φ.
    pub const EQ14_LUB: &str = "eq14_lub_measured_phi";
    /// Eq. 14 lubrication part with φ = φ_m/(1 + I_v^½).
    pub const EQ14_LUB_EQ15: &str = "eq14_lub_eq15_phi";
}

impl Analysis {
    /// The successful fit called `name`.
    pub fn fit(&self, name: &str) -> Option<&Fit> {
        self.fits.iter().find(|f| f.name == name)
    }
    /// φ_m of the group with this μ_m.
    pub fn phi_m(&self, mu_m: f64) -> Option<f64> {
        self.groups.iter().find(|g| same_mu(g.mu_m, mu_m)).map(|g| g.phi_m)
    }
    /// Every fit (global and per group), for storing.
    pub fn all_fits(&self) -> Vec<&Fit> {
        let mut v: Vec<&Fit> =
            self.groups.iter().flat_map(|g| g.power_law.iter().chain(g.boyer.iter()).chain(g.eq15.iter())).collect();
        v.extend(self.fits.iter());
        v
    }
}

fn same_mu(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * (1.0 + a.abs())
}

fn est(r: &ResultRow, name: &str, warn: &mut Vec<String>, key: &str) -> Option<Estimate> {
    let e = *r.result.observables.get(name)?;
    if e.mean.is_finite() && (e.sem.is_finite() && e.sem >= 0.0) {
        Some(e)
    } else {
        warn.push(format!("row {key}: observable {name} is not finite (mean {}, sem {}), ignored", e.mean, e.sem));
        None
    }
}

/// Keeps the steady imposed-pressure rows and reads their observables. Returns the
/// points, the warnings and the number of steady rows.
///
/// Imposed-volume rows (the stiffness and roughness studies of Fig. 1, or
/// Lees–Edwards runs) are left out of the constitutive fits, with one warning:
/// the paper determines φ(I_v) and μ(I_v) at imposed pressure (§II D), and the
/// sensitivity rows are of other materials (E, ϵ) than the main grid.
pub fn extract(rows: &[ResultRow]) -> (Vec<DataPoint>, Vec<String>, usize) {
    let mut warn = Vec::new();
    let mut pts = Vec::new();
    let mut n_steady = 0;
    let mut n_volume = 0;
    for r in rows.iter() {
        if r.result.outcome != Outcome::Steady {
            continue;
        }
        n_steady += 1;
        if r.params.iv.is_none() {
            n_volume += 1;
            continue;
        }
        // The point key already encodes the replica (see `ResultRow::point_key`).
        let key = r.point_key.clone();
        let iv = match est(r, names::IV, &mut warn, &key).map(|e| e.mean).or(r.params.iv) {
            Some(v) if v.is_finite() && v > 0.0 => v,
            other => {
                warn.push(format!("row {key}: no finite positive I_v (got {other:?}), row ignored"));
                continue;
            }
        };
        let Some(phi) = est(r, names::PHI, &mut warn, &key).filter(|e| e.mean > 0.0 && e.mean < 1.0) else {
            warn.push(format!("row {key}: no valid solid fraction phi, row ignored"));
            continue;
        };
        if !r.params.mu_m.is_finite() {
            warn.push(format!("row {key}: mu_m is not finite, row ignored"));
            continue;
        }
        let mu = est(r, names::MU, &mut warn, &key);
        let mu_c = est(r, names::MU_C, &mut warn, &key);
        let mu_ln = est(r, names::MU_LN, &mut warn, &key);
        let mu_ls = est(r, names::MU_LS, &mut warn, &key);
        let mu_l = est(r, names::MU_L, &mut warn, &key).or(match (mu_ln, mu_ls) {
            (Some(a), Some(b)) => Some(Estimate { mean: a.mean + b.mean, sem: a.sem.hypot(b.sem) }),
            _ => None,
        });
        let eta_r = est(r, names::ETA_R, &mut warn, &key);
        let inertial_frac = r.result.observables.get(names::INERTIAL_FRAC).copied();
        let shear_rate_ratio = r.result.observables.get(names::SHEAR_RATE_RATIO).copied();
        let has_series = r.result.series.is_some();
        let wall_exclusion = (r.params.boundary_kind() == BoundaryKind::Plates).then(|| r.params.wall_exclusion());
        pts.push(DataPoint {
            key,
            mu_m: r.params.mu_m,
            iv,
            phi,
            mu,
            mu_c,
            mu_l,
            mu_ln,
            mu_ls,
            eta_r,
            inertial_frac,
            shear_rate_ratio,
            has_series,
            profiles: r.result.profiles.clone(),
            wall_exclusion,
            observables: r.result.observables.clone(),
        });
    }
    if n_volume > 0 {
        warn.push(format!(
            "{n_volume} steady imposed-volume row(s) (sensitivity studies, Lees–Edwards) left out of the fits: \
             they use imposed-pressure rows only"
        ));
    }
    pts.sort_by(|a, b| a.mu_m.total_cmp(&b.mu_m).then(a.iv.total_cmp(&b.iv)));
    (pts, warn, n_steady)
}

/// Splits the (sorted) points by μ_m.
pub fn groups(pts: &[DataPoint]) -> Vec<(f64, Vec<&DataPoint>)> {
    let mut out: Vec<(f64, Vec<&DataPoint>)> = Vec::new();
    for p in pts {
        match out.last_mut() {
            Some((m, v)) if same_mu(*m, p.mu_m) => v.push(p),
            _ => out.push((p.mu_m, vec![p])),
        }
    }
    out
}

fn spec(name: &'static str, init: f64, lo: f64, hi: f64, positive: bool, paper: Option<f64>) -> ParamSpec {
    ParamSpec { name, init, lo, hi, positive, paper }
}

/// φ_m of one group by the three methods (see [`GroupPhiM`]).
pub fn phi_m_group(mu_m: f64, pts: &[&DataPoint], o: &FitOptions, skipped: &mut Vec<Skipped>) -> Option<GroupPhiM> {
    let tag = format!("mu_m={mu_m}");
    let low: Vec<Point> = pts
        .iter()
        .filter(|p| p.iv <= o.iv_max)
        .map(|p| Point { x: [p.iv, 0.0], y: p.phi.mean, sem: p.phi.sem, key: p.key.clone() })
        .collect();
    let boyer_f = |x: &[f64; 2], p: &[f64]| p[0] / (1.0 + x[0].sqrt());
    let boyer = match lsq::fit(
        &format!("phi_m_boyer[{tag}]"),
        "phi = phi_m/(1 + I_v^(1/2)), I_v <= iv_max",
        &low,
        &[spec("phi_m", 0.6, 0.2, 0.75, false, Some(laws::eq13_phi_m(mu_m, PAPER.phi0, PAPER.delta, PAPER.mu_star)))],
        &boyer_f,
        o.sem_floor,
    ) {
        Ok(f) => Some(f),
        Err(why) => {
            skipped.push(Skipped {
                name: format!("phi_m by phi_m/(1+I_v^1/2) ({tag})"),
                why: format!("{} (I_v <= {})", why, o.iv_max),
            });
            None
        }
    };
    let init = boyer
        .as_ref()
        .and_then(|f| f.get("phi_m"))
        .unwrap_or_else(|| low.iter().map(|p| p.y).fold(0.5, f64::max) + 0.02);
    // φ_m must exceed every φ used (else 1 − φ/φ_m < 0 has no logarithm): lower bound.
    let phi_max = low.iter().map(|p| p.y).fold(0.0, f64::max);
    let pl_f = |x: &[f64; 2], p: &[f64]| p[0] * (1.0 - p[1] * x[0].powf(p[2]));
    let power_law = match lsq::fit(
        &format!("phi_m_power_law[{tag}]"),
        "ln(1 - phi/phi_m) = ln A + alpha ln I_v, I_v <= iv_max (residuals on phi)",
        &low,
        &[
            spec(
                "phi_m",
                init.max(phi_max + 1e-3),
                phi_max.max(0.2),
                0.75,
                false,
                Some(laws::eq13_phi_m(mu_m, PAPER.phi0, PAPER.delta, PAPER.mu_star)),
            ),
            spec("A", 1.0, 1e-3, 1e3, true, Some(1.0)),
            spec("alpha", 0.5, 0.05, 3.0, true, Some(0.5)),
        ],
        &pl_f,
        o.sem_floor,
    ) {
        Ok(f) => Some(f),
        Err(why) => {
            skipped.push(Skipped {
                name: format!("phi_m by the power law ({tag})"),
                why: format!("{} (I_v <= {})", why, o.iv_max),
            });
            None
        }
    };
    let lowest_iv = pts.iter().map(|p| p.iv).fold(f64::INFINITY, f64::min);
    let at_low: Vec<&&DataPoint> = pts.iter().filter(|p| p.iv <= lowest_iv * 1.01).collect();
    let lowest_iv_mean = if at_low.is_empty() {
        None
    } else {
        let (mut sw, mut swy) = (0.0, 0.0);
        for p in &at_low {
            let s = lsq::sigma(&Point { x: [0.0; 2], y: p.phi.mean, sem: p.phi.sem, key: String::new() }, o.sem_floor);
            sw += 1.0 / (s * s);
            swy += p.phi.mean / (s * s);
        }
        Some(MethodValue { value: swy / sw, se: 1.0 / sw.sqrt() })
    };
    let val = |f: &Option<Fit>| {
        f.as_ref()
            .map(|f| MethodValue { value: f.get("phi_m").unwrap_or(f64::NAN), se: f.se("phi_m").unwrap_or(f64::NAN) })
    };
    let (method, chosen) = match (val(&power_law), val(&boyer), &lowest_iv_mean) {
        (Some(v), _, _) => ("power law", v),
        (None, Some(v), _) => ("phi_m/(1+I_v^1/2) (power law failed)", v),
        (None, None, Some(v)) => ("mean phi at the lowest I_v (both fits failed)", v.clone()),
        (None, None, None) => {
            skipped.push(Skipped { name: format!("phi_m ({tag})"), why: "no usable point".into() });
            return None;
        }
    };
    let vals: Vec<f64> =
        [val(&power_law), val(&boyer), lowest_iv_mean.clone()].into_iter().flatten().map(|m| m.value).collect();
    let spread = if vals.len() >= 2 {
        let m = vals.iter().sum::<f64>() / vals.len() as f64;
        (vals.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (vals.len() - 1) as f64).sqrt()
    } else {
        0.0
    };
    Some(GroupPhiM {
        mu_m,
        n_points: pts.len(),
        n_low: low.len(),
        power_law,
        boyer,
        lowest_iv_mean,
        lowest_iv,
        method: method.into(),
        phi_m: chosen.value,
        se_stat: chosen.se,
        spread,
        se: chosen.se.hypot(spread),
        eq15: None,
    })
}

/// Upper end of the I_v range of Boyer et al.'s experiments, over which their
/// correlation is compared with the data.
pub const BOYER_IV_MAX: f64 = 0.1;
/// Name of the comparison of Boyer et al.'s μ(I_v) with the frictional rows.
pub const BOYER_COMPARISON: &str = "Boyer total mu(I_v) (A1-A2), frictional rows, I_v <= 0.1";

fn compare(name: &str, coefficients: &str, pts: &[(f64, Estimate)], floor: f64) -> Option<Comparison> {
    let pts: Vec<&(f64, Estimate)> = pts.iter().filter(|(m, _)| m.is_finite()).collect();
    if pts.is_empty() {
        return None;
    }
    let n = pts.len() as f64;
    let mut chi2 = 0.0;
    let mut rel = 0.0;
    for (m, e) in &pts {
        let s = lsq::sigma(&Point { x: [0.0; 2], y: e.mean, sem: e.sem, key: String::new() }, floor);
        chi2 += ((m - e.mean) / s).powi(2);
        rel += ((m - e.mean) / e.mean).powi(2);
    }
    Some(Comparison {
        name: name.into(),
        coefficients: coefficients.into(),
        n_points: pts.len(),
        chi2_per_point: chi2 / n,
        rms_rel_dev: (rel / n).sqrt(),
    })
}

/// The campaigns of `rows` (sorted by name) with their number of rows.
pub fn campaign_counts(rows: &[ResultRow]) -> Vec<(String, usize)> {
    let mut m = std::collections::BTreeMap::<&str, usize>::new();
    for r in rows {
        *m.entry(r.campaign.as_str()).or_default() += 1;
    }
    m.into_iter().map(|(k, v)| (k.to_string(), v)).collect()
}

/// Runs every fit on `rows`. Never panics on bad data: what cannot be fitted is listed in
/// [`Analysis::skipped`] with the reason.
pub fn analyse(rows: &[ResultRow], o: &FitOptions, campaign: Option<&str>) -> Analysis {
    use fit_names::*;
    let (data, mut warnings, n_steady) = extract(rows);
    let mut skipped = Vec::new();
    let mut fits = Vec::new();
    let mut comparisons = Vec::new();
    let mut versions: Vec<String> = rows.iter().map(|r| r.result.model_version.clone()).collect();
    versions.sort();
    versions.dedup();
    let counts = campaign_counts(rows);
    if versions.len() > 1 {
        warnings.push(format!("rows come from several model versions {versions:?}: they are fitted together"));
    }
    let provenance = Provenance {
        git_revision: crate::GIT_REVISION.into(),
        model_version: sim_core::MODEL_VERSION.into(),
        campaign: campaign.map(str::to_owned),
        campaigns: counts,
        n_rows: rows.len(),
        n_steady,
        n_used: data.len(),
        row_model_versions: versions,
    };
    let all = [
        "phi_m per mu_m",
        EQ13,
        EQ15,
        EQ14_CONTACT,
        EQ14_LUB,
        EQ14_LUB_EQ15,
        "comparison eq14 total mu",
        "comparison eq16 eta_r",
        "comparison Boyer total mu",
    ];
    if data.is_empty() {
        let why = if rows.is_empty() {
            "no rows at all".to_string()
        } else if n_steady == 0 {
            format!("no steady rows ({} rows, none with outcome steady)", rows.len())
        } else {
            format!("no usable steady rows ({n_steady} steady, none at imposed pressure with a finite I_v > 0 and phi)")
        };
        skipped.extend(all.iter().map(|n| Skipped { name: n.to_string(), why: why.clone() }));
        return Analysis {
            options: o.clone(),
            provenance,
            paper: PAPER,
            groups: vec![],
            fits,
            comparisons,
            skipped,
            warnings,
            checks: vec![],
            claims: vec![],
            data,
        };
    }

    // φ_m per μ_m.
    let grouped = groups(&data);
    let mut gs: Vec<GroupPhiM> = grouped.iter().filter_map(|(m, v)| phi_m_group(*m, v, o, &mut skipped)).collect();
    // Eq. 15's exponent per group, on the range of the pooled fit.
    for g in gs.iter_mut() {
        let Some((_, pts)) = grouped.iter().find(|(m, _)| same_mu(*m, g.mu_m)) else { continue };
        let pts: Vec<Point> = pts
            .iter()
            .filter(|p| p.iv <= o.eq15_iv_max)
            .map(|p| Point { x: [p.iv, 0.0], y: p.phi.mean / g.phi_m, sem: p.phi.sem / g.phi_m, key: p.key.clone() })
            .collect();
        let name = format!("{EQ15}[mu_m={}]", g.mu_m);
        let f15 = |x: &[f64; 2], p: &[f64]| laws::eq15_ratio(x[0], p[0]);
        let eq = format!("phi/phi_m = 1/(1 + I_v^n), I_v <= {}, this group", o.eq15_iv_max);
        match lsq::fit(&name, &eq, &pts, &[spec("n", 0.5, 0.05, 3.0, true, Some(PAPER.n))], &f15, o.sem_floor) {
            Ok(f) if f.dof > 0 => g.eq15 = Some(f),
            Ok(_) => skipped.push(Skipped {
                name,
                why: format!("{} point(s) at I_v <= {}: no degree of freedom", pts.len(), o.eq15_iv_max),
            }),
            Err(why) => skipped.push(Skipped { name, why }),
        }
    }
    let gs = gs;
    let phi_m_of = |mu: f64| gs.iter().find(|g| same_mu(g.mu_m, mu)).map(|g| g.phi_m);

    // Eq. 13.
    let pts13: Vec<Point> = gs
        .iter()
        .filter(|g| g.se.is_finite())
        .map(|g| Point { x: [g.mu_m, 0.0], y: g.phi_m, sem: g.se, key: format!("mu_m={}", g.mu_m) })
        .collect();
    if pts13.len() < 3 {
        let why = match pts13.len() {
            0 => "no phi_m could be determined".to_string(),
            1 => format!("a single mu_m value ({}): phi_m(mu_m) needs at least 3 mu_m groups", pts13[0].x[0]),
            n => format!("{n} mu_m groups with a phi_m, at least 3 needed for 3 parameters"),
        };
        skipped.push(Skipped { name: EQ13.into(), why });
    } else {
        let f = |x: &[f64; 2], p: &[f64]| laws::eq13_phi_m(x[0], p[0], p[1], p[2]);
        let specs = [
            spec("phi0", 0.63, 0.2, 0.75, false, Some(PAPER.phi0)),
            spec("Delta", 0.08, -0.5, 0.5, false, Some(PAPER.delta)),
            spec("mu_star", 0.4, 1e-3, 100.0, true, Some(PAPER.mu_star)),
        ];
        match lsq::fit(EQ13, "phi_m = phi0 - Delta [1 - exp(-mu_m/mu_star)]", &pts13, &specs, &f, 0.0) {
            Ok(mut fit) => {
                // The rows behind Eq. 13 are those behind each φ_m.
                fit.row_keys = grouped.iter().flat_map(|(_, v)| v.iter().map(|p| p.key.clone())).collect();
                fit.row_keys.sort();
                fits.push(fit)
            }
            Err(why) => skipped.push(Skipped { name: EQ13.into(), why }),
        }
    }

    // Eq. 15: φ/φ_m = 1/(1 + I_v^n) over I_v ≤ eq15_iv_max, each point with its group's φ_m.
    let eq15_text =
        format!("phi/phi_m = 1/(1 + I_v^n), I_v <= {} (phi_m of each mu_m group, its error ignored)", o.eq15_iv_max);
    let pts15: Vec<Point> = data
        .iter()
        .filter(|p| p.iv <= o.eq15_iv_max)
        .filter_map(|p| {
            phi_m_of(p.mu_m).map(|pm| Point {
                x: [p.iv, 0.0],
                y: p.phi.mean / pm,
                sem: p.phi.sem / pm,
                key: p.key.clone(),
            })
        })
        .collect();
    let f15 = |x: &[f64; 2], p: &[f64]| laws::eq15_ratio(x[0], p[0]);
    match lsq::fit(EQ15, &eq15_text, &pts15, &[spec("n", 0.5, 0.05, 3.0, true, Some(PAPER.n))], &f15, o.sem_floor) {
        Ok(f) => fits.push(f),
        Err(why) => skipped.push(Skipped { name: EQ15.into(), why }),
    }

    // Eq. 14, contact part, frictional runs.
    let fric: Vec<&DataPoint> = data.iter().filter(|p| p.mu_m >= o.frictional_min).collect();
    let pts_c: Vec<Point> = fric
        .iter()
        .filter_map(|p| p.mu_c.map(|e| Point { x: [p.iv, 0.0], y: e.mean, sem: e.sem, key: p.key.clone() }))
        .collect();
    let fc = |x: &[f64; 2], p: &[f64]| laws::mu_contact(x[0], p[0], p[1], p[2]);
    let specs_c = [
        spec("mu1", PAPER.mu1, 0.0, 3.0, false, Some(PAPER.mu1)),
        spec("mu2", PAPER.mu2, 0.0, 10.0, false, Some(PAPER.mu2)),
        spec("I0", PAPER.i0, 1e-7, 100.0, true, Some(PAPER.i0)),
    ];
    if fric.is_empty() {
        skipped.push(Skipped {
            name: EQ14_CONTACT.into(),
            why: format!("no steady rows with mu_m >= {} (--frictional-min)", o.frictional_min),
        });
    } else {
        match lsq::fit(
            EQ14_CONTACT,
            "mu_C = mu1 + (mu2 - mu1)/(1 + I0/I_v), mu_m >= frictional_min",
            &pts_c,
            &specs_c,
            &fc,
            o.sem_floor,
        ) {
            Ok(f) => fits.push(f),
            Err(why) => {
                skipped.push(Skipped { name: EQ14_CONTACT.into(), why: format!("{why} (frictional rows with mu_c)") })
            }
        }
    }

    // Eq. 14, lubrication part, all runs: with the measured φ, and with φ = φ_m/(1 + I_v^½).
    let lub_spec = [spec("eta_int", PAPER.eta_int, 0.01, 20.0, false, Some(PAPER.eta_int))];
    let pts_l: Vec<Point> = data
        .iter()
        .filter_map(|p| p.mu_l.map(|e| Point { x: [p.iv, p.phi.mean], y: e.mean, sem: e.sem, key: p.key.clone() }))
        .collect();
    let fl = |x: &[f64; 2], p: &[f64]| laws::mu_lub(x[0], x[1], p[0]);
    match lsq::fit(EQ14_LUB, "mu_L = I_v (1 - phi)^(-[eta]), phi measured", &pts_l, &lub_spec, &fl, o.sem_floor) {
        Ok(f) => fits.push(f),
        Err(why) => skipped.push(Skipped { name: EQ14_LUB.into(), why: format!("{why} (rows with mu_l)") }),
    }
    let pts_l2: Vec<Point> = data
        .iter()
        .filter_map(|p| {
            Some(Point { x: [p.iv, phi_m_of(p.mu_m)?], y: p.mu_l?.mean, sem: p.mu_l?.sem, key: p.key.clone() })
        })
        .collect();
    let fl2 = |x: &[f64; 2], p: &[f64]| laws::mu_lub(x[0], x[1] * laws::eq15_ratio(x[0], 0.5), p[0]);
    match lsq::fit(
        EQ14_LUB_EQ15,
        "mu_L = I_v (1 - phi_m/(1 + I_v^(1/2)))^(-[eta])",
        &pts_l2,
        &lub_spec,
        &fl2,
        o.sem_floor,
    ) {
        Ok(f) => fits.push(f),
        Err(why) => {
            skipped.push(Skipped { name: EQ14_LUB_EQ15.into(), why: format!("{why} (rows with mu_l and a phi_m)") })
        }
    }

    // Comparisons of the total μ (Eq. 14) and η_r (Eq. 16) with the frictional data.
    let contact = fits.iter().find(|f| f.name == EQ14_CONTACT).map(|f| (f.get("mu1"), f.get("mu2"), f.get("I0")));
    let eta_b = fits.iter().find(|f| f.name == EQ14_LUB_EQ15).and_then(|f| f.get("eta_int"));
    let ours = match (contact, eta_b) {
        (Some((Some(mu1), Some(mu2), Some(i0))), Some(eta_int)) => {
            Some(laws::PaperCoefficients { mu1, mu2, i0, eta_int, ..PAPER })
        }
        _ => None,
    };
    for (label, coeffs) in [("ours", ours), ("paper", Some(PAPER))] {
        let Some(c) = coeffs else {
            skipped.push(Skipped {
                name: "comparison eq14 total mu (ours)".into(),
                why: "needs the eq14_contact and eq14_lub_eq15_phi fits".into(),
            });
            skipped.push(Skipped {
                name: "comparison eq16 eta_r (ours)".into(),
                why: "needs the eq14_contact and eq14_lub_eq15_phi fits".into(),
            });
            continue;
        };
        let mu_pts: Vec<(f64, Estimate)> =
            fric.iter().filter_map(|p| Some((laws::eq14_mu(p.iv, phi_m_of(p.mu_m)?, &c), p.mu?))).collect();
        match compare("eq14 total mu(I_v), frictional rows, phi_m of each group", label, &mu_pts, o.sem_floor) {
            Some(cmp) => comparisons.push(cmp),
            None => skipped.push(Skipped {
                name: format!("comparison eq14 total mu ({label})"),
                why: "no frictional rows with mu and a phi_m".into(),
            }),
        }
        let eta_pts: Vec<(f64, Estimate)> = fric
            .iter()
            .filter_map(|p| {
                Some((laws::eq16_eta_r(p.phi.mean, phi_m_of(p.mu_m)?, c.mu1, c.mu2, c.i0, c.eta_int), p.eta_r?))
            })
            .collect();
        match compare("eq16 eta_r(phi), frictional rows, phi_m of each group", label, &eta_pts, o.sem_floor) {
            Some(cmp) => comparisons.push(cmp),
            None => skipped.push(Skipped {
                name: format!("comparison eq16 eta_r ({label})"),
                why: "no frictional rows with eta_r and a phi_m".into(),
            }),
        }
    }

    // Boyer et al.'s correlation of their imposed-pressure experiments (A1–A2), which the
    // paper reports its μ(I_v) to match (Fig. 5), over the experiments' range I_v ≤ 0.1.
    let boyer_pts: Vec<(f64, Estimate)> = fric
        .iter()
        .filter(|p| p.iv <= BOYER_IV_MAX)
        .filter_map(|p| Some((laws::Correlation::Boyer.mu(p.iv), p.mu?)))
        .collect();
    match compare(BOYER_COMPARISON, "Boyer", &boyer_pts, o.sem_floor) {
        Some(cmp) => comparisons.push(cmp),
        None => skipped.push(Skipped {
            name: "comparison Boyer total mu".into(),
            why: format!("no frictional rows with mu at I_v <= {BOYER_IV_MAX}"),
        }),
    }

    let mut an = Analysis {
        options: o.clone(),
        provenance,
        paper: PAPER,
        groups: gs,
        fits,
        comparisons,
        skipped,
        warnings,
        checks: vec![],
        claims: vec![],
        data,
    };
    an.checks = super::claims::checks(&an);
    an.claims = super::claims::claims(&an);
    an
}

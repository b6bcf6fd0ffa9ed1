//! Synthetic result rows drawn from the paper's laws with Gaussian noise, for tests,
//! fixtures and demonstrations of the fits. Not simulation output: every row's
//! `reason` says "synthetic".

use super::laws::{self, PaperCoefficients};
use crate::store::ResultRow;
use sim_core::outcome::names;
use sim_core::profiles::{Profile, Profiles, BIN_WIDTH};
use sim_core::{BoundaryKind, Estimate, Outcome, Params, RunResult};
use std::collections::BTreeMap;
use std::f64::consts::PI;

/// A tiny deterministic generator (SplitMix64) with uniform and normal deviates.
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    /// A generator from a seed.
    pub fn new(seed: u64) -> Self {
        Rng(seed)
    }
    /// Next 64 random bits (SplitMix64, Steele, Lea & Flood 2014).
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in (0, 1).
    pub fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    /// Standard normal (Box–Muller).
    pub fn normal(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

/// What to generate.
#[derive(Clone, Debug)]
pub struct SynthSpec {
    /// μ_m values (one group each).
    pub mu_ms: Vec<f64>,
    /// Imposed I_v values (the same for each group).
    pub ivs: Vec<f64>,
    /// Coefficients of Eqs. 13–15 used to generate the data.
    pub coeffs: PaperCoefficients,
    /// Relative noise (and reported relative sem) on the stresses μ, μ_C, μ_L, η_r.
    pub rel_noise: f64,
    /// Absolute noise (and reported sem) on φ.
    pub phi_noise: f64,
    /// Seed.
    pub seed: u64,
    /// Campaign name written in the rows.
    pub campaign: String,
}

impl SynthSpec {
    /// The paper's laws for μ_m ∈ {0, 0.4, 1}, eight I_v from 10⁻⁴ to 3.
    pub fn paper_default() -> Self {
        SynthSpec {
            mu_ms: vec![0.0, 0.4, 1.0],
            ivs: vec![1e-4, 4e-4, 2e-3, 1e-2, 4e-2, 0.15, 0.6, 3.0],
            coeffs: laws::PAPER,
            rel_noise: 0.02,
            phi_noise: 0.001,
            seed: 2019,
            campaign: "synthetic".into(),
        }
    }
}

/// μ₁ of the contact law for weakly frictional spheres (the paper's §III E: ≈ 0.1 at μ_m = 0,
/// the frictional value above μ_m = 0.36): a linear ramp, an assumption of this generator.
pub fn synthetic_mu1(mu_m: f64, c: &PaperCoefficients) -> f64 {
    0.1 + (c.mu1 - 0.1) * (mu_m / 0.36).min(1.0)
}

/// Rows from the laws: φ_m by Eq. 13, φ by Eq. 15 with exponent `n`, μ_C by Eq. 14's contact
/// part (μ₁ from [`synthetic_mu1`]), μ_L = I_v(1 − φ)^{−[η]} split 2/3 normal, 1/3 shear,
/// μ = μ_C + μ_L, η_r = μ/I_v; each observable with independent Gaussian noise.
pub fn rows(s: &SynthSpec) -> Vec<ResultRow> {
    let mut rng = Rng::new(s.seed);
    let c = &s.coeffs;
    let mut out = Vec::new();
    for &mu_m in &s.mu_ms {
        let phi_m = laws::eq13_phi_m(mu_m, c.phi0, c.delta, c.mu_star);
        for &iv in &s.ivs {
            let phi = phi_m * laws::eq15_ratio(iv, c.n);
            let mu_c = laws::mu_contact(iv, synthetic_mu1(mu_m, c), c.mu2, c.i0);
            let mu_l = laws::mu_lub(iv, phi, c.eta_int);
            let mut noisy = |v: f64, rel: f64| {
                let m = v * (1.0 + rel * rng.normal());
                Estimate { mean: m, sem: rel * v.abs() }
            };
            let mut obs = BTreeMap::new();
            let mu_c_e = noisy(mu_c, s.rel_noise);
            let mu_ln = noisy(mu_l * 2.0 / 3.0, s.rel_noise);
            let mu_ls = noisy(mu_l / 3.0, s.rel_noise);
            let mu_e = noisy(mu_c + mu_l, s.rel_noise);
            let eta_e = noisy((mu_c + mu_l) / iv, s.rel_noise);
            let phi_e = Estimate { mean: phi + s.phi_noise * rng.normal(), sem: s.phi_noise };
            let iv_e = Estimate { mean: iv, sem: 0.0 };
            obs.insert(names::MU_C.to_string(), mu_c_e);
            obs.insert(names::MU_LN.to_string(), mu_ln);
            obs.insert(names::MU_LS.to_string(), mu_ls);
            obs.insert(
                names::MU_L.to_string(),
                Estimate { mean: mu_ln.mean + mu_ls.mean, sem: mu_ln.sem.hypot(mu_ls.sem) },
            );
            obs.insert(names::MU.to_string(), mu_e);
            obs.insert(names::ETA_R.to_string(), eta_e);
            obs.insert(names::PHI.to_string(), phi_e);
            obs.insert(names::IV.to_string(), iv_e);
            obs.insert(names::P_P.to_string(), Estimate { mean: 1.0 / iv, sem: 0.0 });
            let params = Params { iv: Some(iv), mu_m, seed: out.len() as u64 + 1, ..Params::default() };
            let result = RunResult {
                model_version: sim_core::MODEL_VERSION.into(),
                outcome: Outcome::Steady,
                reason: "synthetic: drawn from the paper's laws with Gaussian noise".into(),
                strain: 20.0,
                transient_strain: Some(5.0),
                steps: 0,
                dt: 0.0,
                samples: 1500,
                observables: obs,
                series: None,
                profiles: None,
                finder: None,
            };
            out.push(ResultRow {
                warm_from: None,
                stages: Vec::new(),
                campaign: s.campaign.clone(),
                point_key: format!("synthetic-mu{mu_m}-iv{iv:e}"),
                replica: 0,
                params,
                result,
                git_revision: "synthetic".into(),
                wall_seconds: 0.0,
            });
        }
    }
    out
}

/// What [`add_wall_profiles`] draws.
#[derive(Clone, Debug)]
pub struct WallSpec {
    /// Gap H (a) at φ = 0.55; H scales as 0.55/φ (the same spheres, denser or looser).
    pub gap: f64,
    /// Amplitude of the first layers' modulation next to each wall, relative to φ̄: a damped
    /// cosine of period 2a and decay length 1a.
    pub wall_layering: f64,
    /// Amplitude A of a modulation A sin(πy/a) across the whole gap (its layering index is A/√2).
    pub bulk_layering: f64,
    /// Noise (and reported sem) of φ per bin, relative to φ̄.
    pub phi_noise: f64,
    /// Seed (profiles use their own stream, so the rows' observables do not change).
    pub seed: u64,
}

impl Default for WallSpec {
    fn default() -> Self {
        WallSpec { gap: 30.0, wall_layering: 0.5, bulk_layering: 0.02, phi_noise: 0.008, seed: 23 }
    }
}

/// The synthetic bulk shear rate over the nominal one: 0.98 at low I_v, falling towards 0.83
/// at high I_v (an assumption of this generator, so that some rows fall below the report's flag).
pub fn synthetic_shear_rate_ratio(iv: f64) -> f64 {
    0.98 - 0.15 * iv / (iv + 0.3)
}

/// Gives every plate row (not Lees–Edwards) synthetic profiles across the gap: bins of
/// [`BIN_WIDTH`], φ(d) = φ̄ (1 − e^{−d/e}) (1 + L e^{−d} cos(π(d − 1))) (1 + A sin(πy) + noise),
/// d the distance from the nearer face, e the walls' exclusion, L = `wall_layering`,
/// A = `bulk_layering`; v_x = r (y − H/2) with r = [`synthetic_shear_rate_ratio`] (the walls
/// slip by (1 − r) V_wall), which is also stored as the `shear_rate_ratio` observable.
pub fn add_wall_profiles(rows: &mut [ResultRow], w: &WallSpec) {
    let mut rng = Rng::new(w.seed);
    for r in rows.iter_mut().filter(|r| r.params.boundary_kind() == BoundaryKind::Plates) {
        let phi_bar = r.result.observables.get(names::PHI).map(|e| e.mean).unwrap_or(0.55);
        let h = w.gap * 0.55 / phi_bar;
        let b = (h / BIN_WIDTH).round() as usize;
        let dy = h / b as f64;
        let e = r.params.wall_exclusion();
        let iv = r.params.iv.unwrap_or(1e-2);
        let ratio = synthetic_shear_rate_ratio(iv);
        let y: Vec<f64> = (0..b).map(|k| (k as f64 + 0.5) * dy).collect();
        let phi: Vec<f64> = y
            .iter()
            .map(|&y| {
                let d = y.min(h - y);
                let shape = (1.0 - (-d / e).exp()) * (1.0 + w.wall_layering * (-d).exp() * (PI * (d - 1.0)).cos());
                phi_bar * shape * (1.0 + w.bulk_layering * (PI * y).sin() + w.phi_noise * rng.normal())
            })
            .collect();
        let vx: Vec<f64> = y.iter().map(|&y| ratio * (y - 0.5 * h) + 0.01 * rng.normal()).collect();
        let profiles = Profiles {
            phi: Profile { mean: phi, sem: vec![Some(w.phi_noise * phi_bar); b] },
            vx: Profile { mean: vx, sem: vec![Some(0.01); b] },
            shear_rate: Profile { mean: vec![ratio; b], sem: vec![Some(0.01 / dy); b] },
            y,
            bulk_shear_rate: ratio,
            blocks: 32,
        };
        r.result.observables.insert(names::SHEAR_RATE_RATIO.to_string(), Estimate { mean: ratio, sem: 0.005 });
        r.result.profiles = Some(profiles);
    }
}

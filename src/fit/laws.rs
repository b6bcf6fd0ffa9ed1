//! The constitutive laws of Chèvremont, Chareyre & Bodiguel (Phys. Rev. Fluids 2019,
//! Eqs. 13–16, with the corrections stated in docs/model.md §9) and the literature
//! correlations of its appendix (A1–A6). All quantities are dimensionless:
//! I_v = η_f γ̇/P_p, μ = τ/P_p, η_r = η/η_f, φ the solid fraction.

use serde::{Deserialize, Serialize};

/// The paper's published coefficients.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PaperCoefficients {
    /// Eq. 13: φ₀ (frictionless φ_m).
    pub phi0: f64,
    /// Eq. 13: Δ = φ₀ − φ_m(μ_m → ∞).
    pub delta: f64,
    /// Eq. 13: μ*.
    pub mu_star: f64,
    /// Eq. 14: μ₁ (μ_C at I_v → 0).
    pub mu1: f64,
    /// Eq. 14: μ₂ (μ_C at I_v → ∞).
    pub mu2: f64,
    /// Eq. 14: I₀.
    pub i0: f64,
    /// Eq. 14: intrinsic viscosity [η].
    pub eta_int: f64,
    /// Eq. 15: exponent n.
    pub n: f64,
}

/// Values printed in the paper (§III C–E).
pub const PAPER: PaperCoefficients = PaperCoefficients {
    phi0: 0.6301,
    delta: 0.0794,
    mu_star: 0.4032,
    mu1: 0.36,
    mu2: 0.7,
    i0: 0.0133,
    eta_int: 2.5,
    n: 0.5,
};

/// Eq. 13: φ_m(μ_m) = φ₀ − Δ[1 − exp(−μ_m/μ*)].
pub fn eq13_phi_m(mu_m: f64, phi0: f64, delta: f64, mu_star: f64) -> f64 {
    phi0 - delta * (1.0 - (-mu_m / mu_star).exp())
}

/// Contact part of Eq. 14 (Boyer's form): μ_C = μ₁ + (μ₂ − μ₁)/(1 + I₀/I_v).
pub fn mu_contact(iv: f64, mu1: f64, mu2: f64, i0: f64) -> f64 {
    mu1 + (mu2 - mu1) / (1.0 + i0 / iv)
}

/// Lubrication part of Eq. 14 (corrected, docs/model.md §9.3): μ_L = I_v (1 − φ)^{−[η]}.
pub fn mu_lub(iv: f64, phi: f64, eta_int: f64) -> f64 {
    iv * (1.0 - phi).powf(-eta_int)
}

/// Eq. 15 generalised: φ/φ_m = 1/(1 + I_v^n).
pub fn eq15_ratio(iv: f64, n: f64) -> f64 {
    1.0 / (1.0 + iv.powf(n))
}

/// Full Eq. 14 with Eq. 15 (n = ½): μ = μ_C(I_v) + I_v(1 − φ_m/(1 + I_v^½))^{−[η]}.
pub fn eq14_mu(iv: f64, phi_m: f64, c: &PaperCoefficients) -> f64 {
    mu_contact(iv, c.mu1, c.mu2, c.i0) + mu_lub(iv, phi_m * eq15_ratio(iv, 0.5), c.eta_int)
}

/// Eq. 16: η_r(φ) = μ₁/x + (μ₂ − μ₁)/(x + I₀) + (1 − φ)^{−[η]}, x = (φ_m/φ − 1)²
/// (the paper prints [η] = 5/2; it is a parameter here so fitted values can be used).
pub fn eq16_eta_r(phi: f64, phi_m: f64, mu1: f64, mu2: f64, i0: f64, eta_int: f64) -> f64 {
    let x = (phi_m / phi - 1.0).powi(2);
    mu1 / x + (mu2 - mu1) / (x + i0) + (1.0 - phi).powf(-eta_int)
}

/// Einstein's limit η_r = 1 + (5/2)φ.
pub fn einstein(phi: f64) -> f64 {
    1.0 + 2.5 * phi
}

/// Krieger–Dougherty form η_r = (1 − φ/φ_m)^{−2}.
pub fn krieger_dougherty(phi: f64, phi_m: f64) -> f64 {
    (1.0 - phi / phi_m).powi(-2)
}

/// A literature correlation of the appendix: contact and hydrodynamic parts of μ and
/// φ(I_v), so that μ(I_v), μ_C, μ_h and η_r(φ) = μ/I_v can be drawn parametrically in I_v.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Correlation {
    /// Boyer et al. 2011 (A1–A2): μ₁ = 0.32, μ₂ = 0.7, I₀ = 0.005, φ_m = 0.585,
    /// μ_h = I_v + (5/2)φ_m I_v^{1/2}.
    Boyer,
    /// Gallier et al. 2014 (A3–A4, sign corrected, docs/model.md §9.4): μ_h = I_v(1 − φ/φ'_m)^{−[η]φ'_m},
    /// φ/φ_m = 1/(1 + I_v^n), μ₁ = 0.32, μ₂ = 0.7, I₀ = 0.005, φ_m = 0.64, φ'_m = 0.68,
    /// [η] = 2.4, n = 0.4.
    Gallier,
    /// Lecampion & Garagash 2014 (A5–A6) as printed in the paper: μ_C = μ₁ + (φ_m/β)(1 − φ/φ_m),
    /// μ_h = I_v[1 + ((5/2)φ_m + 2)/I_v^{1/2}](1 − φ/φ_m)², β = 0.158, μ₁ = 0.3, φ_m = 0.585.
    /// docs/model.md §9.4: the printed contact term tends to ≈ 3.9 at φ → 0 (φ/β would give 0.3);
    /// it is implemented as printed, not checked against the 2014 original.
    LecampionGaragash,
}

impl Correlation {
    /// All three, in the appendix's order.
    pub const ALL: [Correlation; 3] = [Correlation::Boyer, Correlation::Gallier, Correlation::LecampionGaragash];

    /// Legend label.
    pub fn label(&self) -> &'static str {
        match self {
            Correlation::Boyer => "Boyer et al. (A1–A2)",
            Correlation::Gallier => "Gallier et al. (A3–A4)",
            Correlation::LecampionGaragash => "Lecampion–Garagash (A5–A6, as printed)",
        }
    }

    /// φ(I_v).
    pub fn phi(&self, iv: f64) -> f64 {
        match self {
            Correlation::Boyer | Correlation::LecampionGaragash => 0.585 * eq15_ratio(iv, 0.5),
            Correlation::Gallier => 0.64 * eq15_ratio(iv, 0.4),
        }
    }

    /// Contact part μ_C(I_v).
    pub fn mu_c(&self, iv: f64) -> f64 {
        match self {
            Correlation::Boyer | Correlation::Gallier => mu_contact(iv, 0.32, 0.7, 0.005),
            Correlation::LecampionGaragash => {
                let (phi_m, beta) = (0.585, 0.158);
                0.3 + phi_m / beta * (1.0 - self.phi(iv) / phi_m)
            }
        }
    }

    /// Hydrodynamic part μ_h(I_v).
    pub fn mu_h(&self, iv: f64) -> f64 {
        match self {
            Correlation::Boyer => iv + 2.5 * 0.585 * iv.sqrt(),
            Correlation::Gallier => {
                let (pm2, eta) = (0.68, 2.4);
                iv * (1.0 - self.phi(iv) / pm2).powf(-eta * pm2)
            }
            Correlation::LecampionGaragash => {
                let phi_m = 0.585;
                iv * (1.0 + (2.5 * phi_m + 2.0) / iv.sqrt()) * (1.0 - self.phi(iv) / phi_m).powi(2)
            }
        }
    }

    /// μ = μ_C + μ_h.
    pub fn mu(&self, iv: f64) -> f64 {
        self.mu_c(iv) + self.mu_h(iv)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit_laws_eq13_paper_values() {
        assert!((eq13_phi_m(0.0, PAPER.phi0, PAPER.delta, PAPER.mu_star) - 0.6301).abs() < 1e-12);
        let inf = eq13_phi_m(1e3, PAPER.phi0, PAPER.delta, PAPER.mu_star);
        assert!((inf - (0.6301 - 0.0794)).abs() < 1e-12);
        // Memo §5: slope at μ_m = 0 is −Δ/μ* = −0.197.
        let h = 1e-6;
        let s = (eq13_phi_m(h, PAPER.phi0, PAPER.delta, PAPER.mu_star)
            - eq13_phi_m(0.0, PAPER.phi0, PAPER.delta, PAPER.mu_star))
            / h;
        assert!((s + 0.197).abs() < 1e-3, "{s}");
    }

    #[test]
    fn fit_laws_eq16_equals_eq14_over_iv() {
        // Eliminating I_v between Eqs. 14 and 15 gives Eq. 16 exactly: η_r = μ/I_v at φ = φ_m/(1+I_v^½).
        for &iv in &[1e-4, 1e-2, 0.3, 5.0] {
            let phi_m = 0.58;
            let phi = phi_m * eq15_ratio(iv, 0.5);
            let a = eq14_mu(iv, phi_m, &PAPER) / iv;
            let b = eq16_eta_r(phi, phi_m, PAPER.mu1, PAPER.mu2, PAPER.i0, PAPER.eta_int);
            assert!((a - b).abs() / b < 1e-10, "{iv}: {a} {b}");
        }
    }

    #[test]
    fn fit_laws_einstein_limit_of_eq16() {
        // η_r(φ) − 1 ≈ 2.5 φ at small φ: the slope from two small φ.
        let e = |phi: f64| eq16_eta_r(phi, 0.6, PAPER.mu1, PAPER.mu2, PAPER.i0, PAPER.eta_int);
        let (p1, p2) = (1e-4, 2e-4);
        let slope = (e(p2) - e(p1)) / (p2 - p1);
        assert!((slope - 2.5).abs() < 0.01, "slope {slope}");
        assert!((e(1e-4) - einstein(1e-4)).abs() < 1e-6);
    }

    #[test]
    fn fit_laws_kd_limit_of_eq16() {
        // η_r → μ₁(1 − φ/φ_m)^{−2} as φ → φ_m (ratio → 1).
        let phi_m = 0.6;
        for &d in &[1e-3, 1e-4] {
            let phi = phi_m * (1.0 - d);
            let e = eq16_eta_r(phi, phi_m, PAPER.mu1, PAPER.mu2, PAPER.i0, PAPER.eta_int);
            let kd = PAPER.mu1 * krieger_dougherty(phi, phi_m);
            assert!((e / kd - 1.0).abs() < 5e-3 * (d / 1e-3), "d={d}: {}", e / kd);
        }
        // Log-slope −2 near φ_m.
        let f = |d: f64| eq16_eta_r(phi_m * (1.0 - d), phi_m, PAPER.mu1, PAPER.mu2, PAPER.i0, PAPER.eta_int).ln();
        let slope = (f(1e-4) - f(1e-3)) / ((1e-4f64).ln() - (1e-3f64).ln());
        assert!((slope + 2.0).abs() < 0.01, "{slope}");
    }

    #[test]
    fn fit_laws_correlations_finite_and_einstein_sign() {
        for c in Correlation::ALL {
            for &iv in &[1e-4, 1e-2, 1.0, 10.0] {
                assert!(c.mu(iv).is_finite() && c.mu(iv) > 0.0, "{c:?} {iv}");
            }
        }
        // Gallier corrected: μ_h/I_v → 1 + [η]φ (Einstein) at dilute φ, i.e. > 1.
        let iv = 1e8;
        let g = Correlation::Gallier;
        let ratio = g.mu_h(iv) / iv;
        let phi = g.phi(iv);
        assert!(((ratio - 1.0) / phi - 2.4).abs() < 0.01, "{ratio} {phi}");
        // LG as printed: contact term ≈ 0.3 + 0.585/0.158 ≈ 4.0 at φ → 0 (docs/model.md §9.4).
        assert!((Correlation::LecampionGaragash.mu_c(1e8) - (0.3 + 0.585 / 0.158)).abs() < 0.01);
    }
}

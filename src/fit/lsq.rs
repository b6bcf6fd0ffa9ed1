//! Weighted nonlinear least squares (Levenberg–Marquardt, `levenberg-marquardt` 0.15)
//! with parameter standard errors, covariance, χ² and residuals.
//!
//! Conventions, used by every fit of [`crate::fit`]:
//! - the residual of point i is r_i = (f(x_i; p) − y_i)/σ_i, so χ² = Σ r_i²;
//! - σ_i is the point's standard error, floored at `floor_rel·|y_i|` (and at a tiny
//!   absolute value) so that rows reporting sem = 0 do not get an infinite weight;
//! - errors in x (the measured I_v, or μ_m) are ignored;
//! - the covariance is C = (JᵀWJ)⁻¹ at the minimum (J the Jacobian of f, W = diag σ⁻²);
//!   when the reduced χ² = χ²/(n − p) exceeds 1 it is multiplied by χ²_red
//!   ([`Fit::se_scaled_by_chi2`] says so); it is never scaled down;
//! - a parameter declared positive is fitted as ln p (so the minimiser cannot leave
//!   its domain) and its standard error is propagated back, se(p) = p·se(ln p);
//! - a fit is rejected (an `Err` with the reason) when there are fewer points than
//!   parameters, the minimiser fails, a value is not finite, a parameter leaves its
//!   physical range `[lo, hi]` or the covariance is singular.

use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{DMatrix, DVector, Dyn, Owned};
use serde::{Deserialize, Serialize};

/// One data point: abscissae `x` (model-specific meaning), ordinate `y`, standard error.
#[derive(Clone, Debug, PartialEq)]
pub struct Point {
    /// Independent variables (e.g. `[I_v, φ]`).
    pub x: [f64; 2],
    /// Measured value.
    pub y: f64,
    /// Standard error of `y` as reported (before the floor).
    pub sem: f64,
    /// Key of the row it came from (for provenance).
    pub key: String,
}

/// A fitted parameter's declaration.
#[derive(Clone, Copy, Debug)]
pub struct ParamSpec {
    /// Symbol (as printed in tables).
    pub name: &'static str,
    /// Starting value.
    pub init: f64,
    /// Lower end of the physical range (the fit is rejected outside it).
    pub lo: f64,
    /// Upper end of the physical range.
    pub hi: f64,
    /// Fit ln p instead of p (requires lo ≥ 0).
    pub positive: bool,
    /// The paper's published value, if any.
    pub paper: Option<f64>,
}

/// A fitted parameter.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FitParam {
    /// Symbol.
    pub name: String,
    /// Best-fit value.
    pub value: f64,
    /// Standard error (see [`Fit::se_scaled_by_chi2`]).
    pub se: f64,
    /// The paper's published value, if any.
    pub paper: Option<f64>,
}

/// One point's residual.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Residual {
    /// Abscissae of the point.
    pub x: [f64; 2],
    /// Data.
    pub y: f64,
    /// Model at the best fit.
    pub model: f64,
    /// σ used in the weight (after the floor).
    pub sigma: f64,
    /// (model − y)/σ.
    pub normalized: f64,
}

/// The result of one successful fit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Fit {
    /// Short name (also the name it is stored under).
    pub name: String,
    /// The model, as a formula.
    pub equation: String,
    /// Fitted parameters.
    pub params: Vec<FitParam>,
    /// Covariance matrix of the parameters (same scaling as the standard errors).
    pub covariance: Vec<Vec<f64>>,
    /// χ² = Σ ((f − y)/σ)².
    pub chi2: f64,
    /// Degrees of freedom n − p.
    pub dof: usize,
    /// χ²/dof (None when dof = 0).
    pub reduced_chi2: Option<f64>,
    /// Whether the covariance was multiplied by χ²_red (> 1).
    pub se_scaled_by_chi2: bool,
    /// Number of points.
    pub n_points: usize,
    /// Residual of each point.
    pub residuals: Vec<Residual>,
    /// Keys of the rows used (deduplicated, sorted).
    pub row_keys: Vec<String>,
    /// Set when the model is not compatible with the data (χ²_red more than
    /// 3 standard deviations above 1, i.e. χ²_red > 1 + 3·√(2/dof)), or other caveats.
    pub flag: Option<String>,
    /// Termination reason reported by the minimiser.
    pub termination: String,
}

impl Fit {
    /// The value of the parameter called `name`.
    pub fn get(&self, name: &str) -> Option<f64> {
        self.params.iter().find(|p| p.name == name).map(|p| p.value)
    }
    /// The standard error of the parameter called `name`.
    pub fn se(&self, name: &str) -> Option<f64> {
        self.params.iter().find(|p| p.name == name).map(|p| p.se)
    }
}

/// The model: f(x, p).
pub type Model<'a> = &'a dyn Fn(&[f64; 2], &[f64]) -> f64;

/// σ actually used for a point: max(sem, floor_rel·|y|, 1e-12).
pub fn sigma(p: &Point, floor_rel: f64) -> f64 {
    let s = if p.sem.is_finite() { p.sem } else { 0.0 };
    s.max(floor_rel * p.y.abs()).max(1e-12)
}

struct Problem<'a> {
    pts: &'a [Point],
    sig: Vec<f64>,
    specs: &'a [ParamSpec],
    f: Model<'a>,
    q: DVector<f64>,
}

impl Problem<'_> {
    fn to_p(&self, q: &DVector<f64>) -> Vec<f64> {
        q.iter().zip(self.specs).map(|(&v, s)| if s.positive { v.exp() } else { v }).collect()
    }
    fn res(&self, q: &DVector<f64>) -> Option<DVector<f64>> {
        let p = self.to_p(q);
        let mut r = DVector::zeros(self.pts.len());
        for (i, pt) in self.pts.iter().enumerate() {
            let v = ((self.f)(&pt.x, &p) - pt.y) / self.sig[i];
            if !v.is_finite() {
                return None;
            }
            r[i] = v;
        }
        Some(r)
    }
    /// Central-difference Jacobian of the residuals with respect to q.
    fn jac(&self, q: &DVector<f64>) -> Option<DMatrix<f64>> {
        let (m, n) = (self.pts.len(), q.len());
        let mut j = DMatrix::zeros(m, n);
        for k in 0..n {
            let h = 1e-6 * q[k].abs().max(1e-3);
            let mut qp = q.clone();
            qp[k] += h;
            let mut qm = q.clone();
            qm[k] -= h;
            let (rp, rm) = (self.res(&qp)?, self.res(&qm)?);
            j.set_column(k, &((rp - rm) / (2.0 * h)));
        }
        Some(j)
    }
}

impl LeastSquaresProblem<f64, Dyn, Dyn> for Problem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;
    fn set_params(&mut self, x: &DVector<f64>) {
        self.q.copy_from(x);
    }
    fn params(&self) -> DVector<f64> {
        self.q.clone()
    }
    fn residuals(&self) -> Option<DVector<f64>> {
        self.res(&self.q)
    }
    fn jacobian(&self) -> Option<DMatrix<f64>> {
        self.jac(&self.q)
    }
}

/// Fits `f` to `pts`. `Err` carries the reason the fit was rejected.
pub fn fit(
    name: &str,
    equation: &str,
    pts: &[Point],
    specs: &[ParamSpec],
    f: Model<'_>,
    floor_rel: f64,
) -> Result<Fit, String> {
    let (n, np) = (pts.len(), specs.len());
    if n < np {
        return Err(format!("{n} usable point(s), at least {np} needed for {np} parameter(s)"));
    }
    if let Some(p) = pts.iter().find(|p| !(p.y.is_finite() && p.x.iter().all(|v| v.is_finite()))) {
        return Err(format!("non-finite value in row {}", p.key));
    }
    let sig: Vec<f64> = pts.iter().map(|p| sigma(p, floor_rel)).collect();
    let q0 = DVector::from_iterator(np, specs.iter().map(|s| if s.positive { s.init.ln() } else { s.init }));
    let prob = Problem { pts, sig, specs, f, q: q0 };
    if prob.residuals().is_none() {
        return Err("the model is not finite at the starting values".into());
    }
    let (prob, report) = LevenbergMarquardt::new().with_patience(400).minimize(prob);
    if !report.termination.was_successful() {
        return Err(format!("minimiser did not converge ({:?})", report.termination));
    }
    let p = prob.to_p(&prob.q);
    for (s, &v) in specs.iter().zip(&p) {
        if !v.is_finite() {
            return Err(format!("parameter {} is not finite", s.name));
        }
        let tol = 1e-9 * (s.hi - s.lo).abs().max(1e-12);
        if v <= s.lo + tol || v >= s.hi - tol {
            return Err(format!(
                "parameter {} = {v:.4e} ran to or beyond its physical range [{}, {}]",
                s.name, s.lo, s.hi
            ));
        }
    }
    let r = prob.residuals().ok_or("model not finite at the best fit")?;
    let jq = prob.jacobian().ok_or("Jacobian not finite at the best fit")?;
    // Chain rule back to p: ∂r/∂p = ∂r/∂q · dq/dp, dq/dp = 1/p for ln-parameters.
    let mut jp = jq.clone();
    for (k, s) in specs.iter().enumerate() {
        if s.positive {
            let c = jp.column(k) / p[k];
            jp.set_column(k, &c);
        }
    }
    let jtj = jp.transpose() * &jp;
    let cov =
        jtj.clone().try_inverse().ok_or("singular normal matrix: the parameters are not determined by these data")?;
    let chi2 = r.norm_squared();
    let dof = n - np;
    let red = (dof > 0).then(|| chi2 / dof as f64);
    let scale = red.filter(|&x| x > 1.0);
    let cov = cov * scale.unwrap_or(1.0);
    let mut params = Vec::with_capacity(np);
    for (k, s) in specs.iter().enumerate() {
        let se = cov[(k, k)].sqrt();
        if !se.is_finite() || cov[(k, k)] < 0.0 {
            return Err(format!("standard error of {} is not finite (ill-conditioned fit)", s.name));
        }
        params.push(FitParam { name: s.name.into(), value: p[k], se, paper: s.paper });
    }
    let residuals = pts
        .iter()
        .zip(prob.sig.iter())
        .zip(r.iter())
        .map(|((pt, &sg), &rn)| Residual { x: pt.x, y: pt.y, model: (f)(&pt.x, &p), sigma: sg, normalized: rn })
        .collect();
    let mut row_keys: Vec<String> = pts.iter().map(|p| p.key.clone()).collect();
    row_keys.sort();
    row_keys.dedup();
    let flag = match red {
        Some(x) if x > 1.0 + 3.0 * (2.0 / dof as f64).sqrt() => {
            Some(format!("model rejected by the data: reduced chi2 = {x:.3} for {dof} dof (> 1 + 3*sqrt(2/dof))"))
        }
        None => Some("no degrees of freedom: errors from the input standard errors only, chi2 not testable".into()),
        _ => None,
    };
    Ok(Fit {
        name: name.into(),
        equation: equation.into(),
        params,
        covariance: (0..np).map(|i| (0..np).map(|j| cov[(i, j)]).collect()).collect(),
        chi2,
        dof,
        reduced_chi2: red,
        se_scaled_by_chi2: scale.is_some(),
        n_points: n,
        residuals,
        row_keys,
        flag,
        termination: format!("{:?}", report.termination),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line_pts() -> Vec<Point> {
        // y = 2 + 3x exactly, σ = 0.1 each.
        (0..6)
            .map(|i| {
                let x = i as f64;
                Point {
                    x: [x, 0.0],
                    y: 2.0 + 3.0 * x + if i % 2 == 0 { 0.05 } else { -0.05 },
                    sem: 0.1,
                    key: format!("k{i}"),
                }
            })
            .collect()
    }

    #[test]
    fn fit_line_matches_linear_least_squares() {
        let specs = [
            ParamSpec { name: "a", init: 0.0, lo: -1e9, hi: 1e9, positive: false, paper: None },
            ParamSpec { name: "b", init: 1.0, lo: -1e9, hi: 1e9, positive: false, paper: None },
        ];
        let f = |x: &[f64; 2], p: &[f64]| p[0] + p[1] * x[0];
        let r = fit("line", "a+bx", &line_pts(), &specs, &f, 0.0).unwrap();
        // Unweighted (equal σ) closed form: var(b) = σ²/Σ(x − x̄)² = 0.01/17.5.
        assert!((r.get("b").unwrap() - 3.0).abs() < 0.05);
        let se_b_unscaled = (0.01f64 / 17.5).sqrt();
        assert!((r.se("b").unwrap() - se_b_unscaled).abs() / se_b_unscaled < 1e-3, "{:?}", r.params);
        assert!(!r.se_scaled_by_chi2);
        assert_eq!(r.dof, 4);
        assert_eq!(r.row_keys.len(), 6);
    }

    #[test]
    fn fit_rejects_too_few_points_and_out_of_range() {
        let specs = [ParamSpec { name: "a", init: 1.0, lo: 0.0, hi: 10.0, positive: true, paper: None }; 3];
        let f = |_: &[f64; 2], p: &[f64]| p[0];
        let e = fit("x", "a", &line_pts()[..2], &specs, &f, 0.0).unwrap_err();
        assert!(e.contains("at least 3"), "{e}");
        let specs = [ParamSpec { name: "a", init: 1.0, lo: 0.0, hi: 2.0, positive: false, paper: None }];
        let e = fit("x", "a", &line_pts(), &specs, &f, 0.0).unwrap_err();
        assert!(e.contains("physical range"), "{e}");
    }

    #[test]
    fn fit_zero_sem_is_floored() {
        let mut pts = line_pts();
        for p in &mut pts {
            p.sem = 0.0;
        }
        assert!((sigma(&pts[1], 0.01) - 0.01 * pts[1].y).abs() < 1e-15);
        let specs = [
            ParamSpec { name: "a", init: 0.0, lo: -1e9, hi: 1e9, positive: false, paper: None },
            ParamSpec { name: "b", init: 1.0, lo: -1e9, hi: 1e9, positive: false, paper: None },
        ];
        let f = |x: &[f64; 2], p: &[f64]| p[0] + p[1] * x[0];
        let r = fit("line", "a+bx", &pts, &specs, &f, 0.01).unwrap();
        assert!(r.params.iter().all(|p| p.se.is_finite() && p.se > 0.0));
    }
}

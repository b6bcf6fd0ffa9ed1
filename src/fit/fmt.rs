//! Rounding of printed numbers (the `sweep fit` tables and the HTML report): a value
//! with its standard error to two significant digits of the error, other values to 4
//! significant digits.

/// `v` to 4 significant digits, in the shortest form (`0.4`, `0.000316`, `2.619`).
pub fn short(v: f64) -> String {
    if !v.is_finite() {
        return "–".into();
    }
    format!("{v:.3e}").parse::<f64>().map(|x| format!("{x}")).unwrap_or_else(|_| format!("{v}"))
}

/// Decimals that show two significant digits of the standard error `se`.
fn decimals(se: f64) -> Option<usize> {
    (se.is_finite() && se > 0.0).then(|| (1.0 - se.log10().floor()).clamp(0.0, 12.0) as usize)
}

/// A value and its standard error rounded to the precision of the error (two
/// significant digits of it); the value to 4 significant digits when the error is unknown.
pub fn val_se(v: f64, se: f64) -> (String, String) {
    match (v.is_finite(), decimals(se)) {
        (true, Some(d)) => (format!("{v:.d$}"), format!("{se:.d$}")),
        _ => (short(v), if se.is_finite() { short(se) } else { "–".into() }),
    }
}

/// `v` at the decimals of another quantity's error `se` (e.g. a spread beside a total error).
pub fn at(v: f64, se: f64) -> String {
    match (v.is_finite(), decimals(se)) {
        (true, Some(d)) => format!("{v:.d$}"),
        _ => short(v),
    }
}

/// The quality line of a fit: `n = …, dof = …, χ² = …, <red> = …, SE <how>`, with the
/// reduced χ² spelt `red` and the SE scaling `scaled` or `unscaled` (plain text or HTML).
pub fn fit_quality(f: &super::Fit, red: &str, scaled: &str, unscaled: &str) -> String {
    format!(
        "n = {}, dof = {}, χ² = {:.3}, {red} = {}, SE {}",
        f.n_points,
        f.dof,
        f.chi2,
        f.reduced_chi2.map(|x| format!("{x:.3}")).unwrap_or("–".into()),
        if f.se_scaled_by_chi2 { scaled } else { unscaled }
    )
}

/// `value ± error` rounded as [`val_se`]; the value alone when the error is unknown or zero.
pub fn pm(v: f64, se: f64) -> String {
    match (v.is_finite(), decimals(se)) {
        (true, Some(_)) => {
            let (a, b) = val_se(v, se);
            format!("{a} ± {b}")
        }
        _ => short(v),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit_numbers_round_to_their_error() {
        assert_eq!(val_se(0.628737123456789, 0.018251234), ("0.629".into(), "0.018".into()));
        assert_eq!(val_se(2.6188412345, 0.0442), ("2.619".into(), "0.044".into()));
        assert_eq!(val_se(0.011332512, 0.001439), ("0.0113".into(), "0.0014".into()));
        assert_eq!(val_se(0.5, f64::NAN), ("0.5".into(), "–".into()));
        assert_eq!(short(0.30000000000000004), "0.3");
        assert_eq!(short(0.00031622776601683794), "0.0003162");
        assert_eq!(short(f64::INFINITY), "–");
        assert_eq!(at(0.0123456, 0.0183), "0.012");
        assert_eq!(pm(0.58737, 0.01891), "0.587 ± 0.019");
        assert_eq!(pm(0.58737, 0.0), "0.5874");
    }
}

//! The figures of the report, one function per figure of the paper (Figs. 4–8), built from
//! an [`Analysis`]. Axes follow the paper: logarithmic in I_v everywhere, log–log for
//! Figs. 5, 7 and 8 (left, bottom right), log η_r in Fig. 4. The I_v axes span the data
//! (the measured I_v of each row), and the model curves are drawn over the same span.

use super::plot::{Figure, Marker, Series, Style, GREY, PALETTE};
use crate::fit::analysis::{fit_names, groups, LAYERING_FROM_WALL};
use crate::fit::laws::{self, Correlation, PaperCoefficients, PAPER};
use crate::fit::{Analysis, DataPoint, GroupPhiM};
use plotters::prelude::{RGBColor, SeriesLabelPosition, BLACK};
use sim_core::Estimate;

/// Caption sentence shared by the figures against I_v.
const MEASURED_IV: &str = "I<sub>v</sub> is the measured viscous number of each run, \
η<sub>f</sub>γ̇/P<sub>p</sub> with the measured shear rate and particle pressure (the imposed value only \
for a row that lacks the measurement).";

/// Every figure the analysis supports (none without data).
pub fn all(an: &Analysis) -> Vec<Figure> {
    if an.data.is_empty() {
        return vec![];
    }
    let cx = Ctx::new(an);
    let mut figs = vec![
        fig4_eta_r_phi(&cx),
        fig5_mu_iv(&cx),
        fig6a_phi_iv(&cx),
        fig6b_phi_ratio_iv(&cx),
        fig6c_phi_m_mu_m(&cx),
        fig7a_eta_r_distance(&cx),
        fig7b_distance_iv(&cx),
        fig8a_stress_split(&cx),
        fig8b_contact(&cx),
        fig8c_lubrication(&cx),
    ];
    figs.extend(walls_phi_profile(&cx));
    figs.extend(walls_vx_profile(&cx));
    figs
}

fn logspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    (0..n).map(|i| 10f64.powf(a.log10() + (b.log10() - a.log10()) * i as f64 / (n - 1) as f64)).collect()
}

fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    (0..n).map(|i| a + (b - a) * i as f64 / (n - 1) as f64).collect()
}

fn line(label: Option<String>, colour: RGBColor, style: Style, pts: Vec<(f64, f64)>) -> Series {
    Series { label, colour, style, pts, err: vec![] }
}

fn est(mean: f64, sem: f64) -> Estimate {
    Estimate { mean, sem }
}

/// φ_m of Eq. 13 with the paper's coefficients.
fn paper_phi_m(mu_m: f64) -> f64 {
    laws::eq13_phi_m(mu_m, PAPER.phi0, PAPER.delta, PAPER.mu_star)
}

/// What every figure needs: the groups, our coefficients, the I_v span of the data.
struct Ctx<'a> {
    an: &'a Analysis,
    groups: Vec<(f64, Vec<&'a DataPoint>)>,
    /// Our μ₁, μ₂, I₀ (Eq. 14 contact) and [η] (Eq. 14 lubrication with φ of Eq. 15).
    ours: Option<PaperCoefficients>,
    /// [η] of Eq. 14's lubrication part with φ of Eq. 15 (drawn even without the contact fit).
    eta_b: Option<f64>,
    /// The I_v axis: the data's span, padded by a factor 1.5 on each side.
    iv_range: (f64, f64),
}

impl<'a> Ctx<'a> {
    fn new(an: &'a Analysis) -> Ctx<'a> {
        let c = an.fit(fit_names::EQ14_CONTACT);
        let eta_b = an.fit(fit_names::EQ14_LUB_EQ15).and_then(|f| f.get("eta_int"));
        let ours = match (c, eta_b) {
            (Some(c), Some(eta_int)) => Some(PaperCoefficients {
                mu1: c.get("mu1").unwrap_or(f64::NAN),
                mu2: c.get("mu2").unwrap_or(f64::NAN),
                i0: c.get("I0").unwrap_or(f64::NAN),
                eta_int,
                ..PAPER
            }),
            _ => None,
        };
        let ivs = an.data.iter().map(|p| p.iv).filter(|v| v.is_finite() && *v > 0.0);
        let (lo, hi) = ivs.fold((f64::INFINITY, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
        let iv_range = if lo.is_finite() && hi > 0.0 { (lo / 1.5, hi * 1.5) } else { (1e-4, 10.0) };
        Ctx { an, groups: groups(&an.data), ours, eta_b, iv_range }
    }
    fn colour(&self, i: usize) -> RGBColor {
        PALETTE[i % PALETTE.len()]
    }
    fn phi_m(&self, mu_m: f64) -> Option<f64> {
        self.an.phi_m(mu_m)
    }
    /// The data of group `i` as markers with error bars, `f` giving (x, y ± sem).
    fn data(&self, i: usize, marker: Marker, f: impl Fn(&DataPoint) -> Option<(f64, Estimate)>) -> Series {
        let (mu_m, pts) = &self.groups[i];
        let mut s = Series {
            label: Some(format!("μm = {}", crate::fit::fmt::short(*mu_m))),
            colour: self.colour(i),
            style: Style::Points(marker),
            pts: vec![],
            err: vec![],
        };
        for p in pts {
            if let Some((x, e)) = f(p) {
                s.pts.push((x, e.mean));
                s.err.push(e.sem);
            }
        }
        s
    }
    /// The data of every group.
    fn all_data(&self, marker: Marker, f: impl Fn(&DataPoint) -> Option<(f64, Estimate)> + Copy) -> Vec<Series> {
        (0..self.groups.len()).map(|i| self.data(i, marker, f)).collect()
    }
    /// I_v values for the model curves, over the axis.
    fn ivs(&self) -> Vec<f64> {
        logspace(self.iv_range.0, self.iv_range.1, 240)
    }
    /// A curve y(I_v) over the axis.
    fn curve(&self, label: Option<String>, colour: RGBColor, style: Style, f: impl Fn(f64) -> f64) -> Series {
        line(label, colour, style, self.ivs().into_iter().map(|iv| (iv, f(iv))).collect())
    }
    /// A fitted curve: solid over the fitted range I_v ≤ `fitted_max`, dashed
    /// (and unlabelled) beyond it, as the paper draws its extrapolations.
    fn fitted_curve(&self, label: String, colour: RGBColor, fitted_max: f64, f: impl Fn(f64) -> f64) -> Vec<Series> {
        let ivs = self.ivs();
        let inside: Vec<(f64, f64)> = ivs.iter().filter(|&&iv| iv <= fitted_max).map(|&iv| (iv, f(iv))).collect();
        let mut beyond: Vec<(f64, f64)> = ivs.iter().filter(|&&iv| iv > fitted_max).map(|&iv| (iv, f(iv))).collect();
        if beyond.is_empty() {
            return vec![line(Some(label), colour, Style::Line, inside)];
        }
        if let Some(&last) = inside.last() {
            beyond.insert(0, last);
        }
        vec![
            line(
                Some(format!("{label}, fitted Iv ≤ {}", crate::report::plot::tick(fitted_max))),
                colour,
                Style::Line,
                inside,
            ),
            line(Some("… extrapolated".into()), colour, Style::Dashed, beyond),
        ]
    }
    /// The three literature correlations (A1–A6) of one quantity, in greys.
    fn correlations(&self, f: impl Fn(&Correlation, f64) -> f64) -> Vec<Series> {
        Correlation::ALL
            .iter()
            .enumerate()
            .map(|(k, corr)| {
                let st = [Style::Dotted, Style::Dashed, Style::Line][k];
                let col = [GREY, RGBColor(150, 150, 150), RGBColor(190, 190, 190)][k];
                self.curve(Some(corr.label().into()), col, st, |iv| f(corr, iv))
            })
            .collect()
    }
    /// A figure against I_v (log x) with the shared caption.
    fn iv_figure(&self, name: &str, title: &str, ylabel: &str, ylog: bool, series: Vec<Series>) -> Figure {
        Figure {
            name: name.into(),
            title: title.into(),
            xlabel: "measured viscous number Iv = ηf γ̇/Pp".into(),
            ylabel: ylabel.into(),
            xlog: true,
            ylog,
            xrange: Some(self.iv_range),
            yrange: None,
            series,
            legend: SeriesLabelPosition::UpperLeft,
            caption: MEASURED_IV.into(),
        }
    }
}

/// Fig. 4: η_r(φ), log y, with Eq. 16 (ours and the paper's), Krieger–Dougherty, Einstein, Boyer.
fn fig4_eta_r_phi(cx: &Ctx) -> Figure {
    let mut s = cx.all_data(Marker::Circle, |p| Some((p.phi.mean, p.eta_r?)));
    for (i, (mu_m, _)) in cx.groups.iter().enumerate() {
        if let (Some(o), Some(pm)) = (cx.ours, cx.phi_m(*mu_m)) {
            let pts = linspace(0.01, pm * 0.995, 300)
                .into_iter()
                .map(|f| (f, laws::eq16_eta_r(f, pm, o.mu1, o.mu2, o.i0, o.eta_int)))
                .collect();
            s.push(line(
                (i == 0).then(|| "Eq. 16, our μ₁, μ₂, I₀, [η], group φm".into()),
                cx.colour(i),
                Style::Line,
                pts,
            ));
        }
        let pm = paper_phi_m(*mu_m);
        let pts = linspace(0.01, pm * 0.995, 300)
            .into_iter()
            .map(|f| (f, laws::eq16_eta_r(f, pm, PAPER.mu1, PAPER.mu2, PAPER.i0, PAPER.eta_int)))
            .collect();
        s.push(line((i == 0).then(|| "Eq. 16, paper (φm from Eq. 13)".into()), cx.colour(i), Style::Dashed, pts));
        if let Some(pm) = cx.phi_m(*mu_m) {
            let pts = linspace(0.3, pm * 0.995, 200).into_iter().map(|f| (f, laws::krieger_dougherty(f, pm))).collect();
            s.push(line((i == 0).then(|| "Krieger–Dougherty (1−φ/φm)⁻²".into()), cx.colour(i), Style::Dotted, pts));
        }
    }
    s.push(line(
        Some("Einstein 1 + 2.5φ".into()),
        BLACK,
        Style::Dotted,
        linspace(0.0, 0.35, 50).into_iter().map(|f| (f, laws::einstein(f))).collect(),
    ));
    let b = Correlation::Boyer;
    s.push(line(
        Some(b.label().into()),
        GREY,
        Style::Dashed,
        cx.ivs().into_iter().map(|iv| (b.phi(iv), b.mu(iv) / iv)).collect(),
    ));
    Figure {
        name: "fig4_eta_r_phi".into(),
        title: "Relative viscosity (Fig. 4)".into(),
        xlabel: "measured solid fraction φ".into(),
        ylabel: "relative viscosity ηr = η/ηf".into(),
        xlog: false,
        ylog: true,
        xrange: None,
        yrange: None,
        series: s,
        legend: SeriesLabelPosition::UpperLeft,
        caption: "η<sub>r</sub> = μ/I<sub>v</sub> against the measured bulk φ of each run.".into(),
    }
}

/// Fig. 5: μ(I_v), log–log, with Eq. 14 per μ_m group (ours for the frictional groups,
/// the paper's for every group, φ_m from Eq. 13) and the literature correlations.
fn fig5_mu_iv(cx: &Ctx) -> Figure {
    let an = cx.an;
    let mut s = cx.all_data(Marker::Circle, |p| Some((p.iv, p.mu?)));
    for (i, (mu_m, _)) in cx.groups.iter().enumerate() {
        if let (Some(o), Some(pm), true) = (cx.ours, cx.phi_m(*mu_m), *mu_m >= an.options.frictional_min) {
            s.push(cx.curve(
                (i == cx.first_frictional()).then(|| "Eq. 14 fitted, group φm (μm ≥ frictional min.)".into()),
                cx.colour(i),
                Style::Line,
                |iv| laws::eq14_mu(iv, pm, &o),
            ));
        }
        let pm = paper_phi_m(*mu_m);
        s.push(cx.curve(
            (i == 0).then(|| "Eq. 14, paper, φm(μm) from Eq. 13".into()),
            cx.colour(i),
            Style::Dashed,
            |iv| laws::eq14_mu(iv, pm, &PAPER),
        ));
    }
    s.extend(cx.correlations(|c, iv| c.mu(iv)));
    cx.iv_figure("fig5_mu_iv", "Effective friction (Fig. 5)", "μ = τ/Pp", true, s)
}

impl Ctx<'_> {
    /// Index of the first group counted as frictional (for one legend entry).
    fn first_frictional(&self) -> usize {
        self.groups.iter().position(|(m, _)| *m >= self.an.options.frictional_min).unwrap_or(usize::MAX)
    }
}

/// Fig. 6a: φ(I_v), log x, with φ_m/(1 + I_v^½) per group (retained φ_m and Eq. 13).
fn fig6a_phi_iv(cx: &Ctx) -> Figure {
    let mut s = cx.all_data(Marker::Circle, |p| Some((p.iv, p.phi)));
    for (i, (mu_m, _)) in cx.groups.iter().enumerate() {
        if let Some(pm) = cx.phi_m(*mu_m) {
            s.push(cx.curve((i == 0).then(|| "φm/(1+Iv^½), retained φm".into()), cx.colour(i), Style::Line, |iv| {
                pm * laws::eq15_ratio(iv, 0.5)
            }));
        }
        let pm = paper_phi_m(*mu_m);
        s.push(cx.curve((i == 0).then(|| "Eqs. 13 + 15, paper".into()), cx.colour(i), Style::Dashed, |iv| {
            pm * laws::eq15_ratio(iv, 0.5)
        }));
    }
    let b = Correlation::Boyer;
    s.push(cx.curve(Some("Boyer et al. φm = 0.585".into()), GREY, Style::Dotted, |iv| b.phi(iv)));
    let mut f = cx.iv_figure("fig6a_phi_iv", "Solid fraction (Fig. 6a)", "measured solid fraction φ", false, s);
    f.legend = SeriesLabelPosition::LowerLeft;
    f
}

/// Fig. 6b: φ/φ_m(I_v), log x, with Eq. 15 (fitted n and n = ½).
fn fig6b_phi_ratio_iv(cx: &Ctx) -> Figure {
    let mut s = vec![];
    for (i, (mu_m, _)) in cx.groups.iter().enumerate() {
        if let Some(pm) = cx.phi_m(*mu_m) {
            s.push(cx.data(i, Marker::Circle, |p| Some((p.iv, est(p.phi.mean / pm, p.phi.sem / pm)))));
        }
    }
    if let Some(n) = cx.an.fit(fit_names::EQ15).and_then(|f| f.get("n")) {
        let max = cx.an.options.eq15_iv_max;
        s.extend(cx.fitted_curve(format!("1/(1+Iv^n), n = {n:.3}"), BLACK, max, |iv| laws::eq15_ratio(iv, n)));
    }
    s.push(cx.curve(Some("Eq. 15, 1/(1+Iv^½)".into()), GREY, Style::Dashed, |iv| laws::eq15_ratio(iv, 0.5)));
    let mut f = cx.iv_figure("fig6b_phi_ratio_iv", "Normalised solid fraction (Fig. 6b)", "φ/φm", false, s);
    f.legend = SeriesLabelPosition::LowerLeft;
    f
}

/// Fig. 6c (the insert): φ_m(μ_m) by each method, with Eq. 13 (ours and the paper's).
fn fig6c_phi_m_mu_m(cx: &Ctx) -> Figure {
    let an = cx.an;
    let g = &an.groups;
    let mk =
        |label: &str, marker: Marker, colour: RGBColor, f: &dyn Fn(&GroupPhiM) -> Option<(f64, f64)>, dx: f64| Series {
            label: Some(label.into()),
            colour,
            style: Style::Points(marker),
            pts: g.iter().filter_map(|x| f(x).map(|v| (x.mu_m + dx, v.0))).collect(),
            err: g.iter().filter_map(|x| f(x).map(|v| v.1)).collect(),
        };
    let mut s = vec![
        mk("retained (power law) ± total", Marker::Circle, PALETTE[0], &|x| Some((x.phi_m, x.se)), 0.0),
        mk(
            "φm/(1+Iv^½) fit",
            Marker::Square,
            PALETTE[1],
            &|x| x.boyer.as_ref().and_then(|f| Some((f.get("phi_m")?, f.se("phi_m")?))),
            0.012,
        ),
        mk(
            "mean φ at lowest Iv",
            Marker::Triangle,
            PALETTE[2],
            &|x| x.lowest_iv_mean.as_ref().map(|m| (m.value, m.se)),
            -0.012,
        ),
    ];
    let hi = g.iter().map(|x| x.mu_m).fold(1.0, f64::max) * 1.1;
    let mus = linspace(0.0, hi, 200);
    if let Some(f) = an.fit(fit_names::EQ13) {
        let p = |n| f.get(n).unwrap_or(f64::NAN);
        let (a, b, c) = (p("phi0"), p("Delta"), p("mu_star"));
        s.push(line(
            Some("Eq. 13 fitted".into()),
            BLACK,
            Style::Line,
            mus.iter().map(|&m| (m, laws::eq13_phi_m(m, a, b, c))).collect(),
        ));
    }
    s.push(line(Some("Eq. 13, paper".into()), GREY, Style::Dashed, mus.iter().map(|&m| (m, paper_phi_m(m))).collect()));
    Figure {
        name: "fig6c_phi_m_mu_m".into(),
        title: "Maximal solid fraction (Fig. 6, insert)".into(),
        xlabel: "microscopic friction μm".into(),
        ylabel: "φm".into(),
        xlog: false,
        ylog: false,
        xrange: Some((-0.05, hi)),
        yrange: None,
        series: s,
        legend: SeriesLabelPosition::UpperRight,
        caption: "φ<sub>m</sub> of each μ<sub>m</sub> group by the three methods (offset sideways for legibility), \
from the measured φ and I<sub>v</sub> of the rows with I<sub>v</sub> below the φ<sub>m</sub> limit."
            .into(),
    }
}

/// Fig. 7a: η_r against 1 − φ/φ_m, log–log, with the exponents −2 and −1.
fn fig7a_eta_r_distance(cx: &Ctx) -> Figure {
    let mut s = vec![];
    for (i, (mu_m, _)) in cx.groups.iter().enumerate() {
        if let Some(pm) = cx.phi_m(*mu_m) {
            s.push(cx.data(i, Marker::Circle, |p| Some((1.0 - p.phi.mean / pm, p.eta_r?))));
        }
    }
    // The power laws over the data's abscissae only.
    let xs: Vec<f64> = s.iter().flat_map(|d| d.pts.iter().map(|p| p.0)).filter(|x| *x > 0.0).collect();
    let (lo, hi) = xs.iter().fold((f64::INFINITY, 0.0f64), |(a, b), &x| (a.min(x), b.max(x)));
    let xs = if lo.is_finite() { logspace(lo / 1.5, (hi * 1.5).min(1.0), 100) } else { logspace(1e-3, 1.0, 100) };
    s.push(line(
        Some("0.36 (1−φ/φm)⁻²".into()),
        BLACK,
        Style::Line,
        xs.iter().map(|&x| (x, 0.36 * x.powi(-2))).collect(),
    ));
    s.push(line(Some("3.6 (1−φ/φm)⁻¹".into()), BLACK, Style::Dashed, xs.iter().map(|&x| (x, 3.6 / x)).collect()));
    Figure {
        name: "fig7a_eta_r_distance".into(),
        title: "Viscosity near jamming (Fig. 7a)".into(),
        xlabel: "distance to jamming 1 − φ/φm".into(),
        ylabel: "ηr".into(),
        xlog: true,
        ylog: true,
        xrange: None,
        yrange: None,
        series: s,
        legend: SeriesLabelPosition::UpperRight,
        caption: "Measured φ of each run over the retained φ<sub>m</sub> of its μ<sub>m</sub> group (the error of \
φ<sub>m</sub> is not propagated)."
            .into(),
    }
}

/// Fig. 7b: 1 − φ/φ_m against I_v, log–log, with I_v^½ and the fitted Eq. 15.
fn fig7b_distance_iv(cx: &Ctx) -> Figure {
    let mut s = vec![];
    for (i, (mu_m, _)) in cx.groups.iter().enumerate() {
        if let Some(pm) = cx.phi_m(*mu_m) {
            s.push(cx.data(i, Marker::Circle, |p| Some((p.iv, est(1.0 - p.phi.mean / pm, p.phi.sem / pm)))));
        }
    }
    s.push(cx.curve(Some("Iv^½".into()), BLACK, Style::Line, f64::sqrt));
    if let Some(n) = cx.an.fit(fit_names::EQ15).and_then(|f| f.get("n")) {
        let max = cx.an.options.eq15_iv_max;
        s.extend(cx.fitted_curve(format!("1 − 1/(1+Iv^n), n = {n:.3}"), GREY, max, |iv| 1.0 - laws::eq15_ratio(iv, n)));
    }
    cx.iv_figure("fig7b_distance_iv", "Distance to jamming (Fig. 7b)", "1 − φ/φm", true, s)
}

/// Fig. 8 (left): the split μ_C, μ_L^N, μ_L^S, log–log.
fn fig8a_stress_split(cx: &Ctx) -> Figure {
    let mut s = vec![];
    for i in 0..cx.groups.len() {
        let mut a = cx.data(i, Marker::Circle, |p| Some((p.iv, p.mu_c?)));
        a.label = a.label.map(|l| format!("μC, {l}"));
        let mut b = cx.data(i, Marker::Square, |p| Some((p.iv, p.mu_ln?)));
        b.label = b.label.map(|l| format!("μL normal, {l}"));
        let mut c = cx.data(i, Marker::Cross, |p| Some((p.iv, p.mu_ls?)));
        c.label = c.label.map(|l| format!("μL shear, {l}"));
        s.extend([a, b, c]);
    }
    if let Some(o) = cx.ours {
        s.push(cx.curve(Some("Eq. 14 μC fitted".into()), BLACK, Style::Line, |iv| {
            laws::mu_contact(iv, o.mu1, o.mu2, o.i0)
        }));
    }
    let mut f = cx.iv_figure(
        "fig8a_stress_split",
        "Contact and lubrication parts of μ (Fig. 8, left)",
        "μC, μL normal, μL shear",
        true,
        s,
    );
    f.legend = SeriesLabelPosition::LowerRight;
    f
}

/// Fig. 8 (top right): the contact part μ_C, log x, with Eq. 14 and the correlations.
fn fig8b_contact(cx: &Ctx) -> Figure {
    let mut s = cx.all_data(Marker::Circle, |p| Some((p.iv, p.mu_c?)));
    if let Some(o) = cx.ours {
        s.push(cx.curve(
            Some(format!("Eq. 14 fitted (μm ≥ {})", cx.an.options.frictional_min)),
            BLACK,
            Style::Line,
            |iv| laws::mu_contact(iv, o.mu1, o.mu2, o.i0),
        ));
    }
    s.push(cx.curve(Some("Eq. 14, paper".into()), BLACK, Style::Dashed, |iv| {
        laws::mu_contact(iv, PAPER.mu1, PAPER.mu2, PAPER.i0)
    }));
    s.push(cx.curve(Some("Boyer = Gallier (A1, A3)".into()), GREY, Style::Dotted, |iv| Correlation::Boyer.mu_c(iv)));
    let lg = Correlation::LecampionGaragash;
    s.push(cx.curve(
        Some("Lecampion–Garagash (A5, as printed)".into()),
        RGBColor(160, 160, 160),
        Style::Dashed,
        |iv| lg.mu_c(iv),
    ));
    cx.iv_figure("fig8b_contact", "Contact contribution μC (Fig. 8, top right)", "μC", false, s)
}

/// Fig. 8 (bottom right): the lubrication part μ_L, log–log, with Eq. 14 per μ_m group
/// (ours and the paper's, φ = φ_m/(1 + I_v^½)) and the correlations.
fn fig8c_lubrication(cx: &Ctx) -> Figure {
    let mut s = cx.all_data(Marker::Square, |p| Some((p.iv, p.mu_l?)));
    for (i, (mu_m, _)) in cx.groups.iter().enumerate() {
        if let (Some(eta), Some(pm)) = (cx.eta_b, cx.phi_m(*mu_m)) {
            s.push(cx.curve(
                (i == 0).then(|| format!("Iv(1 − φm/(1+Iv^½))^−[η], [η] = {eta:.3}, group φm")),
                cx.colour(i),
                Style::Line,
                |iv| laws::mu_lub(iv, pm * laws::eq15_ratio(iv, 0.5), eta),
            ));
        }
        let pm = paper_phi_m(*mu_m);
        s.push(cx.curve(
            (i == 0).then(|| "Eq. 14, paper, φm(μm) from Eq. 13".into()),
            cx.colour(i),
            Style::Dashed,
            |iv| laws::mu_lub(iv, pm * laws::eq15_ratio(iv, 0.5), PAPER.eta_int),
        ));
    }
    s.extend(cx.correlations(|c, iv| c.mu_h(iv)));
    cx.iv_figure(
        "fig8c_lubrication",
        "Lubrication contribution μL (Fig. 8, bottom right)",
        "μL = μL normal + μL shear",
        true,
        s,
    )
}

/// How far from the nearer wall face `walls_phi_profile` draws (a).
pub const WALL_PROFILE_REACH: f64 = 15.0;

/// Bins with φ below this fraction of φ̄ hold (almost) no mobile sphere: no velocity drawn.
const FILLED: f64 = 0.02;

/// The caption sentence that defines the layering index (figure and points table).
pub const LAYERING_FORMULA: &str = "Layering index: over the K bins with y ∈ [e + 3a, H − e − 3a] \
(e the walls' exclusion, H the mean gap), with φ̄ their mean φ, rms² = Σ(φ<sub>k</sub>/φ̄ − 1)²/K, \
noise² = Σ(sem<sub>k</sub>/φ̄)²/K and layering = √max(rms² − noise², 0), the density modulation beyond the \
statistical noise, as a fraction of φ̄ (a modulation A sin(2πy/λ) gives A/√2).";

/// A colour per curve along a viridis-like ramp (dark purple → green), for curves ordered by I_v.
fn ramp(i: usize, n: usize) -> RGBColor {
    const STOPS: [(f64, f64, f64); 5] =
        [(68.0, 1.0, 84.0), (59.0, 82.0, 139.0), (33.0, 145.0, 140.0), (53.0, 183.0, 121.0), (170.0, 200.0, 40.0)];
    let t = if n > 1 { i as f64 / (n - 1) as f64 } else { 0.0 } * (STOPS.len() - 1) as f64;
    let k = (t.floor() as usize).min(STOPS.len() - 2);
    let f = t - k as f64;
    let mix = |a: f64, b: f64| (a + (b - a) * f).round() as u8;
    let (a, b) = (STOPS[k], STOPS[k + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

impl<'a> Ctx<'a> {
    /// The μ_m group of the wall figures: the one with the most plate rows carrying profiles
    /// (ties: the smaller μ_m), with those rows (by I_v) and the group's row count; `None`
    /// when no plate row carries profiles.
    fn wall_group(&self) -> Option<(f64, Vec<&'a DataPoint>, usize)> {
        let mut best: Option<(f64, Vec<&'a DataPoint>, usize)> = None;
        for (mu_m, pts) in &self.groups {
            let with: Vec<&DataPoint> = pts.iter().copied().filter(|p| p.wall_profiles().is_some()).collect();
            if !with.is_empty() && best.as_ref().is_none_or(|b| with.len() > b.1.len()) {
                best = Some((*mu_m, with, pts.len()));
            }
        }
        best
    }
}

/// φ̄ of a row's profile: the layering index's mean (bins beyond e + 3a), else the bulk φ.
fn phi_bar(p: &DataPoint) -> f64 {
    p.layering().map(|l| l.mean_phi).unwrap_or(p.phi.mean)
}

/// The walls' exclusions of `rows`, each once (1e-9 a apart or more).
fn exclusions(rows: &[&DataPoint]) -> Vec<f64> {
    let mut out: Vec<f64> = vec![];
    for e in rows.iter().filter_map(|p| p.wall_exclusion) {
        if !out.iter().any(|x| (x - e).abs() < 1e-9) {
            out.push(e);
        }
    }
    out
}

/// φ(d) folded about the mid-plane: bin k and bin b − 1 − k (at the same distance d = y_k from
/// the bottom and the top face) averaged. Returns (d, φ).
fn folded_phi(pr: &sim_core::profiles::Profiles) -> Vec<(f64, f64)> {
    let b = pr.y.len().min(pr.phi.mean.len());
    (0..b.div_ceil(2)).map(|k| (pr.y[k], 0.5 * (pr.phi.mean[k] + pr.phi.mean[b - 1 - k]))).collect()
}

/// Walls, φ: φ(y)/φ̄ against the distance from the nearer wall face (both halves folded), the
/// first [`WALL_PROFILE_REACH`]·a, one curve per I_v of one μ_m group, with the bulk level 1
/// and a marker where the layering index starts (e + 3a). `None` without plate profiles.
fn walls_phi_profile(cx: &Ctx) -> Option<Figure> {
    let (mu_m, rows, n_group) = cx.wall_group()?;
    let mut s = vec![];
    let mut top = 1.2f64;
    for (i, p) in rows.iter().enumerate() {
        let (pr, _) = p.wall_profiles()?;
        let bar = phi_bar(p);
        let pts: Vec<(f64, f64)> =
            folded_phi(pr).into_iter().filter(|(d, _)| *d <= WALL_PROFILE_REACH).map(|(d, f)| (d, f / bar)).collect();
        top = pts.iter().map(|q| q.1).filter(|v| v.is_finite()).fold(top, f64::max);
        let layering = p.layering().map(|l| format!(", layering {:.1} %", 100.0 * l.excess)).unwrap_or_default();
        s.push(line(
            Some(format!("Iv = {}{layering}", crate::fit::fmt::short(p.iv))),
            ramp(i, rows.len()),
            Style::Line,
            pts,
        ));
    }
    let yr = (0.0, top * 1.05);
    s.push(line(
        Some("bulk level, φ = φbulk".into()),
        GREY,
        Style::Dotted,
        vec![(0.0, 1.0), (WALL_PROFILE_REACH, 1.0)],
    ));
    for e in exclusions(&rows) {
        let x = e + LAYERING_FROM_WALL;
        s.push(line(
            Some(format!("e + 3a = {}a: the layering index starts", crate::fit::fmt::short(x))),
            BLACK,
            Style::Dashed,
            vec![(x, yr.0), (x, yr.1)],
        ));
    }
    Some(Figure {
        name: "walls_phi_profile".into(),
        title: format!("Solid fraction next to the walls, μm = {}", crate::fit::fmt::short(mu_m)),
        xlabel: "distance from the nearer wall face d (a)".into(),
        ylabel: "φ(d)/φbulk".into(),
        xlog: false,
        ylog: false,
        xrange: Some((0.0, WALL_PROFILE_REACH)),
        yrange: Some(yr),
        series: s,
        legend: SeriesLabelPosition::LowerRight,
        caption: format!(
            "φ(y)/φ<sub>bulk</sub> of each plate run against the distance d from the nearer wall face (the bins at y and \
H − y averaged), over the first {reach}a, one curve per run of μ<sub>m</sub> = {mu} (the μ<sub>m</sub> group with \
the most plate rows carrying profiles: {n} of its {n_group} rows), coloured by the measured I<sub>v</sub>. \
φ<sub>bulk</sub> = φ̄ is the mean φ over the bins of the layering index (the run's bulk φ when the index is not \
available); the dashed line marks e + 3a, where those bins start. {LAYERING_FORMULA}",
            reach = WALL_PROFILE_REACH,
            mu = crate::fit::fmt::short(mu_m),
            n = rows.len(),
        ),
    })
}

/// Walls, v_x: v_x/V_wall against y/H for the runs of [`walls_phi_profile`], with the affine
/// profile of the nominal shear rate. V_wall = ½γ̇(H − 2e) is the nominal plate speed (the
/// plates move at ±V_wall, γ̇ = 1 in the internal units; `Boundary` sets it so), H the run's
/// mean gap ([`sim_core::profiles::Profiles::gap`]) and e the walls' exclusion. `None` without
/// plate profiles.
fn walls_vx_profile(cx: &Ctx) -> Option<Figure> {
    let (mu_m, rows, _) = cx.wall_group()?;
    let mut s = vec![];
    let mut e_over_h = vec![];
    for (i, p) in rows.iter().enumerate() {
        let (pr, e) = p.wall_profiles()?;
        let h = pr.gap();
        let v_wall = 0.5 * (h - 2.0 * e);
        if !(h > 0.0 && v_wall > 0.0) {
            continue;
        }
        e_over_h.push(e / h);
        let bar = phi_bar(p);
        let pts: Vec<(f64, f64)> = (0..pr.y.len().min(pr.vx.mean.len()).min(pr.phi.mean.len()))
            .filter(|&k| pr.phi.mean[k] > FILLED * bar)
            .map(|k| (pr.y[k] / h, pr.vx.mean[k] / v_wall))
            .collect();
        let bulk = p.shear_rate_ratio.map(|r| r.mean).unwrap_or(pr.bulk_shear_rate);
        s.push(line(
            Some(format!("Iv = {}, bulk shear rate {:.3} × nominal", crate::fit::fmt::short(p.iv), bulk)),
            ramp(i, rows.len()),
            Style::Line,
            pts,
        ));
    }
    let eh = if e_over_h.is_empty() { 0.0 } else { e_over_h.iter().sum::<f64>() / e_over_h.len() as f64 };
    s.push(line(
        Some("affine, nominal shear rate (±1 at y = e, H − e)".into()),
        GREY,
        Style::Dashed,
        vec![(eh, -1.0), (1.0 - eh, 1.0)],
    ));
    for v in [-1.0, 1.0] {
        s.push(line(None, GREY, Style::Dotted, vec![(0.0, v), (1.0, v)]));
    }
    Some(Figure {
        name: "walls_vx_profile".into(),
        title: format!("Velocity across the gap, μm = {}", crate::fit::fmt::short(mu_m)),
        xlabel: "y/H (from the bottom wall face)".into(),
        ylabel: "vx/Vwall".into(),
        xlog: false,
        ylog: false,
        xrange: Some((0.0, 1.0)),
        yrange: Some((-1.15, 1.15)),
        series: s,
        legend: SeriesLabelPosition::UpperLeft,
        caption: format!(
            "Mean streamwise velocity v<sub>x</sub>(y) of the runs of the previous figure (μ<sub>m</sub> = {mu}) over \
the nominal plate speed V<sub>wall</sub> = ½γ̇(H − 2e) (the plates move at ±V<sub>wall</sub>; H the run's mean gap, \
e the walls' exclusion), against y/H; bins holding less than {filled} % of φ̄ (inside a wall) are left out. Dashed: \
the affine profile of the nominal shear rate, which reaches ±1 at the exclusion planes (mean e/H = {eh:.4}). A curve \
that stops short of ±1 at a wall slips there; a bulk slope below the affine one is γ̇<sub>bulk</sub>/γ̇ &lt; 1 \
(the points table).",
            mu = crate::fit::fmt::short(mu_m),
            filled = 100.0 * FILLED,
        ),
    })
}

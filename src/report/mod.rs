//! Figures (SVG and PNG, one per figure of the paper the data support) and a
//! self-contained HTML report of a [`crate::fit::Analysis`].
//!
//! Figures (file stems): `fig4_eta_r_phi`, `fig5_mu_iv`, `fig6a_phi_iv`, `fig6b_phi_ratio_iv`,
//! `fig6c_phi_m_mu_m`, `fig7a_eta_r_distance`, `fig7b_distance_iv`, `fig8a_stress_split`,
//! `fig8b_contact`, `fig8c_lubrication`. Error bars are the rows' standard errors
//! (the uncertainty of φ_m is not propagated into the abscissae of Fig. 7).

pub mod plot;

use crate::fit::laws::{self, Correlation, PaperCoefficients, PAPER};
use crate::fit::{analysis::fit_names, Analysis, DataPoint};
use plot::{Figure, Marker, Series, Style, GREY, PALETTE};
use plotters::prelude::{RGBColor, SeriesLabelPosition, BLACK};
use sim_core::Estimate;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Errors of the report.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A file or directory could not be written.
    #[error("{path}: {source}")]
    Io {
        /// The path.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// plotters failed to draw a figure.
    #[error("figure {name}: {msg}")]
    Plot {
        /// Figure stem.
        name: String,
        /// plotters' error.
        msg: String,
    },
}

fn logspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    (0..n).map(|i| 10f64.powf(a.log10() + (b.log10() - a.log10()) * i as f64 / (n - 1) as f64)).collect()
}

fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    (0..n).map(|i| a + (b - a) * i as f64 / (n - 1) as f64).collect()
}

struct Ctx<'a> {
    an: &'a Analysis,
    groups: Vec<(f64, Vec<&'a DataPoint>)>,
    ours: Option<PaperCoefficients>,
    eta_b: Option<f64>,
    iv_lo: f64,
    iv_hi: f64,
}

impl Ctx<'_> {
    fn colour(&self, i: usize) -> RGBColor {
        PALETTE[i % PALETTE.len()]
    }
    fn phi_m(&self, mu_m: f64) -> Option<f64> {
        self.an.phi_m(mu_m)
    }
    fn data(&self, i: usize, marker: Marker, f: impl Fn(&DataPoint) -> Option<(f64, Estimate)>) -> Series {
        let (mu_m, pts) = &self.groups[i];
        let mut s = Series {
            label: Some(format!("μm = {mu_m}")),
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
    fn ivs(&self) -> Vec<f64> {
        logspace(self.iv_lo, self.iv_hi, 240)
    }
}

fn line(label: Option<String>, colour: RGBColor, style: Style, pts: Vec<(f64, f64)>) -> Series {
    Series { label, colour, style, pts, err: vec![] }
}

fn est(mean: f64, sem: f64) -> Estimate {
    Estimate { mean, sem }
}

fn figures(an: &Analysis) -> Vec<Figure> {
    let groups = crate::fit::analysis::groups(&an.data);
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
    let iv_lo = an.data.iter().map(|p| p.iv).fold(f64::INFINITY, f64::min).min(1e-4);
    let iv_hi = an.data.iter().map(|p| p.iv).fold(0.0, f64::max).max(10.0);
    let cx = Ctx { an, groups, ours, eta_b, iv_lo, iv_hi };
    let ng = cx.groups.len();
    let mut figs = Vec::new();
    let paper_phi_m = |mu: f64| laws::eq13_phi_m(mu, PAPER.phi0, PAPER.delta, PAPER.mu_star);
    let iv_range = Some((cx.iv_lo / 1.5, cx.iv_hi * 1.5));

    // Fig. 4: η_r(φ), log y.
    {
        let mut s = vec![];
        for i in 0..ng {
            s.push(cx.data(i, Marker::Circle, |p| Some((p.phi.mean, p.eta_r?))));
        }
        for (i, (mu_m, _)) in cx.groups.iter().enumerate() {
            if let (Some(o), Some(pm)) = (cx.ours, cx.phi_m(*mu_m)) {
                let pts = linspace(0.01, pm * 0.995, 300)
                    .into_iter()
                    .map(|f| (f, laws::eq16_eta_r(f, pm, o.mu1, o.mu2, o.i0, 2.5)))
                    .collect();
                s.push(line(
                    (i == 0).then(|| "Eq. 16, our μ₁, μ₂, I₀, group φm".into()),
                    cx.colour(i),
                    Style::Line,
                    pts,
                ));
            }
            let pm = paper_phi_m(*mu_m);
            let pts = linspace(0.01, pm * 0.995, 300)
                .into_iter()
                .map(|f| (f, laws::eq16_eta_r(f, pm, PAPER.mu1, PAPER.mu2, PAPER.i0, 2.5)))
                .collect();
            s.push(line((i == 0).then(|| "Eq. 16, paper (φm from Eq. 13)".into()), cx.colour(i), Style::Dashed, pts));
            if let Some(pm) = cx.phi_m(*mu_m) {
                let pts =
                    linspace(0.3, pm * 0.995, 200).into_iter().map(|f| (f, laws::krieger_dougherty(f, pm))).collect();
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
        figs.push(Figure {
            name: "fig4_eta_r_phi".into(),
            title: "Relative viscosity (Fig. 4)".into(),
            xlabel: "solid fraction φ".into(),
            ylabel: "relative viscosity ηr = η/ηf".into(),
            xlog: false,
            ylog: true,
            xrange: None,
            yrange: None,
            series: s,
            legend: SeriesLabelPosition::UpperLeft,
        });
    }

    // Fig. 5: μ(I_v), log x.
    {
        let mut s = vec![];
        for i in 0..ng {
            s.push(cx.data(i, Marker::Circle, |p| Some((p.iv, p.mu?))));
        }
        for (i, (mu_m, _)) in cx.groups.iter().enumerate() {
            if *mu_m < an.options.frictional_min {
                continue;
            }
            if let (Some(o), Some(pm)) = (cx.ours, cx.phi_m(*mu_m)) {
                s.push(line(
                    Some(format!("Eq. 14 fitted, φm({mu_m})")),
                    cx.colour(i),
                    Style::Line,
                    cx.ivs().into_iter().map(|iv| (iv, laws::eq14_mu(iv, pm, &o))).collect(),
                ));
            }
        }
        let pm = paper_phi_m(1.0);
        s.push(line(
            Some("Eq. 14, paper (μm = 1)".into()),
            BLACK,
            Style::Dashed,
            cx.ivs().into_iter().map(|iv| (iv, laws::eq14_mu(iv, pm, &PAPER))).collect(),
        ));
        for (k, corr) in Correlation::ALL.iter().enumerate() {
            let st = [Style::Dotted, Style::Dashed, Style::Line][k];
            let col = [GREY, RGBColor(150, 150, 150), RGBColor(190, 190, 190)][k];
            s.push(line(
                Some(corr.label().into()),
                col,
                st,
                cx.ivs().into_iter().map(|iv| (iv, corr.mu(iv))).collect(),
            ));
        }
        figs.push(Figure {
            name: "fig5_mu_iv".into(),
            title: "Effective friction (Fig. 5)".into(),
            xlabel: "viscous number Iv = ηf γ̇/Pp".into(),
            ylabel: "μ = τ/Pp".into(),
            xlog: true,
            ylog: false,
            xrange: iv_range,
            yrange: None,
            series: s,
            legend: SeriesLabelPosition::UpperLeft,
        });
    }

    // Fig. 6a: φ(I_v).
    {
        let mut s = vec![];
        for i in 0..ng {
            s.push(cx.data(i, Marker::Circle, |p| Some((p.iv, p.phi))));
        }
        for (i, (mu_m, _)) in cx.groups.iter().enumerate() {
            if let Some(pm) = cx.phi_m(*mu_m) {
                s.push(line(
                    (i == 0).then(|| "φm/(1+Iv^½), retained φm".into()),
                    cx.colour(i),
                    Style::Line,
                    cx.ivs().into_iter().map(|iv| (iv, pm * laws::eq15_ratio(iv, 0.5))).collect(),
                ));
            }
            let pm = paper_phi_m(*mu_m);
            s.push(line(
                (i == 0).then(|| "Eqs. 13 + 15, paper".into()),
                cx.colour(i),
                Style::Dashed,
                cx.ivs().into_iter().map(|iv| (iv, pm * laws::eq15_ratio(iv, 0.5))).collect(),
            ));
        }
        let b = Correlation::Boyer;
        s.push(line(
            Some("Boyer et al. φm = 0.585".into()),
            GREY,
            Style::Dotted,
            cx.ivs().into_iter().map(|iv| (iv, b.phi(iv))).collect(),
        ));
        figs.push(Figure {
            name: "fig6a_phi_iv".into(),
            title: "Solid fraction (Fig. 6a)".into(),
            xlabel: "viscous number Iv".into(),
            ylabel: "solid fraction φ".into(),
            xlog: true,
            ylog: false,
            xrange: iv_range,
            yrange: None,
            series: s,
            legend: SeriesLabelPosition::LowerLeft,
        });
    }

    // Fig. 6b: φ/φ_m(I_v).
    {
        let mut s = vec![];
        for (i, (mu_m, _)) in cx.groups.iter().enumerate() {
            if let Some(pm) = cx.phi_m(*mu_m) {
                s.push(cx.data(i, Marker::Circle, |p| Some((p.iv, est(p.phi.mean / pm, p.phi.sem / pm)))));
            }
        }
        if let Some(n) = an.fit(fit_names::EQ15).and_then(|f| f.get("n")) {
            s.push(line(
                Some(format!("1/(1+Iv^n), fitted n = {n:.3}")),
                BLACK,
                Style::Line,
                cx.ivs().into_iter().map(|iv| (iv, laws::eq15_ratio(iv, n))).collect(),
            ));
        }
        s.push(line(
            Some("Eq. 15, 1/(1+Iv^½)".into()),
            GREY,
            Style::Dashed,
            cx.ivs().into_iter().map(|iv| (iv, laws::eq15_ratio(iv, 0.5))).collect(),
        ));
        figs.push(Figure {
            name: "fig6b_phi_ratio_iv".into(),
            title: "Normalised solid fraction (Fig. 6b)".into(),
            xlabel: "viscous number Iv".into(),
            ylabel: "φ/φm".into(),
            xlog: true,
            ylog: false,
            xrange: iv_range,
            yrange: None,
            series: s,
            legend: SeriesLabelPosition::LowerLeft,
        });
    }

    // Fig. 6c (insert): φ_m(μ_m) by each method, Eq. 13.
    {
        let mut s = vec![];
        let g = &an.groups;
        let mk = |label: &str,
                  marker: Marker,
                  colour: RGBColor,
                  f: &dyn Fn(&crate::fit::GroupPhiM) -> Option<(f64, f64)>,
                  dx: f64| Series {
            label: Some(label.into()),
            colour,
            style: Style::Points(marker),
            pts: g.iter().filter_map(|x| f(x).map(|v| (x.mu_m + dx, v.0))).collect(),
            err: g.iter().filter_map(|x| f(x).map(|v| v.1)).collect(),
        };
        s.push(mk("retained (power law) ± total", Marker::Circle, PALETTE[0], &|x| Some((x.phi_m, x.se)), 0.0));
        s.push(mk(
            "φm/(1+Iv^½) fit",
            Marker::Square,
            PALETTE[1],
            &|x| x.boyer.as_ref().and_then(|f| Some((f.get("phi_m")?, f.se("phi_m")?))),
            0.012,
        ));
        s.push(mk(
            "mean φ at lowest Iv",
            Marker::Triangle,
            PALETTE[2],
            &|x| x.lowest_iv_mean.as_ref().map(|m| (m.value, m.se)),
            -0.012,
        ));
        let hi = g.iter().map(|x| x.mu_m).fold(1.0, f64::max) * 1.1;
        let mus = linspace(0.0, hi, 200);
        if let Some(f) = an.fit(fit_names::EQ13) {
            let (a, b, c) = (
                f.get("phi0").unwrap_or(f64::NAN),
                f.get("Delta").unwrap_or(f64::NAN),
                f.get("mu_star").unwrap_or(f64::NAN),
            );
            s.push(line(
                Some("Eq. 13 fitted".into()),
                BLACK,
                Style::Line,
                mus.iter().map(|&m| (m, laws::eq13_phi_m(m, a, b, c))).collect(),
            ));
        }
        s.push(line(
            Some("Eq. 13, paper".into()),
            GREY,
            Style::Dashed,
            mus.iter().map(|&m| (m, paper_phi_m(m))).collect(),
        ));
        figs.push(Figure {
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
        });
    }

    // Fig. 7a: η_r vs 1 − φ/φ_m, log–log.
    {
        let mut s = vec![];
        for (i, (mu_m, _)) in cx.groups.iter().enumerate() {
            if let Some(pm) = cx.phi_m(*mu_m) {
                s.push(cx.data(i, Marker::Circle, |p| Some((1.0 - p.phi.mean / pm, p.eta_r?))));
            }
        }
        let xs = logspace(1e-3, 1.0, 100);
        s.push(line(
            Some("0.36 (1−φ/φm)⁻²".into()),
            BLACK,
            Style::Line,
            xs.iter().map(|&x| (x, 0.36 * x.powi(-2))).collect(),
        ));
        s.push(line(Some("3.6 (1−φ/φm)⁻¹".into()), BLACK, Style::Dashed, xs.iter().map(|&x| (x, 3.6 / x)).collect()));
        figs.push(Figure {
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
        });
    }

    // Fig. 7b: 1 − φ/φ_m vs I_v, log–log.
    {
        let mut s = vec![];
        for (i, (mu_m, _)) in cx.groups.iter().enumerate() {
            if let Some(pm) = cx.phi_m(*mu_m) {
                s.push(cx.data(i, Marker::Circle, |p| Some((p.iv, est(1.0 - p.phi.mean / pm, p.phi.sem / pm)))));
            }
        }
        s.push(line(Some("Iv^½".into()), BLACK, Style::Line, cx.ivs().into_iter().map(|iv| (iv, iv.sqrt())).collect()));
        if let Some(n) = an.fit(fit_names::EQ15).and_then(|f| f.get("n")) {
            s.push(line(
                Some(format!("1 − 1/(1+Iv^n), n = {n:.3}")),
                GREY,
                Style::Dashed,
                cx.ivs().into_iter().map(|iv| (iv, 1.0 - laws::eq15_ratio(iv, n))).collect(),
            ));
        }
        figs.push(Figure {
            name: "fig7b_distance_iv".into(),
            title: "Distance to jamming (Fig. 7b)".into(),
            xlabel: "viscous number Iv".into(),
            ylabel: "1 − φ/φm".into(),
            xlog: true,
            ylog: true,
            xrange: iv_range,
            yrange: None,
            series: s,
            legend: SeriesLabelPosition::UpperLeft,
        });
    }

    // Fig. 8a: the split μ_C, μ_L^N, μ_L^S.
    {
        let mut s = vec![];
        for i in 0..ng {
            let mut a = cx.data(i, Marker::Circle, |p| Some((p.iv, p.mu_c?)));
            a.label = a.label.map(|l| format!("μC, {l}"));
            let mut b = cx.data(i, Marker::Square, |p| Some((p.iv, p.mu_ln?)));
            b.label = b.label.map(|l| format!("μL normal, {l}"));
            let mut c = cx.data(i, Marker::Cross, |p| Some((p.iv, p.mu_ls?)));
            c.label = c.label.map(|l| format!("μL shear, {l}"));
            s.extend([a, b, c]);
        }
        if let Some(o) = cx.ours {
            s.push(line(
                Some("Eq. 14 μC fitted".into()),
                BLACK,
                Style::Line,
                cx.ivs().into_iter().map(|iv| (iv, laws::mu_contact(iv, o.mu1, o.mu2, o.i0))).collect(),
            ));
        }
        figs.push(Figure {
            name: "fig8a_stress_split".into(),
            title: "Contact and lubrication parts of μ (Fig. 8, left)".into(),
            xlabel: "viscous number Iv".into(),
            ylabel: "μC, μL normal, μL shear".into(),
            xlog: true,
            ylog: true,
            xrange: iv_range,
            yrange: None,
            series: s,
            legend: SeriesLabelPosition::LowerRight,
        });
    }

    // Fig. 8b: contact part with the models.
    {
        let mut s = vec![];
        for i in 0..ng {
            s.push(cx.data(i, Marker::Circle, |p| Some((p.iv, p.mu_c?))));
        }
        if let Some(o) = cx.ours {
            s.push(line(
                Some(format!("Eq. 14 fitted (μm ≥ {})", an.options.frictional_min)),
                BLACK,
                Style::Line,
                cx.ivs().into_iter().map(|iv| (iv, laws::mu_contact(iv, o.mu1, o.mu2, o.i0))).collect(),
            ));
        }
        s.push(line(
            Some("Eq. 14, paper".into()),
            BLACK,
            Style::Dashed,
            cx.ivs().into_iter().map(|iv| (iv, laws::mu_contact(iv, PAPER.mu1, PAPER.mu2, PAPER.i0))).collect(),
        ));
        s.push(line(
            Some("Boyer = Gallier (A1, A3)".into()),
            GREY,
            Style::Dotted,
            cx.ivs().into_iter().map(|iv| (iv, Correlation::Boyer.mu_c(iv))).collect(),
        ));
        let lg = Correlation::LecampionGaragash;
        s.push(line(
            Some("Lecampion–Garagash (A5, as printed)".into()),
            RGBColor(160, 160, 160),
            Style::Dashed,
            cx.ivs().into_iter().map(|iv| (iv, lg.mu_c(iv))).collect(),
        ));
        figs.push(Figure {
            name: "fig8b_contact".into(),
            title: "Contact contribution μC (Fig. 8, top right)".into(),
            xlabel: "viscous number Iv".into(),
            ylabel: "μC".into(),
            xlog: true,
            ylog: false,
            xrange: iv_range,
            yrange: None,
            series: s,
            legend: SeriesLabelPosition::UpperLeft,
        });
    }

    // Fig. 8c: lubrication part with the models.
    {
        let mut s = vec![];
        for i in 0..ng {
            s.push(cx.data(i, Marker::Square, |p| Some((p.iv, p.mu_l?))));
        }
        for (i, (mu_m, _)) in cx.groups.iter().enumerate() {
            if let (Some(eta), Some(pm)) = (cx.eta_b, cx.phi_m(*mu_m)) {
                s.push(line(
                    (i == 0).then(|| format!("Iv(1 − φm/(1+Iv^½))^−[η], [η] = {eta:.3}")),
                    cx.colour(i),
                    Style::Line,
                    cx.ivs()
                        .into_iter()
                        .map(|iv| (iv, laws::mu_lub(iv, pm * laws::eq15_ratio(iv, 0.5), eta)))
                        .collect(),
                ));
            }
        }
        let pm = paper_phi_m(1.0);
        s.push(line(
            Some("Eq. 14, paper (μm = 1)".into()),
            BLACK,
            Style::Dashed,
            cx.ivs().into_iter().map(|iv| (iv, laws::mu_lub(iv, pm * laws::eq15_ratio(iv, 0.5), 2.5))).collect(),
        ));
        for (k, corr) in Correlation::ALL.iter().enumerate() {
            let st = [Style::Dotted, Style::Dashed, Style::Line][k];
            let col = [GREY, RGBColor(150, 150, 150), RGBColor(190, 190, 190)][k];
            s.push(line(
                Some(corr.label().into()),
                col,
                st,
                cx.ivs().into_iter().map(|iv| (iv, corr.mu_h(iv))).collect(),
            ));
        }
        figs.push(Figure {
            name: "fig8c_lubrication".into(),
            title: "Lubrication contribution μL (Fig. 8, bottom right)".into(),
            xlabel: "viscous number Iv".into(),
            ylabel: "μL = μL normal + μL shear".into(),
            xlog: true,
            ylog: true,
            xrange: iv_range,
            yrange: None,
            series: s,
            legend: SeriesLabelPosition::UpperLeft,
        });
    }
    figs
}

fn write(path: &Path, text: &str) -> Result<(), ReportError> {
    std::fs::write(path, text).map_err(|source| ReportError::Io { path: path.into(), source })
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

fn num(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.5}")
    } else {
        "–".into()
    }
}

/// The HTML page (figures referenced as the PNG files beside it, SVG linked).
pub fn html(an: &Analysis, figs: &[Figure]) -> String {
    let mut h = String::new();
    let p = &an.provenance;
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>sweep fit report</title>\n<style>\
body{{font-family:'DejaVu Sans',Helvetica,Arial,sans-serif;max-width:1100px;margin:2em auto;color:#222;line-height:1.4}}\
table{{border-collapse:collapse;margin:0.8em 0}}td,th{{border:1px solid #ccc;padding:3px 8px;text-align:right}}\
th{{background:#f2f2f2}}td.l,th.l{{text-align:left}}.flag{{color:#a33}}figure{{margin:1.5em 0}}img{{max-width:100%;border:1px solid #eee}}\
code{{background:#f6f6f6;padding:0 3px}}</style></head><body>\n<h1>Constitutive-law fits</h1>\n"
    );
    let _ = write!(
        h,
        "<h2>Provenance</h2><table><tr><th class=l>git revision</th><td class=l><code>{}</code></td></tr>\
<tr><th class=l>sim-core model version</th><td class=l><code>{}</code></td></tr>\
<tr><th class=l>campaign</th><td class=l>{}</td></tr><tr><th class=l>rows / steady / used</th><td class=l>{} / {} / {}</td></tr>\
<tr><th class=l>row model versions</th><td class=l>{}</td></tr>\
<tr><th class=l>options</th><td class=l>I<sub>v</sub> ≤ {} for φ<sub>m</sub>; frictional μ<sub>m</sub> ≥ {}; sem floor {} (relative)</td></tr></table>\n\
<p>Weighted least squares (Levenberg–Marquardt), weights 1/σ² with σ = max(sem, floor·|y|); errors in I<sub>v</sub> ignored. \
Standard errors from (JᵀWJ)⁻¹, multiplied by χ²<sub>red</sub> when it exceeds 1 (column “scaled”). \
A fit is flagged when χ²<sub>red</sub> &gt; 1 + 3√(2/dof).</p>\n",
        esc(&p.git_revision),
        esc(&p.model_version),
        esc(p.campaign.as_deref().unwrap_or("(all)")),
        p.n_rows,
        p.n_steady,
        p.n_used,
        esc(&p.row_model_versions.join(", ")),
        an.options.iv_max,
        an.options.frictional_min,
        an.options.sem_floor
    );
    // φ_m table.
    h.push_str("<h2>φ<sub>m</sub> per μ<sub>m</sub></h2><table><tr><th>μ<sub>m</sub></th><th>n</th><th>power law φ<sub>m</sub></th><th>α</th><th>φ<sub>m</sub>/(1+I<sub>v</sub><sup>½</sup>)</th><th>mean φ at lowest I<sub>v</sub></th><th>retained</th><th>± stat</th><th>spread</th><th>± total</th><th>Eq. 13 paper</th><th class=l>method</th></tr>\n");
    for g in &an.groups {
        let pv = |f: &Option<crate::fit::Fit>, n: &str| {
            f.as_ref().and_then(|f| Some(format!("{} ± {}", num(f.get(n)?), num(f.se(n)?)))).unwrap_or("skipped".into())
        };
        let _ = writeln!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td class=l>{}</td></tr>",
            g.mu_m,
            g.n_points,
            pv(&g.power_law, "phi_m"),
            g.power_law.as_ref().and_then(|f| f.get("alpha")).map(num).unwrap_or("–".into()),
            pv(&g.boyer, "phi_m"),
            g.lowest_iv_mean.as_ref().map(|m| format!("{} ± {} (I<sub>v</sub> = {})", num(m.value), num(m.se), g.lowest_iv)).unwrap_or("–".into()),
            num(g.phi_m),
            num(g.se_stat),
            num(g.spread),
            num(g.se),
            num(laws::eq13_phi_m(g.mu_m, an.paper.phi0, an.paper.delta, an.paper.mu_star)),
            esc(&g.method)
        );
    }
    h.push_str("</table>\n<h2>Coefficients</h2>\n");
    for f in &an.fits {
        let _ = write!(
            h,
            "<h3><code>{}</code></h3><p>{}</p><table><tr><th class=l>parameter</th><th>ours</th><th>± SE</th><th>paper</th><th>(ours − paper)/SE</th></tr>",
            esc(&f.name),
            esc(&f.equation)
        );
        for q in &f.params {
            let _ = write!(
                h,
                "<tr><td class=l>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                esc(&q.name),
                num(q.value),
                num(q.se),
                q.paper.map(num).unwrap_or("–".into()),
                q.paper.filter(|_| q.se > 0.0).map(|v| format!("{:+.2}", (q.value - v) / q.se)).unwrap_or("–".into())
            );
        }
        let _ = writeln!(
            h,
            "</table><p>n = {}, dof = {}, χ² = {:.3}, χ²<sub>red</sub> = {}, SE {}{}</p>",
            f.n_points,
            f.dof,
            f.chi2,
            f.reduced_chi2.map(|x| format!("{x:.3}")).unwrap_or("–".into()),
            if f.se_scaled_by_chi2 { "scaled by √χ²<sub>red</sub>" } else { "not scaled" },
            f.flag.as_ref().map(|x| format!(" <span class=flag>({})</span>", esc(x))).unwrap_or_default()
        );
    }
    if !an.comparisons.is_empty() {
        h.push_str("<h2>Comparisons with the data</h2><table><tr><th class=l>law</th><th class=l>coefficients</th><th>n</th><th>χ²/n</th><th>rms relative deviation</th></tr>");
        for c in &an.comparisons {
            let _ = write!(
                h,
                "<tr><td class=l>{}</td><td class=l>{}</td><td>{}</td><td>{:.3}</td><td>{:.4}</td></tr>",
                esc(&c.name),
                esc(&c.coefficients),
                c.n_points,
                c.chi2_per_point,
                c.rms_rel_dev
            );
        }
        h.push_str("</table>\n");
    }
    h.push_str("<h2>Skipped fits</h2>");
    if an.skipped.is_empty() {
        h.push_str("<p>None.</p>");
    } else {
        h.push_str("<ul>");
        for s in &an.skipped {
            let _ = write!(h, "<li><code>{}</code>: skipped: {}</li>", esc(&s.name), esc(&s.why));
        }
        h.push_str("</ul>");
    }
    if !an.warnings.is_empty() {
        h.push_str("<h2>Warnings</h2><ul>");
        for w in &an.warnings {
            let _ = write!(h, "<li>{}</li>", esc(w));
        }
        h.push_str("</ul>");
    }
    h.push_str("<h2>Figures</h2><p>Literature curves: Boyer et al. (A1–A2), Gallier et al. (A3–A4, sign of A3 corrected), Lecampion–Garagash (A5–A6, contact term implemented as printed, see the physics memo §6.4). Error bars: standard errors of the rows.</p>\n");
    for f in figs {
        let _ = writeln!(
            h,
            "<figure><img src=\"{0}.png\" alt=\"{1}\"><figcaption>{1} — <a href=\"{0}.svg\">SVG</a></figcaption></figure>",
            esc(&f.name),
            esc(&f.title)
        );
    }
    h.push_str("</body></html>\n");
    h
}

/// Writes every figure (`<stem>.svg`, `<stem>.png`) and `report.html` into `dir`
/// (created if needed). Returns the files written.
pub fn write_report(dir: &Path, an: &Analysis) -> Result<Vec<PathBuf>, ReportError> {
    std::fs::create_dir_all(dir).map_err(|source| ReportError::Io { path: dir.into(), source })?;
    let figs = if an.data.is_empty() { vec![] } else { figures(an) };
    let mut out = Vec::new();
    for f in &figs {
        let (svg, png) = plot::render(f, dir).map_err(|msg| ReportError::Plot { name: f.name.clone(), msg })?;
        out.push(svg);
        out.push(png);
    }
    let page = dir.join("report.html");
    write(&page, &html(an, &figs))?;
    out.push(page);
    Ok(out)
}

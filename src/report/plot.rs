//! A small declarative figure (points with error bars, lines, log or linear axes)
//! rendered by `plotters` to SVG and PNG with the embedded DejaVu Sans font.

use plotters::coord::combinators::WithKeyPoints;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::path::{Path, PathBuf};
use std::sync::Once;

/// DejaVu Sans (free licence), embedded so that no system font is needed.
static FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

fn register_font() {
    REGISTER.call_once(|| {
        // The bytes are a valid TTF shipped with the crate; a failure would only
        // lose the text, which the tests of the report would catch.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// Marker shapes for data.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Marker {
    /// Open circle.
    Circle,
    /// Open square.
    Square,
    /// Open triangle.
    Triangle,
    /// Cross (×).
    Cross,
}

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Style {
    /// Markers, with vertical error bars when the series has them.
    Points(Marker),
    /// A solid line.
    Line,
    /// A dashed line.
    Dashed,
    /// A dotted line.
    Dotted,
}

/// One series.
#[derive(Clone, Debug)]
pub struct Series {
    /// Legend text (None: no legend entry).
    pub label: Option<String>,
    /// Colour.
    pub colour: RGBColor,
    /// Style.
    pub style: Style,
    /// (x, y).
    pub pts: Vec<(f64, f64)>,
    /// Standard error of each y (empty: none).
    pub err: Vec<f64>,
}

/// A figure.
#[derive(Clone, Debug)]
pub struct Figure {
    /// File stem.
    pub name: String,
    /// Title above the plot.
    pub title: String,
    /// x-axis label.
    pub xlabel: String,
    /// y-axis label.
    pub ylabel: String,
    /// Logarithmic x axis.
    pub xlog: bool,
    /// Logarithmic y axis.
    pub ylog: bool,
    /// Forced x range (else from the data points).
    pub xrange: Option<(f64, f64)>,
    /// Forced y range (else from the data points).
    pub yrange: Option<(f64, f64)>,
    /// Series, drawn in order.
    pub series: Vec<Series>,
    /// Where the legend goes.
    pub legend: SeriesLabelPosition,
    /// Caption under the figure in the report (what is plotted, which I_v).
    pub caption: String,
}

/// The palette (Okabe–Ito, colour-blind safe), one colour per μ_m group.
pub const PALETTE: [RGBColor; 7] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(120, 120, 120),
];

/// Grey for literature curves.
pub const GREY: RGBColor = RGBColor(90, 90, 90);

fn ok(v: f64, log: bool) -> bool {
    v.is_finite() && (!log || v > 0.0)
}

fn span(vals: impl Iterator<Item = f64>, log: bool) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals.filter(|&v| ok(v, log)) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return None;
    }
    Some(if log {
        let (a, b) = (lo.log10(), hi.log10());
        let pad = ((b - a) * 0.06).max(0.15);
        (10f64.powf(a - pad), 10f64.powf(b + pad))
    } else {
        let pad = ((hi - lo) * 0.06).max(1e-3 * hi.abs().max(1e-12));
        (lo - pad, hi + pad)
    })
}

impl Figure {
    fn ranges(&self) -> ((f64, f64), (f64, f64)) {
        let data: Vec<&Series> = self.series.iter().filter(|s| matches!(s.style, Style::Points(_))).collect();
        let src: Vec<&Series> =
            if data.iter().any(|s| !s.pts.is_empty()) { data } else { self.series.iter().collect() };
        let x = self
            .xrange
            .or_else(|| span(src.iter().flat_map(|s| s.pts.iter().map(|p| p.0)), self.xlog))
            .unwrap_or((1e-3, 1.0));
        let y = self.yrange.or_else(|| {
            span(
                src.iter().flat_map(|s| {
                    s.pts.iter().enumerate().flat_map(move |(i, p)| {
                        let e = s.err.get(i).copied().unwrap_or(0.0);
                        [p.1, p.1 - e, p.1 + e]
                    })
                }),
                self.ylog,
            )
        });
        (x, y.unwrap_or((1e-3, 1.0)))
    }
}

/// Splits a line into the runs of points inside the ranges (so that diverging
/// curves are cut at the frame instead of drawn across the figure).
fn runs(pts: &[(f64, f64)], x: (f64, f64), y: (f64, f64), xlog: bool, ylog: bool) -> Vec<Vec<(f64, f64)>> {
    let inside =
        |p: &(f64, f64)| ok(p.0, xlog) && ok(p.1, ylog) && p.0 >= x.0 && p.0 <= x.1 && p.1 >= y.0 && p.1 <= y.1;
    let mut out: Vec<Vec<(f64, f64)>> = vec![];
    let mut cur = vec![];
    for p in pts {
        if inside(p) {
            cur.push(*p);
        } else if !cur.is_empty() {
            out.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out.into_iter().filter(|r| r.len() >= 2).collect()
}

/// Tick label: plain for moderate values (0.001 ≤ |v| < 10⁴, at most 4 significant
/// digits), 10^k or m×10^k otherwise.
pub fn tick(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 {
        return "0".into();
    }
    if (1e-3 * (1.0 - 1e-9)..1e4).contains(&a) {
        let decimals = (3.0 - a.log10().floor()).max(0.0) as usize;
        let s = format!("{v:.decimals$}");
        let s = if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s };
        return if s.is_empty() || s == "-" || s == "-0" { "0".into() } else { s };
    }
    let e = a.log10().floor();
    let m = v / 10f64.powf(e);
    let (m, e) = if (m.abs() - 10.0).abs() < 1e-6 { (m / 10.0, e + 1.0) } else { (m, e) };
    if (m.abs() - 1.0).abs() < 1e-6 {
        format!("{}10{}", if v < 0.0 { "-" } else { "" }, superscript(e as i32))
    } else {
        format!("{}×10{}", tick(m), superscript(e as i32))
    }
}

/// About four to eight evenly spaced ticks over `[lo, hi]`, at multiples of 1, 2 or 5 × 10^k.
fn linear_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let raw = (hi - lo) / 5.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0].iter().map(|m| m * mag).find(|&s| s >= raw).unwrap_or(10.0 * mag);
    let (k0, k1) = ((lo / step - 1e-9).ceil() as i64, (hi / step + 1e-9).floor() as i64);
    (k0..=k1).map(|k| k as f64 * step).collect()
}

/// Ticks of a logarithmic axis over `[lo, hi]`: the labelled (bold) values and the light
/// grid lines. Labels at the decades when the axis spans at least two of them (every
/// second or third decade beyond 8), else at 1, 2, 5 × 10^k; light lines at the
/// remaining integer multiples 2…9 × 10^k, only when the axis spans at most 4 decades
/// (beyond that a light line per decade), so that the grid never becomes a grey band.
pub fn log_ticks(lo: f64, hi: f64) -> (Vec<f64>, Vec<f64>) {
    if !(lo > 0.0 && hi > lo && lo.is_finite() && hi.is_finite()) {
        return (vec![], vec![]);
    }
    let inside = |v: f64| v >= lo * (1.0 - 1e-9) && v <= hi * (1.0 + 1e-9);
    let (k0, k1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    let decades: Vec<f64> = (k0..=k1).map(|k| 10f64.powi(k)).filter(|&v| inside(v)).collect();
    let span = (hi / lo).log10();
    let mut bold = Vec::new();
    let mut light = Vec::new();
    if decades.len() >= 2 {
        let step = if decades.len() > 16 {
            3
        } else if decades.len() > 8 {
            2
        } else {
            1
        };
        for (i, &d) in decades.iter().enumerate() {
            if i % step == 0 {
                bold.push(d);
            } else {
                light.push(d);
            }
        }
        // Two decades only: label 2 and 5 × 10^k too, so that every part of the axis has a label.
        if decades.len() == 2 {
            for k in k0..=k1 {
                bold.extend([2.0, 5.0].iter().map(|m| m * 10f64.powi(k)).filter(|&v| inside(v)));
            }
            bold.sort_by(f64::total_cmp);
        }
    } else {
        for k in k0..=k1 {
            bold.extend([1.0, 2.0, 5.0].iter().map(|m| m * 10f64.powi(k)).filter(|&v| inside(v)));
        }
        if bold.len() < 2 {
            // Less than a factor 2.5: evenly spaced 1, 2, 5 × 10^k steps, as a linear axis.
            bold = linear_ticks(lo, hi);
        }
    }
    if span <= 4.0 {
        for k in k0..=k1 {
            for m in 1..=9 {
                let v = f64::from(m) * 10f64.powi(k);
                let labelled = bold.iter().any(|&b| (b / v - 1.0).abs() < 1e-9);
                if inside(v) && !labelled && !light.iter().any(|&l: &f64| (l / v - 1.0).abs() < 1e-9) {
                    light.push(v);
                }
            }
        }
    }
    light.sort_by(f64::total_cmp);
    (bold, light)
}

fn superscript(e: i32) -> String {
    e.to_string()
        .chars()
        .map(|c| match c {
            '-' => '⁻',
            '0' => '⁰',
            '1' => '¹',
            '2' => '²',
            '3' => '³',
            '4' => '⁴',
            '5' => '⁵',
            '6' => '⁶',
            '7' => '⁷',
            '8' => '⁸',
            _ => '⁹',
        })
        .collect()
}

/// A tick value within rounding of zero on the axis `r` (a linear axis' key points are sums
/// of steps: −2.2×10⁻¹⁶ for 0) is 0.
fn snap(v: f64, r: (f64, f64)) -> f64 {
    if v.abs() < 1e-9 * (r.1 - r.0).abs() {
        0.0
    } else {
        v
    }
}

type DrawResult<T> = Result<T, String>;

fn e2s<E: std::fmt::Debug>(e: E) -> String {
    format!("{e:?}")
}

/// A logarithmic axis over `r` with the ticks of [`log_ticks`].
fn log_axis(r: (f64, f64)) -> WithKeyPoints<LogCoord<f64>> {
    let (bold, light) = log_ticks(r.0, r.1);
    (r.0..r.1).log_scale().with_key_points(bold).with_light_points(light)
}

macro_rules! with_chart {
    ($builder:expr, $fig:expr, $x:expr, $y:expr, |$chart:ident| $body:block) => {{
        match ($fig.xlog, $fig.ylog) {
            (false, false) => {
                let mut $chart = $builder.build_cartesian_2d($x.0..$x.1, $y.0..$y.1).map_err(e2s)?;
                $body
            }
            (true, false) => {
                let mut $chart = $builder.build_cartesian_2d(log_axis($x), $y.0..$y.1).map_err(e2s)?;
                $body
            }
            (false, true) => {
                let mut $chart = $builder.build_cartesian_2d($x.0..$x.1, log_axis($y)).map_err(e2s)?;
                $body
            }
            (true, true) => {
                let mut $chart = $builder.build_cartesian_2d(log_axis($x), log_axis($y)).map_err(e2s)?;
                $body
            }
        }
    }};
}

fn draw<'a, DB: DrawingBackend + 'a>(root: &'a DrawingArea<DB, Shift>, fig: &Figure) -> DrawResult<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(e2s)?;
    let (x, y) = fig.ranges();
    let mut builder = ChartBuilder::on(root);
    builder.caption(&fig.title, ("sans-serif", 22)).margin(14).x_label_area_size(50).y_label_area_size(68);
    let (xlog, ylog) = (fig.xlog, fig.ylog);
    with_chart!(builder, fig, x, y, |chart| {
        chart
            .configure_mesh()
            .x_desc(fig.xlabel.as_str())
            .y_desc(fig.ylabel.as_str())
            .axis_desc_style(("sans-serif", 18))
            .label_style(("sans-serif", 14))
            .x_label_formatter(&|v| tick(snap(*v, x)))
            .y_label_formatter(&|v| tick(snap(*v, y)))
            .max_light_lines(4)
            .light_line_style(RGBColor(238, 238, 238))
            .bold_line_style(RGBColor(215, 215, 215))
            .draw()
            .map_err(e2s)?;
        for s in &fig.series {
            let c = s.colour;
            match s.style {
                Style::Points(m) => {
                    let pts: Vec<(usize, (f64, f64))> =
                        s.pts.iter().copied().enumerate().filter(|(_, p)| ok(p.0, xlog) && ok(p.1, ylog)).collect();
                    // Error bars: a vertical segment with caps, clipped to the frame.
                    for (i, p) in &pts {
                        let Some(&e) = s.err.get(*i) else { continue };
                        if !(e.is_finite() && e > 0.0) {
                            continue;
                        }
                        let lo = (p.1 - e).max(if ylog { y.0 } else { f64::NEG_INFINITY }).max(y.0);
                        let hi = (p.1 + e).min(y.1);
                        chart
                            .draw_series(std::iter::once(PathElement::new(
                                vec![(p.0, lo), (p.0, hi)],
                                c.stroke_width(1),
                            )))
                            .map_err(e2s)?;
                    }
                    let style = c.stroke_width(2);
                    let xy: Vec<(f64, f64)> = pts.iter().map(|(_, p)| *p).collect();
                    let ann = match m {
                        Marker::Circle => chart.draw_series(xy.iter().map(|&p| Circle::new(p, 4, style))),
                        Marker::Square => chart.draw_series(
                            xy.iter().map(|&p| EmptyElement::at(p) + Rectangle::new([(-4, -4), (4, 4)], style)),
                        ),
                        Marker::Triangle => chart.draw_series(xy.iter().map(|&p| TriangleMarker::new(p, 5, style))),
                        Marker::Cross => chart.draw_series(xy.iter().map(|&p| Cross::new(p, 4, style))),
                    }
                    .map_err(e2s)?;
                    if let Some(l) = &s.label {
                        let ann = ann.label(l.as_str());
                        match m {
                            Marker::Circle => ann.legend(move |(px, py)| Circle::new((px + 10, py), 4, style)),
                            Marker::Square => {
                                ann.legend(move |(px, py)| Rectangle::new([(px + 6, py - 4), (px + 14, py + 4)], style))
                            }
                            Marker::Triangle => {
                                ann.legend(move |(px, py)| TriangleMarker::new((px + 10, py), 5, style))
                            }
                            Marker::Cross => ann.legend(move |(px, py)| Cross::new((px + 10, py), 4, style)),
                        };
                    }
                }
                Style::Line | Style::Dashed | Style::Dotted => {
                    let st = s.style;
                    let style = c.stroke_width(2);
                    let mut first = true;
                    for run in runs(&s.pts, x, y, xlog, ylog) {
                        let ann = match st {
                            Style::Line => chart.draw_series(LineSeries::new(run, style)),
                            Style::Dashed => chart.draw_series(DashedLineSeries::new(run, 9, 6, style)),
                            _ => chart.draw_series(DashedLineSeries::new(run, 2, 4, style)),
                        }
                        .map_err(e2s)?;
                        if first {
                            if let Some(l) = &s.label {
                                let ann = ann.label(l.as_str());
                                let seg = move |a: i32, b: i32| PathElement::new(vec![(a, 0), (b, 0)], style);
                                match st {
                                    Style::Dashed => {
                                        ann.legend(move |(px, py)| EmptyElement::at((px, py)) + seg(0, 8) + seg(12, 20))
                                    }
                                    Style::Dotted => ann.legend(move |(px, py)| {
                                        EmptyElement::at((px, py)) + seg(0, 2) + seg(6, 8) + seg(12, 14) + seg(18, 20)
                                    }),
                                    _ => ann
                                        .legend(move |(px, py)| PathElement::new(vec![(px, py), (px + 20, py)], style)),
                                };
                            }
                            first = false;
                        }
                    }
                }
            }
        }
        if fig.series.iter().any(|s| s.label.is_some()) {
            chart
                .configure_series_labels()
                .position(fig.legend.clone())
                .background_style(WHITE.mix(0.85))
                .border_style(RGBColor(180, 180, 180))
                .label_font(("sans-serif", 13))
                .margin(8)
                .draw()
                .map_err(e2s)?;
        }
    });
    root.present().map_err(e2s)?;
    Ok(())
}

/// Pixel size of the figures.
pub const SIZE: (u32, u32) = (900, 640);

/// Renders `fig` to `dir/<name>.svg` and `dir/<name>.png`.
pub fn render(fig: &Figure, dir: &Path) -> Result<(PathBuf, PathBuf), String> {
    register_font();
    let svg = dir.join(format!("{}.svg", fig.name));
    let png = dir.join(format!("{}.png", fig.name));
    draw(&SVGBackend::new(&svg, SIZE).into_drawing_area(), fig)?;
    draw(&BitMapBackend::new(&png, SIZE).into_drawing_area(), fig)?;
    Ok((svg, png))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn report_tick_labels() {
        assert_eq!(tick(0.1), "0.1");
        assert_eq!(tick(1e-4), "10⁻⁴");
        assert_eq!(tick(1.0), "1");
        assert_eq!(tick(0.0), "0");
        assert_eq!(tick(0.02), "0.02");
        assert_eq!(tick(0.005), "0.005");
        assert_eq!(tick(2e-4), "2×10⁻⁴");
        assert_eq!(tick(100.0), "100");
        assert_eq!(tick(100.00000000000001), "100");
        assert_eq!(tick(0.7), "0.7");
        assert_eq!(tick(0.585), "0.585");
        assert_eq!(tick(1e5), "10⁵");
        // A linear axis' zero up to rounding is labelled 0.
        assert_eq!(tick(snap(-2.220446049250313e-16, (-1.15, 1.15))), "0");
        assert_eq!(tick(snap(0.2, (-1.15, 1.15))), "0.2");
        assert_eq!(tick(snap(1e-4, (1e-5, 1e-3))), "10⁻⁴");
    }

    #[test]
    fn report_log_ticks_label_below_a_tenth_without_a_grey_band() {
        // Fig. 7a: 1 − φ/φ_m from 0.02 to 0.7: one decade inside → 1, 2, 5 × 10^k labels.
        let (bold, light) = log_ticks(0.015, 0.8);
        assert_eq!(bold.iter().map(|&v| tick(v)).collect::<Vec<_>>(), ["0.02", "0.05", "0.1", "0.2", "0.5"]);
        assert!(light.len() <= 16, "{light:?}");
        // Fig. 4, η_r from 1.5 to 3000: decades labelled once each (no doubled 100).
        let (bold, light) = log_ticks(1.5, 3000.0);
        let labels: Vec<String> = bold.iter().map(|&v| tick(v)).collect();
        assert_eq!(labels, ["10", "100", "1000"]);
        assert!(light.iter().all(|l| !bold.contains(l)));
        assert!(light.len() <= 9 * 4, "{light:?}");
        // μ from 0.15 to 20 (Fig. 5): two decades inside, 2 and 5 labelled too.
        let (bold, _) = log_ticks(0.15, 20.0);
        let labels: Vec<String> = bold.iter().map(|&v| tick(v)).collect();
        assert_eq!(labels, ["0.2", "0.5", "1", "2", "5", "10", "20"]);
        // I_v over 10 decades: every second decade labelled, no light 2…9 lines.
        let (bold, light) = log_ticks(1e-9, 10.0);
        assert_eq!(bold.len(), 6);
        assert_eq!(light.len(), 5);
        // Labels stay inside the axis.
        for (lo, hi) in [(3e-4, 4.0), (0.2, 0.9), (0.55, 0.6), (1e-3, 1e-2)] {
            let (bold, _) = log_ticks(lo, hi);
            assert!(
                bold.len() >= 2 && bold.iter().all(|&b| b >= lo * 0.999 && b <= hi * 1.001),
                "{lo}..{hi}: {bold:?}"
            );
        }
    }

    #[test]
    fn report_runs_cut_at_the_frame() {
        let pts: Vec<(f64, f64)> = (0..10).map(|i| (i as f64, if i == 5 { 100.0 } else { 1.0 })).collect();
        let r = runs(&pts, (0.0, 10.0), (0.0, 2.0), false, false);
        assert_eq!(r.len(), 2);
        assert_eq!(r[0].len(), 5);
    }
}

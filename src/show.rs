//! `sweep show`: the figures behind one stored result, to judge it before trusting it.
//!
//! For a point (chosen by key prefix or grid coordinates) it draws, from the result's compacted
//! series and profiles (`sim_core::profiles`):
//! - `<key>-series`: μ, μ_C, μ_L against strain, with the end of the transient and the
//!   averaging window marked and the result's mean ± SE;
//! - `<key>-phi`: φ (and I_v/I_v,imposed at imposed pressure) against strain, same marks;
//! - `<key>-blocking`: the blocking curve of the standard error of μ and φ (relative SE against
//!   block length in strain): a plateau means the quoted error is trustworthy;
//! - `<key>-profiles`: φ(y)/φ̄ and v_x(y) across the gap with the nominal affine profile, and
//!   `<key>-shear-rate`: dv_x/dy across the gap against the nominal rate 1 (plates: the wall slip
//!   shows as a bulk rate below 1).
//!
//! Results stored before series and profiles were recorded draw what they have and say what is
//! missing.

use std::path::{Path, PathBuf};

use plotters::prelude::SeriesLabelPosition;
use sim_core::outcome::names;

use crate::report::plot::{self, Figure, Marker, Series, Style, GREY, PALETTE};
use crate::store::ResultRow;

/// Errors of `sweep show`.
#[derive(Debug, thiserror::Error)]
pub enum ShowError {
    /// No stored result matches.
    #[error("no stored result matches `{0}` (give a key prefix, or grid coordinates such as `iv=0.01,mu_m=0.4`)")]
    NoMatch(String),
    /// Several results match a key prefix or coordinates.
    #[error("`{query}` matches {n} results ({examples}); give a longer key prefix or more coordinates")]
    Ambiguous { query: String, n: usize, examples: String },
    /// Grid coordinates that cannot be read.
    #[error("cannot read `{0}` as coordinates: want key=value pairs separated by commas, e.g. `iv=0.01,mu_m=0.4`")]
    BadQuery(String),
    /// A figure could not be drawn.
    #[error("cannot draw {name}: {message}")]
    Draw { name: String, message: String },
}

/// Picks the one row that `query` names: a prefix of its point key, or `key=value` pairs of
/// its parameters (`iv`, `phi`, `mu_m`, `roughness`, `e_over_eta_gd`, `n`, `replica`, …
/// compared at relative 1e-9).
pub fn select<'a>(rows: &'a [ResultRow], query: &str) -> Result<&'a ResultRow, ShowError> {
    let q = query.trim();
    let hits: Vec<&ResultRow> = if q.contains('=') {
        let mut want = Vec::new();
        for item in q.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            let (k, v) = item.split_once('=').ok_or_else(|| ShowError::BadQuery(q.into()))?;
            let v: f64 = v.trim().parse().map_err(|_| ShowError::BadQuery(q.into()))?;
            want.push((k.trim().to_string(), v));
        }
        rows.iter()
            .filter(|r| {
                let p = serde_json::to_value(&r.params).unwrap_or_default();
                want.iter().all(|(k, v)| {
                    let got = if k == "replica" {
                        Some(f64::from(r.replica))
                    } else {
                        // Booleans (`pore_pressure`) as 0 and 1.
                        p.get(k).and_then(|x| x.as_f64().or_else(|| x.as_bool().map(f64::from)))
                    };
                    got.is_some_and(|g| (g - v).abs() <= 1e-9 * v.abs().max(1e-300))
                })
            })
            .collect()
    } else {
        rows.iter().filter(|r| !q.is_empty() && r.point_key.starts_with(q)).collect()
    };
    match hits.as_slice() {
        [] => Err(ShowError::NoMatch(q.into())),
        [one] => Ok(one),
        many => Err(ShowError::Ambiguous {
            query: q.into(),
            n: many.len(),
            examples: many
                .iter()
                .take(3)
                .map(|r| &r.point_key[..12.min(r.point_key.len())])
                .collect::<Vec<_>>()
                .join(", "),
        }),
    }
}

/// What [`figures`] wrote and what it could not draw.
#[derive(Debug, Default)]
pub struct Drawn {
    /// PNG files written (an SVG beside each).
    pub png: Vec<PathBuf>,
    /// What the result lacks (older results have no series or profiles).
    pub missing: Vec<String>,
    /// The averages as text ([`observables_text`]): `<key>-observables.txt`.
    pub table: Option<PathBuf>,
}

/// The averages of a result, one line per declared observable it carries
/// ([`sim_core::outcome::OBSERVABLES`]: name, mean ± sem, unit, what it is), in the
/// export's column order; a stored name that is not declared comes last, unit `?`.
pub fn observables_text(r: &sim_core::RunResult) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let line = |s: &mut String, name: &str, e: &sim_core::Estimate, unit: &str, doc: &str| {
        let _ = writeln!(s, "{name:<18} {:>24}  [{unit}]  {doc}", crate::fit::fmt::pm(e.mean, e.sem));
    };
    for o in sim_core::outcome::OBSERVABLES {
        if let Some(e) = r.observables.get(o.name) {
            line(&mut s, o.name, e, o.unit.symbol(), o.doc);
        }
    }
    for (name, e) in &r.observables {
        if sim_core::outcome::observable(name).is_none() {
            line(&mut s, name, e, "?", "");
        }
    }
    s
}

/// The step stages' wall-clock seconds of the attempt that finished the point and
/// their shares (the `fluid` stage's is the pore fluid's cost share); empty if
/// the result predates their recording.
pub fn stages_text(row: &ResultRow) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    if row.stages.is_empty() {
        return s;
    }
    let total: f64 = row.stages.iter().map(|x| x.1).sum();
    let _ = writeln!(s, "\nstep stages of the finishing attempt ({total:.1} s):");
    for ((name, secs), (_, share)) in row.stages.iter().zip(row.stage_shares()) {
        let _ = writeln!(s, "  {name:<16} {secs:>10.2} s  {:>5.1} %", 100.0 * share);
    }
    s
}

fn figure(name: String, title: String, xlabel: &str, ylabel: &str) -> Figure {
    Figure {
        name,
        title,
        xlabel: xlabel.into(),
        ylabel: ylabel.into(),
        xlog: false,
        ylog: false,
        xrange: None,
        yrange: None,
        series: Vec::new(),
        legend: SeriesLabelPosition::UpperRight,
        caption: String::new(),
    }
}

fn line(label: Option<&str>, colour: plotters::style::RGBColor, style: Style, pts: Vec<(f64, f64)>) -> Series {
    Series { label: label.map(str::to_string), colour, style, pts, err: Vec::new() }
}

/// A straight line from a to b as 64 points, so that the part inside the frame is drawn even
/// when an end lies outside it (the renderer cuts lines at the frame).
fn segment(a: (f64, f64), b: (f64, f64)) -> Vec<(f64, f64)> {
    (0..64).map(|k| k as f64 / 63.0).map(|t| (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1))).collect()
}

/// A vertical marker at x over [lo, hi].
fn vline(label: &str, x: f64, (lo, hi): (f64, f64), style: Style) -> Series {
    line(Some(label), GREY, style, vec![(x, lo), (x, hi)])
}

fn span(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) =
        v.filter(|x| x.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
    if lo.is_finite() {
        let pad = 0.05 * (hi - lo).max(1e-9);
        (lo - pad, hi + pad)
    } else {
        (0.0, 1.0)
    }
}

/// The row of `rows` that is `row`'s point with the pore fluid toggled: the same
/// parameters and replica apart from `pore_pressure`, `permeability_factor`
/// and the seed (a campaign derives each point's seed from its key, so the twin
/// starts from another packing of the same statistics); a coupled row's twin is
/// the dry one, a dry row's the coupled one with the default factor.
pub fn fluid_twin<'a>(rows: &'a [ResultRow], row: &ResultRow) -> Option<&'a ResultRow> {
    let core = |p: &sim_core::Params| sim_core::Params {
        pore_pressure: None,
        permeability_factor: None,
        seed: 0,
        ..p.clone()
    };
    let want = core(&row.params);
    let coupled = row.params.pore_pressure();
    rows.iter().find(|r| {
        r.replica == row.replica
            && r.params.pore_pressure() != coupled
            && (coupled || r.params.permeability_factor.is_none())
            && core(&r.params) == want
    })
}

/// Draws the figures of `row` into `dir` (created if missing); with `twin` (its
/// point with the pore fluid toggled, [`fluid_twin`]) also `<key>-fluid-phi` and
/// `<key>-fluid-mu`: both against strain, the transient the coupling changes.
pub fn figures(row: &ResultRow, twin: Option<&ResultRow>, dir: &Path) -> Result<Drawn, ShowError> {
    let draw_err = |name: &str, message: String| ShowError::Draw { name: name.into(), message };
    std::fs::create_dir_all(dir).map_err(|e| draw_err(&dir.display().to_string(), e.to_string()))?;
    let key = &row.point_key[..12.min(row.point_key.len())];
    let r = &row.result;
    let p = &row.params;
    let what = match (p.iv, p.phi) {
        (Some(iv), _) => format!("I_v = {} imposed", plot::tick(iv)),
        (None, Some(phi)) => format!("φ = {phi} imposed"),
        _ => String::new(),
    };
    let head = format!("{key}: {what}, μ_m = {}, N = {}, {}", p.mu_m, p.n, r.outcome.as_str());
    let mut out = Drawn::default();
    let put = |fig: Figure, out: &mut Drawn| -> Result<(), ShowError> {
        let (_, png) = plot::render(&fig, dir).map_err(|m| draw_err(&fig.name, m))?;
        out.png.push(png);
        Ok(())
    };

    match &r.series {
        Some(s) => {
            let x: Vec<f64> = s.strain.iter().map(|&v| f64::from(v)).collect();
            let col = |v: &[f32]| -> Vec<(f64, f64)> { x.iter().zip(v).map(|(a, b)| (*a, f64::from(*b))).collect() };
            // μ and its parts.
            let mut f = figure(format!("{key}-series"), format!("{head}: μ against strain"), "strain γ", "μ");
            let ys = span(s.mu.iter().chain(&s.mu_c).chain(&s.mu_l).map(|&v| f64::from(v)));
            f.yrange = Some(ys);
            f.series.push(line(Some("μ"), PALETTE[0], Style::Line, col(&s.mu)));
            f.series.push(line(Some("μ_C"), PALETTE[1], Style::Line, col(&s.mu_c)));
            f.series.push(line(Some("μ_L"), PALETTE[2], Style::Line, col(&s.mu_l)));
            window_marks(&mut f, s.average_from, r.strain, ys, r.observables.get(names::MU).copied());
            put(f, &mut out)?;
            // φ, and the servo's I_v relative to its target.
            let mut f = figure(format!("{key}-phi"), format!("{head}: φ against strain"), "strain γ", "φ");
            let ys = span(s.phi.iter().map(|&v| f64::from(v)));
            f.yrange = Some(ys);
            f.series.push(line(Some("φ (bulk)"), PALETTE[0], Style::Line, col(&s.phi)));
            window_marks(&mut f, s.average_from, r.strain, ys, r.observables.get(names::PHI).copied());
            put(f, &mut out)?;
            if let Some(iv) = p.iv {
                let mut f = figure(
                    format!("{key}-iv"),
                    format!("{head}: measured I_v / imposed against strain"),
                    "strain γ",
                    "I_v / I_v,imposed",
                );
                let rel: Vec<(f64, f64)> = x.iter().zip(&s.iv).map(|(a, b)| (*a, f64::from(*b) / iv)).collect();
                let ys = span(rel.iter().map(|p| p.1).chain([1.0]));
                f.yrange = Some(ys);
                f.series.push(line(Some("measured / imposed"), PALETTE[0], Style::Line, rel));
                f.series.push(line(Some("target"), GREY, Style::Dotted, vec![(0.0, 1.0), (r.strain, 1.0)]));
                window_marks(&mut f, s.average_from, r.strain, ys, None);
                put(f, &mut out)?;
            }
            // Blocking curves (relative SE against block length in strain).
            if s.mu_blocking.is_empty() {
                out.missing.push("blocking curve (the run never reached its averaging window)".into());
            } else {
                let per = s.samples_per_row.max(1) as f64;
                let dstrain = if x.len() >= 2 { (x[x.len() - 1] - x[0]) / (x.len() - 1) as f64 / per } else { 0.01 };
                let rel = |c: &[(u64, f64)], mean: Option<f64>| -> Vec<(f64, f64)> {
                    let m = mean.unwrap_or(1.0).abs().max(1e-300);
                    c.iter().map(|(len, se)| (*len as f64 * dstrain, se / m)).collect()
                };
                let mut f = figure(
                    format!("{key}-blocking"),
                    format!("{head}: blocking analysis of the standard error"),
                    "block length (strain)",
                    "relative standard error",
                );
                f.xlog = true;
                f.ylog = true;
                f.legend = SeriesLabelPosition::LowerRight;
                let mu = r.observables.get(names::MU).map(|e| e.mean);
                let phi = r.observables.get(names::PHI).map(|e| e.mean);
                f.series.push(line(Some("μ"), PALETTE[0], Style::Points(Marker::Circle), rel(&s.mu_blocking, mu)));
                f.series.push(line(Some("φ"), PALETTE[1], Style::Points(Marker::Square), rel(&s.phi_blocking, phi)));
                put(f, &mut out)?;
            }
        }
        None => out.missing.push("time series (result stored before series were recorded)".into()),
    }
    for f in twin.map(|t| fluid_figures(row, t, key)).unwrap_or_default() {
        put(f, &mut out)?;
    }

    match &r.profiles {
        Some(pr) => {
            let phi_bar = r.observables.get(names::PHI).map(|e| e.mean).unwrap_or(1.0);
            let mut f = figure(
                format!("{key}-profiles"),
                format!("{key}: φ(y) and v_x(y), {what}, μ_m = {} ({} blocks)", p.mu_m, pr.blocks),
                "y − y_bottom (a)",
                "φ(y)/φ̄   and   v_x(y)/(γ̇ H/2)",
            );
            let h = pr.y.last().copied().unwrap_or(1.0) + pr.y.first().copied().unwrap_or(0.0);
            let scale = 0.5 * h;
            let phi: Vec<(f64, f64)> = pr.y.iter().zip(&pr.phi.mean).map(|(y, m)| (*y, m / phi_bar)).collect();
            let phi_err: Vec<f64> = pr.phi.sem.iter().map(|s| s.unwrap_or(0.0) / phi_bar).collect();
            // Bins without mobile spheres (inside a plate) have no velocity.
            let filled = |k: usize| pr.phi.mean[k] > 0.02 * phi_bar;
            let vx: Vec<(f64, f64)> =
                (0..pr.y.len()).filter(|&k| filled(k)).map(|k| (pr.y[k], pr.vx.mean[k] / scale)).collect();
            f.series.push(Series {
                label: Some("φ(y)/φ̄".into()),
                colour: PALETTE[0],
                style: Style::Points(Marker::Circle),
                pts: phi,
                err: phi_err,
            });
            f.series.push(line(Some("v_x(y)"), PALETTE[1], Style::Points(Marker::Square), vx));
            f.series.push(line(Some("affine, nominal γ̇"), GREY, Style::Dashed, segment((0.0, -1.0), (h, 1.0))));
            f.series.push(line(None, GREY, Style::Dotted, segment((0.0, 1.0), (h, 1.0))));
            f.legend = SeriesLabelPosition::LowerRight;
            put(f, &mut out)?;
            let mut f = figure(
                format!("{key}-shear-rate"),
                format!("{key}: dv_x/dy, {what}, μ_m = {}; bulk {:.3} of nominal", p.mu_m, pr.bulk_shear_rate),
                "y − y_bottom (a)",
                "dv_x/dy / γ̇_nominal",
            );
            f.series.push(Series {
                label: Some("dv_x/dy".into()),
                colour: PALETTE[2],
                style: Style::Points(Marker::Triangle),
                pts: (0..pr.y.len()).filter(|&k| filled(k)).map(|k| (pr.y[k], pr.shear_rate.mean[k])).collect(),
                err: (0..pr.y.len()).filter(|&k| filled(k)).map(|k| pr.shear_rate.sem[k].unwrap_or(0.0)).collect(),
            });
            f.series.push(line(Some("nominal"), GREY, Style::Dotted, segment((0.0, 1.0), (h, 1.0))));
            f.series.push(line(
                Some("bulk (fit in the slab)"),
                GREY,
                Style::Dashed,
                segment((0.0, pr.bulk_shear_rate), (h, pr.bulk_shear_rate)),
            ));
            put(f, &mut out)?;
        }
        None => {
            out.missing.push("profiles (result stored before profiles were recorded, or no averaging window)".into())
        }
    }
    let table = dir.join(format!("{key}-observables.txt"));
    std::fs::write(&table, observables_text(r) + &stages_text(row))
        .map_err(|e| draw_err(&table.display().to_string(), e.to_string()))?;
    out.table = Some(table);
    Ok(out)
}

/// φ and μ against strain of a point with and without the pore fluid (both
/// rows' series; none if either lacks them): `<key>-fluid-phi`, `<key>-fluid-mu`.
fn fluid_figures(row: &ResultRow, twin: &ResultRow, key: &str) -> Vec<Figure> {
    let (coupled, dry) = if row.params.pore_pressure() { (row, twin) } else { (twin, row) };
    let (Some(sc), Some(sd)) = (coupled.result.series.as_ref(), dry.result.series.as_ref()) else { return vec![] };
    let pts = |s: &sim_core::profiles::Series, v: &[f32]| -> Vec<(f64, f64)> {
        s.strain.iter().zip(v).map(|(a, b)| (f64::from(*a), f64::from(*b))).collect()
    };
    let m = coupled.params.permeability_factor.map(|m| format!(", m = {m}")).unwrap_or_default();
    let short = |r: &ResultRow| r.point_key[..12.min(r.point_key.len())].to_string();
    let caption = |name: &str| {
        format!(
            "Coupled {} ({name} = {}), dry {} ({name} = {}): the same point with and without the pore fluid{m}.",
            short(coupled),
            est_text(coupled, name),
            short(dry),
            est_text(dry, name)
        )
    };
    let mut out = vec![];
    for (stem, name, label, get) in [
        (
            "phi",
            names::PHI,
            "φ (bulk)",
            (|s: &sim_core::profiles::Series| s.phi.clone()) as fn(&sim_core::profiles::Series) -> Vec<f32>,
        ),
        ("mu", names::MU, "μ = τ/P_p", |s| s.mu.clone()),
    ] {
        let (vc, vd) = (get(sc), get(sd));
        let mut f = figure(
            format!("{key}-fluid-{stem}"),
            format!("{key}: {label} with and without the pore fluid"),
            "strain γ",
            label,
        );
        f.yrange = Some(span(vc.iter().chain(&vd).map(|&v| f64::from(v))));
        f.series.push(line(Some("pore fluid"), PALETTE[0], Style::Line, pts(sc, &vc)));
        f.series.push(line(Some("dry"), PALETTE[1], Style::Line, pts(sd, &vd)));
        f.legend = SeriesLabelPosition::LowerRight;
        f.caption = caption(name);
        out.push(f);
    }
    out
}

fn est_text(r: &ResultRow, name: &str) -> String {
    r.result.observables.get(name).map(|e| crate::fit::fmt::pm(e.mean, e.sem)).unwrap_or_else(|| "–".into())
}

/// Marks the end of the transient, the averaging window and the result's mean ± SE.
fn window_marks(f: &mut Figure, from: Option<f64>, end: f64, ys: (f64, f64), mean: Option<sim_core::Estimate>) {
    match from {
        Some(t) => {
            f.series.push(vline("end of transient", t, ys, Style::Dashed));
            if let Some(e) = mean {
                f.series.push(line(
                    Some("mean ± SE over the window"),
                    GREY,
                    Style::Line,
                    vec![(t, e.mean), (end, e.mean)],
                ));
                for y in [e.mean - e.sem, e.mean + e.sem] {
                    f.series.push(line(None, GREY, Style::Dotted, vec![(t, y), (end, y)]));
                }
            }
        }
        None => f.series.push(vline("no steady window (transient never ended)", end, ys, Style::Dotted)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sim_core::profiles::{Profile, Profiles, Series as RunSeries};

    fn row(key: &str, iv: f64, with_extras: bool) -> ResultRow {
        let mut observables = std::collections::BTreeMap::new();
        observables.insert(names::MU.to_string(), sim_core::Estimate { mean: 0.5, sem: 0.01 });
        observables.insert(names::PHI.to_string(), sim_core::Estimate { mean: 0.55, sem: 0.002 });
        let n = 400;
        let strain: Vec<f32> = (1..=n).map(|k| k as f32 * 0.025).collect();
        let wave = |a: f32| strain.iter().map(|s| a + 0.02 * (s * 7.0).sin()).collect::<Vec<f32>>();
        let series = RunSeries {
            strain: strain.clone(),
            mu: wave(0.5),
            mu_c: wave(0.35),
            mu_l: wave(0.15),
            phi: wave(0.55),
            p: wave(100.0),
            iv: wave(0.01),
            z: wave(3.0),
            samples_per_row: 2,
            average_from: Some(3.0),
            mu_blocking: (0..8).map(|k| (1u64 << k, 0.001 * (k as f64 + 1.0).sqrt())).collect(),
            phi_blocking: (0..8).map(|k| (1u64 << k, 0.0002 * (k as f64 + 1.0).sqrt())).collect(),
        };
        let y: Vec<f64> = (0..40).map(|k| 0.25 + 0.5 * k as f64).collect();
        let flat = |v: f64| Profile { mean: vec![v; 40], sem: vec![Some(0.01); 40] };
        let profiles = Profiles {
            vx: Profile { mean: y.iter().map(|y| 0.9 * (y - 10.0)).collect(), sem: vec![None; 40] },
            y,
            phi: flat(0.55),
            shear_rate: flat(0.9),
            bulk_shear_rate: 0.9,
            blocks: 20,
        };
        let params = sim_core::Params { iv: Some(iv), ..sim_core::Params::default() };
        ResultRow {
            campaign: "c".into(),
            point_key: key.into(),
            replica: 0,
            params,
            result: sim_core::RunResult {
                model_version: sim_core::MODEL_VERSION.into(),
                outcome: sim_core::Outcome::Steady,
                reason: "ok".into(),
                strain: 10.0,
                transient_strain: Some(3.0),
                steps: 1000,
                dt: 1e-3,
                samples: 700,
                observables,
                series: with_extras.then_some(series),
                profiles: with_extras.then_some(profiles),
                finder: None,
            },
            git_revision: "test".into(),
            wall_seconds: 1.0,
            warm_from: None,
            stages: Vec::new(),
        }
    }

    #[test]
    fn show_draws_every_figure_of_a_full_result() {
        let dir = tempfile::tempdir().unwrap();
        let r = row("abcdef0123456789", 0.01, true);
        let d = figures(&r, None, dir.path()).unwrap();
        let names: Vec<String> = d.png.iter().map(|p| p.file_name().unwrap().to_string_lossy().into_owned()).collect();
        for want in ["series", "phi", "iv", "blocking", "profiles", "shear-rate"] {
            let f = format!("abcdef012345-{want}.png");
            assert!(names.contains(&f), "{f} not in {names:?}");
            assert!(std::fs::metadata(dir.path().join(&f)).unwrap().len() > 5000, "{f} has content");
        }
        assert!(d.missing.is_empty(), "{:?}", d.missing);
        let mut r = r;
        r.stages = vec![("pair_forces".into(), 3.0), ("fluid".into(), 1.0)];
        let t = stages_text(&r);
        assert!(t.contains("fluid") && t.contains("25.0 %") && t.contains("75.0 %"), "{t}");
    }

    #[test]
    fn a_point_with_its_fluid_twin_draws_both_transients() {
        let dir = tempfile::tempdir().unwrap();
        let dry = row("dd00112233445566", 0.01, true);
        let mut wet = row("ee00112233445566", 0.01, true);
        wet.params.pore_pressure = Some(true);
        let mut other = row("ff00112233445566", 0.01, true);
        other.params.mu_m += 0.1;
        other.params.pore_pressure = Some(true);
        let rows = vec![other, dry.clone(), wet.clone()];
        assert_eq!(fluid_twin(&rows, &dry).unwrap().point_key, wet.point_key);
        assert_eq!(fluid_twin(&rows, &wet).unwrap().point_key, dry.point_key);
        assert!(fluid_twin(&rows, &rows[0]).is_none());
        let d = figures(&wet, fluid_twin(&rows, &wet), dir.path()).unwrap();
        for stem in ["phi", "mu"] {
            let f = dir.path().join(format!("ee0011223344-fluid-{stem}.png"));
            assert!(d.png.contains(&f) && std::fs::metadata(&f).unwrap().len() > 5000);
        }
        assert!(matches!(select(&rows, "pore_pressure=1"), Err(ShowError::Ambiguous { n: 2, .. })));
        let mu_m = wet.params.mu_m;
        assert_eq!(select(&rows, &format!("pore_pressure=1,mu_m={mu_m}")).unwrap().point_key, wet.point_key);
    }

    #[test]
    fn show_says_what_an_old_result_lacks() {
        let dir = tempfile::tempdir().unwrap();
        let d = figures(&row("0123", 0.01, false), None, dir.path()).unwrap();
        assert!(d.png.is_empty());
        assert_eq!(d.missing.len(), 2, "{:?}", d.missing);
    }

    #[test]
    fn points_are_selected_by_key_prefix_or_coordinates() {
        let rows = vec![row("aa11", 0.01, false), row("aa22", 0.1, false), row("bb33", 0.1, false)];
        assert_eq!(select(&rows, "bb").unwrap().point_key, "bb33");
        assert_eq!(select(&rows, "iv=0.01").unwrap().point_key, "aa11");
        assert!(matches!(select(&rows, "aa"), Err(ShowError::Ambiguous { n: 2, .. })));
        assert!(matches!(select(&rows, "iv=0.1"), Err(ShowError::Ambiguous { n: 2, .. })));
        assert!(matches!(select(&rows, "cc"), Err(ShowError::NoMatch(_))));
        assert!(matches!(select(&rows, "iv=abc"), Err(ShowError::BadQuery(_))));
        assert!(matches!(select(&rows, ""), Err(ShowError::NoMatch(_))));
    }
}

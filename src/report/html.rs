//! The HTML page of the report: provenance, the φ_m table, the coefficients, the
//! comparisons, the skipped fits and the figures. Numbers are rounded to the precision of
//! their standard error (two significant digits of it), other values to 4 significant digits.

use super::plot::Figure;
use crate::fit::fmt::{at, fit_quality, pm, short, val_se};
use crate::fit::laws;
use crate::fit::Analysis;
use std::fmt::Write as _;

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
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
<tr><th class=l>campaign</th><td class=l>{}</td></tr><tr><th class=l>campaigns in the rows</th><td class=l>{}</td></tr><tr><th class=l>rows / steady / used</th><td class=l>{} / {} / {}</td></tr>\
<tr><th class=l>row model versions</th><td class=l>{}</td></tr>\
<tr><th class=l>options</th><td class=l>I<sub>v</sub> ≤ {} for φ<sub>m</sub>; frictional μ<sub>m</sub> ≥ {}; sem floor {} (relative)</td></tr></table>\n\
<p>Weighted least squares (Levenberg–Marquardt), weights 1/σ² with σ = max(sem, floor·|y|); errors in I<sub>v</sub> ignored. \
Standard errors are the square roots of the diagonal of the covariance (JᵀWJ)⁻¹; when χ²<sub>red</sub> &gt; 1 \
the covariance is multiplied by χ²<sub>red</sub>, i.e. each standard error by √χ²<sub>red</sub> (the line under each \
fit's table says whether it was). A fit is flagged when χ²<sub>red</sub> &gt; 1 + 3√(2/dof). The equations, their \
corrections and the methods are those of the project's model document, <code>docs/model.md</code> \
(§8 for φ<sub>m</sub>, §9 for the fits, §10 for the statistics).</p>\n",
        esc(&p.git_revision),
        esc(&p.model_version),
        esc(p.campaign.as_deref().unwrap_or("(all)")),
        esc(&p.campaigns.iter().map(|(c, n)| format!("{c} ({n} rows)")).collect::<Vec<_>>().join(", ")),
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
            f.as_ref().and_then(|f| Some(pm(f.get(n)?, f.se(n)?))).unwrap_or("skipped".into())
        };
        let _ = writeln!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td class=l>{}</td></tr>",
            short(g.mu_m),
            g.n_points,
            pv(&g.power_law, "phi_m"),
            g.power_law.as_ref().and_then(|f| Some(pm(f.get("alpha")?, f.se("alpha")?))).unwrap_or("–".into()),
            pv(&g.boyer, "phi_m"),
            g.lowest_iv_mean.as_ref().map(|m| format!("{} (I<sub>v</sub> = {})", pm(m.value, m.se), short(g.lowest_iv))).unwrap_or("–".into()),
            at(g.phi_m, g.se),
            at(g.se_stat, g.se),
            at(g.spread, g.se),
            at(g.se, g.se),
            short(laws::eq13_phi_m(g.mu_m, an.paper.phi0, an.paper.delta, an.paper.mu_star)),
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
                val_se(q.value, q.se).0,
                val_se(q.value, q.se).1,
                q.paper.map(short).unwrap_or("–".into()),
                q.paper.filter(|_| q.se > 0.0).map(|v| format!("{:+.1}", (q.value - v) / q.se)).unwrap_or("–".into())
            );
        }
        let _ = writeln!(
            h,
            "</table><p>{}{}</p>",
            fit_quality(f, "χ²<sub>red</sub>", "scaled by √χ²<sub>red</sub>", "not scaled"),
            f.flag.as_ref().map(|x| format!(" <span class=flag>({})</span>", esc(x))).unwrap_or_default()
        );
    }
    if !an.comparisons.is_empty() {
        h.push_str("<h2>Comparisons with the data</h2><table><tr><th class=l>law</th><th class=l>coefficients</th><th>n</th><th>χ²/n</th><th>rms relative deviation</th></tr>");
        for c in &an.comparisons {
            let _ = write!(
                h,
                "<tr><td class=l>{}</td><td class=l>{}</td><td>{}</td><td>{:.3}</td><td>{:.3}</td></tr>",
                esc(&c.name),
                esc(&c.coefficients),
                c.n_points,
                c.chi2_per_point,
                c.rms_rel_dev
            );
        }
        h.push_str("</table>\n");
    }
    claims_table(&mut h, an);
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
    points_table(&mut h, an);
    averages_table(&mut h, an);
    h.push_str("<h2>Figures</h2><p>Literature curves: Boyer et al. (A1–A2), Gallier et al. (A3–A4, sign of A3 corrected), Lecampion–Garagash (A5–A6, contact term implemented as printed); the forms and the corrections are in <code>docs/model.md</code> §9.4. Error bars: standard errors of the rows. Abscissae I<sub>v</sub> and φ are the measured values of each run.</p>\n");
    for f in figs {
        // The caption is trusted HTML written in `figures` (sub/superscripts), the title plain text.
        let _ = writeln!(
            h,
            "<figure><img src=\"{0}.png\" alt=\"{1}\"><figcaption>{1}. {2} — <a href=\"{0}.svg\">SVG</a></figcaption></figure>",
            esc(&f.name),
            esc(&f.title),
            f.caption
        );
    }
    h.push_str("</body></html>\n");
    h
}

/// Bulk shear rates below this fraction of the nominal one are flagged (wall slip or localised
/// shear: the point's I_v and η_r are then not those of a homogeneous flow).
pub const SLIP_FLAG: f64 = 0.9;

/// The table of points: coordinates, the main observables, the bulk shear rate (flagged below
/// [`SLIP_FLAG`]) and a link to the point's own figures (`points/<key>-*.png`, written by
/// `sweep fit --report` for rows that carry their series).
fn points_table(h: &mut String, an: &Analysis) {
    if an.data.is_empty() {
        return;
    }
    let slipping = an.data.iter().filter(|p| p.shear_rate_ratio.is_some_and(|e| e.mean < SLIP_FLAG)).count();
    // The layering column only when some plate row carries its profiles.
    let layered = an.data.iter().any(|p| p.layering().is_some());
    let layering_note = if layered {
        format!(
            " Layering beyond 3a: the density modulation of φ(y) in the bulk, in % of φ̄ (hover for rms, noise and \
             bins; – where it is not available: no wall profiles, or fewer than eight blocks). {}",
            super::figures::LAYERING_FORMULA
        )
    } else {
        String::new()
    };
    let _ = write!(
        h,
        "<h2>Points</h2><p>Every imposed-pressure steady row used by the fits. γ̇<sub>bulk</sub>/γ̇: slope of the \
         v<sub>x</sub>(y) profile in the bulk slab over the nominal shear rate; {slipping} point(s) below {SLIP_FLAG} \
         are flagged ⚠ (the plates slip or the shear localises). A key links to the point's series, profiles and \
         blocking figures (<code>sweep show KEY</code> draws them too).{layering_note}</p>\
         <table><tr><th class=l>point</th><th>μ<sub>m</sub></th><th>I<sub>v</sub> (measured)</th><th>φ</th><th>μ</th><th>γ̇<sub>bulk</sub>/γ̇</th>{}</tr>",
        if layered { "<th>layering beyond 3a</th>" } else { "" }
    );
    for p in &an.data {
        let key = &p.key[..12.min(p.key.len())];
        let name = if p.has_series {
            format!("<a href=\"points/{0}-series.png\"><code>{0}</code></a>", esc(key))
        } else {
            format!("<code>{}</code>", esc(key))
        };
        let rate = match p.shear_rate_ratio {
            Some(e) if e.mean < SLIP_FLAG => format!("⚠ {}", pm(e.mean, e.sem)),
            Some(e) => pm(e.mean, e.sem),
            None => "–".into(),
        };
        let layering = match (layered, p.layering()) {
            (false, _) => String::new(),
            (true, Some(l)) => format!(
                "<td title=\"rms {:.1} %, noise {:.1} %, {} bins\">{}</td>",
                100.0 * l.rms,
                100.0 * l.noise,
                l.bins,
                layering_cell(l.excess)
            ),
            (true, None) => "<td>–</td>".into(),
        };
        let _ = write!(
            h,
            "<tr><td class=l>{name}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{rate}</td>{layering}</tr>",
            short(p.mu_m),
            short(p.iv),
            pm(p.phi.mean, p.phi.sem),
            p.mu.map(|e| pm(e.mean, e.sem)).unwrap_or_else(|| "–".into()),
        );
    }
    h.push_str("</table>\n");
}

/// Every average of the points: one column per observable declared in
/// [`sim_core::outcome::OBSERVABLES`] that some point carries (its name, unit and
/// description from the declaration), in the export's order.
fn averages_table(h: &mut String, an: &Analysis) {
    let cols: Vec<_> = sim_core::outcome::OBSERVABLES
        .iter()
        .filter(|o| an.data.iter().any(|p| p.observables.contains_key(o.name)))
        .collect();
    if cols.is_empty() {
        return;
    }
    h.push_str(
        "<h2>Averages</h2><p>Every steady-state average of the points above (mean ± standard error; hover a column \
         for its definition), as <code>sweep export</code> writes them.</p><table><tr><th class=l>point</th>",
    );
    for o in &cols {
        let _ = write!(h, "<th title=\"{}\"><code>{}</code> [{}]</th>", esc(o.doc), o.name, o.unit.symbol());
    }
    h.push_str("</tr>\n");
    for p in &an.data {
        let _ = write!(h, "<tr><td class=l><code>{}</code></td>", esc(&p.key[..12.min(p.key.len())]));
        for o in &cols {
            match p.observables.get(o.name) {
                Some(e) => {
                    let _ = write!(h, "<td>{}</td>", pm_compact(e.mean, e.sem));
                }
                None => h.push_str("<td>–</td>"),
            }
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</table>\n");
}

/// [`pm`], in scientific notation where it would take more than 6 decimals
/// (the small averages: an inertial share of 4e-4, a measured I_v of 1e-3).
fn pm_compact(mean: f64, sem: f64) -> String {
    let text = pm(mean, sem);
    let long = text.split(' ').any(|t| t.split_once('.').is_some_and(|(_, frac)| frac.len() > 6));
    if long {
        format!("{mean:.2e} ± {sem:.1e}")
    } else {
        text
    }
}

/// The layering index (a fraction of φ̄) as the points table prints it, in %.
pub fn layering_cell(excess: f64) -> String {
    format!("{:.1} %", 100.0 * excess)
}

/// The checks against Eqs. 13–15 and the paper's §III statements beside ours
/// ([`crate::fit::claims`]).
fn claims_table(h: &mut String, an: &Analysis) {
    if an.checks.is_empty() && an.claims.is_empty() {
        return;
    }
    let (held, total) = an.checks.iter().fold((0, 0), |(a, b), c| (a + c.held, b + c.total));
    let _ = write!(
        h,
        "<h2>The paper, claim by claim</h2><p>Checks at the measured I<sub>v</sub>: {held}/{total} held.</p>\
         <table><tr><th class=l>check</th><th>held</th><th class=l>misses</th></tr>"
    );
    for c in &an.checks {
        let misses: Vec<String> = c.misses.iter().map(|m| esc(m)).collect();
        let _ = write!(
            h,
            "<tr><td class=l>{}</td><td>{}/{}</td><td class=l>{}</td></tr>",
            esc(&c.name),
            c.held,
            c.total,
            misses.join("<br>")
        );
    }
    h.push_str("</table>\n<table><tr><th class=l>the paper says</th><th class=l>where</th><th class=l>ours</th><th class=l>verdict (rule)</th></tr>");
    for c in &an.claims {
        let verdict = match c.holds {
            Some(true) => "holds",
            Some(false) => "misses",
            None => "n/a",
        };
        let _ = write!(
            h,
            "<tr><td class=l>{}</td><td class=l>{}</td><td class=l>{}</td><td class=l>{verdict} ({})</td></tr>",
            esc(&c.claim),
            esc(&c.paper),
            esc(&c.ours),
            esc(&c.rule)
        );
    }
    h.push_str("</table>\n");
}

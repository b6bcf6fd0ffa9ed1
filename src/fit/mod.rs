//! Constitutive-law fits: φ_m per μ_m (three methods), Eqs. 13–16 of Chèvremont,
//! Chareyre & Bodiguel (Phys. Rev. Fluids 2019), and `sweep fit`.
//!
//! - [`lsq`]: weighted Levenberg–Marquardt with standard errors and covariance;
//! - [`laws`]: the paper's laws and the appendix correlations;
//! - [`analysis`]: the fits over `&[ResultRow]` (pure, no I/O);
//! - this module: the table printout and the `sweep fit` glue (store or `--rows` file,
//!   `--json`, `--report DIR`).

pub mod analysis;
pub mod laws;
pub mod lsq;
pub mod refine;
pub mod synthetic;

pub use analysis::{analyse, Analysis, Comparison, DataPoint, FitOptions, GroupPhiM, Skipped};
pub use lsq::{Fit, FitParam};

use crate::store::ResultRow;
use anyhow::{Context, Result};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Arguments of `sweep fit`.
#[derive(clap::Args, Debug)]
pub struct FitArgs {
    /// The results store (SQLite file): rows are read from it and the fits written to it.
    #[arg(long, value_name = "FILE", required_unless_present = "rows", conflicts_with = "rows")]
    pub db: Option<PathBuf>,
    /// Read the rows from a file instead of a store (fits are then not stored): the CSV of
    /// `sweep export --format csv` (*.csv), or JSON (an array of rows or `sweep export --format json`).
    #[arg(long, value_name = "FILE.json")]
    pub rows: Option<PathBuf>,
    /// Only the rows of this campaign.
    #[arg(long)]
    pub campaign: Option<String>,
    /// Print the whole analysis as JSON instead of tables.
    #[arg(long)]
    pub json: bool,
    /// Write the figures (SVG and PNG) and an HTML report into this directory.
    #[arg(long, value_name = "DIR")]
    pub report: Option<PathBuf>,
    /// Largest I_v used to determine φ_m (paper: the power law holds up to 0.1).
    #[arg(long, default_value_t = 0.1, value_name = "IV")]
    pub iv_max: f64,
    /// Smallest μ_m counted as frictional for the contact part of Eq. 14 (paper §III E).
    #[arg(long, default_value_t = 0.36, value_name = "MU_M")]
    pub frictional_min: f64,
    /// Relative floor on every point's standard error (rows with sem = 0 get this relative error).
    #[arg(long, default_value_t = 0.01, value_name = "REL")]
    pub sem_floor: f64,
    /// Do not store the fits in the database.
    #[arg(long)]
    pub no_save: bool,
}

/// Entry point of `sweep fit`. Exit code 0 when at least one fit succeeded; an error
/// (exit 1) naming what is missing when none could be made.
pub fn main(a: FitArgs) -> Result<u8> {
    if !(a.iv_max.is_finite() && a.iv_max > 0.0) {
        anyhow::bail!("--iv-max must be a finite number > 0 (got {})", a.iv_max);
    }
    if !(a.frictional_min.is_finite() && a.frictional_min >= 0.0) {
        anyhow::bail!("--frictional-min must be a finite number >= 0 (got {})", a.frictional_min);
    }
    if !(a.sem_floor.is_finite() && (0.0..1.0).contains(&a.sem_floor)) {
        anyhow::bail!("--sem-floor must be in [0, 1) (got {})", a.sem_floor);
    }
    let opts = FitOptions { iv_max: a.iv_max, frictional_min: a.frictional_min, sem_floor: a.sem_floor };
    let rows = match (&a.rows, &a.db) {
        (Some(f), _) => read_rows_file(f, a.campaign.as_deref())?,
        (None, Some(db)) => store_io::load(db, a.campaign.as_deref())?,
        (None, None) => anyhow::bail!("give --db FILE or --rows FILE.json"),
    };
    let an = analyse(&rows, &opts, a.campaign.as_deref());
    if a.json {
        println!("{}", serde_json::to_string_pretty(&an)?);
    } else {
        print!("{}", render_table(&an));
    }
    let n_fits = an.all_fits().len();
    if let (Some(db), false) = (&a.db, a.no_save) {
        if n_fits > 0 {
            let ids = store_io::save(db, &an).with_context(|| format!("storing the fits in {}", db.display()))?;
            eprintln!("stored {} fit(s) in {} (ids {:?})", ids.len(), db.display(), ids);
        }
    }
    if let Some(dir) = &a.report {
        let files = crate::report::write_report(dir, &an)
            .with_context(|| format!("writing the report into {}", dir.display()))?;
        eprintln!("report: {} ({} files)", dir.join("report.html").display(), files.len());
    }
    if n_fits == 0 {
        let why: Vec<String> = an.skipped.iter().map(|s| format!("{}: {}", s.name, s.why)).collect();
        anyhow::bail!("no fit could be made:\n  {}", why.join("\n  "));
    }
    Ok(0)
}

/// Reads result rows from a file, keeping those of `campaign` if given: the CSV
/// of `sweep export --format csv` (name ending in `.csv`), or JSON (an array of
/// [`ResultRow`] or the `sweep export --format json` document).
pub fn read_rows_file(path: &Path, campaign: Option<&str>) -> Result<Vec<ResultRow>> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("csv")) {
        let rows = crate::pool::export::read_csv(&text).with_context(|| format!("{}", path.display()))?;
        return Ok(match campaign {
            Some(c) => rows.into_iter().filter(|r| r.campaign == c).collect(),
            None => rows,
        });
    }
    // Either a plain array of rows or the document of `sweep export --format json`
    // (`{"units": …, "rows": [...]}`, rows with an extra `coords` field).
    let v: serde_json::Value = serde_json::from_str(&text).with_context(|| format!("{}: not JSON", path.display()))?;
    let v = match v {
        serde_json::Value::Object(mut m) if m.contains_key("rows") => m.remove("rows").unwrap_or_default(),
        other => other,
    };
    let rows: Vec<ResultRow> = serde_json::from_value(v).with_context(|| {
        format!("{}: expected a JSON array of result rows or a `sweep export --format json` document", path.display())
    })?;
    Ok(match campaign {
        Some(c) => rows.into_iter().filter(|r| r.campaign == c).collect(),
        None => rows,
    })
}

/// The store calls (kept here so that wiring a new store API is one edit).
mod store_io {
    use super::Analysis;
    use crate::store::ResultRow;
    use anyhow::{Context, Result};
    use std::path::Path;

    fn runtime() -> Result<tokio::runtime::Runtime> {
        tokio::runtime::Builder::new_current_thread().enable_all().build().context("starting the async runtime")
    }

    /// Rows of `campaign` (all when None).
    pub fn load(db: &Path, campaign: Option<&str>) -> Result<Vec<ResultRow>> {
        runtime()?.block_on(async {
            let store = crate::store::Store::open_existing(db).await?;
            let rows = store.results(campaign).await?;
            store.close().await;
            Ok(rows)
        })
    }

    /// Stores every fit with its rows and the code version; returns the ids.
    pub fn save(db: &Path, an: &Analysis) -> Result<Vec<i64>> {
        runtime()?.block_on(async {
            let store = crate::store::Store::open_existing(db).await?;
            let mut ids = Vec::new();
            for f in an.all_fits() {
                ids.push(
                    store.save_fit(an.provenance.campaign.as_deref(), &f.name, &fit_json(an, f)?, &f.row_keys).await?,
                );
            }
            store.close().await;
            Ok(ids)
        })
    }

    /// The JSON stored for one fit: the fit, the options and the provenance.
    pub fn fit_json(an: &Analysis, fit: &crate::fit::Fit) -> Result<String> {
        Ok(serde_json::to_string(&serde_json::json!({
            "fit": fit,
            "options": an.options,
            "provenance": an.provenance,
            "paper": an.paper,
        }))?)
    }
}

fn fmt_v(v: f64, se: f64) -> String {
    if !se.is_finite() || se <= 0.0 {
        return format!("{v:.4}");
    }
    // Two significant digits of the error.
    let d = (-(se.log10().floor()) + 1.0).clamp(0.0, 10.0) as usize;
    format!("{v:.d$} ± {se:.d$}")
}

/// The human-readable tables: φ_m per group, each fit beside the paper, comparisons,
/// skipped fits and warnings.
pub fn render_table(an: &Analysis) -> String {
    let mut s = String::new();
    let p = &an.provenance;
    let _ = writeln!(
        s,
        "sweep fit — git {} — sim-core model {} — {} rows, {} steady, {} used{}",
        p.git_revision,
        p.model_version,
        p.n_rows,
        p.n_steady,
        p.n_used,
        p.campaign.as_ref().map(|c| format!(" — campaign {c}")).unwrap_or_default()
    );
    let _ = writeln!(
        s,
        "weights: 1/σ², σ = max(sem, {} |y|); errors in I_v ignored; SE scaled by sqrt(χ²_red) when χ²_red > 1\n",
        an.options.sem_floor
    );
    if !an.groups.is_empty() {
        let _ = writeln!(s, "φ_m per μ_m (I_v ≤ {}):", an.options.iv_max);
        let _ = writeln!(
            s,
            "  {:>6} {:>4} {:>18} {:>7} {:>18} {:>18} {:>18} {:>8} {:>8}",
            "μ_m", "n", "power law", "α", "φ_m/(1+I_v^½)", "φ at lowest I_v", "retained ± total", "spread", "Eq.13 p."
        );
        for g in &an.groups {
            let pl =
                g.power_law.as_ref().map(|f| fmt_v(f.get("phi_m").unwrap_or(f64::NAN), f.se("phi_m").unwrap_or(0.0)));
            let al = g.power_law.as_ref().and_then(|f| f.get("alpha")).map(|a| format!("{a:.3}"));
            let by = g.boyer.as_ref().map(|f| fmt_v(f.get("phi_m").unwrap_or(f64::NAN), f.se("phi_m").unwrap_or(0.0)));
            let lo = g.lowest_iv_mean.as_ref().map(|m| fmt_v(m.value, m.se));
            let _ = writeln!(
                s,
                "  {:>6} {:>4} {:>18} {:>7} {:>18} {:>18} {:>18} {:>8.4} {:>8.4}{}",
                g.mu_m,
                g.n_points,
                pl.unwrap_or("skipped".into()),
                al.unwrap_or("-".into()),
                by.unwrap_or("skipped".into()),
                lo.unwrap_or("-".into()),
                fmt_v(g.phi_m, g.se),
                g.spread,
                laws::eq13_phi_m(g.mu_m, an.paper.phi0, an.paper.delta, an.paper.mu_star),
                if g.method == "power law" { String::new() } else { format!("  [{}]", g.method) }
            );
        }
        s.push('\n');
    }
    for f in &an.fits {
        let _ = writeln!(s, "{} — {}", f.name, f.equation);
        for p in &f.params {
            let paper = p.paper.map(|v| format!("{v}")).unwrap_or("-".into());
            let dev = if p.se > 0.0 {
                p.paper.map(|v| format!("{:+.1} SE", (p.value - v) / p.se)).unwrap_or_default()
            } else {
                String::new()
            };
            let _ = writeln!(s, "  {:>8} = {:>22}   paper {:>7}   {}", p.name, fmt_v(p.value, p.se), paper, dev);
        }
        let _ = writeln!(
            s,
            "  n = {}, dof = {}, χ² = {:.3}, χ²_red = {}, SE {}",
            f.n_points,
            f.dof,
            f.chi2,
            f.reduced_chi2.map(|x| format!("{x:.3}")).unwrap_or("-".into()),
            if f.se_scaled_by_chi2 { "scaled by sqrt(χ²_red)" } else { "from the input errors (not scaled)" }
        );
        if let Some(fl) = &f.flag {
            let _ = writeln!(s, "  note: {fl}");
        }
        s.push('\n');
    }
    if !an.comparisons.is_empty() {
        let _ = writeln!(s, "comparisons with the data (no fitted parameter):");
        for c in &an.comparisons {
            let _ = writeln!(
                s,
                "  {:<58} {:<6} n = {:>4}  χ²/n = {:>9.3}  rms rel. dev. = {:.3}",
                c.name, c.coefficients, c.n_points, c.chi2_per_point, c.rms_rel_dev
            );
        }
        s.push('\n');
    }
    if !an.skipped.is_empty() {
        let _ = writeln!(s, "skipped:");
        for k in &an.skipped {
            let _ = writeln!(s, "  {}: skipped: {}", k.name, k.why);
        }
        s.push('\n');
    }
    if !an.warnings.is_empty() {
        let _ = writeln!(s, "warnings ({}):", an.warnings.len());
        for w in an.warnings.iter().take(20) {
            let _ = writeln!(s, "  {w}");
        }
        if an.warnings.len() > 20 {
            let _ = writeln!(s, "  … {} more", an.warnings.len() - 20);
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit_store_roundtrip_saves_every_fit_with_its_rows() {
        let dir = tempfile::tempdir().unwrap();
        let db = dir.path().join("s.db");
        tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap().block_on(async {
            crate::store::Store::open(&db).await.unwrap().close().await;
        });
        let rows = synthetic::rows(&synthetic::SynthSpec::paper_default());
        let an = analyse(&rows, &FitOptions::default(), None);
        let ids = store_io::save(&db, &an).unwrap();
        assert_eq!(ids.len(), an.all_fits().len());
        assert!(ids.windows(2).all(|w| w[1] > w[0]));
        assert!(store_io::load(&db, None).unwrap().is_empty());
        let j: serde_json::Value = serde_json::from_str(&store_io::fit_json(&an, an.all_fits()[0]).unwrap()).unwrap();
        assert_eq!(j["provenance"]["git_revision"], crate::GIT_REVISION);
        assert!(!j["fit"]["row_keys"].as_array().unwrap().is_empty());
    }

    #[test]
    fn fit_table_shows_ours_beside_the_paper() {
        let rows = synthetic::rows(&synthetic::SynthSpec::paper_default());
        let t = render_table(&analyse(&rows, &FitOptions::default(), None));
        assert!(t.contains("paper  0.6301") && t.contains("mu_star") && t.contains("eq14_contact"), "{t}");
        let t = render_table(&analyse(&[], &FitOptions::default(), None));
        assert!(t.contains("skipped: no rows at all"), "{t}");
    }
}

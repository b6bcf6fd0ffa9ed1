//! `sweep fit`: the command-line glue. It reads the rows (a store or a `--rows` file), runs
//! [`analyse`], prints the tables or JSON, stores the fits on `--save` and writes the
//! report through [`crate::report`].
//!
//! The analysis modules (`crate::fit`) do not import `crate::report`: the report depends on
//! them, not the reverse, and this glue calls both.
//!
//! Exit status: 0 when at least one fit was made; 1, with a message saying why and nothing
//! written (no table, no report, no stored fit), when no point has run yet or no usable
//! steady row exists; 1 after the tables and the report when rows exist but no fit could be
//! made (the reasons are the `skipped` list, printed once).

use crate::fit::{analyse, read_rows_file, render_table, Analysis, FitOptions};
use crate::store::ResultRow;
use anyhow::{Context, Result};
use std::path::{Path, PathBuf};

/// Arguments of `sweep fit`.
#[derive(clap::Args, Debug)]
#[command(after_help = "Exit codes: 0 at least one fit made; 1 no point has run yet, no usable steady row, \
no fit could be made, or bad input. `fit` only reads the store unless --save is given.")]
pub struct FitArgs {
    /// The results store: this SQLite file or `postgres://` URL, else `$SWEEP_DB`, else
    /// `<campaign>.db` beside CAMPAIGN_FILE (the rule of every subcommand).
    #[arg(long, value_name = "FILE|URL", conflicts_with = "rows")]
    pub db: Option<PathBuf>,
    /// Read the rows from a file instead of a store: the CSV of `sweep export --format csv`
    /// (*.csv), or JSON (an array of rows or `sweep export --format json`).
    #[arg(long, value_name = "FILE")]
    pub rows: Option<PathBuf>,
    /// Only the rows of this campaign (default: every campaign of the source, fitted together;
    /// `fit` lists them).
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
    /// Largest I_v of Eq. 15's exponent fit (paper: Fig. 7b, I_v ≤ 0.1; beyond it φ leaves
    /// the power law). The fitted curve is drawn solid over this range, dashed beyond.
    #[arg(long, default_value_t = 0.1, value_name = "IV")]
    pub eq15_iv_max: f64,
    /// Smallest μ_m counted as frictional for the contact part of Eq. 14 (paper §III E).
    #[arg(long, default_value_t = 0.36, value_name = "MU_M")]
    pub frictional_min: f64,
    /// Relative floor on every point's standard error (rows with sem = 0 get this relative error).
    #[arg(long, default_value_t = 0.01, value_name = "REL")]
    pub sem_floor: f64,
    /// Store the fits in the store's `fits` table (with the rows each used and the code
    /// version). Without it `fit` writes nothing to the store.
    #[arg(long, conflicts_with = "rows")]
    pub save: bool,
}

/// Entry point of `sweep fit` (exit status: see the module documentation); the store is found
/// by the rule of every subcommand ([`super::store_location`]) from `--db`, `$SWEEP_DB` or
/// `campaign_file`.
pub fn main(a: FitArgs, campaign_file: Option<&Path>) -> Result<u8> {
    if !(a.iv_max.is_finite() && a.iv_max > 0.0) {
        anyhow::bail!("--iv-max must be a finite number > 0 (got {})", a.iv_max);
    }
    if !(a.eq15_iv_max.is_finite() && a.eq15_iv_max > 0.0) {
        anyhow::bail!("--eq15-iv-max must be a finite number > 0 (got {})", a.eq15_iv_max);
    }
    if !(a.frictional_min.is_finite() && a.frictional_min >= 0.0) {
        anyhow::bail!("--frictional-min must be a finite number >= 0 (got {})", a.frictional_min);
    }
    if !(a.sem_floor.is_finite() && (0.0..1.0).contains(&a.sem_floor)) {
        anyhow::bail!("--sem-floor must be in [0, 1) (got {})", a.sem_floor);
    }
    let opts = FitOptions {
        iv_max: a.iv_max,
        frictional_min: a.frictional_min,
        sem_floor: a.sem_floor,
        eq15_iv_max: a.eq15_iv_max,
    };
    let (rows, source, db) = match &a.rows {
        Some(f) => (read_rows_file(f, a.campaign.as_deref())?, f.display().to_string(), None),
        None => {
            let db = super::store_location(a.db.as_deref(), campaign_file)?;
            let (rows, states) = store_io::load(&db, a.campaign.as_deref())
                .with_context(|| format!("reading the results of {}", db.display()))?;
            report_unrun(&states, rows.len(), &db.display());
            (rows, db.display(), Some((db, states)))
        }
    };
    let an = analyse(&rows, &opts, a.campaign.as_deref());
    if an.data.is_empty() {
        // Nothing to fit or draw: one message, nothing written.
        let why = an.skipped.first().map(|s| s.why.clone()).unwrap_or_default();
        let states = db.as_ref().map(|(_, s)| unrun_summary(s)).filter(|s| !s.is_empty());
        match (rows.is_empty(), states) {
            (true, Some(st)) => {
                anyhow::bail!("no fit could be made: no point has run yet in {source} ({st}); run `sweep launch` first")
            }
            (_, Some(st)) => anyhow::bail!("no fit could be made from {source}: {why} ({st})"),
            (_, None) => anyhow::bail!("no fit could be made from {source}: {why}"),
        }
    }
    // In table mode the header says it; with --json, stderr does.
    if a.json && an.provenance.campaigns.len() > 1 {
        let list: Vec<String> = an.provenance.campaigns.iter().map(|(c, n)| format!("{c} ({n} rows)")).collect();
        crate::errln!(
            "note: fitting {} campaigns together: {} (give --campaign NAME to fit one)",
            list.len(),
            list.join(", ")
        );
    }
    if a.json {
        crate::outln!("{}", serde_json::to_string_pretty(&an)?)?;
    } else {
        crate::out!("{}", render_table(&an))?;
    }
    let n_fits = an.all_fits().len();
    if let (Some((db, _)), true) = (&db, a.save) {
        if n_fits > 0 {
            let ids = store_io::save(db, &an).with_context(|| format!("storing the fits in {}", db.display()))?;
            crate::errln!("stored {} fit(s) in {} (ids {:?})", ids.len(), db.display(), ids);
        }
    }
    if let Some(dir) = &a.report {
        let files = crate::report::write_report(dir, &an)
            .with_context(|| format!("writing the report into {}", dir.display()))?;
        // Each point's own figures, linked from the report's table of points.
        let points = dir.join("points");
        let mut drawn = 0;
        for r in rows.iter().filter(|r| r.result.series.is_some() && r.result.outcome == sim_core::Outcome::Steady) {
            drawn += crate::show::figures(r, crate::show::fluid_twin(&rows, r), &points)?.png.len();
        }
        crate::errln!(
            "report: {} ({} files, {drawn} point figures in {})",
            dir.join("report.html").display(),
            files.len(),
            points.display()
        );
    }
    if n_fits == 0 {
        anyhow::bail!(
            "no fit could be made from {source}: the reasons are listed under `{}` above",
            if a.json { "\"skipped\"" } else { "skipped:" }
        );
    }
    Ok(0)
}

/// Point states of one campaign: (campaign, state → count).
type States = Vec<(String, std::collections::BTreeMap<String, i64>)>;

/// "campaign a: 3 pending, 1 running; …" for the campaigns with points not yet done.
fn unrun_summary(states: &States) -> String {
    states
        .iter()
        .filter_map(|(c, st)| {
            let parts: Vec<String> =
                st.iter().filter(|(k, n)| k.as_str() != "done" && **n > 0).map(|(k, n)| format!("{n} {k}")).collect();
            (!parts.is_empty()).then(|| format!("campaign {c}: {}", parts.join(", ")))
        })
        .collect::<Vec<_>>()
        .join("; ")
}

/// When some points have results and others have not run, says how many are left.
fn report_unrun(states: &States, n_rows: usize, source: &str) {
    let s = unrun_summary(states);
    if n_rows > 0 && !s.is_empty() {
        crate::errln!("note: {source}: not every point has run ({s}); fitting the {n_rows} stored results");
    }
}

/// The store calls (kept here so that wiring a new store API is one edit).
mod store_io {
    use super::{Analysis, ResultRow, States};
    use crate::store::DbLocation;
    use anyhow::{Context, Result};

    fn runtime() -> Result<tokio::runtime::Runtime> {
        tokio::runtime::Builder::new_current_thread().enable_all().build().context("starting the async runtime")
    }

    /// Rows of `campaign` (all when None) and the point states of each campaign. Read only.
    pub fn load(db: &DbLocation, campaign: Option<&str>) -> Result<(Vec<ResultRow>, States)> {
        runtime()?.block_on(async {
            let store = crate::store::Store::open_read_only(db.clone()).await?;
            let states = store.summaries(campaign).await?.into_iter().map(|s| (s.name, s.states)).collect();
            let rows = store.results(campaign).await?;
            store.close().await;
            Ok((rows, states))
        })
    }

    /// Stores every fit with its rows and the code version; returns the ids.
    pub fn save(db: &DbLocation, an: &Analysis) -> Result<Vec<i64>> {
        runtime()?.block_on(async {
            let store = crate::store::Store::open_existing(db.clone()).await?;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::synthetic;
    use crate::store::DbLocation;

    #[test]
    fn fit_store_roundtrip_saves_every_fit_with_its_rows() {
        let dir = tempfile::tempdir().unwrap();
        let db = DbLocation::Sqlite(dir.path().join("s.db"));
        tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap().block_on(async {
            crate::store::Store::open(db.clone()).await.unwrap().close().await;
        });
        let rows = synthetic::rows(&synthetic::SynthSpec::paper_default());
        let an = analyse(&rows, &FitOptions::default(), None);
        let ids = store_io::save(&db, &an).unwrap();
        assert_eq!(ids.len(), an.all_fits().len());
        assert!(ids.windows(2).all(|w| w[1] > w[0]));
        assert!(store_io::load(&db, None).unwrap().0.is_empty());
        let j: serde_json::Value = serde_json::from_str(&store_io::fit_json(&an, an.all_fits()[0]).unwrap()).unwrap();
        assert_eq!(j["provenance"]["git_revision"], crate::GIT_REVISION);
        assert!(!j["fit"]["row_keys"].as_array().unwrap().is_empty());
    }

    #[test]
    fn fit_unrun_summary_lists_what_is_not_done() {
        let mut a = std::collections::BTreeMap::new();
        a.insert("done".to_string(), 3);
        a.insert("pending".to_string(), 5);
        a.insert("running".to_string(), 0);
        let mut b = std::collections::BTreeMap::new();
        b.insert("done".to_string(), 2);
        let s: States = vec![("a".into(), a), ("b".into(), b)];
        assert_eq!(unrun_summary(&s), "campaign a: 5 pending");
    }
}

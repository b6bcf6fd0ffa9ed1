//! `sweep fit` on real stores built through the library: it only reads unless `--save`,
//! finds the store by the rule of every subcommand (`--db`, else `$SWEEP_DB`, else the campaign file's), says which
//! campaigns it mixes, and on a store whose points have not run says so once and writes nothing.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use sweep::fit::synthetic::{rows, SynthSpec};
use sweep::store::ops::{CampaignSpec, NewResult, PointSpec};
use sweep::store::{ResultRow, Store};

fn rt() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap()
}

/// Puts the rows in the store as campaign `name`, with results for the first `done` of them
/// (the others stay pending).
fn add_campaign(db: &Path, name: &str, rows: &[ResultRow], done: usize) {
    rt().block_on(async {
        let store = Store::open(db).await.unwrap();
        let points = rows
            .iter()
            .map(|r| PointSpec {
                key: r.point_key.clone(),
                replica: r.replica,
                block: "main".into(),
                coords: serde_json::json!({"iv": r.params.iv, "mu_m": r.params.mu_m}).to_string(),
                params: serde_json::to_value(&r.params).unwrap().to_string(),
                invalid: None,
                warm_from: None,
            })
            .collect();
        let spec = CampaignSpec {
            name: name.into(),
            path: format!("{name}.toml"),
            version: 1,
            axes: vec!["iv".into(), "mu_m".into()],
            max_attempts: 3,
            workers: 1,
            points,
        };
        let rep = store.sync_campaign(&spec).await.unwrap();
        assert_eq!(rep.added, rows.len());
        let queue = store.runnable(rep.campaign_id).await.unwrap();
        for r in rows.iter().take(done) {
            let q = queue.iter().find(|q| q.key == r.point_key).unwrap();
            let att = store.start_attempt(q.id, Some(1), "test", false).await.unwrap();
            let nr = NewResult {
                point_id: q.id,
                attempt_id: att,
                attempt_seconds: 1.0,
                params: &r.params,
                result: &r.result,
                stages: &[],
            };
            assert!(store.finish_with_result(&nr).await.unwrap());
        }
        store.close().await;
    });
}

fn fits_rows(db: &Path) -> i64 {
    rt().block_on(async {
        let url = format!("sqlite://{}?mode=ro", db.display());
        let pool = sqlx::sqlite::SqlitePoolOptions::new().max_connections(1).connect(&url).await.unwrap();
        let n: i64 = sqlx::query_scalar("SELECT COUNT(*) FROM fits").fetch_one(&pool).await.unwrap();
        pool.close().await;
        n
    })
}

fn fit(args: &[&str], db_env: Option<&Path>, cwd: &Path) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_sweep"));
    c.arg("fit").args(args).current_dir(cwd).env_remove("SWEEP_DB");
    if let Some(db) = db_env {
        c.env("SWEEP_DB", db);
    }
    c.output().unwrap()
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn store_with(name: &str, done: usize) -> (tempfile::TempDir, PathBuf, usize) {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("s.db");
    let r = rows(&SynthSpec::paper_default());
    add_campaign(&db, name, &r, done.min(r.len()));
    let n = r.len();
    (dir, db, n)
}

#[test]
fn fit_reads_without_writing_and_stores_only_on_save() {
    let (dir, db, _) = store_with("a", usize::MAX);
    let db_s = db.to_str().unwrap();
    assert_eq!(fits_rows(&db), 0);
    let out = fit(&["--db", db_s, "--json"], None, dir.path());
    assert!(out.status.success(), "{}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["fits"].as_array().unwrap().len(), 5);
    let out = fit(&["--db", db_s], None, dir.path());
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert_eq!(fits_rows(&db), 0, "a read (--json, tables) wrote fits");
    let out = fit(&["--db", db_s, "--save"], None, dir.path());
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(text(&out.stderr).contains("stored"), "{}", text(&out.stderr));
    // Every fit once: the global fits and the two φ_m fits of each μ_m group.
    let an = sweep::fit::analyse(&rows(&SynthSpec::paper_default()), &Default::default(), None);
    assert_eq!(an.fits.len(), 5);
    assert_eq!(fits_rows(&db), an.all_fits().len() as i64);
    assert!(an.all_fits().len() > an.fits.len());
    // --save makes no sense without a store.
    let out = fit(&["--rows", "x.json", "--save"], None, dir.path());
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
}

#[test]
fn fit_finds_the_store_through_sweep_db() {
    let (dir, db, _) = store_with("a", usize::MAX);
    let elsewhere = tempfile::tempdir().unwrap();
    let out = fit(&["--json"], Some(&db), elsewhere.path());
    assert!(out.status.success(), "{}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["provenance"]["n_rows"], 24);
    // Without --db, SWEEP_DB or a campaign file: the rule of every subcommand says what to give.
    let out = fit(&["--json"], None, elsewhere.path());
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("no store given"), "{}", text(&out.stderr));
    // --db wins over SWEEP_DB.
    let out = fit(&["--db", "nowhere.db"], Some(&db), dir.path());
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("nowhere.db"), "{}", text(&out.stderr));
}

#[test]
fn fit_on_pending_points_says_none_has_run_and_writes_nothing() {
    let (dir, db, n) = store_with("pend", 0);
    let report = dir.path().join("rep");
    let out = fit(&["--db", db.to_str().unwrap(), "--report", report.to_str().unwrap()], None, dir.path());
    assert_eq!(out.status.code(), Some(1));
    let err = text(&out.stderr);
    assert!(err.contains("no point has run yet") && err.contains(&format!("{n} pending")), "{err}");
    assert!(err.contains("campaign pend"), "{err}");
    assert_eq!(err.matches("no rows at all").count(), 0, "{err}");
    assert_eq!(err.lines().count(), 1, "one message: {err}");
    assert!(out.stdout.is_empty(), "{}", text(&out.stdout));
    assert!(!report.exists(), "an empty report was written");
    assert_eq!(fits_rows(&db), 0);
}

#[test]
fn fit_with_some_points_pending_says_how_many() {
    let (dir, db, n) = store_with("half", 12);
    let out = fit(&["--db", db.to_str().unwrap(), "--json"], None, dir.path());
    let err = text(&out.stderr);
    assert!(err.contains(&format!("{} pending", n - 12)) && err.contains("fitting the 12 stored results"), "{err}");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["provenance"]["n_rows"], 12);
}

#[test]
fn fit_says_which_campaigns_it_mixes() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("s.db");
    let r = rows(&SynthSpec::paper_default());
    add_campaign(&db, "first", &r[..12], 12);
    add_campaign(&db, "second", &r[12..], 12);
    // Tables: the header says it, once.
    let out = fit(&["--db", db.to_str().unwrap()], None, dir.path());
    assert!(out.status.success(), "{}", text(&out.stderr));
    let both = text(&out.stdout) + &text(&out.stderr);
    assert_eq!(both.matches("together").count(), 1, "{both}");
    assert!(text(&out.stdout).contains("campaigns fitted together: first (12 rows), second (12 rows)"));
    // JSON: stdout is the document, stderr says it.
    let out = fit(&["--db", db.to_str().unwrap(), "--json"], None, dir.path());
    let err = text(&out.stderr);
    assert!(err.contains("fitting 2 campaigns together: first (12 rows), second (12 rows)"), "{err}");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["provenance"]["campaigns"], serde_json::json!([["first", 12], ["second", 12]]));
    let out = fit(&["--db", db.to_str().unwrap(), "--campaign", "first", "--json"], None, dir.path());
    assert!(!text(&out.stderr).contains("together"), "{}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["provenance"]["campaigns"], serde_json::json!([["first", 12]]));
}

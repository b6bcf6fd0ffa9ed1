//! Scale check of the store: builds a store of 100 000 points (some done, some
//! running, some failed) through the library and times `sweep status` on it.
//! Ignored by default (≈ 30 s to build the store):
//! `cargo test --test store_scale -- --ignored --nocapture`

use std::process::Command;
use std::time::Instant;
use sweep::store::ops::{AttemptEnd, CampaignSpec, NewResult, PointSpec};
use sweep::store::Store;

const POINTS: usize = 100_000;
const DONE: usize = 5_000;

#[test]
#[ignore = "builds a 100k-point store (minutes): cargo test --release --test store_scale -- --ignored --nocapture"]
fn status_of_a_store_with_100k_points_is_fast() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("big.db");
    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().unwrap();
    rt.block_on(async {
        let store = Store::open(&db).await.unwrap();
        let base = sim_core::Params { n: 50, lx: 8.0, lz: 8.0, ..Default::default() };
        let mut points = Vec::with_capacity(POINTS);
        for i in 0..POINTS {
            let iv = 10f64.powf(-4.0 + (i % 20) as f64 * 0.25);
            let mu_m = ((i / 20) % 10) as f64 * 0.1;
            let p = sim_core::Params { iv: Some(iv), mu_m, seed: i as u64, ..base.clone() };
            points.push(PointSpec {
                key: format!("{i:064x}"),
                replica: (i / 200) as u32,
                block: "main".into(),
                coords: serde_json::json!({"iv": iv, "mu_m": mu_m}).to_string(),
                params: serde_json::to_value(&p).unwrap().to_string(),
                invalid: None,
                warm_from: None,
            });
        }
        let spec = CampaignSpec {
            name: "big".into(),
            path: "big.toml".into(),
            version: 1,
            axes: vec!["iv".into(), "mu_m".into()],
            max_attempts: 3,
            workers: 2,
            points,
        };
        let t = Instant::now();
        let r = store.sync_campaign(&spec).await.unwrap();
        eprintln!("sync of {POINTS} new points: {:.2} s", t.elapsed().as_secs_f64());
        let t = Instant::now();
        let r2 = store.sync_campaign(&spec).await.unwrap();
        assert_eq!(r2.added, 0);
        eprintln!("re-sync of {POINTS} known points: {:.2} s", t.elapsed().as_secs_f64());
        let queue = store.runnable(r.campaign_id).await.unwrap();
        let t = Instant::now();
        let mut observables = std::collections::BTreeMap::new();
        observables.insert("mu".to_string(), sim_core::Estimate { mean: 0.4, sem: 0.01 });
        for (i, q) in queue.iter().take(DONE + 100 + 50).enumerate() {
            let params: sim_core::Params = serde_json::from_str(&q.params).unwrap();
            let att = store.start_attempt(q.id, Some(1000 + i as u32), "host", false).await.unwrap();
            if i < DONE {
                let result = sim_core::RunResult {
                    model_version: sim_core::MODEL_VERSION.into(),
                    outcome: if i % 7 == 0 { sim_core::Outcome::NotSteady } else { sim_core::Outcome::Steady },
                    reason: "synthetic".into(),
                    strain: 30.0,
                    transient_strain: Some(3.0),
                    steps: 1000,
                    dt: 1e-3,
                    samples: 100,
                    observables: observables.clone(),
                    series: None,
                    profiles: None,
                    finder: None,
                };
                let nr = NewResult {
                    point_id: q.id,
                    attempt_id: att,
                    attempt_seconds: 60.0,
                    params: &params,
                    result: &result,
                    stages: &[],
                };
                store.finish_with_result(&nr).await.unwrap();
            } else if i < DONE + 100 {
                let end = AttemptEnd {
                    class: "killed".into(),
                    detail: "killed by SIGKILL".into(),
                    stderr_tail: "line 1\nline 2".into(),
                    seconds: 1.0,
                    next_state: "failed",
                    counts_as_failure: true,
                    last_error: Some("killed by SIGKILL; attempt 3/3".into()),
                };
                store.end_attempt(q.id, att, &end).await.unwrap();
            }
        }
        eprintln!("{DONE} results + 150 attempts, one transaction each: {:.2} s", t.elapsed().as_secs_f64());
        store.close().await;
    });
    for args in [&["status"][..], &["status", "--json"][..]] {
        let t = Instant::now();
        let out = Command::new(env!("CARGO_BIN_EXE_sweep")).args(args).arg("--db").arg(&db).output().unwrap();
        let dt = t.elapsed().as_secs_f64();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let text = String::from_utf8_lossy(&out.stdout);
        if args.len() == 1 {
            eprintln!("{}", text.lines().take(30).collect::<Vec<_>>().join("\n"));
        }
        eprintln!("`sweep {}` on {POINTS} points: {dt:.3} s", args.join(" "));
        assert!(dt < 2.0, "status must stay fast");
    }
}

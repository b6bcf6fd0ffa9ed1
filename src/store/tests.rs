//! Unit tests of the store against a real SQLite file in a temporary directory.
use super::ops::*;
use super::*;

fn spec(keys: &[&str]) -> CampaignSpec {
    let params = sim_core::Params { iv: Some(0.01), n: 50, lx: 8.0, lz: 8.0, ..Default::default() };
    let params = serde_json::to_string(&serde_json::to_value(&params).unwrap()).unwrap();
    CampaignSpec {
        name: "c".into(),
        path: "c.toml".into(),
        version: 1,
        axes: vec!["iv".into()],
        max_attempts: 2,
        workers: 1,
        points: keys
            .iter()
            .enumerate()
            .map(|(i, k)| PointSpec {
                key: k.to_string(),
                replica: 0,
                block: "main".into(),
                coords: format!("{{\"iv\":{}}}", 0.01 * (i + 1) as f64),
                params: params.clone(),
                invalid: None,
                warm_from: None,
            })
            .collect(),
    }
}

fn result() -> sim_core::RunResult {
    let mut observables = std::collections::BTreeMap::new();
    observables.insert("mu".to_string(), sim_core::Estimate { mean: 0.1 + 1e-17, sem: 0.003 });
    observables.insert("iv".to_string(), sim_core::Estimate { mean: 0.0123456789012345, sem: 1e-4 });
    sim_core::RunResult {
        model_version: sim_core::MODEL_VERSION.into(),
        outcome: sim_core::Outcome::Steady,
        reason: "ok".into(),
        strain: 1.0 / 3.0,
        transient_strain: Some(0.1),
        steps: 123,
        dt: 1e-3,
        samples: 10,
        observables,
        series: None,
        profiles: None,
        finder: None,
    }
}

fn rt() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap()
}

#[test]
fn store_sync_adds_only_new_points_and_keeps_removed_ones() {
    rt().block_on(async {
        let dir = tempfile::tempdir().unwrap();
        let store = Store::open(&dir.path().join("s.db")).await.unwrap();
        let r = store.sync_campaign(&spec(&["a", "b"])).await.unwrap();
        assert_eq!((r.added, r.known, r.not_in_file), (2, 0, 0));
        let r = store.sync_campaign(&spec(&["b", "c"])).await.unwrap();
        assert_eq!((r.added, r.known, r.not_in_file), (1, 1, 1));
        let run: Vec<String> = store.runnable(r.campaign_id).await.unwrap().into_iter().map(|p| p.key).collect();
        assert_eq!(run, ["b", "c"]);
        let states = store.point_states("c").await.unwrap();
        assert_eq!(states.len(), 3, "removed points stay in the store");
    });
}

#[test]
fn store_result_roundtrip_is_exact_and_never_duplicated() {
    rt().block_on(async {
        let dir = tempfile::tempdir().unwrap();
        let store = Store::open(&dir.path().join("s.db")).await.unwrap();
        let r = store.sync_campaign(&spec(&["a"])).await.unwrap();
        let p = store.runnable(r.campaign_id).await.unwrap().remove(0);
        let params: sim_core::Params = serde_json::from_str(&p.params).unwrap();
        let res = result();
        for _ in 0..2 {
            let att = store.start_attempt(p.id, Some(1), "h", false).await.unwrap();
            let nr = NewResult {
                point_id: p.id,
                attempt_id: att,
                attempt_seconds: 1.5,
                params: &params,
                result: &res,
                stages: &[],
            };
            store.finish_with_result(&nr).await.unwrap();
        }
        let rows = store.results(Some("c")).await.unwrap();
        assert_eq!(rows.len(), 1, "UNIQUE on the point keeps one result");
        assert_eq!(rows[0].result, res, "observables round-trip bit for bit");
        assert_eq!(rows[0].params, params);
        assert_eq!(rows[0].git_revision, crate::GIT_REVISION);
        assert!(store.runnable(r.campaign_id).await.unwrap().is_empty());
        let s = store.summaries(None).await.unwrap();
        assert_eq!(s[0].states.get("done"), Some(&1));
        assert_eq!(s[0].outcomes.get("steady"), Some(&1));
    });
}

#[test]
fn store_recover_stale_closes_open_attempts() {
    rt().block_on(async {
        let dir = tempfile::tempdir().unwrap();
        let store = Store::open(&dir.path().join("s.db")).await.unwrap();
        let r = store.sync_campaign(&spec(&["a", "b"])).await.unwrap();
        let p = store.runnable(r.campaign_id).await.unwrap().remove(0);
        store.start_attempt(p.id, Some(42), "h", false).await.unwrap();
        assert_eq!(store.recover_stale().await.unwrap(), ["a"]);
        let classes = store.attempt_classes(r.campaign_id).await.unwrap();
        assert_eq!(classes.get("stale"), Some(&1));
        assert_eq!(store.runnable(r.campaign_id).await.unwrap().len(), 2);
    });
}

#[test]
fn store_failures_count_and_fail_the_point() {
    rt().block_on(async {
        let dir = tempfile::tempdir().unwrap();
        let store = Store::open(&dir.path().join("s.db")).await.unwrap();
        let r = store.sync_campaign(&spec(&["a"])).await.unwrap();
        let p = store.runnable(r.campaign_id).await.unwrap().remove(0);
        let att = store.start_attempt(p.id, None, "h", false).await.unwrap();
        let end = AttemptEnd {
            class: "panic".into(),
            detail: "exit code 101".into(),
            stderr_tail: "boom".into(),
            seconds: 0.1,
            next_state: "failed",
            counts_as_failure: true,
            last_error: Some("panic: boom".into()),
        };
        assert_eq!(store.end_attempt(p.id, att, &end).await.unwrap(), 1);
        let f = store.failed(r.campaign_id, 10).await.unwrap();
        assert_eq!(f[0].last_error.as_deref(), Some("panic: boom"));
        assert_eq!(store.reset_failed(r.campaign_id).await.unwrap(), 1);
    });
}

#[test]
fn store_save_fit_assigns_increasing_ids() {
    rt().block_on(async {
        let dir = tempfile::tempdir().unwrap();
        let store = Store::open(&dir.path().join("s.db")).await.unwrap();
        let a = store.save_fit(Some("c"), "mu_iv", "{\"x\":1}", &["k1".into()]).await.unwrap();
        let b = store.save_fit(None, "phi_iv", "{}", &[]).await.unwrap();
        assert_eq!((a, b), (1, 2));
    });
}

#[test]
fn store_open_existing_refuses_missing_file() {
    rt().block_on(async {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("none.db");
        assert!(matches!(Store::open_existing(&p).await, Err(StoreError::NotFound(_))));
        assert!(!p.exists());
    });
}

#[test]
fn store_timestamps_are_rfc3339() {
    assert_eq!(rfc3339(0, 0), "1970-01-01T00:00:00.000Z");
    assert_eq!(rfc3339(1_797_195_060, 5), "2026-12-13T20:51:00.005Z");
}

#[test]
fn store_from_a_newer_binary_is_refused_with_a_clear_error_and_left_alone() {
    rt().block_on(async {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("s.db");
        let store = Store::open(&path).await.unwrap();
        // What a newer binary would have recorded: a migration this one lacks.
        sqlx::query(
            "INSERT INTO _sqlx_migrations (version, description, installed_on, success, checksum, execution_time) \
             VALUES (29991231000000, 'future', '2999-12-31', 1, x'00', 0)",
        )
        .execute(store.pool())
        .await
        .unwrap();
        store.close().await;
        let e = Store::open_existing(&path).await.unwrap_err();
        assert!(matches!(e, StoreError::NewerSchema { version: 29991231000000, .. }), "{e}");
        assert!(e.to_string().contains("upgraded by a newer sweep"), "{e}");
    });
}

#[test]
fn placeholders_are_rewritten_for_postgres_outside_literals() {
    assert_eq!(
        super::to_dollar_placeholders("SELECT ? , '?' , ?1, ?12 FROM t WHERE a = ?"),
        "SELECT $1 , '?' , $1, $12 FROM t WHERE a = $2"
    );
    assert_eq!(
        redact_url("postgres://u:pw@h:5/db?sslmode=require&password=x"),
        "postgres://u:***@h:5/db?sslmode=require&password=***"
    );
    assert_eq!(redact_url("postgres://u@h/db"), "postgres://u@h/db");
    assert_eq!(
        format!("{:?}", DbLocation::Postgres("postgres://u:pw@h/db".into())),
        "DbLocation(postgres://u:***@h/db)"
    );
}

#[test]
fn store_runs_points_in_the_order_of_the_current_file() {
    rt().block_on(async {
        let dir = tempfile::tempdir().unwrap();
        let store = Store::open(&dir.path().join("s.db")).await.unwrap();
        store.sync_campaign(&spec(&["a", "b"])).await.unwrap();
        // The edited file puts a new point first and swaps the old ones.
        let r = store.sync_campaign(&spec(&["c", "b", "a"])).await.unwrap();
        let order: Vec<String> = store.runnable(r.campaign_id).await.unwrap().into_iter().map(|p| p.key).collect();
        assert_eq!(order, ["c", "b", "a"]);
        let (first, _) = store.claim(r.campaign_id, "h").await.unwrap().unwrap();
        assert_eq!(first.key, "c");
    });
}

/// A warm point is not claimed while its predecessor runs; once the
/// predecessor is done it is, and the provenance recorded at its start goes
/// into the result row and the result JSON. Toggling `warm_start` in the file
/// (a new plan at sync) frees a waiting point.
#[test]
fn a_warm_point_waits_for_its_predecessor_and_its_result_records_it() {
    rt().block_on(async {
        let dir = tempfile::tempdir().unwrap();
        let store = Store::open(&dir.path().join("s.db")).await.unwrap();
        let mut sp = spec(&["a", "b", "c"]);
        sp.points[0].warm_from = Some("b".into());
        sp.points[2].warm_from = Some("gone".into());
        let id = store.sync_campaign(&sp).await.unwrap().campaign_id;
        // `a` waits for `b`; `c`'s predecessor is not in the store: it runs (cold).
        let (b, att_b) = store.claim(id, "h").await.unwrap().unwrap();
        assert_eq!(b.key, "b");
        let (c, _) = store.claim(id, "h").await.unwrap().unwrap();
        assert_eq!((c.key.as_str(), c.warm_from.as_deref()), ("c", Some("gone")));
        assert!(store.claim(id, "h").await.unwrap().is_none(), "`a` waits while `b` runs");
        assert_eq!(store.count_waiting(id).await.unwrap(), 1);
        let pred = store.predecessor(id, "b").await.unwrap().unwrap();
        assert_eq!((pred.state.as_str(), pred.outcome), ("running", None));
        let params: sim_core::Params = serde_json::from_str(&b.params).unwrap();
        let res = result();
        let nr = NewResult {
            point_id: b.id,
            attempt_id: att_b,
            attempt_seconds: 1.0,
            params: &params,
            result: &res,
            stages: &[],
        };
        store.finish_with_result(&nr).await.unwrap();
        assert_eq!(store.count_waiting(id).await.unwrap(), 0);
        let pred = store.predecessor(id, "b").await.unwrap().unwrap();
        assert_eq!((pred.state.as_str(), pred.outcome.as_deref()), ("done", Some("steady")));
        let (a, att_a) = store.claim(id, "h").await.unwrap().unwrap();
        assert_eq!((a.key.as_str(), a.warm_from.as_deref()), ("a", Some("b")));
        store.set_warm_provenance(a.id, Some("b"), None).await.unwrap();
        let nr = NewResult {
            point_id: a.id,
            attempt_id: att_a,
            attempt_seconds: 1.0,
            params: &params,
            result: &res,
            stages: &[],
        };
        store.finish_with_result(&nr).await.unwrap();
        let rows = store.results(Some("c")).await.unwrap();
        let warm: Vec<(&str, Option<&str>)> =
            rows.iter().map(|r| (r.point_key.as_str(), r.warm_from.as_deref())).collect();
        assert_eq!(warm, [("b", None), ("a", Some("b"))]);
        let json: String = sqlx::query_scalar("SELECT result_json FROM results WHERE point_key = 'a'")
            .fetch_one(store.pool())
            .await
            .unwrap();
        let v: serde_json::Value = serde_json::from_str(&json).unwrap();
        assert_eq!(v["warm_start"], serde_json::json!({ "from": "b", "note": null }));
        store.set_warm_provenance(c.id, None, Some("cold start: predecessor gone is not in the store")).await.unwrap();
        let s = &store.summaries(Some("c")).await.unwrap()[0];
        assert_eq!((s.warm.planned, s.warm.warm, s.warm.ran_cold), (2, 1, 1));

        // A new plan at sync: `x` waited for `y`; without warm_start it is free.
        let mut sp = spec(&["x", "y"]);
        sp.name = "d".into();
        sp.points[0].warm_from = Some("y".into());
        let id = store.sync_campaign(&sp).await.unwrap().campaign_id;
        let (y, _) = store.claim(id, "h").await.unwrap().unwrap();
        assert_eq!(y.key, "y");
        assert!(store.claim(id, "h").await.unwrap().is_none());
        sp.points[0].warm_from = None;
        store.sync_campaign(&sp).await.unwrap();
        assert_eq!(store.claim(id, "h").await.unwrap().unwrap().0.key, "x");
    });
}

/// Several processes opening one fresh SQLite file at once (`sweep status`
/// beside the `launch` that creates the store) all get a migrated store: none
/// fails on a table or column the other created.
#[test]
fn concurrent_opens_of_a_fresh_file_all_migrate() {
    for round in 0..5 {
        let dir = tempfile::tempdir().unwrap();
        let db = dir.path().join("s.db");
        let gate = std::sync::Arc::new(std::sync::Barrier::new(6));
        let opens: Vec<_> = (0..6)
            .map(|_| {
                let (db, gate) = (db.clone(), gate.clone());
                std::thread::spawn(move || {
                    gate.wait();
                    rt().block_on(async { Store::open(&db).await.map(|_| ()).map_err(|e| e.to_string()) })
                })
            })
            .collect();
        for o in opens {
            o.join().unwrap().unwrap_or_else(|e| panic!("round {round}: {e}"));
        }
        let store = rt().block_on(Store::open(&db)).unwrap();
        assert!(rt().block_on(store.point_states("none")).unwrap().is_empty());
    }
}

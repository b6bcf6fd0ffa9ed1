//! Warm starts along I_v (`warm_start` in a campaign) through the real binary
//! on real SQLite files: chains run in order and store their provenance, a
//! predecessor that failed, ended not steady or left no final state makes its
//! successor run cold with the reason stored, and a warm campaign killed and
//! relaunched gives the results of an uninterrupted one, bit for bit.
//! Campaigns are tiny (Lees–Edwards, n = 50, E/(ηγ̇) = 1e4, loose stopping
//! rules) so that each launch takes seconds.

use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_sweep");
/// Slows a tiny run to tens of seconds without changing its result (see `pool::protocol`).
const SLOW: &str = "sleep_ms_per_chunk:20,chunk_steps:10";
const TIMEOUT: Duration = Duration::from_secs(300);

/// A campaign of `grid` (TOML lines of `[block.grid]` or `[block.zip]`) with `warm_start = warm`.
fn campaign(name: &str, warm: &str, factors: &str) -> String {
    format!(
        "version = 1\nname = \"{name}\"\nmax_attempts = 1\nwarm_start = {warm}\n\n[base]\nn = 50\n\
         boundary = \"lees_edwards\"\nmax_strain = 8\ne_over_eta_gd = 1e4\nstokes = 0.02\n\
         min_average_strain = 0.2\ntransient_window = 0.1\ntransient_tol = 0.5\ntarget_rel_err = 0.3\n\
         sample_strain = 0.01\n\n[[block]]\nname = \"main\"\n{factors}"
    )
}

const GRID: &str = "[block.grid]\niv = [1, 0.3, 0.1]\nmu_m = [0.0, 0.4]\n";

struct Env {
    dir: tempfile::TempDir,
}

impl Env {
    fn new() -> Env {
        Env { dir: tempfile::tempdir().expect("temp dir") }
    }
    fn db(&self) -> PathBuf {
        self.dir.path().join("c.db")
    }
    fn ckpt_dir(&self) -> PathBuf {
        self.dir.path().join("c.db.d/checkpoints")
    }
    fn write(&self, text: &str) -> PathBuf {
        let p = self.dir.path().join("c.toml");
        std::fs::write(&p, text).expect("write campaign");
        p
    }
    fn cmd(&self, args: &[&str]) -> Command {
        let mut c = Command::new(BIN);
        c.args(args).env_remove("SWEEP_DB");
        c
    }
    fn launch_cmd(&self, campaign: &Path, fault: Option<&str>) -> Command {
        let mut c = self.cmd(&["launch", "-j", "2", "--checkpoint-seconds", "0.2", "--summary-seconds", "0"]);
        c.arg(campaign).arg("--db").arg(self.db());
        if let Some(f) = fault {
            c.arg("--test-fault").arg(f);
        }
        c
    }
    fn launch(&self, campaign: &Path, fault: Option<&str>) -> String {
        ok(&self.launch_cmd(campaign, fault).output().expect("sweep launch"))
    }
    fn status(&self) -> Value {
        let out = self.cmd(&["status", "--json", "--db"]).arg(self.db()).output().expect("sweep status");
        assert!(out.status.success(), "status failed: {}", String::from_utf8_lossy(&out.stderr));
        serde_json::from_slice(&out.stdout).expect("status JSON")
    }
    /// `sweep status --json` while a launch may still be creating the store: `Null` until it answers.
    fn status_soon(&self) -> Value {
        match self.cmd(&["status", "--json", "--db"]).arg(self.db()).output() {
            Ok(out) if out.status.success() => serde_json::from_slice(&out.stdout).unwrap_or(Value::Null),
            _ => Value::Null,
        }
    }
    fn export(&self) -> Vec<Value> {
        let out = self.cmd(&["export", "--format", "json", "--db"]).arg(self.db()).output().expect("sweep export");
        let v: Value = serde_json::from_slice(&out.stdout).expect("export JSON");
        v["rows"].as_array().expect("rows").clone()
    }
}

fn ok(out: &Output) -> String {
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "sweep failed ({:?}):\n{err}", out.status);
    err
}

fn coord(row: &Value, k: &str) -> f64 {
    row["coords"][k].as_f64().unwrap_or(f64::NAN)
}

/// Rows by (I_v, μ_m) as text.
fn by_coords(rows: &[Value]) -> BTreeMap<String, Value> {
    rows.iter().map(|r| (format!("{} {}", coord(r, "iv"), coord(r, "mu_m")), r.clone())).collect()
}

fn key12(row: &Value) -> String {
    row["point_key"].as_str().expect("key")[..12].to_string()
}

/// The chains I_v = 1 → 0.3 → 0.1 of each μ_m (`from_higher_iv`; the default
/// direction is covered by the campaign's unit tests and the kill test) run in order (a point starts only
/// after its predecessor's result is stored: its `warm` line comes after the
/// predecessor's `done` line), every successor started from its predecessor's
/// final state (export column, status count), and the final states are kept;
/// `sweep snapshot` renders one by key prefix.
#[test]
fn a_warm_campaign_runs_its_chains_in_order_and_stores_the_provenance() {
    let env = Env::new();
    let c = env.write(&campaign("chain", "\"from_higher_iv\"", GRID));
    let log = env.launch(&c, None);
    let rows = by_coords(&env.export());
    assert_eq!(rows.len(), 6, "{log}");
    let line = |prefix: &str, key: &str| {
        log.lines()
            .position(|l| l.starts_with(prefix) && l.contains(key))
            .unwrap_or_else(|| panic!("no `{prefix} {key}` in\n{log}"))
    };
    for mu in ["0", "0.4"] {
        for (pred, succ) in [("1", "0.3"), ("0.3", "0.1")] {
            let (p, s) = (&rows[&format!("{pred} {mu}")], &rows[&format!("{succ} {mu}")]);
            assert_eq!(s["warm_from"], p["point_key"], "I_v {succ} after {pred} at μ_m {mu}");
            assert!(line("done", &key12(p)) < line("warm", &key12(s)), "order of {pred} → {succ}:\n{log}");
            // A link needs a steady predecessor (else the successor runs cold, tested below).
            assert_eq!(p["result"]["outcome"], "steady", "{}", p["result"]["reason"]);
        }
        assert!(rows[&format!("1 {mu}")].get("warm_from").is_none(), "the head of a chain runs cold");
    }
    let st = env.status();
    assert_eq!(st[0]["warm"], serde_json::json!({ "planned": 4, "warm": 4, "ran_cold": 0 }), "{st}");
    let out = env.cmd(&["status", "--db"]).arg(env.db()).output().unwrap();
    assert!(String::from_utf8_lossy(&out.stdout).contains("warm starts: 4 planned, 4 started"), "{out:?}");
    let csv = env.cmd(&["export", "--format", "csv", "--db"]).arg(env.db()).output().unwrap();
    let csv = String::from_utf8_lossy(&csv.stdout).into_owned();
    let head: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = head.iter().position(|h| *h == "warm_from").expect("a warm_from column");
    let filled = csv.lines().skip(1).filter(|l| l.split(',').nth(col).is_some_and(|f| f.len() == 64)).count();
    assert_eq!(filled, 4, "{csv}");
    // Every finished point keeps its final state; the running checkpoints are gone.
    for r in rows.values() {
        let key = r["point_key"].as_str().unwrap();
        assert!(env.ckpt_dir().join(format!("{key}.final.ckpt")).exists());
        assert!(!env.ckpt_dir().join(format!("{key}.ckpt")).exists());
    }
    let some = key12(&rows["0.1 0.4"]);
    let vtu = env.dir.path().join("s.vtu");
    ok(&env.cmd(&["snapshot", &some[..8], "--db"]).arg(env.db()).arg("--out").arg(&vtu).output().unwrap());
    let spheres = std::fs::read_to_string(env.dir.path().join("s.spheres.vtu")).unwrap();
    assert!(spheres.contains("NumberOfPoints=\"50\""), "{}", &spheres[..300.min(spheres.len())]);
    // A prefix that matches nothing is an error naming it.
    let out = env.cmd(&["snapshot", "ffffffff0000", "--db"]).arg(env.db()).arg("--out").arg(&vtu).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("ffffffff0000"), "{out:?}");
}

/// A predecessor that ended `not_steady`, one that left no final state, and one
/// that failed: each successor runs cold, says so at launch, and the status
/// counts it as a planned warm point that ran cold.
#[test]
fn a_predecessor_not_steady_missing_or_failed_makes_its_successor_run_cold_with_the_reason() {
    // Not steady: the head's budget (0.05 strain) ends before its transient can.
    let env = Env::new();
    let c = env.write(&campaign("ns", "\"from_higher_iv\"", "[block.zip]\niv = [1, 0.3]\nmax_strain = [0.05, 3]\n"));
    let log = env.launch(&c, None);
    let rows = by_coords(&env.export());
    let (head, tail) = (&rows["1 NaN"], &rows["0.3 NaN"]);
    assert_eq!(head["result"]["outcome"], "not_steady");
    assert!(tail.get("warm_from").is_none(), "{tail}");
    assert!(log.contains(&format!("cold start: predecessor {} ended not_steady", key12(head))), "{log}");
    assert_eq!(env.status()[0]["warm"], serde_json::json!({ "planned": 1, "warm": 0, "ran_cold": 1 }));

    // Missing final state: the head ran in an earlier launch and its file is gone.
    let env = Env::new();
    let c = env.write(&campaign("miss", "\"from_higher_iv\"", "[block.grid]\niv = [1]\n"));
    env.launch(&c, None);
    let head = env.export().remove(0);
    let key = head["point_key"].as_str().unwrap().to_string();
    std::fs::remove_file(env.ckpt_dir().join(format!("{key}.final.ckpt"))).unwrap();
    let c = env.write(&campaign("miss", "\"from_higher_iv\"", "[block.grid]\niv = [1, 0.3]\n"));
    let log = env.launch(&c, None);
    assert!(log.contains(&format!("cold start: predecessor {} left no final state", &key[..12])), "{log}");
    let rows = by_coords(&env.export());
    assert!(rows["0.3 NaN"].get("warm_from").is_none());
    assert_eq!(rows["0.3 NaN"]["result"]["outcome"], "steady");

    // Failed: the head panics (max_attempts = 1); a relaunch without the fault runs
    // the successor, cold (failed points are not retried without --retry-failed).
    let env = Env::new();
    let c = env.write(&campaign("fail", "\"from_higher_iv\"", "[block.grid]\niv = [1]\n"));
    env.launch_cmd(&c, Some("panic_after_steps:50")).output().unwrap();
    assert_eq!(env.status()[0]["states"]["failed"], 1);
    let c = env.write(&campaign("fail", "\"from_higher_iv\"", "[block.grid]\niv = [1, 0.3]\n"));
    let log = env.launch(&c, None);
    assert!(log.contains("cold start: predecessor") && log.contains("failed"), "{log}");
    let rows = env.export();
    assert_eq!(rows.len(), 1);
    assert!(rows[0].get("warm_from").is_none());
}

fn wait_until(what: &str, mut f: impl FnMut() -> bool) {
    let t = Instant::now();
    while !f() {
        assert!(t.elapsed() < TIMEOUT, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn kill(child: &mut Child) {
    // SAFETY: signalling a process this test started.
    assert_eq!(unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGKILL) }, 0);
    let _ = child.wait();
}

/// The coordinator is killed (SIGKILL) while a warm successor runs (default
/// direction: I_v = 0.3 → 1); the relaunch resumes it (from its own checkpoint
/// if it wrote one, else warm again) and finishes the chains: the results
/// (every observable's bits) and the provenance are those of the same campaign
/// run without interruption (the slowing hook does not change results).
#[test]
fn a_warm_campaign_killed_and_relaunched_loses_nothing() {
    let grid = "[block.grid]\niv = [1, 0.3]\nmu_m = [0.0, 0.4]\n";
    let straight = Env::new();
    let c = straight.write(&campaign("kill", "true", grid));
    straight.launch(&c, None);
    let want = by_coords(&straight.export());

    let env = Env::new();
    let c = env.write(&campaign("kill", "true", grid));
    let mut child =
        env.launch_cmd(&c, Some(SLOW)).stdout(Stdio::null()).stderr(Stdio::null()).spawn().expect("spawn sweep launch");
    wait_until("a warm point running", || {
        let st = env.status_soon();
        st[0]["warm"]["warm"].as_i64().unwrap_or(0) >= 1 && st[0]["states"]["running"].as_i64().unwrap_or(0) >= 1
    });
    kill(&mut child);
    let log = env.launch(&c, Some(SLOW));
    assert!(log.contains("marked stale"), "{log}");
    let got = by_coords(&env.export());
    assert_eq!(got.len(), 4);
    for (k, w) in &want {
        let g = &got[k];
        assert_eq!(g["warm_from"], w["warm_from"], "provenance of {k}");
        assert_eq!(g["result"]["observables"], w["result"]["observables"], "observables of {k}");
        assert_eq!(g["result"]["steps"], w["result"]["steps"], "steps of {k}");
    }
    assert_eq!(env.status()[0]["warm"], serde_json::json!({ "planned": 2, "warm": 2, "ran_cold": 0 }));
}

//! Integration tests of `sweep launch / plan / status / export` driving the real
//! binary against a real SQLite file in a temporary directory, with faults
//! injected through the hidden test flag `--test-fault` (see
//! `sweep::pool::protocol`). Campaigns are tiny (n = 50, lx = lz = 8,
//! max_strain = 0.3, E/(ηγ̇) = 1e4) so the set runs in well under two minutes.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_sweep");
/// Step at which the pause / panic hooks fire: early in any tiny run.
const FAULT_STEP: u64 = 20;
/// Slows a tiny run to a few seconds (chunks of 10 steps, 10 ms sleep each) without changing its result.
const SLOW: &str = "sleep_ms_per_chunk:10,chunk_steps:10";
/// Generous: these tests run real physics and CI machines may be loaded.
const TIMEOUT: Duration = Duration::from_secs(300);

struct Env {
    dir: tempfile::TempDir,
}

impl Env {
    fn new() -> Env {
        Env { dir: tempfile::tempdir().expect("temp dir") }
    }
    fn db(&self) -> PathBuf {
        self.dir.path().join("s.db")
    }
    /// Copies a fixture campaign into the temp dir, with `edits` (from, to) applied.
    fn campaign(&self, fixture: &str, edits: &[(&str, &str)]) -> PathBuf {
        let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/launch").join(fixture);
        let mut text = std::fs::read_to_string(&src).expect("fixture");
        for (from, to) in edits {
            assert!(text.contains(from), "fixture {fixture} lacks `{from}`");
            text = text.replace(from, to);
        }
        let dst = self.dir.path().join(fixture);
        std::fs::write(&dst, text).expect("write campaign");
        dst
    }
    fn cmd(&self, args: &[&str]) -> Command {
        let mut c = Command::new(BIN);
        c.args(args).env_remove("SWEEP_DB").env_remove("SWEEP_CHECKPOINT_SECONDS");
        c
    }
    fn launch_cmd(&self, campaign: &Path, fault: Option<&str>) -> Command {
        let db = self.db();
        let mut c = self.cmd(&[
            "launch",
            "-j",
            "2",
            "--checkpoint-seconds",
            "0.2",
            "--summary-seconds",
            "0",
            "--progress-seconds",
            "0.05",
        ]);
        c.arg(campaign).arg("--db").arg(db);
        if let Some(f) = fault {
            c.arg("--test-fault").arg(f);
        }
        c
    }
    fn launch(&self, campaign: &Path, fault: Option<&str>) -> Output {
        self.launch_cmd(campaign, fault).output().expect("run sweep launch")
    }
    fn spawn_launch(&self, campaign: &Path, fault: Option<&str>) -> Child {
        self.launch_cmd(campaign, fault)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn sweep launch")
    }
    fn status(&self) -> Value {
        let db = self.db();
        let out = self.cmd(&["status", "--json", "--db"]).arg(db).output().expect("sweep status");
        assert!(out.status.success(), "status failed: {}", String::from_utf8_lossy(&out.stderr));
        serde_json::from_slice(&out.stdout).expect("status JSON")
    }
    fn export(&self) -> Value {
        let db = self.db();
        let out = self.cmd(&["export", "--format", "json", "--db"]).arg(db).output().expect("sweep export");
        assert!(out.status.success(), "export failed: {}", String::from_utf8_lossy(&out.stderr));
        serde_json::from_slice(&out.stdout).expect("export JSON")
    }
    fn plan(&self, campaign: &Path) -> Vec<Value> {
        let db = self.db();
        let out = self.cmd(&["plan", "--json", "--db"]).arg(db).arg(campaign).output().expect("sweep plan");
        assert!(out.status.success(), "plan failed: {}", String::from_utf8_lossy(&out.stderr));
        serde_json::from_slice::<Vec<Value>>(&out.stdout).expect("plan JSON")
    }
    /// The running checkpoints `<key>.ckpt` (not the final states `<key>.final.ckpt`).
    fn checkpoints(&self) -> Vec<PathBuf> {
        let dir = self.dir.path().join("s.db.d/checkpoints");
        match std::fs::read_dir(dir) {
            Ok(rd) => rd
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == "ckpt"))
                .filter(|p| !p.to_string_lossy().ends_with(".final.ckpt"))
                .collect(),
            Err(_) => Vec::new(),
        }
    }
}

fn ok(out: &Output) -> String {
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "sweep failed ({:?}):\n{err}", out.status);
    err
}

fn state(status: &Value, name: &str) -> i64 {
    status[0]["states"][name].as_i64().unwrap_or(0)
}

fn attempts(status: &Value, class: &str) -> i64 {
    status[0]["attempts"][class].as_i64().unwrap_or(0)
}

/// Results by point key (the `result` object only: what the physics reported).
fn results(export: &Value) -> std::collections::BTreeMap<String, Value> {
    let rows = export["rows"].as_array().expect("rows");
    let mut m = std::collections::BTreeMap::new();
    for r in rows {
        let key = r["point_key"].as_str().expect("key").to_string();
        assert!(m.insert(key.clone(), r["result"].clone()).is_none(), "duplicate result for {key}");
    }
    m
}

fn wait_until(what: &str, mut f: impl FnMut() -> bool) {
    let t = Instant::now();
    while !f() {
        assert!(t.elapsed() < TIMEOUT, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn wait_exit(child: &mut Child) -> (std::process::ExitStatus, String) {
    let t = Instant::now();
    loop {
        if let Some(st) = child.try_wait().expect("wait") {
            let mut err = String::new();
            if let Some(mut e) = child.stderr.take() {
                use std::io::Read;
                let _ = e.read_to_string(&mut err);
            }
            return (st, err);
        }
        if t.elapsed() > TIMEOUT {
            let _ = child.kill();
            panic!("sweep launch did not exit in time");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn signal(pid: u32, sig: i32) {
    // SAFETY: signalling a process this test started (or its worker).
    let rc = unsafe { libc::kill(pid as libc::pid_t, sig) };
    assert_eq!(rc, 0, "kill({pid}, {sig})");
}

/// Pids of the running points in `sweep status --json`.
fn running_pids(status: &Value) -> Vec<u32> {
    status[0]["running"]
        .as_array()
        .map(|a| a.iter().filter_map(|r| r["worker_pid"].as_u64()).map(|p| p as u32).collect())
        .unwrap_or_default()
}

#[test]
fn launch_runs_a_tiny_campaign_to_completion_and_relaunch_runs_nothing() {
    let env = Env::new();
    let c = env.campaign("tiny.toml", &[]);
    let plan = env.plan(&c);
    assert_eq!(plan.len(), 4);
    assert!(plan.iter().all(|p| p["status"] == "new"), "{plan:?}");
    assert!(!env.db().exists(), "plan must not create the store");

    let err = ok(&env.launch(&c, None));
    assert!(err.contains("4 to run now"), "{err}");
    let st = env.status();
    assert_eq!(state(&st, "done"), 4, "{st}");
    assert_eq!(attempts(&st, "ok"), 4);
    let export = env.export();
    let first = results(&export);
    assert_eq!(first.len(), 4);
    // Each result keeps the wall seconds of its step stages (the cost shares).
    for r in export["rows"].as_array().unwrap() {
        let stages = r["stages"].as_array().unwrap_or_else(|| panic!("no stages in {r}"));
        assert!(stages.iter().any(|s| s[0] == "pair_forces" && s[1].as_f64().unwrap() > 0.0), "{stages:?}");
    }
    assert!(env.checkpoints().is_empty(), "checkpoints of finished points are removed");
    let finals = std::fs::read_dir(env.dir.path().join("s.db.d/checkpoints")).unwrap().count();
    assert_eq!(finals, 4, "the final state of every finished point is kept");

    let err = ok(&env.launch(&c, None));
    assert!(err.contains("4 already done, 0 to run now"), "{err}");
    let st = env.status();
    assert_eq!(attempts(&st, "ok"), 4, "relaunch started no worker");
    assert_eq!(results(&env.export()), first);
    assert!(env.plan(&c).iter().all(|p| p["status"] == "done"));

    // Text forms work too.
    let out = env.cmd(&["status", "--db"]).arg(env.db()).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("campaign `tiny`") && text.contains("done 4"), "{text}");
    let out = env.cmd(&["export", "--format", "csv", "--db"]).arg(env.db()).output().unwrap();
    let csv = String::from_utf8_lossy(&out.stdout);
    let header = csv.lines().next().unwrap_or("");
    assert!(
        header.contains("strain [1]") && header.contains("wall_seconds [s]") && header.contains("dt [1/gamma_dot]"),
        "{header}"
    );
    assert_eq!(csv.lines().count(), 5);
}

#[test]
fn editing_a_campaign_adds_only_the_new_points_and_keeps_removed_ones() {
    let env = Env::new();
    let c = env.campaign("tiny.toml", &[("mu_m = [0.0, 0.4]", "mu_m = [0.0]")]);
    ok(&env.launch(&c, None));
    let c = env.campaign("tiny.toml", &[("iv = [0.1, 0.3]", "iv = [0.1, 0.2]")]);
    let plan = env.plan(&c);
    let count = |s: &str| plan.iter().filter(|p| p["status"] == s).count();
    assert_eq!((count("done"), count("new")), (1, 3), "{plan:?}");
    let err = ok(&env.launch(&c, None));
    assert!(err.contains("3 to run now") && err.contains("1 in the store but not in the file"), "{err}");
    let st = env.status();
    assert_eq!(state(&st, "done"), 4);
    assert_eq!(st[0]["not_in_file"], 1);
    assert_eq!(attempts(&st, "ok"), 5);
}

#[test]
fn worker_killed_with_sigkill_resumes_from_its_checkpoint_bit_for_bit() {
    // Uninterrupted reference run.
    let reference = Env::new();
    let c = reference.campaign("one.toml", &[]);
    ok(&reference.launch(&c, None));
    let want = results(&reference.export());
    assert_eq!(want.len(), 1);

    let env = Env::new();
    let c = env.campaign("one.toml", &[]);
    let mut child = env.spawn_launch(&c, Some(&format!("pause_after_steps:{FAULT_STEP}")));
    wait_until("a checkpoint of the paused worker", || !env.checkpoints().is_empty());
    let mut pids = Vec::new();
    wait_until("the running worker's pid", || {
        pids = if env.db().exists() { running_pids(&env.status()) } else { Vec::new() };
        !pids.is_empty()
    });
    signal(pids[0], libc::SIGKILL);
    let (st, err) = wait_exit(&mut child);
    assert!(st.success(), "{st:?}\n{err}");
    assert!(err.contains("killed by SIGKILL") && err.contains("resuming from its checkpoint"), "{err}");
    let status = env.status();
    assert_eq!((attempts(&status, "killed"), attempts(&status, "ok")), (1, 1), "{status}");
    assert_eq!(status[0]["restored_attempts"], 1, "the second attempt restored the checkpoint");
    assert_eq!(results(&env.export()), want, "resumed result equals the uninterrupted one exactly");
}

#[test]
fn coordinator_killed_with_sigkill_then_relaunched_loses_and_duplicates_nothing() {
    let env = Env::new();
    let c = env.campaign("tiny.toml", &[]);
    let mut child = env.spawn_launch(&c, Some(SLOW));
    let mut before = std::collections::BTreeMap::new();
    wait_until("one point done and one running", || {
        if !env.db().exists() {
            return false;
        }
        let st = env.status();
        if state(&st, "done") >= 1 && state(&st, "running") >= 1 {
            before = results(&env.export());
            !before.is_empty()
        } else {
            false
        }
    });
    signal(child.id(), libc::SIGKILL);
    let _ = wait_exit(&mut child);

    let err = ok(&env.launch(&c, Some(SLOW)));
    assert!(err.contains("marked stale"), "{err}");
    let st = env.status();
    assert_eq!(state(&st, "done"), 4, "{st}");
    assert!(attempts(&st, "stale") >= 1, "{st}");
    let after = results(&env.export());
    assert_eq!(after.len(), 4);
    for (k, v) in &before {
        assert_eq!(after.get(k), Some(v), "result of {k} kept as it was");
    }
}

#[test]
fn sigint_stops_cleanly_and_relaunch_completes() {
    let env = Env::new();
    let c = env.campaign("tiny.toml", &[]);
    let mut child = env.spawn_launch(&c, Some(SLOW));
    wait_until("a checkpoint", || !env.checkpoints().is_empty());
    // A second coordinator on the same store is refused.
    let second = env.launch(&c, None);
    assert_eq!(second.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&second.stderr).contains("another coordinator"));

    signal(child.id(), libc::SIGINT);
    let (st, err) = wait_exit(&mut child);
    assert_eq!(st.code(), Some(130), "{err}");
    let status = env.status();
    assert_eq!(state(&status, "running"), 0, "{status}");
    assert!(attempts(&status, "interrupted") >= 1, "{status}");
    let plan = env.plan(&c);
    assert!(plan.iter().any(|p| p["status"] == "resumable"), "{plan:?}");

    let err = ok(&env.launch(&c, None));
    assert!(err.contains("resuming from a checkpoint)") && !err.contains("(0 resuming"), "says what resumes: {err}");
    let status = env.status();
    assert_eq!(state(&status, "done"), 4, "{status}");
    assert_eq!(results(&env.export()).len(), 4);
}

#[test]
fn panicking_worker_is_retried_then_failed() {
    let env = Env::new();
    let c = env.campaign("one.toml", &[]);
    let out = env.launch(&c, Some(&format!("panic_after_steps:{FAULT_STEP}")));
    assert_eq!(out.status.code(), Some(4), "{}", String::from_utf8_lossy(&out.stderr));
    let st = env.status();
    assert_eq!(state(&st, "failed"), 1, "{st}");
    assert_eq!(attempts(&st, "panic"), 2, "max_attempts = 2");
    let last = st[0]["failures"][0]["last_error"].as_str().unwrap_or("");
    assert!(last.contains("injected panic"), "last stderr lines kept: {last}");
    // Failed points are not rerun by a plain relaunch.
    let err = ok(&env.launch(&c, None));
    assert!(err.contains("0 to run now"), "{err}");
}

#[test]
fn bad_campaign_file_fails_with_exit_1_and_creates_no_database() {
    let env = Env::new();
    let c = env.campaign("bad.toml", &[]);
    for sub in ["launch", "plan"] {
        let out = env.cmd(&[sub, "--db"]).arg(env.db()).arg(&c).output().unwrap();
        assert_eq!(out.status.code(), Some(1), "{sub}");
        assert!(String::from_utf8_lossy(&out.stderr).contains("mu_m"), "{sub}: the message names the key");
    }
    assert!(!env.db().exists(), "no database");
    assert!(!env.dir.path().join("s.db.d").exists(), "no data directory");
}

#[test]
fn status_and_export_of_a_missing_store_fail_with_exit_1() {
    let env = Env::new();
    for sub in ["status", "export"] {
        let out = env.cmd(&[sub, "--db"]).arg(env.db()).output().unwrap();
        assert_eq!(out.status.code(), Some(1), "{sub}");
    }
    assert!(!env.db().exists());
}

/// Coordinator overhead: points per second scheduled with a trivial simulation.
/// `cargo test --release --test launch -- --ignored --nocapture coordinator_throughput`
#[test]
#[ignore = "timing benchmark, not a check: cargo test --release --test launch -- --ignored --nocapture coordinator_throughput"]
fn coordinator_throughput() {
    let env = Env::new();
    let c = env.campaign(
        "tiny.toml",
        &[
            ("max_strain = 0.3", "max_strain = 0.01"),
            ("iv = [0.1, 0.3]", "iv = { logspace = [-1, 0, 50] }"),
            ("mu_m = [0.0, 0.4]", "mu_m = [0.0, 0.1, 0.2, 0.3]"),
            ("min_average_strain = 0.1", "min_average_strain = 0.0"),
            ("transient_window = 0.1", "transient_window = 0.01"),
        ],
    );
    let t = Instant::now();
    ok(&env.launch(&c, None));
    let dt = t.elapsed().as_secs_f64();
    let n = state(&env.status(), "done");
    let export = env.export();
    let worker_seconds: f64 =
        export["rows"].as_array().unwrap().iter().map(|r| r["wall_seconds"].as_f64().unwrap()).sum();
    eprintln!("coordinator: {n} trivial points in {dt:.2} s with -j 2 = {:.1} points/s", n as f64 / dt);
    eprintln!(
        "workers busy {worker_seconds:.2} s in all (process start to result line); coordinator overhead ≈ {:.1} ms per point",
        (dt - worker_seconds / 2.0) / n as f64 * 1e3
    );
}

/// Runs `sweep worker` directly with one job line; returns (exit code, protocol lines).
fn run_worker(dir: &Path, job: &Value) -> (Option<i32>, Vec<Value>) {
    use std::io::Write;
    let mut child = Command::new(BIN)
        .args(["worker", "--checkpoint-seconds", "0.1", "--checkpoint"])
        .arg(dir.join("w.ckpt"))
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn worker");
    let mut stdin = child.stdin.take().unwrap();
    writeln!(stdin, "{job}").unwrap();
    // Keep stdin open until the worker is done: closing it would ask for a checkpoint-and-exit.
    let out = child.wait_with_output().expect("worker output");
    drop(stdin);
    let lines =
        String::from_utf8_lossy(&out.stdout).lines().map(|l| serde_json::from_str(l).expect("JSON line")).collect();
    (out.status.code(), lines)
}

#[test]
fn worker_protocol_reports_results_and_rejects_invalid_params_without_retry() {
    let env = Env::new();
    let params = serde_json::json!({"n": 50, "lx": 8, "lz": 8, "iv": 0.3, "mu_m": 0.4, "max_strain": 0.05,
        "e_over_eta_gd": 1e4, "min_average_strain": 0.0, "transient_window": 0.01, "sample_strain": 0.01, "seed": 7});
    let (code, lines) = run_worker(env.dir.path(), &serde_json::json!({"key": "k", "params": params}));
    assert_eq!(code, Some(0), "{lines:?}");
    assert_eq!(lines.first().map(|l| l["type"].clone()), Some("hello".into()));
    assert_eq!(lines.last().map(|l| l["type"].clone()), Some("result".into()), "{lines:?}");

    let bad = serde_json::json!({"n": 50, "lx": 8, "lz": 8, "phi": 0.9});
    let (code, lines) = run_worker(env.dir.path(), &serde_json::json!({"key": "k2", "params": bad}));
    assert_eq!(code, Some(4));
    assert_eq!(lines.last().map(|l| l["type"].clone()), Some("invalid".into()), "{lines:?}");
}

#[test]
fn a_damaged_checkpoint_restarts_its_point_with_a_stored_warning() {
    let reference = Env::new();
    let c = reference.campaign("one.toml", &[]);
    ok(&reference.launch(&c, None));
    let want = results(&reference.export());

    let env = Env::new();
    let c = env.campaign("one.toml", &[]);
    let mut child = env.spawn_launch(&c, Some(&format!("pause_after_steps:{FAULT_STEP}")));
    wait_until("a checkpoint of the paused worker", || !env.checkpoints().is_empty());
    signal(child.id(), libc::SIGINT);
    let (st, err) = wait_exit(&mut child);
    assert_eq!(st.code(), Some(130), "{err}");
    let ckpt = env.checkpoints().remove(0);
    let mut bytes = std::fs::read(&ckpt).unwrap();
    let mid = bytes.len() / 2;
    for b in &mut bytes[mid..mid + 8] {
        *b ^= 0x55;
    }
    std::fs::write(&ckpt, &bytes).unwrap();

    let err = ok(&env.launch(&c, None));
    assert!(err.contains("warning") && err.contains("checksum does not match"), "launch shows the warning:\n{err}");
    let status = env.status();
    assert_eq!(status[0]["restored_attempts"], 0, "the damaged checkpoint was not restored: {status}");
    assert_eq!(results(&env.export()), want, "the restarted point gives the uninterrupted result exactly");
    let warnings = tokio::runtime::Runtime::new().unwrap().block_on(async {
        let store = sweep::store::Store::open_existing(env.db()).await.unwrap();
        store.attempt_warnings("one").await.unwrap()
    });
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    assert!(warnings[0].1.contains("checksum does not match") && warnings[0].1.contains("restarts"), "{warnings:?}");
}

#[test]
fn store_defaults_to_the_campaign_stem_beside_its_file_for_every_subcommand() {
    let env = Env::new();
    let c = env.campaign("one.toml", &[]);
    let out =
        env.cmd(&["launch", "-j", "1", "--summary-seconds", "0"]).arg(&c).current_dir(env.dir.path()).output().unwrap();
    ok(&out);
    let db = env.dir.path().join("one.db");
    assert!(db.exists(), "launch stores in one.db beside one.toml");
    assert!(!env.dir.path().join("sweep.db").exists());
    for sub in ["status", "export"] {
        let out = env.cmd(&[sub]).arg(&c).output().unwrap();
        ok(&out);
        assert!(String::from_utf8_lossy(&out.stdout).contains("one"), "{sub} read the campaign's store");
        let out = env.cmd(&[sub]).env("SWEEP_DB", &db).output().unwrap();
        ok(&out);
    }
    // `fit` follows the same rule (SWEEP_DB, else the campaign file), --db no longer required.
    let missing = env.dir.path().join("missing.db");
    let out = env.cmd(&["fit"]).env("SWEEP_DB", &missing).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("missing.db"), "{}", String::from_utf8_lossy(&out.stderr));
    let out = env.cmd(&["status"]).current_dir(env.dir.path()).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no store given"));
}

#[test]
fn launch_flags_are_checked_before_any_point_runs() {
    let env = Env::new();
    let c = env.campaign("one.toml", &[]);
    let file = env.dir.path().join("a-file");
    std::fs::write(&file, "x").unwrap();
    let out = env.launch_cmd(&c, None).arg("--checkpoint-dir").arg(&file).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("not a directory"), "{out:?}");
    assert!(!env.db().exists(), "nothing stored, no attempt burned");
    for bad in ["-5", "nan", "inf", "1e300", "-1"] {
        let out = env
            .cmd(&["launch", "--db"])
            .arg(env.db())
            .arg(&c)
            .arg(format!("--checkpoint-seconds={bad}"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{bad}: {err}");
        assert!(err.contains("--checkpoint-seconds") && err.contains("(0, 1e9]"), "{bad}: {err}");
    }
    let out = env.cmd(&["launch", "-j", "0", "--db"]).arg(env.db()).arg(&c).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("at least 1"));
    for (var, value) in [("SWEEP_LEASE_SECONDS", "inf"), ("SWEEP_CHECKPOINT_SECONDS", "nan")] {
        let out = env.cmd(&["launch", "--db"]).arg(env.db()).arg(&c).env(var, value).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{var}: {err}");
        assert!(err.contains(var) && err.contains("(0, 1e9]") && !err.contains("panicked"), "{var}: {err}");
    }
    assert!(!env.db().exists(), "nothing stored");
}

//! Integration tests of the PostgreSQL store and the Slurm executor against
//! REAL servers: a PostgreSQL server and a one-node Slurm cluster (slurmctld +
//! slurmd + munge) on loopback, started by `.ci/services.sh` (by `.ci/run`,
//! which exports `SWEEP_TEST_PG_URL` / `SWEEP_TEST_SLURM_CONF`, or here, by
//! the tests' set-up, when those variables are unset and the Debian packages
//! are installed; the servers started here are stopped when the test binary
//! exits).
//!
//! Without the servers a test writes `SKIPPED: <test>: no <service> (…)`
//! straight to the runner's stderr (not through `eprintln!`, which the test
//! harness captures and hides for a passing test), so the skip shows in the
//! `cargo test` output next to its `ok`; under `SWEEP_REQUIRE_SERVICES=1` (set
//! by `.ci/run`, which starts the servers) a missing service fails the test.
//!
//! Each test gets its own database. The campaigns are the tiny ones of
//! `tests/launch.rs` (n = 50, seconds per point).

use serde_json::Value;
use sqlx::{Connection, Row};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::{Mutex, OnceLock};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_sweep");
const TIMEOUT: Duration = Duration::from_secs(300);
/// Slows a tiny run to a few seconds without changing its result (see `sweep::pool::protocol`).
const SLOW: &str = "sleep_ms_per_chunk:20,chunk_steps:10";

struct Services {
    pg_url: Option<String>,
    slurm_conf: Option<String>,
}

static SERVICES: OnceLock<Services> = OnceLock::new();
static STARTED_DIR: OnceLock<PathBuf> = OnceLock::new();
/// Slurm tests share one 2-CPU node: one at a time.
static SLURM: Mutex<()> = Mutex::new(());

extern "C" fn stop_services() {
    if let Some(dir) = STARTED_DIR.get() {
        let _ = Command::new("bash").arg(script()).arg("stop").arg(dir).stdout(Stdio::null()).status();
        let _ = std::fs::remove_dir_all(dir);
    }
}

fn script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(".ci/services.sh")
}

fn have(cmd: &str) -> bool {
    Command::new("sh")
        .arg("-c")
        .arg(format!("command -v {cmd} >/dev/null 2>&1 || test -x /usr/lib/postgresql/15/bin/{cmd}"))
        .status()
        .is_ok_and(|s| s.success())
}

fn services() -> &'static Services {
    SERVICES.get_or_init(|| {
        let pg = std::env::var("SWEEP_TEST_PG_URL").ok().filter(|s| !s.is_empty());
        let slurm = std::env::var("SWEEP_TEST_SLURM_CONF").ok().filter(|s| !s.is_empty());
        if pg.is_some() {
            return Services { pg_url: pg, slurm_conf: slurm };
        }
        if !script().exists() || !have("initdb") {
            return Services { pg_url: None, slurm_conf: None };
        }
        let dir = std::env::temp_dir().join(format!("sweep-test-services-{}", std::process::id()));
        let mut cmd = Command::new("bash");
        cmd.arg(script()).arg("start").arg(&dir);
        if !have("slurmctld") {
            cmd.arg("--postgres-only");
        }
        let out = cmd.stderr(Stdio::inherit()).output().expect("run .ci/services.sh start");
        let _ = STARTED_DIR.set(dir);
        // SAFETY: registering a plain extern "C" function with no captured state.
        unsafe {
            libc::atexit(stop_services);
        }
        assert!(out.status.success(), ".ci/services.sh start failed");
        let text = String::from_utf8_lossy(&out.stdout);
        let get = |k: &str| {
            text.lines()
                .filter_map(|l| l.trim().strip_prefix("export ").unwrap_or(l.trim()).strip_prefix(&format!("{k}=")))
                .map(|v| v.trim_matches(['"', '\'']).to_string())
                .next()
        };
        Services { pg_url: get("SWEEP_TEST_PG_URL"), slurm_conf: get("SWEEP_TEST_SLURM_CONF") }
    })
}

fn required() -> bool {
    std::env::var("SWEEP_REQUIRE_SERVICES").is_ok_and(|v| v == "1")
}

/// A service's address, or None (the test is skipped, or fails under `SWEEP_REQUIRE_SERVICES=1`).
fn service(test: &str, value: &Option<String>, what: &str, how: &str) -> Option<String> {
    match value {
        Some(v) => Some(v.clone()),
        None if required() => panic!("SWEEP_REQUIRE_SERVICES=1 but no {what}"),
        None => {
            use std::io::Write;
            // Straight to the process's stderr: the harness captures `eprintln!` of passing tests.
            let _ = writeln!(std::io::stderr().lock(), "SKIPPED: {test}: no {what} ({how})");
            None
        }
    }
}

/// The admin URL of the test server.
fn pg_url(test: &str) -> Option<String> {
    service(test, &services().pg_url, "PostgreSQL server", "install postgresql or set SWEEP_TEST_PG_URL")
}

/// The slurm.conf of the test cluster.
fn slurm_conf(test: &str) -> Option<String> {
    service(test, &services().slurm_conf, "Slurm cluster", "install slurm-wlm and munge or set SWEEP_TEST_SLURM_CONF")
}

fn rt() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap()
}

/// A fresh database on the server; returns its URL.
fn fresh_db(admin: &str, name: &str) -> String {
    let db = format!("t_{}_{}", name, std::process::id());
    rt().block_on(async {
        let mut c = sqlx::PgConnection::connect(admin).await.expect("connect to the test server");
        sqlx::query(sqlx::AssertSqlSafe(format!("DROP DATABASE IF EXISTS {db}"))).execute(&mut c).await.unwrap();
        sqlx::query(sqlx::AssertSqlSafe(format!("CREATE DATABASE {db}"))).execute(&mut c).await.unwrap();
    });
    let (base, _) = admin.rsplit_once('/').expect("URL with a database");
    format!("{base}/{db}")
}

struct Env {
    dir: tempfile::TempDir,
    url: String,
    slurm_conf: Option<String>,
}

impl Env {
    fn new(url: String) -> Env {
        let dir = tempfile::tempdir().expect("temp dir");
        // Slurm's daemons (root) and the postgres user only need to traverse it.
        use std::os::unix::fs::PermissionsExt;
        let _ = std::fs::set_permissions(dir.path(), std::fs::Permissions::from_mode(0o755));
        Env { dir, url, slurm_conf: None }
    }
    fn campaign(&self) -> PathBuf {
        let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/launch/tiny.toml");
        let dst = self.dir.path().join("tiny.toml");
        std::fs::copy(src, &dst).expect("copy campaign");
        dst
    }
    fn ckpt_dir(&self) -> PathBuf {
        self.dir.path().join("ckpt")
    }
    fn cmd(&self, args: &[&str]) -> Command {
        let mut c = Command::new(BIN);
        c.args(args).env_remove("SWEEP_CHECKPOINT_SECONDS").env("SWEEP_DB", &self.url).env("SWEEP_LEASE_SECONDS", "3");
        if let Some(conf) = &self.slurm_conf {
            c.env("SLURM_CONF", conf);
        }
        c
    }
    fn launch(&self, campaign: &Path, extra: &[&str]) -> Command {
        let mut c = self.cmd(&["launch", "--checkpoint-seconds", "0.2", "--summary-seconds", "0", "--checkpoint-dir"]);
        c.arg(self.ckpt_dir()).args(extra).arg(campaign);
        c
    }
    fn agent(&self, jobs: &str) -> Command {
        let mut c =
            self.cmd(&["agent", "--campaign", "tiny", "--checkpoint-seconds", "0.2", "--summary-seconds", "0", "-j"]);
        c.arg(jobs).arg("--checkpoint-dir").arg(self.ckpt_dir());
        c
    }
    fn status(&self) -> Value {
        let out = self.cmd(&["status", "--json"]).output().expect("sweep status");
        assert!(out.status.success(), "status failed: {}", String::from_utf8_lossy(&out.stderr));
        serde_json::from_slice::<Value>(&out.stdout).expect("status JSON")[0].clone()
    }
    /// (point key, attempts, restored attempts, results) per point, from the database itself.
    fn per_point(&self) -> Vec<(String, i64, i64, i64)> {
        rt().block_on(async {
            let mut c = sqlx::PgConnection::connect(&self.url).await.unwrap();
            sqlx::query(
                "SELECT p.point_key, (SELECT COUNT(*) FROM attempts a WHERE a.point_id = p.id), \
                 (SELECT COUNT(*) FROM attempts a WHERE a.point_id = p.id AND a.restored = 1), \
                 (SELECT COUNT(*) FROM results r WHERE r.point_id = p.id) FROM points p ORDER BY p.id",
            )
            .fetch_all(&mut c)
            .await
            .unwrap()
            .into_iter()
            .map(|r| (r.get(0), r.get(1), r.get(2), r.get(3)))
            .collect()
        })
    }
    fn checkpoints(&self) -> usize {
        std::fs::read_dir(self.ckpt_dir())
            .map(|rd| {
                rd.filter_map(Result::ok)
                    .map(|e| e.path())
                    .filter(|p| p.extension().is_some_and(|x| x == "ckpt"))
                    .filter(|p| !p.to_string_lossy().ends_with(".final.ckpt"))
                    .count()
            })
            .unwrap_or(0)
    }
}

fn ok(out: &Output) -> String {
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "sweep failed ({:?}):\n{err}", out.status);
    err
}

fn wait_until(what: &str, mut f: impl FnMut() -> bool) {
    let t = Instant::now();
    while !f() {
        assert!(t.elapsed() < TIMEOUT, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(100));
    }
}

fn wait_exit(child: &mut Child, what: &str) -> std::process::ExitStatus {
    let t = Instant::now();
    loop {
        if let Some(st) = child.try_wait().expect("wait") {
            return st;
        }
        if t.elapsed() > TIMEOUT {
            let _ = child.kill();
            panic!("{what} did not exit in time");
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

#[test]
fn postgres_and_sqlite_migrations_give_the_same_tables() {
    let Some(admin) = pg_url("postgres_and_sqlite_migrations_give_the_same_tables") else { return };
    let url = fresh_db(&admin, "schema");
    let dir = tempfile::tempdir().unwrap();
    let sqlite = dir.path().join("s.db");
    rt().block_on(async {
        sweep::store::Store::open(&sqlite).await.unwrap().close().await;
        sweep::store::Store::open(std::path::PathBuf::from(&url)).await.unwrap().close().await;
        let mut lite = sqlx::SqliteConnection::connect(&format!("sqlite://{}", sqlite.display())).await.unwrap();
        let mut pg = sqlx::PgConnection::connect(&url).await.unwrap();
        let mut a: Vec<(String, String, String)> = Vec::new();
        for t in sqlx::query("SELECT name FROM sqlite_master WHERE type = 'table' AND name NOT LIKE '\\_%' ESCAPE '\\' AND name NOT LIKE 'sqlite%'")
            .fetch_all(&mut lite)
            .await
            .unwrap()
        {
            let t: String = t.get(0);
            for c in sqlx::query(sqlx::AssertSqlSafe(format!("SELECT name, type FROM pragma_table_info('{t}')")))
                .fetch_all(&mut lite)
                .await
                .unwrap()
            {
                a.push((t.clone(), c.get(0), c.get::<String, _>(1).to_lowercase()));
            }
        }
        let mut b: Vec<(String, String, String)> = sqlx::query(
            "SELECT table_name::text, column_name::text, data_type::text FROM information_schema.columns \
             WHERE table_schema = 'public' AND table_name NOT LIKE '\\_%'",
        )
        .fetch_all(&mut pg)
        .await
        .unwrap()
        .into_iter()
        .map(|r| (r.get(0), r.get(1), r.get(2)))
        .collect();
        a.sort();
        b.sort();
        assert!(a.len() > 60, "expected the whole schema, got {a:?}");
        assert_eq!(a, b, "SQLite and PostgreSQL schemas differ");
    });
}

#[test]
fn credentials_never_appear_in_output() {
    let Some(admin) = pg_url("credentials_never_appear_in_output") else { return };
    // A URL with a password the trust-auth server ignores: it must never be printed.
    let url = fresh_db(&admin, "secret").replacen("postgres@", "postgres:s3cr3t-pw@", 1);
    let env = Env::new(url);
    let c = env.campaign();
    let out = env.launch(&c, &["-j", "2"]).output().unwrap();
    let err = ok(&out);
    let status = env.cmd(&["status"]).output().unwrap();
    let text = format!("{err}{}{}", String::from_utf8_lossy(&status.stdout), String::from_utf8_lossy(&status.stderr));
    assert!(!text.contains("s3cr3t"), "password printed:\n{text}");
    assert!(err.contains("postgres:***@"), "{err}");
    // A wrong port gives a clear error, still without the password.
    let bad = Command::new(BIN).args(["status", "--db", "postgres://u:s3cr3t-pw@127.0.0.1:1/x"]).output().unwrap();
    assert_eq!(bad.status.code(), Some(1));
    let e = String::from_utf8_lossy(&bad.stderr);
    assert!(e.contains("cannot open the store postgres://u:***@127.0.0.1:1/x"), "{e}");
    assert!(!e.contains("s3cr3t"), "{e}");
}

#[test]
fn two_coordinators_and_agents_racing_run_each_point_exactly_once() {
    let Some(admin) = pg_url("two_coordinators_and_agents_racing_run_each_point_exactly_once") else { return };
    let env = Env::new(fresh_db(&admin, "race"));
    let c = env.campaign();
    // Three more points so that the racers overlap for a while.
    let text = std::fs::read_to_string(&c).unwrap().replace("iv = [0.1, 0.3]", "iv = [0.1, 0.2, 0.3, 0.4, 0.5]");
    std::fs::write(&c, text).unwrap();
    let spawn = |mut cmd: Command| {
        cmd.arg("--test-fault").arg(SLOW).stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap()
    };
    let mut a = spawn(env.launch(&c, &["-j", "2"]));
    let mut b = spawn(env.launch(&c, &["-j", "2"]));
    // Agents join once the campaign is in the store.
    wait_until("the campaign in the store", || {
        env.cmd(&["status", "--json", "--campaign", "tiny"]).output().is_ok_and(|o| o.status.success())
    });
    let mut g = spawn(env.agent("1"));
    let mut h = spawn(env.agent("1"));
    for (ch, what) in [(&mut a, "launch a"), (&mut b, "launch b"), (&mut g, "agent g"), (&mut h, "agent h")] {
        let st = wait_exit(ch, what);
        let mut err = String::new();
        use std::io::Read;
        let _ = ch.stderr.take().unwrap().read_to_string(&mut err);
        assert!(st.success(), "{what} failed: {st:?}\n{err}");
    }
    let rows = env.per_point();
    assert_eq!(rows.len(), 10);
    for (key, attempts, _, results) in &rows {
        assert_eq!((*attempts, *results), (1, 1), "point {key} ran {attempts} time(s) with {results} result(s)");
    }
    let st = env.status();
    assert_eq!(st["states"]["done"], 10, "{st}");
}

#[test]
fn killed_agent_point_is_requeued_after_its_lease_and_resumed_from_its_checkpoint() {
    let test = "killed_agent_point_is_requeued_after_its_lease_and_resumed_from_its_checkpoint";
    let Some(admin) = pg_url(test) else { return };
    let env = Env::new(fresh_db(&admin, "lease"));
    let c = env.campaign();
    // Sync the campaign without running it.
    ok(&env.launch(&c, &["--no-run"]).output().unwrap());
    assert_eq!(env.status()["states"]["pending"], 4);

    // An agent in its own process group, killed with SIGKILL (agent and worker) mid-point.
    let mut agent = {
        use std::os::unix::process::CommandExt;
        let mut a = env.agent("1");
        a.arg("--test-fault").arg(SLOW).stdout(Stdio::null()).stderr(Stdio::null()).process_group(0);
        a.spawn().unwrap()
    };
    wait_until("a checkpoint of the agent's point", || env.checkpoints() >= 1);
    std::thread::sleep(Duration::from_millis(600));
    // SAFETY: killing the process group this test started.
    unsafe { libc::kill(-(agent.id() as i32), libc::SIGKILL) };
    let _ = agent.wait();
    let st = env.status();
    assert_eq!(st["states"]["running"], 1, "the killed agent's point stays running until its lease ends: {st}");

    // A new agent requeues it once the lease (3 s) has run out, and resumes it. (An
    // agent started earlier would run the three other points and leave, correctly: a
    // point under a live lease may belong to a live agent.)
    std::thread::sleep(Duration::from_secs(4));
    let out = env.agent("2").output().unwrap();
    let err = ok(&out);
    let st = env.status();
    assert_eq!(st["states"]["done"], 4, "{st}\n{err}");
    assert!(st["attempts"]["stale"].as_i64().unwrap_or(0) >= 1, "{st}");
    assert!(st["restored_attempts"].as_i64().unwrap_or(0) >= 1, "the requeued point resumed from its checkpoint: {st}");
    for (key, _, _, results) in env.per_point() {
        assert_eq!(results, 1, "point {key}");
    }
}

fn squeue_empty(conf: &str, job_name: &str) -> bool {
    let out = Command::new("squeue").args(["-h", "-n", job_name, "-o", "%i"]).env("SLURM_CONF", conf).output();
    out.is_ok_and(|o| o.status.success() && String::from_utf8_lossy(&o.stdout).trim().is_empty())
}

#[test]
fn slurm_array_runs_a_campaign_into_postgres() {
    let test = "slurm_array_runs_a_campaign_into_postgres";
    let (Some(admin), Some(conf)) = (pg_url(test), slurm_conf(test)) else { return };
    let _one = SLURM.lock().unwrap_or_else(|e| e.into_inner());
    let mut env = Env::new(fresh_db(&admin, "slurm"));
    env.slurm_conf = Some(conf);
    let c = env.campaign();
    let out = env
        .launch(&c, &["--executor", "slurm", "--cpus-per-task", "1", "--max-concurrent", "2", "--wait"])
        .output()
        .unwrap();
    let err = ok(&out);
    assert!(err.contains("submitted Slurm array") && err.contains("4 task(s), at most 2 at once"), "{err}");
    let st = env.status();
    assert_eq!(st["states"]["done"], 4, "{st}\n{err}");
    assert!(st["slurm"]["jobs"].as_array().is_some_and(|j| j.len() == 1), "{st}");
    for (key, attempts, _, results) in env.per_point() {
        assert_eq!((attempts, results), (1, 1), "point {key}");
    }
    // The tasks wrote their logs beside the checkpoints; a relaunch submits nothing.
    let logs = std::fs::read_dir(env.ckpt_dir().join("slurm"))
        .unwrap()
        .filter_map(Result::ok)
        .filter(|e| e.path().extension().is_some_and(|x| x == "out"))
        .count();
    assert_eq!(logs, 4);
    let err = ok(&env.launch(&c, &["--executor", "slurm"]).output().unwrap());
    assert!(err.contains("nothing to run"), "{err}");
}

#[test]
fn slurm_cancelled_task_checkpoints_and_the_point_resumes_in_the_next_array() {
    let test = "slurm_cancelled_task_checkpoints_and_the_point_resumes_in_the_next_array";
    let (Some(admin), Some(conf)) = (pg_url(test), slurm_conf(test)) else { return };
    let _one = SLURM.lock().unwrap_or_else(|e| e.into_inner());
    let mut env = Env::new(fresh_db(&admin, "preempt"));
    env.slurm_conf = Some(conf.clone());
    let c = env.campaign();
    // One task with 2 CPUs, slowed so that it is still running when cancelled.
    let out = env
        .launch(&c, &["--executor", "slurm", "--cpus-per-task", "2", "--tasks", "1"])
        .arg("--test-fault")
        .arg("sleep_ms_per_chunk:100,chunk_steps:10")
        .output()
        .unwrap();
    ok(&out);
    wait_until("checkpoints of the running task", || env.checkpoints() >= 2);
    let err = ok(&env.cmd(&["cancel"]).output().unwrap());
    assert!(err.contains("cancelled Slurm array"), "{err}");
    wait_until("the cancelled array to leave the queue", || squeue_empty(&conf, "sweep-tiny"));
    let st = env.status();
    assert_eq!(st["states"]["running"].as_i64().unwrap_or(0), 0, "SIGTERM returned the points: {st}");
    assert!(st["attempts"]["interrupted"].as_i64().unwrap_or(0) >= 1, "{st}");
    // The next array resumes them from their checkpoints.
    let err = ok(&env.launch(&c, &["--executor", "slurm", "--cpus-per-task", "2", "--wait"]).output().unwrap());
    let st = env.status();
    assert_eq!(st["states"]["done"], 4, "{st}\n{err}");
    assert!(st["restored_attempts"].as_i64().unwrap_or(0) >= 1, "{st}");
    for (key, _, _, results) in env.per_point() {
        assert_eq!(results, 1, "point {key}");
    }
}

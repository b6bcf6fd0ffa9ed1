//! The store cannot be fooled: hard links, percent-escapes and odd characters
//! in names, devices, foreign databases, a second claimer beside `sweep agent`,
//! closed pipes and every spelling of a password. Each test drives the real
//! binary on real SQLite files in a temporary directory (tiny campaigns of
//! `tests/fixtures/launch`).

use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_sweep");
/// Slows a tiny run to a few seconds without changing its result.
const SLOW: &str = "sleep_ms_per_chunk:20,chunk_steps:10";
const TIMEOUT: Duration = Duration::from_secs(300);
/// How long a refusal may take.
const AT_ONCE: Duration = Duration::from_secs(5);

fn cmd(dir: &Path, args: &[&str]) -> Command {
    let mut c = Command::new(BIN);
    c.args(args)
        .current_dir(dir)
        .env_remove("SWEEP_DB")
        .env_remove("SWEEP_CHECKPOINT_SECONDS")
        .env_remove("SWEEP_LEASE_SECONDS");
    c
}

fn run(dir: &Path, args: &[&str]) -> (Output, Duration) {
    let t = Instant::now();
    let out = cmd(dir, args).output().expect("run sweep");
    (out, t.elapsed())
}

fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

/// Every entry under `dir`, recursively.
fn tree(dir: &Path) -> Vec<String> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        out.push(name.clone());
        if e.path().is_dir() {
            out.extend(tree(&e.path()).into_iter().map(|s| format!("{name}/{s}")));
        }
    }
    out.sort();
    out
}

fn fixture(dir: &Path, name: &str, as_name: &str) -> PathBuf {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/launch").join(name);
    let dst = dir.join(as_name);
    std::fs::copy(src, &dst).unwrap();
    dst
}

fn launch_args<'a>(campaign: &'a str, db: &'a str) -> Vec<&'a str> {
    vec!["launch", campaign, "--db", db, "-j", "1", "--checkpoint-seconds", "0.5", "--summary-seconds", "0"]
}

fn spawn(dir: &Path, args: &[&str], fault: Option<&str>) -> Child {
    let mut c = cmd(dir, args);
    if let Some(f) = fault {
        c.arg("--test-fault").arg(f);
    }
    c.stdout(Stdio::null()).stderr(Stdio::piped()).spawn().expect("spawn sweep")
}

fn wait(child: Child, what: &str) -> Output {
    let out = child.wait_with_output().expect("wait");
    assert!(out.status.success(), "{what} failed ({:?}): {}", out.status, String::from_utf8_lossy(&out.stderr));
    out
}

fn status(dir: &Path, db: &str) -> Value {
    let (out, _) = run(dir, &["status", "--json", "--db", db]);
    assert!(out.status.success(), "status: {}", text(&out));
    serde_json::from_slice(&out.stdout).expect("status JSON")
}

fn state(status: &Value, name: &str) -> i64 {
    status[0]["states"][name].as_i64().unwrap_or(0)
}

/// Results by point key; a key twice is a failure.
fn results(dir: &Path, db: &str) -> BTreeMap<String, Value> {
    let (out, _) = run(dir, &["export", "--format", "json", "--db", db]);
    assert!(out.status.success(), "export: {}", text(&out));
    let v: Value = serde_json::from_slice(&out.stdout).expect("export JSON");
    let mut m = BTreeMap::new();
    for r in v["rows"].as_array().expect("rows") {
        let key = r["point_key"].as_str().unwrap().to_string();
        assert!(m.insert(key.clone(), r["result"].clone()).is_none(), "duplicate result for {key}");
    }
    m
}

fn wait_until(what: &str, mut f: impl FnMut() -> bool) {
    let t = Instant::now();
    while !f() {
        assert!(t.elapsed() < TIMEOUT, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(100));
    }
}

#[test]
fn a_hard_link_to_the_store_is_refused_and_a_link_made_during_a_launch_loses_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    fixture(dir, "tiny.toml", "c.toml");
    let (out, _) = run(dir, &["launch", "c.toml", "--no-run"]);
    assert!(out.status.success(), "{}", text(&out));
    // A link made before: every command on either name refuses it, naming the file.
    std::fs::hard_link(dir.join("c.db"), dir.join("hard.db")).unwrap();
    for db in ["c.db", "hard.db"] {
        for args in [launch_args("c.toml", db), vec!["status", "--db", db], vec!["export", "--db", db]] {
            let (out, took) = run(dir, &args);
            let all = text(&out);
            assert_eq!(out.status.code(), Some(1), "{args:?}: {all}");
            assert!(all.contains("hard links") && all.contains(db), "{args:?}: {all}");
            assert!(took < AT_ONCE, "{args:?} took {took:?}");
        }
    }
    std::fs::remove_file(dir.join("hard.db")).unwrap();
    // A link made while a coordinator runs: the second coordinator is refused.
    let first = spawn(dir, &launch_args("c.toml", "c.db"), Some(SLOW));
    wait_until("a running point", || state(&status(dir, "c.db"), "running") > 0);
    std::fs::hard_link(dir.join("c.db"), dir.join("hard.db")).unwrap();
    let (out, took) = run(dir, &launch_args("c.toml", "hard.db"));
    assert_eq!(out.status.code(), Some(1), "second coordinator through a hard link: {}", text(&out));
    assert!(took < AT_ONCE);
    std::fs::remove_file(dir.join("hard.db")).unwrap();
    wait(first, "the first launch");
    let got = results(dir, "c.db");
    assert_eq!(got.len(), 4, "every point once: {:?}", got.keys());
    assert_eq!(state(&status(dir, "c.db"), "done"), 4);
}

#[test]
fn an_agent_on_a_sqlite_store_holds_the_launch_lock() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    fixture(dir, "tiny.toml", "c.toml");
    let (out, _) = run(dir, &["launch", "c.toml", "--no-run"]);
    assert!(out.status.success(), "{}", text(&out));
    let agent = spawn(
        dir,
        &["agent", "--db", "c.db", "--campaign", "tiny", "-j", "1", "--checkpoint-seconds", "0.5"],
        Some(SLOW),
    );
    wait_until("the agent's running point", || state(&status(dir, "c.db"), "running") > 0);
    let (out, took) = run(dir, &launch_args("c.toml", "c.db"));
    let all = text(&out);
    assert_eq!(out.status.code(), Some(1), "a launch beside the agent: {all}");
    assert!(all.contains("another coordinator"), "{all}");
    assert!(took < AT_ONCE);
    wait(agent, "the agent");
    let got = results(dir, "c.db");
    assert_eq!(got.len(), 4, "every point once: {:?}", got.keys());
    let s = status(dir, "c.db");
    assert_eq!(state(&s, "done"), 4, "{s}");
}

#[test]
fn percent_escapes_and_url_characters_in_names_are_plain_file_names() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    fixture(dir, "one.toml", "one.toml");
    for db in ["x%41.db", "a:b[1]^|.db", "q?x#y.db"] {
        let (out, _) = run(dir, &launch_args("one.toml", db));
        assert!(out.status.success(), "{db}: {}", text(&out));
        assert!(dir.join(db).is_file(), "{db} not written under its own name: {:?}", tree(dir));
        assert!(dir.join(format!("{db}.d/checkpoints")).is_dir(), "{db}: checkpoints elsewhere: {:?}", tree(dir));
        assert_eq!(results(dir, db).len(), 1, "{db}");
    }
    assert!(!dir.join("xA.db").exists(), "the escape was decoded: {:?}", tree(dir));
    // The default store of a campaign file whose name has a colon.
    fixture(dir, "one.toml", "run-12:30.toml");
    let (out, _) = run(dir, &["launch", "run-12:30.toml", "-j", "1", "--summary-seconds", "0"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out));
    assert_eq!(results(dir, "run-12:30.db").len(), 1);
    let (out, _) = run(dir, &["status", "run-12:30.toml"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out));
}

#[test]
fn devices_pipes_and_badly_spelt_stores_are_refused_at_once_creating_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    fixture(dir, "one.toml", "one.toml");
    let fifo = dir.join("fifo.db");
    let made = Command::new("mkfifo").arg(&fifo).status().is_ok_and(|s| s.success());
    let before = tree(dir);
    let mut stores =
        vec![("/dev/null", "not a regular file"), ("new.db/", "ends with `/`"), ("x\u{1b}y.db", "control")];
    if made {
        stores.push(("fifo.db", "not a regular file"));
    }
    for (db, want) in stores {
        for args in [
            launch_args("one.toml", db),
            vec!["status", "--db", db],
            vec!["export", "--db", db],
            vec!["plan", "one.toml", "--db", db],
            vec!["agent", "--db", db, "--campaign", "one"],
        ] {
            let (out, took) = run(dir, &args);
            let all = text(&out);
            assert_eq!(out.status.code(), Some(1), "{args:?}: {all}");
            assert!(all.contains(want), "{args:?}: {all}");
            assert!(!all.contains("panicked"), "{args:?}: {all}");
            assert!(took < AT_ONCE, "{args:?} took {took:?}");
        }
    }
    assert_eq!(tree(dir), before, "something was created");
    assert!(!Path::new("/dev/null.d").exists());
}

#[test]
fn a_database_of_another_program_is_never_changed() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    fixture(dir, "one.toml", "one.toml");
    let foreign = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/store/foreign.sqlite");
    let original = std::fs::read(&foreign).unwrap();
    std::fs::write(dir.join("app.db"), &original).unwrap();
    let before = tree(dir);
    for args in [
        vec!["status", "--db", "app.db"],
        vec!["export", "--db", "app.db"],
        vec!["fit", "--db", "app.db"],
        vec!["show", "abcd", "--db", "app.db"],
        vec!["plan", "one.toml", "--db", "app.db"],
        vec!["launch", "one.toml", "--db", "app.db", "-j", "1"],
        vec!["agent", "--db", "app.db", "--campaign", "one"],
    ] {
        let (out, took) = run(dir, &args);
        let all = text(&out);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {all}");
        assert!(all.contains("app.db is not a sweep store"), "{args:?}: {all}");
        assert!(took < AT_ONCE, "{args:?} took {took:?}");
        assert_eq!(std::fs::read(dir.join("app.db")).unwrap(), original, "{args:?} changed the file");
        assert_eq!(tree(dir), before, "{args:?} created files");
    }
}

#[test]
fn a_closed_stderr_or_stdout_ends_the_output_not_the_work() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    fixture(dir, "tiny.toml", "c.toml");
    // stderr closed before the coordinator's first line: it runs every point anyway.
    let mut c = cmd(dir, &launch_args("c.toml", "c.db"));
    let mut child = c.stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap();
    drop(child.stderr.take());
    let st = child.wait().unwrap();
    assert_eq!(st.code(), Some(0), "launch with a closed stderr: {st:?}");
    let s = status(dir, "c.db");
    assert_eq!((state(&s, "done"), state(&s, "running")), (4, 0), "{s}");
    // stdout closed before export writes: exit 0, nothing on stderr.
    for args in [vec!["export", "--format", "json", "--db", "c.db"], vec!["status", "--db", "c.db"]] {
        let mut child = cmd(dir, &args).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
        drop(child.stdout.take());
        let out = child.wait_with_output().unwrap();
        assert_eq!(out.status.code(), Some(0), "{args:?}: {}", text(&out));
        assert!(out.stderr.is_empty(), "{args:?}: {}", text(&out));
    }
}

#[test]
fn no_spelling_of_a_password_is_ever_shown_or_written() {
    const PW: &str = "S3cretPw";
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    fixture(dir, "one.toml", "one.toml");
    let before = tree(dir);
    let spellings = [
        format!("postgres://u:ab/{PW}@127.0.0.1:1/db"),
        format!("postgres://u:ab?{PW}@127.0.0.1:1/db"),
        format!("'postgres://u:{PW}@127.0.0.1:1/db'"),
        format!("\"postgres://u:{PW}@127.0.0.1:1/db\""),
        format!("\u{feff}postgres://u:{PW}@127.0.0.1:1/db"),
        format!("postgres ://u:{PW}@127.0.0.1:1/db"),
        format!("host=127.0.0.1 port=1 user=u password={PW} dbname=db"),
        format!("postgres://u@127.0.0.1:1/db?password={PW}"),
    ];
    let commands: Vec<Vec<&str>> = vec![
        vec!["status"],
        vec!["export"],
        vec!["plan", "one.toml"],
        vec!["launch", "one.toml", "-j", "1"],
        vec!["launch", "one.toml", "--no-run"],
        vec!["fit"],
        vec!["show", "abcd"],
        vec!["snapshot", "abcd", "--out", "s.vtu"],
        vec!["refine", "one.toml", "--dry-run"],
        vec!["agent", "--campaign", "one"],
        vec!["cancel"],
    ];
    for url in &spellings {
        for args in &commands {
            for via_env in [false, true] {
                let mut c = cmd(dir, args);
                if via_env {
                    c.env("SWEEP_DB", url);
                } else {
                    c.arg("--db").arg(url);
                }
                let t = Instant::now();
                let out = c.output().unwrap();
                let all = text(&out);
                assert!(!all.contains(PW), "{args:?} {url:?} (env {via_env}) printed the password: {all}");
                assert_ne!(out.status.code(), Some(0), "{args:?} {url:?}: {all}");
                assert_ne!(out.status.code(), Some(101), "{args:?} {url:?}: {all}");
                assert!(t.elapsed() < AT_ONCE * 3, "{args:?} {url:?} took {:?}", t.elapsed());
            }
        }
    }
    assert_eq!(tree(dir), before, "a file was created");
}

//! Bad stores, URLs and flags given to the real binary: each fails at once
//! with a clear message and exit 1 (2 for a flag clap rejects), never prints a
//! password, never panics, and creates nothing.

use std::path::Path;
use std::process::{Command, Output};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_sweep");

fn sweep(dir: &Path, args: &[&str]) -> (Output, Duration) {
    let t = Instant::now();
    let out = Command::new(BIN)
        .args(args)
        .current_dir(dir)
        .env_remove("SWEEP_DB")
        .env_remove("SWEEP_CHECKPOINT_SECONDS")
        .env_remove("SWEEP_LEASE_SECONDS")
        .output()
        .expect("run sweep");
    (out, t.elapsed())
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Every entry under `dir`, recursively (to show nothing was created).
fn tree(dir: &Path) -> Vec<String> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        out.push(e.path().strip_prefix(dir).unwrap().display().to_string());
        if e.path().is_dir() {
            out.extend(tree(&e.path()).into_iter().map(|s| format!("{}/{s}", e.file_name().to_string_lossy())));
        }
    }
    out.sort();
    out
}

fn campaign(dir: &Path) -> std::path::PathBuf {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/launch/one.toml");
    let dst = dir.join("one.toml");
    std::fs::copy(src, &dst).unwrap();
    dst
}

#[test]
fn urls_in_any_letter_case_are_never_paths_and_never_shown_with_their_password() {
    let dir = tempfile::tempdir().unwrap();
    let c = campaign(dir.path());
    let before = tree(dir.path());
    for url in [
        "POSTGRES://user:s3cr3t@127.0.0.1:1/db",
        "Postgres://user:s3cr3t@127.0.0.1:1/db",
        " postgres://user:s3cr3t@127.0.0.1:1/db",
        "postgres:/user:s3cr3t@127.0.0.1:1/db",
        "mysql://user:s3cr3t@127.0.0.1:1/db",
    ] {
        for args in [vec!["status", "--db", url], vec!["launch", "--db", url, c.to_str().unwrap()]] {
            let (out, took) = sweep(dir.path(), &args);
            let err = stderr(&out);
            assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
            assert!(!err.contains("s3cr3t"), "{args:?} printed the password: {err}");
            assert!(took < Duration::from_secs(15), "{args:?} took {took:?}: {err}");
        }
    }
    assert_eq!(tree(dir.path()), before, "no file or directory created");
}

#[test]
fn a_directory_a_text_file_or_a_missing_directory_as_store_creates_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let c = campaign(dir.path());
    std::fs::create_dir(dir.path().join("d")).unwrap();
    std::fs::write(dir.path().join("notes.txt"), "not a database\n").unwrap();
    let before = tree(dir.path());
    for (db, want) in
        [("d", "is a directory"), ("notes.txt", "not a SQLite database"), ("no/such/dir/x.db", "does not exist")]
    {
        // (`plan` of a store that does not exist yet lists every point as new.)
        let subs: &[&str] = if db.starts_with("no/") {
            &["launch", "status", "export"]
        } else {
            &["launch", "status", "export", "plan"]
        };
        for &sub in subs {
            let mut args = vec![sub, "--db", db];
            if sub == "launch" || sub == "plan" {
                args.push(c.to_str().unwrap());
            }
            let (out, took) = sweep(dir.path(), &args);
            let err = stderr(&out);
            assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
            assert!(err.contains(want) || (sub != "launch" && err.contains("no store at")), "{args:?}: {err}");
            assert!(took < Duration::from_secs(5), "{args:?} took {took:?}");
        }
    }
    assert_eq!(tree(dir.path()), before, "no lock, data directory or database created");
}

#[test]
fn a_corrupted_database_fails_fast_with_the_real_cause() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("s.db");
    tokio::runtime::Runtime::new().unwrap().block_on(async {
        sweep::store::Store::open(&db).await.unwrap().close().await;
    });
    let mut bytes = std::fs::read(&db).unwrap();
    assert!(bytes.len() > 8192, "a store of several pages");
    for b in &mut bytes[100..] {
        *b = 0xA5;
    }
    std::fs::write(&db, &bytes).unwrap();
    for sub in ["status", "export"] {
        let (out, took) = sweep(dir.path(), &[sub, "--db", "s.db"]);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(1), "{sub}: {err}");
        assert!(err.contains("malformed") || err.contains("not a database"), "{sub}: {err}");
        assert!(!err.contains("timed out"), "{sub}: {err}");
        assert!(took < Duration::from_secs(5), "{sub} took {took:?}");
    }
}

#[test]
fn a_closed_postgres_port_fails_fast() {
    let dir = tempfile::tempdir().unwrap();
    let (out, took) = sweep(dir.path(), &["status", "--db", "postgres://u:pw@127.0.0.1:1/db"]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("refused") && !err.contains("timed out"), "{err}");
    assert!(took < Duration::from_secs(5), "took {took:?}");
}

#[test]
fn run_rejects_bad_seconds_and_an_unwritable_output_before_simulating() {
    let dir = tempfile::tempdir().unwrap();
    let job = dir.path().join("job.toml");
    // Long enough that simulating before failing would show in the time taken.
    std::fs::write(&job, "iv = 0.1\nmu_m = 0.4\nn = 50\nlx = 8\nlz = 8\nmax_strain = 50\ne_over_eta_gd = 1e4\n")
        .unwrap();
    for bad in ["nan", "-1", "inf", "1e300"] {
        let flag = format!("--checkpoint-seconds={bad}");
        let (out, _) = sweep(dir.path(), &["run", "job.toml", &flag]);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{bad}: {err}");
        assert!(err.contains("--checkpoint-seconds") && !err.contains("panicked"), "{bad}: {err}");
    }
    std::fs::create_dir(dir.path().join("out")).unwrap();
    for (out_arg, want) in [("out", "is a directory"), ("no/such/r.json", "does not exist")] {
        let (out, took) = sweep(dir.path(), &["run", "job.toml", "-q", "--out", out_arg]);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(1), "{out_arg}: {err}");
        assert!(err.contains(want), "{out_arg}: {err}");
        assert!(took < Duration::from_secs(3), "{out_arg}: failed only after {took:?}");
    }
}

#[test]
fn set_overrides_name_their_key_and_refuse_what_a_job_file_refuses() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("job.toml"), "iv = 0.1\nmu_m = 0.4\nn = 50\nlx = 8\nlz = 8\nmax_strain = 50\n")
        .unwrap();
    for (set, want) in [
        ("n=abc", "--set n:"),
        ("n=100\nmu_m=0.3", "line break"),
        ("seed=3", "--set seed: not allowed"),
        ("mu_m=-1", "--set mu_m:"),
        ("no_such_key=1", "--set no_such_key:"),
    ] {
        let (out, took) = sweep(dir.path(), &["run", "job.toml", "-q", "--set", set]);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(1), "{set:?}: {err}");
        assert!(err.contains(want), "{set:?}: {err}");
        assert!(!err.contains("job.toml"), "{set:?} blames the job file: {err}");
        assert!(took < Duration::from_secs(3), "{set:?}: failed only after {took:?}");
    }
}

#[test]
fn a_json_job_file_with_a_key_twice_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("job.json"), r#"{"iv": 0.1, "mu_m": 0.4, "n": 50, "mu_m": 0.9}"#).unwrap();
    let (out, _) = sweep(dir.path(), &["run", "job.json", "-q"]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("job.json") && err.contains("`mu_m` appears twice"), "{err}");
}

#[test]
fn jobs_beyond_the_machine_are_refused_with_the_allowed_range() {
    let dir = tempfile::tempdir().unwrap();
    let c = campaign(dir.path());
    let before = tree(dir.path());
    for sub in ["launch", "agent"] {
        let mut args = vec![sub, "-j", "100000", "--db", "s.db"];
        if sub == "launch" {
            args.push(c.to_str().unwrap());
        } else {
            args.extend(["--campaign", "one"]);
        }
        let (out, _) = sweep(dir.path(), &args);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{sub}: {err}");
        assert!(err.contains("give 1 to"), "{sub}: {err}");
    }
    assert_eq!(tree(dir.path()), before);
}

/// A point of two million spheres or a million-point campaign starts with a warning that
/// gives the estimate of memory and time (`sweep::campaign::estimate`); a small one has none.
#[test]
fn a_huge_campaign_warns_with_its_estimate() {
    let dir = tempfile::tempdir().unwrap();
    let huge = dir.path().join("huge.toml");
    std::fs::write(
        &huge,
        "version = 1\nname = \"huge\"\n[base]\nn = 2000000\nlx = 400\nlz = 400\n[[block]]\nname = \"a\"\niv = 0.1\n",
    )
    .unwrap();
    let (out, _) = sweep(dir.path(), &["launch", "--no-run", "-j", "1", huge.to_str().unwrap()]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(err.contains("warning: this campaign is large") && err.contains("GB per worker for n = 2000000"), "{err}");
    let small = campaign(dir.path());
    let (out, _) = sweep(dir.path(), &["launch", "--no-run", "-j", "1", "--db", "s.db", small.to_str().unwrap()]);
    assert!(!stderr(&out).contains("warning: this campaign is large"), "{}", stderr(&out));
}

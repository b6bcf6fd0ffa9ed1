//! `sweep run` through the real binary: bad input fails cleanly, naming the
//! file and the key; a tiny job writes its result.

use std::process::Command;

fn sweep() -> Command {
    Command::new(env!("CARGO_BIN_EXE_sweep"))
}

fn job(dir: &std::path::Path, name: &str, text: &str) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn invalid_parameters_exit_non_zero_naming_file_and_key() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        ("phi.toml", "phi = 0.7\n", "phi"),
        ("both.toml", "phi = 0.5\niv = 0.1\n", "iv/phi"),
        ("unknown.toml", "iv = 0.1\nviscosity = 1.0\n", "viscosity"),
        ("stokes.toml", "iv = 0.1\nstokes = -1\n", "stokes"),
        (
            "raw.toml",
            "[raw]\nviscosity = -1e-3\nshear_rate = 1\ndensity = 1000\nradius = 1e-4\nyoungs_modulus = 1e9\npressure = 10\n",
            "raw.viscosity",
        ),
        ("syntax.toml", "iv = = 0.1\n", "syntax.toml"),
        ("le-small.toml", "iv = 0.1\nn = 30\nboundary = \"lees_edwards\"\n", "too few spheres"),
        ("le-small.json", r#"{"phi": 0.5, "n": 30, "boundary": "lees_edwards"}"#, "too few spheres"),
        ("bad.json", r#"{"phi": 0.5, "boundary": "periodic"}"#, "lees_edwards"),
    ];
    for (name, text, key) in cases {
        let p = job(dir.path(), name, text);
        let out = sweep().arg("run").arg(&p).arg("--quiet").output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{name}: {err}");
        assert!(err.contains(name), "{name}: message must name the file: {err}");
        assert!(err.contains(key), "{name}: message must name `{key}`: {err}");
        assert!(!p.with_extension("result.json").exists());
    }
}

#[test]
fn job_file_messages_give_line_key_hint_and_nan_as_nan() {
    let dir = tempfile::tempdir().unwrap();
    let long = "x".repeat(100_000);
    let cases = [
        ("typo.toml", "iv = 0.1\nmu_mm = 0.4\n".to_string(), vec!["typo.toml:2:1", "`mu_mm`", "did you mean `mu_m`"]),
        ("nan.toml", "iv = 0.1\nmu_m = nan\n".to_string(), vec!["nan.toml:2:1", "`mu_m` = NaN", "finite"]),
        ("inf.toml", "iv = inf\n".to_string(), vec!["inf.toml:1:1", "`iv` = inf"]),
        ("range.toml", "iv = 0.1\nn = 50\nmu_m = -3\n".to_string(), vec!["range.toml:3:1", "`mu_m` = -3", "[0, 10]"]),
        (
            "ctl.toml",
            format!("iv = 0.1\nboundary = \"\\u001b[2J{long}\"\n"),
            vec!["ctl.toml:2:1", "\\u{1b}", "characters)"],
        ),
    ];
    for (name, text, wants) in cases {
        let p = job(dir.path(), name, &text);
        let out = sweep().arg("run").arg(&p).arg("--quiet").output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{name}: {err}");
        for w in wants {
            assert!(err.contains(w), "{name}: want `{w}` in: {err}");
        }
        assert!(!err.contains('\u{1b}') && err.len() < 2_000, "{name}: control bytes or a huge value printed: {err}");
        assert!(!err.contains("null") && !err.contains("none"), "{name}: {err}");
    }
    let p = job(dir.path(), "ok.toml", "iv = 0.1\nn = 50\n");
    let out = sweep().arg("run").arg(&p).args(["--quiet", "--set", "mu_m=nan"]).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("--set mu_m=nan") && err.contains("NaN"), "{err}");
}

#[test]
fn a_tiny_job_writes_its_result() {
    let dir = tempfile::tempdir().unwrap();
    let p = job(
        dir.path(),
        "tiny.toml",
        "iv = 0.3\nn = 50\nlx = 8\nlz = 8\ne_over_eta_gd = 1e4\nstokes = 0.02\nmax_strain = 0.4\nsample_strain = 0.01\n",
    );
    let out = sweep().args(["run", "--quiet", "--set", "mu_m=0.5"]).arg(&p).output().unwrap();
    let code = out.status.code();
    assert!(code == Some(0) || code == Some(3), "{}", String::from_utf8_lossy(&out.stderr));
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(p.with_extension("result.json")).unwrap()).unwrap();
    assert_eq!(doc["params"]["mu_m"], 0.5);
    assert_eq!(doc["result"]["model_version"], sim_core::MODEL_VERSION);
    // Standard output is a pipe here: the same document is printed on it.
    let printed: serde_json::Value = serde_json::from_slice(&out.stdout).expect("result JSON on stdout");
    assert_eq!(printed, doc);
    let outcome = doc["result"]["outcome"].as_str().unwrap();
    assert!(["steady", "not_steady", "unstable"].contains(&outcome));
}

#[test]
fn a_tiny_lees_edwards_json_job_writes_its_result() {
    let dir = tempfile::tempdir().unwrap();
    let p = job(
        dir.path(),
        "le.json",
        r#"{"phi": 0.4, "n": 150, "e_over_eta_gd": 1e4, "stokes": 0.02, "max_strain": 0.2, "sample_strain": 0.01}"#,
    );
    let out = sweep().args(["run", "--quiet", "--set", "boundary=lees_edwards"]).arg(&p).output().unwrap();
    let code = out.status.code();
    assert!(code == Some(0) || code == Some(3), "{}", String::from_utf8_lossy(&out.stderr));
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(p.with_extension("result.json")).unwrap()).unwrap();
    assert_eq!(doc["params"]["boundary"], "lees_edwards");
    assert!((doc["result"]["observables"]["phi"]["mean"].as_f64().unwrap() - 0.4).abs() < 1e-9);
    assert_eq!(doc["result"]["observables"]["gamma_dot"]["mean"], 1.0);
}

//! Looking inside runs through the real binary: `sweep run --vtk` writes snapshots that parse
//! back with every field, `sweep snapshot` turns a checkpoint into the same files, `sweep show`
//! draws the figures of a stored point, and `sweep refine` appends a loadable block.

use std::path::Path;
use std::process::Command;

use vtkio::model::{Attribute, DataSet, Piece, Vtk};

fn sweep() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_sweep"));
    c.env_remove("SWEEP_DB").env_remove("SWEEP_CHECKPOINT_SECONDS");
    c
}

fn ok(out: &std::process::Output) -> String {
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "exit {:?}: {err}", out.status.code());
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// (points, cells, point arrays with their lengths, cell arrays with their lengths)
fn read(path: &Path) -> (usize, usize, Vec<(String, usize)>, Vec<(String, usize)>) {
    let vtk = Vtk::import(path).unwrap_or_else(|e| panic!("{} does not parse: {e:?}", path.display()));
    let DataSet::UnstructuredGrid { pieces, .. } = vtk.data else { panic!("not an unstructured grid") };
    let Some(Piece::Inline(p)) = pieces.into_iter().next() else { panic!("no inline piece") };
    let names = |a: &[Attribute]| {
        a.iter()
            .filter_map(|x| match x {
                Attribute::DataArray(d) => Some((d.name.clone(), d.data.len())),
                _ => None,
            })
            .collect::<Vec<_>>()
    };
    (p.points.len() / 3, p.cells.types.len(), names(&p.data.point), names(&p.data.cell))
}

const JOB: &str = "phi = 0.5\nn = 60\nboundary = \"lees_edwards\"\ne_over_eta_gd = 1e4\nstokes = 0.02\n\
max_strain = 0.6\nmin_average_strain = 0.2\ntransient_window = 0.1\nsample_strain = 0.01\n";

#[test]
fn run_writes_snapshots_that_parse_back_with_every_field() {
    let dir = tempfile::tempdir().unwrap();
    let job = dir.path().join("job.toml");
    std::fs::write(&job, JOB).unwrap();
    let vtk = dir.path().join("vtk");
    let out = sweep().args(["run", "--quiet", "--vtk-every", "0.25", "--vtk"]).arg(&vtk).arg(&job).output().unwrap();
    assert!(matches!(out.status.code(), Some(0 | 3)), "{}", String::from_utf8_lossy(&out.stderr));
    // Snapshots at strain 0, 0.25, 0.5 and the last one at the end of the run.
    let pvd = std::fs::read_to_string(vtk.join("run.pvd")).unwrap();
    let n = pvd.matches("spheres.vtu").count();
    assert!(n >= 3, "{n} sphere files indexed:\n{pvd}");
    assert_eq!(pvd.matches("pairs.vtu").count(), n);
    let (points, cells, fields, _) = read(&vtk.join("snap_0001.spheres.vtu"));
    assert_eq!((points, cells), (60, 60), "one point and one vertex per sphere (no plates here)");
    for (name, len) in [
        ("radius", 60),
        ("velocity", 180),
        ("angular_velocity", 180),
        ("kind", 60),
        ("contacts", 60),
        ("stress_contact", 540),
        ("stress_lubrication", 540),
    ] {
        assert!(fields.contains(&(name.to_string(), len)), "{name}×{len} missing from {fields:?}");
    }
    let (_, lines, _, cell_fields) = read(&vtk.join("snap_0001.pairs.vtu"));
    assert!(lines > 60, "a dense packing has more pairs than spheres: {lines}");
    for name in ["normal_force", "contact", "gap"] {
        assert!(cell_fields.contains(&(name.to_string(), lines)), "{name} missing from {cell_fields:?}");
    }
    // Bad input is refused before simulating.
    let file = dir.path().join("afile");
    std::fs::write(&file, "x").unwrap();
    let out = sweep().args(["run", "--quiet", "--vtk"]).arg(&file).arg(&job).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("not a directory"));
    let out = sweep().args(["run", "--quiet", "--vtk-every", "-1", "--vtk"]).arg(&vtk).arg(&job).output().unwrap();
    assert_eq!(out.status.code(), Some(2), "clap rejects a negative strain");
}

#[test]
fn snapshot_of_a_checkpoint_and_show_and_refine_of_a_store() {
    let dir = tempfile::tempdir().unwrap();
    // A checkpoint from an interrupted run: checkpoints every 0.05 s, killed while shearing
    // (its averaging needs 45 strain units, so it cannot end as steady before the kill).
    let job = dir.path().join("long.toml");
    let long = JOB
        .replace("max_strain = 0.6", "max_strain = 50")
        .replace("min_average_strain = 0.2", "min_average_strain = 45");
    std::fs::write(&job, long).unwrap();
    let ckpt = dir.path().join("long.ckpt");
    let mut child = sweep()
        .args(["run", "--quiet", "--checkpoint-seconds", "0.05", "--checkpoint"])
        .arg(&ckpt)
        .arg(&job)
        .spawn()
        .unwrap();
    let t0 = std::time::Instant::now();
    while !ckpt.exists() && t0.elapsed().as_secs() < 120 {
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    std::thread::sleep(std::time::Duration::from_millis(500));
    child.kill().unwrap();
    child.wait().unwrap();
    let out = sweep().arg("snapshot").arg(&ckpt).arg("--out").arg(dir.path().join("s.vtu")).output().unwrap();
    ok(&out);
    let (points, ..) = read(&dir.path().join("s.spheres.vtu"));
    assert_eq!(points, 60);
    let out = sweep().arg("snapshot").arg(&job).arg("--out").arg(dir.path().join("t.vtu")).output().unwrap();
    assert_eq!(out.status.code(), Some(1), "a job file is not a checkpoint");

    // A one-point campaign, then its figures.
    let c = dir.path().join("one.toml");
    std::fs::write(
        &c,
        "version = 1\nname = \"one\"\n[base]\nn = 50\nlx = 8\nlz = 8\nmax_strain = 0.6\ne_over_eta_gd = 1e4\n\
         min_average_strain = 0.2\ntransient_window = 0.1\nsample_strain = 0.01\n[[block]]\nname = \"main\"\n\
         iv = 0.1\nmu_m = 0.4\n",
    )
    .unwrap();
    ok(&sweep().args(["launch", "-j", "1", "--summary-seconds", "0"]).arg(&c).output().unwrap());
    let figs = dir.path().join("figs");
    let out = sweep().args(["show", "iv=0.1"]).arg(&c).arg("--out").arg(&figs).output().unwrap();
    let listed = ok(&out);
    let warned = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(listed.contains("-series.png") && listed.contains("-phi.png"), "{listed}");
    // A point this short may end before its averaging window: then it says so.
    assert!(listed.contains("-profiles.png") || warned.contains("no profiles"), "{listed}\n{warned}");
    for line in listed.lines().filter(|l| l.ends_with(".png")) {
        assert!(std::fs::metadata(line).unwrap().len() > 5000, "{line} is drawn");
    }
    // The averages, named and with their units as declared once in sim-core.
    let table = listed.lines().find(|l| l.ends_with("-observables.txt")).expect("the averages are listed");
    let table = std::fs::read_to_string(table).unwrap();
    assert!(table.lines().any(|l| l.starts_with("mu ") && l.contains("[1]")), "{table}");
    assert!(table.lines().any(|l| l.starts_with("p_p ") && l.contains("[eta*gamma_dot]")), "{table}");
    let out = sweep().args(["show", "iv=0.2"]).arg(&c).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no stored result matches"));

    // refine: one point has no φ_m fit: nothing to propose, the file is unchanged.
    let before = std::fs::read_to_string(&c).unwrap();
    let out = sweep().arg("refine").arg(&c).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(std::fs::read_to_string(&c).unwrap(), before);
}

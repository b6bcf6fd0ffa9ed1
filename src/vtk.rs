//! Snapshots for ParaView: VTK XML unstructured grids (`.vtu`) and a `.pvd` time index.
//!
//! One snapshot is two files:
//! - `<stem>.spheres.vtu`: one `VTK_VERTEX` cell per sphere, with point data
//!   `radius`, `velocity`, `angular_velocity`, `kind` (0 mobile, 1 wall), `contacts`
//!   (asperity contacts of the sphere) and the sphere's share of the virial stress,
//!   `stress_contact` and `stress_lubrication` (9-component tensors, ½ Σ_pairs F ⊗ l over the
//!   sphere's pairs, in the run's unit ηγ̇·a³: divide by a volume to get a stress). In ParaView,
//!   a Glyph filter with a sphere source scaled by `radius` draws the packing.
//! - `<stem>.pairs.vtu`: one `VTK_LINE` cell per listed pair between the two centres, with cell
//!   data `normal_force` (repulsion positive, ηγ̇a²), `contact` (1 when the asperities touch),
//!   `gap` (surface gap, a). A pair across a periodic boundary is drawn from sphere i to the image
//!   of j nearest to i, as an extra point, so no line crosses the cell.
//!
//! A `.pvd` file lists the snapshots of a run with their strain as the time value, so ParaView
//! plays them as a series. Written with the `vtkio` crate (XML, uncompressed, inline binary).

use std::io::Write;
use std::path::{Path, PathBuf};

use sim_core::snapshot::Snapshot;
use vtkio::model::{
    Attribute, Attributes, ByteOrder, CellType, Cells, DataSet, UnstructuredGridPiece, Version, VertexNumbers, Vtk,
};

/// Errors of the VTK output.
#[derive(Debug, thiserror::Error)]
pub enum VtkError {
    /// A file could not be written.
    #[error("cannot write {path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    /// vtkio refused the data set.
    #[error("cannot write {path}: {message}")]
    Vtk { path: PathBuf, message: String },
    /// The arrays of a snapshot have different lengths.
    #[error("snapshot field `{field}` has {got} entries, expected {want}")]
    Shape { field: &'static str, got: usize, want: usize },
}

/// Checks that every per-sphere and per-pair array has one entry per sphere or pair.
pub fn check(snap: &Snapshot) -> Result<(), VtkError> {
    let s = &snap.spheres;
    let n = s.pos.len();
    let stress = s.stress.iter().map(|(f, t)| (f.stress_field(), t.len()));
    for (field, got) in [
        ("radius", s.radius.len()),
        ("velocity", s.vel.len()),
        ("angular_velocity", s.spin.len()),
        ("kind", s.kind.len()),
        ("contacts", s.contacts.len()),
    ]
    .into_iter()
    .chain(stress)
    {
        if got != n {
            return Err(VtkError::Shape { field, got, want: n });
        }
    }
    let p = &snap.pairs;
    let m = p.ends.len();
    for (field, got) in [
        ("branch", p.branch.len()),
        ("normal_force", p.normal_force.len()),
        ("contact", p.contact.len()),
        ("gap", p.gap.len()),
    ] {
        if got != m {
            return Err(VtkError::Shape { field, got, want: m });
        }
    }
    if let Some(bad) = p.ends.iter().flatten().find(|&&e| e as usize >= n) {
        return Err(VtkError::Shape { field: "pair end", got: *bad as usize, want: n });
    }
    Ok(())
}

/// Writes `<stem>.spheres.vtu` and `<stem>.pairs.vtu` in `dir`, and
/// `<stem>.pores.vtu` (tetrahedra with their pressure) when the snapshot has
/// pores; returns the paths.
pub fn write(snap: &Snapshot, dir: &Path, stem: &str) -> Result<Vec<PathBuf>, VtkError> {
    check(snap)?;
    let spheres = dir.join(format!("{stem}.spheres.vtu"));
    let pairs = dir.join(format!("{stem}.pairs.vtu"));
    export(spheres_vtk(snap), &spheres)?;
    export(pairs_vtk(snap), &pairs)?;
    let mut files = vec![spheres, pairs];
    if !snap.pores.tets.is_empty() {
        let pores = dir.join(format!("{stem}.pores.vtu"));
        export(pores_vtk(snap), &pores)?;
        files.push(pores);
    }
    Ok(files)
}

/// The pores as tetrahedra (four points each), the pressure as cell data.
fn pores_vtk(snap: &Snapshot) -> Vtk {
    let t = &snap.pores;
    let m = t.tets.len() as u64;
    let points: Vec<f64> = t.tets.iter().flatten().flatten().copied().collect();
    let cells = Cells {
        cell_verts: VertexNumbers::XML {
            connectivity: (0..4 * m).collect(),
            offsets: (1..=m).map(|k| 4 * k).collect(),
        },
        types: vec![CellType::Tetra; m as usize],
    };
    let cell = vec![Attribute::scalars("pressure", 1).with_data(t.pressure.clone())];
    grid(
        format!("sweep pores, strain {}, step {}", snap.strain, snap.steps),
        points,
        cells,
        Attributes { point: Vec::new(), cell },
    )
}

fn spheres_vtk(snap: &Snapshot) -> Vtk {
    let s = &snap.spheres;
    let n = s.pos.len();
    let points: Vec<f64> = s.pos.iter().flatten().copied().collect();
    let cells = Cells {
        cell_verts: VertexNumbers::XML { connectivity: (0..n as u64).collect(), offsets: (1..=n as u64).collect() },
        types: vec![CellType::Vertex; n],
    };
    let mut point = vec![
        Attribute::scalars("radius", 1).with_data(s.radius.clone()),
        Attribute::vectors("velocity").with_data(flat(&s.vel)),
        Attribute::vectors("angular_velocity").with_data(flat(&s.spin)),
        Attribute::scalars("kind", 1).with_data(s.kind.clone()),
        Attribute::scalars("contacts", 1).with_data(s.contacts.clone()),
    ];
    // One tensor per family of stress parts (sim_core::parts::Family).
    point.extend(s.stress.iter().map(|(f, t)| Attribute::tensors(f.stress_field()).with_data(flat(t))));
    grid(
        format!("sweep spheres, strain {}, step {}", snap.strain, snap.steps),
        points,
        cells,
        Attributes { point, cell: Vec::new() },
    )
}

fn pairs_vtk(snap: &Snapshot) -> Vtk {
    let s = &snap.spheres;
    let p = &snap.pairs;
    // Every sphere is a point; each pair adds the image of j seen from i, so a line never
    // crosses a periodic boundary.
    let mut points: Vec<f64> = s.pos.iter().flatten().copied().collect();
    let n = s.pos.len() as u64;
    let mut connectivity = Vec::with_capacity(2 * p.ends.len());
    for (k, (&[i, _], d)) in p.ends.iter().zip(&p.branch).enumerate() {
        let xi = s.pos[i as usize];
        points.extend([xi[0] + d[0], xi[1] + d[1], xi[2] + d[2]]);
        connectivity.extend([i as u64, n + k as u64]);
    }
    let m = p.ends.len();
    let cells = Cells {
        cell_verts: VertexNumbers::XML { connectivity, offsets: (1..=m as u64).map(|k| 2 * k).collect() },
        types: vec![CellType::Line; m],
    };
    let cell = vec![
        Attribute::scalars("normal_force", 1).with_data(p.normal_force.clone()),
        Attribute::scalars("contact", 1).with_data(p.contact.clone()),
        Attribute::scalars("gap", 1).with_data(p.gap.clone()),
    ];
    grid(
        format!("sweep pairs, strain {}, step {}", snap.strain, snap.steps),
        points,
        cells,
        Attributes { point: Vec::new(), cell },
    )
}

fn flat<const K: usize>(v: &[[f64; K]]) -> Vec<f64> {
    v.iter().flatten().copied().collect()
}

fn grid(title: String, points: Vec<f64>, cells: Cells, data: Attributes) -> Vtk {
    Vtk {
        version: Version::new_xml(1, 0),
        byte_order: ByteOrder::LittleEndian,
        title,
        file_path: None,
        data: DataSet::inline(UnstructuredGridPiece { points: points.into(), cells, data }),
    }
}

fn export(vtk: Vtk, path: &Path) -> Result<(), VtkError> {
    vtk.export(path).map_err(|e| VtkError::Vtk { path: path.to_path_buf(), message: format!("{e:?}") })
}

/// A `.pvd` collection: the snapshots of one run, in strain order.
#[derive(Clone, Debug, Default)]
pub struct Collection {
    entries: Vec<(f64, PathBuf)>,
}

impl Collection {
    /// Adds a written file (path relative to the `.pvd`'s directory) at time `strain`.
    pub fn push(&mut self, strain: f64, file: PathBuf) {
        self.entries.push((strain, file));
    }

    /// Writes the index to `path` (atomically: a temporary file renamed over it).
    pub fn write(&self, path: &Path) -> Result<(), VtkError> {
        let mut text = String::from(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n",
        );
        for (t, f) in &self.entries {
            let part = if f.to_string_lossy().contains(".pairs.") { 1 } else { 0 };
            text.push_str(&format!(
                "    <DataSet timestep=\"{t}\" group=\"\" part=\"{part}\" file=\"{}\"/>\n",
                xml_escape(&f.to_string_lossy())
            ));
        }
        text.push_str("  </Collection>\n</VTKFile>\n");
        let tmp = path.with_extension("pvd.tmp");
        let io = |source| VtkError::Io { path: path.to_path_buf(), source };
        let mut f = std::fs::File::create(&tmp).map_err(io)?;
        f.write_all(text.as_bytes()).map_err(io)?;
        f.sync_all().map_err(io)?;
        std::fs::rename(&tmp, path).map_err(io)
    }
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

#[cfg(test)]
mod tests {
    use super::*;
    use sim_core::parts::Family;
    use sim_core::snapshot::{Pairs, Spheres};
    use vtkio::model::IOBuffer;

    fn two_spheres() -> Snapshot {
        let t = [1.0, 0.5, 0.0, 0.5, 2.0, 0.0, 0.0, 0.0, 3.0];
        Snapshot {
            strain: 0.25,
            steps: 100,
            spheres: Spheres {
                pos: vec![[1.0, 1.0, 1.0], [2.9, 1.0, 1.0], [15.5, 1.0, 1.0]],
                radius: vec![1.0, 0.95, 1.02],
                vel: vec![[0.1, 0.0, 0.0], [-0.1, 0.0, 0.0], [0.0, 0.0, 0.0]],
                spin: vec![[0.0, 0.0, 0.5]; 3],
                kind: vec![0, 0, 1],
                contacts: vec![1, 1, 0],
                stress: vec![(Family::Contact, vec![t; 3]), (Family::Lubrication, vec![[0.0; 9]; 3])],
            },
            pairs: Pairs {
                ends: vec![[0, 1], [0, 2]],
                branch: vec![[1.9, 0.0, 0.0], [-1.5, 0.0, 0.0]],
                normal_force: vec![12.5, 0.3],
                contact: vec![1, 0],
                gap: vec![-0.05, 0.5],
            },
            pores: Default::default(),
        }
    }

    fn piece(path: &Path) -> UnstructuredGridPiece {
        let vtk = Vtk::import(path).expect("the written file parses");
        match vtk.data {
            DataSet::UnstructuredGrid { pieces, .. } => match pieces.into_iter().next() {
                Some(vtkio::model::Piece::Inline(p)) => *p,
                other => panic!("unexpected piece {other:?}"),
            },
            other => panic!("unexpected data set {other:?}"),
        }
    }

    fn array<'a>(attrs: &'a [Attribute], name: &str) -> &'a IOBuffer {
        attrs
            .iter()
            .find_map(|a| match a {
                Attribute::DataArray(d) if d.name == name => Some(&d.data),
                _ => None,
            })
            .unwrap_or_else(|| panic!("no array `{name}`"))
    }

    #[test]
    fn snapshot_files_parse_back_with_every_field() {
        let dir = tempfile::tempdir().unwrap();
        let snap = two_spheres();
        let files = write(&snap, dir.path(), "s0001").unwrap();
        let [sp, pp] = [files[0].clone(), files[1].clone()];
        assert_eq!(files.len(), 2, "no pores, no pores file");

        let p = piece(&sp);
        assert_eq!(p.points.len(), 9, "three points of three coordinates");
        assert_eq!(p.cells.types, vec![CellType::Vertex; 3]);
        for (name, len) in [
            ("radius", 3),
            ("velocity", 9),
            ("angular_velocity", 9),
            ("kind", 3),
            ("contacts", 3),
            ("stress_contact", 27),
            ("stress_lubrication", 27),
        ] {
            assert_eq!(array(&p.data.point, name).len(), len, "{name}");
        }
        let r: Vec<f64> = array(&p.data.point, "radius").clone().into_vec().unwrap();
        assert_eq!(r, snap.spheres.radius);

        let q = piece(&pp);
        assert_eq!(q.cells.types, vec![CellType::Line; 2]);
        assert_eq!(q.points.len(), 3 * (3 + 2), "spheres plus one image end per pair");
        let f: Vec<f64> = array(&q.data.cell, "normal_force").clone().into_vec().unwrap();
        assert_eq!(f, snap.pairs.normal_force);
        // The second pair is drawn to the image of sphere 2 at x = 1 − 1.5, not across the cell.
        let pts: Vec<f64> = q.points.clone().into_vec().unwrap();
        assert_eq!(&pts[12..15], &[-0.5, 1.0, 1.0]);
    }

    #[test]
    fn pores_are_written_as_tetrahedra_with_their_pressure() {
        let dir = tempfile::tempdir().unwrap();
        let mut snap = two_spheres();
        snap.pores.tets = vec![[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]; 2];
        snap.pores.pressure = vec![0.5, -1.5];
        let files = write(&snap, dir.path(), "s0002").unwrap();
        assert_eq!(files.len(), 3);
        let p = piece(&files[2]);
        assert_eq!(p.cells.types, vec![CellType::Tetra; 2]);
        assert_eq!(p.points.len(), 3 * 8);
        let pr: Vec<f64> = array(&p.data.cell, "pressure").clone().into_vec().unwrap();
        assert_eq!(pr, snap.pores.pressure);
    }

    #[test]
    fn a_snapshot_with_ragged_fields_is_refused() {
        let mut snap = two_spheres();
        snap.spheres.radius.pop();
        let dir = tempfile::tempdir().unwrap();
        let err = write(&snap, dir.path(), "bad").unwrap_err().to_string();
        assert!(err.contains("radius") && err.contains("expected 3"), "{err}");
        assert!(std::fs::read_dir(dir.path()).unwrap().next().is_none(), "nothing written");
    }

    #[test]
    fn collection_lists_both_parts_in_order() {
        let dir = tempfile::tempdir().unwrap();
        let mut c = Collection::default();
        c.push(0.0, "a.spheres.vtu".into());
        c.push(0.0, "a.pairs.vtu".into());
        c.push(0.5, "b.spheres.vtu".into());
        let path = dir.path().join("run.pvd");
        c.write(&path).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(text.matches("<DataSet").count(), 3);
        assert!(text.contains("timestep=\"0.5\" group=\"\" part=\"0\" file=\"b.spheres.vtu\""), "{text}");
        assert!(text.contains("part=\"1\" file=\"a.pairs.vtu\""), "{text}");
    }
}

//! Unit tests of campaign parsing and expansion.

use super::*;

fn p(text: &str) -> Campaign {
    match parse(text, Path::new("t.toml")) {
        Ok(c) => c,
        Err(e) => panic!("{e}"),
    }
}

fn fail(text: &str) -> CampaignError {
    match parse(text, Path::new("t.toml")) {
        Ok(c) => panic!("expected an error, got {} points", c.points.len()),
        Err(e) => e,
    }
}

fn coord(pt: &Point, k: &str) -> f64 {
    pt.coords[k]
}

const HEAD: &str = "version = 1\nname = \"t\"\n";

#[test]
fn grid_is_a_full_product_first_axis_outermost() {
    let c = p(&format!("{HEAD}[[block]]\nname = \"a\"\n[block.grid]\niv = [0.01, 0.1, 1]\nmu_m = [0, 0.5]\n"));
    assert_eq!(c.points.len(), 6);
    let got: Vec<(f64, f64)> = c.points.iter().map(|p| (coord(p, "iv"), coord(p, "mu_m"))).collect();
    assert_eq!(got, [(0.01, 0.0), (0.01, 0.5), (0.1, 0.0), (0.1, 0.5), (1.0, 0.0), (1.0, 0.5)]);
    assert_eq!(c.points[3].params.iv, Some(0.1));
    assert_eq!(c.points[3].params.mu_m, 0.5);
    assert!(c.points.iter().all(|p| p.block == "a" && p.replica == 0));
    assert_eq!(c.settings, Settings { max_attempts: 3, checkpoint_minutes: 5.0, ..Settings::default() });
    assert_eq!(c.version, 1);
    assert_eq!(c.path, Path::new("t.toml"));
}

#[test]
fn zip_pairs_lists_element_by_element() {
    let c = p(&format!(
        "{HEAD}[[block]]\nname = \"a\"\n[block.zip]\niv = [0.001, 0.01]\nmax_strain = [60, 40]\n[block.grid]\nmu_m = [0, 1]\n"
    ));
    let got: Vec<(f64, f64, f64)> =
        c.points.iter().map(|p| (coord(p, "iv"), p.params.max_strain, coord(p, "mu_m"))).collect();
    assert_eq!(got, [(0.001, 60.0, 0.0), (0.001, 60.0, 1.0), (0.01, 40.0, 0.0), (0.01, 40.0, 1.0)]);
}

#[test]
fn explicit_points_and_single_point_blocks() {
    let c = p(&format!(
        "{HEAD}[[block]]\nname = \"a\"\npoints = [{{ iv = 0.01 }}, {{ phi = 0.5, roughness = 0.01 }}]\n\
         [[block]]\nname = \"one\"\niv = 0.3\n"
    ));
    assert_eq!(c.points.len(), 3);
    assert_eq!(c.points[0].params.iv, Some(0.01));
    assert_eq!(c.points[1].params.phi, Some(0.5));
    assert_eq!(c.points[1].params.iv, None);
    assert_eq!(c.points[1].params.roughness, 0.01);
    assert_eq!(c.points[1].coords.len(), 2);
    assert_eq!(c.points[2].block, "one");
    assert!(c.points[2].coords.is_empty());
}

#[test]
fn logspace_and_linspace() {
    let c = p(&format!(
        "{HEAD}[[block]]\nname = \"a\"\n[block.grid]\niv = {{ logspace = [-4, 1, 11] }}\nmu_m = {{ linspace = [0.1, 0.3, 3] }}\n"
    ));
    let ivs: Vec<f64> = c.points.iter().step_by(3).map(|p| coord(p, "iv")).collect();
    assert_eq!(ivs.len(), 11);
    assert_eq!(ivs[0], 1e-4);
    assert_eq!(ivs[2], 1e-3);
    assert_eq!(ivs[1], 0.000316227766017);
    assert_eq!(ivs[10], 10.0);
    let mus: Vec<f64> = c.points[..3].iter().map(|p| coord(p, "mu_m")).collect();
    assert_eq!(mus, [0.1, 0.2, 0.3]);
    // One value: the start.
    let c = p(&format!("{HEAD}[[block]]\nname = \"a\"\niv = 0.1\ngrid.mu_m = {{ linspace = [0.25, 9, 1] }}\n"));
    assert_eq!(c.points.len(), 1);
    assert_eq!(c.points[0].params.mu_m, 0.25);
}

#[test]
fn integer_ranges_round_to_integers() {
    let c = p(&format!("{HEAD}[[block]]\nname = \"a\"\niv = 0.1\ngrid.n = {{ logspace = [2, 3, 3] }}\n"));
    let ns: Vec<usize> = c.points.iter().map(|p| p.params.n).collect();
    assert_eq!(ns, [100, 316, 1000]);
}

#[test]
fn precedence_defaults_base_block_axis() {
    let c = p(&format!(
        "{HEAD}[base]\nstokes = 0.001\nmu_m = 0.1\nroughness = 0.03\n\
         [[block]]\nname = \"a\"\nmu_m = 0.2\nroughness = 0.04\n[block.grid]\niv = [0.1]\nroughness = [0.05]\n"
    ));
    let q = &c.points[0].params;
    assert_eq!(q.polydispersity, sim_core::Params::default().polydispersity); // default
    assert_eq!(q.stokes, 0.001); // base
    assert_eq!(q.mu_m, 0.2); // block over base
    assert_eq!(q.roughness, 0.05); // axis over block over base
}

#[test]
fn replicas_are_outermost_with_distinct_keys_and_seeds() {
    let c = p(&format!("{HEAD}replicas = 2\n[[block]]\nname = \"a\"\ngrid.iv = [0.1, 1]\n[[block]]\nname = \"b\"\nreplicas = 1\niv = 0.5\n"));
    let got: Vec<(u32, f64)> = c.points[..4].iter().map(|p| (p.replica, coord(p, "iv"))).collect();
    assert_eq!(got, [(0, 0.1), (0, 1.0), (1, 0.1), (1, 1.0)]);
    assert_eq!(c.points.len(), 5);
    assert_ne!(c.points[0].key, c.points[2].key);
    assert_ne!(c.points[0].params.seed, c.points[2].params.seed);
    for pt in &c.points {
        assert_eq!(pt.key, point_key(&pt.params, pt.replica));
        assert_eq!(pt.params.seed, seed_from_key(&pt.key));
    }
}

#[test]
fn keys_do_not_depend_on_spelling_order_or_threads() {
    let a = p(&format!("{HEAD}[base]\nlx = 30\nthreads = 1\n[[block]]\nname = \"a\"\nmu_m = 0.4\niv = 1e-2\n"));
    let b = p(&format!("{HEAD}[base]\nthreads = 2\n[[block]]\nname = \"other\"\niv = 0.010\nlx = 30.0\n"));
    assert_eq!(a.points[0].key, b.points[0].key);
    assert_eq!(a.points[0].params.seed, b.points[0].params.seed);
    assert_eq!(b.points[0].params.threads, 2);
}

#[test]
fn settings_are_read() {
    let c = p(&format!("{HEAD}max_attempts = 5\ncheckpoint_minutes = 0.5\n[[block]]\nname = \"a\"\niv = 1\n"));
    assert_eq!(c.settings, Settings { max_attempts: 5, checkpoint_minutes: 0.5, ..Settings::default() });
}

#[test]
fn order_is_deterministic() {
    let t = format!("{HEAD}[[block]]\nname = \"a\"\n[block.grid]\nmu_m = [0.5, 0]\niv = {{ logspace = [-2, 0, 3] }}\n");
    let a = p(&t);
    let b = p(&t);
    assert_eq!(a, b);
    assert_eq!(coord(&a.points[0], "mu_m"), 0.5);
}

fn invalid(e: &CampaignError) -> (usize, &str, &str) {
    match e {
        CampaignError::Invalid { line, key, allowed, .. } => (*line, key.as_str(), allowed.as_str()),
        other => panic!("not an Invalid error: {other}"),
    }
}

#[test]
fn errors_name_line_key_and_range() {
    let e = fail(&format!("{HEAD}[[block]]\nname = \"a\"\n[block.grid]\niv = [0.1]\nmu_m = [0, -1]\n"));
    let (line, key, allowed) = invalid(&e);
    assert_eq!((line, key), (7, "mu_m"));
    assert!(allowed.contains("[0, 10]"));
    let text = e.to_string();
    assert!(text.starts_with("t.toml:7:1: key `mu_m` = -1: must be in [0, 10]"), "{text}");
    assert!(text.contains("block `a`"), "{text}");
}

#[test]
fn base_errors_point_at_base() {
    let e = fail(&format!("{HEAD}[base]\nstokes = -1\n[[block]]\nname = \"a\"\niv = 1\n"));
    assert_eq!(invalid(&e).0, 4);
    assert_eq!(invalid(&e).1, "stokes");
}

#[test]
fn both_iv_and_phi_names_the_later_key() {
    let e = fail(&format!("{HEAD}[base]\niv = 0.1\n[[block]]\nname = \"a\"\nphi = 0.5\n"));
    let (line, key, allowed) = invalid(&e);
    assert_eq!((line, key), (7, "phi"));
    assert!(allowed.contains("line 4"), "{allowed}");
}

#[test]
fn an_axis_given_twice_is_refused() {
    let e = fail(&format!("{HEAD}[[block]]\nname = \"a\"\ngrid.iv = [1]\nzip.iv = [2]\n"));
    assert_eq!(invalid(&e).0, 6);
    let e = fail(&format!(
        "{HEAD}[[block]]\nname = \"a\"\ngrid.mu_m = [1]\npoints = [{{ iv = 1 }}, {{ iv = 2, mu_m = 3 }}]\n"
    ));
    assert_eq!(invalid(&e).1, "mu_m");
}

#[test]
fn wrong_types_say_what_is_expected() {
    let e = fail(&format!("{HEAD}[base]\nn = 5000.5\n[[block]]\nname = \"a\"\niv = 1\n"));
    assert!(invalid(&e).2.contains("non-negative integer"), "{e}");
    let e = fail(&format!("{HEAD}[base]\nmu_m = \"high\"\n[[block]]\nname = \"a\"\niv = 1\n"));
    assert!(invalid(&e).2.contains("expected a number, found a string"), "{e}");
    let e = fail(&format!("{HEAD}[base]\nmu_m = nan\n[[block]]\nname = \"a\"\niv = 1\n"));
    assert!(invalid(&e).2.contains("finite"), "{e}");
}

#[test]
fn unknown_keys_get_suggestions() {
    let e = fail(&format!("{HEAD}[base]\nmu_n = 0.1\n[[block]]\nname = \"a\"\niv = 1\n"));
    assert!(invalid(&e).2.contains("did you mean `mu_m`"), "{e}");
    let e = fail(&format!("{HEAD}[[block]]\nname = \"a\"\nrgid.iv = 1\n"));
    assert!(invalid(&e).2.contains("did you mean `grid`"), "{e}");
}

#[test]
fn a_misspelt_required_key_is_reported_as_unknown_not_missing() {
    let e = fail("versoin = 1\nname = \"c\"\n[[block]]\nname = \"a\"\niv = 1\n");
    let (line, key, allowed) = invalid(&e);
    assert_eq!((line, key), (1, "versoin"));
    assert!(allowed.contains("unknown key (did you mean `version`?)"), "{e}");
    let e = fail("version = 1\nnmae = \"c\"\n[[block]]\nname = \"a\"\niv = 1\n");
    assert_eq!(invalid(&e).1, "nmae", "{e}");
}

#[test]
fn huge_values_are_cut_and_control_bytes_escaped_in_messages() {
    let name = format!("\\u001b[31m{}", "n".repeat(2_000_000));
    let e = fail(&format!("version = 1\nname = \"{name}\"\n[[block]]\nname = \"a\"\niv = 1\n"));
    let text = e.to_string();
    assert!(
        text.len() < 1_000 && !text.contains('\u{1b}') && text.contains("\\u{1b}"),
        "{}",
        &text[..text.len().min(300)]
    );
}

#[test]
fn seed_cannot_be_set() {
    let e = fail(&format!("{HEAD}[base]\nseed = 3\n[[block]]\nname = \"a\"\niv = 1\n"));
    assert_eq!(invalid(&e).1, "seed");
}

#[test]
fn syntax_errors_have_a_line() {
    let e = fail("version = 1\nname = \"t\"\n[base\n");
    assert!(matches!(e, CampaignError::Syntax { line: 3, .. }), "{e}");
    assert!(e.to_string().starts_with("t.toml:3:"), "{e}");
}

#[test]
fn duplicate_points_across_blocks() {
    let e =
        fail(&format!("{HEAD}[[block]]\nname = \"a\"\ngrid.iv = [0.1, 1]\n[[block]]\nname = \"b\"\ngrid.iv = [1e0]\n"));
    let (line, key, allowed) = invalid(&e);
    assert_eq!((line, key), (8, "iv"));
    assert!(allowed.contains("block `a`") && allowed.contains("line 5"), "{allowed}");
}

#[test]
fn block_names_are_required_and_unique() {
    let e = fail(&format!("{HEAD}[[block]]\niv = 1\n"));
    assert_eq!(invalid(&e).1, "name");
    let e = fail(&format!("{HEAD}[[block]]\nname = \"a\"\niv = 1\n[[block]]\nname = \"a\"\niv = 2\n"));
    assert_eq!(invalid(&e).0, 7);
}

#[test]
fn dates_are_a_wrong_type_not_a_crash() {
    let e = fail(&format!("{HEAD}[base]\nmu_m = 1979-05-27\n[[block]]\nname = \"a\"\niv = 1\n"));
    assert_eq!(e.line(), Some(4), "{e}");
    assert!(e.to_string().contains("a date or time is not a valid value"), "{e}");
}

/// The example at the top of `mod.rs` is a valid campaign.
#[test]
fn documented_example_parses() {
    let src = include_str!("mod.rs");
    let start = src.find("//! ```toml\n").expect("example start") + "//! ```toml\n".len();
    let end = start + src[start..].find("//! ```\n").expect("example end");
    let text: String = src[start..end]
        .lines()
        .map(|l| l.strip_prefix("//! ").or_else(|| l.strip_prefix("//!")).unwrap_or(l))
        .map(|l| format!("{l}\n"))
        .collect();
    let c = p(&text);
    assert_eq!(c.name, "paper");
    assert_eq!(c.points.len(), 110 + 15 + 18 + 2);
    let paired: Vec<_> = c.points.iter().filter(|p| p.block == "paired").collect();
    assert_eq!(paired[0].params.max_strain, 60.0);
    assert_eq!(paired.iter().filter(|p| p.replica == 2).count(), 6);
}

#[test]
fn cluster_table_is_read_and_checked() {
    let c = p(&format!(
        "{HEAD}[cluster]\ncheckpoint_dir = \"ck\"\npartition = \"debug\"\ntime_minutes = 90\ncpus_per_task = 4\n\
         max_concurrent = 8\npack_minutes = 80.5\n[[block]]\nname = \"a\"\niv = 1\n"
    ));
    let k = &c.settings.cluster;
    assert_eq!(k.checkpoint_dir.as_deref(), Some(Path::new("ck")));
    assert_eq!(
        (k.partition.as_deref(), k.time_minutes, k.cpus_per_task, k.max_concurrent, k.pack_minutes),
        (Some("debug"), Some(90.0), Some(4), Some(8), Some(80.5))
    );
    let e = fail(&format!("{HEAD}[cluster]\ncpus_per_tsk = 4\n[[block]]\nname = \"a\"\niv = 1\n"));
    let (line, key, allowed) = invalid(&e);
    assert_eq!((line, key), (4, "cpus_per_tsk"));
    assert!(allowed.contains("cpus_per_task") && allowed.contains("allowed in [cluster]"), "{allowed}");
    let e = fail(&format!("{HEAD}[cluster]\ntime_minutes = 0\n[[block]]\nname = \"a\"\niv = 1\n"));
    assert!(invalid(&e).2.contains("(0, 525600]"), "{e}");
}

#[test]
fn lees_edwards_is_a_text_override_and_enters_the_key() {
    let c = p(&format!(
        "{HEAD}[base]\nn = 1000\n[[block]]\nname = \"le\"\nboundary = \"lees_edwards\"\ngrid.phi = [0.5, 0.55]\n\
         [[block]]\nname = \"walls\"\ngrid.phi = [0.5]\n"
    ));
    assert_eq!(c.points.len(), 3);
    let le = &c.points[0];
    assert_eq!(le.params.boundary, Some(sim_core::BoundaryKind::LeesEdwards));
    assert_eq!(le.coords.keys().collect::<Vec<_>>(), ["phi"]);
    assert!(key::canonical_text(&le.params).contains("boundary=\"lees_edwards\"\n"));
    let walls = &c.points[2];
    assert_eq!(walls.params.boundary, None);
    assert!(!key::canonical_text(&walls.params).contains("boundary"));
    assert_ne!(le.key, walls.key);
}

#[test]
fn explicit_plates_is_the_default_point() {
    // `boundary = "plates"` is the default spelt out: same key, so a duplicate.
    let e = fail(&format!(
        "{HEAD}[[block]]\nname = \"a\"\nphi = 0.5\n[[block]]\nname = \"b\"\nboundary = \"plates\"\nphi = 0.5\n"
    ));
    assert!(invalid(&e).2.contains("duplicate point"), "{e}");
}

#[test]
fn lees_edwards_errors_name_the_key_and_the_allowed_values() {
    let e = fail(&format!("{HEAD}[[block]]\nname = \"a\"\nboundary = \"periodic\"\nphi = 0.5\n"));
    let (line, key, allowed) = invalid(&e);
    assert_eq!((line, key), (5, "boundary"));
    assert!(allowed.contains("`plates`") && allowed.contains("`lees_edwards`"), "{allowed}");
    let e =
        fail(&format!("{HEAD}[[block]]\nname = \"a\"\nphi = 0.5\ngrid.boundary = [\"plates\", \"lees_edwards\"]\n"));
    let (line, key, allowed) = invalid(&e);
    assert_eq!((line, key), (6, "boundary"));
    assert!(allowed.contains("cannot be an axis"), "{allowed}");
    let e = fail(&format!("{HEAD}[[block]]\nname = \"a\"\nboundary = 1\nphi = 0.5\n"));
    assert_eq!(invalid(&e).1, "boundary");
}

#[test]
fn neighbours_is_a_text_override_and_enters_the_key() {
    let c = p(&format!(
        "{HEAD}[base]\nn = 1000\n[[block]]\nname = \"dt\"\nneighbours = \"delaunay\"\ngrid.iv = [0.1, 1]\n\
         [[block]]\nname = \"cut\"\nneighbours = \"cutoff\"\ngrid.iv = [0.1]\n"
    ));
    assert_eq!(c.points.len(), 3);
    let dt = &c.points[0];
    assert_eq!(dt.params.neighbours, Some(sim_core::NeighbourKind::Delaunay));
    assert_eq!(dt.coords.keys().collect::<Vec<_>>(), ["iv"]);
    assert!(key::canonical_text(&dt.params).contains("neighbours=\"delaunay\"\n"));
    // `"cutoff"` is the default spelt out: no line in the canonical text, so the
    // keys of points written before the key existed do not change.
    let cut = &c.points[2];
    assert_eq!(cut.params.neighbours, None);
    assert!(!key::canonical_text(&cut.params).contains("neighbours"));
    assert_ne!(dt.key, cut.key);
    let e = fail(&format!("{HEAD}[[block]]\nname = \"a\"\nneighbours = \"voronoi\"\nphi = 0.5\n"));
    let (line, key, allowed) = invalid(&e);
    assert_eq!((line, key), (5, "neighbours"));
    assert!(allowed.contains("`cutoff`") && allowed.contains("`delaunay`"), "{allowed}");
    let e = fail(&format!("{HEAD}[[block]]\nname = \"a\"\nphi = 0.5\ngrid.neighbours = [\"cutoff\", \"delaunay\"]\n"));
    let (line, key, allowed) = invalid(&e);
    assert_eq!((line, key), (6, "neighbours"));
    assert!(allowed.contains("cannot be an axis"), "{allowed}");
}

/// `warm_start`: chains along `iv` per (replica, other parameters), fixed at
/// expansion; the stopping rules may differ along a chain; the key does not
/// depend on the option (it identifies the physics, not the initial state).
#[test]
fn warm_start_chains_points_along_iv_at_expansion() {
    let grid = "[block.zip]\niv = [0.1, 1, 0.01]\nmax_strain = [20, 10, 30]\n[block.grid]\nmu_m = [0.2, 0.4]\n";
    let cold = p(&format!("{HEAD}[[block]]\nname = \"a\"\nreplicas = 2\n{grid}"));
    let warm = p(&format!("{HEAD}warm_start = true\n[[block]]\nname = \"a\"\nreplicas = 2\n{grid}"));
    let keys = |c: &Campaign| c.points.iter().map(|p| p.key.clone()).collect::<Vec<_>>();
    assert_eq!(keys(&cold), keys(&warm));
    assert!(cold.points.iter().all(|p| p.warm_from.is_none()));
    let find = |c: &Campaign, iv: f64, mu: f64, r: u32| {
        c.points.iter().find(|p| p.params.iv == Some(iv) && p.params.mu_m == mu && p.replica == r).unwrap().clone()
    };
    for r in 0..2 {
        for mu in [0.2, 0.4] {
            assert_eq!(find(&warm, 0.01, mu, r).warm_from, None, "the lowest I_v of a chain runs cold");
            assert_eq!(find(&warm, 0.1, mu, r).warm_from, Some(find(&warm, 0.01, mu, r).key));
            assert_eq!(find(&warm, 1.0, mu, r).warm_from, Some(find(&warm, 0.1, mu, r).key));
        }
    }
    let up = p(&format!("{HEAD}[[block]]\nname = \"a\"\nwarm_start = \"from_lower_iv\"\n{grid}"));
    assert_eq!(up.points, warm.points.iter().filter(|p| p.replica == 0).cloned().collect::<Vec<_>>());
    let down = p(&format!("{HEAD}[[block]]\nname = \"a\"\nwarm_start = \"from_higher_iv\"\n{grid}"));
    assert_eq!(find(&down, 1.0, 0.2, 0).warm_from, None);
    assert_eq!(find(&down, 0.01, 0.2, 0).warm_from, Some(find(&down, 0.1, 0.2, 0).key));
    // A block's `false` overrides the file's `true`.
    let off = p(&format!("{HEAD}warm_start = true\n[[block]]\nname = \"a\"\nwarm_start = false\n{grid}"));
    assert!(off.points.iter().all(|p| p.warm_from.is_none()));
}

#[test]
fn warm_start_refuses_imposed_volume_and_unknown_values() {
    let e = fail(&format!("{HEAD}[[block]]\nname = \"v\"\nwarm_start = true\n[block.grid]\nphi = [0.5, 0.55]\n"));
    let m = e.to_string();
    assert!(m.contains("t.toml:5:1") && m.contains("warm_start") && m.contains("imposed-volume"), "{m}");
    let e = fail(&format!("{HEAD}warm_start = \"down\"\n[[block]]\nname = \"a\"\niv = 0.1\n"));
    assert!(e.to_string().contains("from_higher_iv"), "{e}");
    let e = fail(&format!("{HEAD}[[block]]\nname = \"a\"\nwarm_start = 1\niv = 0.1\n"));
    assert!(e.to_string().contains("wrong type"), "{e}");
}

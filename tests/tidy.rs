//! Tidy checks (as rust-analyzer's `tidy.rs`): ARCHITECTURE.md's rules read
//! from the source, so that they cannot drift from the code.
//!
//! - sim-core: the modules (top-level files and folders of `sim-core/src`)
//!   and their `crate::<module>` references (in `use` lines and paths, outside
//!   comments and `#[cfg(test)] mod tests`) form no cycle, and the layers hold
//!   ([`SIM_CORE_RULES`]);
//! - sweep: `store` imports nothing of `pool`, `fit` nothing of `report`, and
//!   `sim-core` nothing of `sweep`;
//! - `anyhow` and `std::env::var` appear only in the binary's glue
//!   (`src/main.rs`, `src/cli/`): the library modules return typed errors and
//!   take values.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// (module, modules it must not reference): the layers of sim-core.
const SIM_CORE_RULES: &[(&str, &[&str])] = &[
    // The number type and the maths under the laws depend on nothing above them.
    ("real", &["*"]),
    ("fastmath", &["*-real"]),
    // The laws: geometry → pair parameters → laws, over `real` (and the parameter kinds).
    ("laws", &["*-real,fastmath,params"]),
    // Plain state: the particles and the cell, over `real`.
    ("state", &["*-real"]),
    ("rng", &["*"]),
    ("params", &["*"]),
    // Only the driver runs the step; nothing but the crate root uses the driver.
    ("*", &["sim"]),
    ("*-sim", &["step"]),
];

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

/// The code of a file without comments, string contents of doc lines and the
/// unit-test module at its end.
fn code(text: &str) -> String {
    let text = match text.find("#[cfg(test)]\nmod tests") {
        Some(k) => &text[..k],
        None => text,
    };
    let mut out = String::new();
    let mut in_block = false;
    for line in text.lines() {
        let mut l = line;
        if in_block {
            match l.find("*/") {
                Some(k) => {
                    l = &l[k + 2..];
                    in_block = false;
                }
                None => continue,
            }
        }
        if let Some(k) = l.find("/*") {
            in_block = !l[k..].contains("*/");
            l = &l[..k];
        }
        if let Some(k) = l.find("//") {
            l = &l[..k];
        }
        out.push_str(l);
        out.push('\n');
    }
    out
}

/// The identifiers that follow `crate::` in `code`, and those of `use crate::{a, b::c}` groups.
fn crate_refs(code: &str) -> BTreeSet<String> {
    let ident = |s: &str| s.chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect::<String>();
    let mut out = BTreeSet::new();
    for (k, _) in code.match_indices("crate::") {
        // Not `sim_core::…` or `other_crate::…`.
        if k > 0 && code[..k].chars().last().is_some_and(|c| c.is_alphanumeric() || c == '_') {
            continue;
        }
        let rest = &code[k + "crate::".len()..];
        if let Some(group) = rest.strip_prefix('{') {
            let end = group.find('}').unwrap_or(group.len());
            for item in group[..end].split(',') {
                let id = ident(item.trim());
                if !id.is_empty() {
                    out.insert(id);
                }
            }
        } else {
            out.insert(ident(rest));
        }
    }
    out
}

/// The module graph of a crate's `src`: module → modules it references.
/// Names the crate root re-exports (`pub use module::{A, B}`) resolve to their module.
fn graph(src: &Path) -> BTreeMap<String, BTreeSet<String>> {
    let lib = std::fs::read_to_string(src.join("lib.rs")).unwrap();
    let lib = code(&lib);
    let mut modules = BTreeSet::new();
    for l in lib.lines() {
        let l = l.trim();
        for pre in ["pub mod ", "pub(crate) mod ", "mod "] {
            if let Some(m) = l.strip_prefix(pre) {
                modules.insert(m.trim_end_matches(';').to_string());
            }
        }
    }
    let mut reexport: BTreeMap<String, String> = BTreeMap::new();
    for stmt in lib.split(';') {
        let s = stmt.trim();
        if let Some(rest) = s.strip_prefix("pub use ") {
            let (m, items) = rest.split_once("::").unwrap_or((rest, ""));
            for item in items.trim_matches(|c| c == '{' || c == '}').split(',') {
                let name = item.split(" as ").last().unwrap_or("").trim();
                if !name.is_empty() && modules.contains(m) {
                    reexport.insert(name.to_string(), m.to_string());
                }
            }
        }
    }
    let mut files = Vec::new();
    rust_files(src, &mut files);
    let mut g: BTreeMap<String, BTreeSet<String>> = modules.iter().map(|m| (m.clone(), BTreeSet::new())).collect();
    for f in files {
        let rel = f.strip_prefix(src).unwrap();
        let first = rel.components().next().unwrap().as_os_str().to_string_lossy().to_string();
        let module = first.trim_end_matches(".rs").to_string();
        if !modules.contains(&module) {
            continue; // lib.rs, main.rs, bin/
        }
        // Test-only files of a module (declared under #[cfg(test)]).
        let name = rel.file_name().unwrap().to_string_lossy();
        if name == "tests.rs" || name == "textbook.rs" {
            continue;
        }
        let text = std::fs::read_to_string(&f).unwrap();
        for r in crate_refs(&code(&text)) {
            let target = if modules.contains(&r) { Some(r) } else { reexport.get(&r).cloned() };
            if let Some(t) = target.filter(|t| *t != module) {
                g.get_mut(&module).unwrap().insert(t);
            }
        }
    }
    g
}

/// A cycle of `g`, if any (depth-first search).
fn find_cycle(g: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        n: &str,
        g: &BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<String, u8>,
        path: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        state.insert(n.to_string(), 1);
        path.push(n.to_string());
        for m in g.get(n).into_iter().flatten() {
            match state.get(m.as_str()).copied().unwrap_or(0) {
                1 => {
                    let k = path.iter().position(|p| p == m).unwrap();
                    let mut c = path[k..].to_vec();
                    c.push(m.clone());
                    return Some(c);
                }
                0 => {
                    if let Some(c) = visit(m, g, state, path) {
                        return Some(c);
                    }
                }
                _ => {}
            }
        }
        path.pop();
        state.insert(n.to_string(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for n in g.keys() {
        if state.get(n.as_str()).copied().unwrap_or(0) == 0 {
            if let Some(c) = visit(n, g, &mut state, &mut Vec::new()) {
                return Some(c);
            }
        }
    }
    None
}

/// Whether `pattern` (`name`, `*`, or `*-a,b`: every module but a and b) names `m`.
fn names(pattern: &str, m: &str) -> bool {
    match pattern.strip_prefix("*-") {
        Some(except) => !except.split(',').any(|e| e == m),
        None => pattern == "*" || pattern == m,
    }
}

fn violations(g: &BTreeMap<String, BTreeSet<String>>, rules: &[(&str, &[&str])]) -> Vec<String> {
    let mut out = Vec::new();
    for (from, deps) in g {
        for to in deps {
            for (who, forbidden) in rules {
                if names(who, from) && forbidden.iter().any(|f| names(f, to)) {
                    out.push(format!("{from} → {to} (rule: {who} must not use {forbidden:?})"));
                }
            }
        }
    }
    out
}

#[test]
fn sim_core_has_no_module_cycles() {
    let g = graph(&Path::new(ROOT).join("sim-core/src"));
    assert!(g.len() > 15 && g["sim"].contains("step"), "the graph was not read: {g:?}");
    if let Some(c) = find_cycle(&g) {
        panic!("sim-core has a dependency cycle: {}", c.join(" → "));
    }
}

#[test]
fn sim_core_layers_hold() {
    let g = graph(&Path::new(ROOT).join("sim-core/src"));
    let v = violations(&g, SIM_CORE_RULES);
    assert!(v.is_empty(), "sim-core's dependency rules are broken:\n{}", v.join("\n"));
}

#[test]
fn sweep_dependency_directions_hold() {
    let g = graph(&Path::new(ROOT).join("src"));
    let rules: &[(&str, &[&str])] = &[("store", &["pool", "cli"]), ("fit", &["report", "cli"]), ("*-cli", &["cli"])];
    let v = violations(&g, rules);
    assert!(v.is_empty(), "sweep's dependency rules are broken:\n{}", v.join("\n"));
    let mut files = Vec::new();
    rust_files(&Path::new(ROOT).join("sim-core/src"), &mut files);
    for f in files {
        let text = code(&std::fs::read_to_string(&f).unwrap());
        assert!(!text.contains("sweep::"), "{} uses the sweep crate", f.display());
    }
}

/// Rule checks on made-up graphs (the checker itself).
#[test]
fn the_checker_finds_cycles_and_forbidden_directions() {
    let g: BTreeMap<String, BTreeSet<String>> = [("a", vec!["b"]), ("b", vec!["c"]), ("c", vec!["a"]), ("d", vec![])]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v.into_iter().map(String::from).collect()))
        .collect();
    assert_eq!(find_cycle(&g).unwrap(), ["a", "b", "c", "a"]);
    assert_eq!(violations(&g, &[("*-a", &["a"])]).len(), 1);
    assert!(crate_refs("use crate::{a::X, b};\nlet x = crate::c::f(); let y = sim_core::d;").len() == 3);
    assert_eq!(code("x // crate::a\n/* crate::b\n */ y\n"), "x \n\n y\n");
}

#[test]
fn anyhow_and_the_environment_only_in_the_binary_glue() {
    let root = Path::new(ROOT);
    let mut files = Vec::new();
    rust_files(&root.join("src"), &mut files);
    rust_files(&root.join("sim-core/src"), &mut files);
    let mut found = BTreeSet::new();
    for f in &files {
        let rel = f.strip_prefix(root).unwrap().to_string_lossy().replace('\\', "/");
        if rel == "src/main.rs" || rel.starts_with("src/cli/") {
            continue;
        }
        let text = code(&std::fs::read_to_string(f).unwrap());
        for what in ["anyhow", "std::env::var"] {
            if text.contains(what) {
                found.insert((rel.clone(), what));
            }
        }
    }
    assert!(found.is_empty(), "anyhow or std::env::var outside src/cli/ and src/main.rs: {found:?}");
}

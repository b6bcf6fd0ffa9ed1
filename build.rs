//! Records the git revision for result provenance, without running git: the
//! commit is read from `.git/HEAD` and the ref it names (a loose ref file or
//! `packed-refs`; a worktree's `.git` file is followed), and the build reruns
//! only when those files change, not on every edit of the working tree (so
//! uncommitted changes are not flagged in the revision).
use std::path::{Path, PathBuf};

fn read(p: &Path) -> Option<String> {
    std::fs::read_to_string(p).ok().map(|s| s.trim().to_string())
}

/// The git directory of the checkout at `root` (`.git`, or the `gitdir:` of a worktree's `.git` file).
fn git_dir(root: &Path) -> Option<PathBuf> {
    let dot = root.join(".git");
    if dot.is_dir() {
        return Some(dot);
    }
    let text = read(&dot)?;
    let dir = PathBuf::from(text.strip_prefix("gitdir:")?.trim());
    Some(if dir.is_absolute() { dir } else { root.join(dir) })
}

fn main() {
    let root = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").unwrap_or_else(|| ".".into()));
    let mut watch: Vec<PathBuf> = Vec::new();
    let rev = (|| {
        let git = git_dir(&root)?;
        watch.push(git.join("HEAD"));
        let head = read(&git.join("HEAD"))?;
        let Some(name) = head.strip_prefix("ref:").map(str::trim) else { return Some(head) };
        // A worktree keeps its refs in the common directory.
        let common = read(&git.join("commondir")).map(|c| git.join(c)).unwrap_or_else(|| git.clone());
        for dir in [&git, &common] {
            let loose = dir.join(name);
            watch.push(loose.clone());
            if let Some(id) = read(&loose) {
                return Some(id);
            }
        }
        let packed = common.join("packed-refs");
        watch.push(packed.clone());
        read(&packed)?.lines().find_map(|l| l.strip_suffix(name).map(|id| id.trim().to_string()))
    })()
    .filter(|id| id.len() >= 12 && id.chars().all(|c| c.is_ascii_hexdigit()))
    .map(|id| id[..12].to_string())
    .unwrap_or_else(|| "unknown".to_string());
    println!("cargo:rustc-env=SWEEP_GIT_REVISION={rev}");
    println!("cargo:rerun-if-changed=build.rs");
    for p in watch.iter().filter(|p| p.exists()) {
        println!("cargo:rerun-if-changed={}", p.display());
    }
}

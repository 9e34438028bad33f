//! Records the commit this crate's binaries are built from
//! (`VTM_BUILD_COMMIT`: the short hash, `-dirty` when tracked files had
//! changes, or `unknown` outside a git checkout), so that a results file
//! names the code that ran even when the binary was copied away from its
//! checkout for a long evaluation.

use std::path::Path;
use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    // A new commit, a checkout or an edit of any source re-runs this.
    for p in [
        ".git/HEAD",
        ".git/index",
        ".git/refs",
        "services",
        "shared",
        "tests/lab/src",
    ] {
        println!("cargo:rerun-if-changed={}", root.join(p).display());
    }
    let commit = match git(&["rev-parse", "--short", "HEAD"]) {
        Some(head) => {
            let dirty = git(&["status", "--porcelain", "--untracked-files=no"])
                .is_some_and(|s| !s.is_empty());
            if dirty {
                format!("{head}-dirty")
            } else {
                head
            }
        }
        None => "unknown".into(),
    };
    println!("cargo:rustc-env=VTM_BUILD_COMMIT={commit}");
}

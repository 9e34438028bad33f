//! World seeds that sources pin: where a test, example or tool names a
//! generated world, so that no evaluation set draws one of them.
//!
//! Three spellings are found: a world argument `gen:KINDS:SIZES:SEEDS`
//! (`KINDS@garden` too), a generated world's name `gen-KIND-N-sSEED`, and
//! a call `generate(KIND, N, SEED)` or `generate_with(KIND, N, SEED, ..)`
//! whose seed is a number, or a loop variable over a range of numbers in
//! the same file (`for ws in 1..=3`). A seed
//! taken from the command line is not a pin and is not found.

use std::path::Path;
use std::sync::LazyLock;

use regex::Regex;

use super::world_seeds;

/// One place that names generated worlds.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Pin {
    pub file: String,
    /// 1-based.
    pub line: usize,
    /// The text found.
    pub text: String,
    /// The world seeds it names, first and last.
    pub seeds: (u64, u64),
}

static SPEC: LazyLock<Regex> =
    LazyLock::new(|| Regex::new(r"gen:[A-Za-z_,@]+:[0-9,\-]+:[0-9\-]+").expect("a valid pattern"));
static NAME: LazyLock<Regex> =
    LazyLock::new(|| Regex::new(r"gen-[a-z_]+-[0-9]+-s([0-9]+)").expect("a valid pattern"));
static CALL: LazyLock<Regex> = LazyLock::new(|| {
    Regex::new(
        r"\bgenerate(?:_with)?\(\s*[^,()]+,\s*[^,()]+,\s*([A-Za-z_][A-Za-z_0-9]*|[0-9]+)\s*[,)]",
    )
    .expect("a valid pattern")
});

/// The range of loop variable `var` in `text` (`for var in A..=B` or
/// `A..B`), when both ends are numbers.
fn loop_range(text: &str, var: &str) -> Option<(u64, u64)> {
    let re = Regex::new(&format!(
        r"for\s+{}\s+in\s+\(?\s*([0-9]+)\s*\.\.(=?)\s*([0-9]+)",
        regex::escape(var)
    ))
    .ok()?;
    let c = re.captures(text)?;
    let (a, b): (u64, u64) = (c[1].parse().ok()?, c[3].parse().ok()?);
    let b = if &c[2] == "=" { b } else { b.checked_sub(1)? };
    (a <= b).then_some((a, b))
}

/// The pins in one file's `text`.
pub fn scan(file: &str, text: &str) -> Vec<Pin> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let mut pin = |m: &str, seeds: Option<(u64, u64)>| {
            if let Some(seeds) = seeds {
                out.push(Pin {
                    file: file.into(),
                    line: i + 1,
                    text: m.into(),
                    seeds,
                });
            }
        };
        for m in SPEC.find_iter(line) {
            pin(m.as_str(), world_seeds(m.as_str()));
        }
        for c in NAME.captures_iter(line) {
            let seed = c[1].parse().ok();
            pin(&c[0], seed.map(|s| (s, s)));
        }
        for c in CALL.captures_iter(line) {
            let arg = &c[1];
            let seeds = match arg.parse::<u64>() {
                Ok(s) => Some((s, s)),
                Err(_) => loop_range(text, arg),
            };
            pin(&c[0], seeds);
        }
    }
    out
}

/// Every pin in the `.rs` and `.toml` files under `dirs` of `root` (build
/// output directories `target` skipped), files named relative to `root`.
pub fn scan_tree(root: &Path, dirs: &[&str]) -> std::io::Result<Vec<Pin>> {
    let mut out = Vec::new();
    let mut stack: Vec<std::path::PathBuf> = dirs.iter().map(|d| root.join(d)).collect();
    while let Some(p) = stack.pop() {
        if p.is_dir() {
            if p.file_name().is_some_and(|n| n == "target" || n == ".git") {
                continue;
            }
            for e in std::fs::read_dir(&p)? {
                stack.push(e?.path());
            }
        } else if p.extension().is_some_and(|e| e == "rs" || e == "toml") {
            let text = std::fs::read_to_string(&p)?;
            let rel = p.strip_prefix(root).unwrap_or(&p).display().to_string();
            out.extend(scan(&rel, &text));
        }
    }
    out.sort_by(|a, b| (&a.file, a.line).cmp(&(&b.file, b.line)));
    Ok(out)
}

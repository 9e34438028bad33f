//! The size limits of the workspace's sources (issue 32): no source file
//! over 700 lines, none over 500 in `services/explorer` and
//! `services/vision`, no function over 100 lines; tests are exempt. Each
//! offender is named with its file and line. Offenders known when the
//! limits came in were listed in [`KNOWN`]; the last ones are split, and the
//! list stays empty.
//!
//! Tests are the files of a test target (a package's `tests/` directory or
//! the directory of a `[[test]]` path in its manifest), unit-test module
//! files (`tests.rs`, `*_tests.rs`, anything under a `tests/` directory) and
//! the items under `#[cfg(test)]` or `#[test]` in any file. Functions are
//! found by a scan of the source with comments and literals blanked: `fn`,
//! its name, and its body from the first `{` to the brace that closes it.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// Any source file.
const FILE_LIMIT: usize = 700;
/// A source file of these directories.
const STRICT_DIRS: [&str; 2] = ["services/explorer", "services/vision"];
const STRICT_FILE_LIMIT: usize = 500;
/// Any function, lines from `fn` to its closing brace.
const FN_LIMIT: usize = 100;

/// Offenders known when the limits came in, each `file` or `file:fn NAME`:
/// empty since the renderer's loops were split; it must never grow (a listed
/// item within the limits fails the test too, so that it is taken off).
const KNOWN: &[&str] = &[];

/// The directories the packages live in.
const ROOTS: [&str; 4] = ["shared", "services", "launch", "tests"];

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Every `.rs` file under `dir`, build output and `.git` left out.
fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        let name = e.file_name();
        if p.is_dir() {
            if name != "target" && name != ".git" {
                rust_files(&p, out);
            }
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The directories and files of every package's test targets: its
/// `tests/` directory and each `[[test]]` path of its manifest with its
/// modules (the directory of a `main.rs`, the directory `X/` beside `X.rs`).
fn test_targets() -> BTreeSet<PathBuf> {
    let mut manifests = Vec::new();
    for r in ROOTS {
        manifests_under(&root().join(r), &mut manifests);
    }
    let mut out = BTreeSet::new();
    for m in manifests {
        let dir = m.parent().unwrap().to_path_buf();
        out.insert(dir.join("tests"));
        let text = std::fs::read_to_string(&m).unwrap();
        let mut in_test = false;
        for line in text.lines().map(str::trim) {
            if line.starts_with('[') {
                in_test = line == "[[test]]";
            } else if let Some(p) = in_test.then(|| toml_path(line)).flatten() {
                let path = dir.join(p);
                if path.file_name().is_some_and(|n| n == "main.rs") {
                    out.insert(path.parent().unwrap().to_path_buf());
                } else {
                    out.insert(path.with_extension(""));
                    out.insert(path);
                }
            }
        }
    }
    out
}

/// `X` of a manifest line `path = "X"`.
fn toml_path(line: &str) -> Option<&str> {
    let rest = line.strip_prefix("path")?.trim_start().strip_prefix('=')?;
    rest.trim().strip_prefix('"')?.strip_suffix('"')
}

fn manifests_under(dir: &Path, out: &mut Vec<PathBuf>) {
    let m = dir.join("Cargo.toml");
    if m.is_file() {
        out.push(m);
    }
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() && e.file_name() != "target" {
            manifests_under(&p, out);
        }
    }
}

/// Whether `file` is a test: in a test target, or a unit-test module file.
fn is_test_file(file: &Path, targets: &BTreeSet<PathBuf>) -> bool {
    if targets.iter().any(|t| file.starts_with(t)) {
        return true;
    }
    let name = file.file_name().unwrap().to_string_lossy();
    let rel = file.strip_prefix(root()).unwrap_or(file);
    // A `tests` directory below a package's `src/` holds unit-test modules.
    let in_tests_dir = rel
        .components()
        .skip_while(|c| c.as_os_str() != "src")
        .any(|c| c.as_os_str() == "tests");
    name == "tests.rs" || name.ends_with("_tests.rs") || in_tests_dir
}

/// `text` with comments, string, byte-string and char literals blanked to
/// spaces (line breaks kept), so that braces and keywords in them do not
/// count.
fn blank_literals(text: &str) -> Vec<u8> {
    let b = text.as_bytes();
    let mut out = b.to_vec();
    let blank = |out: &mut Vec<u8>, from: usize, to: usize| {
        for c in &mut out[from..to.min(b.len())] {
            if *c != b'\n' {
                *c = b' ';
            }
        }
    };
    let mut i = 0;
    while i < b.len() {
        let rest = &b[i..];
        if rest.starts_with(b"//") {
            let end = rest
                .iter()
                .position(|&c| c == b'\n')
                .map_or(b.len(), |n| i + n);
            blank(&mut out, i, end);
            i = end;
        } else if rest.starts_with(b"/*") {
            let (mut depth, mut j) = (0usize, i);
            while j < b.len() {
                if b[j..].starts_with(b"/*") {
                    depth += 1;
                    j += 2;
                } else if b[j..].starts_with(b"*/") {
                    depth -= 1;
                    j += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    j += 1;
                }
            }
            blank(&mut out, i, j);
            i = j;
        } else if let Some(end) = raw_string_end(b, i) {
            blank(&mut out, i, end);
            i = end;
        } else if b[i] == b'"' {
            let mut j = i + 1;
            while j < b.len() && b[j] != b'"' {
                j += if b[j] == b'\\' { 2 } else { 1 };
            }
            blank(&mut out, i, j + 1);
            i = j + 1;
        } else if b[i] == b'\'' {
            // A char literal ('x', '\n', '\u{..}'), not a lifetime ('a).
            let end = if rest.get(1) == Some(&b'\\') {
                rest.iter()
                    .skip(2)
                    .position(|&c| c == b'\'')
                    .map(|n| i + n + 3)
            } else if rest.get(2) == Some(&b'\'') {
                Some(i + 3)
            } else {
                char_end(text, i)
            };
            match end {
                Some(e) => {
                    blank(&mut out, i, e);
                    i = e;
                }
                None => i += 1,
            }
        } else {
            i += 1;
        }
    }
    out
}

/// The end of a char literal of one multi-byte character at `i`.
fn char_end(text: &str, i: usize) -> Option<usize> {
    let c = text[i + 1..].chars().next()?;
    let e = i + 1 + c.len_utf8();
    (text.as_bytes().get(e) == Some(&b'\'')).then_some(e + 1)
}

/// The end of a raw string (`r"..."`, `r#"..."#`, `br".."`) starting at `i`.
fn raw_string_end(b: &[u8], i: usize) -> Option<usize> {
    let ident_before = i > 0 && (b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_');
    if ident_before {
        return None;
    }
    let mut j = i;
    if b.get(j) == Some(&b'b') {
        j += 1;
    }
    if b.get(j) != Some(&b'r') {
        return None;
    }
    j += 1;
    let hashes = b[j..].iter().take_while(|&&c| c == b'#').count();
    j += hashes;
    if b.get(j) != Some(&b'"') {
        return None;
    }
    let mut close = vec![b'"'];
    close.extend(std::iter::repeat_n(b'#', hashes));
    let body = j + 1;
    b[body..]
        .windows(close.len())
        .position(|w| w == close.as_slice())
        .map(|n| body + n + close.len())
}

/// A function item of a file: its name, first line and length in lines.
#[derive(Debug)]
struct FnItem {
    name: String,
    line: usize,
    lines: usize,
}

/// Whether `b[i..]` starts word `w` (not inside a longer identifier).
fn word_at(b: &[u8], i: usize, w: &[u8]) -> bool {
    let ident = |c: u8| c.is_ascii_alphanumeric() || c == b'_';
    b[i..].starts_with(w)
        && (i == 0 || !ident(b[i - 1]))
        && b.get(i + w.len()).is_none_or(|&c| !ident(c))
}

/// The index of the brace closing the one at `open`.
fn closing(b: &[u8], open: usize) -> usize {
    let mut depth = 0usize;
    for (j, &c) in b.iter().enumerate().skip(open) {
        match c {
            b'{' => depth += 1,
            b'}' => {
                depth -= 1;
                if depth == 0 {
                    return j;
                }
            }
            _ => {}
        }
    }
    b.len()
}

/// The byte ranges of the items under `#[cfg(test)]` or `#[test]`.
fn test_ranges(b: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    for attr in [&b"#[cfg(test)]"[..], b"#[test]"] {
        let mut from = 0;
        while let Some(n) = b[from..].windows(attr.len()).position(|w| w == attr) {
            let at = from + n;
            // The item's body: the first `{` after the attribute, unless a
            // `;` ends the item first (`#[cfg(test)] mod tests;`).
            let open = b[at..].iter().position(|&c| c == b'{' || c == b';');
            if let Some(o) = open.filter(|&o| b[at + o] == b'{') {
                out.push((at, closing(b, at + o)));
            }
            from = at + attr.len();
        }
    }
    out
}

fn line_of(b: &[u8], i: usize) -> usize {
    1 + b[..i].iter().filter(|&&c| c == b'\n').count()
}

/// Every function with a body in `text`, those under test attributes left
/// out.
fn functions(text: &str) -> Vec<FnItem> {
    let b = blank_literals(text);
    let tests = test_ranges(&b);
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        if !word_at(&b, i, b"fn") || tests.iter().any(|&(s, e)| s <= i && i <= e) {
            i += 1;
            continue;
        }
        let name_start = i
            + 2
            + b[i + 2..]
                .iter()
                .take_while(|c| c.is_ascii_whitespace())
                .count();
        let name_len = b[name_start..]
            .iter()
            .take_while(|c| c.is_ascii_alphanumeric() || **c == b'_')
            .count();
        if name_len == 0 {
            // `fn(` of a function pointer type.
            i += 2;
            continue;
        }
        let name = String::from_utf8_lossy(&b[name_start..name_start + name_len]).to_string();
        // The body: the first `{` outside parentheses and brackets, unless a
        // `;` ends the declaration first (a trait method without a body).
        let (mut paren, mut j) = (0i32, name_start + name_len);
        let open = loop {
            match b.get(j) {
                None => break None,
                Some(b'(' | b'[') => paren += 1,
                Some(b')' | b']') => paren -= 1,
                Some(b';') if paren == 0 => break None,
                Some(b'{') if paren == 0 => break Some(j),
                _ => {}
            }
            j += 1;
        };
        if let Some(open) = open {
            let end = closing(&b, open);
            let (line, last) = (line_of(&b, i), line_of(&b, end.min(b.len() - 1)));
            out.push(FnItem {
                name,
                line,
                lines: last - line + 1,
            });
        }
        i = name_start + name_len;
    }
    out
}

/// Every offence of the workspace: `(key, message)`, the key as [`KNOWN`]
/// lists it.
fn offences() -> Vec<(String, String)> {
    let mut files = Vec::new();
    for r in ROOTS {
        rust_files(&root().join(r), &mut files);
    }
    files.sort();
    let targets = test_targets();
    let mut out = Vec::new();
    for f in files.iter().filter(|f| !is_test_file(f, &targets)) {
        let rel = f.strip_prefix(root()).unwrap().display().to_string();
        let text = std::fs::read_to_string(f).unwrap();
        let lines = text.lines().count();
        let strict = STRICT_DIRS
            .iter()
            .any(|d| rel.starts_with(&format!("{d}/")));
        let limit = if strict {
            STRICT_FILE_LIMIT
        } else {
            FILE_LIMIT
        };
        if lines > limit {
            out.push((
                rel.clone(),
                format!("{rel}:1: {lines} lines, over the limit of {limit}"),
            ));
        }
        for func in functions(&text).iter().filter(|f| f.lines > FN_LIMIT) {
            out.push((
                format!("{rel}:fn {}", func.name),
                format!(
                    "{rel}:{}: fn {} is {} lines, over the limit of {FN_LIMIT}",
                    func.line, func.name, func.lines
                ),
            ));
        }
    }
    out
}

#[test]
fn sources_keep_the_size_limits() {
    let found = offences();
    let new: Vec<&str> = found
        .iter()
        .filter(|(k, _)| !KNOWN.contains(&k.as_str()))
        .map(|(_, m)| m.as_str())
        .collect();
    assert!(
        new.is_empty(),
        "over the size limits (split the file or function; tests are exempt):\n{}",
        new.join("\n")
    );
    let gone: Vec<&&str> = KNOWN
        .iter()
        .filter(|k| !found.iter().any(|(f, _)| f == *k))
        .collect();
    assert!(
        gone.is_empty(),
        "now within the limits: take {gone:?} off KNOWN in {}",
        file!()
    );
}

/// The scan itself: a function's lines from `fn` to its closing brace,
/// braces in comments, strings and chars not counted, test items left out.
#[test]
fn the_scan_measures_functions() {
    let src = r####"
fn short() { let s = "}}}"; let c = '}'; }
// fn commented() {
/* fn block() { */
fn long<'a>(x: &'a str) -> [u8; 2] where u8: Copy {
    let r = r#"{"#;
    let f: fn(u8) -> u8 = |v| v;
    if true {
    }
}
trait T { fn declared(&self); fn provided(&self) { } }
#[cfg(test)]
mod tests {
    fn helper() {
    }
}
#[test]
fn a_test() {
}
"####;
    let got: Vec<(String, usize, usize)> = functions(src)
        .into_iter()
        .map(|f| (f.name, f.line, f.lines))
        .collect();
    assert_eq!(
        got,
        [
            ("short".to_string(), 2, 1),
            ("long".to_string(), 5, 6),
            ("provided".to_string(), 11, 1),
        ]
    );
}

/// The file rule: tests of every kind exempt, the lab and libraries not.
#[test]
fn test_files_are_told_from_sources() {
    let targets = test_targets();
    let test = |p: &str| is_test_file(&root().join(p), &targets);
    assert!(test("tests/it/main.rs"));
    assert!(test("tests/truth/explore.rs"));
    assert!(test("tests/workspace/limits.rs"));
    assert!(test("launch/src/tests.rs"));
    assert!(test("services/record/tests/replay_process.rs"));
    assert!(!test("tests/lab/src/stepped.rs"));
    assert!(!test("tests/lab/examples/compare.rs"));
    assert!(!test("services/vision/src/main.rs"));
    assert!(!test("shared/runtime/src/ports.rs"));
}

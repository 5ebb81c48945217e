//! The size gate of issue 16 item 6: no file under `src/` longer than [`MAX_FILE_LINES`] lines and
//! no function longer than [`MAX_FN_LINES`] lines (the style guide's "about 500 lines per file";
//! its 50 per function is the target, 80 the gate), except the ones in [`ALLOWED`], each with its
//! reason. Test functions count too: a long test is as hard to read as a long model.
//!
//! A function's length runs from its `fn` line to the closing brace at the `fn` line's
//! indentation, both included (a one-line function is one line); declarations without a body
//! (`fn f();` in a trait) have none. An entry of [`ALLOWED`] that no longer exceeds its limit is an
//! error too, so that the list only shrinks.

use std::path::{Path, PathBuf};

/// Longest file, lines.
const MAX_FILE_LINES: usize = 500;
/// Longest function, lines (its `fn` line to its closing brace).
const MAX_FN_LINES: usize = 80;

/// Exceptions: a file (`src/a/b.rs`) or a function (`src/a/b.rs::name`), and why.
const ALLOWED: &[(&str, &str)] = &[];

/// Each `.rs` file under `dir` (recursively), sorted.
fn sources(dir: &Path) -> Vec<PathBuf> {
    let mut out = vec![];
    for entry in std::fs::read_dir(dir).expect("readable source folder") {
        let path = entry.expect("folder entry").path();
        if path.is_dir() {
            out.extend(sources(&path));
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
    out.sort();
    out
}

/// The indentation of a line and the function it starts (`fn name`, with any of `pub`,
/// `pub(...)`, `const`, `async`, `unsafe` before it), if it starts one.
fn fn_start(line: &str) -> Option<(usize, &str)> {
    let code = line.trim_start();
    let indent = line.len() - code.len();
    let mut rest = code;
    if let Some(r) = rest.strip_prefix("pub") {
        rest = match r.strip_prefix('(') {
            Some(r) => r.split_once(')')?.1,
            None => r,
        };
        if !rest.starts_with(' ') {
            return None;
        }
        rest = rest.trim_start();
    }
    for qualifier in ["const ", "async ", "unsafe "] {
        if let Some(r) = rest.strip_prefix(qualifier) {
            rest = r.trim_start();
        }
    }
    let rest = rest.strip_prefix("fn ")?.trim_start();
    let end = rest
        .find(|c: char| !(c.is_alphanumeric() || c == '_'))
        .unwrap_or(rest.len());
    (end > 0).then(|| (indent, &rest[..end]))
}

/// The functions of a source text longer than `max` lines: (name, first line (1-based), length).
fn long_functions(text: &str, max: usize) -> Vec<(String, usize, usize)> {
    let lines: Vec<&str> = text.lines().collect();
    let mut out = vec![];
    for (i, line) in lines.iter().enumerate() {
        let Some((indent, name)) = fn_start(line) else {
            continue;
        };
        // The signature ends at the first line ending in `{` (a body) or `;` (no body).
        let Some(sig_end) = (i..lines.len()).find(|&j| {
            let l = lines[j].trim_end();
            l.ends_with('{') || l.ends_with(';') || (l.ends_with('}') && l.contains('{'))
        }) else {
            continue;
        };
        let sig = lines[sig_end].trim_end();
        if sig.ends_with(';') {
            continue;
        }
        let length = if sig.ends_with('}') {
            sig_end - i + 1
        } else {
            let close = (sig_end + 1..lines.len()).find(|&j| {
                let l = lines[j];
                let code = l.trim_start();
                l.len() - code.len() == indent && code.starts_with('}')
            });
            close.map_or(lines.len() - i, |j| j - i + 1)
        };
        if length > max {
            out.push((name.to_owned(), i + 1, length));
        }
    }
    out
}

/// Every file and function over its limit under the crate's `src/`: (allow-list key, what).
fn oversized(root: &Path) -> Vec<(String, String)> {
    let mut out = vec![];
    for path in sources(&root.join("src")) {
        let rel = path
            .strip_prefix(root)
            .expect("under the crate")
            .to_string_lossy()
            .replace('\\', "/");
        let text = std::fs::read_to_string(&path).expect("readable source");
        let n = text.lines().count();
        if n > MAX_FILE_LINES {
            out.push((rel.clone(), format!("{rel}: {n} lines")));
        }
        for (name, line, length) in long_functions(&text, MAX_FN_LINES) {
            out.push((
                format!("{rel}::{name}"),
                format!("{rel}:{line}: fn {name}: {length} lines"),
            ));
        }
    }
    out
}

#[test]
fn no_file_over_500_lines_and_no_function_over_80() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let found = oversized(root);
    let unexpected: Vec<&str> = found
        .iter()
        .filter(|(key, _)| !ALLOWED.iter().any(|(allowed, _)| allowed == key))
        .map(|(_, what)| what.as_str())
        .collect();
    assert!(
        unexpected.is_empty(),
        "over the limit of {MAX_FILE_LINES} lines per file or {MAX_FN_LINES} per function \
         (split it, or add it to ALLOWED with a reason):\n{}",
        unexpected.join("\n")
    );
    let stale: Vec<&str> = ALLOWED
        .iter()
        .filter(|(allowed, _)| !found.iter().any(|(key, _)| key == allowed))
        .map(|(allowed, _)| *allowed)
        .collect();
    assert!(
        stale.is_empty(),
        "in ALLOWED but within the limits now (remove them):\n{}",
        stale.join("\n")
    );
    assert!(
        ALLOWED.iter().all(|(_, reason)| !reason.trim().is_empty()),
        "every exception gives its reason"
    );
}

#[test]
fn the_counter_measures_functions_as_written() {
    let body = "    x += 1;\n".repeat(5);
    let text = format!(
        "fn short() {{}}\n\
         trait T {{\n    fn declared(&self);\n    fn default(&self) {{}}\n}}\n\
         pub(crate) fn long(\n    x: &mut u32,\n) {{\n{body}}}\n\
         impl S {{\n    pub const fn method(&self) -> u32 {{\n        if true {{\n            1\n        }} else {{\n            2\n        }}\n    }}\n}}\n"
    );
    let all = long_functions(&text, 0);
    let lengths: Vec<(&str, usize)> = all.iter().map(|(n, _, l)| (n.as_str(), *l)).collect();
    assert_eq!(
        lengths,
        [("short", 1), ("default", 1), ("long", 9), ("method", 7)],
        "{all:?}"
    );
}

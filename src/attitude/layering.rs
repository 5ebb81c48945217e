//! The layering of `attitude/` (the module docs' list): each module imports only modules before it
//! in [`LAYERS`], so that there is no import cycle; nothing imports `crate::simulate`.

use std::collections::HashMap;
use std::path::Path;

/// The modules of `attitude/`, lowest first (as in the module docs).
const LAYERS: &[&str] = &[
    // 1. the leaves
    "sun_photodiodes",
    "input",
    "settings",
    "request",
    "model",
    "problem",
    "result",
    "analysis",
    "output",
    // 2. the arc fit
    "arc",
    "finish",
    // 3. the global search
    "continuation",
    "search",
    // 4. windows and gap arcs
    "windows",
    "gaps",
    // 5. the entry points
    "fit",
    // 6. the separate arcs of a pass
    "arcs",
];

/// Files of `attitude/` that are no layer: the root (it declares every module) and the tests.
const NOT_LAYERS: &[&str] = &["mod", "tests", "layering"];

/// The source without comment lines and without its `#[cfg(test)] mod tests` (whose `super::` is
/// the module itself).
fn code_of(text: &str) -> String {
    let text = text
        .find("#[cfg(test)]\nmod tests {")
        .map_or(text, |i| &text[..i]);
    text.lines()
        .filter(|l| !l.trim_start().starts_with("//"))
        .collect::<Vec<_>>()
        .join("\n")
}

/// The leading identifier of `s`.
fn ident(s: &str) -> &str {
    let end = s
        .find(|c: char| !(c.is_alphanumeric() || c == '_'))
        .unwrap_or(s.len());
    &s[..end]
}

/// The first segments of the use tree or path at the start of `s` (`a::B`, `{a::B, C}`).
fn heads(s: &str) -> Vec<&str> {
    let Some(inner) = s.strip_prefix('{') else {
        return vec![ident(s)];
    };
    let (mut depth, mut start, mut out) = (0usize, 0usize, vec![]);
    for (i, c) in inner.char_indices() {
        match c {
            '{' => depth += 1,
            '}' if depth == 0 => {
                out.push(ident(inner[start..i].trim_start()));
                break;
            }
            '}' => depth -= 1,
            ',' if depth == 0 => {
                out.push(ident(inner[start..i].trim_start()));
                start = i + 1;
            }
            _ => {}
        }
    }
    out.retain(|h| !h.is_empty());
    out
}

/// The names the root re-exports (`pub use module::{A, B}`) and the module each comes from.
fn reexports(root: &str) -> HashMap<String, String> {
    let code = code_of(root);
    let mut map = HashMap::new();
    for stmt in code.split(';') {
        let Some(path) = stmt.trim_start().strip_prefix("pub use ") else {
            continue;
        };
        let module = ident(path);
        let rest = &path[module.len()..];
        for name in rest.split(|c: char| !(c.is_alphanumeric() || c == '_')) {
            if !name.is_empty() {
                map.insert(name.to_owned(), module.to_owned());
            }
        }
    }
    map
}

/// The attitude modules a file's code names through `prefix` (`super::`, `crate::attitude::`),
/// the root's re-exports resolved to the modules that define them.
fn imports(code: &str, prefix: &str, names: &HashMap<String, String>) -> Vec<String> {
    let mut out = vec![];
    for (i, _) in code.match_indices(prefix) {
        let before = code[..i].chars().next_back();
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_' || c == ':') {
            continue;
        }
        for head in heads(&code[i + prefix.len()..]) {
            if LAYERS.contains(&head) || NOT_LAYERS.contains(&head) {
                out.push(head.to_owned());
            } else if let Some(m) = names.get(head) {
                out.push(m.clone());
            }
        }
    }
    out
}

/// Each file of `dir` (recursively) as (path, text).
fn sources(dir: &Path) -> Vec<(std::path::PathBuf, String)> {
    let mut out = vec![];
    for entry in std::fs::read_dir(dir).expect("attitude sources") {
        let path = entry.expect("entry").path();
        if path.is_dir() {
            out.extend(sources(&path));
        } else if path.extension().is_some_and(|e| e == "rs") {
            let text = std::fs::read_to_string(&path).expect("readable source");
            out.push((path, text));
        }
    }
    out
}

/// Every module's imports of the others, per file: (module, file, imported module).
fn edges() -> Vec<(String, String, String)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("src/attitude");
    let root = std::fs::read_to_string(dir.join("mod.rs")).expect("mod.rs");
    let names = reexports(&root);
    let mut out = vec![];
    for (path, text) in sources(&dir) {
        let rel = path.strip_prefix(&dir).expect("under attitude/");
        let top = rel.components().count() == 1;
        let first = rel.components().next().expect("a component");
        let module = Path::new(first.as_os_str())
            .file_stem()
            .expect("a file name")
            .to_string_lossy()
            .into_owned();
        let file = rel.display().to_string();
        let code = code_of(&text);
        if module == "layering" {
            continue;
        }
        assert!(
            !code.contains("crate::simulate"),
            "{file} names the simulator"
        );
        if NOT_LAYERS.contains(&module.as_str()) {
            continue;
        }
        assert!(
            LAYERS.contains(&module.as_str()),
            "{file}: module {module} is in no layer"
        );
        // In a submodule's file, `super::` is its own module and the attitude module is
        // `super::super::`.
        let prefixes: &[&str] = if top {
            &["super::", "crate::attitude::"]
        } else {
            &["super::super::", "crate::attitude::"]
        };
        for prefix in prefixes {
            for to in imports(&code, prefix, &names) {
                out.push((module.clone(), file.clone(), to));
            }
        }
    }
    out
}

#[test]
fn each_module_imports_only_modules_below_it() {
    let rank = |m: &str| LAYERS.iter().position(|l| *l == m);
    let edges = edges();
    // The check finds imports by module path and through the root's re-exports.
    assert!(
        edges.iter().any(|(m, _, to)| m == "fit" && to == "search"),
        "fit imports search"
    );
    assert!(
        edges
            .iter()
            .any(|(m, _, to)| m == "output" && to == "result"),
        "output imports result (super::AttitudeFit)"
    );
    let upward: Vec<String> = edges
        .iter()
        .filter(|(m, _, to)| {
            m != to
                && match (rank(m), rank(to)) {
                    (Some(a), Some(b)) => b > a,
                    _ => true,
                }
        })
        .map(|(_, file, to)| format!("{file} imports {to}"))
        .collect();
    assert!(upward.is_empty(), "imports against the layers: {upward:?}");
}

#[test]
fn use_trees_are_read() {
    assert_eq!(heads("{a::B, c, D}; x"), vec!["a", "c", "D"]);
    assert_eq!(heads("{a::{B, C}, d}"), vec!["a", "d"]);
    assert_eq!(heads("arc::Context;"), vec!["arc"]);
    let names = HashMap::from([("AttitudeFit".to_owned(), "result".to_owned())]);
    let code = "use super::{AttitudeFit, Result};\nlet x = super::fit::f();";
    assert_eq!(imports(code, "super::", &names), vec!["result", "fit"]);
}

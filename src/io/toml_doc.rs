//! Reading TOML input files with errors that name the line and the dotted key: a parsed document
//! that maps byte offsets back to 1-based lines and key paths, and [`decode`], which sorts serde's
//! failures into unknown, missing and wrongly typed keys. Each file format (spacecraft description,
//! scenario) maps a [`TomlFault`] into its own error type.
//!
//! Tables parsed by `toml` carry the span of their header only (`[uv]`, `[[photodiodes]]`), while
//! keys and plain values carry their own spans; so the search visits every node and keeps the
//! deepest one that covers the offset.

use std::ops::Range;

use serde::de::DeserializeOwned;
use toml::Spanned;
use toml::de::{DeTable, DeValue};

/// What is wrong with a TOML input, before a file format names it.
#[derive(Debug, Clone, PartialEq)]
pub enum TomlFaultKind {
    /// Not TOML at all.
    Syntax {
        /// 1-based column.
        column: usize,
        /// The parser's message.
        message: String,
    },
    /// A key the format does not know.
    UnknownKey {
        /// The keys allowed there, as serde lists them.
        expected: String,
    },
    /// A required key is absent.
    MissingKey,
    /// A value of the wrong type.
    WrongType {
        /// serde's message.
        message: String,
    },
}

/// A located TOML failure: line, dotted key and what is wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct TomlFault {
    /// 1-based line (of the table header for a missing key; 1 at the top level).
    pub line: usize,
    /// Dotted key path, e.g. `photodiodes[1].normal_body` (empty for a syntax error).
    pub key: String,
    /// What is wrong.
    pub kind: TomlFaultKind,
}

/// Parses `text` as TOML into `T` (whose serde derive should deny unknown fields), returning the
/// located document as well so that later value checks can name their line and key.
pub fn decode<T: DeserializeOwned>(text: &str) -> Result<(Document<'_>, T), TomlFault> {
    let doc = Document::parse(text).map_err(|e| syntax_fault(text, &e))?;
    let value = toml::from_str(text).map_err(|e| decode_fault(&doc, &e))?;
    Ok((doc, value))
}

fn syntax_fault(text: &str, error: &toml::de::Error) -> TomlFault {
    let offset = error.span().map_or(0, |s| s.start).min(text.len());
    let line_start = text.as_bytes()[..offset]
        .iter()
        .rposition(|&b| b == b'\n')
        .map_or(0, |i| i + 1);
    TomlFault {
        line: line_of(text, offset),
        key: String::new(),
        kind: TomlFaultKind::Syntax {
            column: offset - line_start + 1,
            message: error.message().to_owned(),
        },
    }
}

/// Sorts serde's messages into unknown key, missing key and wrong type.
fn decode_fault(doc: &Document<'_>, error: &toml::de::Error) -> TomlFault {
    let span = error.span().unwrap_or(0..0);
    let line = doc.line(span.start);
    let message = error.message();
    if let Some(rest) = message.strip_prefix("unknown field `") {
        let expected = rest
            .split_once("`, expected ")
            .map_or("", |(_, e)| e)
            .to_owned();
        TomlFault {
            line,
            key: doc.key_at(&span),
            kind: TomlFaultKind::UnknownKey { expected },
        }
    } else if let Some(rest) = message.strip_prefix("missing field `") {
        let field = rest.split('`').next().unwrap_or(rest);
        TomlFault {
            line,
            key: child_path(&doc.table_at(&span), field),
            kind: TomlFaultKind::MissingKey,
        }
    } else {
        TomlFault {
            line,
            key: doc.key_at(&span),
            kind: TomlFaultKind::WrongType {
                message: message.to_owned(),
            },
        }
    }
}

/// A parsed document kept for locating errors.
pub struct Document<'i> {
    text: &'i str,
    root: DeTable<'i>,
}

/// What a search may stop on.
#[derive(Clone, Copy, PartialEq)]
enum Target {
    /// Any key or value.
    Any,
    /// Table headers only (where serde reports a missing key).
    Table,
}

impl<'i> Document<'i> {
    /// Parses `text`; a syntax error comes back as `toml`'s own error.
    pub fn parse(text: &'i str) -> Result<Self, toml::de::Error> {
        let root = DeTable::parse(text)?.into_inner();
        Ok(Self { text, root })
    }

    /// The 1-based line of byte `offset`.
    pub fn line(&self, offset: usize) -> usize {
        line_of(self.text, offset)
    }

    /// The dotted path (`photodiodes[1].normal_body`) of the deepest key or value covering `span`;
    /// empty when nothing does.
    pub fn key_at(&self, span: &Range<usize>) -> String {
        search_table(&self.root, span, Target::Any).unwrap_or_default()
    }

    /// The dotted path of the table whose header covers `span`; empty for the top level.
    pub fn table_at(&self, span: &Range<usize>) -> String {
        if span.is_empty() {
            return String::new(); // serde reports a missing top-level key at 0..0
        }
        search_table(&self.root, span, Target::Table).unwrap_or_default()
    }
}

/// The 1-based line of byte `offset` in `text` (offsets past the end count as the last line).
pub fn line_of(text: &str, offset: usize) -> usize {
    let end = offset.min(text.len());
    1 + text.as_bytes()[..end]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
}

fn covers(outer: &Range<usize>, inner: &Range<usize>) -> bool {
    outer.start <= inner.start && inner.end <= outer.end && outer.start < outer.end
}

fn search_table(table: &DeTable<'_>, span: &Range<usize>, target: Target) -> Option<String> {
    for (key, value) in table {
        let name = display_key(key.get_ref());
        if let Some(inner) = search_value(value, span, target) {
            return Some(join(&name, &inner));
        }
        if target == Target::Any && covers(&key.span(), span) {
            return Some(name);
        }
    }
    None
}

/// The path below `value` (empty for `value` itself) when `value` or a child covers `span`.
fn search_value(
    value: &Spanned<DeValue<'_>>,
    span: &Range<usize>,
    target: Target,
) -> Option<String> {
    let deeper = match value.get_ref() {
        DeValue::Table(table) => search_table(table, span, target),
        DeValue::Array(array) => array.iter().enumerate().find_map(|(index, element)| {
            search_value(element, span, target).map(|inner| join(&format!("[{index}]"), &inner))
        }),
        _ => None,
    };
    if deeper.is_some() {
        return deeper;
    }
    let is_table = matches!(value.get_ref(), DeValue::Table(_))
        || matches!(value.get_ref(), DeValue::Array(a) if a.iter().any(|e| matches!(e.get_ref(), DeValue::Table(_))));
    let wanted = target == Target::Any || is_table;
    (wanted && covers(&value.span(), span)).then(String::new)
}

fn join(head: &str, tail: &str) -> String {
    match tail {
        "" => head.to_owned(),
        t if t.starts_with('[') => format!("{head}{t}"),
        t => format!("{head}.{t}"),
    }
}

/// A key as written in a dotted path: bare when TOML allows it, quoted otherwise.
fn display_key(key: &str) -> String {
    let bare = !key.is_empty()
        && key
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
    if bare {
        key.to_owned()
    } else {
        format!("{key:?}")
    }
}

/// Joins a table path and a key name.
pub fn child_path(table: &str, key: &str) -> String {
    if table.is_empty() {
        key.to_owned()
    } else {
        format!("{table}.{key}")
    }
}

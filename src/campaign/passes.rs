//! Finding a campaign's passes: a folder or a manifest, then ordered by their first sample.
//!
//! - **A folder**: each `*.csv` file in it is a pass named by its stem, and each subfolder holding a
//!   `telemetry.csv` (as `calval simulate` writes) a pass named by the subfolder.
//! - **A CSV manifest** (`*.csv` file): header `pass,telemetry` and optionally `tle`; paths relative
//!   to the manifest's folder; an empty `tle` cell is the spacecraft file's `[orbit] tle`.
//! - **A TOML manifest** (`*.toml` file): `[[pass]]` tables with `name`, `telemetry` and optionally
//!   `tle`, paths as in the CSV.
//!
//! Names must be unique (ignoring case) and made of letters, digits, `-`, `_` and `.` (each is a folder of the
//! campaign). Passes are ordered by the time of their first data row (read from the time column);
//! one whose time cannot be read goes last, and its calibration reports why.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::{CampaignError, Result};
use crate::time::Epoch;

/// One pass to calibrate.
#[derive(Debug, Clone, PartialEq)]
pub struct PassSpec {
    /// Its name: the folder of its outputs.
    pub name: String,
    /// Its telemetry file.
    pub telemetry: PathBuf,
    /// Its TLE file, if it names one.
    pub tle: Option<PathBuf>,
    /// Its first sample, when readable.
    pub start: Option<Epoch>,
    /// Its line in a CSV manifest (0: a folder's pass, or a TOML manifest's).
    pub line: usize,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TomlManifest {
    pass: Vec<TomlPass>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TomlPass {
    name: String,
    telemetry: PathBuf,
    tle: Option<PathBuf>,
}

fn bad(path: &Path, line: usize, reason: impl Into<String>) -> CampaignError {
    CampaignError::Passes {
        path: path.to_owned(),
        line,
        reason: reason.into(),
    }
}

/// The passes of a folder or manifest, checked and in time order (module doc); `time_column` is the
/// spacecraft's time column.
pub fn find(source: &Path, time_column: &str) -> Result<Vec<PassSpec>> {
    let mut passes = listed(source, time_column)?;
    passes.sort_by(|a, b| match (&a.start, &b.start) {
        (Some(x), Some(y)) => x.cmp(y).then_with(|| a.name.cmp(&b.name)),
        (Some(_), None) => std::cmp::Ordering::Less,
        (None, Some(_)) => std::cmp::Ordering::Greater,
        (None, None) => a.name.cmp(&b.name),
    });
    Ok(passes)
}

/// As [`find`], in the order listed: a manifest's rows, a folder's names sorted (a job array's
/// `--index` counts them from 0).
pub fn listed(source: &Path, time_column: &str) -> Result<Vec<PassSpec>> {
    let mut passes = if source.is_dir() {
        in_folder(source)?
    } else {
        match source.extension().and_then(|e| e.to_str()) {
            Some("csv") => csv_manifest(source)?,
            Some("toml") => toml_manifest(source)?,
            _ => {
                return Err(bad(
                    source,
                    0,
                    "not a folder, nor a manifest (.csv or .toml)",
                ));
            }
        }
    };
    if passes.is_empty() {
        return Err(bad(source, 0, "no pass found"));
    }
    for (k, p) in passes.iter().enumerate() {
        let ok = !p.name.is_empty()
            && !p.name.starts_with('.')
            && p.name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c));
        if !ok {
            return Err(bad(
                source,
                p.line,
                format!("pass name `{}`: use letters, digits, - _ .", p.name),
            ));
        }
        // folders of names that differ only in case are one folder on some file systems
        if passes[..k]
            .iter()
            .any(|q| q.name.eq_ignore_ascii_case(&p.name))
        {
            return Err(bad(
                source,
                p.line,
                format!(
                    "pass name `{}` given twice (names are folders: case is ignored)",
                    p.name
                ),
            ));
        }
    }
    for p in &mut passes {
        p.start = crate::io::telemetry::first_time(&p.telemetry, time_column);
    }
    Ok(passes)
}

fn in_folder(dir: &Path) -> Result<Vec<PassSpec>> {
    let entries = std::fs::read_dir(dir).map_err(|e| bad(dir, 0, format!("cannot read: {e}")))?;
    let mut passes = vec![];
    for entry in entries.flatten() {
        let path = entry.path();
        let name = entry.file_name().to_string_lossy().into_owned();
        if path.is_dir() && path.join("telemetry.csv").is_file() {
            passes.push(spec(name, path.join("telemetry.csv"), None));
        } else if path.is_file() && path.extension().is_some_and(|e| e == "csv") {
            let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned());
            passes.push(spec(stem.unwrap_or(name), path, None));
        }
    }
    passes.sort_by(|a, b| a.name.cmp(&b.name));
    Ok(passes)
}

fn spec(name: String, telemetry: PathBuf, tle: Option<PathBuf>) -> PassSpec {
    PassSpec {
        name,
        telemetry,
        tle,
        start: None,
        line: 0,
    }
}

fn csv_manifest(path: &Path) -> Result<Vec<PassSpec>> {
    let base = path.parent().unwrap_or(Path::new("."));
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_path(path)
        .map_err(|e| bad(path, 0, format!("cannot read: {e}")))?;
    let header = reader
        .headers()
        .map_err(|e| bad(path, 1, e.to_string()))?
        .clone();
    let column = |name: &str| header.iter().position(|h| h == name);
    let (Some(name_at), Some(telemetry_at)) = (column("pass"), column("telemetry")) else {
        return Err(bad(
            path,
            1,
            "the header needs the columns `pass` and `telemetry`",
        ));
    };
    let tle_at = column("tle");
    let mut passes = vec![];
    for (k, record) in reader.records().enumerate() {
        let line = k + 2;
        let record = record.map_err(|e| bad(path, line, e.to_string()))?;
        let cell = |i: usize| record.get(i).unwrap_or("").to_owned();
        let (name, telemetry) = (cell(name_at), cell(telemetry_at));
        if name.is_empty() || telemetry.is_empty() {
            return Err(bad(path, line, "`pass` and `telemetry` must not be empty"));
        }
        let tle = tle_at.map(cell).filter(|t| !t.is_empty());
        passes.push(PassSpec {
            line,
            ..spec(name, base.join(telemetry), tle.map(|t| base.join(t)))
        });
    }
    Ok(passes)
}

fn toml_manifest(path: &Path) -> Result<Vec<PassSpec>> {
    let base = path.parent().unwrap_or(Path::new("."));
    let text =
        std::fs::read_to_string(path).map_err(|e| bad(path, 0, format!("cannot read: {e}")))?;
    let manifest: TomlManifest = toml::from_str(&text).map_err(|e| {
        let line = e
            .span()
            .map_or(0, |s| text[..s.start].matches('\n').count() + 1);
        bad(path, line, e.message().to_owned())
    })?;
    Ok(manifest
        .pass
        .into_iter()
        .map(|p| spec(p.name, base.join(p.telemetry), p.tle.map(|t| base.join(t))))
        .collect())
}

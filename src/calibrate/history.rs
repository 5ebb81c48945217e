//! The calibration document (JSON) and the spacecraft's calibration history.
//!
//! A document is `{"magnetometer": {...}, "pass": {...}, "attitude": {...}}`; the `magnetometer`
//! object is described in [`super::magnetometer`]; `attitude` (written by `calval calibrate`, absent
//! from `calval magcal`'s documents and from those of earlier versions, which stay readable) holds
//! the fit's `status` and the pass's mean body rate `rate_norm_mean_deg_s` with its 1-sigma
//! `rate_norm_sigma_deg_s`, which the damping trend reads. The history of a spacecraft is a folder of such documents (by default
//! `calib/<spacecraft>/history/`), one per pass, named `magcal_<pass start>.json` with the start as
//! `YYYY-MM-DDTHH-MM-SS.sssZ` (no colons, sortable). A file there is never overwritten: a second
//! calibration of the same pass gets a `_2`, `_3`, ... suffix.

use std::io::Write;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::magnetometer::{CalibrationStatus, MagnetometerCalibration};
use crate::time::Epoch;

/// Largest number of same-pass suffixes tried before giving up.
pub const MAX_SAME_PASS_FILES: u32 = 1000;

/// Errors of reading or writing calibration documents.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum HistoryError {
    /// A file could not be read or written.
    #[error("{}: {action}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// `cannot read`, `cannot write`, ...
        action: &'static str,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A document is not valid JSON of the expected shape.
    #[error("{}:{line}:{column}: {reason}", path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// The parser's message.
        reason: String,
    },
    /// Every candidate file name for the pass is taken.
    #[error("{}: {MAX_SAME_PASS_FILES} calibrations of this pass already exist", folder.display())]
    Full {
        /// The history folder.
        folder: PathBuf,
    },
}

/// Result alias of this module.
pub type Result<T> = std::result::Result<T, HistoryError>;

/// Where a calibration comes from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PassInfo {
    /// Spacecraft name.
    pub spacecraft: String,
    /// First sample time (ISO 8601 UTC in the document).
    #[serde(with = "crate::io::iso_time")]
    pub start: Epoch,
    /// Last sample time (ISO 8601 UTC in the document).
    #[serde(with = "crate::io::iso_time")]
    pub end: Epoch,
    /// Telemetry file as given.
    pub telemetry: String,
    /// TLE file as given.
    pub tle: String,
    /// Prior file as given, if any.
    pub prior: Option<String>,
    /// calval version that wrote the document.
    pub calval_version: String,
    /// The passes of a pooled calibration (`calval magcal` with several `--telemetry`), in time
    /// order; empty (and not written) for one pass. `start`, `telemetry` and `tle` above are then
    /// the first pass's, `end` the last one's, and `magnetometer.outliers` index the passes' data
    /// rows one after the other in this order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub pooled: Vec<PooledPass>,
}

/// One pass of a pooled calibration (`pass.pooled[]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PooledPass {
    /// Telemetry file as given.
    pub telemetry: String,
    /// TLE file as given.
    pub tle: String,
    /// First sample time.
    #[serde(with = "crate::io::iso_time")]
    pub start: Epoch,
    /// Last sample time.
    #[serde(with = "crate::io::iso_time")]
    pub end: Epoch,
    /// Data rows of the file.
    pub rows: usize,
}

/// The attitude of a pass, as far as the multi-pass damping trend needs it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PassAttitude {
    /// The fit's status (`converged`, ...).
    pub status: String,
    /// Mean |w| over the pass, deg/s.
    pub rate_norm_mean_deg_s: f64,
    /// Its 1-sigma, deg/s (when known).
    pub rate_norm_sigma_deg_s: Option<f64>,
}

/// The calibration document of one pass.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibrationDocument {
    /// The magnetometer calibration.
    pub magnetometer: MagnetometerCalibration,
    /// The pass it was computed from.
    pub pass: PassInfo,
    /// The pass's attitude (`calval calibrate` only; absent in older documents).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub attitude: Option<PassAttitude>,
    /// True when every magnetometer check of the pass passed, false when one failed or could not be
    /// judged (`calval calibrate` only; absent in `calval magcal` documents and older ones). A
    /// document marked false is kept but never used as a prior.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub magnetometer_validated: Option<bool>,
    /// The pass's final calibration (`calval calibrate` only; absent in `calval magcal` documents
    /// and older ones): see [`crate::calibrate::final_calibration`]. The prior of a later pass is
    /// still `magnetometer`, the magnitude-only estimate it refines.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibration: Option<super::final_calibration::FinalCalibration>,
}

impl CalibrationDocument {
    /// Whether a later pass may take this calibration as its prior: not when the pass's own
    /// magnetometer checks failed (a calibration in the wrong unit, or of a broken sensor, must not
    /// propagate), nor when the calibration did not converge (its values are wherever the solver
    /// stopped: seen at matrix elements of 1e153 on raw counts).
    pub fn usable_as_prior(&self) -> bool {
        self.magnetometer_validated != Some(false)
            && self.magnetometer.status != CalibrationStatus::NotConverged
    }

    /// Pretty JSON with a final newline.
    pub fn to_json(&self) -> String {
        let mut text = serde_json::to_string_pretty(self).expect("plain data always serialises");
        text.push('\n');
        text
    }

    /// Reads a document; errors name the file, line and column.
    pub fn read(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|source| HistoryError::Io {
            path: path.to_owned(),
            action: "cannot read",
            source,
        })?;
        serde_json::from_str(&text).map_err(|e| HistoryError::Json {
            path: path.to_owned(),
            line: e.line(),
            column: e.column(),
            reason: e.to_string(),
        })
    }
}

/// Every calibration document of a history folder, in file-name order (pass start, then the
/// `_2`, `_3`, ... of a pass calibrated again), and the `.json` files that could not be read.
/// A missing folder is an empty history.
pub fn read_folder(folder: &Path) -> (Vec<(PathBuf, CalibrationDocument)>, Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(folder) else {
        return (vec![], vec![]);
    };
    let mut paths: Vec<PathBuf> = entries
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    paths.sort_by_key(|p| order_key(p));
    let (mut docs, mut unreadable) = (vec![], vec![]);
    for p in paths {
        match CalibrationDocument::read(&p) {
            Ok(doc) => docs.push((p, doc)),
            Err(_) => unreadable.push(p),
        }
    }
    (docs, unreadable)
}

/// Sort key of a history file: its stem without the `_k` suffix, then k (1 without one).
fn order_key(path: &Path) -> (String, u32) {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    match stem.rsplit_once('_') {
        Some((head, k)) if k.parse::<u32>().is_ok() => (head.to_owned(), k.parse().unwrap_or(1)),
        _ => (stem, 1),
    }
}

/// The history file stem of a pass starting at `start`: `magcal_2017-10-02T12-02-27.000Z`.
pub fn file_stem(start: &Epoch) -> String {
    format!("magcal_{}", start.to_iso8601_ms().replace(':', "-"))
}

/// Writes `bytes` as a new file in `folder` (created if missing) named after `start`, never replacing
/// an existing file: the content goes to a temporary file first, which is then hard-linked under the
/// final name (which fails if the name exists) and removed. Returns the path written. On error no
/// file is left, nor the folder if this call created it.
pub fn append(folder: &Path, start: &Epoch, bytes: &[u8]) -> Result<PathBuf> {
    let stem = file_stem(start);
    write_new(folder, &stem, bytes, |tmp| {
        link_first_free(folder, &stem, tmp)
    })
}

/// The name [`append`] would give the next document of the pass starting at `start` (the first
/// free one), so that a result can name its history file before the file is written.
pub fn next_name(folder: &Path, start: &Epoch) -> PathBuf {
    let stem = file_stem(start);
    (1..=MAX_SAME_PASS_FILES)
        .map(|k| folder.join(candidate(&stem, k)))
        .find(|p| !p.exists())
        .unwrap_or_else(|| folder.join(candidate(&stem, MAX_SAME_PASS_FILES + 1)))
}

/// Writes `bytes` as the new history file `path` (its folder created if missing), failing when the
/// name is taken; on error no file is left, nor the folder if this call created it.
pub fn append_as(path: &Path, bytes: &[u8]) -> Result<()> {
    let folder = path.parent().unwrap_or(Path::new("."));
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    write_new(folder, &stem, bytes, |tmp| {
        std::fs::hard_link(tmp, path).map_err(|source| HistoryError::Io {
            path: path.to_owned(),
            action: "cannot write",
            source,
        })
    })
}

/// Writes a temporary file in `folder` and hands it to `link`, which names it; cleans up after.
fn write_new<T>(
    folder: &Path,
    stem: &str,
    bytes: &[u8],
    link: impl FnOnce(&Path) -> Result<T>,
) -> Result<T> {
    let mut created = Vec::new();
    crate::io::staging::create_folders(folder, &mut created).map_err(|source| {
        HistoryError::Io {
            path: folder.to_owned(),
            action: "cannot create the folder",
            source,
        }
    })?;
    let tmp = folder.join(format!(".{stem}.{}.tmp", crate::io::unique_suffix()));
    let written = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()
    })();
    let result = match written {
        Ok(()) => link(&tmp),
        Err(source) => Err(HistoryError::Io {
            path: tmp.clone(),
            action: "cannot write",
            source,
        }),
    };
    let _ = std::fs::remove_file(&tmp);
    if result.is_err() {
        for f in created.iter().rev() {
            let _ = std::fs::remove_dir(f);
        }
    }
    result
}

fn candidate(stem: &str, k: u32) -> String {
    if k == 1 {
        format!("{stem}.json")
    } else {
        format!("{stem}_{k}.json")
    }
}

fn link_first_free(folder: &Path, stem: &str, tmp: &Path) -> Result<PathBuf> {
    for k in 1..=MAX_SAME_PASS_FILES {
        let path = folder.join(candidate(stem, k));
        match std::fs::hard_link(tmp, &path) {
            Ok(()) => return Ok(path),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(source) => {
                return Err(HistoryError::Io {
                    path,
                    action: "cannot write",
                    source,
                });
            }
        }
    }
    Err(HistoryError::Full {
        folder: folder.to_owned(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bundled fast tumble's history document (converged, validated).
    fn document() -> CalibrationDocument {
        serde_json::from_str(include_str!(
            "../../fixtures/documents/fast-tumble-2017-08-19/history.json"
        ))
        .unwrap()
    }

    #[test]
    fn a_calibration_that_did_not_converge_or_failed_its_checks_is_no_prior() {
        let mut doc = document();
        assert!(doc.usable_as_prior());
        doc.magnetometer.status = CalibrationStatus::WeaklyObservable;
        assert!(
            doc.usable_as_prior(),
            "a prior fills what the pass leaves weak"
        );
        doc.magnetometer.status = CalibrationStatus::NotConverged;
        assert!(!doc.usable_as_prior());
        let mut doc = document();
        doc.magnetometer_validated = Some(false);
        assert!(!doc.usable_as_prior());
        doc.magnetometer_validated = None;
        assert!(doc.usable_as_prior(), "a magcal document is not validated");
    }

    #[test]
    fn appends_without_overwriting() {
        let dir = tempfile::tempdir().unwrap();
        let folder = dir.path().join("history");
        let t = Epoch::parse_iso8601("2017-10-02T12:02:27Z").unwrap();
        let a = append(&folder, &t, b"first").unwrap();
        let b = append(&folder, &t, b"second").unwrap();
        assert_ne!(a, b);
        assert_eq!(
            a.file_name().unwrap(),
            "magcal_2017-10-02T12-02-27.000Z.json"
        );
        assert_eq!(
            b.file_name().unwrap(),
            "magcal_2017-10-02T12-02-27.000Z_2.json"
        );
        assert_eq!(
            next_name(&folder, &t).file_name().unwrap(),
            "magcal_2017-10-02T12-02-27.000Z_3.json"
        );
        assert!(
            append_as(&a, b"again").is_err(),
            "a taken name is never replaced"
        );
        assert_eq!(std::fs::read(&a).unwrap(), b"first");
        assert_eq!(std::fs::read(&b).unwrap(), b"second");
        assert_eq!(
            std::fs::read_dir(&folder).unwrap().count(),
            2,
            "no temporary file left"
        );
    }

    #[test]
    fn folder_order_puts_recalibrations_after_their_pass() {
        let p = |name: &str| order_key(Path::new(name));
        let mut names = [
            p("magcal_2017-10-02T12-02-27.000Z_10.json"),
            p("magcal_2017-10-02T12-02-27.000Z_2.json"),
            p("magcal_2017-10-02T12-02-27.000Z.json"),
            p("magcal_2017-09-24T10-00-00.000Z.json"),
        ];
        names.sort();
        let ks: Vec<u32> = names.iter().map(|n| n.1).collect();
        assert_eq!(ks, [1, 1, 2, 10]);
        assert!(names[0].0.contains("09-24"));
        let (docs, bad) = read_folder(Path::new("/nonexistent/history"));
        assert!(docs.is_empty() && bad.is_empty());
    }
}

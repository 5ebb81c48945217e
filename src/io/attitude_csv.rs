//! `attitude.csv`, the reconstructed attitude with one row per telemetry sample: written by the
//! attitude reconstruction ([`to_text`]), read by the optical calibration ([`read_attitude`]).
//!
//! ```text
//! time,q1,q2,q3,q0,w_x_deg_s,w_y_deg_s,w_z_deg_s,sigma_deg
//! 2017-08-23T22:05:13.000Z,-0.2,0.1,0.6,0.766,4.0,-3.0,6.0,0.02
//! ```
//!
//! A contract: these columns first, more may follow. UTC time; `q1..q0` the paper's components
//! (scalar last, q0 >= 0 when written) of `q_orb_to_body` ([`crate::frames`]), normalised on
//! reading; the body rate relative to the orbital frame, body axes, deg/s (read and checked, not
//! used by the reader); `sigma_deg` the 1-sigma attitude uncertainty (optional on reading). Columns
//! are found by name (any order, extra columns ignored). The times must be those of the telemetry,
//! row for row (to [`TIME_MATCH_ABS_S`]). Every error names the file and the 1-based line (the
//! header is line 1).

use std::path::{Path, PathBuf};

use nalgebra::UnitQuaternion;
use thiserror::Error;

use crate::frames::from_paper_components;
use crate::time::Epoch;

/// Largest difference between an attitude time and the telemetry time of the same row, s (the
/// files keep milliseconds).
pub const TIME_MATCH_ABS_S: f64 = 5e-4;
/// Smallest norm of the four quaternion components before normalisation.
const QUATERNION_NORM_MIN: f64 = 1e-6;

/// The header written: the columns read, then `sigma_deg`.
pub const ATTITUDE_COLUMNS: &str = "time,q1,q2,q3,q0,w_x_deg_s,w_y_deg_s,w_z_deg_s,sigma_deg";

/// One row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttitudeRow {
    /// UTC time.
    pub time: Epoch,
    /// Paper's (q1, q2, q3, q0) of `q_orb_to_body`.
    pub q_orb_to_body: [f64; 4],
    /// Body rate relative to the orbital frame, body axes, deg/s.
    pub w_rel_body_deg_s: [f64; 3],
    /// 1-sigma attitude uncertainty, deg.
    pub sigma_deg: f64,
}

/// The file's text of the rows.
pub fn to_text(rows: impl ExactSizeIterator<Item = AttitudeRow>) -> String {
    let mut out = String::with_capacity(110 * (rows.len() + 1));
    let _ = write_text(&mut out, rows);
    out
}

/// The file's text of the rows, written into `out` (a file: a long pass's text is not held).
pub fn write_text(
    out: &mut impl std::fmt::Write,
    rows: impl Iterator<Item = AttitudeRow>,
) -> std::fmt::Result {
    out.write_str(ATTITUDE_COLUMNS)?;
    out.write_char('\n')?;
    for r in rows {
        let (q, w) = (r.q_orb_to_body, r.w_rel_body_deg_s);
        writeln!(
            out,
            "{},{:.9},{:.9},{:.9},{:.9},{:.6},{:.6},{:.6},{:.4}",
            r.time.to_iso8601_ms(),
            q[0],
            q[1],
            q[2],
            q[3],
            w[0],
            w[1],
            w[2],
            r.sigma_deg
        )?;
    }
    Ok(())
}

/// The columns the reader needs.
const COLUMNS: [&str; 8] = [
    "time",
    "q1",
    "q2",
    "q3",
    "q0",
    "w_x_deg_s",
    "w_y_deg_s",
    "w_z_deg_s",
];

/// Errors of reading an attitude file.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum AttitudeFileError {
    /// The file could not be read.
    #[error("{}: cannot read: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// Malformed CSV.
    #[error("{}:{line}: malformed CSV: {source}", path.display())]
    Csv {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: u64,
        /// The parser's error.
        source: csv::Error,
    },
    /// A required column is missing from the header.
    #[error("{}:1: missing column `{column}` (expected {})", path.display(), COLUMNS.join(","))]
    MissingColumn {
        /// The file.
        path: PathBuf,
        /// The column.
        column: &'static str,
    },
    /// A cell is empty, not a number, or not a valid time.
    #[error("{}:{line}: column `{column}`: `{found}` is not {expected}", path.display())]
    BadCell {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: u64,
        /// Column name.
        column: &'static str,
        /// The cell.
        found: String,
        /// What it should be.
        expected: &'static str,
    },
    /// The row's time is not the telemetry time of that row (or there are more rows than samples).
    #[error("{}:{line}: time {found} does not match the telemetry time {expected} of row {row}", path.display())]
    TimeMismatch {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: u64,
        /// 0-based data row.
        row: usize,
        /// Time in the file.
        found: String,
        /// Telemetry time (empty past the telemetry's end).
        expected: String,
    },
    /// Fewer rows than telemetry samples.
    #[error("{}: {found} rows, expected one per telemetry sample ({expected})", path.display())]
    RowCount {
        /// The file.
        path: PathBuf,
        /// Rows read.
        found: usize,
        /// Telemetry samples.
        expected: usize,
    },
}

/// Reads the attitude file, checking its times against `telemetry_times`; one attitude per sample.
pub fn read_attitude(
    path: &Path,
    telemetry_times: &[Epoch],
) -> Result<Vec<UnitQuaternion<f64>>, AttitudeFileError> {
    let file = std::fs::File::open(path).map_err(|source| AttitudeFileError::Io {
        path: path.to_owned(),
        source,
    })?;
    let csv_err = |line: u64, source| AttitudeFileError::Csv {
        path: path.to_owned(),
        line,
        source,
    };
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(std::io::BufReader::new(file));
    let header = reader.headers().map_err(|e| csv_err(1, e))?.clone();
    let mut index = [0usize; 8];
    for (slot, column) in index.iter_mut().zip(COLUMNS) {
        *slot = header.iter().position(|h| h == column).ok_or_else(|| {
            AttitudeFileError::MissingColumn {
                path: path.to_owned(),
                column,
            }
        })?;
    }
    let mut out = Vec::with_capacity(telemetry_times.len());
    for (row, record) in reader.records().enumerate() {
        let line = row as u64 + 2;
        let record = record.map_err(|e| csv_err(line, e))?;
        let cells: Vec<&str> = index.iter().map(|&i| record.get(i).unwrap_or("")).collect();
        out.push(parse_row(&cells, path, line, row, telemetry_times)?);
    }
    if out.len() != telemetry_times.len() {
        return Err(AttitudeFileError::RowCount {
            path: path.to_owned(),
            found: out.len(),
            expected: telemetry_times.len(),
        });
    }
    Ok(out)
}

/// One data row (`cells` in [`COLUMNS`] order) at 1-based `line`, 0-based data `row`.
fn parse_row(
    cells: &[&str],
    path: &Path,
    line: u64,
    row: usize,
    telemetry_times: &[Epoch],
) -> Result<UnitQuaternion<f64>, AttitudeFileError> {
    let bad = |c: usize, expected| AttitudeFileError::BadCell {
        path: path.to_owned(),
        line,
        column: COLUMNS[c],
        found: cells[c].to_owned(),
        expected,
    };
    let time = Epoch::parse_iso8601(cells[0]).map_err(|_| bad(0, "an ISO 8601 UTC time"))?;
    let expected = telemetry_times.get(row);
    if expected.is_none_or(|t| time.seconds_since(t).abs() > TIME_MATCH_ABS_S) {
        return Err(AttitudeFileError::TimeMismatch {
            path: path.to_owned(),
            line,
            row,
            found: time.to_iso8601_ms(),
            expected: expected.map(Epoch::to_iso8601_ms).unwrap_or_default(),
        });
    }
    let mut values = [0.0; 7];
    for (c, v) in values.iter_mut().enumerate() {
        *v = cells[c + 1]
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| bad(c + 1, "a finite number"))?;
    }
    let l = [values[0], values[1], values[2], values[3]];
    if l.iter().map(|x| x * x).sum::<f64>().sqrt() < QUATERNION_NORM_MIN {
        return Err(bad(4, "part of a non-zero quaternion"));
    }
    Ok(from_paper_components(l))
}

#[cfg(test)]
mod tests {
    use super::*;

    const Q_TOL: f64 = 1e-12;

    fn times() -> Vec<Epoch> {
        let t0 = Epoch::parse_iso8601("2017-08-23T22:05:13Z").unwrap();
        (0..2)
            .map(|k| t0.add_seconds(f64::from(k)).unwrap())
            .collect()
    }

    fn write(text: &str) -> (tempfile::TempDir, PathBuf) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("attitude.csv");
        std::fs::write(&path, text).unwrap();
        (dir, path)
    }

    const HEADER: &str = "time,q1,q2,q3,q0,w_x_deg_s,w_y_deg_s,w_z_deg_s\n";

    #[test]
    fn reads_paper_components() {
        let text = format!(
            "{HEADER}2017-08-23T22:05:13.000Z,0,0,0,2,0,0,0\n2017-08-23T22:05:14.000Z,-0.2,0.1,0.6,0.766,1,2,3\n"
        );
        let (_d, path) = write(&text);
        let q = read_attitude(&path, &times()).unwrap();
        assert!(q[0].angle().abs() < Q_TOL);
        let back = crate::frames::paper_components(&q[1]);
        let l = nalgebra::Vector4::new(-0.2, 0.1, 0.6, 0.766).normalize();
        for i in 0..4 {
            assert!((back[i] - l[i]).abs() < Q_TOL);
        }
    }

    #[test]
    fn errors_name_file_and_line() {
        let (_d, path) = write(&format!("{HEADER}2017-08-23T22:05:13.000Z,0,0,x,1,0,0,0\n"));
        let e = read_attitude(&path, &times()).unwrap_err().to_string();
        assert!(e.contains("attitude.csv:2: column `q3`"), "{e}");
        let (_d, path) = write(&format!("{HEADER}2017-08-23T22:05:15.000Z,0,0,0,1,0,0,0\n"));
        let e = read_attitude(&path, &times()).unwrap_err().to_string();
        assert!(e.contains("attitude.csv:2: time"), "{e}");
        let (_d, path) = write(&format!("{HEADER}2017-08-23T22:05:13.000Z,0,0,0,1,0,0,0\n"));
        let e = read_attitude(&path, &times()).unwrap_err().to_string();
        assert!(e.contains("1 rows, expected"), "{e}");
        let (_d, path) = write("time,q1,q2,q3,w_x_deg_s,w_y_deg_s,w_z_deg_s\n");
        let e = read_attitude(&path, &times()).unwrap_err().to_string();
        assert!(e.contains("attitude.csv:1: missing column `q0`"), "{e}");
    }
}

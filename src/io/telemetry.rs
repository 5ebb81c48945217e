//! The canonical telemetry CSV, the input of every later command.
//!
//! ```text
//! time,mag_x,mag_y,mag_z,pd1,...,pdN,uv,ir
//! 2017-10-02T12:02:27.000Z,5800.0,-90800.0,-20900.0,12.00,...,830.50,,2210.00
//! ```
//!
//! - Names come from a [`TelemetryColumns`]; the columns may be in any order when read.
//! - `time`: ISO 8601 UTC ([`Epoch::parse_iso8601`]); written with milliseconds and `Z`
//!   ([`Epoch::to_iso8601_ms`]), so times are kept to the millisecond. Rows must be in strictly
//!   increasing time order: a time going backwards is an error, and so is a repeated time with other
//!   values. A row that repeats the previous row exactly (two ground stations delivering one frame)
//!   is dropped and reported ([`ReadReport::duplicate_rows`]).
//! - `mag_*`: magnetometer (sensing) axes, in nT unless the spacecraft file's `[telemetry]
//!   mag_unit` says `uT`, `G` or `counts` (with `mag_nt_per_count`); read into nT, written back in
//!   that unit; photodiodes, `uv`, `ir`: raw counts.
//! - An empty cell is a missing value (`None`); any other cell must be a finite number.
//! - The time, magnetometer and photodiode columns are required. The `uv` and `ir` columns are
//!   optional: a spacecraft without that sensor may leave them out, and they then read as all missing.
//!   The writer always writes both, so every file calval writes has the same layout.
//! - Extra columns are allowed and ignored (their cells are not checked), so telemetry with
//!   housekeeping channels reads as is.
//! - Written numbers have fixed decimals: magnetometer 1 decimal (0.1 nT, far below the 100 nT noise),
//!   counts 2 decimals. Non-finite values are written as empty cells.
//!
//! # Units
//! nT for the magnetometer once read ([`TelemetryColumns::mag_unit`] in the file), counts for the
//! optical sensors.
//!
//! # Frames
//! Magnetometer components in the magnetometer's sensing axes (see [`crate::sensors::magnetometer`]).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use thiserror::Error;

use super::{WriteError, write_atomic};
use crate::spacecraft::TelemetryColumns;
use crate::time::{Epoch, TimeError};

mod read;

/// Whether a telemetry file must have the spacecraft's photodiode columns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum OpticalColumns {
    /// Every photodiode column must be in the header (`calibrate`, `optical`: their absence is a
    /// misnamed column, not a sensor without data).
    #[default]
    Required,
    /// A photodiode column may be absent: read as missing in every row (`magcal`, which uses the
    /// magnetometer only, on a file of magnetometer columns; it alone also reads counts of an
    /// unknown scale, which every other command refuses).
    Optional,
}

/// Errors of reading or writing a telemetry file. Lines are 1-based (the header is line 1).
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum TelemetryError {
    /// The file could not be opened or read.
    #[error("{}: cannot read: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The path is a folder.
    #[error("{}: cannot read: it is a folder, expected a telemetry CSV file", path.display())]
    IsFolder {
        /// The path.
        path: PathBuf,
    },
    /// The CSV itself is malformed (bad quoting, invalid UTF-8).
    #[error("{}:{line}: malformed CSV: {source}", path.display())]
    Csv {
        /// The file.
        path: PathBuf,
        /// Line of the problem (0 when unknown).
        line: u64,
        /// The CSV parser's error.
        source: csv::Error,
    },
    /// The file has no header line.
    #[error("{}: empty file, expected a header line", path.display())]
    Empty {
        /// The file.
        path: PathBuf,
    },
    /// A required column is missing from the header.
    #[error(
        "{}:{line}: missing column `{column}` (the header has {found}; the spacecraft file's [telemetry.columns] maps other names)",
        path.display()
    )]
    MissingColumn {
        /// The file.
        path: PathBuf,
        /// Always 1, the header.
        line: u64,
        /// The column name.
        column: String,
        /// The header's columns, quoted and comma-separated.
        found: String,
    },
    /// A required column has no value in any row.
    #[error(
        "{}: column `{column}` is empty in all {rows} rows: the export lost that channel, or the spacecraft file's [telemetry.columns] names the wrong column",
        path.display()
    )]
    EmptyColumn {
        /// The file.
        path: PathBuf,
        /// The column name.
        column: String,
        /// Data rows.
        rows: usize,
    },
    /// The magnetometer readings are not in the unit the spacecraft file declares.
    #[error(
        "{}:{line}: columns `{columns}` read as {unit}: median field magnitude {median_nt:.1} nT, outside the {min_nt:.0}-{max_nt:.0} nT of a magnetometer in orbit{}; declare the telemetry's unit in the spacecraft file (`[telemetry] mag_unit`: nT, uT, G, or counts with mag_nt_per_count) or convert the columns",
        path.display(),
        if hint.is_empty() { String::new() } else { format!(": the values look like {hint}") }
    )]
    MagUnit {
        /// The file.
        path: PathBuf,
        /// Line of the first complete reading.
        line: u64,
        /// The magnetometer columns, comma-separated.
        columns: String,
        /// Median magnitude of the complete, non-zero readings, in nT as read.
        median_nt: f64,
        /// The declared unit.
        unit: &'static str,
        /// Plausible range, nT.
        min_nt: f64,
        /// Plausible range, nT.
        max_nt: f64,
        /// The unit the values look like in (`nanotesla`, `microtesla`, `gauss`), or empty.
        hint: &'static str,
    },
    /// A column named by the [`TelemetryColumns`] appears twice in the header.
    #[error("{}:{line}: column `{column}` appears twice", path.display())]
    DuplicateColumn {
        /// The file.
        path: PathBuf,
        /// Always 1, the header.
        line: u64,
        /// The column name.
        column: String,
    },
    /// A row does not have as many fields as the header.
    #[error("{}:{line}: {found} fields, the header has {expected}", path.display())]
    FieldCount {
        /// The file.
        path: PathBuf,
        /// The row's line.
        line: u64,
        /// Fields in the header.
        expected: usize,
        /// Fields in the row.
        found: usize,
    },
    /// A cell that should be a number (or empty) is not a finite number.
    #[error("{}:{line}: column `{column}`: `{text}` is not a number", path.display())]
    NonNumeric {
        /// The file.
        path: PathBuf,
        /// The row's line.
        line: u64,
        /// The column name.
        column: String,
        /// The cell.
        text: String,
    },
    /// The time cell is not an ISO 8601 UTC timestamp.
    #[error("{}:{line}: column `{column}`: {source}", path.display())]
    BadTime {
        /// The file.
        path: PathBuf,
        /// The row's line.
        line: u64,
        /// The time column's name.
        column: String,
        /// Why it failed.
        source: TimeError,
    },
    /// The same time as the previous row, with other values.
    #[error("{}:{line}: column `{column}`: time {time} repeats line {previous_line} with other values", path.display())]
    DuplicateTime {
        /// The file.
        path: PathBuf,
        /// The row's line.
        line: u64,
        /// The time column's name.
        column: String,
        /// The repeated time.
        time: Epoch,
        /// Line of the previous row.
        previous_line: u64,
    },
    /// A time before the previous row's.
    #[error("{}:{line}: column `{column}`: time {time} is before {previous} on line {previous_line}", path.display())]
    TimeBackwards {
        /// The file.
        path: PathBuf,
        /// The row's line.
        line: u64,
        /// The time column's name.
        column: String,
        /// This row's time.
        time: Epoch,
        /// The previous row's time.
        previous: Epoch,
        /// Line of the previous row.
        previous_line: u64,
    },
    /// Writing the file failed.
    #[error(transparent)]
    Write(#[from] WriteError),
}

/// Result alias of this module.
pub type Result<T> = std::result::Result<T, TelemetryError>;

/// One pass of telemetry, sample by sample, `None` where a value is missing.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Telemetry {
    /// Sample times, strictly increasing.
    pub times: Vec<Epoch>,
    /// Magnetometer readings, nT in sensing axes, `[sample][axis]`.
    pub mag_nt: Vec<[Option<f64>; 3]>,
    /// Photodiode outputs, counts, `[sample][photodiode]` in [`TelemetryColumns::photodiodes`] order.
    pub photodiodes: Vec<Vec<Option<f64>>>,
    /// UV sensor output, counts (all `None` when the file has no UV column).
    pub uv: Vec<Option<f64>>,
    /// IR sensor output, counts (all `None` when the file has no IR column).
    pub ir: Vec<Option<f64>>,
}

/// A data row dropped because it repeats the previous row exactly.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DuplicateRow {
    /// Its line in the file (1-based; the header is line 1).
    pub line: u64,
    /// The line of the row it repeats.
    pub first_line: u64,
}

/// What reading a file found beside the data.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ReadReport {
    /// Rows dropped as exact repeats of the previous row.
    pub duplicate_rows: Vec<DuplicateRow>,
    /// The file line of each data row kept (1-based).
    pub lines: Vec<u64>,
}

impl Telemetry {
    /// Frees the columns' spare capacity (the reader's growth).
    pub fn shrink_to_fit(&mut self) {
        self.times.shrink_to_fit();
        self.mag_nt.shrink_to_fit();
        self.photodiodes.shrink_to_fit();
        self.uv.shrink_to_fit();
        self.ir.shrink_to_fit();
    }

    /// The magnetometer reading of sample `k` when all three axes have a value, nT, sensing axes.
    pub fn mag_reading_nt(&self, k: usize) -> Option<nalgebra::Vector3<f64>> {
        let [x, y, z] = *self.mag_nt.get(k)?;
        Some(nalgebra::Vector3::new(x?, y?, z?))
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.times.len()
    }

    /// True when there are no samples.
    pub fn is_empty(&self) -> bool {
        self.times.is_empty()
    }

    /// Photodiode `p`'s output at every sample, counts (`None` where missing or beyond the
    /// row's photodiodes).
    pub fn photodiode_series(&self, p: usize) -> Vec<Option<f64>> {
        self.photodiodes
            .iter()
            .map(|row| row.get(p).copied().flatten())
            .collect()
    }

    /// The value of sample `row` in `column`, columns in the exclusion mask's order (mag x, y, z, the
    /// photodiodes, uv, ir: [`TelemetryColumns::in_mask_order`]); `None` when missing.
    pub fn cell(&self, column: usize, row: usize) -> Option<f64> {
        let n_pd = self.photodiodes[row].len();
        match column {
            0..=2 => self.mag_nt[row][column],
            c if c < 3 + n_pd => self.photodiodes[row][c - 3],
            c if c == 3 + n_pd => self.uv[row],
            _ => self.ir[row],
        }
    }

    /// As [`Self::cell`], to change the cell.
    pub fn cell_mut(&mut self, column: usize, row: usize) -> &mut Option<f64> {
        let n_pd = self.photodiodes[row].len();
        match column {
            0..=2 => &mut self.mag_nt[row][column],
            c if c < 3 + n_pd => &mut self.photodiodes[row][c - 3],
            c if c == 3 + n_pd => &mut self.uv[row],
            _ => &mut self.ir[row],
        }
    }

    /// The samples `first..end` (panics when the range is not inside the pass).
    pub fn rows(&self, first: usize, end: usize) -> Self {
        Self {
            times: self.times[first..end].to_vec(),
            mag_nt: self.mag_nt[first..end].to_vec(),
            photodiodes: self.photodiodes[first..end].to_vec(),
            uv: self.uv[first..end].to_vec(),
            ir: self.ir[first..end].to_vec(),
        }
    }

    /// The samples `rows` (indices into this pass, in the order given).
    pub fn select_rows(&self, rows: &[usize]) -> Self {
        Self {
            times: rows.iter().map(|&k| self.times[k]).collect(),
            mag_nt: rows.iter().map(|&k| self.mag_nt[k]).collect(),
            photodiodes: rows.iter().map(|&k| self.photodiodes[k].clone()).collect(),
            uv: rows.iter().map(|&k| self.uv[k]).collect(),
            ir: rows.iter().map(|&k| self.ir[k]).collect(),
        }
    }

    /// Refuses telemetry that cannot be a pass of the spacecraft: a magnetometer column empty in
    /// every row (every pass command needs the magnetometer; an empty photodiode column is a sensor
    /// without data, which `calibrate` judges `insufficient_data`), or magnetometer magnitudes
    /// outside `plausible_nt` in the declared unit (microtesla read as nT; judged on the complete,
    /// non-zero readings, so that a dead sensor's zeros are left to the screening). `report` gives
    /// the rows' lines.
    pub fn check_usable(
        &self,
        report: &ReadReport,
        path: &Path,
        columns: &TelemetryColumns,
        plausible_nt: (f64, f64),
    ) -> Result<()> {
        let rows = self.times.len();
        let empty = |column: &str| TelemetryError::EmptyColumn {
            path: path.to_owned(),
            column: column.to_owned(),
            rows,
        };
        if rows == 0 {
            return Ok(());
        }
        let counts = matches!(columns.mag_unit, crate::spacecraft::MagUnit::Counts { .. });
        for (axis, name) in columns.mag.iter().enumerate() {
            if self.mag_nt.iter().all(|m| m[axis].is_none()) {
                return Err(empty(name));
            }
        }
        let readings: Vec<(usize, f64)> = (0..self.mag_nt.len())
            .filter_map(|k| Some((k, self.mag_reading_nt(k)?.norm())))
            .filter(|(_, b)| *b > 0.0)
            .collect();
        // counts carry the converter's offsets: their raw magnitude says nothing of the unit
        if counts || readings.len() < MIN_UNIT_READINGS {
            return Ok(());
        }
        let mut magnitudes: Vec<f64> = readings.iter().map(|r| r.1).collect();
        magnitudes.sort_by(f64::total_cmp);
        let median_nt = magnitudes[magnitudes.len() / 2];
        if (plausible_nt.0..=plausible_nt.1).contains(&median_nt) {
            return Ok(());
        }
        let as_read = median_nt / columns.mag_unit.nt_per_unit();
        let hint = [(1.0, "nanotesla"), (1.0e3, "microtesla"), (1.0e5, "gauss")]
            .into_iter()
            .find(|(nt_per_unit, _)| {
                (plausible_nt.0..=plausible_nt.1).contains(&(as_read * nt_per_unit))
            })
            .map_or("", |(_, name)| name);
        Err(TelemetryError::MagUnit {
            path: path.to_owned(),
            line: report.lines.get(readings[0].0).copied().unwrap_or(0),
            columns: columns.mag.join(", "),
            median_nt,
            unit: columns.mag_unit.words(),
            min_nt: plausible_nt.0,
            max_nt: plausible_nt.1,
            hint,
        })
    }

    /// The CSV text: canonical header from `columns`, one row per time, fixed decimals (module doc).
    /// A value absent from a short row (e.g. fewer photodiodes than columns) is written as missing.
    pub fn to_csv_string(&self, columns: &TelemetryColumns) -> String {
        let mut names: Vec<&str> = vec![
            &columns.time,
            &columns.mag[0],
            &columns.mag[1],
            &columns.mag[2],
        ];
        names.extend(columns.photodiodes.iter().map(String::as_str));
        names.extend([columns.uv.as_str(), columns.ir.as_str()]);
        let mut out = names.iter().map(|n| quote(n)).collect::<Vec<_>>().join(",");
        out.push('\n');
        for (k, time) in self.times.iter().enumerate() {
            out.push_str(&time.to_iso8601_ms());
            let mag = self.mag_nt.get(k).copied().unwrap_or([None; 3]);
            let per_unit = columns.mag_unit.nt_per_unit();
            for value in mag {
                push_cell(
                    &mut out,
                    value.map(|nt| nt / per_unit),
                    mag_decimals(per_unit),
                );
            }
            let pds = self.photodiodes.get(k);
            for p in 0..columns.photodiodes.len() {
                push_cell(
                    &mut out,
                    pds.and_then(|row| row.get(p)).copied().flatten(),
                    2,
                );
            }
            push_cell(&mut out, self.uv.get(k).copied().flatten(), 2);
            push_cell(&mut out, self.ir.get(k).copied().flatten(), 2);
            out.push('\n');
        }
        out
    }

    /// Writes the CSV of [`Telemetry::to_csv_string`] to `path` atomically.
    pub fn write(&self, path: &Path, columns: &TelemetryColumns) -> Result<()> {
        write_atomic(path, self.to_csv_string(columns).as_bytes())?;
        Ok(())
    }
}

/// Fewest complete, non-zero magnetometer readings on which the unit is judged.
const MIN_UNIT_READINGS: usize = 10;

/// Decimals of a magnetometer cell in a unit of `nt_per_unit` nT: 0.1 nT or finer.
fn mag_decimals(nt_per_unit: f64) -> usize {
    (1.0 + nt_per_unit.log10()).ceil().clamp(1.0, 9.0) as usize
}

fn push_cell(out: &mut String, value: Option<f64>, decimals: usize) {
    out.push(',');
    if let Some(v) = value.filter(|v| v.is_finite()) {
        let _ = write!(out, "{v:.decimals$}");
    }
}

/// A header name, quoted when it holds a comma, a quote or a line break.
fn quote(name: &str) -> String {
    if name.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", name.replace('"', "\"\""))
    } else {
        name.to_owned()
    }
}

#[cfg(test)]
#[path = "telemetry_tests.rs"]
mod tests;

/// The time of the first data row of a telemetry file, read from its `time_column` without reading
/// the rest (a campaign orders its passes by it); `None` when it cannot be read.
pub fn first_time(path: &Path, time_column: &str) -> Option<Epoch> {
    use std::io::BufRead;
    let file = std::fs::File::open(path).ok()?;
    let mut lines = std::io::BufReader::new(file).lines();
    let header = lines.next()?.ok()?;
    let at = header.split(',').position(|h| h.trim() == time_column)?;
    let row = lines
        .map_while(std::result::Result::ok)
        .find(|l| !l.trim().is_empty())?;
    Epoch::parse_iso8601(row.split(',').nth(at)?.trim()).ok()
}

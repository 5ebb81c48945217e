//! Reading a telemetry CSV file (the format is in the parent module's docs): the header's
//! columns, each row's time and numbers, the order of the times and the exact repeats dropped.
//!
//! # Units
//! Magnetometer readings are converted to nT from the file's unit; optical outputs stay in counts.

use std::path::Path;

use super::{DuplicateRow, OpticalColumns, ReadReport, Result, Telemetry, TelemetryError};
use crate::spacecraft::TelemetryColumns;
use crate::time::Epoch;

impl Telemetry {
    /// Reads a telemetry CSV file (see the module doc for the format).
    pub fn read(path: &Path, columns: &TelemetryColumns) -> Result<Self> {
        Self::read_reporting(path, columns).map(|(t, _)| t)
    }

    /// As [`Self::read`], with what the reading found beside the data (rows dropped as repeats).
    pub fn read_reporting(path: &Path, columns: &TelemetryColumns) -> Result<(Self, ReadReport)> {
        Self::read_reporting_with(path, columns, OpticalColumns::Required)
    }

    /// As [`Self::read_reporting`], the photodiode columns required or not (`optical`).
    pub fn read_reporting_with(
        path: &Path,
        columns: &TelemetryColumns,
        optical: OpticalColumns,
    ) -> Result<(Self, ReadReport)> {
        if path.is_dir() {
            return Err(TelemetryError::IsFolder {
                path: path.to_owned(),
            });
        }
        let file = std::fs::File::open(path).map_err(|source| TelemetryError::Io {
            path: path.to_owned(),
            source,
        })?;
        Self::from_reader_reporting_with(std::io::BufReader::new(file), path, columns, optical)
    }

    /// Reads telemetry CSV from any reader; `path` only names the source in errors.
    pub fn from_reader<R: std::io::Read>(
        reader: R,
        path: &Path,
        columns: &TelemetryColumns,
    ) -> Result<Self> {
        Self::from_reader_reporting(reader, path, columns).map(|(t, _)| t)
    }

    /// As [`Self::from_reader`], with the [`ReadReport`].
    pub fn from_reader_reporting<R: std::io::Read>(
        reader: R,
        path: &Path,
        columns: &TelemetryColumns,
    ) -> Result<(Self, ReadReport)> {
        Self::from_reader_reporting_with(reader, path, columns, OpticalColumns::Required)
    }

    /// As [`Self::from_reader_reporting`], the photodiode columns required or not (`optical`).
    pub fn from_reader_reporting_with<R: std::io::Read>(
        reader: R,
        path: &Path,
        columns: &TelemetryColumns,
        optical: OpticalColumns,
    ) -> Result<(Self, ReadReport)> {
        let mut csv_reader = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .trim(csv::Trim::All)
            .from_reader(reader);
        let mut records = csv_reader.records();
        let header = read_header(&mut records, path)?;
        let index = ColumnIndex::from_header(&header, path, columns, optical)?;
        let mut telemetry = Telemetry::default();
        let mut report = ReadReport::default();
        let mut previous_line = 1;
        let mut previous_record: Option<csv::StringRecord> = None;
        for record in records {
            let record = record.map_err(|e| csv_error(path, e))?;
            let line = record.position().map_or(0, csv::Position::line);
            if record.len() != header.len() {
                return Err(TelemetryError::FieldCount {
                    path: path.to_owned(),
                    line,
                    expected: header.len(),
                    found: record.len(),
                });
            }
            let row = RowContext {
                record: &record,
                path,
                line,
                columns,
            };
            let time = row.time(index.time)?;
            if let Some(&previous) = telemetry.times.last() {
                if time == previous
                    && previous_record
                        .as_ref()
                        .is_some_and(|p| p.iter().eq(record.iter()))
                {
                    report.duplicate_rows.push(DuplicateRow {
                        line,
                        first_line: previous_line,
                    });
                    continue;
                }
                check_order(&row, time, previous, previous_line)?;
            }
            telemetry.times.push(time);
            report.lines.push(line);
            row.push_values(&index, &mut telemetry)?;
            previous_line = line;
            previous_record = Some(record);
        }
        // a long pass's columns are held to its end: not with the growth's spare capacity
        telemetry.shrink_to_fit();
        report.lines.shrink_to_fit();
        Ok((telemetry, report))
    }
}

/// Where each wanted column is in the file.
struct ColumnIndex {
    time: usize,
    mag: [usize; 3],
    /// `None`: absent, with [`OpticalColumns::Optional`].
    photodiodes: Vec<Option<usize>>,
    uv: Option<usize>,
    ir: Option<usize>,
}

impl ColumnIndex {
    fn from_header(
        header: &csv::StringRecord,
        path: &Path,
        columns: &TelemetryColumns,
        optical: OpticalColumns,
    ) -> Result<Self> {
        let find = |name: &str| -> Result<Option<usize>> {
            let mut hits = header
                .iter()
                .enumerate()
                .filter(|(_, h)| *h == name)
                .map(|(i, _)| i);
            match (hits.next(), hits.next()) {
                (_, Some(_)) => Err(TelemetryError::DuplicateColumn {
                    path: path.to_owned(),
                    line: 1,
                    column: name.to_owned(),
                }),
                (first, None) => Ok(first),
            }
        };
        let require = |name: &str| -> Result<usize> {
            find(name)?.ok_or_else(|| TelemetryError::MissingColumn {
                path: path.to_owned(),
                line: 1,
                column: name.to_owned(),
                found: header
                    .iter()
                    .map(|h| format!("`{h}`"))
                    .collect::<Vec<_>>()
                    .join(", "),
            })
        };
        Ok(Self {
            time: require(&columns.time)?,
            mag: [
                require(&columns.mag[0])?,
                require(&columns.mag[1])?,
                require(&columns.mag[2])?,
            ],
            photodiodes: columns
                .photodiodes
                .iter()
                .map(|n| match optical {
                    OpticalColumns::Required => require(n).map(Some),
                    OpticalColumns::Optional => find(n),
                })
                .collect::<Result<_>>()?,
            uv: find(&columns.uv)?,
            ir: find(&columns.ir)?,
        })
    }
}

/// One data row being parsed, for error reporting.
struct RowContext<'a> {
    record: &'a csv::StringRecord,
    path: &'a Path,
    line: u64,
    columns: &'a TelemetryColumns,
}

impl RowContext<'_> {
    fn time(&self, index: usize) -> Result<Epoch> {
        let text = self.record.get(index).unwrap_or("");
        Epoch::parse_iso8601(text).map_err(|source| TelemetryError::BadTime {
            path: self.path.to_owned(),
            line: self.line,
            column: self.columns.time.clone(),
            source,
        })
    }

    fn number(&self, index: usize, column: &str) -> Result<Option<f64>> {
        let text = self.record.get(index).unwrap_or("");
        if text.is_empty() {
            return Ok(None);
        }
        match text.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(Some(v)),
            _ => Err(TelemetryError::NonNumeric {
                path: self.path.to_owned(),
                line: self.line,
                column: column.to_owned(),
                text: text.to_owned(),
            }),
        }
    }

    /// Appends the row's values to `telemetry`: the magnetometer converted from the file's unit to
    /// nT (sensing axes), the photodiodes, UV and IR in counts (`None` for an absent column).
    fn push_values(&self, index: &ColumnIndex, telemetry: &mut Telemetry) -> Result<()> {
        let columns = self.columns;
        let nt = |v: Option<f64>| v.map(|x| x * columns.mag_unit.nt_per_unit());
        telemetry.mag_nt.push([
            nt(self.number(index.mag[0], &columns.mag[0])?),
            nt(self.number(index.mag[1], &columns.mag[1])?),
            nt(self.number(index.mag[2], &columns.mag[2])?),
        ]);
        // at its size: a long pass holds one per row
        let mut pds = Vec::with_capacity(index.photodiodes.len());
        for (&i, name) in index.photodiodes.iter().zip(&columns.photodiodes) {
            pds.push(i.map_or(Ok(None), |i| self.number(i, name))?);
        }
        telemetry.photodiodes.push(pds);
        telemetry
            .uv
            .push(index.uv.map_or(Ok(None), |i| self.number(i, &columns.uv))?);
        telemetry
            .ir
            .push(index.ir.map_or(Ok(None), |i| self.number(i, &columns.ir))?);
        Ok(())
    }
}

fn check_order(
    row: &RowContext<'_>,
    time: Epoch,
    previous: Epoch,
    previous_line: u64,
) -> Result<()> {
    let (path, line, column) = (row.path.to_owned(), row.line, row.columns.time.clone());
    if time == previous {
        Err(TelemetryError::DuplicateTime {
            path,
            line,
            column,
            time,
            previous_line,
        })
    } else if time < previous {
        Err(TelemetryError::TimeBackwards {
            path,
            line,
            column,
            time,
            previous,
            previous_line,
        })
    } else {
        Ok(())
    }
}

fn csv_error(path: &Path, source: csv::Error) -> TelemetryError {
    let line = source.position().map_or(0, csv::Position::line);
    TelemetryError::Csv {
        path: path.to_owned(),
        line,
        source,
    }
}

/// The header record, the file's first line; an empty file is an error.
fn read_header<R: std::io::Read>(
    records: &mut csv::StringRecordsIter<'_, R>,
    path: &Path,
) -> Result<csv::StringRecord> {
    match records.next() {
        None => Err(TelemetryError::Empty {
            path: path.to_owned(),
        }),
        Some(record) => record.map_err(|e| csv_error(path, e)),
    }
}

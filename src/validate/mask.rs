//! The exclusion mask of a pass: per telemetry cell, whether it is left out and why.
//!
//! One mask serves every stage: the data-quality screening ([`super::screen`]) fills it before anything
//! is estimated, and each estimator adds its own rejections (the magnetometer calibration's magnitude
//! outliers, the attitude fit's residual outliers). [`ExclusionMask::apply`] turns excluded cells into
//! missing ones, so that no estimator can use a flagged sample: a flagged sample is left out
//! everywhere, not only reported.
//!
//! Columns are in the order of the pass's column names: magnetometer x, y, z, the photodiodes, uv, ir.

use std::collections::BTreeMap;

use serde::Serialize;

use crate::io::telemetry::Telemetry;
use crate::time::Epoch;

/// Why a cell is left out (the `reason` of `data_quality.excluded` in result.json).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ExclusionReason {
    /// Outside the physical range of the sensor ([`crate::limits`]).
    OutOfRange,
    /// An optical output at 0 or at the ADC full scale.
    Saturated,
    /// The same value repeated for longer than the sensor's noise allows.
    Stuck,
    /// A magnetometer axis far from a smooth local fit of its neighbours.
    Spike,
    /// Part of a stretch whose scatter about the local fit is many times the pass's usual scatter.
    NoiseBurst,
    /// A calibrated magnetometer magnitude far from the IGRF magnitude.
    MagnitudeOutlier,
    /// A residual of the attitude fit beyond its k-sigma rejection.
    FitResidual,
}

impl ExclusionReason {
    /// The reason as written in documents.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::OutOfRange => "out_of_range",
            Self::Saturated => "saturated",
            Self::Stuck => "stuck",
            Self::Spike => "spike",
            Self::NoiseBurst => "noise_burst",
            Self::MagnitudeOutlier => "magnitude_outlier",
            Self::FitResidual => "fit_residual",
        }
    }
}

/// The value a cell held before the mask made it missing ([`ExclusionMask::apply_in_place`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RawCell {
    /// Its column, in the mask's order.
    pub column: usize,
    /// Its sample.
    pub sample: usize,
    /// The value as read (counts or nT, as the column).
    pub value: f64,
}

/// Puts the values `cells` back into `telemetry` (the inverse of
/// [`ExclusionMask::apply_in_place`]).
pub fn restore(telemetry: &mut Telemetry, cells: &[RawCell]) {
    for c in cells {
        *telemetry.cell_mut(c.column, c.sample) = Some(c.value);
    }
}

/// One excluded cell, as written in result.json.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ExcludedCell {
    /// Its column.
    pub column: String,
    /// Its time stamp, ISO 8601 as the telemetry writes it.
    pub time: String,
    /// Why.
    pub reason: ExclusionReason,
}

/// How many cells of one column were excluded for one reason.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ExclusionCount {
    /// The column.
    pub column: String,
    /// The reason.
    pub reason: ExclusionReason,
    /// Cells.
    pub count: usize,
}

/// Per column and sample, the reason a cell is left out (`None`: kept).
#[derive(Debug, Clone, PartialEq)]
pub struct ExclusionMask {
    columns: Vec<String>,
    cells: Vec<Vec<Option<ExclusionReason>>>,
}

impl ExclusionMask {
    /// Nothing excluded, for `columns` (mag x, y, z, photodiodes, uv, ir) over `samples` samples.
    pub fn new(columns: Vec<String>, samples: usize) -> Self {
        let cells = vec![vec![None; samples]; columns.len()];
        Self { columns, cells }
    }

    /// The column names.
    pub fn columns(&self) -> &[String] {
        &self.columns
    }

    /// Samples per column.
    pub fn samples(&self) -> usize {
        self.cells.first().map_or(0, Vec::len)
    }

    /// Leaves a cell out; the first reason given stays. Returns true when the cell was kept before.
    pub fn exclude(&mut self, column: usize, sample: usize, reason: ExclusionReason) -> bool {
        let cell = &mut self.cells[column][sample];
        let new = cell.is_none();
        if new {
            *cell = Some(reason);
        }
        new
    }

    /// Leaves out every magnetometer axis of a sample (a reading is used only whole).
    pub fn exclude_mag_sample(&mut self, sample: usize, reason: ExclusionReason) -> bool {
        let mut any = false;
        for axis in 0..3 {
            any |= self.exclude(axis, sample, reason);
        }
        any
    }

    /// Why a cell is left out, or `None`.
    pub fn reason(&self, column: usize, sample: usize) -> Option<ExclusionReason> {
        self.cells[column][sample]
    }

    /// True when any axis of the sample's magnetometer reading is left out.
    pub fn mag_excluded(&self, sample: usize) -> bool {
        (0..3).any(|a| self.cells[a][sample].is_some())
    }

    /// Cells excluded in all.
    pub fn count(&self) -> usize {
        self.cells.iter().flatten().filter(|c| c.is_some()).count()
    }

    /// The telemetry with every excluded cell missing (a magnetometer reading with one axis excluded
    /// loses all three, since the estimators use readings whole).
    pub fn apply(&self, telemetry: &Telemetry) -> Telemetry {
        let mut t = telemetry.clone();
        self.apply_in_place(&mut t);
        t
    }

    /// [`Self::apply`] in place: every excluded cell of `telemetry` made missing (a telemetry
    /// the mask was applied to before loses only the newly excluded ones); the values it held are
    /// returned, so that [`restore`] gives the telemetry as it was without a second copy of it.
    pub fn apply_in_place(&self, telemetry: &mut Telemetry) -> Vec<RawCell> {
        let n_pd = telemetry.photodiodes.first().map_or(0, Vec::len);
        let columns = self.columns.len().min(5 + n_pd);
        let mut taken = vec![];
        let mut take = |t: &mut Telemetry, column: usize, sample: usize| {
            if let Some(value) = t.cell_mut(column, sample).take() {
                taken.push(RawCell {
                    column,
                    sample,
                    value,
                });
            }
        };
        for k in 0..telemetry.times.len().min(self.samples()) {
            if self.mag_excluded(k) {
                (0..3).for_each(|c| take(telemetry, c, k));
            }
            for c in (3..columns).filter(|&c| self.cells[c][k].is_some()) {
                take(telemetry, c, k);
            }
        }
        taken
    }

    /// Every excluded cell, column by column, in time order.
    pub fn excluded(&self, times: &[Epoch]) -> Vec<ExcludedCell> {
        let mut out = vec![];
        for (name, column) in self.columns.iter().zip(&self.cells) {
            for (k, reason) in column.iter().enumerate() {
                if let (Some(reason), Some(t)) = (reason, times.get(k)) {
                    out.push(ExcludedCell {
                        column: name.clone(),
                        time: t.to_iso8601_ms(),
                        reason: *reason,
                    });
                }
            }
        }
        out
    }

    /// Excluded cells per column and reason.
    pub fn counts(&self) -> Vec<ExclusionCount> {
        let mut counts: BTreeMap<(usize, ExclusionReason), usize> = BTreeMap::new();
        for (c, column) in self.cells.iter().enumerate() {
            for reason in column.iter().flatten() {
                *counts.entry((c, *reason)).or_default() += 1;
            }
        }
        counts
            .into_iter()
            .map(|((c, reason), count)| ExclusionCount {
                column: self.columns[c].clone(),
                reason,
                count,
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names() -> Vec<String> {
        ["mag_x", "mag_y", "mag_z", "pd1", "uv", "ir"]
            .map(String::from)
            .to_vec()
    }

    #[test]
    fn apply_leaves_excluded_cells_out_and_readings_whole() {
        let t0 = Epoch::parse_iso8601("2017-10-02T12:00:00Z").unwrap();
        let t = Telemetry {
            times: (0..3)
                .map(|k| t0.add_seconds(f64::from(k)).unwrap())
                .collect(),
            mag_nt: vec![[Some(1.0), Some(2.0), Some(3.0)]; 3],
            photodiodes: vec![vec![Some(10.0)]; 3],
            uv: vec![Some(5.0); 3],
            ir: vec![Some(6.0); 3],
        };
        let mut mask = ExclusionMask::new(names(), 3);
        assert!(mask.exclude(1, 0, ExclusionReason::Spike));
        assert!(
            !mask.exclude(1, 0, ExclusionReason::Stuck),
            "first reason stays"
        );
        mask.exclude(3, 1, ExclusionReason::Saturated);
        mask.exclude(5, 2, ExclusionReason::OutOfRange);
        let m = mask.apply(&t);
        let mut in_place = t.clone();
        let taken = mask.apply_in_place(&mut in_place);
        assert_eq!(in_place, m);
        assert_eq!(
            taken.len(),
            3 + 1 + 1,
            "the whole reading of mag_y's sample, pd1, ir"
        );
        assert!(
            mask.apply_in_place(&mut in_place).is_empty(),
            "nothing new to take"
        );
        restore(&mut in_place, &taken);
        assert_eq!(in_place, t);
        assert_eq!(m.mag_nt[0], [None; 3]);
        assert_eq!(m.mag_nt[1], t.mag_nt[1]);
        assert_eq!(m.photodiodes[1][0], None);
        assert_eq!(m.ir[2], None);
        assert_eq!(m.uv, t.uv);
        assert_eq!(mask.count(), 3);
        let listed = mask.excluded(&t.times);
        assert_eq!(listed[0].column, "mag_y");
        assert_eq!(listed[0].reason, ExclusionReason::Spike);
        assert_eq!(listed[0].time, "2017-10-02T12:00:00.000Z");
        assert_eq!(mask.counts().len(), 3);
    }
}

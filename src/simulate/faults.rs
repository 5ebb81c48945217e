//! The telemetry faults of real downlinked passes, injected into a simulated pass and recorded in its
//! truth: magnetometer spikes, optical cells stuck at 0 or at the ADC full scale, stuck sensors, bursts
//! of noise, rows left out, a data gap, time stamps off by whole seconds and rows delivered twice.
//!
//! Every fault is drawn from its own random stream ([`FAULT_STREAM`] and [`EVENT_STREAM`] offsets of
//! the scenario's seed), so that the sensor noise does not change when faults are switched on. Cell
//! faults are placed first, on the simulated grid; then rows are left out (missing rows, the gap, and
//! the rows a shifted time stamp jumps over), and faults on rows that were left out are dropped from the
//! record.
//!
//! # Units
//! nT for the magnetometer, counts for the optical sensors, s for times.

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::Serialize;

use crate::io::telemetry::Telemetry;
use crate::spacecraft::Spacecraft;
use crate::time::Epoch;

mod rows;

use rows::RowPlan;

/// Stream offset of the cell-level faults of earlier releases (empty cells, outliers).
pub const FAULT_STREAM: u64 = 0x5EED_FA17;
/// Stream offset of the fault events (spikes, stuck cells and sensors, bursts, rows, gap, stamps).
pub const EVENT_STREAM: u64 = 0x5EED_FA18;

/// Smallest and largest size of a magnetometer spike, nT (one axis, either sign).
pub const SPIKE_RANGE_NT: (f64, f64) = (20_000.0, 60_000.0);
/// Noise of a burst, in multiples of the sensor's own noise.
pub const BURST_NOISE_FACTOR: f64 = 10.0;
/// Largest whole-second offset of a time-stamp fault, s.
pub const MAX_STAMP_OFFSET_S: i64 = 3;

/// What faults a scenario injects, and how many (scenario file `[faults]`).
#[derive(Debug, Clone, PartialEq)]
pub struct FaultSettings {
    /// Fraction of cells left empty, every column.
    pub missing_rate: f64,
    /// Fraction of magnetometer samples replaced by outliers in a random direction.
    pub outlier_rate: f64,
    /// Outlier size, noise sigmas.
    pub outlier_sigma: f64,
    /// Fraction of rows left out.
    pub missing_row_rate: f64,
    /// Single-cell magnetometer spikes, one axis, [`SPIKE_RANGE_NT`] in size.
    pub mag_spikes: usize,
    /// Optical cells stuck at 0 or at the ADC full scale.
    pub optical_saturated_cells: usize,
    /// Sensors whose output repeats one value for [`Self::stuck_samples`] samples.
    pub stuck_sensors: usize,
    /// Length of a stuck run, samples.
    pub stuck_samples: usize,
    /// Bursts of [`BURST_NOISE_FACTOR`] times the noise on one sensor.
    pub noise_bursts: usize,
    /// Length of a burst, s.
    pub burst_s: f64,
    /// Rows delivered twice (two ground stations relaying one frame).
    pub duplicate_rows: usize,
    /// Time stamps off by a whole number of seconds (1 to [`MAX_STAMP_OFFSET_S`], either sign).
    pub stamp_offsets: usize,
    /// Length of one data gap, s (0: none).
    pub gap_s: f64,
}

impl Default for FaultSettings {
    /// No fault; outliers 20 sigma when a rate is set.
    fn default() -> Self {
        Self {
            missing_rate: 0.0,
            outlier_rate: 0.0,
            outlier_sigma: 20.0,
            missing_row_rate: 0.0,
            mag_spikes: 0,
            optical_saturated_cells: 0,
            stuck_sensors: 0,
            stuck_samples: 30,
            noise_bursts: 0,
            burst_s: 60.0,
            duplicate_rows: 0,
            stamp_offsets: 0,
            gap_s: 0.0,
        }
    }
}

impl FaultSettings {
    /// True when any fault event beyond empty cells and outliers is switched on.
    pub fn has_events(&self) -> bool {
        self.missing_row_rate > 0.0
            || self.mag_spikes > 0
            || self.optical_saturated_cells > 0
            || self.stuck_sensors > 0
            || self.noise_bursts > 0
            || self.duplicate_rows > 0
            || self.stamp_offsets > 0
            || self.gap_s > 0.0
    }
}

/// One faulty cell.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FaultCell {
    /// Its time stamp in the telemetry, ISO 8601.
    pub time: String,
    /// Its column.
    pub column: String,
    /// The value written, nT or counts.
    pub value: f64,
}

/// A run of samples of one sensor.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FaultSpan {
    /// The sensor's columns.
    pub columns: Vec<String>,
    /// First time stamp of the run, ISO 8601.
    pub start: String,
    /// Last time stamp of the run, ISO 8601.
    pub end: String,
}

/// A time stamp off by whole seconds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StampOffset {
    /// The time the row was measured at, ISO 8601.
    pub true_time: String,
    /// The stamp it carries, ISO 8601.
    pub stamp: String,
    /// Stamp minus true time, s.
    pub offset_s: f64,
}

/// A data gap.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FaultGap {
    /// Last time stamp before the gap, ISO 8601.
    pub after: String,
    /// Rows left out.
    pub rows: usize,
    /// Time from the last sample before to the first after, s.
    pub length_s: f64,
}

/// Every injected fault event (truth.json key `faults`).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct FaultLog {
    /// Magnetometer spikes.
    pub mag_spikes: Vec<FaultCell>,
    /// Optical cells at 0 or at full scale.
    pub saturated: Vec<FaultCell>,
    /// Stuck sensors.
    pub stuck: Vec<FaultSpan>,
    /// Bursts of noise.
    pub noise_bursts: Vec<FaultSpan>,
    /// Rows left out, by their time.
    pub missing_rows: Vec<String>,
    /// The data gap.
    pub gaps: Vec<FaultGap>,
    /// Time stamps off by whole seconds.
    pub stamp_offsets: Vec<StampOffset>,
    /// Rows written twice, by their time stamp.
    pub duplicate_rows: Vec<String>,
}

/// The faulty pass: the telemetry rows kept, which rows the file repeats, and the record.
pub struct FaultyPass {
    /// The telemetry as read back (rows left out, stamps shifted, no repeated row).
    pub telemetry: Telemetry,
    /// Rows (indices into `telemetry`) the file writes twice.
    pub duplicate_rows: Vec<usize>,
    /// What was injected.
    pub log: FaultLog,
    /// The simulated grid's row behind each row of `telemetry` (rows left out are missing here).
    pub grid_rows: Vec<usize>,
}

/// A cell of the grid: (row, column index in `TelemetryColumns::in_mask_order`).
type Cell = (usize, usize);

fn cell(t: &mut Telemetry, (row, col): Cell) -> &mut Option<f64> {
    t.cell_mut(col, row)
}

/// The optical columns a sensor of the spacecraft fills, with their full scale and noise, counts.
fn optical_columns(sc: &Spacecraft) -> Vec<(usize, f64, f64)> {
    let n_pd = sc.photodiodes.len();
    let mut out: Vec<(usize, f64, f64)> = sc
        .photodiodes
        .iter()
        .enumerate()
        .map(|(p, pd)| (3 + p, pd.full_scale_counts, pd.noise_counts))
        .collect();
    if let Some(uv) = &sc.uv {
        out.push((3 + n_pd, uv.full_scale_counts, uv.noise_counts));
    }
    if let Some(ir) = &sc.ir {
        out.push((4 + n_pd, ir.full_scale_counts, ir.noise_counts));
    }
    out
}

/// A sensor: its columns and noise (the magnetometer's three axes, or one optical column).
fn sensors(sc: &Spacecraft) -> Vec<(Vec<usize>, f64)> {
    let mut out = vec![(vec![0, 1, 2], sc.magnetometer.noise_sigma_nt)];
    out.extend(
        optical_columns(sc)
            .into_iter()
            .map(|(c, _, noise)| (vec![c], noise)),
    );
    out
}

/// Injects the fault events of `settings` into `telemetry` (sampled on the simulated grid).
pub fn inject(
    sc: &Spacecraft,
    settings: &FaultSettings,
    seed: u64,
    telemetry: Telemetry,
) -> FaultyPass {
    let n = telemetry.times.len();
    let identity = || FaultyPass {
        duplicate_rows: vec![],
        log: FaultLog::default(),
        telemetry: telemetry.clone(),
        grid_rows: (0..n).collect(),
    };
    if !settings.has_events() || n < 10 {
        return identity();
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ EVENT_STREAM);
    let mut t = telemetry.clone();
    let names = sc.columns.in_mask_order();
    let step_s = t.times[1].seconds_since(&t.times[0]);
    let mut spikes = inject_spikes(&mut t, settings.mag_spikes, &mut rng);
    let mut saturated = inject_saturated(&mut t, sc, settings.optical_saturated_cells, &mut rng);
    let all_sensors = sensors(sc);
    let stuck = inject_stuck(&mut t, &all_sensors, settings, &mut rng);
    let bursts = inject_bursts(&mut t, &all_sensors, settings, step_s, &mut rng);
    // A run written over a single-cell fault replaces it: the run is what the cell records.
    let in_run = |&((row, col), _): &(Cell, f64)| {
        stuck
            .iter()
            .chain(&bursts)
            .any(|(cols, a, b)| cols.contains(&col) && (*a..=*b).contains(&row))
    };
    spikes.retain(|c| !in_run(c));
    saturated.retain(|c| !in_run(c));
    let injected = Injected {
        spikes,
        saturated,
        stuck,
        bursts,
    };
    let rows = RowPlan::draw(settings, &t.times, step_s, &mut rng);
    let kept: Vec<usize> = (0..n).filter(|&k| rows.keep[k]).collect();
    let mut telemetry_out = t.select_rows(&kept);
    telemetry_out.times = kept.iter().map(|&k| rows.stamp[k]).collect();
    let mut duplicate_rows: Vec<usize> = (0..settings.duplicate_rows.min(kept.len()))
        .map(|_| rng.random_range(0..kept.len()))
        .collect();
    duplicate_rows.sort_unstable();
    duplicate_rows.dedup();
    let log = fault_log(
        &names,
        &rows,
        &t.times,
        &injected,
        &telemetry_out,
        &duplicate_rows,
    );
    FaultyPass {
        telemetry: telemetry_out,
        duplicate_rows,
        log,
        grid_rows: kept,
    }
}

/// A run of grid rows on some columns: (columns, first row, last row), columns in the mask order.
type RowSpan = (Vec<usize>, usize, usize);

/// The events written into the grid, before the rows are planned: cells with the value they
/// hold, and runs of rows.
struct Injected {
    spikes: Vec<(Cell, f64)>,
    saturated: Vec<(Cell, f64)>,
    stuck: Vec<RowSpan>,
    bursts: Vec<RowSpan>,
}

/// `count` one-axis magnetometer spikes of [`SPIKE_RANGE_NT`] (nT, either sign) added to random
/// cells; the present ones, with the value they hold.
fn inject_spikes(t: &mut Telemetry, count: usize, rng: &mut ChaCha8Rng) -> Vec<(Cell, f64)> {
    let n = t.times.len();
    let mut spikes: Vec<(Cell, f64)> = vec![];
    for _ in 0..count {
        let c = (rng.random_range(0..n), rng.random_range(0..3));
        let size = rng.random_range(SPIKE_RANGE_NT.0..SPIKE_RANGE_NT.1);
        let sign = if rng.random::<bool>() { 1.0 } else { -1.0 };
        if let Some(v) = cell(t, c).as_mut() {
            *v += sign * size;
            spikes.push((c, *v));
        }
    }
    spikes
}

/// Up to `count` random optical cells set to 0 or to their sensor's full scale, counts; each with
/// its value.
fn inject_saturated(
    t: &mut Telemetry,
    sc: &Spacecraft,
    count: usize,
    rng: &mut ChaCha8Rng,
) -> Vec<(Cell, f64)> {
    let n = t.times.len();
    let optical = optical_columns(sc);
    let mut saturated: Vec<(Cell, f64)> = vec![];
    for _ in 0..count.min(n) {
        if optical.is_empty() {
            break;
        }
        let (col, full_scale, _) = optical[rng.random_range(0..optical.len())];
        let c = (rng.random_range(0..n), col);
        let value = if rng.random::<bool>() {
            0.0
        } else {
            full_scale
        };
        *cell(t, c) = Some(value);
        saturated.push((c, value));
    }
    saturated
}

/// Random sensors (all their columns) holding their first value for `stuck_samples` rows.
fn inject_stuck(
    t: &mut Telemetry,
    all_sensors: &[(Vec<usize>, f64)],
    settings: &FaultSettings,
    rng: &mut ChaCha8Rng,
) -> Vec<RowSpan> {
    let n = t.times.len();
    let mut stuck: Vec<RowSpan> = vec![];
    for _ in 0..settings.stuck_sensors {
        let (cols, _) = &all_sensors[rng.random_range(0..all_sensors.len())];
        let len = settings.stuck_samples.clamp(2, n / 2);
        let first = rng.random_range(0..n - len);
        for &col in cols {
            let held = *cell(t, (first, col));
            for row in first..first + len {
                *cell(t, (row, col)) = held;
            }
        }
        stuck.push((cols.clone(), first, first + len - 1));
    }
    stuck
}

/// Bursts of [`BURST_NOISE_FACTOR`] times a random sensor's noise, `burst_s` long (rows of
/// `step_s` seconds): Gaussian noise added to the present cells of all its columns.
fn inject_bursts(
    t: &mut Telemetry,
    all_sensors: &[(Vec<usize>, f64)],
    settings: &FaultSettings,
    step_s: f64,
    rng: &mut ChaCha8Rng,
) -> Vec<RowSpan> {
    let n = t.times.len();
    let mut bursts: Vec<RowSpan> = vec![];
    let burst_rows = ((settings.burst_s / step_s).round() as usize).clamp(1, n / 2);
    for _ in 0..settings.noise_bursts {
        let (cols, noise) = &all_sensors[rng.random_range(0..all_sensors.len())];
        let first = rng.random_range(0..n - burst_rows);
        let extra = noise * (BURST_NOISE_FACTOR * BURST_NOISE_FACTOR - 1.0).sqrt();
        for row in first..first + burst_rows {
            for &col in cols {
                let z: f64 = StandardNormal.sample(rng);
                if let Some(v) = cell(t, (row, col)).as_mut() {
                    *v += extra * z;
                }
            }
        }
        bursts.push((cols.clone(), first, first + burst_rows - 1));
    }
    bursts
}

/// The record of the faults by the stamps the file gives them: `names` the columns in the mask
/// order, `grid_times` the simulated grid's times, `telemetry_out` the rows kept and
/// `duplicate_rows` those the file writes twice (indices into `telemetry_out`).
fn fault_log(
    names: &[String],
    rows: &RowPlan,
    grid_times: &[Epoch],
    injected: &Injected,
    telemetry_out: &Telemetry,
    duplicate_rows: &[usize],
) -> FaultLog {
    let stamp = |k: usize| rows.stamp[k].to_iso8601_ms();
    let cells = |list: &[(Cell, f64)]| -> Vec<FaultCell> {
        list.iter()
            .filter(|((row, _), _)| rows.keep[*row])
            .map(|&((row, col), value)| FaultCell {
                time: stamp(row),
                column: names[col].clone(),
                value,
            })
            .collect()
    };
    // Spans by the stamps of their first and last kept rows; a span wholly left out is dropped.
    let spans = |list: &[RowSpan]| -> Vec<FaultSpan> {
        list.iter()
            .filter_map(|(cols, first, last)| {
                let a = (*first..=*last).find(|&k| rows.keep[k])?;
                let b = (*first..=*last).rev().find(|&k| rows.keep[k])?;
                Some(FaultSpan {
                    columns: cols.iter().map(|&c| names[c].clone()).collect(),
                    start: stamp(a),
                    end: stamp(b),
                })
            })
            .collect()
    };
    FaultLog {
        mag_spikes: cells(&injected.spikes),
        saturated: cells(&injected.saturated),
        stuck: spans(&injected.stuck),
        noise_bursts: spans(&injected.bursts),
        missing_rows: rows.missing.iter().map(|&k| stamp(k)).collect(),
        gaps: rows.gaps(grid_times),
        stamp_offsets: rows
            .offsets
            .iter()
            .map(|&(k, offset_s)| StampOffset {
                true_time: grid_times[k].to_iso8601_ms(),
                stamp: stamp(k),
                offset_s,
            })
            .collect(),
        duplicate_rows: duplicate_rows
            .iter()
            .map(|&r| telemetry_out.times[r].to_iso8601_ms())
            .collect(),
    }
}

/// A random unit vector (for outliers in a random direction).
pub fn random_unit(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    Vector3::<f64>::from_fn(|_, _| StandardNormal.sample(rng))
        .try_normalize(1e-12)
        .unwrap_or_else(Vector3::x)
}

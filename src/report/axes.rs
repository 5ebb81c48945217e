//! The axes of the report's figures: the pass's UTC time axis with its ticks at round times, round
//! number ticks otherwise, and the tick labels.

use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint, Ranged};

use crate::time::Epoch;

/// The time axis of a pass's figures: x is seconds since `start`, drawn over `0..span_s` with UTC
/// labels at round times; the stretches of `shaded_s` are shaded.
#[derive(Debug, Clone, PartialEq)]
pub struct TimeAxis {
    /// The pass's first sample.
    pub start: Epoch,
    /// Its span, s.
    pub span_s: f64,
    /// Stretches to shade, s since `start` (eclipses).
    pub shaded_s: Vec<(f64, f64)>,
    /// What the shading means, for the legend.
    pub shade_name: String,
}

impl TimeAxis {
    /// Tick positions (s since the start) at round UTC times, 4 to 10 of them, and their labels.
    pub(super) fn ticks(&self) -> Vec<(f64, String)> {
        const STEPS_S: [f64; 19] = [
            1.0, 2.0, 5.0, 10.0, 15.0, 30.0, 60.0, 120.0, 300.0, 600.0, 900.0, 1800.0, 3600.0,
            7200.0, 10800.0, 21600.0, 43200.0, 86400.0, 172800.0,
        ];
        let span = self.span_s.max(1.0);
        let step = STEPS_S
            .iter()
            .copied()
            .find(|s| span / s <= 8.0)
            .unwrap_or(span / 8.0);
        let utc = self.start.as_naive_utc().and_utc();
        let start_s = utc.timestamp() as f64 + f64::from(utc.timestamp_subsec_nanos()) * 1e-9;
        let first = (start_s / step).ceil() * step - start_s;
        let mut out = vec![];
        let mut x = first;
        while x <= span + 1e-9 {
            let label = self
                .start
                .add_seconds(x)
                .map(|e| e.to_iso8601_ms())
                .unwrap_or_default();
            let text = match () {
                _ if label.len() < 19 => String::new(),
                _ if self.span_s > 86400.0 => format!("{} {}", &label[5..10], &label[11..16]),
                _ if step < 60.0 => label[11..19].to_owned(),
                _ => label[11..16].to_owned(),
            };
            out.push((x, text));
            x += step;
        }
        out
    }

    /// The x axis label: UTC and the day of the start.
    pub(super) fn label(&self) -> String {
        let iso = self.start.to_iso8601_ms();
        let day = iso.get(..10).unwrap_or("");
        if self.span_s > 86400.0 {
            format!("UTC (month-day hour:minute), from {day}")
        } else {
            format!("UTC on {day}")
        }
    }
}

/// An f64 axis with its ticks where the figure puts them (round UTC times, round numbers).
pub(super) struct TickedAxis {
    pub(super) range: std::ops::Range<f64>,
    pub(super) ticks: Vec<f64>,
}

impl Ranged for TickedAxis {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        let share = (value - self.range.start) / (self.range.end - self.range.start);
        let pixels = f64::from(limit.1 - limit.0) * share;
        limit.0 + pixels.clamp(-1e6, 1e6).round() as i32
    }

    fn key_points<Hint: KeyPointHint>(&self, hint: Hint) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            vec![]
        } else {
            self.ticks.clone()
        }
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.range.clone()
    }
}

/// At most `max` ticks at round numbers (1, 2 or 5 times a power of ten) within `range`.
pub(super) fn nice_ticks(range: &std::ops::Range<f64>, max: usize) -> Vec<f64> {
    let span = range.end - range.start;
    if !(span.is_finite() && span > 0.0) {
        return vec![];
    }
    let raw = span / max as f64;
    let power = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * power)
        .find(|s| span / s <= max as f64)
        .unwrap_or(10.0 * power);
    let first = (range.start / step).ceil();
    (0..=max + 1)
        .map(|k| (first + k as f64) * step)
        .filter(|x| *x <= range.end)
        .map(|x| if x.abs() < 1e-12 * step { 0.0 } else { x })
        .collect()
}

/// A tick label: at most 4 significant decimals, no trailing zeros, no `-0` (ticks like `2000.0`
/// and `-0.0` read as noise).
pub(super) fn tick(v: f64) -> String {
    let text = if v.abs() >= 1e5 || (v != 0.0 && v.abs() < 1e-3) {
        format!("{v:.2e}")
    } else {
        let s = format!("{v:.4}");
        s.trim_end_matches('0').trim_end_matches('.').to_owned()
    };
    if text == "-0" { "0".to_owned() } else { text }
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;

    /// A time axis from `start` over `span_s`, with one shaded stretch (100-200 s).
    pub(in crate::report) fn axis(start: &str, span_s: f64) -> TimeAxis {
        TimeAxis {
            start: Epoch::parse_iso8601(start).unwrap(),
            span_s,
            shaded_s: vec![(100.0, 200.0)],
            shade_name: "eclipse".into(),
        }
    }

    #[test]
    fn time_ticks_fall_on_round_utc_times() {
        let hour = axis("2017-08-19T12:34:56Z", 3600.0).ticks();
        let labels: Vec<&str> = hour.iter().map(|t| t.1.as_str()).collect();
        assert_eq!(
            labels,
            ["12:40", "12:50", "13:00", "13:10", "13:20", "13:30"]
        );
        assert!((hour[0].0 - 304.0).abs() < 1e-9);
        let minute = axis("2017-08-19T12:34:56.5Z", 60.0).ticks();
        assert_eq!(minute[0].1, "12:35:00");
        assert!((minute[0].0 - 3.5).abs() < 1e-9);
        let days = axis("2017-08-19T23:00:00Z", 3.0 * 86400.0).ticks();
        assert!(days.len() >= 3 && days.len() <= 9, "{days:?}");
        assert_eq!(days[0].1, "08-20 00:00");
    }

    #[test]
    fn ticks_read_as_numbers() {
        assert_eq!(tick(2000.0), "2000");
        assert_eq!(tick(-0.0), "0");
        assert_eq!(tick(-0.00001), "-1.00e-5");
        assert_eq!(tick(0.25), "0.25");
        assert_eq!(tick(-1.5), "-1.5");
        assert_eq!(tick(123_456.0), "1.23e5");
    }
}

//! The checks of a pass, judged from typed residual series with their expected spread
//! ([`ResidualSeries`], built by the pipeline with [`crate::validate::spread`]).
//!
//! | sensor | metric | residual | unit | reference |
//! |---|---|---|---|---|
//! | attitude | fit status, reduced chi2 | whitened fit residuals | - | chi2 of the fit's degrees of freedom |
//! | magnetometer | direction residual | angle calibrated vs predicted field | deg | Rayleigh |
//! | magnetometer | magnitude residual | `|B_cal| - |B_model|` | nT | normal |
//! | each photodiode | output residual with albedo model | measured - predicted | counts | normal |
//! | uv | Sun angle residual | measured - predicted incidence | deg | normal |
//! | ir | crossing timing residual | detected - predicted crossing | s | normal |
//! | ir | crossing time offset (entries and exits averaged) | mean entry and exit residual | s | normal, one value |
//! | ir | crossing miss rate (grazes excluded) | missed / predicted | fraction | fixed [`IR_MISS_RATE_MAX`] |
//!
//! Each threshold is the error model's at the false-alarm probability (the spacecraft file's
//! `[validation] false_alarm_probability`, else
//! [`DEFAULT_FALSE_ALARM_PROBABILITY`]), unless the file's
//! `[validation]` table gives the check's own limit.

use super::check::{Check, Threshold, ThresholdSource};
use super::error_model::{
    DEFAULT_FALSE_ALARM_PROBABILITY, Dof, NOISE_SIGMA_REL, ResidualSeries, normal_quantile,
};
use super::stats::{Quantiles, Verdict};
use crate::attitude::FitStatus;
use crate::spacecraft::ValidationThresholds;

/// Largest IR miss rate (grazes excluded) by default: 1 in 10 predicted crossings.
pub const IR_MISS_RATE_MAX: f64 = 0.1;

/// Fewest valid samples of a sensor the spacecraft declares for its checks to judge it; with fewer
/// (a missing column, a dead or stuck sensor) its checks say `insufficient_data`.
pub const MIN_VALID_SAMPLES: usize = 10;

/// What the attitude check judges of the fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitSummary {
    /// The fit's status.
    pub status: FitStatus,
    /// Its reduced chi-square (whitened by the spacecraft file's noise).
    pub chi2_reduced: f64,
    /// Its residual rows (three per field or Sun vector, one per photodiode Sun equation).
    pub rows: usize,
}

/// The magnetometer's residual series.
#[derive(Debug, Clone, Default)]
pub struct MagnetometerSeries {
    /// Angle between the calibrated and the predicted field direction, deg ([`Dof::Two`]).
    pub direction_deg: ResidualSeries,
    /// `|B_cal| - |B_model|`, nT.
    pub magnitude_nt: ResidualSeries,
}

/// One photodiode's residual series.
#[derive(Debug, Clone)]
pub struct PhotodiodeSeries {
    /// The photodiode's name.
    pub name: String,
    /// Valid samples in the telemetry.
    pub valid_samples: usize,
    /// Measured - predicted output with the albedo model, counts.
    pub counts: ResidualSeries,
    /// Measured - predicted output without the albedo model, counts (reported, not judged).
    pub counts_no_albedo: ResidualSeries,
}

/// The UV sensor's residual series.
#[derive(Debug, Clone)]
pub struct UvSeries {
    /// Valid samples in the telemetry.
    pub valid_samples: usize,
    /// Measured - predicted Sun incidence, deg.
    pub angle_deg: ResidualSeries,
}

/// The IR horizon sensor's residuals.
#[derive(Debug, Clone)]
pub struct IrSeries {
    /// Valid samples in the telemetry.
    pub valid_samples: usize,
    /// Detected - predicted crossing times, s (`None` when the sensor was not calibrated).
    pub timing_s: Option<ResidualSeries>,
    /// Their offset, s: the entries' mean and the exits' mean averaged, one value (a limb height
    /// error cancels in it; late stamps and a turn along the sweep do not).
    pub offset_s: Option<ResidualSeries>,
    /// Missed predicted crossings over those expected, grazes excluded (None without any, or
    /// without an IR calibration).
    pub miss_rate: Option<f64>,
}

/// Every residual of a pass.
#[derive(Debug, Clone)]
pub struct PassSeries {
    /// The attitude fit.
    pub fit: FitSummary,
    /// The magnetometer.
    pub magnetometer: MagnetometerSeries,
    /// The photodiodes, in the spacecraft file's order.
    pub photodiodes: Vec<PhotodiodeSeries>,
    /// The UV sensor, if the spacecraft has one.
    pub uv: Option<UvSeries>,
    /// The IR horizon sensor, if the spacecraft has one.
    pub ir: Option<IrSeries>,
}

/// The metrics of the residual checks (`metric` of a check in `result.json`), shared by the checks
/// and the report's residual figures.
pub mod metric {
    /// The magnetometer's field direction.
    pub const MAG_DIRECTION: &str = "direction residual";
    /// The magnetometer's field magnitude.
    pub const MAG_MAGNITUDE: &str = "magnitude residual";
    /// A photodiode's output, with the albedo model.
    pub const PHOTODIODE: &str = "output residual with albedo model";
    /// The UV sensor's Sun incidence angle.
    pub const UV_ANGLE: &str = "Sun angle residual";
    /// The IR horizon sensor's crossing times.
    pub const IR_TIMING: &str = "crossing timing residual";
}

/// The false-alarm probability of each error-model threshold.
pub fn false_alarm_probability(file: &ValidationThresholds) -> f64 {
    file.false_alarm_probability
        .unwrap_or(DEFAULT_FALSE_ALARM_PROBABILITY)
}

/// All checks of a pass, in a fixed order: attitude, magnetometer, photodiodes, UV, IR.
pub fn judge(series: &PassSeries, file: &ValidationThresholds) -> Vec<Check> {
    let p = false_alarm_probability(file);
    let mut out = vec![attitude_check(&series.fit, file, p)];
    let m = &series.magnetometer;
    out.push(Check::of_series(
        "magnetometer",
        metric::MAG_DIRECTION,
        "deg",
        &m.direction_deg,
        Dof::Two,
        file.magnetometer_direction_deg,
        p,
    ));
    out.push(Check::of_series(
        "magnetometer",
        metric::MAG_MAGNITUDE,
        "nT",
        &m.magnitude_nt,
        Dof::One,
        file.magnetometer_magnitude_nt,
        p,
    ));
    for pd in &series.photodiodes {
        let metric = metric::PHOTODIODE;
        if pd.valid_samples < MIN_VALID_SAMPLES {
            out.push(Check::insufficient(&pd.name, metric, "counts"));
            continue;
        }
        let limit = file.photodiode_counts_for(&pd.name);
        out.push(Check::of_series(
            &pd.name,
            metric,
            "counts",
            &pd.counts,
            Dof::One,
            limit,
            p,
        ));
        let mut no_albedo = Check::of_series(
            &pd.name,
            "output residual without albedo model (for comparison)",
            "counts",
            &pd.counts_no_albedo,
            Dof::One,
            limit,
            p,
        );
        no_albedo.verdict = Verdict::NotAvailable;
        out.push(no_albedo);
    }
    if let Some(uv) = &series.uv {
        let metric = metric::UV_ANGLE;
        out.push(if uv.valid_samples < MIN_VALID_SAMPLES {
            Check::insufficient("uv", metric, "deg")
        } else {
            Check::of_series(
                "uv",
                metric,
                "deg",
                &uv.angle_deg,
                Dof::One,
                file.uv_angle_deg,
                p,
            )
        });
    }
    if let Some(ir) = &series.ir {
        out.extend(ir_checks(ir, file, p));
    }
    out
}

fn ir_checks(ir: &IrSeries, file: &ValidationThresholds, p: f64) -> Vec<Check> {
    let (timing, misses) = (metric::IR_TIMING, "crossing miss rate (grazes excluded)");
    if ir.valid_samples < MIN_VALID_SAMPLES {
        return vec![
            Check::insufficient("ir", timing, "s"),
            Check::insufficient("ir", misses, "fraction"),
        ];
    }
    let (Some(series), Some(offset)) = (&ir.timing_s, &ir.offset_s) else {
        return vec![];
    };
    vec![
        Check::of_series("ir", timing, "s", series, Dof::One, file.ir_timing_s, p),
        Check::of_series(
            "ir",
            "crossing time offset (entries and exits averaged)",
            "s",
            offset,
            Dof::One,
            None,
            p,
        ),
        Check::q95(
            "ir",
            misses,
            "fraction",
            ir.miss_rate,
            Threshold::pick(
                file.ir_miss_rate,
                || IR_MISS_RATE_MAX,
                ThresholdSource::Default,
            ),
        ),
    ]
}

/// The attitude fit: a fit that did not converge (or is ambiguous or unobservable) fails whatever
/// its residuals; a converged one fails when its reduced chi2 exceeds the `1 - p` quantile of
/// chi2(nu) / nu, nu its residual rows (Wilson-Hilferty), times `(1 + NOISE_SIGMA_REL)^2` (the declared
/// noise is known to that much), or the spacecraft file's `attitude_chi2_reduced`.
pub fn attitude_check(fit: &FitSummary, file: &ValidationThresholds, p: f64) -> Check {
    let metric = format!("fit status {}, reduced chi2", fit.status.words());
    let (threshold, source) = match file.attitude_chi2_reduced {
        Some(limit) => (limit, ThresholdSource::SpacecraftFile),
        None => (
            (1.0 + NOISE_SIGMA_REL).powi(2) * chi2_reduced_quantile(fit.rows.max(1), 1.0 - p),
            ThresholdSource::ErrorModel,
        ),
    };
    let stats = Quantiles::of([fit.chi2_reduced]);
    let within = Verdict::from_q95(stats.as_ref(), threshold) == Verdict::Pass;
    Check {
        stats,
        threshold: Some(threshold),
        threshold_source: source,
        false_alarm_probability: (source == ThresholdSource::ErrorModel).then_some(p),
        verdict: if fit.status == FitStatus::Converged && within {
            Verdict::Pass
        } else {
            Verdict::Fail
        },
        ..Check::not_judged("attitude", &metric, "")
    }
}

/// The `p` quantile of chi2(nu) / nu by the Wilson-Hilferty cube: `(1 - a + z sqrt(a))^3`,
/// `a = 2 / (9 nu)`, z the normal quantile (within 1e-3 of the exact quantile for nu >= 10).
pub fn chi2_reduced_quantile(nu: usize, p: f64) -> f64 {
    let a = 2.0 / (9.0 * nu as f64);
    (1.0 - a + normal_quantile(p) * a.sqrt()).powi(3)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chi2_quantiles_match_published_values() {
        // chi2 tables: the 0.99 quantile of 10 dof is 23.209, of 100 dof 135.807
        assert!((chi2_reduced_quantile(10, 0.99) * 10.0 - 23.209).abs() < 0.05);
        assert!((chi2_reduced_quantile(100, 0.99) * 100.0 - 135.807).abs() < 0.05);
    }

    #[test]
    fn the_attitude_check_fails_an_unconverged_fit_and_an_excess_chi2() {
        let file = ValidationThresholds::default();
        let mut fit = FitSummary {
            status: FitStatus::Converged,
            chi2_reduced: 1.0,
            rows: 30_000,
        };
        let c = attitude_check(&fit, &file, 1e-3);
        assert_eq!(c.verdict, Verdict::Pass);
        assert!(
            !c.words(false).contains("NaN") && c.words(false).contains("<= 1.241"),
            "{}",
            c.words(false)
        );
        fit.chi2_reduced = 1.3;
        assert_eq!(attitude_check(&fit, &file, 1e-3).verdict, Verdict::Fail);
        fit.chi2_reduced = 1.0;
        fit.status = FitStatus::NotConverged;
        assert_eq!(attitude_check(&fit, &file, 1e-3).verdict, Verdict::Fail);
    }
}

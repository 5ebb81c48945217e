//! The report's opening: the pass's verdict with its likely cause and the data-quality warnings, and
//! the calibration it hands on
//! (`calibration` in `result.json`), before the checks and the figures.

use super::PassOutcome;
use crate::calibrate::final_calibration::{
    CalibrationSource, DetectorLevels, FinalCalibration, FinalMagnetometer,
};
use crate::report::{Block, Section};
use crate::sensors::magnetometer::SensingAxes;

use super::report::{fmt, plus_minus};

/// The names of the magnetometer's axes.
const AXES: [&str; 3] = ["x", "y", "z"];

/// The verdict of the pass and its likely causes.
pub(super) fn verdict(o: &PassOutcome) -> Section {
    let v = &o.validation;
    let mut s = Section::new("verdict", "Verdict");
    let label = if v.failed.is_empty() {
        "every check passed".to_owned()
    } else {
        format!("failed: {}", v.failed.join(", "))
    };
    s.push(Block::Verdict {
        label,
        verdict: v.overall,
    });
    for c in &v.likely_causes {
        s.push(Block::Text(format!(
            "Likely cause: {}: {}.",
            c.sensor, c.reason
        )));
    }
    if !o.quality.warnings.is_empty() {
        s.push(Block::Text(format!(
            "Data-quality warnings ({}): {}.",
            o.quality.warnings.len(),
            o.quality.warnings.join("; ")
        )));
    }
    s.push(Block::Text(format!(
        "Each residual check judges its residuals over their expected spread (sensor noise, \
         calibration, attitude and model errors): its threshold, in sigma, is the error model's at a \
         false-alarm probability of {} per check, unless the spacecraft file's [validation] table \
         sets one. Checks marked \"follows from\" fail because of the sensor named.",
        crate::validate::check::percent(v.false_alarm_probability)
    )));
    s
}

/// The calibration the pass hands on.
pub(super) fn calibration(o: &PassOutcome) -> Section {
    let c = &o.calibration;
    let mut s = Section::new("calibration", "Calibration to use");
    push_magnetometer(&mut s, &c.magnetometer);
    push_sensing_axes(&mut s, &c.magnetometer);
    s.push(detector_table(c));
    if let Some(ir) = &c.ir {
        s.push(Block::Text(format!(
            "IR horizon sensor levels: space {} counts, Earth {} counts, noise {} counts.",
            fmt(ir.space_level_counts, 1),
            fmt(ir.earth_level_counts, 1),
            fmt(ir.noise_counts, 2)
        )));
    }
    for check in o
        .validation
        .checks
        .iter()
        .filter(|c| is_plausibility(&c.metric))
    {
        s.push(Block::Verdict {
            label: check.words(false),
            verdict: check.verdict,
        });
    }
    s
}

/// The magnetometer calibration: where it comes from, and per axis its bias and its row of C with
/// their sigmas.
fn push_magnetometer(s: &mut Section, m: &FinalMagnetometer) {
    let source = match m.source {
        CalibrationSource::Joint => {
            "refined jointly with the attitude (the fit converged); the magnitude-only calibration is the cross-check below"
        }
        CalibrationSource::MagnitudeOnly => {
            "from the field magnitudes alone (the attitude fit did not converge, so no joint refinement is used)"
        }
    };
    s.push(Block::Text(format!(
        "Magnetometer: {source}. B_mag = C (B_meas - bias); the plausibility checks below compare C \
         with the declared mounting."
    )));
    s.push(Block::Table {
        header: vec![
            "axis".into(),
            "bias, nT".into(),
            "sigma, nT".into(),
            "C row".into(),
            "sigma of C row".into(),
        ],
        rows: (0..3)
            .map(|i| {
                vec![
                    AXES[i].into(),
                    fmt(m.bias_nt[i], 1),
                    fmt(m.bias_sigma_nt[i], 1),
                    m.correction[i].map(|x| fmt(x, 5)).join(" "),
                    m.correction_sigma[i].map(|x| fmt(x, 5)).join(" "),
                ]
            })
            .collect(),
    });
}

/// The magnetometer's sensing axes (the rows of C^-1), when C is invertible: scale factors and
/// non-orthogonalities with their 1-sigma.
fn push_sensing_axes(s: &mut Section, m: &FinalMagnetometer) {
    if let Some((value, sigma)) = m.sensing_axes() {
        let mut rows: Vec<Vec<String>> = (0..3)
            .map(|i| {
                vec![
                    format!("scale factor {}", AXES[i]),
                    plus_minus(value.scale[i], sigma.scale[i], 5),
                ]
            })
            .collect();
        rows.extend(SensingAxes::PAIRS.iter().enumerate().map(|(k, &(i, j))| {
            vec![
                format!("non-orthogonality {}-{}, deg", AXES[i], AXES[j]),
                plus_minus(
                    value.nonorthogonality_rad[k].to_degrees(),
                    sigma.nonorthogonality_rad[k].to_degrees(),
                    3,
                ),
            ]
        }));
        s.push(Block::Text(
            "Sensing axes (the rows of C^-1): scale factors, and each pair's departure from 90 deg; \
             1-sigma to first order from the sigmas of C's elements, taken as independent."
                .into(),
        ));
        s.push(Block::Table {
            header: vec!["estimate".into(), "value +- 1-sigma".into()],
            rows,
        });
    }
}

/// The levels of the photodiodes and the UV sensor, a row each.
fn detector_table(c: &FinalCalibration) -> Block {
    let mut rows: Vec<Vec<String>> = c
        .photodiodes
        .iter()
        .map(|p| {
            vec![
                p.name.clone(),
                i0_cell(&p.levels),
                dark_cell(&p.levels),
                plus_minus(p.albedo_gain, p.albedo_gain_sigma, 3),
            ]
        })
        .collect();
    if let Some(u) = &c.uv {
        rows.push(vec!["uv".into(), i0_cell(u), dark_cell(u), "-".into()]);
    }
    Block::Table {
        header: vec![
            "sensor".into(),
            "I0, counts".into(),
            "dark, counts".into(),
            "albedo gain".into(),
        ],
        rows,
    }
}

/// True for the plausibility checks the calibration section shows (the summary shows the rest).
pub(super) fn is_plausibility(metric: &str) -> bool {
    metric.starts_with("calibration:")
}

/// A detector's I0 with its sigma, counts.
fn i0_cell(l: &DetectorLevels) -> String {
    plus_minus(l.i0_counts, l.i0_sigma_counts, 1)
}

/// A detector's dark level with its sigma, counts.
fn dark_cell(l: &DetectorLevels) -> String {
    plus_minus(l.dark_counts, l.dark_sigma_counts, 2)
}

//! One command per pass: read and check the telemetry, sample the orbit, field and Sun, calibrate
//! the magnetometer, reconstruct the attitude, validate it against the sensors, and write the
//! result, the attitude history (CSV and CCSDS AEM), the HTML report and the new calibration into the
//! spacecraft's history.
//!
//! # Outputs in the output folder
//! `result.json` (keys below), `attitude.csv`, `attitude.aem`, `attitude.json`, `report.html`; and a
//! new file in the history folder (default `history/` beside the spacecraft file), never replacing one.
//! Every path is checked before any work ([`crate::io::paths`]), and the outputs are written all or
//! nothing: into a staging folder, then moved into place, the history document last ([`run`]).
//!
//! # `result.json` keys (a contract; more may be added)
//! `calval_version`; `pass` (`spacecraft`, `start`, `end`, `duration_s`, `samples`); `inputs` (each
//! `path`, `sha256`); `tle` (`line`, `warning`); `settings`; `data_quality` (see
//! [`crate::validate::quality::DataQuality`]); `magnetometer` (the magnitude-only calibration, see
//! [`crate::calibrate::magnetometer`]); `attitude` (the fit, see [`crate::attitude`], with `motion`);
//! `attitude_sun_term` (see [`SunTermReport`]: whether the photodiodes' Sun directions refined the
//! fit, and the magnetometer-only fit's figures);
//! `settings.prior` (the prior's file or `null`), `settings.prior_source` (`--prior`, `history` or
//! `none`), `settings.prior_rejected` (a prior the pass contradicts, {`file`, `reason`}, or `null`:
//! [`calibrate_with_prior`]) and `settings.history_dir` (the history folder used);
//! `validation` (`checks`: each `sensor`, `metric`, `unit`, `stats` {`n`, `q50`, `q95`, `max`,
//! `rms`}, `threshold`, `threshold_source` (see [`ThresholdSource`]), `verdict`; `overall`: `pass` or
//! `fail`; `failed`: the failing sensors); `history_file`.
//!
//! # The TLE file
//! The one given, else the spacecraft file's `[orbit] tle` ([`read_tle`]).
//!
//! # The report's damping trend
//! The history folder's passes with a converged attitude, this one included, fitted as by
//! `calval damping` (see [`DampingTrend`]).

mod attitude_fit;
mod context;
mod damping;
mod error;
mod magnetometer;
mod no_magnetometer;
mod optical;
mod rejection;
mod report;
mod report_attitude;
mod report_calibration;
mod report_magnetometer;
mod report_optical;
mod report_residuals;
mod sun_term;
pub mod timing;
mod validation;
mod write;

use std::path::{Path, PathBuf};

use serde::Serialize;

pub use crate::validate::magnetometer_residuals::MagResiduals;
pub use crate::validate::optical_residuals::OpticalResiduals;
pub use context::{InputFile, LoadOptions, PassContext, column_names, read_tle};
pub use damping::DampingTrend;
pub use error::{PipelineError, Result};
pub use magnetometer::{
    PriorChoice, calibrate_pass, calibrate_pooled, calibrate_pooled_with_prior,
    calibrate_with_prior, latest_before, pooled_calibration_document, read_prior,
};
pub use sun_term::SunTermReport;
pub use timing::{Stage, StageTimes};
pub use validation::Validation;

use crate::attitude::AttitudeFit;
use crate::attitude::output::AemHeader;
use crate::calibrate::final_calibration::FinalCalibration;
use crate::calibrate::history::{self, CalibrationDocument, PassAttitude, PassInfo};
use crate::calibrate::magnetometer::MagnetometerCalibration;
use crate::calibrate::optical::OpticalCalibration;
use crate::io::paths::{InputPath, OutputPath};
use crate::validate::Verdict;
use crate::validate::quality::{self, DataQuality};
use write::result_document;

/// What to run on.
#[derive(Debug, Clone)]
pub struct PipelineInputs {
    /// Spacecraft description.
    pub spacecraft: PathBuf,
    /// Telemetry CSV.
    pub telemetry: PathBuf,
    /// TLE file (else the spacecraft file's `[orbit] tle`).
    pub tle: Option<PathBuf>,
    /// A previous calibration to use as the prior (else the latest earlier one in the history).
    pub prior: Option<PathBuf>,
    /// Output folder.
    pub out_dir: PathBuf,
    /// History folder (default `history/` beside the spacecraft file).
    pub history_dir: Option<PathBuf>,
    /// Optional unknowns of the attitude fit and its windows.
    pub fit: crate::attitude::FitOptions,
    /// Largest |pass start - element epoch| accepted, days
    /// ([`crate::orbit::tle::DEFAULT_MAX_TLE_AGE_DAYS`] by default).
    pub max_tle_age_days: f64,
}

impl PipelineInputs {
    /// A pass calibrated with the default options into `dir/out`, its history in `dir/history`
    /// (the layout of the tests, benchmarks and campaigns).
    pub fn in_folder(spacecraft: &Path, telemetry: &Path, tle: &Path, dir: &Path) -> Self {
        Self {
            spacecraft: spacecraft.to_owned(),
            telemetry: telemetry.to_owned(),
            tle: Some(tle.to_owned()),
            prior: None,
            out_dir: dir.join("out"),
            history_dir: Some(dir.join("history")),
            fit: Default::default(),
            max_tle_age_days: crate::orbit::tle::DEFAULT_MAX_TLE_AGE_DAYS,
        }
    }
}

/// The files `calibrate` writes into its output folder.
pub const OUTPUT_FILES: [&str; 5] = [
    "result.json",
    "attitude.csv",
    "attitude.json",
    "attitude.aem",
    "report.html",
];

/// Told about each step as it starts, for a progress display.
pub trait Progress {
    /// A step starts.
    fn step(&mut self, name: &str);
}

/// No progress display.
pub struct Quiet;

impl Progress for Quiet {
    fn step(&mut self, _name: &str) {}
}

/// The pass summary written to `result.json`.
#[derive(Debug, Clone, Serialize)]
pub struct PassInfoOut {
    /// Spacecraft name.
    pub spacecraft: String,
    /// First sample.
    pub start: String,
    /// Last sample.
    pub end: String,
    /// Length, s.
    pub duration_s: f64,
    /// Rows.
    pub samples: usize,
}

impl PassInfoOut {
    /// The summary of a loaded pass.
    pub fn of(ctx: &PassContext) -> Self {
        let times = &ctx.telemetry.times;
        let (first, last) = (times[0], times[times.len() - 1]);
        Self {
            spacecraft: ctx.spacecraft.name.clone(),
            start: first.to_iso8601_ms(),
            end: last.to_iso8601_ms(),
            duration_s: last.seconds_since(&first),
            samples: times.len(),
        }
    }
}

/// Everything a pass produced.
pub struct PassOutcome {
    /// The loaded inputs.
    pub ctx: PassContext,
    /// Data quality.
    pub quality: DataQuality,
    /// Magnitude-only magnetometer calibration (the cross-check of `calibration`).
    pub magnetometer: MagnetometerCalibration,
    /// The calibration the pass hands on (`calibration` in `result.json` and the history).
    pub calibration: FinalCalibration,
    /// The attitude fit (with the Sun term when it was used).
    pub attitude: AttitudeFit,
    /// What the Sun term did, with the magnetometer-only fit's figures.
    pub sun_term: SunTermReport,
    /// Magnetometer residuals of the fit.
    pub mag_residuals: MagResiduals,
    /// Photodiode, UV and IR calibration (its `sun_projections` empty: the Sun term's, not kept).
    pub optical: crate::calibrate::optical::OpticalCalibration,
    /// Their measured and predicted outputs (the photodiodes' spread terms, `pd_terms`, empty:
    /// the validation's series hold them).
    pub optical_residuals: crate::validate::optical_residuals::OpticalResiduals,
    /// Validation.
    pub validation: Validation,
    /// The residual series the validation judged, with their expected spread.
    pub series: crate::validate::sensor_checks::PassSeries,
    /// The history folder: `--history-dir`, else `history/` beside the spacecraft file.
    pub history_dir: PathBuf,
    /// Where the calibration went in the history.
    pub history_file: PathBuf,
    /// The damping trend over the history, this pass included.
    pub damping: DampingTrend,
    /// The prior used, if any.
    pub prior: Option<PathBuf>,
    /// A prior the pass contradicts and did not use: its file and why.
    pub prior_rejected: Option<(PathBuf, String)>,
    /// How long each stage took (in `result.json`: up to the report; here: the writing too).
    pub timings: StageTimes,
}

/// Runs a pass end to end and writes its outputs: all of them or none (see [`write_pass`]).
pub fn run(inputs: &PipelineInputs, progress: &mut dyn Progress) -> Result<PassOutcome> {
    progress.step("checking paths, reading inputs and sampling orbit, field and Sun");
    let mut clock = timing::Clock::new(progress);
    let history_dir = inputs
        .history_dir
        .clone()
        .unwrap_or_else(|| default_history_dir(&inputs.spacecraft));
    let options = load_options(inputs, &history_dir);
    let mut ctx = PassContext::load_with(
        &inputs.spacecraft,
        &inputs.telemetry,
        inputs.tle.as_deref(),
        &options,
    )?;
    clock.add(&ctx.load_times);
    clock.start(Stage::Screening);
    let mut quality = quality::check(&ctx.raw_telemetry(), &column_names(&ctx.spacecraft));
    clock.stop();
    if no_magnetometer::too_few(&ctx) {
        return Err(no_magnetometer::judge(&ctx, quality, inputs, &history_dir)?);
    }
    let start = ctx.telemetry.times[0];
    let candidate = inputs
        .prior
        .clone()
        .or_else(|| latest_before(&history_dir, &start));
    clock.start(Stage::MagnetometerCalibration);
    let (mut magcal, prior_choice) = calibrate_with_candidate(&mut ctx, candidate, &mut quality)?;
    let (prior_path, prior) = (prior_choice.path.clone(), prior_choice.prior.clone());
    clock.start(Stage::AttitudeFit);
    let excluded_before_fit = ctx.mask.count();
    let pass_fit = attitude_fit::fit_pass(&mut ctx, &magcal, &inputs.fit)?;
    if ctx.mask.count() > excluded_before_fit {
        clock.start(Stage::MagnetometerCalibration);
        // The fit's rejections are left out of the magnitude-only calibration too.
        magcal = calibrate_pass(&mut ctx, prior.as_ref())?;
    }
    clock.start(Stage::Optical);
    let optical = optical::calibrate(&ctx, pass_fit.fit(), optical::Use::SunTerm)?.0;
    clock.start(Stage::SunTerm);
    let (attitude, sun_term, optical, mut optical_residuals) =
        refine_with_sun_twice(&ctx, pass_fit, optical)?;
    clock.start(Stage::Validation);
    let (mag_residuals, validation, calibration, series) =
        validate(&ctx, &attitude, &magcal, &optical, &mut optical_residuals);
    quality.record_exclusions(&ctx.mask, &ctx.telemetry.times, &ctx.read_report);
    let mut doc = calibration_document(&ctx, &magcal, prior_path.as_deref());
    complete_history_document(&mut doc, &calibration, &attitude, &validation);
    clock.start(Stage::Damping);
    let history_file = history::next_name(&history_dir, &start);
    let damping = damping::trend(&ctx.spacecraft, &history_dir, Some((&history_file, &doc)));
    let mut outcome = PassOutcome {
        ctx,
        quality,
        magnetometer: magcal,
        calibration,
        attitude,
        sun_term,
        mag_residuals,
        optical,
        optical_residuals,
        validation,
        series,
        history_dir,
        history_file,
        damping,
        prior: prior_path,
        prior_rejected: prior_choice.rejected,
        timings: StageTimes::default(),
    };
    write::write_pass(&mut outcome, inputs, &doc, &mut clock)?;
    clock.stop();
    outcome.timings = clock.times();
    Ok(outcome)
}

/// What the loading of a pass checks besides its inputs: the prior (`--prior`) as an extra input,
/// the output and history folders as outputs, and the oldest element set accepted.
fn load_options(inputs: &PipelineInputs, history_dir: &Path) -> LoadOptions {
    LoadOptions {
        extra_inputs: inputs
            .prior
            .iter()
            .map(|p| InputPath::new("--prior", p))
            .collect(),
        outputs: vec![
            OutputPath::folder("--out", &inputs.out_dir, &OUTPUT_FILES),
            OutputPath::folder("--history-dir", history_dir, &[]),
        ],
        max_tle_age_days: inputs.max_tle_age_days,
        optical_columns: crate::io::telemetry::OpticalColumns::Required,
    }
}

/// The magnetometer calibration with the candidate prior (`--prior`, else the latest earlier pass
/// in the history), read here; a prior the pass contradicts is not used, and a data-quality
/// warning says so.
fn calibrate_with_candidate(
    ctx: &mut PassContext,
    candidate: Option<PathBuf>,
    quality: &mut DataQuality,
) -> Result<(MagnetometerCalibration, PriorChoice)> {
    let candidate = candidate
        .map(|path| read_prior(&path).map(|prior| (path, prior)))
        .transpose()?;
    let (magcal, prior_choice) = calibrate_with_prior(ctx, candidate)?;
    if let Some((path, reason)) = &prior_choice.rejected {
        quality
            .warnings
            .push(format!("prior {} not used: {reason}", path.display()));
    }
    Ok((magcal, prior_choice))
}

/// The attitude with the Sun term, and the optical calibration against it: the magnetometer-only
/// `pass_fit` and the `optical` calibration against it in, the attitude the pass keeps, the Sun
/// term's report and the optical calibration against the kept attitude out, with its residuals
/// (the calibration's photodiode equations, the Sun term's, not kept).
///
/// Two rounds: the photodiode calibration against the magnetometer-only attitude (1-2 deg off
/// on a fast tumble) biases I0 and the dark level by several of their sigmas, the same way for
/// every sample, which the fit cannot average out (issue 12). The first round gives the attitude
/// the photodiodes are calibrated against again; the second, with that calibration, is the Sun
/// term the pass keeps. It starts from the first round's minimum, nearer its own than the
/// magnetometer-only one (the prior stays centred on the magnetometer-only calibration). A second
/// round that does not converge keeps the first's fit.
fn refine_with_sun_twice(
    ctx: &PassContext,
    mut pass_fit: attitude_fit::PassFit,
    optical: OpticalCalibration,
) -> Result<(
    AttitudeFit,
    SunTermReport,
    OpticalCalibration,
    OpticalResiduals,
)> {
    let (refined, sun_term, optical, geometry) = sun_rounds(ctx, &mut pass_fit, optical)?;
    let attitude = attitude_fit::kept_fit(ctx, pass_fit, refined)?;
    // the geometry is not held through the Sun term (a long pass's is large): that of the last
    // calibration, when it was against the kept attitude, else computed again
    let geometry = geometry.map_or_else(|| optical::Geometry::of(ctx, &attitude), Ok)?;
    let residuals = optical::residuals(ctx, &attitude, &optical, &geometry);
    Ok((attitude, sun_term, optical, residuals))
}

/// The two rounds of [`refine_with_sun_twice`]: the refined fit the pass keeps (`None`: the
/// magnetometer-only one), the report and the optical calibration against the kept attitude (with
/// the pass's geometry there when the last calibration was against it).
fn sun_rounds(
    ctx: &PassContext,
    pass_fit: &mut attitude_fit::PassFit,
    mut optical: OpticalCalibration,
) -> Result<(
    Option<AttitudeFit>,
    SunTermReport,
    OpticalCalibration,
    Option<optical::Geometry>,
)> {
    // each round takes the calibration's photodiode equations: not held through its fits
    let projections = std::mem::take(&mut optical.sun_projections);
    let first = attitude_fit::refine_with_sun(ctx, pass_fit, &optical, projections, None)?;
    let Some(first_fit) = first.fit() else {
        return Ok((None, first.report, optical, None));
    };
    optical = optical::calibrate(ctx, first_fit, optical::Use::SunTerm)?.0;
    let projections = std::mem::take(&mut optical.sun_projections);
    let again = attitude_fit::refine_with_sun(ctx, pass_fit, &optical, projections, Some(&first))?;
    let (Some(fit), report) = again.into_fit() else {
        let (fit, report) = first.into_fit();
        return Ok((fit, report, optical, None));
    };
    let (optical, geometry) = optical::calibrate(ctx, &fit, optical::Use::Kept)?;
    Ok((Some(fit), report, optical, Some(geometry)))
}

/// The magnetometer residuals of the fitted attitude, then the pass's validation: its verdicts,
/// the final calibration and the residual series judged.
fn validate(
    ctx: &PassContext,
    attitude: &AttitudeFit,
    magcal: &MagnetometerCalibration,
    optical: &OpticalCalibration,
    optical_residuals: &mut OpticalResiduals,
) -> (
    MagResiduals,
    Validation,
    FinalCalibration,
    crate::validate::sensor_checks::PassSeries,
) {
    let mag_residuals =
        crate::validate::magnetometer_residuals::mag_residuals(&ctx.pass_data(), attitude, magcal);
    let (validation, calibration, series) = validation::validate_pass(
        ctx,
        attitude,
        magcal,
        optical,
        optical_residuals,
        &mag_residuals,
    );
    (mag_residuals, validation, calibration, series)
}

/// Completes the history document of a pass that ran through: its final calibration, the
/// attitude's status and mean rate (deg/s), and whether every magnetometer check passed.
fn complete_history_document(
    doc: &mut CalibrationDocument,
    calibration: &FinalCalibration,
    attitude: &AttitudeFit,
    validation: &Validation,
) {
    doc.calibration = Some(calibration.clone());
    doc.attitude = Some(PassAttitude {
        status: attitude.status.name().to_owned(),
        rate_norm_mean_deg_s: attitude.motion.rate_norm_mean_deg_s,
        rate_norm_sigma_deg_s: attitude.motion.rate_norm_sigma_deg_s,
    });
    doc.magnetometer_validated = Some(
        validation
            .checks
            .iter()
            .filter(|c| c.sensor == "magnetometer")
            .all(|c| c.verdict == Verdict::Pass),
    );
}

/// The AEM identification of a spacecraft: its file's `object_name` (else `name`) and `object_id`
/// (else `UNKNOWN`).
pub fn aem_header(sc: &crate::spacecraft::Spacecraft) -> AemHeader {
    AemHeader {
        object_name: sc.object_name.clone().unwrap_or_else(|| sc.name.clone()),
        object_id: sc.object_id.clone().unwrap_or_else(|| "UNKNOWN".into()),
        originator: "CALVAL".into(),
    }
}

/// The history folder of a spacecraft file: `history/` beside it.
pub fn default_history_dir(spacecraft: &Path) -> PathBuf {
    spacecraft
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
        .join("history")
}

/// The calibration document of a pass, as written into the history.
pub fn calibration_document(
    ctx: &PassContext,
    magcal: &MagnetometerCalibration,
    prior: Option<&Path>,
) -> CalibrationDocument {
    let times = &ctx.telemetry.times;
    CalibrationDocument {
        magnetometer: magcal.clone(),
        pass: PassInfo {
            spacecraft: ctx.spacecraft.name.clone(),
            start: times[0],
            end: times[times.len() - 1],
            telemetry: ctx.telemetry_path.display().to_string(),
            tle: ctx.tle_path.display().to_string(),
            prior: prior.map(|p| p.display().to_string()),
            calval_version: env!("CARGO_PKG_VERSION").to_owned(),
            pooled: vec![],
        },
        attitude: None,
        magnetometer_validated: None,
        calibration: None,
    }
}

/// Adds a calibration document to the history folder, never replacing a file; returns its path.
pub fn append_to_history(
    folder: &Path,
    ctx: &PassContext,
    doc: &CalibrationDocument,
) -> Result<PathBuf> {
    history::append(folder, &ctx.telemetry.times[0], doc.to_json().as_bytes())
        .map_err(PipelineError::History)
}

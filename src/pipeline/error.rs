//! The errors of a pass: bad input, or a step that could not run.

use std::path::PathBuf;

use thiserror::Error;

/// Errors of a pass: bad input, or a step that could not run.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum PipelineError {
    /// A file could not be read.
    #[error("{}: cannot read: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// An input is unusable as a whole.
    #[error("{}: {reason}", path.display())]
    Input {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// The spacecraft file.
    #[error(transparent)]
    Spacecraft(#[from] crate::spacecraft::SpacecraftError),
    /// The telemetry file.
    #[error(transparent)]
    Telemetry(#[from] crate::io::telemetry::TelemetryError),
    /// The TLE file or the orbit.
    #[error(transparent)]
    Orbit(#[from] crate::orbit::OrbitError),
    /// The field model.
    #[error(transparent)]
    Geomag(#[from] crate::geomag::GeomagError),
    /// The environment.
    #[error(transparent)]
    Environment(#[from] crate::environment::EnvironmentError),
    /// No TLE file was given and the spacecraft file names none.
    #[error(
        "{}: no TLE file: the spacecraft file has no `[orbit] tle` key and none was given (--tle)",
        spacecraft.display()
    )]
    NoTle {
        /// The spacecraft file.
        spacecraft: PathBuf,
    },
    /// The TLE file named by the spacecraft file's `[orbit] tle` is unusable.
    #[error("{}:{line}: key `orbit.tle`: {source}", spacecraft.display())]
    SpacecraftTle {
        /// The spacecraft file.
        spacecraft: PathBuf,
        /// 1-based line of the key.
        line: usize,
        /// What is wrong with the TLE file (it names the file).
        source: crate::orbit::OrbitError,
    },
    /// The paths of the command (checked before any work).
    #[error(transparent)]
    Paths(#[from] crate::io::paths::PathError),
    /// SGP4 cannot start from the chosen element set.
    #[error("{}: {source}", path.display())]
    TleSet {
        /// The TLE file.
        path: PathBuf,
        /// What SGP4 said (it names the set's line).
        source: crate::orbit::OrbitError,
    },
    /// The orbit, field or Sun cannot be sampled at a telemetry time.
    #[error(
        "{}:{line}: time {time}: {source} (orbit from the element set at {}:{tle_line})",
        telemetry.display(),
        tle.display()
    )]
    Sample {
        /// The telemetry file.
        telemetry: PathBuf,
        /// 1-based line of the row (0 when unknown).
        line: u64,
        /// The row's time.
        time: crate::time::Epoch,
        /// The TLE file.
        tle: PathBuf,
        /// Line 1 of the element set.
        tle_line: usize,
        /// What failed (boxed: it is large and rare).
        source: Box<crate::environment::EnvironmentError>,
    },
    /// The attitude fit failed (a stage of it, `step`).
    #[error("{step}: {}: {source}", telemetry.display())]
    Attitude {
        /// The stage: the fit, its k-sigma rejection, the Sun term.
        step: &'static str,
        /// The telemetry file.
        telemetry: PathBuf,
        /// What the fit said.
        source: crate::attitude::AttitudeError,
    },
    /// The magnetometer calibration failed.
    #[error("magnetometer calibration: {}: {source}", telemetry.display())]
    Magnetometer {
        /// The telemetry file.
        telemetry: PathBuf,
        /// What the calibration said.
        source: crate::calibrate::magnetometer::MagCalError,
    },
    /// The optical calibration failed.
    #[error("optical calibration: {0}")]
    Optical(#[from] crate::calibrate::optical::OpticalError),
    /// A calibration document given or found as the prior is unreadable.
    #[error("prior: {0}")]
    PriorDocument(#[source] crate::calibrate::history::HistoryError),
    /// A calibration document is readable but unusable as a prior.
    #[error("prior: {}: {source}", path.display())]
    Prior {
        /// The document.
        path: PathBuf,
        /// Why it cannot serve.
        source: crate::calibrate::magnetometer::MagCalError,
    },
    /// A calibration document given as the prior did not converge.
    #[error(
        "prior: {}: its magnetometer calibration did not converge (status not_converged); a calibration that did not converge is never used as a prior",
        path.display()
    )]
    PriorNotConverged {
        /// The document.
        path: PathBuf,
    },
    /// The calibration history could not be written.
    #[error("history: {0}")]
    History(#[source] crate::calibrate::history::HistoryError),
    /// The report could not be built.
    #[error("report: {0}")]
    Report(#[from] crate::report::ReportError),
    /// An output could not be written.
    #[error(transparent)]
    Write(#[from] crate::io::WriteError),
    /// The telemetry cannot be screened sample by sample (a column out of range as a whole).
    #[error(transparent)]
    Screen(#[from] crate::validate::screen::ScreenError),
    /// The magnetometer has too few valid samples: the pass is judged (`result.json` and
    /// `report.html` written, the magnetometer `insufficient_data`, nothing else judged), but it has
    /// no calibration and no attitude. `calibrate` exits 1.
    #[error("{}: {reason} (result.json and report.html in {})", telemetry.display(), out_dir.display())]
    NoMagnetometer {
        /// The telemetry file.
        telemetry: PathBuf,
        /// What the screening found.
        reason: String,
        /// Where the verdicts went.
        out_dir: PathBuf,
    },
}

/// Result alias of the pipeline module.
pub type Result<T> = std::result::Result<T, PipelineError>;

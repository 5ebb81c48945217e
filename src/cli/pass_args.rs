//! The arguments every per-pass command shares: `--spacecraft`, `--telemetry`, `--tle`.

use std::path::PathBuf;

use calval::io::paths::{InputPath, OutputPath};
use calval::io::telemetry::OpticalColumns;
use calval::orbit::tle::DEFAULT_MAX_TLE_AGE_DAYS;
use calval::pipeline::{LoadOptions, PassContext};
use clap::Args;

use super::CliError;

/// One pass: its spacecraft, its telemetry and the element sets of its orbit.
#[derive(Args, Debug, Clone)]
pub struct PassArgs {
    /// Spacecraft description (TOML), e.g. calib/tns0-2/spacecraft.toml.
    #[arg(long)]
    pub spacecraft: PathBuf,
    /// Telemetry CSV of the pass.
    #[arg(long)]
    pub telemetry: PathBuf,
    /// TLE file (the set nearest before the first sample is used); default: the spacecraft
    /// file's `[orbit] tle`.
    #[arg(long)]
    pub tle: Option<PathBuf>,
    /// Largest distance between the element set's epoch and the pass start, days: a set farther
    /// away is refused before SGP4 runs (a warning is shown from 7 days).
    #[arg(long, default_value_t = DEFAULT_MAX_TLE_AGE_DAYS)]
    pub max_tle_age_days: f64,
}

impl PassArgs {
    /// `--max-tle-age-days`, checked: a positive finite number of days.
    pub fn max_tle_age_days(&self) -> Result<f64, CliError> {
        max_tle_age_days(self.max_tle_age_days)
    }

    /// The pass's inputs read and checked, the environment sampled; the element set's warning (a set
    /// far from the pass) printed. The paths of the whole command are checked first: its other
    /// inputs (`extra_inputs`) and every output, so that nothing is computed for a command that
    /// could not write its result.
    pub fn load(
        &self,
        extra_inputs: Vec<InputPath>,
        outputs: Vec<OutputPath>,
    ) -> Result<PassContext, CliError> {
        self.load_with(extra_inputs, outputs, OpticalColumns::Required)
    }

    /// As [`Self::load`], the photodiode columns of the telemetry required or not (`optical`).
    pub fn load_with(
        &self,
        extra_inputs: Vec<InputPath>,
        outputs: Vec<OutputPath>,
        optical: OpticalColumns,
    ) -> Result<PassContext, CliError> {
        let options = LoadOptions {
            extra_inputs,
            outputs,
            max_tle_age_days: self.max_tle_age_days()?,
            optical_columns: optical,
        };
        let ctx = PassContext::load_with(
            &self.spacecraft,
            &self.telemetry,
            self.tle.as_deref(),
            &options,
        )?;
        if let Some(w) = &ctx.tle_warning {
            eprintln!("calval: warning: {w}");
        }
        Ok(ctx)
    }
}

/// A `--max-tle-age-days` value, checked: a positive finite number of days.
pub fn max_tle_age_days(days: f64) -> Result<f64, CliError> {
    if days > 0.0 && days.is_finite() {
        Ok(days)
    } else {
        Err(CliError(format!(
            "argument --max-tle-age-days: {days} is not a positive number of days"
        )))
    }
}

/// The optional unknowns of the attitude fit and its windows.
#[derive(Args, Debug, Clone, Copy)]
pub struct FitArgs {
    /// Also fit a scale of the magnet's dipole (attitude.xi.dipole_scale).
    #[arg(long)]
    pub fit_dipole_scale: bool,
    /// Also fit the telemetry time offset, the true time of a sample minus its stamp
    /// (attitude.xi.time_offset_s).
    #[arg(long)]
    pub fit_time_offset: bool,
    /// Also fit the x and y moments of inertia relative to z (attitude.xi.inertia_scale).
    #[arg(long)]
    pub fit_inertia_ratios: bool,
    /// Fit the pass as one arc even when it does not fit within the noise (no windows).
    #[arg(long)]
    pub no_windows: bool,
}

impl FitArgs {
    /// As the library's options.
    pub fn options(&self) -> calval::attitude::FitOptions {
        calval::attitude::FitOptions {
            dipole_scale: self.fit_dipole_scale,
            time_offset: self.fit_time_offset,
            inertia_ratios: self.fit_inertia_ratios,
            no_windows: self.no_windows,
        }
    }
}

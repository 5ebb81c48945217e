//! The arguments every per-pass command shares: `--spacecraft`, `--telemetry`, `--tle`.

use std::path::PathBuf;

use calval::pipeline::PassContext;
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
}

impl PassArgs {
    /// The pass's inputs read and checked, the environment sampled; the element set's warning (a set
    /// far from the pass) printed.
    pub fn load(&self) -> Result<PassContext, CliError> {
        let ctx = PassContext::load(&self.spacecraft, &self.telemetry, self.tle.as_deref())?;
        if let Some(w) = &ctx.tle_warning {
            eprintln!("calval: warning: {w}");
        }
        Ok(ctx)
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

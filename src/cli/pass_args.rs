//! The arguments every per-pass command shares: `--spacecraft`, `--telemetry`, `--tle`.

use std::path::PathBuf;

use calval::pipeline::read_tle;
use calval::spacecraft::Spacecraft;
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
    /// The TLE file to use and its element sets (see [`read_tle`]).
    pub fn read_tle(
        &self,
        spacecraft: &Spacecraft,
    ) -> Result<(PathBuf, calval::orbit::TleFile), CliError> {
        Ok(read_tle(self.tle.as_deref(), spacecraft, &self.spacecraft)?)
    }
}

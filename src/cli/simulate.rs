//! `calval simulate`: a telemetry pass of known truth.

use std::path::PathBuf;

use calval::simulate::{Scenario, simulate};
use calval::spacecraft::Spacecraft;
use clap::Args;

use super::{CliError, Outcome};

#[derive(Args)]
pub struct SimulateArgs {
    /// Spacecraft description (TOML), e.g. calib/tns0-2/spacecraft.toml.
    #[arg(long)]
    spacecraft: PathBuf,
    /// Scenario (TOML), e.g. fixtures/scenarios/steady-2017-10-02.toml.
    #[arg(long)]
    scenario: PathBuf,
    /// Output folder: telemetry.csv and truth.json are written there.
    #[arg(long)]
    out: PathBuf,
}

pub fn run(args: &SimulateArgs) -> Result<Outcome, CliError> {
    let spacecraft = Spacecraft::read_toml(&args.spacecraft)?;
    let scenario = Scenario::read(&args.scenario)?;
    let pass = simulate(&spacecraft, &scenario)?;
    if let Some(w) = &pass.tle_warning {
        eprintln!("calval: warning: {w}");
    }
    pass.write(&args.out, &spacecraft)?;
    eprintln!(
        "calval simulate: {} samples of {} written to {}",
        pass.telemetry.times.len(),
        scenario.name,
        args.out.display()
    );
    Ok(Outcome::Success)
}

//! `calval simulate`: a telemetry pass of known truth.

use std::path::PathBuf;

use calval::io::paths::{self, InputPath, OutputPath};
use calval::io::staging::Staging;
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

/// The files written into `--out`.
const OUTPUT_FILES: [&str; 2] = ["telemetry.csv", "truth.json"];

pub fn run(args: &SimulateArgs) -> Result<Outcome, CliError> {
    let mut inputs = vec![
        InputPath::new("--spacecraft", &args.spacecraft),
        InputPath::new("--scenario", &args.scenario),
    ];
    let outputs = [OutputPath::folder("--out", &args.out, &OUTPUT_FILES)];
    paths::check(&inputs, &outputs)?;
    let spacecraft = Spacecraft::read_toml(&args.spacecraft)?;
    let scenario = Scenario::read(&args.scenario)?;
    let tle_role = format!(
        "key `tle` at {}:{}",
        args.scenario.display(),
        scenario.tle_line
    );
    inputs.push(InputPath::new(tle_role, &scenario.tle));
    paths::check(&inputs, &outputs)?;
    let pass = simulate(&spacecraft, &scenario)?;
    if let Some(w) = &pass.tle_warning {
        eprintln!("calval: warning: {w}");
    }
    let texts = [
        pass.telemetry.to_csv_string(&spacecraft.columns),
        pass.truth.to_json(),
    ];
    let mut staging = Staging::new();
    for (name, text) in OUTPUT_FILES.iter().zip(&texts) {
        staging.stage(&args.out.join(name), text.as_bytes())?;
    }
    staging.commit()?.finish();
    eprintln!(
        "calval simulate: {} samples of {} written to {}",
        pass.telemetry.times.len(),
        scenario.name,
        args.out.display()
    );
    Ok(Outcome::Success)
}

//! Command-line parsing and dispatch (binary only).

mod attitude;
mod bench;
mod calibrate;
mod campaign;
mod damping;
mod design;
mod env;
mod magcal;
mod optical;
mod pass_args;
mod simulate;
mod spacecraft;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// An error shown to the user: one line that names the file, line and field where it can.
#[derive(Debug)]
pub struct CliError(pub String);

impl std::fmt::Display for CliError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl<E: std::error::Error> From<E> for CliError {
    fn from(e: E) -> Self {
        CliError(e.to_string())
    }
}

/// How a command ended when it did not fail with an error.
pub enum Outcome {
    /// Everything passed.
    Success,
    /// A validation failed (exit code 1).
    #[allow(dead_code)]
    ValidationFailed,
}

impl Outcome {
    pub fn exit_code(&self) -> ExitCode {
        match self {
            Outcome::Success => ExitCode::SUCCESS,
            Outcome::ValidationFailed => ExitCode::from(1),
        }
    }
}

#[derive(Parser)]
#[command(
    name = "calval",
    version,
    about = "Attitude-sensor calibration and validation for small satellites"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Benchmark of calibrate end to end on simulated passes of growing length (time, peak memory).
    Bench(bench::BenchArgs),
    /// One pass end to end: calibrate, reconstruct the attitude, validate, report.
    Calibrate(calibrate::CalibrateArgs),
    /// Many passes calibrated (in parallel, resumed when unchanged), then the calibration trends
    /// over the mission, the damping and the passes that disagree: campaign.json, campaign.html.
    Campaign(campaign::CampaignArgs),
    /// Orbit, geomagnetic field and Sun along a TLE's orbit, one CSV row per step.
    Env(env::EnvArgs),
    /// A telemetry pass of known truth from a scenario: DIR/telemetry.csv and DIR/truth.json.
    Simulate(simulate::SimulateArgs),
    /// The rate trend over several passes: linear damping fit and the date of magnetic orientation.
    Damping(damping::DampingArgs),
    /// The paper's design checks: magnet dipole, magnetic parameter, resonance curves, rod losses.
    Design(design::DesignArgs),
    /// Check a spacecraft file and summarise it, or write a commented template to start one.
    Spacecraft(spacecraft::SpacecraftArgs),
    /// Magnetometer calibration of one pass against IGRF (bias, matrix, 1-sigma, history).
    Magcal(magcal::MagcalArgs),
    /// Attitude reconstruction of a pass: DIR/attitude.csv, attitude.json, attitude.aem.
    Attitude(attitude::AttitudeArgs),
    /// Photodiode, UV and IR calibration of a pass against a reconstructed attitude (JSON).
    Optical(optical::OpticalArgs),
    /// The main job on the bundled TNS-0 No. 2 data: simulate the steady pass and calibrate it, into reports/demo/.
    Demo {
        /// Output folder.
        #[arg(long, default_value = "reports/demo")]
        out: PathBuf,
    },
}

pub fn run() -> Result<Outcome, CliError> {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if e.use_stderr() => {
            // Bad arguments: clap's message, exit code 2.
            let _ = e.print();
            return Err(CliError(
                "invalid command-line arguments (see above)".into(),
            ));
        }
        Err(e) => {
            let _ = e.print(); // --help, --version
            return Ok(Outcome::Success);
        }
    };
    match cli.command {
        Command::Env(args) => env::run(&args),
        Command::Design(args) => design::run(&args),
        Command::Spacecraft(args) => spacecraft::run(&args),
        Command::Damping(args) => damping::run(&args),
        Command::Simulate(args) => simulate::run(&args),
        Command::Magcal(args) => magcal::run(&args),
        Command::Attitude(args) => attitude::run(&args),
        Command::Calibrate(args) => calibrate::run_calibrate(&args),
        Command::Campaign(args) => campaign::run(&args),
        Command::Bench(args) => bench::run_bench(&args),
        Command::Demo { out } => calibrate::demo(&out),
        Command::Optical(args) => optical::run(&args),
    }
}

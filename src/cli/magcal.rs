//! `calval magcal`: magnetometer calibration of one telemetry pass against IGRF along the orbit.
//!
//! Reads the spacecraft file (telemetry columns, magnetometer noise), the telemetry CSV and the TLE
//! file; propagates the orbit with the TLE set chosen for the pass start; evaluates IGRF-14 at each
//! sample with a complete magnetometer reading; runs `calval::calibrate::magnetometer::calibrate`;
//! writes the calibration document to `--out` atomically and adds it to the spacecraft's history
//! folder (default: `history/` beside the spacecraft file) without overwriting anything.
//!
//! In the written document `magnetometer.outliers` are 0-based telemetry data-row indices (file line
//! = index + 2), not indices among the samples used.

use std::path::PathBuf;

use calval::calibrate::history;
use calval::io::paths::{InputPath, OutputPath};
use calval::io::staging::Staging;
use calval::io::telemetry::OpticalColumns;
use calval::pipeline::{
    calibrate_with_prior, calibration_document, default_history_dir, read_prior,
};
use clap::Args;

use super::pass_args::PassArgs;
use super::{CliError, Outcome};

#[derive(Args)]
pub struct MagcalArgs {
    #[command(flatten)]
    pass: PassArgs,
    /// A previous calibration document (JSON) used as a prior.
    #[arg(long)]
    prior: Option<PathBuf>,
    /// Output calibration document (JSON, written atomically).
    #[arg(long)]
    out: PathBuf,
    /// History folder (default: `history/` beside the spacecraft file).
    #[arg(long)]
    history_dir: Option<PathBuf>,
}

pub fn run(args: &MagcalArgs) -> Result<Outcome, CliError> {
    let folder = args
        .history_dir
        .clone()
        .unwrap_or_else(|| default_history_dir(&args.pass.spacecraft));
    let extra_inputs = args
        .prior
        .iter()
        .map(|p| InputPath::new("--prior", p))
        .collect();
    let outputs = vec![
        OutputPath::file("--out", &args.out),
        OutputPath::folder("--history-dir", &folder, &[]),
    ];
    // The prior is read before the pass: a bad prior is refused before any work.
    let candidate = args
        .prior
        .as_ref()
        .map(|path| read_prior(path).map(|prior| (path.clone(), prior)))
        .transpose()?;
    // the magnetometer alone is used: a file of magnetometer columns is a pass
    let mut ctx = args
        .pass
        .load_with(extra_inputs, outputs, OpticalColumns::Optional)?;
    let (calibration, prior) = calibrate_with_prior(&mut ctx, candidate)?;
    if let Some((path, reason)) = &prior.rejected {
        eprintln!(
            "calval: warning: prior {} not used: {reason}",
            path.display()
        );
    }
    let document = calibration_document(&ctx, &calibration, prior.path.as_deref());
    let bytes = document.to_json();
    // All or nothing: --out in place first, then the history document; if that fails, --out is
    // put back as it was (dropping `committed` undoes the move).
    let mut staging = Staging::new();
    staging.stage(&args.out, bytes.as_bytes())?;
    let committed = staging.commit()?;
    let saved = history::append(&folder, &ctx.telemetry.times[0], bytes.as_bytes())?;
    committed.finish();
    let m = &document.magnetometer;
    println!(
        "calval magcal: {} samples, status {}, bias [{:.0}, {:.0}, {:.0}] nT (1-sigma [{:.0}, {:.0}, {:.0}]), residual RMS {:.0} -> {:.0} nT, {} outliers; wrote {} and {}",
        m.sample_count,
        m.status.name(),
        m.bias_nt[0],
        m.bias_nt[1],
        m.bias_nt[2],
        m.bias_sigma_nt[0],
        m.bias_sigma_nt[1],
        m.bias_sigma_nt[2],
        m.residual_rms_nt.before,
        m.residual_rms_nt.after,
        m.outliers.len(),
        args.out.display(),
        saved.display()
    );
    Ok(Outcome::Success)
}

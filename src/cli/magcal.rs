//! `calval magcal`: magnetometer calibration of one telemetry pass, or of several pooled, against
//! IGRF along the orbit.
//!
//! Reads the spacecraft file (telemetry columns, magnetometer noise and unit), each telemetry CSV
//! and the TLE file; propagates the orbit of each pass with the TLE set chosen for its start;
//! evaluates IGRF-14 at each sample with a complete magnetometer reading; runs
//! `calval::calibrate::magnetometer::calibrate` on all the passes' samples together; writes the
//! calibration document to `--out` atomically and adds it to the spacecraft's history folder
//! (default: `history/` beside the spacecraft file) without overwriting anything.
//!
//! In the written document `magnetometer.outliers` are 0-based telemetry data-row indices (file line
//! = index + 2), not indices among the samples used; with several files, indices into their data
//! rows one after the other in the order of `pass.pooled` (time order).

use std::path::{Path, PathBuf};

use calval::calibrate::history;
use calval::io::paths::{InputPath, OutputPath};
use calval::io::staging::Staging;
use calval::io::telemetry::OpticalColumns;
use calval::orbit::tle::DEFAULT_MAX_TLE_AGE_DAYS;
use calval::pipeline::{
    PassContext, calibrate_pooled_with_prior, default_history_dir, pooled_calibration_document,
    read_prior,
};
use clap::Args;

use super::pass_args::PassArgs;
use super::{CliError, Outcome};

#[derive(Args)]
pub struct MagcalArgs {
    /// Spacecraft description (TOML), e.g. calib/tns0-2/spacecraft.toml.
    #[arg(long)]
    spacecraft: PathBuf,
    /// Telemetry CSV of the pass; repeat it (`--telemetry a.csv --telemetry b.csv`) to pool the
    /// samples of several passes, e.g. sparse housekeeping frames of many ground passes, into one
    /// calibration.
    #[arg(long, required = true)]
    telemetry: Vec<PathBuf>,
    /// TLE file (for each pass the set nearest before its first sample is used); default: the
    /// spacecraft file's `[orbit] tle`.
    #[arg(long)]
    tle: Option<PathBuf>,
    /// Largest distance between the element set's epoch and a pass start, days.
    #[arg(long, default_value_t = DEFAULT_MAX_TLE_AGE_DAYS)]
    max_tle_age_days: f64,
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

/// Each telemetry file read as a pass (every path of the command checked against each), in time
/// order; a file named twice is refused.
fn load_passes(
    args: &MagcalArgs,
    extra_inputs: &[InputPath],
    outputs: &[OutputPath],
) -> Result<Vec<PassContext>, CliError> {
    refuse_twice("argument --telemetry", &args.telemetry)?;
    let mut passes = Vec::with_capacity(args.telemetry.len());
    for telemetry in &args.telemetry {
        let pass = PassArgs {
            spacecraft: args.spacecraft.clone(),
            telemetry: telemetry.clone(),
            tle: args.tle.clone(),
            max_tle_age_days: args.max_tle_age_days,
        };
        // the magnetometer alone is used: a file of magnetometer columns is a pass
        passes.push(pass.load_with(
            extra_inputs.to_vec(),
            outputs.to_vec(),
            OpticalColumns::Optional,
        )?);
    }
    passes.sort_by(|a, b| a.telemetry.times[0].cmp(&b.telemetry.times[0]));
    Ok(passes)
}

pub fn run(args: &MagcalArgs) -> Result<Outcome, CliError> {
    let folder = args
        .history_dir
        .clone()
        .unwrap_or_else(|| default_history_dir(&args.spacecraft));
    let extra_inputs: Vec<InputPath> = args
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
    let mut passes = load_passes(args, &extra_inputs, &outputs)?;
    calibrate_and_write(&mut passes, candidate, &args.out, &folder)
}

/// The passes of a campaign (`calval campaign --pooled`) pooled into one magnetometer calibration,
/// each pass with its own TLE (else `tle`): written to `DIR/pooled-calibration.json` and the
/// campaign's `DIR/history/`, as `magcal` writes its `--out` and history.
pub fn pooled_campaign(
    spacecraft: &Path,
    specs: &[calval::campaign::PassSpec],
    tle: Option<&Path>,
    max_tle_age_days: f64,
    out_dir: &Path,
) -> Result<Outcome, CliError> {
    let out = out_dir.join(POOLED_DOCUMENT);
    let folder = out_dir.join("history");
    let outputs = vec![
        OutputPath::folder("--out", out_dir, &[POOLED_DOCUMENT]),
        OutputPath::folder("--out", &folder, &[]),
    ];
    let files: Vec<PathBuf> = specs.iter().map(|s| s.telemetry.clone()).collect();
    refuse_twice("the campaign's passes", &files)?;
    let mut passes = Vec::with_capacity(specs.len());
    for spec in specs {
        let pass = PassArgs {
            spacecraft: spacecraft.to_owned(),
            telemetry: spec.telemetry.clone(),
            tle: spec.tle.clone().or_else(|| tle.map(Path::to_owned)),
            max_tle_age_days,
        };
        passes.push(pass.load_with(vec![], outputs.clone(), OpticalColumns::Optional)?);
    }
    passes.sort_by(|a, b| a.telemetry.times[0].cmp(&b.telemetry.times[0]));
    // made only once every pass is read: a bad pass leaves nothing behind
    std::fs::create_dir_all(out_dir)
        .map_err(|e| CliError(format!("{}: cannot create: {e}", out_dir.display())))?;
    calibrate_and_write(&mut passes, None, &out, &folder)
}

/// Refuses a telemetry file named twice (the same path, or two paths to one file): its samples
/// would count twice and the sigmas come out too small by sqrt 2.
fn refuse_twice(role: &str, files: &[PathBuf]) -> Result<(), CliError> {
    let same = |a: &PathBuf, b: &PathBuf| {
        a == b
            || matches!((std::fs::canonicalize(a), std::fs::canonicalize(b)), (Ok(x), Ok(y)) if x == y)
    };
    for (i, file) in files.iter().enumerate() {
        if files[..i].iter().any(|f| same(f, file)) {
            return Err(CliError(format!(
                "{role}: {} is given twice",
                file.display()
            )));
        }
    }
    Ok(())
}

/// The file of a pooled campaign's calibration in its folder.
pub const POOLED_DOCUMENT: &str = "pooled-calibration.json";

/// Calibrates `passes` pooled (with the prior `candidate`, unless they contradict it), writes the
/// document to `out` and into the history `folder`, all or nothing, and says what came out.
fn calibrate_and_write(
    passes: &mut [PassContext],
    candidate: Option<(PathBuf, calval::calibrate::magnetometer::MagnetometerPrior)>,
    out: &Path,
    folder: &Path,
) -> Result<Outcome, CliError> {
    let (calibration, prior) = calibrate_pooled_with_prior(passes, candidate)?;
    if let Some((path, reason)) = &prior.rejected {
        eprintln!(
            "calval: warning: prior {} not used: {reason}",
            path.display()
        );
    }
    let document = pooled_calibration_document(passes, &calibration, prior.path.as_deref());
    let bytes = document.to_json();
    // All or nothing: --out in place first, then the history document; if that fails, --out is
    // put back as it was (dropping `committed` undoes the move).
    let mut staging = Staging::new();
    staging.stage(out, bytes.as_bytes())?;
    let committed = staging.commit()?;
    let saved = history::append(folder, &passes[0].telemetry.times[0], bytes.as_bytes())?;
    committed.finish();
    let m = &document.magnetometer;
    let pooled = if passes.len() > 1 {
        format!(" of {} passes", passes.len())
    } else {
        String::new()
    };
    println!(
        "calval magcal: {} samples{pooled}, status {}, model {}, bias [{:.0}, {:.0}, {:.0}] nT (1-sigma [{:.0}, {:.0}, {:.0}]), residual RMS {:.0} -> {:.0} nT, {} outliers; wrote {} and {}",
        m.sample_count,
        m.status.name(),
        m.model_order.order.name(),
        m.bias_nt[0],
        m.bias_nt[1],
        m.bias_nt[2],
        m.bias_sigma_nt[0],
        m.bias_sigma_nt[1],
        m.bias_sigma_nt[2],
        m.residual_rms_nt.before,
        m.residual_rms_nt.after,
        m.outliers.len(),
        out.display(),
        saved.display()
    );
    Ok(Outcome::Success)
}

//! `calval calibrate`: one pass end to end, and `calval demo`, the same on the bundled TNS-0 No. 2 data.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Duration;

use calval::bundled;
use calval::io::paths::{self, OutputPath};
use calval::io::staging::create_folders;
use calval::orbit::tle::DEFAULT_MAX_TLE_AGE_DAYS;
use calval::pipeline::{
    PassOutcome, PipelineError, PipelineInputs, Progress, Quiet, default_history_dir, run,
};
use calval::simulate::{Scenario, simulate};
use calval::spacecraft::Spacecraft;
use calval::validate::Verdict;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};

use super::pass_args::{FitArgs, PassArgs, max_tle_age_days};
use super::{CliError, Outcome};

#[derive(Args)]
pub struct CalibrateArgs {
    /// Spacecraft description (TOML), e.g. calib/tns0-2/spacecraft.toml.
    #[arg(long)]
    spacecraft: PathBuf,
    /// Telemetry CSV of the pass.
    #[arg(
        long,
        required_unless_present = "manifest",
        conflicts_with = "manifest"
    )]
    telemetry: Option<PathBuf>,
    /// TLE file (the set nearest before the first sample is used); default: the spacecraft
    /// file's `[orbit] tle`.
    #[arg(long)]
    tle: Option<PathBuf>,
    /// Largest distance between the element set's epoch and the pass start, days.
    #[arg(long, default_value_t = DEFAULT_MAX_TLE_AGE_DAYS)]
    max_tle_age_days: f64,
    /// One task of a job array: a campaign manifest (CSV or TOML, see `calval campaign`) whose pass
    /// `--index` is calibrated into the campaign folder `--out` (`passes/<pass>/`), for
    /// `calval campaign --collect`.
    #[arg(long, requires = "index", conflicts_with_all = ["prior", "history_dir"])]
    manifest: Option<PathBuf>,
    /// The pass of `--manifest`: its 0-based row (e.g. `$SLURM_ARRAY_TASK_ID` of an array from 0,
    /// `$JOB_COMPLETION_INDEX` of a Kubernetes Indexed Job).
    #[arg(long, requires = "manifest")]
    index: Option<usize>,
    #[command(flatten)]
    fit: FitArgs,
    /// A previous calibration document to use as the prior (default: the latest earlier pass in the
    /// spacecraft's history).
    #[arg(long)]
    prior: Option<PathBuf>,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    /// History folder (default: `history/` beside the spacecraft file).
    #[arg(long)]
    history_dir: Option<PathBuf>,
}

/// A spinner with the current step on a terminal; nothing otherwise.
struct Spinner(ProgressBar);

impl Progress for Spinner {
    fn step(&mut self, name: &str) {
        self.0.set_message(name.to_owned());
    }
}

/// The history folder of a pass: `--history-dir`, else `history/` beside the spacecraft file.
fn history_dir(inputs: &PipelineInputs) -> PathBuf {
    inputs
        .history_dir
        .clone()
        .unwrap_or_else(|| default_history_dir(&inputs.spacecraft))
}

/// The pass's outcome; `None` when the pass was judged without an attitude (a dead magnetometer:
/// its verdicts written, the message shown).
fn run_pass(inputs: &PipelineInputs) -> Result<Option<PassOutcome>, CliError> {
    let outcome = if std::io::stderr().is_terminal() {
        let bar = ProgressBar::new_spinner();
        bar.set_style(
            ProgressStyle::with_template("{spinner} {elapsed} {msg}")
                .unwrap_or_else(|_| ProgressStyle::default_spinner()),
        );
        bar.enable_steady_tick(Duration::from_millis(120));
        let mut spinner = Spinner(bar);
        let outcome = run(inputs, &mut spinner);
        spinner.0.finish_and_clear();
        outcome
    } else {
        run(inputs, &mut Quiet)
    };
    let outcome = match outcome {
        Ok(o) => o,
        Err(e @ PipelineError::NoMagnetometer { .. }) => {
            eprintln!(
                "calval: history folder {}: nothing added (no calibration without the magnetometer)",
                history_dir(inputs).display()
            );
            eprintln!("calval: validation failed for: magnetometer: {e}");
            return Ok(None);
        }
        Err(e) => return Err(e.into()),
    };
    if let Some(w) = &outcome.ctx.tle_warning {
        eprintln!("calval: warning: {w}");
    }
    for w in &outcome.quality.warnings {
        eprintln!("calval: warning: {}: {w}", inputs.telemetry.display());
    }
    for c in &outcome.validation.checks {
        eprintln!("calval: {}: {}", c.verdict.words(), c.words(false));
    }
    eprintln!(
        "calval: history folder {}: this pass added as {}",
        outcome.history_dir.display(),
        outcome.history_file.display()
    );
    eprintln!("calval: prior: {}", prior_words(&outcome, inputs));
    eprintln!("calval: time, {}", outcome.timings.words());
    Ok(Some(outcome))
}

/// The prior of a pass in words: its file and where it came from, or none.
fn prior_words(o: &PassOutcome, inputs: &PipelineInputs) -> String {
    match (&o.prior, &inputs.prior, &o.prior_rejected) {
        (Some(p), Some(_), _) => format!("{} (--prior)", p.display()),
        (Some(p), None, _) => format!("{} (the latest earlier pass in the history)", p.display()),
        (None, _, Some((p, _))) => format!(
            "none ({} not used: the pass contradicts it, see the warning)",
            p.display()
        ),
        (None, _, None) => "none (no earlier pass in the history folder)".into(),
    }
}

fn outcome_of(o: &PassOutcome, out: &Path) -> Outcome {
    eprintln!(
        "calval: attitude {}, outputs in {}",
        o.attitude.status.words(),
        out.display()
    );
    if o.validation.overall == Verdict::Fail {
        eprintln!(
            "calval: validation failed for: {}",
            o.validation.failed.join(", ")
        );
        for c in &o.validation.likely_causes {
            eprintln!("calval: likely cause: {}: {}", c.sensor, c.reason);
        }
        Outcome::ValidationFailed
    } else {
        Outcome::Success
    }
}

/// `--manifest M --index I`: pass I of the manifest calibrated into the campaign folder `--out`.
fn run_manifest_task(
    args: &CalibrateArgs,
    manifest: &Path,
    index: usize,
) -> Result<Outcome, CliError> {
    let sc = Spacecraft::read_toml(&args.spacecraft)?;
    let listed = calval::campaign::passes::listed(manifest, &sc.columns.time)?;
    let Some(pass) = listed.get(index) else {
        return Err(CliError(format!(
            "argument --index: {index} is past the last pass of {} (it has {}, counted from 0)",
            manifest.display(),
            listed.len()
        )));
    };
    let settings = calval::campaign::CampaignSettings {
        spacecraft: args.spacecraft.clone(),
        tle: args.tle.clone(),
        out_dir: args.out.clone(),
        jobs: 1,
        fit: args.fit.options(),
        max_tle_age_days: max_tle_age_days(args.max_tle_age_days)?,
        flag_sigmas: calval::campaign::DEFAULT_FLAG_SIGMAS,
    };
    let rows = calval::campaign::calibrate_passes(&settings, std::slice::from_ref(pass), &|_| {})?;
    let row = &rows[0];
    eprintln!(
        "calval: pass {} ({index} of {}): {:?}{}, outputs in {}",
        row.name,
        manifest.display(),
        row.status,
        row.error
            .as_deref()
            .map_or(String::new(), |e| format!(": {e}")),
        args.out.join("passes").join(&row.name).display()
    );
    match row.status {
        calval::campaign::PassStatus::Validated => Ok(Outcome::Success),
        calval::campaign::PassStatus::Failed => Ok(Outcome::ValidationFailed),
        // not calibrated: bad input, exit 2 as `calibrate` of the file alone
        calval::campaign::PassStatus::Error => Err(CliError(row.error.clone().unwrap_or_default())),
    }
}

pub fn run_calibrate(args: &CalibrateArgs) -> Result<Outcome, CliError> {
    let (Some(telemetry), None) = (&args.telemetry, &args.manifest) else {
        let manifest = args.manifest.as_deref().unwrap_or(Path::new(""));
        return run_manifest_task(args, manifest, args.index.unwrap_or(0));
    };
    let pass = PassArgs {
        spacecraft: args.spacecraft.clone(),
        telemetry: telemetry.clone(),
        tle: args.tle.clone(),
        max_tle_age_days: args.max_tle_age_days,
    };
    let inputs = PipelineInputs {
        spacecraft: pass.spacecraft.clone(),
        telemetry: pass.telemetry.clone(),
        tle: pass.tle.clone(),
        prior: args.prior.clone(),
        out_dir: args.out.clone(),
        history_dir: args.history_dir.clone(),
        fit: args.fit.options(),
        max_tle_age_days: pass.max_tle_age_days()?,
    };
    Ok(match run_pass(&inputs)? {
        Some(o) => outcome_of(&o, &args.out),
        None => Outcome::ValidationFailed,
    })
}

/// The main job on bundled data: simulates the TNS-0 No. 2 steady pass of 2017-10-02 and calibrates
/// it end to end into `out`. The bundled files (compiled into the binary) are written first under
/// `out/bundled/` at their repository paths, so that the spacecraft file's `[orbit] tle` finds the
/// bundled element sets; the history goes into `out/history`, so that nothing is written beside a
/// source checkout.
pub fn demo(out: &Path) -> Result<Outcome, CliError> {
    let bundled_root = out.join("bundled");
    let spacecraft_path = bundled::TNS0_2_SPACECRAFT.path_in(&bundled_root);
    let scenario_path = bundled::STEADY_FAULTY_SCENARIO.path_in(&bundled_root);
    let pass_dir = out.join("pass");
    let mut outputs = vec![OutputPath::folder(
        "--out folder: pass",
        &pass_dir,
        &["telemetry.csv", "truth.json"],
    )];
    for (folder, names) in bundled::folders(&bundled_root) {
        outputs.push(OutputPath::folder("--out folder: bundled", folder, &names));
    }
    paths::check(&[], &outputs)?;
    // The bundled files and the simulated pass are inputs of the calibration, so they are written
    // first; they are removed again (with the folders made for them) when a later step fails.
    let (mut created, mut written) = (Vec::new(), Vec::new());
    let o = demo_steps(
        &spacecraft_path,
        &scenario_path,
        out,
        &mut created,
        &mut written,
    );
    let o = match o {
        Ok(o) => o,
        Err(e) => {
            for file in written.iter().rev() {
                let _ = std::fs::remove_file(file);
            }
            for folder in created.iter().rev() {
                let _ = std::fs::remove_dir(folder);
            }
            return Err(e);
        }
    };
    println!("calval demo: report {}", out.join("report.html").display());
    Ok(o.map_or(Outcome::ValidationFailed, |o| outcome_of(&o, out)))
}

/// The steps of [`demo`] after its path checks; every file and folder it makes is recorded.
fn demo_steps(
    spacecraft_path: &Path,
    scenario_path: &Path,
    out: &Path,
    created: &mut Vec<PathBuf>,
    written: &mut Vec<PathBuf>,
) -> Result<Option<PassOutcome>, CliError> {
    bundled::write_tree(&out.join("bundled"), created, written)?;
    let spacecraft = Spacecraft::read_toml(spacecraft_path)?;
    let scenario = Scenario::read(scenario_path)?;
    eprintln!("calval demo: simulating {} ...", scenario.name);
    let pass = simulate(&spacecraft, &scenario)?;
    let pass_dir = out.join("pass");
    create_folders(&pass_dir, created)?;
    written.extend(["telemetry.csv", "truth.json"].map(|n| pass_dir.join(n)));
    pass.write(&pass_dir, &spacecraft)?;
    let inputs = PipelineInputs {
        spacecraft: spacecraft_path.to_owned(),
        telemetry: pass_dir.join("telemetry.csv"),
        // The element sets the scenario was simulated from (its `tle` names this file), by its
        // plain path for the provenance.
        tle: Some(bundled::ISS_2017_TLE.path_in(&out.join("bundled"))),
        prior: None,
        out_dir: out.to_owned(),
        history_dir: Some(out.join("history")),
        fit: Default::default(),
        max_tle_age_days: DEFAULT_MAX_TLE_AGE_DAYS,
    };
    run_pass(&inputs)
}

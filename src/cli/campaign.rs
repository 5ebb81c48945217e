//! `calval campaign`: many passes of one spacecraft calibrated by `calibrate`'s pipeline (in
//! parallel, resumed when unchanged), then the calibration trends over the mission
//! (`calval::campaign`).

use std::path::PathBuf;

use calval::campaign::{self, CampaignSettings, PassRow, passes};
use calval::orbit::tle::DEFAULT_MAX_TLE_AGE_DAYS;
use calval::spacecraft::Spacecraft;
use clap::Args;

use super::pass_args::{FitArgs, max_tle_age_days};
use super::{CliError, Outcome};

#[derive(Args)]
pub struct CampaignArgs {
    /// Spacecraft description (TOML).
    #[arg(long)]
    spacecraft: PathBuf,
    /// The passes: a folder (each `*.csv`, and each subfolder with a `telemetry.csv`) or a
    /// manifest (`.csv` with columns pass,telemetry[,tle] or `.toml` with [[pass]] tables).
    #[arg(long, required_unless_present = "collect")]
    passes: Option<PathBuf>,
    /// Campaign folder: campaign.json, campaign.html, passes/<pass>/, history/<pass>/.
    #[arg(long, required_unless_present = "collect")]
    out: Option<PathBuf>,
    /// Fit the trends from the passes already in this campaign folder (calibrated elsewhere, e.g.
    /// by a job array), without calibrating any.
    #[arg(long, conflicts_with_all = ["passes", "out"])]
    collect: Option<PathBuf>,
    /// Passes calibrated at once (default: the machine's cores).
    #[arg(long)]
    jobs: Option<usize>,
    /// TLE file for the passes that name none (default: the spacecraft file's `[orbit] tle`).
    #[arg(long)]
    tle: Option<PathBuf>,
    /// Largest distance between a pass start and its element set's epoch, days.
    #[arg(long, default_value_t = DEFAULT_MAX_TLE_AGE_DAYS)]
    max_tle_age_days: f64,
    /// The campaign's flag level in sigmas of one test: spread over all the campaign's tests, a
    /// healthy campaign is flagged as often as one test deviates this far (two-sided).
    #[arg(long, default_value_t = campaign::DEFAULT_FLAG_SIGMAS)]
    flag_sigmas: f64,
    /// Calibrate each flagged pass again with the other passes' trend as its magnetometer prior
    /// (into `DIR/passes/<pass>/trend-prior/`; the prior in `DIR/priors/<pass>.json`).
    #[arg(long, conflicts_with = "collect")]
    rerun_flagged: bool,
    /// Pool the magnetometer samples of every pass into one calibration (sparse housekeeping
    /// frames of many ground passes, as `calval magcal` with several `--telemetry`) instead of
    /// calibrating each pass: `DIR/pooled-calibration.json` and `DIR/history/`.
    #[arg(long, conflicts_with_all = ["collect", "rerun_flagged", "jobs"])]
    pooled: bool,
    #[command(flatten)]
    fit: FitArgs,
}

fn progress_line(row: &PassRow) {
    let what = row.status.words(&row.failed_sensors, row.error.as_deref());
    let reused = if row.reused {
        " (unchanged, reused)"
    } else {
        ""
    };
    eprintln!("calval campaign: {}: {what}{reused}", row.name);
}

pub fn run(args: &CampaignArgs) -> Result<Outcome, CliError> {
    if !(args.flag_sigmas > 0.0 && args.flag_sigmas.is_finite()) {
        return Err(CliError(format!(
            "argument --flag-sigmas: {} is not a positive number",
            args.flag_sigmas
        )));
    }
    let sc = Spacecraft::read_toml(&args.spacecraft)?;
    let (out_dir, rows, settings) = match (&args.collect, &args.passes, &args.out) {
        (Some(dir), _, _) => (dir.clone(), campaign::collect(dir)?, None),
        (None, Some(source), Some(out)) if args.pooled => return pooled(args, &sc, source, out),
        (None, Some(source), Some(out)) => {
            let specs = passes::find(source, &sc.columns.time)?;
            std::fs::create_dir_all(out)
                .map_err(|e| CliError(format!("{}: cannot create: {e}", out.display())))?;
            let settings = CampaignSettings {
                spacecraft: args.spacecraft.clone(),
                tle: args.tle.clone(),
                out_dir: out.clone(),
                jobs: args.jobs.unwrap_or_else(|| {
                    std::thread::available_parallelism().map_or(1, std::num::NonZero::get)
                }),
                fit: args.fit.options(),
                max_tle_age_days: max_tle_age_days(args.max_tle_age_days)?,
                flag_sigmas: args.flag_sigmas,
            };
            eprintln!(
                "calval campaign: {} passes from {}, {} at once",
                specs.len(),
                source.display(),
                settings.jobs
            );
            let rows = campaign::calibrate_passes(&settings, &specs, &progress_line)?;
            (out.clone(), rows, Some((settings, specs)))
        }
        _ => return Err(CliError("give --passes and --out, or --collect".into())),
    };
    let mut doc = campaign::trends_of(&sc, rows, args.flag_sigmas);
    for f in &doc.flags {
        eprintln!(
            "calval campaign: flagged: {} {}: {:.6} vs the others' trend {:.6} ({:+.1} sigma, campaign p-value {:.1e})",
            f.pass, f.parameter, f.value, f.trend, f.sigmas, f.campaign_p_value
        );
    }
    if let Some((settings, specs)) = settings.as_ref().filter(|_| args.rerun_flagged) {
        doc.reruns = campaign::rerun_flagged(settings, &doc, specs);
        for r in &doc.reruns {
            eprintln!(
                "calval campaign: re-run of {} with its trend prior: {}",
                r.pass,
                r.words()
            );
        }
    }
    campaign::html::write(&doc, &out_dir)?;
    Ok(summary(&doc, &out_dir))
}

/// `--pooled`: one magnetometer calibration of the passes of `source` into `out`.
fn pooled(
    args: &CampaignArgs,
    sc: &Spacecraft,
    source: &std::path::Path,
    out: &std::path::Path,
) -> Result<Outcome, CliError> {
    let specs = passes::find(source, &sc.columns.time)?;
    eprintln!(
        "calval campaign: {} passes from {}, pooled",
        specs.len(),
        source.display()
    );
    super::magcal::pooled_campaign(
        &args.spacecraft,
        &specs,
        args.tle.as_deref(),
        max_tle_age_days(args.max_tle_age_days)?,
        out,
    )
}

/// The campaign's last lines and its outcome: every pass validated, or the ones that did not.
fn summary(doc: &campaign::CampaignDocument, out_dir: &std::path::Path) -> Outcome {
    let s = &doc.summary;
    println!(
        "calval campaign: {} passes, {} validated, {} failed, {} not calibrated, {} flagged; {} trends; wrote {} and {}",
        s.passes,
        s.validated,
        s.failed.len(),
        s.errors.len(),
        s.flagged.len(),
        doc.trends.len(),
        out_dir.join("campaign.json").display(),
        out_dir.join("campaign.html").display()
    );
    if s.failed.is_empty() && s.errors.is_empty() {
        Outcome::Success
    } else {
        let names: Vec<&str> = s
            .failed
            .iter()
            .chain(&s.errors)
            .map(String::as_str)
            .collect();
        eprintln!("calval campaign: not validated: {}", names.join(", "));
        Outcome::ValidationFailed
    }
}

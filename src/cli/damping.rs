//! `calval damping`: the rate trend over several passes of one spacecraft.

use std::path::{Path, PathBuf};

use calval::damping::{DEFAULT_THRESHOLD_DEG_S, RatePoint, figure, fit};
use calval::io::paths::{self, InputPath, OutputPath};
use calval::io::staging::Staging;
use calval::time::Epoch;
use clap::Args;

use super::{CliError, Outcome};

#[derive(Args)]
pub struct DampingArgs {
    /// Pass result folders written by `calval calibrate` (each with a result.json).
    #[arg(required = true)]
    passes: Vec<PathBuf>,
    /// Launch (or deployment) time, ISO 8601 UTC.
    #[arg(long)]
    launch: String,
    /// Rate taken as magnetic orientation, deg/s.
    #[arg(long, default_value_t = DEFAULT_THRESHOLD_DEG_S)]
    threshold_deg_s: f64,
    /// Output JSON file (standard output when absent).
    #[arg(long)]
    out: Option<PathBuf>,
    /// SVG plot of the trend.
    #[arg(long)]
    plot: Option<PathBuf>,
}

/// The pass start and mean rate of one result.json: `pass.start` and
/// `attitude.motion.rate_norm_mean_deg_s` (with `attitude.motion.rate_norm_sigma_deg_s` when present).
fn read_point(dir: &Path, launch: &Epoch) -> Result<RatePoint, CliError> {
    let path = dir.join("result.json");
    let text = std::fs::read_to_string(&path)
        .map_err(|e| CliError(format!("{}: cannot read: {e}", path.display())))?;
    let v: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| CliError(format!("{}:{}: not JSON: {e}", path.display(), e.line())))?;
    let field = |pointer: &str| {
        v.pointer(pointer).ok_or_else(|| {
            CliError(format!(
                "{}: no `{}`",
                path.display(),
                &pointer[1..].replace('/', ".")
            ))
        })
    };
    let start_text = field("/pass/start")?
        .as_str()
        .ok_or_else(|| CliError(format!("{}: `pass.start` is not a string", path.display())))?;
    let start = Epoch::parse_iso8601(start_text)
        .map_err(|e| CliError(format!("{}: pass.start: {e}", path.display())))?;
    let rate = field("/attitude/motion/rate_norm_mean_deg_s")?
        .as_f64()
        .ok_or_else(|| {
            CliError(format!(
                "{}: `attitude.motion.rate_norm_mean_deg_s` is not a number",
                path.display()
            ))
        })?;
    Ok(RatePoint {
        pass: dir.display().to_string(),
        days_since_launch: start.seconds_since(launch) / 86_400.0,
        rate_deg_s: rate,
        rate_sigma_deg_s: v
            .pointer("/attitude/motion/rate_norm_sigma_deg_s")
            .and_then(serde_json::Value::as_f64),
    })
}

pub fn run(args: &DampingArgs) -> Result<Outcome, CliError> {
    let inputs: Vec<InputPath> = args
        .passes
        .iter()
        .map(|d| InputPath::new("pass folder", d.join("result.json")))
        .collect();
    let outputs: Vec<OutputPath> = [("--out", &args.out), ("--plot", &args.plot)]
        .into_iter()
        .filter_map(|(role, p)| p.as_ref().map(|p| OutputPath::file(role, p)))
        .collect();
    paths::check(&inputs, &outputs)?;
    let launch = Epoch::parse_iso8601(&args.launch)
        .map_err(|e| CliError(format!("argument --launch: {e}")))?;
    if !(args.threshold_deg_s > 0.0 && args.threshold_deg_s.is_finite()) {
        return Err(CliError(format!(
            "argument --threshold-deg-s: {} is not a positive rate",
            args.threshold_deg_s
        )));
    }
    let points = args
        .passes
        .iter()
        .map(|d| read_point(d, &launch))
        .collect::<Result<Vec<_>, _>>()?;
    let result = fit(points, args.threshold_deg_s, &launch)?;
    let svg = match &args.plot {
        Some(_) => Some(figure(&result).to_svg()?),
        None => None,
    };
    let json = serde_json::json!({ "damping": result });
    let text = format!("{}\n", serde_json::to_string_pretty(&json)?);
    let mut staging = Staging::new();
    match &args.out {
        Some(path) => staging.stage(path, text.as_bytes())?,
        None => print!("{text}"),
    }
    if let (Some(path), Some(svg)) = (&args.plot, svg) {
        staging.stage(path, svg.as_bytes())?;
    }
    staging.commit()?.finish();
    Ok(Outcome::Success)
}

//! `calval design`: the paper's design checks of the magnetic attitude system.

use std::path::PathBuf;

use calval::design::{design, resonance_figure};
use calval::io::paths::{self, InputPath, OutputPath};
use calval::io::staging::Staging;
use calval::spacecraft::Spacecraft;
use clap::Args;

use super::{CliError, Outcome};

#[derive(Args)]
pub struct DesignArgs {
    /// Spacecraft description (TOML) with a [design] table.
    #[arg(long)]
    spacecraft: PathBuf,
    /// Output JSON file (standard output when absent).
    #[arg(long)]
    out: Option<PathBuf>,
    /// SVG file for the resonance-curve plot.
    #[arg(long)]
    plot: Option<PathBuf>,
}

pub fn run(args: &DesignArgs) -> Result<Outcome, CliError> {
    let outputs: Vec<OutputPath> = [("--out", &args.out), ("--plot", &args.plot)]
        .into_iter()
        .filter_map(|(role, p)| p.as_ref().map(|p| OutputPath::file(role, p)))
        .collect();
    paths::check(
        &[InputPath::new("--spacecraft", &args.spacecraft)],
        &outputs,
    )?;
    let spacecraft = Spacecraft::read_toml(&args.spacecraft)?;
    let result = design(&spacecraft, &args.spacecraft)?;
    let svg = match &args.plot {
        Some(_) => Some(resonance_figure(&result).to_svg()?),
        None => None,
    };
    let json = format!(
        "{}\n",
        serde_json::to_string_pretty(&serde_json::json!({ "design": result }))?
    );
    let mut staging = Staging::new();
    match &args.out {
        Some(path) => staging.stage(path, json.as_bytes())?,
        None => print!("{json}"),
    }
    if let (Some(path), Some(svg)) = (&args.plot, svg) {
        staging.stage(path, svg.as_bytes())?;
    }
    staging.commit()?.finish();
    Ok(Outcome::Success)
}

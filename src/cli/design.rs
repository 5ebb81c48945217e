//! `calval design`: the paper's design checks of the magnetic attitude system.

use std::path::PathBuf;

use calval::design::{design, resonance_figure};
use calval::io::write_atomic;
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
    match &args.out {
        Some(path) => write_atomic(path, json.as_bytes())?,
        None => print!("{json}"),
    }
    if let (Some(path), Some(svg)) = (&args.plot, svg) {
        write_atomic(path, svg.as_bytes())?;
    }
    Ok(Outcome::Success)
}

//! `calval design`: the paper's design checks of the magnetic attitude system.

use std::path::PathBuf;

use calval::design::resonance::CurvePoint;
use calval::design::{DesignResult, design, resonance_figure};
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
    /// Output JSON file (with --json, the JSON goes to standard output too).
    #[arg(long)]
    out: Option<PathBuf>,
    /// SVG file for the resonance-curve plot.
    #[arg(long)]
    plot: Option<PathBuf>,
    /// Print the JSON on standard output instead of the text summary.
    #[arg(long)]
    json: bool,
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
    if let Some(path) = &args.out {
        staging.stage(path, json.as_bytes())?;
    }
    if let (Some(path), Some(svg)) = (&args.plot, svg) {
        staging.stage(path, svg.as_bytes())?;
    }
    staging.commit()?.finish();
    if args.json {
        print!("{json}");
    } else {
        for line in summary(&result) {
            println!("{line}");
        }
    }
    Ok(Outcome::Success)
}

/// The design checks in words.
fn summary(r: &DesignResult) -> Vec<String> {
    let curve = |c: &Option<CurvePoint>| {
        c.as_ref().map_or("none".to_owned(), |c| {
            format!(
                "k = {} ({}), eta = {:.0}",
                c.k,
                if c.sign > 0 { "+" } else { "-" },
                c.eta
            )
        })
    };
    let mut out = vec![format!(
        "magnet: {:.2} A m^2{}",
        r.magnet_dipole_a_m2,
        r.magnet_dipole_from_geometry_a_m2
            .map_or(String::new(), |m| format!(
                " ({m:.2} A m^2 from its geometry and induction)"
            ))
    )];
    out.push(format!(
        "magnetic parameter: eta = {:.0} at {:.0} km, inclination {:.1} deg (equatorial moment {:.4} kg m^2){}",
        r.eta,
        r.orbit_height_km,
        r.inclination_deg,
        r.equatorial_inertia_kg_m2,
        r.eta_igrf_dipole
            .map_or(String::new(), |e| format!("; {e:.0} with the IGRF dipole"))
    ));
    out.push(format!(
        "resonances: the nearest curves below and above eta are {} and {}: {}",
        curve(&r.resonance_below),
        curve(&r.resonance_above),
        if r.between_resonances {
            "eta lies between them, off resonance"
        } else {
            "eta is not bracketed by two curves: check the resonance plot"
        }
    ));
    out.push(format!(
        "hysteresis rods: {:.2e} J lost per cycle at {:.0} A/m",
        r.rod_loss_per_cycle_j, r.field_strength_a_m
    ));
    out
}

//! `calval optical`: photodiode, UV and IR calibration of a pass against a reconstructed attitude.

use std::path::PathBuf;

use calval::calibrate::optical::albedo_map::ReflectivityMap;
use calval::calibrate::optical::{
    EarthAlbedo, OpticalInputs, OpticalSample, OpticalSettings, calibrate,
};
use calval::io::attitude_csv::read_attitude;
use calval::io::paths::{InputPath, OutputPath};
use calval::io::write_atomic;
use calval::sensors::albedo::DEFAULT_ALBEDO;
use clap::Args;

use super::pass_args::PassArgs;
use super::{CliError, Outcome};

#[derive(Args)]
pub struct OpticalArgs {
    #[command(flatten)]
    pass: PassArgs,
    /// Reconstructed attitude CSV: time,q1,q2,q3,q0,w_x_deg_s,w_y_deg_s,w_z_deg_s, one row per
    /// telemetry sample (q_orb_to_body, scalar last).
    #[arg(long)]
    attitude: PathBuf,
    /// Output JSON file (written atomically).
    #[arg(long)]
    out: PathBuf,
    /// Uniform Earth albedo of the model, in [0, 1] (ignored with --albedo-map).
    #[arg(long, default_value_t = DEFAULT_ALBEDO)]
    albedo: f64,
    /// Latitude-longitude reflectivity map (CSV with a `lat_step_deg=..,lon_step_deg=..` header).
    #[arg(long)]
    albedo_map: Option<PathBuf>,
    /// Height of the IR-bright atmosphere for the predicted crossings, km (default: the
    /// spacecraft file's).
    #[arg(long)]
    atmosphere_height_km: Option<f64>,
}

pub fn run(args: &OpticalArgs) -> Result<Outcome, CliError> {
    let mut extra_inputs = vec![InputPath::new("--attitude", &args.attitude)];
    extra_inputs.extend(
        args.albedo_map
            .iter()
            .map(|m| InputPath::new("--albedo-map", m)),
    );
    let ctx = args
        .pass
        .load(extra_inputs, vec![OutputPath::file("--out", &args.out)])?;
    let (sc, telemetry) = (&ctx.spacecraft, &ctx.telemetry);
    let q_orb_to_body = read_attitude(&args.attitude, &telemetry.times)?;
    let samples: Vec<OpticalSample> = ctx.env.iter().map(OpticalSample::from).collect();
    let mut settings = OpticalSettings::default();
    settings.ir.atmosphere_height_km = args.atmosphere_height_km;
    let albedo = match &args.albedo_map {
        Some(path) => EarthAlbedo::map(ReflectivityMap::read(path)?, settings.albedo_grid)?,
        None => EarthAlbedo::uniform(args.albedo, settings.albedo_grid)
            .map_err(|e| CliError(format!("argument --albedo: {e}")))?,
    };
    let inputs = OpticalInputs {
        telemetry,
        samples: &samples,
        q_orb_to_body: &q_orb_to_body,
        spacecraft: sc,
    };
    let result = calibrate(&inputs, &albedo, &settings)?;
    write_atomic(&args.out, result.to_json().as_bytes())?;
    eprintln!(
        "calval optical: {} photodiodes, UV {}, IR {} over {} samples written to {}",
        result.photodiodes.len(),
        if result.uv.is_some() { "yes" } else { "no" },
        result
            .ir
            .as_ref()
            .map_or("no".to_owned(), |ir| format!("{} crossings", ir.detected)),
        telemetry.len(),
        args.out.display()
    );
    Ok(Outcome::Success)
}

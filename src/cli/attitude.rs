//! `calval attitude`: the attitude reconstruction of one pass.

use std::path::PathBuf;

use calval::attitude::arcs::{fit_separate, separate};
use calval::attitude::output::{aem, attitude_csv, result_json};
use calval::attitude::{FitSettings, FitStatus, MagCalibration};
use calval::io::paths::OutputPath;
use calval::io::staging::Staging;
use calval::pipeline::aem_header;
use clap::Args;
use nalgebra::Vector3;

use super::pass_args::{FitArgs, PassArgs};
use super::{CliError, Outcome};

#[derive(Args)]
pub struct AttitudeArgs {
    #[command(flatten)]
    pass: PassArgs,
    #[command(flatten)]
    fit: FitArgs,
    /// Initial magnetometer bias, nT, sensing axes, as X,Y,Z (default: the magnitude-only estimate
    /// of paper eq. (4) from zero; the joint refinement then estimates bias and matrix, the matrix
    /// starting from identity).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    bias_nt: Option<Vec<f64>>,
    /// Output folder: attitude.csv, attitude.json, attitude.aem.
    #[arg(long)]
    out: PathBuf,
}

/// The files written into `--out`, in the order of their texts.
const OUTPUT_FILES: [&str; 3] = ["attitude.csv", "attitude.json", "attitude.aem"];

pub fn run(args: &AttitudeArgs) -> Result<Outcome, CliError> {
    let outputs = vec![OutputPath::folder("--out", &args.out, &OUTPUT_FILES)];
    let ctx = args.pass.load(vec![], outputs)?;
    let (spacecraft, first) = (&ctx.spacecraft, &ctx.telemetry.times[0]);
    let settings = args.fit.options().apply(FitSettings::default());
    let arcs = separate(
        &ctx.environment_model(),
        &ctx.telemetry,
        &ctx.env,
        &settings,
    )
    .map_err(|e| CliError(format!("{}: {e}", args.pass.telemetry.display())))?;
    // The magnitude-only bias from the longest arc (arcs are separated at long data gaps).
    let input = &arcs
        .iter()
        .max_by_key(|(_, a)| a.times.len())
        .expect("a pass has at least one arc")
        .1;
    let mut calibration = MagCalibration::uncalibrated(
        spacecraft.magnetometer.dcm_body_to_mag,
        spacecraft.magnetometer.noise_sigma_nt,
    );
    if let Some(b) = &args.bias_nt {
        if b.len() != 3 || !b.iter().all(|v| v.is_finite()) {
            return Err(CliError(format!(
                "argument --bias-nt: {b:?} is not three finite numbers"
            )));
        }
        calibration.bias_nt = Vector3::new(b[0], b[1], b[2]);
    } else if let Some(b) = input.magnitude_bias_nt(&calibration) {
        // No bias given: start from the magnitude-only estimate of paper eq. (4).
        eprintln!(
            "calval attitude: starting bias from eq. (4): {:.1}, {:.1}, {:.1} nT",
            b.x, b.y, b.z
        );
        calibration.bias_nt = b;
    }
    let fit = fit_separate(&arcs, spacecraft, &calibration, &settings)
        .map_err(|e| CliError(format!("{}: {e}", args.pass.telemetry.display())))?;
    let header = aem_header(spacecraft);
    let creation = first.to_iso8601_ms();
    let texts = [
        attitude_csv(&fit),
        result_json(&fit),
        aem(&fit, &header, creation.trim_end_matches('Z')),
    ];
    let mut staging = Staging::new();
    for (name, text) in OUTPUT_FILES.iter().zip(&texts) {
        staging.stage(&args.out.join(name), text.as_bytes())?;
    }
    staging.commit()?.finish();
    eprintln!(
        "calval attitude: {}, residual rms {:.3} deg, {} of {} starts at the best minimum; written to {}",
        fit.status.words(),
        fit.statistics.residual_rms_deg,
        fit.search.same_minimum,
        fit.search.refined,
        args.out.display()
    );
    Ok(match fit.status {
        FitStatus::Converged => Outcome::Success,
        _ => Outcome::ValidationFailed,
    })
}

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

use std::path::{Path, PathBuf};

use calval::calibrate::history::{self, CalibrationDocument, PassInfo};
use calval::calibrate::magnetometer::{self, MagCalSettings, MagnetometerPrior};
use calval::environment::{EnvironmentError, EnvironmentModel};
use calval::geomag::IgrfModel;
use calval::io::telemetry::Telemetry;
use calval::io::write_atomic;
use calval::orbit::{Orbit, TleFile};
use calval::spacecraft::Spacecraft;
use calval::time::Epoch;
use clap::Args;
use nalgebra::Vector3;

use super::{CliError, Outcome};

#[derive(Args)]
pub struct MagcalArgs {
    /// Spacecraft description (TOML), e.g. calib/tns0-2/spacecraft.toml.
    #[arg(long)]
    spacecraft: PathBuf,
    /// Telemetry CSV of the pass.
    #[arg(long)]
    telemetry: PathBuf,
    /// TLE file (the set nearest before the pass start is used).
    #[arg(long)]
    tle: PathBuf,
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

/// The samples with a complete magnetometer reading: their telemetry row, time and reading.
struct Samples {
    rows: Vec<usize>,
    times: Vec<Epoch>,
    b_meas_nt: Vec<Vector3<f64>>,
}

fn complete_samples(telemetry: &Telemetry, path: &Path) -> Result<Samples, CliError> {
    let mut s = Samples {
        rows: vec![],
        times: vec![],
        b_meas_nt: vec![],
    };
    for (row, (t, mag)) in telemetry.times.iter().zip(&telemetry.mag_nt).enumerate() {
        if let [Some(x), Some(y), Some(z)] = *mag {
            s.rows.push(row);
            s.times.push(*t);
            s.b_meas_nt.push(Vector3::new(x, y, z));
        }
    }
    if s.rows.is_empty() {
        return Err(CliError(format!(
            "{}: no row has all three magnetometer values",
            path.display()
        )));
    }
    Ok(s)
}

fn reference_magnitudes(tle: &Path, times: &[Epoch]) -> Result<Vec<f64>, CliError> {
    let file = TleFile::read(tle)?;
    let choice = file.choose_for(&times[0]);
    if let Some(w) = &choice.warning {
        eprintln!("calval: warning: {w}");
    }
    let orbit = Orbit::new(choice.set).map_err(|e| CliError(format!("{}: {e}", tle.display())))?;
    let igrf = IgrfModel::igrf14()?;
    let model = EnvironmentModel::new(&orbit, &igrf);
    times
        .iter()
        .map(|t| {
            model
                .sample(t)
                .map(|s| s.b_teme_nt.norm())
                .map_err(|e| match e {
                    EnvironmentError::Orbit(_) => CliError(format!("{}: {e}", tle.display())),
                    other => CliError(other.to_string()),
                })
        })
        .collect()
}

fn read_prior(path: &Path) -> Result<MagnetometerPrior, CliError> {
    let doc = CalibrationDocument::read(path)?;
    MagnetometerPrior::from_calibration(&doc.magnetometer)
        .map_err(|e| CliError(format!("{}: {e}", path.display())))
}

pub fn run(args: &MagcalArgs) -> Result<Outcome, CliError> {
    let spacecraft = Spacecraft::read_toml(&args.spacecraft)?;
    let prior = args.prior.as_deref().map(read_prior).transpose()?;
    let telemetry = Telemetry::read(&args.telemetry, &spacecraft.columns)?;
    let samples = complete_samples(&telemetry, &args.telemetry)?;
    let b_ref_norm_nt = reference_magnitudes(&args.tle, &samples.times)?;
    let settings = MagCalSettings {
        noise_sigma_nt: Some(spacecraft.magnetometer.noise_sigma_nt),
        ..MagCalSettings::default()
    };
    let mut calibration = magnetometer::calibrate(
        &samples.b_meas_nt,
        &b_ref_norm_nt,
        &settings,
        prior.as_ref(),
    )
    .map_err(|e| CliError(format!("{}: {e}", args.telemetry.display())))?;
    calibration.outliers = calibration
        .outliers
        .iter()
        .map(|&k| samples.rows[k])
        .collect();
    let (start, end) = (samples.times[0], samples.times[samples.times.len() - 1]);
    let document = CalibrationDocument {
        magnetometer: calibration,
        pass: PassInfo {
            spacecraft: spacecraft.name.clone(),
            start: start.to_iso8601_ms(),
            end: end.to_iso8601_ms(),
            telemetry: args.telemetry.display().to_string(),
            tle: args.tle.display().to_string(),
            prior: args.prior.as_ref().map(|p| p.display().to_string()),
            calval_version: env!("CARGO_PKG_VERSION").to_owned(),
        },
    };
    let json = document.to_json();
    write_atomic(&args.out, json.as_bytes())?;
    let folder = args.history_dir.clone().unwrap_or_else(|| {
        let dir = args
            .spacecraft
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        dir.join("history")
    });
    let saved = history::append(&folder, &start, json.as_bytes())?;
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

//! `calval env`: the environment along an orbit as CSV.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use calval::environment::{EnvironmentError, EnvironmentModel, EnvironmentSample, LocalField};
use calval::geomag::IgrfModel;
use calval::io::paths::{self, InputPath, OutputPath};
use calval::io::write_atomic;
use calval::orbit::tle::DEFAULT_MAX_TLE_AGE_DAYS;
use calval::orbit::{Orbit, TleFile};
use calval::time::Epoch;
use clap::Args;

use super::pass_args::max_tle_age_days;
use super::{CliError, Outcome};

/// The columns of `calval env`, in order (a contract: more may follow, none may change).
pub const ENV_COLUMNS: &str = "time,r_teme_x_km,r_teme_y_km,r_teme_z_km,v_teme_x_km_s,v_teme_y_km_s,v_teme_z_km_s,\
lat_gd_deg,lon_deg,alt_km,b_ned_n_nt,b_ned_e_nt,b_ned_d_nt,b_orb_x_nt,b_orb_y_nt,b_orb_z_nt,\
sun_teme_x,sun_teme_y,sun_teme_z,illum";

#[derive(Args)]
pub struct EnvArgs {
    /// TLE file (2-line or 3-line sets; the set nearest before --start is used).
    #[arg(long)]
    tle: PathBuf,
    /// Start time, ISO 8601 UTC (e.g. 2017-10-02T12:02:27Z).
    #[arg(long)]
    start: String,
    /// Duration, seconds.
    #[arg(long)]
    duration_s: f64,
    /// Step, seconds.
    #[arg(long)]
    step_s: f64,
    /// Output CSV file (written atomically); standard output when absent.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Largest distance between the element set's epoch and --start, days: a set farther away is
    /// refused before SGP4 runs (a warning is shown from 7 days).
    #[arg(long, default_value_t = DEFAULT_MAX_TLE_AGE_DAYS)]
    max_tle_age_days: f64,
}

pub fn run(args: &EnvArgs) -> Result<Outcome, CliError> {
    let start = Epoch::parse_iso8601(&args.start)
        .map_err(|e| CliError(format!("argument --start: {e}")))?;
    if !(args.step_s > 0.0 && args.step_s.is_finite()) {
        return Err(CliError(format!(
            "argument --step-s: {} is not a positive number of seconds",
            args.step_s
        )));
    }
    if !(args.duration_s >= 0.0 && args.duration_s.is_finite()) {
        return Err(CliError(format!(
            "argument --duration-s: {} is not a non-negative number of seconds",
            args.duration_s
        )));
    }
    let max_age_days = max_tle_age_days(args.max_tle_age_days)?;
    let outputs: Vec<OutputPath> = args
        .out
        .iter()
        .map(|o| OutputPath::file("--out", o))
        .collect();
    paths::check(&[InputPath::new("--tle", &args.tle)], &outputs)?;
    let csv = env_csv(
        &args.tle,
        &start,
        args.duration_s,
        args.step_s,
        max_age_days,
    )?;
    match &args.out {
        Some(path) => write_atomic(path, csv.as_bytes())?,
        None => print!("{csv}"),
    }
    Ok(Outcome::Success)
}

/// The whole CSV in memory, so that an error half-way leaves no partial output.
fn env_csv(
    tle: &Path,
    start: &Epoch,
    duration_s: f64,
    step_s: f64,
    max_age_days: f64,
) -> Result<String, CliError> {
    let file = TleFile::read(tle)?;
    let choice = file.choose_for(start);
    choice.check_age(&file, start, max_age_days)?;
    if let Some(w) = &choice.warning {
        eprintln!("calval: warning: {w}");
    }
    let orbit = Orbit::new(choice.set).map_err(|e| CliError(format!("{}: {e}", tle.display())))?;
    let igrf = IgrfModel::igrf14()?;
    let model = EnvironmentModel::new(&orbit, &igrf);
    let samples = model
        .series_with_local(start, duration_s, step_s)
        .map_err(|e| match e {
            EnvironmentError::Orbit(_) => CliError(format!("{}: {e}", tle.display())),
            other => CliError(format!("argument --start {start}: {other}")),
        })?;
    let mut out = String::with_capacity(260 * (samples.len() + 1));
    out.push_str(ENV_COLUMNS);
    out.push('\n');
    for (s, local) in &samples {
        push_row(&mut out, s, local);
    }
    Ok(out)
}

fn push_row(out: &mut String, s: &EnvironmentSample, local: &LocalField) {
    let (r, v) = (&s.orbit.r_teme_km, &s.orbit.v_teme_km_s);
    let g = &local.geodetic;
    let _ = writeln!(
        out,
        "{},{:.6},{:.6},{:.6},{:.9},{:.9},{:.9},{:.8},{:.8},{:.6},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.12},{:.12},{:.12},{:.6}",
        s.orbit.epoch.to_iso8601_ms(),
        r.x,
        r.y,
        r.z,
        v.x,
        v.y,
        v.z,
        g.lat_gd_rad.to_degrees(),
        g.lon_rad.to_degrees(),
        g.alt_km,
        local.b_ned_nt.x,
        local.b_ned_nt.y,
        local.b_ned_nt.z,
        s.b_orb_nt.x,
        s.b_orb_nt.y,
        s.b_orb_nt.z,
        s.sun_teme_unit.x,
        s.sun_teme_unit.y,
        s.sun_teme_unit.z,
        s.illum
    );
}

//! Sensor readings of a simulated pass: every sensor of the spacecraft at every telemetry time, with
//! its error model, then the injected faults.

use nalgebra::{Matrix3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::faults::{FAULT_STREAM, random_unit};
use super::motion::PassEnvironment;
use super::scenario::{AlbedoMap, Scenario};
use super::{Result, SimulateError};
use crate::dynamics::AttitudeState;
use crate::environment::EnvironmentSample;
use crate::frames::dcm_of;
use crate::io::telemetry::Telemetry;
use crate::sensors::albedo::{AlbedoModel, AlbedoSources, Reflectivity, UniformAlbedo};
use crate::sensors::albedo_bands::LatitudeBands;
use crate::sensors::magnetometer::{MagnetometerErrors, NonOrthogonality};
use crate::sensors::{ir, photodiode, uv};
use crate::spacecraft::{MagUnit, Photodiode, Spacecraft};

/// What the sensors read, with the parts the truth records.
pub(super) struct Measured {
    pub telemetry: Telemetry,
    /// True field in body axes, nT.
    pub b_body_nt: Vec<Vector3<f64>>,
    /// Sun direction in body axes.
    pub sun_body_unit: Vec<Vector3<f64>>,
    /// Albedo share of each photodiode's output, counts, `[sample][photodiode]`.
    pub pd_albedo_counts: Vec<Vec<f64>>,
    /// IR boresight angle from the limb, alpha - rho, rad (negative on the disk).
    pub ir_alpha_minus_rho_rad: Vec<f64>,
    /// Magnetometer error model used.
    pub magnetometer: MagnetometerErrors,
    /// Cells left empty: (sample index, column name).
    pub missing: Vec<(usize, String)>,
    /// Samples whose magnetometer reading is an outlier.
    pub outliers: Vec<usize>,
}

/// Evaluates every sensor at every sample.
pub(super) fn measure(
    sc: &Spacecraft,
    scenario: &Scenario,
    env: &PassEnvironment,
    states: &[AttitudeState],
) -> Result<Measured> {
    let mag = magnetometer_errors(sc, scenario)?;
    let counts = Counts::of(sc, scenario);
    check_i0_scale(sc, scenario)?;
    let uniform = UniformAlbedo::new(scenario.albedo).map_err(sensor_error)?;
    let bands = LatitudeBands::with_mean(scenario.albedo);
    let map = scenario.albedo_map;
    // Evaluated in TEME: a latitude map does not depend on the Earth's rotation angle.
    let reflectivity = move |surface_unit: &Vector3<f64>| match map {
        AlbedoMap::Uniform => uniform.albedo_at(surface_unit),
        AlbedoMap::LatitudeBands => bands.albedo_at(surface_unit),
    };
    let albedo = AlbedoModel::new(scenario.albedo_grid, reflectivity).map_err(sensor_error)?;
    let mut rng = ChaCha8Rng::seed_from_u64(scenario.seed);
    let n = env.samples.len();
    let mut m = Measured {
        telemetry: Telemetry {
            times: env.times.clone(),
            mag_nt: vec![],
            photodiodes: vec![],
            uv: vec![],
            ir: vec![],
        },
        b_body_nt: Vec::with_capacity(n),
        sun_body_unit: Vec::with_capacity(n),
        pd_albedo_counts: Vec::with_capacity(n),
        ir_alpha_minus_rho_rad: Vec::with_capacity(n),
        magnetometer: mag,
        missing: vec![],
        outliers: vec![],
    };
    for (s, state) in env.samples.iter().zip(states) {
        let dcm_teme_to_body: Matrix3<f64> = dcm_of(&state.q_orb_to_body) * s.dcm_teme_to_orb;
        let b_body_nt = dcm_of(&state.q_orb_to_body) * s.b_orb_nt;
        let sun_body_unit = dcm_teme_to_body * s.sun_teme_unit;
        let b_meas = m
            .magnetometer
            .measure(&(sc.magnetometer.dcm_body_to_mag * b_body_nt), &mut rng);
        m.telemetry
            .mag_nt
            .push(b_meas.map(|v| Some(counts.read(v))).into());
        let sources = albedo
            .sources(&s.orbit.r_teme_km, &s.r_sun_teme_km.normalize())
            .map_err(|e| SimulateError::Sensor(e.to_string()))?;
        let (pd_row, pd_albedo) = photodiode_readings(
            sc,
            &scenario.i0_scale,
            s,
            &sources,
            &dcm_teme_to_body,
            &sun_body_unit,
            &mut rng,
        );
        m.telemetry.photodiodes.push(pd_row);
        m.pd_albedo_counts.push(pd_albedo);
        m.telemetry.uv.push(
            sc.uv
                .as_ref()
                .map(|u| uv::output(u, &sun_body_unit, s.illum, &mut rng)),
        );
        let ir_reading = ir_reading(sc, s, &dcm_teme_to_body, &mut rng)?;
        m.telemetry.ir.push(ir_reading.map(|r| r.output_counts));
        m.ir_alpha_minus_rho_rad
            .push(ir_reading.map_or(f64::NAN, |r| r.alpha_minus_rho_rad));
        m.b_body_nt.push(b_body_nt);
        m.sun_body_unit.push(sun_body_unit);
    }
    inject_faults(sc, scenario, &mut m);
    Ok(m)
}

/// Every photodiode the scenario's `[optical] i0_scale` names is one of the spacecraft's.
fn check_i0_scale(sc: &Spacecraft, scenario: &Scenario) -> Result<()> {
    match scenario
        .i0_scale
        .iter()
        .find(|(name, _)| !sc.photodiodes.iter().any(|p| &p.name == name))
    {
        Some((name, _)) => Err(SimulateError::Sensor(format!(
            "scenario {}: [optical] i0_scale names `{name}`, which is not a photodiode of the spacecraft ({})",
            scenario.name,
            sc.photodiodes
                .iter()
                .map(|p| p.name.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        ))),
        None => Ok(()),
    }
}

/// A magnetometer read in raw counts (spacecraft `[telemetry] mag_unit = "counts"`): whole counts
/// of the scenario's true size, held as the reader holds them (times the nominal scale).
#[derive(Debug, Clone, Copy)]
struct Counts {
    /// True nT of one count, and the nominal nT per count the reader applies; `None` for a
    /// magnetometer read in nT, uT or G.
    scales: Option<(f64, f64)>,
}

impl Counts {
    fn of(sc: &Spacecraft, scenario: &Scenario) -> Self {
        let nominal = sc.columns.mag_unit.nt_per_unit();
        let scales = matches!(sc.columns.mag_unit, MagUnit::Counts { .. }).then(|| {
            (
                scenario.magnetometer.nt_per_count.unwrap_or(nominal),
                nominal,
            )
        });
        Self { scales }
    }

    /// The value held for a reading of `b_nt` nT.
    fn read(self, b_nt: f64) -> f64 {
        match self.scales {
            Some((true_nt, nominal_nt)) => (b_nt / true_nt).round() * nominal_nt,
            None => b_nt,
        }
    }
}

/// The magnetometer's error model of the scenario: scale, non-orthogonality (rad) and bias (nT)
/// of the scenario's `[magnetometer]`, noise (nT) of the spacecraft file.
fn magnetometer_errors(sc: &Spacecraft, scenario: &Scenario) -> Result<MagnetometerErrors> {
    let angles = NonOrthogonality {
        a_xy_rad: scenario.magnetometer.nonorthogonality_rad.x,
        a_zx_rad: scenario.magnetometer.nonorthogonality_rad.y,
        a_zy_rad: scenario.magnetometer.nonorthogonality_rad.z,
    };
    let noise_nt = sc.magnetometer.noise_sigma_nt;
    MagnetometerErrors::from_scale_and_angles(
        &scenario.magnetometer.scale,
        &angles,
        &scenario.magnetometer.bias_nt,
        noise_nt,
    )
    .map_err(|e| SimulateError::Sensor(e.to_string()))
}

/// Every photodiode's output at one sample and its albedo share, counts: the Sun direction in body
/// axes, the albedo `sources` over the visible cap in TEME (each normal turned to TEME by
/// `dcm_teme_to_body`).
fn photodiode_readings(
    sc: &Spacecraft,
    i0_scale: &[(String, f64)],
    s: &EnvironmentSample,
    sources: &AlbedoSources,
    dcm_teme_to_body: &Matrix3<f64>,
    sun_body_unit: &Vector3<f64>,
    rng: &mut ChaCha8Rng,
) -> (Vec<Option<f64>>, Vec<f64>) {
    let (mut pd_row, mut pd_albedo) = (
        Vec::with_capacity(sc.photodiodes.len()),
        Vec::with_capacity(sc.photodiodes.len()),
    );
    for pd in &sc.photodiodes {
        let degraded;
        let pd = match i0_scale.iter().find(|(name, _)| *name == pd.name) {
            Some((_, scale)) => {
                degraded = Photodiode {
                    i0_counts: pd.i0_counts * scale,
                    ..pd.clone()
                };
                &degraded
            }
            None => pd,
        };
        let normal_teme = dcm_teme_to_body.transpose() * pd.normal_body;
        let input = photodiode::PhotodiodeInput {
            sun_body_unit: *sun_body_unit,
            illum_fraction: s.illum,
            albedo_irradiance_rel: sources.irradiance_on(&normal_teme, pd.half_angle_rad),
        };
        let reading = photodiode::output(pd, &input, rng);
        pd_row.push(Some(reading.output_counts));
        pd_albedo.push(reading.albedo_counts);
    }
    (pd_row, pd_albedo)
}

/// The IR sensor's reading at one sample (`None` without an IR sensor): its boresight turned to
/// TEME by `dcm_teme_to_body`, the satellite's position (km, TEME) and the Sun's direction.
fn ir_reading(
    sc: &Spacecraft,
    s: &EnvironmentSample,
    dcm_teme_to_body: &Matrix3<f64>,
    rng: &mut ChaCha8Rng,
) -> Result<Option<ir::IrReading>> {
    Ok(match &sc.ir {
        Some(sensor) => {
            let input = ir::IrInput {
                boresight_unit: dcm_teme_to_body.transpose() * sensor.axis_body,
                r_sat_km: s.orbit.r_teme_km,
                sun_unit: s.sun_teme_unit,
                illum_fraction: s.illum,
            };
            Some(
                ir::output(sensor, &input, rng)
                    .map_err(|e| SimulateError::Sensor(e.to_string()))?,
            )
        }
        None => None,
    })
}

/// Outliers on the magnetometer and empty cells everywhere, from their own random stream.
fn inject_faults(sc: &Spacecraft, scenario: &Scenario, m: &mut Measured) {
    let mut rng = ChaCha8Rng::seed_from_u64(scenario.seed ^ FAULT_STREAM);
    let faults = &scenario.faults;
    let size_nt = faults.outlier_sigma * sc.magnetometer.noise_sigma_nt;
    for k in 0..m.telemetry.times.len() {
        if rng.random::<f64>() < faults.outlier_rate {
            let dir = random_unit(&mut rng);
            for (axis, cell) in m.telemetry.mag_nt[k].iter_mut().enumerate() {
                *cell = cell.map(|v| v + size_nt * dir[axis]);
            }
            m.outliers.push(k);
        }
        let columns = &sc.columns;
        let mut maybe_drop = |rng: &mut ChaCha8Rng, cell: &mut Option<f64>, name: &str| {
            if cell.is_some() && rng.random::<f64>() < faults.missing_rate {
                *cell = None;
                m.missing.push((k, name.to_owned()));
            }
        };
        for axis in 0..3 {
            maybe_drop(
                &mut rng,
                &mut m.telemetry.mag_nt[k][axis],
                &columns.mag[axis],
            );
        }
        for (p, name) in columns.photodiodes.iter().enumerate() {
            maybe_drop(&mut rng, &mut m.telemetry.photodiodes[k][p], name);
        }
        maybe_drop(&mut rng, &mut m.telemetry.uv[k], &columns.uv);
        maybe_drop(&mut rng, &mut m.telemetry.ir[k], &columns.ir);
    }
}

fn sensor_error(e: impl std::fmt::Display) -> SimulateError {
    SimulateError::Sensor(e.to_string())
}

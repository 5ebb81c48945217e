//! The true motion of a simulated pass: the environment along the orbit, tabulated for the attitude
//! dynamics, and the attitude integrated from the scenario's initial state.

use nalgebra::{UnitQuaternion, Vector3};

use super::scenario::{InitialAttitude, Scenario};
use super::{Result, SimulateError};
use crate::dynamics::{AttitudeModel, AttitudeState, DynamicsSettings, TabulatedEnvironment};
use crate::environment::{EnvironmentModel, EnvironmentSample, time_grid};
use crate::spacecraft::Spacecraft;
use crate::time::Epoch;

pub use crate::constants::MU_EARTH_KM3_S2;
pub use crate::dynamics::{ENV_TABLE_STEP_S, dynamics_sample};

/// The environment at every telemetry time, and tabulated for the dynamics.
pub struct PassEnvironment {
    /// Telemetry times.
    pub times: Vec<Epoch>,
    /// Environment at each telemetry time.
    pub samples: Vec<EnvironmentSample>,
    /// The dynamics' table, from the pass start, at [`ENV_TABLE_STEP_S`].
    pub table: TabulatedEnvironment,
}

impl PassEnvironment {
    /// Samples the environment of a pass.
    pub fn new(model: &EnvironmentModel<'_>, scenario: &Scenario) -> Result<Self> {
        let times = time_grid(
            &scenario.start,
            scenario.duration_s,
            1.0 / scenario.sample_rate_hz,
        )?;
        let samples = times
            .iter()
            .map(|t| model.sample(t))
            .collect::<std::result::Result<Vec<_>, _>>()?;
        let w0 = scenario.circular_orbit.then(|| samples[0].w_orb_rad_s);
        let table_len_s = scenario.duration_s + 2.0 * ENV_TABLE_STEP_S;
        let table_samples = time_grid(&scenario.start, table_len_s, ENV_TABLE_STEP_S)?
            .iter()
            .map(|t| model.sample(t).map(|s| dynamics_sample(&s, w0)))
            .collect::<std::result::Result<Vec<_>, _>>()?;
        let table = TabulatedEnvironment::new(0.0, ENV_TABLE_STEP_S, table_samples)
            .map_err(SimulateError::from)?;
        Ok(Self {
            times,
            samples,
            table,
        })
    }

    /// Seconds since the pass start of each telemetry time.
    pub fn offsets_s(&self) -> Vec<f64> {
        self.times
            .iter()
            .map(|t| t.seconds_since(&self.times[0]))
            .collect()
    }
}

/// The initial `q_orb_to_body` of a scenario.
pub fn initial_attitude(
    initial: &InitialAttitude,
    first: &EnvironmentSample,
) -> UnitQuaternion<f64> {
    match initial {
        InitialAttitude::Quaternion(q) => *q,
        InitialAttitude::ZFromField {
            offset_rad,
            spin_rad,
        } => {
            // Body Z at `offset_rad` from the local field, tilted towards the orbit normal side.
            let b_unit = first.b_orb_nt.normalize();
            let across = b_unit
                .cross(&Vector3::y())
                .try_normalize(1e-9)
                .unwrap_or_else(Vector3::x);
            let z_body_in_orb = b_unit * offset_rad.cos() + across * offset_rad.sin();
            let q = UnitQuaternion::rotation_between(&z_body_in_orb, &Vector3::z()).unwrap_or_else(
                || UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
            );
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), *spin_rad) * q
        }
    }
}

/// Integrates the true attitude at every telemetry time.
pub fn true_motion(
    spacecraft: &Spacecraft,
    scenario: &Scenario,
    env: &PassEnvironment,
) -> Result<Vec<AttitudeState>> {
    let settings = DynamicsSettings {
        torques: scenario.torques,
        ..DynamicsSettings::default()
    };
    let model = AttitudeModel::new(spacecraft, settings).map_err(SimulateError::from)?;
    let q0 = initial_attitude(&scenario.initial, &env.samples[0]);
    let env0 = dynamics_sample(
        &env.samples[0],
        scenario.circular_orbit.then(|| env.samples[0].w_orb_rad_s),
    );
    let h_body_a_m = q0 * env0.b_orb_t / crate::dynamics::hysteresis::MU0_T_M_PER_A;
    let rods = model.rods().demagnetised_b_t(&h_body_a_m);
    let state0 = AttitudeState::from_relative_rate(q0, scenario.w0_rel_body_rad_s, &env0, rods);
    model
        .propagate(&env.table, &state0, 0.0, &env.offsets_s())
        .map_err(SimulateError::from)
}

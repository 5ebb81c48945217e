//! The attitude model of a spacecraft and its propagation (see the parent module for equations).

use nalgebra::{Matrix3, Quaternion, SVector, SymmetricEigen, UnitQuaternion, Vector3};

use super::env_table::Environment;
use super::equations::{BodyState, Equations, RodState};
use super::hysteresis::RodSet;
use super::integrator::{self, IntegrationStats, StepSystem};
use super::{AttitudeState, DynamicsError, DynamicsSettings, Result};
use crate::frames::dcm_of;
use crate::spacecraft::Spacecraft;

/// Relative asymmetry of an inertia tensor accepted as round-off.
const INERTIA_SYMMETRY_TOL_REL: f64 = 1e-9;

/// Integrated state: (q_w, q_i, q_j, q_k, W_x, W_y, W_z).
type State = SVector<f64, 7>;

/// Rigid-body attitude model: inertia, magnet, rods and settings, and their equations of motion
/// (the fit's too: [`super::equations`]).
#[derive(Debug, Clone, PartialEq)]
pub struct AttitudeModel {
    inertia_body_kg_m2: Matrix3<f64>,
    rods: RodSet,
    equations: Equations,
    settings: DynamicsSettings,
}

/// Checks J is symmetric, positive definite and obeys the triangle inequality of principal moments.
fn validate_inertia(j: &Matrix3<f64>) -> Result<()> {
    let scale = j.abs().max();
    let asymmetry_kg_m2 = (j - j.transpose()).abs().max();
    if !scale.is_finite() || asymmetry_kg_m2 > INERTIA_SYMMETRY_TOL_REL * scale {
        return Err(DynamicsError::InertiaNotSymmetric { asymmetry_kg_m2 });
    }
    let p = SymmetricEigen::new(*j).eigenvalues;
    let principal_kg_m2 = [p[0], p[1], p[2]];
    if principal_kg_m2.iter().any(|m| !(m.is_finite() && *m > 0.0)) {
        return Err(DynamicsError::InertiaNotPositive { principal_kg_m2 });
    }
    let slack = INERTIA_SYMMETRY_TOL_REL * scale;
    if (0..3).any(|k| p[k] > p[(k + 1) % 3] + p[(k + 2) % 3] + slack) {
        return Err(DynamicsError::InertiaTriangle { principal_kg_m2 });
    }
    Ok(())
}

impl AttitudeModel {
    /// The model of `spacecraft` (inertia, magnet dipole, rods) with `settings`.
    pub fn new(spacecraft: &Spacecraft, settings: DynamicsSettings) -> Result<Self> {
        settings.validate()?;
        let j = spacecraft.inertia_body_kg_m2;
        validate_inertia(&j)?;
        let m = spacecraft.magnet_dipole_body_a_m2;
        if !m.iter().all(|c| c.is_finite()) {
            return Err(DynamicsError::MagnetNotFinite {
                dipole_a_m2: [m.x, m.y, m.z],
            });
        }
        let rods = RodSet::from_spacecraft(spacecraft)?;
        let equations = Equations::new(spacecraft, &rods, settings.torques).ok_or(
            DynamicsError::InertiaNotPositive {
                principal_kg_m2: [0.0; 3],
            },
        )?;
        Ok(Self {
            inertia_body_kg_m2: j,
            rods,
            equations,
            settings,
        })
    }

    /// The rods' loops.
    pub fn rods(&self) -> &RodSet {
        &self.rods
    }

    /// The settings.
    pub fn settings(&self) -> &DynamicsSettings {
        &self.settings
    }

    /// Inertia tensor, body axes, kg m^2.
    pub fn inertia_body_kg_m2(&self) -> &Matrix3<f64> {
        &self.inertia_body_kg_m2
    }

    /// Rotational kinetic energy 1/2 W . J W, J (absolute rate).
    pub fn kinetic_energy_j(&self, state: &AttitudeState) -> f64 {
        0.5 * state
            .w_body_rad_s
            .dot(&(self.inertia_body_kg_m2 * state.w_body_rad_s))
    }

    /// Angular momentum J W in orbital axes, N m s: inertial when the orbital frame does not rotate
    /// (w_orb = 0); otherwise multiply by the orbital-to-inertial rotation of the time.
    pub fn angular_momentum_orb_n_m_s(&self, state: &AttitudeState) -> Vector3<f64> {
        dcm_of(&state.q_orb_to_body).transpose() * (self.inertia_body_kg_m2 * state.w_body_rad_s)
    }

    /// Angular momentum in inertial axes, N m s, given the orbital-to-inertial rotation at the
    /// state's time (`v_inertial = dcm_orb_to_inertial * v_orb`).
    pub fn angular_momentum_inertial_n_m_s(
        &self,
        state: &AttitudeState,
        dcm_orb_to_inertial: &Matrix3<f64>,
    ) -> Vector3<f64> {
        dcm_orb_to_inertial * self.angular_momentum_orb_n_m_s(state)
    }

    /// Propagates `state0` at `t0_s` to each of `output_times_s` (sorted, >= t0_s), returning one
    /// state per output time.
    pub fn propagate(
        &self,
        env: &dyn Environment,
        state0: &AttitudeState,
        t0_s: f64,
        output_times_s: &[f64],
    ) -> Result<Vec<AttitudeState>> {
        self.propagate_with_stats(env, state0, t0_s, output_times_s)
            .map(|(states, _)| states)
    }

    /// [`Self::propagate`], also returning the integrator's counters.
    pub fn propagate_with_stats(
        &self,
        env: &dyn Environment,
        state0: &AttitudeState,
        t0_s: f64,
        output_times_s: &[f64],
    ) -> Result<(Vec<AttitudeState>, IntegrationStats)> {
        if state0.rods_b_t.len() != self.rods.len() {
            return Err(DynamicsError::RodCount {
                expected: self.rods.len(),
                given: state0.rods_b_t.len(),
            });
        }
        let q = state0.q_orb_to_body.quaternion();
        let x0 = State::from_column_slice(&[
            q.w,
            q.i,
            q.j,
            q.k,
            state0.w_body_rad_s.x,
            state0.w_body_rad_s.y,
            state0.w_body_rad_s.z,
        ]);
        if !x0.iter().chain(&state0.rods_b_t).all(|v| v.is_finite()) || !t0_s.is_finite() {
            return Err(DynamicsError::StateNotFinite);
        }
        let mut system = RigidBody {
            model: self,
            env,
            rods: self.equations.rod_state(state0.rods_b_t.clone()),
        };
        let mut states = Vec::with_capacity(output_times_s.len());
        let on_output =
            |sys: &RigidBody<'_>, t_s: f64, x: &State| states.push(sys.output_state(t_s, x));
        let stats = integrator::integrate(
            &mut system,
            t0_s,
            x0,
            output_times_s,
            &self.settings.integrator(),
            on_output,
        )?;
        Ok((states, stats))
    }
}

/// The ODE of one propagation: the model, the environment and the rods at the last step end.
struct RigidBody<'a> {
    model: &'a AttitudeModel,
    env: &'a dyn Environment,
    rods: RodState<f64>,
}

fn attitude_of(x: &State) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(x[0], x[1], x[2], x[3]))
}

impl RigidBody<'_> {
    fn output_state(&self, t_s: f64, x: &State) -> AttitudeState {
        let mut rods_b_t = self.rods.b_t().to_vec();
        let q = [x[0], x[1], x[2], x[3]];
        let env = self.env.sample(t_s);
        self.model.equations.advance_rods(&env, &q, &mut rods_b_t);
        AttitudeState {
            q_orb_to_body: attitude_of(x),
            w_body_rad_s: Vector3::new(x[4], x[5], x[6]),
            rods_b_t,
        }
    }
}

impl StepSystem<7> for RigidBody<'_> {
    fn derivative(&self, t_s: f64, x: &State) -> State {
        let model = self.model;
        let state = BodyState {
            q: [x[0], x[1], x[2], x[3]],
            w_abs: [x[4], x[5], x[6]],
        };
        let d = model.equations.derivative(
            &self.env.sample(t_s),
            &state,
            &self.rods,
            1.0,
            &model.equations.fixed_inertia(),
        );
        State::from_column_slice(&[
            d.q[0], d.q[1], d.q[2], d.q[3], d.w_abs[0], d.w_abs[1], d.w_abs[2],
        ])
    }

    fn accept_step(&mut self, t_s: f64, x: &mut State) {
        let q = attitude_of(x);
        let qq = q.quaternion();
        (x[0], x[1], x[2], x[3]) = (qq.w, qq.i, qq.j, qq.k);
        let q = [x[0], x[1], x[2], x[3]];
        let env = self.env.sample(t_s);
        self.model
            .equations
            .advance_rod_state(&env, &q, &mut self.rods);
    }
}

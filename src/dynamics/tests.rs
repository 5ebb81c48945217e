//! Physics tests of the attitude model: conservation laws, magnetic oscillations, hysteresis damping
//! and the kinematics against the paper's eq. (2).

use std::f64::consts::{PI, TAU};

use nalgebra::{Matrix3, Matrix4, UnitQuaternion, Vector3, Vector4};

use super::equations::quaternion_rate;
use super::hysteresis::{MU0_T_M_PER_A, tns0_2_rods};
use super::*;
use crate::frames::paper_components;
use crate::spacecraft::{HysteresisRod, Magnetometer, Spacecraft, TelemetryColumns};

fn tns0_inertia() -> Matrix3<f64> {
    Matrix3::new(
        0.06153, -0.00013, -0.00033, -0.00013, 0.06669, -0.00012, -0.00033, -0.00012, 0.01287,
    )
}

fn spacecraft(
    inertia_body_kg_m2: Matrix3<f64>,
    magnet_z_a_m2: f64,
    rods: Vec<HysteresisRod>,
) -> Spacecraft {
    Spacecraft {
        name: "test".into(),
        inertia_body_kg_m2,
        magnet_dipole_body_a_m2: Vector3::new(0.0, 0.0, magnet_z_a_m2),
        rods,
        magnetometer: Magnetometer {
            dcm_body_to_mag: Matrix3::identity(),
            noise_sigma_nt: 100.0,
        },
        photodiodes: Vec::new(),
        uv: None,
        ir: None,
        columns: TelemetryColumns::canonical(0),
        object_name: None,
        object_id: None,
        orbit: Default::default(),
        validation: Default::default(),
    }
}

fn settings(
    torques: TorqueSwitches,
    tol_rel: f64,
    tol_abs: f64,
    max_step_s: f64,
) -> DynamicsSettings {
    DynamicsSettings {
        torques,
        tol_rel,
        tol_abs,
        max_step_s,
        ..DynamicsSettings::default()
    }
}

fn inertial_env(b_orb_t: Vector3<f64>) -> ConstantEnvironment {
    ConstantEnvironment(EnvSample {
        b_orb_t,
        w_orb_rad_s: Vector3::zeros(),
        mu_over_r3_s2: 0.0,
    })
}

fn times(t_end_s: f64, dt_s: f64) -> Vec<f64> {
    (0..=(t_end_s / dt_s).round() as usize)
        .map(|k| k as f64 * dt_s)
        .collect()
}

#[test]
fn torque_free_tumbling_conserves_energy_momentum_and_norm() {
    // DOPRI5 at 1e-13 keeps the global error of ~1e6 steps well under 1e-9; breaking any term of
    // Euler's equation or the kinematics changes E or |H| at first order.
    const CONSERVATION_TOL_REL: f64 = 1e-9;
    const NORM_TOL: f64 = 1e-12; // q renormalised at every step end, dense output in between
    let sc = spacecraft(tns0_inertia(), 2.2, tns0_2_rods());
    let model =
        AttitudeModel::new(&sc, settings(TorqueSwitches::none(), 1e-13, 1e-15, 10.0)).unwrap();
    let env = inertial_env(Vector3::new(2e-5, 0.0, 3e-5));
    let w0 = Vector3::new(35.0_f64.to_radians(), 0.0, 71.0_f64.to_radians()); // ~79 deg/s
    let state0 = AttitudeState {
        q_orb_to_body: UnitQuaternion::from_euler_angles(0.4, -0.3, 1.2),
        w_body_rad_s: w0,
        rods_b_t: vec![0.0; 24],
    };
    let out = model
        .propagate(&env, &state0, 0.0, &times(5560.0, 10.0))
        .unwrap();
    let (e0, h0) = (
        model.kinetic_energy_j(&state0),
        model.angular_momentum_orb_n_m_s(&state0),
    );
    for s in &out {
        let de = (model.kinetic_energy_j(s) - e0).abs() / e0;
        let dh = (model.angular_momentum_orb_n_m_s(s) - h0).norm() / h0.norm();
        assert!(
            de < CONSERVATION_TOL_REL && dh < CONSERVATION_TOL_REL,
            "dE/E = {de:e}, dH/H = {dh:e}"
        );
        assert!((s.q_orb_to_body.quaternion().norm() - 1.0).abs() < NORM_TOL);
    }
    // The motion really tumbles: the body rate direction moves by a large angle.
    let turned_rad = out
        .iter()
        .map(|s| s.w_body_rad_s.angle(&w0))
        .fold(0.0, f64::max);
    assert!(turned_rad > 0.2, "{turned_rad}");
}

#[test]
fn magnet_oscillates_about_the_field_with_the_pendulum_period() {
    // Linearised pendulum: T = 2 pi sqrt(A / (m B)); the 0.05 rad amplitude lengthens it by
    // theta^2/16 = 1.6e-4 and zero crossings sampled at 0.05 s locate it to ~1e-5 per period.
    const PERIOD_TOL_REL: f64 = 5e-3;
    let (a_kg_m2, m_a_m2, b_t) = (0.062, 2.2, 3.0e-5);
    let sc = spacecraft(
        Matrix3::from_diagonal(&Vector3::new(a_kg_m2, a_kg_m2, 0.0129)),
        m_a_m2,
        Vec::new(),
    );
    let torques = TorqueSwitches {
        gravity_gradient: false,
        magnet: true,
        hysteresis: false,
    };
    let model = AttitudeModel::new(&sc, settings(torques, 1e-10, 1e-12, 1.0)).unwrap();
    let env = inertial_env(Vector3::new(0.0, 0.0, b_t));
    let q0 = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.05);
    let state0 = AttitudeState {
        q_orb_to_body: q0,
        w_body_rad_s: Vector3::zeros(),
        rods_b_t: Vec::new(),
    };
    let ts = times(1000.0, 0.05);
    let out = model.propagate(&env, &state0, 0.0, &ts).unwrap();
    let angle: Vec<f64> = out
        .iter()
        .map(|s| 2.0 * s.q_orb_to_body.quaternion().i.atan2(s.q_orb_to_body.w))
        .collect();
    let crossings: Vec<f64> = (1..ts.len())
        .filter(|&k| angle[k - 1].signum() != angle[k].signum())
        .map(|k| ts[k - 1] + (ts[k] - ts[k - 1]) * angle[k - 1] / (angle[k - 1] - angle[k]))
        .collect();
    assert!(crossings.len() >= 8, "{} crossings", crossings.len());
    let measured_s =
        2.0 * (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64;
    let expected_s = TAU * (a_kg_m2 / (m_a_m2 * b_t)).sqrt();
    assert!(
        (measured_s / expected_s - 1.0).abs() < PERIOD_TOL_REL,
        "{measured_s} s vs {expected_s} s"
    );
}

/// Spin about body Z (rods in the XY plane) in a field perpendicular to Z of 40 A/m: every rod
/// sees a symmetric cycle of 40 A/m amplitude per turn.
fn hysteresis_spin_run(
    n_turns: usize,
) -> (
    AttitudeModel,
    ConstantEnvironment,
    Vec<f64>,
    Vec<AttitudeState>,
    f64,
) {
    let sc = spacecraft(
        Matrix3::from_diagonal(&Vector3::new(0.0615, 0.0667, 0.0129)),
        0.0,
        tns0_2_rods(),
    );
    let torques = TorqueSwitches {
        gravity_gradient: false,
        magnet: false,
        hysteresis: true,
    };
    let model = AttitudeModel::new(&sc, settings(torques, 1e-10, 1e-12, 0.1)).unwrap();
    let h_a_m = 40.0;
    let env = inertial_env(Vector3::new(MU0_T_M_PER_A * h_a_m, 0.0, 0.0));
    let spin_rad_s = 0.5;
    let q0 = UnitQuaternion::identity();
    let rods_b_t = model
        .rods()
        .demagnetised_b_t(&(Vector3::new(h_a_m, 0.0, 0.0)));
    let state0 = AttitudeState {
        q_orb_to_body: q0,
        w_body_rad_s: Vector3::new(0.0, 0.0, spin_rad_s),
        rods_b_t,
    };
    let period_s = TAU / spin_rad_s;
    let ts = times(period_s * n_turns as f64, period_s / 200.0);
    let out = model.propagate(&env, &state0, 0.0, &ts).unwrap();
    (model, env, ts, out, h_a_m)
}

fn total_energy_j(model: &AttitudeModel, env: &ConstantEnvironment, s: &AttitudeState) -> f64 {
    let h_body_a_m = s.q_orb_to_body * env.0.b_orb_t / MU0_T_M_PER_A;
    model.kinetic_energy_j(s) + model.rods().exchange_energy_j(&s.rods_b_t, &h_body_a_m)
}

#[test]
fn hysteresis_rods_only_dissipate_and_lose_the_loop_area_per_turn() {
    // Energy balance over whole turns against n x the closed-form loop loss: the spin slows by ~1 %
    // over the run, which shifts the turn ends; the brief allows 20 %, the model does far better.
    const TURN_LOSS_TOL_REL: f64 = 0.02;
    let n_turns = 10;
    let (model, env, _, out, h_a_m) = hysteresis_spin_run(n_turns + 1);
    // Splitting error: a reversal inside a step of 0.1 s at 0.5 rad/s retraces at most
    // H_a (w h)^2 / 2 of a branch, giving back H_c k_app dH V per rod.
    let dh_retrace_a_m = h_a_m * (0.5_f64 * 0.1).powi(2) / 2.0;
    let rise_tol_j: f64 = model
        .rods()
        .rods()
        .iter()
        .map(|r| r.coercive_force_a_m * r.slope_app_t_per_a_m * dh_retrace_a_m * r.volume_m3)
        .sum::<f64>()
        + 1e-10 * model.kinetic_energy_j(&out[0]); // integrator tolerance on the kinetic energy
    let energy: Vec<f64> = out
        .iter()
        .map(|s| total_energy_j(&model, &env, s))
        .collect();
    for (k, pair) in energy.windows(2).enumerate() {
        assert!(
            pair[1] - pair[0] < rise_tol_j,
            "energy rose by {:e} J at output {k}",
            pair[1] - pair[0]
        );
    }
    // Whole turns after the first (the first brings the demagnetised rods onto the loop).
    let per_turn = 200;
    let lost_j = model.kinetic_energy_j(&out[per_turn])
        - model.kinetic_energy_j(&out[per_turn * (n_turns + 1)]);
    let expected_j = n_turns as f64 * model.rods().loss_per_cycle_j(h_a_m);
    assert!(
        (lost_j / expected_j - 1.0).abs() < TURN_LOSS_TOL_REL,
        "{lost_j:e} J vs {expected_j:e} J"
    );
}

#[test]
fn quaternion_rate_is_the_papers_equation_2() {
    // Same expression in two component orders: only round-off differs.
    const RATE_TOL: f64 = 1e-15;
    let q = UnitQuaternion::from_euler_angles(0.3, -1.1, 2.0);
    let w = Vector3::new(0.7, -0.2, 1.3);
    let qq = q.quaternion();
    let [dw, di, dj, dk] = quaternion_rate(&[qq.w, qq.i, qq.j, qq.k], &[w.x, w.y, w.z]);
    let dq = nalgebra::Quaternion::new(dw, di, dj, dk);
    let l = paper_components(&q);
    let sign = if q.w < 0.0 { -1.0 } else { 1.0 }; // paper_components picks q0 >= 0
    let dl = Vector4::new(-dq.i, -dq.j, -dq.k, dq.w) * sign;
    let (w1, w2, w3) = (w.x, w.y, w.z);
    #[rustfmt::skip]
    let c = Matrix4::new(
        0.0, w3, -w2, w1,
        -w3, 0.0, w1, w2,
        w2, -w1, 0.0, w3,
        -w1, -w2, -w3, 0.0);
    let expected = c * Vector4::from(l) * 0.5;
    assert!((dl - expected).norm() < RATE_TOL, "{dl:?} vs {expected:?}");
}

#[test]
fn steady_spin_turns_the_body_as_expected() {
    // Spin about a principal axis of a torque-free body: q(t) = rot_z(-w t) q0 exactly.
    const ATTITUDE_TOL_RAD: f64 = 1e-8; // integrator at 1e-12 over 60 turns
    let sc = spacecraft(
        Matrix3::from_diagonal(&Vector3::new(0.06, 0.07, 0.013)),
        0.0,
        Vec::new(),
    );
    let model =
        AttitudeModel::new(&sc, settings(TorqueSwitches::none(), 1e-12, 1e-14, 10.0)).unwrap();
    let env = inertial_env(Vector3::zeros());
    let spin = 0.9;
    let state0 = AttitudeState {
        q_orb_to_body: UnitQuaternion::identity(),
        w_body_rad_s: Vector3::z() * spin,
        rods_b_t: Vec::new(),
    };
    let ts = times(400.0, 7.3);
    for (t, s) in ts
        .iter()
        .zip(model.propagate(&env, &state0, 0.0, &ts).unwrap())
    {
        let exact = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -spin * t);
        assert!(
            s.q_orb_to_body.angle_to(&exact) < ATTITUDE_TOL_RAD,
            "t = {t}"
        );
    }
}

#[test]
fn relative_rate_round_trips_and_orbit_rate_is_absolute() {
    const RATE_TOL_RAD_S: f64 = 1e-15;
    let env = EnvSample::circular(1.144e-3, Vector3::zeros());
    let q = UnitQuaternion::from_euler_angles(0.0, 0.0, PI / 2.0);
    let s = AttitudeState::from_relative_rate(q, Vector3::zeros(), &env, Vec::new());
    // At rest relative to the orbital frame the absolute rate is the orbit rate in body axes.
    assert!((s.w_body_rad_s - q * Vector3::new(0.0, 1.144e-3, 0.0)).norm() < RATE_TOL_RAD_S);
    assert!(s.w_rel_body_rad_s(&env).norm() < RATE_TOL_RAD_S);
}

#[test]
fn rejects_bad_inertia_settings_and_inputs() {
    let triangle = Matrix3::from_diagonal(&Vector3::new(0.01, 0.01, 0.05));
    let cases = [
        (
            Matrix3::new(1.0, 0.1, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
            "symmetric",
        ),
        (-Matrix3::identity(), "positive"),
        (triangle, "triangle"),
    ];
    for (j, what) in cases {
        let r = AttitudeModel::new(&spacecraft(j, 0.0, Vec::new()), DynamicsSettings::default());
        let ok = matches!(
            (&r, what),
            (Err(DynamicsError::InertiaNotSymmetric { .. }), "symmetric")
                | (Err(DynamicsError::InertiaNotPositive { .. }), "positive")
                | (Err(DynamicsError::InertiaTriangle { .. }), "triangle")
        );
        assert!(ok, "{what}: {r:?}");
    }
    let bad = DynamicsSettings {
        tol_rel: 0.0,
        ..DynamicsSettings::default()
    };
    assert!(matches!(
        bad.validate(),
        Err(DynamicsError::BadSetting {
            name: "tol_rel",
            ..
        })
    ));
    let model = AttitudeModel::new(
        &spacecraft(tns0_inertia(), 2.2, tns0_2_rods()),
        DynamicsSettings::default(),
    )
    .unwrap();
    let env = inertial_env(Vector3::zeros());
    let s = AttitudeState {
        q_orb_to_body: UnitQuaternion::identity(),
        w_body_rad_s: Vector3::zeros(),
        rods_b_t: vec![0.0; 3],
    };
    assert!(matches!(
        model.propagate(&env, &s, 0.0, &[1.0]),
        Err(DynamicsError::RodCount {
            expected: 24,
            given: 3
        })
    ));
    let s = AttitudeState {
        rods_b_t: vec![0.0; 24],
        ..s
    };
    assert!(matches!(
        model.propagate(&env, &s, 5.0, &[1.0]),
        Err(DynamicsError::Integrator(_))
    ));
}

/// A circular orbit with a field that turns twice per orbit in the orbital frame, tabulated at 10 s.
fn pass_environment(duration_s: f64) -> TabulatedEnvironment {
    let w0 = 1.144e-3;
    let samples = times(duration_s + 10.0, 10.0)
        .iter()
        .map(|t| {
            let u = w0 * t;
            EnvSample::circular(
                w0,
                Vector3::new(2.0 * u.cos(), 0.4 * u.sin(), 4.0 * u.sin()) * 1e-5,
            )
        })
        .collect();
    TabulatedEnvironment::new(0.0, 10.0, samples).unwrap()
}

#[test]
#[ignore = "timing; run with cargo test --release --lib propagate_speed -- --ignored --nocapture"]
fn propagate_speed_two_orbits_at_1_hz() {
    let duration_s = 11_000.0;
    let env = pass_environment(duration_s);
    let e0 = env.sample(0.0);
    let q0 = UnitQuaternion::from_euler_angles(0.4, -0.3, 1.2);
    let ts = times(duration_s, 1.0);
    let no_rods = TorqueSwitches {
        hysteresis: false,
        ..TorqueSwitches::default()
    };
    let variants = [
        ("default", DynamicsSettings::default()),
        (
            "tol_rel 1e-8",
            DynamicsSettings {
                tol_rel: 1e-8,
                tol_abs: 1e-10,
                ..DynamicsSettings::default()
            },
        ),
        (
            "no rods",
            DynamicsSettings {
                torques: no_rods,
                ..DynamicsSettings::default()
            },
        ),
    ];
    for (name, settings) in variants {
        let model =
            AttitudeModel::new(&spacecraft(tns0_inertia(), 2.2, tns0_2_rods()), settings).unwrap();
        let rods = model
            .rods()
            .demagnetised_b_t(&(q0 * e0.b_orb_t / MU0_T_M_PER_A));
        for spin_deg_s in [79.0, 10.0, 1.0] {
            let w = Vector3::new(0.44, 0.0, 0.9).normalize() * f64::to_radians(spin_deg_s);
            let state0 = AttitudeState::from_relative_rate(q0, w, &e0, rods.clone());
            let runs = 3;
            let start = std::time::Instant::now();
            let mut stats = None;
            for _ in 0..runs {
                stats = Some(
                    model
                        .propagate_with_stats(&env, &state0, 0.0, &ts)
                        .unwrap()
                        .1,
                );
            }
            let ms = start.elapsed().as_secs_f64() * 1e3 / f64::from(runs);
            let st = stats.unwrap();
            let ns_per_eval = ms * 1e6 / st.evaluations as f64;
            println!("{name}, {spin_deg_s} deg/s: {ms:.1} ms, {ns_per_eval:.0} ns/eval, {st:?}");
        }
    }
}

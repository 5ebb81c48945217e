//! Unit tests of the fit's building blocks: the model against the reference dynamics, the AD
//! Jacobian against central differences, the periodogram.

use nalgebra::{DVector, Matrix3, UnitQuaternion, Vector3};
use proptest::prelude::*;

use super::model::{FitDynamics, Q4};
use super::problem::{FitProblem, Layout, hamilton_of};
use super::{AttitudeInput, MagCalibration};
use crate::dynamics::{
    AttitudeModel, AttitudeState, DynamicsSettings, EnvSample, Environment, TabulatedEnvironment,
    TorqueSwitches,
};
use crate::spacecraft::Spacecraft;
use crate::time::Epoch;

/// RK4 at 0.05 s against Dormand-Prince at 1e-9 over 300 s at 5 deg/s: the rods advance at
/// different step ends in the two integrators (operator splitting): 1e-4 rad (0.006 deg) after 220 s.
const MODEL_TOL_RAD: f64 = 5e-4;
/// Central differences with step 1e-6 on residuals of order 1e2: truncation ~1e-10 relative,
/// round-off ~1e-8 absolute per entry; the AD Jacobian must agree to this relative level.
/// AD against central differences on the smooth model (no hysteresis): truncation and round-off of a
/// 1e-6 step.
const JACOBIAN_TOL_REL: f64 = 1e-5;
/// With the rods: their play operator has kinks where a rod changes branch, and a central difference
/// that straddles one differs from the one-sided derivative the fit uses (there the difference on
/// the side of the branch taken is compared).
const JACOBIAN_WITH_RODS_TOL_REL: f64 = 1e-3;

fn spacecraft() -> Spacecraft {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    Spacecraft::read_toml(&root.join("calib/tns0-2/spacecraft.toml")).unwrap()
}

/// A synthetic environment: a field turning slowly in orbital axes, the orbital rate of the ISS.
fn table(span_s: f64) -> TabulatedEnvironment {
    let n = span_s as usize + 3;
    let w0 = 1.13e-3;
    let samples = (0..n)
        .map(|k| {
            let u = 2.0 * w0 * k as f64;
            let b = Vector3::new(2.0e-5 * u.cos(), 3.0e-6, 3.5e-5 * u.sin() + 1.0e-5);
            EnvSample::circular(w0, b)
        })
        .collect();
    TabulatedEnvironment::new(0.0, 1.0, samples).unwrap()
}

#[test]
fn model_matches_the_reference_dynamics() {
    let sc = spacecraft();
    let env = table(300.0);
    let fit = FitDynamics::new(&sc, TorqueSwitches::default()).unwrap();
    let q0 = UnitQuaternion::from_euler_angles(0.3, -0.2, 1.1);
    let w0 = Vector3::new(2.0, -3.0, 3.0).map(f64::to_radians);
    let t_out: Vec<f64> = (0..=30).map(|k| 10.0 * f64::from(k)).collect();
    let traj = fit
        .propagate(
            &env,
            hamilton_of(&q0),
            [w0.x, w0.y, w0.z],
            1.0,
            None,
            None,
            0.0,
            &t_out,
            0.05,
        )
        .unwrap();
    let model = AttitudeModel::new(&sc, DynamicsSettings::default()).unwrap();
    let e0 = env.sample(0.0);
    let h = q0 * e0.b_orb_t / crate::dynamics::hysteresis::MU0_T_M_PER_A;
    let rods = model.rods().demagnetised_b_t(&h);
    let s0 = AttitudeState::from_relative_rate(q0, w0, &e0, rods);
    let reference = model.propagate(&env, &s0, 0.0, &t_out).unwrap();
    for (k, s) in reference.iter().enumerate() {
        let c = traj.q_orb_to_body[k];
        let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(c[0], c[1], c[2], c[3]));
        let err = q.angle_to(&s.q_orb_to_body);
        assert!(err < MODEL_TOL_RAD, "t = {} s: {err:e} rad", t_out[k]);
    }
}

fn synthetic_input(span_s: f64) -> (AttitudeInput, MagCalibration) {
    let env = table(span_s);
    let t0 = Epoch::parse_iso8601("2017-10-02T12:02:27Z").unwrap();
    let n = span_s as usize / 2;
    let times: Vec<Epoch> = (0..n)
        .map(|k| t0.add_seconds(2.0 * k as f64).unwrap())
        .collect();
    let b_orb_nt: Vec<Vector3<f64>> = (0..n)
        .map(|k| env.sample(2.0 * k as f64).b_orb_t * 1e9)
        .collect();
    // Readings: any plausible values (the Jacobian check does not need them to fit).
    let mag_nt = b_orb_nt
        .iter()
        .map(|b| [Some(b.z + 300.0), Some(-b.x), Some(b.y + 50.0)])
        .collect();
    // A rotated sensor with scale and axis errors, so that the whitening of the joint residual
    // (K^-1 D) is exercised away from the identity.
    let dcm_body_to_mag = *UnitQuaternion::from_euler_angles(0.2, -0.1, 0.4)
        .to_rotation_matrix()
        .matrix();
    let cal = MagCalibration {
        matrix: Matrix3::new(1.02, 0.0, 0.0, 0.015, 0.97, 0.0, -0.01, 0.02, 1.01),
        ..MagCalibration::uncalibrated(dcm_body_to_mag, 100.0)
    };
    let input = AttitudeInput {
        times,
        mag_nt,
        sun_orb_unit: vec![Vector3::x(); n],
        b_orb_nt,
        table: env,
        sun_body: vec![],
        sun_photodiodes: vec![],
        sun_photodiode_normals_body: vec![],
        sun_offset_sigmas: vec![],
        sun_bias_sigma: None,
    };
    (input, cal)
}

/// Photodiode Sun equations on every sample of a synthetic input (the Jacobian check needs no
/// consistency with the motion): four lit photodiodes and two bounds, one of them violated on part
/// of the motion, with the offsets' and the bias's priors.
fn with_photodiode_equations(input: &mut AttitudeInput) {
    use super::sun_photodiodes::{PhotodiodeSun, PhotodiodeSunEquation};
    let normals: [Vector3<f64>; 6] = [
        Vector3::x(),
        -Vector3::x(),
        Vector3::y(),
        -Vector3::y(),
        Vector3::z(),
        -Vector3::z(),
    ];
    let equations: Vec<PhotodiodeSunEquation> = (0..normals.len())
        .map(|p| PhotodiodeSunEquation {
            photodiode: p,
            kind: if p < 4 {
                PhotodiodeSun::Lit {
                    projection: 0.1 * p as f64,
                }
            } else {
                PhotodiodeSun::Unlit {
                    cos_half_angle: if p == 4 { -0.3 } else { 0.2 },
                }
            },
            sigma: 0.01 + 0.002 * p as f64,
        })
        .collect();
    input.sun_photodiodes = vec![equations; input.times.len()];
    input.sun_photodiode_normals_body = normals.to_vec();
    input.sun_offset_sigmas = vec![0.02; normals.len()];
    input.sun_bias_sigma = Some(0.005);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]
    #[test]
    fn ad_jacobian_matches_central_differences(
        roll in -3.0f64..3.0, pitch in -1.5f64..1.5, yaw in -3.0f64..3.0,
        wx in -3.0f64..3.0, wy in -3.0f64..3.0, wz in -3.0f64..3.0, joint in any::<bool>(), dipole in any::<bool>(),
        rods in any::<bool>(), time_offset in any::<bool>(), inertia in any::<bool>(), whiten in any::<bool>(),
        photodiodes in any::<bool>()
    ) {
        let sc = spacecraft();
        let (mut input, cal) = synthetic_input(120.0);
        if photodiodes {
            with_photodiode_equations(&mut input);
        }
        let switches = TorqueSwitches { hysteresis: rods, ..TorqueSwitches::default() };
        let tol_rel = if rods { JACOBIAN_WITH_RODS_TOL_REL } else { JACOBIAN_TOL_REL };
        let dynamics = FitDynamics::new(&sc, switches).unwrap();
        let offsets = input.offsets_s();
        let sun_offsets = if photodiodes { input.sun_offset_sigmas.len() } else { 0 };
        let layout = Layout { dipole, calib: joint, time_offset, inertia, sun_offsets, sun_bias: photodiodes };
        let pb = FitProblem {
            input: &input, dynamics: &dynamics, calibration: &cal, c0: cal.correction().unwrap(),
            q_ref: hamilton_of(&UnitQuaternion::from_euler_angles(roll, pitch, yaw)),
            layout, start: 0, end: input.times.len(), offsets_s: &offsets, h_max_s: 0.5, huber: 0.0, whiten, rods0_t: None, cache: Default::default(),
        };
        let mut theta = DVector::from_fn(layout.n(), |i, _| 0.01 * (i as f64 + 1.0).sin());
        theta[3] = wx.to_radians(); theta[4] = wy.to_radians(); theta[5] = wz.to_radians();
        if let Some(i) = layout.time_offset_index() { theta[i] = 0.3; }
        let jac = pb.jacobian_matrix(&theta).unwrap();
        let scale = jac.abs().max();
        // The normal equations accumulated block by block are those of the formed Jacobian.
        let r = pb.residuals_with_count(&theta).unwrap().0;
        let normal = pb.normal_equations_with(&theta, &r, false).unwrap().0;
        let (jtj, jtr) = (jac.tr_mul(&jac), jac.tr_mul(&r));
        prop_assert!((&normal.jtj - &jtj).abs().max() <= 1e-12 * jtj.abs().max());
        prop_assert!((&normal.jtr - &jtr).abs().max() <= 1e-12 * jtr.abs().max().max(1e-300));
        prop_assert!((normal.j_norm - jac.norm()).abs() <= 1e-12 * jac.norm());
        // Each element agrees with the central difference or, where a rod changes branch or a
        // photodiode bound starts or stops holding within the step (kinks: the central difference
        // straddles them), with the difference on the side of the branch the fit takes.
        let r0 = pb.residuals_with_count(&theta).unwrap().0;
        for col in 0..layout.n() {
            let step = 1e-6;
            let (mut plus, mut minus) = (theta.clone(), theta.clone());
            plus[col] += step; minus[col] -= step;
            let (rp, rm) = (pb.residuals_with_count(&plus).unwrap().0, pb.residuals_with_count(&minus).unwrap().0);
            for row in 0..jac.nrows() {
                let j = jac[(row, col)];
                let central = (rp[row] - rm[row]) / (2.0 * step);
                let sided = ((rp[row] - r0[row]) / step - j).abs().min(((r0[row] - rm[row]) / step - j).abs());
                let kinked = rods || photodiodes;
                let diff = (central - j).abs().min(if kinked { sided } else { f64::INFINITY });
                prop_assert!(diff < tol_rel * scale, "column {col}, row {row}: {diff:e} vs scale {scale:e} (rods {rods})");
            }
        }
    }
}

/// The motion propagated with its derivatives ahead of the residuals (as the least squares does
/// when it expects the normal equations to follow) changes nothing: the residuals and the normal
/// equations are those of a problem that propagates in `f64` first, to the bit, with every motion
/// unknown fitted (the widest split of the derivative directions) and the rods on.
#[test]
fn the_motion_propagated_with_its_derivatives_first_changes_nothing() {
    let sc = spacecraft();
    let (mut input, cal) = synthetic_input(120.0);
    with_photodiode_equations(&mut input);
    let dynamics = FitDynamics::new(&sc, TorqueSwitches::default()).unwrap();
    let offsets = input.offsets_s();
    let layout = Layout {
        dipole: true,
        calib: true,
        time_offset: true,
        inertia: true,
        sun_offsets: input.sun_offset_sigmas.len(),
        sun_bias: true,
    };
    let pb = FitProblem {
        input: &input,
        dynamics: &dynamics,
        calibration: &cal,
        c0: cal.correction().unwrap(),
        q_ref: hamilton_of(&UnitQuaternion::from_euler_angles(0.3, -0.2, 1.1)),
        layout,
        start: 0,
        end: input.times.len(),
        offsets_s: &offsets,
        h_max_s: 0.5,
        huber: 2.0,
        whiten: true,
        rods0_t: None,
        cache: Default::default(),
    };
    let mut theta = DVector::from_fn(layout.n(), |i, _| 0.01 * (i as f64 + 1.0).sin());
    theta[3] = 0.02;
    theta[4] = -0.03;
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    let plain = pb.clone();
    let r_plain = plain.residuals_with_count(&theta).unwrap().0;
    let n_plain = plain.normal_equations_with(&theta, &r_plain, true).unwrap();
    pb.expect_normal_equations(&theta);
    let r = pb.residuals_with_count(&theta).unwrap().0;
    let (normal, sens) = pb.normal_equations_with(&theta, &r, true).unwrap();
    assert_eq!(bits(r.as_slice()), bits(r_plain.as_slice()));
    assert_eq!(bits(normal.jtj.as_slice()), bits(n_plain.0.jtj.as_slice()));
    assert_eq!(bits(normal.jtr.as_slice()), bits(n_plain.0.jtr.as_slice()));
    let (a, b) = (sens.unwrap(), n_plain.1.unwrap());
    assert_eq!(bits(a.rate().as_slice()), bits(b.rate().as_slice()));
    assert_eq!(a.len(), b.len());
    for i in 0..a.len() {
        assert_eq!(
            bits(a.attitude(i).as_slice()),
            bits(b.attitude(i).as_slice())
        );
    }
    let traj = (pb.motion(&theta).unwrap(), plain.motion(&theta).unwrap());
    assert_eq!(bits(&traj.0.rods_end_t), bits(&traj.1.rods_end_t));
    let q = |t: &super::model::Trajectory<f64>| -> Vec<u64> {
        t.q_orb_to_body
            .iter()
            .flatten()
            .map(|x| x.to_bits())
            .collect()
    };
    assert_eq!(q(&traj.0), q(&traj.1));
}

/// Propagating to t1 and on from the state reached there (attitude, rate and rod inductions) is
/// the same as propagating in one go: the semigroup law the windowed fit relies on.
#[test]
fn a_split_propagation_continues_the_motion_exactly() {
    let sc = spacecraft();
    let env = table(600.0);
    let fit = FitDynamics::new(&sc, TorqueSwitches::default()).unwrap();
    let q0 = hamilton_of(&UnitQuaternion::from_euler_angles(0.4, 0.2, -1.0));
    let w0 = Vector3::new(5.0, -4.0, 7.0).map(f64::to_radians);
    let t_out: Vec<f64> = (0..=60).map(|k| 10.0 * f64::from(k)).collect();
    // From state (q, w, rods) at t_out[from] to the outputs from there on (up to `to`).
    let run = |q: Q4<f64>, w: [f64; 3], rods: Option<&[f64]>, from: usize, to: usize| {
        fit.propagate(
            &env,
            q,
            w,
            1.0,
            None,
            rods,
            t_out[from],
            &t_out[from..=to],
            0.2,
        )
        .unwrap()
    };
    let last = t_out.len() - 1;
    let whole = run(q0, [w0.x, w0.y, w0.z], None, 0, last);
    let split = 25;
    let first = run(q0, [w0.x, w0.y, w0.z], None, 0, split);
    let (q_s, w_s) = (first.q_orb_to_body[split], first.w_rel_body_rad_s[split]);
    let second = run(q_s, w_s, Some(&first.rods_end_t), split, last);
    assert!(
        first.rods_end_t.iter().any(|b| b.abs() > 1e-4),
        "rods never magnetised"
    );
    for (k, q) in second.q_orb_to_body.iter().enumerate() {
        let a = whole.q_orb_to_body[split + k];
        let d = (0..4).map(|i| (q[i] - a[i]).abs()).fold(0.0, f64::max);
        assert!(d < 1e-9, "sample {}: {d:e}", split + k);
    }
    // Restarting the rods demagnetised instead is a different motion (the test can fail).
    let fresh = run(q_s, w_s, None, split, last);
    let d = (0..4)
        .map(|i| (fresh.q_orb_to_body[last - split][i] - whole.q_orb_to_body[last][i]).abs())
        .fold(0.0, f64::max);
    assert!(d > 1e-9, "the rod state made no difference: {d:e}");
}

/// The motion in jets is the motion in f64, to the bit, whatever the derivatives carried (issue 13:
/// the fit's derivative type changes nothing of the trajectory it differentiates).
#[test]
fn the_value_part_of_a_jet_propagation_is_the_f64_propagation() {
    use crate::dynamics::jet::Jet;
    let sc = spacecraft();
    let env = table(600.0);
    let fit = FitDynamics::new(&sc, TorqueSwitches::default()).unwrap();
    let q0 = hamilton_of(&UnitQuaternion::from_euler_angles(0.4, 0.2, -1.0));
    let w0 = [5.0f64, -4.0, 7.0].map(f64::to_radians);
    let t_out: Vec<f64> = (0..=60).map(|k| 10.0 * f64::from(k)).collect();
    let plain = fit
        .propagate(
            &env,
            q0,
            w0,
            1.05,
            Some([0.01, -0.02]),
            None,
            0.0,
            &t_out,
            0.2,
        )
        .unwrap();
    let seeded: [Jet<6>; 6] = std::array::from_fn(|i| {
        let x = if i < 4 { q0[i] } else { 1.05 };
        Jet::variable(x, i)
    });
    let jets = fit
        .propagate(
            &env,
            [seeded[0], seeded[1], seeded[2], seeded[3]],
            w0.map(Jet::constant),
            seeded[4],
            Some([Jet::constant(0.01), Jet::variable(-0.02, 5)]),
            None,
            0.0,
            &t_out,
            0.2,
        )
        .unwrap();
    assert!(
        jets.rods_end_t
            .iter()
            .zip(&plain.rods_end_t)
            .all(|(j, p)| j.re.to_bits() == p.to_bits())
    );
    for (k, (q, p)) in jets
        .q_orb_to_body
        .iter()
        .zip(&plain.q_orb_to_body)
        .enumerate()
    {
        for i in 0..4 {
            assert_eq!(q[i].re.to_bits(), p[i].to_bits(), "sample {k}, q[{i}]");
        }
        let (w, v) = (jets.w_rel_body_rad_s[k], plain.w_rel_body_rad_s[k]);
        for i in 0..3 {
            assert_eq!(w[i].re.to_bits(), v[i].to_bits(), "sample {k}, w[{i}]");
        }
    }
    assert!(
        jets.q_orb_to_body[60][1].eps.iter().any(|d| d.abs() > 1e-6),
        "derivatives carried"
    );
}

#[test]
fn periodogram_finds_a_sine_period() {
    let t: Vec<f64> = (0..3000).map(f64::from).collect();
    let x: Vec<f64> = t
        .iter()
        .map(|t| 3.0 + 2.0 * (std::f64::consts::TAU * t / 540.0).sin())
        .collect();
    let p = super::analysis::dominant_period_s(&t, &x).unwrap();
    assert!((p - 540.0).abs() < 0.02 * 540.0, "{p}");
}

#[test]
fn halton_is_the_van_der_corput_sequence() {
    let got: Vec<f64> = (1..=4).map(|j| super::search::halton(j, 2)).collect();
    for (g, e) in got.iter().zip([0.5, 0.25, 0.75, 0.125]) {
        assert!((g - e).abs() < 1e-15);
    }
}

/// A tumble of about 6 deg/s propagated to outputs every `dt_s` in steps of at most `h_max_s`.
fn tumble(dt_s: f64, span_s: f64, h_max_s: f64) -> super::model::Trajectory<f64> {
    let sc = spacecraft();
    let env = table(span_s);
    let fit = FitDynamics::new(&sc, TorqueSwitches::default()).unwrap();
    let q0 = hamilton_of(&UnitQuaternion::from_euler_angles(0.4, 0.2, -1.0));
    let w0 = [3.0f64, -2.0, 5.0].map(f64::to_radians);
    let n = (span_s / dt_s).round() as usize;
    let t_out: Vec<f64> = (0..=n).map(|k| dt_s * k as f64).collect();
    fit.propagate(&env, q0, w0, 1.0, None, None, 0.0, &t_out, h_max_s)
        .unwrap()
}

fn q_gap(a: &Q4<f64>, b: &Q4<f64>) -> f64 {
    let dot: f64 = (0..4).map(|i| a[i] * b[i]).sum();
    2.0 * dot.abs().min(1.0).acos()
}

/// The rods play at the outputs inside a step too: at the end of a tumble their inductions with
/// steps of 1 s spanning four outputs are closer to those of steps of 0.0125 s than with the same
/// steps and the rods playing at the step ends only (outputs every 1 s).
#[test]
fn the_rods_play_at_the_outputs_inside_a_step() {
    let gap = |a: &super::model::Trajectory<f64>, b: &super::model::Trajectory<f64>| {
        a.rods_end_t
            .iter()
            .zip(&b.rods_end_t)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
    };
    let fine = tumble(0.25, 300.0, 0.0125);
    let dense = gap(&tumble(0.25, 300.0, 1.0), &fine);
    let step_ends = gap(&tumble(1.0, 300.0, 1.0), &fine);
    assert!(
        dense < 0.5 * step_ends,
        "{dense:e} T against {step_ends:e} T"
    );
}

/// The interpolated outputs (steps of 0.1 rad spanning four outputs) agree with a propagation of
/// 0.005 rad steps to within the classical Runge-Kutta bound: over 300 s (30 rad turned) the phase
/// error is about 30 (w h)^4 / 120 = 2.5e-5 rad, and the step's continuous extension's own error
/// of the same order; 1e-4 rad allows for the rods' kinks inside a step (2.7e-5 seen). The rate's
/// error is that phase error times the rate, 3e-6 rad/s (1.4e-6 seen).
#[test]
fn interpolated_outputs_agree_with_fine_steps() {
    let dense = tumble(0.25, 300.0, 1.0);
    let fine = tumble(0.25, 300.0, 0.05);
    let worst = dense
        .q_orb_to_body
        .iter()
        .zip(&fine.q_orb_to_body)
        .map(|(a, b)| q_gap(a, b))
        .fold(0.0, f64::max);
    assert!(worst < 1e-4, "largest attitude difference {worst:e} rad");
    let w_worst = dense
        .w_rel_body_rad_s
        .iter()
        .zip(&fine.w_rel_body_rad_s)
        .map(|(a, b)| (0..3).map(|i| (a[i] - b[i]).abs()).fold(0.0, f64::max))
        .fold(0.0, f64::max);
    assert!(w_worst < 3e-6, "largest rate difference {w_worst:e} rad/s");
    // the interpolant is not a hold of the step ends (the test can fail)
    let held = q_gap(&dense.q_orb_to_body[1], &dense.q_orb_to_body[0]);
    assert!(held > 1e-3, "{held:e}");
}

mod jets;

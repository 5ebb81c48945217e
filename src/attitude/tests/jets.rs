//! The fit's derivative type against `f64`: the value part of a jet propagation is the `f64`
//! propagation of the same equations (issue 13).

use nalgebra::UnitQuaternion;

use super::super::model::FitDynamics;
use super::super::problem::hamilton_of;
use super::{spacecraft, table};
use crate::dynamics::TorqueSwitches;
use crate::dynamics::jet::Jet;

/// On the interpolated outputs too the value part of a jet propagation is the f64 propagation,
/// to the bit.
#[test]
fn interpolated_jets_carry_the_f64_values() {
    let sc = spacecraft();
    let env = table(120.0);
    let fit = FitDynamics::new(&sc, TorqueSwitches::default()).unwrap();
    let q0 = hamilton_of(&UnitQuaternion::from_euler_angles(0.4, 0.2, -1.0));
    let w0 = [3.0f64, -2.0, 5.0].map(f64::to_radians);
    let t_out: Vec<f64> = (0..=480).map(|k| 0.25 * f64::from(k)).collect();
    let plain = fit
        .propagate(&env, q0, w0, 1.0, None, None, 0.0, &t_out, 1.0)
        .unwrap();
    let w_jets: [Jet<3>; 3] = std::array::from_fn(|i| Jet::variable(w0[i], i));
    let jets = fit
        .propagate(
            &env,
            q0.map(Jet::constant),
            w_jets,
            Jet::constant(1.0),
            None,
            None,
            0.0,
            &t_out,
            1.0,
        )
        .unwrap();
    for (k, (q, p)) in jets
        .q_orb_to_body
        .iter()
        .zip(&plain.q_orb_to_body)
        .enumerate()
    {
        assert!(
            (0..4).all(|i| q[i].re.to_bits() == p[i].to_bits()),
            "sample {k}"
        );
    }
    assert!(
        jets.q_orb_to_body[479][1]
            .eps
            .iter()
            .any(|d| d.abs() > 1e-3)
    );
}

/// Issue 13's acceptance: over two orbits with the rods, a fitted dipole scale and fitted inertia
/// corrections, the trajectory of the shared equations in the fit's derivative type (value part)
/// is the `f64` trajectory to 1e-12 (it is to the bit: the jets' values are computed as `f64`s).
#[test]
fn the_derivative_type_gives_the_f64_trajectory_over_two_orbits() {
    const VALUE_TOL: f64 = 1e-12;
    let sc = spacecraft();
    let span_s = 11_000.0;
    let env = table(span_s);
    let fit = FitDynamics::new(&sc, TorqueSwitches::default()).unwrap();
    let q0 = hamilton_of(&UnitQuaternion::from_euler_angles(0.4, 0.2, -1.0));
    let w0 = [0.3f64, -0.2, 0.5].map(f64::to_radians);
    let (scale, c) = (1.03, [0.02, -0.01]);
    let t_out: Vec<f64> = (0..=11_000).map(f64::from).collect();
    let plain = fit
        .propagate(&env, q0, w0, scale, Some(c), None, 0.0, &t_out, 4.0)
        .unwrap();
    let v = |x: f64, i: usize| Jet::<3>::variable(x, i);
    let jets = fit
        .propagate(
            &env,
            q0.map(Jet::constant),
            w0.map(Jet::constant),
            v(scale, 0),
            Some([v(c[0], 1), v(c[1], 2)]),
            None,
            0.0,
            &t_out,
            4.0,
        )
        .unwrap();
    let mut worst = 0.0f64;
    for (q, p) in jets.q_orb_to_body.iter().zip(&plain.q_orb_to_body) {
        (0..4).for_each(|i| worst = worst.max((q[i].re - p[i]).abs()));
    }
    for (w, p) in jets.w_rel_body_rad_s.iter().zip(&plain.w_rel_body_rad_s) {
        (0..3).for_each(|i| worst = worst.max((w[i].re - p[i]).abs()));
    }
    assert!(worst <= VALUE_TOL, "largest value difference {worst:e}");
    // the jets carry the sensitivities to the dynamic unknowns (the test can fail)
    let last = &jets.q_orb_to_body[11_000];
    assert!((0..3).all(|i| last.iter().any(|c| c.eps[i].abs() > 1e-3)));
}

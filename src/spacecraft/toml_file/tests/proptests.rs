//! Property tests of the inertia checks: rotation invariance of acceptance, rejection of any
//! negative principal moment.

use nalgebra::{Matrix3, Rotation3, Vector3};
use proptest::prelude::*;

use super::{BASE, bad_value, edit, load};
use crate::spacecraft::Problem;

/// Round-trip of the tensor through the file and the symmetrisation, relative to its trace.
const INERTIA_ROUND_TRIP_REL: f64 = 1e-12;

/// The fixture with its inertia replaced by `j` (written with round-trip precision).
fn with_inertia(j: &Matrix3<f64>) -> String {
    let row = |i: usize| format!("[{:?}, {:?}, {:?}]", j[(i, 0)], j[(i, 1)], j[(i, 2)]);
    let old = "[\n    [0.06, 0.0, 0.0],\n    [0.0, 0.07, 0.0],\n    [0.0, 0.0, 0.013],\n]";
    edit(BASE, old, &format!("[{}, {}, {}]", row(0), row(1), row(2)))
}

fn rotation() -> impl Strategy<Value = Rotation3<f64>> {
    (
        -1.0..1.0f64,
        -1.0..1.0f64,
        -1.0..1.0f64,
        0.0..std::f64::consts::PI,
    )
        .prop_filter_map("axis must not be zero", |(x, y, z, angle)| {
            let axis = nalgebra::Unit::try_new(Vector3::new(x, y, z), 1e-3)?;
            Some(Rotation3::from_axis_angle(&axis, angle))
        })
}

proptest! {
    #[test]
    fn rotated_valid_inertia_is_accepted(
        r in rotation(),
        a in 0.001..1.0f64,
        b in 0.001..1.0f64,
        t in 0.01..0.99f64,
    ) {
        // c between |a - b| and a + b keeps the triangle inequality, with margin.
        let c = (a - b).abs() + t * (a + b - (a - b).abs());
        let j = r.matrix() * Matrix3::from_diagonal(&Vector3::new(a, b, c)) * r.matrix().transpose();
        let sc = load(&with_inertia(&j)).map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert!((sc.inertia_body_kg_m2 - j).amax() < INERTIA_ROUND_TRIP_REL * (a + b + c));
    }

    #[test]
    fn symmetric_inertia_with_a_negative_eigenvalue_is_rejected(
        r in rotation(),
        negative in -1.0..-1e-6f64,
        b in 0.001..1.0f64,
        c in 0.001..1.0f64,
    ) {
        let d = Vector3::new(negative, b, c);
        let j = r.matrix() * Matrix3::from_diagonal(&d) * r.matrix().transpose();
        let j = (j + j.transpose()) * 0.5;
        let err = load(&with_inertia(&j)).expect_err("indefinite tensor");
        prop_assert_eq!(err.line(), Some(2));
        prop_assert_eq!(err.key(), Some("inertia_body_kg_m2"));
        let problem = bad_value(err);
        prop_assert!(matches!(problem, Problem::InertiaNotPositiveDefinite { .. }), "{:?}", problem);
    }
}

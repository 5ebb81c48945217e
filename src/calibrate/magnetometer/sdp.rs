//! Semidefinite ellipsoid fit (feature `sdp`): placeholder until the clarabel formulation lands.

use nalgebra::{Matrix3, Vector3};

/// The convex start: normalised bias and Cholesky factor of `S^-2`; `None` when not available.
pub fn ellipsoid_start(_y: &[Vector3<f64>], _r: &[f64]) -> Option<(Vector3<f64>, Matrix3<f64>)> {
    None
}

//! The inertia tensor of the fit applied to vectors: the spacecraft's fixed tensor, or one with
//! fitted corrections of J_xx and J_yy in the fit's scalar.
//!
//! # Units
//! kg m^2 for the tensor; the vectors' units are the caller's (rates in rad/s give momenta).

use super::{Scalar, V3, mul_mf};

/// An inertia tensor and its inverse applied to vectors of the fit's scalar: fixed (`f64`), or
/// with fitted corrections (in the scalar itself, so that AD differentiates through them).
pub(crate) trait InertiaOps<T: Scalar> {
    /// `J v`.
    fn j(&self, v: &V3<T>) -> V3<T>;
    /// `J^-1 v`.
    fn j_inv(&self, v: &V3<T>) -> V3<T>;
}

/// A fixed tensor, kg m^2, and its inverse.
pub(crate) struct FixedInertia<'a> {
    pub(crate) j: &'a [[f64; 3]; 3],
    pub(crate) inv: &'a [[f64; 3]; 3],
}

impl<T: Scalar> InertiaOps<T> for FixedInertia<'_> {
    fn j(&self, v: &V3<T>) -> V3<T> {
        mul_mf(self.j, v)
    }
    fn j_inv(&self, v: &V3<T>) -> V3<T> {
        mul_mf(self.inv, v)
    }
}

/// A tensor of the fit's scalar and its inverse.
pub(crate) struct FittedInertia<T> {
    j: [[T; 3]; 3],
    inv: [[T; 3]; 3],
}

/// `m v` for a matrix and a vector of the fit's scalar.
fn mul_tt<T: Scalar>(m: &[[T; 3]; 3], v: &V3<T>) -> V3<T> {
    [0, 1, 2].map(|r| m[r][0] * v[0] + m[r][1] * v[1] + m[r][2] * v[2])
}

impl<T: Scalar> FittedInertia<T> {
    /// `J + diag(c_x J_xx, c_y J_yy, 0)`: relative corrections of the x and y moments, J_zz held
    /// (with the magnet's dipole along Z, the ratios J_xx / J_zz and J_yy / J_zz are what the
    /// motion tells; the absolute scale acts as the dipole scale does).
    pub(crate) fn corrected(j0: &[[f64; 3]; 3], c: [T; 2]) -> Self {
        let mut j = j0.map(|row| row.map(T::from));
        j[0][0] += c[0] * j0[0][0];
        j[1][1] += c[1] * j0[1][1];
        // Adjugate over determinant.
        let m = |r: usize, k: usize| j[r][k];
        let cof = |r: usize, k: usize| {
            let (r1, r2) = ((r + 1) % 3, (r + 2) % 3);
            let (k1, k2) = ((k + 1) % 3, (k + 2) % 3);
            m(r1, k1) * m(r2, k2) - m(r1, k2) * m(r2, k1)
        };
        let det = m(0, 0) * cof(0, 0) + m(0, 1) * cof(0, 1) + m(0, 2) * cof(0, 2);
        let inv = [0, 1, 2].map(|r| [0, 1, 2].map(|k| cof(k, r) / det));
        Self { j, inv }
    }
}

impl<T: Scalar> InertiaOps<T> for FittedInertia<T> {
    fn j(&self, v: &V3<T>) -> V3<T> {
        mul_tt(&self.j, v)
    }
    fn j_inv(&self, v: &V3<T>) -> V3<T> {
        mul_tt(&self.inv, v)
    }
}

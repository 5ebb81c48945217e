//! The scalars the equations of motion are evaluated in, and the small vector algebra over them.
//!
//! The equations ([`super::rigid_body`]) are written once over a [`Scalar`]: the simulator
//! evaluates them in `f64`, the attitude fit in its jets (a value with its derivatives,
//! `crate::attitude::jet::Jet`), so that the fit's model is the simulator's, operation for
//! operation. Vectors are plain arrays (no allocation, no nalgebra bound on the scalar).
//!
//! # Units
//! None of their own: the functions here are algebra on whatever quantity they are given.
//!
//! # Frames
//! [`dcm`] takes a Hamilton `q_orb_to_body` (w, i, j, k) to the matrix A with `v_body = A v_orb`
//! ([`crate::frames`]); the other functions keep the frame of their inputs.

use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// A scalar the equations of motion can be evaluated in: `f64`, or the fit's jets.
pub trait Scalar:
    Copy
    + From<f64>
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign<f64>
{
    /// The value (real part).
    fn re(&self) -> f64;
    /// The square root.
    fn sqrt(self) -> Self;
    /// `1 / self`.
    fn recip(self) -> Self;
}

impl Scalar for f64 {
    fn re(&self) -> f64 {
        *self
    }
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    fn recip(self) -> Self {
        f64::recip(self)
    }
}

/// Three components.
pub type V3<T> = [T; 3];
/// Hamilton quaternion components (w, i, j, k).
pub type Q4<T> = [T; 4];

/// A 3 x 3 matrix of `f64`, rows first, from nalgebra's.
pub fn mat3(m: &nalgebra::Matrix3<f64>) -> [[f64; 3]; 3] {
    [0, 1, 2].map(|r| [m[(r, 0)], m[(r, 1)], m[(r, 2)]])
}

/// `m v` for a matrix of `f64` and a vector of `T`.
pub fn mul_mf<T: Scalar>(m: &[[f64; 3]; 3], v: &V3<T>) -> V3<T> {
    [0, 1, 2].map(|r| v[0] * m[r][0] + v[1] * m[r][1] + v[2] * m[r][2])
}

/// `m v` for a matrix of `T` and a vector of `f64`.
pub fn mul_tf<T: Scalar>(m: &[[T; 3]; 3], v: &[f64; 3]) -> V3<T> {
    [0, 1, 2].map(|r| m[r][0] * v[0] + m[r][1] * v[1] + m[r][2] * v[2])
}

/// `m v` for a matrix and a vector of `T`.
pub fn mul_tt<T: Scalar>(m: &[[T; 3]; 3], v: &V3<T>) -> V3<T> {
    [0, 1, 2].map(|r| m[r][0] * v[0] + m[r][1] * v[1] + m[r][2] * v[2])
}

/// `a x b`.
pub fn cross<T: Scalar>(a: &V3<T>, b: &V3<T>) -> V3<T> {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// The rotation matrix of a (not necessarily normalised) Hamilton quaternion: `v_body = m v_orb`.
pub fn dcm<T: Scalar>(q: &Q4<T>) -> [[T; 3]; 3] {
    let n2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
    let s = n2.recip() * 2.0;
    let [w, x, y, z] = *q;
    let one = T::from(1.0);
    [
        [
            one - (y * y + z * z) * s,
            (x * y - w * z) * s,
            (x * z + w * y) * s,
        ],
        [
            (x * y + w * z) * s,
            one - (x * x + z * z) * s,
            (y * z - w * x) * s,
        ],
        [
            (x * z - w * y) * s,
            (y * z + w * x) * s,
            one - (x * x + y * y) * s,
        ],
    ]
}

/// The larger value of two scalars (compared by value; `a` when they are equal or unordered).
pub fn max_t<T: Scalar>(a: T, b: T) -> T {
    if a.re() < b.re() { b } else { a }
}

/// The smaller value of two scalars (compared by value; `a` when they are equal or unordered).
pub fn min_t<T: Scalar>(a: T, b: T) -> T {
    if a.re() > b.re() { b } else { a }
}

//! The scalars the motion model is evaluated in: `f64`, and [`Jet`], a value with its gradient with
//! respect to `P` parameters (forward-mode automatic differentiation).
//!
//! A jet is `a + sum_i a_i e_i` with `e_i e_j = 0`: each arithmetic operation carries the
//! derivatives by the chain rule, so that a propagation in jets gives the motion and its exact
//! derivatives with respect to the parameters seeded with [`Jet::variable`] (equivalent to
//! integrating the variational equations with the same steps). Plain arrays, no allocation and no
//! branch per operation: the propagation of the fit's Jacobian is most of the time of a pass.

use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// A scalar the model can be evaluated in: `f64`, or a [`Jet`].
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

/// A value and its derivatives with respect to `P` parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Jet<const P: usize> {
    /// The value.
    pub re: f64,
    /// Its derivative with respect to each parameter.
    pub eps: [f64; P],
}

impl<const P: usize> Jet<P> {
    /// A constant (all derivatives zero).
    pub fn constant(re: f64) -> Self {
        Self { re, eps: [0.0; P] }
    }

    /// Parameter `i` at the value `re` (derivative 1 with respect to itself).
    pub fn variable(re: f64, i: usize) -> Self {
        let mut eps = [0.0; P];
        eps[i] = 1.0;
        Self { re, eps }
    }

    /// `self * a + other * b` of the derivative parts, with value `re`.
    #[inline(always)]
    fn combine(re: f64, x: &Self, a: f64, y: &Self, b: f64) -> Self {
        let mut eps = [0.0; P];
        for ((e, u), v) in eps.iter_mut().zip(&x.eps).zip(&y.eps) {
            *e = u * a + v * b;
        }
        Self { re, eps }
    }

    /// The derivative parts scaled by `a`, with value `re`.
    #[inline(always)]
    fn scaled(re: f64, x: &Self, a: f64) -> Self {
        Self {
            re,
            eps: x.eps.map(|u| u * a),
        }
    }
}

impl<const P: usize> From<f64> for Jet<P> {
    fn from(re: f64) -> Self {
        Self::constant(re)
    }
}

impl<const P: usize> Scalar for Jet<P> {
    fn re(&self) -> f64 {
        self.re
    }
    #[inline]
    fn sqrt(self) -> Self {
        let s = self.re.sqrt();
        Self::scaled(s, &self, 0.5 / s)
    }
    #[inline]
    fn recip(self) -> Self {
        let r = self.re.recip();
        Self::scaled(r, &self, -r * r)
    }
}

impl<const P: usize> Add for Jet<P> {
    type Output = Self;
    #[inline]
    fn add(self, o: Self) -> Self {
        Self::combine(self.re + o.re, &self, 1.0, &o, 1.0)
    }
}

impl<const P: usize> Sub for Jet<P> {
    type Output = Self;
    #[inline]
    fn sub(self, o: Self) -> Self {
        Self::combine(self.re - o.re, &self, 1.0, &o, -1.0)
    }
}

impl<const P: usize> Mul for Jet<P> {
    type Output = Self;
    #[inline]
    fn mul(self, o: Self) -> Self {
        Self::combine(self.re * o.re, &self, o.re, &o, self.re)
    }
}

impl<const P: usize> Div for Jet<P> {
    type Output = Self;
    #[inline]
    fn div(self, o: Self) -> Self {
        // The value as f64 divides it, so that a jet's value is the f64 computation's to the bit.
        let q = self.re / o.re;
        let inv = o.re.recip();
        Self::combine(q, &self, inv, &o, -q * inv)
    }
}

impl<const P: usize> Neg for Jet<P> {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        Self::scaled(-self.re, &self, -1.0)
    }
}

impl<const P: usize> Add<f64> for Jet<P> {
    type Output = Self;
    #[inline]
    fn add(self, a: f64) -> Self {
        Self {
            re: self.re + a,
            eps: self.eps,
        }
    }
}

impl<const P: usize> Sub<f64> for Jet<P> {
    type Output = Self;
    #[inline]
    fn sub(self, a: f64) -> Self {
        Self {
            re: self.re - a,
            eps: self.eps,
        }
    }
}

impl<const P: usize> Mul<f64> for Jet<P> {
    type Output = Self;
    #[inline]
    fn mul(self, a: f64) -> Self {
        Self::scaled(self.re * a, &self, a)
    }
}

impl<const P: usize> Div<f64> for Jet<P> {
    type Output = Self;
    #[inline]
    fn div(self, a: f64) -> Self {
        Self {
            re: self.re / a,
            eps: self.eps.map(|u| u / a),
        }
    }
}

impl<const P: usize> AddAssign for Jet<P> {
    #[inline]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}

impl<const P: usize> SubAssign for Jet<P> {
    #[inline]
    fn sub_assign(&mut self, o: Self) {
        *self = *self - o;
    }
}

impl<const P: usize> MulAssign<f64> for Jet<P> {
    #[inline]
    fn mul_assign(&mut self, a: f64) {
        *self = *self * a;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// f(x, y) = sqrt(x^2 + y) / (x - 1/y) * 3 - y + 2, generic.
    fn f<T: Scalar>(x: T, y: T) -> T {
        (x * x + y).sqrt() / (x - y.recip()) * 3.0 - y + 2.0
    }

    proptest! {
        /// The jet's derivatives agree with central differences of the f64 function (an
        /// independent second method), and its value with the f64 value exactly.
        #[test]
        fn derivatives_match_central_differences(x in 2.0f64..10.0, y in 0.5f64..5.0) {
            let j = f(Jet::<2>::variable(x, 0), Jet::<2>::variable(y, 1));
            prop_assert_eq!(j.re.to_bits(), f(x, y).to_bits());
            let h = 1e-6;
            let dx = (f(x + h, y) - f(x - h, y)) / (2.0 * h);
            let dy = (f(x, y + h) - f(x, y - h)) / (2.0 * h);
            prop_assert!((j.eps[0] - dx).abs() < 1e-7 * (1.0 + dx.abs()), "{} vs {dx}", j.eps[0]);
            prop_assert!((j.eps[1] - dy).abs() < 1e-7 * (1.0 + dy.abs()), "{} vs {dy}", j.eps[1]);
        }
    }

    #[test]
    fn constants_carry_no_derivative() {
        let c = Jet::<3>::constant(2.0) * Jet::variable(3.0, 1) + 1.0;
        assert!((c.re - 7.0).abs() < 1e-15);
        assert!(c.eps[0].abs() < 1e-15 && (c.eps[1] - 2.0).abs() < 1e-15 && c.eps[2].abs() < 1e-15);
        let mut m = Jet::<1>::variable(2.0, 0);
        m -= Jet::constant(0.5);
        m *= 4.0;
        assert!((m.re - 6.0).abs() < 1e-15 && (m.eps[0] - 4.0).abs() < 1e-15);
        assert!(((-m).eps[0] + 4.0).abs() < 1e-15);
    }
}

//! The predictions of [`super::FitProblem`] at a sample's true time, its stamp plus the fitted
//! time offset, to second order (the module docs' "Time offset"): the orbital-axes target of a
//! residual, its rate by central differences, and the body-axes prediction with its derivative
//! with respect to the offset.
//!
//! # Units and frames
//! Targets in orbital axes (nT, or unit vectors), predictions in body axes, times in seconds since
//! the first sample, rates per second.

use nalgebra::Vector3;

use super::{FitProblem, Kind, v3, vec3};
use crate::attitude::model::{Scalar, Trajectory, V3};
use crate::dynamics::equations::{cross, dcm, mul_tf};

impl FitProblem<'_> {
    /// Rate of an orbital-axes series at sample k (central differences; one-sided at the ends).
    fn rate_orb(&self, series: &[Vector3<f64>], k: usize, unit: bool) -> Vector3<f64> {
        let (a, b) = (k.max(self.start + 1) - 1, (k + 1).min(self.end - 1));
        if b <= a {
            return Vector3::zeros();
        }
        let v = |i: usize| {
            if unit {
                series[i].normalize()
            } else {
                series[i]
            }
        };
        (v(b) - v(a)) / (self.offsets_s[b] - self.offsets_s[a])
    }

    /// The vector `v_orb` of sample k and its sigma, by kind.
    pub(super) fn target(&self, k: usize, kind: Kind) -> (Vector3<f64>, f64) {
        match kind {
            Kind::Vector { sigma_nt } => (self.input.b_orb_nt[k], sigma_nt),
            Kind::Direction { sigma_rad } => (self.input.b_orb_nt[k].normalize(), sigma_rad),
            Kind::Sun { sigma_rad } => (self.input.sun_orb_unit[k], sigma_rad),
            Kind::Photodiode {
                sigma, bias_orb, ..
            } => (self.input.sun_orb_unit[k] + vec3(&bias_orb), sigma),
            Kind::OffsetPrior { sigma, .. } => (self.input.sun_orb_unit[k], sigma),
        }
    }

    /// The orbital rate of `v_orb` at sample k, by kind.
    fn target_rate(&self, k: usize, kind: Kind) -> Vector3<f64> {
        match kind {
            Kind::Vector { .. } => self.rate_orb(&self.input.b_orb_nt, k, false),
            Kind::Direction { .. } => self.rate_orb(&self.input.b_orb_nt, k, true),
            Kind::Sun { .. } | Kind::Photodiode { .. } | Kind::OffsetPrior { .. } => {
                self.rate_orb(&self.input.sun_orb_unit, k, false)
            }
        }
    }

    /// `p = A v_orb` of sample k and its rate `p'` along the motion.
    fn p_and_rate<T: Scalar>(&self, traj: &Trajectory<T>, k: usize, kind: Kind) -> (V3<T>, V3<T>) {
        let i = k - self.start;
        let a = dcm(&traj.q_orb_to_body[i]);
        let (v, v_dot) = (self.target(k, kind).0, self.target_rate(k, kind));
        let p = mul_tf(&a, &v3(&v));
        let turn = cross(&traj.w_rel_body_rad_s[i], &p);
        let drift = mul_tf(&a, &v3(&v_dot));
        (p, [0, 1, 2].map(|r| drift[r] - turn[r]))
    }

    /// The prediction of sample k at its true time (stamp + `dt`), and its derivative with respect
    /// to `dt` (module docs).
    pub(super) fn predicted<T: Scalar>(
        &self,
        traj: &Trajectory<T>,
        k: usize,
        kind: Kind,
        dt: f64,
    ) -> (V3<T>, V3<T>) {
        if !self.layout.time_offset {
            let i = k - self.start;
            let p = mul_tf(&dcm(&traj.q_orb_to_body[i]), &v3(&self.target(k, kind).0));
            return (p, [T::from(0.0); 3]);
        }
        let (p, p_dot) = self.p_and_rate(traj, k, kind);
        if dt == 0.0 {
            return (p, p_dot);
        }
        let (a, b) = (k.max(self.start + 1) - 1, (k + 1).min(self.end - 1));
        if b <= a {
            return ([0, 1, 2].map(|r| p[r] + p_dot[r] * dt), p_dot);
        }
        let (pa, pb) = (
            self.p_and_rate(traj, a, kind).1,
            self.p_and_rate(traj, b, kind).1,
        );
        let span = self.offsets_s[b] - self.offsets_s[a];
        let p_ddot = [0, 1, 2].map(|r| (pb[r] - pa[r]) * (1.0 / span));
        (
            [0, 1, 2].map(|r| p[r] + p_dot[r] * dt + p_ddot[r] * (0.5 * dt * dt)),
            [0, 1, 2].map(|r| p_dot[r] + p_ddot[r] * dt),
        )
    }
}

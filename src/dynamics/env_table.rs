//! The environment table of the attitude model along a pass: geomagnetic field, orbital-frame rate
//! and gravity-gradient strength, as functions of the time since the start of the pass (sampled
//! from the orbit, field and Sun models of [`crate::environment`], or a closed form).
//!
//! # Units
//! Field in tesla, rates in rad/s, mu/r^3 in s^-2, time in seconds since the start of the pass.
//!
//! # Frames
//! Everything is in the paper's orbital axes (Zo radial, Yo along the orbit normal), see
//! [`crate::frames`].
//!
//! # Circular orbit
//! The paper's circular-orbit simplification is [`EnvSample::circular`] (w_orb = (0, w0, 0),
//! mu/r^3 = w0^2), held fixed in a [`ConstantEnvironment`] or tabulated with a varying field in a
//! [`TabulatedEnvironment`].
//!
//! # References
//! Catmull and Rom, "A class of local interpolating splines" (1974): the uniform cubic Hermite
//! spline with central-difference tangents used by [`TabulatedEnvironment`].

use nalgebra::Vector3;
use thiserror::Error;

/// Step of the environment table the dynamics interpolate, s: the field turns in orbital axes at
/// about twice the orbital rate, so cubic interpolation over 1 s is good to far below 1 nT.
pub const ENV_TABLE_STEP_S: f64 = 1.0;

/// The dynamics' view of an environment sample; with `circular_w0_rad_s` the paper's circular orbit
/// (constant orbital rate, mu/r^3 = w0^2) replaces the SGP4 one for the orbital frame's motion.
pub fn dynamics_sample(
    s: &crate::environment::EnvironmentSample,
    circular_w0_rad_s: Option<f64>,
) -> EnvSample {
    let b_orb_t = s.b_orb_nt * 1e-9;
    match circular_w0_rad_s {
        Some(w0) => EnvSample::circular(w0, b_orb_t),
        None => EnvSample {
            b_orb_t,
            w_orb_rad_s: Vector3::new(0.0, s.w_orb_rad_s, 0.0),
            mu_over_r3_s2: crate::constants::MU_EARTH_KM3_S2 / s.orbit.r_teme_km.norm().powi(3),
        },
    }
}

/// Errors of this module.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum TableError {
    /// A table needs at least two samples.
    #[error("a tabulated environment needs at least 2 samples, got {count}")]
    TooFewSamples {
        /// Samples given.
        count: usize,
    },
    /// The start time or step is not finite, or the step is not positive.
    #[error("bad table time axis: t0 = {t0_s} s, step = {step_s} s")]
    BadTimeAxis {
        /// Time of the first sample, s.
        t0_s: f64,
        /// Step, s.
        step_s: f64,
    },
    /// A sample holds a NaN or an infinity.
    #[error("sample {index} is not finite")]
    NotFinite {
        /// Index of the sample.
        index: usize,
    },
}

/// Result alias of this module.
pub type Result<T> = std::result::Result<T, TableError>;

/// The environment at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnvSample {
    /// Geomagnetic induction, T, orbital axes.
    pub b_orb_t: Vector3<f64>,
    /// Angular velocity of the orbital frame relative to inertial space, rad/s, orbital axes;
    /// (0, w0, 0) on a circular orbit.
    pub w_orb_rad_s: Vector3<f64>,
    /// mu / r^3, s^-2 (w0^2 on a circular orbit).
    pub mu_over_r3_s2: f64,
}

impl EnvSample {
    /// The paper's circular orbit of rate `w0_rad_s` with the field `b_orb_t`.
    pub fn circular(w0_rad_s: f64, b_orb_t: Vector3<f64>) -> Self {
        Self {
            b_orb_t,
            w_orb_rad_s: Vector3::new(0.0, w0_rad_s, 0.0),
            mu_over_r3_s2: w0_rad_s * w0_rad_s,
        }
    }

    fn to_array(self) -> [f64; 7] {
        let (b, w) = (self.b_orb_t, self.w_orb_rad_s);
        [b.x, b.y, b.z, w.x, w.y, w.z, self.mu_over_r3_s2]
    }

    fn from_array(a: &[f64; 7]) -> Self {
        Self {
            b_orb_t: Vector3::new(a[0], a[1], a[2]),
            w_orb_rad_s: Vector3::new(a[3], a[4], a[5]),
            mu_over_r3_s2: a[6],
        }
    }
}

/// Anything that gives the environment at a time (seconds since the start of the pass).
pub trait Environment {
    /// The environment at `t_s`.
    fn sample(&self, t_s: f64) -> EnvSample;
}

/// The same sample at every time (tests, and the circular orbit in a uniform field).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConstantEnvironment(pub EnvSample);

impl Environment for ConstantEnvironment {
    fn sample(&self, _t_s: f64) -> EnvSample {
        self.0
    }
}

/// Samples at uniform time steps, interpolated per component by a Catmull-Rom cubic (C1, exact
/// for quadratics away from the ends; at the ends the outer tangent is the one-sided difference).
/// Lookup is O(1).
///
/// Outside [t0, t_last] `sample` returns the end sample unchanged (no extrapolation, no error and
/// no record that it happened): callers that must not leave the table check [`Self::covers`].
#[derive(Debug, Clone, PartialEq)]
pub struct TabulatedEnvironment {
    t0_s: f64,
    step_s: f64,
    values: Vec<[f64; 7]>,
}

impl TabulatedEnvironment {
    /// A table whose sample k is at `t0_s + k step_s`.
    pub fn new(t0_s: f64, step_s: f64, samples: Vec<EnvSample>) -> Result<Self> {
        if samples.len() < 2 {
            return Err(TableError::TooFewSamples {
                count: samples.len(),
            });
        }
        if !(t0_s.is_finite() && step_s.is_finite() && step_s > 0.0) {
            return Err(TableError::BadTimeAxis { t0_s, step_s });
        }
        let values: Vec<[f64; 7]> = samples.into_iter().map(EnvSample::to_array).collect();
        if let Some(index) = values.iter().position(|v| v.iter().any(|c| !c.is_finite())) {
            return Err(TableError::NotFinite { index });
        }
        Ok(Self {
            t0_s,
            step_s,
            values,
        })
    }

    /// Time of the first sample, s.
    pub fn t0_s(&self) -> f64 {
        self.t0_s
    }

    /// Time of the last sample, s.
    pub fn t_last_s(&self) -> f64 {
        self.t0_s + self.step_s * (self.values.len() - 1) as f64
    }

    /// The same table on a time axis whose zero is this one's `origin_s` (a window of a pass that
    /// counts time from its own first sample).
    pub fn rebased(&self, origin_s: f64) -> Self {
        Self {
            t0_s: self.t0_s - origin_s,
            ..self.clone()
        }
    }

    /// True when `t_s` lies inside the table.
    pub fn covers(&self, t_s: f64) -> bool {
        (self.t0_s..=self.t_last_s()).contains(&t_s)
    }
}

impl Environment for TabulatedEnvironment {
    fn sample(&self, t_s: f64) -> EnvSample {
        let last = self.values.len() - 1;
        let x = (t_s - self.t0_s) / self.step_s;
        if x.is_nan() || x <= 0.0 {
            return EnvSample::from_array(&self.values[0]);
        }
        if x >= last as f64 {
            return EnvSample::from_array(&self.values[last]);
        }
        let i = (x.floor() as usize).min(last - 1);
        let u = x - i as f64;
        let (p1, p2) = (&self.values[i], &self.values[i + 1]);
        // Hermite basis on [0, 1]; tangents (per unit u) by central differences.
        let (u2, u3) = (u * u, u * u * u);
        let h00 = 2.0 * u3 - 3.0 * u2 + 1.0;
        let h10 = u3 - 2.0 * u2 + u;
        let h01 = -2.0 * u3 + 3.0 * u2;
        let h11 = u3 - u2;
        let mut out = [0.0; 7];
        for c in 0..7 {
            let m1 = if i == 0 {
                p2[c] - p1[c]
            } else {
                0.5 * (p2[c] - self.values[i - 1][c])
            };
            let m2 = if i + 1 == last {
                p2[c] - p1[c]
            } else {
                0.5 * (self.values[i + 2][c] - p1[c])
            };
            out[c] = h00 * p1[c] + h10 * m1 + h01 * p2[c] + h11 * m2;
        }
        EnvSample::from_array(&out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const INTERP_TOL_T: f64 = 1e-18; // round-off on a 1e-5 T field reproduced exactly by the spline
    const SMOOTH_TOL_REL: f64 = 1e-4; // Catmull-Rom error ~ h^3 f'''/40 (3e-5) on a unit sine with 60 points per period

    fn table(f: impl Fn(f64) -> f64, n: usize, step_s: f64) -> TabulatedEnvironment {
        let samples = (0..n)
            .map(|k| {
                let t = k as f64 * step_s;
                EnvSample {
                    b_orb_t: Vector3::new(f(t), 0.0, 0.0),
                    w_orb_rad_s: Vector3::zeros(),
                    mu_over_r3_s2: 0.0,
                }
            })
            .collect();
        TabulatedEnvironment::new(10.0, step_s, samples).unwrap()
    }

    #[test]
    fn reproduces_nodes_quadratics_and_clamps() {
        let f = |t: f64| 1e-5 * (1.0 + 0.01 * t + 1e-4 * t * t);
        let env = table(f, 20, 5.0);
        for t in [10.0, 17.5, 33.3, 60.0, 80.0] {
            let got = env.sample(t).b_orb_t.x;
            assert!(
                (got - f(t - 10.0)).abs() < INTERP_TOL_T,
                "t={t}: {got} vs {}",
                f(t - 10.0)
            );
        }
        assert!((env.sample(-100.0).b_orb_t.x - f(0.0)).abs() < INTERP_TOL_T);
        assert!((env.sample(1e9).b_orb_t.x - f(95.0)).abs() < INTERP_TOL_T);
        assert!(env.covers(10.0) && env.covers(105.0) && !env.covers(105.1));
    }

    #[test]
    fn smooth_field_interpolates_closely() {
        let period_s = 600.0;
        let f = |t: f64| (std::f64::consts::TAU * t / period_s).sin();
        let env = table(f, 200, 10.0);
        for k in 0..1000 {
            let t = 30.0 + 1.7 * f64::from(k);
            assert!(
                (env.sample(t + 10.0).b_orb_t.x - f(t)).abs() < SMOOTH_TOL_REL,
                "{t}"
            );
        }
    }

    #[test]
    fn rejects_bad_tables() {
        let s = EnvSample::circular(1e-3, Vector3::zeros());
        assert!(matches!(
            TabulatedEnvironment::new(0.0, 1.0, vec![s]),
            Err(TableError::TooFewSamples { .. })
        ));
        assert!(matches!(
            TabulatedEnvironment::new(0.0, 0.0, vec![s, s]),
            Err(TableError::BadTimeAxis { .. })
        ));
        let mut bad = s;
        bad.mu_over_r3_s2 = f64::NAN;
        assert!(matches!(
            TabulatedEnvironment::new(0.0, 1.0, vec![s, bad]),
            Err(TableError::NotFinite { index: 1 })
        ));
    }
}

//! The Sun term as photodiodes measure it: per sample, one scalar equation per lit photodiode and
//! one one-sided bound per unlit one, in place of a Sun direction.
//!
//! ```text
//! lit:    r = (S - n . s_body(q)) / sigma
//! unlit:  r = min(0, (cos(half angle) - n . s_body(q)) / sigma)     zero while the bound holds
//! ```
//!
//! with `s_body(q) = A(q) s_orb` the predicted Sun direction. A lit equation is one measured
//! component (one degree of freedom); a bound is not a measurement and counts none: its residual is
//! zero, with a zero Jacobian, while the predicted Sun stays outside the photodiode's cone.
//!
//! # Offsets
//! The photodiode calibration's dark level and albedo gain absorb the albedo model's error over the
//! pass: their error is one offset of `S` per photodiode, the same for every sample, which no
//! number of samples averages out. The fit estimates it, `S - b_p`, with a Gaussian prior of
//! 1-sigma `AttitudeInput::sun_offset_sigmas[p]` (a residual row `b_p / sigma` per photodiode, a
//! degree of freedom each, against the parameter it adds), so that the attitude's covariance
//! carries its uncertainty.
//!
//! # Units
//! `S`, `sigma` and the cosines are dimensionless; residuals in sigmas.
//!
//! # Frames
//! Normals and the predicted Sun in body axes.

use nalgebra::Vector3;

/// What one photodiode says about the Sun at one sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PhotodiodeSun {
    /// Lit: `n . s_body = projection` (the cosine of the Sun's angle from the normal).
    Lit {
        /// Measured projection S.
        projection: f64,
    },
    /// Unlit: `n . s_body <= cos_half_angle`.
    Unlit {
        /// Cosine of the cone's half angle.
        cos_half_angle: f64,
    },
}

/// One photodiode's Sun equation or bound at one sample. Its normal is the photodiode's, held once
/// per input (`AttitudeInput::sun_photodiode_normals_body`, by `photodiode`): a long pass has
/// hundreds of thousands of equations.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhotodiodeSunEquation {
    /// 0-based photodiode: its offset, and its normal in the input.
    pub photodiode: usize,
    /// Equation or bound.
    pub kind: PhotodiodeSun,
    /// 1-sigma of the projection, dimensionless.
    pub sigma: f64,
}

impl PhotodiodeSunEquation {
    /// The value the prediction `n . s_body` is compared with: S, or the bound's cosine.
    pub fn target(&self) -> f64 {
        match self.kind {
            PhotodiodeSun::Lit { projection } => projection,
            PhotodiodeSun::Unlit { cos_half_angle } => cos_half_angle,
        }
    }

    /// True for a lit photodiode's equation.
    pub fn is_lit(&self) -> bool {
        matches!(self.kind, PhotodiodeSun::Lit { .. })
    }

    /// True when the residual is active at the predicted Sun `n_dot_s = n . s_body`: always for an
    /// equation, for a bound only when it is violated.
    pub fn is_active(&self, n_dot_s: f64) -> bool {
        self.is_lit() || n_dot_s > self.target()
    }

    /// The offset of a lit equation's photodiode in `offsets` (one per photodiode; 0 when absent),
    /// 0 for a bound.
    pub fn offset_in(&self, offsets: &[f64]) -> f64 {
        if self.is_lit() {
            offsets.get(self.photodiode).copied().unwrap_or(0.0)
        } else {
            0.0
        }
    }

    /// The residual in sigmas at the predicted Sun `n_dot_s = n . s_body`, with the photodiodes'
    /// fitted `offsets` (module docs).
    pub fn residual(&self, n_dot_s: f64, offsets: &[f64]) -> f64 {
        if self.is_active(n_dot_s) {
            (self.target() - self.offset_in(offsets) - n_dot_s) / self.sigma
        } else {
            0.0
        }
    }

    /// For a lit photodiode, the measured (less its offset, clamped to [-1, 1]) minus the predicted
    /// angle of the Sun from the normal (`n_dot_s = n . s_body`), deg; `None` for a bound.
    pub fn incidence_residual_deg(&self, n_dot_s: f64, offsets: &[f64]) -> Option<f64> {
        let PhotodiodeSun::Lit { projection } = self.kind else {
            return None;
        };
        let predicted = n_dot_s.clamp(-1.0, 1.0).acos();
        let measured = (projection - self.offset_in(offsets))
            .clamp(-1.0, 1.0)
            .acos();
        Some((measured - predicted).to_degrees())
    }

    /// True when the photodiode has one of `photodiodes` normals, the sigma is finite and
    /// positive and the target finite.
    pub fn is_valid(&self, photodiodes: usize) -> bool {
        self.photodiode < photodiodes
            && self.sigma.is_finite()
            && self.sigma > 0.0
            && self.target().is_finite()
    }
}

/// Statistics of the photodiode Sun term at a fitted attitude history.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PhotodiodeResiduals {
    /// Lit equations.
    pub equations: usize,
    /// Bounds violated.
    pub bounds_violated: usize,
    /// Sum of the squared incidence residuals of the equations, deg^2.
    pub sum_sq_deg2: f64,
    /// Sum of the squared residuals in sigmas of the equations and violated bounds.
    pub sum_sq_sigma2: f64,
}

impl PhotodiodeResiduals {
    /// Adds one sample's equations at the predicted Sun `s_body_unit`, with the photodiodes' unit
    /// `normals_body` (by the equations' `photodiode`) and fitted `offsets`.
    pub fn add(
        &mut self,
        equations: &[PhotodiodeSunEquation],
        normals_body: &[Vector3<f64>],
        s_body_unit: &Vector3<f64>,
        offsets: &[f64],
    ) {
        for eq in equations {
            let n_dot_s = normals_body[eq.photodiode].dot(s_body_unit);
            if let Some(d) = eq.incidence_residual_deg(n_dot_s, offsets) {
                self.equations += 1;
                self.sum_sq_deg2 += d * d;
            } else if eq.is_active(n_dot_s) {
                self.bounds_violated += 1;
            }
            self.sum_sq_sigma2 += eq.residual(n_dot_s, offsets).powi(2);
        }
    }

    /// RMS incidence residual of the lit equations, deg (None without any).
    pub fn rms_deg(&self) -> Option<f64> {
        (self.equations > 0).then(|| (self.sum_sq_deg2 / self.equations as f64).sqrt())
    }

    /// RMS residual in sigmas over the lit equations (violated bounds included in the sum), None
    /// without any equation.
    pub fn rms_sigma(&self) -> Option<f64> {
        (self.equations > 0).then(|| (self.sum_sq_sigma2 / self.equations as f64).sqrt())
    }
}

/// The integrated autocorrelation time of a series, in samples: `1 + 2 sum_k rho_k` over the lags
/// up to the first non-positive autocorrelation (at most a quarter of the series), at least 1. The
/// variance of a mean of n correlated values is this many times that of n independent ones.
pub fn integrated_autocorrelation(series: &[f64]) -> f64 {
    let n = series.len();
    if n < 8 {
        return 1.0;
    }
    let mean = series.iter().sum::<f64>() / n as f64;
    let d: Vec<f64> = series.iter().map(|x| x - mean).collect();
    let var = d.iter().map(|x| x * x).sum::<f64>();
    if !(var > 0.0 && var.is_finite()) {
        return 1.0;
    }
    let mut tau = 1.0;
    for k in 1..n / 4 {
        let rho = d[..n - k]
            .iter()
            .zip(&d[k..])
            .map(|(a, b)| a * b)
            .sum::<f64>()
            / var;
        if rho <= 0.0 {
            break;
        }
        tau += 2.0 * rho;
    }
    tau
}

#[cfg(test)]
mod tests {
    use super::*;

    fn eq(kind: PhotodiodeSun) -> PhotodiodeSunEquation {
        PhotodiodeSunEquation {
            photodiode: 0,
            kind,
            sigma: 0.01,
        }
    }

    #[test]
    fn white_noise_has_a_correlation_time_of_one_and_a_random_walk_a_long_one() {
        // A deterministic pseudo-random sequence (xorshift), mean 0.
        let mut x = 0x2545_f491_4f6c_dd1d_u64;
        let white: Vec<f64> = (0..4000)
            .map(|_| {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5
            })
            .collect();
        let tau_white = integrated_autocorrelation(&white);
        assert!(tau_white < 1.2, "{tau_white}");
        // Each value repeated 10 times: about 10 samples per independent one.
        let blocks: Vec<f64> = white.iter().take(400).flat_map(|v| [*v; 10]).collect();
        let tau_blocks = integrated_autocorrelation(&blocks);
        assert!((7.0..13.0).contains(&tau_blocks), "{tau_blocks}");
    }

    #[test]
    fn a_bound_is_zero_while_it_holds_and_linear_beyond() {
        let b = eq(PhotodiodeSun::Unlit {
            cos_half_angle: 0.5,
        });
        assert!(b.residual(0.49, &[]).abs() < 1e-12);
        assert!(!b.is_active(0.3));
        assert!((b.residual(0.52, &[0.1]) - (-2.0)).abs() < 1e-9);
        assert!(b.incidence_residual_deg(1.0, &[]).is_none());
    }

    #[test]
    fn an_equation_compares_the_projection_with_the_predicted_cosine() {
        let e = eq(PhotodiodeSun::Lit {
            projection: 60f64.to_radians().cos(),
        });
        assert!((e.residual(0.5, &[])).abs() < 1e-9);
        assert!((e.residual(0.49, &[0.01])).abs() < 1e-9);
        let s = Vector3::new(59f64.to_radians().sin(), 0.0, 59f64.to_radians().cos());
        let d = e.incidence_residual_deg(Vector3::z().dot(&s), &[]).unwrap();
        assert!((d - 1.0).abs() < 1e-9, "{d}");
        let mut r = PhotodiodeResiduals::default();
        r.add(&[e], &[Vector3::z()], &s, &[]);
        assert_eq!(r.equations, 1);
        assert!((r.rms_deg().unwrap() - 1.0).abs() < 1e-9);
    }
}

//! Photodiode sun sensor: cosine response to the direct Sun inside a cone, plus Earth albedo.
//!
//! ```text
//! I = dark + I0 illum cos(phi) [phi inside the cone, else 0] + I0 E_albedo + noise      (paper eq. 5)
//! ```
//!
//! `illum` in [0, 1] is the illuminated fraction of the solar disk from the shadow model (0 in umbra),
//! computed by the caller; `E_albedo` is the albedo irradiance on the sensor relative to the direct
//! solar irradiance, from [`super::albedo::AlbedoSources::irradiance_on`] with the sensor's normal and
//! cone (the albedo is not scaled by `illum`: a satellite in the Earth's shadow still sees the sunlit
//! limb).
//!
//! # Units
//! Output in counts; `phi` in rad; `illum` and `E_albedo` dimensionless.
//!
//! # Frames
//! `sun_body_unit` in body axes, like the photodiode normal ([`crate::spacecraft::Photodiode`]).
//!
//! # References
//! Paper eq. (5) and section 2.2 (120 deg cone, albedo up to 30 % of I0).

use nalgebra::Vector3;

use crate::spacecraft::Photodiode;

/// What a photodiode sees at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhotodiodeInput {
    /// Unit vector to the Sun, body axes.
    pub sun_body_unit: Vector3<f64>,
    /// Illuminated fraction of the solar disk, in [0, 1] (values outside are clamped, NaN is 0).
    pub illum_fraction: f64,
    /// Albedo irradiance on this sensor relative to the direct solar irradiance (negative or NaN is 0).
    pub albedo_irradiance_rel: f64,
}

/// One photodiode sample with its parts, for the truth file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhotodiodeReading {
    /// Total output, counts.
    pub output_counts: f64,
    /// Direct-Sun share `I0 illum cos(phi)`, counts.
    pub direct_counts: f64,
    /// Albedo share `I0 E_albedo`, counts.
    pub albedo_counts: f64,
    /// Noise added, counts (0 for the noiseless model).
    pub noise_counts: f64,
}

/// The response of eq. (5): dark level, I0 and the gain on the albedo model's irradiance (1 for
/// the model itself). The one writing of eq. (5): the simulator ([`output_noiseless`]) and the
/// validation's predictions from a calibration both evaluate it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhotodiodeResponse {
    /// Dark level, counts.
    pub dark_counts: f64,
    /// Output for the full Sun at normal incidence, counts.
    pub i0_counts: f64,
    /// Factor on the albedo irradiance (1: the model's albedo as it is).
    pub albedo_gain: f64,
}

impl PhotodiodeResponse {
    /// `dark + I0 illum cos(phi) + I0 gain E_albedo`, counts, from the illuminated fraction, the
    /// cone-limited cosine ([`super::cosine_in_cone`]) and the relative albedo irradiance.
    pub fn counts(&self, illum_fraction: f64, cos_phi: f64, albedo_irradiance_rel: f64) -> f64 {
        self.dark_counts
            + self.direct_counts(illum_fraction, cos_phi)
            + self.albedo_counts(albedo_irradiance_rel)
    }

    /// The direct-Sun share `I0 illum cos(phi)`, counts.
    pub fn direct_counts(&self, illum_fraction: f64, cos_phi: f64) -> f64 {
        self.i0_counts * illum_fraction * cos_phi
    }

    /// The albedo share `I0 gain E_albedo`, counts.
    pub fn albedo_counts(&self, albedo_irradiance_rel: f64) -> f64 {
        self.i0_counts * self.albedo_gain * albedo_irradiance_rel
    }

    /// The inverse of [`Self::counts`]: the cone-limited cosine `cos(phi)` (the Sun's projection
    /// on the normal) that gives `output_counts`, `(I - dark - I0 gain E_albedo) / (I0 illum)`
    /// (infinite or NaN when `I0 illum` is 0).
    pub fn projection(
        &self,
        output_counts: f64,
        illum_fraction: f64,
        albedo_irradiance_rel: f64,
    ) -> f64 {
        (output_counts
            - self.dark_counts
            - self.i0_counts * self.albedo_gain * albedo_irradiance_rel)
            / (self.i0_counts * illum_fraction)
    }
}

/// The noiseless output of eq. (5); never below the dark level for a non-negative `I0`.
pub fn output_noiseless(pd: &Photodiode, input: &PhotodiodeInput) -> PhotodiodeReading {
    let illum = super::unit_fraction(input.illum_fraction);
    let sun = input
        .sun_body_unit
        .try_normalize(0.0)
        .unwrap_or_else(Vector3::zeros);
    let normal = pd
        .normal_body
        .try_normalize(0.0)
        .unwrap_or_else(Vector3::zeros);
    let cos_phi = super::cosine_in_cone(&normal, &sun, pd.half_angle_rad);
    let response = PhotodiodeResponse {
        dark_counts: pd.dark_counts,
        i0_counts: pd.i0_counts.max(0.0),
        albedo_gain: 1.0,
    };
    let direct_counts = response.direct_counts(illum, cos_phi);
    let albedo_counts = response.albedo_counts(input.albedo_irradiance_rel.max(0.0));
    PhotodiodeReading {
        output_counts: response.dark_counts + direct_counts + albedo_counts,
        direct_counts,
        albedo_counts,
        noise_counts: 0.0,
    }
}

/// The output of eq. (5) with Gaussian noise of `pd.noise_counts` (1 sigma).
pub fn output<R: rand::Rng + ?Sized>(
    pd: &Photodiode,
    input: &PhotodiodeInput,
    rng: &mut R,
) -> PhotodiodeReading {
    let mut reading = output_noiseless(pd, input);
    reading.noise_counts = super::gaussian(pd.noise_counts, rng);
    reading.output_counts += reading.noise_counts;
    reading
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use rand::SeedableRng;

    const COUNTS_TOL: f64 = 1e-9; // round-off on outputs of a few thousand counts
    const DEG: f64 = std::f64::consts::PI / 180.0;

    fn pd() -> Photodiode {
        Photodiode {
            name: "pd1".into(),
            normal_body: Vector3::x(),
            half_angle_rad: 60.0 * DEG,
            i0_counts: 1000.0,
            dark_counts: 20.0,
            noise_counts: 2.0,
            full_scale_counts: 4095.0,
        }
    }

    fn sun_at(theta: f64, phi: f64) -> Vector3<f64> {
        Vector3::new(
            theta.cos(),
            theta.sin() * phi.cos(),
            theta.sin() * phi.sin(),
        )
    }

    proptest! {
        #[test]
        fn noiseless_output_is_never_below_dark(theta in 0.0f64..3.1, phi in -3.1f64..3.1,
                illum in -0.5f64..1.5, albedo in -0.5f64..0.5) {
            let r = output_noiseless(&pd(), &PhotodiodeInput { sun_body_unit: sun_at(theta, phi), illum_fraction: illum, albedo_irradiance_rel: albedo });
            prop_assert!(r.output_counts >= pd().dark_counts);
            prop_assert!((r.output_counts - pd().dark_counts - r.direct_counts - r.albedo_counts).abs() < COUNTS_TOL);
        }

        #[test]
        fn no_direct_response_outside_the_cone(theta in 60.001f64..180.0, phi in -3.1f64..3.1) {
            let input = PhotodiodeInput { sun_body_unit: sun_at(theta * DEG, phi), illum_fraction: 1.0, albedo_irradiance_rel: 0.1 };
            let r = output_noiseless(&pd(), &input);
            prop_assert!(r.direct_counts.abs() < COUNTS_TOL);
            prop_assert!((r.output_counts - 20.0 - 100.0).abs() < COUNTS_TOL);
        }

        /// The projection a calibration reads from an output is the cosine that made it.
        #[test]
        fn projection_inverts_the_response(dark in -50.0f64..200.0, i0 in 10.0f64..5000.0,
                gain in 0.0f64..2.0, illum in 0.01f64..1.0, cos_phi in 0.0f64..1.0,
                albedo in 0.0f64..0.4) {
            let r = PhotodiodeResponse { dark_counts: dark, i0_counts: i0, albedo_gain: gain };
            let back = r.projection(r.counts(illum, cos_phi, albedo), illum, albedo);
            // round-off of outputs of a few thousand counts over I0 illum >= 0.1 count
            prop_assert!((back - cos_phi).abs() < 1e-9, "{back} vs {cos_phi}");
        }

        /// The simulator's output is the response of the photodiode's own dark level and I0 with
        /// the model's albedo (gain 1), to the last bit.
        #[test]
        fn simulator_output_is_the_response(theta in 0.0f64..3.1, phi in -3.1f64..3.1,
                illum in 0.0f64..1.0, albedo in 0.0f64..0.5) {
            let p = pd();
            let r = output_noiseless(&p, &PhotodiodeInput { sun_body_unit: sun_at(theta, phi), illum_fraction: illum, albedo_irradiance_rel: albedo });
            let cos_phi = crate::sensors::cosine_in_cone(&p.normal_body, &sun_at(theta, phi).normalize(), p.half_angle_rad);
            let response = PhotodiodeResponse { dark_counts: p.dark_counts, i0_counts: p.i0_counts, albedo_gain: 1.0 };
            prop_assert_eq!(r.output_counts.to_bits(), response.counts(illum, cos_phi, albedo).to_bits());
        }
    }

    #[test]
    fn cosine_inside_the_cone_and_illumination_scales_it() {
        let input = PhotodiodeInput {
            sun_body_unit: sun_at(45.0 * DEG, 0.3),
            illum_fraction: 0.5,
            albedo_irradiance_rel: 0.0,
        };
        let r = output_noiseless(&pd(), &input);
        assert!((r.direct_counts - 500.0 * (45.0 * DEG).cos()).abs() < COUNTS_TOL);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let noisy = output(&pd(), &input, &mut rng);
        assert!((noisy.output_counts - r.output_counts - noisy.noise_counts).abs() < COUNTS_TOL);
        assert!(noisy.noise_counts.abs() > 0.0);
    }
}

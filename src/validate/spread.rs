//! The expected spread (1 sigma) of each residual the checks judge, split into the part independent
//! from sample to sample (sensor noise) and the part common to the pass (attitude, calibration,
//! models): see [`crate::validate::error_model`].
//!
//! A sensor's residuals after a fit of that same sensor (the magnetometer's against the attitude
//! fitted to it, its magnitudes against the calibration fitted to them) do not contain the fit's own
//! error: least squares leaves residuals smaller than the noise, not larger. The attitude sigma enters
//! the residuals of the sensors that did not determine it.

/// The geomagnetic field model's omission error per axis, nT: the crustal field at 400 km (tens of
/// nT, up to about 100 over anomalies) and quiet-time external fields (magnetospheric and
/// ionospheric currents, 20 to 50 nT). Storm-time passes exceed it.
pub const FIELD_MODEL_SIGMA_NT: f64 = 50.0;

/// The albedo model's own error, a fraction of the albedo share it predicts (a uniform Lambertian
/// Earth against clouds, oceans and ice).
pub const ALBEDO_MODEL_REL: f64 = crate::sensors::albedo::MODEL_ERROR_REL;

/// The error of the IR limb height (the atmosphere the sensor sees as Earth), km.
pub const LIMB_HEIGHT_SIGMA_KM: f64 = 5.0;

/// A spread: the independent and the common part, in one unit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spread {
    /// Independent from sample to sample.
    pub independent: f64,
    /// Common to the pass.
    pub common: f64,
}

/// The per-axis attitude sigma, rad, of a fit's 1-sigma attitude uncertainty `sigma_deg` (the root
/// of the trace of the attitude covariance, three axes).
pub fn attitude_axis_sigma_rad(sigma_deg: f64) -> f64 {
    sigma_deg.to_radians() / 3f64.sqrt()
}

/// The angle between the calibrated and the predicted field direction, per axis, rad: the noise
/// over the field magnitude, and the field model's error over it.
pub fn mag_direction_rad(noise_nt: f64, b_norm_nt: f64) -> Spread {
    Spread {
        independent: noise_nt / b_norm_nt,
        common: FIELD_MODEL_SIGMA_NT / b_norm_nt,
    }
}

/// `|B_cal| - |B_model|`, nT: the noise, and the field model's error.
pub fn mag_magnitude_nt(noise_nt: f64) -> Spread {
    Spread {
        independent: noise_nt,
        common: FIELD_MODEL_SIGMA_NT,
    }
}

/// The parts of a photodiode prediction `dark + I0 (illum cos(theta) + g E)` a spread is built of.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhotodiodeTerms {
    /// Noise, counts.
    pub noise_counts: f64,
    /// Fitted I0 and its sigma, counts.
    pub i0_counts: f64,
    /// Sigma of the fitted I0, counts.
    pub i0_sigma_counts: f64,
    /// Sigma of the fitted dark level, counts.
    pub dark_sigma_counts: f64,
    /// Lit fraction of the Sun times the cosine of the incidence (0 outside the cone).
    pub direct: f64,
    /// Sine of the incidence (its sensitivity to a rotation), 0 outside the cone.
    pub sin_incidence: f64,
    /// The albedo share g E the fit predicts, in units of I0.
    pub albedo: f64,
    /// Per-axis attitude sigma, rad.
    pub attitude_rad: f64,
}

/// A photodiode output residual, counts.
pub fn photodiode_counts(t: &PhotodiodeTerms) -> Spread {
    let attitude = t.i0_counts * t.sin_incidence * t.attitude_rad;
    let calibration = t.i0_sigma_counts * (t.direct + t.albedo);
    let albedo = ALBEDO_MODEL_REL * t.i0_counts * t.albedo;
    Spread {
        independent: t.noise_counts,
        common: (attitude.powi(2)
            + calibration.powi(2)
            + t.dark_sigma_counts.powi(2)
            + albedo.powi(2))
        .sqrt(),
    }
}

/// The Sun incidence angle one cosine detector measures, rad, at the predicted incidence
/// `phi_rad`: `phi = acos((I - dark) / I0)` turns the noise into `sigma / (I0 sin phi)`, which
/// grows without bound at the boresight, where the angle is the root of the counts' departure
/// (`phi^2 ~ 2 dI / I0`); `sin^2 phi + 2 sigma / I0` under the root joins the two. The calibration's
/// I0 and dark sigmas and the attitude's per-axis sigma are the common part.
pub fn uv_angle_rad(
    noise_counts: f64,
    i0_counts: f64,
    i0_sigma_counts: f64,
    dark_sigma_counts: f64,
    phi_rad: f64,
    attitude_rad: f64,
) -> Spread {
    let sin = (phi_rad.sin().powi(2) + 2.0 * noise_counts / i0_counts).sqrt();
    let per_count = 1.0 / (i0_counts * sin);
    let i0_part = i0_sigma_counts * phi_rad.cos() * per_count;
    Spread {
        independent: noise_counts * per_count,
        common: (attitude_rad.powi(2) + i0_part.powi(2) + (dark_sigma_counts * per_count).powi(2))
            .sqrt(),
    }
}

/// An IR limb-crossing time residual, s: the sampling (a crossing falls anywhere within a period,
/// `period / sqrt(12)`, for the predicted and the detected time both), and the attitude and limb
/// height errors swept at the boresight's rate across the limb.
pub fn ir_timing_s(
    period_s: f64,
    limb_rate_rad_s: f64,
    attitude_rad: f64,
    limb_height_rad: f64,
) -> Spread {
    Spread {
        independent: ir_sampling_s(period_s),
        common: attitude_rad.hypot(limb_height_rad) / limb_rate_rad_s,
    }
}

/// The sampling part of one IR crossing time residual, s: a crossing falls anywhere within a
/// period, `period / sqrt(12)`, for the predicted and the detected time both.
fn ir_sampling_s(period_s: f64) -> f64 {
    period_s * (2.0f64 / 12.0).sqrt()
}

/// The IR crossing time offset (the mean of `entries` entry residuals and the mean of `exits` exit
/// residuals, averaged), s: the sampling averaged over the crossings, and the attitude error
/// swept across the limb (`attitude_s`, one value for the pass); a limb height error cancels.
pub fn ir_offset_s(period_s: f64, entries: usize, exits: usize, attitude_s: f64) -> Spread {
    let per_crossing = ir_sampling_s(period_s);
    Spread {
        independent: 0.5 * per_crossing * (1.0 / entries as f64 + 1.0 / exits as f64).sqrt(),
        common: attitude_s,
    }
}

/// The angle the limb moves for [`LIMB_HEIGHT_SIGMA_KM`], rad, from a distance `r_km` to the
/// centre of a horizon of radius `horizon_km`: `d rho = dh / (r cos rho)`, `sin rho = horizon / r`.
pub fn limb_height_rad(r_km: f64, horizon_km: f64) -> f64 {
    let cos_rho = (1.0 - (horizon_km / r_km).powi(2)).max(1e-6).sqrt();
    LIMB_HEIGHT_SIGMA_KM / (r_km * cos_rho)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_uv_angle_is_ill_conditioned_near_the_boresight() {
        // Issue 12: 5 counts of noise on I0 = 1000; 0 and 3 deg differ by 1.4 counts.
        let (noise, i0) = (5.0, 1000.0);
        let counts_apart = i0 * (1.0 - 3f64.to_radians().cos());
        assert!((counts_apart - 1.37).abs() < 0.01);
        let near = uv_angle_rad(noise, i0, 0.0, 0.0, 3f64.to_radians(), 0.0);
        let far = uv_angle_rad(noise, i0, 0.0, 0.0, 45f64.to_radians(), 0.0);
        // Near the boresight the sigma is several degrees, at 45 deg a fraction of one.
        assert!(
            near.independent.to_degrees() > 2.0,
            "{}",
            near.independent.to_degrees()
        );
        let linear = noise / (i0 * 45f64.to_radians().sin());
        assert!((far.independent / linear - 1.0).abs() < 0.01);
    }

    #[test]
    fn a_photodiode_spread_grows_with_the_attitude_sigma_by_its_sensitivity() {
        let mut t = PhotodiodeTerms {
            noise_counts: 5.0,
            i0_counts: 1000.0,
            i0_sigma_counts: 0.0,
            dark_sigma_counts: 0.0,
            direct: 0.5,
            sin_incidence: 0.866,
            albedo: 0.0,
            attitude_rad: 0.01,
        };
        assert!((photodiode_counts(&t).common - 8.66).abs() < 1e-9);
        t.albedo = 0.1;
        t.attitude_rad = 0.0;
        assert!((photodiode_counts(&t).common - 30.0).abs() < 1e-9);
    }

    #[test]
    fn the_limb_moves_less_than_the_height_error_over_the_distance() {
        let r = 6378.0 + 400.0;
        let rad = limb_height_rad(r, 6378.0 + 40.0);
        // 5 km seen from about 2300 km away at grazing incidence: a tenth of a degree or two.
        assert!(
            rad.to_degrees() > 0.1 && rad.to_degrees() < 0.3,
            "{}",
            rad.to_degrees()
        );
    }
}

//! The one calibration a pass hands on: `calibration` in `result.json` and in the history documents.
//!
//! A pass makes two magnetometer calibrations: the magnitude-only one (attitude independent, its
//! matrix symmetric: it cannot see a rotation of the axes) and the joint one the attitude fit refines
//! (bias and matrix against the attitude, 1-10 nT off where the magnitude-only one is 200 nT off on
//! stabilised passes). The joint one is used when the attitude fit converged, else the magnitude-only
//! one; the other stays in `result.json` as the cross-check (`magnetometer`, `attitude.calibration`).
//!
//! # Keys
//! `magnetometer`: `source` (`joint` or `magnitude only`), `bias_nt` and `bias_sigma_nt` (sensing
//! axes), `correction` and `correction_sigma` (rows of C in `B_mag = C (B_meas - bias)`),
//! `matrix` (rows of M = C^-1 in `B_meas = M B_mag + bias`); `photodiodes` (each `name`, `i0_counts`,
//! `i0_sigma_counts`, `dark_counts`, `dark_sigma_counts`, `albedo_gain`, `albedo_gain_sigma`);
//! `uv` (`i0_counts`, `i0_sigma_counts`, `dark_counts`, `dark_sigma_counts`) or `null`; `ir`
//! (`space_level_counts`, `earth_level_counts`, `noise_counts`) or `null`.

use nalgebra::Matrix3;
use serde::{Deserialize, Deserializer, Serialize};

/// Readers of the magnetometer's numbers a document writes as `null` (a figure that is not finite:
/// the inverse of a singular matrix), read back as NaN.
mod nullable {
    use super::{Deserialize, Deserializer};

    pub fn vector<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 3], D::Error> {
        Ok(<[Option<f64>; 3]>::deserialize(d)?.map(|x| x.unwrap_or(f64::NAN)))
    }

    pub fn matrix<'de, D: Deserializer<'de>>(d: D) -> Result<[[f64; 3]; 3], D::Error> {
        Ok(<[[Option<f64>; 3]; 3]>::deserialize(d)?.map(|r| r.map(|x| x.unwrap_or(f64::NAN))))
    }
}

use super::magnetometer::MagnetometerCalibration;
use super::optical::OpticalCalibration;
use crate::sensors::magnetometer::SensingAxes;

/// Which estimate the magnetometer calibration is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum CalibrationSource {
    /// Refined jointly with the attitude (the fit converged).
    #[serde(rename = "joint")]
    Joint,
    /// From the field magnitudes alone.
    #[serde(rename = "magnitude only")]
    MagnitudeOnly,
}

/// The magnetometer calibration to use.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FinalMagnetometer {
    /// Which estimate it is.
    pub source: CalibrationSource,
    /// Bias, nT, sensing axes.
    #[serde(deserialize_with = "nullable::vector")]
    pub bias_nt: [f64; 3],
    /// Its 1-sigma, nT.
    #[serde(deserialize_with = "nullable::vector")]
    pub bias_sigma_nt: [f64; 3],
    /// Rows of C in `B_mag = C (B_meas - bias)`.
    #[serde(deserialize_with = "nullable::matrix")]
    pub correction: [[f64; 3]; 3],
    /// Its 1-sigma, element by element.
    #[serde(deserialize_with = "nullable::matrix")]
    pub correction_sigma: [[f64; 3]; 3],
    /// Rows of M = C^-1 in `B_meas = M B_mag + bias`.
    #[serde(deserialize_with = "nullable::matrix")]
    pub matrix: [[f64; 3]; 3],
}

impl FinalMagnetometer {
    /// C as a matrix.
    pub fn correction(&self) -> Matrix3<f64> {
        crate::frames::matrix_of_rows(&self.correction)
    }

    /// The sensing axes of `C^-1` (scale factors and non-orthogonality), each with its 1-sigma
    /// propagated to first order from C's element sigmas, the elements taken as independent (their
    /// covariance is not kept); `None` for a singular C.
    pub fn sensing_axes(&self) -> Option<(SensingAxes, SensingAxes)> {
        let c = self.correction();
        let of = |c: &Matrix3<f64>| c.try_inverse().map(|m| SensingAxes::of(&m));
        let value = of(&c)?;
        let (mut scale_var, mut angle_var) = ([0.0; 3], [0.0; 3]);
        for (r, k) in (0..3).flat_map(|r| (0..3).map(move |k| (r, k))) {
            let sigma = self.correction_sigma[r][k];
            if !(sigma.is_finite() && sigma > 0.0) {
                continue;
            }
            let step = |sign: f64| {
                let mut d = c;
                d[(r, k)] += sign * sigma;
                of(&d)
            };
            let (Some(up), Some(down)) = (step(1.0), step(-1.0)) else {
                return None;
            };
            for i in 0..3 {
                scale_var[i] += (0.5 * (up.scale[i] - down.scale[i])).powi(2);
                angle_var[i] +=
                    (0.5 * (up.nonorthogonality_rad[i] - down.nonorthogonality_rad[i])).powi(2);
            }
        }
        let sigma = SensingAxes {
            scale: scale_var.map(f64::sqrt),
            nonorthogonality_rad: angle_var.map(f64::sqrt),
        };
        Some((value, sigma))
    }
}

/// A detector's fitted levels: the photodiodes' and the UV sensor's (None where not estimated:
/// JSON null).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DetectorLevels {
    /// Output for the full Sun at normal incidence, counts.
    pub i0_counts: Option<f64>,
    /// Its 1-sigma, counts.
    pub i0_sigma_counts: Option<f64>,
    /// Dark level, counts.
    pub dark_counts: Option<f64>,
    /// Its 1-sigma, counts.
    pub dark_sigma_counts: Option<f64>,
}

/// A photodiode's calibration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FinalPhotodiode {
    /// Its name.
    pub name: String,
    /// I0 and dark level (flattened: the keys sit beside `name`).
    #[serde(flatten)]
    pub levels: DetectorLevels,
    /// Gain on the albedo model's irradiance.
    pub albedo_gain: Option<f64>,
    /// Its 1-sigma.
    pub albedo_gain_sigma: Option<f64>,
}

/// The IR horizon sensor's levels.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FinalIr {
    /// Output looking at space, counts.
    pub space_level_counts: Option<f64>,
    /// Output looking at the Earth, counts.
    pub earth_level_counts: Option<f64>,
    /// Noise, counts.
    pub noise_counts: Option<f64>,
}

/// The calibration a pass hands on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FinalCalibration {
    /// The magnetometer.
    pub magnetometer: FinalMagnetometer,
    /// The photodiodes, in the spacecraft file's order.
    pub photodiodes: Vec<FinalPhotodiode>,
    /// The UV sensor.
    pub uv: Option<DetectorLevels>,
    /// The IR horizon sensor.
    pub ir: Option<FinalIr>,
}

impl FinalCalibration {
    /// The calibration of `magnetometer` (the pipeline picks the joint estimate when the attitude
    /// fit converged with one, else [`FinalMagnetometer::magnitude_only`]) with the optical
    /// calibrations as they are.
    pub fn new(magnetometer: FinalMagnetometer, optical: Option<&OpticalCalibration>) -> Self {
        let Some(o) = optical else {
            return Self {
                magnetometer,
                photodiodes: vec![],
                uv: None,
                ir: None,
            };
        };
        Self {
            magnetometer,
            photodiodes: o
                .photodiodes
                .iter()
                .map(|p| FinalPhotodiode {
                    name: p.name.clone(),
                    levels: DetectorLevels {
                        i0_counts: p.i0,
                        i0_sigma_counts: p.i0_sigma,
                        dark_counts: p.dark,
                        dark_sigma_counts: p.dark_sigma,
                    },
                    albedo_gain: p.albedo_gain,
                    albedo_gain_sigma: p.albedo_gain_sigma,
                })
                .collect(),
            uv: o.uv.as_ref().map(|u| DetectorLevels {
                i0_counts: u.i0,
                i0_sigma_counts: u.i0_sigma,
                dark_counts: u.dark,
                dark_sigma_counts: u.dark_sigma,
            }),
            ir: o.ir.as_ref().map(|i| FinalIr {
                space_level_counts: i.space_level,
                earth_level_counts: i.earth_level,
                noise_counts: i.noise_counts,
            }),
        }
    }
}

impl FinalMagnetometer {
    /// The magnitude-only calibration as C = S^-1, its sigma to first order (`dC = -C dS C`, elements'
    /// variances only).
    pub fn magnitude_only(m: &MagnetometerCalibration) -> FinalMagnetometer {
        let s = m.matrix();
        let c = s
            .try_inverse()
            .unwrap_or_else(|| Matrix3::from_element(f64::NAN));
        let var_s = m.matrix_sigma.map(|x| x.powi(2));
        // var(C_rk) = sum_ij C_ri^2 var(S_ij) C_jk^2
        let sigma = Matrix3::from_fn(|r, k| {
            let mut v = 0.0;
            for i in 0..3 {
                for j in 0..3 {
                    v += c[(r, i)].powi(2) * var_s[(i, j)] * c[(j, k)].powi(2);
                }
            }
            v.sqrt()
        });
        let rows = crate::frames::rows_of;
        FinalMagnetometer {
            source: CalibrationSource::MagnitudeOnly,
            bias_nt: m.bias_nt.into(),
            bias_sigma_nt: m.bias_sigma_nt.into(),
            correction: rows(&c),
            correction_sigma: rows(&sigma),
            matrix: rows(&m.matrix),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sensing_axes_and_their_sigma_follow_from_c() {
        let mut m = FinalMagnetometer {
            source: CalibrationSource::Joint,
            bias_nt: [0.0; 3],
            bias_sigma_nt: [0.0; 3],
            correction: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            correction_sigma: [[0.0; 3]; 3],
            matrix: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        };
        let (axes, sigma) = m.sensing_axes().unwrap();
        let near = |a: [f64; 3], b: f64| a.iter().all(|x| (x - b).abs() < 1e-15);
        assert!(near(axes.scale, 1.0) && near(axes.nonorthogonality_rad, 0.0));
        assert!(near(sigma.scale, 0.0) && near(sigma.nonorthogonality_rad, 0.0));
        // C = I with sigma 1e-4 on C_00: the x scale 1 / C_00 has sigma 1e-4; C_01 tilts the x
        // axis towards y by -C_01 rad (M = C^-1 to first order is I - dC).
        m.correction_sigma[0][0] = 1e-4;
        m.correction_sigma[0][1] = 2e-4;
        let (_, sigma) = m.sensing_axes().unwrap();
        assert!((sigma.scale[0] - 1e-4).abs() < 1e-10, "{:?}", sigma.scale);
        assert!(sigma.scale[1].abs() < 1e-10 && sigma.scale[2].abs() < 1e-10);
        assert!(
            (sigma.nonorthogonality_rad[0] - 2e-4).abs() < 1e-9,
            "{sigma:?}"
        );
        assert!(
            sigma.nonorthogonality_rad[1].abs() < 1e-9
                && sigma.nonorthogonality_rad[2].abs() < 1e-9
        );
        m.correction = [[0.0; 3]; 3];
        assert!(m.sensing_axes().is_none(), "a singular C");
    }

    #[test]
    fn a_calibration_with_figures_that_are_not_finite_reads_back() {
        let c = FinalCalibration {
            magnetometer: FinalMagnetometer {
                source: CalibrationSource::Joint,
                bias_nt: [1.0, f64::NAN, 3.0],
                bias_sigma_nt: [1.0; 3],
                correction: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, f64::NAN]],
                correction_sigma: [[0.0; 3]; 3],
                matrix: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            },
            photodiodes: vec![FinalPhotodiode {
                name: "pd1".into(),
                levels: DetectorLevels {
                    i0_counts: None,
                    i0_sigma_counts: None,
                    dark_counts: Some(20.0),
                    dark_sigma_counts: Some(0.1),
                },
                albedo_gain: None,
                albedo_gain_sigma: None,
            }],
            uv: None,
            ir: None,
        };
        let json = serde_json::to_string(&c).unwrap();
        let back: FinalCalibration = serde_json::from_str(&json).unwrap();
        assert!(
            back.photodiodes[0].levels.i0_counts.is_none() && back.magnetometer.bias_nt[1].is_nan()
        );
        assert_eq!(back.photodiodes[0].levels.dark_counts, Some(20.0));
        assert_eq!(back.magnetometer.source, CalibrationSource::Joint);
        let keys = serde_json::to_value(&c).unwrap()["photodiodes"][0]
            .as_object()
            .unwrap()
            .keys()
            .cloned()
            .collect::<Vec<_>>();
        assert_eq!(
            keys,
            [
                "albedo_gain",
                "albedo_gain_sigma",
                "dark_counts",
                "dark_sigma_counts",
                "i0_counts",
                "i0_sigma_counts",
                "name"
            ]
        );
    }
}

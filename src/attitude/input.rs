//! Inputs of the fit: plain data, so that any pipeline step can build them.

use nalgebra::{Matrix3, Vector3};

use super::sun_photodiodes::PhotodiodeSunEquation;
use super::{AttitudeError, Result};
use crate::dynamics::TabulatedEnvironment;
use crate::dynamics::{ENV_TABLE_STEP_S, dynamics_sample};
use crate::environment::{EnvironmentModel, EnvironmentSample, time_grid};
use crate::io::telemetry::Telemetry;
use crate::time::Epoch;

/// Initial magnetometer calibration: `B_meas = matrix B_mag + bias_nt + noise`, with
/// `B_mag = dcm_body_to_mag B_body` (as [`crate::sensors::magnetometer::MagnetometerErrors`]).
#[derive(Debug, Clone, PartialEq)]
pub struct MagCalibration {
    /// Orthogonal magnetometer axes to sensing axes (scale and non-orthogonality), dimensionless.
    pub matrix: Matrix3<f64>,
    /// Bias, nT, sensing axes.
    pub bias_nt: Vector3<f64>,
    /// Body to magnetometer axes (a rotation), from the spacecraft file.
    pub dcm_body_to_mag: Matrix3<f64>,
    /// White noise per axis, nT (1 sigma).
    pub noise_sigma_nt: f64,
}

impl MagCalibration {
    /// Identity matrix and zero bias: nothing known yet (the joint refinement estimates both).
    pub fn uncalibrated(dcm_body_to_mag: Matrix3<f64>, noise_sigma_nt: f64) -> Self {
        Self {
            matrix: Matrix3::identity(),
            bias_nt: Vector3::zeros(),
            dcm_body_to_mag,
            noise_sigma_nt,
        }
    }

    /// The correction `C = matrix^-1` applied to `B_meas - bias`; `None` when singular.
    pub fn correction(&self) -> Option<Matrix3<f64>> {
        self.matrix.try_inverse()
    }
}

/// A Sun direction measured in body axes, with its uncertainty.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SunObservation {
    /// Unit vector from the satellite to the Sun, body axes.
    pub sun_body_unit: Vector3<f64>,
    /// 1-sigma error per axis of the unit vector, rad.
    pub sigma_rad: f64,
}

/// Everything the fit reads.
#[derive(Debug, Clone)]
pub struct AttitudeInput {
    /// Telemetry times; t0 is the first.
    pub times: Vec<Epoch>,
    /// Raw magnetometer readings, nT, sensing axes (None: missing).
    pub mag_nt: Vec<[Option<f64>; 3]>,
    /// Model field at each time, orbital axes, nT.
    pub b_orb_nt: Vec<Vector3<f64>>,
    /// Sun direction at each time, orbital axes.
    pub sun_orb_unit: Vec<Vector3<f64>>,
    /// Environment table of the dynamics, t = 0 at `times[0]`.
    pub table: TabulatedEnvironment,
    /// Measured Sun directions (empty, or one entry per time), from a Sun sensor that gives one.
    pub sun_body: Vec<Option<SunObservation>>,
    /// The photodiodes' Sun equations and bounds (empty, or one list per time; see
    /// [`super::sun_photodiodes`]).
    pub sun_photodiodes: Vec<Vec<PhotodiodeSunEquation>>,
    /// Unit normal of each photodiode, body axes, by the equations' `photodiode` (empty without
    /// photodiode equations).
    pub sun_photodiode_normals_body: Vec<Vector3<f64>>,
    /// Prior 1-sigma of each photodiode's offset of its Sun projection, fitted with the
    /// photodiode equations (empty: no offsets fitted; see [`super::sun_photodiodes`]).
    pub sun_offset_sigmas: Vec<f64>,
    /// Prior 1-sigma of each orbital-axes component of the bias of the photodiodes' Sun, fitted
    /// with the photodiode equations (None: not fitted; see [`super::sun_photodiodes`]).
    pub sun_bias_sigma: Option<f64>,
}

/// The Sun observations of an [`AttitudeInput`], its four `sun_*` fields, swapped in and out as one
/// (a refinement with the Sun term on a long pass, without a copy of the rest of the input).
#[derive(Debug, Clone, Default)]
pub struct SunInputs {
    /// As [`AttitudeInput::sun_body`].
    pub sun_body: Vec<Option<SunObservation>>,
    /// As [`AttitudeInput::sun_photodiodes`].
    pub sun_photodiodes: Vec<Vec<PhotodiodeSunEquation>>,
    /// As [`AttitudeInput::sun_photodiode_normals_body`].
    pub sun_photodiode_normals_body: Vec<Vector3<f64>>,
    /// As [`AttitudeInput::sun_offset_sigmas`].
    pub sun_offset_sigmas: Vec<f64>,
    /// As [`AttitudeInput::sun_bias_sigma`].
    pub sun_bias_sigma: Option<f64>,
}

impl AttitudeInput {
    /// Puts `sun` in place of the input's Sun observations and gives back the ones it held.
    pub fn replace_sun(&mut self, sun: SunInputs) -> SunInputs {
        SunInputs {
            sun_body: std::mem::replace(&mut self.sun_body, sun.sun_body),
            sun_photodiodes: std::mem::replace(&mut self.sun_photodiodes, sun.sun_photodiodes),
            sun_photodiode_normals_body: std::mem::replace(
                &mut self.sun_photodiode_normals_body,
                sun.sun_photodiode_normals_body,
            ),
            sun_offset_sigmas: std::mem::replace(
                &mut self.sun_offset_sigmas,
                sun.sun_offset_sigmas,
            ),
            sun_bias_sigma: std::mem::replace(&mut self.sun_bias_sigma, sun.sun_bias_sigma),
        }
    }

    /// The environment at the telemetry times (and tabulated for the dynamics) from an orbit and
    /// field model, with the telemetry's magnetometer readings; no Sun observations.
    pub fn from_telemetry(model: &EnvironmentModel<'_>, telemetry: &Telemetry) -> Result<Self> {
        let samples = telemetry
            .times
            .iter()
            .map(|t| model.sample(t))
            .collect::<std::result::Result<Vec<_>, _>>()?;
        Self::from_samples(model, telemetry, &samples)
    }

    /// As [`Self::from_telemetry`], with the environment at the telemetry times already sampled
    /// (`samples[k]` at `telemetry.times[k]`); the model tabulates it for the dynamics.
    pub fn from_samples(
        model: &EnvironmentModel<'_>,
        telemetry: &Telemetry,
        samples: &[EnvironmentSample],
    ) -> Result<Self> {
        let n = telemetry.times.len();
        if n < 2 {
            return Err(AttitudeError::TooFewSamples {
                valid: n,
                needed: 2,
            });
        }
        if samples.len() != n {
            return Err(AttitudeError::LengthMismatch {
                what: "environment samples",
                expected: n,
                got: samples.len(),
            });
        }
        let t0 = telemetry.times[0];
        let b_orb_nt = samples.iter().map(|s| s.b_orb_nt).collect();
        let sun_orb_unit = samples
            .iter()
            .map(|s| s.dcm_teme_to_orb * s.sun_teme_unit)
            .collect();
        let span_s = telemetry.times[n - 1].seconds_since(&t0) + 2.0 * ENV_TABLE_STEP_S;
        let table_samples = time_grid(&t0, span_s, ENV_TABLE_STEP_S)?
            .iter()
            .map(|t| model.sample(t).map(|s| dynamics_sample(&s, None)))
            .collect::<std::result::Result<Vec<_>, _>>()?;
        let table = TabulatedEnvironment::new(0.0, ENV_TABLE_STEP_S, table_samples)?;
        Ok(Self {
            times: telemetry.times.clone(),
            mag_nt: telemetry.mag_nt.clone(),
            b_orb_nt,
            sun_orb_unit,
            table,
            sun_body: vec![],
            sun_photodiodes: vec![],
            sun_photodiode_normals_body: vec![],
            sun_offset_sigmas: vec![],
            sun_bias_sigma: None,
        })
    }

    /// Samples `first..end` as a pass of their own (t0 = `times[first]`; the environment table
    /// rebased, not re-sampled).
    pub fn window(&self, first: usize, end: usize) -> Result<Self> {
        let n = self.times.len();
        if !(first < end && end <= n && end - first >= 2) {
            return Err(AttitudeError::LengthMismatch {
                what: "window",
                expected: n,
                got: end,
            });
        }
        let origin_s = self.times[first].seconds_since(&self.times[0]);
        Ok(Self {
            times: self.times[first..end].to_vec(),
            mag_nt: self.mag_nt[first..end].to_vec(),
            b_orb_nt: self.b_orb_nt[first..end].to_vec(),
            sun_orb_unit: self.sun_orb_unit[first..end].to_vec(),
            table: self.table.rebased(origin_s),
            sun_body: if self.sun_body.is_empty() {
                vec![]
            } else {
                self.sun_body[first..end].to_vec()
            },
            sun_photodiodes: if self.sun_photodiodes.is_empty() {
                vec![]
            } else {
                self.sun_photodiodes[first..end].to_vec()
            },
            sun_photodiode_normals_body: self.sun_photodiode_normals_body.clone(),
            sun_offset_sigmas: self.sun_offset_sigmas.clone(),
            sun_bias_sigma: self.sun_bias_sigma,
        })
    }

    /// Arcs fitted separately, joined into one input of the whole pass for the merged fit's
    /// statistics and stitching. Its environment table is the first arc's and does not cover the
    /// others: a fit over the joined input fails its validation instead of propagating across the
    /// gaps.
    pub fn joined(parts: &[&AttitudeInput]) -> Result<Self> {
        let Some(first) = parts.first() else {
            return Err(AttitudeError::TooFewSamples {
                valid: 0,
                needed: 2,
            });
        };
        let mut out = (*first).clone();
        let with_sun = parts.iter().any(|p| !p.sun_body.is_empty());
        if with_sun && out.sun_body.is_empty() {
            out.sun_body = vec![None; out.times.len()];
        }
        let with_pd = parts.iter().any(|p| !p.sun_photodiodes.is_empty());
        if with_pd && out.sun_photodiodes.is_empty() {
            out.sun_photodiodes = vec![vec![]; out.times.len()];
        }
        if let Some(p) = parts
            .iter()
            .find(|p| !p.sun_photodiode_normals_body.is_empty())
        {
            out.sun_photodiode_normals_body = p.sun_photodiode_normals_body.clone();
        }
        for p in &parts[1..] {
            out.times.extend_from_slice(&p.times);
            out.mag_nt.extend_from_slice(&p.mag_nt);
            out.b_orb_nt.extend_from_slice(&p.b_orb_nt);
            out.sun_orb_unit.extend_from_slice(&p.sun_orb_unit);
            if with_sun {
                if p.sun_body.is_empty() {
                    out.sun_body
                        .extend(std::iter::repeat_n(None, p.times.len()));
                } else {
                    out.sun_body.extend_from_slice(&p.sun_body);
                }
            }
            if with_pd {
                if p.sun_photodiodes.is_empty() {
                    out.sun_photodiodes
                        .extend(std::iter::repeat_n(vec![], p.times.len()));
                } else {
                    out.sun_photodiodes.extend_from_slice(&p.sun_photodiodes);
                }
            }
        }
        Ok(out)
    }

    /// Seconds since t0 of each sample.
    pub fn offsets_s(&self) -> Vec<f64> {
        self.times
            .iter()
            .map(|t| t.seconds_since(&self.times[0]))
            .collect()
    }

    /// The unit normal of an equation's photodiode, body axes (the input is valid:
    /// [`Self::validate`] checks that every equation has one).
    pub fn sun_normal(&self, equation: &PhotodiodeSunEquation) -> &Vector3<f64> {
        &self.sun_photodiode_normals_body[equation.photodiode]
    }

    /// The photodiode Sun equations and bounds of sample k (none when there are none).
    pub fn photodiode_equations(&self, k: usize) -> &[PhotodiodeSunEquation] {
        self.sun_photodiodes.get(k).map_or(&[], Vec::as_slice)
    }

    /// Measured residual components of sample k: 3 per magnetometer reading and per Sun direction,
    /// 1 per lit photodiode equation (a bound is not a measurement).
    pub fn residual_components(&self, k: usize) -> usize {
        3 * (usize::from(self.reading(k).is_some())
            + usize::from(matches!(self.sun_body.get(k), Some(Some(_)))))
            + self
                .photodiode_equations(k)
                .iter()
                .filter(|e| e.is_lit())
                .count()
    }

    /// A reading with all three axes present.
    pub fn reading(&self, k: usize) -> Option<Vector3<f64>> {
        let [x, y, z] = self.mag_nt[k];
        Some(Vector3::new(x?, y?, z?))
    }

    /// Checks lengths and values.
    pub fn validate(&self) -> Result<()> {
        self.check_lengths()?;
        self.check_sun_weights()?;
        let n = self.times.len();
        let offsets = self.offsets_s();
        if let Some(index) = (1..n).find(|&k| offsets[k] <= offsets[k - 1]) {
            return Err(AttitudeError::BadInput {
                what: "times",
                index,
            });
        }
        if let Some(index) = (0..n).find(|&k| !self.table.covers(offsets[k])) {
            return Err(AttitudeError::BadInput {
                what: "environment table",
                index,
            });
        }
        let finite = |v: &Vector3<f64>| v.iter().all(|c| c.is_finite());
        if let Some(index) =
            (0..n).find(|&k| !(finite(&self.b_orb_nt[k]) && self.b_orb_nt[k].norm() > 0.0))
        {
            return Err(AttitudeError::BadInput {
                what: "b_orb_nt",
                index,
            });
        }
        let bad_sun = |o: &Option<SunObservation>| {
            o.is_some_and(|s| {
                !(finite(&s.sun_body_unit)
                    && s.sun_body_unit.norm() > 0.5
                    && s.sigma_rad.is_finite()
                    && s.sigma_rad > 0.0)
            })
        };
        if let Some(index) = self.sun_body.iter().position(bad_sun) {
            return Err(AttitudeError::BadInput {
                what: "sun_body",
                index,
            });
        }
        Ok(())
    }

    /// Every per-sample series has a sample per time (the Sun series may be empty instead).
    fn check_lengths(&self) -> Result<()> {
        let n = self.times.len();
        for (what, got) in [
            ("mag_nt", self.mag_nt.len()),
            ("b_orb_nt", self.b_orb_nt.len()),
            ("sun_orb_unit", self.sun_orb_unit.len()),
        ] {
            if got != n {
                return Err(AttitudeError::LengthMismatch {
                    what,
                    expected: n,
                    got,
                });
            }
        }
        if !self.sun_body.is_empty() && self.sun_body.len() != n {
            return Err(AttitudeError::LengthMismatch {
                what: "sun_body",
                expected: n,
                got: self.sun_body.len(),
            });
        }
        if !self.sun_photodiodes.is_empty() && self.sun_photodiodes.len() != n {
            return Err(AttitudeError::LengthMismatch {
                what: "sun_photodiodes",
                expected: n,
                got: self.sun_photodiodes.len(),
            });
        }
        Ok(())
    }

    /// The Sun term's weights are usable: the Sun bias sigma and the photodiode offset sigmas
    /// positive and finite, every photodiode equation valid.
    fn check_sun_weights(&self) -> Result<()> {
        if self
            .sun_bias_sigma
            .is_some_and(|s| !(s.is_finite() && s > 0.0))
        {
            return Err(AttitudeError::BadInput {
                what: "sun_bias_sigma",
                index: 0,
            });
        }
        if let Some(index) = self
            .sun_offset_sigmas
            .iter()
            .position(|s| !(s.is_finite() && *s > 0.0))
        {
            return Err(AttitudeError::BadInput {
                what: "sun_offset_sigmas",
                index,
            });
        }
        let unit =
            |n: &Vector3<f64>| n.iter().all(|c| c.is_finite()) && (n.norm() - 1.0).abs() < 1e-6;
        if let Some(index) = self
            .sun_photodiode_normals_body
            .iter()
            .position(|n| !unit(n))
        {
            return Err(AttitudeError::BadInput {
                what: "sun_photodiode_normals_body",
                index,
            });
        }
        let photodiodes = self.sun_photodiode_normals_body.len();
        if let Some(index) = self
            .sun_photodiodes
            .iter()
            .position(|eqs| !eqs.iter().all(|e| e.is_valid(photodiodes)))
        {
            return Err(AttitudeError::BadInput {
                what: "sun_photodiodes",
                index,
            });
        }
        Ok(())
    }
}

/// Gauss-Newton iterations of the magnitude-only bias estimate.
const MAGNITUDE_BIAS_ITERATIONS: usize = 30;

impl AttitudeInput {
    /// Paper eq. (4): the bias minimising sum (|B_o| - |C (B_meas - b)|)^2 with the calibration's
    /// matrix, from `cal.bias_nt` (a start for the joint refinement when no bias is known); `None`
    /// when it does not converge or the matrix is singular.
    pub fn magnitude_bias_nt(&self, cal: &MagCalibration) -> Option<Vector3<f64>> {
        let c = cal.correction()?;
        let mut b = cal.bias_nt;
        for _ in 0..MAGNITUDE_BIAS_ITERATIONS {
            let (mut jtj, mut jtr) = (Matrix3::zeros(), Vector3::zeros());
            for k in 0..self.times.len() {
                let Some(m) = self.reading(k) else { continue };
                let v = c * (m - b);
                let norm = v.norm().max(1e-9);
                let r = self.b_orb_nt[k].norm() - norm;
                let j = (c.transpose() * v) / norm; // d r / d b
                jtj += j * j.transpose();
                jtr += j * r;
            }
            let step = jtj.try_inverse()? * jtr;
            b -= step;
            if step.norm() < 1e-3 {
                return b.iter().all(|x| x.is_finite()).then_some(b);
            }
        }
        None
    }
}

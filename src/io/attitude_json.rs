//! The documents of `attitude.*` in `result.json` and `attitude.json` that are made from typed
//! results: the initial state [`XiDocument`], the joint calibration [`CalibrationDocument`] and a
//! window [`WindowDocument`]. Their keys are
//! contracts (docs/commands.md): UTC times in ISO 8601 with milliseconds, the paper's quaternion
//! components (vector part `q_vec` and scalar `q0 >= 0`), rates in deg/s, matrices as rows.

use serde::Serialize;

use crate::attitude::{CalibrationEstimate, FitStatus, WindowReport, WindowStart, Xi};
use crate::frames::{paper_components, rows_of as rows};

/// `attitude.xi`: the fitted initial state with 1-sigma uncertainties.
#[derive(Debug, Serialize)]
pub struct XiDocument {
    /// Epoch of xi (the first telemetry sample), ISO 8601 UTC.
    pub epoch: String,
    /// Vector part (q1, q2, q3) of the paper's quaternion of `q_orb_to_body` (q0 >= 0).
    pub q_vec: [f64; 3],
    /// Its 1-sigma.
    pub q_vec_sigma: [f64; 3],
    /// Scalar part q0.
    pub q0: f64,
    /// Body rate relative to the orbital frame, body axes, deg/s.
    pub w_rel_body_deg_s: [f64; 3],
    /// Its 1-sigma, deg/s.
    pub w_rel_body_sigma_deg_s: [f64; 3],
    /// Magnet dipole scale, when fitted.
    pub dipole_scale: Option<f64>,
    /// Its 1-sigma.
    pub dipole_scale_sigma: Option<f64>,
    /// Fitted J_xx and J_yy over the spacecraft file's, when fitted.
    pub inertia_scale: Option<[f64; 2]>,
    /// Their 1-sigma.
    pub inertia_scale_sigma: Option<[f64; 2]>,
    /// Telemetry time offset, s, when fitted.
    pub time_offset_s: Option<f64>,
    /// Its 1-sigma, s.
    pub time_offset_sigma_s: Option<f64>,
    /// Offsets of the photodiodes' Sun projections, when fitted.
    pub sun_photodiode_offsets: Option<Vec<f64>>,
    /// Their 1-sigma.
    pub sun_photodiode_offsets_sigma: Option<Vec<f64>>,
    /// The bias of the photodiodes' Sun, orbital axes, when fitted.
    pub sun_bias_orb: Option<[f64; 3]>,
    /// Its 1-sigma per axis.
    pub sun_bias_orb_sigma: Option<[f64; 3]>,
}

impl From<Xi> for XiDocument {
    fn from(x: Xi) -> Self {
        let l = paper_components(&x.q_orb_to_body);
        let deg = |v: nalgebra::Vector3<f64>| [v.x, v.y, v.z].map(f64::to_degrees);
        Self {
            epoch: x.epoch.to_iso8601_ms(),
            q_vec: [l[0], l[1], l[2]],
            q_vec_sigma: x.q_vec_sigma,
            q0: l[3],
            w_rel_body_deg_s: deg(x.w_rel_body_rad_s),
            w_rel_body_sigma_deg_s: deg(x.w_rel_body_sigma_rad_s),
            dipole_scale: x.dipole_scale,
            dipole_scale_sigma: x.dipole_scale_sigma,
            inertia_scale: x.inertia_scale,
            inertia_scale_sigma: x.inertia_scale_sigma,
            time_offset_s: x.time_offset_s,
            time_offset_sigma_s: x.time_offset_sigma_s,
            sun_photodiode_offsets: x.sun_photodiode_offsets,
            sun_photodiode_offsets_sigma: x.sun_photodiode_offsets_sigma,
            sun_bias_orb: x.sun_bias_orb.map(Into::into),
            sun_bias_orb_sigma: x.sun_bias_orb_sigma.map(Into::into),
        }
    }
}

/// An entry of `attitude.windows`.
#[derive(Debug, Serialize)]
pub struct WindowDocument {
    /// First sample time, ISO 8601 UTC.
    pub start: String,
    /// Last sample time.
    pub stop: String,
    /// First sample of the stitched history taken from this window.
    pub used_from: String,
    /// Last sample of the stitched history taken from this window.
    pub used_to: String,
    /// Outcome of the window's fit.
    pub status: FitStatus,
    /// Magnetometer samples of the window.
    pub samples: usize,
    /// Reduced chi-square.
    pub chi2_reduced: f64,
    /// Residual rms, deg.
    pub residual_rms_deg: f64,
    /// The jointly refined bias of this window, nT, sensing axes.
    pub bias_nt: Option<[f64; 3]>,
    /// How the window started.
    pub started_by: WindowStart,
    /// Why the window was used and how it started, in words.
    pub reason: String,
}

impl From<WindowReport> for WindowDocument {
    fn from(w: WindowReport) -> Self {
        Self {
            start: w.start.to_iso8601_ms(),
            stop: w.stop.to_iso8601_ms(),
            used_from: w.used_from.to_iso8601_ms(),
            used_to: w.used_to.to_iso8601_ms(),
            status: w.status,
            samples: w.samples,
            chi2_reduced: w.chi2_reduced,
            residual_rms_deg: w.residual_rms_deg,
            bias_nt: w.bias_nt.map(Into::into),
            started_by: w.started_by,
            reason: w.reason,
        }
    }
}

/// `attitude.calibration`: the jointly refined magnetometer calibration.
#[derive(Debug, Serialize)]
pub struct CalibrationDocument {
    /// Bias, nT, sensing axes.
    pub bias_nt: [f64; 3],
    /// Its 1-sigma, nT.
    pub bias_sigma_nt: [f64; 3],
    /// The correction C (rows) with B_mag = C (B_meas - bias).
    pub correction: [[f64; 3]; 3],
    /// Its 1-sigma, element by element (rows).
    pub correction_sigma: [[f64; 3]; 3],
    /// The matrix M = C^-1 (rows) of B_meas = M B_mag + bias.
    pub matrix: [[f64; 3]; 3],
}

impl From<CalibrationEstimate> for CalibrationDocument {
    fn from(c: CalibrationEstimate) -> Self {
        Self {
            bias_nt: c.bias_nt.into(),
            bias_sigma_nt: c.bias_sigma_nt.into(),
            correction: rows(&c.correction),
            correction_sigma: rows(&c.correction_sigma),
            matrix: rows(&c.matrix),
        }
    }
}

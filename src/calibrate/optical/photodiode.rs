//! Photodiode calibration: the paper's attitude-free normalisation and a constrained fit of I0, the
//! dark level and an albedo gain against the attitude.
//!
//! # Model
//! ```text
//! I_k = dark + I0 illum_k c_k + g I0 E_k + noise                      (paper eq. (5) plus albedo)
//! c_k = cos(phi_k) inside the cone, else 0;  E_k = albedo irradiance on the sensor / E_sun
//! ```
//! With A = g I0 the model is linear in x = (dark, I0, A), so the fit is a least squares with the
//! linear constraints dark >= 0, I0 >= [`PhotodiodeSettings::i0_min_counts`], A >= 0 and
//! A <= g_max I0, solved in clarabel ([`super::lsq`]). g = A / I0 and its sigma follow by the delta
//! method from the covariance of (I0, A). The same fit without the albedo column gives the residual
//! the albedo term is compared with.
//!
//! Samples whose predicted Sun is within [`PhotodiodeSettings::cone_edge_margin_rad`] of the cone
//! edge are left out of the fit (a small attitude error there flips the response between
//! I0 cos(60 deg) and 0).
//!
//! # Units
//! Counts; the albedo gain is dimensionless (1 when the Earth is as bright as the albedo model).
//!
//! # References
//! Paper eq. (5) and section 2.2: dI from eclipse, I0 the largest sunlit I - dI, S = (I - dI) / I0.

use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use super::geometry::PassGeometry;
use super::lsq::{self, Constraint, FitStatus};
use crate::sensors::cosine_in_cone;
use crate::sensors::photodiode::PhotodiodeResponse;
use crate::spacecraft::Photodiode;

/// Fewest fitted samples with the Sun in the cone for I0 and the albedo gain to be fitted; below it
/// only the dark level is (status `unobservable`).
pub const MIN_SUN_SAMPLES: usize = 10;
/// Refits after dropping outliers, at most.
pub const OUTLIER_MAX_PASSES: usize = 3;

/// Settings of the photodiode calibration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhotodiodeSettings {
    /// Upper bound of the albedo gain g. Default 3 (an Earth three times as bright as the model).
    pub albedo_gain_max: f64,
    /// Samples with the predicted Sun this close to the cone edge are not fitted, rad. Default 2 deg
    /// (four times a 0.5 deg attitude error).
    pub cone_edge_margin_rad: f64,
    /// Floor of I0 in the fit (the constraint I0 > 0), counts. Default 1.
    pub i0_min_counts: f64,
    /// Lit fraction at or below which a sample is in shadow for the paper's dark level. Default 0.
    pub shadow_illum_max: f64,
    /// Lit fraction at or above which a sample is in full Sun for the paper's I0. Default 0.999.
    pub sunlit_illum_min: f64,
    /// Residuals beyond this many robust sigmas are outliers, dropped before a refit; `None` keeps
    /// every sample. Default 6 (a 0.5 deg attitude error near the cone edge stays under 4 sigmas).
    pub outlier_sigma: Option<f64>,
}

impl Default for PhotodiodeSettings {
    fn default() -> Self {
        Self {
            albedo_gain_max: 3.0,
            cone_edge_margin_rad: 2f64.to_radians(),
            i0_min_counts: 1.0,
            shadow_illum_max: 0.0,
            sunlit_illum_min: 0.999,
            outlier_sigma: Some(6.0),
        }
    }
}

impl PhotodiodeSettings {
    /// Checks the ranges: positive gain bound and I0 floor, margin in [0, pi/2), lit fractions in
    /// [0, 1], outlier threshold at least 3.
    pub fn validate(&self) -> super::Result<()> {
        use super::{check_setting as check, is_margin, is_positive};
        let unit = |v: f64| (0.0..=1.0).contains(&v);
        check(
            "photodiode.albedo_gain_max",
            self.albedo_gain_max,
            is_positive(self.albedo_gain_max),
            "a positive number",
        )?;
        check(
            "photodiode.cone_edge_margin_rad",
            self.cone_edge_margin_rad,
            is_margin(self.cone_edge_margin_rad),
            "[0, pi/2)",
        )?;
        check(
            "photodiode.i0_min_counts",
            self.i0_min_counts,
            is_positive(self.i0_min_counts),
            "a positive number",
        )?;
        check(
            "photodiode.shadow_illum_max",
            self.shadow_illum_max,
            unit(self.shadow_illum_max),
            "[0, 1]",
        )?;
        check(
            "photodiode.sunlit_illum_min",
            self.sunlit_illum_min,
            unit(self.sunlit_illum_min),
            "[0, 1]",
        )?;
        let k = self.outlier_sigma.unwrap_or(3.0);
        check(
            "photodiode.outlier_sigma",
            k,
            k >= 3.0 && k.is_finite(),
            "at least 3, or none",
        )
    }
}

/// The calibration of one photodiode (JSON `photodiodes[k]`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PhotodiodeCalibration {
    /// Photodiode name (telemetry column).
    pub name: String,
    /// How the fit ended.
    pub status: FitStatus,
    /// Output for the Sun on the normal, counts (None when the Sun was (almost) never in the cone,
    /// or the fit unobservable; JSON null).
    pub i0: Option<f64>,
    /// 1-sigma of `i0`, counts.
    pub i0_sigma: Option<f64>,
    /// Dark level, counts (None when unobservable: no samples).
    pub dark: Option<f64>,
    /// 1-sigma of `dark`, counts.
    pub dark_sigma: Option<f64>,
    /// Albedo gain relative to the albedo model (None with `i0`).
    pub albedo_gain: Option<f64>,
    /// 1-sigma of `albedo_gain`.
    pub albedo_gain_sigma: Option<f64>,
    /// Constraints active at the solution (their sigmas are those of the unconstrained problem).
    pub active_constraints: Vec<&'static str>,
    /// Residual RMS of the fit with the albedo term, counts.
    pub residual_rms_counts: Option<f64>,
    /// Residual RMS of the fit without the albedo term, counts.
    pub residual_rms_no_albedo_counts: Option<f64>,
    /// 1 - residual_rms_counts / residual_rms_no_albedo_counts: how much the albedo term removes.
    pub albedo_rms_reduction: Option<f64>,
    /// I0 of the fit without the albedo term, counts.
    pub i0_no_albedo: Option<f64>,
    /// Dark level of the fit without the albedo term, counts.
    pub dark_no_albedo: Option<f64>,
    /// Samples in the fit.
    pub samples_used: usize,
    /// Samples dropped as outliers.
    pub samples_rejected: usize,
    /// The paper's I0: the largest sunlit I - dark, counts (null without sunlit samples).
    pub paper_i0: Option<f64>,
    /// The paper's dark level: median output in the Earth's shadow, counts (null without shadow).
    pub paper_dark: Option<f64>,
}

impl PhotodiodeCalibration {
    /// The response of eq. (5) this calibration found (with the albedo term); None when it has
    /// no I0.
    pub fn response(&self) -> Option<PhotodiodeResponse> {
        Some(PhotodiodeResponse {
            dark_counts: self.dark?,
            i0_counts: self.i0?,
            albedo_gain: self.albedo_gain?,
        })
    }

    /// The response of the fit without the albedo term.
    pub fn response_no_albedo(&self) -> Option<PhotodiodeResponse> {
        Some(PhotodiodeResponse {
            dark_counts: self.dark_no_albedo?,
            i0_counts: self.i0_no_albedo?,
            albedo_gain: 0.0,
        })
    }
}

/// 1 - rms(with) / rms(without): the share of the residual the albedo term removes (None when
/// either fit has no residual).
fn rms_reduction(with: &lsq::LsqSolution, without: &lsq::LsqSolution) -> Option<f64> {
    with.residual_rms
        .zip(without.residual_rms)
        .map(|(w, wo)| 1.0 - w / wo)
        .filter(|r| r.is_finite())
}

/// The paper's attitude-free normalisation: (I0, dark).
pub fn paper_baseline(
    values: &[Option<f64>],
    illum: &[f64],
    settings: &PhotodiodeSettings,
) -> (Option<f64>, Option<f64>) {
    let mut shadow: Vec<f64> = values
        .iter()
        .zip(illum)
        .filter(|(_, il)| **il <= settings.shadow_illum_max)
        .filter_map(|(v, _)| v.filter(|v| v.is_finite()))
        .collect();
    let dark = median(&mut shadow);
    let i0 = dark.and_then(|d| {
        values
            .iter()
            .zip(illum)
            .filter(|(_, il)| **il >= settings.sunlit_illum_min)
            .filter_map(|(v, _)| v.filter(|v| v.is_finite()))
            .map(|v| v - d)
            .reduce(f64::max)
    });
    (i0, dark)
}

/// Median of finite values (sorts in place); `None` when empty.
pub(crate) fn median(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

/// The regressors of one photodiode: rows (direct `illum c`, albedo `E`) and outputs, for the
/// samples the fit uses.
struct Regressors {
    direct: Vec<f64>,
    albedo: Vec<f64>,
    output: Vec<f64>,
}

fn regressors(
    p: usize,
    pd: &Photodiode,
    values: &[Option<f64>],
    geometry: &PassGeometry,
    settings: &PhotodiodeSettings,
) -> Regressors {
    let normal = pd.normal_body.normalize();
    let cos_edge_lo = (pd.half_angle_rad + settings.cone_edge_margin_rad).cos();
    let cos_edge_hi = (pd.half_angle_rad - settings.cone_edge_margin_rad).cos();
    let mut r = Regressors {
        direct: vec![],
        albedo: vec![],
        output: vec![],
    };
    for (k, value) in values.iter().enumerate().take(geometry.len()) {
        let Some(v) = value.filter(|v| v.is_finite()) else {
            continue;
        };
        let sun = &geometry.sun_body_unit[k];
        let illum = crate::sensors::unit_fraction(geometry.illum[k]);
        let cos_phi = normal.dot(sun);
        if illum > 0.0 && cos_phi > cos_edge_lo && cos_phi < cos_edge_hi {
            continue;
        }
        r.direct
            .push(illum * cosine_in_cone(&normal, sun, pd.half_angle_rad));
        r.albedo.push(geometry.albedo_rel[k][p]);
        r.output.push(v);
    }
    r
}

/// Calibrates photodiode `p` (index into the spacecraft's list and the albedo table) from its
/// outputs `values`, one per sample of `geometry`.
pub fn calibrate(
    p: usize,
    pd: &Photodiode,
    values: &[Option<f64>],
    geometry: &PassGeometry,
    settings: &PhotodiodeSettings,
) -> PhotodiodeCalibration {
    let r = regressors(p, pd, values, geometry, settings);
    let (paper_i0, paper_dark) = paper_baseline(values, &geometry.illum, settings);
    let sunlit = r.direct.iter().filter(|d| **d > 0.0).count();
    if sunlit < MIN_SUN_SAMPLES {
        return dark_only(pd, &r, settings, paper_i0, paper_dark);
    }
    let (with, r, rejected) = fit_rejecting_outliers(r, settings);
    let n = r.output.len();
    let y = DVector::from_column_slice(&r.output);
    let bare = DMatrix::from_fn(n, 2, |i, j| if j == 0 { 1.0 } else { r.direct[i] });
    let without = lsq::solve(&bare, &y, &constraints(settings, false));
    let (dark, i0, a) = (with.value(0), with.value(1), with.value(2));
    let gain = i0.zip(a).map(|(i0, a)| a / i0).filter(|g| g.is_finite());
    let gain_sigma = match (&with.covariance, gain, i0) {
        // g = A / I0: var g = (var A - 2 g cov(A, I0) + g^2 var I0) / I0^2.
        (Some(c), Some(gain), Some(i0)) => Some(
            ((c[(2, 2)] - 2.0 * gain * c[(1, 2)] + gain * gain * c[(1, 1)]).max(0.0)).sqrt() / i0,
        )
        .filter(|s| s.is_finite()),
        _ => None,
    };
    PhotodiodeCalibration {
        name: pd.name.clone(),
        status: with.status,
        i0,
        i0_sigma: with.sigma(1),
        dark,
        dark_sigma: with.sigma(0),
        albedo_gain: gain,
        albedo_gain_sigma: gain_sigma,
        active_constraints: with.active.clone(),
        residual_rms_counts: with.residual_rms,
        residual_rms_no_albedo_counts: without.residual_rms,
        albedo_rms_reduction: rms_reduction(&with, &without),
        i0_no_albedo: without.value(1),
        dark_no_albedo: without.value(0),
        samples_used: n,
        samples_rejected: rejected,
        paper_i0,
        paper_dark,
    }
}

/// The fit with the albedo column; samples whose residual exceeds
/// [`PhotodiodeSettings::outlier_sigma`] robust sigmas (1.4826 x the median absolute residual) are
/// dropped and the fit repeated, up to [`OUTLIER_MAX_PASSES`] times. The regressors are the cached
/// ones: no geometry or albedo is recomputed. Returns the fit, the kept samples, how many were dropped.
fn fit_rejecting_outliers(
    mut r: Regressors,
    settings: &PhotodiodeSettings,
) -> (lsq::LsqSolution, Regressors, usize) {
    let mut rejected = 0;
    let mut pass = 0;
    loop {
        pass += 1;
        let n = r.output.len();
        let y = DVector::from_column_slice(&r.output);
        let x = DMatrix::from_fn(n, 3, |i, j| match j {
            0 => 1.0,
            1 => r.direct[i],
            _ => r.albedo[i],
        });
        let fit = lsq::solve(&x, &y, &constraints(settings, true));
        let Some(k_sigma) = settings
            .outlier_sigma
            .filter(|_| pass <= OUTLIER_MAX_PASSES)
        else {
            return (fit, r, rejected);
        };
        let Some(residual) = fit.x.as_ref().map(|p| x * p - y) else {
            return (fit, r, rejected);
        };
        let mut abs: Vec<f64> = residual.iter().map(|e| e.abs()).collect();
        let limit = k_sigma * 1.4826 * median(&mut abs).unwrap_or(f64::INFINITY);
        let keep: Vec<bool> = residual.iter().map(|e| e.abs() <= limit).collect();
        let dropped = keep.iter().filter(|k| !**k).count();
        if dropped == 0 || !fit.status.is_usable() {
            return (fit, r, rejected);
        }
        rejected += dropped;
        let pick = |v: &[f64]| {
            v.iter()
                .zip(&keep)
                .filter(|(_, k)| **k)
                .map(|(x, _)| *x)
                .collect()
        };
        r = Regressors {
            direct: pick(&r.direct),
            albedo: pick(&r.albedo),
            output: pick(&r.output),
        };
    }
}

/// When the Sun is (almost) never in the cone, I0 and the albedo gain are unobservable: the dark
/// level alone is fitted, with the albedo share as a free non-negative term in counts.
fn dark_only(
    pd: &Photodiode,
    r: &Regressors,
    settings: &PhotodiodeSettings,
    paper_i0: Option<f64>,
    paper_dark: Option<f64>,
) -> PhotodiodeCalibration {
    let n = r.output.len();
    let y = DVector::from_column_slice(&r.output);
    let x = DMatrix::from_fn(n, 2, |i, j| if j == 0 { 1.0 } else { r.albedo[i] });
    let mut c = constraints(settings, false);
    c[1].name = "albedo_counts >= 0";
    c[1].bound = 0.0;
    let without = lsq::solve(&DMatrix::from_element(n, 1, 1.0), &y, &c[..1]);
    let with = if r.albedo.iter().any(|e| *e > 0.0) {
        lsq::solve(&x, &y, &c)
    } else {
        without.clone()
    };
    PhotodiodeCalibration {
        name: pd.name.clone(),
        status: FitStatus::Unobservable,
        i0: None,
        i0_sigma: None,
        dark: with.value(0),
        dark_sigma: with.sigma(0),
        albedo_gain: None,
        albedo_gain_sigma: None,
        active_constraints: with.active.clone(),
        residual_rms_counts: with.residual_rms,
        residual_rms_no_albedo_counts: without.residual_rms,
        albedo_rms_reduction: rms_reduction(&with, &without),
        i0_no_albedo: None,
        dark_no_albedo: without.value(0),
        samples_used: n,
        samples_rejected: 0,
        paper_i0,
        paper_dark,
    }
}

/// dark >= 0, I0 >= floor and, with the albedo column, 0 <= A <= g_max I0; x = (dark, I0[, A]).
fn constraints(settings: &PhotodiodeSettings, albedo: bool) -> Vec<Constraint> {
    let mut c = vec![
        Constraint {
            coeffs: vec![-1.0, 0.0, 0.0],
            bound: 0.0,
            name: "dark >= 0",
        },
        Constraint {
            coeffs: vec![0.0, -1.0, 0.0],
            bound: -settings.i0_min_counts,
            name: "i0 >= i0_min_counts",
        },
    ];
    if albedo {
        c.push(Constraint {
            coeffs: vec![0.0, 0.0, -1.0],
            bound: 0.0,
            name: "albedo_gain >= 0",
        });
        c.push(Constraint {
            coeffs: vec![0.0, -settings.albedo_gain_max, 1.0],
            bound: 0.0,
            name: "albedo_gain <= albedo_gain_max",
        });
    } else {
        for row in &mut c {
            row.coeffs.truncate(2);
        }
    }
    c
}

//! The result of a fit, serialised under `attitude.*` in the JSON result.

use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use serde::Serialize;

use crate::time::Epoch;

/// How the fit ended (an outcome, not an error).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FitStatus {
    /// Converged, residuals within the noise.
    Converged,
    /// The solver stopped without meeting its tests, or the residuals exceed the noise.
    NotConverged,
    /// Two distinct minima of (nearly) equal cost.
    Ambiguous,
    /// The normal matrix is (nearly) singular: some unknown is not determined by the data.
    Unobservable,
}

impl FitStatus {
    /// The snake_case name written in the JSON (`converged`, `not_converged`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Self::Converged => "converged",
            Self::NotConverged => "not_converged",
            Self::Ambiguous => "ambiguous",
            Self::Unobservable => "unobservable",
        }
    }

    /// The status in words, for the console and the report (`not converged`, ...).
    pub fn words(self) -> &'static str {
        match self {
            Self::NotConverged => "not converged",
            other => other.name(),
        }
    }
}

/// The fitted initial state with 1-sigma uncertainties (written as `attitude.xi` by
/// [`crate::io::attitude_json::XiDocument`]).
#[derive(Debug, Clone, Serialize)]
#[serde(into = "crate::io::attitude_json::XiDocument")]
pub struct Xi {
    /// Epoch of xi (the first telemetry sample).
    pub epoch: Epoch,
    /// Attitude at the epoch, orbital to body ([`crate::frames`] conventions).
    pub q_orb_to_body: UnitQuaternion<f64>,
    /// 1-sigma of the vector part (q1, q2, q3) of the paper's quaternion of `q_orb_to_body`
    /// (q0 >= 0).
    pub q_vec_sigma: [f64; 3],
    /// Body rate relative to the orbital frame, body axes, rad/s.
    pub w_rel_body_rad_s: Vector3<f64>,
    /// Its 1-sigma per axis, rad/s.
    pub w_rel_body_sigma_rad_s: Vector3<f64>,
    /// Magnet dipole scale (1 = the spacecraft file), when fitted.
    pub dipole_scale: Option<f64>,
    /// Its 1-sigma.
    pub dipole_scale_sigma: Option<f64>,
    /// Fitted J_xx and J_yy over the spacecraft file's (J_zz held), when fitted.
    pub inertia_scale: Option<[f64; 2]>,
    /// Their 1-sigma.
    pub inertia_scale_sigma: Option<[f64; 2]>,
    /// Telemetry time offset (true time of a sample minus its stamp), s, when fitted.
    pub time_offset_s: Option<f64>,
    /// Its 1-sigma, s.
    pub time_offset_sigma_s: Option<f64>,
    /// Offsets of the photodiodes' Sun projections (fractions of I0 illum), one per photodiode,
    /// when fitted (see [`super::sun_photodiodes`]).
    pub sun_photodiode_offsets: Option<Vec<f64>>,
    /// Their 1-sigma.
    pub sun_photodiode_offsets_sigma: Option<Vec<f64>>,
    /// The bias of the photodiodes' Sun, orbital axes (fractions of the unit vector), when fitted.
    pub sun_bias_orb: Option<Vector3<f64>>,
    /// Its 1-sigma per axis.
    pub sun_bias_orb_sigma: Option<Vector3<f64>>,
}

/// The jointly refined magnetometer calibration (written as `attitude.calibration` by
/// [`crate::io::attitude_json::CalibrationDocument`], matrices by rows).
#[derive(Debug, Clone, Serialize)]
#[serde(into = "crate::io::attitude_json::CalibrationDocument")]
pub struct CalibrationEstimate {
    /// Bias, nT, sensing axes.
    pub bias_nt: Vector3<f64>,
    /// Its 1-sigma, nT.
    pub bias_sigma_nt: Vector3<f64>,
    /// The correction C with B_mag = C (B_meas - bias).
    pub correction: Matrix3<f64>,
    /// Its 1-sigma, element by element (from the covariance of the refinement L of
    /// C = (I + L) C0; correlations left out).
    pub correction_sigma: Matrix3<f64>,
    /// The matrix M = C^-1 of B_meas = M B_mag + bias.
    pub matrix: Matrix3<f64>,
}

/// Fit statistics.
#[derive(Debug, Clone, Serialize)]
pub struct FitStatistics {
    /// Magnetometer samples used.
    pub samples: usize,
    /// Sun directions used (3 components each).
    pub sun_samples: usize,
    /// Lit photodiodes' Sun equations used (1 component each).
    pub sun_photodiode_equations: usize,
    /// Unlit photodiodes' bounds violated at the estimate.
    pub sun_photodiode_bounds_violated: usize,
    /// Samples down-weighted by the robust loss.
    pub downweighted: usize,
    /// Reduced chi-square (cost per degree of freedom, after the loss).
    pub chi2_reduced: f64,
    /// Angle between measured and predicted field: rms, median, 99th percentile, max, deg.
    pub residual_rms_deg: f64,
    /// Median, deg.
    pub residual_q50_deg: f64,
    /// 99th percentile, deg.
    pub residual_q99_deg: f64,
    /// Largest, deg.
    pub residual_max_deg: f64,
    /// Sun residual rms, deg, over the Sun directions' angles and the lit photodiodes'
    /// incidence-angle residuals (None without Sun data).
    pub sun_residual_rms_deg: Option<f64>,
    /// RMS of the photodiode Sun residuals in their sigmas (the lit equations, with the violated
    /// bounds in the sum), about 1 when the error model of the projections is honest (None without
    /// photodiode equations).
    pub sun_photodiode_residual_rms_sigma: Option<f64>,
    /// Solver iterations on the final arc.
    pub iterations: u64,
    /// Condition number of the normal matrix.
    pub condition: f64,
    /// 1-sigma attitude uncertainty over the pass (rms of the three axes combined): mean, max, deg.
    pub attitude_sigma_mean_deg: f64,
    /// Max, deg.
    pub attitude_sigma_max_deg: f64,
    /// Factor the attitude sigmas were multiplied by (1 for one arc): for windows, the rms of the
    /// neighbouring windows' attitude disagreement over their overlaps over the rms of their
    /// combined sigmas, when above 1 (the fit's model error, which the linearised covariance does
    /// not see, shows there).
    pub sigma_inflation: f64,
    /// Magnetometer samples the pass's k-sigma rejection left out of this fit after an earlier fit
    /// (0 when none; the samples the screening left out before any fit are not counted here). The
    /// statistics and the status are those of the samples kept.
    pub rejected: usize,
}

/// The global search.
#[derive(Debug, Clone, Serialize)]
pub struct SearchReport {
    /// Candidates screened.
    pub candidates: usize,
    /// Candidates refined.
    pub refined: usize,
    /// Refined starts that reached the best minimum on the search arc.
    pub same_minimum: usize,
    /// Distinct minima found among the refined starts.
    pub distinct_minima: usize,
    /// Cost of the runner-up distinct minimum over the best, after both were carried to the whole
    /// pass (None when only one minimum reached it).
    pub second_cost_ratio: Option<f64>,
    /// Length of the search arc, s.
    pub arc_s: f64,
    /// Rate bound suggested by the data, deg/s.
    pub rate_bound_deg_s: f64,
    /// Arcs of the continuation to the whole pass, s.
    pub continuation_arcs_s: Vec<f64>,
    /// Distinct minima carried over each of those arcs (the last: minima on the whole pass).
    pub carried_minima: Vec<usize>,
    /// Reduced chi-square of the best minimum on each of those arcs.
    pub continuation_chi2: Vec<f64>,
    /// True when the whole pass misfit grossly right after the arc before it fitted within the
    /// noise (a motion one initial state cannot carry over the pass, not a wrong minimum): the
    /// back-off was skipped and the pass goes to windows.
    pub long_pass: bool,
    /// True when no minimum carried to the whole pass fitted within the noise with a plausible
    /// calibration, and the continuation was run again from every distinct minimum of the search
    /// arc and their half-turn mirrors, over arcs growing more slowly (the arcs above are those).
    pub retried: bool,
    /// True when the fit started from a known state (a previous fit's, or the state a window
    /// inherits from the one before it) without a search: candidates, refined, same_minimum and
    /// distinct_minima are then 0.
    pub known_start: bool,
}

impl SearchReport {
    /// The report of a fit that has not searched yet: every count 0, every list empty.
    pub fn none(rate_bound_deg_s: f64) -> Self {
        Self {
            candidates: 0,
            refined: 0,
            same_minimum: 0,
            distinct_minima: 0,
            second_cost_ratio: None,
            arc_s: 0.0,
            rate_bound_deg_s,
            continuation_arcs_s: vec![],
            carried_minima: vec![],
            continuation_chi2: vec![],
            long_pass: false,
            retried: false,
            known_start: false,
        }
    }
}

/// How a window of a windowed fit (or an arc of a pass cut at its gaps) started, in `result.json`
/// as `started_by` (snake case), beside the words of `reason`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum WindowStart {
    /// Found by the global search (no start given, or after a gap it does not overlap).
    GlobalSearch,
    /// From the known initial state the fit was given (window 1 of a refinement).
    KnownState,
    /// From the motion of the window before it at the window's first sample.
    PreviousWindow,
    /// A refinement's window from the window's own minimum in the fit refined (its rods from
    /// the motion of the window before it).
    PreviousMinimum,
    /// A separate arc of a pass cut at its gaps, fitted on its own.
    SeparateArc,
}

/// How a pass that one arc did not fit was cut.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WindowingKind {
    /// Overlapping windows, each started from the motion of the one before.
    Windows,
    /// Arcs cut at the data gaps of the pass, each fitted on its own (and windowed when longer
    /// than a window), after one arc through the gaps did not fit.
    ArcsAtGaps,
    /// Arcs separated by data gaps too long to carry a motion over, each fitted on its own.
    SeparateArcs,
}

/// Why a pass was not fitted as one arc: how it was cut, with the words that start each window's
/// or arc's `reason`.
#[derive(Debug, Clone, PartialEq)]
pub struct Windowing {
    /// How the pass was cut.
    pub kind: WindowingKind,
    /// Why, in words (for example "one arc over the whole pass (5400 s) does not fit within the
    /// noise (reduced chi2 47.00 >= 2.00)").
    pub because: String,
}

/// One window of a windowed fit (written as an entry of `attitude.windows` by
/// [`crate::io::attitude_json::WindowDocument`]).
#[derive(Debug, Clone, Serialize)]
#[serde(into = "crate::io::attitude_json::WindowDocument")]
pub struct WindowReport {
    /// First sample time.
    pub start: Epoch,
    /// Last sample time.
    pub stop: Epoch,
    /// First sample of the stitched history taken from this window (the middle of the overlap
    /// with the previous window).
    pub used_from: Epoch,
    /// Last sample of the stitched history taken from this window.
    pub used_to: Epoch,
    /// Outcome of the window's fit.
    pub status: FitStatus,
    /// Magnetometer samples of the window.
    pub samples: usize,
    /// Reduced chi-square.
    pub chi2_reduced: f64,
    /// Residual rms, deg.
    pub residual_rms_deg: f64,
    /// The jointly refined bias of this window, nT, sensing axes (None without joint calibration).
    pub bias_nt: Option<Vector3<f64>>,
    /// How the window started.
    pub started_by: WindowStart,
    /// Why the window was used and how it started, in words.
    pub reason: String,
}

/// One reconstructed sample (written as a row of `attitude.csv` by [`super::output`]).
#[derive(Debug, Clone)]
pub struct AttitudeSample {
    /// Time.
    pub time: Epoch,
    /// Attitude, orbital to body ([`crate::frames`] conventions: `b_body = q_orb_to_body * b_orb`).
    pub q_orb_to_body: UnitQuaternion<f64>,
    /// Body rate relative to the orbital frame, body axes, rad/s.
    pub w_rel_body_rad_s: Vector3<f64>,
    /// 1-sigma attitude uncertainty, deg.
    pub sigma_deg: f64,
}

/// The paper's per-pass numbers.
#[derive(Debug, Clone, Serialize)]
pub struct MotionAnalysis {
    /// Largest angle between body Z and the local field, deg.
    pub z_field_angle_max_deg: f64,
    /// Mean angle, deg.
    pub z_field_angle_mean_deg: f64,
    /// Mean spin about body Z (relative rate), deg/s.
    pub spin_z_mean_deg_s: f64,
    /// Mean |w| (relative rate), deg/s.
    pub rate_mean_deg_s: f64,
    /// Largest |w|, deg/s.
    pub rate_max_deg_s: f64,
    /// Mean |w| over the pass (relative rate), deg/s: the number `calval damping` reads (equal to
    /// `rate_mean_deg_s`).
    pub rate_norm_mean_deg_s: f64,
    /// 1-sigma of `rate_norm_mean_deg_s` propagated from the fit's covariance of xi, deg/s (None for
    /// a history without a fit, e.g. the truth).
    pub rate_norm_sigma_deg_s: Option<f64>,
    /// Dominant period of the Z-field angle, s (None when the pass is too short).
    pub oscillation_period_s: Option<f64>,
    /// Principal moments, ascending, kg m^2.
    pub principal_moments_kg_m2: [f64; 3],
    /// Dominant rotation axis (principal direction of w w^T) in principal axes, unit.
    pub rotation_axis_principal: [f64; 3],
    /// Angles of that axis from the principal axes (ascending moments), deg.
    pub rotation_axis_angles_deg: [f64; 3],
}

/// Everything the fit found.
#[derive(Debug, Clone, Serialize)]
pub struct AttitudeFit {
    /// Outcome.
    pub status: FitStatus,
    /// The fitted initial state.
    pub xi: Xi,
    /// The joint calibration, when estimated.
    pub calibration: Option<CalibrationEstimate>,
    /// Statistics.
    pub statistics: FitStatistics,
    /// The global search.
    pub search: SearchReport,
    /// Windows (empty: one arc).
    pub windows: Vec<WindowReport>,
    /// How and why the pass was not fitted as one arc (None for one arc), kept so that a
    /// refinement cuts it the same way and says why again.
    #[serde(skip)]
    pub windowing: Option<Windowing>,
    /// The sample ranges `first..end` of the arcs the pass was cut into at its data gaps and fitted
    /// separately (empty: not cut), so that a refinement refines each arc again.
    #[serde(skip)]
    pub arcs: Vec<(usize, usize)>,
    /// The numbers the paper reports per pass.
    pub motion: MotionAnalysis,
    /// The history, one entry per telemetry sample (written to `attitude.csv`, not to JSON).
    #[serde(skip)]
    pub history: Vec<AttitudeSample>,
    /// Each window's own minimum (empty: one arc), so that a refinement starts each window from
    /// it.
    #[serde(skip)]
    pub window_minima: Vec<Minimum>,
}

/// A fit's minimum as a refinement starts from it: the fitted initial state, the joint
/// calibration and the status.
#[derive(Debug, Clone)]
pub struct Minimum {
    /// The fitted initial state.
    pub xi: Xi,
    /// The joint calibration, when estimated.
    pub calibration: Option<CalibrationEstimate>,
    /// Outcome.
    pub status: FitStatus,
}

impl AttitudeFit {
    /// The fit as a refinement of it starts from ([`super::refine_fit`],
    /// [`super::refine_fit_same_shape`]), and nothing more: its history dropped unless the fit is
    /// cut into arcs, each of which a refinement starts from the history (a long pass's is large,
    /// and the refinement makes its own).
    pub fn into_refinement_start(mut self) -> Self {
        if self.arcs.is_empty() {
            self.history = Vec::new();
        }
        self
    }

    /// The fit's minimum (of its first window when windowed).
    pub fn minimum(&self) -> Minimum {
        Minimum {
            xi: self.xi.clone(),
            calibration: self.calibration.clone(),
            status: self.status,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::FitStatus;

    #[test]
    fn status_names_are_the_json_ones_and_words_have_no_type_names() {
        for s in [
            FitStatus::Converged,
            FitStatus::NotConverged,
            FitStatus::Ambiguous,
            FitStatus::Unobservable,
        ] {
            let json = serde_json::to_value(s).unwrap();
            assert_eq!(json.as_str(), Some(s.name()));
            assert_eq!(s.words(), s.name().replace('_', " "));
        }
    }
}

//! Settings of the fit, with documented defaults and checks.

use super::{AttitudeError, Result};
use crate::dynamics::TorqueSwitches;

/// Settings of the attitude fit.
#[derive(Debug, Clone, PartialEq)]
pub struct FitSettings {
    /// Estimate the magnetometer bias and a lower-triangular refinement of its correction matrix
    /// together with the motion, on the vector residual (default true).
    pub joint_calibration: bool,
    /// Estimate a scale of the magnet's dipole (default false).
    pub fit_dipole_scale: bool,
    /// Estimate the telemetry time offset, the true time of a sample minus its stamp (default
    /// false; observable only through the environment's change over the pass, and valid while the
    /// rate times the offset is well under a radian).
    pub fit_time_offset: bool,
    /// Estimate relative corrections of the x and y moments of inertia, J_zz held (default false;
    /// observable through the gyroscopic and gravity-gradient motion, best on a tumble).
    pub fit_inertia_ratios: bool,
    /// Torques of the motion model (default: all).
    pub torques: TorqueSwitches,
    /// Huber threshold on each sample's residual norm, in sigmas (default 4.0, the 99.9 % point of a
    /// 3-D Gaussian; 0 turns the robust loss off).
    pub huber_threshold: f64,
    /// Largest integration step, s (default 4.0; the samples within a step are read off its
    /// cubic Hermite interpolant, and the simulator's own steps reach 10 s).
    pub max_step_s: f64,
    /// Largest rotation per integration step, rad, at twice the rate bound of the data (default
    /// 0.3: 0.15 rad per step at the bound, where the classical Runge-Kutta step's phase error
    /// is about (w h)^4 / 120 = 4e-6 rad per radian turned).
    pub max_angle_per_step_rad: f64,
    /// Levenberg-Marquardt iterations per arc (default 40).
    pub max_iterations: u64,
    /// Stop when the cost decreases by less than this fraction in an iteration (default 1e-7), on
    /// the whole pass; an arc shorter than the pass (the search's, the continuation's) stops at
    /// 1e-5 when that is larger (its minimum only starts the next arc).
    pub cost_tol_rel: f64,
    /// Ratio of the reduced chi-square to call the fit converged (default 1.5; above it the fit is
    /// retried over windows).
    pub chi2_converged: f64,
    /// Largest condition number of the normal matrix for an observable fit (default 1e14).
    pub max_condition: f64,
    /// 1-sigma of the zero-mean Gaussian prior on each entry of the joint refinement L of the
    /// correction matrix (default 0.05: real magnetometers' scale errors are a few percent and
    /// their axes orthogonal within a few degrees, 0.05 rad = 2.9 deg; the scenarios' 0.5 % and
    /// 1 deg sit well inside it, so the prior does not bias them, while the degenerate refinements
    /// of a magnetically stabilised arc, which shrink the transverse axes by tens of percent, pay
    /// for it).
    pub refinement_sigma: f64,
    /// Global search.
    pub search: SearchSettings,
    /// Overlapping windows.
    pub windows: WindowSettings,
    /// Arcs at data gaps.
    pub arcs: ArcSettings,
    /// Estimate the motion analysis's oscillation period (default true): a periodogram over the
    /// whole history, 10 % of a steady pass's time when every refinement computed it. A caller
    /// that refines a fit several times and keeps one turns it off and completes the fit it keeps
    /// with [`super::analysis::with_oscillation_period`] (`MotionAnalysis::oscillation_period_s`
    /// is `None` until then).
    pub oscillation_period: bool,
    /// Compute the covariance of the unknowns at the minimum (default true), with the attitude,
    /// rate, calibration and parameter sigmas and the observability check of the status. Off,
    /// those sigmas are NaN (`rate_norm_sigma_deg_s` none) and an unobservable fit is not told
    /// apart: for a provisional fit whose minimum only starts another refinement (the Sun term's
    /// first solve of a round, whose residuals scale the photodiode sigmas of the next), where the
    /// normal equations with the per-sample sensitivities were half of an assembly's time.
    pub covariance: bool,
}

impl Default for FitSettings {
    fn default() -> Self {
        Self {
            joint_calibration: true,
            fit_dipole_scale: false,
            fit_time_offset: false,
            fit_inertia_ratios: false,
            torques: TorqueSwitches::default(),
            huber_threshold: 4.0,
            max_step_s: 4.0,
            max_angle_per_step_rad: 0.3,
            max_iterations: 40,
            cost_tol_rel: 1e-7,
            chi2_converged: 1.5,
            max_condition: 1e14,
            refinement_sigma: 0.05,
            search: SearchSettings::default(),
            windows: WindowSettings::default(),
            arcs: ArcSettings::default(),
            oscillation_period: true,
            covariance: true,
        }
    }
}

/// The optional unknowns and the windows, as a user switches them (command-line flags).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FitOptions {
    /// Fit the magnet's dipole scale.
    pub dipole_scale: bool,
    /// Fit the telemetry time offset.
    pub time_offset: bool,
    /// Fit the x and y moments of inertia relative to z.
    pub inertia_ratios: bool,
    /// Never cut the pass into windows.
    pub no_windows: bool,
}

impl FitOptions {
    /// The settings with these options applied.
    pub fn apply(&self, settings: FitSettings) -> FitSettings {
        let mut s = settings;
        s.fit_dipole_scale |= self.dipole_scale;
        s.fit_time_offset |= self.time_offset;
        s.fit_inertia_ratios |= self.inertia_ratios;
        s.windows.enabled &= !self.no_windows;
        s
    }
}

/// Settings of the global start.
#[derive(Debug, Clone, PartialEq)]
pub struct SearchSettings {
    /// Low-discrepancy candidates screened by their cost on the search arc (default 256).
    pub candidates: usize,
    /// Best candidates refined by Levenberg-Marquardt, in parallel (default 12).
    pub refined: usize,
    /// Iterations per refined candidate (default 15).
    pub iterations: u64,
    /// Turns of the fastest apparent rotation in the search arc (default 2.0).
    pub arc_turns: f64,
    /// Shortest search arc, s (default 3.0).
    pub arc_min_s: f64,
    /// Longest search arc, s (default 300.0).
    pub arc_max_s: f64,
    /// Floor of the rate bound, deg/s (default 2.0).
    pub rate_floor_deg_s: f64,
    /// Two minima are the same when their attitudes at t0 differ by less than this, deg (default 3).
    pub same_minimum_deg: f64,
    /// Two distinct minima are ambiguous when their costs differ by less than this fraction
    /// (default 0.05).
    pub ambiguous_cost_rel: f64,
    /// Each growing arc is this many times the previous one (default 2.5).
    pub arc_growth: f64,
    /// Distinct minima of the search arc carried through the continuation at most (default 4; two
    /// on the whole pass).
    pub carried: usize,
    /// A minimum is carried on while its cost is within this fraction of the best one on the same
    /// arc (default 0.25).
    pub carry_cost_rel: f64,
}

impl Default for SearchSettings {
    fn default() -> Self {
        Self {
            candidates: 256,
            refined: 12,
            iterations: 15,
            arc_turns: 2.0,
            arc_min_s: 3.0,
            arc_max_s: 300.0,
            rate_floor_deg_s: 2.0,
            same_minimum_deg: 3.0,
            ambiguous_cost_rel: 0.05,
            arc_growth: 2.5,
            carried: 4,
            carry_cost_rel: 0.25,
        }
    }
}

/// Overlapping windows, used when one arc does not fit within the noise.
#[derive(Debug, Clone, PartialEq)]
pub struct WindowSettings {
    /// Allow windows (default true).
    pub enabled: bool,
    /// Window length, s (default 2400).
    pub length_s: f64,
    /// Overlap of neighbouring windows, s (default 600).
    pub overlap_s: f64,
}

impl WindowSettings {
    /// Whether a pass of `total_s` seconds is cut into windows when one arc does not fit it:
    /// enabled, and the pass longer than a window.
    pub fn apply_to(&self, total_s: f64) -> bool {
        self.enabled && total_s > self.length_s
    }
}

impl Default for WindowSettings {
    fn default() -> Self {
        Self {
            enabled: true,
            length_s: 2400.0,
            overlap_s: 600.0,
        }
    }
}

/// Relative cost decrease below which an arc shorter than the pass is converged: its minimum only
/// starts the next, longer arc (the continuation's growth is 1.6-2.5), whose first Gauss-Newton
/// step corrects what a closer minimum would add. At 1e-5 of a cost of `dof` (reduced chi-square
/// about one) the minimum is within about `sqrt(1e-5 dof)` sigma of the arc's own, 0.1-0.3 sigma
/// on 1e3-1e4 residuals. The last iterations of an arc crept at 1e-6 to 1e-8 of its cost each.
pub const ARC_COST_TOL_REL: f64 = 1e-5;

impl FitSettings {
    /// The solver's relative cost tolerance on an arc: [`Self::cost_tol_rel`] on the whole pass,
    /// at most [`ARC_COST_TOL_REL`] on a shorter one.
    pub fn arc_cost_tol_rel(&self, whole_pass: bool) -> f64 {
        if whole_pass {
            self.cost_tol_rel
        } else {
            self.cost_tol_rel.max(ARC_COST_TOL_REL)
        }
    }

    /// Checks every number.
    pub fn validate(&self) -> Result<()> {
        let s = &self.search;
        let positive = [
            ("max_step_s", self.max_step_s),
            ("max_angle_per_step_rad", self.max_angle_per_step_rad),
            ("cost_tol_rel", self.cost_tol_rel),
            ("chi2_converged", self.chi2_converged),
            ("max_condition", self.max_condition),
            ("refinement_sigma", self.refinement_sigma),
            ("search.arc_turns", s.arc_turns),
            ("search.arc_min_s", s.arc_min_s),
            ("search.arc_max_s", s.arc_max_s),
            ("search.rate_floor_deg_s", s.rate_floor_deg_s),
            ("search.same_minimum_deg", s.same_minimum_deg),
            ("search.ambiguous_cost_rel", s.ambiguous_cost_rel),
            ("search.carry_cost_rel", s.carry_cost_rel),
            ("windows.length_s", self.windows.length_s),
            ("arcs.separate_gap_s", self.arcs.separate_gap_s),
            ("arcs.split_gap_s", self.arcs.split_gap_s),
            ("arcs.min_arc_s", self.arcs.min_arc_s),
        ];
        for (name, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(AttitudeError::BadSetting { name, value });
            }
        }
        let checks = [
            (
                "huber_threshold",
                self.huber_threshold,
                self.huber_threshold >= 0.0,
            ),
            ("search.arc_growth", s.arc_growth, s.arc_growth > 1.0),
            ("search.arc_max_s", s.arc_max_s, s.arc_max_s >= s.arc_min_s),
            (
                "search.candidates",
                s.candidates as f64,
                s.candidates >= s.refined,
            ),
            ("search.refined", s.refined as f64, s.refined >= 1),
            ("search.carried", s.carried as f64, s.carried >= 1),
            (
                "max_iterations",
                self.max_iterations as f64,
                self.max_iterations >= 1,
            ),
            (
                "windows.overlap_s",
                self.windows.overlap_s,
                (0.0..self.windows.length_s).contains(&self.windows.overlap_s),
            ),
        ];
        for (name, value, ok) in checks {
            if !(ok && value.is_finite()) {
                return Err(AttitudeError::BadSetting { name, value });
            }
        }
        Ok(())
    }
}

/// When a pass is fitted as arcs.
#[derive(Debug, Clone, PartialEq)]
pub struct ArcSettings {
    /// A gap this long or longer always separates arcs, s (default 1800: 30 min, beyond which the
    /// motion of a tumbling nanosatellite is not predictable from the state before it).
    pub separate_gap_s: f64,
    /// Gaps this long or longer cut the pass into arcs when neither one arc through them nor windows
    /// fit, s
    /// (default 30).
    pub split_gap_s: f64,
    /// Shortest arc fitted on its own, s (default 120).
    pub min_arc_s: f64,
}

impl Default for ArcSettings {
    fn default() -> Self {
        Self {
            separate_gap_s: 1800.0,
            split_gap_s: 30.0,
            min_arc_s: 120.0,
        }
    }
}

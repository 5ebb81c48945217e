//! The global start and the fit over the whole pass: candidates from a low-discrepancy set, screened
//! on a short arc, the best refined in parallel, the minimum carried over growing arcs.

use crate::calibrate::lm::{self, LevenbergMarquardt, Normal, NormalEquations};
use argmin::core::{Jacobian, Operator};
use nalgebra::{DMatrix, DVector, Unit, UnitQuaternion, Vector3};

use super::model::FitDynamics;
use super::problem::{FitProblem, Layout, hamilton_of};
use super::{AttitudeError, AttitudeFit, AttitudeInput, FitSettings, MagCalibration, Result};
use crate::spacecraft::Spacecraft;

/// Fewest valid magnetometer samples of a fit.
const MIN_SAMPLES: usize = 10;
/// Largest field turn between two samples used for the rate bound, rad (beyond it aliasing).
const RATE_BOUND_MAX_TURN_RAD: f64 = 1.0;
/// Share of the pass from which the joint calibration is switched on in the continuation.
pub(super) const CALIBRATION_ARC_SHARE: f64 = 0.4;

/// What the data say before any fit.
pub(super) struct DataHints {
    /// Index of the first valid magnetometer sample.
    pub k0: usize,
    /// Measured field direction per sample (initial calibration), body axes.
    pub b_body_unit: Vec<Option<Vector3<f64>>>,
    /// Upper bound of the body rate relative to the orbital frame, rad/s.
    pub rate_bound_rad_s: f64,
}

fn nth_percentile(mut v: Vec<f64>, p: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * p).round() as usize]
}

pub(super) fn data_hints(
    input: &AttitudeInput,
    cal: &MagCalibration,
    rate_floor_rad_s: f64,
) -> Result<DataHints> {
    let c0 = cal.correction().ok_or(AttitudeError::BadInput {
        what: "calibration matrix",
        index: 0,
    })?;
    let d_t = cal.dcm_body_to_mag.transpose();
    let b_body_unit: Vec<_> = (0..input.times.len())
        .map(|k| {
            input
                .reading(k)
                .and_then(|m| (d_t * c0 * (m - cal.bias_nt)).try_normalize(1e-9))
        })
        .collect();
    let valid: Vec<usize> = (0..b_body_unit.len())
        .filter(|&k| b_body_unit[k].is_some())
        .collect();
    if valid.len() < MIN_SAMPLES {
        return Err(AttitudeError::TooFewSamples {
            valid: valid.len(),
            needed: MIN_SAMPLES,
        });
    }
    let t = input.offsets_s();
    let mut bound = 0.0f64;
    for m in [1usize, 2, 4, 8, 16] {
        let rates: Vec<f64> = valid
            .windows(m + 1)
            .filter_map(|w| {
                let (a, b) = (w[0], w[m]);
                let turn = b_body_unit[a]?.angle(&b_body_unit[b]?);
                (turn < RATE_BOUND_MAX_TURN_RAD).then(|| turn / (t[b] - t[a]))
            })
            .collect();
        bound = bound.max(nth_percentile(rates, 0.95));
    }
    Ok(DataHints {
        k0: valid[0],
        b_body_unit,
        rate_bound_rad_s: 1.2 * bound + rate_floor_rad_s,
    })
}

/// The j-th element (j >= 1) of the van der Corput sequence in `base`.
pub fn halton(mut j: usize, base: usize) -> f64 {
    let (mut f, mut r) = (1.0, 0.0);
    while j > 0 {
        f /= base as f64;
        r += f * (j % base) as f64;
        j /= base;
    }
    r
}

/// A start: attitude at t0 and relative rate (rad/s).
#[derive(Debug, Clone, Copy)]
pub(super) struct Start {
    pub q: UnitQuaternion<f64>,
    pub w_rad_s: Vector3<f64>,
}

/// Candidate `j` of the low-discrepancy set: the rotation psi about the first measured field
/// direction (the attitude is otherwise fixed by that direction) and the rate along it.
pub(super) fn candidate(input: &AttitudeInput, hints: &DataHints, j: usize) -> Start {
    let k0 = hints.k0;
    let b_body = hints.b_body_unit[k0].unwrap_or_else(Vector3::z);
    let b_orb = input.b_orb_nt[k0].normalize();
    let align = UnitQuaternion::rotation_between(&b_orb, &b_body).unwrap_or_else(|| {
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
    });
    let psi = std::f64::consts::TAU * halton(j, 2);
    let w_par = (2.0 * halton(j, 3) - 1.0) * hints.rate_bound_rad_s;
    let q = UnitQuaternion::from_axis_angle(&Unit::new_normalize(b_body), psi) * align;
    // Rate across the field from its apparent motion: w x b = A db_orb/dt - db_body/dt.
    let t = input.offsets_s();
    let next = (k0 + 1..input.times.len()).find(|&k| {
        hints.b_body_unit[k].is_some_and(|b| b.angle(&b_body) > 0.02 || t[k] - t[k0] > 10.0)
    });
    let w_perp = next.map_or_else(Vector3::zeros, |k1| {
        let dt = t[k1] - t[k0];
        let db_body = (hints.b_body_unit[k1].unwrap_or(b_body) - b_body) / dt;
        let db_orb = (input.b_orb_nt[k1].normalize() - b_orb) / dt;
        b_body.cross(&(q * db_orb - db_body))
    });
    Start {
        q,
        w_rad_s: w_perp + b_body * w_par,
    }
}

/// Shared context of the fits of one pass.
pub(super) struct Context<'a> {
    pub input: &'a AttitudeInput,
    pub dynamics: FitDynamics,
    pub calibration: &'a MagCalibration,
    pub settings: &'a FitSettings,
    pub offsets_s: Vec<f64>,
    pub h_max_s: f64,
    pub inertia_body_kg_m2: nalgebra::Matrix3<f64>,
    /// Rod inductions at the first sample, T (None: demagnetised there).
    pub rods0_t: Option<Vec<f64>>,
    /// The problems' [`FitProblem::whiten`]: false for the search, true for the final estimate.
    pub whiten: bool,
}

impl<'a> Context<'a> {
    /// The context of a pass and what its data say; the rods start demagnetised.
    pub fn new(
        input: &'a AttitudeInput,
        spacecraft: &Spacecraft,
        calibration: &'a MagCalibration,
        settings: &'a FitSettings,
    ) -> Result<(Self, DataHints)> {
        input.validate()?;
        settings.validate()?;
        if !(calibration.noise_sigma_nt.is_finite() && calibration.noise_sigma_nt > 0.0) {
            return Err(AttitudeError::BadSetting {
                name: "noise_sigma_nt",
                value: calibration.noise_sigma_nt,
            });
        }
        let hints = data_hints(
            input,
            calibration,
            settings.search.rate_floor_deg_s.to_radians(),
        )?;
        let h_max_s = settings
            .max_step_s
            .min(settings.max_angle_per_step_rad / (2.0 * hints.rate_bound_rad_s));
        let ctx = Context {
            input,
            dynamics: FitDynamics::new(spacecraft, settings.torques)?,
            calibration,
            settings,
            offsets_s: input.offsets_s(),
            h_max_s,
            inertia_body_kg_m2: spacecraft.inertia_body_kg_m2,
            rods0_t: None,
            whiten: false,
        };
        Ok((ctx, hints))
    }

    pub fn problem(
        &'a self,
        start: &Start,
        layout: Layout,
        first: usize,
        end: usize,
    ) -> Result<FitProblem<'a>> {
        let c0 = self
            .calibration
            .correction()
            .ok_or(AttitudeError::BadInput {
                what: "calibration matrix",
                index: 0,
            })?;
        Ok(FitProblem {
            input: self.input,
            dynamics: &self.dynamics,
            calibration: self.calibration,
            c0,
            q_ref: hamilton_of(&start.q),
            layout,
            start: first,
            end,
            offsets_s: &self.offsets_s,
            h_max_s: self.h_max_s,
            huber: self.settings.huber_threshold,
            whiten: self.whiten,
            rods0_t: if first == 0 {
                self.rods0_t.as_deref()
            } else {
                None
            },
            cache: super::problem::MotionCache::default(),
        })
    }

    /// The same context with the maximum-likelihood weighting of the joint residual.
    pub fn whitened(&self) -> Context<'a> {
        Context {
            input: self.input,
            dynamics: self.dynamics.clone(),
            calibration: self.calibration,
            settings: self.settings,
            offsets_s: self.offsets_s.clone(),
            h_max_s: self.h_max_s,
            inertia_body_kg_m2: self.inertia_body_kg_m2,
            rods0_t: self.rods0_t.clone(),
            whiten: true,
        }
    }

    /// The parameter vector of a start in a problem centred on it.
    pub fn theta0(start: &Start, layout: Layout, calib: Option<&DVector<f64>>) -> DVector<f64> {
        let mut x = DVector::zeros(layout.n());
        x.fixed_rows_mut::<3>(3).copy_from(&start.w_rad_s);
        if let (true, Some(c)) = (layout.calib, calib) {
            let o = layout.n_dyn();
            x.rows_mut(o, 9).copy_from(c);
        }
        x
    }
}

/// One refined start.
#[derive(Debug, Clone)]
pub(super) struct Refined {
    pub start: Start,
    pub cost: f64,
    pub converged: bool,
}

/// Where a solve starts: the parameters `x0` of a problem centred on the start (as
/// [`Context::theta0`]), and whether they are a previous minimum's, near this problem's.
pub(super) struct Guess {
    pub x0: DVector<f64>,
    pub near_minimum: bool,
}

/// The initial LM damping (relative to the scaling diagonal) of a solve from a previous minimum:
/// nearly the Gauss-Newton step, which a quadratic model that good takes to the minimum at once
/// (the default 1e-3, shrinking by at most a third per accepted step, took six iterations of
/// gain ratio 1 on the steady pass, each lowering the cost excess by about five times). A step
/// that does not lower the cost doubles it, as any.
const NEAR_MINIMUM_DAMPING: f64 = 1e-8;

/// Damping increases tried per LM iteration before the fit gives up on a start.
const ATTITUDE_DAMPING_TRIES: u32 = 12;

/// An arc's problem with a zero-mean Gaussian prior of 1-sigma `sigma` on each entry of the
/// refinement L of the correction matrix (six rows `l_i / sigma` appended to the residuals): the
/// data of a magnetically stabilised arc hardly tell L from the attitude about the field, and the
/// prior keeps L within what a real sensor's scale and axis errors allow (`FitSettings::refinement_sigma`).
#[derive(Clone)]
struct Regularised<'a> {
    problem: FitProblem<'a>,
    sigma: f64,
}

impl Regularised<'_> {
    /// First parameter of L, when the calibration is fitted.
    fn l_offset(&self) -> Option<usize> {
        self.problem
            .layout
            .calib
            .then(|| self.problem.layout.n_dyn() + 3)
    }
}

impl Operator for Regularised<'_> {
    type Param = DVector<f64>;
    type Output = DVector<f64>;
    fn apply(
        &self,
        theta: &DVector<f64>,
    ) -> std::result::Result<DVector<f64>, argmin::core::Error> {
        let r = self.problem.apply(theta)?;
        let Some(o) = self.l_offset() else {
            return Ok(r);
        };
        let n = r.len();
        let mut out = r.resize_vertically(n + 6, 0.0);
        out.rows_mut(n, 6)
            .copy_from(&(theta.rows(o, 6) / self.sigma));
        Ok(out)
    }
}

impl Jacobian for Regularised<'_> {
    type Param = DVector<f64>;
    type Jacobian = DMatrix<f64>;
    fn jacobian(
        &self,
        theta: &DVector<f64>,
    ) -> std::result::Result<DMatrix<f64>, argmin::core::Error> {
        let j = self.problem.jacobian(theta)?;
        let Some(o) = self.l_offset() else {
            return Ok(j);
        };
        let n = j.nrows();
        let mut out = j.resize_vertically(n + 6, 0.0);
        for i in 0..6 {
            out[(n + i, o + i)] = self.sigma.recip();
        }
        Ok(out)
    }
}

impl NormalEquations for Regularised<'_> {
    fn normal_equations(
        &self,
        theta: &DVector<f64>,
        r: &DVector<f64>,
    ) -> std::result::Result<Normal, argmin::core::Error> {
        let Some(o) = self.l_offset() else {
            return self.problem.normal_equations(theta, r);
        };
        // The prior's rows l_i / sigma: d/dl_i = 1 / sigma.
        let n = r.len() - 6;
        let mut normal = self
            .problem
            .normal_equations(theta, &r.rows(0, n).into_owned())?;
        let w = self.sigma.recip();
        for i in 0..6 {
            normal.jtj[(o + i, o + i)] += w * w;
            normal.jtr[o + i] += w * r[n + i];
        }
        normal.j_norm = normal.j_norm.hypot(w * 6f64.sqrt());
        Ok(normal)
    }
}

/// Solves one problem from a start and a guess of its parameters; returns the start at the
/// minimum. `l_sigma` is the prior's
/// 1-sigma on each entry of the refinement L (see [`Regularised`]); the cost includes the prior.
pub(super) fn refine(
    ctx: &Context<'_>,
    start: &Start,
    layout: Layout,
    end: usize,
    iters: u64,
    guess: Guess,
    l_sigma: f64,
) -> Result<(Refined, DVector<f64>, u64)> {
    let problem = ctx.problem(start, layout, 0, end)?;
    let Guess { x0, near_minimum } = guess;
    let mut solver = LevenbergMarquardt::with_cost_tol_rel(ctx.settings.cost_tol_rel);
    if near_minimum {
        solver.mu_init = NEAR_MINIMUM_DAMPING;
    }
    solver.max_damping_tries = ATTITUDE_DAMPING_TRIES;
    let regularised = Regularised {
        problem: problem.clone(),
        sigma: l_sigma,
    };
    let out = lm::solve(regularised, solver, x0, iters)
        .map_err(|_| AttitudeError::Diverged { t_s: 0.0 })?;
    let q = problem.q0(&out.param.as_slice()[0..3]);
    let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]));
    let refined = Start {
        q,
        w_rad_s: Vector3::new(out.param[3], out.param[4], out.param[5]),
    };
    Ok((
        Refined {
            start: refined,
            // The shared solver's cost is |r|^2; the fit works with 1/2 |r|^2.
            cost: 0.5 * out.cost,
            converged: out.converged,
        },
        out.param,
        out.iterations,
    ))
}

/// The whole fit without a guess: global search, continuation, covariance, analysis; when the
/// pass does not fit in one arc within the noise, overlapping windows (`windows`).
pub fn fit_attitude(
    input: &AttitudeInput,
    spacecraft: &Spacecraft,
    calibration: &MagCalibration,
    settings: &FitSettings,
) -> Result<AttitudeFit> {
    let (ctx, hints) = Context::new(input, spacecraft, calibration, settings)?;
    let fit = super::continuation::global_fit(&ctx, &hints)?;
    super::windows::or_windows(input, spacecraft, calibration, settings, fit, None)
}

/// A known initial state at the first sample (a previous fit's, or a window's start).
#[derive(Debug, Clone, PartialEq)]
pub struct InitialState {
    /// `q_orb_to_body` at the first sample.
    pub q_orb_to_body: UnitQuaternion<f64>,
    /// Body rate relative to the orbital frame, body axes, rad/s.
    pub w_rel_body_rad_s: Vector3<f64>,
    /// Rod inductions, T, one per rod of the spacecraft (None: demagnetised).
    pub rods_t: Option<Vec<f64>>,
}

/// The fit from a known initial state (no global search): the state refined over arcs growing from
/// `first_arc_s` to the whole pass, then as [`fit_attitude`] (windows when one arc does not fit).
/// Used to refine a fit with more data (the Sun term) and to start each window of a windowed fit.
pub fn fit_attitude_from(
    input: &AttitudeInput,
    spacecraft: &Spacecraft,
    calibration: &MagCalibration,
    settings: &FitSettings,
    initial: &InitialState,
    first_arc_s: f64,
) -> Result<AttitudeFit> {
    let fit = fit_one_arc_from(
        input,
        spacecraft,
        calibration,
        settings,
        initial,
        first_arc_s,
    )?;
    super::windows::or_windows(input, spacecraft, calibration, settings, fit, Some(initial))
}

/// A previous fit refined with the same or more data (e.g. Sun directions added to the input), from
/// its own initial state: one arc when it was one arc, the same windows (each started from the
/// refined motion of the one before) when it was windowed. `calibration` is best the previous
/// fit's joint calibration, so that the refinement starts at the previous minimum.
pub fn refine_fit(
    input: &AttitudeInput,
    spacecraft: &Spacecraft,
    calibration: &MagCalibration,
    settings: &FitSettings,
    previous: &AttitudeFit,
) -> Result<AttitudeFit> {
    let initial = initial_state_of(previous);
    if !previous.arcs.is_empty() {
        return super::arcs::refine_arcs(input, spacecraft, calibration, settings, previous);
    }
    if previous.windows.is_empty() {
        let fit = refine_one_arc(input, spacecraft, calibration, settings, previous)?;
        return super::windows::or_windows(
            input,
            spacecraft,
            calibration,
            settings,
            fit,
            Some(&initial),
        );
    }
    windowed_refinement(input, spacecraft, calibration, settings, previous, &initial)
}

/// A previous fit refined with more data in the same shape: one arc stays one arc, with no windows
/// tried when it no longer fits within the noise (the Sun term, issue 12: a one-arc motion that the
/// magnetometer fits and the added measurements do not is evidence against those measurements, not
/// a reason to cut the pass into windows that fit each of them apart; on a steady pass with a wrong
/// photodiode normal the windows took minutes per refinement and hid the fault). Windowed and
/// multi-arc fits are refined as [`refine_fit`] does.
pub fn refine_fit_same_shape(
    input: &AttitudeInput,
    spacecraft: &Spacecraft,
    calibration: &MagCalibration,
    settings: &FitSettings,
    previous: &AttitudeFit,
) -> Result<AttitudeFit> {
    if previous.arcs.is_empty() && previous.windows.is_empty() {
        return refine_one_arc(input, spacecraft, calibration, settings, previous);
    }
    refine_fit(input, spacecraft, calibration, settings, previous)
}

/// A one-arc fit refined from its own minimum, no windows (see `continuation::fit_from_minimum`).
fn refine_one_arc(
    input: &AttitudeInput,
    spacecraft: &Spacecraft,
    calibration: &MagCalibration,
    settings: &FitSettings,
    previous: &AttitudeFit,
) -> Result<AttitudeFit> {
    let (ctx, hints) = Context::new(input, spacecraft, calibration, settings)?;
    let initial = initial_state_of(previous);
    let start = Start {
        q: initial.q_orb_to_body,
        w_rad_s: initial.w_rel_body_rad_s,
    };
    super::continuation::fit_from_minimum(&ctx, &hints, start, previous)
}

/// The initial state a fit started from, as a start for refining it.
fn initial_state_of(previous: &AttitudeFit) -> InitialState {
    let x = &previous.xi;
    InitialState {
        q_orb_to_body: crate::frames::from_paper_components([
            x.q_vec[0], x.q_vec[1], x.q_vec[2], x.q0,
        ]),
        w_rel_body_rad_s: Vector3::from(x.w_rel_body_deg_s).map(f64::to_radians),
        rods_t: None,
    }
}

/// The windowed refinement of a windowed fit: the same windows from its refined start.
fn windowed_refinement(
    input: &AttitudeInput,
    spacecraft: &Spacecraft,
    calibration: &MagCalibration,
    settings: &FitSettings,
    previous: &AttitudeFit,
    initial: &InitialState,
) -> Result<AttitudeFit> {
    let why = previous.windowed_because.as_deref().unwrap_or("windowed");
    super::windows::windowed(
        input,
        spacecraft,
        calibration,
        settings,
        &format!("{why}; refined from the previous windowed fit"),
        Some(initial),
    )
}

/// One arc from a known initial state, no windows.
pub(super) fn fit_one_arc_from(
    input: &AttitudeInput,
    spacecraft: &Spacecraft,
    calibration: &MagCalibration,
    settings: &FitSettings,
    initial: &InitialState,
    first_arc_s: f64,
) -> Result<AttitudeFit> {
    let (mut ctx, hints) = Context::new(input, spacecraft, calibration, settings)?;
    ctx.rods0_t = initial.rods_t.clone();
    let start = Start {
        q: initial.q_orb_to_body,
        w_rad_s: initial.w_rel_body_rad_s,
    };
    super::continuation::fit_from(&ctx, &hints, start, first_arc_s)
}

/// Residual angles (rms, deg) of the field direction predicted from a given initial state with the
/// initial calibration (a check of a start or of a known solution; no fit).
pub fn residual_rms_deg_at(
    input: &AttitudeInput,
    spacecraft: &Spacecraft,
    calibration: &MagCalibration,
    settings: &FitSettings,
    q0_orb_to_body: &UnitQuaternion<f64>,
    w_rel0_body_rad_s: &Vector3<f64>,
) -> Result<f64> {
    let (ctx, _) = Context::new(input, spacecraft, calibration, settings)?;
    let start = Start {
        q: *q0_orb_to_body,
        w_rad_s: *w_rel0_body_rad_s,
    };
    let layout = Layout::MOTION;
    let pb = ctx.problem(&start, layout, 0, input.times.len())?;
    let (mag, _) = pb.residual_angles_deg(&Context::theta0(&start, layout, None))?;
    Ok((mag.iter().map(|x| x * x).sum::<f64>() / mag.len().max(1) as f64).sqrt())
}

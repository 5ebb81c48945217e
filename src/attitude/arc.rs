//! The fit of one arc `0..end` of a pass: the shared context of the fits of the pass and what its
//! data say before any fit, the solve of one arc from a start (Levenberg-Marquardt with the prior
//! on the calibration refinement), and the minimum it reaches ([`Track`]).

use crate::calibrate::lm::{self, LevenbergMarquardt, Normal, NormalEquations};
use argmin::core::Operator;
use nalgebra::{DVector, UnitQuaternion, Vector3};

use super::model::FitDynamics;
use super::problem::{FitProblem, Layout, hamilton_of};
use super::request::FitRequest;
use super::{AttitudeError, AttitudeInput, FitSettings, MagCalibration, Result};

/// Fewest valid magnetometer samples of a fit.
const MIN_SAMPLES: usize = 10;

/// Largest field turn between two samples used for the rate bound, rad (beyond it aliasing).
const RATE_BOUND_MAX_TURN_RAD: f64 = 1.0;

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

/// A start: attitude at t0 and relative rate (rad/s).
#[derive(Debug, Clone, Copy)]
pub(super) struct Start {
    pub q: UnitQuaternion<f64>,
    pub w_rad_s: Vector3<f64>,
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
    pub fn new(request: &FitRequest<'a>) -> Result<(Self, DataHints)> {
        let FitRequest {
            input,
            spacecraft,
            calibration,
            settings,
        } = *request;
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
    /// A reduced chi-square the solve is abandoned above once it stalls there (see
    /// [`crate::calibrate::lm::LevenbergMarquardt::abandon_above`]): none but where a misfit is
    /// an answer in itself (windows follow it).
    pub abandon_chi2: Option<f64>,
}

impl Guess {
    /// The parameters of a problem centred on `start` with the calibration `calib` (as
    /// [`Context::theta0`]), no previous minimum, never abandoned.
    fn fresh(start: &Start, layout: Layout, calib: Option<&DVector<f64>>) -> Self {
        Self {
            x0: Context::theta0(start, layout, calib),
            near_minimum: false,
            abandon_chi2: None,
        }
    }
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

impl NormalEquations for Regularised<'_> {
    fn expect_normal_equations(&self, theta: &DVector<f64>) {
        self.problem.expect_normal_equations(theta);
    }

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
    let Guess {
        x0,
        near_minimum,
        abandon_chi2,
    } = guess;
    let whole_pass = end >= ctx.offsets_s.len();
    let mut solver =
        LevenbergMarquardt::with_cost_tol_rel(ctx.settings.arc_cost_tol_rel(whole_pass));
    if near_minimum {
        solver.mu_init = NEAR_MINIMUM_DAMPING;
    }
    // The solver's cost is |r|^2, the reduced chi-square's numerator.
    solver.abandon_above = abandon_chi2.map(|chi2| chi2 * dof_of(ctx, layout, end));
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

/// A minimum carried through the continuation.
#[derive(Debug, Clone)]
pub(super) struct Track {
    pub(super) start: Start,
    /// Joint calibration parameters of the last arc that estimated them.
    pub(super) calib: Option<DVector<f64>>,
    /// Parameters at the minimum (attitude chart re-centred on `start`).
    pub(super) theta: DVector<f64>,
    pub(super) layout: Layout,
    /// 1/2 |r|^2 at the minimum.
    pub(super) cost: f64,
    pub(super) iterations: u64,
    pub(super) converged: bool,
}

/// Solves one arc `0..end` from a track's start.
pub(super) fn step(
    ctx: &Context<'_>,
    start: &Start,
    calib: Option<&DVector<f64>>,
    layout: Layout,
    end: usize,
    iters: u64,
    l_sigma: f64,
) -> Result<Track> {
    let guess = Guess::fresh(start, layout, calib);
    let track = step_from(ctx, start, guess, layout, end, iters, l_sigma)?;
    Ok(keeping_calibration(track, calib))
}

/// [`step`] from a track's start and calibration over the whole pass when windows follow a
/// misfit: with the refinement's prior `FitSettings::refinement_sigma`, abandoned (not converged)
/// once it stalls above the reduced chi-square `abandon_chi2` (a chaotic one-orbit tumble crept 40
/// iterations at 1e-5 of its cost each, reduced chi2 152, for 2.1 s of its 4.8 s fit before the
/// windows that fit it).
pub(super) fn step_abandoning(
    ctx: &Context<'_>,
    from: &Track,
    layout: Layout,
    iters: u64,
    abandon_chi2: f64,
) -> Result<Track> {
    let calib = from.calib.as_ref();
    let guess = Guess {
        abandon_chi2: Some(abandon_chi2),
        ..Guess::fresh(&from.start, layout, calib)
    };
    let (end, sigma) = (ctx.offsets_s.len(), ctx.settings.refinement_sigma);
    let track = step_from(ctx, &from.start, guess, layout, end, iters, sigma)?;
    Ok(keeping_calibration(track, calib))
}

/// A solved track that carries the calibration it started from when its layout does not refine
/// one.
fn keeping_calibration(mut track: Track, calib: Option<&DVector<f64>>) -> Track {
    if !track.layout.calib {
        track.calib = calib.cloned();
    }
    track
}

/// Solves one arc `0..end` from a start and a guess of the parameters of a problem centred on it.
pub(super) fn step_from(
    ctx: &Context<'_>,
    start: &Start,
    guess: Guess,
    layout: Layout,
    end: usize,
    iters: u64,
    l_sigma: f64,
) -> Result<Track> {
    let (r, x, it) = refine(ctx, start, layout, end, iters, guess, l_sigma)?;
    let mut theta = x;
    theta.fixed_rows_mut::<3>(0).fill(0.0); // re-centred: delta = 0 at the minimum
    let calib = layout
        .calib
        .then(|| theta.rows(layout.n_dyn(), 9).into_owned());
    Ok(Track {
        start: r.start,
        calib,
        theta,
        layout,
        cost: r.cost,
        iterations: it,
        converged: r.converged,
    })
}

/// The unknowns of the whole pass: every one the settings and the input allow.
pub(super) fn whole_pass_layout(ctx: &Context<'_>) -> Layout {
    let photodiodes = ctx.input.sun_photodiodes.iter().any(|e| !e.is_empty());
    Layout {
        dipole: ctx.settings.fit_dipole_scale,
        calib: ctx.settings.joint_calibration,
        time_offset: ctx.settings.fit_time_offset,
        inertia: ctx.settings.fit_inertia_ratios,
        sun_offsets: if photodiodes {
            ctx.input.sun_offset_sigmas.len()
        } else {
            0
        },
        sun_bias: photodiodes && ctx.input.sun_bias_sigma.is_some(),
    }
}

/// Measured residual components of the samples `0..end` (3 per magnetometer and per Sun
/// direction, 1 per lit photodiode).
fn residual_count(ctx: &Context<'_>, end: usize) -> usize {
    (0..end).map(|k| ctx.input.residual_components(k)).sum()
}

pub(super) fn chi2_of(ctx: &Context<'_>, t: &Track, end: usize) -> f64 {
    2.0 * t.cost / dof_of(ctx, t.layout, end)
}

/// Degrees of freedom of the arc `0..end` with the unknowns of `layout` (at least one).
fn dof_of(ctx: &Context<'_>, layout: Layout, end: usize) -> f64 {
    // The offsets' priors are one residual each, against the parameter each adds.
    let priors = layout.sun_offsets + if layout.sun_bias { 3 } else { 0 };
    let count = residual_count(ctx, end) + priors;
    (count as f64 - layout.n() as f64).max(1.0)
}

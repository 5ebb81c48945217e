//! The global start: candidates screened on a short arc, the best refined in parallel, the
//! distinct minima carried over growing arcs to the whole pass, and a back-off attempt when none
//! of them fits the whole pass within the noise with a plausible calibration.

use nalgebra::DVector;
use rayon::prelude::*;

use super::finish::{assemble, assemble_polished};
use super::problem::{FitProblem, Layout};
use super::search::{Context, DataHints, Guess, Start, candidate, refine};
use super::{AttitudeFit, FitStatus, Result, SearchReport};

/// Once an arc would cover this share of the pass, the next arc is the whole pass.
const CONTINUATION_JUMP_SHARE: f64 = 0.6;
/// Largest entry of a plausible joint refinement L of the correction matrix: real sensors' scale
/// errors and non-orthogonality are a few percent and degrees; far larger entries are the
/// degenerate minimum of a magnetically stabilised pass, where the field stays near body Z and a
/// refinement that shrinks the transverse axes fits any turn about it.
const MAX_REFINEMENT: f64 = 0.1;
/// The back-off carries every minimum within this fraction of the best cost (twice the best).
const RETRY_COST_REL: f64 = 1.0;
/// The back-off refines the bias jointly from arcs of this share of the pass (the matrix from
/// `CALIBRATION_ARC_SHARE`): the bias's error is what lets a wrong minimum fit the shorter arcs as
/// well as the true one, while a short arc cannot tell the matrix refinement from the attitude.
const RETRY_CALIBRATION_SHARE: f64 = 0.1;

fn angle_deg(a: &Start, b: &Start) -> f64 {
    a.q.angle_to(&b.q).to_degrees()
}

/// Index of the first sample after `arc_s` seconds (at least the minimum sample count).
fn end_of_arc(ctx: &Context<'_>, arc_s: f64) -> usize {
    let n = ctx.offsets_s.len();
    ctx.offsets_s
        .iter()
        .position(|&t| t > arc_s)
        .unwrap_or(n)
        .clamp(10.min(n), n)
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

/// Distinct minima (cluster heads by attitude at t0), sorted by cost, each with the number of
/// tracks that reached it.
fn distinct(mut tracks: Vec<Track>, tol_deg: f64) -> Vec<(Track, usize)> {
    tracks.retain(|t| t.cost.is_finite());
    tracks.sort_by(|a, b| a.cost.total_cmp(&b.cost));
    let mut heads: Vec<(Track, usize)> = vec![];
    for t in tracks {
        match heads
            .iter_mut()
            .find(|(h, _)| angle_deg(&h.start, &t.start) < tol_deg)
        {
            Some(h) => h.1 += 1,
            None => heads.push((t, 1)),
        }
    }
    heads
}

/// The minima worth carrying on: distinct, and within `carry_cost_rel` of the best or fitting the
/// arc within the noise; at most `limit`.
fn prune(
    heads: Vec<(Track, usize)>,
    ctx: &Context<'_>,
    end: usize,
    limit: usize,
    cost_rel: f64,
) -> Vec<Track> {
    let best = heads.first().map_or(f64::INFINITY, |h| h.0.cost);
    heads
        .into_iter()
        .filter(|(t, _)| {
            t.cost <= best * (1.0 + cost_rel) || chi2_of(ctx, t, end) < ctx.settings.chi2_converged
        })
        .take(limit)
        .map(|(t, _)| t)
        .collect()
}

/// A minimum of the whole pass that fits within the noise with a plausible calibration.
fn acceptable(ctx: &Context<'_>, t: &Track) -> bool {
    let plausible = t
        .calib
        .as_ref()
        .is_none_or(|c| c.rows(3, 6).amax() < MAX_REFINEMENT);
    plausible && chi2_of(ctx, t, ctx.offsets_s.len()) < ctx.settings.chi2_converged
}

/// The other minima a short arc of a slow motion hardly tells apart: the same body motion (same
/// relative body rate) seen from an orbital frame turned half a turn, `q o rot(axis_orb, pi)`,
/// about the field at t0 (both predict nearly the same body field while the field barely turns in
/// orbital axes) and about each orbital axis (the gravity-gradient torque, even in the radius
/// vector, is the same for all of them).
fn mirrors(hints: &DataHints, input: &super::AttitudeInput, t: &Track) -> Vec<Start> {
    let b_orb = input.b_orb_nt[hints.k0];
    [
        b_orb,
        nalgebra::Vector3::x(),
        nalgebra::Vector3::y(),
        nalgebra::Vector3::z(),
    ]
    .iter()
    .map(|axis| Start {
        q: t.start.q
            * nalgebra::UnitQuaternion::from_axis_angle(
                &nalgebra::Unit::new_normalize(*axis),
                std::f64::consts::PI,
            ),
        w_rad_s: t.start.w_rad_s,
    })
    .collect()
}

/// Measured residual components of the samples `0..end` (3 per magnetometer and per Sun
/// direction, 1 per lit photodiode).
fn residual_count(ctx: &Context<'_>, end: usize) -> usize {
    (0..end).map(|k| ctx.input.residual_components(k)).sum()
}

fn chi2_of(ctx: &Context<'_>, t: &Track, end: usize) -> f64 {
    // The offsets' priors are one residual each, against the parameter each adds.
    let priors = t.layout.sun_offsets + if t.layout.sun_bias { 3 } else { 0 };
    let count = residual_count(ctx, end) + priors;
    2.0 * t.cost / (count as f64 - t.layout.n() as f64).max(1.0)
}

/// One attempt of the global start: the search arc, how many candidates, how many refined, how
/// many minima carried, the arcs' growth, and whether the half-turn mirrors join.
struct Attempt {
    arc_s: f64,
    candidates: usize,
    refined: usize,
    carried: usize,
    growth: f64,
    /// Minima within this fraction of the best cost are carried on.
    cost_rel: f64,
    /// Prune by cost on arcs without the joint calibration too (their costs are dominated by the
    /// initial calibration's error, a wrong minimum can fit them as well as the true one).
    prune_uncalibrated: bool,
    /// Share of the pass from which the continuation arcs refine the calibration jointly.
    calibration_share: f64,
    /// Share of the pass from which the joint calibration refines the matrix too (before it, the
    /// refinement L is held at zero and only the bias is refined).
    refinement_share: f64,
    mirrors: bool,
}

/// Screens and refines the candidates of an attempt on its search arc; the report of the search
/// and the distinct minima.
fn search_arc(
    ctx: &Context<'_>,
    hints: &DataHints,
    at: &Attempt,
) -> Result<(SearchReport, Vec<(Track, usize)>)> {
    let s = &ctx.settings.search;
    let arc_end = end_of_arc(ctx, at.arc_s);
    let direction = Layout::MOTION;
    let screen = ctx.problem(&candidate(ctx.input, hints, 1), direction, 0, arc_end)?;
    let mut scored: Vec<(f64, Start)> = (1..=at.candidates)
        .into_par_iter()
        .map(|j| {
            let st = candidate(ctx.input, hints, j);
            let pb = FitProblem {
                q_ref: super::problem::hamilton_of(&st.q),
                ..screen.clone()
            };
            let cost = pb
                .residuals_with_count(&Context::theta0(&st, direction, None))
                .map_or(f64::INFINITY, |(r, _)| r.norm_squared());
            (cost, st)
        })
        .collect();
    scored.sort_by(|a, b| a.0.total_cmp(&b.0));
    let refine_arc = |starts: Vec<Start>| -> Vec<Track> {
        starts
            .par_iter()
            .filter_map(|st| {
                step(
                    ctx,
                    st,
                    None,
                    direction,
                    arc_end,
                    s.iterations,
                    f64::INFINITY,
                )
                .ok()
            })
            .collect()
    };
    let mut refined = refine_arc(scored.iter().take(at.refined).map(|c| c.1).collect());
    if refined.is_empty() {
        return Err(super::AttitudeError::Diverged { t_s: 0.0 });
    }
    let heads = distinct(refined.clone(), s.same_minimum_deg);
    let report = SearchReport {
        candidates: at.candidates,
        refined: refined.len(),
        same_minimum: heads[0].1,
        distinct_minima: heads.len(),
        arc_s: ctx.offsets_s[arc_end - 1],
        ..SearchReport::none(hints.rate_bound_rad_s.to_degrees())
    };
    if at.mirrors {
        refined.extend(refine_arc(
            heads
                .iter()
                .flat_map(|(t, _)| mirrors(hints, ctx.input, t))
                .collect(),
        ));
        return Ok((report, distinct(refined, s.same_minimum_deg)));
    }
    Ok((report, heads))
}

/// The search arc of an attempt, then the continuation of its minima to the whole pass.
fn attempt(
    ctx: &Context<'_>,
    hints: &DataHints,
    at: &Attempt,
) -> Result<(SearchReport, Vec<Track>)> {
    let (mut report, heads) = search_arc(ctx, hints, at)?;
    let arc_end = end_of_arc(ctx, at.arc_s);

    let tracks = prune(heads, ctx, arc_end, at.carried, at.cost_rel);
    let finals = continuation(ctx, tracks, at, &mut report)?;
    Ok((report, finals))
}

pub(super) fn global_fit(ctx: &Context<'_>, hints: &DataHints) -> Result<AttitudeFit> {
    let s = &ctx.settings.search;
    let rate_deg_s = hints.rate_bound_rad_s.to_degrees();
    let arc_s = (s.arc_turns * 360.0 / rate_deg_s).clamp(s.arc_min_s, s.arc_max_s);
    let first = Attempt {
        arc_s,
        candidates: s.candidates,
        refined: s.refined,
        carried: s.carried,
        growth: s.arc_growth,
        cost_rel: s.carry_cost_rel,
        prune_uncalibrated: true,
        calibration_share: super::search::CALIBRATION_ARC_SHARE,
        refinement_share: super::search::CALIBRATION_ARC_SHARE,
        mirrors: false,
    };
    let (mut report, mut finals) = attempt(ctx, hints, &first)?;
    report.long_pass = long_pass(ctx, &report);
    if !report.long_pass && !finals.iter().any(|t| acceptable(ctx, t)) {
        // Back off: from the first attempt's whole-pass bias, a longer search arc, twice the
        // candidates, every distinct minimum and its half-turn mirror carried, over arcs growing
        // more slowly, the bias alone refined from a tenth of the pass, the matrix too from 0.4.
        let total_s = ctx.offsets_s[ctx.offsets_s.len() - 1];
        let second = Attempt {
            arc_s: (arc_s * s.arc_growth).min(CONTINUATION_JUMP_SHARE * total_s / s.arc_growth),
            candidates: 2 * s.candidates,
            refined: 2 * s.refined,
            carried: 2 * s.refined,
            growth: s.arc_growth.sqrt(),
            cost_rel: RETRY_COST_REL,
            prune_uncalibrated: !ctx.settings.joint_calibration,
            calibration_share: RETRY_CALIBRATION_SHARE,
            refinement_share: super::search::CALIBRATION_ARC_SHARE,
            mirrors: true,
        };
        let (retry, again) = back_off(ctx, hints, second, &finals)?;
        report = SearchReport {
            retried: true,
            ..retry
        };
        finals.extend(again);
    }
    // The best acceptable minimum, else the best.
    if finals.iter().any(|t| acceptable(ctx, t)) {
        finals.retain(|t| acceptable(ctx, t));
    }
    let heads = distinct(finals, s.same_minimum_deg);
    let best = heads[0].0.clone();
    let ratio = heads.get(1).map(|(h, _)| h.cost / best.cost.max(1e-300));
    report.second_cost_ratio = ratio;
    let ambiguous = ratio.is_some_and(|r| r - 1.0 < s.ambiguous_cost_rel);
    assemble(ctx, &best, ambiguous, report)
}

/// The fit from a known start (no search): its continuation over arcs from `first_arc_s` (at most
/// the whole pass) growing by the square root of the search's growth, one minimum carried.
pub(super) fn fit_from(
    ctx: &Context<'_>,
    hints: &DataHints,
    start: Start,
    first_arc_s: f64,
) -> Result<AttitudeFit> {
    let s = &ctx.settings.search;
    let growth = s.arc_growth.sqrt();
    let total_s = ctx.offsets_s[ctx.offsets_s.len() - 1];
    let at = Attempt {
        arc_s: first_arc_s.min(total_s) / growth,
        candidates: 0,
        refined: 0,
        carried: 1,
        growth,
        cost_rel: s.carry_cost_rel,
        prune_uncalibrated: true,
        calibration_share: super::search::CALIBRATION_ARC_SHARE,
        refinement_share: super::search::CALIBRATION_ARC_SHARE,
        mirrors: false,
    };
    let layout = Layout::MOTION;
    let track = Track {
        start,
        calib: None,
        theta: Context::theta0(&start, layout, None),
        layout,
        cost: f64::INFINITY,
        iterations: 0,
        converged: false,
    };
    let mut report = SearchReport {
        known_start: true,
        ..SearchReport::none(hints.rate_bound_rad_s.to_degrees())
    };
    let finals = continuation(ctx, vec![track], &at, &mut report)?;
    let heads = distinct(finals, s.same_minimum_deg);
    assemble(ctx, &heads[0].0, false, report)
}

/// The back-off attempt, from the bias the first attempt estimated on the whole pass when it has
/// one ([`retry_bias_nt`]): its tracks are returned re-expressed with the context's initial bias.
fn back_off(
    ctx: &Context<'_>,
    hints: &DataHints,
    second: Attempt,
    finals: &[Track],
) -> Result<(SearchReport, Vec<Track>)> {
    let s = &ctx.settings.search;
    match retry_bias_nt(ctx, finals) {
        Some(bias_nt) => {
            let cal = super::MagCalibration {
                bias_nt,
                ..ctx.calibration.clone()
            };
            let rate_floor_rad_s = s.rate_floor_deg_s.to_radians();
            let hints = super::search::data_hints(ctx.input, &cal, rate_floor_rad_s)?;
            let rebiased = Context {
                input: ctx.input,
                dynamics: ctx.dynamics.clone(),
                calibration: &cal,
                settings: ctx.settings,
                offsets_s: ctx.offsets_s.clone(),
                h_max_s: ctx.h_max_s,
                inertia_body_kg_m2: ctx.inertia_body_kg_m2,
                rods0_t: ctx.rods0_t.clone(),
                whiten: ctx.whiten,
            };
            // The short arcs' costs now measure the attitude, not the initial bias error.
            let second = Attempt {
                prune_uncalibrated: true,
                ..second
            };
            let (retry, again) = attempt(&rebiased, &hints, &second)?;
            let shift = bias_nt - ctx.calibration.bias_nt;
            Ok((
                retry,
                again.into_iter().map(|t| shifted(t, &shift)).collect(),
            ))
        }
        None => attempt(ctx, hints, &second),
    }
}

/// The bias the back-off starts from: the joint estimate on the whole pass of the best minimum of
/// the first attempt with a plausible refinement (the field's turn over the pass fixes the bias
/// nearly as well at a wrong minimum, a half turn about the field, as at the true one; the initial
/// bias's error is what made the short arcs ambiguous); when the best has an implausible
/// refinement, the bias re-estimated from the initial one at its attitude with the refinement held
/// at zero. `None` without a joint
/// calibration.
fn retry_bias_nt(ctx: &Context<'_>, finals: &[Track]) -> Option<nalgebra::Vector3<f64>> {
    let n = ctx.offsets_s.len();
    let best = finals
        .iter()
        .filter(|t| t.calib.is_some())
        .min_by(|a, b| a.cost.total_cmp(&b.cost))?;
    let plausible = |t: &Track| {
        t.calib
            .as_ref()
            .is_some_and(|c| c.rows(3, 6).amax() < MAX_REFINEMENT)
    };
    let c = if plausible(best) {
        best.calib.clone()?
    } else {
        // An implausible refinement leaves the bias across the shrunk axes undetermined: start
        // from the initial bias.
        let c = DVector::zeros(9);
        let pinned = step(
            ctx,
            &best.start,
            Some(&c),
            best.layout,
            n,
            ctx.settings.max_iterations,
            PINNED_REFINEMENT_SIGMA,
        )
        .ok()?;
        pinned.calib?
    };
    Some(ctx.calibration.bias_nt + nalgebra::Vector3::new(c[0], c[1], c[2]))
}

/// Prior 1-sigma on the refinement that holds it at zero (a bias-only estimate).
const PINNED_REFINEMENT_SIGMA: f64 = 1e-6;

/// A track of a problem with the initial bias `b0 + shift` re-expressed with the initial bias `b0`.
fn shifted(mut t: Track, shift: &nalgebra::Vector3<f64>) -> Track {
    if t.layout.calib {
        let o = t.layout.n_dyn();
        for i in 0..3 {
            t.theta[o + i] += shift[i];
        }
    }
    if let Some(c) = t.calib.as_mut() {
        for i in 0..3 {
            c[i] += shift[i];
        }
    }
    t
}

/// A whole-pass misfit this many times the convergence threshold, right after an arc that fitted,
/// is a motion the model cannot carry over the pass (the one-orbit tumble: reduced chi2 155 after
/// 1.0 on the arc before), not a wrong minimum (those misfit by a few times the noise: 2.2 on the
/// steady seeds that needed the back-off).
const GROSS_MISFIT: f64 = 10.0;

/// The first attempt failed on the whole pass only because the pass is long: windows will follow
/// (enabled, the pass longer than a window), the whole pass misfits grossly, the arc before it
/// fitted within the noise.
fn long_pass(ctx: &Context<'_>, report: &SearchReport) -> bool {
    let w = &ctx.settings.windows;
    let total_s = ctx.offsets_s[ctx.offsets_s.len() - 1];
    let chi2 = &report.continuation_chi2;
    let limit = ctx.settings.chi2_converged;
    w.enabled
        && total_s > w.length_s
        && chi2.len() >= 2
        && chi2[chi2.len() - 1] > GROSS_MISFIT * limit
        && chi2[chi2.len() - 2] < limit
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
    let x0 = Context::theta0(start, layout, calib);
    let guess = Guess {
        x0,
        near_minimum: false,
    };
    let mut track = step_from(ctx, start, guess, layout, end, iters, l_sigma)?;
    if !layout.calib {
        track.calib = calib.cloned();
    }
    Ok(track)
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
fn whole_pass_layout(ctx: &Context<'_>) -> Layout {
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

/// The whole-pass parameters of a previous one-arc fit in a problem centred on its initial state
/// `start`: its rate, dipole scale, inertia corrections, time offset, photodiode offsets and Sun
/// bias where `layout` fits them (0 where the previous fit had none), and its joint calibration
/// relative to the context's (bias correction and lower-triangular refinement of the context's
/// correction matrix; 0 when they are the same).
fn theta_of(
    ctx: &Context<'_>,
    start: &Start,
    layout: Layout,
    previous: &AttitudeFit,
) -> DVector<f64> {
    let xi = &previous.xi;
    let mut x = Context::theta0(start, layout, None);
    if layout.dipole {
        x[6] = xi.dipole_scale.map_or(0.0, |s| s - 1.0);
    }
    if let (Some(i), Some(s)) = (layout.inertia_index(), xi.inertia_scale) {
        x[i] = s[0] - 1.0;
        x[i + 1] = s[1] - 1.0;
    }
    if let (Some(i), Some(dt)) = (layout.time_offset_index(), xi.time_offset_s) {
        x[i] = dt;
    }
    if let (Some(o), Some(b)) = (layout.sun_offset_index(), &xi.sun_photodiode_offsets)
        && b.len() == layout.sun_offsets
    {
        x.rows_mut(o, b.len()).copy_from_slice(b);
    }
    if let (Some(o), Some(b)) = (layout.sun_bias_index(), xi.sun_bias_orb) {
        x.rows_mut(o, 3).copy_from_slice(&b);
    }
    let c0_inv = ctx.calibration.matrix;
    if let (true, Some(c)) = (layout.calib, &previous.calibration) {
        let o = layout.n_dyn();
        let db = nalgebra::Vector3::from(c.bias_nt) - ctx.calibration.bias_nt;
        // (I + L) C0 = C: L = C C0^-1 - I, lower triangular when C was refined from C0.
        let l = nalgebra::Matrix3::from_fn(|r, k| c.correction[r][k]) * c0_inv
            - nalgebra::Matrix3::identity();
        x.fixed_rows_mut::<3>(o).copy_from(&db);
        for (m, &(r, k)) in super::problem::LOWER.iter().enumerate() {
            x[o + 3 + m] = l[(r, k)];
        }
    }
    x
}

/// A previous one-arc fit refined from its own minimum with the same or changed data (Sun
/// equations added, samples rejected, sigmas rescaled): one maximum-likelihood (whitened) solve
/// over the whole pass from the previous fit's parameters ([`theta_of`]), without the search's
/// surrogate step and the polish that follows it there, and with the damping of a solve near its
/// minimum. The minimum moves little, so the solve takes a few iterations where a refinement from
/// the bare initial state took two solves of many. A solve that stops before the iteration limit
/// without converging from a converged previous fit is at a minimum to the model's resolution (a
/// kink of the rods' play operator), as in the polish.
pub(super) fn fit_from_minimum(
    ctx: &Context<'_>,
    hints: &DataHints,
    start: Start,
    previous: &AttitudeFit,
) -> Result<AttitudeFit> {
    let ctx = &ctx.whitened();
    let n = ctx.offsets_s.len();
    let layout = whole_pass_layout(ctx);
    let guess = Guess {
        x0: theta_of(ctx, &start, layout, previous),
        near_minimum: true,
    };
    let iters = ctx.settings.max_iterations;
    let sigma = ctx.settings.refinement_sigma;
    let mut track = step_from(ctx, &start, guess, layout, n, iters, sigma)?;
    track.converged |= previous.status == FitStatus::Converged && track.iterations < iters;
    let mut report = SearchReport {
        known_start: true,
        ..SearchReport::none(hints.rate_bound_rad_s.to_degrees())
    };
    report.continuation_arcs_s.push(ctx.offsets_s[n - 1]);
    report.carried_minima.push(1);
    report.continuation_chi2.push(chi2_of(ctx, &track, n));
    assemble_polished(ctx, &track, false, report)
}

/// Carries the minima over arcs growing by `growth` until the whole pass, all in parallel,
/// dropping those that fall behind the best.
fn continuation(
    ctx: &Context<'_>,
    mut tracks: Vec<Track>,
    at: &Attempt,
    report: &mut SearchReport,
) -> Result<Vec<Track>> {
    let growth = at.growth;
    let n = ctx.offsets_s.len();
    let total_s = ctx.offsets_s[n - 1];
    let s = &ctx.settings.search;
    let mut arc = at.arc_s;
    loop {
        arc *= growth;
        if arc > CONTINUATION_JUMP_SHARE * total_s {
            arc = total_s;
        }
        let end = end_of_arc(ctx, arc);
        let last = end == n;
        let layout = if last {
            whole_pass_layout(ctx)
        } else {
            Layout {
                calib: ctx.settings.joint_calibration && arc >= at.calibration_share * total_s,
                ..Layout::MOTION
            }
        };
        let iters = if last {
            ctx.settings.max_iterations
        } else {
            s.iterations
        };
        let next: Vec<Track> = tracks
            .par_iter()
            .filter_map(|t| {
                let sigma = if last || arc >= at.refinement_share * total_s {
                    ctx.settings.refinement_sigma
                } else {
                    PINNED_REFINEMENT_SIGMA
                };
                step(ctx, &t.start, t.calib.as_ref(), layout, end, iters, sigma).ok()
            })
            .collect();
        if next.is_empty() {
            return Err(super::AttitudeError::Diverged {
                t_s: ctx.offsets_s[end - 1],
            });
        }
        // Before the whole pass (the costly arc) keep the best and one runner-up at most.
        let limit = if last || arc * growth > CONTINUATION_JUMP_SHARE * total_s {
            2
        } else {
            s.carried.max(tracks.len())
        };
        let heads = distinct(next, s.same_minimum_deg);
        report.continuation_arcs_s.push(ctx.offsets_s[end - 1]);
        report.carried_minima.push(heads.len().min(limit));
        report
            .continuation_chi2
            .push(chi2_of(ctx, &heads[0].0, end));
        if last {
            return Ok(heads.into_iter().map(|(t, _)| t).collect());
        }
        tracks = if layout.calib || at.prune_uncalibrated {
            prune(heads, ctx, end, limit, at.cost_rel)
        } else {
            heads.into_iter().take(limit).map(|(t, _)| t).collect()
        };
    }
}

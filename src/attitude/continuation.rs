//! The continuation: minima carried over arcs growing to the whole pass, all in parallel, dropping
//! those that fall behind the best; and the fit from a known start, one minimum so carried.

use rayon::prelude::*;

use super::arc::{
    Context, DataHints, Start, Track, chi2_of, step, step_abandoning, whole_pass_layout,
};
use super::finish::assemble;
use super::problem::Layout;
use super::request::{FitRequest, InitialState};
use super::{AttitudeFit, Result, SearchReport};

/// Share of the pass from which the joint calibration is switched on in the continuation.
pub(super) const CALIBRATION_ARC_SHARE: f64 = 0.4;

/// Once an arc would cover this share of the pass, the next arc is the whole pass.
pub(super) const CONTINUATION_JUMP_SHARE: f64 = 0.6;

/// A whole-pass misfit this many times the convergence threshold, right after an arc that fitted,
/// is a motion the model cannot carry over the pass (the one-orbit tumble: reduced chi2 155 after
/// 1.0 on the arc before), not a wrong minimum (those misfit by a few times the noise: 2.2 on the
/// steady seeds that needed the back-off).
pub(super) const GROSS_MISFIT: f64 = 10.0;

/// Whether windows follow a one-arc fit of the whole pass that does not fit within the noise
/// (see `fit::or_windows`).
pub(super) fn windows_can_follow(ctx: &Context<'_>) -> bool {
    let total_s = ctx.offsets_s[ctx.offsets_s.len() - 1];
    ctx.settings.windows.apply_to(total_s)
}

/// Prior 1-sigma on the refinement that holds it at zero (a bias-only estimate).
pub(super) const PINNED_REFINEMENT_SIGMA: f64 = 1e-6;

fn angle_deg(a: &Start, b: &Start) -> f64 {
    a.q.angle_to(&b.q).to_degrees()
}

/// Index of the first sample after `arc_s` seconds (at least the minimum sample count).
pub(super) fn end_of_arc(ctx: &Context<'_>, arc_s: f64) -> usize {
    let n = ctx.offsets_s.len();
    ctx.offsets_s
        .iter()
        .position(|&t| t > arc_s)
        .unwrap_or(n)
        .clamp(10.min(n), n)
}

/// Distinct minima (cluster heads by attitude at t0), sorted by cost, each with the number of
/// tracks that reached it.
pub(super) fn distinct(mut tracks: Vec<Track>, tol_deg: f64) -> Vec<(Track, usize)> {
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
pub(super) fn prune(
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

/// One attempt of the global start: the search arc, how many candidates, how many refined, how
/// many minima carried, the arcs' growth, and whether the half-turn mirrors join.
pub(super) struct Attempt {
    pub(super) arc_s: f64,
    pub(super) candidates: usize,
    pub(super) refined: usize,
    pub(super) carried: usize,
    pub(super) growth: f64,
    /// Minima within this fraction of the best cost are carried on.
    pub(super) cost_rel: f64,
    /// Prune by cost on arcs without the joint calibration too (their costs are dominated by the
    /// initial calibration's error, a wrong minimum can fit them as well as the true one).
    pub(super) prune_uncalibrated: bool,
    /// Share of the pass from which the continuation arcs refine the calibration jointly.
    pub(super) calibration_share: f64,
    /// Share of the pass from which the joint calibration refines the matrix too (before it, the
    /// refinement L is held at zero and only the bias is refined).
    pub(super) refinement_share: f64,
    pub(super) mirrors: bool,
}

/// Carries the minima over arcs growing by `growth` until the whole pass, all in parallel,
/// dropping those that fall behind the best. When windows can follow, a whole-pass solve that
/// stalls above [`GROSS_MISFIT`] times the convergence threshold is abandoned: at its rate it could
/// not come below it within ten times the iterations left ([`step_abandoning`]), and that misfit
/// sends the pass to the windows anyway.
pub(super) fn continuation(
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
        let gross = GROSS_MISFIT * ctx.settings.chi2_converged;
        let abandon = last && windows_can_follow(ctx);
        let next: Vec<Track> = tracks
            .par_iter()
            .filter_map(|t| {
                if abandon {
                    return step_abandoning(ctx, t, layout, iters, gross).ok();
                }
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

/// The fit from a known start (no search): its continuation over arcs from `first_arc_s` (at most
/// the whole pass) growing by the square root of the search's growth, one minimum carried.
fn fit_from(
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
        calibration_share: CALIBRATION_ARC_SHARE,
        refinement_share: CALIBRATION_ARC_SHARE,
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

/// One arc from a known initial state, no windows.
pub(super) fn fit_one_arc_from(
    request: &FitRequest<'_>,
    initial: &InitialState,
    first_arc_s: f64,
) -> Result<AttitudeFit> {
    let (mut ctx, hints) = Context::new(request)?;
    ctx.rods0_t = initial.rods_t.clone();
    let start = Start {
        q: initial.q_orb_to_body,
        w_rad_s: initial.w_rel_body_rad_s,
    };
    fit_from(&ctx, &hints, start, first_arc_s)
}

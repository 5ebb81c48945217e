//! The global start: candidates from a low-discrepancy set, screened on a short arc, the best
//! refined in parallel, the distinct minima carried over growing arcs to the whole pass
//! (`continuation`), and a back-off attempt when none of them fits the whole pass within the
//! noise with a plausible calibration.

use nalgebra::{DVector, Unit, UnitQuaternion, Vector3};
use rayon::prelude::*;

use super::arc::{Context, DataHints, Start, Track, chi2_of, data_hints, step};
use super::continuation::{
    Attempt, CALIBRATION_ARC_SHARE, CONTINUATION_JUMP_SHARE, GROSS_MISFIT, PINNED_REFINEMENT_SIGMA,
    continuation, distinct, end_of_arc, prune, windows_can_follow,
};
use super::finish::{assemble, assemble_polished};
use super::problem::{FitProblem, Layout};
use super::{AttitudeFit, AttitudeInput, Result, SearchReport};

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
        calibration_share: CALIBRATION_ARC_SHARE,
        refinement_share: CALIBRATION_ARC_SHARE,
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
            refinement_share: CALIBRATION_ARC_SHARE,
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
    if report.long_pass {
        // Windows follow this misfit: the one arc is kept only as their fallback, and polishing
        // a gross misfit in the maximum-likelihood cost cannot make it fit.
        return assemble_polished(&ctx.whitened(), &best, ambiguous, report);
    }
    assemble(ctx, &best, ambiguous, report)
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
            let hints = data_hints(ctx.input, &cal, rate_floor_rad_s)?;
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

/// The first attempt failed on the whole pass only because the pass is long: windows will follow
/// (enabled, the pass longer than a window), the whole pass misfits grossly, the arc before it
/// fitted within the noise.
fn long_pass(ctx: &Context<'_>, report: &SearchReport) -> bool {
    let chi2 = &report.continuation_chi2;
    let limit = ctx.settings.chi2_converged;
    windows_can_follow(ctx)
        && chi2.len() >= 2
        && chi2[chi2.len() - 1] > GROSS_MISFIT * limit
        && chi2[chi2.len() - 2] < limit
}

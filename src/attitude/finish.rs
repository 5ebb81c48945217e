//! From the candidates to the result: screening, parallel refinement, clustering of minima,
//! continuation over growing arcs, covariance, statistics.

use nalgebra::{DMatrix, DVector, Matrix3};
use num_dual::DualSVec64;
use rayon::prelude::*;

use super::problem::{FitProblem, Layout, paper_of, vec3};
use super::search::{Context, DataHints, Start, candidate, refine};
use super::{
    AttitudeFit, AttitudeSample, CalibrationEstimate, FitStatistics, FitStatus, Result,
    SearchReport, Xi,
};

/// Once an arc would cover this share of the pass, the next arc is the whole pass.
const CONTINUATION_JUMP_SHARE: f64 = 0.6;
/// Largest entry of a plausible joint refinement L of the correction matrix: real sensors' scale
/// errors and non-orthogonality are a few percent and degrees; far larger entries are the
/// degenerate minimum of a magnetically stabilised pass, where the field stays near body Z and a
/// refinement that shrinks the transverse axes fits any turn about it.
const MAX_REFINEMENT: f64 = 0.1;
/// The back-off carries every minimum within this fraction of the best cost (twice the best).
const RETRY_COST_REL: f64 = 1.0;
/// The back-off refines the calibration jointly from arcs of this share of the pass: the initial
/// calibration's error is what lets a wrong minimum fit the shorter arcs as well as the true one.
const RETRY_CALIBRATION_SHARE: f64 = 0.1;

fn percentile(v: &[f64], p: f64) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s.get(((s.len().max(1) - 1) as f64 * p).round() as usize)
        .copied()
        .unwrap_or(0.0)
}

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
struct Track {
    start: Start,
    /// Joint calibration parameters of the last arc that estimated them.
    calib: Option<DVector<f64>>,
    /// Parameters at the minimum (attitude chart re-centred on `start`).
    theta: DVector<f64>,
    layout: Layout,
    /// 1/2 |r|^2 at the minimum.
    cost: f64,
    iterations: u64,
    converged: bool,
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

/// Residual components of the samples `0..end` (3 per magnetometer and per Sun sample).
fn residual_count(ctx: &Context<'_>, end: usize) -> usize {
    let sun = |k: usize| matches!(ctx.input.sun_body.get(k), Some(Some(_)));
    (0..end)
        .map(|k| 3 * (usize::from(ctx.input.reading(k).is_some()) + usize::from(sun(k))))
        .sum()
}

fn chi2_of(ctx: &Context<'_>, t: &Track, end: usize) -> f64 {
    2.0 * t.cost / (residual_count(ctx, end) as f64 - t.layout.n() as f64).max(1.0)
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
    let direction = Layout {
        dipole: false,
        calib: false,
    };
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
            .filter_map(|st| step(ctx, st, None, direction, arc_end, s.iterations).ok())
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
        second_cost_ratio: None,
        arc_s: ctx.offsets_s[arc_end - 1],
        rate_bound_deg_s: hints.rate_bound_rad_s.to_degrees(),
        continuation_arcs_s: vec![],
        carried_minima: vec![],
        retried: false,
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
        mirrors: false,
    };
    let (mut report, mut finals) = attempt(ctx, hints, &first)?;
    if !finals.iter().any(|t| acceptable(ctx, t)) {
        // Back off: a longer search arc, twice the candidates, every distinct minimum and its
        // half-turn mirror carried, over arcs growing more slowly.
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
            mirrors: true,
        };
        let (retry, again) = attempt(ctx, hints, &second)?;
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

/// Solves one arc `0..end` from a track's start.
fn step(
    ctx: &Context<'_>,
    start: &Start,
    calib: Option<&DVector<f64>>,
    layout: Layout,
    end: usize,
    iters: u64,
) -> Result<Track> {
    let (r, x, it) = refine(ctx, start, layout, end, iters, calib)?;
    let mut theta = x;
    theta.fixed_rows_mut::<3>(0).fill(0.0); // re-centred: delta = 0 at the minimum
    let calib = if layout.calib {
        Some(theta.rows(layout.n_dyn(), 9).into_owned())
    } else {
        calib.cloned()
    };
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
        let layout = Layout {
            dipole: last && ctx.settings.fit_dipole_scale,
            calib: ctx.settings.joint_calibration
                && (last || arc >= at.calibration_share * total_s),
        };
        let iters = if last {
            ctx.settings.max_iterations
        } else {
            s.iterations
        };
        let next: Vec<Track> = tracks
            .par_iter()
            .filter_map(|t| step(ctx, &t.start, t.calib.as_ref(), layout, end, iters).ok())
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

/// Covariance of the parameters (scaled by the reduced chi-square when above 1), condition number.
fn covariance(jac: &DMatrix<f64>, chi2: f64) -> (Option<DMatrix<f64>>, f64) {
    let a = jac.tr_mul(jac);
    let d = DVector::from_fn(a.nrows(), |i, _| a[(i, i)].max(1e-300).sqrt().recip());
    let scaled = DMatrix::from_fn(a.nrows(), a.ncols(), |r, c| a[(r, c)] * d[r] * d[c]);
    let eig = scaled.clone().symmetric_eigen().eigenvalues;
    let cond = eig.max() / eig.min().max(1e-300);
    let cov = scaled.try_inverse().map(|inv| {
        DMatrix::from_fn(a.nrows(), a.ncols(), |r, c| {
            inv[(r, c)] * d[r] * d[c] * chi2.max(1.0)
        })
    });
    (cov, cond)
}

fn assemble(
    ctx: &Context<'_>,
    track: &Track,
    ambiguous: bool,
    report: SearchReport,
) -> Result<AttitudeFit> {
    let (start, theta, layout) = (&track.start, &track.theta, track.layout);
    let (iterations, converged) = (track.iterations, track.converged);
    let n = ctx.offsets_s.len();
    let pb = ctx.problem(start, layout, 0, n)?;
    let (r, down) = pb.residuals_with_count(theta)?;
    let dof = (r.len() as f64 - layout.n() as f64).max(1.0);
    let chi2 = r.norm_squared() / dof;
    let jac = pb.jacobian_matrix(theta)?;
    let (cov, condition) = covariance(&jac, chi2);
    let cov = cov.unwrap_or_else(|| DMatrix::from_element(layout.n(), layout.n(), f64::NAN));
    let (sens, rate_gradient) = pb.attitude_sensitivities(theta)?;
    let nd = layout.n_dyn();
    let cov_dyn = cov.view((0, 0), (nd, nd)).into_owned();
    let sigma_deg: Vec<f64> = sens
        .iter()
        .map(|g| {
            (g * &cov_dyn * g.transpose())
                .trace()
                .max(0.0)
                .sqrt()
                .to_degrees()
        })
        .collect();
    let traj = pb.trajectory(&theta.as_slice()[..nd])?;
    let history: Vec<AttitudeSample> = (0..n)
        .map(|k| AttitudeSample {
            time: ctx.input.times[k],
            q_orb_to_body: paper_of(&traj.q_orb_to_body[k]),
            w_rel_body_deg_s: traj.w_rel_body_rad_s[k].map(f64::to_degrees),
            sigma_deg: sigma_deg[k],
        })
        .collect();
    let (mag_deg, sun_deg) = pb.residual_angles_deg(theta)?;
    let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64).sqrt();
    let statistics = FitStatistics {
        samples: mag_deg.len(),
        sun_samples: sun_deg.len(),
        downweighted: down,
        chi2_reduced: chi2,
        residual_rms_deg: rms(&mag_deg),
        residual_q50_deg: percentile(&mag_deg, 0.5),
        residual_q99_deg: percentile(&mag_deg, 0.99),
        residual_max_deg: percentile(&mag_deg, 1.0),
        sun_residual_rms_deg: (!sun_deg.is_empty()).then(|| rms(&sun_deg)),
        iterations,
        condition,
        attitude_sigma_mean_deg: sigma_deg.iter().sum::<f64>() / n as f64,
        attitude_sigma_max_deg: percentile(&sigma_deg, 1.0),
    };
    let status = if condition > ctx.settings.max_condition || !cov[(0, 0)].is_finite() {
        FitStatus::Unobservable
    } else if ambiguous {
        FitStatus::Ambiguous
    } else if converged && chi2 < ctx.settings.chi2_converged {
        FitStatus::Converged
    } else {
        FitStatus::NotConverged
    };
    let xi = xi_of(ctx, &pb, theta, &cov, layout);
    let calibration = layout.calib.then(|| calibration_of(&pb, theta, &cov));
    let mut motion = super::analysis::analyse(ctx.input, &history, &ctx.inertia_body_kg_m2);
    let rate_var = (&rate_gradient * &cov_dyn * rate_gradient.transpose())[(0, 0)];
    motion.rate_norm_sigma_deg_s = Some(rate_var.max(0.0).sqrt().to_degrees());
    Ok(AttitudeFit {
        status,
        xi,
        calibration,
        statistics,
        search: report,
        windows: vec![],
        motion,
        history,
    })
}

fn xi_of(
    ctx: &Context<'_>,
    pb: &FitProblem<'_>,
    theta: &DVector<f64>,
    cov: &DMatrix<f64>,
    layout: Layout,
) -> Xi {
    // d(q1, q2, q3)/d(delta) by forward AD of the chart.
    let delta: Vec<DualSVec64<3>> = (0..3)
        .map(|i| DualSVec64::from_re(theta[i]).derivative(i))
        .collect();
    let q = pb.q0(&delta);
    let sign = if q[0].re < 0.0 { -1.0 } else { 1.0 };
    let g = DMatrix::from_fn(3, 3, |r, c| {
        -sign
            * q[r + 1]
                .eps
                .unwrap_generic(nalgebra::Const::<3>, nalgebra::Const::<1>)[c]
    });
    let cq = &g * cov.view((0, 0), (3, 3)) * g.transpose();
    let l = paper_of(&q.map(|c| c.re));
    let sig = |i: usize| cov[(i, i)].max(0.0).sqrt();
    let w = vec3(&[theta[3], theta[4], theta[5]]);
    Xi {
        epoch: ctx.input.times[0].to_iso8601_ms(),
        q_vec: [l[0], l[1], l[2]],
        q_vec_sigma: [0, 1, 2].map(|i| cq[(i, i)].max(0.0).sqrt()),
        q0: l[3],
        w_rel_body_deg_s: [w.x, w.y, w.z].map(f64::to_degrees),
        w_rel_body_sigma_deg_s: [3, 4, 5].map(|i| sig(i).to_degrees()),
        dipole_scale: layout.dipole.then(|| 1.0 + theta[6]),
        dipole_scale_sigma: layout.dipole.then(|| sig(6)),
    }
}

fn calibration_of(
    pb: &FitProblem<'_>,
    theta: &DVector<f64>,
    cov: &DMatrix<f64>,
) -> CalibrationEstimate {
    let (bias, l) = pb.calibration_of(theta);
    let c = (Matrix3::identity() + l) * pb.c0;
    let m = c
        .try_inverse()
        .unwrap_or_else(|| Matrix3::from_element(f64::NAN));
    let o = pb.layout.n_dyn();
    let rows = |a: &Matrix3<f64>| [0, 1, 2].map(|r| [a[(r, 0)], a[(r, 1)], a[(r, 2)]]);
    CalibrationEstimate {
        bias_nt: [bias.x, bias.y, bias.z],
        bias_sigma_nt: [0, 1, 2].map(|i| cov[(o + i, o + i)].max(0.0).sqrt()),
        correction: rows(&c),
        matrix: rows(&m),
    }
}

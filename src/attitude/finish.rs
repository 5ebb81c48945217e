//! From the candidates to the result: screening, parallel refinement, clustering of minima,
//! continuation over growing arcs, covariance, statistics.

use nalgebra::{DMatrix, DVector, Matrix3};
use num_dual::DualSVec64;
use rayon::prelude::*;

use super::problem::{FitProblem, Layout, paper_of, vec3};
use super::search::{Context, DataHints, Refined, Start, candidate, refine};
use super::{
    AttitudeFit, AttitudeSample, CalibrationEstimate, FitStatistics, FitStatus, Result,
    SearchReport, Xi,
};

/// Once an arc would cover this share of the pass, the next arc is the whole pass.
const CONTINUATION_JUMP_SHARE: f64 = 0.6;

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

/// Clusters refined starts by attitude; returns (best, starts at the best, distinct minima, ratio).
fn cluster(
    refined: &[Refined],
    tol_deg: f64,
) -> (Refined, Option<Refined>, usize, usize, Option<f64>) {
    let mut sorted: Vec<&Refined> = refined.iter().filter(|r| r.cost.is_finite()).collect();
    sorted.sort_by(|a, b| a.cost.total_cmp(&b.cost));
    let mut heads: Vec<(&Refined, usize)> = vec![];
    for r in sorted {
        match heads
            .iter_mut()
            .find(|(h, _)| angle_deg(&h.start, &r.start) < tol_deg)
        {
            Some(h) => h.1 += 1,
            None => heads.push((r, 1)),
        }
    }
    let best = heads[0].0.clone();
    let ratio = heads.get(1).map(|(h, _)| h.cost / best.cost.max(1e-300));
    let second = heads.get(1).map(|(h, _)| (*h).clone());
    (best, second, heads[0].1, heads.len(), ratio)
}

pub(super) fn global_fit(ctx: &Context<'_>, hints: &DataHints) -> Result<AttitudeFit> {
    let s = &ctx.settings.search;
    let rate_deg_s = hints.rate_bound_rad_s.to_degrees();
    let arc_s = (s.arc_turns * 360.0 / rate_deg_s).clamp(s.arc_min_s, s.arc_max_s);
    let arc_end = end_of_arc(ctx, arc_s);
    let direction = Layout {
        dipole: false,
        calib: false,
    };
    let screen = ctx.problem(&candidate(ctx.input, hints, 1), direction, 0, arc_end)?;
    let mut scored: Vec<(f64, Start)> = (1..=s.candidates)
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
    let refined: Vec<Refined> = scored[..s.refined]
        .par_iter()
        .filter_map(|(_, st)| {
            refine(ctx, st, direction, arc_end, s.iterations, None)
                .ok()
                .map(|r| r.0)
        })
        .collect();
    if refined.is_empty() {
        return Err(super::AttitudeError::Diverged { t_s: 0.0 });
    }
    let (best, second, same, distinct, ratio) = cluster(&refined, s.same_minimum_deg);
    if std::env::var_os("CALVAL_TRACE").is_some() {
        eprintln!(
            "arc {arc_s} s, rate bound {rate_deg_s} deg/s, h {} s",
            ctx.h_max_s
        );
        for r in &refined {
            eprintln!(
                "  refined cost {:.4e} conv {} q {:?} w {:?}",
                r.cost,
                r.converged,
                crate::frames::paper_components(&r.start.q),
                r.start.w_rad_s.map(f64::to_degrees)
            );
        }
    }
    let mut report = SearchReport {
        candidates: s.candidates,
        refined: refined.len(),
        same_minimum: same,
        distinct_minima: distinct,
        second_cost_ratio: ratio,
        arc_s: ctx.offsets_s[arc_end - 1],
        rate_bound_deg_s: rate_deg_s,
        continuation_arcs_s: vec![],
    };
    // The runner-up minimum of the search arc, when nearly as good, is carried to the whole pass
    // too (in parallel): two distinct minima of equal cost there make the fit ambiguous.
    let runner_up = second.filter(|_| ratio.is_some_and(|r| r < 1.0 + s.ambiguous_cost_rel));
    let mut report_b = report.clone();
    let (main, other) = rayon::join(
        || continuation(ctx, best.start, arc_s, &mut report),
        || runner_up.map(|r| continuation(ctx, r.start, arc_s, &mut report_b)),
    );
    let (start, theta, layout, iterations, converged, cost) = main?;
    let mut ambiguous = false;
    report.second_cost_ratio = None;
    if let Some(Ok(b)) = other {
        let distinct = angle_deg(&start, &b.0) > s.same_minimum_deg;
        let ratio_final = b.5 / cost.max(1e-300);
        if distinct {
            report.second_cost_ratio = Some(ratio_final);
            report_b.second_cost_ratio = Some(1.0 / ratio_final);
        }
        ambiguous = distinct && (ratio_final - 1.0).abs() < s.ambiguous_cost_rel;
        if distinct && ratio_final < 1.0 {
            let (start, theta, layout, iterations, converged, _) = b;
            return assemble(
                ctx, &start, &theta, layout, iterations, converged, ambiguous, report_b,
            );
        }
    }
    assemble(
        ctx, &start, &theta, layout, iterations, converged, ambiguous, report,
    )
}

type Continued = (Start, DVector<f64>, Layout, u64, bool, f64);

/// Carries a minimum over arcs growing by `arc_growth` until the whole pass.
fn continuation(
    ctx: &Context<'_>,
    mut start: Start,
    arc_s: f64,
    report: &mut SearchReport,
) -> Result<Continued> {
    let n = ctx.offsets_s.len();
    let total_s = ctx.offsets_s[n - 1];
    let mut arc = arc_s;
    let mut calib: Option<DVector<f64>> = None;
    loop {
        arc *= ctx.settings.search.arc_growth;
        if arc > CONTINUATION_JUMP_SHARE * total_s {
            arc = total_s;
        }
        let end = end_of_arc(ctx, arc);
        let last = end == n;
        let joint = ctx.settings.joint_calibration
            && (last || arc >= super::search::CALIBRATION_ARC_SHARE * total_s);
        let layout = Layout {
            dipole: last && ctx.settings.fit_dipole_scale,
            calib: joint,
        };
        let iters = if last {
            ctx.settings.max_iterations
        } else {
            ctx.settings.search.iterations
        };
        let (r, x, it) = refine(ctx, &start, layout, end, iters, calib.as_ref())?;
        report.continuation_arcs_s.push(ctx.offsets_s[end - 1]);
        if std::env::var_os("CALVAL_TRACE").is_some() {
            eprintln!(
                "  arc {arc} s: cost {:.4e} q {:?} w {:?}",
                r.cost,
                crate::frames::paper_components(&r.start.q),
                r.start.w_rad_s.map(f64::to_degrees)
            );
        }
        start = r.start;
        if joint {
            calib = Some(x.rows(layout.n_dyn(), 9).into_owned());
        }
        if last {
            // Re-centred parameters: delta = 0 at the minimum.
            let mut theta = x;
            theta.fixed_rows_mut::<3>(0).fill(0.0);
            return Ok((start, theta, layout, it, r.converged, r.cost));
        }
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

#[allow(clippy::too_many_arguments)]
fn assemble(
    ctx: &Context<'_>,
    start: &Start,
    theta: &DVector<f64>,
    layout: Layout,
    iterations: u64,
    converged: bool,
    ambiguous: bool,
    report: SearchReport,
) -> Result<AttitudeFit> {
    let n = ctx.offsets_s.len();
    let pb = ctx.problem(start, layout, 0, n)?;
    let (r, down) = pb.residuals_with_count(theta)?;
    let dof = (r.len() as f64 - layout.n() as f64).max(1.0);
    let chi2 = r.norm_squared() / dof;
    let jac = pb.jacobian_matrix(theta)?;
    let (cov, condition) = covariance(&jac, chi2);
    let cov = cov.unwrap_or_else(|| DMatrix::from_element(layout.n(), layout.n(), f64::NAN));
    let sens = pb.attitude_sensitivities(theta)?;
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
    let motion = super::analysis::analyse(ctx.input, &history, &ctx.inertia_body_kg_m2);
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

//! From a minimum of an arc over the whole pass to the result: the polish in the
//! maximum-likelihood cost, covariance, attitude sigmas, statistics, status; and the refinement of
//! a previous one-arc fit from its own minimum.

use crate::dynamics::jet::Jet;
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use super::arc::{Context, DataHints, Guess, Start, Track, chi2_of, step_from, whole_pass_layout};
use super::problem::{FitProblem, Layout, Sensitivities, unit_of, vec3};
use super::{
    AttitudeFit, AttitudeSample, CalibrationEstimate, FitStatistics, FitStatus, Minimum, Result,
    SearchReport, Xi,
};

fn percentile(v: &[f64], p: f64) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s.get(((s.len().max(1) - 1) as f64 * p).round() as usize)
        .copied()
        .unwrap_or(0.0)
}

/// Covariance of the parameters from `J^T J` (scaled by the reduced chi-square when above 1),
/// condition number.
fn covariance(a: &DMatrix<f64>, chi2: f64) -> (Option<DMatrix<f64>>, f64) {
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

/// The minimum of the maximum-likelihood cost near the search's: with the joint calibration, the
/// search weighs the vector residual in body axes with the sensor's sigma, a surrogate whose noise
/// term shrinks with the correction and so pulls the refinement to shrink the axes across the field
/// (on the steady pass 1-2 % and up to 0.3 deg of attitude, many sigmas, whatever the noise draw);
/// the estimate is refined from there with the residual in the sensor's axes (`FitProblem::whiten`).
fn polished(ctx: &Context<'_>, track: &Track) -> Result<Track> {
    if !track.layout.calib {
        return Ok(track.clone());
    }
    // From the surrogate's minimum, every parameter as it left it: near the maximum-likelihood
    // minimum, so with the damping of a solve near its minimum.
    let guess = Guess {
        x0: track.theta.clone(),
        near_minimum: true,
        abandon_chi2: None,
    };
    let mut t = step_from(
        ctx,
        &track.start,
        guess,
        track.layout,
        ctx.offsets_s.len(),
        ctx.settings.max_iterations,
        ctx.settings.refinement_sigma,
    )?;
    // Stopped before the iteration limit without converging: no damping lowers the cost from
    // there (a kink of the rods' play operator, where the one-sided Jacobian stalls the solver),
    // a minimum to the model's resolution when the search's minimum was one.
    t.converged |= track.converged && t.iterations < ctx.settings.max_iterations;
    Ok(t)
}

/// The fit of a track of the search's surrogate cost: polished in the maximum-likelihood cost,
/// then as [`assemble_polished`].
pub(super) fn assemble(
    ctx: &Context<'_>,
    track: &Track,
    ambiguous: bool,
    report: SearchReport,
) -> Result<AttitudeFit> {
    let ctx = &ctx.whitened();
    assemble_polished(ctx, &polished(ctx, track)?, ambiguous, report)
}

/// The fit of a track at a minimum of the maximum-likelihood cost (`ctx` whitened): covariance,
/// attitude sigmas, history, statistics, status (without the covariance, the sigmas unknown,
/// when `FitSettings::covariance` is off).
pub(super) fn assemble_polished(
    ctx: &Context<'_>,
    track: &Track,
    ambiguous: bool,
    report: SearchReport,
) -> Result<AttitudeFit> {
    let (start, theta, layout) = (&track.start, &track.theta, track.layout);
    let (iterations, converged) = (track.iterations, track.converged);
    let n = ctx.offsets_s.len();
    let pb = whole_pass_problem(ctx, start, layout, theta)?;
    let (r, down) = pb.residuals_with_count(theta)?;
    // A photodiode bound has a residual row but is no measurement: not a degree of freedom.
    let dof = (pb.measured_components() as f64 - layout.n() as f64).max(1.0);
    let chi2 = r.norm_squared() / dof;
    let (cov, condition, sensitivities) = uncertainty(ctx, &pb, theta, &r, chi2)?;
    let nd = layout.n_dyn();
    let cov_dyn = cov.view((0, 0), (nd, nd)).into_owned();
    // the sensitivities hold the motion's derivatives: read, then dropped
    let (sigma_deg, rate_sigma_deg_s) = motion_sigmas_deg(sensitivities, &cov_dyn, n);
    let traj = pb.motion(theta)?;
    let history: Vec<AttitudeSample> = (0..n)
        .map(|k| AttitudeSample {
            time: ctx.input.times[k],
            q_orb_to_body: unit_of(&traj.q_orb_to_body[k]),
            w_rel_body_rad_s: vec3(&traj.w_rel_body_rad_s[k]),
            sigma_deg: sigma_deg[k],
        })
        .collect();
    let (mag_deg, sun_deg) = pb.residual_angles_deg(theta)?;
    let photodiodes = pb.photodiode_residuals(theta)?;
    let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64).sqrt();
    let statistics = FitStatistics {
        samples: mag_deg.len(),
        sun_samples: sun_deg.len() - photodiodes.equations,
        sun_photodiode_equations: photodiodes.equations,
        sun_photodiode_bounds_violated: photodiodes.bounds_violated,
        downweighted: down,
        chi2_reduced: chi2,
        residual_rms_deg: rms(&mag_deg),
        residual_q50_deg: percentile(&mag_deg, 0.5),
        residual_q99_deg: percentile(&mag_deg, 0.99),
        residual_max_deg: percentile(&mag_deg, 1.0),
        sun_residual_rms_deg: (!sun_deg.is_empty()).then(|| rms(&sun_deg)),
        sun_photodiode_residual_rms_sigma: photodiodes.rms_sigma(),
        iterations,
        condition,
        attitude_sigma_mean_deg: sigma_deg.iter().sum::<f64>() / n as f64,
        attitude_sigma_max_deg: percentile(&sigma_deg, 1.0),
        sigma_inflation: 1.0,
        rejected: 0,
    };
    let unobservable = condition > ctx.settings.max_condition || !cov[(0, 0)].is_finite();
    let status = if ctx.settings.covariance && unobservable {
        FitStatus::Unobservable
    } else {
        status_of(ctx, ambiguous, converged, chi2)
    };
    let xi = xi_of(ctx, &pb, theta, &cov, layout);
    let calibration = layout.calib.then(|| calibration_of(&pb, theta, &cov));
    let period = ctx.settings.oscillation_period;
    let mut motion = super::analysis::analyse(ctx.input, &history, &ctx.inertia_body_kg_m2, period);
    motion.rate_norm_sigma_deg_s = rate_sigma_deg_s;
    Ok(AttitudeFit {
        status,
        xi,
        calibration,
        statistics,
        search: report,
        windows: vec![],
        windowing: None,
        arcs: vec![],
        motion,
        history,
        window_minima: vec![],
    })
}

/// The problem of the whole pass from `start`, its motion at the minimum `theta` propagated once
/// with its derivatives when the covariance's normal equations will follow the residuals.
fn whole_pass_problem<'a>(
    ctx: &'a Context<'_>,
    start: &Start,
    layout: Layout,
    theta: &DVector<f64>,
) -> Result<FitProblem<'a>> {
    let pb = ctx.problem(start, layout, 0, ctx.offsets_s.len())?;
    if ctx.settings.covariance {
        pb.expect_normal_equations(theta);
    }
    Ok(pb)
}

/// The covariance of the unknowns at the minimum `theta` (residuals `r`, reduced chi-square
/// `chi2`), its condition number and the per-sample sensitivities; all unknown (NaN, NaN, none)
/// with `FitSettings::covariance` off.
fn uncertainty(
    ctx: &Context<'_>,
    pb: &FitProblem<'_>,
    theta: &DVector<f64>,
    r: &DVector<f64>,
    chi2: f64,
) -> Result<(DMatrix<f64>, f64, Option<Sensitivities>)> {
    let n = pb.layout.n();
    let unknown = || DMatrix::from_element(n, n, f64::NAN);
    if !ctx.settings.covariance {
        return Ok((unknown(), f64::NAN, None));
    }
    let (normal, sensitivities) = pb.normal_equations_with(theta, r, true)?;
    let sensitivities = sensitivities.ok_or(super::AttitudeError::Diverged { t_s: 0.0 })?;
    let (cov, condition) = covariance(&normal.jtj, chi2);
    Ok((cov.unwrap_or_else(unknown), condition, Some(sensitivities)))
}

/// The 1-sigma attitude uncertainty of each sample, deg: the root of the trace of `G P G^T`, `G`
/// the sample's attitude sensitivity to the dynamic unknowns and `P` their covariance; and the
/// 1-sigma of the mean relative rate norm, deg/s, from its gradient the same way; unknown (NaN for
/// each of the `n` samples, none for the rate) without sensitivities.
fn motion_sigmas_deg(
    sens: Option<Sensitivities>,
    cov_dyn: &DMatrix<f64>,
    n: usize,
) -> (Vec<f64>, Option<f64>) {
    let Some(sens) = sens else {
        return (vec![f64::NAN; n], None);
    };
    let attitude = (0..sens.len())
        .map(|i| {
            let g = sens.attitude(i);
            (&g * cov_dyn * g.transpose())
                .trace()
                .max(0.0)
                .sqrt()
                .to_degrees()
        })
        .collect();
    let rate = sens.rate();
    let rate_var = (&rate * cov_dyn * rate.transpose())[(0, 0)];
    (attitude, Some(rate_var.max(0.0).sqrt().to_degrees()))
}

/// The status of an observable fit: ambiguous, converged within the noise, or not converged.
fn status_of(ctx: &Context<'_>, ambiguous: bool, converged: bool, chi2: f64) -> FitStatus {
    if ambiguous {
        FitStatus::Ambiguous
    } else if converged && chi2 < ctx.settings.chi2_converged {
        FitStatus::Converged
    } else {
        FitStatus::NotConverged
    }
}

fn xi_of(
    ctx: &Context<'_>,
    pb: &FitProblem<'_>,
    theta: &DVector<f64>,
    cov: &DMatrix<f64>,
    layout: Layout,
) -> Xi {
    // d(q1, q2, q3)/d(delta) by forward AD of the chart.
    let delta: Vec<Jet<3>> = (0..3).map(|i| Jet::variable(theta[i], i)).collect();
    let q = pb.q0(&delta);
    let sign = if q[0].re < 0.0 { -1.0 } else { 1.0 };
    let g = DMatrix::from_fn(3, 3, |r, c| -sign * q[r + 1].eps[c]);
    let cq = &g * cov.view((0, 0), (3, 3)) * g.transpose();
    let sig = |i: usize| std_dev(cov[(i, i)]);
    Xi {
        epoch: ctx.input.times[0],
        q_orb_to_body: unit_of(&q.map(|c| c.re)),
        q_vec_sigma: [0, 1, 2].map(|i| std_dev(cq[(i, i)])),
        w_rel_body_rad_s: vec3(&[theta[3], theta[4], theta[5]]),
        w_rel_body_sigma_rad_s: vec3(&[sig(3), sig(4), sig(5)]),
        dipole_scale: layout.dipole.then(|| 1.0 + theta[6]),
        dipole_scale_sigma: layout.dipole.then(|| sig(6)),
        inertia_scale: layout
            .inertia_index()
            .map(|i| [1.0 + theta[i], 1.0 + theta[i + 1]]),
        inertia_scale_sigma: layout.inertia_index().map(|i| [sig(i), sig(i + 1)]),
        time_offset_s: layout.time_offset_index().map(|i| theta[i]),
        time_offset_sigma_s: layout.time_offset_index().map(sig),
        sun_photodiode_offsets: layout
            .sun_offset_index()
            .map(|o| (o..o + layout.sun_offsets).map(|i| theta[i]).collect()),
        sun_photodiode_offsets_sigma: layout
            .sun_offset_index()
            .map(|o| (o..o + layout.sun_offsets).map(sig).collect()),
        sun_bias_orb: layout
            .sun_bias_index()
            .map(|o| vec3(&[theta[o], theta[o + 1], theta[o + 2]])),
        sun_bias_orb_sigma: layout
            .sun_bias_index()
            .map(|o| vec3(&[sig(o), sig(o + 1), sig(o + 2)])),
    }
}

/// The standard deviation of a variance: a round-off negative one is zero, an unknown (NaN) one
/// stays unknown (no covariance, or none could be inverted).
fn std_dev(variance: f64) -> f64 {
    if variance.is_nan() {
        f64::NAN
    } else {
        variance.max(0.0).sqrt()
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
    // dC = dL C0: var(C_rk) = sum_j var(L_rj) C0_jk^2 over the lower-triangular L
    let mut var_l = Matrix3::zeros();
    for (i, &(r, c)) in super::problem::LOWER.iter().enumerate() {
        let v = cov[(o + 3 + i, o + 3 + i)];
        var_l[(r, c)] = if v.is_nan() { v } else { v.max(0.0) };
    }
    let sigma_c = Matrix3::from_fn(|r, k| {
        (0..3)
            .map(|j| var_l[(r, j)] * pb.c0[(j, k)].powi(2))
            .sum::<f64>()
            .sqrt()
    });
    CalibrationEstimate {
        correction_sigma: sigma_c,
        bias_nt: bias,
        bias_sigma_nt: Vector3::from_fn(|i, _| std_dev(cov[(o + i, o + i)])),
        correction: c,
        matrix: m,
    }
}

/// The whole-pass parameters of a previous one-arc fit in a problem centred on its initial state
/// `start`: its rate, dipole scale, inertia corrections, time offset, photodiode offsets and Sun
/// bias where `layout` fits them (0 where the previous fit had none), and its joint calibration
/// relative to the context's (bias correction and lower-triangular refinement of the context's
/// correction matrix; 0 when they are the same).
fn theta_of(ctx: &Context<'_>, start: &Start, layout: Layout, previous: &Minimum) -> DVector<f64> {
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
        x.fixed_rows_mut::<3>(o).copy_from(&b);
    }
    let c0_inv = ctx.calibration.matrix;
    if let (true, Some(c)) = (layout.calib, &previous.calibration) {
        let o = layout.n_dyn();
        let db = c.bias_nt - ctx.calibration.bias_nt;
        // (I + L) C0 = C: L = C C0^-1 - I, lower triangular when C was refined from C0.
        let l = c.correction * c0_inv - nalgebra::Matrix3::identity();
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
    previous: &Minimum,
) -> Result<AttitudeFit> {
    let ctx = &ctx.whitened();
    let n = ctx.offsets_s.len();
    let layout = whole_pass_layout(ctx);
    let guess = Guess {
        x0: theta_of(ctx, &start, layout, previous),
        near_minimum: true,
        abandon_chi2: None,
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

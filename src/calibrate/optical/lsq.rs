//! Linear least squares with linear inequality constraints, solved as a quadratic programme in
//! clarabel and polished on the active set.
//!
//! ```text
//! minimise |X x - y|^2   subject to   c_i . x <= b_i   (i = 1..k)
//! ```
//!
//! The problem is scaled before it reaches the solver (columns of X to unit norm, y to unit norm,
//! constraint rows to unit norm) so that clarabel's tolerances mean the same thing for counts of a few
//! thousand and for fractions. After the interior-point solve the constraints whose scaled slack is
//! below [`ACTIVE_SLACK_ABS`] are taken as active and the equality-constrained problem on that set is
//! solved directly (the KKT system), which removes the interior-point's residual offset; the polished
//! point is kept only when it is feasible.
//!
//! Uncertainties are those of the unconstrained problem at the solution: `s^2 (X^T X)^-1` with
//! `s^2 = RSS / (n - m)`; the active constraints are reported beside them.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus,
};
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// Scaled slack below which a constraint counts as active.
pub const ACTIVE_SLACK_ABS: f64 = 1e-7;
/// Interior-point tolerances (gap and feasibility) of the scaled problem; clarabel's 1e-8 defaults
/// leave about 1e-7 relative error on a small non-negative least squares.
pub const SOLVER_TOL_ABS: f64 = 1e-10;
/// Largest number of interior-point iterations.
pub const SOLVER_MAX_ITER: u32 = 200;
/// Feasibility slack allowed on a polished point, in units of the constraint's bound scale.
const POLISH_FEASIBILITY_REL: f64 = 1e-9;

/// How a fit ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FitStatus {
    /// Solved to the tolerances.
    Converged,
    /// Solved to clarabel's reduced tolerances.
    AlmostConverged,
    /// The iteration limit was reached; the estimate is the last iterate.
    MaxIterations,
    /// The data do not determine every parameter (too few samples, a column of zeros, a singular
    /// normal matrix); the estimate is not meaningful.
    Unobservable,
    /// The solver stopped on a numerical problem or found the constraints infeasible.
    SolverFailed,
}

impl FitStatus {
    /// True for [`FitStatus::Converged`] and [`FitStatus::AlmostConverged`].
    pub fn is_usable(&self) -> bool {
        matches!(self, FitStatus::Converged | FitStatus::AlmostConverged)
    }
}

/// One constraint `coeffs . x <= bound`, with a name for the report.
#[derive(Debug, Clone, PartialEq)]
pub struct Constraint {
    /// Row of coefficients, one per parameter.
    pub coeffs: Vec<f64>,
    /// Right-hand side.
    pub bound: f64,
    /// Name shown when the constraint is active (e.g. `dark >= 0`).
    pub name: &'static str,
}

/// The solution of a constrained least squares.
#[derive(Debug, Clone, PartialEq)]
pub struct LsqSolution {
    /// Parameters (None when unobservable: fewer samples than parameters).
    pub x: Option<DVector<f64>>,
    /// Covariance of the unconstrained problem at the solution, `s^2 (X^T X)^-1` (`None` when
    /// unobservable or with no degrees of freedom left).
    pub covariance: Option<DMatrix<f64>>,
    /// Residual RMS, in the units of y (None when unobservable).
    pub residual_rms: Option<f64>,
    /// Names of the active constraints.
    pub active: Vec<&'static str>,
    /// How the solve ended.
    pub status: FitStatus,
}

impl LsqSolution {
    /// Parameter `j` (None when unobservable or not finite).
    pub fn value(&self, j: usize) -> Option<f64> {
        self.x.as_ref().map(|x| x[j]).filter(|v| v.is_finite())
    }

    /// The 1-sigma uncertainty of parameter `j` (None without a covariance).
    pub fn sigma(&self, j: usize) -> Option<f64> {
        self.covariance
            .as_ref()
            .map(|c| c[(j, j)].max(0.0).sqrt())
            .filter(|s| s.is_finite())
    }

    fn unobservable() -> Self {
        Self {
            x: None,
            covariance: None,
            residual_rms: None,
            active: vec![],
            status: FitStatus::Unobservable,
        }
    }
}

/// Solves `min |X x - y|^2` subject to `constraints`; `design` is n x m with n >= m.
pub fn solve(design: &DMatrix<f64>, y: &DVector<f64>, constraints: &[Constraint]) -> LsqSolution {
    let (n, m) = design.shape();
    let normal = design.transpose() * design;
    let rhs = design.transpose() * y;
    let col_norm = DVector::from_iterator(m, (0..m).map(|j| normal[(j, j)].sqrt()));
    let y_norm = y.norm();
    if n < m || col_norm.iter().any(|c| !(c.is_finite() && *c > 0.0)) || !y_norm.is_finite() {
        return LsqSolution::unobservable();
    }
    if normal.clone().cholesky().is_none() {
        return LsqSolution::unobservable();
    }
    let y_scale = if y_norm > 0.0 { y_norm } else { 1.0 };
    // Scaled variables w_j = x_j col_norm_j / y_scale.
    let to_x = |w: &DVector<f64>| w.component_div(&col_norm) * y_scale;
    let p = DMatrix::from_fn(m, m, |i, j| normal[(i, j)] / (col_norm[i] * col_norm[j]));
    let q = DVector::from_fn(m, |i, _| -rhs[i] / (col_norm[i] * y_scale));
    let rows: Vec<(DVector<f64>, f64)> = constraints
        .iter()
        .map(|c| {
            let a = DVector::from_fn(m, |j, _| {
                c.coeffs.get(j).copied().unwrap_or(0.0) / col_norm[j]
            });
            let b = c.bound / y_scale;
            let norm = a.norm().max(f64::MIN_POSITIVE);
            (a / norm, b / norm)
        })
        .collect();
    let (w, status) = interior_point(&p, &q, &rows);
    let slack: Vec<f64> = rows.iter().map(|(a, b)| b - a.dot(&w)).collect();
    let active_idx: Vec<usize> = (0..rows.len())
        .filter(|&i| slack[i] < ACTIVE_SLACK_ABS)
        .collect();
    let w = polish(&p, &q, &rows, &active_idx).unwrap_or(w);
    let x = to_x(&w);
    let residual = design * &x - y;
    let rss = residual.norm_squared();
    let dof = n.saturating_sub(m);
    let covariance = (dof > 0)
        .then(|| normal.clone().try_inverse())
        .flatten()
        .map(|inv| inv * (rss / dof as f64));
    LsqSolution {
        x: Some(x),
        covariance,
        residual_rms: Some((rss / n as f64).sqrt()),
        active: active_idx.iter().map(|&i| constraints[i].name).collect(),
        status,
    }
}

/// The scaled QP `min 1/2 w'Pw + q'w, A w <= b` in clarabel; the last iterate and the status.
fn interior_point(
    p: &DMatrix<f64>,
    q: &DVector<f64>,
    rows: &[(DVector<f64>, f64)],
) -> (DVector<f64>, FitStatus) {
    let m = p.nrows();
    if rows.is_empty() {
        return match p.clone().cholesky() {
            Some(ch) => (ch.solve(&(-q)), FitStatus::Converged),
            None => (DVector::zeros(m), FitStatus::Unobservable),
        };
    }
    let (mut pi, mut pj, mut pv) = (vec![], vec![], vec![]);
    for j in 0..m {
        for i in 0..=j {
            pi.push(i);
            pj.push(j);
            pv.push(p[(i, j)]);
        }
    }
    let p_csc = CscMatrix::new_from_triplets(m, m, pi, pj, pv);
    let (mut ai, mut aj, mut av) = (vec![], vec![], vec![]);
    for (r, (a, _)) in rows.iter().enumerate() {
        for j in 0..m {
            ai.push(r);
            aj.push(j);
            av.push(a[j]);
        }
    }
    let a_csc = CscMatrix::new_from_triplets(rows.len(), m, ai, aj, av);
    let b: Vec<f64> = rows.iter().map(|(_, b)| *b).collect();
    let cones = [NonnegativeConeT(rows.len())];
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(SOLVER_MAX_ITER)
        .tol_gap_abs(SOLVER_TOL_ABS)
        .tol_gap_rel(SOLVER_TOL_ABS)
        .tol_feas(SOLVER_TOL_ABS)
        .tol_ktratio(1e-8)
        .build();
    let Ok(settings) = settings else {
        return (DVector::zeros(m), FitStatus::SolverFailed);
    };
    let Ok(mut solver) = DefaultSolver::new(&p_csc, q.as_slice(), &a_csc, &b, &cones, settings)
    else {
        return (DVector::zeros(m), FitStatus::SolverFailed);
    };
    solver.solve();
    let status = match solver.solution.status {
        SolverStatus::Solved => FitStatus::Converged,
        SolverStatus::AlmostSolved => FitStatus::AlmostConverged,
        SolverStatus::MaxIterations | SolverStatus::MaxTime => FitStatus::MaxIterations,
        _ => FitStatus::SolverFailed,
    };
    (DVector::from_column_slice(&solver.solution.x), status)
}

/// The minimiser with the `active` constraints as equalities (KKT system), when it is feasible for
/// all constraints.
fn polish(
    p: &DMatrix<f64>,
    q: &DVector<f64>,
    rows: &[(DVector<f64>, f64)],
    active: &[usize],
) -> Option<DVector<f64>> {
    let m = p.nrows();
    let k = active.len();
    let mut kkt = DMatrix::zeros(m + k, m + k);
    kkt.view_mut((0, 0), (m, m)).copy_from(p);
    let mut rhs = DVector::zeros(m + k);
    rhs.rows_mut(0, m).copy_from(&(-q));
    for (r, &i) in active.iter().enumerate() {
        for j in 0..m {
            kkt[(m + r, j)] = rows[i].0[j];
            kkt[(j, m + r)] = rows[i].0[j];
        }
        rhs[m + r] = rows[i].1;
    }
    let sol = kkt.lu().solve(&rhs)?;
    let w = sol.rows(0, m).into_owned();
    let feasible = rows
        .iter()
        .all(|(a, b)| a.dot(&w) <= b + POLISH_FEASIBILITY_REL * (1.0 + b.abs()));
    // P w + q + A' lambda = 0: the multipliers of active inequality constraints must be
    // non-negative, else the active set is wrong.
    let multipliers_ok = (0..k).all(|r| sol[m + r] >= -POLISH_FEASIBILITY_REL);
    (feasible && multipliers_ok && w.iter().all(|v| v.is_finite())).then_some(w)
}

#[cfg(test)]
mod tests {
    use super::*;

    const X_TOL_REL: f64 = 1e-9; // polished solution of an exact problem

    fn line_data() -> (DMatrix<f64>, DVector<f64>) {
        // y = 3 + 2 t exactly.
        let t: Vec<f64> = (0..20).map(|k| f64::from(k) * 0.1).collect();
        let x = DMatrix::from_fn(20, 2, |i, j| if j == 0 { 1.0 } else { t[i] });
        let y = DVector::from_fn(20, |i, _| 3.0 + 2.0 * t[i]);
        (x, y)
    }

    #[test]
    fn unconstrained_fit_is_exact() {
        let (x, y) = line_data();
        let c = [Constraint {
            coeffs: vec![-1.0, 0.0],
            bound: 0.0,
            name: "a >= 0",
        }];
        let s = solve(&x, &y, &c);
        assert!(s.status.is_usable());
        assert!((s.value(0).unwrap() - 3.0).abs() < X_TOL_REL * 3.0);
        assert!((s.value(1).unwrap() - 2.0).abs() < X_TOL_REL * 2.0);
        assert!(s.active.is_empty());
    }

    #[test]
    fn active_bound_is_met_exactly_and_reported() {
        let (x, y) = line_data();
        // Slope at most 1.5: the fit sits on the bound.
        let c = [Constraint {
            coeffs: vec![0.0, 1.0],
            bound: 1.5,
            name: "b <= 1.5",
        }];
        let s = solve(&x, &y, &c);
        assert!(s.status.is_usable());
        assert!((s.value(1).unwrap() - 1.5).abs() < X_TOL_REL);
        assert_eq!(s.active, vec!["b <= 1.5"]);
        // Best intercept for slope 1.5: mean(y - 1.5 t) = 3 + 0.5 mean(t).
        assert!((s.value(0).unwrap() - (3.0 + 0.5 * 0.95)).abs() < 1e-8);
    }

    #[test]
    fn zero_column_is_unobservable() {
        let x = DMatrix::from_fn(10, 2, |_, j| if j == 0 { 1.0 } else { 0.0 });
        let y = DVector::from_element(10, 1.0);
        assert_eq!(solve(&x, &y, &[]).status, FitStatus::Unobservable);
    }
}

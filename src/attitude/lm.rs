//! A Levenberg-Marquardt trust-region solver for nonlinear least squares, written against argmin's
//! [`Solver`] trait (argmin 0.11 has none).
//!
//! Minimises 1/2 |r(x)|^2. Each iteration takes the Jacobian J at x and solves
//! (J^T J + lambda D) h = -J^T r with Marquardt's scaling D = diag(J^T J); a step is accepted when
//! the gain ratio rho = (actual decrease) / (decrease predicted by the linear model) is positive,
//! and lambda is updated by Nielsen's rule (lambda *= max(1/3, 1 - (2 rho - 1)^3) on success,
//! lambda *= nu, nu *= 2 on failure). Termination: relative cost decrease below `cost_tol_rel`, or
//! a step below `step_tol_rel` of the parameters, or a damping that cannot produce a decrease.
//!
//! # References
//! Madsen, Nielsen and Tingleff, "Methods for non-linear least squares problems" (2004),
//! algorithm 3.16.

use argmin::core::{
    Error, IterState, Jacobian, KV, Operator, Problem, Solver, State, TerminationReason,
    TerminationStatus,
};
use nalgebra::{DMatrix, DVector};

/// The iteration state the solver uses.
pub type LmState = IterState<DVector<f64>, (), DMatrix<f64>, (), DVector<f64>, f64>;

/// Levenberg-Marquardt settings and internal state.
#[derive(Debug, Clone)]
pub struct LevenbergMarquardt {
    /// Stop when the relative cost decrease of an accepted step is below this.
    pub cost_tol_rel: f64,
    /// Stop when |h| < step_tol_rel (|x| + step_tol_rel).
    pub step_tol_rel: f64,
    /// Initial damping relative to the largest diagonal of J^T J.
    pub tau: f64,
    /// Trials per iteration before giving up.
    pub max_trials: usize,
    lambda: f64,
    nu: f64,
    done: Option<TerminationReason>,
}

impl LevenbergMarquardt {
    /// A solver with the given cost tolerance (step tolerance 1e-10, tau 1e-3, 12 trials).
    pub fn new(cost_tol_rel: f64) -> Self {
        Self {
            cost_tol_rel,
            step_tol_rel: 1e-10,
            tau: 1e-3,
            max_trials: 12,
            lambda: -1.0,
            nu: 2.0,
            done: None,
        }
    }
}

fn half_sq(r: &DVector<f64>) -> f64 {
    0.5 * r.norm_squared()
}

impl<O> Solver<O, LmState> for LevenbergMarquardt
where
    O: Operator<Param = DVector<f64>, Output = DVector<f64>>
        + Jacobian<Param = DVector<f64>, Jacobian = DMatrix<f64>>,
{
    fn name(&self) -> &str {
        "Levenberg-Marquardt"
    }

    fn init(
        &mut self,
        problem: &mut Problem<O>,
        state: LmState,
    ) -> Result<(LmState, Option<KV>), Error> {
        let x = state
            .get_param()
            .cloned()
            .ok_or_else(|| Error::msg("Levenberg-Marquardt: no initial parameters"))?;
        let r = problem.apply(&x)?;
        let cost = half_sq(&r);
        Ok((state.param(x).residuals(r).cost(cost), None))
    }

    fn next_iter(
        &mut self,
        problem: &mut Problem<O>,
        state: LmState,
    ) -> Result<(LmState, Option<KV>), Error> {
        let x = state
            .get_param()
            .cloned()
            .ok_or_else(|| Error::msg("no parameters"))?;
        let r = state
            .get_residuals()
            .cloned()
            .ok_or_else(|| Error::msg("no residuals"))?;
        let cost = state.get_cost();
        let j = problem.jacobian(&x)?;
        let a = j.tr_mul(&j);
        let g = j.tr_mul(&r);
        let diag = DVector::from_fn(a.nrows(), |i, _| a[(i, i)].max(1e-30));
        if self.lambda < 0.0 {
            self.lambda = self.tau; // Marquardt scaling: the damping is relative to diag(J^T J)
        }
        for _ in 0..self.max_trials {
            let mut damped = a.clone();
            for i in 0..a.nrows() {
                damped[(i, i)] += self.lambda * diag[i];
            }
            let Some(chol) = damped.cholesky() else {
                self.lambda *= self.nu;
                self.nu *= 2.0;
                continue;
            };
            let h = -chol.solve(&g);
            if h.norm() < self.step_tol_rel * (x.norm() + self.step_tol_rel) {
                self.done = Some(TerminationReason::SolverConverged);
                return Ok((state.param(x).residuals(r).cost(cost), None));
            }
            let x_new = &x + &h;
            let trial = problem
                .apply(&x_new)
                .ok()
                .filter(|r| r.iter().all(|v| v.is_finite()));
            let predicted = 0.5 * h.dot(&(h.component_mul(&diag) * self.lambda - &g));
            if let Some(r_new) = trial {
                let cost_new = half_sq(&r_new);
                let rho = (cost - cost_new) / predicted.max(1e-300);
                if rho > 0.0 && cost_new < cost {
                    self.lambda *= (1.0 - (2.0 * rho - 1.0).powi(3)).max(1.0 / 3.0);
                    self.nu = 2.0;
                    if (cost - cost_new) < self.cost_tol_rel * cost {
                        self.done = Some(TerminationReason::SolverConverged);
                    }
                    return Ok((state.param(x_new).residuals(r_new).cost(cost_new), None));
                }
            }
            self.lambda *= self.nu;
            self.nu *= 2.0;
        }
        // No decrease at any damping: x is a minimum to working precision.
        self.done = Some(TerminationReason::SolverConverged);
        Ok((state.param(x).residuals(r).cost(cost), None))
    }

    fn terminate(&mut self, _state: &LmState) -> TerminationStatus {
        match self.done.clone() {
            Some(reason) => TerminationStatus::Terminated(reason),
            None => TerminationStatus::NotTerminated,
        }
    }
}

/// The outcome of one solve.
#[derive(Debug, Clone)]
pub struct LmOutcome {
    /// Final parameters.
    pub x: DVector<f64>,
    /// Final cost 1/2 |r|^2.
    pub cost: f64,
    /// Iterations.
    pub iterations: u64,
    /// True when a convergence test stopped the solver (not the iteration limit).
    pub converged: bool,
}

/// Runs the solver from `x0` for at most `max_iters` iterations.
pub fn solve<O>(
    problem: O,
    x0: DVector<f64>,
    max_iters: u64,
    cost_tol_rel: f64,
) -> Result<LmOutcome, Error>
where
    O: Operator<Param = DVector<f64>, Output = DVector<f64>>
        + Jacobian<Param = DVector<f64>, Jacobian = DMatrix<f64>>,
{
    let solver = LevenbergMarquardt::new(cost_tol_rel);
    let res = argmin::core::Executor::new(problem, solver)
        .configure(|s| s.param(x0).max_iters(max_iters))
        .run()?;
    let state = res.state();
    let converged = matches!(
        state.get_termination_status(),
        TerminationStatus::Terminated(TerminationReason::SolverConverged)
    );
    Ok(LmOutcome {
        x: state
            .get_best_param()
            .or(state.get_param())
            .cloned()
            .ok_or_else(|| Error::msg("no parameters"))?,
        cost: state.get_best_cost(),
        iterations: state.get_iter(),
        converged,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rosenbrock as least squares: r = (10 (y - x^2), 1 - x).
    struct Rosenbrock;
    impl Operator for Rosenbrock {
        type Param = DVector<f64>;
        type Output = DVector<f64>;
        fn apply(&self, p: &DVector<f64>) -> Result<DVector<f64>, Error> {
            Ok(DVector::from_vec(vec![
                10.0 * (p[1] - p[0] * p[0]),
                1.0 - p[0],
            ]))
        }
    }
    impl Jacobian for Rosenbrock {
        type Param = DVector<f64>;
        type Jacobian = DMatrix<f64>;
        fn jacobian(&self, p: &DVector<f64>) -> Result<DMatrix<f64>, Error> {
            Ok(DMatrix::from_row_slice(
                2,
                2,
                &[-20.0 * p[0], 10.0, -1.0, 0.0],
            ))
        }
    }

    const SOLUTION_TOL: f64 = 1e-6; // Rosenbrock minimum (1, 1) to a cost tolerance of 1e-14

    #[test]
    fn finds_the_rosenbrock_minimum_from_the_classic_start() {
        let out = solve(Rosenbrock, DVector::from_vec(vec![-1.2, 1.0]), 200, 1e-14).unwrap();
        assert!(out.converged);
        assert!(
            (out.x[0] - 1.0).abs() < SOLUTION_TOL && (out.x[1] - 1.0).abs() < SOLUTION_TOL,
            "{:?}",
            out.x
        );
    }
}

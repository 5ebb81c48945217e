//! A Levenberg-Marquardt least-squares solver written against argmin's [`Solver`] trait (argmin 0.11
//! has none).
//!
//! Minimises `F(x) = |r(x)|^2` for a problem that implements argmin's [`Operator`] (the residual
//! vector `r`) and [`NormalEquations`] (`J^T J` and `J^T r`, `J = dr/dx`: from argmin's
//! [`Jacobian`](argmin::core::Jacobian) through [`Normal::of_jacobian`], or accumulated without forming `J`, which for a
//! long pass is the largest allocation). Each iteration solves the damped normal equations
//!
//! ```text
//! (J^T J + mu D) dx = -J^T r,      D = diag(J^T J)  (Marquardt's scaling, floored)
//! ```
//!
//! and accepts the step when the cost drops; the damping `mu` follows Nielsen's gain-ratio rule
//! (shrink by `max(1/3, 1 - (2 rho - 1)^3)` after a good step, double repeatedly after a bad one).
//! The scaling by `diag(J^T J)` makes the steps invariant to the units of each parameter.
//!
//! Termination: [`TerminationReason::SolverConverged`] when the relative cost decrease of an accepted
//! step is below `cost_tol_rel` or the step is below `step_tol_rel` of the parameter norm (plus one
//! unit), `SolverExit("no_decrease")` when no damping gives a decrease, `SolverExit("stalled")` when
//! an [`LevenbergMarquardt::abandon_above`] cost is out of reach at the rate the cost falls, and
//! argmin's `MaxItersReached` otherwise.
//!
//! # References
//! K. Madsen, H. B. Nielsen, O. Tingleff, "Methods for non-linear least squares problems", DTU 2004,
//! section 3.2 (damping update eq. 3.16).

use argmin::core::{
    Error, IterState, KV, Operator, Problem, Solver, State, TerminationReason, TerminationStatus,
};
use nalgebra::{DMatrix, DVector};

/// The normal equations of the linearised problem at a point.
#[derive(Debug, Clone)]
pub struct Normal {
    /// `J^T J`.
    pub jtj: DMatrix<f64>,
    /// `J^T r`.
    pub jtr: DVector<f64>,
    /// The Frobenius norm of `J`, `sqrt(trace(J^T J))`.
    pub j_norm: f64,
}

impl Normal {
    /// Empty normal equations of `n` parameters, to [`Self::add_rows`] to.
    pub fn zeros(n: usize) -> Self {
        Self {
            jtj: DMatrix::zeros(n, n),
            jtr: DVector::zeros(n),
            j_norm: 0.0,
        }
    }

    /// Adds the Jacobian rows `rows` (each of `n` columns) with their residuals `r`. Only the
    /// non-zero entries of a row are visited (the rows of a residual block touch few of the
    /// parameters) and only the upper triangle of `J^T J` is accumulated: [`Self::finish`]
    /// mirrors it and takes the square root of the norm. `nz` is scratch space.
    pub fn add_rows(
        &mut self,
        rows: &nalgebra::DMatrixView<'_, f64>,
        r: &nalgebra::DVectorView<'_, f64>,
        nz: &mut Vec<(usize, f64)>,
    ) {
        for k in 0..rows.nrows() {
            nz.clear();
            nz.extend(
                rows.row(k)
                    .iter()
                    .enumerate()
                    .filter(|(_, v)| **v != 0.0)
                    .map(|(c, v)| (c, *v)),
            );
            for (i, &(a, va)) in nz.iter().enumerate() {
                self.jtr[a] += va * r[k];
                self.j_norm += va * va;
                for &(b, vb) in &nz[i..] {
                    self.jtj[(a, b)] += va * vb;
                }
            }
        }
    }

    /// The sum of two accumulations of [`Self::add_rows`] (of disjoint rows of one Jacobian).
    pub fn plus(mut self, other: Self) -> Self {
        self.jtj += other.jtj;
        self.jtr += other.jtr;
        self.j_norm += other.j_norm;
        self
    }

    /// The equations [`Self::add_rows`] accumulated: `J^T J` made symmetric from its upper
    /// triangle, `|J|` from its square.
    pub fn finish(mut self) -> Self {
        self.jtj.fill_lower_triangle_with_upper_triangle();
        self.j_norm = self.j_norm.sqrt();
        self
    }

    /// The normal equations of a Jacobian `j` and residuals `r`.
    pub fn of_jacobian(j: &DMatrix<f64>, r: &DVector<f64>) -> Self {
        Self {
            jtj: j.tr_mul(j),
            jtr: j.tr_mul(r),
            j_norm: j.norm(),
        }
    }
}

/// A least-squares problem that gives its normal equations at `x`, where its residuals are `r`.
pub trait NormalEquations {
    /// `J^T J`, `J^T r` and `|J|` at `x`.
    ///
    /// # Errors
    /// When the problem cannot be evaluated at `x`.
    fn normal_equations(&self, x: &DVector<f64>, r: &DVector<f64>) -> Result<Normal, Error>;

    /// Told before the residuals at `x` are asked for when the normal equations there are likely
    /// to follow: a problem whose residuals and Jacobian share one costly evaluation may make it
    /// once for both. It must not change what either returns. Default: nothing.
    fn expect_normal_equations(&self, _x: &DVector<f64>) {}
}

/// The argmin state used by [`LevenbergMarquardt`].
pub type LmState = IterState<DVector<f64>, (), DMatrix<f64>, (), DVector<f64>, f64>;

/// Levenberg-Marquardt with Marquardt scaling and Nielsen's damping update.
#[derive(Debug, Clone)]
pub struct LevenbergMarquardt {
    /// Initial damping relative to the largest diagonal of `J^T J` scaling (default 1e-3).
    pub mu_init: f64,
    /// Converged when an accepted step lowers the cost by less than this fraction (default 1e-12).
    pub cost_tol_rel: f64,
    /// Converged when `|dx| < step_tol_rel (|x| + 1)` (default 1e-10).
    pub step_tol_rel: f64,
    /// Largest number of damping increases tried within one iteration (default 30).
    pub max_damping_tries: u32,
    /// A cost the caller needs to come below (none by default): the run is abandoned, not
    /// converged, once [`STALLED_STEPS`] accepted steps in a row each lowered the cost so little
    /// that at that rate it would take more than [`STALL_FACTOR`] times the iterations left to
    /// come below it.
    pub abandon_above: Option<f64>,
    mu: f64,
    nu: f64,
    stalled: u32,
    done: Option<TerminationReason>,
}

/// Accepted steps in a row that must each be out of reach of [`LevenbergMarquardt::abandon_above`]
/// before a run is abandoned (one slow step may precede a faster one once the damping falls).
pub const STALLED_STEPS: u32 = 3;

/// How many times the iterations left a stalled run would need, at its last step's rate of
/// decrease, to come below [`LevenbergMarquardt::abandon_above`].
pub const STALL_FACTOR: f64 = 10.0;

/// Iterations the cost needs to fall from `cost_new` to `target`, falling by the factor
/// `cost_new / cost` per iteration (infinite when it does not fall).
fn iterations_to_reach(cost: f64, cost_new: f64, target: f64) -> f64 {
    let rate = (cost / cost_new).ln();
    if rate > 0.0 {
        (cost_new / target).ln() / rate
    } else {
        f64::INFINITY
    }
}

impl LevenbergMarquardt {
    /// The default solver with another relative cost tolerance.
    pub fn with_cost_tol_rel(cost_tol_rel: f64) -> Self {
        Self {
            cost_tol_rel,
            ..Self::default()
        }
    }
}

impl Default for LevenbergMarquardt {
    fn default() -> Self {
        Self {
            mu_init: 1e-3,
            cost_tol_rel: 1e-12,
            step_tol_rel: 1e-10,
            max_damping_tries: 30,
            abandon_above: None,
            mu: 1e-3,
            nu: 2.0,
            stalled: 0,
            done: None,
        }
    }
}

/// Floor of the scaling diagonal relative to its largest entry, so that a parameter the data do not
/// constrain still gets a finite, damped step.
const DIAG_FLOOR_REL: f64 = 1e-12;

impl LevenbergMarquardt {
    /// True when even the (barely damped) Gauss-Newton step would lower the cost by less than
    /// `cost_tol_rel`: the current point is a minimum to the requested precision (this is what ends
    /// a warm-started run at once).
    fn at_minimum(
        &self,
        jtj: &DMatrix<f64>,
        diag: &DVector<f64>,
        g: &DVector<f64>,
        cost: f64,
    ) -> bool {
        let mut a = jtj.clone();
        for i in 0..a.nrows() {
            a[(i, i)] += DIAG_FLOOR_REL * diag[i];
        }
        a.cholesky()
            .is_some_and(|chol| g.dot(&chol.solve(g)) <= self.cost_tol_rel * cost)
    }
}

impl LevenbergMarquardt {
    /// After an accepted step from `cost` to `cost_new`: whether [`Self::abandon_above`] has now
    /// been out of reach for [`STALLED_STEPS`] steps in a row.
    fn out_of_reach(&mut self, state: &LmState, cost: f64, cost_new: f64) -> bool {
        let Some(target) = self.abandon_above.filter(|&t| cost_new > t) else {
            self.stalled = 0;
            return false;
        };
        // This step is iteration `get_iter()`; the iterations after it are the ones left.
        let left = state.get_max_iters().saturating_sub(state.get_iter() + 1) as f64;
        if iterations_to_reach(cost, cost_new, target) > STALL_FACTOR * left {
            self.stalled += 1;
        } else {
            self.stalled = 0;
        }
        self.stalled >= STALLED_STEPS
    }
}

fn cost_of(r: &DVector<f64>) -> f64 {
    r.norm_squared()
}

/// [`NormalEquations::expect_normal_equations`] of the problem at `x`, counted by argmin.
fn expect_normal_equations<O: NormalEquations>(
    problem: &mut Problem<O>,
    x: &DVector<f64>,
) -> Result<(), Error> {
    problem.problem("expect_count", |p| {
        p.expect_normal_equations(x);
        Ok(())
    })
}

impl<O> Solver<O, LmState> for LevenbergMarquardt
where
    O: Operator<Param = DVector<f64>, Output = DVector<f64>> + NormalEquations,
{
    fn name(&self) -> &str {
        "Levenberg-Marquardt"
    }

    fn init(
        &mut self,
        problem: &mut Problem<O>,
        mut state: LmState,
    ) -> Result<(LmState, Option<KV>), Error> {
        let x0 = state
            .take_param()
            .ok_or_else(|| Error::msg("Levenberg-Marquardt needs an initial parameter vector"))?;
        // the first iteration starts with the normal equations here
        expect_normal_equations(problem, &x0)?;
        let r0 = problem.apply(&x0)?;
        let cost = cost_of(&r0);
        if !cost.is_finite() {
            return Err(Error::msg(
                "Levenberg-Marquardt: the initial cost is not finite",
            ));
        }
        self.mu = self.mu_init;
        self.nu = 2.0;
        self.stalled = 0;
        self.done = None;
        Ok((state.param(x0).residuals(r0).cost(cost), None))
    }

    fn next_iter(
        &mut self,
        problem: &mut Problem<O>,
        mut state: LmState,
    ) -> Result<(LmState, Option<KV>), Error> {
        let x = state
            .take_param()
            .ok_or_else(|| Error::msg("LM: no parameter"))?;
        let r = state
            .take_residuals()
            .ok_or_else(|| Error::msg("LM: no residuals"))?;
        let cost = cost_of(&r);
        let Normal {
            jtj,
            jtr: g,
            j_norm,
        } = problem.problem("normal_equations_count", |p| p.normal_equations(&x, &r))?;
        let d_max = jtj.diagonal().max().max(f64::MIN_POSITIVE);
        let diag = jtj.diagonal().map(|d| d.max(DIAG_FLOOR_REL * d_max));
        if self.at_minimum(&jtj, &diag, &g, cost) {
            self.done = Some(TerminationReason::SolverConverged);
            return Ok((state.param(x).residuals(r).cost(cost), None));
        }
        for _ in 0..self.max_damping_tries {
            let mut a = jtj.clone();
            for i in 0..a.nrows() {
                a[(i, i)] += self.mu * diag[i];
            }
            let Some(chol) = a.cholesky() else {
                self.mu *= self.nu;
                self.nu *= 2.0;
                continue;
            };
            let dx = -chol.solve(&g);
            let x_new = &x + &dx;
            // Predicted decrease of the linear model: dx^T (mu D dx - g) (Madsen et al. eq. 3.14).
            let predicted = dx.dot(&(dx.component_mul(&diag) * self.mu - &g));
            let small_step = dx.norm() <= self.step_tol_rel * (x.norm() + 1.0);
            // An accepted step is followed by the normal equations at it unless it ends the run:
            // by its size, or by a decrease that the linear model already puts under the tolerance.
            if !small_step && predicted > self.cost_tol_rel * cost {
                expect_normal_equations(problem, &x_new)?;
            }
            let r_new = problem.apply(&x_new)?;
            let cost_new = cost_of(&r_new);
            let rho = (cost - cost_new) / predicted.max(f64::MIN_POSITIVE);
            if cost_new.is_finite() && cost_new < cost && rho > 0.0 {
                self.mu *= (1.0 - (2.0 * rho - 1.0).powi(3)).max(1.0 / 3.0);
                self.nu = 2.0;
                let small_cost = (cost - cost_new) <= self.cost_tol_rel * cost;
                if small_cost || small_step {
                    self.done = Some(TerminationReason::SolverConverged);
                } else if self.out_of_reach(&state, cost, cost_new) {
                    self.done = Some(TerminationReason::SolverExit("stalled".into()));
                }
                return Ok((state.param(x_new).residuals(r_new).cost(cost_new), None));
            }
            self.mu *= self.nu;
            self.nu *= 2.0;
        }
        // No damping lowers the cost: at a minimum to round-off, or the problem is degenerate.
        let gradient_small = g.norm() <= 1e-9 * (cost.sqrt() * j_norm + f64::MIN_POSITIVE);
        self.done = Some(if gradient_small {
            TerminationReason::SolverConverged
        } else {
            TerminationReason::SolverExit("no_decrease".into())
        });
        Ok((state.param(x).residuals(r).cost(cost), None))
    }

    fn terminate(&mut self, _state: &LmState) -> TerminationStatus {
        match &self.done {
            Some(reason) => TerminationStatus::Terminated(reason.clone()),
            None => TerminationStatus::NotTerminated,
        }
    }
}

/// The outcome of [`solve`].
#[derive(Debug, Clone)]
pub struct LmOutcome {
    /// The best parameters found.
    pub param: DVector<f64>,
    /// Their cost `|r|^2`.
    pub cost: f64,
    /// Iterations taken.
    pub iterations: u64,
    /// True when the solver reported convergence.
    pub converged: bool,
}

/// Runs [`LevenbergMarquardt`] from `x0` for at most `max_iterations` iterations.
pub fn solve<O>(
    problem: O,
    solver: LevenbergMarquardt,
    x0: DVector<f64>,
    max_iterations: u64,
) -> Result<LmOutcome, Error>
where
    O: Operator<Param = DVector<f64>, Output = DVector<f64>> + NormalEquations,
{
    let result = argmin::core::Executor::new(problem, solver)
        .configure(|s| s.param(x0).max_iters(max_iterations))
        .timer(false)
        .run()?;
    let state = result.state();
    let param = state
        .get_best_param()
        .or(state.get_param())
        .cloned()
        .ok_or_else(|| Error::msg("LM: no parameter in the final state"))?;
    Ok(LmOutcome {
        param,
        cost: state.get_best_cost(),
        iterations: state.get_iter(),
        converged: matches!(
            state.get_termination_reason(),
            Some(TerminationReason::SolverConverged)
        ),
    })
}

#[cfg(test)]
#[path = "lm_tests.rs"]
mod tests;

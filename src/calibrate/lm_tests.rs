use super::*;
use argmin::core::Jacobian;

/// Rosenbrock as residuals: r = (10 (y - x^2), 1 - x), minimum (1, 1).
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

impl NormalEquations for Rosenbrock {
    fn normal_equations(&self, p: &DVector<f64>, r: &DVector<f64>) -> Result<Normal, Error> {
        Ok(Normal::of_jacobian(&self.jacobian(p)?, r))
    }
}

#[test]
fn finds_the_rosenbrock_minimum() {
    const PARAM_TOL: f64 = 1e-8; // zero-residual problem: converges to round-off
    let out = solve(
        Rosenbrock,
        LevenbergMarquardt::default(),
        DVector::from_vec(vec![-1.2, 1.0]),
        200,
    )
    .unwrap();
    assert!(out.converged);
    assert!((out.param[0] - 1.0).abs() < PARAM_TOL, "{}", out.param);
    assert!((out.param[1] - 1.0).abs() < PARAM_TOL, "{}", out.param);
}

/// r = (x^10, 100): the cost x^20 + 1e4 falls ever more slowly towards its floor 1e4.
struct Floored;

impl Operator for Floored {
    type Param = DVector<f64>;
    type Output = DVector<f64>;
    fn apply(&self, p: &DVector<f64>) -> Result<DVector<f64>, Error> {
        Ok(DVector::from_vec(vec![p[0].powi(10), 100.0]))
    }
}

impl NormalEquations for Floored {
    fn normal_equations(&self, p: &DVector<f64>, r: &DVector<f64>) -> Result<Normal, Error> {
        let j = DMatrix::from_row_slice(2, 1, &[10.0 * p[0].powi(9), 0.0]);
        Ok(Normal::of_jacobian(&j, r))
    }
}

fn floored(abandon_above: Option<f64>) -> LmOutcome {
    let solver = LevenbergMarquardt {
        abandon_above,
        ..LevenbergMarquardt::default()
    };
    solve(Floored, solver, DVector::from_vec(vec![2.0]), 400).unwrap()
}

#[test]
fn a_cost_out_of_reach_abandons_the_run_and_one_within_reach_does_not() {
    const FLOOR: f64 = 1e4;
    let free = floored(None);
    let reachable = floored(Some(2.0 * FLOOR));
    let out_of_reach = floored(Some(0.5 * FLOOR));
    // Without a target the run ends once a step lowers the cost by less than 1e-12 of it.
    assert!(free.converged, "{free:?}");
    // A target above the floor is reached: the run is not abandoned, and ends as the free one.
    assert!(reachable.converged, "{reachable:?}");
    assert_eq!(reachable.iterations, free.iterations);
    // Below the floor: abandoned, not converged, once three steps in a row could not reach it
    // within ten times the iterations left, before the free run ends.
    assert!(!out_of_reach.converged, "{out_of_reach:?}");
    assert!(out_of_reach.cost > reachable.cost);
    assert!(
        out_of_reach.iterations < free.iterations,
        "{out_of_reach:?} {free:?}"
    );
    assert!(out_of_reach.iterations > u64::from(STALLED_STEPS));
}

#[test]
fn iterations_to_reach_a_cost_follow_its_rate_of_decrease() {
    const TOL: f64 = 1e-12;
    // Halving per iteration, 1024 -> 1 takes ten iterations after the step to 1024.
    assert!((iterations_to_reach(2048.0, 1024.0, 1.0) - 10.0).abs() < TOL);
    assert!(iterations_to_reach(5.0, 5.0, 1.0).is_infinite());
    assert!(iterations_to_reach(8.0, 4.0, 5.0) < 0.0);
}

//! Adaptive Dormand-Prince 5(4) integrator with FSAL and dense output, over a fixed-size state.
//!
//! # Method
//! The 7-stage embedded pair of Dormand and Prince (1980), advanced with the 5th-order solution
//! (local extrapolation), error estimated by the difference with the 4th-order one, and the last
//! stage reused as the first of the next step (FSAL). Outputs at requested times are sampled from
//! the standard 4th-order continuous extension (Hairer, Norsett and Wanner's `dopri5` CONTD5); the
//! step sequence does not depend on the output times.
//!
//! Error control: err = sqrt(mean_i (e_i / (tol_abs + tol_rel max(|x_i|, |x_new_i|)))^2); a step is
//! accepted when err <= 1, and the next step is h 0.9 err^(-1/5), bounded to [0.2 h, 5 h] and to
//! `max_step_s`.
//!
//! # Non-ODE state
//! [`StepSystem::accept_step`] runs after every accepted step (after the outputs inside that step
//! were sampled), so a system can project its state (renormalise a quaternion) and update state
//! that is not integrated (hysteresis rods, see [`crate::dynamics`]).
//!
//! # References
//! - Dormand and Prince, "A family of embedded Runge-Kutta formulae", J. Comput. Appl. Math. 6
//!   (1980).
//! - Hairer, Norsett and Wanner, "Solving Ordinary Differential Equations I", 2nd ed., section II.4
//!   (Table 5.2 and the dense output of section II.6), and their Fortran code `dopri5.f`.

use nalgebra::SVector;
use thiserror::Error;

/// Errors of this module.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum IntegratorError {
    /// Output times must be finite, sorted and not before the start.
    #[error("output time {index} ({t_s} s) is not finite, before t0 = {t0_s} s, or out of order")]
    BadOutputTime {
        /// Index of the offending time.
        index: usize,
        /// The time, s.
        t_s: f64,
        /// Start time, s.
        t0_s: f64,
    },
    /// Settings out of range.
    #[error("integrator setting {name} = {value} is out of range")]
    BadSetting {
        /// Setting name.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// The step size fell below the resolution of the time axis.
    #[error("step size {h_s} s at t = {t_s} s is too small")]
    StepTooSmall {
        /// Time, s.
        t_s: f64,
        /// Step, s.
        h_s: f64,
    },
    /// The derivative or the state became NaN or infinite.
    #[error("state not finite at t = {t_s} s")]
    NotFinite {
        /// Time, s.
        t_s: f64,
    },
    /// More steps than allowed.
    #[error("more than {max_steps} steps before t = {t_s} s")]
    TooManySteps {
        /// The limit.
        max_steps: usize,
        /// Time reached, s.
        t_s: f64,
    },
}

/// Result alias of this module.
pub type Result<T> = std::result::Result<T, IntegratorError>;

/// Error-control settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dopri5Settings {
    /// Relative tolerance per component.
    pub tol_rel: f64,
    /// Absolute tolerance per component (in the state's units).
    pub tol_abs: f64,
    /// Largest step, s.
    pub max_step_s: f64,
    /// Largest number of attempted steps.
    pub max_steps: usize,
}

impl Dopri5Settings {
    /// Checks every field is finite and positive.
    pub fn validate(&self) -> Result<()> {
        for (name, value) in [
            ("tol_rel", self.tol_rel),
            ("tol_abs", self.tol_abs),
            ("max_step_s", self.max_step_s),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(IntegratorError::BadSetting { name, value });
            }
        }
        if self.max_steps == 0 {
            return Err(IntegratorError::BadSetting {
                name: "max_steps",
                value: 0.0,
            });
        }
        Ok(())
    }
}

/// A system x' = f(t, x) with optional non-ODE state updated at accepted step ends.
pub trait StepSystem<const N: usize> {
    /// The derivative at `t_s`.
    fn derivative(&self, t_s: f64, x: &SVector<f64, N>) -> SVector<f64, N>;

    /// Called once per accepted step with its end time and state, after the outputs inside the step
    /// were sampled. May project `x`; the FSAL derivative is kept, so a projection must be tiny.
    fn accept_step(&mut self, _t_s: f64, _x: &mut SVector<f64, N>) {}
}

/// Counters of one integration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct IntegrationStats {
    /// Accepted steps.
    pub accepted: usize,
    /// Rejected steps.
    pub rejected: usize,
    /// Derivative evaluations.
    pub evaluations: usize,
}

// Butcher tableau (Hairer et al., Table II.5.2).
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const B1: f64 = 35.0 / 384.0;
const B3: f64 = 500.0 / 1113.0;
const B4: f64 = 125.0 / 192.0;
const B5: f64 = -2187.0 / 6784.0;
const B6: f64 = 11.0 / 84.0;
// Error coefficients b - b_hat.
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
// Dense output (dopri5.f, CONTD5).
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

/// One attempted step: the 5th-order solution, its derivative (FSAL), the scaled error and the
/// dense-output coefficients.
struct Step<const N: usize> {
    x_new: SVector<f64, N>,
    f_new: SVector<f64, N>,
    err: f64,
    dense: [SVector<f64, N>; 5],
}

fn attempt<const N: usize, S: StepSystem<N>>(
    sys: &S,
    t: f64,
    x: &SVector<f64, N>,
    k1: &SVector<f64, N>,
    h: f64,
    settings: &Dopri5Settings,
) -> Step<N> {
    let k2 = sys.derivative(t + C2 * h, &(x + k1 * (h * A21)));
    let k3 = sys.derivative(t + C3 * h, &(x + (k1 * A31 + k2 * A32) * h));
    let k4 = sys.derivative(t + C4 * h, &(x + (k1 * A41 + k2 * A42 + k3 * A43) * h));
    let k5 = sys.derivative(
        t + C5 * h,
        &(x + (k1 * A51 + k2 * A52 + k3 * A53 + k4 * A54) * h),
    );
    let k6 = sys.derivative(
        t + h,
        &(x + (k1 * A61 + k2 * A62 + k3 * A63 + k4 * A64 + k5 * A65) * h),
    );
    let x_new = x + (k1 * B1 + k3 * B3 + k4 * B4 + k5 * B5 + k6 * B6) * h;
    let k7 = sys.derivative(t + h, &x_new);
    let e = (k1 * E1 + k3 * E3 + k4 * E4 + k5 * E5 + k6 * E6 + k7 * E7) * h;
    let mut sum = 0.0;
    for i in 0..N {
        let scale = settings.tol_abs + settings.tol_rel * x[i].abs().max(x_new[i].abs());
        sum += (e[i] / scale).powi(2);
    }
    let diff = x_new - x;
    let bspl = k1 * h - diff;
    let dense = [
        *x,
        diff,
        bspl,
        diff - k7 * h - bspl,
        (k1 * D1 + k3 * D3 + k4 * D4 + k5 * D5 + k6 * D6 + k7 * D7) * h,
    ];
    Step {
        x_new,
        f_new: k7,
        err: (sum / N as f64).sqrt(),
        dense,
    }
}

/// The continuous extension at fraction `theta` in [0, 1] of a step.
fn interpolate<const N: usize>(dense: &[SVector<f64, N>; 5], theta: f64) -> SVector<f64, N> {
    let theta1 = 1.0 - theta;
    dense[0] + (dense[1] + (dense[2] + (dense[3] + dense[4] * theta1) * theta) * theta1) * theta
}

/// Checks that output times are finite, sorted and not before `t0_s`.
pub fn check_output_times(t0_s: f64, output_times_s: &[f64]) -> Result<()> {
    let mut previous = t0_s;
    for (index, &t_s) in output_times_s.iter().enumerate() {
        if !t_s.is_finite() || t_s < previous {
            return Err(IntegratorError::BadOutputTime { index, t_s, t0_s });
        }
        previous = t_s;
    }
    Ok(())
}

/// Initial step: 1 % of the ratio of state to derivative scales (Hairer et al. II.4), bounded.
fn initial_step<const N: usize>(
    x: &SVector<f64, N>,
    f: &SVector<f64, N>,
    settings: &Dopri5Settings,
) -> f64 {
    let (mut d0, mut d1) = (0.0, 0.0);
    for i in 0..N {
        let scale = settings.tol_abs + settings.tol_rel * x[i].abs();
        d0 += (x[i] / scale).powi(2);
        d1 += (f[i] / scale).powi(2);
    }
    let h = if d0 < 1e-10 || d1 < 1e-10 {
        1e-6
    } else {
        0.01 * (d0 / d1).sqrt()
    };
    h.min(settings.max_step_s)
}

/// Refuses a further step once `settings.max_steps` were tried (accepted or rejected); `t_s` the
/// time reached, s.
fn check_step_budget(stats: &IntegrationStats, settings: &Dopri5Settings, t_s: f64) -> Result<()> {
    if stats.accepted + stats.rejected >= settings.max_steps {
        return Err(IntegratorError::TooManySteps {
            max_steps: settings.max_steps,
            t_s,
        });
    }
    Ok(())
}

/// The step to try from `t` (s) with the proposed `h` (s), bounded by the largest step, and
/// whether it is the last: it lands exactly on the last output `t_end` (s), never leaving a sliver
/// step just before it. A step too small for the time's precision is an error.
fn step_to_try(h: f64, t: f64, t_end: f64, settings: &Dopri5Settings) -> Result<(f64, bool)> {
    // Land exactly on the last output; never take a sliver step just before it.
    let remaining = t_end - t;
    let mut h = h.min(settings.max_step_s);
    let last_step = h > 0.99 * remaining;
    if last_step {
        h = remaining;
    }
    if h <= 1e-14 * t.abs().max(1.0) {
        return Err(IntegratorError::StepTooSmall { t_s: t, h_s: h });
    }
    Ok((h, last_step))
}

/// Integrates from (`t0_s`, `x0`) through every time of `output_times_s` (sorted, >= t0), calling
/// `on_output(sys, t, x)` at each one, in order; outputs at t0 are given x0 itself.
pub fn integrate<const N: usize, S: StepSystem<N>>(
    sys: &mut S,
    t0_s: f64,
    x0: SVector<f64, N>,
    output_times_s: &[f64],
    settings: &Dopri5Settings,
    mut on_output: impl FnMut(&S, f64, &SVector<f64, N>),
) -> Result<IntegrationStats> {
    settings.validate()?;
    check_output_times(t0_s, output_times_s)?;
    let mut stats = IntegrationStats::default();
    let (mut t, mut x) = (t0_s, x0);
    let mut next_out = 0;
    while next_out < output_times_s.len() && output_times_s[next_out] <= t0_s {
        on_output(sys, t0_s, &x);
        next_out += 1;
    }
    let Some(&t_end) = output_times_s.last() else {
        return Ok(stats);
    };
    let mut f = sys.derivative(t, &x);
    stats.evaluations += 1;
    let mut h = initial_step(&x, &f, settings);
    let mut last_rejected = false;
    while next_out < output_times_s.len() {
        check_step_budget(&stats, settings, t)?;
        let (h_try, last_step) = step_to_try(h, t, t_end, settings)?;
        h = h_try;
        let step = attempt(sys, t, &x, &f, h, settings);
        stats.evaluations += 6;
        if !step.err.is_finite() || !step.x_new.iter().all(|v| v.is_finite()) {
            if h < 1e-10 {
                return Err(IntegratorError::NotFinite { t_s: t });
            }
            h *= 0.2;
            stats.rejected += 1;
            last_rejected = true;
            continue;
        }
        let factor = (0.9 * step.err.max(1e-10).powf(-0.2)).clamp(0.2, 5.0);
        if step.err > 1.0 {
            h *= factor.min(1.0);
            stats.rejected += 1;
            last_rejected = true;
            continue;
        }
        let t_new = if last_step { t_end } else { t + h };
        while next_out < output_times_s.len() && output_times_s[next_out] <= t_new {
            let t_out = output_times_s[next_out];
            let x_out = if t_out >= t_new {
                step.x_new
            } else {
                interpolate(&step.dense, (t_out - t) / h)
            };
            on_output(sys, t_out, &x_out);
            next_out += 1;
        }
        let mut x_new = step.x_new;
        sys.accept_step(t_new, &mut x_new);
        (t, x, f) = (t_new, x_new, step.f_new);
        stats.accepted += 1;
        h *= if last_rejected {
            factor.min(1.0)
        } else {
            factor
        };
        last_rejected = false;
    }
    Ok(stats)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;
    use proptest::prelude::*;

    /// Harmonic oscillator x'' = -w^2 x as a 2-state system.
    struct Oscillator {
        w_rad_s: f64,
    }

    impl StepSystem<2> for Oscillator {
        fn derivative(&self, _t_s: f64, x: &Vector2<f64>) -> Vector2<f64> {
            Vector2::new(x[1], -self.w_rad_s * self.w_rad_s * x[0])
        }
    }

    fn settings(tol: f64) -> Dopri5Settings {
        Dopri5Settings {
            tol_rel: tol,
            tol_abs: tol,
            max_step_s: 10.0,
            max_steps: 1_000_000,
        }
    }

    fn run(tol: f64, times: &[f64]) -> Vec<Vector2<f64>> {
        let mut out = Vec::new();
        let mut sys = Oscillator { w_rad_s: 1.3 };
        integrate(
            &mut sys,
            0.0,
            Vector2::new(1.0, 0.0),
            times,
            &settings(tol),
            |_, _, x| out.push(*x),
        )
        .unwrap();
        out
    }

    #[test]
    fn oscillator_matches_the_exact_solution() {
        // Global error of a 1e-10 tolerance over ~40 periods stays within 100x the tolerance.
        const GLOBAL_TOL: f64 = 1e-8;
        let times: Vec<f64> = (0..=200).map(f64::from).collect();
        let out = run(1e-10, &times);
        for (t, x) in times.iter().zip(&out) {
            assert!(
                (x[0] - (1.3 * t).cos()).abs() < GLOBAL_TOL,
                "t={t}: {}",
                x[0] - (1.3 * t).cos()
            );
        }
    }

    #[test]
    fn rejects_unsorted_outputs() {
        let mut sys = Oscillator { w_rad_s: 1.0 };
        let r = integrate(
            &mut sys,
            0.0,
            Vector2::new(1.0, 0.0),
            &[1.0, 0.5],
            &settings(1e-8),
            |_, _, _| {},
        );
        assert!(matches!(
            r,
            Err(IntegratorError::BadOutputTime { index: 1, .. })
        ));
        let r = integrate(
            &mut sys,
            2.0,
            Vector2::new(1.0, 0.0),
            &[1.0],
            &settings(1e-8),
            |_, _, _| {},
        );
        assert!(matches!(
            r,
            Err(IntegratorError::BadOutputTime { index: 0, .. })
        ));
    }

    proptest! {
        /// Dense output at a time inside the run agrees with a run that ends at that time: both are
        /// within the tolerance of the truth, and the continuous extension is 4th order.
        #[test]
        fn dense_output_matches_stepping_to_the_time(t_mid in 0.01f64..30.0) {
            const DENSE_VS_DIRECT_TOL: f64 = 1e-8; // 100 x tol: two different step sequences
            let dense = run(1e-10, &[t_mid, 31.0])[0];
            let direct = run(1e-10, &[t_mid])[0];
            prop_assert!((dense - direct).norm() < DENSE_VS_DIRECT_TOL, "{:e}", (dense - direct).norm());
        }
    }
}

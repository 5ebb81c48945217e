//! The motion with its derivatives, one half of the directions at a time: a propagation of jets
//! whose rates are read once as they come out (the gradient of the mean rate norm, and their values
//! when asked) and kept only where the predictions use them, at a time offset.

use nalgebra::SMatrix;

use super::FitProblem;
use crate::attitude::Result;
use crate::attitude::model::{Rates, Scalar, Trajectory, V3};
use crate::dynamics::jet::Jet;

/// One half of the motion's derivative directions, `first..first + P`.
pub(super) struct Half<const P: usize> {
    /// The motion of jets (its rates empty unless kept).
    pub traj: Trajectory<Jet<P>>,
    /// The gradient (1 x P, rad/s) of the mean relative rate norm over the arc.
    pub rate: SMatrix<f64, 1, P>,
    /// The rates' values, body axes, rad/s (empty unless asked).
    pub w_values: Vec<V3<f64>>,
}

/// The gradient of the mean relative rate norm over `outputs` rates, summed rate by rate.
struct RateGradient<const P: usize> {
    n: f64,
    sum: SMatrix<f64, 1, P>,
}

impl<const P: usize> RateGradient<P> {
    fn new(outputs: usize) -> Self {
        Self {
            n: outputs.max(1) as f64,
            sum: SMatrix::zeros(),
        }
    }

    fn add(&mut self, w: &V3<Jet<P>>) {
        let norm = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
        if norm.re > 0.0 {
            for j in 0..P {
                self.sum[(0, j)] += norm.eps[j] / self.n;
            }
        }
    }
}

impl FitProblem<'_> {
    /// The half `first..first + P` of the motion with its derivatives at `theta`: its rates' jets
    /// kept when `keep_rates`, their values when `rate_values`.
    pub(super) fn dual_half<const P: usize>(
        &self,
        theta: &nalgebra::DVector<f64>,
        first: usize,
        keep_rates: bool,
        rate_values: bool,
    ) -> Result<Half<P>> {
        let p: Vec<Jet<P>> = (0..self.layout.n_dyn())
            .map(|i| {
                if (first..first + P).contains(&i) {
                    Jet::variable(theta[i], i - first)
                } else {
                    Jet::constant(theta[i])
                }
            })
            .collect();
        let n = self.end - self.start;
        let mut rate = RateGradient::<P>::new(n);
        let mut w_values = Vec::with_capacity(if rate_values { n } else { 0 });
        let mut read = |w: &V3<Jet<P>>| {
            rate.add(w);
            if rate_values {
                w_values.push(w.map(|c| c.re));
            }
        };
        let traj = if keep_rates {
            let traj = self.trajectory_with(&p, Rates::Keep)?;
            traj.w_rel_body_rad_s.iter().for_each(&mut read);
            traj
        } else {
            self.trajectory_with(&p, Rates::Each(&mut read))?
        };
        Ok(Half {
            traj,
            rate: rate.sum,
            w_values,
        })
    }
}

//! The model order the data support: the bias alone, the bias and a scale per axis, or the bias and
//! the full symmetric matrix, chosen by a robust Bayesian information criterion among the orders the
//! data determine (JSON `model_order`).
//!
//! Each order is fitted by the robust fit of [`super::fit`] from the full fit's estimate. Its
//! criterion is `2 sum_k rho(e_k / sigma) + p ln n` with `rho` the Huber loss at the calibration's
//! threshold, `sigma` the full fit's noise level (common to all orders), `p` the order's free
//! parameters and `n` the samples: for Gaussian errors, chi2 plus the BIC penalty. An order is
//! *determined* when its fit converged and its data-only covariance leaves no bias direction above
//! `bias_sigma_max_nt` and no matrix element above `matrix_sigma_max` (both referred to the field,
//! i.e. divided by the matrix's mean diagonal, so that they hold in any unit).
//!
//! An order is *supported* when it is determined, and every richer order converged, is determined
//! too and lowers the criterion by no more than [`EVIDENCE`]: the data can tell the parameters it
//! fixes, and they do not need them. The chosen order is the supported one of lowest criterion.
//! When none is, the richest order that converged (the full model unless its fit stalled in a flat
//! valley) is reported with the status `weakly_observable` and its (large) sigmas. A simpler model is never chosen only because the richer ones are weakly determined:
//! fixing `S = I` on a pass that cannot see the scale errors would move them into the bias and
//! report it with a sigma that knows nothing of them (measured: settled passes whose field stays
//! along one axis, 400 nT of bias error at a 20 nT sigma). A prior holds every parameter, so with
//! a prior the order is `full`.
//!
//! # References
//! G. Schwarz, "Estimating the dimension of a model", Ann. Stat. 6 (1978) 461-464; J. A. F.
//! Machado, "Robust model selection and M-estimation", Econometric Theory 9 (1993) 478-493; R. E.
//! Kass and A. E. Raftery, "Bayes factors", J. Am. Stat. Assoc. 90 (1995) 773-795.

use nalgebra::Matrix3;
use serde::{Deserialize, Serialize};

use super::fit::{RobustFit, RobustInput, robust};
use super::model::{self, ModelOrder};
use super::start::Scales;
use super::uncertainty::{self, Fixed};
use super::{MagCalSettings, Result};

/// A criterion this much above the lowest is strong evidence against an order (10: "very strong"
/// on the scale of Kass and Raftery for BIC differences).
pub const EVIDENCE: f64 = 10.0;

/// One order tried (JSON `model_order.candidates[]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OrderCandidate {
    /// `bias`, `bias_scale` or `full`.
    pub order: ModelOrder,
    /// Robust BIC, lower is better (dimensionless).
    pub criterion: f64,
    /// Its fit converged.
    pub converged: bool,
    /// The data alone determine its parameters within the budgets.
    pub determined: bool,
}

/// The order chosen and why (JSON `model_order`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelOrderChoice {
    /// The order of the reported calibration.
    pub order: ModelOrder,
    /// Why, in words.
    pub reason: String,
    /// Every order tried, simplest first (empty with a prior).
    pub candidates: Vec<OrderCandidate>,
}

impl Default for ModelOrderChoice {
    /// A document written before orders were chosen: the full model.
    fn default() -> Self {
        Self {
            order: ModelOrder::Full,
            reason: "not recorded (a document of an earlier calval)".to_owned(),
            candidates: vec![],
        }
    }
}

/// The data-only sigmas of one order, referred to the field.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrderSigmas {
    /// Largest bias sigma over all directions, nT of field.
    pub bias_nt: f64,
    /// Largest matrix-element sigma, relative to the matrix's mean diagonal.
    pub matrix_rel: f64,
}

impl OrderSigmas {
    /// Within `bias_sigma_max_nt` and `matrix_sigma_max`.
    pub fn within(&self, settings: &MagCalSettings) -> bool {
        self.bias_nt <= settings.bias_sigma_max_nt && self.matrix_rel <= settings.matrix_sigma_max
    }
}

/// The data-only sigmas of `order` at the fit `f`.
pub fn sigmas(
    input: &RobustInput<'_>,
    f: &RobustFit,
    order: ModelOrder,
    scales: &Scales,
) -> Result<OrderSigmas> {
    let info = uncertainty::information(input.y, input.r, &f.weights, f.sigma, None, &f.theta)?;
    let (cov, _) = uncertainty::observable_covariance(&info.data, &f.theta, order, Fixed::Known);
    let cov = scales.denormalise(&cov);
    let (bias_var, _) = uncertainty::weakest(&cov.fixed_view::<3, 3>(0, 0).into_owned());
    let matrix_var = (3..model::N_PARAMS)
        .map(|i| cov[(i, i)].max(0.0))
        .fold(0.0, f64::max);
    let unit = mean_diagonal(&model::shape_matrix(&f.theta)) * scales.matrix();
    Ok(OrderSigmas {
        bias_nt: bias_var.sqrt() / unit,
        matrix_rel: matrix_var.sqrt() / unit,
    })
}

/// Mean of the diagonal of `s`, floored at the smallest positive number.
pub fn mean_diagonal(s: &Matrix3<f64>) -> f64 {
    (s.trace() / 3.0).max(f64::MIN_POSITIVE)
}

fn huber_loss(t: f64, k: f64) -> f64 {
    if t.abs() <= k {
        0.5 * t * t
    } else {
        k * t.abs() - 0.5 * k * k
    }
}

/// The robust BIC of a fit of `order` at the noise level `sigma`.
fn criterion(f: &RobustFit, order: ModelOrder, sigma: f64, settings: &MagCalSettings) -> f64 {
    let loss: f64 = f
        .errors
        .iter()
        .map(|e| huber_loss(e / sigma, settings.huber_k_sigma))
        .sum();
    2.0 * loss + order.n_free() as f64 * (f.errors.len() as f64).ln()
}

/// The chosen fit, its order, the choice, and whether its order is determined.
pub struct Chosen {
    /// Its fit.
    pub fit: RobustFit,
    /// The choice and its reason.
    pub choice: ModelOrderChoice,
    /// The data alone determine it.
    pub determined: bool,
}

/// Fits the simpler orders beside `full` and chooses (module doc).
pub fn choose(
    input: &RobustInput<'_>,
    full: RobustFit,
    scales: &Scales,
    settings: &MagCalSettings,
) -> Result<Chosen> {
    if input.prior.is_some() {
        let determined = sigmas(input, &full, ModelOrder::Full, scales)?.within(settings);
        let choice = ModelOrderChoice {
            order: ModelOrder::Full,
            reason: "a prior holds every parameter: the full model".to_owned(),
            candidates: vec![],
        };
        return Ok(Chosen {
            fit: full,
            choice,
            determined,
        });
    }
    let sigma = full.sigma;
    let mut fits = Vec::with_capacity(ModelOrder::ALL.len());
    for order in ModelOrder::ALL {
        let f = match order {
            ModelOrder::Full => full.clone(),
            _ => robust(input, &full.theta, order, settings)?,
        };
        let candidate = OrderCandidate {
            order,
            criterion: criterion(&f, order, sigma, settings),
            converged: f.converged,
            determined: f.converged && sigmas(input, &f, order, scales)?.within(settings),
        };
        fits.push((candidate, f));
    }
    let candidates: Vec<OrderCandidate> = fits.iter().map(|(c, _)| c.clone()).collect();
    let (index, why) = pick(&candidates);
    let reason = format!("{why} ({})", listing(&candidates));
    let (chosen, fit) = fits.swap_remove(index);
    Ok(Chosen {
        fit,
        determined: chosen.determined,
        choice: ModelOrderChoice {
            order: chosen.order,
            reason,
            candidates,
        },
    })
}

/// The index of the chosen candidate (module doc) and why, in words.
fn pick(candidates: &[OrderCandidate]) -> (usize, &'static str) {
    let full = candidates.len() - 1;
    if !candidates.iter().any(|c| c.converged) {
        return (full, "no order converged");
    }
    let supported = |k: usize| {
        let c = &candidates[k];
        c.converged
            && c.determined
            && candidates[k + 1..]
                .iter()
                .filter(|r| r.converged)
                .all(|r| r.determined && c.criterion <= r.criterion + EVIDENCE)
    };
    let chosen = (0..candidates.len())
        .filter(|&k| supported(k))
        .min_by(|&a, &b| candidates[a].criterion.total_cmp(&candidates[b].criterion));
    let richest_converged = (0..candidates.len())
        .rev()
        .find(|&k| candidates[k].converged)
        .unwrap_or(full);
    match chosen {
        Some(i) => (
            i,
            "lowest criterion of the orders the data determine, no richer one needed",
        ),
        None => (
            richest_converged,
            "the data do not determine the richer orders, and a simpler one would assume what they cannot tell: the richest order that converged",
        ),
    }
}

/// Each candidate's criterion and state, for the reason.
fn listing(candidates: &[OrderCandidate]) -> String {
    candidates
        .iter()
        .map(|c| {
            let note = match (c.converged, c.determined) {
                (false, _) => ", not converged",
                (true, false) => ", weakly determined",
                (true, true) => "",
            };
            format!("{} {:.1}{note}", c.order.name(), c.criterion)
        })
        .collect::<Vec<_>>()
        .join("; ")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn candidates(rows: [(f64, bool, bool); 3]) -> Vec<OrderCandidate> {
        ModelOrder::ALL
            .iter()
            .zip(rows)
            .map(
                |(&order, (criterion, converged, determined))| OrderCandidate {
                    order,
                    criterion,
                    converged,
                    determined,
                },
            )
            .collect()
    }

    #[test]
    fn a_simpler_order_is_chosen_only_when_the_richer_ones_are_determined_and_not_needed() {
        // every order determined, the extra parameters not worth their penalty: the simplest
        let c = candidates([(95.0, true, true), (98.0, true, true), (100.0, true, true)]);
        assert_eq!(c[pick(&c).0].order, ModelOrder::Bias);
        // the matrix needed (the full model's criterion far lower): the full model
        let c = candidates([(300.0, true, true), (250.0, true, true), (95.0, true, true)]);
        assert_eq!(c[pick(&c).0].order, ModelOrder::Full);
        // a settled pass: the bias alone determined and not worse, the richer orders weakly
        // determined: not the bias alone (it would hide the scale errors), the full model
        let c = candidates([
            (100.0, true, true),
            (99.0, true, false),
            (98.0, true, false),
        ]);
        assert_eq!(c[pick(&c).0].order, ModelOrder::Full);
        // the same with the full fit stalled: the richest converged order
        let c = candidates([
            (100.0, true, true),
            (99.0, true, false),
            (98.0, false, false),
        ]);
        assert_eq!(c[pick(&c).0].order, ModelOrder::BiasScale);
    }
}

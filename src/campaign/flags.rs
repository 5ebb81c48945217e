//! Which deviations from the trends flag a pass: the campaign's false-alarm level spread over all
//! its tests.
//!
//! Each parameter of each pass is one test against the other passes' trend ([`super::trend`]):
//! twenty-odd parameters over a dozen passes make hundreds. At 3 sigma per test a healthy campaign
//! of 300 tests would show a flag more than half the time; measured on the mission campaign of 12
//! passes, 7 of 10 healthy seeds did. So `--flag-sigmas S` (default 3) is the level of the whole campaign: a pass
//! is flagged when a healthy campaign would show a deviation as large anywhere no more often than
//! one test shows an `S`-sigma deviation (two-sided, 0.27 % at 3). With `M` tests the per-test
//! probability is `p = 1 - (1 - p_S)^(1/M)` (Sidak) and the per-test threshold `z* =
//! Phi^-1(1 - p/2)` (4.4 sigma for 3 sigma over 300 tests). Each flag carries its campaign-wide
//! p-value `1 - (1 - p_z)^M`.

use serde::Serialize;

use crate::validate::error_model::{erfc, normal_quantile};

/// The rule the flags of one campaign were raised by (`flag_rule` of `campaign.json`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FlagRule {
    /// The campaign's level, sigmas of one test (`--flag-sigmas`).
    pub level_sigmas: f64,
    /// Its two-sided probability: how often a healthy campaign shows a flag.
    pub false_alarm_probability: f64,
    /// Tests made: parameters of passes judged against the other passes' trend.
    pub tests: usize,
    /// The threshold of one test, sigmas.
    pub threshold_sigmas: f64,
}

impl FlagRule {
    /// The rule of level `level_sigmas` over `tests` tests.
    pub fn new(level_sigmas: f64, tests: usize) -> Self {
        let alarm = two_sided(level_sigmas);
        let per_test = -((-alarm).ln_1p() / tests.max(1) as f64).exp_m1();
        Self {
            level_sigmas,
            false_alarm_probability: alarm,
            tests,
            // from the lower tail: 1 - p/2 rounds to 1 for levels above about 8 sigma
            threshold_sigmas: (-normal_quantile(per_test / 2.0)).max(level_sigmas),
        }
    }

    /// Whether a deviation of `z` sigmas flags its pass.
    pub fn flags(&self, z: f64) -> bool {
        z.abs() > self.threshold_sigmas
    }

    /// The probability that a healthy campaign of this many tests shows a deviation of at least
    /// `|z|` sigmas somewhere.
    pub fn campaign_p_value(&self, z: f64) -> f64 {
        let p = two_sided(z.abs());
        -((-p).ln_1p() * self.tests.max(1) as f64).exp_m1()
    }
}

/// The two-sided probability of a standard normal beyond `z`.
fn two_sided(z: f64) -> f64 {
    erfc(z / std::f64::consts::SQRT_2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_test_is_the_level_and_many_raise_the_threshold() {
        let one = FlagRule::new(3.0, 1);
        assert!((one.threshold_sigmas - 3.0).abs() < 1e-9, "{one:?}");
        // 2 (1 - Phi(3)) = 0.0026998 (published normal tables)
        assert!((one.false_alarm_probability - 0.0026998).abs() < 1e-6);
        // A deviation at the threshold has the campaign's false-alarm probability.
        let many = FlagRule::new(3.0, 300);
        assert!(
            many.threshold_sigmas > 4.3 && many.threshold_sigmas < 4.5,
            "{many:?}"
        );
        let p = many.campaign_p_value(many.threshold_sigmas);
        assert!((p - many.false_alarm_probability).abs() < 1e-9, "{p}");
        assert!(many.flags(4.6) && !many.flags(-4.2));
        assert!(many.campaign_p_value(2423.0) == 0.0);
        // a high level keeps its correction (from the lower tail, not 1 - p/2)
        let high = FlagRule::new(9.0, 300);
        assert!(high.threshold_sigmas > 9.5, "{high:?}");
    }
}

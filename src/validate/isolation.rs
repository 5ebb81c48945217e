//! Isolation: which sensor a pass's failures point to, so that one wrong sensor is named and not
//! buried in a cascade.
//!
//! Every optical prediction goes through the attitude, and the attitude comes from the
//! magnetometer. So:
//! - when the attitude or the magnetometer fails, optical failures follow from it: they are marked
//!   with it as their likely cause, and it is the pass's likely cause;
//! - when the attitude and the magnetometer pass but two or more optical sensors fail, a wrong
//!   attitude the magnetometer's own checks cannot see (its mounting: a turn about the field leaves
//!   the field fit intact) is the common cause they point to: the magnetometer is named, and the
//!   optical failures are marked as following from it;
//! - a single failing optical sensor is its own likely cause.

use serde::Serialize;

use super::check::Check;

/// A sensor the failures point to, and why.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct LikelyCause {
    /// The sensor (`magnetometer`, `attitude`, `pd3`, `uv`, `ir`, ...).
    pub sensor: String,
    /// Why, in words.
    pub reason: String,
}

/// The sensors the attitude comes from.
const ATTITUDE_SOURCES: [&str; 2] = ["attitude", "magnetometer"];

/// Marks the failures that follow from another and returns the likely causes, most likely first.
pub fn isolate(checks: &mut [Check]) -> Vec<LikelyCause> {
    let failed = |c: &Check| c.failed();
    let source_failed: Vec<String> = ATTITUDE_SOURCES
        .iter()
        .filter(|s| checks.iter().any(|c| c.sensor == **s && failed(c)))
        .map(|s| (*s).to_owned())
        .collect();
    let mut optical: Vec<String> = checks
        .iter()
        .filter(|c| failed(c) && !ATTITUDE_SOURCES.contains(&c.sensor.as_str()))
        .map(|c| c.sensor.clone())
        .collect();
    optical.sort();
    optical.dedup();
    let cause = if let Some(first) = source_failed.first() {
        let reason = if first == "attitude" {
            "the attitude fit failed: every check of the other sensors depends on it".to_owned()
        } else {
            "the magnetometer's checks failed: the attitude, and every check of the other sensors, depends on it".to_owned()
        };
        let sensor = if source_failed.iter().any(|s| s == "magnetometer") {
            "magnetometer"
        } else {
            first.as_str()
        };
        Some(LikelyCause {
            sensor: sensor.to_owned(),
            reason,
        })
    } else if optical.len() >= 2 {
        Some(LikelyCause {
            sensor: "magnetometer".into(),
            reason: format!(
                "{} fail together while the magnetometer and the attitude fit pass: the attitude they share is wrong in a way the field fit cannot see (the magnetometer's mounting, a turn about the field)",
                optical.join(", ")
            ),
        })
    } else {
        None
    };
    match cause {
        Some(cause) => {
            for c in checks.iter_mut() {
                if failed(c) && !ATTITUDE_SOURCES.contains(&c.sensor.as_str()) {
                    c.likely_cause = Some(cause.sensor.clone());
                }
            }
            vec![cause]
        }
        None => optical
            .into_iter()
            .map(|sensor| LikelyCause {
                reason: format!("only {sensor} fails: its own declaration or calibration"),
                sensor,
            })
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::validate::Verdict;

    fn check(sensor: &str, verdict: Verdict) -> Check {
        Check {
            verdict,
            ..Check::not_judged(sensor, "m", "deg")
        }
    }

    #[test]
    fn a_single_optical_failure_names_its_sensor() {
        let mut checks = vec![
            check("attitude", Verdict::Pass),
            check("magnetometer", Verdict::Pass),
            check("pd3", Verdict::Fail),
            check("uv", Verdict::Pass),
        ];
        let causes = isolate(&mut checks);
        assert_eq!(causes.len(), 1);
        assert_eq!(causes[0].sensor, "pd3");
        assert!(checks.iter().all(|c| c.likely_cause.is_none()));
    }

    #[test]
    fn optical_failures_follow_from_a_failed_magnetometer_or_fail_together_on_it() {
        let mut checks = vec![
            check("attitude", Verdict::Pass),
            check("magnetometer", Verdict::Fail),
            check("pd3", Verdict::Fail),
            check("uv", Verdict::Fail),
        ];
        let causes = isolate(&mut checks);
        assert_eq!(causes[0].sensor, "magnetometer");
        assert_eq!(checks[2].likely_cause.as_deref(), Some("magnetometer"));
        let mut together = vec![
            check("attitude", Verdict::Pass),
            check("magnetometer", Verdict::Pass),
            check("pd1", Verdict::Fail),
            check("ir", Verdict::Fail),
        ];
        let causes = isolate(&mut together);
        assert_eq!(causes[0].sensor, "magnetometer");
        assert!(causes[0].reason.starts_with("ir, pd1 fail together"));
    }
}

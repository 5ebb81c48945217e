//! The rows of a faulty pass: which grid rows the file keeps (a data gap, rows left out at
//! random, rows under a shifted stamp) and the stamp of each.
//!
//! # Units
//! Times as epochs, lengths and shifts in seconds.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::{FaultGap, FaultSettings, MAX_STAMP_OFFSET_S};
use crate::time::Epoch;

/// Which grid rows the file keeps and with which stamps.
pub(super) struct RowPlan {
    pub(super) keep: Vec<bool>,
    pub(super) stamp: Vec<Epoch>,
    /// Rows left out at random (not the gap's, not those under a shifted stamp).
    pub(super) missing: Vec<usize>,
    /// The gap: first and last grid row left out.
    pub(super) gap: Option<(usize, usize)>,
    /// Rows carrying a shifted stamp, with the shift, s.
    pub(super) offsets: Vec<(usize, f64)>,
}

impl RowPlan {
    /// Draws the plan: the gap of `gap_s`, the shifted stamps, then the rows left out at random
    /// (`times` the grid's, `step_s` its step, s).
    pub(super) fn draw(
        settings: &FaultSettings,
        times: &[Epoch],
        step_s: f64,
        rng: &mut ChaCha8Rng,
    ) -> Self {
        let n = times.len();
        let mut plan = Self {
            keep: vec![true; n],
            stamp: times.to_vec(),
            missing: vec![],
            gap: None,
            offsets: vec![],
        };
        let gap_rows = (settings.gap_s / step_s).round() as usize;
        if gap_rows > 0 && gap_rows.saturating_add(20) < n {
            // Inside the middle of the pass, so that both sides have data.
            let first =
                rng.random_range(n / 5..(4 * n / 5).saturating_sub(gap_rows).max(n / 5 + 1));
            let last = (first + gap_rows - 1).min(n - 2);
            plan.keep[first..=last].fill(false);
            plan.gap = Some((first, last));
        }
        let per_second = (1.0 / step_s).round().max(1.0) as usize;
        for _ in 0..settings.stamp_offsets {
            let seconds = rng.random_range(1..=MAX_STAMP_OFFSET_S) as usize;
            let jump = seconds * per_second;
            if n <= 2 * jump + 3 {
                continue;
            }
            let k = rng.random_range(jump + 1..n - jump - 1);
            let forward = rng.random::<bool>();
            let over = if forward {
                k + 1..=k + jump
            } else {
                k - jump..=k - 1
            };
            if !plan.keep[k] || over.clone().any(|r| !plan.keep[r]) {
                continue;
            }
            for r in over {
                plan.keep[r] = false;
            }
            let target = if forward { k + jump } else { k - jump };
            plan.stamp[k] = times[target];
            let offset_s = times[target].seconds_since(&times[k]);
            plan.offsets.push((k, offset_s));
        }
        for k in 1..n - 1 {
            if plan.keep[k]
                && !plan.offsets.iter().any(|&(r, _)| r == k)
                && rng.random::<f64>() < settings.missing_row_rate
            {
                plan.keep[k] = false;
                plan.missing.push(k);
            }
        }
        plan
    }

    /// The gap as recorded: after which kept stamp, how many rows, how long between the kept rows
    /// around it, s.
    pub(super) fn gaps(&self, times: &[Epoch]) -> Vec<FaultGap> {
        self.gap
            .map(|(first, last)| {
                let before = (0..first).rev().find(|&k| self.keep[k]).unwrap_or(0);
                let after = (last + 1..times.len())
                    .find(|&k| self.keep[k])
                    .unwrap_or(last);
                FaultGap {
                    after: self.stamp[before].to_iso8601_ms(),
                    rows: last - first + 1,
                    length_s: self.stamp[after].seconds_since(&self.stamp[before]),
                }
            })
            .into_iter()
            .collect()
    }
}

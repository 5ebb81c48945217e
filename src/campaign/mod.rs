//! Mission campaigns: many passes of one spacecraft calibrated by `calibrate`'s pipeline, then the
//! calibration's trends over the mission with their sigmas, and the passes that disagree.
//!
//! # Layout of the campaign folder
//! - `campaign.json` ([`CampaignDocument`]): the per-pass table, the trends, the damping, the flags;
//! - `campaign.html`: every trend with its sigma band and the flagged passes marked, the table with a
//!   link to each pass's report;
//! - `passes/<pass>/`: each pass's usual outputs (`result.json`, `report.html`, ...) and
//!   `campaign-pass.json`, the pass's row with the hash of its inputs and settings;
//! - `history/<pass>/`: each pass's history folder. Passes are independent: none takes another as
//!   its prior, so that the result does not depend on which pass ran first.
//!
//! # Resuming
//! A pass whose inputs (spacecraft, telemetry and TLE files, by SHA-256), settings and calval
//! version are those of its `campaign-pass.json` is not calibrated again: its row is reused. The
//! others are calibrated afresh (their earlier outputs removed first) and the trends refitted.
//!
//! # Robustness
//! A pass that cannot be calibrated is a row with its error (`status: error`); the others go on.

pub mod flags;
pub mod html;
pub mod passes;
pub mod rerun;
pub mod row;
mod run;
pub mod trend;

use std::path::PathBuf;

use serde::Serialize;
use thiserror::Error;

pub use flags::FlagRule;
pub use passes::PassSpec;
pub use rerun::{Rerun, rerun_flagged};
pub use row::{PassRow, PassStatus};
pub use run::{CampaignSettings, calibrate_passes, collect, trends_of};
pub use trend::{Flag, Trend};

use crate::damping::DampingFit;

/// The default level of the campaign's flags, sigmas of one test ([`flags`]).
pub const DEFAULT_FLAG_SIGMAS: f64 = 3.0;
/// The file of a pass's row and input hash in its folder.
pub const PASS_STAMP: &str = "campaign-pass.json";

/// Errors of a campaign's inputs (a pass's own failure is a row, not an error).
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum CampaignError {
    /// The passes folder or manifest is wrong.
    #[error("{}{}: {reason}", path.display(), if *line > 0 { format!(":{line}") } else { String::new() })]
    Passes {
        /// The folder or manifest.
        path: PathBuf,
        /// 1-based line (0: the file as a whole).
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// The spacecraft file cannot be read.
    #[error(transparent)]
    Spacecraft(#[from] crate::spacecraft::SpacecraftError),
    /// An input lies where the campaign writes.
    #[error("{}: an input inside the campaign folder {} (which the campaign rewrites): move it out", input.display(), out.display())]
    InputInOutput {
        /// The input.
        input: PathBuf,
        /// The campaign folder.
        out: PathBuf,
    },
    /// A campaign output could not be written or read.
    #[error("{}: {reason}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// What went wrong.
        reason: String,
    },
}

/// Result alias of this module.
pub type Result<T> = std::result::Result<T, CampaignError>;

/// Counts and names of the campaign's outcome (`summary`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// Passes in the campaign.
    pub passes: usize,
    /// Passes whose checks all passed.
    pub validated: usize,
    /// Passes with a failed check.
    pub failed: Vec<String>,
    /// Passes that could not be calibrated.
    pub errors: Vec<String>,
    /// Passes flagged by a trend.
    pub flagged: Vec<String>,
}

/// `campaign.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CampaignDocument {
    /// calval version.
    pub calval_version: String,
    /// Spacecraft name.
    pub spacecraft: String,
    /// Where the trends count their days from (the first pass's start, ISO 8601 UTC).
    #[serde(with = "crate::io::iso_time::option")]
    pub reference: Option<crate::time::Epoch>,
    /// The campaign's flag level, sigmas of one test (`--flag-sigmas`).
    pub flag_sigmas: f64,
    /// The rule the flags were raised by: the level spread over all the campaign's tests.
    pub flag_rule: FlagRule,
    /// Every pass in time order.
    pub passes: Vec<PassRow>,
    /// Every parameter's trend.
    pub trends: Vec<Trend>,
    /// The damping of the mean body rate over the passes with a converged attitude.
    pub damping: Option<DampingFit>,
    /// Why there is no damping trend.
    pub damping_withheld: Option<String>,
    /// Deviations from the other passes' trend beyond `flag_rule.threshold_sigmas`.
    pub flags: Vec<Flag>,
    /// The flagged passes calibrated again with their trend prior (`--rerun-flagged`; empty
    /// without).
    pub reruns: Vec<Rerun>,
    /// Counts and names.
    pub summary: Summary,
}

impl CampaignDocument {
    /// Pretty JSON with a final newline.
    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string_pretty(self).unwrap_or_default();
        s.push('\n');
        s
    }
}

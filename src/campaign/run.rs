//! Running a campaign: each pass through `calibrate`'s pipeline on worker threads (resumed when
//! unchanged), then the trends of the passes' estimates.

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use super::flags::FlagRule;
use super::row::{self, Estimate, PassEstimates, PassRow, PassStatus};
use super::trend::{self, Flag, Point, Trend};
use super::{CampaignDocument, CampaignError, PASS_STAMP, PassSpec, Result, Summary};
use crate::damping;
use crate::pipeline::{self, PipelineInputs, Quiet};
use crate::spacecraft::Spacecraft;
use crate::time::Epoch;

/// What every pass of a campaign shares.
#[derive(Debug, Clone)]
pub struct CampaignSettings {
    /// The spacecraft file.
    pub spacecraft: PathBuf,
    /// A TLE file for the passes that name none (else the spacecraft file's `[orbit] tle`).
    pub tle: Option<PathBuf>,
    /// The campaign folder.
    pub out_dir: PathBuf,
    /// Passes calibrated at once.
    pub jobs: usize,
    /// Optional unknowns of the attitude fit.
    pub fit: crate::attitude::FitOptions,
    /// Largest |pass start - element epoch|, days.
    pub max_tle_age_days: f64,
    /// Flag threshold, sigmas.
    pub flag_sigmas: f64,
}

/// `passes/<pass>/campaign-pass.json`: the pass's row and what it was computed from.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Stamp {
    /// SHA-256 of the calval version, the settings and the input files.
    inputs_sha256: String,
    /// The row.
    row: PassRow,
}

impl CampaignSettings {
    fn pass_dir(&self, name: &str) -> PathBuf {
        self.out_dir.join("passes").join(name)
    }

    fn history_dir(&self, name: &str) -> PathBuf {
        self.out_dir.join("history").join(name)
    }

    /// The TLE file a pass uses.
    fn tle_of(&self, pass: &PassSpec, sc: &Spacecraft) -> Option<PathBuf> {
        pass.tle
            .clone()
            .or_else(|| self.tle.clone())
            .or_else(|| sc.orbit.tle.clone())
    }

    /// `calibrate`'s inputs for a pass of these settings: its `telemetry` and `tle` (else the
    /// campaign's `--tle`), the `prior` (none: the pass alone), its outputs in `out_dir` and its
    /// history in `history`.
    pub(super) fn inputs(
        &self,
        telemetry: PathBuf,
        tle: Option<PathBuf>,
        prior: Option<PathBuf>,
        out_dir: PathBuf,
        history: PathBuf,
    ) -> PipelineInputs {
        PipelineInputs {
            spacecraft: self.spacecraft.clone(),
            telemetry,
            tle: tle.or_else(|| self.tle.clone()),
            prior,
            out_dir,
            history_dir: Some(history),
            fit: self.fit,
            max_tle_age_days: self.max_tle_age_days,
        }
    }

    /// The hash of what a pass's result depends on.
    fn hash(&self, pass: &PassSpec, sc: &Spacecraft) -> String {
        let mut h = Sha256::new();
        h.update(env!("CARGO_PKG_VERSION"));
        h.update(format!("{:?} {}", self.fit, self.max_tle_age_days));
        for file in [
            Some(self.spacecraft.clone()),
            Some(pass.telemetry.clone()),
            self.tle_of(pass, sc),
        ] {
            match file.map(std::fs::read) {
                Some(Ok(bytes)) => h.update(Sha256::digest(&bytes)),
                _ => h.update(b"absent"),
            }
        }
        h.finalize().iter().map(|b| format!("{b:02x}")).collect()
    }
}

/// No input may lie where the campaign writes (its `passes/`, `history/` and `priors/` are
/// rewritten, `campaign.json` and `campaign.html` replaced).
fn check_inputs_outside(settings: &CampaignSettings, passes: &[PassSpec]) -> Result<()> {
    let canonical = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_owned());
    let written = [
        "passes",
        "history",
        super::rerun::PRIORS,
        "campaign.json",
        "campaign.html",
    ]
    .map(|name| canonical(&settings.out_dir.join(name)));
    let inputs = passes
        .iter()
        .flat_map(|p| [Some(p.telemetry.clone()), p.tle.clone()])
        .flatten()
        .chain([settings.spacecraft.clone()])
        .chain(settings.tle.clone());
    for input in inputs {
        let c = canonical(&input);
        if written.iter().any(|w| c.starts_with(w)) {
            return Err(CampaignError::InputInOutput {
                input,
                out: settings.out_dir.clone(),
            });
        }
    }
    Ok(())
}

/// The row of a pass, reused when its stamp holds the same hash, else calibrated afresh.
fn calibrate_one(settings: &CampaignSettings, sc: &Spacecraft, pass: &PassSpec) -> PassRow {
    let dir = settings.pass_dir(&pass.name);
    let hash = settings.hash(pass, sc);
    let stamp = std::fs::read(dir.join(PASS_STAMP))
        .ok()
        .and_then(|bytes| serde_json::from_slice::<Stamp>(&bytes).ok());
    // a pass that could not be calibrated is tried again (its error may have passed)
    if let Some(mut stamp) = stamp
        .clone()
        .filter(|s| s.inputs_sha256 == hash && s.row.status != PassStatus::Error)
    {
        stamp.row.reused = true;
        return stamp.row;
    }
    let history = settings.history_dir(&pass.name);
    let mut row = PassRow {
        name: pass.name.clone(),
        telemetry: pass.telemetry.display().to_string(),
        tle: pass.tle.as_ref().map(|t| t.display().to_string()),
        start: pass.start,
        status: PassStatus::Error,
        failed_sensors: vec![],
        error: None,
        report: None,
        estimates: PassEstimates::default(),
        reused: false,
    };
    if let Err(e) = clear_earlier(&dir, &history, stamp.is_some()) {
        row.error = Some(e);
        return row;
    }
    let inputs = settings.inputs(
        pass.telemetry.clone(),
        pass.tle.clone(),
        None,
        dir.clone(),
        history,
    );
    match pipeline::run(&inputs, &mut Quiet) {
        Ok(outcome) => {
            (row.status, row.failed_sensors) = row::status_of(&outcome);
            row.estimates = row::estimates_of(&outcome);
            row.start = Some(outcome.ctx.telemetry.times[0]);
            row.report = Some(format!("passes/{}/report.html", pass.name));
        }
        Err(e) => row.error = Some(e.to_string()),
    }
    let stamp = Stamp {
        inputs_sha256: hash,
        row: row.clone(),
    };
    let written = std::fs::create_dir_all(&dir).ok().and_then(|()| {
        let json = serde_json::to_string_pretty(&stamp).ok()?;
        crate::io::write_atomic(&dir.join(PASS_STAMP), json.as_bytes()).ok()
    });
    if written.is_none() {
        row.error
            .get_or_insert_with(|| format!("{}: cannot write", dir.join(PASS_STAMP).display()));
    }
    row
}

/// Removes a pass's earlier outputs before it is calibrated again: only a folder the campaign wrote
/// (one holding its stamp, `ours`); a folder of the pass's name without one is not touched and the
/// pass is refused.
fn clear_earlier(dir: &Path, history: &Path, ours: bool) -> std::result::Result<(), String> {
    if !dir.exists() {
        return Ok(());
    }
    if !ours {
        return Err(format!(
            "{}: exists without a {PASS_STAMP} (not written by a campaign): move it away",
            dir.display()
        ));
    }
    remove_earlier(&[dir, history])
}

/// Removes each of `folders` that exists (outputs the campaign wrote before).
pub(super) fn remove_earlier(folders: &[&Path]) -> std::result::Result<(), String> {
    for old in folders {
        if old.exists() {
            std::fs::remove_dir_all(old).map_err(|e| {
                format!("{}: cannot remove the earlier outputs: {e}", old.display())
            })?;
        }
    }
    Ok(())
}

/// Calibrates every pass (up to `settings.jobs` at once), calling `done` as each ends; the rows in
/// the order of `passes`.
pub fn calibrate_passes(
    settings: &CampaignSettings,
    passes: &[PassSpec],
    done: &(dyn Fn(&PassRow) + Sync),
) -> Result<Vec<PassRow>> {
    let sc = Spacecraft::read_toml(&settings.spacecraft)?;
    check_inputs_outside(settings, passes)?;
    // made before the workers start: two passes ending together would race to make them
    for folder in ["passes", "history"].map(|f| settings.out_dir.join(f)) {
        std::fs::create_dir_all(&folder).map_err(|e| CampaignError::Io {
            path: folder.clone(),
            reason: format!("cannot create: {e}"),
        })?;
    }
    let next = AtomicUsize::new(0);
    let rows: Mutex<Vec<Option<PassRow>>> = Mutex::new(vec![None; passes.len()]);
    std::thread::scope(|s| {
        for _ in 0..settings.jobs.clamp(1, passes.len().max(1)) {
            s.spawn(|| {
                loop {
                    let k = next.fetch_add(1, Ordering::Relaxed);
                    let Some(pass) = passes.get(k) else { break };
                    let row = calibrate_one(settings, &sc, pass);
                    done(&row);
                    if let Ok(mut rows) = rows.lock() {
                        rows[k] = Some(row);
                    }
                }
            });
        }
    });
    let rows = rows.into_inner().unwrap_or_default();
    Ok(rows.into_iter().flatten().collect())
}

/// The rows already in a campaign folder (each pass's `campaign-pass.json`), in time order: the
/// results of passes calibrated elsewhere (a job array writing into one shared folder).
pub fn collect(out_dir: &Path) -> Result<Vec<PassRow>> {
    let dir = out_dir.join("passes");
    let entries = std::fs::read_dir(&dir).map_err(|e| CampaignError::Io {
        path: dir.clone(),
        reason: format!("cannot read: {e}"),
    })?;
    let mut rows = vec![];
    for entry in entries.flatten() {
        let path = entry.path().join(PASS_STAMP);
        let Ok(bytes) = std::fs::read(&path) else {
            continue;
        };
        let stamp: Stamp = serde_json::from_slice(&bytes).map_err(|e| CampaignError::Io {
            path: path.clone(),
            reason: e.to_string(),
        })?;
        rows.push(stamp.row);
    }
    if rows.is_empty() {
        return Err(CampaignError::Io {
            path: dir,
            reason: format!("no pass folder with a {PASS_STAMP}"),
        });
    }
    rows.sort_by(|a, b| a.start.cmp(&b.start).then_with(|| a.name.cmp(&b.name)));
    Ok(rows)
}

/// The magnetometer matrix elements in the order of [`PassEstimates::matrix`].
const MATRIX_ELEMENTS: [&str; 6] = ["xx", "xy", "xz", "yy", "yz", "zz"];

/// Every trended parameter's name and unit: the magnetometer's bias and matrix, each photodiode's
/// I0 and dark level (the photodiodes of any row), the UV I0.
fn parameters(rows: &[PassRow]) -> Vec<(String, &'static str)> {
    let mut list: Vec<(String, &'static str)> = ["x", "y", "z"]
        .iter()
        .map(|a| (format!("magnetometer.bias_{a}_nt"), "nT"))
        .chain(
            MATRIX_ELEMENTS
                .iter()
                .map(|e| (format!("magnetometer.matrix_{e}"), "1")),
        )
        .collect();
    let mut names: Vec<&str> = vec![];
    for p in rows.iter().flat_map(|r| &r.estimates.photodiodes) {
        if !names.contains(&p.name.as_str()) {
            names.push(&p.name);
        }
    }
    for name in names {
        list.push((format!("{name}.i0_counts"), "counts"));
        list.push((format!("{name}.dark_counts"), "counts"));
    }
    list.push(("uv.i0_counts".to_owned(), "counts"));
    list
}

/// A row's estimate of the parameter named as [`parameters`] names it.
pub fn estimate_of(parameter: &str, e: &PassEstimates) -> Option<Estimate> {
    if let Some(axis) = parameter
        .strip_prefix("magnetometer.bias_")
        .and_then(|r| r.strip_suffix("_nt"))
    {
        return e
            .bias_nt
            .get(["x", "y", "z"].iter().position(|a| *a == axis)?)
            .copied()
            .flatten();
    }
    if let Some(element) = parameter.strip_prefix("magnetometer.matrix_") {
        return e
            .matrix
            .get(MATRIX_ELEMENTS.iter().position(|m| *m == element)?)
            .copied()
            .flatten();
    }
    if parameter == "uv.i0_counts" {
        return e.uv_i0;
    }
    let (name, what) = parameter.rsplit_once('.')?;
    let pd = e.photodiodes.iter().find(|p| p.name == name)?;
    match what {
        "i0_counts" => pd.i0,
        "dark_counts" => pd.dark,
        _ => None,
    }
}

/// The value of [`estimate_of`].
pub fn value_of(parameter: &str, e: &PassEstimates) -> Option<f64> {
    estimate_of(parameter, e).map(|x| x.value)
}

/// The points of `parameter` over the calibrated `rows`, days since `reference`.
pub fn points_of(parameter: &str, rows: &[PassRow], reference: Option<Epoch>) -> Vec<Point> {
    let days = |r: &PassRow| Some(r.start?.seconds_since(&reference?) / 86_400.0);
    rows.iter()
        .enumerate()
        .filter(|(_, r)| r.status != PassStatus::Error)
        .filter_map(|(pass, r)| {
            let e = estimate_of(parameter, &r.estimates)?;
            Some(Point {
                pass,
                days: days(r)?,
                value: e.value,
                sigma: e.sigma,
            })
        })
        .collect()
}

/// The campaign document of `rows`: every parameter's trend and flags, the damping of the mean
/// rate (days from `launch`, else from the first pass) and the summary.
pub fn trends_of(
    spacecraft: &Spacecraft,
    rows: Vec<PassRow>,
    flag_sigmas: f64,
) -> CampaignDocument {
    let reference = rows.iter().filter_map(|r| r.start).min();
    let mut trends: Vec<Trend> = vec![];
    let mut judged: Vec<(String, Vec<Point>, Vec<trend::Deviation>)> = vec![];
    for (parameter, unit) in parameters(&rows) {
        let points = points_of(&parameter, &rows, reference);
        let Some((t, deviations)) = trend::fit(&parameter, unit, &points) else {
            continue;
        };
        trends.push(t);
        judged.push((parameter, points, deviations));
    }
    let flag_rule = FlagRule::new(flag_sigmas, judged.iter().map(|j| j.2.len()).sum());
    let mut flags: Vec<Flag> = vec![];
    for (parameter, points, deviations) in judged {
        for (pass, expected, sigmas) in deviations {
            if !flag_rule.flags(sigmas) {
                continue;
            }
            let value = points
                .iter()
                .find(|p| p.pass == pass)
                .map_or(f64::NAN, |p| p.value);
            flags.push(Flag {
                pass: rows[pass].name.clone(),
                parameter: parameter.clone(),
                value,
                trend: expected,
                sigmas,
                campaign_p_value: flag_rule.campaign_p_value(sigmas),
            });
        }
    }
    let (damping, damping_withheld) = damping_of(spacecraft, &rows, reference);
    let names = |status: PassStatus| -> Vec<String> {
        rows.iter()
            .filter(|r| r.status == status)
            .map(|r| r.name.clone())
            .collect()
    };
    let mut flagged: Vec<String> = flags.iter().map(|f| f.pass.clone()).collect();
    flagged.sort_by_key(|n| rows.iter().position(|r| &r.name == n));
    flagged.dedup();
    let summary = Summary {
        passes: rows.len(),
        validated: names(PassStatus::Validated).len(),
        failed: names(PassStatus::Failed),
        errors: names(PassStatus::Error),
        flagged,
    };
    CampaignDocument {
        calval_version: env!("CARGO_PKG_VERSION").to_owned(),
        spacecraft: spacecraft.name.clone(),
        reference,
        flag_sigmas,
        flag_rule,
        passes: rows,
        trends,
        damping,
        damping_withheld,
        flags,
        reruns: vec![],
        summary,
    }
}

fn damping_of(
    spacecraft: &Spacecraft,
    rows: &[PassRow],
    reference: Option<Epoch>,
) -> (Option<damping::DampingFit>, Option<String>) {
    let Some(launch) = spacecraft.orbit.launch.or(reference) else {
        return (None, Some("no pass was calibrated".to_owned()));
    };
    let points: Vec<damping::RatePoint> = rows
        .iter()
        .filter_map(|r| {
            let rate = r.estimates.rate_deg_s?;
            Some(damping::RatePoint {
                pass: r.name.clone(),
                days_since_launch: r.start?.seconds_since(&launch) / 86_400.0,
                rate_deg_s: rate.value,
                rate_sigma_deg_s: Some(rate.sigma),
            })
        })
        .collect();
    match damping::fit(points, damping::DEFAULT_THRESHOLD_DEG_S, &launch) {
        Ok(fit) => (Some(fit), None),
        Err(e) => (None, Some(e.to_string())),
    }
}

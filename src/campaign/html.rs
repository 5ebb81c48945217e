//! `campaign.html`: self-contained (inline CSS and SVG, no scripts), with the campaign's verdict,
//! the table of passes with a link to each pass's report, every trend with its 1-sigma band and the
//! flagged passes marked, and the damping trend.

use crate::damping;
use crate::report::{Block, Figure, Report, Section, Series};
use crate::validate::Verdict;

use super::trend::Trend;
use super::{CampaignDocument, Result};

/// Points of each trend line and band.
const TREND_POINTS: usize = 50;

/// The page.
pub fn render(doc: &CampaignDocument) -> std::result::Result<String, crate::report::ReportError> {
    let mut report = Report::new(&format!("Campaign of {}", doc.spacecraft));
    report.sections.push(summary(doc));
    report.sections.push(passes(doc));
    if !doc.reruns.is_empty() {
        report.sections.push(reruns(doc));
    }
    report.sections.push(trends(doc));
    report.sections.push(damping_section(doc));
    report.to_html()
}

fn summary(doc: &CampaignDocument) -> Section {
    let s = &doc.summary;
    let mut section = Section::new("summary", "Summary");
    let verdict = if s.failed.is_empty() && s.errors.is_empty() {
        Verdict::Pass
    } else {
        Verdict::Fail
    };
    section.push(Block::Verdict {
        label: format!(
            "{} of {} passes validated{}{}",
            s.validated,
            s.passes,
            list(", failed: ", &s.failed),
            list(", not calibrated: ", &s.errors)
        ),
        verdict,
    });
    section.push(Block::Text(format!(
        "{} trends fitted (constant plus drift per day, days from {}); {} passes flagged{}. A pass is flagged when one of its parameters is more than {:.2} sigma from the other passes' trend: over the campaign's {} tests, a healthy campaign shows that with the probability of one {}-sigma deviation ({:.2} %).",
        doc.trends.len(),
        doc.reference.map_or("none".to_owned(), |r| r.to_iso8601_ms()),
        s.flagged.len(),
        list(": ", &s.flagged),
        doc.flag_rule.threshold_sigmas,
        doc.flag_rule.tests,
        doc.flag_sigmas,
        100.0 * doc.flag_rule.false_alarm_probability,
    )));
    section
}

fn list(prefix: &str, names: &[String]) -> String {
    if names.is_empty() {
        String::new()
    } else {
        format!("{prefix}{}", names.join(", "))
    }
}

fn reruns(doc: &CampaignDocument) -> Section {
    let mut section = Section::new("reruns", "Flagged passes with their trend prior");
    section.push(Block::Text(
        "Each flagged pass calibrated again with the other passes' trends as its magnetometer prior: a pass that only scattered takes it, one whose magnetometer changed contradicts it and is calibrated alone. The trends above are those of the passes alone.".to_owned(),
    ));
    section.push(Block::Table {
        header: ["pass", "prior", "re-run"].map(str::to_owned).to_vec(),
        rows: doc
            .reruns
            .iter()
            .map(|r| {
                vec![
                    r.pass.clone(),
                    r.prior.clone().unwrap_or_else(|| "-".to_owned()),
                    r.words(),
                ]
            })
            .collect(),
    });
    section.push(Block::Links(
        doc.reruns
            .iter()
            .filter_map(|r| {
                Some((
                    format!("{} with its trend prior", r.pass),
                    r.report.clone()?,
                ))
            })
            .collect(),
    ));
    section
}

fn passes(doc: &CampaignDocument) -> Section {
    let mut section = Section::new("passes", "Passes");
    let rows = doc
        .passes
        .iter()
        .map(|r| {
            let flags: Vec<&str> = doc
                .flags
                .iter()
                .filter(|f| f.pass == r.name)
                .map(|f| f.parameter.as_str())
                .collect();
            vec![
                r.name.clone(),
                r.start.map_or("unknown".to_owned(), |t| t.to_iso8601_ms()),
                r.status.words(&r.failed_sensors, r.error.as_deref()),
                if flags.is_empty() {
                    "-".to_owned()
                } else {
                    flags.join(", ")
                },
                if r.reused { "reused" } else { "calibrated" }.to_owned(),
            ]
        })
        .collect();
    section.push(Block::Table {
        header: ["pass", "start", "status", "flagged parameters", "this run"]
            .map(str::to_owned)
            .to_vec(),
        rows,
    });
    section.push(Block::Text("Each pass's own report:".to_owned()));
    section.push(Block::Links(
        doc.passes
            .iter()
            .filter_map(|r| Some((r.name.clone(), r.report.clone()?)))
            .collect(),
    ));
    section
}

fn trends(doc: &CampaignDocument) -> Section {
    let mut section = Section::new("trends", "Calibration trends");
    section.push(Block::Table {
        header: [
            "parameter",
            "unit",
            "passes",
            "value at the first pass",
            "drift per day",
            "reduced chi2",
        ]
        .map(str::to_owned)
        .to_vec(),
        rows: doc
            .trends
            .iter()
            .map(|t| {
                vec![
                    t.parameter.clone(),
                    t.unit.to_owned(),
                    t.passes_used.to_string(),
                    format!("{:.6} +- {:.6}", t.value, t.value_sigma),
                    format!("{:.3e} +- {:.3e}", t.drift_per_day, t.drift_sigma_per_day),
                    format!("{:.2}", t.chi2_reduced),
                ]
            })
            .collect(),
    });
    for t in &doc.trends {
        section.push(Block::Figure(trend_figure(doc, t)));
    }
    section
}

/// The passes' values of a trend, its line, its 1-sigma band and its flagged passes.
fn trend_figure(doc: &CampaignDocument, t: &Trend) -> Figure {
    let reference = doc.reference;
    let day = |name: &str| {
        let r = doc.passes.iter().find(|r| r.name == name)?;
        Some(r.start?.seconds_since(&reference?) / 86_400.0)
    };
    let value_of = |name: &str| -> Option<f64> {
        doc.passes
            .iter()
            .find(|r| r.name == name)
            .and_then(|r| super::run::value_of(&t.parameter, &r.estimates))
    };
    let points: Vec<(f64, f64)> = doc
        .passes
        .iter()
        .filter_map(|r| Some((day(&r.name)?, value_of(&r.name)?)))
        .collect();
    let last = points.iter().map(|p| p.0).fold(0.0, f64::max);
    let grid = |k: usize| last * k as f64 / TREND_POINTS as f64;
    let at = |d: f64, k: f64| {
        let variance = t.value_sigma.powi(2)
            + 2.0 * d * t.value_drift_covariance
            + (d * t.drift_sigma_per_day).powi(2);
        let sigma = variance.max(0.0).sqrt();
        t.value + t.drift_per_day * d + k * sigma
    };
    let line = |k: f64| {
        (0..=TREND_POINTS)
            .map(|i| (grid(i), at(grid(i), k)))
            .collect()
    };
    let flagged: Vec<(f64, f64)> = doc
        .flags
        .iter()
        .filter(|f| f.parameter == t.parameter)
        .filter_map(|f| Some((day(&f.pass)?, f.value)))
        .collect();
    let id = format!("fig-trend-{}", t.parameter.replace('.', "-"));
    Figure::new(
        &id,
        &format!(
            "{} against days since the first pass, with its trend and 1-sigma band",
            t.parameter
        ),
        "days since the first pass",
        &format!("{}, {}", t.parameter, t.unit),
    )
    .with(Series::points("passes", points))
    .with(Series::line("trend", line(0.0)))
    .with(Series::dashed("1-sigma band", line(1.0)).colored(2))
    .with(Series::dashed("1-sigma band", line(-1.0)).colored(2))
    .with(Series::points("flagged", flagged).colored(3))
}

fn damping_section(doc: &CampaignDocument) -> Section {
    let mut section = Section::new("damping", "Damping of the body rate");
    match &doc.damping {
        Some(fit) => {
            section.push(Block::Text(format!(
                "{} passes with a converged attitude; model {}, R^2 {:.3}; magnetic orientation (|w| below {} deg/s) {}.",
                fit.passes.len(),
                fit.model.words(),
                fit.r_squared,
                fit.threshold_deg_s,
                match (&fit.orientation_date, fit.orientation_day_sigma) {
                    (Some(date), Some(s)) => format!("predicted on {date} (+- {s:.1} days)"),
                    _ => format!(
                        "not predicted: {}",
                        fit.prediction_withheld.as_deref().unwrap_or("the rate does not decrease")
                    ),
                }
            )));
            section.push(Block::Figure(damping::figure(fit)));
        }
        None => {
            section.push(Block::Text(format!(
                "No damping trend: {}.",
                doc.damping_withheld.as_deref().unwrap_or("no pass")
            )));
        }
    }
    section
}

/// Writes `campaign.json` and `campaign.html` into the campaign folder, each atomically.
pub fn write(doc: &CampaignDocument, out_dir: &std::path::Path) -> Result<()> {
    let html = render(doc).map_err(|e| super::CampaignError::Io {
        path: out_dir.join("campaign.html"),
        reason: e.to_string(),
    })?;
    for (name, text) in [("campaign.json", doc.to_json()), ("campaign.html", html)] {
        let path = out_dir.join(name);
        crate::io::write_atomic(&path, text.as_bytes()).map_err(|e| super::CampaignError::Io {
            path: path.clone(),
            reason: e.to_string(),
        })?;
    }
    Ok(())
}

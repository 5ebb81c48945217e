//! The multi-pass damping trend of a pass's report: every pass of the spacecraft's history (the
//! current one included, once it is appended) with a converged attitude, fitted by
//! [`crate::damping::fit`].

use std::path::{Path, PathBuf};

use crate::calibrate::history::{CalibrationDocument, read_folder};
use crate::damping::{
    DEFAULT_THRESHOLD_DEG_S, DampingFit, DampingModel, figure, fit, points_from_history,
};
use crate::report::{Block, Section};
use crate::spacecraft::Spacecraft;

/// The trend over the history, or why there is none.
#[derive(Debug, Clone)]
pub struct DampingTrend {
    /// The history folder read.
    pub folder: PathBuf,
    /// Passes with a rate (converged attitude), one per pass start.
    pub passes_with_rate: usize,
    /// History files that could not be read (left out).
    pub unreadable: Vec<PathBuf>,
    /// Whether the days count from the spacecraft file's `[orbit] launch` (else from the first
    /// pass).
    pub launch_from_file: bool,
    /// The fit, with at least two passes on different days.
    pub fit: Option<DampingFit>,
}

/// The trend of spacecraft `sc` over the history folder `folder`, with `this` pass's document (its
/// future history file and content) when it is not yet written there.
pub fn trend(
    sc: &Spacecraft,
    folder: &Path,
    this: Option<(&Path, &CalibrationDocument)>,
) -> DampingTrend {
    let (mut docs, unreadable) = read_folder(folder);
    docs.extend(this.map(|(p, d)| (p.to_owned(), d.clone())));
    let first_start = docs
        .iter()
        .filter(|(_, d)| d.attitude.is_some())
        .map(|(_, d)| d.pass.start)
        .min();
    let launch = sc.orbit.launch.or(first_start);
    let points = launch.map_or_else(Vec::new, |l| points_from_history(&docs, &sc.name, &l));
    let passes_with_rate = points.len();
    let fit = launch.and_then(|l| fit(points, DEFAULT_THRESHOLD_DEG_S, &l).ok());
    DampingTrend {
        folder: folder.to_owned(),
        passes_with_rate,
        unreadable,
        launch_from_file: sc.orbit.launch.is_some(),
        fit,
    }
}

fn fmt(x: f64, decimals: usize) -> String {
    if x.is_finite() {
        format!("{x:.decimals$}")
    } else {
        "-".into()
    }
}

/// The report's section: the figure and the fit's numbers, or why there is no trend yet.
pub fn section(t: &DampingTrend) -> Section {
    let mut s = Section::new("damping", "Multi-pass damping trend");
    let Some(f) = &t.fit else {
        s.push(Block::Text(format!(
            "The damping trend needs at least two passes with a rate (a converged attitude, on different days) in the history {}; it has {}.",
            t.folder.display(),
            t.passes_with_rate
        )));
        return s;
    };
    let from = if t.launch_from_file {
        format!("launch {} (spacecraft file)", f.launch)
    } else {
        format!(
            "the first pass, {} (the spacecraft file gives no [orbit] launch)",
            f.launch
        )
    };
    s.push(Block::Figure(figure(f)));
    s.push(Block::Text(format!(
        "Mean |w| of {} passes in the history {} against days since {from}. {}",
        f.passes.len(),
        t.folder.display(),
        fit_words(f)
    )));
    s.push(Block::Table {
        header: ["pass start", "days", "|w|, deg/s", "1-sigma, deg/s"]
            .map(String::from)
            .to_vec(),
        rows: f
            .passes
            .iter()
            .map(|p| {
                vec![
                    p.pass.clone(),
                    fmt(p.days_since_launch, 2),
                    fmt(p.rate_deg_s, 4),
                    p.rate_sigma_deg_s.map_or("-".into(), |v| fmt(v, 4)),
                ]
            })
            .collect(),
    });
    if !t.unreadable.is_empty() {
        s.push(Block::Text(format!(
            "Left out, unreadable: {}.",
            t.unreadable
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        )));
    }
    s
}

/// The two models, the choice and the prediction, in words.
fn fit_words(f: &DampingFit) -> String {
    let line = format!(
        "Straight line: slope {} +- {} deg/s per day, |w| {} +- {} deg/s at day 0, residual rms {} deg/s, AIC {}.",
        fmt(f.slope_deg_s_per_day, 4),
        fmt(f.slope_sigma_deg_s_per_day, 4),
        fmt(f.rate_at_launch_deg_s, 3),
        fmt(f.rate_at_launch_sigma_deg_s, 3),
        fmt(f.residual_rms_deg_s, 4),
        fmt(f.linear_aic, 1),
    );
    let exponential = f.exponential.as_ref().map_or_else(
        || " Exponential: not fitted (a rate is not positive).".to_owned(),
        |e| {
            format!(
                " Exponential: decay time {} +- {} days, |w| {} +- {} deg/s at day 0, residual rms {} deg/s, AIC {}.",
                fmt(e.decay_time_days, 2),
                fmt(e.decay_time_sigma_days, 2),
                fmt(e.rate_at_launch_deg_s, 3),
                fmt(e.rate_at_launch_sigma_deg_s, 3),
                fmt(e.residual_rms_deg_s, 4),
                fmt(e.aic, 1),
            )
        },
    );
    let settled = f.linear_to_settled.as_ref().map_or_else(
        || " Linear to settled: not fitted (fewer than five passes on four days, fewer than two after a knee, or a rate that does not fall).".to_owned(),
        |s| {
            format!(
                " Linear to settled: slope {} +- {} deg/s per day to a knee on day {} +- {}, settled at {} +- {} deg/s, residual rms {} deg/s, AIC {}.",
                fmt(s.slope_deg_s_per_day, 4),
                fmt(s.slope_sigma_deg_s_per_day, 4),
                fmt(s.orientation_day, 1),
                fmt(s.orientation_day_sigma, 1),
                fmt(s.settled_rate_deg_s, 3),
                fmt(s.settled_rate_sigma_deg_s, 3),
                fmt(s.residual_rms_deg_s, 4),
                fmt(s.aic, 1),
            )
        },
    );
    let orientation = match (
        f.orientation_day,
        f.orientation_day_sigma,
        &f.orientation_date,
        &f.prediction_withheld,
    ) {
        (Some(d), Some(sd), Some(date), _) if f.model == DampingModel::LinearToSettled => format!(
            "magnetic orientation (the end of the damping) on day {} +- {}, {date}",
            fmt(d, 1),
            fmt(sd, 1)
        ),
        (Some(d), Some(sd), Some(date), _) => format!(
            "magnetic orientation (|w| at {} deg/s) predicted on day {} +- {}, {date}",
            fmt(f.threshold_deg_s, 2),
            fmt(d, 1),
            fmt(sd, 1)
        ),
        (_, _, _, Some(why)) => format!("no date of magnetic orientation predicted: {why}"),
        _ => format!(
            "the {} model does not reach {} deg/s: no date of magnetic orientation",
            f.model.words(),
            fmt(f.threshold_deg_s, 2)
        ),
    };
    format!(
        "{line}{exponential}{settled} The {} model is chosen (the smallest AIC), R^2 {}; {orientation}.",
        f.model.words(),
        fmt(f.r_squared, 3),
    )
}

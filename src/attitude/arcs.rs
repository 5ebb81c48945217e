//! Passes with data gaps (two ground-station contacts in one file, a dropped downlink): arcs.
//!
//! - A gap longer than [`ArcSettings::separate_gap_s`] always cuts the pass into arcs, each with an
//!   input of its own ([`AttitudeInput`] tabulates the environment over its own span only), so that a
//!   gap of a day costs no more than its samples: nothing is sampled or propagated across it. The
//!   caller fits each arc and merges them with [`merge`].
//! - Across a shorter gap one arc (or overlapping windows) is fitted through it; when that does not
//!   fit within the noise and the pass has gaps of at least [`ArcSettings::split_gap_s`], the pass is
//!   fitted as arcs cut at those gaps (`gaps::or_arcs`): the data on the two sides of such a gap
//!   may not belong to one predictable motion.
//!
//! Across the shorter gaps, arcs shorter than [`ArcSettings::min_arc_s`] are not cut off: they stay
//! with their neighbour. Separate arcs are never joined.
//! The arcs' fits are stitched like windows that do not overlap: the arcs' joint calibrations are
//! combined by inverse variance, the status is the worst arc's, and `windows` lists the arcs.
//!
//! The arcs cut at gaps and their merge are in the layer of the windows (`gaps`); this module adds
//! the separate arcs of a pass and their whole fit, above the entry point
//! ([`super::fit_attitude`]).

pub use super::gaps::split_at_gaps;
pub use super::settings::ArcSettings;

use super::fit::fit_attitude;
use super::gaps::merge;
use super::request::FitRequest;
use super::result::{Windowing, WindowingKind};
use super::{AttitudeFit, AttitudeInput, FitSettings, MagCalibration, Result};
use crate::environment::{EnvironmentModel, EnvironmentSample};
use crate::io::telemetry::Telemetry;
use crate::spacecraft::Spacecraft;

/// The pass cut at its gaps of at least `settings.arcs.separate_gap_s` into arcs, each `(first,
/// input)` with an input of its own (`samples[k]`: the environment at `telemetry.times[k]`).
pub fn separate(
    model: &EnvironmentModel<'_>,
    telemetry: &Telemetry,
    samples: &[EnvironmentSample],
    settings: &FitSettings,
) -> Result<Vec<(usize, AttitudeInput)>> {
    let t0 = telemetry.times.first().copied();
    let offsets: Vec<f64> = telemetry
        .times
        .iter()
        .map(|t| t0.map_or(0.0, |t0| t.seconds_since(&t0)))
        .collect();
    // Never joined across such a gap, however short an arc: that would tabulate and propagate
    // across it.
    split_at_gaps(&offsets, settings.arcs.separate_gap_s, 0.0)
        .into_iter()
        .map(|(first, end)| {
            let rows = telemetry.rows(first, end);
            let input = AttitudeInput::from_samples(model, &rows, &samples[first..end])?;
            Ok((first, input))
        })
        .collect()
}

/// The fits of separate arcs (each `(first, input, fit)`) as one fit of the pass.
pub fn merge_separate(
    parts: Vec<(usize, &AttitudeInput, AttitudeFit)>,
    spacecraft: &Spacecraft,
    calibration: &MagCalibration,
    settings: &FitSettings,
) -> Result<AttitudeFit> {
    if parts.len() == 1 {
        return Ok(parts.into_iter().next().expect("one part").2);
    }
    let inputs: Vec<&AttitudeInput> = parts.iter().map(|p| p.1).collect();
    let whole = AttitudeInput::joined(&inputs)?;
    let why = format!(
        "{} arcs separated by data gaps of {:.0} s or more, each fitted on its own",
        parts.len(),
        settings.arcs.separate_gap_s
    );
    let ranges = parts
        .into_iter()
        .map(|(first, input, fit)| (first, first + input.times.len(), fit))
        .collect();
    let windowing = Windowing {
        kind: WindowingKind::SeparateArcs,
        because: why,
    };
    let request = FitRequest::new(&whole, spacecraft, calibration, settings);
    Ok(merge(&request, ranges, windowing))
}

/// The whole fit of a pass from its [`separate`] arcs: [`fit_attitude`] on each, merged.
pub fn fit_separate(
    arcs: &[(usize, AttitudeInput)],
    spacecraft: &Spacecraft,
    calibration: &MagCalibration,
    settings: &FitSettings,
) -> Result<AttitudeFit> {
    let fits = arcs
        .iter()
        .map(|(first, input)| {
            let fit = fit_attitude(input, spacecraft, calibration, settings)?;
            Ok((*first, input, fit))
        })
        .collect::<Result<Vec<_>>>()?;
    merge_separate(fits, spacecraft, calibration, settings)
}

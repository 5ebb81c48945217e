//! The entry points: the whole fit of a pass (global search or a known initial state, then
//! windows, then arcs cut at the gaps, as the pass needs), the refinements of a previous fit, and
//! the residual at a given initial state. Each builds one [`FitRequest`] and carries it down.

use nalgebra::{UnitQuaternion, Vector3};

use super::arc::{Context, Start};
use super::continuation::fit_one_arc_from;
use super::finish::fit_from_minimum;
use super::gaps::{or_arcs, refine_arcs};
use super::problem::Layout;
use super::request::{FitRequest, InitialState};
use super::search::global_fit;
use super::windows::windowed;
use super::{AttitudeFit, AttitudeInput, FitSettings, FitStatus, MagCalibration, Result};
use crate::spacecraft::Spacecraft;

/// The whole fit without a guess: global search, continuation, covariance, analysis; when the
/// pass does not fit in one arc within the noise, overlapping windows (`windows`).
pub fn fit_attitude(
    input: &AttitudeInput,
    spacecraft: &Spacecraft,
    calibration: &MagCalibration,
    settings: &FitSettings,
) -> Result<AttitudeFit> {
    fit_pass(&FitRequest::new(input, spacecraft, calibration, settings))
}

/// [`fit_attitude`] of a request.
fn fit_pass(request: &FitRequest<'_>) -> Result<AttitudeFit> {
    let (ctx, hints) = Context::new(request)?;
    let fit = global_fit(&ctx, &hints)?;
    or_windows(request, fit, None)
}

/// The fit from a known initial state (no global search): the state refined over arcs growing from
/// `first_arc_s` to the whole pass, then as [`fit_attitude`] (windows when one arc does not fit).
/// Used to refine a fit with more data (the Sun term) and to start each window of a windowed fit.
pub fn fit_attitude_from(
    input: &AttitudeInput,
    spacecraft: &Spacecraft,
    calibration: &MagCalibration,
    settings: &FitSettings,
    initial: &InitialState,
    first_arc_s: f64,
) -> Result<AttitudeFit> {
    let request = FitRequest::new(input, spacecraft, calibration, settings);
    fit_pass_from(&request, initial, first_arc_s)
}

/// [`fit_attitude_from`] of a request.
fn fit_pass_from(
    request: &FitRequest<'_>,
    initial: &InitialState,
    first_arc_s: f64,
) -> Result<AttitudeFit> {
    let fit = fit_one_arc_from(request, initial, first_arc_s)?;
    or_windows(request, fit, Some(initial))
}

/// The whole fit of a pass from `initial` when given ([`fit_attitude_from`], arcs from
/// `first_arc_s`), else by the global search ([`fit_attitude`]): the [`super::gaps::WholeFit`] the
/// arcs cut at gaps are fitted with.
fn whole_fit(
    request: &FitRequest<'_>,
    initial: Option<&InitialState>,
    first_arc_s: f64,
) -> Result<AttitudeFit> {
    match initial {
        Some(state) => fit_pass_from(request, state, first_arc_s),
        None => fit_pass(request),
    }
}

/// A previous fit refined with the same or more data (e.g. Sun directions added to the input), from
/// its own initial state: one arc when it was one arc, the same windows (each started from the
/// refined motion of the one before) when it was windowed. `calibration` is best the previous
/// fit's joint calibration, so that the refinement starts at the previous minimum.
pub fn refine_fit(
    input: &AttitudeInput,
    spacecraft: &Spacecraft,
    calibration: &MagCalibration,
    settings: &FitSettings,
    previous: &AttitudeFit,
) -> Result<AttitudeFit> {
    let request = FitRequest::new(input, spacecraft, calibration, settings);
    refine_pass(&request, previous)
}

/// [`refine_fit`] of a request.
fn refine_pass(request: &FitRequest<'_>, previous: &AttitudeFit) -> Result<AttitudeFit> {
    let initial = initial_state_of(previous);
    if !previous.arcs.is_empty() {
        return refine_arcs(request, previous, whole_fit);
    }
    if previous.windows.is_empty() {
        let fit = refine_one_arc(request, previous)?;
        return or_windows(request, fit, Some(&initial));
    }
    windowed_refinement(request, previous, &initial)
}

/// A previous fit refined with more data in the same shape: one arc stays one arc, with no windows
/// tried when it no longer fits within the noise (the Sun term, issue 12: a one-arc motion that the
/// magnetometer fits and the added measurements do not is evidence against those measurements, not
/// a reason to cut the pass into windows that fit each of them apart; on a steady pass with a wrong
/// photodiode normal the windows took minutes per refinement and hid the fault). Windowed and
/// multi-arc fits are refined as [`refine_fit`] does.
pub fn refine_fit_same_shape(
    input: &AttitudeInput,
    spacecraft: &Spacecraft,
    calibration: &MagCalibration,
    settings: &FitSettings,
    previous: &AttitudeFit,
) -> Result<AttitudeFit> {
    let request = FitRequest::new(input, spacecraft, calibration, settings);
    if previous.arcs.is_empty() && previous.windows.is_empty() {
        return refine_one_arc(&request, previous);
    }
    refine_pass(&request, previous)
}

/// A one-arc fit refined from its own minimum, no windows (see `finish::fit_from_minimum`).
fn refine_one_arc(request: &FitRequest<'_>, previous: &AttitudeFit) -> Result<AttitudeFit> {
    let (ctx, hints) = Context::new(request)?;
    let initial = initial_state_of(previous);
    let start = Start {
        q: initial.q_orb_to_body,
        w_rad_s: initial.w_rel_body_rad_s,
    };
    fit_from_minimum(&ctx, &hints, start, &previous.minimum())
}

/// The initial state a fit started from, as a start for refining it.
fn initial_state_of(previous: &AttitudeFit) -> InitialState {
    let x = &previous.xi;
    InitialState {
        q_orb_to_body: x.q_orb_to_body,
        w_rel_body_rad_s: x.w_rel_body_rad_s,
        rods_t: None,
    }
}

/// The windowed refinement of a windowed fit: the same windows from its refined start.
fn windowed_refinement(
    request: &FitRequest<'_>,
    previous: &AttitudeFit,
    initial: &InitialState,
) -> Result<AttitudeFit> {
    let why = previous
        .windowing
        .as_ref()
        .map_or("windowed", |w| w.because.as_str());
    windowed(
        request,
        &format!("{why}; refined from the previous windowed fit"),
        Some(initial),
        &previous.window_minima,
    )
}

/// Residual angles (rms, deg) of the field direction predicted from a given initial state with the
/// initial calibration (a check of a start or of a known solution; no fit).
pub fn residual_rms_deg_at(
    input: &AttitudeInput,
    spacecraft: &Spacecraft,
    calibration: &MagCalibration,
    settings: &FitSettings,
    q0_orb_to_body: &UnitQuaternion<f64>,
    w_rel0_body_rad_s: &Vector3<f64>,
) -> Result<f64> {
    let request = FitRequest::new(input, spacecraft, calibration, settings);
    let (ctx, _) = Context::new(&request)?;
    let start = Start {
        q: *q0_orb_to_body,
        w_rad_s: *w_rel0_body_rad_s,
    };
    let layout = Layout::MOTION;
    let pb = ctx.problem(&start, layout, 0, input.times.len())?;
    let (mag, _) = pb.residual_angles_deg(&Context::theta0(&start, layout, None))?;
    Ok((mag.iter().map(|x| x * x).sum::<f64>() / mag.len().max(1) as f64).sqrt())
}

/// The fit of one pass as it is when it fits in one arc (or windows are off or cannot help); else
/// the windowed fit; when neither fits, arcs cut at the gaps (`gaps::or_arcs`). `initial`: the
/// known initial state the single-arc fit started from, if any.
fn or_windows(
    request: &FitRequest<'_>,
    single: AttitudeFit,
    initial: Option<&InitialState>,
) -> Result<AttitudeFit> {
    let (input, settings) = (request.input, request.settings);
    let offsets_s = input.offsets_s();
    let total_s = offsets_s[offsets_s.len() - 1];
    if single.statistics.chi2_reduced < settings.chi2_converged {
        return Ok(single);
    }
    let best = if settings.windows.apply_to(total_s) {
        let why = format!(
            "one arc over the whole pass ({:.0} s) does not fit within the noise (reduced chi2 {:.2} >= {:.2})",
            total_s, single.statistics.chi2_reduced, settings.chi2_converged,
        );
        // A window whose motion diverges is an outcome of the data, not bad input: the single
        // arc's fit (not converged) is then the result.
        match windowed(request, &why, initial, &[]) {
            Ok(fit) if fit.status == FitStatus::Converged => return Ok(fit),
            Ok(fit) if fit.statistics.chi2_reduced < single.statistics.chi2_reduced => fit,
            _ => single,
        }
    } else {
        single
    };
    // Neither one arc nor windows through the gaps: arcs cut at them.
    match or_arcs(request, &best, whole_fit)? {
        Some(arcs) if arcs.statistics.chi2_reduced < best.statistics.chi2_reduced => Ok(arcs),
        _ => Ok(best),
    }
}

//! Overlapping windows: when one arc over the whole pass does not fit within the noise (a long
//! tumble is chaotic: the hysteresis rods' kinks and any model error grow until a single initial
//! state cannot predict the end of the pass), the pass is cut into overlapping windows of at most
//! `WindowSettings::length_s`, of equal length, and fitted one after the other:
//!
//! - the first window by the global search (or from the known initial state of the fit),
//! - each further window from the state the previous window's motion reaches at its first sample
//!   (attitude, rate and the rods' inductions), refined over arcs growing from half the overlap, so
//!   that the start is always inside an arc the previous window fitted;
//!
//! and stitched: every sample is taken from the window whose centre part covers it (the switch is
//! in the middle of each overlap). The result says which windows, why, and how each fitted.
//!
//! # Statistics of the stitched fit
//! Residual quantiles and attitude sigmas are those of the stitched history (each sample with its
//! own window's motion and calibration). The reduced chi-square is the windows' cost over their
//! degrees of freedom; the overlaps count twice there, as in the calibration estimate, whose bias
//! is the inverse-variance mean of the windows' biases with its sigma inflated by the square root
//! of the samples the windows used over the distinct samples (data used twice is not twice the
//! information).
//!
//! Whether a pass is windowed is decided above this layer (`fit::or_windows`).

use nalgebra::Vector3;

mod stitch;

pub(super) use stitch::stitch;

use super::arc::{Context, Start};
use super::continuation::fit_one_arc_from;
use super::finish::fit_from_minimum;
use super::problem::hamilton_of;
use super::request::{FitRequest, InitialState};
use super::result::{Windowing, WindowingKind};
use super::search::global_fit;
use super::{AttitudeError, AttitudeFit, FitStatus, Minimum, Result, WindowStart};

/// The windows of a pass: sample ranges `first..end` of at most `length_s`, overlapping by at
/// least `overlap_s`, all of one length, covering every sample.
pub(super) fn plan(offsets_s: &[f64], length_s: f64, overlap_s: f64) -> Vec<(usize, usize)> {
    let n = offsets_s.len();
    let total_s = offsets_s[n - 1];
    if total_s <= length_s {
        return vec![(0, n)];
    }
    let count = ((total_s - overlap_s) / (length_s - overlap_s)).ceil() as usize;
    let len_s = (total_s + (count - 1) as f64 * overlap_s) / count as f64;
    let step_s = len_s - overlap_s;
    (0..count)
        .map(|i| {
            let (t_a, t_b) = (i as f64 * step_s, i as f64 * step_s + len_s);
            let first = offsets_s.partition_point(|&t| t < t_a - 1e-9);
            let end = if i + 1 == count {
                n
            } else {
                offsets_s.partition_point(|&t| t <= t_b + 1e-9)
            };
            (first, end)
        })
        .collect()
}

/// The windowed fit of a pass, `why` it is windowed; window 1 by the global search, or from
/// `initial` when given. Each further window is refined over arcs growing from half the overlap,
/// from the motion of the window before it. A refinement of a windowed fit with the same windows
/// (`minima`, one per window) starts each window at its own minimum before instead, its rods from
/// the motion of the refined window before it (a few iterations where the growing arcs took many
/// solves); a window whose solve from there does not converge is fitted over growing arcs as
/// above. (Starting one solve over a whole window from the refined motion before it, which moves,
/// does not converge on a chaotic motion: the tumbling orbit gave reduced chi2 17 instead of 0.95.)
pub(super) fn windowed(
    request: &FitRequest<'_>,
    why: &str,
    initial: Option<&InitialState>,
    minima: &[Minimum],
) -> Result<AttitudeFit> {
    let (input, settings) = (request.input, request.settings);
    let w = &settings.windows;
    let offsets_s = input.offsets_s();
    let windows = plan(&offsets_s, w.length_s, w.overlap_s);
    let minima = (minima.len() == windows.len()).then_some(minima);
    let because = why.to_owned();
    let why = format!(
        "{why}: {} windows of {:.0} s overlapping by at least {:.0} s",
        windows.len(),
        offsets_s[windows[0].1 - 1],
        w.overlap_s
    );
    let mut fits: Vec<AttitudeFit> = Vec::with_capacity(windows.len());
    let mut reasons = Vec::with_capacity(windows.len());
    let mut next: Option<InitialState> = initial.cloned();
    for (i, &(first, end)) in windows.iter().enumerate() {
        let sub = input.window(first, end)?;
        let sub_request = request.with_input(&sub);
        let start = WindowFrom {
            index: i,
            why: &why,
            state: next.as_ref(),
            minimum: minima.map(|m| &m[i]),
        };
        let (fit, reason) = fit_window(&sub_request, &start)?;
        reasons.push(reason);
        // A window after a gap that it does not overlap starts by the global search.
        if let Some(&(next_first, _)) = windows.get(i + 1).filter(|(f, _)| *f < end) {
            let rods0 = if i == 0 {
                initial.and_then(|s| s.rods_t.clone())
            } else {
                next.as_ref().and_then(|s| s.rods_t.clone())
            };
            next = Some(state_at(&sub_request, &fit, rods0, next_first - first)?);
        } else {
            next = None;
        }
        fits.push(fit);
    }
    let mut fit = stitch(request, &windows, fits, reasons);
    fit.windowing = Some(Windowing {
        kind: WindowingKind::Windows,
        because,
    });
    Ok(fit)
}

/// What window `index` of a windowed fit starts from.
struct WindowFrom<'a> {
    index: usize,
    /// Why the pass is windowed, and how (window 1's reason begins with it).
    why: &'a str,
    /// The known initial state (window 1) or the motion of the window before it; None: the
    /// global search.
    state: Option<&'a InitialState>,
    /// The window's own minimum in the windowed fit a refinement refines.
    minimum: Option<&'a Minimum>,
}

/// One window's fit and how it started (the enum and the words).
fn fit_window(
    sub: &FitRequest<'_>,
    from: &WindowFrom<'_>,
) -> Result<(AttitudeFit, (WindowStart, String))> {
    let (i, why) = (from.index, from.why);
    let Some(state) = from.state else {
        let (ctx, hints) = Context::new(sub)?;
        let words = format!("{why}; window {} by the global search", i + 1);
        return Ok((
            global_fit(&ctx, &hints)?,
            (WindowStart::GlobalSearch, words),
        ));
    };
    if let Some(m) = from.minimum
        && let Some(fit) = from_minimum(sub, state, m)?
    {
        let words = if i == 0 {
            format!("{why}; window 1 from its own minimum before")
        } else {
            format!(
                "window {} from its own minimum before, the rods from the motion of window {i}",
                i + 1
            )
        };
        return Ok((fit, (WindowStart::PreviousMinimum, words)));
    }
    let reason = if i == 0 {
        (
            WindowStart::KnownState,
            format!("{why}; window 1 from the known initial state"),
        )
    } else {
        (
            WindowStart::PreviousWindow,
            format!(
                "window {} from the motion of window {i} at {}",
                i + 1,
                sub.input.times[0].to_iso8601_ms()
            ),
        )
    };
    let overlap_s = sub.settings.windows.overlap_s;
    Ok((fit_one_arc_from(sub, state, 0.5 * overlap_s)?, reason))
}

/// A window of a refinement from its own minimum before (`finish::fit_from_minimum`), the rods at
/// its start from `state` (the motion of the window before it, or the known initial state); None
/// when that solve does not converge or its motion diverges (the window is then fitted from
/// `state` over growing arcs).
fn from_minimum(
    sub: &FitRequest<'_>,
    state: &InitialState,
    minimum: &Minimum,
) -> Result<Option<AttitudeFit>> {
    let (mut ctx, hints) = Context::new(sub)?;
    ctx.rods0_t = state.rods_t.clone();
    let start = Start {
        q: minimum.xi.q_orb_to_body,
        w_rad_s: minimum.xi.w_rel_body_rad_s,
    };
    // a motion that diverges from there is an outcome (the growing arcs then); bad input is not
    match fit_from_minimum(&ctx, &hints, start, minimum) {
        Ok(fit) => Ok(Some(fit).filter(|f| f.status == FitStatus::Converged)),
        Err(AttitudeError::Diverged { .. }) => Ok(None),
        Err(e) => Err(e),
    }
}

/// The state a window's fitted motion reaches at its sample `k` (attitude, relative rate, rods).
fn state_at(
    sub: &FitRequest<'_>,
    fit: &AttitudeFit,
    rods0_t: Option<Vec<f64>>,
    k: usize,
) -> Result<InitialState> {
    let (ctx, _) = Context::new(sub)?;
    let x = &fit.xi;
    let (q0, w0) = (x.q_orb_to_body, x.w_rel_body_rad_s);
    let traj = ctx.dynamics.propagate(
        &sub.input.table,
        hamilton_of(&q0),
        [w0.x, w0.y, w0.z],
        x.dipole_scale.unwrap_or(1.0),
        x.inertia_scale.map(|c| [c[0] - 1.0, c[1] - 1.0]),
        rods0_t.as_deref(),
        0.0,
        &ctx.offsets_s[..=k],
        ctx.h_max_s,
    )?;
    let q = traj.q_orb_to_body[k];
    let w = traj.w_rel_body_rad_s[k];
    Ok(InitialState {
        q_orb_to_body: nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            q[0], q[1], q[2], q[3],
        )),
        w_rel_body_rad_s: Vector3::new(w[0], w[1], w[2]),
        rods_t: Some(traj.rods_end_t),
    })
}

#[cfg(test)]
mod tests {
    use super::plan;

    #[test]
    fn windows_cover_the_pass_with_the_overlap() {
        let t: Vec<f64> = (0..=5600).map(f64::from).collect();
        let w = plan(&t, 2400.0, 600.0);
        assert_eq!(w.len(), 3);
        assert_eq!(w[0].0, 0);
        assert_eq!(w[2].1, t.len());
        for p in w.windows(2) {
            let overlap = t[p[0].1 - 1] - t[p[1].0];
            assert!(overlap >= 600.0 - 1.0, "{overlap}");
        }
        for &(a, b) in &w {
            assert!(t[b - 1] - t[a] <= 2400.0 + 1e-9);
        }
        assert_eq!(plan(&t[..2000], 2400.0, 600.0), vec![(0, 2000)]);
    }
}

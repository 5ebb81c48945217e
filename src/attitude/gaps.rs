//! Arcs cut at the data gaps of a pass (see [`super::arcs`]): the sample ranges between the gaps,
//! the fit of a pass as arcs when one arc or windows through its gaps did not fit (`or_arcs`),
//! the refinement of such a fit, and the merge of the arcs' fits into one fit of the pass.
//!
//! Each arc is fitted as a whole pass is (one arc, else windows, else arcs), by the entry point
//! of the layer above ([`super::fit`]), which passes itself down as a [`WholeFit`] so that this
//! layer does not import it.

use super::request::{FitRequest, InitialState};
use super::result::{Windowing, WindowingKind};
use super::windows::{stitch, windowed};
use super::{AttitudeFit, FitStatus, Result, WindowStart};

/// The whole fit of a pass (one arc, else windows, else arcs): from a known initial state refined
/// over arcs from `first_arc_s`, or without one by the global search.
pub(super) type WholeFit = fn(&FitRequest<'_>, Option<&InitialState>, f64) -> Result<AttitudeFit>;

/// The sample ranges `first..end` between the gaps of at least `min_gap_s`, each at least
/// `min_arc_s` long (a shorter one is joined to its neighbour).
pub fn split_at_gaps(offsets_s: &[f64], min_gap_s: f64, min_arc_s: f64) -> Vec<(usize, usize)> {
    let n = offsets_s.len();
    let mut cuts: Vec<usize> = (1..n)
        .filter(|&k| offsets_s[k] - offsets_s[k - 1] >= min_gap_s)
        .collect();
    let span = |a: usize, b: usize| offsets_s[b - 1] - offsets_s[a];
    // Drop the cuts that leave an arc too short, shortest arc first.
    loop {
        let bounds: Vec<usize> = std::iter::once(0)
            .chain(cuts.iter().copied())
            .chain(std::iter::once(n))
            .collect();
        let shortest = (0..bounds.len() - 1)
            .map(|i| (i, span(bounds[i], bounds[i + 1])))
            .filter(|&(_, s)| s < min_arc_s)
            .min_by(|a, b| a.1.total_cmp(&b.1));
        let Some((i, _)) = shortest else {
            return bounds.windows(2).map(|w| (w[0], w[1])).collect();
        };
        if cuts.is_empty() {
            return vec![(0, n)];
        }
        // Join the short arc i to its shorter-gap neighbour: remove cut i-1 or cut i.
        let gap = |c: usize| offsets_s[cuts[c]] - offsets_s[cuts[c] - 1];
        let remove = match (i.checked_sub(1), (i < cuts.len()).then_some(i)) {
            (Some(a), Some(b)) => {
                if gap(a) <= gap(b) {
                    a
                } else {
                    b
                }
            }
            (Some(a), None) => a,
            (None, Some(b)) => b,
            (None, None) => return vec![(0, n)],
        };
        cuts.remove(remove);
    }
}

/// The fit of a pass whose single arc did not fit: arcs cut at the gaps of at least
/// `split_gap_s`, each fitted on its own (and windowed when it needs to be), stitched; `None` when
/// the pass has no such gap. Each arc is fitted with `whole`.
pub(super) fn or_arcs(
    request: &FitRequest<'_>,
    single: &AttitudeFit,
    whole: WholeFit,
) -> Result<Option<AttitudeFit>> {
    let (input, settings) = (request.input, request.settings);
    let a = &settings.arcs;
    let arcs = split_at_gaps(&input.offsets_s(), a.split_gap_s, a.min_arc_s);
    if arcs.len() < 2 {
        return Ok(None);
    }
    let why = format!(
        "one arc through the data gaps does not fit within the noise (reduced chi2 {:.2}): {} arcs cut at gaps of {:.0} s or more",
        single.statistics.chi2_reduced,
        arcs.len(),
        a.split_gap_s
    );
    let parts = arcs
        .iter()
        .map(|&(first, end)| {
            let sub = input.window(first, end)?;
            let fit = fit_arc(&request.with_input(&sub), &why, None, whole)?;
            Ok((first, end, fit))
        })
        .collect::<Result<Vec<_>>>()?;
    let windowing = Windowing {
        kind: WindowingKind::ArcsAtGaps,
        because: why,
    };
    Ok(Some(merge(request, parts, windowing)))
}

/// One arc of a pass that one arc (or windows) through its gaps did not fit. An arc longer than a
/// window is windowed, as the pass was: a single arc over most of a tumbling orbit can reach a
/// reduced chi-square under the convergence limit and still be off by several of its own sigmas
/// (seen on the tumbling orbit with a 5-min gap: 0.09 deg from the truth against a sigma of 0.01
/// deg, where the windows of the same pass without the gap are 0.026 deg off). The single arc is
/// the fallback when the windows do not converge. From `initial` when given, else by the global
/// search; the single arc (with its windows and arcs when it needs them) by `whole`.
fn fit_arc(
    request: &FitRequest<'_>,
    why: &str,
    initial: Option<&InitialState>,
    whole: WholeFit,
) -> Result<AttitudeFit> {
    let (input, settings) = (request.input, request.settings);
    let total_s = input.offsets_s().last().copied().unwrap_or(0.0);
    let single = || whole(request, initial, total_s);
    if !settings.windows.apply_to(total_s) {
        return single();
    }
    let why = format!("{why}; an arc of {total_s:.0} s, longer than a window");
    match windowed(request, &why, initial, &[]) {
        Ok(fit) if fit.status == FitStatus::Converged => Ok(fit),
        // A window whose motion diverges is an outcome of the data: the single arc is tried.
        Ok(windowed) => {
            let one = single()?;
            Ok(
                if windowed.statistics.chi2_reduced < one.statistics.chi2_reduced {
                    windowed
                } else {
                    one
                },
            )
        }
        Err(_) => single(),
    }
}

/// The arcs' fits (`first..end` of the request's input each) as one fit of it.
pub(super) fn merge(
    request: &FitRequest<'_>,
    parts: Vec<(usize, usize, AttitudeFit)>,
    windowing: Windowing,
) -> AttitudeFit {
    let why = &windowing.because;
    if parts.len() == 1 {
        return parts.into_iter().next().expect("one part").2;
    }
    let ranges: Vec<(usize, usize)> = parts.iter().map(|p| (p.0, p.1)).collect();
    let reasons: Vec<(WindowStart, String)> = parts
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let kind = if p.2.windows.is_empty() {
                "one arc"
            } else {
                "windowed"
            };
            let words = format!("{why}; arc {} ({kind}, {})", i + 1, p.2.status.words());
            (WindowStart::SeparateArc, words)
        })
        .collect();
    let fits: Vec<AttitudeFit> = parts.into_iter().map(|p| p.2).collect();
    let rejected = fits.iter().map(|f| f.statistics.rejected).sum();
    let mut fit = stitch(request, &ranges, fits, reasons);
    fit.statistics.rejected = rejected;
    fit.windowing = Some(windowing);
    fit.arcs = ranges;
    fit
}

/// A fit cut into arcs (`previous.arcs`) refined with the same or more data: each arc refined from
/// the state the previous fit gives at its first sample (fitted with `whole`), then merged again.
pub(super) fn refine_arcs(
    request: &FitRequest<'_>,
    previous: &AttitudeFit,
    whole: WholeFit,
) -> Result<AttitudeFit> {
    let input = request.input;
    let windowing = previous.windowing.clone().unwrap_or(Windowing {
        kind: WindowingKind::ArcsAtGaps,
        because: String::new(),
    });
    let why = windowing.because.clone();
    let parts = previous
        .arcs
        .iter()
        .map(|&(first, end)| {
            let sub = input.window(first, end)?;
            let h = &previous.history[first];
            let initial = InitialState {
                q_orb_to_body: h.q_orb_to_body,
                w_rel_body_rad_s: h.w_rel_body_rad_s,
                rods_t: None,
            };
            let fit = fit_arc(&request.with_input(&sub), &why, Some(&initial), whole)?;
            Ok((first, end, fit))
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(merge(request, parts, windowing))
}

#[cfg(test)]
mod tests {
    use super::split_at_gaps;

    #[test]
    fn cuts_at_long_gaps_and_keeps_short_arcs_with_a_neighbour() {
        let mut t: Vec<f64> = (0..600).map(f64::from).collect();
        t.extend((0..600).map(|k| 4000.0 + f64::from(k)));
        t.extend((0..50).map(|k| 90_000.0 + f64::from(k)));
        assert_eq!(split_at_gaps(&t, 30.0, 120.0), vec![(0, 600), (600, 1250)]);
        assert_eq!(
            split_at_gaps(&t, 30.0, 10.0),
            vec![(0, 600), (600, 1200), (1200, 1250)]
        );
        assert_eq!(split_at_gaps(&t[..600], 30.0, 120.0), vec![(0, 600)]);
        assert_eq!(split_at_gaps(&t, 1e6, 120.0), vec![(0, 1250)]);
    }
}

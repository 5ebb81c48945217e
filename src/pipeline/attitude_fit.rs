//! The attitude step of a pass: the magnetometer-only fit (with the k-sigma rejection), then the Sun
//! term. A pass with a data gap of at least `attitude.arcs.separate_gap_s` is fitted as arcs, each
//! with an input of its own (the environment tabulated over the arc only, so that the gap costs
//! nothing), and the arcs' fits are merged into one fit of the pass ([`crate::attitude::arcs`]).

use super::context::PassContext;
use super::sun_term::{self, SunTermReport};
use super::{PipelineError, Result, rejection};
use crate::attitude::arcs;
use crate::attitude::{
    AttitudeFit, AttitudeInput, FitOptions, FitSettings, MagCalibration, fit_attitude,
};
use crate::calibrate::magnetometer::MagnetometerCalibration;
use crate::calibrate::optical::{OpticalCalibration, SunProjection};

/// One arc of the pass: its samples `first..end`, its input and its fit.
pub(super) struct ArcFit {
    pub first: usize,
    pub input: AttitudeInput,
    pub fit: AttitudeFit,
}

/// The magnetometer-only fit of a pass with what a refinement of it needs.
pub(super) struct PassFit {
    pub arcs: Vec<ArcFit>,
    pub calibration: MagCalibration,
    pub settings: FitSettings,
    /// The fit of the whole pass (the arcs merged).
    pub fit: AttitudeFit,
}

fn step_error(
    ctx: &PassContext,
    step: &'static str,
) -> impl Fn(crate::attitude::AttitudeError) -> PipelineError {
    let path = ctx.telemetry_path.clone();
    move |source| PipelineError::Attitude {
        step,
        telemetry: path.clone(),
        source,
    }
}

/// The attitude fit, starting from the magnitude-only calibration, with the joint refinement of bias
/// and matrix on (the magnitude-only calibration is weak on magnetically stabilised passes, and the
/// joint one resolves what magnitudes cannot: the rotation part of the sensor matrix).
pub(super) fn fit_pass(
    ctx: &mut PassContext,
    magcal: &MagnetometerCalibration,
    options: &FitOptions,
) -> Result<PassFit> {
    // The magnitude-only bias starts the joint refinement; the matrix starts from identity, because
    // the fit refines a lower-triangular correction (sensor x axis exact, the usual convention of
    // axis non-orthogonality), which the symmetric S of the magnitude-only fit is not.
    let calibration = MagCalibration {
        bias_nt: nalgebra::Vector3::from(magcal.bias_nt),
        ..MagCalibration::uncalibrated(
            ctx.spacecraft.magnetometer.dcm_body_to_mag,
            ctx.spacecraft.magnetometer.noise_sigma_nt,
        )
    };
    // The pass refines its fit several times and keeps one: only that one gets the oscillation
    // period (`whole_input`).
    let settings = options.apply(FitSettings {
        joint_calibration: true,
        oscillation_period: false,
        ..FitSettings::default()
    });
    let arcs = arcs::separate(
        &ctx.environment_model(),
        &ctx.telemetry,
        &ctx.env,
        &settings,
    )
    .map_err(step_error(ctx, "attitude input"))?;
    let mut parts = Vec::with_capacity(arcs.len());
    for (first, mut input) in arcs {
        let fit = fit_attitude(&input, &ctx.spacecraft, &calibration, &settings)
            .map_err(step_error(ctx, "attitude reconstruction"))?;
        let fit =
            rejection::reject_and_refine(ctx, first, &mut input, &calibration, &settings, fit)?;
        parts.push(ArcFit { first, input, fit });
    }
    let fit = merged(ctx, &calibration, &settings, &parts, |p| p.fit.clone())?;
    Ok(PassFit {
        arcs: parts,
        calibration,
        settings,
        fit,
    })
}

/// The input of the whole pass its `arcs` were fitted on: the one arc's, else the arcs' joined.
pub(super) fn whole_input<'a>(
    ctx: &PassContext,
    arcs: &'a [ArcFit],
) -> Result<std::borrow::Cow<'a, AttitudeInput>> {
    if let [arc] = arcs {
        return Ok(std::borrow::Cow::Borrowed(&arc.input));
    }
    let inputs: Vec<&AttitudeInput> = arcs.iter().map(|a| &a.input).collect();
    AttitudeInput::joined(&inputs)
        .map(std::borrow::Cow::Owned)
        .map_err(step_error(ctx, "attitude arcs"))
}

/// The arcs' fits (as `pick` gives them) merged into one fit of the pass.
fn merged(
    ctx: &PassContext,
    calibration: &MagCalibration,
    settings: &FitSettings,
    parts: &[ArcFit],
    pick: impl Fn(&ArcFit) -> AttitudeFit,
) -> Result<AttitudeFit> {
    let fits = parts.iter().map(|p| (p.first, &p.input, pick(p))).collect();
    arcs::merge_separate(fits, &ctx.spacecraft, calibration, settings)
        .map_err(step_error(ctx, "attitude arcs"))
}

/// One round of the Sun term over a pass: the refined fit (the arcs merged) when it is used in at
/// least one arc, each arc's refined fit (`None` where it is not used) and the report.
pub(super) struct SunRound {
    pub fit: Option<AttitudeFit>,
    pub arcs: Vec<Option<AttitudeFit>>,
    pub report: SunTermReport,
}

/// The Sun term over each arc, each from its fit of the `earlier` round when it has one (see
/// [`sun_term::ArcStart::earlier_round`]), else from its magnetometer-only fit. An arc without Sun
/// directions to use (in eclipse, or with too few) keeps its magnetometer-only fit: one arc in the
/// Earth's shadow must not cost the other arcs their Sun term (seen on two steady contacts a day
/// apart: the second contact 3.4 deg off instead of 0.9 deg). The arcs' photodiode equations are
/// built from `projections` (the calibration's, taken out of it) before any arc is fitted, and the
/// projections dropped.
pub(super) fn refine_with_sun(
    ctx: &PassContext,
    pass: &PassFit,
    optical: &OpticalCalibration,
    projections: Vec<SunProjection>,
    earlier: Option<&SunRound>,
) -> Result<SunRound> {
    let suns: Vec<_> = (pass.arcs.iter())
        .map(|a| sun_term::arc_equations(ctx, optical, &projections, a.first, a.input.times.len()))
        .collect();
    drop(projections);
    let mut fits = Vec::with_capacity(pass.arcs.len());
    let mut reports = Vec::with_capacity(pass.arcs.len());
    for ((i, arc), sun) in pass.arcs.iter().enumerate().zip(suns) {
        let start = sun_term::ArcStart {
            input: &arc.input,
            fit: &arc.fit,
            calibration: &pass.calibration,
            settings: &pass.settings,
            earlier_round: earlier.and_then(|e| e.arcs.get(i)?.as_ref()),
        };
        let (refined, report) = sun_term::refine(ctx, &start, optical, sun)?;
        // The refinement starts from the k-sigma rejection's result: its count carries over.
        fits.push(refined.map(|mut f| {
            f.statistics.rejected = arc.fit.statistics.rejected;
            f
        }));
        reports.push((report, arc.input.times.len()));
    }
    let report = sun_term::combine(&pass.fit, reports);
    let fit = if fits.iter().all(Option::is_none) {
        None
    } else {
        Some(merged(
            ctx,
            &pass.calibration,
            &pass.settings,
            &pass.arcs,
            |p| {
                let i = pass
                    .arcs
                    .iter()
                    .position(|a| a.first == p.first)
                    .unwrap_or(0);
                fits[i].clone().unwrap_or_else(|| p.fit.clone())
            },
        )?)
    };
    Ok(SunRound {
        fit,
        arcs: fits,
        report,
    })
}

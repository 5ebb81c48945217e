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
    with_oscillation_period,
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
    /// The arcs' fits merged, for a pass of several arcs (None: one arc, whose fit is the pass's;
    /// a long pass's fit is not held twice).
    merged: Option<AttitudeFit>,
}

impl PassFit {
    /// The fit of the whole pass.
    pub fn fit(&self) -> &AttitudeFit {
        self.merged.as_ref().unwrap_or_else(|| &self.arcs[0].fit)
    }

    /// The fit of the whole pass, owned.
    pub fn into_fit(mut self) -> AttitudeFit {
        self.merged.unwrap_or_else(|| self.arcs.swap_remove(0).fit)
    }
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
    // period (`kept_fit`).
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
    let merged = merged(ctx, &calibration, &settings, &parts, |p| p.fit.clone())?;
    Ok(PassFit {
        arcs: parts,
        calibration,
        settings,
        merged,
    })
}

/// The fit the pass keeps, `refined` (the Sun term's) else the magnetometer-only one, with its
/// oscillation period: the fits were made without it (`FitSettings::oscillation_period`), over
/// the input of the whole pass (the one arc's, else the arcs' joined).
pub(super) fn kept_fit(
    ctx: &PassContext,
    mut pass: PassFit,
    refined: Option<AttitudeFit>,
) -> Result<AttitudeFit> {
    if pass.arcs.len() == 1 {
        let arc = pass.arcs.swap_remove(0);
        return Ok(with_oscillation_period(
            refined.unwrap_or(arc.fit),
            &arc.input,
        ));
    }
    let inputs: Vec<&AttitudeInput> = pass.arcs.iter().map(|a| &a.input).collect();
    let whole = AttitudeInput::joined(&inputs).map_err(step_error(ctx, "attitude arcs"))?;
    let fit = refined.unwrap_or_else(|| pass.into_fit());
    Ok(with_oscillation_period(fit, &whole))
}

/// The arcs' fits (as `pick` gives them) merged into one fit of the pass; None for one arc, whose
/// fit is the pass's.
fn merged(
    ctx: &PassContext,
    calibration: &MagCalibration,
    settings: &FitSettings,
    parts: &[ArcFit],
    pick: impl Fn(&ArcFit) -> AttitudeFit,
) -> Result<Option<AttitudeFit>> {
    if parts.len() == 1 {
        return Ok(None);
    }
    let fits = parts.iter().map(|p| (p.first, &p.input, pick(p))).collect();
    arcs::merge_separate(fits, &ctx.spacecraft, calibration, settings)
        .map(Some)
        .map_err(step_error(ctx, "attitude arcs"))
}

/// One round of the Sun term over a pass: each arc's refined fit (`None` where it is not used),
/// their merge when the pass has several arcs and the term is used in one, and the report.
pub(super) struct SunRound {
    pub arcs: Vec<Option<AttitudeFit>>,
    merged: Option<AttitudeFit>,
    pub report: SunTermReport,
}

impl SunRound {
    /// The refined fit of the pass (the arcs merged) when the Sun term is used in at least one arc.
    pub fn fit(&self) -> Option<&AttitudeFit> {
        match self.arcs.as_slice() {
            [one] => one.as_ref(),
            _ => self.merged.as_ref(),
        }
    }

    /// The refined fit of the pass, owned, with the report.
    pub fn into_fit(mut self) -> (Option<AttitudeFit>, SunTermReport) {
        let fit = match self.arcs.len() {
            1 => self.arcs.swap_remove(0),
            _ => self.merged,
        };
        (fit, self.report)
    }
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
    pass: &mut PassFit,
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
    for ((i, arc), sun) in pass.arcs.iter_mut().enumerate().zip(suns) {
        let start = sun_term::ArcStart {
            fit: &arc.fit,
            calibration: &pass.calibration,
            settings: &pass.settings,
            earlier_round: earlier.and_then(|e| e.arcs.get(i)?.as_ref()),
        };
        let (refined, report) = sun_term::refine(ctx, &mut arc.input, &start, optical, sun)?;
        // The refinement starts from the k-sigma rejection's result: its count carries over.
        fits.push(refined.map(|mut f| {
            f.statistics.rejected = arc.fit.statistics.rejected;
            f
        }));
        reports.push((report, arc.input.times.len()));
    }
    let report = sun_term::combine(pass.fit(), reports);
    let merged = if fits.iter().all(Option::is_none) {
        None
    } else {
        merged(ctx, &pass.calibration, &pass.settings, &pass.arcs, |p| {
            let i = pass
                .arcs
                .iter()
                .position(|a| a.first == p.first)
                .unwrap_or(0);
            fits[i].clone().unwrap_or_else(|| p.fit.clone())
        })?
    };
    Ok(SunRound {
        arcs: fits,
        merged,
        report,
    })
}

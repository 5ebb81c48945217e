//! The optical step of a pass: photodiode, UV and IR calibration with the fitted attitude; the
//! per-sample predictions the validation and the report compare with the measurements are
//! [`crate::validate::optical_residuals`]'s.

use nalgebra::UnitQuaternion;

use super::context::PassContext;
use super::{PipelineError, Result};
use crate::attitude::AttitudeFit;
use crate::calibrate::optical::{
    self, EarthAlbedo, OpticalCalibration, OpticalSettings, PassGeometry,
};
use crate::validate::optical_residuals::OpticalResiduals;

/// The albedo of the model Earth the photodiode fit regresses on.
pub const MODEL_ALBEDO: f64 = crate::sensors::albedo::DEFAULT_ALBEDO;

/// Whether an optical calibration is for a Sun term, which takes its photodiodes' Sun projections
/// (`OpticalCalibration::sun_projections`), or is the last one, which computes none.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Use {
    /// The Sun term of the attitude fit follows.
    SunTerm,
    /// The calibration the pass keeps: no Sun term follows.
    Kept,
}

/// Calibrates the optical sensors with the fitted attitude, for `usage`; with the pass's geometry
/// at that attitude, which the residuals of the kept calibration use too ([`residuals`]).
pub fn calibrate(
    ctx: &PassContext,
    fit: &AttitudeFit,
    usage: Use,
) -> Result<(OpticalCalibration, Geometry)> {
    let mut pass = Geometry::of(ctx, fit)?;
    pass.settings.sun_projection.wanted = usage == Use::SunTerm;
    let (tm, sc) = (&ctx.telemetry, &ctx.spacecraft);
    let cal = optical::calibrate_with_geometry(tm, sc, &pass.geometry, &pass.settings)
        .map_err(PipelineError::Optical)?;
    Ok((cal, pass))
}

/// The optical residuals of the fitted attitude with its calibration `cal` and the pass's
/// geometry at that attitude: the predictions the validation and the report compare with the
/// measurements.
pub fn residuals(
    ctx: &PassContext,
    fit: &AttitudeFit,
    cal: &OpticalCalibration,
    pass: &Geometry,
) -> OpticalResiduals {
    crate::validate::optical_residuals::residuals(&ctx.pass_data(), fit, cal, &pass.geometry)
}

/// The Sun and albedo geometry of a pass at a fitted attitude, with the settings of the
/// calibration against it.
pub struct Geometry {
    settings: OpticalSettings,
    geometry: PassGeometry,
}

impl Geometry {
    /// The geometry at the attitude of `fit`, from the pass's environment.
    pub fn of(ctx: &PassContext, fit: &AttitudeFit) -> Result<Self> {
        let q: Vec<UnitQuaternion<f64>> = fit.history.iter().map(|s| s.q_orb_to_body).collect();
        let settings = OpticalSettings::default();
        let step = PipelineError::Optical;
        let albedo = EarthAlbedo::uniform(MODEL_ALBEDO, settings.albedo_grid).map_err(step)?;
        let geometry =
            PassGeometry::new(&ctx.env, &q, &ctx.spacecraft.photodiodes, &albedo).map_err(step)?;
        Ok(Self { settings, geometry })
    }
}

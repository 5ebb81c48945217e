//! The optical step of a pass: photodiode, UV and IR calibration with the fitted attitude; the
//! per-sample predictions the validation and the report compare with the measurements are
//! [`crate::validate::optical_residuals`]'s.

use nalgebra::UnitQuaternion;

use super::context::PassContext;
use super::{PipelineError, Result};
use crate::attitude::AttitudeFit;
use crate::calibrate::optical::{
    self, EarthAlbedo, OpticalCalibration, OpticalInputs, OpticalSample, OpticalSettings,
    PassGeometry,
};
use crate::validate::optical_residuals::OpticalResiduals;

/// The albedo of the model Earth the photodiode fit regresses on.
pub const MODEL_ALBEDO: f64 = crate::sensors::albedo::DEFAULT_ALBEDO;

/// Calibrates the optical sensors with the fitted attitude.
pub fn calibrate(
    ctx: &PassContext,
    fit: &AttitudeFit,
) -> Result<(OpticalCalibration, OpticalResiduals)> {
    let samples: Vec<OpticalSample> = ctx.env.iter().map(OpticalSample::from).collect();
    let q: Vec<UnitQuaternion<f64>> = fit.history.iter().map(|s| s.q_orb_to_body).collect();
    let settings = OpticalSettings::default();
    let step = PipelineError::Optical;
    let albedo = EarthAlbedo::uniform(MODEL_ALBEDO, settings.albedo_grid).map_err(step)?;
    let inputs = OpticalInputs {
        telemetry: &ctx.telemetry,
        samples: &samples,
        q_orb_to_body: &q,
        spacecraft: &ctx.spacecraft,
    };
    // One albedo table serves the calibration and the predictions the checks compare with.
    let geometry =
        PassGeometry::new(&samples, &q, &ctx.spacecraft.photodiodes, &albedo).map_err(step)?;
    let cal = optical::calibrate_with_geometry(&inputs, &geometry, &settings).map_err(step)?;
    let residuals =
        crate::validate::optical_residuals::residuals(&ctx.pass_data(), fit, &cal, &geometry);
    Ok((cal, residuals))
}

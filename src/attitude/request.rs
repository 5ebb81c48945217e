//! What a fit is asked: the four values every fit of a pass takes together, and the known
//! initial state a fit without the global search starts from.

use nalgebra::{UnitQuaternion, Vector3};

use super::{AttitudeInput, FitSettings, MagCalibration};
use crate::spacecraft::Spacecraft;

/// One fit's request: the pass's input, the spacecraft, the initial magnetometer calibration and
/// the settings, carried together through the layers of the fit.
#[derive(Clone, Copy)]
pub(super) struct FitRequest<'a> {
    /// The pass (or a window or an arc of it).
    pub input: &'a AttitudeInput,
    /// The spacecraft model.
    pub spacecraft: &'a Spacecraft,
    /// The initial magnetometer calibration.
    pub calibration: &'a MagCalibration,
    /// The fit's settings.
    pub settings: &'a FitSettings,
}

impl<'a> FitRequest<'a> {
    /// The request of the public entry points' four arguments.
    pub fn new(
        input: &'a AttitudeInput,
        spacecraft: &'a Spacecraft,
        calibration: &'a MagCalibration,
        settings: &'a FitSettings,
    ) -> Self {
        Self {
            input,
            spacecraft,
            calibration,
            settings,
        }
    }

    /// The same request for another input (a window or an arc of the pass).
    pub fn with_input<'b>(&self, input: &'b AttitudeInput) -> FitRequest<'b>
    where
        'a: 'b,
    {
        FitRequest { input, ..*self }
    }
}

/// A known initial state at the first sample (a previous fit's, or a window's start).
#[derive(Debug, Clone, PartialEq)]
pub struct InitialState {
    /// `q_orb_to_body` at the first sample.
    pub q_orb_to_body: UnitQuaternion<f64>,
    /// Body rate relative to the orbital frame, body axes, rad/s.
    pub w_rel_body_rad_s: Vector3<f64>,
    /// Rod inductions, T, one per rod of the spacecraft (None: demagnetised).
    pub rods_t: Option<Vec<f64>>,
}

//! The paper's design checks of a passive magnetic attitude system (its section 1.1): the magnet's
//! dipole from its geometry and induction, the magnetic parameter eta = m B0 / (A w0^2), where it lies
//! among the resonance curves at the orbit's inclination, and the hysteresis rods' loss per cycle.
//!
//! # The field on the equator
//! B0 is the dipole field on the geomagnetic equator at the orbit's radius, B0 = mu_E / r^3, and the
//! orbital rate is w0 = sqrt(mu / r^3), so eta = m mu_E / (A mu) does not depend on the height. The
//! Earth's dipole constant mu_E is an input ([`DEFAULT_EARTH_DIPOLE_T_M3`] = 8.0e15 T m^3, the round
//! value of design practice); the result also gives eta for the IGRF-14 dipole at the design epoch
//! (7.7e15 T m^3 in 2017), which is 3 % lower.
//!
//! # Inputs
//! The `[design]` table of the spacecraft file: `equatorial_inertia_kg_m2` (else the mean of the
//! principal moments about the two axes across the magnet), `magnet_height_mm`, `magnet_radius_mm`,
//! `magnet_induction_t` (all three or none), `orbit_height_km`, `inclination_deg`,
//! `field_strength_a_m` (40 by default), `earth_dipole_t_m3`, `epoch` (ISO 8601, for the IGRF dipole).

pub mod resonance;

use std::path::Path;

use nalgebra::SymmetricEigen;
use serde::{Deserialize, Serialize};

use crate::dynamics::RodSet;
use crate::geomag::{IGRF_REFERENCE_RADIUS_KM, IgrfModel};
use crate::io::toml_doc::{TomlFaultKind, decode};
use crate::report::{Figure, Series};
use crate::spacecraft::Spacecraft;
use crate::spacecraft::toml_file::DesignKeys;
use crate::time::Epoch;
use resonance::CurvePoint;

/// Earth's dipole constant mu0 m_E / (4 pi), T m^3, used by default.
pub const DEFAULT_EARTH_DIPOLE_T_M3: f64 = 8.0e15;
/// Earth's gravitational parameter, m^3/s^2.
pub const MU_EARTH_M3_S2: f64 = crate::constants::MU_EARTH_M3_S2;
/// Earth radius for the orbit's radius from its height, km.
pub const EARTH_RADIUS_KM: f64 = crate::constants::WGS84_A_KM;
const MU0: f64 = 1.256_637_062_12e-6;

/// Errors of the design inputs.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DesignError {
    /// The file could not be read.
    #[error("{}: cannot read: {source}", path.display())]
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A `[design]` key is wrong or missing.
    #[error("{}:{line}: key `{key}`: {reason}", path.display())]
    Input {
        /// The file.
        path: std::path::PathBuf,
        /// 1-based line.
        line: usize,
        /// Dotted key.
        key: String,
        /// What is wrong.
        reason: String,
    },
    /// The rods could not be modelled.
    #[error("hysteresis rods: {0}")]
    Rods(String),
}

#[derive(Deserialize)]
struct DesignFile {
    #[serde(default)]
    design: DesignKeys,
}

/// The result of the design checks (JSON keys under `design`).
#[derive(Debug, Clone, Serialize)]
pub struct DesignResult {
    /// |m| from the spacecraft file, A m^2.
    pub magnet_dipole_a_m2: f64,
    /// m = V B / mu0 from the magnet's geometry and induction, A m^2 (when given).
    pub magnet_dipole_from_geometry_a_m2: Option<f64>,
    /// Equatorial moment of inertia used, kg m^2.
    pub equatorial_inertia_kg_m2: f64,
    /// Orbit height, km.
    pub orbit_height_km: f64,
    /// Inclination, deg.
    pub inclination_deg: f64,
    /// Orbital rate, rad/s.
    pub w0_rad_s: f64,
    /// Equatorial dipole field at the orbit, T.
    pub b0_t: f64,
    /// Earth dipole constant used, T m^3.
    pub earth_dipole_t_m3: f64,
    /// The magnetic parameter eta.
    pub eta: f64,
    /// eta with the IGRF-14 dipole at the design epoch (when an epoch is given).
    pub eta_igrf_dipole: Option<f64>,
    /// The nearest resonance curve below eta at the inclination.
    pub resonance_below: Option<CurvePoint>,
    /// The nearest resonance curve above eta at the inclination.
    pub resonance_above: Option<CurvePoint>,
    /// True when eta lies strictly between two neighbouring curves.
    pub between_resonances: bool,
    /// Field strength along the rods for their loss, A/m.
    pub field_strength_a_m: f64,
    /// Loss of the whole rod set per remagnetisation cycle, J.
    pub rod_loss_per_cycle_j: f64,
}

/// Runs the design checks for the spacecraft in `path` (its `[design]` table gives the inputs).
pub fn design(spacecraft: &Spacecraft, path: &Path) -> Result<DesignResult, DesignError> {
    let text = std::fs::read_to_string(path).map_err(|source| DesignError::Io {
        path: path.to_owned(),
        source,
    })?;
    let keys = DesignKeyCheck { path, text: &text };
    let (_, file): (_, DesignFile) = decode(&text).map_err(|f| {
        let reason = match f.kind {
            TomlFaultKind::UnknownKey { expected } => format!("unknown key, expected {expected}"),
            TomlFaultKind::MissingKey => "missing".into(),
            TomlFaultKind::Syntax { message, .. } | TomlFaultKind::WrongType { message } => message,
        };
        keys.bad(f.line, &f.key, reason)
    })?;
    let d = file.design;
    let height_km = keys.positive(
        keys.need(d.orbit_height_km, "orbit_height_km")?,
        "orbit_height_km",
    )?;
    let inc_deg = keys.need(d.inclination_deg, "inclination_deg")?;
    if !(0.1..=89.9).contains(&inc_deg) {
        return Err(keys.bad(
            keys.line_of("inclination_deg"),
            "design.inclination_deg",
            format!("must be in [0.1, 89.9] deg, found {inc_deg}"),
        ));
    }
    let a_kg_m2 = match d.equatorial_inertia_kg_m2 {
        Some(a) => keys.positive(a, "equatorial_inertia_kg_m2")?,
        None => transverse_inertia_kg_m2(spacecraft),
    };
    let mu_e = keys.positive(
        d.earth_dipole_t_m3.unwrap_or(DEFAULT_EARTH_DIPOLE_T_M3),
        "earth_dipole_t_m3",
    )?;
    let field_a_m = keys.positive(d.field_strength_a_m.unwrap_or(40.0), "field_strength_a_m")?;
    let from_geometry = magnet_dipole_from_geometry_a_m2(&d, &keys)?;
    let m = spacecraft.magnet_dipole_body_a_m2.norm();
    let r_m = (EARTH_RADIUS_KM + height_km) * 1e3;
    let w0 = (MU_EARTH_M3_S2 / r_m.powi(3)).sqrt();
    let eta_for = |mu_e: f64| m * (mu_e / r_m.powi(3)) / (a_kg_m2 * w0 * w0);
    let eta = eta_for(mu_e);
    let eta_igrf_dipole = igrf_dipole_t_m3(&d, &keys)?.map(eta_for);
    let (below, above) = resonance::bracket(eta, inc_deg.to_radians());
    let rods = RodSet::from_spacecraft(spacecraft).map_err(|e| DesignError::Rods(e.to_string()))?;
    Ok(DesignResult {
        magnet_dipole_a_m2: m,
        magnet_dipole_from_geometry_a_m2: from_geometry,
        equatorial_inertia_kg_m2: a_kg_m2,
        orbit_height_km: height_km,
        inclination_deg: inc_deg,
        w0_rad_s: w0,
        b0_t: mu_e / r_m.powi(3),
        earth_dipole_t_m3: mu_e,
        eta,
        eta_igrf_dipole,
        between_resonances: below.is_some() && above.is_some(),
        resonance_below: below,
        resonance_above: above,
        field_strength_a_m: field_a_m,
        rod_loss_per_cycle_j: rods.loss_per_cycle_j(field_a_m),
    })
}

/// The text and path of the spacecraft file, to name the line and key of a refused `[design]`
/// value.
struct DesignKeyCheck<'a> {
    path: &'a Path,
    text: &'a str,
}

impl DesignKeyCheck<'_> {
    /// The input error of dotted `key` at 1-based `line`.
    fn bad(&self, line: usize, key: &str, reason: String) -> DesignError {
        DesignError::Input {
            path: self.path.to_owned(),
            line,
            key: key.to_owned(),
            reason,
        }
    }

    /// The 1-based line of the first line that starts with `key` (1 when none does).
    fn line_of(&self, key: &str) -> usize {
        self.text
            .lines()
            .position(|l| l.trim_start().starts_with(key))
            .map_or(1, |i| i + 1)
    }

    /// A required `[design]` value; missing, an error at the table's header.
    fn need(&self, v: Option<f64>, key: &str) -> Result<f64, DesignError> {
        v.ok_or_else(|| {
            self.bad(
                self.line_of("[design]"),
                &format!("design.{key}"),
                "missing".into(),
            )
        })
    }

    /// A positive, finite value; else an error at its key.
    fn positive(&self, v: f64, key: &str) -> Result<f64, DesignError> {
        if v > 0.0 && v.is_finite() {
            Ok(v)
        } else {
            Err(self.bad(
                self.line_of(key),
                &format!("design.{key}"),
                format!("must be positive, found {v}"),
            ))
        }
    }
}

/// The magnet's dipole from its geometry, A m^2: pi r^2 h B / mu0 of its height and radius (mm) and
/// induction (T); None when none of the three is given, an error when only some are.
fn magnet_dipole_from_geometry_a_m2(
    d: &DesignKeys,
    keys: &DesignKeyCheck<'_>,
) -> Result<Option<f64>, DesignError> {
    match (d.magnet_height_mm, d.magnet_radius_mm, d.magnet_induction_t) {
        (Some(h), Some(r), Some(b)) => Ok(Some(
            std::f64::consts::PI * (r * 1e-3).powi(2) * h * 1e-3 * b / MU0,
        )),
        (None, None, None) => Ok(None),
        _ => Err(keys.bad(
            keys.line_of("magnet_"),
            "design.magnet_height_mm",
            "give all of magnet_height_mm, magnet_radius_mm and magnet_induction_t, or none".into(),
        )),
    }
}

/// The Earth's dipole constant of IGRF's degree-1 terms at the `[design]` table's `epoch`, T m^3:
/// the surface dipole field (T) times the reference radius cubed; None without an epoch.
fn igrf_dipole_t_m3(d: &DesignKeys, keys: &DesignKeyCheck<'_>) -> Result<Option<f64>, DesignError> {
    match &d.epoch {
        Some(text) => {
            let epoch = Epoch::parse_iso8601(text)
                .map_err(|e| keys.bad(keys.line_of("epoch"), "design.epoch", e.to_string()))?;
            let c = IgrfModel::igrf14()
                .and_then(|model| model.at(&epoch))
                .map_err(|e| keys.bad(keys.line_of("epoch"), "design.epoch", e.to_string()))?;
            let b_surface_t =
                (c.g_nt(1, 0).powi(2) + c.g_nt(1, 1).powi(2) + c.h_nt(1, 1).powi(2)).sqrt() * 1e-9;
            Ok(Some(b_surface_t * (IGRF_REFERENCE_RADIUS_KM * 1e3).powi(3)))
        }
        None => Ok(None),
    }
}

/// Mean of the principal moments about the two principal axes furthest from the magnet's axis.
fn transverse_inertia_kg_m2(sc: &Spacecraft) -> f64 {
    let eig = SymmetricEigen::new(sc.inertia_body_kg_m2);
    let m_axis = sc
        .magnet_dipole_body_a_m2
        .try_normalize(1e-12)
        .unwrap_or_else(nalgebra::Vector3::z);
    let mut by_alignment: Vec<(f64, f64)> = (0..3)
        .map(|k| {
            (
                eig.eigenvectors.column(k).dot(&m_axis).abs(),
                eig.eigenvalues[k],
            )
        })
        .collect();
    by_alignment.sort_by(|a, b| a.0.total_cmp(&b.0));
    0.5 * (by_alignment[0].1 + by_alignment[1].1)
}

/// The paper's figure 2: resonance curves around eta against inclination, with the spacecraft's point.
pub fn resonance_figure(result: &DesignResult) -> Figure {
    let mut fig = Figure::new(
        "fig-resonance",
        "Resonance curves of the forced oscillations and the spacecraft's magnetic parameter",
        "inclination, deg",
        "magnetic parameter eta",
    );
    let k_mid = [result.resonance_below, result.resonance_above]
        .iter()
        .flatten()
        .map(|c| c.k)
        .max()
        .unwrap_or(10);
    for k in k_mid.saturating_sub(2).max(1)..=k_mid + 1 {
        for sign in [-1i8, 1] {
            let points = (1..=89)
                .map(|i| {
                    (
                        f64::from(i),
                        resonance::curve_eta(
                            &resonance::integrals(f64::from(i).to_radians()),
                            k,
                            sign,
                        ),
                    )
                })
                .collect();
            fig = fig.with(Series::line(
                &format!("k = {k}, {}", if sign > 0 { "+" } else { "-" }),
                points,
            ));
        }
    }
    fig.with(Series::points(
        "spacecraft",
        vec![(result.inclination_deg, result.eta)],
    ))
}

//! Checks the file's values and converts them to the model's units (m, m^2, rad, unit vectors).

use std::collections::{BTreeMap, HashMap};
use std::ops::Range;
use std::path::Path;

use nalgebra::{Matrix3, Vector3};
use toml::Spanned;

use super::error::Problem;
use super::pass_keys;
use super::schema::{Mat3, Num, RawIr, RawMaterial, RawPhotodiode, RawSpacecraft, RawUv, Vec3};
use crate::io::toml_doc::line_of;
use crate::limits::{self, Bounds};
use crate::spacecraft::{
    DEFAULT_FULL_SCALE_COUNTS, HysteresisRod, IrHorizonSensor, MagUnit, Magnetometer, Photodiode,
    RodMaterial, Spacecraft, TelemetryColumns, UvSensor,
};

/// Largest |J_ij - J_ji| allowed, relative to the largest |J_ij| (files carry 4-6 digits; a
/// tensor rotated in floating point is asymmetric at 1e-16).
pub const INERTIA_SYMMETRY_REL: f64 = 1e-6;
/// Slack of the triangle inequality of principal moments, relative to the trace (a thin rod sits
/// on the boundary, so rounding must not reject it).
pub const INERTIA_TRIANGLE_REL: f64 = 1e-9;
/// Largest element of |R R^T - I| accepted for a direction cosine matrix typed with 4 digits.
pub const DCM_ORTHONORMALITY_ABS: f64 = 1e-3;

const MM_TO_M: f64 = 1e-3;
const MM2_TO_M2: f64 = 1e-6;

/// A rejected value: where it is and what is wrong.
#[derive(Debug)]
pub(super) struct Fault {
    pub span: Range<usize>,
    pub problem: Problem,
}

pub(super) type Checked<T> = Result<T, Fault>;

pub(super) fn fault<T>(value: &Spanned<T>, problem: Problem) -> Fault {
    Fault {
        span: value.span(),
        problem,
    }
}

/// A finite number inside `ok`, described by `allowed` for the error.
pub(super) fn number(value: &Num, ok: fn(f64) -> bool, allowed: &'static str) -> Checked<f64> {
    let x = *value.get_ref();
    if !x.is_finite() {
        return Err(fault(value, Problem::NotFinite { value: x }));
    }
    if !ok(x) {
        return Err(fault(value, Problem::OutOfRange { value: x, allowed }));
    }
    Ok(x)
}

pub(super) fn positive(value: &Num, allowed: &'static str) -> Checked<f64> {
    number(value, |x| x > 0.0, allowed)
}

/// A cone half-angle in (0, 90] deg, returned in rad.
fn half_angle_rad(value: &Num) -> Checked<f64> {
    number(value, |x| x > 0.0 && x <= 90.0, "(0, 90] deg").map(f64::to_radians)
}

/// A finite vector.
fn vector(value: &Vec3) -> Checked<Vector3<f64>> {
    let v = Vector3::from(*value.get_ref());
    match v.iter().find(|x| !x.is_finite()) {
        Some(&x) => Err(fault(value, Problem::NotFinite { value: x })),
        None => Ok(v),
    }
}

/// The magnet's dipole: finite, its magnitude within [`limits::MAGNET_DIPOLE_NORM_A_M2`].
fn dipole(value: &Vec3) -> Checked<Vector3<f64>> {
    let m = vector(value)?;
    let bounds = limits::MAGNET_DIPOLE_NORM_A_M2;
    if !bounds.contains(m.norm()) {
        let allowed = bounds.text;
        return Err(fault(
            value,
            Problem::OutOfRange {
                value: m.norm(),
                allowed,
            },
        ));
    }
    Ok(m)
}

/// A non-zero direction, normalised.
fn direction(value: &Vec3) -> Checked<Vector3<f64>> {
    let v = vector(value)?;
    let norm = v.norm();
    if !(norm.is_finite() && norm > 0.0) {
        return Err(fault(value, Problem::ZeroDirection { norm }));
    }
    Ok(v / norm)
}

/// A finite matrix from rows.
fn matrix(value: &Mat3) -> Checked<Matrix3<f64>> {
    let rows = value.get_ref();
    let m = Matrix3::from_fn(|i, j| rows[i][j]);
    match m.iter().find(|x| !x.is_finite()) {
        Some(&x) => Err(fault(value, Problem::NotFinite { value: x })),
        None => Ok(m),
    }
}

/// A finite number inside `bounds` (from [`crate::limits`]).
fn bounded(value: &Num, bounds: &Bounds) -> Checked<f64> {
    let x = *value.get_ref();
    if !x.is_finite() {
        return Err(fault(value, Problem::NotFinite { value: x }));
    }
    if !bounds.contains(x) {
        let allowed = bounds.text;
        return Err(fault(value, Problem::OutOfRange { value: x, allowed }));
    }
    Ok(x)
}

/// An inertia tensor: symmetric, positive definite, principal moments obeying the triangle
/// inequality and within [`limits::INERTIA_MOMENT_KG_M2`]. Returned symmetrised.
fn inertia(value: &Mat3) -> Checked<Matrix3<f64>> {
    let j = matrix(value)?;
    let bounds = limits::INERTIA_MOMENT_KG_M2;
    let out_of_range = |x: f64| {
        let allowed = bounds.text;
        fault(value, Problem::OutOfRange { value: x, allowed })
    };
    // Elements first: an element beyond the largest moment allowed cannot belong to a tensor whose
    // moments are allowed, and the eigen-solver is not asked about 1e308.
    if j.amax() > bounds.max {
        return Err(out_of_range(j.amax()));
    }
    let scale = j.amax();
    let asymmetry_rel = if scale > 0.0 {
        (j - j.transpose()).amax() / scale
    } else {
        0.0
    };
    if asymmetry_rel > INERTIA_SYMMETRY_REL {
        let tolerance_rel = INERTIA_SYMMETRY_REL;
        return Err(fault(
            value,
            Problem::InertiaNotSymmetric {
                asymmetry_rel,
                tolerance_rel,
            },
        ));
    }
    let j = (j + j.transpose()) * 0.5;
    let mut moments = j.symmetric_eigenvalues();
    moments.as_mut_slice().sort_by(f64::total_cmp);
    let [a, b, c] = [moments[0], moments[1], moments[2]];
    if a <= 0.0 {
        return Err(fault(
            value,
            Problem::InertiaNotPositiveDefinite {
                min_moment_kg_m2: a,
            },
        ));
    }
    if c > (a + b) + INERTIA_TRIANGLE_REL * (a + b + c) {
        let moments_kg_m2 = [a, b, c];
        return Err(fault(
            value,
            Problem::InertiaTriangleInequality { moments_kg_m2 },
        ));
    }
    if let Some(&m) = [a, b, c].iter().find(|m| !bounds.contains(**m)) {
        return Err(out_of_range(m));
    }
    Ok(j)
}

/// A direction cosine matrix, identity when absent.
fn dcm(value: Option<&Mat3>) -> Checked<Matrix3<f64>> {
    let Some(value) = value else {
        return Ok(Matrix3::identity());
    };
    let r = matrix(value)?;
    let orthonormality_abs = (r * r.transpose() - Matrix3::identity()).amax();
    let determinant = r.determinant();
    if !(orthonormality_abs <= DCM_ORTHONORMALITY_ABS && determinant > 0.0) {
        let tolerance_abs = DCM_ORTHONORMALITY_ABS;
        let problem = Problem::NotRotation {
            orthonormality_abs,
            determinant,
            tolerance_abs,
        };
        return Err(fault(value, problem));
    }
    Ok(r)
}

fn material(name: &str, raw: &RawMaterial) -> Checked<RodMaterial> {
    let coercive_force_a_m = positive(&raw.coercive_force_a_m, "(0, inf) A/m")?;
    let remanence_t = number(&raw.remanence_t, |x| x > 0.0 && x <= 3.0, "(0, 3] T")?;
    let saturation_t = number(&raw.saturation_t, |x| x > 0.0 && x <= 3.0, "(0, 3] T")?;
    if saturation_t <= remanence_t {
        let problem = Problem::MaterialLoop {
            saturation_t,
            remanence_t,
        };
        return Err(fault(&raw.saturation_t, problem));
    }
    Ok(RodMaterial {
        name: name.to_owned(),
        coercive_force_a_m,
        remanence_t,
        saturation_t,
    })
}

fn materials(raw: &RawSpacecraft) -> Checked<BTreeMap<String, RodMaterial>> {
    raw.materials
        .iter()
        .map(|(name, m)| Ok((name.clone(), material(name, m)?)))
        .collect()
}

fn find_material(
    materials: &BTreeMap<String, RodMaterial>,
    name: &Spanned<String>,
) -> Checked<RodMaterial> {
    materials.get(name.get_ref()).cloned().ok_or_else(|| {
        fault(
            name,
            Problem::UnknownMaterial {
                name: name.get_ref().clone(),
            },
        )
    })
}

fn length_m(value: &Num) -> Checked<f64> {
    number(value, |x| x > 0.0 && x <= 1000.0, "(0, 1000] mm").map(|x| x * MM_TO_M)
}

fn section_m2(value: &Num) -> Checked<f64> {
    number(value, |x| x > 0.0 && x <= 100.0, "(0, 100] mm^2").map(|x| x * MM2_TO_M2)
}

/// Single rods first, then each group's rods in the order of its lengths.
fn rods(raw: &RawSpacecraft) -> Checked<Vec<HysteresisRod>> {
    let materials = materials(raw)?;
    let mut rods = Vec::new();
    for rod in &raw.rods {
        rods.push(HysteresisRod {
            axis_body: direction(&rod.axis_body)?,
            length_m: length_m(&rod.length_mm)?,
            cross_section_m2: section_m2(&rod.section_mm2)?,
            material: find_material(&materials, &rod.material)?,
        });
    }
    for group in &raw.rod_groups {
        let axis_body = direction(&group.axis_body)?;
        let cross_section_m2 = section_m2(&group.section_mm2)?;
        let material = find_material(&materials, &group.material)?;
        for length in &group.lengths_mm {
            let (length_m, material) = (length_m(length)?, material.clone());
            rods.push(HysteresisRod {
                axis_body,
                length_m,
                cross_section_m2,
                material,
            });
        }
    }
    Ok(rods)
}

fn photodiode(raw: &RawPhotodiode) -> Checked<Photodiode> {
    if raw.name.get_ref().trim().is_empty() {
        return Err(fault(&raw.name, Problem::EmptyName));
    }
    Ok(Photodiode {
        name: raw.name.get_ref().clone(),
        normal_body: direction(&raw.normal_body)?,
        half_angle_rad: half_angle_rad(&raw.half_angle_deg)?,
        i0_counts: bounded(&raw.i0_counts, &limits::OPTICAL_LEVEL_COUNTS)?,
        dark_counts: bounded(&raw.dark_counts, &limits::OPTICAL_OFFSET_COUNTS)?,
        noise_counts: bounded(&raw.noise_counts, &limits::OPTICAL_NOISE_COUNTS)?,
        full_scale_counts: full_scale_counts(raw.full_scale_counts.as_ref())?,
    })
}

/// Photodiodes in file order, names unique.
fn photodiodes(raw: &RawSpacecraft, text: &str) -> Checked<Vec<Photodiode>> {
    let mut first_span: HashMap<&str, Range<usize>> = HashMap::new();
    let mut out = Vec::with_capacity(raw.photodiodes.len());
    for pd in &raw.photodiodes {
        if let Some(first) = first_span.get(pd.name.get_ref().as_str()) {
            let name = pd.name.get_ref().clone();
            let first_line = line_of(text, first.start);
            return Err(fault(&pd.name, Problem::DuplicateName { name, first_line }));
        }
        first_span.insert(pd.name.get_ref(), pd.name.span());
        out.push(photodiode(pd)?);
    }
    Ok(out)
}

fn uv(raw: &RawUv) -> Checked<UvSensor> {
    Ok(UvSensor {
        axis_body: direction(&raw.axis_body)?,
        half_angle_rad: half_angle_rad(&raw.half_angle_deg)?,
        i0_counts: bounded(&raw.i0_counts, &limits::OPTICAL_LEVEL_COUNTS)?,
        dark_counts: bounded(&raw.dark_counts, &limits::OPTICAL_OFFSET_COUNTS)?,
        noise_counts: bounded(&raw.noise_counts, &limits::OPTICAL_NOISE_COUNTS)?,
        full_scale_counts: full_scale_counts(raw.full_scale_counts.as_ref())?,
    })
}

fn full_scale_counts(raw: Option<&Num>) -> Checked<f64> {
    raw.map_or(Ok(DEFAULT_FULL_SCALE_COUNTS), |v| {
        bounded(v, &limits::FULL_SCALE_COUNTS)
    })
}

/// Height of the IR-bright atmosphere when the file does not give one, km.
pub const DEFAULT_ATMOSPHERE_HEIGHT_KM: f64 = 40.0;

fn ir(raw: &RawIr) -> Checked<IrHorizonSensor> {
    let earth_level_counts = bounded(&raw.earth_level_counts, &limits::OPTICAL_OFFSET_COUNTS)?;
    let space_level_counts = bounded(&raw.space_level_counts, &limits::OPTICAL_OFFSET_COUNTS)?;
    if earth_level_counts <= space_level_counts {
        let problem = Problem::IrLevels {
            earth_level_counts,
            space_level_counts,
        };
        return Err(fault(&raw.earth_level_counts, problem));
    }
    let atmosphere_height_km = match &raw.atmosphere_height_km {
        Some(h) => number(h, |x| (0.0..=200.0).contains(&x), "[0, 200] km")?,
        None => DEFAULT_ATMOSPHERE_HEIGHT_KM,
    };
    Ok(IrHorizonSensor {
        axis_body: direction(&raw.axis_body)?,
        fov_half_width_rad: half_angle_rad(&raw.fov_half_width_deg)?,
        earth_level_counts,
        space_level_counts,
        sun_spike_counts: bounded(&raw.sun_spike_counts, &limits::OPTICAL_OFFSET_COUNTS)?,
        noise_counts: bounded(&raw.noise_counts, &limits::OPTICAL_NOISE_COUNTS)?,
        full_scale_counts: full_scale_counts(raw.full_scale_counts.as_ref())?,
        atmosphere_height_km,
    })
}

/// `[telemetry] mag_unit` with `mag_nt_per_count` (nT when absent).
fn mag_unit(raw: &RawSpacecraft) -> Checked<MagUnit> {
    let Some(t) = raw.telemetry.as_ref() else {
        return Ok(MagUnit::Nanotesla);
    };
    let unit = match &t.mag_unit {
        None => MagUnit::Nanotesla,
        Some(u) => match u.get_ref().as_str() {
            "nT" => MagUnit::Nanotesla,
            "uT" => MagUnit::Microtesla,
            "G" => MagUnit::Gauss,
            "counts" => MagUnit::Counts {
                nt_per_count: t
                    .mag_nt_per_count
                    .as_ref()
                    .map(|scale| bounded(scale, &limits::MAG_NT_PER_COUNT))
                    .transpose()?,
            },
            other => {
                return Err(fault(
                    u,
                    Problem::UnknownMagUnit {
                        unit: other.to_owned(),
                    },
                ));
            }
        },
    };
    match (&t.mag_nt_per_count, unit) {
        (Some(scale), MagUnit::Nanotesla | MagUnit::Microtesla | MagUnit::Gauss) => Err(fault(
            scale,
            Problem::MagScale {
                message: "mag_nt_per_count applies only with mag_unit = \"counts\"",
            },
        )),
        _ => Ok(unit),
    }
}

/// Canonical names (photodiode columns named after the photodiodes) with the file's overrides.
fn columns(raw: &RawSpacecraft, photodiodes: &[Photodiode]) -> Checked<TelemetryColumns> {
    let mut columns = TelemetryColumns::canonical(photodiodes.len());
    columns.photodiodes = photodiodes.iter().map(|pd| pd.name.clone()).collect();
    columns.mag_unit = mag_unit(raw)?;
    let Some(given) = raw.telemetry.as_ref().and_then(|t| t.columns.as_ref()) else {
        return Ok(columns);
    };
    if let Some(pds) = &given.photodiodes {
        if pds.get_ref().len() != photodiodes.len() {
            let (columns, photodiodes) = (pds.get_ref().len(), photodiodes.len());
            return Err(fault(
                pds,
                Problem::ColumnCount {
                    columns,
                    photodiodes,
                },
            ));
        }
        columns.photodiodes = pds.get_ref().clone();
    }
    let pick = |given: &Option<String>, canonical: &mut String| {
        if let Some(name) = given {
            canonical.clone_from(name);
        }
    };
    pick(&given.time, &mut columns.time);
    pick(&given.uv, &mut columns.uv);
    pick(&given.ir, &mut columns.ir);
    if let Some(mag) = &given.mag {
        columns.mag = mag.clone();
    }
    Ok(columns)
}

/// Checks every value of `raw` and builds the model; `text` is the file, for line numbers, and `dir`
/// its folder, against which relative paths are resolved.
pub(super) fn build(raw: &RawSpacecraft, text: &str, dir: &Path) -> Checked<Spacecraft> {
    if raw.name.get_ref().trim().is_empty() {
        return Err(fault(&raw.name, Problem::EmptyName));
    }
    let photodiodes = photodiodes(raw, text)?;
    Ok(Spacecraft {
        name: raw.name.get_ref().clone(),
        inertia_body_kg_m2: inertia(&raw.inertia_body_kg_m2)?,
        magnet_dipole_body_a_m2: dipole(&raw.magnet.dipole_body_a_m2)?,
        rods: rods(raw)?,
        magnetometer: Magnetometer {
            dcm_body_to_mag: dcm(raw.magnetometer.dcm_body_to_mag.as_ref())?,
            noise_sigma_nt: bounded(
                &raw.magnetometer.noise_sigma_nt,
                &limits::MAG_NOISE_SIGMA_NT,
            )?,
        },
        columns: columns(raw, &photodiodes)?,
        object_name: pass_keys::optional_name(raw.object_name.as_ref())?,
        object_id: pass_keys::optional_name(raw.object_id.as_ref())?,
        orbit: pass_keys::orbit(raw.orbit.as_ref(), dir, text)?,
        validation: pass_keys::validation(raw, &photodiodes)?,
        photodiodes,
        uv: raw.uv.as_ref().map(uv).transpose()?,
        ir: raw.ir.as_ref().map(ir).transpose()?,
    })
}

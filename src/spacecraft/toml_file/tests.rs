//! Tests of the spacecraft file: the bundled TNS-0 No. 2 file, every error's line and key (in
//! `errors`), and the inertia checks under random rotations (in `proptests`).

mod errors;
mod pass_keys;
mod proptests;

use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, Vector3};

use super::{Problem, SpacecraftError};
use crate::spacecraft::Spacecraft;

/// Inertia elements from the file are decimals parsed to f64: compared to the paper's to 1e-12 kg m^2.
const INERTIA_TOL_KG_M2: f64 = 1e-12;
/// Lengths converted mm -> m in floating point.
const LENGTH_TOL_M: f64 = 1e-12;
/// Angles converted deg -> rad in floating point.
const ANGLE_TOL_RAD: f64 = 1e-12;
/// Norm of a normalised direction.
pub(super) const UNIT_TOL: f64 = 1e-12;

/// A small valid file; tests edit one line of it at a time.
pub(super) const BASE: &str = r#"name = "test-sat"
inertia_body_kg_m2 = [
    [0.06, 0.0, 0.0],
    [0.0, 0.07, 0.0],
    [0.0, 0.0, 0.013],
]

[magnet]
dipole_body_a_m2 = [0.0, 0.0, 2.2]

[materials.79NM]
coercive_force_a_m = 2.0
remanence_t = 0.35
saturation_t = 0.74

[[rods]]
axis_body = [0.0, 2.0, 0.0]
length_mm = 100.0
section_mm2 = 1.0
material = "79NM"

[[rod_groups]]
axis_body = [1, 0, 0]
lengths_mm = [42.0, 164.0]
section_mm2 = 1.5
material = "79NM"

[magnetometer]
noise_sigma_nt = 100.0

[[photodiodes]]
name = "pd1"
normal_body = [3.0, 0.0, 0.0]
half_angle_deg = 60.0
i0_counts = 1000.0
dark_counts = 20.0
noise_counts = 2.0

[[photodiodes]]
name = "pd2"
normal_body = [-1.0, 0.0, 0.0]
half_angle_deg = 45.0
i0_counts = 900.0
dark_counts = 21.0
noise_counts = 2.5

[uv]
axis_body = [0.0, 0.0, 1.0]
half_angle_deg = 60.0
i0_counts = 1000.0
dark_counts = 10.0
noise_counts = 3.0

[ir]
axis_body = [1.0, 0.0, 0.0]
fov_half_width_deg = 5.0
earth_level_counts = 800.0
space_level_counts = 100.0
sun_spike_counts = 600.0
noise_counts = 5.0
"#;

pub(super) fn load(text: &str) -> Result<Spacecraft, SpacecraftError> {
    Spacecraft::from_toml_str(text, Path::new("test.toml"))
}

/// `text` with the one occurrence of `old` replaced by `new`.
pub(super) fn edit(text: &str, old: &str, new: &str) -> String {
    assert_eq!(
        text.matches(old).count(),
        1,
        "`{old}` must occur once in the fixture"
    );
    text.replacen(old, new, 1)
}

/// 1-based line of the one line of `text` that contains `needle`.
pub(super) fn line_with(text: &str, needle: &str) -> usize {
    let lines: Vec<usize> = (1..)
        .zip(text.lines())
        .filter(|(_, l)| l.contains(needle))
        .map(|(n, _)| n)
        .collect();
    assert_eq!(lines.len(), 1, "`{needle}` must be on exactly one line");
    lines[0]
}

/// Loads `text`, expects an error and checks its line, key and file name.
pub(super) fn error_at(text: &str, line: usize, key: &str) -> SpacecraftError {
    let err = load(text).expect_err("the file must be rejected");
    assert_eq!(err.line(), Some(line), "line of {err}");
    assert_eq!(err.key(), Some(key), "key of {err}");
    assert!(
        err.to_string().starts_with(&format!("test.toml:{line}:")),
        "message: {err}"
    );
    err
}

pub(super) fn bad_value(err: SpacecraftError) -> Problem {
    match err {
        SpacecraftError::BadValue { problem, .. } => problem,
        other => panic!("expected a bad value, got {other:?}"),
    }
}

fn bundled_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("calib/tns0-2/spacecraft.toml")
}

#[test]
fn bundled_tns0_2_file_holds_the_papers_spacecraft() {
    let sc = Spacecraft::read_toml(&bundled_path()).expect("bundled file loads");
    let paper_inertia_kg_m2 = Matrix3::new(
        0.06153, -0.00013, -0.00033, -0.00013, 0.06669, -0.00012, -0.00033, -0.00012, 0.01287,
    );
    assert_eq!(sc.name, "tns0-2");
    assert!((sc.inertia_body_kg_m2 - paper_inertia_kg_m2).amax() < INERTIA_TOL_KG_M2);
    assert!((sc.magnet_dipole_body_a_m2 - Vector3::new(0.0, 0.0, 2.2)).amax() < 1e-12);
    assert_eq!(sc.rods.len(), 24);
    assert_eq!(sc.photodiodes.len(), 6);
    for axis in [Vector3::x(), Vector3::y()] {
        let along: Vec<_> = sc
            .rods
            .iter()
            .filter(|r| (r.axis_body - axis).amax() < UNIT_TOL)
            .collect();
        assert_eq!(along.len(), 12);
        assert!((along[0].length_m - 0.042).abs() < LENGTH_TOL_M);
        assert!((along[11].length_m - 0.164).abs() < LENGTH_TOL_M);
    }
    for rod in &sc.rods {
        assert!((rod.cross_section_m2 - 1e-6).abs() < 1e-18);
        assert_eq!(rod.material.name, "79NM");
        assert!((rod.material.coercive_force_a_m - 2.0).abs() < 1e-12);
    }
    let names: Vec<_> = sc.photodiodes.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(names, ["pd1", "pd2", "pd3", "pd4", "pd5", "pd6"]);
    assert!((sc.photodiodes[5].normal_body + Vector3::z()).amax() < UNIT_TOL);
    assert!((sc.photodiodes[0].half_angle_rad - 60f64.to_radians()).abs() < ANGLE_TOL_RAD);
    assert!((sc.magnetometer.noise_sigma_nt - 100.0).abs() < 1e-12);
    let uv = sc.uv.as_ref().expect("UV sensor");
    assert!((uv.axis_body - sc.photodiodes[4].normal_body).amax() < UNIT_TOL);
    let ir = sc.ir.as_ref().expect("IR sensor");
    assert!((ir.axis_body - sc.photodiodes[0].normal_body).amax() < UNIT_TOL);
    assert!((ir.atmosphere_height_km - 40.0).abs() < 1e-12);
    assert_eq!(
        sc.columns,
        crate::spacecraft::TelemetryColumns::canonical(6)
    );
}

#[test]
fn base_fixture_loads_with_units_converted_and_directions_normalised() {
    let sc = load(BASE).expect("fixture is valid");
    assert_eq!(sc.rods.len(), 3);
    assert!((sc.rods[0].axis_body - Vector3::y()).amax() < UNIT_TOL);
    assert!((sc.rods[0].length_m - 0.1).abs() < LENGTH_TOL_M);
    assert!((sc.rods[2].cross_section_m2 - 1.5e-6).abs() < 1e-18);
    assert!((sc.photodiodes[0].normal_body - Vector3::x()).amax() < UNIT_TOL);
    assert!((sc.photodiodes[1].half_angle_rad - std::f64::consts::FRAC_PI_4).abs() < ANGLE_TOL_RAD);
    let ir = sc.ir.expect("IR sensor");
    assert!((ir.atmosphere_height_km - super::DEFAULT_ATMOSPHERE_HEIGHT_KM).abs() < 1e-12);
    assert!((ir.fov_half_width_rad - 5f64.to_radians()).abs() < ANGLE_TOL_RAD);
    assert_eq!(sc.magnetometer.dcm_body_to_mag, Matrix3::identity());
    assert_eq!(sc.columns.photodiodes, ["pd1", "pd2"]);
}

#[test]
fn format_doc_example_loads() {
    let source = include_str!("mod.rs");
    let example: String = source
        .lines()
        .skip_while(|l| *l != "//! ```toml")
        .skip(1)
        .take_while(|l| *l != "//! ```")
        .map(|l| format!("{}\n", l.trim_start_matches("//!").trim_start_matches(' ')))
        .collect();
    let sc = load(&example).unwrap_or_else(|e| panic!("doc example: {e}"));
    assert_eq!((sc.rods.len(), sc.photodiodes.len()), (3, 1));
}

//! Tests of the spacecraft file: the bundled TNS-0 No. 2 file, every error's line and key, and
//! the inertia checks under random rotations (in `proptests`).

mod pass_keys;
mod proptests;

use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, Vector3};

use super::{Problem, SpacecraftError};
use crate::spacecraft::{MagUnit, Spacecraft};

/// Inertia elements from the file are decimals parsed to f64: compared to the paper's to 1e-12 kg m^2.
const INERTIA_TOL_KG_M2: f64 = 1e-12;
/// Lengths converted mm -> m in floating point.
const LENGTH_TOL_M: f64 = 1e-12;
/// Angles converted deg -> rad in floating point.
const ANGLE_TOL_RAD: f64 = 1e-12;
/// Norm of a normalised direction.
const UNIT_TOL: f64 = 1e-12;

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
fn unknown_top_level_key_names_line_and_key() {
    let text = edit(
        BASE,
        "name = \"test-sat\"\n",
        "name = \"test-sat\"\nmass_kg = 4.8\n",
    );
    let err = error_at(&text, 2, "mass_kg");
    assert!(matches!(err, SpacecraftError::UnknownKey { .. }), "{err:?}");
}

#[test]
fn unknown_nested_key_names_line_and_key() {
    let text = edit(
        BASE,
        "noise_counts = 2.5\n",
        "noise_counts = 2.5\ngain = 2.0\n",
    );
    let err = error_at(&text, line_with(&text, "gain"), "photodiodes[1].gain");
    assert!(matches!(err, SpacecraftError::UnknownKey { .. }), "{err:?}");
    let text = format!("{BASE}\n[telemetry.columns]\ntyme = \"t\"\n");
    let err = error_at(&text, line_with(&text, "tyme"), "telemetry.columns.tyme");
    assert!(matches!(err, SpacecraftError::UnknownKey { .. }), "{err:?}");
    let text = edit(BASE, "noise_sigma_nt = 100.0", "noise_nt = 100.0");
    error_at(&text, line_with(&text, "noise_nt"), "magnetometer.noise_nt");
}

#[test]
fn wrong_type_names_line_and_key() {
    let text = edit(BASE, "half_angle_deg = 45.0", "half_angle_deg = \"45\"");
    let err = error_at(
        &text,
        line_with(&text, "\"45\""),
        "photodiodes[1].half_angle_deg",
    );
    assert!(matches!(err, SpacecraftError::WrongType { .. }), "{err:?}");
    let text = edit(BASE, "[0.0, 0.07, 0.0]", "[0.0, 0.07, \"x\"]");
    let err = error_at(&text, 4, "inertia_body_kg_m2[1][2]");
    assert!(matches!(err, SpacecraftError::WrongType { .. }), "{err:?}");
    let text = edit(BASE, "lengths_mm = [42.0, 164.0]", "lengths_mm = 42.0");
    error_at(
        &text,
        line_with(&text, "lengths_mm"),
        "rod_groups[0].lengths_mm",
    );
    let text = edit(
        BASE,
        "dipole_body_a_m2 = [0.0, 0.0, 2.2]",
        "dipole_body_a_m2 = [0.0, 2.2]",
    );
    error_at(&text, line_with(&text, "dipole"), "magnet.dipole_body_a_m2");
}

#[test]
fn missing_key_names_the_table_header_line_and_key() {
    let text = edit(BASE, "noise_counts = 3.0\n", "");
    let err = error_at(&text, line_with(&text, "[uv]"), "uv.noise_counts");
    assert!(matches!(err, SpacecraftError::MissingKey { .. }), "{err:?}");
    let text = edit(BASE, "dark_counts = 21.0\n", "");
    let second_header = line_with(&text, "name = \"pd2\"") - 1;
    error_at(&text, second_header, "photodiodes[1].dark_counts");
    let text = edit(BASE, "name = \"test-sat\"\n", "");
    error_at(&text, 1, "name");
    let text = edit(BASE, "remanence_t = 0.35\n", "");
    error_at(
        &text,
        line_with(&text, "[materials.79NM]"),
        "materials.79NM.remanence_t",
    );
}

#[test]
fn asymmetric_inertia_is_rejected_at_its_key() {
    let text = edit(BASE, "[0.0, 0.07, 0.0]", "[0.001, 0.07, 0.0]");
    let problem = bad_value(error_at(&text, 2, "inertia_body_kg_m2"));
    assert!(
        matches!(problem, Problem::InertiaNotSymmetric { .. }),
        "{problem:?}"
    );
}

#[test]
fn indefinite_inertia_is_rejected_at_its_key() {
    let text = edit(BASE, "[0.0, 0.0, 0.013]", "[0.0, 0.0, -0.013]");
    let problem = bad_value(error_at(&text, 2, "inertia_body_kg_m2"));
    assert!(
        matches!(problem, Problem::InertiaNotPositiveDefinite { .. }),
        "{problem:?}"
    );
}

#[test]
fn inertia_breaking_the_triangle_inequality_is_rejected() {
    let text = edit(BASE, "[0.0, 0.0, 0.013]", "[0.0, 0.0, 0.14]");
    let problem = bad_value(error_at(&text, 2, "inertia_body_kg_m2"));
    assert!(
        matches!(problem, Problem::InertiaTriangleInequality { .. }),
        "{problem:?}"
    );
}

#[test]
fn zero_directions_are_rejected_at_their_key() {
    let text = edit(
        BASE,
        "normal_body = [-1.0, 0.0, 0.0]",
        "normal_body = [0.0, 0.0, 0.0]",
    );
    let problem = bad_value(error_at(
        &text,
        line_with(&text, "[0.0, 0.0, 0.0]"),
        "photodiodes[1].normal_body",
    ));
    assert!(
        matches!(problem, Problem::ZeroDirection { .. }),
        "{problem:?}"
    );
    let text = edit(BASE, "axis_body = [1, 0, 0]", "axis_body = [0, 0, 0]");
    error_at(
        &text,
        line_with(&text, "[0, 0, 0]"),
        "rod_groups[0].axis_body",
    );
}

#[test]
fn duplicate_photodiode_name_names_both_lines() {
    let text = edit(BASE, "name = \"pd2\"", "name = \"pd1\"");
    let second = line_with(BASE, "name = \"pd2\"");
    let problem = bad_value(error_at(&text, second, "photodiodes[1].name"));
    let first_line = line_with(BASE, "\"pd1\"");
    assert_eq!(
        problem,
        Problem::DuplicateName {
            name: "pd1".into(),
            first_line
        }
    );
}

#[test]
fn values_out_of_range_are_rejected_at_their_key() {
    let cases = [
        (
            "half_angle_deg = 45.0",
            "half_angle_deg = 91.0",
            "photodiodes[1].half_angle_deg",
        ),
        (
            "half_angle_deg = 45.0",
            "half_angle_deg = 0.0",
            "photodiodes[1].half_angle_deg",
        ),
        (
            "noise_counts = 3.0",
            "noise_counts = -1.0",
            "uv.noise_counts",
        ),
        ("length_mm = 100.0", "length_mm = 0.0", "rods[0].length_mm"),
        (
            "lengths_mm = [42.0, 164.0]",
            "lengths_mm = [42.0, -1.0]",
            "rod_groups[0].lengths_mm[1]",
        ),
        (
            "section_mm2 = 1.5",
            "section_mm2 = nan",
            "rod_groups[0].section_mm2",
        ),
        (
            "coercive_force_a_m = 2.0",
            "coercive_force_a_m = 0.0",
            "materials.79NM.coercive_force_a_m",
        ),
        (
            "saturation_t = 0.74",
            "saturation_t = 0.3",
            "materials.79NM.saturation_t",
        ),
        (
            "noise_sigma_nt = 100.0",
            "noise_sigma_nt = 0.0",
            "magnetometer.noise_sigma_nt",
        ),
        (
            "earth_level_counts = 800.0",
            "earth_level_counts = 50.0",
            "ir.earth_level_counts",
        ),
        (
            "fov_half_width_deg = 5.0",
            "fov_half_width_deg = inf",
            "ir.fov_half_width_deg",
        ),
        (
            "material = \"79NM\"\n\n[[rod_groups]]",
            "material = \"80NM\"\n\n[[rod_groups]]",
            "rods[0].material",
        ),
    ];
    for (old, new, key) in cases {
        let text = edit(BASE, old, new);
        let line = line_with(&text, new.lines().next().expect("one line"));
        let err = error_at(&text, line, key);
        assert!(matches!(err, SpacecraftError::BadValue { .. }), "{err:?}");
    }
}

#[test]
fn telemetry_columns_override_and_count_check() {
    let text =
        format!("{BASE}\n[telemetry.columns]\ntime = \"utc\"\nphotodiodes = [\"s1\", \"s2\"]\n");
    let sc = load(&text).expect("valid overrides");
    assert_eq!(sc.columns.time, "utc");
    assert_eq!(sc.columns.photodiodes, ["s1", "s2"]);
    assert_eq!(sc.columns.mag, ["mag_x", "mag_y", "mag_z"]);
    let text = format!("{BASE}\n[telemetry.columns]\nphotodiodes = [\"s1\"]\n");
    let problem = bad_value(error_at(
        &text,
        line_with(&text, "[\"s1\"]"),
        "telemetry.columns.photodiodes",
    ));
    assert_eq!(
        problem,
        Problem::ColumnCount {
            columns: 1,
            photodiodes: 2
        }
    );
}

#[test]
fn telemetry_mag_unit_is_read_and_checked() {
    assert_eq!(load(BASE).unwrap().columns.mag_unit, MagUnit::Nanotesla);
    let sc = load(&format!("{BASE}\n[telemetry]\nmag_unit = \"uT\"\n")).unwrap();
    assert_eq!(sc.columns.mag_unit, MagUnit::Microtesla);
    assert!((sc.columns.mag_unit.nt_per_unit() - 1.0e3).abs() < 1e-12);
    let text = format!("{BASE}\n[telemetry]\nmag_unit = \"counts\"\nmag_nt_per_count = 2.5\n");
    assert_eq!(
        load(&text).unwrap().columns.mag_unit,
        MagUnit::Counts { nt_per_count: 2.5 }
    );
    let text = format!("{BASE}\n[telemetry]\nmag_unit = \"mT\"\n");
    let problem = bad_value(error_at(
        &text,
        line_with(&text, "\"mT\""),
        "telemetry.mag_unit",
    ));
    assert_eq!(problem, Problem::UnknownMagUnit { unit: "mT".into() });
    let text = format!("{BASE}\n[telemetry]\nmag_unit = \"counts\"\n");
    let err = error_at(&text, line_with(&text, "\"counts\""), "telemetry.mag_unit");
    assert!(err.to_string().contains("needs mag_nt_per_count"), "{err}");
    let text = format!("{BASE}\n[telemetry]\nmag_nt_per_count = 2.75\n");
    let err = error_at(
        &text,
        line_with(&text, "2.75"),
        "telemetry.mag_nt_per_count",
    );
    assert!(err.to_string().contains("only with mag_unit"), "{err}");
    let text = format!("{BASE}\n[telemetry]\nmag_unit = \"counts\"\nmag_nt_per_count = -7.25\n");
    error_at(
        &text,
        line_with(&text, "-7.25"),
        "telemetry.mag_nt_per_count",
    );
}

#[test]
fn magnetometer_dcm_must_be_a_rotation() {
    let text = edit(
        BASE,
        "noise_sigma_nt = 100.0",
        "noise_sigma_nt = 100.0\ndcm_body_to_mag = [[0, 1, 0], [1, 0, 0], [0, 0, 1]]",
    );
    let problem = bad_value(error_at(
        &text,
        line_with(&text, "dcm_body_to_mag"),
        "magnetometer.dcm_body_to_mag",
    ));
    assert!(
        matches!(problem, Problem::NotRotation { .. }),
        "{problem:?}"
    );
    let text = edit(
        BASE,
        "noise_sigma_nt = 100.0",
        "noise_sigma_nt = 100.0\ndcm_body_to_mag = [[0, 1, 0], [-1, 0, 0], [0, 0, 1]]",
    );
    let sc = load(&text).expect("a rotation about Z");
    assert!((sc.magnetometer.dcm_body_to_mag * Vector3::x() + Vector3::y()).amax() < UNIT_TOL);
}

#[test]
fn syntax_errors_and_missing_files_are_reported() {
    let text = edit(BASE, "section_mm2 = 1.5", "section_mm2 = 1.5 mm");
    let err = load(&text).expect_err("invalid TOML");
    assert!(matches!(err, SpacecraftError::Syntax { .. }), "{err:?}");
    assert_eq!(err.line(), Some(line_with(&text, "1.5 mm")));
    let err =
        Spacecraft::read_toml(Path::new("/nonexistent/spacecraft.toml")).expect_err("no file");
    assert!(matches!(err, SpacecraftError::Io { .. }), "{err:?}");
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

#[test]
fn inline_tables_are_located_too() {
    let old = "[magnet]\ndipole_body_a_m2 = [0.0, 0.0, 2.2]\n";
    let text = edit(BASE, old, "magnet = { dipole_a_m2 = [0.0, 0.0, 2.2] }\n");
    let err = error_at(&text, line_with(&text, "magnet = {"), "magnet.dipole_a_m2");
    assert!(matches!(err, SpacecraftError::UnknownKey { .. }), "{err:?}");
    let text = edit(BASE, old, "magnet = {}\n");
    let err = error_at(
        &text,
        line_with(&text, "magnet = {"),
        "magnet.dipole_body_a_m2",
    );
    assert!(matches!(err, SpacecraftError::MissingKey { .. }), "{err:?}");
}

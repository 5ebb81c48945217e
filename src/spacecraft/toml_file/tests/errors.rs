//! Every error of the spacecraft file names its line and key: unknown and missing keys, wrong
//! types, bad inertia and directions, duplicate names, out-of-range values, the telemetry columns
//! and the magnetometer rotation.

use std::path::Path;

use nalgebra::Vector3;

use super::super::{Problem, SpacecraftError};
use super::{BASE, UNIT_TOL, bad_value, edit, error_at, line_with, load};
use crate::spacecraft::{MagUnit, Spacecraft};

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
        MagUnit::Counts {
            nt_per_count: Some(2.5)
        }
    );
    let text = format!("{BASE}\n[telemetry]\nmag_unit = \"mT\"\n");
    let problem = bad_value(error_at(
        &text,
        line_with(&text, "\"mT\""),
        "telemetry.mag_unit",
    ));
    assert_eq!(problem, Problem::UnknownMagUnit { unit: "mT".into() });
    let text = format!("{BASE}\n[telemetry]\nmag_unit = \"counts\"\n");
    assert_eq!(
        load(&text).unwrap().columns.mag_unit,
        MagUnit::Counts { nt_per_count: None }
    );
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

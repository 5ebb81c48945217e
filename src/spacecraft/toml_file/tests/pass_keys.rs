//! `object_name`, `object_id`, `[orbit]` and `[validation]`: loaded when valid, rejected with the
//! file, line and key otherwise.

use std::path::Path;

use super::super::{Problem, SpacecraftError};
use super::{BASE, bad_value, edit, error_at, line_with, load};
use crate::spacecraft::Spacecraft;
use crate::time::Epoch;

const PASS_KEYS: &str = r#"
[orbit]
tle = "../tle/sat.tle"
launch = "2017-08-17T15:21:00Z"

[validation]
magnetometer_direction_deg = 1.5
magnetometer_magnitude_nt = 400.0
photodiode_counts = 40.0
uv_angle_deg = 3.0
ir_timing_s = 2.5
ir_miss_rate = 0.2
attitude_chi2_reduced = 2.0

[validation.photodiode_counts_by_name]
pd2 = 55.0
"#;

fn with_pass_keys() -> String {
    let top = edit(
        BASE,
        "name = \"test-sat\"\n",
        "name = \"test-sat\"\nobject_name = \"TEST SAT\"\nobject_id = \"2017-999Z\"\n",
    );
    format!("{top}{PASS_KEYS}")
}

#[test]
fn pass_keys_load_and_default_to_none() {
    let sc = Spacecraft::from_toml_str(&with_pass_keys(), Path::new("calib/x/spacecraft.toml"))
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(sc.object_name.as_deref(), Some("TEST SAT"));
    assert_eq!(sc.object_id.as_deref(), Some("2017-999Z"));
    assert_eq!(
        sc.orbit.tle.as_deref(),
        Some(Path::new("calib/x/../tle/sat.tle"))
    );
    assert_eq!(
        sc.orbit.launch,
        Some(Epoch::parse_iso8601("2017-08-17T15:21:00Z").unwrap())
    );
    let v = &sc.validation;
    assert_eq!(v.magnetometer_direction_deg, Some(1.5));
    assert_eq!(v.magnetometer_magnitude_nt, Some(400.0));
    assert_eq!(v.photodiode_counts_for("pd1"), Some(40.0));
    assert_eq!(v.photodiode_counts_for("pd2"), Some(55.0));
    assert_eq!(
        (v.uv_angle_deg, v.ir_timing_s, v.ir_miss_rate),
        (Some(3.0), Some(2.5), Some(0.2))
    );
    assert_eq!(v.attitude_chi2_reduced, Some(2.0));

    let plain = load(BASE).unwrap();
    assert_eq!((plain.object_name, plain.object_id), (None, None));
    assert_eq!(plain.orbit, Default::default());
    assert_eq!(plain.validation, Default::default());
    assert_eq!(plain.validation.photodiode_counts_for("pd1"), None);
}

#[test]
fn bad_thresholds_name_line_and_key() {
    let base = with_pass_keys();
    for (old, new, key) in [
        (
            "magnetometer_direction_deg = 1.5",
            "magnetometer_direction_deg = 0.0",
            "validation.magnetometer_direction_deg",
        ),
        (
            "magnetometer_magnitude_nt = 400.0",
            "magnetometer_magnitude_nt = -1.0",
            "validation.magnetometer_magnitude_nt",
        ),
        (
            "photodiode_counts = 40.0",
            "photodiode_counts = inf",
            "validation.photodiode_counts",
        ),
        (
            "uv_angle_deg = 3.0",
            "uv_angle_deg = nan",
            "validation.uv_angle_deg",
        ),
        (
            "ir_miss_rate = 0.2",
            "ir_miss_rate = 1.5",
            "validation.ir_miss_rate",
        ),
        (
            "pd2 = 55.0",
            "pd2 = -3.0",
            "validation.photodiode_counts_by_name.pd2",
        ),
    ] {
        let text = edit(&base, old, new);
        let err = error_at(&text, line_with(&text, new), key);
        assert!(
            matches!(
                bad_value(err),
                Problem::OutOfRange { .. } | Problem::NotFinite { .. }
            ),
            "{new}"
        );
    }
    let text = edit(&base, "pd2 = 55.0", "pd9 = 55.0");
    let err = error_at(
        &text,
        line_with(&text, "pd9 = "),
        "validation.photodiode_counts_by_name.pd9",
    );
    assert_eq!(
        bad_value(err),
        Problem::UnknownPhotodiode { name: "pd9".into() }
    );
}

#[test]
fn unknown_keys_and_bad_orbit_values_are_rejected() {
    let base = with_pass_keys();
    let text = edit(&base, "uv_angle_deg = 3.0", "uv_angle = 3.0");
    let err = error_at(
        &text,
        line_with(&text, "uv_angle = "),
        "validation.uv_angle",
    );
    assert!(matches!(err, SpacecraftError::UnknownKey { .. }), "{err:?}");
    assert!(err.to_string().contains("uv_angle_deg"), "{err}");
    let text = edit(&base, "tle = \"../tle/sat.tle\"", "tle_file = \"a.tle\"");
    let err = error_at(&text, line_with(&text, "tle_file"), "orbit.tle_file");
    assert!(matches!(err, SpacecraftError::UnknownKey { .. }), "{err:?}");
    let text = edit(&base, "2017-08-17T15:21:00Z", "yesterday");
    let err = error_at(&text, line_with(&text, "yesterday"), "orbit.launch");
    assert!(matches!(bad_value(err), Problem::BadTime { .. }));
    let text = edit(&base, "tle = \"../tle/sat.tle\"", "tle = \" \"");
    let err = error_at(&text, line_with(&text, "tle = "), "orbit.tle");
    assert_eq!(bad_value(err), Problem::EmptyPath);
    let text = edit(&base, "object_id = \"2017-999Z\"", "object_id = \"\"");
    let err = error_at(&text, line_with(&text, "object_id"), "object_id");
    assert_eq!(bad_value(err), Problem::EmptyName);
}

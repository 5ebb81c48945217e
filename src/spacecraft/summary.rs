//! A spacecraft description in words, for `calval spacecraft check`: one line per part, in the
//! units of the file (degrees, mm, counts), so that a user sees what calval read.

use nalgebra::SymmetricEigen;

use super::{MagUnit, Spacecraft};

/// The lines of the summary.
pub fn lines(sc: &Spacecraft) -> Vec<String> {
    let mut out = mass_properties_lines(sc);
    out.push(magnetometer_line(sc));
    optical_lines(sc, &mut out);
    out.extend(file_lines(sc));
    out
}

/// Degrees of an angle in radians.
fn deg(rad: f64) -> f64 {
    rad.to_degrees()
}

/// A body-axes vector, three signed decimals per component.
fn v(x: &nalgebra::Vector3<f64>) -> String {
    format!("[{:+.3}, {:+.3}, {:+.3}]", x[0], x[1], x[2])
}

/// The name, the principal moments of inertia (kg m^2), the magnet (A m^2, body axes) and the
/// hysteresis rods (mm, mm^2).
fn mass_properties_lines(sc: &Spacecraft) -> Vec<String> {
    let mut moments: Vec<f64> = SymmetricEigen::new(sc.inertia_body_kg_m2)
        .eigenvalues
        .iter()
        .copied()
        .collect();
    moments.sort_by(f64::total_cmp);
    let mut out = vec![
        format!(
            "spacecraft `{}`{}",
            sc.name,
            sc.object_name
                .as_ref()
                .map_or(String::new(), |n| format!(" ({n})"))
        ),
        format!(
            "inertia: principal moments {:.5}, {:.5}, {:.5} kg m^2",
            moments[0], moments[1], moments[2]
        ),
        match sc.magnet_dipole_body_a_m2.try_normalize(0.0) {
            Some(axis) => format!(
                "magnet: {:.3} A m^2 along {}",
                sc.magnet_dipole_body_a_m2.norm(),
                v(&axis)
            ),
            None => "magnet: none (dipole 0 A m^2)".to_owned(),
        },
    ];
    if let Some(rod) = sc.rods.first() {
        out.push(format!(
            "hysteresis rods: {} of {} ({} mm long, {:.2} mm^2 cross-section)",
            sc.rods.len(),
            rod.material.name,
            rod.length_m * 1e3,
            rod.cross_section_m2 * 1e6
        ));
    } else {
        out.push("hysteresis rods: none".into());
    }
    out
}

/// The magnetometer: its noise (nT per axis) and how its sensing axes sit in the body (deg).
fn magnetometer_line(sc: &Spacecraft) -> String {
    let mounting = if (sc.magnetometer.dcm_body_to_mag - nalgebra::Matrix3::identity())
        .abs()
        .max()
        < 1e-12
    {
        "sensing axes along the body axes".to_owned()
    } else {
        let angle = nalgebra::Rotation3::from_matrix(&sc.magnetometer.dcm_body_to_mag).angle();
        format!(
            "sensing axes turned {:.2} deg from the body axes",
            deg(angle)
        )
    };
    format!(
        "magnetometer: noise {} nT per axis, {mounting}",
        sc.magnetometer.noise_sigma_nt
    )
}

/// The photodiodes, the UV and the IR sensor: axes in body axes, angles in degrees, levels and
/// noise in counts.
fn optical_lines(sc: &Spacecraft, out: &mut Vec<String>) {
    for pd in &sc.photodiodes {
        out.push(format!(
            "photodiode `{}`: normal {}, half angle {:.1} deg, I0 {} counts, dark {} counts, noise {} counts",
            pd.name,
            v(&pd.normal_body),
            deg(pd.half_angle_rad),
            pd.i0_counts,
            pd.dark_counts,
            pd.noise_counts
        ));
    }
    out.push(sc.uv.as_ref().map_or("UV sensor: none".into(), |u| {
        format!(
            "UV sensor: axis {}, half angle {:.1} deg, I0 {} counts, dark {} counts, noise {} counts",
            v(&u.axis_body),
            deg(u.half_angle_rad),
            u.i0_counts,
            u.dark_counts,
            u.noise_counts
        )
    }));
    out.push(sc.ir.as_ref().map_or("IR horizon sensor: none".into(), |i| {
        format!(
            "IR horizon sensor: axis {}, field half width {:.1} deg, space {} counts, Earth {} counts, noise {} counts",
            v(&i.axis_body),
            deg(i.fov_half_width_rad),
            i.space_level_counts,
            i.earth_level_counts,
            i.noise_counts
        )
    }));
}

/// The telemetry columns (with the magnetometer's unit) and the orbit: element sets and launch.
fn file_lines(sc: &Spacecraft) -> [String; 2] {
    let c = &sc.columns;
    let unit = match c.mag_unit {
        MagUnit::Counts {
            nt_per_count: Some(nt_per_count),
        } => format!("counts of {nt_per_count} nT"),
        MagUnit::Counts { nt_per_count: None } => "counts of an unknown scale".to_owned(),
        u => u.words().to_owned(),
    };
    let columns = format!(
        "telemetry columns: {}, {} ({unit}), {}, {}, {}",
        c.time,
        c.mag.join(", "),
        c.photodiodes.join(", "),
        c.uv,
        c.ir
    );
    let orbit = format!(
        "orbit: element sets {}; launch {}",
        sc.orbit
            .tle
            .as_ref()
            .map_or("given with --tle".into(), |p| p.display().to_string()),
        sc.orbit.launch.map_or(
            "not given (the damping trend counts from the first pass)".into(),
            |t| { t.to_iso8601_ms() }
        )
    );
    [columns, orbit]
}

#[cfg(test)]
mod tests {
    use super::lines;
    use crate::spacecraft::Spacecraft;

    #[test]
    fn a_spacecraft_without_a_magnet_reads_without_nan() {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("calib/tns0-2/spacecraft.toml");
        let mut sc = Spacecraft::read_toml(&path).unwrap();
        sc.magnet_dipole_body_a_m2 = nalgebra::Vector3::zeros();
        let text = lines(&sc).join("\n");
        assert!(text.contains("magnet: none (dipole 0 A m^2)"), "{text}");
        assert!(!text.contains("NaN"), "{text}");
    }
}

use super::*;
use proptest::prelude::*;

/// Values written with fixed decimals read back to within half the last decimal (and exactly here,
/// since the test values are already on that grid, up to the binary round-off of the parse).
const MAG_TOL_NT: f64 = 1e-9;
const COUNTS_TOL: f64 = 1e-9;

fn cols() -> TelemetryColumns {
    TelemetryColumns::canonical(2)
}

fn parse(text: &str) -> Result<Telemetry> {
    Telemetry::from_reader(text.as_bytes(), Path::new("pass.csv"), &cols())
}

const GOOD: &str = "\
time,mag_x,mag_y,mag_z,pd1,pd2,uv,ir
2017-10-02T12:02:27.000Z,5800.0,-90800.0,-20900.5,12.00,830.50,,2210.00
2017-10-02T12:02:28.000Z,,-90790.0,-20910.0,12.25,,401.00,2200.00
";

#[test]
fn reads_the_canonical_layout() {
    let t = parse(GOOD).unwrap();
    assert_eq!(t.len(), 2);
    assert!((t.mag_nt[0][2].unwrap() + 20_900.5).abs() < MAG_TOL_NT);
    assert_eq!(t.mag_nt[1][0], None);
    assert_eq!(t.photodiodes[1][1], None);
    assert!((t.photodiodes[1][0].unwrap() - 12.25).abs() < COUNTS_TOL);
    assert_eq!(t.uv[0], None);
    assert!((t.ir[1].unwrap() - 2200.0).abs() < COUNTS_TOL);
    assert!((t.times[1].seconds_since(&t.times[0]) - 1.0).abs() < 1e-12);
    assert_eq!(t.to_csv_string(&cols()), GOOD);
}

#[test]
fn columns_in_any_order_extras_ignored_uv_ir_optional() {
    let text =
        "pd2,house_temp,time,mag_z,mag_y,mag_x,pd1\n1.5,hot,2017-10-02T12:02:27Z,3,2,1,0.5\n";
    let t = parse(text).unwrap();
    assert!((t.mag_nt[0][0].unwrap() - 1.0).abs() < MAG_TOL_NT);
    assert!((t.photodiodes[0][1].unwrap() - 1.5).abs() < COUNTS_TOL);
    assert_eq!((t.uv[0], t.ir[0]), (None, None));
}

#[test]
fn round_trip_through_a_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("telemetry.csv");
    let t = parse(GOOD).unwrap();
    t.write(&path, &cols()).unwrap();
    assert_eq!(Telemetry::read(&path, &cols()).unwrap(), t);
    assert!(matches!(
        Telemetry::read(&dir.path().join("none.csv"), &cols()),
        Err(TelemetryError::Io { .. })
    ));
}

/// Replaces line `line` (1-based) of GOOD by `text`.
fn with_line(line: usize, text: &str) -> String {
    let mut lines: Vec<&str> = GOOD.lines().collect();
    lines[line - 1] = text;
    lines.join("\n") + "\n"
}

#[test]
fn every_error_names_the_line_and_column() {
    let row = |time: &str| format!("{time},1.0,2.0,3.0,4.00,5.00,6.00,7.00");
    let missing = parse(&with_line(1, "time,mag_x,mag_y,mag_z,pd1,uv,ir")).unwrap_err();
    assert!(
        matches!(&missing, TelemetryError::MissingColumn { line: 1, column, .. } if column == "pd2"),
        "{missing}"
    );
    let dup = parse(&with_line(1, "time,mag_x,mag_y,mag_z,pd1,pd2,uv,pd1")).unwrap_err();
    assert!(
        matches!(&dup, TelemetryError::DuplicateColumn { line: 1, column, .. } if column == "pd1"),
        "{dup}"
    );
    let text = parse(&with_line(3, "2017-10-02T12:02:28Z,1.0,abc,3.0,4,5,6,7")).unwrap_err();
    assert!(
        matches!(&text, TelemetryError::NonNumeric { line: 3, column, text, .. } if column == "mag_y" && text == "abc"),
        "{text}"
    );
    let nan = parse(&with_line(2, "2017-10-02T12:02:27Z,1.0,2,3.0,4,NaN,6,7")).unwrap_err();
    assert!(
        matches!(&nan, TelemetryError::NonNumeric { line: 2, column, .. } if column == "pd2"),
        "{nan}"
    );
    let bad_time = parse(&with_line(3, &row("2017-10-02 noon"))).unwrap_err();
    assert!(
        matches!(&bad_time, TelemetryError::BadTime { line: 3, column, .. } if column == "time"),
        "{bad_time}"
    );
    let dup_time = parse(&with_line(3, &row("2017-10-02T12:02:27Z"))).unwrap_err();
    assert!(
        matches!(
            &dup_time,
            TelemetryError::DuplicateTime {
                line: 3,
                previous_line: 2,
                ..
            }
        ),
        "{dup_time}"
    );
    let back = parse(&with_line(3, &row("2017-10-02T12:02:26.5Z"))).unwrap_err();
    assert!(
        matches!(&back, TelemetryError::TimeBackwards { line: 3, previous_line: 2, column, .. } if column == "time"),
        "{back}"
    );
    let short = parse(&with_line(2, "2017-10-02T12:02:27Z,1,2,3")).unwrap_err();
    assert!(matches!(
        short,
        TelemetryError::FieldCount {
            line: 2,
            expected: 8,
            found: 4,
            ..
        }
    ));
    assert!(matches!(parse(""), Err(TelemetryError::Empty { .. })));
    let message = back.to_string();
    assert!(
        message.starts_with("pass.csv:3:") && message.contains("`time`"),
        "{message}"
    );
}

#[test]
fn bad_utf8_is_an_error_not_a_panic() {
    let mut bytes = GOOD.as_bytes().to_vec();
    bytes.extend_from_slice(b"2017-10-02T12:02:29Z,\xff\xfe,1,2,3,4,5,6\n");
    let err = Telemetry::from_reader(&bytes[..], Path::new("pass.csv"), &cols()).unwrap_err();
    assert!(matches!(err, TelemetryError::Csv { line: 4, .. }), "{err}");
}

#[test]
fn short_rows_and_non_finite_values_are_written_as_missing() {
    let t0 = Epoch::parse_iso8601("2017-10-02T12:00:00Z").unwrap();
    let t = Telemetry {
        times: vec![t0],
        mag_nt: vec![[Some(f64::NAN), Some(1.04), None]],
        photodiodes: vec![vec![Some(3.0)]],
        uv: vec![],
        ir: vec![Some(f64::INFINITY)],
    };
    let text = t.to_csv_string(&cols());
    assert_eq!(
        text.lines().nth(1),
        Some("2017-10-02T12:00:00.000Z,,1.0,,3.00,,,")
    );
}

fn cell(present: bool, value: f64) -> Option<f64> {
    present.then_some(value)
}

proptest! {
    #[test]
    fn random_telemetry_round_trips(n in 0usize..30, n_pd in 0usize..7, seed in any::<u64>(),
            steps_ms in proptest::collection::vec(1i64..5000, 30)) {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let columns = TelemetryColumns::canonical(n_pd);
        let mut time = Epoch::parse_iso8601("2017-10-02T12:02:27.123Z").unwrap();
        let mut t = Telemetry::default();
        for step_ms in steps_ms.iter().take(n) {
            time = time.add_seconds(*step_ms as f64 * 1e-3).unwrap();
            t.times.push(time);
            let mut mag = || cell(rng.random_bool(0.9), f64::from(rng.random_range(-700_000..700_000)) / 10.0);
            t.mag_nt.push([mag(), mag(), mag()]);
            let mut counts = || cell(rng.random_bool(0.9), f64::from(rng.random_range(0..400_000)) / 100.0);
            t.photodiodes.push((0..n_pd).map(|_| counts()).collect());
            t.uv.push(counts());
            t.ir.push(counts());
        }
        let text = t.to_csv_string(&columns);
        let back = Telemetry::from_reader(text.as_bytes(), Path::new("p.csv"), &columns).unwrap();
        prop_assert_eq!(back.to_csv_string(&columns), text);
        prop_assert_eq!(&back.times, &t.times);
        for k in 0..n {
            for a in 0..3 {
                prop_assert!(close(back.mag_nt[k][a], t.mag_nt[k][a], MAG_TOL_NT));
            }
            for p in 0..n_pd {
                prop_assert!(close(back.photodiodes[k][p], t.photodiodes[k][p], COUNTS_TOL));
            }
            prop_assert!(close(back.uv[k], t.uv[k], COUNTS_TOL) && close(back.ir[k], t.ir[k], COUNTS_TOL));
        }
    }
}

fn close(a: Option<f64>, b: Option<f64>, tol: f64) -> bool {
    match (a, b) {
        (Some(x), Some(y)) => (x - y).abs() < tol,
        (None, None) => true,
        _ => false,
    }
}

/// A pass of `rows` rows at 1 Hz whose field is `b` (in the file's unit) along x, `pd` counts on
/// both photodiodes.
fn pass_text(rows: usize, b: f64, pd: &str) -> String {
    let mut text = String::from("time,mag_x,mag_y,mag_z,pd1,pd2,uv,ir\n");
    for k in 0..rows {
        text.push_str(&format!(
            "2017-10-02T12:{:02}:{:02}.000Z,{b},0,0,{pd},{pd},,\n",
            k / 60,
            k % 60
        ));
    }
    text
}

fn usable(text: &str, columns: &TelemetryColumns) -> Result<()> {
    let (t, report) =
        Telemetry::from_reader_reporting(text.as_bytes(), Path::new("pass.csv"), columns)?;
    t.check_usable(
        &report,
        Path::new("pass.csv"),
        columns,
        (5_000.0, 200_000.0),
    )
}

#[test]
fn microtesla_read_as_nanotesla_is_refused_naming_the_unit_key() {
    let err = usable(&pass_text(20, 45.0, "20"), &cols()).unwrap_err();
    let text = err.to_string();
    assert!(
        matches!(err, TelemetryError::MagUnit { line: 2, .. }),
        "{text}"
    );
    assert!(
        text.starts_with("pass.csv:2: columns `mag_x, mag_y, mag_z` read as nT"),
        "{text}"
    );
    assert!(
        text.contains("look like microtesla") && text.contains("[telemetry] mag_unit"),
        "{text}"
    );
    let gauss = usable(&pass_text(20, 0.45, "20"), &cols())
        .unwrap_err()
        .to_string();
    assert!(gauss.contains("look like gauss"), "{gauss}");
}

#[test]
fn a_declared_unit_is_converted_to_nanotesla_and_written_back_in_it() {
    let mut columns = cols();
    columns.mag_unit = crate::spacecraft::MagUnit::Microtesla;
    let text = pass_text(20, 45.5, "20");
    usable(&text, &columns).unwrap();
    let t = Telemetry::from_reader(text.as_bytes(), Path::new("pass.csv"), &columns).unwrap();
    assert!((t.mag_nt[0][0].unwrap() - 45_500.0).abs() < 1e-6);
    let back = Telemetry::from_reader(
        t.to_csv_string(&columns).as_bytes(),
        Path::new("back.csv"),
        &columns,
    )
    .unwrap();
    assert!((back.mag_nt[3][0].unwrap() - 45_500.0).abs() < 1e-6);
    // nanotesla declared as microtesla: refused, the values named as nanotesla
    let err = usable(&pass_text(20, 45_500.0, "20"), &columns)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("read as uT") && err.contains("look like nanotesla"),
        "{err}"
    );
}

#[test]
fn a_dead_magnetometer_is_left_to_the_screening_and_an_empty_mag_column_is_refused() {
    // all zeros: no unit to judge (the screening calls them stuck)
    usable(&pass_text(20, 0.0, "20"), &cols()).unwrap();
    // fewer complete readings than the unit needs: not judged
    usable(&pass_text(5, 45.0, "20"), &cols()).unwrap();
    // photodiodes without data: a sensor to judge, not a file to refuse
    usable(&pass_text(20, 45_000.0, ""), &cols()).unwrap();
    let no_x = pass_text(20, 45_000.0, "20").replace(",45000,", ",,");
    let err = usable(&no_x, &cols()).unwrap_err();
    assert!(
        matches!(err, TelemetryError::EmptyColumn { rows: 20, .. }),
        "{err}"
    );
    assert!(
        err.to_string()
            .contains("column `mag_x` is empty in all 20 rows"),
        "{err}"
    );
}

#[test]
fn a_missing_column_lists_the_header() {
    let err = parse("time,magx,mag_y,mag_z,pd1,pd2\n")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("missing column `mag_x` (the header has `time`, `magx`")
            && err.contains("[telemetry.columns]"),
        "{err}"
    );
}

//! Parser fuzzing on stable Rust: proptest strategies over the four readers of user files (the
//! telemetry CSV, the TLE file, the spacecraft TOML and the scenario TOML). Inputs are byte-level
//! mutations of the bundled valid files (flipped, inserted, deleted and repeated bytes, numbers
//! swapped for extreme values, truncations) and structured garbage (lines of the formats' own
//! tokens). A reader may refuse any of them, but must return, without a panic, within
//! [`CASE_TIME_LIMIT_S`].
//!
//! A plain `cargo test` runs [`QUICK_CASES`] cases per reader. The campaign, 60 s per reader (or
//! `CALVAL_FUZZ_SECONDS`), is ignored there and has its own command:
//! `cargo test --release --test fuzz_readers -- --ignored`. Shrunk failures are kept in
//! `proptest-regressions/fuzz_readers.txt` and replayed first on every run.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use calval::io::telemetry::Telemetry;
use calval::orbit::{Orbit, TleFile};
use calval::simulate::Scenario;
use calval::spacecraft::{Spacecraft, TelemetryColumns};
use calval::time::Epoch;
use proptest::prelude::*;
use proptest::test_runner::{Config, FileFailurePersistence, TestCaseError, TestRunner};

/// Longest time one input may take to be read (or refused), s.
const CASE_TIME_LIMIT_S: f64 = 5.0;
/// Largest fuzzed input, bytes (a telemetry file of about 5 000 rows).
const MAX_INPUT_BYTES: usize = 1 << 20;
/// Cases per reader in a plain `cargo test`.
const QUICK_CASES: u32 = 48;
/// Default length of the campaign per reader, s.
const CAMPAIGN_SECONDS: u64 = 60;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn bundled(path: &str) -> Vec<u8> {
    std::fs::read(root().join(path)).unwrap()
}

/// The first `rows` lines of the bundled settling pass: a valid telemetry file of the canonical
/// layout.
fn valid_telemetry() -> Vec<u8> {
    let text = String::from_utf8(bundled("fixtures/passes/settling-2017-09-24/telemetry.csv"))
        .unwrap_or_default();
    let head: Vec<&str> = text.lines().take(40).collect();
    format!("{}\n", head.join("\n")).into_bytes()
}

/// Extreme numbers and tokens a mutation may put in place of a number.
const EXTREMES: &[&str] = &[
    "1e308",
    "-1e308",
    "1e-320",
    "NaN",
    "inf",
    "-inf",
    "0",
    "-0",
    "",
    "1e155",
    "99999999999999999999",
    "0x10",
    "1_000",
    "--1",
    "\"",
    "[",
    "]",
    "=",
    ",",
    "\n",
    "#",
];

/// Words of the four formats, for structured garbage.
const TOKENS: &[&str] = &[
    "time",
    "mag_x",
    "mag_y",
    "mag_z",
    "pd1",
    "uv",
    "ir",
    ",",
    "\n",
    "2017-10-02T12:02:27Z",
    "1 25544U 98067A   17274.41604447  .00005547  00000-0  91265-4 0  9999",
    "2 25544  51.6420 228.7574 0004090 331.2642 175.1476 15.54036648 78276",
    "ISS",
    "[magnet]",
    "[[photodiodes]]",
    "[design]",
    "[orbit]",
    "name = \"x\"",
    "tle = \"x.tle\"",
    " = ",
    "[",
    "]",
    "inertia_body_kg_m2",
    "dipole_body_a_m2",
    "noise_sigma_nt",
    "start",
    "duration_s",
    "1e308",
    "-1",
    "\"",
    "#",
    "0.5",
];

#[derive(Debug, Clone)]
enum Mutation {
    Flip { at: usize, byte: u8 },
    Insert { at: usize, byte: u8 },
    Delete { at: usize, len: usize },
    RepeatLine { at: usize, times: usize },
    Extreme { at: usize, which: usize },
    Truncate { at: usize },
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let at = any::<usize>();
    prop_oneof![
        (at, any::<u8>()).prop_map(|(at, byte)| Mutation::Flip { at, byte }),
        (at, any::<u8>()).prop_map(|(at, byte)| Mutation::Insert { at, byte }),
        (at, 1..64usize).prop_map(|(at, len)| Mutation::Delete { at, len }),
        (at, 1..2000usize).prop_map(|(at, times)| Mutation::RepeatLine { at, times }),
        (at, 0..EXTREMES.len()).prop_map(|(at, which)| Mutation::Extreme { at, which }),
        at.prop_map(|at| Mutation::Truncate { at }),
    ]
}

/// Applies one mutation; positions are taken modulo the length.
fn apply(bytes: &mut Vec<u8>, m: &Mutation) {
    let n = bytes.len().max(1);
    match *m {
        Mutation::Flip { at, byte } => {
            if let Some(b) = bytes.get_mut(at % n) {
                *b ^= byte | 1;
            }
        }
        Mutation::Insert { at, byte } => bytes.insert(at % (bytes.len() + 1), byte),
        Mutation::Delete { at, len } => {
            let start = at % n;
            let end = (start + len).min(bytes.len());
            bytes.drain(start.min(end)..end);
        }
        Mutation::RepeatLine { at, times } => {
            let start = at % n;
            let begin = bytes[..start.min(bytes.len())]
                .iter()
                .rposition(|&b| b == b'\n')
                .map_or(0, |i| i + 1);
            let end = bytes[begin..]
                .iter()
                .position(|&b| b == b'\n')
                .map_or(bytes.len(), |i| begin + i + 1);
            // One splice of the whole repeated block, kept under MAX_INPUT_BYTES (repeating the
            // last line, which has no line break, repeats the rest of the file: without the cap a
            // few such mutations grow the input exponentially and the generator, not the reader,
            // runs for minutes).
            let line = &bytes[begin..end];
            let times = times.min(MAX_INPUT_BYTES / line.len().max(1));
            let block: Vec<u8> = line.repeat(times);
            bytes.splice(end..end, block);
        }
        Mutation::Extreme { at, which } => {
            // Replaces the number (digits, '.', '-', 'e') around the position.
            let is_num = |b: u8| b.is_ascii_digit() || b == b'.' || b == b'-' || b == b'e';
            let mut start = at % n;
            while start < bytes.len() && !is_num(bytes[start]) {
                start += 1;
            }
            let mut end = start;
            while end < bytes.len() && is_num(bytes[end]) {
                end += 1;
            }
            bytes.splice(start..end, EXTREMES[which].bytes());
        }
        Mutation::Truncate { at } => bytes.truncate(at % n),
    }
}

/// A valid file mutated, or structured garbage.
fn input(valid: Vec<u8>) -> impl Strategy<Value = Vec<u8>> {
    let mutated = prop::collection::vec(mutation(), 1..8).prop_map(move |ms| {
        let mut bytes = valid.clone();
        for m in &ms {
            apply(&mut bytes, m);
            bytes.truncate(MAX_INPUT_BYTES);
        }
        bytes
    });
    let garbage = prop::collection::vec(0..TOKENS.len(), 0..200).prop_map(|ks| {
        ks.iter()
            .map(|&k| TOKENS[k])
            .collect::<String>()
            .into_bytes()
    });
    let raw = prop::collection::vec(any::<u8>(), 0..512);
    prop_oneof![6 => mutated, 3 => garbage, 1 => raw]
}

/// Runs `read` on `bytes`, failing the case when it takes too long (a panic fails it by itself).
fn timed(bytes: &[u8], read: fn(&[u8])) -> Result<(), TestCaseError> {
    let started = Instant::now();
    read(bytes);
    let elapsed = started.elapsed();
    prop_assert!(
        elapsed < Duration::from_secs_f64(CASE_TIME_LIMIT_S),
        "took {:.1} s on {} bytes",
        elapsed.as_secs_f64(),
        bytes.len()
    );
    Ok(())
}

fn read_telemetry(bytes: &[u8]) {
    let _ = Telemetry::from_reader(
        bytes,
        Path::new("fuzz.csv"),
        &TelemetryColumns::canonical(6),
    );
}

fn read_tle(bytes: &[u8]) {
    let text = String::from_utf8_lossy(bytes);
    if let Ok(file) = TleFile::parse(&text, Path::new("fuzz.tle")) {
        // What every command does next: choose a set, check its age, start SGP4, propagate.
        let start = Epoch::parse_iso8601("2017-10-02T12:02:27Z").unwrap();
        let choice = file.choose_for(&start);
        let _ = choice.check_age(&file, &start, 1e6);
        if let Ok(orbit) = Orbit::new(choice.set) {
            let _ = orbit.state_at(&start);
        }
    }
}

fn read_spacecraft(bytes: &[u8]) {
    let text = String::from_utf8_lossy(bytes);
    let _ = Spacecraft::from_toml_str(&text, &root().join("calib/tns0-2/spacecraft.toml"));
}

fn read_scenario(bytes: &[u8]) {
    let text = String::from_utf8_lossy(bytes);
    let _ = Scenario::from_toml_str(
        &text,
        &root().join("fixtures/scenarios/steady-2017-10-02.toml"),
    );
}

/// A reader's name, its valid seed file and the reading.
type Reader = (&'static str, Vec<u8>, fn(&[u8]));

/// The readers with their valid seed files.
fn readers() -> Vec<Reader> {
    vec![
        ("telemetry", valid_telemetry(), read_telemetry as fn(&[u8])),
        ("tle", bundled("fixtures/tle/iss-2017.tle"), read_tle),
        (
            "spacecraft",
            bundled("calib/tns0-2/spacecraft.toml"),
            read_spacecraft,
        ),
        (
            "scenario",
            bundled("fixtures/scenarios/steady-2017-10-02.toml"),
            read_scenario,
        ),
    ]
}

fn config(cases: u32) -> Config {
    Config {
        cases,
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct(
            "proptest-regressions/fuzz_readers.txt",
        ))),
        ..Config::default()
    }
}

/// `cases` inputs through `read`, drawn from the stream of `batch` (each batch its own inputs);
/// the first failure, shrunk, as the error.
fn fuzz(name: &str, valid: Vec<u8>, read: fn(&[u8]), cases: u32, batch: u64) -> Result<(), String> {
    let mut seed = [0u8; 32];
    seed[..8].copy_from_slice(&batch.to_le_bytes());
    let rng = proptest::test_runner::TestRng::from_seed(
        proptest::test_runner::RngAlgorithm::ChaCha,
        &seed,
    );
    let mut runner = TestRunner::new_with_rng(config(cases), rng);
    runner
        .run(&input(valid), |bytes| timed(&bytes, read))
        .map_err(|e| format!("{name}: {e}"))
}

#[test]
fn every_reader_survives_a_few_fuzzed_inputs() {
    for (name, valid, read) in readers() {
        assert!(!valid.is_empty(), "{name}: no seed file");
        read(&valid);
        fuzz(name, valid, read, QUICK_CASES, 0).unwrap();
    }
}

#[test]
fn the_mutations_change_the_seed() {
    let valid = b"a,b\n1.5,2\n".to_vec();
    let mut m = valid.clone();
    apply(&mut m, &Mutation::Extreme { at: 4, which: 0 });
    assert_eq!(m, b"a,b\n1e308,2\n");
    let mut m = valid.clone();
    apply(&mut m, &Mutation::RepeatLine { at: 5, times: 2 });
    assert_eq!(m, b"a,b\n1.5,2\n1.5,2\n1.5,2\n");
    let mut m = valid;
    apply(&mut m, &Mutation::Truncate { at: 3 });
    assert_eq!(m, b"a,b");
}

#[test]
#[ignore = "fuzzing campaign, 60 s per reader: cargo test --release --test fuzz_readers -- --ignored"]
fn campaign_of_a_minute_per_reader() {
    let seconds = std::env::var("CALVAL_FUZZ_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(CAMPAIGN_SECONDS);
    for (name, valid, read) in readers() {
        let started = Instant::now();
        let (mut cases, mut batch) = (0u64, 1u64);
        // Small batches, each with inputs of its own, so that the minute is kept to within a batch.
        while started.elapsed() < Duration::from_secs(seconds) {
            fuzz(name, valid.clone(), read, 16, batch).unwrap();
            cases += 16;
            batch += 1;
        }
        eprintln!(
            "{name}: {cases} inputs in {:.0} s, no panic, none over {CASE_TIME_LIMIT_S} s",
            started.elapsed().as_secs_f64()
        );
    }
}

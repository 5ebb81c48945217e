//! Issue 11's gaps: `calibrate` on two contacts of 30 min each (3600 samples at 1 Hz) separated by a
//! data gap of 0 s, 1 min, 1 h and 1 day, simulated as one motion with the rows of the gap left out,
//! so that each pass has the same number of samples. Prints the time of each (one run each, the
//! simulation outside the timing), its ratio to the pass without a gap and to the sum of the two
//! contacts calibrated on their own (the same samples, nothing between them), the fit's status and
//! arcs, and the attitude error against the truth, with that of each contact on its own.
//! Run with `cargo bench --bench gaps`.

use std::collections::HashMap;
use std::path::Path;
use std::time::Instant;

use calval::attitude::FitStatus;
use calval::frames::from_paper_components;
use calval::pipeline::{PipelineInputs, Quiet, run};
use calval::simulate::{Scenario, SimulatedPass, simulate};
use calval::spacecraft::Spacecraft;

const CONTACT_S: f64 = 1800.0;

/// One `calibrate` of `pass`: seconds, status, arcs and attitude error rms against the truth, deg.
fn calibrate(
    spacecraft: &Path,
    sc: &Spacecraft,
    pass: &SimulatedPass,
    tle: &Path,
) -> (f64, FitStatus, usize, f64) {
    let dir = tempfile::tempdir().unwrap();
    pass.write(&dir.path().join("pass"), sc).unwrap();
    let inputs = PipelineInputs::in_folder(
        spacecraft,
        &dir.path().join("pass/telemetry.csv"),
        tle,
        dir.path(),
    );
    let clock = Instant::now();
    let o = run(&inputs, &mut Quiet).unwrap();
    let secs = clock.elapsed().as_secs_f64();
    let truth: HashMap<&str, [f64; 4]> = pass
        .truth
        .samples
        .time
        .iter()
        .map(String::as_str)
        .zip(pass.truth.samples.q_orb_to_body.iter().copied())
        .collect();
    let sum_sq: f64 = o
        .attitude
        .history
        .iter()
        .map(|h| {
            h.q_orb_to_body
                .angle_to(&from_paper_components(
                    truth[h.time.to_iso8601_ms().as_str()],
                ))
                .to_degrees()
                .powi(2)
        })
        .sum();
    (
        secs,
        o.attitude.status,
        o.attitude.windows.len().max(1),
        (sum_sq / o.attitude.history.len() as f64).sqrt(),
    )
}

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let spacecraft = root.join("calib/tns0-2/spacecraft.toml");
    let sc = Spacecraft::read_toml(&spacecraft).unwrap();
    println!(
        "scenario | gap s | samples | calibrate s | ratio to no gap | ratio to the contacts alone | status | arcs | attitude error rms deg | contacts alone: error rms deg"
    );
    for name in ["steady-2017-10-02", "rotation-y-2017-08-28"] {
        let mut base_s = f64::NAN;
        for gap_s in [0.0, 60.0, 3600.0, 86_400.0] {
            let mut scenario =
                Scenario::read(&root.join(format!("fixtures/scenarios/{name}.toml"))).unwrap();
            scenario.duration_s = 2.0 * CONTACT_S + gap_s - 1.0;
            let whole = simulate(&sc, &scenario).unwrap();
            let t0 = whole.telemetry.times[0];
            let offset = |k: usize| whole.telemetry.times[k].seconds_since(&t0);
            let all: Vec<usize> = (0..whole.telemetry.times.len()).collect();
            let first: Vec<usize> = all
                .iter()
                .copied()
                .filter(|&k| offset(k) < CONTACT_S)
                .collect();
            let second: Vec<usize> = all
                .iter()
                .copied()
                .filter(|&k| offset(k) >= CONTACT_S + gap_s)
                .collect();
            let both: Vec<usize> = first.iter().chain(&second).copied().collect();
            let pass = whole.on_grid_rows(&both);
            let (secs, status, arcs, err) = calibrate(&spacecraft, &sc, &pass, &scenario.tle);
            if gap_s == 0.0 {
                base_s = secs;
            }
            // The same samples without the gap between them: each contact calibrated on its own.
            let (s1, _, _, e1) =
                calibrate(&spacecraft, &sc, &whole.on_grid_rows(&first), &scenario.tle);
            let (s2, _, _, e2) = calibrate(
                &spacecraft,
                &sc,
                &whole.on_grid_rows(&second),
                &scenario.tle,
            );
            println!(
                "{name} | {gap_s:.0} | {} | {secs:.2} | {:.2} | {:.2} | {status:?} | {arcs} | {err:.4} | {e1:.4}, {e2:.4}",
                pass.telemetry.times.len(),
                secs / base_s,
                secs / (s1 + s2),
            );
        }
    }
}

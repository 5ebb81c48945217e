//! Issue 11's gaps: `calibrate` on two contacts of 30 min each (3600 samples at 1 Hz) separated by a
//! data gap of 0 s, 1 min, 1 h and 1 day, simulated as one motion with the rows of the gap left out,
//! so that each pass has the same number of samples. Prints the time of each (one run each, the
//! simulation outside the timing), its ratio to the pass without a gap, the fit's status and arcs,
//! and the attitude error against the truth.
//! Run with `cargo bench --bench gaps`.

use std::collections::HashMap;
use std::path::Path;
use std::time::Instant;

use calval::frames::from_paper_components;
use calval::orbit::tle::DEFAULT_MAX_TLE_AGE_DAYS;
use calval::pipeline::{PipelineInputs, Quiet, run};
use calval::simulate::{Scenario, simulate};
use calval::spacecraft::Spacecraft;

const CONTACT_S: f64 = 1800.0;

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let spacecraft = root.join("calib/tns0-2/spacecraft.toml");
    let sc = Spacecraft::read_toml(&spacecraft).unwrap();
    println!(
        "scenario | gap s | samples | calibrate s | ratio to no gap | status | arcs | attitude error rms deg"
    );
    for name in ["steady-2017-10-02", "rotation-y-2017-08-28"] {
        let mut base_s = f64::NAN;
        for gap_s in [0.0, 60.0, 3600.0, 86_400.0] {
            let mut scenario =
                Scenario::read(&root.join(format!("fixtures/scenarios/{name}.toml"))).unwrap();
            scenario.duration_s = 2.0 * CONTACT_S + gap_s - 1.0;
            let mut pass = simulate(&sc, &scenario).unwrap();
            let t0 = pass.telemetry.times[0];
            let keep: Vec<bool> = pass
                .telemetry
                .times
                .iter()
                .map(|t| {
                    let s = t.seconds_since(&t0);
                    s < CONTACT_S || s >= CONTACT_S + gap_s
                })
                .collect();
            let t = &mut pass.telemetry;
            let pick = |k: &usize| keep[*k];
            let idx: Vec<usize> = (0..keep.len()).filter(pick).collect();
            t.times = idx.iter().map(|&k| t.times[k]).collect();
            t.mag_nt = idx.iter().map(|&k| t.mag_nt[k]).collect();
            t.photodiodes = idx.iter().map(|&k| t.photodiodes[k].clone()).collect();
            t.uv = idx.iter().map(|&k| t.uv[k]).collect();
            t.ir = idx.iter().map(|&k| t.ir[k]).collect();
            let dir = tempfile::tempdir().unwrap();
            pass.write(&dir.path().join("pass"), &sc).unwrap();
            let inputs = PipelineInputs {
                spacecraft: spacecraft.clone(),
                telemetry: dir.path().join("pass/telemetry.csv"),
                tle: Some(scenario.tle.clone()),
                prior: None,
                out_dir: dir.path().join("out"),
                history_dir: Some(dir.path().join("history")),
                fit: Default::default(),
                max_tle_age_days: DEFAULT_MAX_TLE_AGE_DAYS,
            };
            let clock = Instant::now();
            let o = run(&inputs, &mut Quiet).unwrap();
            let secs = clock.elapsed().as_secs_f64();
            if gap_s == 0.0 {
                base_s = secs;
            }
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
                    from_paper_components(h.q_orb_to_body)
                        .angle_to(&from_paper_components(
                            truth[h.time.to_iso8601_ms().as_str()],
                        ))
                        .to_degrees()
                        .powi(2)
                })
                .sum();
            println!(
                "{name} | {gap_s:.0} | {} | {secs:.2} | {:.2} | {:?} | {} | {:.4}",
                o.attitude.history.len(),
                secs / base_s,
                o.attitude.status,
                o.attitude.windows.len().max(1),
                (sum_sq / o.attitude.history.len() as f64).sqrt()
            );
        }
    }
}

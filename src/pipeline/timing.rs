//! How long each stage of a pass took, wall clock: `timings` in `result.json`, the last lines of
//! `calval calibrate` and the stage columns of `calval bench`.

use std::time::Instant;

use serde::Serialize;

use super::Progress;

/// The stages of a pass, in order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Stage {
    /// Reading the spacecraft file, the element sets and the telemetry.
    Read,
    /// Screening the telemetry (spikes, saturation, noise bursts).
    Screening,
    /// Orbit (SGP4), field (IGRF-14) and Sun at every sample.
    Environment,
    /// The magnitude-only magnetometer calibration (twice when the fit rejects samples).
    MagnetometerCalibration,
    /// The attitude fit: global search, continuation over growing arcs, rejection and refit.
    AttitudeFit,
    /// The photodiode, UV and IR calibration against the magnetometer-only attitude.
    Optical,
    /// The Sun term's refinements and the optical calibrations against them.
    SunTerm,
    /// Residuals, checks, plausibility and isolation.
    Validation,
    /// The damping trend over the history.
    Damping,
    /// Drawing the HTML report.
    Report,
    /// Writing the outputs and the history document.
    Write,
}

impl Stage {
    /// What the progress display says while the stage runs.
    pub fn message(self) -> &'static str {
        match self {
            Stage::Read => "reading inputs",
            Stage::Screening => "screening the telemetry",
            Stage::Environment => "sampling orbit, field and Sun",
            Stage::MagnetometerCalibration => "magnetometer calibration",
            Stage::AttitudeFit => "attitude reconstruction",
            Stage::Optical => "optical calibration",
            Stage::SunTerm => "attitude reconstruction with the Sun term",
            Stage::Validation => "validation",
            Stage::Damping => "damping trend",
            Stage::Report => "drawing the report",
            Stage::Write => "writing outputs",
        }
    }

    /// The stage's name in `result.json` and on the console.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Read => "read",
            Stage::Screening => "screening",
            Stage::Environment => "environment",
            Stage::MagnetometerCalibration => "magnetometer_calibration",
            Stage::AttitudeFit => "attitude_fit",
            Stage::Optical => "optical",
            Stage::SunTerm => "sun_term",
            Stage::Validation => "validation",
            Stage::Damping => "damping",
            Stage::Report => "report",
            Stage::Write => "write",
        }
    }
}

/// One stage's wall-clock time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StageTime {
    /// The stage.
    pub stage: Stage,
    /// Its wall-clock time, s (summed when it ran more than once).
    pub seconds: f64,
}

/// The stage times of one run, in the order the stages first ran.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct StageTimes {
    /// Each stage that ran.
    pub stages: Vec<StageTime>,
}

impl StageTimes {
    /// Adds `seconds` to `stage`.
    pub fn add(&mut self, stage: Stage, seconds: f64) {
        match self.stages.iter_mut().find(|s| s.stage == stage) {
            Some(s) => s.seconds += seconds,
            None => self.stages.push(StageTime { stage, seconds }),
        }
    }

    /// The sum over the stages, s.
    pub fn total_s(&self) -> f64 {
        self.stages.iter().map(|s| s.seconds).sum()
    }

    /// One line: `total 1.23 s: read 0.01, screening 0.02, ...`.
    pub fn words(&self) -> String {
        let each: Vec<String> = self
            .stages
            .iter()
            .map(|s| format!("{} {:.2}", s.stage.name(), s.seconds))
            .collect();
        format!("total {:.2} s: {}", self.total_s(), each.join(", "))
    }
}

/// Times the stages of a run: each [`Clock::start`] ends the stage before it; the progress display
/// is told each stage's message.
pub struct Clock<'a> {
    progress: &'a mut dyn Progress,
    running: Option<(Stage, Instant)>,
    times: StageTimes,
}

impl<'a> Clock<'a> {
    /// A clock telling `progress`.
    pub fn new(progress: &'a mut dyn Progress) -> Self {
        Self {
            progress,
            running: None,
            times: StageTimes::default(),
        }
    }

    /// Starts `stage`, ending the one running.
    pub fn start(&mut self, stage: Stage) {
        self.stop();
        self.progress.step(stage.message());
        self.running = Some((stage, Instant::now()));
    }

    /// Ends the running stage.
    pub fn stop(&mut self) {
        if let Some((stage, since)) = self.running.take() {
            self.times.add(stage, since.elapsed().as_secs_f64());
        }
    }

    /// Adds stages timed elsewhere (the reading of the inputs).
    pub fn add(&mut self, times: &StageTimes) {
        for s in &times.stages {
            self.times.add(s.stage, s.seconds);
        }
    }

    /// The times so far, the running stage's up to now (it keeps running).
    pub fn times(&self) -> StageTimes {
        let mut times = self.times.clone();
        if let Some((stage, since)) = &self.running {
            times.add(*stage, since.elapsed().as_secs_f64());
        }
        times
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Told(Vec<String>);

    impl Progress for Told {
        fn step(&mut self, name: &str) {
            self.0.push(name.to_owned());
        }
    }

    #[test]
    fn stages_are_timed_in_order_and_a_repeated_stage_sums() {
        let mut told = Told(vec![]);
        let times = {
            let mut clock = Clock::new(&mut told);
            clock.start(Stage::Read);
            clock.start(Stage::Optical);
            std::thread::sleep(std::time::Duration::from_millis(20));
            clock.start(Stage::SunTerm);
            clock.start(Stage::Optical);
            std::thread::sleep(std::time::Duration::from_millis(20));
            let running = clock.times();
            clock.stop();
            assert!(clock.times().stages[1].seconds >= running.stages[1].seconds);
            clock.times()
        };
        let names: Vec<Stage> = times.stages.iter().map(|s| s.stage).collect();
        assert_eq!(names, [Stage::Read, Stage::Optical, Stage::SunTerm]);
        assert!(times.stages[1].seconds >= 0.04, "{times:?}");
        assert!(
            (times.total_s() - times.stages.iter().map(|s| s.seconds).sum::<f64>()).abs() < 1e-12
        );
        assert_eq!(told.0.len(), 4);
        assert!(times.words().starts_with("total "));
    }
}

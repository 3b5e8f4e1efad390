//! `ahc-heave`: a scenario's heave source (`ahc_heave::source::HeaveSource`, the code
//! mru-feeder runs and `ahc sim` steps): the ship's true heave (on a vessel, at the sheave) and
//! what the controller gets of it (the truth itself, or a modelled unit's estimate through the
//! same telegram chain as a real unit's).
//!
//! Its outputs at t_k are tick k's: at the start tick 0, after the step from t_k tick k + 1. The
//! heave is generated for the experiment's length (a JONSWAP sea is scaled over it, as `ahc sim
//! --duration` scales it), the scenario's own when the importer sets no stop time.

use crate::vars::{Causality, Value, Values, Vars};
use crate::{Experiment, FmuError, Model, STEP_S, refused};
use ahc_heave::HeaveGenerator;
use ahc_heave::source::{HeaveOut, HeaveSource, Sensor};
use std::path::{Path, PathBuf};

/// The heave source's value references.
#[derive(Debug, Clone, Copy)]
pub struct Io {
    scenario: u32,
    config: u32,
    /// Truth: position, rate, acceleration, mid-step acceleration.
    truth: [u32; 4],
    /// Measured: position, rate, acceleration.
    measured: [u32; 3],
    measured_valid: u32,
}

/// The truth (Real outputs): name, unit, meaning.
const TRUTH: [(&str, &str, &str); 4] = [
    ("heave_m", "m", "true heave (at the sheave), up"),
    ("heave_rate_m_s", "m/s", "true heave rate"),
    ("heave_acc_m_s2", "m/s2", "true heave acceleration"),
    (
        "heave_acc_mid_m_s2",
        "m/s2",
        "true heave acceleration at the next step's middle (the winch's)",
    ),
];

/// What the controller gets (Real outputs).
const MEASURED: [(&str, &str, &str); 3] = [
    ("measured_heave_m", "m", "the heave the controller gets, up"),
    ("measured_heave_rate_m_s", "m/s", "its rate"),
    ("measured_heave_acc_m_s2", "m/s2", "its acceleration"),
];

impl Io {
    /// The description of the heave source's variables.
    pub fn describe() -> (Vars, Io) {
        let mut v = Vars::default();
        let scenario = v.parameter("scenario", Value::String("sine".into()),
            "scenario: a name in the configuration's scenarios (sine, sea, seapath, vessel-head, sine-mru, …) or a path");
        let config = v.parameter(
            "config",
            Value::String(String::new()),
            "configuration folder (empty: the FMU's resources/config)",
        );
        let out = Causality::Output;
        let truth = TRUTH.map(|(n, u, d)| v.real(n, out, Some(u), d));
        let measured = MEASURED.map(|(n, u, d)| v.real(n, out, Some(u), d));
        let measured_valid = v.flag(
            "measured_valid",
            out,
            true,
            "the measured heave may be used (the controller's heave_valid)",
        );
        (
            v,
            Io {
                scenario,
                config,
                truth,
                measured,
                measured_valid,
            },
        )
    }
}

pub struct HeaveModel {
    io: Io,
    config: PathBuf,
    source: Option<Box<HeaveSource>>,
    /// Ticks the source gives (the experiment's length).
    ticks: u64,
}

impl HeaveModel {
    pub fn new(io: Io, config: &Path) -> Self {
        Self {
            io,
            config: config.to_path_buf(),
            source: None,
            ticks: 0,
        }
    }

    fn write(&self, v: &mut Values, o: &HeaveOut) {
        let Some(t) = o.truth else { return };
        let m = o.measured_sample();
        let outputs = [
            (self.io.truth[0], t.measured.pos_m),
            (self.io.truth[1], t.measured.vel_m_s),
            (self.io.truth[2], t.measured.acc_m_s2),
            (self.io.truth[3], t.load_acc_mid_m_s2),
            (self.io.measured[0], m.pos_m),
            (self.io.measured[1], m.vel_m_s),
            (self.io.measured[2], m.acc_m_s2),
        ];
        for (vr, x) in outputs {
            v.real[vr as usize] = x;
        }
        v.boolean[self.io.measured_valid as usize] = o.usable();
    }
}

impl Model for HeaveModel {
    fn start(&mut self, v: &mut Values, e: &Experiment) -> Result<(), FmuError> {
        let config = match v.string[self.io.config as usize].as_str() {
            "" => self.config.clone(),
            dir => PathBuf::from(dir),
        };
        let name = v.string[self.io.scenario as usize].clone();
        let file = ahc_config::ConfigDir::new(&config).resolve("scenarios", &name)?;
        let duration = e.stop_s.map(|stop| stop - e.start_s);
        if duration.is_some_and(|d| d.is_nan() || d <= 0.0) {
            return Err(refused(
                "stopTime",
                &format!("{:?}", e.stop_s),
                "must be after startTime",
            ));
        }
        let sc = ahc_config::load_scenario_for(&file, STEP_S, duration)?;
        let cfg = ahc_heave::HeaveConfig {
            duration_s: sc.duration_s,
            ..sc.heave.clone()
        };
        let truth =
            HeaveGenerator::new(&cfg).map_err(|e| refused("scenario", &name, &e.to_string()))?;
        let sensor = Sensor::modelled_or_ideal(sc.measurement.as_ref(), STEP_S);
        let mut source = HeaveSource::new(Some(truth), sensor, STEP_S)
            .map_err(|e| refused("scenario", &name, &e.to_string()))?;
        self.ticks = (sc.duration_s / STEP_S).round() as u64;
        let o = source.tick();
        self.write(v, &o);
        self.source = Some(Box::new(source));
        Ok(())
    }

    fn step(&mut self, v: &mut Values, k: u64) -> Result<Option<String>, FmuError> {
        if k + 1 > self.ticks {
            return Err(FmuError::Model(format!(
                "the heave ends at tick {} (the experiment's stop time)",
                self.ticks
            )));
        }
        let source = self
            .source
            .as_mut()
            .ok_or_else(|| FmuError::Model("not started".into()))?;
        let o = source.tick();
        self.write(v, &o);
        Ok(None)
    }
}

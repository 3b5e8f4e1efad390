//! One offline case: a scenario with a controller (or a run file's bank, schedule, faults and
//! recording), assembled from its validated configuration into the [`ahc_sim::Run`] that
//! `ahc_sim` steps, simulated, and written as a run folder (`trace.csv` as the rows come,
//! `summary.json`, `plot.svg`): what `ahc sim` and `ahc sim --paper` run, and what a lockstep
//! group's run file gives byte for byte.

pub mod paper;

use ahc_config::{ConfigDir, NamedController, Scenario, load_controller, load_scenario};
use ahc_control::StabilityPolicy;
use ahc_mru::chain::LineReport;
use ahc_plant::Plant;
use ahc_report::TraceWriter;
use ahc_report::record::{RunOf, RunRecord};
use ahc_sim::{Drive, Run, Sensing, simulate_reporting};
use ahc_task::TICK_S;
use std::path::{Path, PathBuf};

/// Why a case could not be assembled or run; each with what it names.
#[derive(Debug, thiserror::Error)]
pub enum CaseError {
    #[error(transparent)]
    Config(#[from] ahc_config::ConfigError),
    // The cause is in the message, not also a `source`: a chain printed with `{:#}` (anyhow)
    // would say it twice.
    #[error("{file} with a duration of {duration_s} s: {error}")]
    WithDuration {
        file: PathBuf,
        duration_s: f64,
        error: ahc_config::ConfigError,
    },
    #[error("duration {0}: must be a number of seconds > 0")]
    Duration(f64),
    #[error("{controller}: h = {h_s} s, but the system runs at a 1 ms tick")]
    Period { controller: String, h_s: f64 },
    #[error("{file}: a live unit cannot be simulated")]
    LiveUnit { file: PathBuf },
    #[error("no controller and no bump")]
    NoDrive,
    #[error("{path}: {error}")]
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    #[error(transparent)]
    Report(#[from] ahc_report::ReportError),
    #[error("the trace could not be written: {0}")]
    Trace(String),
    #[error("{scenario} with {controller} (the trace up to that point is in {trace}): {error}")]
    Sim {
        scenario: String,
        controller: String,
        trace: PathBuf,
        error: Box<ahc_sim::SimError>,
    },
}

/// What may replace a scenario's own settings (`ahc sim`'s options).
#[derive(Debug, Clone, Default)]
pub struct Options {
    /// The plant file (default: the configuration folder's).
    pub plant: Option<PathBuf>,
    /// The scenario's duration, s.
    pub duration_s: Option<f64>,
    /// Run a controller whose discrete ESO is unstable (to see it diverge).
    pub allow_unstable: bool,
}

/// One scenario with one controller (or a run file's bank and schedule), every file loaded and
/// validated.
pub struct Case {
    pub plant: Plant,
    pub scenario: Scenario,
    /// The active controller at the start; `None` for a bump test.
    pub controller: Option<NamedController>,
    /// The rest of a run file's bank (after `controller`) and its `[[schedule]]`.
    pub others: Vec<ahc_control::Controller>,
    pub schedule: Vec<ahc_task::Scheduled>,
    /// The operator's requests by tick (the scenario's `[[schedule]]`, and a run file's).
    pub operations: Vec<(u64, ahc_task::operate::OpCommand)>,
    /// The true heave, and what the controller gets of it.
    pub truth: ahc_heave::HeaveConfig,
    pub sensing: Sensing,
    pub stale_ticks: u64,
    pub ride_through_ticks: u64,
    /// A run file's `[[fault]]`s.
    pub faults: Vec<ahc_task::fault::Fault>,
    /// A run file's `[sim] integrator` (`None`: not a run file).
    pub integrator: Option<ahc_plant::Integrator>,
}

impl Case {
    /// `scenario` with `controller` (names in `cfg` or paths), as `o` says.
    pub fn load(
        cfg: &ConfigDir,
        o: &Options,
        scenario: &str,
        controller: &str,
    ) -> Result<Self, CaseError> {
        let plant_file = o.plant.clone().unwrap_or_else(|| cfg.plant_file());
        let file = cfg.resolve("scenarios", scenario)?;
        // A duration replaces the scenario's own before its heave is checked (a record that
        // covers 600 s is fine for 600 s even if the scenario says 700 s).
        let scenario = match o.duration_s {
            None => load_scenario(&file, TICK_S)?,
            Some(d) if !(d.is_finite() && d > 0.0) => return Err(CaseError::Duration(d)),
            Some(d) => ahc_config::load_scenario_for(&file, TICK_S, Some(d)).map_err(|error| {
                CaseError::WithDuration {
                    file: file.clone(),
                    duration_s: d,
                    error,
                }
            })?,
        };
        let plant = ahc_config::load_plant_over(&plant_file, scenario.plant.as_ref())?;
        let operations =
            ahc_config::operate::admitted(&scenario.file, &scenario.operations, &plant, TICK_S)?;
        let controller = if scenario.bump.is_some() {
            None
        } else {
            let policy = if o.allow_unstable {
                StabilityPolicy::Allow
            } else {
                StabilityPolicy::Refuse
            };
            let c = load_controller(&cfg.resolve("controllers", controller)?, policy)?;
            if (c.controller.period_s() - TICK_S).abs() > 1e-12 {
                return Err(CaseError::Period {
                    controller: c.name,
                    h_s: c.controller.period_s(),
                });
            }
            Some(c)
        };
        Ok(Self {
            plant,
            truth: scenario.heave.clone(),
            sensing: scenario.measurement.into(),
            scenario,
            controller,
            others: Vec::new(),
            schedule: Vec::new(),
            operations,
            stale_ticks: ahc_task::DEFAULT_STALE_TICKS,
            ride_through_ticks: ahc_task::DEFAULT_RIDE_THROUGH_TICKS,
            faults: Vec::new(),
            integrator: None,
        })
    }

    /// A run file's case: the group's run, simulated tick for tick as lockstep runs it.
    pub fn from_run(run: &ahc_config::RunConfig) -> Result<Self, CaseError> {
        let sensing = match run.mru.as_ref().map(|m| (m, &m.source)) {
            Some((m, ahc_config::MruSource::File { replay, .. })) => Sensing::Replayed {
                replay: replay.clone(),
                receiver: m.receiver(),
                truth: run.truth.is_some(),
            },
            Some(_) => {
                return Err(CaseError::LiveUnit {
                    file: run.file.clone(),
                });
            }
            None => run.scenario.measurement.into(),
        };
        Ok(Self {
            plant: run.plant.clone(),
            scenario: run.scenario.clone(),
            controller: Some(run.controller.clone()),
            others: run.task_bank().into_iter().skip(1).collect(),
            schedule: run.task_schedule(),
            operations: run.operations.clone(),
            // Without a truth (a record shorter than the run) the scenario's heave only keeps time.
            truth: run
                .truth
                .clone()
                .unwrap_or_else(|| run.scenario.heave.clone()),
            sensing,
            stale_ticks: u64::from(run.stale_ticks),
            ride_through_ticks: run.ride_through_ticks,
            faults: run.faults.clone(),
            integrator: Some(run.integrator),
        })
    }

    pub fn controller_label(&self) -> &str {
        self.controller
            .as_ref()
            .map_or("open-loop", |c| c.name.as_str())
    }

    /// Runs the case and writes its run folder; what the receiving chain made of a unit's
    /// telegrams, if there was one.
    pub fn run(
        &self,
        out: &Path,
        integrator: ahc_plant::Integrator,
    ) -> Result<(RunRecord, Option<LineReport>), CaseError> {
        let sc = &self.scenario;
        let run = self.assemble(self.truth.clone(), integrator)?;
        std::fs::create_dir_all(out).map_err(|error| CaseError::Io {
            path: out.to_path_buf(),
            error,
        })?;
        let (summary, line, plot, wall) = self.simulate_into(&run, out)?;
        let mut json = self.summary_json(&summary, wall);
        json.vessel = self.vessel_record(integrator)?;
        json.write(out)?;
        let title = format!(
            "{} — {}: ζ = {:.2} %, Δmax = {:.3} m",
            sc.name,
            self.controller_label(),
            100.0 * summary.compensation.zeta,
            summary.compensation.delta_max_m
        );
        let svg = ahc_report::fig8_svg(&title, &plot, sc.eval_start_s, &[]);
        ahc_report::write_atomic(&out.join("plot.svg"), svg.as_bytes())?;
        Ok((json, line))
    }

    /// The simulation of this case with `truth` for its heave (`ahc_sim::simulate` runs it).
    pub fn assemble(
        &self,
        truth: ahc_heave::HeaveConfig,
        integrator: ahc_plant::Integrator,
    ) -> Result<Run, CaseError> {
        Ok(Run {
            plant: self.plant.clone(),
            drive: self.drive()?,
            heave: truth,
            eval_start_s: self.scenario.eval_start_s,
            step_at_s: self.scenario.step_at_s,
            integrator,
            sensing: self.sensing.clone(),
            stale_ticks: self.stale_ticks,
            ride_through_ticks: self.ride_through_ticks,
            faults: self.faults.clone(),
            operations: self.operations.clone(),
        })
    }

    /// A vessel scenario's record: its geometry, and, when the run took the lever arm into
    /// account, the scores of its naive twin (the same run with the MRU's own heave used at the
    /// sheave), so that the user sees what the geometry is worth. `None` without a vessel.
    fn vessel_record(
        &self,
        integrator: ahc_plant::Integrator,
    ) -> Result<Option<ahc_report::record::Vessel>, CaseError> {
        let (Some(v), Some(mut record)) = (
            ahc_heave::VesselSpec::of(&self.truth.spec),
            ahc_report::record::Vessel::of(&self.truth.spec),
        ) else {
            return Ok(None);
        };
        if v.lever_arm != ahc_heave::LeverArm::None {
            let naive = ahc_heave::VesselSpec {
                lever_arm: ahc_heave::LeverArm::None,
                ..v.clone()
            };
            let truth = ahc_heave::HeaveConfig {
                spec: ahc_heave::HeaveSpec::Vessel(Box::new(naive)),
                ..self.truth.clone()
            };
            let run = self.assemble(truth, integrator)?;
            let (summary, _) =
                simulate_reporting(&run, self.scenario.duration_s, |_| {}).map_err(|error| {
                    CaseError::Sim {
                        scenario: format!("{} (naive twin)", self.scenario.name),
                        controller: self.controller_label().to_string(),
                        trace: PathBuf::new(),
                        error: Box::new(error),
                    }
                })?;
            record.naive_zeta = Some(summary.compensation.zeta);
            record.naive_delta_max_m = Some(summary.compensation.delta_max_m);
        }
        Ok(Some(record))
    }

    /// The bank (the active controller first) and the schedule, or the scenario's bump.
    fn drive(&self) -> Result<Drive, CaseError> {
        Ok(match (&self.controller, self.scenario.bump) {
            (Some(c), _) => Drive::Bank {
                bank: [c.controller.clone()]
                    .into_iter()
                    .chain(self.others.iter().cloned())
                    .collect(),
                schedule: self.schedule.clone(),
            },
            (None, Some((step_a, at_s))) => Drive::Bump { step_a, at_s },
            (None, None) => return Err(CaseError::NoDrive),
        })
    }

    /// The run, its rows written to `out/trace.csv` as they come: the scores, the unit's telegrams,
    /// the plot's points and the wall time, s.
    fn simulate_into(
        &self,
        run: &Run,
        out: &Path,
    ) -> Result<(ahc_sim::Summary, Option<LineReport>, ahc_record::Plot, f64), CaseError> {
        let ship = ahc_heave::VesselSpec::of(&self.truth.spec).is_some();
        let operated = ahc_task::operate::recorded(&self.plant, !self.operations.is_empty());
        let mut trace = TraceWriter::create(out, ship, operated)?;
        let mut plot = ahc_record::Plot::new(self.sensing != Sensing::Ideal);
        let mut k = 0u64;
        let t0 = std::time::Instant::now();
        let result = simulate_reporting(run, self.scenario.duration_s, |row| {
            trace.row(row);
            plot.push(k, row);
            k += 1;
        });
        let wall = t0.elapsed().as_secs_f64();
        trace.flush();
        if let Some(why) = trace.failure() {
            return Err(CaseError::Trace(why.to_string()));
        }
        trace.finish()?;
        let (summary, line) = result.map_err(|error| CaseError::Sim {
            scenario: self.scenario.name.clone(),
            controller: self.controller_label().to_string(),
            trace: out.join("trace.csv"),
            error: Box::new(error),
        })?;
        Ok((summary, line, plot, wall))
    }

    fn summary_json(&self, summary: &ahc_sim::Summary, wall: f64) -> RunRecord {
        let sc = &self.scenario;
        let of = RunOf {
            scenario: &sc.name,
            controller: self.controller_label(),
            duration_s: sc.duration_s,
            eval_start_s: sc.eval_start_s,
        };
        let mut json = RunRecord::new(&of, summary, wall);
        if !self.sensing.truth_known() {
            json = json.without_truth();
        }
        if let (Some(estimator), Some(e)) = (self.sensing.estimator_name(), &summary.heave_estimate)
        {
            let predict_s = self
                .controller
                .as_ref()
                .map_or(0.0, |c| c.controller.predict_s());
            json.heave_estimate = Some(ahc_report::record::Estimate::new(
                estimator,
                e,
                predict_s,
                summary.heave_predicted.as_ref(),
            ));
        }
        json
    }
}

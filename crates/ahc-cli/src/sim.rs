//! `ahc sim`.

pub use ahc_case::Case;
use ahc_config::ConfigDir;
use ahc_mru::chain::LineReport;
use ahc_report::record::RunRecord;
use anyhow::{Result, bail};
use std::path::{Path, PathBuf};

/// Control period of the whole system, s.
pub use ahc_task::TICK_S;

#[derive(clap::Args)]
pub struct SimArgs {
    /// Scenario: a name in config/scenarios (step, sine, sea, seapath, seapath-unscaled, bump,
    /// sine-mru, sea-mru, seapath-mru, mru, bench, vessel-head, vessel-quartering, vessel-beam,
    /// vessel-box-bem, lower, lower-land) or a path to a .toml file. Or a run file (the one `ahc run`
    /// takes): its scenario, controller bank, `[[schedule]]`, `[mru]` recording and staleness rule,
    /// giving the trace `ahc run FILE --mode lockstep` gives.
    #[arg(default_value = "seapath")]
    pub scenario: String,
    /// Controller: a name in config/controllers (adrc, adrc-start, pid-no-overshoot, pid-overshoot,
    /// adrc-paper-table3) or a path to a .toml file.
    #[arg(long, short, default_value = "adrc")]
    pub controller: String,
    /// Plant file (default: plant.toml of the configuration folder).
    #[arg(long)]
    pub plant: Option<PathBuf>,
    /// Configuration folder (default: ./config, else the one this binary was built with).
    #[arg(long)]
    pub config_dir: Option<PathBuf>,
    /// Run folder to write (default: runs/<scenario>-<controller>).
    #[arg(long, short)]
    pub out: Option<PathBuf>,
    /// Override the scenario's duration, s.
    #[arg(long)]
    pub duration: Option<f64>,
    /// Run a controller even if its discrete ESO is unstable (to see it diverge).
    #[arg(long)]
    pub allow_unstable: bool,
    /// Run all the paper's cases with the ADRC and both PIDs and print them beside the paper's figures.
    #[arg(long)]
    pub paper: bool,
    /// How the plant is integrated: `rk4` (the reference) or `exact` (the zero-order-hold
    /// transition matrices where the plant is linear, RK4 for a tick where an event falls).
    /// Default: a run file's `[sim] integrator`, else rk4.
    #[arg(long, value_enum)]
    pub integrator: Option<IntegratorArg>,
    /// RK4 substeps per 1 ms tick: every tick's with rk4 (default 10), the fallback ticks' with
    /// exact (default 40).
    #[arg(long)]
    pub substeps: Option<u32>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum IntegratorArg {
    Rk4,
    Exact,
}

impl IntegratorArg {
    /// The integrator with its default substeps (RK4: 10; exact: its fallback's 40).
    pub fn integrator(self) -> ahc_plant::Integrator {
        match self {
            Self::Rk4 => ahc_plant::Integrator::default(),
            Self::Exact => ahc_plant::Integrator::EXACT,
        }
    }
}

impl SimArgs {
    /// What of the options replaces a scenario's own settings.
    pub fn case_options(&self) -> ahc_case::Options {
        ahc_case::Options {
            plant: self.plant.clone(),
            duration_s: self.duration,
            allow_unstable: self.allow_unstable,
        }
    }

    /// The integrator asked for on the command line, else the run file's (`from_run`), else RK4.
    pub fn integrator(&self, from_run: Option<ahc_plant::Integrator>) -> ahc_plant::Integrator {
        use ahc_plant::Integrator;
        let chosen = match (self.integrator, from_run) {
            (Some(arg), _) => arg.integrator(),
            (None, Some(i)) => i,
            (None, None) => Integrator::default(),
        };
        match (chosen, self.substeps) {
            (Integrator::Rk4 { .. }, Some(substeps)) => Integrator::Rk4 { substeps },
            (Integrator::Exact { .. }, Some(substeps)) => Integrator::Exact { substeps },
            (i, None) => i,
        }
    }
}

pub fn main(args: SimArgs) -> Result<()> {
    let cfg = config_dir(args.config_dir.as_deref());
    let case = match run_file(&args.scenario) {
        // A run file's duration is its own key (it also sizes the group's run); `--duration`
        // was silently ignored here before.
        Some(file) if args.duration.is_some() => bail!(
            "--duration: {} sets its own duration_s; change it there (or give a scenario name)",
            file.display()
        ),
        Some(file) => Case::from_run(&ahc_config::load_run(file, TICK_S)?)?,
        None => Case::load(&cfg, &args.case_options(), &args.scenario, &args.controller)?,
    };
    let out = args.out.clone().unwrap_or_else(|| {
        PathBuf::from("runs").join(format!(
            "{}-{}",
            case.scenario.name,
            case.controller_label()
        ))
    });
    let (summary, line) = case.run(&out, args.integrator(case.integrator))?;
    print_summary(&summary, line.as_ref(), &out);
    crate::report::write_and_say(&out);
    Ok(())
}

/// The configuration folder: `--config-dir`, else `./config`, else the repository's at build time.
pub fn config_dir(arg: Option<&Path>) -> ConfigDir {
    if let Some(p) = arg {
        return ConfigDir::new(p);
    }
    let local = Path::new("config");
    if local.join("plant.toml").exists() {
        return ConfigDir::new(local);
    }
    ConfigDir::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../config"))
}

/// `arg` names a run file rather than a scenario.
fn run_file(arg: &str) -> Option<&Path> {
    let p = Path::new(arg);
    ahc_config::is_run_file(p).then_some(p)
}

/// ζ and Δmax against the true heave, and, where the controller saw a measured one, against that.
pub fn print_scores(r: &RunRecord) {
    let Some(s) = &r.scores else { return };
    let pct = |v: Option<f64>| v.map_or("—".into(), |z| format!("{:.2} %", 100.0 * z));
    let m = |v: Option<f64>| v.map_or("—".into(), |d| format!("{d:.4} m"));
    match (s.zeta, s.delta_max_m) {
        (Some(z), Some(d)) => {
            println!(
                "  compensation rate zeta   {:.2} %   (against the true heave, from t = {} s)",
                100.0 * z,
                r.eval_start_s
            );
            println!("  max load error Δmax      {d:.4} m");
        }
        _ => println!("  compensation rate zeta   unknown: no true heave on a live unit"),
    }
    if let Some(v) = &r.vessel {
        print_vessel(v);
    }
    if let Some(w) = &r.winch {
        print_winch(w, s.valve_peak_a);
    }
    if let Some(e) = &r.heave_estimate {
        println!(
            "  against the measured heave: zeta {}, Δmax {}",
            pct(s.zeta_measured),
            m(s.delta_max_measured_m)
        );
        println!(
            "  heave estimate ({}): rms error {:.1} mm, lag {:.1} ms{}",
            e.estimator,
            1e3 * e.rms_error_m,
            1e3 * e.lag_s,
            match e.predicted_rms_error_m {
                Some(p) => format!(
                    "; predicted {:.0} ms ahead: rms error {:.1} mm",
                    1e3 * e.predict_s,
                    1e3 * p
                ),
                None => String::new(),
            }
        );
    } else if !r.truth_known {
        println!(
            "  against the measured heave: zeta {}, Δmax {}",
            pct(s.zeta_measured),
            m(s.delta_max_measured_m)
        );
    }
}

/// Where the load hangs, and the naive twin's scores beside the run's.
fn print_vessel(v: &ahc_report::record::Vessel) {
    let [x, y, z] = v.sheave_m;
    println!(
        "  vessel: waves at {:.0}° to the bow, sheave at x {x} m, y {y} m, z {z} m; lever arm: {}",
        v.wave_heading_deg,
        match v.lever_arm.as_str() {
            "receiver" => "the unit's heave, roll and pitch taken to the sheave by the receiver",
            "unit" => "the unit reports at the sheave",
            _ => "none, the MRU's heave used at the sheave",
        }
    );
    if let (Some(zeta), Some(d)) = (v.naive_zeta, v.naive_delta_max_m) {
        println!(
            "  the MRU's heave used at the sheave instead: zeta {:.2} %, Δmax {d:.4} m (same sea, same window)",
            100.0 * zeta
        );
    }
}

/// The whole run against the winch's limits, start-up included: a runaway or a slack rope
/// before the scored window shows here whatever ζ says.
pub fn print_winch(w: &ahc_report::record::Winch, valve_peak_a: f64) {
    let trips: Vec<String> = w
        .safe_episodes
        .iter()
        .filter(|(_, n)| **n > 0)
        .map(|(k, n)| format!("{k} {n}"))
        .collect();
    println!(
        "  winch, whole run: peak {:.1} rad/s ({:.2} n_max, {} ticks over), tension {:.0}-{:.0} N ({} ticks slack); safe-state episodes: {}",
        w.speed_peak_rad_s,
        w.speed_peak_rad_s / w.n_max_rad_s,
        w.ticks_over_n_max,
        w.tension_min_n,
        w.tension_max_n,
        w.slack_ticks,
        if trips.is_empty() {
            "none".into()
        } else {
            trips.join(", ")
        }
    );
    if w.winch_cuts > 0 || w.window_alarms > 0 {
        println!(
            "  winch envelope: {} ticks cut by its bounds; compensation window: {} alarm(s), {} ticks at its edge",
            w.winch_cuts, w.window_alarms, w.window_ticks
        );
    }
    let (step, median) = (w.set_point_step_max_rad_s, w.set_point_step_median_rad_s);
    println!(
        "  actuator: valve peak {:.3} mA; winch-speed set-point step largest {step:.3} rad/s, median {median:.2e} rad/s ({})",
        1e3 * valve_peak_a,
        if median > 0.0 {
            format!("{:.0}× the median", step / median)
        } else {
            "no median".into()
        }
    );
}

pub fn print_summary(r: &RunRecord, line: Option<&LineReport>, out: &Path) {
    print_scores(r);
    let Some(s) = &r.scores else { return };
    println!(
        "{} with {}: {:.0} s simulated in {:.2} s ({:.0}x real time)",
        r.scenario, r.controller, r.duration_s, s.wall_time_s, s.realtime_factor
    );
    if let Some(l) = line {
        println!("  telegrams: {l}");
    }
    if let (Some(r), Some(p), Some(o), Some(st)) =
        (s.rise_time_s, s.peak_time_s, s.overshoot, s.settling_time_s)
    {
        println!(
            "  step: rise {r:.3} s, peak {p:.3} s, overshoot {:.2} %, settling (5 %) {st:.3} s",
            100.0 * o
        );
    }
    println!(
        "  energy: {:.1} kJ drawn (motor), {:.1} kJ recovered (pump), {:.0} % recovered",
        s.energy_motor_j / 1e3,
        s.energy_recovered_j / 1e3,
        100.0 * s.recovered_fraction
    );
    println!("  run folder: {}", out.display());
}

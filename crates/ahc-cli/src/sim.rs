//! `ahc sim`.

pub use ahc_case::Case;
use ahc_config::ConfigDir;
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
    let telegrams = line.map(|l| l.to_string());
    for l in ahc_report::headline::sim(&summary, telegrams.as_deref(), &out) {
        println!("{l}");
    }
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

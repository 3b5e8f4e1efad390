//! `ahc envelope`: a compensator's operability envelope over sea states (`ahc_sim::envelope`),
//! written as `envelope.json` and an SVG heat map of ζ and Δmax with the winch's limits marked.

use crate::sim::{IntegratorArg, TICK_S, config_dir};
use ahc_config::{load_controller, load_plant, load_scenario};
use ahc_report::envelope::Envelope;
use ahc_sim::envelope::{Grid, Limits, cells, run_grid};
use ahc_sim::{Drive, Run};
use anyhow::{Context, Result, bail};
use serde::Deserialize;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct EnvelopeArgs {
    /// Run folder (default: runs/envelope).
    #[arg(long, short)]
    pub out: Option<PathBuf>,
    /// A grid file (TOML: `heights_m`, `periods_s`, `seeds`, `duration_s`, `controller`,
    /// `scenario`, each optional); the flags below override it.
    #[arg(long)]
    pub grid: Option<PathBuf>,
    /// Significant wave heights H_s, m, comma-separated [default: 0.25,0.5,0.75,1,1.5].
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    pub heights: Option<Vec<f64>>,
    /// Peak periods T_p, s, comma-separated [default: 5,6,7,8,10,12].
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    pub periods: Option<Vec<f64>>,
    /// Seeds per sea state (seeds 1..=N) [default: 3].
    #[arg(long)]
    pub seeds: Option<u64>,
    /// Length of each run, s [default: 600].
    #[arg(long)]
    pub duration: Option<f64>,
    /// The waves' headings against the bow, deg, comma-separated (180 head seas, 90 beam seas),
    /// for a vessel scenario (`--scenario vessel-head`) [default: the scenario's own].
    #[arg(long, value_delimiter = ',')]
    pub headings: Option<Vec<f64>>,
    /// The controller (a name in config/controllers or a .toml path) [default: adrc].
    #[arg(long, short)]
    pub controller: Option<String>,
    /// The scenario whose measuring unit (`[mru_model]`), fade-in and evaluation start the runs
    /// use; its own heave is replaced by each sea of the grid [default: sea-mru].
    #[arg(long)]
    pub scenario: Option<String>,
    /// How the plant is integrated.
    #[arg(long, value_enum, default_value = "exact")]
    pub integrator: IntegratorArg,
    /// Threads (default: one per core). The results do not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Configuration folder (default: ./config, else the one this binary was built with).
    #[arg(long)]
    pub config_dir: Option<PathBuf>,
}

/// A grid file.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct GridFile {
    heights_m: Option<Vec<f64>>,
    periods_s: Option<Vec<f64>>,
    seeds: Option<u64>,
    duration_s: Option<f64>,
    headings_deg: Option<Vec<f64>>,
    controller: Option<String>,
    scenario: Option<String>,
}

/// What the command runs, flags over the grid file over the defaults, checked.
struct Plan {
    grid: Grid,
    controller: String,
    scenario: String,
}

fn plan(args: &EnvelopeArgs) -> Result<Plan> {
    let file: GridFile = match &args.grid {
        Some(p) => toml::from_str(
            &std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?,
        )
        .with_context(|| format!("{}", p.display()))?,
        None => GridFile::default(),
    };
    let d = Grid::paper_default();
    let seeds = args.seeds.or(file.seeds).unwrap_or(d.seeds.len() as u64);
    // (Before the seeds are listed: a mistyped count must not allocate them.)
    if seeds == 0 || seeds > 1000 {
        bail!("seeds: 1 to 1000 (got {seeds})");
    }
    let grid = Grid {
        heights_m: args
            .heights
            .clone()
            .or(file.heights_m)
            .unwrap_or(d.heights_m),
        periods_s: args
            .periods
            .clone()
            .or(file.periods_s)
            .unwrap_or(d.periods_s),
        seeds: (1..=seeds).collect(),
        duration_s: args.duration.or(file.duration_s).unwrap_or(d.duration_s),
        headings_deg: args
            .headings
            .clone()
            .or(file.headings_deg)
            .unwrap_or_default(),
    };
    grid.check()?;
    Ok(Plan {
        grid,
        controller: args
            .controller
            .clone()
            .or(file.controller)
            .unwrap_or_else(|| "adrc".into()),
        scenario: args
            .scenario
            .clone()
            .or(file.scenario)
            .unwrap_or_else(|| "sea-mru".into()),
    })
}

/// The run every sea of the grid is put into.
fn template(args: &EnvelopeArgs, plan: &Plan) -> Result<Run> {
    let cfg = config_dir(args.config_dir.as_deref());
    let plant = load_plant(&cfg.plant_file())?;
    let sc = load_scenario(&cfg.resolve("scenarios", &plan.scenario)?, TICK_S)?;
    if plan.grid.duration_s <= sc.eval_start_s {
        bail!(
            "duration {} s: must be longer than the scenario's evaluation start ({} s)",
            plan.grid.duration_s,
            sc.eval_start_s
        );
    }
    if !plan.grid.headings_deg.is_empty() && ahc_heave::VesselSpec::of(&sc.heave.spec).is_none() {
        bail!(
            "headings: the scenario '{}' has no [vessel] (try --scenario vessel-head)",
            plan.scenario
        );
    }
    let c = load_controller(
        &cfg.resolve("controllers", &plan.controller)?,
        ahc_control::StabilityPolicy::Refuse,
    )?;
    Ok(Run {
        plant,
        drive: Drive::Closed(c.controller),
        heave: sc.heave.clone(),
        eval_start_s: sc.eval_start_s,
        step_at_s: None,
        integrator: args.integrator.integrator(),
        sensing: sc.measurement.into(),
        stale_ticks: ahc_task::DEFAULT_STALE_TICKS,
        ride_through_ticks: ahc_task::DEFAULT_RIDE_THROUGH_TICKS,
        faults: Vec::new(),
        operations: Vec::new(),
    })
}

pub fn main(args: EnvelopeArgs) -> Result<()> {
    let plan = plan(&args)?;
    let run = template(&args, &plan)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs/envelope"));
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let threads = args
        .threads
        .unwrap_or_else(rayon::current_num_threads)
        .max(1);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    let bar = progress_bar(plan.grid.runs() as u64);
    let t0 = std::time::Instant::now();
    let runs = pool.install(|| run_grid(&run, &plan.grid, || bar.inc(1)));
    let wall_s = t0.elapsed().as_secs_f64();
    bar.finish_and_clear();
    let envelope = Envelope {
        controller: &plan.controller,
        scenario: &plan.scenario,
        integrator: run.integrator.name(),
        grid: &plan.grid,
        eval_start_s: run.eval_start_s,
        limits: Limits::of(&run.plant),
        runs: &runs,
        cells: &cells(&plan.grid, &runs),
        wall_s,
        threads,
    };
    envelope.write_json(&out)?;
    for (heading, cells) in envelope.by_heading() {
        let name = match heading {
            None => "envelope.svg".to_string(),
            Some(b) => format!("envelope-{b}deg.svg"),
        };
        std::fs::write(out.join(name), envelope.heat_map(heading, cells))?;
        print!("{}", envelope.table(heading, cells));
    }
    let n = runs.len();
    println!(
        "ahc envelope: {n} runs of {} s in {wall_s:.1} s on {threads} thread(s), {:.2} runs/s ({} integrator); {}",
        plan.grid.duration_s,
        n as f64 / wall_s,
        run.integrator.name(),
        out.display()
    );
    Ok(())
}

/// A bar on a terminal only (redirected, nothing).
fn progress_bar(n: u64) -> indicatif::ProgressBar {
    use std::io::IsTerminal;
    if !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(n);
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "ahc envelope {bar:40} {pos}/{len} runs, {elapsed} (about {eta} to go)",
    ) {
        bar.set_style(style);
    }
    bar
}

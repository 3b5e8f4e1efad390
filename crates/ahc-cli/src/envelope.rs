//! `ahc envelope`: a compensator's operability envelope over sea states (`ahc_sim::envelope`),
//! written as `envelope.json` and an SVG heat map of ζ and Δmax with the winch's limits marked.

use crate::sim::{IntegratorArg, TICK_S, config_dir};
use ahc_config::{load_controller, load_plant, load_scenario};
use ahc_report::heatmap::{EnvelopeOf, SeaState};
use ahc_sim::envelope::{Cell, Grid, GridRun, Limits, cells, run_grid};
use ahc_sim::{Drive, Run};
use anyhow::{Context, Result, bail};
use serde::Deserialize;
use serde_json::json;
use std::path::{Path, PathBuf};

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
    if let Some(b) = grid
        .headings_deg
        .iter()
        .find(|b| !(b.is_finite() && (0.0..=360.0).contains(*b)))
    {
        bail!("headings: each in [0, 360] deg (got {b})");
    }
    let positive = |what: &str, v: &[f64]| -> Result<()> {
        if v.is_empty() || v.iter().any(|x| !(x.is_finite() && *x > 0.0)) {
            bail!("{what}: need at least one, each a finite number > 0 (got {v:?})");
        }
        Ok(())
    };
    positive("heights", &grid.heights_m)?;
    positive("periods", &grid.periods_s)?;
    positive("duration", &[grid.duration_s])?;
    if seeds == 0 || seeds > 1000 {
        bail!("seeds: 1 to 1000 (got {seeds})");
    }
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
    let limits = Limits::of(&run.plant);
    let cells = cells(&plan.grid, &runs);
    write_json(&out, &plan, &run, limits, &runs, &cells, wall_s, threads)?;
    // One heat map and one table per heading (cells come heading by heading).
    let per_heading = cells.len() / plan.grid.headings().len();
    for (heading, cells) in plan.grid.headings().iter().zip(cells.chunks(per_heading)) {
        let name = match heading {
            None => "envelope.svg".to_string(),
            Some(b) => format!("envelope-{b}deg.svg"),
        };
        std::fs::write(out.join(name), heat_map(&plan, *heading, cells))?;
        print_table(&plan, *heading, cells);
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

#[allow(clippy::too_many_arguments)]
fn write_json(
    out: &Path,
    plan: &Plan,
    run: &Run,
    limits: Limits,
    runs: &[GridRun],
    cells: &[Cell],
    wall_s: f64,
    threads: usize,
) -> Result<()> {
    let runs: Vec<_> = runs
        .iter()
        .map(|r| {
            json!({
                "heading_deg": r.heading_deg, "hs_m": r.hs_m, "tp_s": r.tp_s, "seed": r.seed,
                "zeta": r.summary.as_ref().ok().map(|s| s.compensation.zeta),
                "delta_max_m": r.summary.as_ref().ok().map(|s| s.compensation.delta_max_m),
                "zeta_measured": r.summary.as_ref().ok().and_then(|s| s.compensation_measured.map(|c| c.zeta)),
                "valve_saturated_fraction": r.summary.as_ref().ok().map(|s| s.valve_saturated_fraction),
                "peak_rope_speed_m_s": r.peak_rope_speed_m_s,
                "peak_piston_m": r.peak_piston_m,
                "reached": { "rope_speed": r.reached.rope_speed, "piston_stroke": r.reached.piston_stroke, "valve": r.reached.valve },
                "diverged": r.summary.as_ref().err(),
            })
        })
        .collect();
    let cells: Vec<_> = cells
        .iter()
        .map(|c| {
            json!({
                "heading_deg": c.heading_deg, "hs_m": c.hs_m, "tp_s": c.tp_s, "zeta_mean": c.zeta_mean, "zeta_min": c.zeta_min,
                "delta_max_m": c.delta_max_m,
                "seeds_reaching": { "rope_speed": c.reached[0], "piston_stroke": c.reached[1], "valve": c.reached[2] },
                "seeds_diverged": c.diverged,
            })
        })
        .collect();
    let doc = json!({
        "controller": plan.controller,
        "scenario": plan.scenario,
        "integrator": run.integrator.name(),
        "grid": { "heights_m": plan.grid.heights_m, "periods_s": plan.grid.periods_s, "seeds": plan.grid.seeds, "duration_s": plan.grid.duration_s, "headings_deg": plan.grid.headings_deg },
        "eval_start_s": run.eval_start_s,
        "limits": { "rope_speed_m_s": limits.rope_speed_m_s, "piston_stroke_m": limits.piston_m, "valve_a": limits.valve_a },
        "cells": cells,
        "runs": runs,
        "wall_s": wall_s,
        "threads": threads,
    });
    ahc_report::write_atomic(
        &out.join("envelope.json"),
        serde_json::to_string_pretty(&doc)?.as_bytes(),
    )?;
    Ok(())
}

/// The heat map of one heading's cells (`ahc_report::heatmap::envelope`).
fn heat_map(plan: &Plan, heading: Option<f64>, cells: &[Cell]) -> String {
    let g = &plan.grid;
    let seas: Vec<SeaState> = cells
        .iter()
        .map(|c| SeaState {
            zeta_mean: c.zeta_mean,
            delta_max_m: c.delta_max_m,
            flags: c.flags(),
        })
        .collect();
    let of = EnvelopeOf {
        heights_m: &g.heights_m,
        periods_s: &g.periods_s,
        seeds: g.seeds.len(),
        duration_s: g.duration_s,
        controller: &plan.controller,
        scenario: &heading_label(plan, heading),
    };
    ahc_report::heatmap::envelope(&of, &seas)
}

/// The scenario, with the heading the cells are for.
fn heading_label(plan: &Plan, heading: Option<f64>) -> String {
    match heading {
        None => plan.scenario.clone(),
        Some(b) => format!("{}, waves from {b}°", plan.scenario),
    }
}

fn print_table(plan: &Plan, heading: Option<f64>, cells: &[Cell]) {
    println!(
        "{}: ζ (mean over seeds) and Δmax (largest), by Hs (rows) and Tp (columns); S/X/V: limits reached",
        heading_label(plan, heading)
    );
    print!("{:>8}", "Hs \\ Tp");
    for t in &plan.grid.periods_s {
        print!(" {:>16}", format!("{t} s"));
    }
    println!();
    for (i, h) in plan.grid.heights_m.iter().enumerate() {
        print!("{:>8}", format!("{h} m"));
        for j in 0..plan.grid.periods_s.len() {
            let c = &cells[i * plan.grid.periods_s.len() + j];
            let v = match (c.zeta_mean, c.delta_max_m) {
                (Some(z), Some(d)) => format!("{:.1}% {:.0}mm {}", 100.0 * z, 1e3 * d, c.flags()),
                _ => format!("diverged {}", c.flags()),
            };
            print!(" {v:>16}");
        }
        println!();
    }
}

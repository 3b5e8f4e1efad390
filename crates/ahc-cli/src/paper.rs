//! `ahc sim --paper`: every case of the paper with the ADRC and both PIDs, beside the paper's
//! figures (`ahc_case::paper`).

use crate::sim::{Case, SimArgs};
use ahc_case::paper::{CASES, CONTROLLERS, NOTES, header, row};
use ahc_config::ConfigDir;
use anyhow::{Context as _, Result};
use std::path::Path;

/// `ahc sim --paper [-o DIR]` (default `runs/paper`).
pub fn main(args: SimArgs) -> Result<()> {
    let cfg = crate::sim::config_dir(args.config_dir.as_deref());
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| std::path::PathBuf::from("runs/paper"));
    run(&cfg, &args, &out)
}

fn run(cfg: &ConfigDir, args: &SimArgs, out: &Path) -> Result<()> {
    // Load and validate everything before running anything.
    let mut cases = Vec::new();
    for sc in CASES {
        for c in CONTROLLERS {
            cases.push((sc, c, Case::load(cfg, &args.case_options(), sc, c)?));
        }
    }
    println!("{}", header());
    let (mut total_sim, mut total_wall) = (0.0, 0.0);
    for (sc, c, case) in &cases {
        let (r, _) = case.run(&out.join(format!("{sc}-{c}")), args.integrator(None))?;
        let s = r
            .scores
            .as_ref()
            .context("a simulation's record has its scores")?;
        total_sim += r.duration_s;
        total_wall += s.wall_time_s;
        println!("{}", row(sc, c, s));
    }
    println!();
    println!("{NOTES}");
    println!(
        "{total_sim:.0} s simulated in {total_wall:.1} s of wall time; run folders in {}",
        out.display()
    );
    Ok(())
}

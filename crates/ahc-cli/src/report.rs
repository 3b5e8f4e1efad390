//! `ahc report RUN_DIR`: the run folder's `report.html` (`ahc_report::page`), one self-contained
//! page; `ahc sim` and `ahc run` write it at the end of every run too.

use anyhow::Result;
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct ReportArgs {
    /// The run folder (`ahc sim`'s or `ahc run`'s `--out`).
    #[arg(default_value = "runs/latest")]
    pub dir: PathBuf,
}

pub fn main(args: ReportArgs) -> Result<()> {
    let path = ahc_report::page::write_report(&args.dir)?;
    println!("report: {}", path.display());
    Ok(())
}

/// Writes the report of a run just finished and says where it is; a report that cannot be
/// written is said, and the run stays a success (its record is complete without it).
pub fn write_and_say(dir: &Path) {
    match ahc_report::page::write_report(dir) {
        Ok(p) => println!("  report: {}", p.display()),
        Err(e) => println!("  report: not written ({e})"),
    }
}

//! `ahc fmu`: the three FMUs (ahc-controller, ahc-winch, ahc-heave), written from the shared
//! library built beside this binary and the configuration folder.

use anyhow::{Context, Result};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct FmuArgs {
    /// Where to write ahc-controller.fmu, ahc-winch.fmu and ahc-heave.fmu.
    #[arg(long, default_value = "target/fmu")]
    pub out: PathBuf,
    /// The FMUs' shared library (default: libahc_fmu.so beside this binary, where `cargo build
    /// --release --workspace` leaves it).
    #[arg(long)]
    pub library: Option<PathBuf>,
    /// The configuration folder shipped as the FMUs' resources (default: as `ahc sim` finds it).
    #[arg(long)]
    pub config_dir: Option<PathBuf>,
}

pub fn main(args: FmuArgs) -> Result<()> {
    let library = match args.library {
        Some(l) => l,
        None => std::env::current_exe()?.with_file_name(ahc_fmu::pack::LIBRARY),
    };
    anyhow::ensure!(
        library.exists(),
        "{}: not there (build it: cargo build --release -p ahc-fmu)",
        library.display()
    );
    let config = crate::sim::config_dir(args.config_dir.as_deref()).root;
    for kind in ahc_fmu::Kind::ALL {
        let file = ahc_fmu::pack::write_fmu(kind, &library, &config, &args.out)
            .with_context(|| format!("writing {}", kind.model_name()))?;
        let size = std::fs::metadata(&file).map_or(0, |m| m.len());
        println!("{} ({:.1} MB)", file.display(), size as f64 / 1e6);
    }
    Ok(())
}

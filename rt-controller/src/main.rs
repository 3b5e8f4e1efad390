//! rt-controller: the three-loop controller at 1 kHz (see [`rt_controller::process`]), with the
//! run file's bank of controllers.

use clap::Parser;
use rt_controller::process::{Bank, run};

#[derive(Parser)]
#[command(name = "rt-controller", about = "AHC: the real-time controller")]
struct Args {
    #[command(flatten)]
    p: ahc_node::ProcessArgs,
}

fn main() -> anyhow::Result<()> {
    run(&Args::parse().p, Bank::of_run)?;
    Ok(())
}

//! `ahc`: the command-line entry point. Thin: parses arguments and hands over to the libraries.

mod ctl;
mod paper;
mod run;
mod sim;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "ahc",
    version,
    about = "Active heave compensation winch: simulation and tools (Li et al. 2024)"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run a scenario offline, in one process, faster than real time; write a run folder.
    Sim(sim::SimArgs),
    /// Run the four real-time processes (mru-feeder, rt-controller, plant-process, monitor) over
    /// iceoryx2 at 1 kHz as one process group.
    Run(run::RunArgs),
    /// Inspect and change the controllers of a running group: list, status, switch, set.
    Ctl(ctl::CtlArgs),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result = match cli.cmd {
        Cmd::Sim(args) => sim::main(args),
        Cmd::Run(args) => run::main(args),
        Cmd::Ctl(args) => ctl::main(args),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("ahc: error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

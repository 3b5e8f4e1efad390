//! `ahc`: the command-line entry point. Thin: parses arguments and hands over to the libraries.

mod bench;
mod ctl;
mod doctor;
mod envelope;
mod fmu;
mod mru_sim;
mod paper;
mod report;
mod run;
mod sim;
mod top;
mod watch;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "ahc",
    version,
    about = "Active heave compensation winch: simulation and tools (Li et al. 2024)"
)]
struct Cli {
    /// Print a built-in default configuration file and exit: `run` (config/default.toml) or
    /// `plant` (config/plant.toml), without their comments.
    #[arg(long, value_name = "FILE", num_args = 0..=1, default_missing_value = "run")]
    print_default_config: Option<String>,
    #[command(subcommand)]
    cmd: Option<Cmd>,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run a scenario offline, in one process, faster than real time; write a run folder.
    Sim(sim::SimArgs),
    /// A compensator's operability envelope: ζ and Δmax over a grid of JONSWAP seas (Hs × Tp,
    /// several seeds), on all cores; writes envelope.json and an SVG heat map.
    Envelope(envelope::EnvelopeArgs),
    /// Run the four real-time processes (mru-feeder, rt-controller, plant-process, monitor) over
    /// iceoryx2 at 1 kHz as one process group.
    Run(run::RunArgs),
    /// Inspect and change the controllers of a running group: list, status, switch, set.
    Ctl(ctl::CtlArgs),
    /// A live terminal view of a running group: traces, scores, timing, safety, the bank (with
    /// a confirmed switch); `q` quits.
    Top(top::TopArgs),
    /// The windows and events of a group through its remote bridge (zenoh), each with how late
    /// it arrived; the delays' percentiles at the end.
    Watch(watch::WatchArgs),
    /// Checks this machine for the 1 kHz group (SCHED_FIFO, memlock, /dev/shm, RT throttling,
    /// stale iceoryx2 resources) and says what to fix.
    Doctor(doctor::DoctorArgs),
    /// Writes a run folder's report.html: its figures, charts and timing on one self-contained page.
    Report(report::ReportArgs),
    /// Removes what killed groups left behind in iceoryx2's folders.
    Clean(doctor::CleanArgs),
    /// A stand-in motion reference unit: a scenario or a recording as TSS1 or NMEA over UDP.
    MruSim(mru_sim::MruSimArgs),
    /// Latency and jitter of the 1 kHz loop against this machine's own floor, in one run.
    Bench(bench::BenchArgs),
    /// Writes the FMI 2.0 co-simulation FMUs of the controller, the winch and the heave source
    /// (docs/fmu.md).
    Fmu(fmu::FmuArgs),
    /// (internal) The echoing end of `ahc bench`'s transport part.
    #[command(hide = true)]
    BenchPong(bench::PongArgs),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    if let Some(which) = cli.print_default_config {
        let file = match which.as_str() {
            "run" => ahc_config::DefaultFile::Run,
            "plant" => ahc_config::DefaultFile::Plant,
            other => {
                eprintln!("ahc: --print-default-config {other}: must be run or plant");
                return std::process::ExitCode::FAILURE;
            }
        };
        print!("{}", ahc_config::default_toml(file));
        return std::process::ExitCode::SUCCESS;
    }
    let Some(cmd) = cli.cmd else {
        eprintln!("ahc: give a command (ahc --help lists them)");
        return std::process::ExitCode::FAILURE;
    };
    // The launcher's lines go to stdout with its children's, which it forwards there.
    match cmd {
        Cmd::Run(_) => ahc_log::init_stdout("ahc run"),
        _ => ahc_log::init("ahc"),
    }
    let result = match cmd {
        Cmd::Sim(args) if args.paper => paper::main(args),
        Cmd::Sim(args) => sim::main(args),
        Cmd::Envelope(args) => envelope::main(args),
        Cmd::Run(args) => run::main(args),
        Cmd::Ctl(args) => ctl::main(args),
        Cmd::Top(args) => top::main(args),
        Cmd::Watch(args) => watch::main(args),
        Cmd::MruSim(args) => mru_sim::main(args),
        Cmd::Doctor(args) => doctor::doctor(args),
        Cmd::Clean(args) => doctor::clean(args),
        Cmd::Report(args) => report::main(args),
        Cmd::Bench(args) => bench::main(args),
        Cmd::Fmu(args) => fmu::main(args),
        Cmd::BenchPong(args) => ahc_bench::pong(&args.kind, &args.prefix).map_err(Into::into),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("ahc: error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

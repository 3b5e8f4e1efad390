//! `ahc run`: the arguments resolved into an [`ahc_launch::Launch`], what is checked before
//! anything is created, the group launched and supervised by `ahc-launch`, and the run's end
//! printed (each process's end, the record salvaged if the monitor died, the headline, the report
//! page).

mod record;

use ahc_config::{Mode, load_run};
use ahc_launch::{Group, Launch, Outcome, ProcessName};
use anyhow::{Context, Result, bail};
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct RunArgs {
    /// Run configuration (default: config/default.toml).
    pub config: Option<PathBuf>,
    /// Default: the configuration's.
    #[arg(long, value_enum)]
    pub mode: Option<Mode>,
    /// Run folder (default: the configuration's `out`).
    #[arg(long, short)]
    pub out: Option<PathBuf>,
    /// iceoryx2 service prefix (default: the configuration's, else ahc-<pid>).
    #[arg(long)]
    pub prefix: Option<String>,
}

pub fn main(args: RunArgs) -> Result<()> {
    let l = resolve(&args)?;
    // Before anything is created: the prefix is free, the run folder writable, the machine fit.
    let _claim = ahc_launch::claim_prefix(&l.prefix)?;
    check(&l)?;
    let stop = ahc_rt::StopFlag::install()?;
    say(&l);
    let mut group = Group::start(&l)?;
    group.wait_connected(l.run.connect_timeout_s + 5.0, &stop)?;
    let t0 = group.start_clock();
    group.forward_stdin(&l.run);
    ahc_log::info!("all four connected; running (Ctrl-C stops)");
    let bridge = l.run.remote.as_ref().and_then(|_| group.start_bridge());
    let outcome = group.supervise(&l, t0, &stop, bridge)?;
    finish(&l, &group, outcome)
}

/// A child's line, as the terminal shows it.
fn echo(name: ProcessName, line: &str) {
    println!("[{name}] {line}");
}

/// What `ahc run` runs: the run file loaded and the command line applied.
fn resolve(args: &RunArgs) -> Result<Launch> {
    let cfg_path = args
        .config
        .clone()
        .unwrap_or_else(|| crate::sim::config_dir(None).root.join("default.toml"));
    let run = load_run(&cfg_path, crate::sim::TICK_S)?;
    let mode = args.mode.unwrap_or(run.mode);
    run.check_for_group(mode)?;
    let prefix = args.prefix.clone().unwrap_or_else(|| {
        if run.prefix.is_empty() {
            format!("ahc-{}", std::process::id())
        } else {
            run.prefix.clone()
        }
    });
    let out = args.out.clone().unwrap_or_else(|| run.out.clone());
    let cfg_abs =
        std::fs::canonicalize(&cfg_path).with_context(|| cfg_path.display().to_string())?;
    let bin_dir = std::env::current_exe()?
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default();
    Ok(Launch {
        run,
        mode,
        prefix,
        out,
        cfg_abs,
        bin_dir,
        replace: Vec::new(),
        echo,
    })
}

/// The run folder writable, shared memory free, iceoryx2's folder ours, the binaries built,
/// what killed groups left behind removed.
fn check(l: &Launch) -> Result<()> {
    ahc_launch::probe_out(&l.out)?;
    ahc_launch::check_shm()?;
    ahc_ipc::check_root_access().map_err(anyhow::Error::msg)?;
    ahc_launch::check_binaries(&l.bin_dir, l.run.remote.is_some())?;
    // A previous group killed mid-run leaves its nodes (and, if killed while creating a
    // service, an unfinished service description) behind: remove them before creating ours.
    let left = ahc_ipc::scan_leftovers(true);
    if !left.is_empty() {
        ahc_log::info!("{}", crate::doctor::describe_leftovers(&left, true));
    }
    let _ = std::fs::remove_file(l.out.join("summary.json"));
    Ok(())
}

fn say(l: &Launch) {
    ahc_log::info!(
        "{} with {} for {:.0} s, {} mode, prefix {}",
        l.run.scenario.name,
        l.run.controller.name,
        l.run.scenario.duration_s,
        l.mode,
        l.prefix
    );
}

/// The run's end: each process's status, the record salvaged if the monitor died, the headline
/// and the report page, and the launcher's own result.
fn finish(l: &Launch, g: &Group, o: Outcome) -> Result<()> {
    for (name, end, restarts) in g.ends() {
        let r = if restarts > 0 {
            format!(" (restarted {restarts} time(s))")
        } else {
            String::new()
        };
        ahc_log::info!("{name} {end}{r}");
    }
    if o.restarts > 0 {
        ahc_log::info!("{} restart(s) during the run", o.restarts);
    }
    let out = &l.out;
    if g.monitor_status().is_some_and(|s| !s.success()) && !record::written(out) {
        // The monitor died before it wrote its record: keep what it had flushed (at most a
        // second old), marked incomplete. (A monitor stopped by a signal writes its record
        // first, then exits with an error status so that the launcher stops the group.)
        let why = o.failure.as_deref().unwrap_or("the monitor failed");
        let of = ahc_report::record::RunOf {
            scenario: &l.run.scenario.name,
            controller: &l.run.controller.name,
            duration_s: 0.0,
            eval_start_s: l.run.scenario.eval_start_s,
        };
        match record::salvage_record(out, &of, why) {
            Ok(msg) => ahc_log::info!("{msg}"),
            Err(e) => ahc_log::warn!("the record could not be salvaged: {e:#}"),
        }
    }
    let summary_path = out.join("summary.json");
    if summary_path.exists() {
        record::print_headline(out);
        crate::report::write_and_say(out);
    } else {
        ahc_log::warn!(
            "no summary was written ({} missing)",
            summary_path.display()
        );
    }
    match o.failure {
        Some(f) => bail!("{f}"),
        None if o.signalled => bail!("interrupted"),
        None if g.all_succeeded() => Ok(()),
        None => bail!("a process of the group failed (see above)"),
    }
}

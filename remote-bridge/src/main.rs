//! remote-bridge: the group on zenoh (`ahc-remote`), for `ahc top --remote`, `ahc ctl --remote`,
//! `ahc watch` and any zenoh reader on another host. `ahc run` starts it after the four processes
//! are connected when the run file says `[remote] enabled = true`, and stops it with them; it is
//! not one of the four: its loss is logged and the winch goes on compensating.
//!
//! Not real-time: normal priority, off the controller's core (its zenoh threads inherit that),
//! a pump every [`PERIOD`].

use ahc_config::RemoteRun;
use ahc_ipc::Group;
use ahc_node::{Context, ProcessArgs};
use ahc_remote::Bridge;
use anyhow::{Result, bail};
use clap::Parser;
use std::time::Duration;

#[derive(Parser)]
#[command(name = "remote-bridge", about = "AHC: the group on zenoh")]
struct Args {
    #[command(flatten)]
    p: ProcessArgs,
}

/// How often the bridge forwards what the monitor published and answers queries: a window
/// reaches zenoh at most this late.
const PERIOD: Duration = Duration::from_millis(5);

fn main() -> Result<()> {
    let args = Args::parse();
    let ctx: Context<RemoteRun> = Context::new("remote-bridge", &args.p)?;
    let Some(cfg) = ctx.run.remote.clone() else {
        bail!("the run file has no [remote] table with enabled = true");
    };
    let rt_core = ctx.run.controller_core;
    if let Err(e) = ahc_rt::demote_current_thread(rt_core) {
        ahc_log::warn!("could not move off the controller's core: {e}");
    }
    let bridge = Bridge::open(Group::join(&ctx.prefix, "remote-bridge")?, &cfg)?;
    ahc_log::info!(
        "ahc/{}/{{live,window,event,ctl}} on {}; control {}",
        ctx.prefix,
        cfg.listen.join(", "),
        if cfg.control {
            "on (mutual TLS)"
        } else {
            "off (list and status only)"
        }
    );
    let mut sent = [0u64; 3];
    while !ctx.stop.is_set() {
        let n = bridge.pump()?;
        sent[0] += n.live;
        sent[1] += n.windows;
        sent[2] += n.events;
        for (q, accepted) in &n.queries {
            let value = if q.op == "set" {
                format!(" {}", q.value)
            } else {
                String::new()
            };
            let verdict = if *accepted { "accepted" } else { "refused" };
            ahc_log::info!("remote {} {}{value}: {verdict}", q.op, q.arg);
        }
        std::thread::sleep(PERIOD);
    }
    ahc_log::info!(
        "stopped; sent {} live rows, {} windows, {} events",
        sent[0],
        sent[1],
        sent[2]
    );
    Ok(())
}

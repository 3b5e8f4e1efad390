//! rt-controller: the three-loop controller at 1 kHz. Realtime mode: pinned to the configured core,
//! SCHED_FIFO, memory locked, /dev/cpu_dma_latency held at 0, timer slack 1 ns, sleeping to absolute
//! deadlines (`t0 + k ms + phase`); each setting that fails is reported once and recorded in the
//! telemetry flags. Lockstep mode: runs tick k as soon as heave(k) and plant(k) are there.
//!
//! A second, ordinary thread serves `ahc ctl` (iceoryx2 request-response on `<prefix>/control`): it
//! parses, builds and validates every change, hands it to the real-time thread through a wait-free
//! queue, waits for the tick at which it took effect and replies.

mod control;

use ahc_config::Mode;
use ahc_ipc::{Group, connected, describe};
use ahc_msg::{HeaveSample, PlantSample, Telemetry, ValveCommand};
use ahc_node::{Context, ProcessArgs, TICK_NS};
use ahc_rt::Periodic;
use anyhow::Result;
use clap::Parser;
use control::{ControlService, serve_control};
use rt_controller::{ControllerNode, Ports, TickTiming, mailbox};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

#[derive(Parser)]
#[command(name = "rt-controller", about = "AHC: the real-time controller")]
struct Args {
    #[command(flatten)]
    p: ProcessArgs,
}

fn main() -> Result<()> {
    let args = Args::parse();
    let ctx = Context::new("rt-controller", &args.p)?;
    let start = ahc_task::equilibrium_operating_point(&ctx.run.plant);
    for (name, why) in &ctx.run.bank_refused {
        ahc_log::warn!("controller '{name}' left out of the bank: {why}");
    }

    let creating = ctx.watchdog("creating the iceoryx2 node and services");
    let group = Group::join(&ctx.prefix, "rt-controller")?;
    let (hs, ps, cs, ts) = (
        group.service::<HeaveSample>()?,
        group.service::<PlantSample>()?,
        group.service::<ValveCommand>()?,
        group.service::<Telemetry>()?,
    );
    let ports = Ports {
        heave: group.subscriber(&hs)?,
        plant: group.subscriber(&ps)?,
        cmd: group.publisher(&cs)?,
        tel: group.publisher(&ts)?,
    };

    let rt = ctx.apply_rt(&ctx.run.controller_rt);
    let rt_flags = rt.as_ref().map_or(0, |r| r.flags);
    let bank = ctx.run.task_bank();
    let (mb, end) = mailbox();
    let mut node = ControllerNode::new(
        bank.clone(),
        &start,
        ports,
        ctx.run.task_config(),
        rt_flags,
        ctx.run.task_schedule(),
    )
    .with_plausible({
        let p = ctx.run.plant.params();
        ahc_msg::Plausible::for_plant(p.x_gmax_m, p.omega_max_rad_s(), p.i_max_a)
    })
    .with_mailbox(mb);
    // Restarted into a running group: the winch is on its brake and not at the start's operating
    // point; start in the safe state, so that the first fresh inputs prime the controller there.
    if ctx.restarted {
        node.task.start_safe();
    }

    let ctl_stop = Arc::new(AtomicBool::new(false));
    let control = {
        let (prefix, stop, shared) = (ctx.prefix.clone(), ctl_stop.clone(), node.shared.clone());
        let names: Vec<(String, String)> = ctx
            .run
            .bank
            .iter()
            .map(|c| (c.name.clone(), c.description.clone()))
            .collect();
        let service = ControlService {
            names,
            refused: ctx.run.bank_refused.clone(),
            mirror: bank,
            admission: ahc_task::check::Admission::for_plant(&ctx.run.plant),
        };
        let rt_core = ctx.run.controller_rt.core;
        std::thread::Builder::new()
            .name("control".into())
            .spawn(move || {
                // Requests are served at SCHED_OTHER off the real-time core: a loop of them must
                // not delay the 1 kHz thread (it inherited FIFO 80 and the pinning).
                if let Err(e) = ahc_rt::demote_current_thread(rt_core) {
                    ahc_log::warn!("the control thread stays real-time: {e}");
                }
                if let Err(e) = serve_control(&prefix, service, end, &shared, &stop) {
                    ahc_log::error!("control service stopped: {e}");
                }
            })?
    };

    drop(creating);
    let t0 = ctx.handshake(
        || connected(&hs) && connected(&ps) && connected(&cs) && connected(&ts),
        || {
            format!(
                "{}; {}; {}; {}",
                describe(&hs),
                describe(&ps),
                describe(&cs),
                describe(&ts)
            )
        },
    )?;

    match ctx.mode {
        Mode::Realtime => {
            let mut clock = Periodic::new(t0, TICK_NS, u64::from(ctx.run.phases_us[1]) * 1000);
            // Safe-state transitions are printed by a reporter thread, not from this loop.
            let episode = Arc::new(ahc_node::Episode::default());
            let reporter_done = Arc::new(AtomicBool::new(false));
            let reporter = ahc_node::report_episodes(
                episode.clone(),
                reporter_done.clone(),
                |_| "an input is missing or stale: safe state (valve neutral, brake requested)",
                "inputs fresh again: controller resumed from the current measurements",
            );
            while !ctx.stop.is_set() {
                let w = clock.wait();
                if w.k >= ctx.ticks {
                    break;
                }
                node.tick_realtime(
                    w.k,
                    TickTiming {
                        wake_ns: w.now_ns,
                        lateness_ns: w.lateness_ns,
                        period_ns: w.period_ns,
                        overruns: w.overruns,
                    },
                );
                episode.set(node.safe_state(), w.k, 0);
            }
            reporter_done.store(true, Ordering::Relaxed);
            let _ = reporter.join();
        }
        Mode::Lockstep => {
            for k in 0..ctx.ticks {
                if let Err(e) = node.tick_lockstep(k, &ctx.stop) {
                    if !ctx.stop.is_set() {
                        ahc_log::error!(
                            "tick {k}: {e:?} waiting for inputs: safe state published, stopping"
                        );
                    }
                    break;
                }
            }
        }
    }
    drop(rt);
    ctx.linger();
    ctl_stop.store(true, Ordering::Relaxed);
    let _ = control.join();
    Ok(())
}

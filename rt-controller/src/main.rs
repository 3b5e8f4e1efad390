//! rt-controller: the three-loop controller at 1 kHz. Realtime mode: pinned to the configured core,
//! SCHED_FIFO, memory locked, /dev/cpu_dma_latency held at 0, timer slack 1 ns, sleeping to absolute
//! deadlines (`t0 + k ms + phase`); each setting that fails is reported once and recorded in the
//! telemetry flags. Lockstep mode: runs tick k as soon as heave(k) and plant(k) are there.

use ahc_config::Mode;
use ahc_ipc::{Group, connected, describe};
use ahc_msg::{HeaveSample, PlantSample, Telemetry, ValveCommand};
use ahc_node::{Context, ProcessArgs, TICK_NS};
use ahc_rt::Periodic;
use anyhow::Result;
use clap::Parser;
use rt_controller::{ControllerNode, TickTiming};

#[derive(Parser)]
#[command(name = "rt-controller", about = "AHC: the real-time controller")]
struct Args {
    #[command(flatten)]
    p: ProcessArgs,
}

fn main() -> Result<()> {
    let args = Args::parse();
    let ctx = Context::new("rt-controller", &args.p)?;
    let start = ahc_sim::equilibrium_operating_point(&ctx.run.plant);

    let group = Group::join(&ctx.prefix, "rt-controller")?;
    let (hs, ps, cs, ts) = (
        group.service::<HeaveSample>()?,
        group.service::<PlantSample>()?,
        group.service::<ValveCommand>()?,
        group.service::<Telemetry>()?,
    );
    let (heave, plant, cmd, tel) = (
        group.subscriber(&hs)?,
        group.subscriber(&ps)?,
        group.publisher(&cs)?,
        group.publisher(&ts)?,
    );

    let rt = ctx.apply_rt(&ctx.run.controller_rt);
    let rt_flags = rt.as_ref().map_or(0, |r| r.flags);
    let mut node = ControllerNode::new(
        ctx.run.controller.controller.clone(),
        &start,
        heave,
        plant,
        cmd,
        tel,
        ctx.run.stale_ticks,
        rt_flags,
    );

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
            let mut reported = false;
            let mut episodes = 0u64;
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
                if node.safe_state && !reported {
                    reported = true;
                    episodes += 1;
                    if episodes <= 5 {
                        ctx.say(format!("tick {}: an input is missing or stale: safe state (valve neutral, brake requested)", w.k));
                    }
                } else if !node.safe_state && reported {
                    reported = false;
                    if episodes <= 5 {
                        ctx.say(format!("tick {}: inputs fresh again: controller resumed from the current measurements", w.k));
                    }
                }
            }
        }
        Mode::Lockstep => {
            for k in 0..ctx.ticks {
                if let Err(e) = node.tick_lockstep(k, &ctx.stop) {
                    if !ctx.stop.is_set() {
                        ctx.say(format!(
                            "tick {k}: {e:?} waiting for inputs: safe state published, stopping"
                        ));
                    }
                    break;
                }
            }
        }
    }
    drop(rt);
    ctx.linger();
    Ok(())
}

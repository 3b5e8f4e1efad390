//! mru-feeder: publishes `heave(k)` at phase 0 of every tick (realtime), or as fast as the monitor
//! lets it (lockstep: at most `LOCKSTEP_WINDOW` ticks ahead of what the monitor has recorded).

use ahc_config::Mode;
use ahc_heave::HeaveGenerator;
use ahc_ipc::{Group, LOCKSTEP_WINDOW, connected, describe, latest, send};
use ahc_msg::{HeaveSample, Progress, Quality};
use ahc_node::{Context, ProcessArgs, TICK_NS};
use ahc_rt::{Periodic, now_ns};
use anyhow::Result;
use clap::Parser;

#[derive(Parser)]
#[command(name = "mru-feeder", about = "AHC: ship heave at 1 kHz")]
struct Args {
    #[command(flatten)]
    p: ProcessArgs,
}

fn main() -> Result<()> {
    let args = Args::parse();
    let ctx = Context::new("mru-feeder", &args.p)?;
    let mut heave = HeaveGenerator::new(&ctx.run.scenario.heave)?;

    let group = Group::join(&ctx.prefix, "mru-feeder")?;
    let svc = group.service::<HeaveSample>()?;
    let prog_svc = group.service::<Progress>()?;
    let publ = group.publisher(&svc)?;
    let progress = group.subscriber(&prog_svc)?;
    let rt = ctx.apply_rt(&ctx.run.peers_rt);
    let t0 = ctx.handshake(
        || connected(&svc) && connected(&prog_svc),
        || format!("{}; {}", describe(&svc), describe(&prog_svc)),
    )?;

    let sample = |k: u64, tick: ahc_heave::HeaveTick| HeaveSample {
        seq: k,
        t_ns: now_ns(),
        heave_m: tick.measured.pos_m,
        heave_rate_m_s: tick.measured.vel_m_s,
        heave_acc_m_s2: tick.measured.acc_m_s2,
        load_acc_mid_m_s2: tick.load_acc_mid_m_s2,
        quality: Quality::Good as u32,
        _pad: 0,
    };
    let mut generated = 0u64;
    match ctx.mode {
        Mode::Realtime => {
            let mut clock = Periodic::new(t0, TICK_NS, u64::from(ctx.run.phases_us[0]) * 1000);
            while !ctx.stop.is_set() {
                let wake = clock.wait();
                if wake.k >= ctx.ticks {
                    break;
                }
                // Ticks skipped by an overrun are generated and dropped: the heave stays on time.
                let mut tick = heave.next_tick();
                generated += 1;
                while generated <= wake.k {
                    tick = heave.next_tick();
                    generated += 1;
                }
                send(&publ, sample(wake.k, tick));
            }
        }
        Mode::Lockstep => {
            let mut recorded: i64 = -1;
            'ticks: for k in 0..ctx.ticks {
                while k as i64 > recorded + LOCKSTEP_WINDOW as i64 {
                    if let Some(p) = latest(&progress) {
                        recorded = p.seq as i64;
                    } else {
                        std::thread::yield_now();
                    }
                    if ctx.stop.is_set() {
                        break 'ticks;
                    }
                }
                send(&publ, sample(k, heave.next_tick()));
            }
        }
    }
    drop(rt);
    ctx.linger();
    Ok(())
}

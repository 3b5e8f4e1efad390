//! plant-process: applies `command(k)` over [t_k, t_k+1] (10 RK4 substeps, current held) with the
//! mid-tick heave acceleration of `heave(k)`, then publishes `plant(k+1)`. On a vessel the winch's
//! hardware I/O serves the same topics.
//!
//! Safety: while the command is missing or stale for `stale_ticks` ticks (a non-finite one counts as
//! missing) or requests the brake, the brake is applied and the valve is at neutral; fresh commands
//! release it. Before the first command the current that holds the load is applied.

use ahc_config::Mode;
use ahc_ipc::{Group, connected, describe, latest, send};
use ahc_msg::{HeaveSample, PlantSample, ValveCommand};
use ahc_node::{Context, LOCKSTEP_TIMEOUT_NS, ProcessArgs, TICK_NS, TICK_S, WaitEnd, wait_seq};
use ahc_plant::{Plant, PlantInput, PlantState};
use ahc_rt::{Periodic, now_ns};
use anyhow::Result;
use clap::Parser;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

#[derive(Parser)]
#[command(name = "plant-process", about = "AHC: the simulated winch")]
struct Args {
    #[command(flatten)]
    p: ProcessArgs,
}

const SUBSTEPS: u32 = 10;

fn sample(
    plant: &Plant,
    x: &PlantState,
    seq: u64,
    s2a_ns: u64,
    brake: bool,
    (stale, rejected): (u32, u32),
) -> PlantSample {
    let y = plant.outputs(x);
    PlantSample {
        seq,
        t_ns: now_ns(),
        piston_m: y.piston_m,
        winch_speed_rad_s: y.winch_speed_rad_s,
        payout_m: y.payout_m,
        pressure_pa: y.pressure_pa,
        tension_n: y.tension_n,
        hydraulic_power_w: y.hydraulic_power_w,
        energy_motor_j: x.e_motor_j,
        energy_pump_j: x.e_pump_j,
        energy_diss_j: x.e_diss_j,
        s2a_ns,
        brake: u32::from(brake),
        stale_commands: stale,
        rejected_commands: rejected,
        _pad: 0,
    }
}

fn main() -> Result<()> {
    let args = Args::parse();
    let ctx = Context::new("plant-process", &args.p)?;
    let plant = ctx.run.plant.clone();
    let stale_ticks = u64::from(ctx.run.stale_ticks);

    let creating = ctx.watchdog("creating the iceoryx2 node and services");
    let group = Group::join(&ctx.prefix, "plant-process")?;
    let (plant_svc, cmd_svc, heave_svc) = (
        group.service::<PlantSample>()?,
        group.service::<ValveCommand>()?,
        group.service::<HeaveSample>()?,
    );
    let publ = group.publisher(&plant_svc)?;
    let cmd = group.subscriber(&cmd_svc)?;
    let heave = group.subscriber(&heave_svc)?;
    let rt = ctx.apply_rt(&ctx.run.peers_rt);
    drop(creating);
    let t0 = ctx.handshake(
        || connected(&plant_svc) && connected(&cmd_svc) && connected(&heave_svc),
        || {
            format!(
                "{}; {}; {}",
                describe(&plant_svc),
                describe(&cmd_svc),
                describe(&heave_svc)
            )
        },
    )?;

    let mut x = plant.equilibrium();
    let mut stale = 0u32;
    let mut rejected = 0u32;
    let plausible = {
        let p = plant.params();
        ahc_msg::Plausible::for_plant(p.x_gmax_m, p.omega_max_rad_s(), p.i_max_a)
    };
    let i_eq = plant.equilibrium_current_a();
    if !ctx.restarted {
        send(&publ, sample(&plant, &x, 0, 0, false, (0, 0)));
    }
    let mut last_cmd: Option<ValveCommand> = None;
    let mut last_acc = 0.0;

    match ctx.mode {
        Mode::Realtime => {
            let mut clock = Periodic::new(t0, TICK_NS, u64::from(ctx.run.phases_us[2]) * 1000);
            // Brake transitions are printed by a reporter thread, not from this loop.
            let episode = Arc::new(ahc_node::Episode::default());
            let reporter_done = Arc::new(AtomicBool::new(false));
            let reporter = ahc_node::report_episodes(
                "plant-process",
                episode.clone(),
                reporter_done.clone(),
                |cause| {
                    if cause == 1 {
                        "command missing or stale: brake applied, valve neutral"
                    } else {
                        "the controller asks for the brake (its safe state): brake applied, valve neutral"
                    }
                },
                "fresh commands again: brake released",
            );
            while !ctx.stop.is_set() {
                let wake = clock.wait();
                let k = wake.k;
                if k >= ctx.ticks {
                    break;
                }
                if let Some(h) = latest(&heave)
                    && h.is_finite()
                {
                    last_acc = h.load_acc_mid_m_s2;
                }
                // A refused command (non-finite, absurd, stale time stamp) is a missing one.
                if let Some(c) = latest(&cmd) {
                    let max_age = stale_ticks * TICK_NS;
                    match c
                        .check(&plausible)
                        .and_then(|()| ahc_msg::check_time(c.t_ns, wake.now_ns, max_age))
                    {
                        Ok(()) => last_cmd = Some(c),
                        Err(_) => rejected += 1,
                    }
                }
                if last_cmd.is_none_or(|c| c.seq != k) {
                    stale += 1;
                }
                // Age in ticks of the newest good command; none yet counts from the start.
                let age = last_cmd.map_or(k + 1, |c| k.saturating_sub(c.seq));
                let brake = age >= stale_ticks || last_cmd.is_some_and(|c| c.brake_request != 0);
                episode.set(brake, k, if age >= stale_ticks { 1 } else { 2 });
                // Until the first command arrives, hold the current that holds the load.
                let fresh = if brake {
                    None
                } else {
                    Some(last_cmd.map_or(i_eq, |c| c.valve_a))
                };
                let input = PlantInput {
                    valve_a: fresh.unwrap_or(0.0),
                    heave_acc_m_s2: last_acc,
                    brake,
                };
                plant.step(&mut x, &input, TICK_S, SUBSTEPS);
                let s2a = match (brake, last_cmd) {
                    (false, Some(c)) if c.seq == k && c.input_t_ns > 0 => {
                        wake.now_ns.saturating_sub(c.input_t_ns)
                    }
                    _ => 0,
                };
                send(
                    &publ,
                    sample(&plant, &x, k + 1, s2a, brake, (stale, rejected)),
                );
            }
            reporter_done.store(true, Ordering::Relaxed);
            let _ = reporter.join();
        }
        Mode::Lockstep => {
            for k in 0..ctx.ticks {
                let c = wait_seq(&cmd, k, &ctx.stop, LOCKSTEP_TIMEOUT_NS);
                let h = wait_seq(&heave, k, &ctx.stop, LOCKSTEP_TIMEOUT_NS);
                let (c, h) = match (c, h) {
                    (Ok(c), Ok(h)) => (c, h),
                    (Err(WaitEnd::Stopped), _) | (_, Err(WaitEnd::Stopped)) => break,
                    (c, h) => {
                        ctx.say(format!(
                            "tick {k}: no command or heave ({:?}, {:?}): brake applied, stopping",
                            c.err(),
                            h.err()
                        ));
                        let input = PlantInput {
                            valve_a: 0.0,
                            heave_acc_m_s2: 0.0,
                            brake: true,
                        };
                        plant.step(&mut x, &input, TICK_S, SUBSTEPS);
                        send(
                            &publ,
                            sample(&plant, &x, k + 1, 0, true, (stale + 1, rejected)),
                        );
                        break;
                    }
                };
                let refused = c.check(&plausible).is_err();
                rejected += u32::from(refused);
                let brake = refused || c.brake_request != 0 || !h.is_finite();
                let input = PlantInput {
                    valve_a: if brake { 0.0 } else { c.valve_a },
                    heave_acc_m_s2: if h.is_finite() {
                        h.load_acc_mid_m_s2
                    } else {
                        0.0
                    },
                    brake,
                };
                plant.step(&mut x, &input, TICK_S, SUBSTEPS);
                send(
                    &publ,
                    sample(&plant, &x, k + 1, 0, brake, (stale, rejected)),
                );
            }
        }
    }
    drop(rt);
    ctx.linger();
    Ok(())
}

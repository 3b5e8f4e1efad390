//! rt-controller: the three-loop controller at 1 kHz. Realtime mode: pinned to the configured core,
//! SCHED_FIFO, memory locked, /dev/cpu_dma_latency held at 0, timer slack 1 ns, sleeping to absolute
//! deadlines (`t0 + k ms + phase`); each setting that fails is reported once and recorded in the
//! telemetry flags. Lockstep mode: runs tick k as soon as heave(k) and plant(k) are there.
//!
//! A second, ordinary thread serves `ahc ctl` (iceoryx2 request-response on `<prefix>/control`): it
//! parses, builds and validates every change, hands it to the real-time thread through a wait-free
//! queue, waits for the tick at which it took effect and replies.

use ahc_config::Mode;
use ahc_control::Controller;
use ahc_ipc::{Group, connected, describe};
use ahc_msg::{
    CtlOp, CtlRequest, CtlResponse, HeaveSample, PlantSample, Requester, Telemetry, ValveCommand,
};
use ahc_node::{Context, ProcessArgs, TICK_NS};
use ahc_rt::Periodic;
use anyhow::Result;
use clap::Parser;
use rt_controller::{Change, ControlEnd, ControllerNode, Ports, Shared, TickTiming, mailbox};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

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
        ctx.say(format!("controller '{name}' left out of the bank: {why}"));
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
                    eprintln!("rt-controller: the control thread stays real-time: {e}");
                }
                if let Err(e) = serve_control(&prefix, service, end, &shared, &stop) {
                    eprintln!("rt-controller: control service stopped: {e}");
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
                "rt-controller",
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
    ctl_stop.store(true, Ordering::Relaxed);
    let _ = control.join();
    Ok(())
}

/// At most `per_s` requests in any one-second window (a fixed window, restarted by the first
/// request after it ends): an operator types a few a second, a script in a loop is held off.
struct RateLimit {
    per_s: u32,
    window: Option<(Instant, u32)>,
}

impl RateLimit {
    fn new(per_s: u32) -> Self {
        Self {
            per_s,
            window: None,
        }
    }

    fn admit(&mut self, now: Instant) -> bool {
        match &mut self.window {
            Some((start, n)) if now.duration_since(*start) < Duration::from_secs(1) => {
                *n += 1;
                *n <= self.per_s
            }
            w => {
                *w = Some((now, 1));
                true
            }
        }
    }
}

/// What the control service knows: the bank (names, descriptions, a mirror of the controllers to
/// retune from), the controllers refused at load, and the admission a retune must pass (the
/// plant's envelope and the closed-loop check, ≈ 25 ms on this thread).
struct ControlService {
    names: Vec<(String, String)>,
    refused: Vec<(String, String)>,
    mirror: Vec<Controller>,
    admission: ahc_task::check::Admission,
}

/// The control service: runs on an ordinary thread; everything that allocates or can fail is here.
fn serve_control(
    prefix: &str,
    service: ControlService,
    mut end: ControlEnd,
    shared: &Shared,
    stop: &AtomicBool,
) -> Result<()> {
    let ControlService {
        names,
        refused,
        mut mirror,
        admission,
    } = service;
    let group = Group::join(prefix, "rt-controller-control")?;
    let svc = group.control()?;
    let server = svc
        .server_builder()
        .create()
        .map_err(|e| anyhow::anyhow!("{e:?}"))?;
    let mut next_id = 1u64;
    let mut rate = RateLimit::new(100);
    let tick = || shared.tick.load(Ordering::Relaxed);
    while !stop.load(Ordering::Relaxed) {
        // Replaced controllers are dropped here, never on the real-time thread.
        while end.returned.pop().is_ok() {}
        while let Ok(Some(req)) = server.receive() {
            let r: CtlRequest = *req.payload();
            let active = shared.active.load(Ordering::Relaxed) as usize;
            let reply = |accepted: bool, last: bool, tick: u64, text: &str| {
                let _ = req.send_copy(CtlResponse::new(accepted, last, tick, text));
            };
            if !rate.admit(Instant::now()) {
                reply(
                    false,
                    true,
                    tick(),
                    "refused: more than 100 requests a second",
                );
                continue;
            }
            let known = names
                .iter()
                .map(|n| n.0.as_str())
                .collect::<Vec<_>>()
                .join(", ");
            match r.op {
                x if x == CtlOp::List as u32 => {
                    for (i, ((name, desc), c)) in names.iter().zip(&mirror).enumerate() {
                        let mark = if i == active { " (active)" } else { "" };
                        let text = format!("{name}{mark}: {} — {desc}\n{}", c.kind(), c.describe());
                        reply(
                            true,
                            i + 1 == names.len() && refused.is_empty(),
                            tick(),
                            &text,
                        );
                    }
                    for (i, (name, why)) in refused.iter().enumerate() {
                        reply(
                            true,
                            i + 1 == refused.len(),
                            tick(),
                            &format!("{name} (not in the bank): {why}"),
                        );
                    }
                }
                x if x == CtlOp::Status as u32 => {
                    let n = shared.changes.load(Ordering::Relaxed);
                    let last = if n == 0 {
                        "none".to_string()
                    } else {
                        format!(
                            "tick {} from {} (valve bump {:.3e} A)",
                            shared.last_change_tick.load(Ordering::Relaxed),
                            names
                                .get(shared.last_change_from.load(Ordering::Relaxed) as usize)
                                .map_or("?", |n| n.0.as_str()),
                            f64::from_bits(shared.last_bump_bits.load(Ordering::Relaxed))
                        )
                    };
                    let text = format!(
                        "active: {}\ntick: {}\noverruns: {}\nsafe state: {}\nchanges: {n}, last: {last}",
                        names[active].0,
                        tick(),
                        shared.overruns.load(Ordering::Relaxed),
                        if shared.safe_state.load(Ordering::Relaxed) {
                            "yes"
                        } else {
                            "no"
                        }
                    );
                    reply(true, true, tick(), &text);
                }
                x if x == CtlOp::Switch as u32 || x == CtlOp::Set as u32 => {
                    let arg = r.arg();
                    let switch = x == CtlOp::Switch as u32;
                    let name = if switch {
                        arg
                    } else {
                        arg.split_once('.').map_or(arg, |(n, _)| n)
                    };
                    let Some(target) = names.iter().position(|n| n.0 == name) else {
                        reply(
                            false,
                            true,
                            tick(),
                            &format!("unknown controller '{name}' (the bank: {known})"),
                        );
                        continue;
                    };
                    let replacement = if switch {
                        if target == active {
                            reply(false, true, tick(), &format!("'{name}' is already active"));
                            continue;
                        }
                        None
                    } else {
                        let path = arg.split_once('.').map_or("", |(_, p)| p);
                        let checked = mirror[target]
                            .with_param(path, r.value)
                            .map_err(|e| format!("{name}.{e}"));
                        match checked.and_then(|c| {
                            admission
                                .admit(&c)
                                .map(|_| c)
                                .map_err(|e| format!("{name}: {e}"))
                        }) {
                            Ok(c) => Some(c),
                            Err(e) => {
                                reply(false, true, tick(), &format!("refused: {e}"));
                                continue;
                            }
                        }
                    };
                    let id = next_id;
                    next_id += 1;
                    let change = Box::new(Change {
                        id,
                        requester: Requester::Operator,
                        target,
                        replacement: replacement.clone(),
                    });
                    if end.changes.push(change).is_err() {
                        reply(false, true, tick(), "refused: too many changes pending");
                        continue;
                    }
                    // The real-time thread answers at the tick boundary where it took the change.
                    let t0 = Instant::now();
                    let ack = loop {
                        if let Ok(a) = end.acks.pop()
                            && a.id == id
                        {
                            break Some(a);
                        }
                        if t0.elapsed() > Duration::from_secs(2) {
                            break None;
                        }
                        std::thread::sleep(Duration::from_micros(200));
                    };
                    match ack {
                        Some(a) if a.refused.is_none() => {
                            if let Some(c) = replacement {
                                mirror[target] = c;
                            }
                            let what = if switch {
                                format!("switched to {name}")
                            } else {
                                format!("set {arg} = {}", r.value)
                            };
                            reply(
                                true,
                                true,
                                a.tick,
                                &format!(
                                    "{what} at tick {} (valve bump {:.3e} A)",
                                    a.tick, a.bump_a
                                ),
                            );
                        }
                        Some(a) => reply(
                            false,
                            true,
                            a.tick,
                            &format!("refused: {}", a.refused.unwrap_or("?")),
                        ),
                        None => reply(
                            false,
                            true,
                            tick(),
                            "refused: the controller did not take the change within 2 s (is the run over?)",
                        ),
                    }
                }
                other => reply(false, true, tick(), &format!("unknown request op {other}")),
            }
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    Ok(())
}

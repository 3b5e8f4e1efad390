//! The rt-controller process, for any control law: the shipped binary runs it with the run file's
//! bank of [`Controller`]s, `examples/custom_controller.rs` with a law of its own.
//!
//! Realtime mode: pinned to the configured core, SCHED_FIFO, memory locked, /dev/cpu_dma_latency
//! held at 0, timer slack 1 ns, sleeping to absolute deadlines (`t0 + k ms + phase`); each setting
//! that fails is reported once and recorded in the telemetry flags. Lockstep mode: runs tick k as
//! soon as heave(k) and plant(k) are there.
//!
//! A second, ordinary thread serves `ahc ctl` (iceoryx2 request-response on `<prefix>/control`): it
//! parses, builds and validates every change, hands it to the real-time thread through a wait-free
//! queue, waits for the tick at which it took effect and replies.

use crate::control::{ControlService, serve_control};
use crate::{ControllerNode, Ports, Scheduled, TickTiming, mailbox};
use ahc_config::{ControllerRun, Mode, ProcessName};
use ahc_control::{Controller, Law};
use ahc_ipc::{Group, IpcError, Member};
use ahc_node::{Context, NodeError, ProcessArgs, TICK_NS};
use ahc_rt::Periodic;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

/// Why the process could not run.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error(transparent)]
    Node(#[from] NodeError),
    #[error(transparent)]
    Ipc(#[from] IpcError),
    #[error("the control thread could not start: {0}")]
    Thread(#[from] std::io::Error),
    #[error("the controller bank: {0}")]
    Bank(String),
}

/// What the controller runs: each law with its name and description (the active one first), the
/// ones refused at load (for `ahc ctl list`), and the scripted changes.
pub struct Bank<C> {
    pub laws: Vec<(String, String, C)>,
    pub refused: Vec<(String, String)>,
    pub schedule: Vec<Scheduled<C>>,
}

impl Bank<Controller> {
    /// The run file's bank and `[[schedule]]`.
    pub fn of_run(run: &ControllerRun) -> Result<Self, String> {
        Ok(Self {
            laws: run.bank.clone(),
            refused: run.bank_refused.clone(),
            schedule: run.schedule.clone(),
        })
    }
}

/// The controller's view of the run.
type Ctx = Context<ControllerRun>;

/// The process: joins the group, runs the bank's laws at 1 kHz until the run ends, and serves
/// `ahc ctl` beside them. `bank` is built from the run file once it is loaded.
pub fn run<C: Law>(
    args: &ProcessArgs,
    bank: impl FnOnce(&ControllerRun) -> Result<Bank<C>, String>,
) -> Result<(), RunError> {
    let ctx: Ctx = Context::new("rt-controller", args)?;
    let bank = bank(&ctx.run).map_err(RunError::Bank)?;
    if bank.laws.is_empty() {
        return Err(RunError::Bank("no controller in it".into()));
    }
    for (name, why) in &bank.refused {
        ahc_log::warn!("controller '{name}' left out of the bank: {why}");
    }
    let creating = ctx.watchdog("creating the iceoryx2 node and services");
    let group = Group::join(&ctx.prefix, ProcessName::RtController.as_str())?;
    let (ports, services) = open_ports(&group)?;
    let rt = ctx.apply_rt();
    let (mut node, control) = build(&ctx, bank, ports, rt.as_ref().map_or(0, |r| r.flags))?;
    drop(creating);
    let t0 = ctx.handshake(|| services.connected(), || services.describe())?;
    match ctx.mode {
        Mode::Realtime => run_realtime(&ctx, &mut node, t0),
        Mode::Lockstep => run_lockstep(&ctx, &mut node),
    }
    drop(rt);
    let end = ctx.linger();
    control.stop.store(true, Ordering::Relaxed);
    let _ = control.thread.join();
    Ok(end?)
}

/// The controller's four topics: heave and plant in, the valve command and telemetry out.
fn open_ports(group: &Group) -> Result<(Ports, Member<'_>), IpcError> {
    let mut m = Member::new(group, ProcessName::RtController);
    let ports = Ports {
        heave: m.subscriber()?,
        plant: m.subscriber()?,
        cmd: m.publisher()?,
        tel: m.publisher()?,
    };
    Ok((ports, m))
}

/// The control thread, and how to stop it.
struct ControlThread {
    stop: Arc<AtomicBool>,
    thread: JoinHandle<()>,
}

/// The node around the task (primed at the plant's equilibrium, or in its safe state when
/// restarted into a running group) and the control thread serving `ahc ctl` for it.
fn build<C: Law>(
    ctx: &Ctx,
    bank: Bank<C>,
    ports: Ports,
    rt_flags: u32,
) -> Result<(ControllerNode<C>, ControlThread), RunError> {
    let start = ahc_task::equilibrium_operating_point(&ctx.run.plant);
    let laws: Vec<C> = bank.laws.iter().map(|(_, _, c)| c.clone()).collect();
    let (mb, end) = mailbox();
    let p = ctx.run.plant.params();
    let mut node = ControllerNode::new(
        laws.clone(),
        &start,
        ports,
        ctx.run.task,
        rt_flags,
        bank.schedule,
    )
    .with_plausible(
        ahc_msg::Plausible::for_plant(p.x_gmax_m, p.omega_max_rad_s(), p.i_max_a)
            .with_rope(p.subsea.rope.map_or(0.0, |r| r.on_drum_m)),
    )
    .with_mailbox(mb);
    node.task = node.task.with_operations(ctx.run.operations.clone());
    // Restarted into a running group: the winch is on its brake and not at the start's operating
    // point; start in the safe state, so that the first fresh inputs prime the controller there.
    if ctx.restarted {
        node.task.start_safe();
    }
    let service = ControlService {
        names: bank.laws.into_iter().map(|(n, d, _)| (n, d)).collect(),
        refused: bank.refused,
        mirror: laws,
        admission: ahc_task::check::Admission::for_plant(&ctx.run.plant),
        operating: ctx.run.task.operating,
        sheave: ctx.run.sheave.clone(),
    };
    let stop = Arc::new(AtomicBool::new(false));
    let (prefix, stop2, shared) = (ctx.prefix.clone(), stop.clone(), node.shared.clone());
    let rt_core = ctx.controller_core();
    let (serving, up) = std::sync::mpsc::channel();
    let thread = std::thread::Builder::new()
        .name("control".into())
        .spawn(move || {
            // Requests are served at SCHED_OTHER off the real-time core: a loop of them must
            // not delay the 1 kHz thread (it inherited FIFO 80 and the pinning).
            if let Err(e) = ahc_rt::demote_current_thread(rt_core) {
                ahc_log::warn!("the control thread stays real-time: {e}");
            }
            let ready = move || {
                let _ = serving.send(());
            };
            if let Err(e) = serve_control(&prefix, service, end, &shared, &stop2, ready) {
                ahc_log::error!("control service stopped: {e}");
            }
        })?;
    // The group is announced connected only once `ahc ctl` and `ahc top` can find it (on a busy
    // host the thread's start took longer than the handshake, and `ahc top` saw no group). A
    // service that failed to start has said why; the group runs without it.
    let _ = up.recv_timeout(Duration::from_secs_f64(ctx.connect_timeout_s));
    Ok((node, ControlThread { stop, thread }))
}

/// The 1 kHz loop on absolute deadlines. Deadline of each tick: the plant's phase, 300 µs after
/// the controller's. Safe-state transitions are printed by a reporter thread, not from this loop.
fn run_realtime<C: Law>(ctx: &Ctx, node: &mut ControllerNode<C>, t0: u64) {
    let phase_ns = ctx.phase_ns();
    let mut clock = Periodic::new(t0, TICK_NS, phase_ns);
    let episode = Arc::new(ahc_node::Episode::default());
    let reporter_done = Arc::new(AtomicBool::new(false));
    let reporter = ahc_node::report_episodes(
        episode.clone(),
        reporter_done.clone(),
        |_| "an input is missing or stale: safe state (drum stopped, brake requested)",
        "inputs fresh again: controller resumed from the current measurements",
        ctx.controller_core(),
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

/// Tick k as soon as heave(k) and plant(k) are there; a tick the run's faults stall this
/// process is not run (the drive bridges it; the next tick catches up, as after a late wake-up).
fn run_lockstep<C: Law>(ctx: &Ctx, node: &mut ControllerNode<C>) {
    let faults = &ctx.run.faults;
    for k in 0..ctx.ticks {
        let f = ahc_task::fault::at(faults, k);
        if f.controller_stalled {
            continue;
        }
        if let Err(e) = node.tick_lockstep(k, &ctx.stop, f, !faults.is_empty()) {
            if !ctx.stop.is_set() {
                ahc_log::error!(
                    "tick {k}: {e:?} waiting for inputs: safe state published, stopping"
                );
            }
            break;
        }
    }
}

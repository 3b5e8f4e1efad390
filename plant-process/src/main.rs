//! plant-process: applies `command(k)` over [t_k, t_k+1] (the run's integrator: 10 RK4 substeps,
//! or the exact step; current held) with the ship's true mid-tick heave acceleration of
//! `truth(k)` (the measured `heave(k)` when the group has no truth), then publishes `plant(k+1)`.
//! On a vessel the winch's hardware I/O serves the same topics.
//!
//! Safety: while the command is missing or stale for the group's ride-through (`ride_through_s`,
//! at least `stale_ticks` ticks; meanwhile the drive plays the last command's set-point buffer,
//! then holds its last entry; a non-finite one counts as missing) or requests the brake, the
//! brake is asked for and the drive's halt loop stops the drum on this process's own sensors
//! (`ahc_task::winch`: the unit first, the brake then holds; the valve slewed, never stepped);
//! fresh commands release it. Every current applied is held to the winch's envelope on the same
//! sensors (speed governor, tension band). Before the first command the current that holds the
//! load is applied.

use ahc_config::{Mode, PlantRun, ProcessName};
use ahc_ipc::{Group, Member, Pub, Sub, latest, next, send};
use ahc_msg::{BrakeCause, HeaveSample, PlantSample, TruthSample, ValveCommand};
use ahc_node::{Context, LOCKSTEP_TIMEOUT_NS, ProcessArgs, TICK_NS, TICK_S, WaitEnd, wait_seq};
use ahc_plant::{HeaveOverTick, Plant, PlantInput, PlantState, Stepper};
use ahc_rt::{Periodic, StopFlag, now_ns};
use ahc_task::{Applied, Drive, SetPoint, Stop};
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

fn sample(
    plant: &Plant,
    x: &PlantState,
    seq: u64,
    (valve_applied_a, s2a_ns): (f64, u64),
    brake: Option<BrakeCause>,
    (stale, rejected): (u32, u32),
) -> PlantSample {
    let y = plant.outputs(x);
    PlantSample {
        seq,
        t_ns: now_ns(),
        piston_m: y.piston_m,
        winch_speed_rad_s: y.winch_speed_rad_s,
        payout_m: y.payout_m,
        load_below_m: y.load_below_m,
        pressure_pa: y.pressure_pa,
        tension_n: y.tension_n,
        hydraulic_power_w: y.hydraulic_power_w,
        energy_motor_j: x.e_motor_j,
        energy_pump_j: x.e_pump_j,
        energy_diss_j: x.e_diss_j,
        valve_applied_a,
        s2a_ns,
        brake: brake.map_or(0, |c| c as u32),
        stale_commands: stale,
        rejected_commands: rejected,
        origin: ahc_node::origin(),
    }
}

/// Where the ship's motion that reaches the load comes from: the truth (a simulated sea, a
/// replayed record), or, with a live unit and no truth, the heave the unit measured (the group on
/// a bench with a real unit: the simulated load then moves with what the unit says).
struct Motion {
    truth: Option<Sub<TruthSample>>,
    heave: Sub<HeaveSample>,
}

impl Motion {
    /// Realtime: the heave rate and mid-tick acceleration of the newest finite sample, if a
    /// new one came.
    #[inline]
    fn latest(&self) -> Option<HeaveOverTick> {
        let h = latest(&self.heave);
        match &self.truth {
            Some(t) => latest(t).filter(TruthSample::is_finite).map(over_tick),
            None => h.filter(HeaveSample::is_finite).map(measured_over_tick),
        }
    }

    /// Lockstep: tick k's heave rate and mid-tick acceleration (`None`: not finite).
    fn wait(&self, k: u64, stop: &StopFlag) -> Result<Option<HeaveOverTick>, WaitEnd> {
        match &self.truth {
            Some(t) => {
                let _ = latest(&self.heave);
                wait_seq(t, k, stop, LOCKSTEP_TIMEOUT_NS)
                    .map(|t| t.is_finite().then(|| over_tick(t)))
            }
            None => wait_seq(&self.heave, k, stop, LOCKSTEP_TIMEOUT_NS)
                .map(|h| h.is_finite().then(|| measured_over_tick(h))),
        }
    }
}

/// The truth's motion over its tick.
fn over_tick(t: TruthSample) -> HeaveOverTick {
    HeaveOverTick {
        pos_m: t.heave_m,
        rate_m_s: t.heave_rate_m_s,
        acc_mid_m_s2: t.load_acc_mid_m_s2,
    }
}

/// With no truth (a live unit on a bench), the measured heave's.
fn measured_over_tick(h: HeaveSample) -> HeaveOverTick {
    HeaveOverTick {
        pos_m: h.heave_m,
        rate_m_s: h.heave_rate_m_s,
        acc_mid_m_s2: h.heave_acc_m_s2,
    }
}

/// The simulated winch of one run: the plant, its state and its ports.
struct Winch<'a> {
    ctx: &'a Context<PlantRun>,
    plant: Plant,
    stepper: Stepper,
    x: PlantState,
    publ: Pub<PlantSample>,
    cmd: Sub<ValveCommand>,
    motion: Motion,
    plausible: ahc_msg::Plausible,
    stale: u32,
    rejected: u32,
    received: Received,
}

impl Winch<'_> {
    /// The winch's sensors now (the drive's own, for the winch envelope and the halt loop).
    #[inline]
    fn sensed(&self) -> ahc_task::PlantIn {
        ahc_task::PlantIn::sensed(0, &self.plant.outputs(&self.x))
    }

    /// Integrates tick k with `input` and publishes plant(k+1) (`brake`: why `input` brakes).
    #[inline]
    fn step(&mut self, k: u64, input: &PlantInput, s2a_ns: u64, brake: Option<BrakeCause>) {
        self.stepper.step(&self.plant, &mut self.x, input);
        let counts = (self.stale, self.rejected);
        let applied = (input.valve_a, s2a_ns);
        let y = sample(&self.plant, &self.x, k + 1, applied, brake, counts);
        send(&self.publ, y);
    }
}

/// The command on the wire as the drive keeps it (`ahc_task::drive`).
fn set_point(c: ValveCommand) -> SetPoint {
    SetPoint {
        seq: c.seq,
        valve_a: c.valve_a,
        plan_valve_a: c.plan_valve_a,
        brake_request: Stop::from_code(c.brake_request),
    }
}

fn main() -> Result<()> {
    let args = Args::parse();
    let ctx: Context<PlantRun> = Context::new("plant-process", &args.p)?;
    let plant = ctx.run.plant.clone();

    let creating = ctx.watchdog("creating the iceoryx2 node and services");
    let group = Group::join(&ctx.prefix, ProcessName::PlantProcess.as_str())?;
    let mut member = Member::new(&group, ProcessName::PlantProcess);
    let motion = Motion {
        truth: ctx.run.truth.then(|| member.subscriber()).transpose()?,
        heave: member.subscriber()?,
    };
    let (publ, cmd) = (member.publisher()?, member.subscriber()?);
    let rt = ctx.apply_rt();
    drop(creating);
    let t0 = ctx.handshake(|| member.connected(), || member.describe())?;

    let p = plant.params();
    let plausible = ahc_msg::Plausible::for_plant(p.x_gmax_m, p.omega_max_rad_s(), p.i_max_a);
    let mut w = Winch {
        ctx: &ctx,
        x: plant.equilibrium(),
        stepper: Stepper::new(&plant, ctx.run.integrator, TICK_S),
        plant,
        publ,
        cmd,
        motion,
        plausible,
        stale: 0,
        rejected: 0,
        received: Received::new(),
    };
    if !ctx.restarted {
        send(&w.publ, sample(&w.plant, &w.x, 0, (0.0, 0), None, (0, 0)));
    }
    match ctx.mode {
        Mode::Realtime => run_realtime(&mut w, t0),
        Mode::Lockstep => run_lockstep(&mut w),
    }
    drop(rt);
    ctx.linger()?;
    Ok(())
}

/// The plant's input for a tick the drive applies `a` to, with the ship's motion `heave`.
fn input(a: Applied, heave: HeaveOverTick) -> PlantInput {
    PlantInput::over_tick(a.valve_a, a.brake_set, heave, TICK_S)
}

/// The commands received, by tick, in a ring as long as the subscriber's buffer. After a late
/// wake-up of this process the queue holds the commands the controller published for the ticks
/// it slept through (when only this process was held up); the drive it stands in for would have
/// applied each at its tick, and so each is applied to its tick here.
struct Received {
    slots: Box<[Option<ValveCommand>]>,
    /// The newest command handed to the drive.
    given: Option<u64>,
}

impl Received {
    fn new() -> Self {
        Self {
            slots: vec![None; ahc_ipc::SUBSCRIBER_BUFFER].into_boxed_slice(),
            given: None,
        }
    }

    /// Takes in every command waiting; one whose values are refused (non-finite, absurd) is
    /// counted in `rejected`.
    fn drain(&mut self, sub: &Sub<ValveCommand>, p: &ahc_msg::Plausible, rejected: &mut u32) {
        while let Some(c) = next(sub) {
            if c.check(p).is_ok() {
                let n = self.slots.len();
                self.slots[(c.seq as usize) % n] = Some(c);
            } else {
                *rejected += 1;
            }
        }
    }

    /// The newest command not handed over yet for a tick up to `k`, if its time stamp is fresh at
    /// `now_ns` (tick k's time at the plant's phase); a stale one is counted in `rejected` and
    /// counts as missing.
    fn for_tick(
        &mut self,
        k: u64,
        now_ns: u64,
        max_age_ns: u64,
        rejected: &mut u32,
    ) -> Option<ValveCommand> {
        let n = self.slots.len() as u64;
        let from = self.given.map_or(0, |g| g + 1).max(k.saturating_sub(n - 1));
        for j in (from..=k).rev() {
            let Some(c) = self.slots[(j % n) as usize].take().filter(|c| c.seq == j) else {
                continue;
            };
            if ahc_msg::check_time(c.t_ns, now_ns, max_age_ns).is_ok() {
                self.given = Some(j);
                return Some(c);
            }
            *rejected += 1;
        }
        None
    }
}

/// Realtime, at the plant's phase of every 1 ms tick. While the command is missing or stale for
/// the ride-through (refused ones count as missing) or asks for the brake, the brake is applied
/// and the halt loop stops the drum; a shorter gap is bridged on the last command's set-point
/// buffer; before the first command the current that holds the load.
fn run_realtime(w: &mut Winch, t0: u64) {
    let ctx = w.ctx;
    let max_age = ctx.run.max_age_ns;
    let phase_ns = ctx.phase_ns();
    let mut clock = Periodic::new(t0, TICK_NS, phase_ns);
    // Brake transitions are printed by a reporter thread, not from this loop.
    let episode = Arc::new(ahc_node::Episode::default());
    let reporter_done = Arc::new(AtomicBool::new(false));
    let reporter = ahc_node::report_episodes(
        episode.clone(),
        reporter_done.clone(),
        |cause| {
            if cause == BrakeCause::NoCommand as u32 {
                "command missing or stale: stopping the drum (its safe stop), then the brake"
            } else {
                "the controller asks for the brake (its safe state): stopping the drum, then the brake"
            }
        },
        "fresh commands again: brake released",
        ctx.controller_core(),
    );
    let drive = Drive::new(&ctx.run.task, w.plant.equilibrium_current_a());
    let mut ds = drive.state();
    let mut last = HeaveOverTick::default();
    // The next tick to integrate. From tick 0 at the start, so that a late first wake-up still
    // publishes every tick (a soak lost its first 115 rows to one); a restarted process joins at
    // the group's current tick.
    let mut next_k: Option<u64> = (!ctx.restarted).then_some(0);
    while !ctx.stop.is_set() {
        let wake = clock.wait();
        let k = wake.k;
        if k >= ctx.ticks {
            break;
        }
        w.received.drain(&w.cmd, &w.plausible, &mut w.rejected);
        // Ticks a late wake-up skipped: the physics keeps its time, and the drive's rule runs for
        // each with the command that came for it, if one did (the buffer, its end held, past the
        // ride-through the brake), as the drive would have done while this process was not
        // running; each is published.
        for j in next_k.unwrap_or(k)..k {
            let at = t0 + j * TICK_NS + phase_ns;
            let c = w.received.for_tick(j, at, max_age, &mut w.rejected);
            let a = drive.tick(&mut ds, j, c.map(set_point), Some(&w.sensed()));
            w.stale += u32::from(!Drive::fresh_at(&ds, j));
            w.step(j, &input(a, last), 0, a.brake);
        }
        last = w.motion.latest().unwrap_or(last);
        let fresh = w
            .received
            .for_tick(k, wake.now_ns, max_age, &mut w.rejected);
        let a = drive.tick(&mut ds, k, fresh.map(set_point), Some(&w.sensed()));
        w.stale += u32::from(!Drive::fresh_at(&ds, k));
        episode.set(a.brake.is_some(), k, a.brake.map_or(0, |c| c as u32));
        let s2a = match (a.brake, fresh) {
            (None, Some(c)) if c.seq == k && c.input_t_ns > 0 => {
                wake.now_ns.saturating_sub(c.input_t_ns)
            }
            _ => 0,
        };
        w.step(k, &input(a, last), s2a, a.brake);
        next_k = Some(k + 1);
    }
    reporter_done.store(true, Ordering::Relaxed);
    let _ = reporter.join();
}

/// Lockstep: tick k waits for the ship's motion at k and for command(k), unless the run's faults
/// stall the controller at k (no command comes: the drive bridges it, as in realtime); the drive's
/// rule applies what came (`ahc_task::drive`, as `ahc sim` runs it), a refused or dropped command
/// counting as none. A restart of this process in the schedule is played here, as `ahc sim`
/// plays it: the dead ticks step the winch de-energised and braked (the commands of those ticks
/// waited for, to keep the lockstep, and not applied), then a fresh drive. A peer gone ends the run with the brake applied; a motion sample that is not
/// finite brakes and halts.
fn run_lockstep(w: &mut Winch) {
    let ctx = w.ctx;
    let drive = Drive::new(&ctx.run.task, w.plant.equilibrium_current_a());
    let mut ds = drive.state();
    for k in 0..ctx.ticks {
        let f = ahc_task::fault::at(&ctx.run.faults, k);
        let c = match f.controller_stalled {
            true => Ok(None),
            false => wait_seq(&w.cmd, k, &ctx.stop, LOCKSTEP_TIMEOUT_NS).map(Some),
        };
        let acc = w.motion.wait(k, &ctx.stop);
        let (c, acc) = match (c, acc) {
            (Ok(c), Ok(a)) => (c, a),
            (Err(WaitEnd::Stopped), _) | (_, Err(WaitEnd::Stopped)) => break,
            (c, a) => {
                ahc_log::error!(
                    "tick {k}: no command or heave ({:?}, {:?}): brake applied, stopping",
                    c.err(),
                    a.err()
                );
                let input = PlantInput {
                    brake: true,
                    ..PlantInput::default()
                };
                w.stale += 1;
                w.step(k, &input, 0, Some(BrakeCause::NoCommand));
                break;
            }
        };
        let refused = c.is_some_and(|c| c.check(&w.plausible).is_err());
        w.rejected += u32::from(refused);
        let fresh = c.filter(|_| !(refused || f.command_dropped)).map(set_point);
        let sensed = w.sensed();
        if f.plant_restarted {
            // Started again (`ahc_task::fault`): a fresh drive, the winch where it is.
            ds = drive.state();
        }
        let a = match acc {
            _ if f.plant_down => Applied::DEAD,
            Some(_) => drive.tick(&mut ds, k, fresh, Some(&sensed)),
            None => {
                ds.applied_a = drive.halt(ds.applied_a, &sensed);
                Applied {
                    valve_a: ds.applied_a,
                    brake: Some(BrakeCause::NoCommand),
                    brake_set: true,
                }
            }
        };
        w.stale += u32::from(!Drive::fresh_at(&ds, k));
        w.step(k, &input(a, acc.unwrap_or_default()), 0, a.brake);
    }
}

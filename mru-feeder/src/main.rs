//! mru-feeder: publishes `heave(k)` at phase 0 of every tick (realtime), or as fast as the monitor
//! lets it (lockstep: at most `LOCKSTEP_WINDOW` ticks ahead of what the monitor has recorded).
//!
//! A transport shell around the heave source task (`ahc_heave::source::HeaveSource`, the code
//! `ahc sim` runs): the heave the controller gets (topic `heave`) is the scenario's heave (ideal
//! sensing), the scenario's modelled unit's estimate (`[mru_model]`), or, with an `[mru]` section
//! in the run file, a motion reference unit's (UDP or stdin through the receiver thread of
//! [`mru`], or a recording). Beside it, for a simulated plant, the ship's true heave (topic
//! `truth`): the scenario's heave, or the replayed record; a live unit has none.

mod mru;

use ahc_config::{FeederRun, Mode, MruConfig, ProcessName};
use ahc_heave::HeaveGenerator;
use ahc_heave::source::{HeaveSource, Sensor};
use ahc_heave::vessel::{Point, Slew};
use ahc_ipc::{Group, LOCKSTEP_WINDOW, Member, Pub, Sub, latest, next, send};
use ahc_mru::signal::{Resampled, SignalQuality};
use ahc_msg::{HeaveSample, Progress, Quality, SheaveSlew, TruthSample};
use ahc_node::{Context, ProcessArgs, TICK_NS, TICK_S};
use ahc_rt::{Periodic, now_ns};
use anyhow::{Context as _, Result};
use clap::Parser;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering::Relaxed};

/// The feeder's view of the run: where the heave comes from.
type Ctx = Context<FeederRun>;

#[derive(Parser)]
#[command(name = "mru-feeder", about = "AHC: ship heave at 1 kHz")]
struct Args {
    #[command(flatten)]
    p: ProcessArgs,
}

/// The heave source task (`ahc_heave::source`, the code `ahc sim` runs) and what the feeder
/// publishes with its samples.
struct Feeder {
    source: HeaveSource<mru::Ring>,
    /// A real unit's stated delay, published with every sample, s.
    delay_s: f64,
    /// Live sheave slews taken (`ahc ctl set sheave.*`), and refused by the source.
    slews: [u32; 2],
}

/// What the feeder publishes for one tick.
struct Published {
    heave: HeaveSample,
    truth: Option<TruthSample>,
}

impl Feeder {
    /// Takes in the sheave slews `ahc ctl` asked for (each stamped to start at a tick not
    /// produced yet); allocation-free.
    #[inline]
    fn take_slews(&mut self, sub: &Sub<SheaveSlew>) {
        while let Some(m) = next(sub) {
            let [x_m, y_m, z_m] = m.to_m;
            let slew = Slew {
                at_s: m.at_s,
                duration_s: m.duration_s,
                to: Point { x_m, y_m, z_m },
            };
            let ok = self.source.slew_sheave(slew).is_ok();
            self.slews[usize::from(!ok)] += 1;
        }
    }

    /// heave(k) and truth(k). Called once for every tick in order, skipped ones included (the
    /// source's state advances by one tick a call).
    #[inline]
    fn sample(&mut self, k: u64) -> Published {
        let o = self.source.tick();
        let counters = self.source.counters();
        if let Some(c) = counters {
            mru::store_quality(c, o.measured.quality);
        }
        Published {
            heave: measured_sample(k, &o.measured, self.delay_s, counters.map(|c| &**c)),
            truth: o.truth.map(|t| truth_sample(k, &t)),
        }
    }
}

fn truth_sample(k: u64, tick: &ahc_heave::HeaveTick) -> TruthSample {
    TruthSample {
        seq: k,
        t_ns: 0,
        heave_m: tick.measured.pos_m,
        heave_rate_m_s: tick.measured.vel_m_s,
        heave_acc_m_s2: tick.measured.acc_m_s2,
        load_acc_mid_m_s2: tick.load_acc_mid_m_s2,
        roll_rad: tick.vessel.map_or(0.0, |v| v.ship.roll.pos_m),
        pitch_rad: tick.vessel.map_or(0.0, |v| v.ship.pitch.pos_m),
        heave_mru_m: tick.vessel.map_or(0.0, |v| v.at_mru.pos_m),
    }
}

fn measured_sample(
    k: u64,
    s: &Resampled,
    delay_s: f64,
    counters: Option<&mru::Counters>,
) -> HeaveSample {
    let by_kind = counters.map_or([0; ahc_msg::MRU_REJECT_KINDS], |c| c.snapshot());
    HeaveSample {
        seq: k,
        heave_m: s.heave_m,
        heave_rate_m_s: s.rate_m_s,
        heave_acc_m_s2: s.acc_m_s2,
        delay_s,
        telegram_age_s: s.age_s.min(1e9),
        rejected: by_kind.iter().sum(),
        rejected_by_kind: by_kind.map(|n| n.min(u64::from(u32::MAX)) as u32),
        quality: match s.quality {
            SignalQuality::Good => Quality::Good,
            SignalQuality::Degraded => Quality::Degraded,
            SignalQuality::Invalid => Quality::Invalid,
        } as u32,
        ..Default::default()
    }
}

/// Publishes tick k's samples, stamped now.
#[inline]
fn publish(p: &Published, heave: &Pub<HeaveSample>, truth: Option<&Pub<TruthSample>>) {
    let now = now_ns();
    if let (Some(t), Some(pt)) = (p.truth, truth) {
        send(pt, TruthSample { t_ns: now, ..t });
    }
    send(
        heave,
        HeaveSample {
            t_ns: now,
            origin: ahc_node::origin(),
            ..p.heave
        },
    );
}

/// The feeder's ports: `truth` only when the group has a truth (a simulated plant).
struct Ports {
    heave: Pub<HeaveSample>,
    truth: Option<Pub<TruthSample>>,
    progress: Sub<Progress>,
    sheave: Sub<SheaveSlew>,
}

fn main() -> Result<()> {
    let args = Args::parse();
    let ctx: Ctx = Context::new("mru-feeder", &args.p)?;
    // The truth's generator is built before READY: `HeaveGenerator::new` scans the whole
    // duration for a `target_max_m` scale (0.35 s for an hour), which, done after START at FIFO
    // priority, starved plant-process and the monitor on the same core (the soaks' first 115
    // rows were lost to it).
    let truth = ctx
        .run
        .truth
        .as_ref()
        .map(HeaveGenerator::new)
        .transpose()?;

    let creating = ctx.watchdog("creating the iceoryx2 node and services");
    let group = Group::join(&ctx.prefix, ProcessName::MruFeeder.as_str())?;
    let mut member = Member::new(&group, ProcessName::MruFeeder);
    let ports = Ports {
        heave: member.publisher()?,
        truth: ctx
            .run
            .truth
            .as_ref()
            .map(|_| member.publisher())
            .transpose()?,
        progress: member.subscriber()?,
        sheave: member.subscriber()?,
    };
    let rt = ctx.apply_rt();
    drop(creating);
    let t0 = ctx.handshake(|| member.connected(), || member.describe())?;

    let launcher_stop = Arc::new(AtomicBool::new(false));
    let (mut feeder, mut receiver) = start_feeder(&ctx, truth, t0, &launcher_stop)?;
    let done = Arc::new(AtomicBool::new(false));
    let reporter = feeder.source.counters().map(|c| {
        let (interval, timeout) = ctx.run.report_intervals();
        mru::report(c.clone(), interval, timeout, done.clone())
    });
    match ctx.mode {
        Mode::Realtime => run_realtime(&ctx, t0, &mut feeder, &ports),
        Mode::Lockstep => run_lockstep(&ctx, &mut feeder, &ports),
    }
    drop(rt);
    receiver.finish();
    done.store(true, Relaxed);
    if let Some(r) = reporter {
        let _ = r.join();
    }
    write_totals(&ctx, &feeder);
    end(&ctx, &launcher_stop)
}

/// The heave source task of the run, and a real unit's receiver thread (none without one).
fn start_feeder(
    ctx: &Ctx,
    truth: Option<HeaveGenerator>,
    t0: u64,
    launcher_stop: &Arc<AtomicBool>,
) -> Result<(Feeder, mru::ReceiverThread)> {
    let (sensor, receiver) = match &ctx.run.mru {
        Some(cfg) => start_unit(ctx, cfg, t0, launcher_stop)?,
        None => (
            Sensor::modelled_or_ideal(ctx.run.measurement.as_ref(), TICK_S),
            mru::ReceiverThread::none(),
        ),
    };
    let arm = ctx.run.mru.as_ref().and_then(|m| m.lever_arm.clone());
    if let Some(a) = &arm {
        ahc_log::info!(
            "the unit's heave is taken from its mounting ({:?}) to the sheave ({:?}), ship frame, m",
            [a.mru.x_m, a.mru.y_m, a.mru.z_m],
            [a.sheave.x_m, a.sheave.y_m, a.sheave.z_m]
        );
    }
    let feeder = Feeder {
        source: HeaveSource::new(truth, sensor, TICK_S)?.with_lever_arm(arm),
        delay_s: ctx.run.mru.as_ref().map_or(0.0, |m| m.estimator.delay_s()),
        slews: [0; 2],
    };
    Ok((feeder, receiver))
}

/// After the run: with telegrams on stdin, until its reader sees the launcher's STOP (it raises
/// `launcher_stop`); else the usual linger.
fn end(ctx: &Ctx, launcher_stop: &AtomicBool) -> Result<()> {
    if matches!(
        ctx.run.mru.as_ref().map(|m| &m.source),
        Some(ahc_config::MruSource::Stdin)
    ) {
        while !launcher_stop.load(Relaxed) && !ctx.stop.is_set() {
            std::thread::sleep(std::time::Duration::from_millis(10));
        }
        ctx.finished()?;
    } else {
        ctx.linger()?;
    }
    Ok(())
}

/// Starts a real unit's source (`[mru]`) and says where its heave comes from.
fn start_unit(
    ctx: &Ctx,
    cfg: &MruConfig,
    t0: u64,
    launcher_stop: &Arc<AtomicBool>,
) -> Result<(Sensor<mru::Ring>, mru::ReceiverThread)> {
    let log = match cfg.source {
        ahc_config::MruSource::File { .. } => None,
        _ => open_log(ctx, t0, &describe_source(&cfg.source)),
    };
    let rt_core = ctx.placement.as_ref().and_then(|p| p.rt.as_ref()?.core);
    let m = mru::start(
        cfg,
        t0,
        ctx.stop.clone(),
        launcher_stop.clone(),
        log,
        rt_core,
    )
    .context("starting the MRU source")?;
    ahc_log::info!(
        "heave from {}; {}; invalid after {} s without a telegram; {}",
        describe_source(&cfg.source),
        describe_estimator(&cfg.estimator),
        cfg.resample.timeout_s,
        if ctx.run.truth.is_some() {
            "the record is the truth the run is scored against"
        } else {
            "no true heave (a live unit): the run is scored against what the unit measured"
        }
    );
    Ok(m)
}

/// `mru.log` in the run folder, for a live unit: every telegram with its arrival, replayable by
/// `[mru] source = "file"`. A folder that cannot be written is said and the run goes on unlogged.
fn open_log(ctx: &Ctx, t0_ns: u64, what: &str) -> Option<ahc_mru::log::TelegramLog<std::fs::File>> {
    let path = ctx.out.join("mru.log");
    // The wall-clock time of tick 0: now, less the monotonic time since it.
    let epoch_now_us = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_micros() as i64);
    let t0_epoch_us = epoch_now_us - (now_ns() as i64 - t0_ns as i64) / 1000;
    let log = std::fs::create_dir_all(&ctx.out)
        .and_then(|()| std::fs::File::create(&path))
        .and_then(|f| {
            ahc_mru::log::TelegramLog::new(f, t0_epoch_us, &format!("telegrams from {what}"))
        });
    match log {
        Ok(l) => Some(l),
        Err(e) => {
            ahc_log::warn!("{}: {e}: the telegrams are not logged", path.display());
            None
        }
    }
}

/// Realtime: heave(k) at phase 0 of tick k. Deadline: the feeder's phase of each 1 ms tick.
fn run_realtime(ctx: &Ctx, t0: u64, feeder: &mut Feeder, ports: &Ports) {
    let phase_ns = ctx.phase_ns();
    let mut clock = Periodic::new(t0, TICK_NS, phase_ns);
    let mut produced = 0u64;
    while !ctx.stop.is_set() {
        let wake = clock.wait();
        if wake.k >= ctx.ticks {
            break;
        }
        // Ticks a late wake-up skipped are computed and published too, in order: the heave stays
        // on time and every tick's sample reaches the record (readers take the newest).
        feeder.take_slews(&ports.sheave);
        while produced <= wake.k {
            publish(&feeder.sample(produced), &ports.heave, ports.truth.as_ref());
            produced += 1;
        }
    }
}

/// Lockstep: as fast as the monitor records, at most `LOCKSTEP_WINDOW` ticks ahead of it.
fn run_lockstep(ctx: &Ctx, feeder: &mut Feeder, ports: &Ports) {
    let mut recorded: i64 = -1;
    for k in 0..ctx.ticks {
        while k as i64 > recorded + LOCKSTEP_WINDOW as i64 {
            if let Some(p) = latest(&ports.progress) {
                recorded = p.seq as i64;
            } else {
                std::thread::yield_now();
            }
            if ctx.stop.is_set() {
                return;
            }
        }
        feeder.take_slews(&ports.sheave);
        publish(&feeder.sample(k), &ports.heave, ports.truth.as_ref());
    }
}

/// `mru.json`: the signal path's counts by kind (a real or a modelled unit), written then renamed.
fn write_totals(ctx: &Ctx, feeder: &Feeder) {
    if feeder.slews != [0; 2] {
        let [taken, refused] = feeder.slews;
        ahc_log::info!("sheave slews asked for by ahc ctl: {taken} taken, {refused} refused");
    }
    let Some(c) = feeder.source.counters() else {
        return;
    };
    let delay_s = feeder.delay_s;
    ahc_log::info!("{}", mru::totals(c));
    let (tmp, dst) = (ctx.out.join("mru.json.tmp"), ctx.out.join("mru.json"));
    if let Err(e) = std::fs::create_dir_all(&ctx.out)
        .and_then(|_| std::fs::write(&tmp, mru::totals_json(c, delay_s)))
        .and_then(|_| std::fs::rename(&tmp, &dst))
    {
        ahc_log::warn!("{}: {e}", dst.display());
    }
}

fn describe_estimator(e: &ahc_mru::chain::EstimatorConfig) -> String {
    use ahc_mru::chain::EstimatorConfig;
    match e {
        EstimatorConfig::Kalman(k) => format!(
            "Kalman estimate of the heave now (no stated delay; unit latency {} s compensated)",
            k.latency_s
        ),
        EstimatorConfig::Oscillators(k, w) => format!(
            "Kalman estimate of the heave now (unit latency {} s compensated), and a wave model of {} \
             oscillators for the heave ahead",
            k.latency_s, w.components
        ),
        EstimatorConfig::Lowpass(r) => format!(
            "published {:.3} s behind the ship (holdback {} s + low-pass {:.3} s - lead {} s)",
            r.delay_s(),
            r.holdback_s,
            r.filter_delay_s(),
            r.lead_s
        ),
    }
}

fn describe_source(s: &ahc_config::MruSource) -> String {
    match s {
        ahc_config::MruSource::Udp(a) => format!("UDP {a}"),
        ahc_config::MruSource::File { path, replay } => format!(
            "the recording {} ({:.0} s, {} lines)",
            path.display(),
            replay.duration_s,
            replay.lines.len()
        ),
        ahc_config::MruSource::Stdin => "standard input".into(),
    }
}

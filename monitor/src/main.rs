//! monitor: subscribes to every topic, assembles one row per tick (heave(k), truth(k) where the
//! group has a truth, plant(k), command(k), telemetry(k)), scores it with the same recorder as
//! `ahc sim` (`ahc_record`), records HDR histograms of the controller's timing, and writes the run
//! folder: `summary.json` (the core's keys plus `timing` and `group`), `trace.csv`, `plot.svg`,
//! `<metric>.hlog`, `<metric>.hgrm`, `<metric>.hdr` (the whole-run histogram, V2 encoded).
//!
//! Live: every second (realtime mode) it prints ζ and Δmax over the last 10 s (against the true
//! heave, and against the measured one where they differ), the active controller and the wake-up
//! lateness so far; the same windows go into `summary.json`.
//!
//! Soft real-time: it drains its subscriptions every 10 ms in realtime mode (buffers hold 256
//! samples) and does its file I/O there; in lockstep it consumes samples in order and tells the
//! feeder how far it got, so nothing is ever dropped and the trace equals `ahc sim`'s bit for bit.

mod live;
mod record;
mod rows;
mod ticklog;
mod timing;

use ahc_config::{Mode, ProcessName};
use ahc_ipc::{Group, Member, Pub, send};
use ahc_msg::Progress;
use ahc_node::{Context, ProcessArgs, TICK_S};
use ahc_report::record::Status;
use ahc_rt::now_ns;
use anyhow::{Context as _, Result};
use clap::Parser;
use record::{End, GroupRecord};
use rows::{Streams, Subs};
use std::time::Duration;

#[derive(Parser)]
#[command(name = "monitor", about = "AHC: records the run")]
struct Args {
    #[command(flatten)]
    p: ProcessArgs,
}

/// The record on disk is at most this old: trace rows flushed and `status.json` rewritten, ns.
const FLUSH_NS: u64 = 1_000_000_000;
/// Realtime: a row is given up once the streams are this many ticks past it.
const GIVE_UP_TICKS: u64 = 200;
/// Realtime: the streams count as quiet (the run's end) after this long without a sample, ns.
const QUIET_NS: u64 = 200_000_000;
/// The monitor stops after this long without any sample (the group is gone), ns.
const IDLE_NS: u64 = 2_000_000_000;

fn main() -> Result<()> {
    let args = Args::parse();
    let ctx: Context = Context::new("monitor", &args.p)?;
    std::fs::create_dir_all(&ctx.out).with_context(|| format!("creating {}", ctx.out.display()))?;
    // Room for how the run ended, kept from the start: a disk that fills up meanwhile still
    // gets its summary (`complete: false`, the record error), in place of the placeholder.
    ahc_report::reserve(&ctx.out.join("summary.json"), ahc_report::SUMMARY_RESERVE)?;
    ahc_report::reserve(&ctx.out.join("status.json"), ahc_report::STATUS_RESERVE)?;
    let creating = ctx.watchdog("creating the iceoryx2 node and services");
    let group = Group::join(&ctx.prefix, ProcessName::Monitor.as_str())?;
    let mut member = Member::new(&group, ProcessName::Monitor);
    let subs = subscribe(&mut member, ctx.run.truth.is_some())?;
    let progress = member.publisher::<Progress>()?;
    let live = live::LivePorts::new(&mut member)?;
    drop(creating);
    let t0_ns = ctx.handshake(|| member.connected(), || member.describe())?;
    let wall0 = std::time::Instant::now();
    let epoch0 = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64());

    let mut streams = Streams::new(ctx.run.truth.is_some());
    let mut rec = GroupRecord::new(&ctx)?;
    let ports = Ports {
        subs: &subs,
        progress: &progress,
        live: &live,
    };
    let end = record_rows(&ctx, &ports, &mut streams, &mut rec)?;
    let wall = wall0.elapsed().as_secs_f64();
    let complete = end.k >= ctx.ticks;
    rec.finish(&ctx, &streams, &end, wall, epoch0, t0_ns)?;
    ahc_report::write_reserved(
        &ctx.out.join("status.json"),
        Status::finished(complete).to_json().as_bytes(),
    )?;
    if !complete {
        ahc_log::warn!("run incomplete: {} of {} ticks recorded", end.k, ctx.ticks);
    }
    // Stopped by a signal before the end: the record is written, and the launcher must know the
    // group is no longer recorded (an error status stops the group by its policy).
    ctx.finished()?;
    Ok(())
}

/// The topics the monitor reads (the truth only where the group knows the true heave: a
/// modelled or replayed unit).
fn subscribe(m: &mut Member, truth: bool) -> Result<Subs, ahc_ipc::IpcError> {
    Ok(Subs {
        heave: m.subscriber()?,
        truth: truth.then(|| m.subscriber()).transpose()?,
        plant: m.subscriber()?,
        command: m.subscriber()?,
        telemetry: m.subscriber()?,
    })
}

/// What the recording loop reads and writes on the group.
struct Ports<'a> {
    subs: &'a Subs,
    progress: &'a Pub<Progress>,
    live: &'a live::LivePorts,
}

/// Row `s` into the record, and out to the live topics (`rows`: recorded and given up so far).
fn record_row(
    rec: &mut GroupRecord,
    live: &live::LivePorts,
    streams: &Streams,
    s: &rows::TickSamples,
    rows: (u64, u64),
) -> Result<()> {
    let (row, window) = rec.push(s)?;
    live.row(&row, s);
    if let Some(w) = window {
        live.window(rec.window_summary(&w, streams, rows));
    }
    Ok(())
}

/// Records every complete row, in order, until the run ends, the group stops or goes silent.
/// Realtime: a row that cannot complete (an overrun skipped a sample) is given up as missing.
fn record_rows(
    ctx: &Context,
    ports: &Ports,
    streams: &mut Streams,
    rec: &mut GroupRecord,
) -> Result<End> {
    let realtime = ctx.mode == Mode::Realtime;
    let mut at = End {
        k: 0,
        missing: 0,
        held: 0,
    };
    let mut prev: Option<rows::TickSamples> = None;
    let mut last_activity = now_ns();
    let mut next_flush = now_ns() + FLUSH_NS;
    loop {
        let got = streams.drain(ports.subs);
        if got {
            last_activity = now_ns();
        }
        let quiet = now_ns().saturating_sub(last_activity) > QUIET_NS;
        let k_before = at.k;
        take_rows(ctx, ports, streams, rec, (&mut at, &mut prev), quiet)?;
        if now_ns() >= next_flush {
            // A SIGKILL of anyone, this process included, loses at most the last second.
            next_flush = now_ns() + FLUSH_NS;
            rec.flush();
            // A status that cannot be written is not a reason to stop recording.
            let _ = write_status(ctx, streams, rec, at.k, at.missing);
        }
        // Every 10 ms in realtime, every row in lockstep: the feeder's back-pressure there, the
        // launcher's heartbeat of this process.
        if at.k > k_before || realtime {
            let p = Progress {
                seq: at.k.saturating_sub(1),
                t_ns: now_ns(),
            };
            send(ports.progress, p);
        }
        if realtime && quiet && peers_done(ctx, streams, at.k) {
            // Ticks at the very end that an overrun skipped are missing rows, not a lost run.
            at.missing += ctx.ticks - at.k;
            at.k = ctx.ticks;
        }
        let done = at.k >= ctx.ticks && (streams.plant.get(ctx.ticks).is_some() || realtime);
        if done || ctx.stop.is_set() || now_ns().saturating_sub(last_activity) > IDLE_NS {
            return Ok(at);
        }
        if realtime {
            std::thread::sleep(Duration::from_millis(10));
        } else if !got {
            std::thread::yield_now();
        }
    }
}

/// Rows from `at.k` on, as far as the streams have them. Realtime: a row is given up once the
/// streams are well past it, or once they have gone quiet (the end of the run: no newer sample
/// will come to fill it); a tick the controller skipped (in lockstep: one the run's faults stall
/// it) is a row with the command the drive held, only a tick without heave or plant is a hole.
fn take_rows(
    ctx: &Context,
    ports: &Ports,
    streams: &Streams,
    rec: &mut GroupRecord,
    (at, prev): (&mut End, &mut Option<rows::TickSamples>),
    quiet: bool,
) -> Result<()> {
    let realtime = ctx.mode == Mode::Realtime;
    while at.k < ctx.ticks {
        // In lockstep a row waits for the current the drive applied (plant(k + 1)): with faults
        // it is not the command's (the plant's last tick has none after it).
        if !realtime && at.k + 1 < ctx.ticks && !streams.applied_known(at.k) {
            break;
        }
        let recorded = (at.k - at.missing, at.missing);
        match streams.row(at.k) {
            Some(s) => {
                record_row(rec, ports.live, streams, &s, recorded)?;
                *prev = Some(s);
            }
            None => {
                let newest = streams.newest().unwrap_or(0);
                let given_up =
                    realtime && (newest > at.k + GIVE_UP_TICKS || (quiet && newest >= at.k));
                // In lockstep a tick the run's faults stall the controller has no command.
                let stalled = ahc_task::fault::at(&ctx.run.faults, at.k).controller_stalled;
                if !(given_up || stalled) {
                    break;
                }
                match prev.as_ref().and_then(|p| streams.row_held(at.k, p)) {
                    Some(s) => {
                        record_row(rec, ports.live, streams, &s, recorded)?;
                        at.held += 1;
                    }
                    // (Its heave and plant samples are on their way.)
                    None if !given_up => break,
                    None => at.missing += 1,
                }
            }
        }
        at.k += 1;
    }
    Ok(())
}

/// The peers ran to the planned end (the plant's last sample is there) and nothing newer than
/// row `k` will come.
fn peers_done(ctx: &Context, streams: &Streams, k: u64) -> bool {
    k < ctx.ticks
        && streams
            .plant
            .newest
            .is_some_and(|n| n + ahc_ipc::LOCKSTEP_WINDOW >= ctx.ticks)
        && streams.newest().is_some_and(|n| n < k)
}

/// `status.json` while the run goes on.
fn write_status(
    ctx: &Context,
    streams: &Streams,
    rec: &GroupRecord,
    k: u64,
    missing: u64,
) -> Result<()> {
    let status = Status {
        complete: false,
        state: "running".into(),
        ticks_planned: Some(ctx.ticks),
        rows_recorded: Some(k - missing),
        rows_missing: Some(missing),
        t_s: Some(k as f64 * TICK_S),
        last_window: rec.window_list.last().map(Into::into),
        controller_safe_state_episodes: Some(streams.safe.list.clone()),
        plant_brake_episodes: Some(streams.brake.list.clone()),
        last_seq: Some(streams.last_seq()),
    };
    ahc_report::write_reserved(&ctx.out.join("status.json"), status.to_json().as_bytes())?;
    Ok(())
}

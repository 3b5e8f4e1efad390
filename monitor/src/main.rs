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
mod timing;

use ahc_config::Mode;
use ahc_ipc::{Group, Pub, connected, describe, send};
use ahc_msg::{HeaveSample, PlantSample, Progress, Telemetry, TruthSample, ValveCommand};
use ahc_node::{Context, ProcessArgs, TICK_S};
use ahc_report::write_atomic;
use ahc_rt::now_ns;
use anyhow::{Context as _, Result};
use clap::Parser;
use record::GroupRecord;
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
    let ctx = Context::new("monitor", &args.p)?;
    std::fs::create_dir_all(&ctx.out).with_context(|| format!("creating {}", ctx.out.display()))?;

    let creating = ctx.watchdog("creating the iceoryx2 node and services");
    let group = Group::join(&ctx.prefix, "monitor")?;
    let (hs, ps, cs, ts, gs) = (
        group.service::<HeaveSample>()?,
        group.service::<PlantSample>()?,
        group.service::<ValveCommand>()?,
        group.service::<Telemetry>()?,
        group.service::<Progress>()?,
    );
    let truth_svc = match ctx.run.truth {
        Some(_) => Some(group.service::<TruthSample>()?),
        None => None,
    };
    let subs = Subs {
        heave: group.subscriber(&hs)?,
        truth: truth_svc
            .as_ref()
            .map(|s| group.subscriber(s))
            .transpose()?,
        plant: group.subscriber(&ps)?,
        command: group.subscriber(&cs)?,
        telemetry: group.subscriber(&ts)?,
    };
    let progress = group.publisher(&gs)?;
    let live = live::LivePorts::new(&group)?;
    drop(creating);
    let t0_ns = ctx.handshake(
        || {
            connected(&hs)
                && connected(&ps)
                && connected(&cs)
                && connected(&ts)
                && connected(&gs)
                && truth_svc.as_ref().is_none_or(connected)
        },
        || {
            let mut d = [
                describe(&hs),
                describe(&ps),
                describe(&cs),
                describe(&ts),
                describe(&gs),
            ]
            .to_vec();
            d.push(truth_svc.as_ref().map_or("no truth topic".into(), describe));
            d.join("; ")
        },
    )?;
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
    let brake_first = streams.brake.list.first().and_then(|e| e[0]);
    let safe_first = streams.safe.list.first().and_then(|e| e[0]);
    let mut g = serde_json::Map::new();
    for (key, v) in [
        ("mode", serde_json::json!(mode_name(ctx.mode))),
        ("prefix", ctx.prefix.clone().into()),
        ("complete", complete.into()),
        ("ticks_planned", ctx.ticks.into()),
        ("rows_recorded", (end.k - end.missing).into()),
        ("rows_missing", end.missing.into()),
        ("rows_command_held", end.held.into()),
        ("samples_received", streams.received_json()),
        ("t0_ns", t0_ns.into()),
        ("truth_known", ctx.run.truth.is_some().into()),
        ("controller_safe_state_tick", safe_first.into()),
        (
            "controller_safe_state_episodes",
            serde_json::json!(streams.safe.list),
        ),
        (
            "controller_safe_state_episode_count",
            streams.safe.count.into(),
        ),
        (
            "plant_brake_episodes",
            serde_json::json!(streams.brake.list),
        ),
        ("plant_brake_episode_count", streams.brake.count.into()),
        ("plant_brake_tick", brake_first.into()),
        ("last_seq", streams.last_seq_json()),
    ] {
        g.insert(key.into(), v);
    }
    rec.finish(&ctx, &streams, end.k, wall, epoch0, g)?;
    write_atomic(
        &ctx.out.join("status.json"),
        serde_json::json!({ "complete": complete, "state": "finished" })
            .to_string()
            .as_bytes(),
    )?;
    if !complete {
        ahc_log::warn!("run incomplete: {} of {} ticks recorded", end.k, ctx.ticks);
    }
    Ok(())
}

fn mode_name(m: Mode) -> &'static str {
    match m {
        Mode::Realtime => "realtime",
        Mode::Lockstep => "lockstep",
    }
}

/// Where the recording stopped: ticks assembled (`k`), of which `missing` were given up and
/// `held` recorded with the command the drive held (the controller skipped them).
struct End {
    k: u64,
    missing: u64,
    held: u64,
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
    let (subs, progress) = (ports.subs, ports.progress);
    let realtime = ctx.mode == Mode::Realtime;
    let (mut k, mut missing, mut held) = (0u64, 0u64, 0u64);
    let mut prev: Option<rows::TickSamples> = None;
    let mut last_activity = now_ns();
    let mut next_flush = now_ns() + FLUSH_NS;
    loop {
        let got = streams.drain(subs);
        if got {
            last_activity = now_ns();
        }
        let quiet = now_ns().saturating_sub(last_activity) > QUIET_NS;
        let mut advanced = false;
        while k < ctx.ticks {
            match streams.row(k) {
                Some(s) => {
                    record_row(rec, ports.live, streams, &s, (k - missing, missing))?;
                    prev = Some(s);
                }
                None => {
                    // Realtime: give up on a row once the streams are well past it, or once they
                    // have gone quiet (the end of the run: no newer sample will come to fill it).
                    let newest = streams.newest().unwrap_or(0);
                    if !(realtime && (newest > k + GIVE_UP_TICKS || (quiet && newest >= k))) {
                        break;
                    }
                    // A tick the controller skipped is a row with the command the drive held;
                    // only a tick without heave or plant is a hole.
                    match prev.as_ref().and_then(|p| streams.row_held(k, p)) {
                        Some(s) => {
                            record_row(rec, ports.live, streams, &s, (k - missing, missing))?;
                            held += 1;
                        }
                        None => missing += 1,
                    }
                }
            }
            k += 1;
            advanced = true;
        }
        if now_ns() >= next_flush {
            // A SIGKILL of anyone, this process included, loses at most the last second.
            next_flush = now_ns() + FLUSH_NS;
            rec.flush();
            // A status that cannot be written is not a reason to stop recording.
            let _ = write_status(ctx, streams, rec, k, missing);
        }
        // Every 10 ms in realtime, every row in lockstep: the feeder's back-pressure there, the
        // launcher's heartbeat of this process.
        if advanced || realtime {
            let p = Progress {
                seq: k.saturating_sub(1),
                t_ns: now_ns(),
            };
            send(progress, p);
        }
        // Realtime: the peers ran to the planned end (the plant's last sample is there) and went
        // quiet; ticks at the very end that an overrun skipped are missing rows, not a lost run.
        if realtime
            && quiet
            && k < ctx.ticks
            && streams
                .plant
                .newest
                .is_some_and(|n| n + ahc_ipc::LOCKSTEP_WINDOW >= ctx.ticks)
            && streams.newest().is_some_and(|n| n < k)
        {
            missing += ctx.ticks - k;
            k = ctx.ticks;
        }
        let done = k >= ctx.ticks && (streams.plant.get(ctx.ticks).is_some() || realtime);
        if done || ctx.stop.is_set() || now_ns().saturating_sub(last_activity) > IDLE_NS {
            return Ok(End { k, missing, held });
        }
        if realtime {
            std::thread::sleep(Duration::from_millis(10));
        } else if !got {
            std::thread::yield_now();
        }
    }
}

/// `status.json` while the run goes on.
fn write_status(
    ctx: &Context,
    streams: &Streams,
    rec: &GroupRecord,
    k: u64,
    missing: u64,
) -> Result<()> {
    let status = serde_json::json!({
        "complete": false,
        "state": "running",
        "ticks_planned": ctx.ticks,
        "rows_recorded": k - missing,
        "rows_missing": missing,
        "t_s": k as f64 * TICK_S,
        "last_window": rec.window_list.last().map(record::window_json),
        "controller_safe_state_episodes": streams.safe.list,
        "plant_brake_episodes": streams.brake.list,
        "last_seq": streams.last_seq_json(),
    });
    write_atomic(&ctx.out.join("status.json"), status.to_string().as_bytes())?;
    Ok(())
}

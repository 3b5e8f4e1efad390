//! monitor: subscribes to every topic, assembles one row per tick (heave(k), plant(k), command(k),
//! telemetry(k)), computes the compensation metrics with the same accumulator as `ahc sim`, records
//! HDR histograms of the controller's timing, and writes the run folder: `summary.json` (the core's
//! keys plus `timing` and `group`), `trace.csv`, `plot.svg`, `<metric>.hlog`, `<metric>.hgrm`, `<metric>.hdr` (the whole-run histogram, V2 encoded).
//!
//! Live: every second (realtime mode) it prints ζ and Δmax over the last 10 s, the active
//! controller and the wake-up lateness so far; the same windows go into `summary.json`.
//!
//! Soft real-time: it drains its subscriptions every 10 ms in realtime mode (buffers hold 256
//! samples) and does its file I/O there; in lockstep it consumes samples in order and tells the
//! feeder how far it got, so nothing is ever dropped and the trace equals `ahc sim`'s bit for bit.

mod timing;

use ahc_config::Mode;
use ahc_ipc::{Group, connected, describe, send};
use ahc_metrics::{CompensationAccumulator, step_info};
use ahc_msg::{HeaveSample, PlantSample, Progress, Telemetry, ValveCommand};
use ahc_node::{Context, HasSeq, ProcessArgs, TICK_S};
use ahc_report::{SummaryJson, TraceWriter, write_atomic};
use ahc_rt::now_ns;
use ahc_sim::{Summary, TraceRow};
use anyhow::{Context as _, Result};
use clap::Parser;
use std::time::Duration;
use timing::Metric;

#[derive(Parser)]
#[command(name = "monitor", about = "AHC: records the run")]
struct Args {
    #[command(flatten)]
    p: ProcessArgs,
}

/// Samples by tick, for assembling rows out of four streams.
struct Ring<T> {
    slots: Vec<Option<T>>,
    newest: Option<u64>,
    received: u64,
}

const RING: usize = 4096;
/// Safe-state and brake episodes listed in the summary (the first ones; the count is separate).
const MAX_EPISODES: usize = 100;
/// Points per curve kept for the plot (60 000: a 10-minute run at every 10th tick).
const PLOT_POINTS: usize = 60_000;
/// The record on disk is at most this old: trace rows flushed and `status.json` rewritten, ns.
const FLUSH_NS: u64 = 1_000_000_000;

impl<T: Copy + HasSeq> Ring<T> {
    fn new() -> Self {
        Self {
            slots: vec![None; RING],
            newest: None,
            received: 0,
        }
    }
    fn put(&mut self, v: T) {
        let s = v.seq();
        self.slots[(s as usize) % RING] = Some(v);
        self.newest = Some(self.newest.map_or(s, |n| n.max(s)));
        self.received += 1;
    }
    fn get(&self, k: u64) -> Option<T> {
        self.slots[(k as usize) % RING].filter(|v| v.seq() == k)
    }
    /// Takes every sample waiting on `sub`, each also shown to `see` (in arrival order).
    fn drain(&mut self, sub: &ahc_ipc::Sub<T>, mut see: impl FnMut(&T)) -> bool
    where
        T: ahc_ipc::Topic,
    {
        let mut any = false;
        while let Some(v) = ahc_ipc::next(sub) {
            see(&v);
            self.put(v);
            any = true;
        }
        any
    }
}

/// On/off episodes of a flag carried by every sample of a topic (the controller's safe state, the
/// plant's brake): `[first tick on, first tick off again]`, the first [`MAX_EPISODES`] of them.
#[derive(Default)]
struct Episodes {
    list: Vec<[Option<u64>; 2]>,
    on: bool,
    count: u64,
}

impl Episodes {
    fn see(&mut self, on: bool, seq: u64) {
        if on && !self.on {
            self.count += 1;
            if self.list.len() < MAX_EPISODES {
                self.list.push([Some(seq), None]);
            }
        } else if !on
            && self.on
            && let Some(e) = self.list.last_mut()
            && e[1].is_none()
        {
            e[1] = Some(seq);
        }
        self.on = on;
    }
}

fn main() -> Result<()> {
    let args = Args::parse();
    let ctx = Context::new("monitor", &args.p)?;
    let run = &ctx.run;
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
    let (h_sub, p_sub, c_sub, t_sub) = (
        group.subscriber(&hs)?,
        group.subscriber(&ps)?,
        group.subscriber(&cs)?,
        group.subscriber(&ts)?,
    );
    let progress = group.publisher(&gs)?;
    drop(creating);
    let t0_ns = ctx.handshake(
        || connected(&hs) && connected(&ps) && connected(&cs) && connected(&ts) && connected(&gs),
        || {
            [
                describe(&hs),
                describe(&ps),
                describe(&cs),
                describe(&ts),
                describe(&gs),
            ]
            .join("; ")
        },
    )?;
    let wall0 = std::time::Instant::now();
    let epoch0 = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64());

    let (mut rh, mut rp, mut rc, mut rt) = (
        Ring::<HeaveSample>::new(),
        Ring::<PlantSample>::new(),
        Ring::<ValveCommand>::new(),
        Ring::<Telemetry>::new(),
    );
    let mut trace = TraceWriter::create(&ctx.out)?;
    let mut acc = CompensationAccumulator::new(run.scenario.eval_start_s);
    let step_at = run.scenario.step_at_s;
    let (mut st_t, mut st_y) = (Vec::new(), Vec::new());
    let (mut plot_h, mut plot_p, mut plot_l) = (
        Vec::with_capacity(PLOT_POINTS),
        Vec::with_capacity(PLOT_POINTS),
        Vec::with_capacity(PLOT_POINTS),
    );
    let mut plot_stride = 10u64;
    let mut metrics = [
        Metric::new("wake_lateness"),
        Metric::new("period"),
        Metric::new("compute"),
        Metric::new("sensor_to_actuator"),
        Metric::new("heave_age"),
        Metric::new("plant_age"),
    ];
    let i_max = run.plant.params().i_max_a;
    let (mut valve_peak, mut saturated) = (0.0f64, 0u64);
    let (mut over_500us, mut missing_rows) = (0u64, 0u64);
    let mut last_tel: Option<Telemetry> = None;
    // Ticks by heave quality (good, degraded, invalid), the first invalid one, the last sample.
    let mut heave_quality = [0u64; 3];
    let mut heave_invalid_tick: Option<u64> = None;
    let mut heave_usable_last: Option<u64> = None;
    let mut last_heave: Option<HeaveSample> = None;
    let mut plant_brake_tick: Option<u64> = None;
    let mut controller_safe_tick: Option<u64> = None;
    let (mut safe_eps, mut brake_eps) = (Episodes::default(), Episodes::default());
    let mut next_flush = now_ns() + FLUSH_NS;
    // Controller changes as the telemetry reports them, and ζ / Δmax per controller segment.
    let names: Vec<String> = run.bank.iter().map(|c| c.name.clone()).collect();
    let name = |i: u32| {
        names
            .get(i as usize)
            .cloned()
            .unwrap_or_else(|| format!("#{i}"))
    };
    let mut changes_seen = 0u64;
    let mut events: Vec<serde_json::Value> = Vec::new();
    let mut segments: Vec<(u64, String, CompensationAccumulator)> = vec![(
        0,
        name(0),
        CompensationAccumulator::new(run.scenario.eval_start_s),
    )];
    // Live figures: ζ and Δmax over the last WINDOW_S seconds, from one accumulator per second.
    const WINDOW_S: usize = 10;
    let mut seconds: std::collections::VecDeque<(f64, f64, f64)> =
        std::collections::VecDeque::with_capacity(WINDOW_S + 1);
    let (mut sec_l2, mut sec_h2, mut sec_max) = (0.0f64, 0.0f64, 0.0f64);
    // (t_end_s, window_s, ζ, Δmax m) per second; JSON only when written.
    let mut windows: Vec<(f64, usize, f64, f64)> = Vec::new();
    let window_json = |w: &(f64, usize, f64, f64)| serde_json::json!({ "t_end_s": w.0, "window_s": w.1, "zeta": w.2, "delta_max_m": w.3 });
    let mut k = 0u64;
    let mut last_activity = now_ns();
    let idle_limit_ns: u64 = 2_000_000_000;

    loop {
        let got = rh.drain(&h_sub, |_| {})
            | rp.drain(&p_sub, |p| brake_eps.see(p.brake != 0, p.seq))
            | rc.drain(&c_sub, |_| {})
            | rt.drain(&t_sub, |t| safe_eps.see(t.safe_state != 0, t.seq));
        if got {
            last_activity = now_ns();
        }
        // Emit every complete row, in order.
        let mut advanced = false;
        while k < ctx.ticks {
            let (h, p, c, t) = (rh.get(k), rp.get(k), rc.get(k), rt.get(k));
            let (Some(h), Some(p), Some(c), Some(t)) = (h, p, c, t) else {
                // Realtime: give up on a row once the stream is 200 ticks past it.
                let newest = [rh.newest, rp.newest]
                    .into_iter()
                    .flatten()
                    .max()
                    .unwrap_or(0);
                // Realtime: give up on a row once the streams are 200 ticks past it, or once they
                // have gone quiet (the end of the run: no newer sample will come to fill it).
                let quiet = now_ns().saturating_sub(last_activity) > 200_000_000;
                if ctx.mode == Mode::Realtime && (newest > k + 200 || (quiet && newest >= k)) {
                    missing_rows += 1;
                    k += 1;
                    continue;
                }
                break;
            };
            let row = TraceRow {
                t_s: k as f64 * TICK_S,
                heave_m: h.heave_m,
                heave_measured_m: h.heave_m,
                load_m: h.heave_m - p.payout_m,
                payout_m: p.payout_m,
                piston_m: p.piston_m,
                winch_speed_rad_s: p.winch_speed_rad_s,
                pressure_pa: p.pressure_pa,
                tension_n: p.tension_n,
                valve_a: c.valve_a,
                winch_speed_ref_rad_s: c.winch_speed_ref_rad_s,
                piston_ref_m: c.piston_ref_m,
                hydraulic_power_w: p.hydraulic_power_w,
            };
            trace.row(&row)?;
            acc.push(row.t_s, row.heave_m, row.load_m);
            let q = (h.quality as usize).min(2);
            heave_quality[q] += 1;
            if q == 2 && heave_invalid_tick.is_none() {
                heave_invalid_tick = Some(k);
            }
            if q != 2 {
                heave_usable_last = Some(k);
            }
            last_heave = Some(h);
            if t.changes > changes_seen {
                changes_seen = t.changes;
                let kind = if t.last_change_kind == ahc_msg::ChangeKind::Retune as u32 {
                    "retune"
                } else {
                    "switch"
                };
                let who = if t.last_requester == ahc_msg::Requester::Operator as u32 {
                    "operator"
                } else {
                    "schedule"
                };
                events.push(serde_json::json!({
                    "tick": t.last_change_tick,
                    "t_s": t.last_change_tick as f64 * TICK_S,
                    "kind": kind,
                    "from": name(t.last_change_from),
                    "to": if kind == "retune" { name(t.last_change_from) } else { name(t.active_controller) },
                    "requester": who,
                    "valve_bump_a": t.last_bump_a,
                }));
                segments.push((
                    k,
                    name(t.active_controller),
                    CompensationAccumulator::new(run.scenario.eval_start_s),
                ));
            }
            if let Some(seg) = segments.last_mut() {
                seg.2.push(row.t_s, row.heave_m, row.load_m);
            }
            sec_l2 += row.load_m * row.load_m;
            sec_h2 += row.heave_m * row.heave_m;
            sec_max = sec_max.max(row.load_m.abs());
            if (k + 1).is_multiple_of(1000) {
                seconds.push_back((sec_l2, sec_h2, sec_max));
                if seconds.len() > WINDOW_S {
                    seconds.pop_front();
                }
                (sec_l2, sec_h2, sec_max) = (0.0, 0.0, 0.0);
                let (l2, h2, mx) = seconds.iter().fold((0.0, 0.0, 0.0f64), |a, s| {
                    (a.0 + s.0, a.1 + s.1, a.2.max(s.2))
                });
                let zeta = if h2 > 0.0 {
                    1.0 - (l2 / h2).sqrt()
                } else {
                    f64::NAN
                };
                let t_end = (k + 1) as f64 * TICK_S;
                windows.push((t_end, seconds.len(), zeta, mx));
                if ctx.mode == Mode::Realtime {
                    let late = &metrics[0].total;
                    println!(
                        "t = {t_end:5.0} s  ζ({} s) = {:6.2} %  Δmax({} s) = {:.4} m  controller: {}  lateness p99 {:.0} µs (run)  safe state: {}",
                        seconds.len(),
                        100.0 * zeta,
                        seconds.len(),
                        mx,
                        name(t.active_controller),
                        late.value_at_quantile(0.99) as f64 / 1000.0,
                        if t.safe_state != 0 { "YES" } else { "no" }
                    );
                }
            }
            if step_at.is_some() {
                st_t.push(row.t_s);
                st_y.push(row.payout_m);
            }
            if k.is_multiple_of(plot_stride) {
                plot_h.push((row.t_s, row.heave_m));
                plot_p.push((row.t_s, row.payout_m));
                plot_l.push((row.t_s, row.load_m));
                // Bounded memory over any run length (a soak grew 30 MB an hour with these
                // unbounded): at the cap, keep every other point and sample half as often.
                if plot_h.len() >= PLOT_POINTS {
                    for v in [&mut plot_h, &mut plot_p, &mut plot_l] {
                        let mut i = 0;
                        v.retain(|_| {
                            i += 1;
                            i % 2 == 1
                        });
                    }
                    plot_stride *= 2;
                }
            }
            valve_peak = valve_peak.max(c.valve_a.abs());
            if c.valve_a.abs() >= i_max {
                saturated += 1;
            }
            if ctx.mode == Mode::Realtime {
                metrics[0].record(t.wake_lateness_ns);
                if t.period_ns > 0 {
                    metrics[1].record(t.period_ns);
                }
                metrics[2].record(t.compute_ns);
                metrics[4].record(t.heave_age_ns);
                metrics[5].record(t.plant_age_ns);
                if t.wake_lateness_ns > 500_000 {
                    over_500us += 1;
                }
                if let Some(next) = rp.get(k + 1)
                    && next.s2a_ns > 0
                {
                    metrics[3].record(next.s2a_ns);
                }
                if (k + 1).is_multiple_of(1000) {
                    let start = Duration::from_millis(k + 1 - 1000);
                    for m in &mut metrics {
                        m.close_interval(start, Duration::from_secs(1));
                    }
                }
            }
            if t.safe_state != 0 && controller_safe_tick.is_none() {
                controller_safe_tick = Some(k);
            }
            last_tel = Some(t);
            k += 1;
            advanced = true;
        }
        // The plant's brake can come on without rows (the controller is gone): watch it directly.
        if plant_brake_tick.is_none()
            && let Some(n) = rp.newest
            && let Some(p) = rp.get(n)
            && p.brake != 0
        {
            plant_brake_tick = Some(n);
        }
        if controller_safe_tick.is_none()
            && let Some(n) = rt.newest
            && let Some(t) = rt.get(n)
            && t.safe_state != 0
        {
            controller_safe_tick = Some(n);
        }
        if now_ns() >= next_flush {
            // A SIGKILL of anyone, this process included, loses at most the last second.
            next_flush = now_ns() + FLUSH_NS;
            trace.flush()?;
            let status = serde_json::json!({
                "complete": false,
                "state": "running",
                "ticks_planned": ctx.ticks,
                "rows_recorded": k - missing_rows,
                "rows_missing": missing_rows,
                "t_s": k as f64 * TICK_S,
                "last_window": windows.last().map(window_json),
                "controller_safe_state_episodes": safe_eps.list,
                "plant_brake_episodes": brake_eps.list,
                "last_seq": { "heave": rh.newest, "plant": rp.newest, "command": rc.newest, "telemetry": rt.newest },
            });
            write_atomic(&ctx.out.join("status.json"), status.to_string().as_bytes())?;
        }
        // Every 10 ms in realtime, every row in lockstep: the feeder's back-pressure there, the
        // launcher's heartbeat of this process.
        if advanced || ctx.mode == Mode::Realtime {
            send(
                &progress,
                Progress {
                    seq: k.saturating_sub(1),
                    t_ns: now_ns(),
                },
            );
        }
        // Realtime: the peers ran to the planned end (the plant's last sample is there) and went
        // quiet; ticks at the very end that an overrun skipped are missing rows, not a lost run.
        let quiet = now_ns().saturating_sub(last_activity) > 200_000_000;
        if ctx.mode == Mode::Realtime
            && quiet
            && k < ctx.ticks
            && rp
                .newest
                .is_some_and(|n| n + ahc_ipc::LOCKSTEP_WINDOW >= ctx.ticks)
            && [rh.newest, rp.newest]
                .into_iter()
                .flatten()
                .max()
                .is_some_and(|n| n < k)
        {
            missing_rows += ctx.ticks - k;
            k = ctx.ticks;
        }
        let done = k >= ctx.ticks && (rp.get(ctx.ticks).is_some() || ctx.mode == Mode::Realtime);
        if done || ctx.stop.is_set() || now_ns().saturating_sub(last_activity) > idle_limit_ns {
            break;
        }
        match ctx.mode {
            Mode::Realtime => std::thread::sleep(Duration::from_millis(10)),
            Mode::Lockstep => {
                if !got {
                    std::thread::yield_now();
                }
            }
        }
    }
    let wall = wall0.elapsed().as_secs_f64();
    let complete = k >= ctx.ticks;
    trace.finish()?;

    // The energy integrals at the end of the last recorded tick.
    let end_plant = rp.get(k).or(rp.newest.and_then(|n| rp.get(n)));
    let rows = k - missing_rows;
    let summary = Summary {
        compensation: acc.finish(),
        compensation_measured: None,
        heave_estimate: None,
        heave_predicted: None,
        safe_state_ticks: 0,
        step: step_at.and_then(|at| step_info(&st_t, &st_y, at, 0.05)),
        energy_motor_j: end_plant.map_or(0.0, |p| p.energy_motor_j),
        energy_recovered_j: end_plant.map_or(0.0, |p| p.energy_pump_j),
        energy_dissipated_j: end_plant.map_or(0.0, |p| p.energy_diss_j),
        ticks: k,
        valve_peak_a: valve_peak,
        valve_saturated_fraction: saturated as f64 / k.max(1) as f64,
    };
    let duration_s = k as f64 * TICK_S;
    let mut json = SummaryJson::new(
        &run.scenario.name,
        &run.controller.name,
        duration_s,
        run.scenario.eval_start_s,
        &summary,
        wall,
    );
    if run.mru.is_some() {
        // Heave from a unit: the group knows only the heave the controller got (the record of a
        // replayed file is not yet published as truth), so the true score is unknown.
        json = json.without_truth();
    }
    let tel = last_tel.unwrap_or_default();
    if ctx.mode == Mode::Realtime {
        let mut timing = serde_json::Map::new();
        for m in &metrics {
            timing.insert(m.name.into(), m.json());
        }
        timing.insert("overruns".into(), tel.overruns.into());
        timing.insert("wakeups_over_500us".into(), over_500us.into());
        timing.insert("rt_flags".into(), rt_flags_json(tel.rt_flags));
        json.timing = Some(serde_json::Value::Object(timing));
    }
    let seg_json: Vec<serde_json::Value> = segments
        .iter()
        .enumerate()
        .map(|(i, (start, ctl, a))| {
            let end = segments.get(i + 1).map_or(k, |n| n.0);
            let m = a.finish();
            serde_json::json!({
                "controller": ctl,
                "from_s": *start as f64 * TICK_S,
                "to_s": end as f64 * TICK_S,
                "zeta": if m.samples > 0 { serde_json::json!(m.zeta) } else { serde_json::Value::Null },
                "delta_max_m": if m.samples > 0 { serde_json::json!(m.delta_max_m) } else { serde_json::Value::Null },
                "evaluated_samples": m.samples,
            })
        })
        .collect();
    json.group = Some(serde_json::json!({
        "windows": windows.iter().map(window_json).collect::<Vec<_>>(),
        "events": events,
        "segments": seg_json,
        "mode": match ctx.mode { Mode::Realtime => "realtime", Mode::Lockstep => "lockstep" },
        "prefix": ctx.prefix,
        "complete": complete,
        "ticks_planned": ctx.ticks,
        "rows_recorded": rows,
        "rows_missing": missing_rows,
        "samples_received": { "heave": rh.received, "plant": rp.received, "command": rc.received, "telemetry": rt.received },
        "controller_safe_state_tick": controller_safe_tick,
        "t0_ns": t0_ns,
        "controller_safe_state_episodes": safe_eps.list,
        "controller_safe_state_episode_count": safe_eps.count,
        "plant_brake_episodes": brake_eps.list,
        "plant_brake_episode_count": brake_eps.count,
        "last_seq": { "heave": rh.newest, "plant": rp.newest, "command": rc.newest, "telemetry": rt.newest },
        "plant_brake_tick": plant_brake_tick,
        "stale_inputs": tel.stale_inputs,
        "rejected_nonfinite": tel.rejected_nonfinite,
        "rejected_absurd": tel.rejected_absurd,
        "rejected_time": tel.rejected_time,
        "plant_rejected_commands": end_plant.map_or(0, |p| p.rejected_commands),
        "plant_stale_commands": end_plant.map_or(0, |p| p.stale_commands),
        "heave": {
            "ticks_good": heave_quality[0],
            "ticks_degraded": heave_quality[1],
            "ticks_invalid": heave_quality[2],
            "first_invalid_tick": heave_invalid_tick,
            "last_usable_tick": heave_usable_last,
            "delay_s": last_heave.map_or(0.0, |h| h.delay_s),
            "telegrams_rejected": last_heave.map_or(0, |h| h.rejected),
        },
    }));
    if ctx.mode == Mode::Realtime {
        for m in &mut metrics {
            m.close_interval(
                Duration::from_millis(k - k % 1000),
                Duration::from_millis(k % 1000 + 1),
            );
            write_atomic(&ctx.out.join(format!("{}.hlog", m.name)), &m.hlog(epoch0))?;
            write_atomic(
                &ctx.out.join(format!("{}.hgrm", m.name)),
                m.hgrm().as_bytes(),
            )?;
            write_atomic(&ctx.out.join(format!("{}.hdr", m.name)), &m.hdr())?;
        }
    }
    json.write(&ctx.out)?;
    write_atomic(
        &ctx.out.join("status.json"),
        serde_json::json!({ "complete": complete, "state": "finished" })
            .to_string()
            .as_bytes(),
    )?;
    let title = format!(
        "{} — {} ({}): ζ = {:.2} %, Δmax = {:.3} m",
        run.scenario.name,
        run.controller.name,
        if ctx.mode == Mode::Realtime {
            "ahc run, realtime"
        } else {
            "ahc run, lockstep"
        },
        100.0 * json.zeta.unwrap_or(json.zeta_measured),
        json.delta_max_m.unwrap_or(json.delta_max_measured_m)
    );
    let mut markers: Vec<(f64, String)> = events
        .iter()
        .map(|e| {
            (
                e["t_s"].as_f64().unwrap_or(0.0),
                format!(
                    "{} → {}",
                    e["kind"].as_str().unwrap_or(""),
                    e["to"].as_str().unwrap_or("")
                ),
            )
        })
        .collect();
    if let Some(t) = plant_brake_tick {
        markers.push((t as f64 * TICK_S, "plant brake".to_string()));
    }
    write_atomic(
        &ctx.out.join("plot.svg"),
        ahc_report::fig8_svg(
            &title,
            &plot_h,
            &plot_p,
            &plot_l,
            run.scenario.eval_start_s,
            &markers,
        )
        .as_bytes(),
    )?;
    if !complete {
        ctx.say(format!(
            "run incomplete: {k} of {} ticks recorded",
            ctx.ticks
        ));
    }
    Ok(())
}

fn rt_flags_json(f: u32) -> serde_json::Value {
    use ahc_msg::RtFlags;
    serde_json::json!({
        "affinity": f & RtFlags::AFFINITY != 0,
        "sched_fifo": f & RtFlags::FIFO != 0,
        "mlockall": f & RtFlags::MLOCKALL != 0,
        "dma_latency": f & RtFlags::DMA_LATENCY != 0,
        "timer_slack": f & RtFlags::TIMER_SLACK != 0,
    })
}

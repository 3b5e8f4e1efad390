//! The monitor's record of a run: each complete tick becomes a trace row, scored by the same
//! [`ahc_record::Recorder`] as `ahc sim`, plus what only the group has (controller changes,
//! the controller's timing, the heave signal's quality, safe-state and brake episodes).

use crate::rows::{Streams, TickSamples};
use crate::timing::Metric;
use ahc_config::Mode;
use ahc_metrics::Compensation;
use ahc_msg::{
    BrakeCause, ChangeKind, HeaveSample, LATENESS_BINS_US, PlantSample, Requester, Telemetry,
    WindowSummary,
};
use ahc_node::{Context, TICK_S};
use ahc_record::{
    Energy, Motion, Plot, Recorder, RecorderConfig, Segments, TraceRow, Window, Windows,
};
use ahc_report::record::{
    self, BrakeCauses, Bridged, Estimate, Event, Group, Percentiles, Recorded, RideThrough, RunOf,
    RunRecord, StallBin,
};
use ahc_report::{TraceWriter, write_atomic};
use anyhow::Result;
use std::time::Duration;

/// Where the recording stopped: ticks assembled (`k`), of which `missing` were given up and
/// `held` recorded with the command the drive held (the controller skipped them).
pub struct End {
    pub k: u64,
    pub missing: u64,
    pub held: u64,
}

/// The controller's timing (realtime only): HDR histograms of each figure, and the count of
/// wake-ups later than 500 µs.
struct Timing {
    /// In the order of `ahc_report::hdr::TIMING_METRICS`.
    metrics: [Metric; 6],
    over_500us: u64,
}

impl Timing {
    fn new() -> Self {
        Self {
            metrics: ahc_report::hdr::TIMING_METRICS.map(Metric::new),
            over_500us: 0,
        }
    }

    fn push(&mut self, k: u64, t: &Telemetry, s2a_ns: u64) {
        let m = &mut self.metrics;
        m[0].record(t.wake_lateness_ns);
        if t.period_ns > 0 {
            m[1].record(t.period_ns);
        }
        m[2].record(t.compute_ns);
        if s2a_ns > 0 {
            m[3].record(s2a_ns);
        }
        m[4].record(t.heave_age_ns);
        m[5].record(t.plant_age_ns);
        self.over_500us += u64::from(t.wake_lateness_ns > 500_000);
        if (k + 1).is_multiple_of(1000) {
            let start = Duration::from_millis(k + 1 - 1000);
            for m in m.iter_mut() {
                m.close_interval(start, Duration::from_secs(1));
            }
        }
    }

    fn p99_us(&self) -> f64 {
        self.metrics[0].total.value_at_quantile(0.99) as f64 / 1000.0
    }

    /// Wake-up lateness over the run, µs: p50, p99, p99.9, max.
    fn lateness_us(&self) -> [f64; 4] {
        let h = &self.metrics[0].total;
        let us = |ns: u64| ns as f64 / 1000.0;
        [
            us(h.value_at_quantile(0.5)),
            us(h.value_at_quantile(0.99)),
            us(h.value_at_quantile(0.999)),
            us(h.max()),
        ]
    }

    /// Wake-ups by lateness, in the bins of [`LATENESS_BINS_US`].
    fn lateness_hist(&self) -> [u64; 8] {
        let h = &self.metrics[0].total;
        std::array::from_fn(|i| {
            let lo = LATENESS_BINS_US[i] * 1000;
            let hi = LATENESS_BINS_US
                .get(i + 1)
                .map_or(u64::MAX, |e| e * 1000 - 1);
            h.count_between(lo, hi)
        })
    }

    /// `summary.json`'s `timing`, and the `.hlog`/`.hgrm`/`.hdr` files of each figure.
    fn finish(&mut self, k: u64, tel: &Telemetry, epoch0: f64, ctx: &Context) -> record::Timing {
        for m in &mut self.metrics {
            m.close_interval(
                Duration::from_millis(k - k % 1000),
                Duration::from_millis(k % 1000 + 1),
            );
            // The histograms' files are extras: a full disk loses them, not the summary.
            let files = [
                (format!("{}.hlog", m.name), m.hlog(epoch0)),
                (format!("{}.hgrm", m.name), m.hgrm().into_bytes()),
                (format!("{}.hdr", m.name), m.hdr()),
            ];
            for (name, bytes) in files {
                if let Err(e) = write_atomic(&ctx.out.join(&name), &bytes) {
                    ahc_log::warn!("{name} not written: {e}");
                }
            }
        }
        let rt_flags = ahc_rt::RtFlags::named(tel.rt_flags)
            .into_iter()
            .map(|(name, on)| (name.to_string(), on))
            .collect();
        let metrics = std::array::from_fn(|i| Percentiles::of(&self.metrics[i].total));
        record::Timing::new(metrics, tel.overruns, self.over_500us, rt_flags)
    }
}

/// Ticks by heave quality (good, degraded, invalid), the first invalid one, the last usable one.
#[derive(Default)]
struct HeaveQuality {
    ticks: [u64; 3],
    first_invalid: Option<u64>,
    last_usable: Option<u64>,
    last: Option<HeaveSample>,
}

impl HeaveQuality {
    fn push(&mut self, k: u64, h: &HeaveSample) {
        let q = (h.quality as usize).min(2);
        self.ticks[q] += 1;
        if q == 2 {
            self.first_invalid.get_or_insert(k);
        } else {
            self.last_usable = Some(k);
        }
        self.last = Some(*h);
    }

    fn record(&self) -> record::HeaveQuality {
        record::HeaveQuality {
            ticks_good: self.ticks[0],
            ticks_degraded: self.ticks[1],
            ticks_invalid: self.ticks[2],
            first_invalid_tick: self.first_invalid,
            last_usable_tick: self.last_usable,
            delay_s: self.last.map_or(0.0, |h| h.delay_s),
            telegrams_rejected: self.last.map_or(0, |h| h.rejected),
        }
    }
}

/// Everything the monitor accumulates over a run.
pub struct GroupRecord {
    trace: TraceWriter,
    scores: Recorder,
    segments: Segments,
    /// Against the true heave, and (a measured heave apart) against the measured one.
    windows: Windows,
    windows_measured: Option<Windows>,
    pub window_list: Vec<Window>,
    plot: Plot,
    timing: Option<Timing>,
    heave: HeaveQuality,
    pub events: Vec<Event>,
    changes_seen: u64,
    /// The operator's requests recorded, and the constant-tension set-point of the last row
    /// (its leaving 0 is a landing, its return a lift-off).
    operations_seen: u64,
    tension_set_n: f64,
    names: Vec<String>,
    last_tel: Option<Telemetry>,
    realtime: bool,
    /// `WindowSummary::controller_core`.
    controller_core: i32,
    /// `ticks.csv` (realtime).
    ticks: Option<crate::ticklog::TickLog>,
    /// A vessel's run: the trace has the ship's columns.
    ship: bool,
    /// The run's plant: where the load hangs on the operator's trajectory.
    plant: ahc_plant::Plant,
}

impl GroupRecord {
    pub fn new(ctx: &Context) -> Result<Self> {
        let run = &ctx.run;
        let measured_apart = run.mru.is_some() || run.scenario.measurement.is_some();
        let scoring = RecorderConfig {
            eval_start_s: run.scenario.eval_start_s,
            tick_s: TICK_S,
            // A live unit has no truth: its one heave is scored once, as `zeta_measured`.
            measured_apart: measured_apart && run.truth.is_some(),
            predict_s: run.controller.controller.predict_s(),
            step_at_s: run.scenario.step_at_s,
            i_max_a: run.plant.params().i_max_a,
            ticks: ctx.ticks,
            n_max_rad_s: run.plant.params().omega_max_rad_s(),
            tension_min_n: run.plant.params().tension_min_n,
        };
        let names: Vec<String> = run.bank.iter().map(|c| c.name.clone()).collect();
        let ship = ahc_report::record::Vessel::of(&run.scenario.heave.spec).is_some();
        Ok(Self {
            trace: TraceWriter::create(
                &ctx.out,
                ship,
                ahc_task::operate::recorded(&run.plant, !run.operations.is_empty()),
            )?,
            ship,
            plant: run.plant.clone(),
            scores: Recorder::new(&scoring),
            segments: Segments::new(run.scenario.eval_start_s, &run.controller.name),
            windows: Windows::new(TICK_S),
            windows_measured: scoring.measured_apart.then(|| Windows::new(TICK_S)),
            window_list: Vec::new(),
            plot: Plot::new(scoring.measured_apart),
            timing: (ctx.mode == Mode::Realtime).then(Timing::new),
            heave: HeaveQuality::default(),
            events: Vec::new(),
            changes_seen: 0,
            operations_seen: 0,
            tension_set_n: 0.0,
            names,
            last_tel: None,
            realtime: ctx.mode == Mode::Realtime,
            controller_core: run
                .controller_rt
                .core
                .and_then(|c| i32::try_from(c).ok())
                .unwrap_or(-1),
            ticks: match ctx.mode {
                Mode::Realtime => Some(crate::ticklog::TickLog::create(&ctx.out)?),
                Mode::Lockstep => None,
            },
        })
    }

    fn name(&self, i: u32) -> String {
        self.names
            .get(i as usize)
            .cloned()
            .unwrap_or_else(|| format!("#{i}"))
    }

    /// Tick k: its trace row (the truth where the group has one), its scores and the rest; the
    /// row, and the 10-s window when a second ends with it.
    pub fn push(&mut self, s: &TickSamples) -> Result<(TraceRow, Option<Window>)> {
        let (h, p, c, t) = (&s.heave, &s.plant, &s.command, &s.telemetry);
        let heave_m = s.truth.map_or(h.heave_m, |x| x.heave_m);
        let row = TraceRow {
            t_s: s.k as f64 * TICK_S,
            heave_m,
            heave_measured_m: h.heave_m,
            load_m: heave_m - p.load_below_m,
            payout_m: p.payout_m,
            piston_m: p.piston_m,
            winch_speed_rad_s: p.winch_speed_rad_s,
            pressure_pa: p.pressure_pa,
            tension_n: p.tension_n,
            // What the valve got: the drive's (its buffer through a gap of the controller), the
            // command's until plant(k+1) says.
            valve_a: s.applied_a().unwrap_or(c.valve_a),
            winch_speed_ref_rad_s: c.winch_speed_ref_rad_s,
            piston_ref_m: c.piston_ref_m,
            hydraulic_power_w: p.hydraulic_power_w,
            payout_set_m: t.operator_payout_m,
            load_set_m: self.plant.load_at_rest_below_m(t.operator_payout_m),
            tension_set_n: t.tension_set_n,
            ship: s.truth.filter(|_| self.ship).map(|x| ahc_record::ShipRow {
                roll_rad: x.roll_rad,
                pitch_rad: x.pitch_rad,
                heave_mru_m: x.heave_mru_m,
            }),
        };
        self.trace.row(&row);
        if let Some(log) = &mut self.ticks {
            log.row(s);
        }
        let measured = Motion {
            pos_m: h.heave_m,
            vel_m_s: h.heave_rate_m_s,
            acc_m_s2: h.heave_acc_m_s2,
        };
        self.scores.push(&row, &measured, t.safe_state != 0);
        self.heave.push(s.k, h);
        self.see_change(s.k, t);
        self.see_operation(t);
        self.see_landing(s.k, t);
        self.segments.push(&row);
        self.plot.push(s.k, &row);
        if let Some(tm) = &mut self.timing
            && !s.command_held
        {
            tm.push(s.k, t, s.s2a_ns);
        }
        let measured_window = self.windows_measured.as_mut().and_then(|w| {
            w.push(
                s.k,
                row.heave_measured_m,
                row.heave_measured_m - row.payout_m + row.payout_set_m,
            )
        });
        let window = self.windows.push(s.k, row.heave_m, row.load_off_m());
        if let Some(w) = window {
            self.window_list.push(w);
            if self.realtime {
                self.print_line(&w, measured_window.as_ref(), t);
            }
        }
        self.last_tel = Some(*t);
        Ok((row, window))
    }

    /// The `window` topic's message for the second that window `w` ends; `rows`: recorded and
    /// given up so far.
    pub fn window_summary(&self, w: &Window, streams: &Streams, rows: (u64, u64)) -> WindowSummary {
        let tel = self.last_tel.unwrap_or_default();
        let zeta = |c: &Compensation| if c.samples > 0 { c.zeta } else { f64::NAN };
        let run = self.scores.so_far();
        let (segment_from_s, seg) = self.segments.current(TICK_S).unwrap_or_default();
        let h = self.heave.last.unwrap_or_default();
        let plant = streams.plant.newest.and_then(|n| streams.plant.get(n));
        WindowSummary {
            seq: ((w.t_end_s / TICK_S).round() as u64).saturating_sub(1),
            t_end_s: w.t_end_s,
            zeta_10s: w.zeta,
            delta_max_10s_m: w.delta_max_m,
            zeta_run: zeta(&run),
            delta_max_run_m: run.delta_max_m,
            zeta_segment: zeta(&seg),
            delta_max_segment_m: seg.delta_max_m,
            segment_from_s,
            lateness_us: self.timing.as_ref().map_or([0.0; 4], Timing::lateness_us),
            lateness_hist: self.timing.as_ref().map_or([0; 8], Timing::lateness_hist),
            overruns: tel.overruns,
            bridged_ticks: tel.bridged_ticks,
            drive_bridged_ticks: plant.map_or(0, |p| u64::from(p.stale_commands)),
            safe_episodes: tel.safe_episodes,
            brake_episodes: u32::try_from(streams.brake.count).unwrap_or(u32::MAX),
            active_controller: tel.active_controller,
            safe_state: tel.safe_state,
            brake: plant.map_or(0, |p| p.brake),
            heave_quality: h.quality,
            telegram_age_s: h.telegram_age_s,
            telegrams_rejected: h.rejected_by_kind.map(u64::from),
            changes: tel.changes,
            last_change_tick: tel.last_change_tick,
            last_bump_a: tel.last_bump_a,
            last_change_from: tel.last_change_from,
            last_change_kind: tel.last_change_kind,
            last_requester: tel.last_requester,
            controller_core: self.controller_core,
            rows_recorded: rows.0,
            rows_missing: rows.1,
            // Stamped as it goes out (`live::LivePorts::window`).
            published_unix_ns: 0,
        }
    }

    fn see_change(&mut self, k: u64, t: &Telemetry) {
        if t.changes <= self.changes_seen {
            return;
        }
        self.changes_seen = t.changes;
        let retune = t.last_change_kind == ChangeKind::Retune as u32;
        let to = if retune {
            self.name(t.last_change_from)
        } else {
            self.name(t.active_controller)
        };
        self.events.push(Event {
            tick: t.last_change_tick,
            t_s: t.last_change_tick as f64 * TICK_S,
            kind: if retune { "retune" } else { "switch" }.into(),
            from: self.name(t.last_change_from),
            to,
            requester: if t.last_requester == Requester::Operator as u32 {
                "operator"
            } else {
                "schedule"
            }
            .into(),
            valve_bump_a: t.last_bump_a,
        });
        self.segments.switch(k, &self.name(t.active_controller));
    }

    /// An operator's request answered (issue 30): an event `operator` (taken) or `refused`, its
    /// command as `to`.
    fn see_operation(&mut self, t: &Telemetry) {
        if t.operations <= self.operations_seen {
            return;
        }
        self.operations_seen = t.operations;
        let [a, b] = t.last_operation_values;
        let Some(cmd) = ahc_task::operate::OpCommand::from_code(t.last_operation_kind, a, b) else {
            return;
        };
        self.events.push(Event {
            tick: t.last_operation_tick,
            t_s: t.last_operation_tick as f64 * TICK_S,
            kind: if t.last_operation_refused != 0 {
                "refused"
            } else {
                "operator"
            }
            .into(),
            from: String::new(),
            to: cmd.to_string(),
            requester: "operator".into(),
            valve_bump_a: 0.0,
        });
    }

    /// A landing or a lift-off (the task's swap to the constant-tension law and back), at row `k`.
    fn see_landing(&mut self, k: u64, t: &Telemetry) {
        let (was, now) = (self.tension_set_n > 0.0, t.tension_set_n > 0.0);
        self.tension_set_n = t.tension_set_n;
        if was == now {
            return;
        }
        let (kind, to) = match now {
            true => ("landed", "constant tension".to_string()),
            false => ("lifted off", self.name(t.active_controller)),
        };
        self.events.push(Event {
            tick: k,
            t_s: k as f64 * TICK_S,
            kind: kind.into(),
            from: String::new(),
            to,
            requester: "task".into(),
            valve_bump_a: 0.0,
        });
    }

    /// The live line, once a second (realtime).
    fn print_line(&self, w: &Window, measured: Option<&Window>, t: &Telemetry) {
        let measured = match measured {
            Some(m) => format!("  (measured heave: ζ {:6.2} %)", 100.0 * m.zeta),
            None => String::new(),
        };
        println!(
            "t = {:5.0} s  ζ({} s) = {:6.2} %  Δmax({} s) = {:.4} m{measured}  controller: {}  lateness p99 {:.0} µs (run)  bridged ticks {}  safe state: {}",
            w.t_end_s,
            w.window_s,
            100.0 * w.zeta,
            w.window_s,
            w.delta_max_m,
            self.name(t.active_controller),
            self.timing.as_ref().map_or(0.0, Timing::p99_us),
            t.bridged_ticks,
            if t.safe_state != 0 { "YES" } else { "no" }
        );
    }

    /// Writes the rows out. A failure is said once, loudly; the group goes on compensating (the
    /// record is not safety) and the summary says the trace is incomplete.
    pub fn flush(&mut self) {
        let before = self.trace.failure().is_some();
        self.trace.flush();
        if let (false, Some(why)) = (before, self.trace.failure()) {
            ahc_log::error!(
                "THE RECORD CANNOT BE WRITTEN ({why}); trace.csv keeps the rows up to now, the group keeps compensating"
            );
        }
    }

    /// Closes the trace and writes `summary.json`, the timing files and `plot.svg`. `end`: where
    /// the recording stopped; `t0_ns`: the group's clock origin.
    pub fn finish(
        mut self,
        ctx: &Context,
        streams: &Streams,
        end: &End,
        wall_s: f64,
        epoch0: f64,
        t0_ns: u64,
    ) -> Result<RunRecord> {
        let (run, k) = (&ctx.run, end.k);
        self.flush();
        if let Some(log) = &mut self.ticks {
            log.finish();
        }
        let record_error = self.trace.failure().map(str::to_string);
        let rows_lost = self.trace.rows_lost;
        // The energy integrals at the end of the last recorded tick.
        let end_plant = streams
            .plant
            .get(k)
            .or(streams.plant.newest.and_then(|n| streams.plant.get(n)));
        let energy = end_plant.map_or(Energy::default(), |p| Energy {
            motor_j: p.energy_motor_j,
            recovered_j: p.energy_pump_j,
            dissipated_j: p.energy_diss_j,
        });
        let tel = self.last_tel.unwrap_or_default();
        let mut recorded = self.recorded(ctx, streams, end, t0_ns, &tel, end_plant.as_ref());
        if let Err(e) = self.trace.finish() {
            ahc_log::error!("{e}");
        }
        let mut summary = self.scores.finish(energy, k);
        summary.safe_episodes = ahc_task::SafeCause::ALL
            .iter()
            .map(|c| (c.name(), tel.safe_episodes[*c as usize]))
            .collect();
        (
            summary.winch_cuts,
            summary.window_ticks,
            summary.window_alarms,
        ) = (tel.winch_cuts, tel.window_ticks, tel.window_alarms);
        let of = RunOf {
            scenario: &run.scenario.name,
            controller: &run.controller.name,
            duration_s: k as f64 * TICK_S,
            eval_start_s: run.scenario.eval_start_s,
        };
        let mut rec = RunRecord::new(&of, &summary, wall_s);
        if run.truth.is_none() {
            rec = rec.without_truth();
        }
        rec.heave_estimate = estimate(run, &summary);
        rec.vessel = ahc_report::record::Vessel::of(&run.scenario.heave.spec);
        if let Some(tm) = &mut self.timing {
            rec.timing = Some(tm.finish(k, &tel, epoch0, ctx));
        }
        if record_error.is_some() {
            recorded.trace_rows_lost = Some(rows_lost);
        }
        recorded.record_error = record_error;
        rec.group = Some(Group {
            complete: k >= ctx.ticks && recorded.record_error.is_none(),
            ended: None,
            rows_in_trace: None,
            last_status: None,
            recorded: Some(recorded),
        });
        rec.write(&ctx.out)?;
        // The plot is an extra: a full disk loses it, not the summary just written.
        if let Err(e) = write_plot(ctx, &rec, streams, &self.plot, &self.events) {
            ahc_log::warn!("plot.svg not written: {e:#}");
        }
        Ok(rec)
    }
}

impl GroupRecord {
    /// `summary.json`'s `group`: how the run went as the monitor saw it.
    fn recorded(
        &mut self,
        ctx: &Context,
        streams: &Streams,
        end: &End,
        t0_ns: u64,
        tel: &Telemetry,
        end_plant: Option<&PlantSample>,
    ) -> Recorded {
        let segments = self
            .segments
            .finish(end.k, TICK_S)
            .iter()
            .map(|s| record::Segment {
                controller: s.controller.clone(),
                from_s: s.from_s,
                to_s: s.to_s,
                zeta: s.compensation.map(|c| c.zeta),
                delta_max_m: s.compensation.map(|c| c.delta_max_m),
                evaluated_samples: s.compensation.map_or(0, |c| c.samples),
            })
            .collect();
        Recorded {
            mode: ctx.mode.as_str().into(),
            prefix: ctx.prefix.clone(),
            ticks_planned: ctx.ticks,
            rows_recorded: end.k - end.missing,
            rows_missing: end.missing,
            rows_command_held: end.held,
            samples_received: streams.received(),
            t0_ns,
            truth_known: ctx.run.truth.is_some(),
            controller_safe_state_tick: streams.safe.list.first().and_then(|e| e[0]),
            controller_safe_state_episodes: streams.safe.list.clone(),
            // The task's own count, the sum of its causes (issue 25: counted from the recorded
            // rows it could differ, 1 against causes all 0 after a peer's SIGTERM, 8 against 10
            // in a flood: episodes begin and end in rows that were never recorded). What the
            // record shows stays beside it.
            controller_safe_state_episode_count: tel.safe_episodes.iter().sum(),
            controller_safe_state_episodes_in_record: streams.safe.count,
            plant_brake_episodes: streams.brake.list.clone(),
            plant_brake_episode_count: streams.brake.count,
            plant_brake_tick: streams.brake.list.first().and_then(|e| e[0]),
            last_seq: streams.last_seq(),
            windows: self.window_list.iter().map(Into::into).collect(),
            events: self.events.clone(),
            segments,
            heave: self.heave.record(),
            record_error: None,
            trace_rows_lost: None,
            stale_inputs: tel.stale_inputs,
            rejected_nonfinite: tel.rejected_nonfinite,
            rejected_absurd: tel.rejected_absurd,
            rejected_time: tel.rejected_time,
            plant_rejected_commands: end_plant.map_or(0, |p| p.rejected_commands.into()),
            plant_stale_commands: end_plant.map_or(0, |p| p.stale_commands.into()),
            ride_through: ride_through(tel, end_plant, streams),
        }
    }
}

/// How well the heave estimate followed the truth, where the controller got an estimate.
fn estimate(run: &ahc_config::RunConfig, summary: &ahc_record::Summary) -> Option<Estimate> {
    let e = summary.heave_estimate.as_ref()?;
    let estimator = match (&run.mru, &run.scenario.measurement) {
        (Some(m), _) => m.estimator.name(),
        (None, Some(m)) => m.receiver.estimator.name(),
        (None, None) => "none",
    };
    let predict_s = run.controller.controller.predict_s();
    Some(Estimate::new(
        estimator,
        e,
        predict_s,
        summary.heave_predicted.as_ref(),
    ))
}

/// What the group rode through and what it did not: ticks bridged by each process, the
/// controller's safe-state episodes by cause, the drive's brake episodes by cause, the lengths
/// of the gaps in the controller's inputs.
fn ride_through(
    tel: &Telemetry,
    end_plant: Option<&PlantSample>,
    streams: &Streams,
) -> RideThrough {
    let accounts = ahc_task::Accounts {
        safe_episodes: tel.safe_episodes,
        stall_lengths: tel.stall_lengths,
    };
    let brake = &streams.brake.by_value;
    RideThrough {
        bridged_ticks: Bridged {
            rt_controller: tel.bridged_ticks,
            plant_process: end_plant.map_or(0, |p| p.stale_commands.into()),
        },
        controller_safe_state_episodes_by_cause: accounts
            .episodes_by_cause()
            .map(|(name, n)| (name.to_string(), n))
            .collect(),
        plant_brake_episodes_by_cause: BrakeCauses {
            no_command: brake[BrakeCause::NoCommand as usize],
            requested: brake[BrakeCause::Requested as usize],
        },
        stall_lengths: accounts
            .stall_bins()
            .map(|(from_ticks, to_ticks, count)| StallBin {
                from_ticks,
                to_ticks,
                count,
            })
            .collect(),
    }
}

/// `plot.svg`: the curves, the controller changes and the first brake marked.
fn write_plot(
    ctx: &Context,
    rec: &RunRecord,
    streams: &Streams,
    plot: &Plot,
    events: &[Event],
) -> Result<()> {
    let run = &ctx.run;
    let title = format!(
        "{} — {} ({}): ζ = {:.2} %, Δmax = {:.3} m{}",
        run.scenario.name,
        run.controller.name,
        match ctx.mode {
            Mode::Realtime => "ahc run, realtime",
            Mode::Lockstep => "ahc run, lockstep",
        },
        100.0 * rec.zeta().unwrap_or(f64::NAN),
        rec.delta_max_m().unwrap_or(f64::NAN),
        if rec.truth_known {
            ""
        } else {
            " (against the measured heave: no truth)"
        }
    );
    let mut markers: Vec<(f64, String)> = events
        .iter()
        .map(|e| (e.t_s, format!("{} → {}", e.kind, e.to)))
        .collect();
    if let Some([Some(t), _]) = streams.brake.list.first() {
        markers.push((*t as f64 * TICK_S, "plant brake".to_string()));
    }
    let svg = ahc_report::fig8_svg(&title, plot, run.scenario.eval_start_s, &markers);
    write_atomic(&ctx.out.join("plot.svg"), svg.as_bytes())?;
    Ok(())
}

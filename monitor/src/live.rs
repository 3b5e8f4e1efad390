//! What the monitor publishes for readers that come and go (`ahc top`, the remote bridge):
//! `live`, every [`LIVE_STRIDE`]-th recorded row; `window`, once a second; `event`, one per
//! change of the group's state. They attach to these topics only, which the monitor (not a
//! real-time process) serves: the real-time processes' publishers never get another subscriber.

use ahc_ipc::{Member, Pub, send};
use ahc_msg::{ChangeKind, EventKind, GroupEvent, LIVE_STRIDE, LiveRow, WindowSummary};
use ahc_record::TraceRow;
use anyhow::Result;
use std::cell::Cell;

use crate::rows::TickSamples;

/// The monitor's outward topics.
pub struct LivePorts {
    live: Pub<LiveRow>,
    window: Pub<WindowSummary>,
    event: Pub<GroupEvent>,
    /// The state the last row showed (`None` before the first).
    seen: Cell<Option<Seen>>,
}

/// What a row says that an event is a change of.
#[derive(Clone, Copy)]
struct Seen {
    changes: u64,
    safe_state: u32,
    safe_episodes: [u32; ahc_task::SafeCause::COUNT],
    brake: u32,
    window_alarms: u64,
}

impl LivePorts {
    pub fn new(m: &mut Member) -> Result<Self> {
        Ok(Self {
            live: m.publisher::<LiveRow>()?,
            window: m.publisher::<WindowSummary>()?,
            event: m.publisher::<GroupEvent>()?,
            seen: Cell::new(None),
        })
    }

    /// Row k: on `live` if it is one `live` carries, and on `event` what changed since the row
    /// before.
    pub fn row(&self, row: &TraceRow, s: &TickSamples) {
        if s.k.is_multiple_of(LIVE_STRIDE) {
            send(&self.live, live_row(row, s));
        }
        let now = seen(s);
        if let Some(before) = self.seen.replace(Some(now)) {
            for e in events(&before, &now, s, row.t_s) {
                send(&self.event, e);
            }
        }
    }

    pub fn window(&self, w: WindowSummary) {
        send(
            &self.window,
            WindowSummary {
                published_unix_ns: ahc_rt::unix_ns(),
                ..w
            },
        );
    }
}

fn seen(s: &TickSamples) -> Seen {
    Seen {
        changes: s.telemetry.changes,
        safe_state: s.telemetry.safe_state,
        safe_episodes: s.telemetry.safe_episodes,
        brake: s.plant.brake,
        window_alarms: s.telemetry.window_alarms,
    }
}

/// The events between two rows, in a fixed order (at most one of each kind: a row is one tick).
fn events(
    before: &Seen,
    now: &Seen,
    s: &TickSamples,
    t_s: f64,
) -> impl Iterator<Item = GroupEvent> {
    let tel = &s.telemetry;
    let at = |kind: EventKind, from: u32, to: u32, value: f64| GroupEvent {
        seq: s.k,
        t_s,
        kind: kind as u32,
        from,
        to,
        requester: 0,
        value,
        published_unix_ns: ahc_rt::unix_ns(),
    };
    let change = (now.changes > before.changes).then(|| {
        let retune = tel.last_change_kind == ChangeKind::Retune as u32;
        let kind = if retune {
            EventKind::Retune
        } else {
            EventKind::Switch
        };
        let to = if retune {
            tel.last_change_from
        } else {
            tel.active_controller
        };
        GroupEvent {
            seq: tel.last_change_tick,
            t_s: tel.last_change_tick as f64 * ahc_node::TICK_S,
            requester: tel.last_requester,
            ..at(kind, tel.last_change_from, to, tel.last_bump_a)
        }
    });
    // The cause of a safe state: the episode count that went up.
    let cause = (0..now.safe_episodes.len())
        .find(|&i| now.safe_episodes[i] > before.safe_episodes[i])
        .map_or(0, |i| i as u32);
    let safe = match (before.safe_state, now.safe_state) {
        (0, on) if on != 0 => Some(at(EventKind::SafeStateEntered, cause, 0, 0.0)),
        (was, 0) if was != 0 => Some(at(EventKind::SafeStateLeft, 0, 0, 0.0)),
        _ => None,
    };
    let brake = match (before.brake, now.brake) {
        (0, b) if b != 0 => Some(at(EventKind::BrakeSet, b, 0, 0.0)),
        (b, 0) if b != 0 => Some(at(EventKind::BrakeReleased, b, 0, 0.0)),
        _ => None,
    };
    let window =
        (now.window_alarms > before.window_alarms).then(|| at(EventKind::WindowAlarm, 0, 0, 0.0));
    [change, safe, brake, window].into_iter().flatten()
}

fn live_row(row: &TraceRow, s: &TickSamples) -> LiveRow {
    LiveRow {
        seq: s.k,
        t_s: row.t_s,
        heave_m: row.heave_m,
        heave_measured_m: row.heave_measured_m,
        payout_m: row.payout_m,
        load_m: row.load_m,
        valve_a: row.valve_a,
        winch_speed_rad_s: row.winch_speed_rad_s,
        tension_n: row.tension_n,
        active_controller: s.telemetry.active_controller,
        safe_state: s.telemetry.safe_state,
        brake: s.plant.brake,
        heave_quality: s.heave.quality,
    }
}

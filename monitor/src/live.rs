//! What the monitor publishes for readers that come and go (`ahc top`, the remote bridge):
//! `live`, every [`LIVE_STRIDE`]-th recorded row, and `window`, once a second. They attach to
//! these two topics only, which the monitor (not a real-time process) serves: the real-time
//! processes' publishers never get another subscriber for them.

use ahc_ipc::{Group, Pub, send};
use ahc_msg::{LIVE_STRIDE, LiveRow, WindowSummary};
use ahc_record::TraceRow;
use anyhow::Result;

use crate::rows::TickSamples;

/// The monitor's two outward topics.
pub struct LivePorts {
    live: Pub<LiveRow>,
    window: Pub<WindowSummary>,
}

impl LivePorts {
    pub fn new(group: &Group) -> Result<Self> {
        let (l, w) = (
            group.service::<LiveRow>()?,
            group.service::<WindowSummary>()?,
        );
        Ok(Self {
            live: group.publisher(&l)?,
            window: group.publisher(&w)?,
        })
    }

    /// Row k, if it is one of those `live` carries.
    pub fn row(&self, row: &TraceRow, s: &TickSamples) {
        if s.k.is_multiple_of(LIVE_STRIDE) {
            send(&self.live, live_row(row, s));
        }
    }

    pub fn window(&self, w: WindowSummary) {
        send(&self.window, w);
    }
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

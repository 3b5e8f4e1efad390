//! `ticks.csv` (realtime only): per tick, what the group's timing did to it, for finding where a
//! spike of the valve or the set-point came from (issue 27): whether the controller ran at the
//! tick, how late it woke, how old its samples were, and what the drive did with the command.
//! A tick the controller did not run (`ran` 0) repeats the telemetry of the last one it ran
//! (lateness, sample ages, counts). The monitor writes it off the real-time cores, buffered;
//! nothing of it is on a 1 kHz path.

use crate::rows::TickSamples;
use std::io::Write;
use std::path::Path;

/// The columns, in order.
pub const HEADER: &str = "k,ran,wake_late_us,heave_age_us,plant_age_us,bridged,stale_inputs,safe,\
valve_cmd_a,valve_applied_a,drive_brake,drive_stale_commands,s2a_us";

/// The open `ticks.csv`; the first write error stops the log (the trace is what matters).
pub struct TickLog {
    out: Option<std::io::BufWriter<std::fs::File>>,
}

impl TickLog {
    pub fn create(dir: &Path) -> std::io::Result<Self> {
        let mut out = std::io::BufWriter::with_capacity(
            1 << 16,
            std::fs::File::create(dir.join("ticks.csv"))?,
        );
        writeln!(out, "{HEADER}")?;
        Ok(Self { out: Some(out) })
    }

    /// Row k.
    pub fn row(&mut self, s: &TickSamples) {
        let Some(out) = &mut self.out else { return };
        let t = &s.telemetry;
        let us = |ns: u64| ns as f64 * 1e-3;
        let (brake, stale) = s.drive.map_or((0, 0), |p| (p.brake, p.stale_commands));
        let r = writeln!(
            out,
            "{},{},{:.1},{:.1},{:.1},{},{},{},{:e},{:e},{},{},{:.1}",
            s.k,
            u8::from(!s.command_held),
            us(t.wake_lateness_ns),
            us(t.heave_age_ns),
            us(t.plant_age_ns),
            t.bridged_ticks,
            t.stale_inputs,
            t.safe_state,
            s.command.valve_a,
            s.applied_a().unwrap_or(f64::NAN),
            brake,
            stale,
            us(s.s2a_ns),
        );
        if r.is_err() {
            self.out = None;
        }
    }

    pub fn finish(&mut self) {
        if let Some(mut out) = self.out.take() {
            let _ = out.flush();
        }
    }
}

//! `mru.log`: every telegram a live unit sent, as received, each line stamped with its arrival
//! time, in the format the file source replays (`2026-12-15T18:30:00.123456Z $PSXN,23,…`). A
//! header line `# t0 <time>` gives the time of the run's tick 0, so that a replay puts every
//! telegram at the tick it arrived at: a run on a vessel replayed in the lab gives the same heave
//! estimate, tick for tick.
//!
//! Times are whole microseconds: the live side rounds each arrival to the microsecond
//! ([`round_us`]) before using it, and the replay reads the same microsecond back.

use std::io::Write;

/// `t` rounded to the microsecond, s.
#[inline]
pub fn round_us(t_s: f64) -> f64 {
    (t_s * 1e6).round() / 1e6
}

/// `epoch_us` (µs since 1970-01-01 UTC) as ISO 8601 with microseconds and `Z`.
pub fn format_iso8601_us(epoch_us: i64) -> String {
    let (days, us_of_day) = (
        epoch_us.div_euclid(86_400_000_000),
        epoch_us.rem_euclid(86_400_000_000),
    );
    // Civil from days (H. Hinnant's algorithm), the inverse of `parse_iso8601`'s.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    let s = us_of_day / 1_000_000;
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}.{:06}Z",
        s / 3600,
        s / 60 % 60,
        s % 60,
        us_of_day % 1_000_000
    )
}

/// The header line that names tick 0's time.
pub const T0_PREFIX: &str = "# t0 ";

/// Writes `mru.log` (buffered; flushed by the caller about once a second and when dropped).
pub struct TelegramLog<W: Write> {
    out: std::io::BufWriter<W>,
    t0_epoch_us: i64,
    line: String,
}

impl<W: Write> TelegramLog<W> {
    /// Starts the log with its header; `t0_epoch_us` is the wall-clock time of tick 0.
    pub fn new(w: W, t0_epoch_us: i64, what: &str) -> std::io::Result<Self> {
        let mut out = std::io::BufWriter::with_capacity(1 << 16, w);
        writeln!(
            out,
            "# mru.log: {what}, as received, each stamped with its arrival"
        )?;
        writeln!(out, "{T0_PREFIX}{}", format_iso8601_us(t0_epoch_us))?;
        Ok(Self {
            out,
            t0_epoch_us,
            line: String::with_capacity(256),
        })
    }

    /// One telegram that arrived `t_s` after tick 0 (already rounded to the microsecond). Its
    /// bytes are written as text (invalid UTF-8 replaced), without its line ending.
    pub fn write(&mut self, t_s: f64, telegram: &[u8]) -> std::io::Result<()> {
        let us = self.t0_epoch_us + (t_s * 1e6).round() as i64;
        let text = String::from_utf8_lossy(telegram.trim_ascii());
        self.line.clear();
        self.line.push_str(&format_iso8601_us(us));
        self.line.push(' ');
        // A line break inside a telegram would split it in two on replay.
        self.line.extend(
            text.chars()
                .map(|c| if c == '\n' || c == '\r' { ' ' } else { c }),
        );
        self.line.push('\n');
        self.out.write_all(self.line.as_bytes())
    }

    pub fn flush(&mut self) -> std::io::Result<()> {
        self.out.flush()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn iso_times_round_trip_to_the_microsecond() {
        for us in [
            0i64,
            1_407_000_000_123_456,
            1_797_357_600_999_999,
            951_782_400_000_001,
        ] {
            let s = format_iso8601_us(us);
            let back = crate::parse_iso8601(&s).unwrap();
            assert_eq!((back * 1e6).round() as i64, us, "{s}");
        }
        assert_eq!(
            format_iso8601_us(1_407_000_000_951_000),
            "2014-08-02T17:20:00.951000Z"
        );
    }
}

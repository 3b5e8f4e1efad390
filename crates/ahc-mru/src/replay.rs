//! A recorded telegram stream (a logger's file), decoded once at load and replayed by time.

use crate::signal::{Decoded, Decoder, Format};
use crate::{Reject, parse_iso8601};

/// One line of a recording: its time from the first heave telegram, s, and what it said.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReplayLine {
    pub t_s: f64,
    /// [`crate::signal::hash_bytes`] of the telegram.
    pub hash: u64,
    pub decoded: Result<Decoded, Reject>,
}

/// A recording ready to replay.
#[derive(Debug, Clone, PartialEq)]
pub struct Replay {
    pub lines: Vec<ReplayLine>,
    /// Largest |heave| of the decoded telegrams, m (before validation).
    pub peak_m: f64,
    /// Time of the last line, s.
    pub duration_s: f64,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReplayError {
    #[error("no heave telegram in the file")]
    NoHeave,
    #[error("untimed lines need a rate > 0 (got {0})")]
    Rate(f64),
}

/// Decodes `text` line by line. A line may start with an ISO-8601 time stamp and white space
/// (`2014-08-01T00:00:00.951Z $PSXN,23,…`, as loggers write them); lines without one follow the
/// previous line by `1 / rate_hz`. Blank lines and `#` comments are skipped; bad lines are kept,
/// with their reason, so that the replay counts them as a live source would.
pub fn prepare_replay(text: &str, format: Format, rate_hz: f64) -> Result<Replay, ReplayError> {
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Err(ReplayError::Rate(rate_hz));
    }
    let mut dec = Decoder::new(format);
    let mut raw: Vec<(Option<f64>, u64, Result<Decoded, Reject>)> = Vec::new();
    for line in text.lines() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let (stamp, telegram) = match line.split_once(char::is_whitespace) {
            Some((s, rest)) if s.starts_with(|c: char| c.is_ascii_digit()) => {
                (Some(parse_iso8601(s)), rest.trim_start())
            }
            _ => (None, line),
        };
        let hash = crate::signal::hash_bytes(telegram.as_bytes());
        let decoded = match stamp {
            Some(None) => Err(Reject::Malformed),
            _ => dec.decode(telegram.as_bytes()),
        };
        raw.push((stamp.flatten(), hash, decoded));
    }
    // Time: stamps where present (relative to the first heave line), else the previous + 1/rate.
    let first = raw
        .iter()
        .position(|(_, _, d)| matches!(d, Ok(Decoded::Heave { .. })))
        .ok_or(ReplayError::NoHeave)?;
    let t_first = raw[first].0;
    let mut lines = Vec::with_capacity(raw.len() - first);
    let mut t = 0.0;
    let mut peak_m: f64 = 0.0;
    for (i, (stamp, hash, decoded)) in raw.into_iter().enumerate().skip(first) {
        t = match (stamp, t_first) {
            (Some(s), Some(f)) => s - f,
            _ if i == first => 0.0,
            _ => t + 1.0 / rate_hz,
        };
        if let Ok(Decoded::Heave { heave_m, .. }) = decoded {
            peak_m = peak_m.max(heave_m.abs());
        }
        lines.push(ReplayLine {
            t_s: t,
            hash,
            decoded,
        });
    }
    Ok(Replay {
        duration_s: lines.last().map_or(0.0, |l| l.t_s),
        lines,
        peak_m,
    })
}

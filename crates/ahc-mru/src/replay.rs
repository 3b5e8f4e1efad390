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
    // `mru.log`'s header: the time of the recording run's tick 0.
    let mut t0: Option<f64> = None;
    for line in text.lines() {
        let line = line.trim();
        if let Some(s) = line.strip_prefix(crate::log::T0_PREFIX) {
            t0 = t0.or(parse_iso8601(s.trim()));
        }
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
    // Time: stamps where present, relative to tick 0 of the run that logged them (`# t0`) or
    // else to the first heave line, to the microsecond (as `mru.log` writes them); lines without
    // a stamp follow the previous + 1/rate.
    let first = raw
        .iter()
        .position(|(_, _, d)| matches!(d, Ok(Decoded::Heave { .. })))
        .ok_or(ReplayError::NoHeave)?;
    let t_first = t0.or(raw[first].0);
    let mut lines = Vec::with_capacity(raw.len() - first);
    let mut t = 0.0;
    let mut peak_m: f64 = 0.0;
    for (i, (stamp, hash, decoded)) in raw.into_iter().enumerate().skip(first) {
        t = match (stamp, t_first) {
            (Some(s), Some(f)) => crate::log::round_us(s - f),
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

/// Width of the zero-phase smoothing of a record's truth, s: a Gaussian kernel with this σ passes
/// the waves (0.04-0.5 Hz, 0.1 % lost at 0.15 Hz) and takes out the telegrams' 1 cm steps (a
/// cut-off near 2.6 Hz). Without it the spline through cm steps at 20 Hz has an acceleration of
/// ±4 m/s² that no hull has, and it would shake the simulated load.
pub const TRUTH_SMOOTHING_S: f64 = 0.05;

/// The ship's heave that a recording tells, for scoring a replay against it: the record's own
/// fixes, as the signal path accepts them (decoded, validated, conditioned), each placed at its
/// stamp minus the unit's `latency_s` (when the unit measured it), smoothed without lag
/// ([`TRUTH_SMOOTHING_S`]). Before the first accepted fix the heave is held at it (a point at
/// t = 0), so the times start at 0 like the replay's. Returns the times (s, strictly increasing)
/// and the heave (m); fewer than two points: `None`.
pub fn truth_points(
    replay: &Replay,
    intake: &mut crate::intake::Intake,
    latency_s: f64,
) -> Option<(Vec<f64>, Vec<f64>)> {
    let (mut t, mut h) = (vec![0.0], vec![f64::NAN]);
    for l in &replay.lines {
        if let Some(f) = intake.accept(l.t_s, l.hash, l.decoded) {
            let tf = f.t_s - latency_s;
            if tf <= 0.0 {
                h[0] = f.heave_m;
            } else if tf > t[t.len() - 1] {
                t.push(tf);
                h.push(f.heave_m);
            }
        }
    }
    if h[0].is_nan() {
        h[0] = *h.get(1)?;
    }
    (t.len() >= 2).then(|| {
        let h = smooth(&t, &h, TRUTH_SMOOTHING_S);
        (t, h)
    })
}

/// Nadaraya-Watson smoothing with a Gaussian kernel of width `sigma_s` over (possibly uneven)
/// times: zero phase, and a point with no neighbour within a few σ keeps its value.
fn smooth(t: &[f64], h: &[f64], sigma_s: f64) -> Vec<f64> {
    let reach = 4.0 * sigma_s;
    let mut lo = 0;
    (0..t.len())
        .map(|i| {
            while t[lo] < t[i] - reach {
                lo += 1;
            }
            let (mut sw, mut swh) = (0.0, 0.0);
            for j in lo..t.len() {
                let d = t[j] - t[i];
                if d > reach {
                    break;
                }
                let w = (-0.5 * (d / sigma_s).powi(2)).exp();
                sw += w;
                swh += w * h[j];
            }
            swh / sw
        })
        .collect()
}

//! Recorded heave: a Seapath `$PSXN,23` NMEA log or a CSV of (time, heave).

use crate::CubicSpline;

/// What a recording file holds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RecordingFormat {
    /// NMEA 0183 lines, each optionally preceded by an ISO-8601 receive time stamp and a space
    /// (`2014-08-01T00:00:00.951000Z $PSXN,23,roll,pitch,heading,heave*hh`). Heave in metres,
    /// **positive down** (Seapath). Lines without a time stamp are taken at `untimed_rate_hz`.
    /// Every sentence's checksum is verified; other sentences are ignored.
    NmeaPsxn23 { untimed_rate_hz: f64 },
    /// `time_s,heave_m` per line, positive up; an optional header line; `#` comments.
    Csv,
}

/// A heave record in the project's convention (seconds, metres, positive up), ready to interpolate.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    pub t_s: Vec<f64>,
    pub heave_m: Vec<f64>,
    /// Lines that were not used, by reason.
    pub skipped: Skipped,
}

#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Skipped {
    pub bad_checksum: usize,
    pub malformed: usize,
    pub time_not_increasing: usize,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RecordingError {
    #[error("holds {0} usable heave samples; at least 2 are needed")]
    TooFewSamples(usize),
    #[error("untimed_rate_hz: must be a finite number > 0")]
    BadRate,
}

impl Recording {
    /// Parses `text`. `invert` flips the sign after the format's own convention is applied;
    /// `remove_mean` subtracts the mean heave; `start_s` drops what comes before that offset.
    pub fn parse(
        text: &str,
        format: RecordingFormat,
        invert: bool,
        remove_mean: bool,
        start_s: f64,
    ) -> Result<Self, RecordingError> {
        let mut t_s = Vec::new();
        let mut heave_m = Vec::new();
        let mut skipped = Skipped::default();
        let mut untimed = 0usize;
        let mut seen_first = false;
        for line in text.lines() {
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let parsed = match format {
                RecordingFormat::NmeaPsxn23 { untimed_rate_hz } => {
                    if !(untimed_rate_hz.is_finite() && untimed_rate_hz > 0.0) {
                        return Err(RecordingError::BadRate);
                    }
                    match parse_nmea_line(line) {
                        NmeaLine::Heave { t, down_m } => {
                            let t = t.unwrap_or_else(|| {
                                untimed += 1;
                                (untimed - 1) as f64 / untimed_rate_hz
                            });
                            Some((t, -down_m))
                        }
                        NmeaLine::Other => None,
                        NmeaLine::BadChecksum => {
                            skipped.bad_checksum += 1;
                            None
                        }
                        NmeaLine::Malformed => {
                            skipped.malformed += 1;
                            None
                        }
                    }
                }
                RecordingFormat::Csv => {
                    let v = parse_csv_line(line);
                    // The first non-comment line may be a header; any other unreadable line counts.
                    if v.is_none() && seen_first {
                        skipped.malformed += 1;
                    }
                    seen_first = true;
                    v
                }
            };
            if let Some((t, h)) = parsed {
                if t_s.last().is_some_and(|&last| t <= last) {
                    skipped.time_not_increasing += 1;
                    continue;
                }
                t_s.push(t);
                heave_m.push(if invert { -h } else { h });
            }
        }
        // Drop what is before the start offset, and make time start at zero.
        if let Some(&t0) = t_s.first() {
            let cut = t_s.partition_point(|&t| t < t0 + start_s);
            t_s.drain(..cut);
            heave_m.drain(..cut);
            if let Some(&first) = t_s.first() {
                t_s.iter_mut().for_each(|t| *t -= first);
            }
        }
        if t_s.len() < 2 {
            return Err(RecordingError::TooFewSamples(t_s.len()));
        }
        if remove_mean {
            let mean = heave_m.iter().sum::<f64>() / heave_m.len() as f64;
            heave_m.iter_mut().for_each(|h| *h -= mean);
        }
        Ok(Self {
            t_s,
            heave_m,
            skipped,
        })
    }

    pub fn duration_s(&self) -> f64 {
        self.t_s[self.t_s.len() - 1] - self.t_s[0]
    }

    pub fn spline(&self) -> CubicSpline {
        CubicSpline::new(self.t_s.clone(), self.heave_m.clone())
    }
}

enum NmeaLine {
    Heave { t: Option<f64>, down_m: f64 },
    Other,
    BadChecksum,
    Malformed,
}

fn parse_nmea_line(line: &str) -> NmeaLine {
    let Some(dollar) = line.find('$') else {
        return NmeaLine::Malformed;
    };
    let stamp = line[..dollar].trim();
    let t = if stamp.is_empty() {
        None
    } else {
        match parse_iso8601(stamp) {
            Some(t) => Some(t),
            None => return NmeaLine::Malformed,
        }
    };
    let sentence = &line[dollar..];
    let Some((body, cs)) = sentence[1..].split_once('*') else {
        return NmeaLine::Malformed;
    };
    let Ok(cs) = u8::from_str_radix(cs.trim(), 16) else {
        return NmeaLine::Malformed;
    };
    if body.bytes().fold(0u8, |a, b| a ^ b) != cs {
        return NmeaLine::BadChecksum;
    }
    let mut fields = body.split(',');
    if fields.next() != Some("PSXN") || fields.next() != Some("23") {
        return NmeaLine::Other;
    }
    // roll, pitch, heading, heave
    match fields.nth(3).and_then(|h| h.parse::<f64>().ok()) {
        Some(down_m) if down_m.is_finite() => NmeaLine::Heave { t, down_m },
        _ => NmeaLine::Malformed,
    }
}

fn parse_csv_line(line: &str) -> Option<(f64, f64)> {
    let mut it = line.split([',', ';', '\t']).map(str::trim);
    let t = it.next()?.parse::<f64>().ok()?;
    let h = it.next()?.parse::<f64>().ok()?;
    (t.is_finite() && h.is_finite()).then_some((t, h))
}

/// Seconds since 1970 of `YYYY-MM-DDTHH:MM:SS[.fff…][Z]` (UTC).
fn parse_iso8601(s: &str) -> Option<f64> {
    let s = s.strip_suffix('Z').unwrap_or(s);
    let (date, time) = s.split_once('T')?;
    let mut d = date.split('-').map(|x| x.parse::<i64>().ok());
    let (y, mo, da) = (d.next()??, d.next()??, d.next()??);
    let mut tm = time.split(':');
    let hh = tm.next()?.parse::<i64>().ok()?;
    let mm = tm.next()?.parse::<i64>().ok()?;
    let ss = tm.next()?.parse::<f64>().ok()?;
    if !(1..=12).contains(&mo)
        || !(1..=31).contains(&da)
        || hh > 23
        || mm > 59
        || !(0.0..61.0).contains(&ss)
    {
        return None;
    }
    // Days from civil (H. Hinnant's algorithm).
    let y = if mo <= 2 { y - 1 } else { y };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let mp = (mo + 9) % 12;
    let doy = (153 * mp + 2) / 5 + da - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    let days = era * 146_097 + doe - 719_468;
    Some(days as f64 * 86_400.0 + (hh * 3600 + mm * 60) as f64 + ss)
}

#[cfg(test)]
pub(crate) fn iso(s: &str) -> Option<f64> {
    parse_iso8601(s)
}

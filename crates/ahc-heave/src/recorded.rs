//! Recorded heave: a Seapath `$PSXN,23` NMEA log or a CSV of (time, heave).

use crate::CubicSpline;

/// What a recording file holds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RecordingFormat {
    /// NMEA 0183 lines, each optionally preceded by an ISO-8601 receive time stamp and a space
    /// (`2014-08-01T00:00:00.951000Z $PSXN,23,roll,pitch,heading,heave*hh`). Heave in metres,
    /// **positive down** (Seapath). Lines without a time stamp are taken at `untimed_rate_hz`.
    /// Parsed by `ahc-mru`: every checksum verified, ranges checked; other sentences ignored.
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

/// One PSXN,23 line (the MRU crate's parser: checksum verified, ranges checked): its time
/// (its own stamp, else the `untimed`-th line at `rate_hz`) and heave, m; a bad line is counted.
fn nmea_line(
    line: &str,
    rate_hz: f64,
    untimed: &mut usize,
    skipped: &mut Skipped,
) -> Option<(f64, f64)> {
    match ahc_mru::parse_stamped(line) {
        Ok((t, ahc_mru::NmeaSentence::Psxn23(s))) => {
            let t = t.unwrap_or_else(|| {
                *untimed += 1;
                (*untimed - 1) as f64 / rate_hz
            });
            Some((t, s.heave_m))
        }
        Ok(_) => None,
        Err(e) if e.reject() == ahc_mru::Reject::Checksum => {
            skipped.bad_checksum += 1;
            None
        }
        Err(_) => {
            skipped.malformed += 1;
            None
        }
    }
}

/// Drops what is before the start offset `start_s`, and makes time start at zero.
fn trim_start(t_s: &mut Vec<f64>, heave_m: &mut Vec<f64>, start_s: f64) {
    if let Some(&t0) = t_s.first() {
        let cut = t_s.partition_point(|&t| t < t0 + start_s);
        t_s.drain(..cut);
        heave_m.drain(..cut);
        if let Some(&first) = t_s.first() {
            t_s.iter_mut().for_each(|t| *t -= first);
        }
    }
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
                    nmea_line(line, untimed_rate_hz, &mut untimed, &mut skipped)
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
        trim_start(&mut t_s, &mut heave_m, start_s);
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

fn parse_csv_line(line: &str) -> Option<(f64, f64)> {
    let mut it = line.split([',', ';', '\t']).map(str::trim);
    let t = it.next()?.parse::<f64>().ok()?;
    let h = it.next()?.parse::<f64>().ok()?;
    (t.is_finite() && h.is_finite()).then_some((t, h))
}

#[cfg(test)]
pub(crate) fn iso(s: &str) -> Option<f64> {
    ahc_mru::parse_iso8601(s)
}

//! NMEA 0183 sentences of a Seapath-style unit, checksums verified on every sentence:
//! `$PSXN,23,roll,pitch,heading,heave*hh` (heave in metres, **positive down**; returned positive
//! up) and `$PSXN,20,horiz,height,heading,rollpitch*hh` (quality: 0 normal, 1 reduced, 2 invalid).
//! A line may start with an ISO-8601 receive time stamp and a space, as loggers write them.

use crate::{MAX_HEAVE_M, Reject};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Psxn23 {
    pub roll_deg: f64,
    pub pitch_deg: f64,
    pub heading_deg: f64,
    /// m, positive up (the sentence's positive-down value negated).
    pub heave_m: f64,
}

/// Quality flags: 0 normal, 1 reduced, 2 invalid.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Psxn20 {
    pub horizontal: u8,
    pub height: u8,
    pub heading: u8,
    pub roll_pitch: u8,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NmeaSentence {
    Psxn23(Psxn23),
    Psxn20(Psxn20),
    /// A valid sentence of another kind (checksum verified), ignored here.
    Other,
}

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum NmeaError {
    #[error("NMEA: not a sentence ({0})")]
    Malformed(&'static str),
    #[error("NMEA: checksum {got:02X}, the sentence's is {expected:02X}")]
    Checksum { got: u8, expected: u8 },
    #[error("NMEA: {0} out of range")]
    OutOfRange(&'static str),
    #[error("NMEA: {0} is not a finite number")]
    NotFinite(&'static str),
    #[error("NMEA: time stamp unreadable")]
    TimeStamp,
}

impl NmeaError {
    pub fn reject(&self) -> Reject {
        match self {
            NmeaError::Malformed(_) | NmeaError::TimeStamp => Reject::Malformed,
            NmeaError::Checksum { .. } => Reject::Checksum,
            NmeaError::OutOfRange(_) => Reject::OutOfRange,
            NmeaError::NotFinite(_) => Reject::NotFinite,
        }
    }
}

/// Parses one sentence (`$...*hh`, surrounding white space allowed).
pub fn parse_nmea(sentence: &str) -> Result<NmeaSentence, NmeaError> {
    let body = checked_body(sentence.trim())?;
    let mut f = body.split(',');
    if f.next() != Some("PSXN") {
        return Ok(NmeaSentence::Other);
    }
    match f.next() {
        Some("23") => psxn23(f),
        Some("20") => psxn20(f),
        _ => Ok(NmeaSentence::Other),
    }
}

/// The text between `$` and `*hh`, its XOR checksum verified.
fn checked_body(s: &str) -> Result<&str, NmeaError> {
    let body = s.strip_prefix('$').ok_or(NmeaError::Malformed("no '$'"))?;
    let (body, cs) = body
        .split_once('*')
        .ok_or(NmeaError::Malformed("no checksum"))?;
    if cs.len() != 2 {
        return Err(NmeaError::Malformed("checksum is not two hex digits"));
    }
    let expected = u8::from_str_radix(cs, 16)
        .map_err(|_| NmeaError::Malformed("checksum is not two hex digits"))?;
    let got = body.bytes().fold(0u8, |a, b| a ^ b);
    if got != expected {
        return Err(NmeaError::Checksum { got, expected });
    }
    Ok(body)
}

/// A field as a finite number.
fn num(v: Option<&str>, what: &'static str) -> Result<f64, NmeaError> {
    let x: f64 = v
        .ok_or(NmeaError::Malformed("missing field"))?
        .trim()
        .parse()
        .map_err(|_| NmeaError::Malformed("field is not a number"))?;
    if x.is_finite() {
        Ok(x)
    } else {
        Err(NmeaError::NotFinite(what))
    }
}

/// `PSXN,23`: roll, pitch, heading, heave (down positive on the wire), each in its range.
fn psxn23<'a>(mut f: impl Iterator<Item = &'a str>) -> Result<NmeaSentence, NmeaError> {
    let roll_deg = num(f.next(), "roll")?;
    let pitch_deg = num(f.next(), "pitch")?;
    let heading_deg = num(f.next(), "heading")?;
    let down = num(f.next(), "heave")?;
    if roll_deg.abs() > 180.0 {
        return Err(NmeaError::OutOfRange("roll"));
    }
    if pitch_deg.abs() > 90.0 {
        return Err(NmeaError::OutOfRange("pitch"));
    }
    if !(0.0..=360.0).contains(&heading_deg) {
        return Err(NmeaError::OutOfRange("heading"));
    }
    if down.abs() > MAX_HEAVE_M {
        return Err(NmeaError::OutOfRange("heave"));
    }
    Ok(NmeaSentence::Psxn23(Psxn23 {
        roll_deg,
        pitch_deg,
        heading_deg,
        heave_m: -down,
    }))
}

/// `PSXN,20`: the four quality flags, each 0, 1 or 2.
fn psxn20<'a>(mut f: impl Iterator<Item = &'a str>) -> Result<NmeaSentence, NmeaError> {
    let mut q = [0u8; 4];
    for (slot, what) in q
        .iter_mut()
        .zip(["horizontal", "height", "heading", "roll/pitch"])
    {
        let v = f
            .next()
            .ok_or(NmeaError::Malformed("missing field"))?
            .trim();
        *slot = match v {
            "0" => 0,
            "1" => 1,
            "2" => 2,
            _ => return Err(NmeaError::OutOfRange(what)),
        };
    }
    Ok(NmeaSentence::Psxn20(Psxn20 {
        horizontal: q[0],
        height: q[1],
        heading: q[2],
        roll_pitch: q[3],
    }))
}

/// A logged line: optional ISO-8601 time stamp (seconds since 1970, UTC), then the sentence.
pub fn parse_stamped(line: &str) -> Result<(Option<f64>, NmeaSentence), NmeaError> {
    let line = line.trim();
    let dollar = line.find('$').ok_or(NmeaError::Malformed("no '$'"))?;
    let stamp = line[..dollar].trim();
    let t = if stamp.is_empty() {
        None
    } else {
        Some(parse_iso8601(stamp).ok_or(NmeaError::TimeStamp)?)
    };
    Ok((t, parse_nmea(&line[dollar..])?))
}

/// Seconds since 1970 of `YYYY-MM-DDTHH:MM:SS[.fff…][Z]` (UTC).
pub fn parse_iso8601(s: &str) -> Option<f64> {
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
        || !(0..=23).contains(&hh)
        || !(0..=59).contains(&mm)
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

/// Formats a `$PSXN,23` sentence with its checksum (for `ahc mru-sim` and tests); `heave_m` positive
/// up, written positive down as the sentence has it.
pub fn format_psxn23(roll_deg: f64, pitch_deg: f64, heading_deg: f64, heave_m: f64) -> String {
    // `+ 0.0` turns a negative zero into a positive one ("-0.00" is valid but looks like an error).
    let body = format!(
        "PSXN,23,{:.2},{:.2},{:.2},{:.2}",
        roll_deg + 0.0,
        pitch_deg + 0.0,
        heading_deg + 0.0,
        -heave_m + 0.0
    );
    let cs = body.bytes().fold(0u8, |a, b| a ^ b);
    format!("${body}*{cs:02X}\r\n")
}

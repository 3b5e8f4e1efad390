//! A stand-in unit's side of the wire (`ahc mru-sim`): what it measured at each telegram's time,
//! and the telegram it sends, TSS1 or `$PSXN,23` (a settled, aided unit), with the corruption a
//! test asks for.

use crate::signal::{Attitude, Decoded, Format};
use crate::{ReplayError, Tss1, Tss1Status, format_psxn23, format_tss1, prepare_replay};

/// One telegram to send.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Sent {
    /// From the start, s.
    pub t_s: f64,
    /// Heave where the unit is, m positive up, and its acceleration, m/s².
    pub heave_m: f64,
    pub acc_m_s2: f64,
    /// The ship's roll and pitch as the unit reports them (0 off a vessel).
    pub attitude: Attitude,
}

impl Sent {
    /// Its telegram: `$PSXN,23` (`nmea`) or TSS1.
    pub fn telegram(&self, nmea: bool) -> String {
        let (roll_deg, pitch_deg) = self.attitude.unit_deg();
        if nmea {
            return format_psxn23(roll_deg, pitch_deg, 0.0, self.heave_m);
        }
        format_tss1(&Tss1 {
            horizontal_acc_m_s2: 0.0,
            vertical_acc_m_s2: self.acc_m_s2,
            heave_m: self.heave_m,
            status: Tss1Status {
                aiding: b'F',
                settled: true,
            },
            roll_deg,
            pitch_deg,
        })
    }
}

/// A telegram made bad: byte 10 is a heave digit in both formats, so flipping it is a checksum
/// error (NMEA) or a jump (TSS1).
pub fn corrupt(line: &mut [u8]) {
    if let Some(b) = line.get_mut(10) {
        *b = if *b == b'9' { b'1' } else { b'9' };
    }
}

/// A recording's heave fixes to send again, at their own times or at `rate` [1/s] if given.
pub fn from_recording(text: &str, rate: Option<f64>) -> Result<Vec<Sent>, ReplayError> {
    let r = prepare_replay(text, Format::Auto, rate.unwrap_or(10.0))?;
    let mut out: Vec<Sent> = r
        .lines
        .iter()
        .filter_map(|l| match l.decoded {
            Ok(Decoded::Heave { heave_m, .. }) => Some(Sent {
                t_s: l.t_s,
                heave_m,
                ..Sent::default()
            }),
            _ => None,
        })
        .collect();
    if let Some(rate) = rate {
        for (i, p) in out.iter_mut().enumerate() {
            p.t_s = i as f64 / rate;
        }
    }
    Ok(out)
}

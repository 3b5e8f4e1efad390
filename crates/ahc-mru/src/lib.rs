//! Telegrams of motion reference units (Kongsberg Seatex MRU / Seapath, SBG, iXblue, …), parsed and
//! validated. Every parser takes arbitrary bytes and returns a typed result; none panics (tested
//! with proptest). Units: SI, heave positive **up** in every parsed value, whatever the telegram's
//! own convention.

mod nmea;
mod tss1;

pub use nmea::{NmeaError, NmeaSentence, Psxn20, Psxn23, parse_iso8601, parse_nmea, parse_stamped};
pub use tss1::{Tss1, Tss1Error, Tss1Status, format_tss1, parse_tss1};

/// Why a telegram was dropped, as counted by kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Reject {
    Malformed,
    Checksum,
    OutOfRange,
    NotFinite,
    Unsupported,
}

/// Largest heave any unit reports that this system accepts, m (the Seapath record's peak is 3.5 m;
/// units saturate at ±10-50 m).
pub const MAX_HEAVE_M: f64 = 50.0;

#[cfg(test)]
mod tests;

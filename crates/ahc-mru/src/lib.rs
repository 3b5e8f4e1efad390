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

impl Reject {
    pub const ALL: [Reject; 5] = [
        Reject::Malformed,
        Reject::Checksum,
        Reject::OutOfRange,
        Reject::NotFinite,
        Reject::Unsupported,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Reject::Malformed => "malformed",
            Reject::Checksum => "checksum",
            Reject::OutOfRange => "out_of_range",
            Reject::NotFinite => "not_finite",
            Reject::Unsupported => "unsupported",
        }
    }
}

/// Counts of dropped telegrams by kind (allocation-free).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RejectCounts([u64; 5]);

impl RejectCounts {
    pub fn add(&mut self, r: Reject) {
        self.0[r as usize] += 1;
    }
    pub fn get(&self, r: Reject) -> u64 {
        self.0[r as usize]
    }
    pub fn total(&self) -> u64 {
        self.0.iter().sum()
    }
}

/// Largest heave any unit reports that this system accepts, m (the Seapath record's peak is 3.5 m;
/// units saturate at ±10-50 m).
pub const MAX_HEAVE_M: f64 = 50.0;

#[cfg(test)]
mod tests;

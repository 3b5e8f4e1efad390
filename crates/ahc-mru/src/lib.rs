//! Telegrams of motion reference units (Kongsberg Seatex MRU / Seapath, SBG, iXblue, …), parsed and
//! validated. Every parser takes arbitrary bytes and returns a typed result; none panics (tested
//! with proptest). Units: SI, heave positive **up** in every parsed value, whatever the telegram's
//! own convention.

pub mod attitude;
pub mod chain;
pub mod estimate;
pub mod intake;
pub mod log;
pub mod model;
mod nmea;
mod replay;
pub mod sender;
pub mod signal;
mod tss1;
pub mod waves;

pub use nmea::{
    NmeaError, NmeaSentence, Psxn20, Psxn23, format_psxn23, parse_iso8601, parse_nmea,
    parse_stamped,
};
pub use replay::{Replay, ReplayError, ReplayLine, prepare_replay, truth_points};
pub use tss1::{Tss1, Tss1Error, Tss1Status, format_tss1, parse_tss1};

/// Why a telegram was dropped, as counted by kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Reject {
    /// Not a telegram of the expected format (layout, length, characters, time stamp).
    Malformed,
    /// NMEA checksum wrong.
    Checksum,
    /// A field outside what the format or the unit allows.
    OutOfRange,
    /// NaN or infinity.
    NotFinite,
    /// The unit says its heave is invalid (`$PSXN,20` height quality 2).
    StatusInvalid,
    /// A jump beyond what the vessel can do between two telegrams.
    Outlier,
    /// Time stamp before the previous telegram's.
    TimeBackwards,
    /// The same telegram again, closer than the minimum interval.
    Duplicate,
    /// A different telegram closer than the minimum interval.
    Burst,
    /// Input longer than any telegram (a line of more than 512 bytes).
    Oversized,
    /// The first telegram after a start or a gap, held back until the next one agrees with it
    /// (not an error: one per acquisition; two or more when the first values disagree).
    Unconfirmed,
    /// A datagram from another sender than the unit's (one unit, one stream: a second stream on
    /// the port would otherwise interleave with the unit's and win the burst check).
    ForeignSender,
}

impl Reject {
    pub const ALL: [Reject; 12] = [
        Reject::Malformed,
        Reject::Checksum,
        Reject::OutOfRange,
        Reject::NotFinite,
        Reject::StatusInvalid,
        Reject::Outlier,
        Reject::TimeBackwards,
        Reject::Duplicate,
        Reject::Burst,
        Reject::Oversized,
        Reject::Unconfirmed,
        Reject::ForeignSender,
    ];

    /// Position in [`Reject::ALL`], for counters kept in an array.
    pub fn index(self) -> usize {
        self as usize
    }

    pub fn name(self) -> &'static str {
        match self {
            Reject::Malformed => "malformed",
            Reject::Checksum => "checksum",
            Reject::OutOfRange => "out-of-range",
            Reject::NotFinite => "not-finite",
            Reject::StatusInvalid => "status-invalid",
            Reject::Outlier => "outlier",
            Reject::TimeBackwards => "time-backwards",
            Reject::Duplicate => "duplicate",
            Reject::Burst => "burst",
            Reject::Oversized => "oversized",
            Reject::Unconfirmed => "unconfirmed",
            Reject::ForeignSender => "foreign-sender",
        }
    }
}

/// Largest heave any unit reports that this system accepts, m (the Seapath record's peak is 3.5 m;
/// units saturate at ±10-50 m).
pub const MAX_HEAVE_M: f64 = 50.0;

#[cfg(test)]
mod tests;

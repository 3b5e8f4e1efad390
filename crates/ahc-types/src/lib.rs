//! The project's vocabulary, at the bottom of the tree (issue 26 item 3): one type for the
//! motion of a point ([`Motion`]: position, rate, acceleration) and the names that the tasks
//! (`ahc-task`), the wire (`ahc-msg`) and the record (`ahc-record`, `ahc-report`) share: why the
//! brake is on, why the task is in its safe state, what a controller change was and who asked
//! for it, the set-point buffer's length, the stall histogram's bins; and the group's processes
//! ([`ProcessName`]), which the wire's topology (`ahc-ipc`) and the launcher name alike.
//!
//! It depends on nothing, so that the wire types depend on no domain crate: `ahc-msg` carries
//! these values, `ahc-task` gives them their meaning.

/// The vertical motion of a point: position m (positive up), rate m/s, acceleration m/s². The
/// ship's heave at a point of the vessel (its truth, or what a unit measured and the estimator
/// made of it).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Motion {
    pub pos_m: f64,
    pub vel_m_s: f64,
    pub acc_m_s2: f64,
}

/// Why the drive applies the brake (`PlantSample::brake` carries it as its `u32`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum BrakeCause {
    /// No fresh command for the ride-through: the drive's own watchdog.
    NoCommand = 1,
    /// The controller asks for it (its safe state).
    Requested = 2,
}

/// How a brake request wants the drum stopped before the brake sets (the drive's safe stop 1,
/// `ahc_task::drive`). On the wire, `ValveCommand::brake_request` carries [`Stop::code`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum Stop {
    /// An input lost: the displacement held for the short-loss window (a loss that ends inside
    /// it resumes without a stop), then the drum slowed at a limited deceleration.
    Ramp = 1,
    /// A trip of the winch's envelope: the drum brought to rest at once.
    Halt = 2,
}

impl Stop {
    /// The wire's code: 0 no request, else the kind's.
    pub fn code(s: Option<Self>) -> u32 {
        s.map_or(0, |s| s as u32)
    }

    /// From the wire's code. A code this build does not know is taken as the firmest stop.
    pub fn from_code(c: u32) -> Option<Self> {
        match c {
            0 => None,
            1 => Some(Self::Ramp),
            _ => Some(Self::Halt),
        }
    }
}

/// Who asked for a controller change.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[repr(u32)]
pub enum Requester {
    #[default]
    Schedule = 1,
    Operator = 2,
}

/// What a controller change was.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[repr(u32)]
pub enum ChangeKind {
    #[default]
    None = 0,
    Switch = 1,
    Retune = 2,
}

/// Why the controller task took its safe state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum SafeCause {
    /// An input stopped for the ride-through and came back from the same process (or has not
    /// come back yet): a stall longer than `ride_through_s`.
    Stall = 0,
    /// An input stopped and came back from another process (the peer died and the launcher
    /// restarted it), or, in lockstep, a peer is gone.
    DeadPeer = 1,
    /// Samples kept coming for the ride-through but were refused.
    RefusedInput = 2,
    /// Heave samples kept coming for the ride-through but the feeder marked them invalid.
    MruInvalid = 3,
    /// The controller's output was not finite.
    NonFiniteOutput = 4,
    /// The winch's envelope tripped (`ahc_task::winch::Trip`): the drum past n_max by its
    /// margin, the rope slack (tension below `t_min`), overloaded (above `t_max`), or the piston
    /// at its stop while driven further.
    Overspeed = 5,
    SlackRope = 6,
    Overload = 7,
    PistonAtStop = 8,
    /// The drive applied its brake on its own watchdog while the task ran (its plant samples
    /// say so): its commands did not reach the drive for the ride-through.
    DriveWatchdog = 9,
}

impl SafeCause {
    /// How many causes there are (the length of every by-cause array).
    pub const COUNT: usize = 10;
    pub const ALL: [SafeCause; Self::COUNT] = [
        Self::Stall,
        Self::DeadPeer,
        Self::RefusedInput,
        Self::MruInvalid,
        Self::NonFiniteOutput,
        Self::Overspeed,
        Self::SlackRope,
        Self::Overload,
        Self::PistonAtStop,
        Self::DriveWatchdog,
    ];

    /// The name `summary.json` uses.
    pub fn name(self) -> &'static str {
        match self {
            Self::Stall => "stall",
            Self::DeadPeer => "dead_peer",
            Self::RefusedInput => "refused_input",
            Self::MruInvalid => "mru_invalid",
            Self::NonFiniteOutput => "nonfinite_output",
            Self::Overspeed => "overspeed",
            Self::SlackRope => "slack_rope",
            Self::Overload => "overload",
            Self::PistonAtStop => "piston_at_stop",
            Self::DriveWatchdog => "drive_watchdog",
        }
    }
}

/// Ticks of valve current a command carries beyond its own (the set-point buffer the drive
/// plays when commands stop: `ahc_task::plan`).
pub const PLAN_TICKS: usize = 16;

/// Which entry of the buffer of the command of tick `seq` holds what it says for tick `k`
/// (≥ `seq`): `None` for the command's own tick, then entry 0, 1, …, and past the buffer's end its
/// last entry, held. The one rule for the drive's current and the trace's set-points alike.
#[inline]
pub fn plan_entry(seq: u64, k: u64) -> Option<usize> {
    match k.saturating_sub(seq) {
        0 => None,
        j => Some((j as usize - 1).min(PLAN_TICKS - 1)),
    }
}

/// Lower edges of the stall-length histogram's bins, ticks: bin `i` counts gaps of
/// `STALL_BINS_TICKS[i] ..< STALL_BINS_TICKS[i + 1]` ticks, the last one everything longer. The
/// default ride-through (20 ticks) is an edge, so the bins below it are the gaps bridged.
pub const STALL_BINS_TICKS: [u64; 9] = [1, 2, 3, 5, 10, 20, 50, 100, 1000];

mod process;
pub use process::{Phase, ProcessDecl, ProcessName, RtClass, UnknownProcess};

#[cfg(test)]
mod tests {
    use super::*;

    /// Every cause is in `ALL` at its own value (the by-cause arrays are indexed by it), under
    /// a name of its own.
    #[test]
    fn every_safe_cause_is_listed_at_its_index_with_a_name_of_its_own() {
        for (i, c) in SafeCause::ALL.iter().enumerate() {
            assert_eq!(*c as usize, i);
        }
        let mut names: Vec<_> = SafeCause::ALL.iter().map(|c| c.name()).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), SafeCause::COUNT);
    }
}

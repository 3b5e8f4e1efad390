//! What the task counts about its inputs and its safe state (what `summary.json` reports): each
//! gap in its inputs by length, and each safe-state episode by its cause. Fixed arrays: nothing
//! here allocates.

use crate::{STALL_BINS_TICKS, SafeCause};

/// What the caller had for one input at a tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Input<T> {
    /// A sample admitted this tick (possibly of an earlier tick: its `seq` says).
    Admitted(T),
    /// Nothing new came, or only a sample time-stamped too long ago: a stall of the host or of
    /// the peer, or a peer that is gone.
    Missing,
    /// A sample came and was refused (values implausible or non-finite).
    Refused,
    /// A heave came that the feeder marks invalid (the unit's own status, a lost unit).
    Invalid,
}

impl<T> From<Option<T>> for Input<T> {
    fn from(o: Option<T>) -> Self {
        o.map_or(Self::Missing, Self::Admitted)
    }
}

impl<T: Copy> Input<T> {
    pub fn admitted(&self) -> Option<T> {
        match self {
            Self::Admitted(t) => Some(*t),
            _ => None,
        }
    }

    pub fn map<U>(&self, f: impl FnOnce(&T) -> U) -> Input<U> {
        match self {
            Self::Admitted(t) => Input::Admitted(f(t)),
            Self::Missing => Input::Missing,
            Self::Refused => Input::Refused,
            Self::Invalid => Input::Invalid,
        }
    }
}

/// The counts (telemetry carries them; `summary.json` reports them).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Accounts {
    /// Safe-state episodes by [`SafeCause`] (index: the cause's value). An episode still open
    /// counts under the cause it started with.
    pub safe_episodes: [u32; SafeCause::COUNT],
    /// Gaps in the inputs by length ([`STALL_BINS_TICKS`]): runs of consecutive ticks at which a
    /// heave or plant sample of that tick was missing (nothing came; refused and invalid ones
    /// are counted by the caller's refusals and the MRU's quality). Counted when the gap closes.
    pub stall_lengths: [u32; 9],
}

impl Accounts {
    /// Episodes by cause name ([`SafeCause::name`]).
    pub fn episodes_by_cause(&self) -> impl Iterator<Item = (&'static str, u32)> + '_ {
        SafeCause::ALL
            .iter()
            .map(|c| (c.name(), self.safe_episodes[*c as usize]))
    }

    /// The stall-length histogram as `(from, to, count)`: gaps of `from ..< to` ticks (`to`
    /// `None` for the last bin).
    pub fn stall_bins(&self) -> impl Iterator<Item = (u64, Option<u64>, u32)> + '_ {
        STALL_BINS_TICKS.iter().enumerate().map(|(i, &from)| {
            let to = STALL_BINS_TICKS.get(i + 1).copied();
            (from, to, self.stall_lengths[i])
        })
    }
}

/// One input's recent history, for the cause of an episode.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct InputSeen {
    /// Since its last admitted sample: one came and was refused / marked invalid.
    refused: bool,
    invalid: bool,
    /// The process the last admitted sample came from (0: not known).
    pub(crate) origin: u32,
}

impl InputSeen {
    pub(crate) fn see<T>(&mut self, i: &Input<T>, origin: impl Fn(&T) -> u32) {
        match i {
            Input::Admitted(t) => {
                *self = Self {
                    origin: origin(t),
                    ..Self::default()
                }
            }
            Input::Missing => {}
            Input::Refused => self.refused = true,
            Input::Invalid => self.invalid = true,
        }
    }

    /// Why this input, now too old, brings the safe state.
    pub(crate) fn cause(&self) -> SafeCause {
        if self.invalid {
            SafeCause::MruInvalid
        } else if self.refused {
            SafeCause::RefusedInput
        } else {
            SafeCause::Stall
        }
    }
}

/// The bookkeeping of [`Accounts`]: the open gap and the open episode.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct Bookkeeper {
    pub(crate) accounts: Accounts,
    gap_ticks: u64,
    /// The open episode's cause, and the origins of the inputs when it started.
    open: Option<(SafeCause, [u32; 2])>,
}

impl Bookkeeper {
    /// Ticks the task did not run (its process woke late): part of the gap open, or one.
    pub(crate) fn skipped(&mut self, ticks: u64) {
        self.gap_ticks += ticks;
    }

    /// Tick by tick: whether an input of this tick was missing.
    pub(crate) fn gap(&mut self, missing: bool) {
        if missing {
            self.gap_ticks += 1;
        } else if self.gap_ticks > 0 {
            let bin = STALL_BINS_TICKS
                .iter()
                .rposition(|&edge| self.gap_ticks >= edge)
                .unwrap_or(0);
            self.accounts.stall_lengths[bin] += 1;
            self.gap_ticks = 0;
        }
    }

    /// An episode starts (`origins`: of the heave and plant samples before it).
    pub(crate) fn enter(&mut self, cause: SafeCause, origins: [u32; 2]) {
        if self.open.is_none() {
            self.accounts.safe_episodes[cause as usize] += 1;
            self.open = Some((cause, origins));
        }
    }

    /// The episode ends on samples from `origins`: a stall whose samples now come from another
    /// process was a dead peer.
    pub(crate) fn leave(&mut self, origins: [u32; 2]) {
        // (An origin 0 is not known yet: the first samples after a late start are no restart.)
        let restarted =
            |before: [u32; 2]| before.iter().zip(origins).any(|(&b, o)| b != 0 && b != o);
        if let Some((SafeCause::Stall, before)) = self.open
            && restarted(before)
        {
            self.accounts.safe_episodes[SafeCause::Stall as usize] -= 1;
            self.accounts.safe_episodes[SafeCause::DeadPeer as usize] += 1;
        }
        self.open = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaps_are_binned_by_length_when_they_close() {
        let mut b = Bookkeeper::default();
        for len in [1u64, 2, 4, 19, 20, 1500] {
            for _ in 0..len {
                b.gap(true);
            }
            b.gap(false);
        }
        // An open gap is not counted yet.
        b.gap(true);
        assert_eq!(b.accounts.stall_lengths, [1, 1, 1, 0, 1, 1, 0, 0, 1]);
    }

    #[test]
    fn a_stall_that_comes_back_from_another_process_is_a_dead_peer() {
        let mut b = Bookkeeper::default();
        b.enter(SafeCause::Stall, [7, 8]);
        b.enter(SafeCause::Stall, [7, 8]);
        b.leave([7, 8]);
        b.enter(SafeCause::Stall, [7, 8]);
        b.leave([7, 9]);
        b.enter(SafeCause::MruInvalid, [7, 9]);
        b.leave([10, 9]);
        // A late start: no sample seen before the episode, so no restart after it.
        b.enter(SafeCause::Stall, [0, 0]);
        b.leave([7, 9]);
        assert_eq!(b.accounts.safe_episodes, [2, 1, 0, 1, 0, 0, 0, 0, 0, 0]);
    }

    #[test]
    fn the_cause_is_what_came_since_the_last_good_sample() {
        let mut s = InputSeen::default();
        let origin = |o: &u32| *o;
        s.see(&Input::Refused, origin);
        s.see(&Input::Missing, origin);
        assert_eq!(s.cause(), SafeCause::RefusedInput);
        s.see(&Input::Invalid, origin);
        assert_eq!(s.cause(), SafeCause::MruInvalid);
        s.see(&Input::Admitted(5), origin);
        assert_eq!((s.cause(), s.origin), (SafeCause::Stall, 5));
    }
}

//! The processes of the group, named and declared once: each one's place in the tick, its
//! real-time class and whether it may be restarted ([`ProcessName::decl`]). The launcher's
//! process list, the run file's `[phases_us]`, `[controller_rt]`/`[peers_rt]` and `[supervision]`,
//! and the wire's topology (`ahc_ipc::topology`, which adds each topic's publisher and
//! subscribers) take them from here.

/// A process of the group. [`ProcessName::ALL`] is the order the launcher starts them in: the
/// monitor first, so that nothing is published before it listens.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum ProcessName {
    Monitor,
    PlantProcess,
    RtController,
    MruFeeder,
}

impl ProcessName {
    /// Every process, in start order.
    pub const ALL: [ProcessName; 4] = [
        ProcessName::Monitor,
        ProcessName::PlantProcess,
        ProcessName::RtController,
        ProcessName::MruFeeder,
    ];

    /// The binary's name, and the name in a run file's `[supervision]`.
    pub const fn as_str(self) -> &'static str {
        match self {
            ProcessName::Monitor => "monitor",
            ProcessName::PlantProcess => "plant-process",
            ProcessName::RtController => "rt-controller",
            ProcessName::MruFeeder => "mru-feeder",
        }
    }

    /// Its position in [`ProcessName::ALL`] (an index into per-process arrays).
    pub const fn index(self) -> usize {
        self as usize
    }

    /// The names of all, for a message: "monitor, plant-process, …".
    pub fn list() -> String {
        Self::ALL.map(Self::as_str).join(", ")
    }

    /// The declaration of this process: the one table of who runs where and how.
    pub const fn decl(self) -> ProcessDecl {
        use ProcessName::*;
        use RtClass::{Controller, Peer};
        match self {
            // Drains its subscriptions every 10 ms at normal priority off the loops' cores; it
            // holds the run's record, so a restart would begin a second one.
            Monitor => ProcessDecl {
                phase: None,
                rt: RtClass::None,
                restartable: false,
            },
            // One heave sample's way through the tick: the feeder publishes it, the controller
            // acts on it, the plant applies the command.
            MruFeeder => ProcessDecl {
                phase: Some(Phase::Feeder),
                rt: Peer,
                restartable: true,
            },
            RtController => ProcessDecl {
                phase: Some(Phase::Controller),
                rt: Controller,
                restartable: true,
            },
            PlantProcess => ProcessDecl {
                phase: Some(Phase::Plant),
                rt: Peer,
                restartable: true,
            },
        }
    }
}

/// How one process of the group runs ([`ProcessName::decl`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ProcessDecl {
    /// Its slot in the 1 ms tick; `None`: not on the tick.
    pub phase: Option<Phase>,
    /// Which real-time settings of a run file it takes.
    pub rt: RtClass,
    /// Whether a run file's `[supervision]` may have the launcher start it again.
    pub restartable: bool,
}

/// A slot in the tick, in the order a heave sample passes them; its offset from the tick's start
/// is the run file's `[phases_us]` entry of the same name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Phase {
    Feeder,
    Controller,
    Plant,
}

impl Phase {
    /// Every slot, in the tick's order.
    pub const ALL: [Phase; 3] = [Phase::Feeder, Phase::Controller, Phase::Plant];

    /// Its index in [`Phase::ALL`] (and in a run's `phases_us` array).
    pub const fn index(self) -> usize {
        self as usize
    }
}

/// The real-time settings a process runs with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RtClass {
    /// `[controller_rt]`: the control law's loop (its own core, the highest priority).
    Controller,
    /// `[peers_rt]`: the loops beside it (feeder, plant).
    Peer,
    /// None: normal priority, off the cores the loops are pinned to.
    None,
}

impl std::fmt::Display for ProcessName {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for ProcessName {
    type Err = UnknownProcess;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|p| p.as_str() == s)
            .ok_or_else(|| UnknownProcess(s.to_string()))
    }
}

/// A name that is not one of [`ProcessName::ALL`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UnknownProcess(pub String);

impl std::fmt::Display for UnknownProcess {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "'{}' is not a process of the group ({})",
            self.0,
            ProcessName::list()
        )
    }
}

impl std::error::Error for UnknownProcess {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_the_index_is_the_start_order() {
        for (i, p) in ProcessName::ALL.into_iter().enumerate() {
            assert_eq!(p.index(), i);
            assert_eq!(p.as_str().parse::<ProcessName>(), Ok(p));
        }
        assert_eq!(ProcessName::ALL[0], ProcessName::Monitor);
        let e = "plant".parse::<ProcessName>().unwrap_err();
        assert!(e.to_string().contains("monitor, plant-process"), "{e}");
    }

    #[test]
    fn each_slot_of_the_tick_has_one_process_and_only_the_off_tick_one_is_not_restartable() {
        for ph in Phase::ALL {
            let on: Vec<_> = ProcessName::ALL
                .into_iter()
                .filter(|p| p.decl().phase == Some(ph))
                .collect();
            assert_eq!(on.len(), 1, "{ph:?}: {on:?}");
        }
        for p in ProcessName::ALL {
            let d = p.decl();
            assert_eq!(d.phase.is_some(), d.rt != RtClass::None, "{p}");
            assert_eq!(d.restartable, d.phase.is_some(), "{p}");
        }
    }
}

//! The processes of the group, named once (the launcher, the wire's topology and the run file's
//! `[supervision]` take them from here).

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
}

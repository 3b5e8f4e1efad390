//! The group's topology, declared once (issue 26 item 2): each topic with its message type, the
//! process that publishes it, the processes that subscribe to it and its slot in the tick (its
//! publisher's, from the processes' declaration in `ahc_types::process`). A process opens its topics
//! as a [`Member`] of the group, which refuses a role the declaration does not give it, and
//! whose one connection check (the launcher's READY) covers every topic it opened: no process
//! lists its services or counts its peers by hand.
//!
//! Observers that come and go (`ahc top`, the remote bridge, the launcher's heartbeat) are not
//! members: they subscribe through [`crate::Group`] directly and are never waited for.

use crate::{Group, IpcError, Pub, Service, Sub, connected, describe};
use ahc_msg::{
    GroupEvent, HeaveSample, LiveRow, PlantSample, Progress, SheaveSlew, Telemetry, TruthSample,
    ValveCommand, WindowSummary,
};
use ahc_types::Phase;
use ahc_types::ProcessName::{self, Monitor, MruFeeder, PlantProcess, RtController};
use core::fmt::Debug;
use iceoryx2::prelude::ZeroCopySend;

/// A topic: its message type (the implementor), its name and who is on it.
pub trait Topic: Debug + Copy + ZeroCopySend + 'static {
    const NAME: &'static str;
    /// The one process that publishes it.
    const PUBLISHER: ProcessName;
    /// The processes of the group that subscribe to it (the running group waits for them all).
    const SUBSCRIBED_BY: &'static [ProcessName];
    /// When its subscribers read a sample, against the tick it is published in.
    const TIMING: Timing = Timing::SameTick;
}

/// When a topic's sample is read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Timing {
    /// Later in the tick it is published in (heave, truth, command).
    SameTick,
    /// At the next tick: plant-process publishes plant(k + 1) at its phase of tick k, which the
    /// controller reads at its phase of tick k + 1.
    NextTick,
    /// Not on the tick: published when something happens (`ahc ctl`'s sheave moves), each
    /// sample stamped with the tick it acts at.
    Asynchronous,
}

/// One row of the topology, for a table or a check.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TopicInfo {
    pub name: &'static str,
    pub publisher: ProcessName,
    pub subscribed_by: &'static [ProcessName],
    pub timing: Timing,
}

impl TopicInfo {
    const fn of<T: Topic>() -> Self {
        Self {
            name: T::NAME,
            publisher: T::PUBLISHER,
            subscribed_by: T::SUBSCRIBED_BY,
            timing: T::TIMING,
        }
    }

    /// Its slot in the tick: its publisher's ([`ProcessName::decl`]); `None` for a topic
    /// published off the tick (the monitor's).
    pub const fn phase(&self) -> Option<Phase> {
        self.publisher.decl().phase
    }
}

/// Every topic, in the order of a tick (the control service, request-response from `ahc ctl` to
/// rt-controller, is apart: [`Group::control`]).
pub const TOPICS: [TopicInfo; 10] = [
    TopicInfo::of::<TruthSample>(),
    TopicInfo::of::<HeaveSample>(),
    TopicInfo::of::<PlantSample>(),
    TopicInfo::of::<ValveCommand>(),
    TopicInfo::of::<SheaveSlew>(),
    TopicInfo::of::<Telemetry>(),
    TopicInfo::of::<Progress>(),
    TopicInfo::of::<LiveRow>(),
    TopicInfo::of::<WindowSummary>(),
    TopicInfo::of::<GroupEvent>(),
];

impl Topic for TruthSample {
    const NAME: &'static str = "truth";
    const PUBLISHER: ProcessName = MruFeeder;
    /// The load's motion (plant-process), the score (monitor). Only with a simulated plant.
    const SUBSCRIBED_BY: &'static [ProcessName] = &[PlantProcess, Monitor];
}
impl Topic for HeaveSample {
    const NAME: &'static str = "heave";
    const PUBLISHER: ProcessName = MruFeeder;
    /// plant-process takes the ship's motion from it when there is no truth.
    const SUBSCRIBED_BY: &'static [ProcessName] = &[RtController, PlantProcess, Monitor];
}
impl Topic for PlantSample {
    const NAME: &'static str = "plant";
    const PUBLISHER: ProcessName = PlantProcess;
    const SUBSCRIBED_BY: &'static [ProcessName] = &[RtController, Monitor];
    const TIMING: Timing = Timing::NextTick;
}
impl Topic for SheaveSlew {
    const NAME: &'static str = "sheave";
    /// rt-controller's control service, which serves `ahc ctl`.
    const PUBLISHER: ProcessName = RtController;
    const SUBSCRIBED_BY: &'static [ProcessName] = &[MruFeeder];
    const TIMING: Timing = Timing::Asynchronous;
}
impl Topic for ValveCommand {
    const NAME: &'static str = "command";
    const PUBLISHER: ProcessName = RtController;
    const SUBSCRIBED_BY: &'static [ProcessName] = &[PlantProcess, Monitor];
}
impl Topic for Telemetry {
    const NAME: &'static str = "telemetry";
    const PUBLISHER: ProcessName = RtController;
    const SUBSCRIBED_BY: &'static [ProcessName] = &[Monitor];
}
impl Topic for Progress {
    const NAME: &'static str = "progress";
    const PUBLISHER: ProcessName = Monitor;
    /// Lockstep back-pressure.
    const SUBSCRIBED_BY: &'static [ProcessName] = &[MruFeeder];
}
impl Topic for LiveRow {
    const NAME: &'static str = "live";
    const PUBLISHER: ProcessName = Monitor;
    /// None the group waits for: `ahc top` and the remote bridge come and go.
    const SUBSCRIBED_BY: &'static [ProcessName] = &[];
}
impl Topic for WindowSummary {
    const NAME: &'static str = "window";
    const PUBLISHER: ProcessName = Monitor;
    /// As [`LiveRow`].
    const SUBSCRIBED_BY: &'static [ProcessName] = &[];
}
impl Topic for GroupEvent {
    const NAME: &'static str = "event";
    const PUBLISHER: ProcessName = Monitor;
    /// As [`LiveRow`].
    const SUBSCRIBED_BY: &'static [ProcessName] = &[];
}

/// A service's connection check and its description, kept with the service it owns.
type Check = Box<dyn Fn() -> (bool, String)>;

/// One process's part of the group: the topics it opens, each in the role the topology gives it,
/// and the connection check over all of them. Built while the process starts (it allocates
/// then); nothing of it is on the 1 kHz path.
pub struct Member<'g> {
    group: &'g Group,
    me: ProcessName,
    opened: Vec<Check>,
}

impl<'g> Member<'g> {
    pub fn new(group: &'g Group, me: ProcessName) -> Self {
        Self {
            group,
            me,
            opened: Vec::new(),
        }
    }

    /// The publisher of topic `T`, if this process is its declared publisher.
    pub fn publisher<T: Topic>(&mut self) -> Result<Pub<T>, IpcError> {
        self.declared::<T>(T::PUBLISHER == self.me, "publisher")?;
        let svc = self.group.service::<T>()?;
        let port = self.group.publisher(&svc)?;
        self.keep(svc);
        Ok(port)
    }

    /// A subscriber to topic `T`, if this process is among its declared subscribers.
    pub fn subscriber<T: Topic>(&mut self) -> Result<Sub<T>, IpcError> {
        self.declared::<T>(T::SUBSCRIBED_BY.contains(&self.me), "subscriber")?;
        let svc = self.group.service::<T>()?;
        let port = self.group.subscriber(&svc)?;
        self.keep(svc);
        Ok(port)
    }

    /// Whether every topic opened has its whole group on it.
    pub fn connected(&self) -> bool {
        self.opened.iter().all(|c| c().0)
    }

    /// Each topic's counts, for the message of a group that did not connect.
    pub fn describe(&self) -> String {
        let each: Vec<String> = self.opened.iter().map(|c| c().1).collect();
        each.join("; ")
    }

    fn declared<T: Topic>(&self, ok: bool, role: &'static str) -> Result<(), IpcError> {
        match ok {
            true => Ok(()),
            false => Err(IpcError::Undeclared {
                process: self.me.as_str(),
                topic: T::NAME,
                role,
            }),
        }
    }

    /// Keeps `T`'s service (its ports need it alive) inside its connection check.
    fn keep<T: Topic>(&mut self, svc: Service<T>) {
        self.opened
            .push(Box::new(move || (connected(&svc), describe(&svc))));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sample_of_the_tick_is_read_after_its_phase_or_at_the_next_tick() {
        for t in TOPICS {
            let Some(published) = t.phase() else { continue };
            for s in t.subscribed_by {
                let Some(read) = s.decl().phase else { continue };
                match t.timing {
                    Timing::SameTick => assert!(read > published, "{} read by {s}", t.name),
                    Timing::NextTick => assert!(read <= published, "{} read by {s}", t.name),
                    Timing::Asynchronous => {}
                }
            }
        }
        let of = |timing| {
            let names = TOPICS.iter().filter(|t| t.timing == timing);
            names.map(|t| t.name).collect::<Vec<_>>()
        };
        assert_eq!(of(Timing::NextTick), ["plant"]);
        assert_eq!(of(Timing::Asynchronous), ["sheave"]);
    }

    #[test]
    fn every_process_is_on_the_topology_and_none_subscribes_to_its_own_topic() {
        for t in TOPICS {
            assert!(!t.subscribed_by.contains(&t.publisher), "{}", t.name);
        }
        for p in ProcessName::ALL {
            let on = TOPICS
                .iter()
                .any(|t| t.publisher == p || t.subscribed_by.contains(&p));
            assert!(on, "{p}");
        }
        let mut names: Vec<_> = TOPICS.iter().map(|t| t.name).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), TOPICS.len());
    }

    #[test]
    fn a_member_gets_the_roles_the_topology_gives_it_and_no_other() {
        let prefix = format!("ahc-topology-{}", std::process::id());
        let g = Group::join(&prefix, "monitor").unwrap();
        let mut m = Member::new(&g, ProcessName::Monitor);
        let _heave = m.subscriber::<HeaveSample>().unwrap();
        let _progress = m.publisher::<Progress>().unwrap();
        let e = m.publisher::<HeaveSample>().map(|_| ()).unwrap_err();
        assert!(
            matches!(
                e,
                IpcError::Undeclared {
                    topic: "heave",
                    role: "publisher",
                    ..
                }
            ),
            "{e}"
        );
        assert!(m.subscriber::<Progress>().is_err());
        // Its check covers what it opened: heave has no publisher yet.
        assert!(!m.connected());
        assert!(
            m.describe()
                .contains("heave: 0 publisher(s), 1/3 subscriber(s)"),
            "{}",
            m.describe()
        );
    }
}

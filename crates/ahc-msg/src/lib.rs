//! One `#[repr(C)]`, `Copy`, `ZeroCopySend` type per topic, each with an explicit `type_name` (with a
//! version), so a process built from different code fails to connect instead of misreading memory.
//!
//! Every sample carries `seq`, the control tick it belongs to, and `t_ns`, the CLOCK_MONOTONIC time at
//! which it was published. SI units, signs as in `ahc-plant` (heave up, payout down, winch speed
//! hauling in).
//!
//! Tick k (t_k = t_0 + k h): heave(k) and plant(k) are the inputs of command(k); plant-process applies
//! command(k) over [t_k, t_k+1] and publishes plant(k+1).

use iceoryx2::prelude::*;

/// Topic `heave`, from mru-feeder: the heave the controller gets at tick `seq` (the estimate of a
/// motion reference unit's telegrams, or the truth itself under ideal sensing).
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("ahc::HeaveSample.v6")]
#[repr(C)]
pub struct HeaveSample {
    pub seq: u64,
    pub t_ns: u64,
    /// Measured heave, m, its rate m/s and acceleration m/s².
    pub heave_m: f64,
    pub heave_rate_m_s: f64,
    pub heave_acc_m_s2: f64,
    /// How far `heave_m` lags the ship by design, s: the low-pass path's holdback + group delay −
    /// lead (see `ahc_mru::signal`); 0 for the Kalman estimate and for ideal sensing.
    pub delay_s: f64,
    /// Time since the newest accepted MRU telegram, s (0 under ideal sensing).
    pub telegram_age_s: f64,
    /// Telegrams the feeder has dropped so far, all kinds, and by kind ([`MRU_REJECT_KINDS`]).
    pub rejected: u64,
    pub rejected_by_kind: [u32; MRU_REJECT_KINDS],
    /// [`Quality`] as u32. `Invalid` must be treated as a missing sample.
    pub quality: u32,
    /// The publishing process (pid): samples from another process after a gap mean a restart.
    pub origin: u32,
}

/// Topic `truth`, from mru-feeder, for a *simulated* plant only: the ship's true heave at tick
/// `seq`, which moves the simulated load and against which the monitor scores. On a vessel the
/// plant-process is the winch's hardware and the sea is the truth: there is no such topic.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("ahc::TruthSample.v2")]
#[repr(C)]
pub struct TruthSample {
    pub seq: u64,
    pub t_ns: u64,
    /// True heave at the tick, m, m/s, m/s².
    pub heave_m: f64,
    pub heave_rate_m_s: f64,
    pub heave_acc_m_s2: f64,
    /// True heave acceleration at mid-tick, applied to the load over the tick, m/s².
    pub load_acc_mid_m_s2: f64,
    /// On a vessel (`heave_*` are then the sheave's): the ship's roll (port up) and pitch (bow
    /// down), rad, and the MRU's own heave, m; 0 for a heave signal. v2: these three added.
    pub roll_rad: f64,
    pub pitch_rad: f64,
    pub heave_mru_m: f64,
}

/// Topic `sheave`, from rt-controller's control service to mru-feeder: a move of the sheave (a
/// crane that slews or luffs) asked for with `ahc ctl set sheave.<x|y|z>_m`. Not on the tick: the
/// service stamps it with the time it starts at, far enough ahead of the controller's tick that
/// the feeder (at most `LOCKSTEP_WINDOW` ticks ahead in lockstep) has not produced that tick yet,
/// so the truth and the heave the controller gets both move from the same tick.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("ahc::SheaveSlew.v1")]
#[repr(C)]
pub struct SheaveSlew {
    /// The request's number, from 1.
    pub id: u64,
    /// When the slew starts, s from tick 0 (the feeder starts it later if it has passed that
    /// time already, or if a slew is still under way then).
    pub at_s: f64,
    /// Its duration, s (a quintic smootherstep: rate and acceleration start and end at 0).
    pub duration_s: f64,
    /// Where it takes the sheave, ship frame (x forward, y to port, z up from the still
    /// waterline), m.
    pub to_m: [f64; 3],
    pub t_ns: u64,
}

/// Signal quality of a heave sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum Quality {
    Good = 0,
    Degraded = 1,
    Invalid = 2,
}

/// Topic `plant`, from plant-process (or the winch's hardware I/O): the sensors at tick `seq`.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("ahc::PlantSample.v5")]
#[repr(C)]
pub struct PlantSample {
    pub seq: u64,
    pub t_ns: u64,
    pub piston_m: f64,
    pub winch_speed_rad_s: f64,
    pub payout_m: f64,
    /// The load's displacement below its start, m, down, for the record (a simulated plant's
    /// truth, `ahc_plant::PlantOutputs::load_below_m`; the payout where nothing measures the
    /// load). v5: added.
    pub load_below_m: f64,
    pub pressure_pa: f64,
    pub tension_n: f64,
    pub hydraulic_power_w: f64,
    /// Energy integrals since the start, J (motor mode drawn, pump mode recovered, dissipated).
    pub energy_motor_j: f64,
    pub energy_pump_j: f64,
    pub energy_diss_j: f64,
    /// The valve current the drive applied over the previous tick, A: the command's, its
    /// buffer's entry, or the halt loop's (what the valve got, for the record; issue 27).
    pub valve_applied_a: f64,
    /// Sensor-to-actuator latency of the command applied over the previous tick, ns: from the
    /// publication of the newest input of that command to its application here. 0 if none.
    pub s2a_ns: u64,
    /// While the brake is applied, why ([`BrakeCause`]); 0 while it is released. The
    /// controller takes `NoCommand` as its commands lost on the way (`PlantIn::drive_watchdog`).
    pub brake: u32,
    /// Ticks for which the command was missing or stale, cumulative.
    pub stale_commands: u32,
    /// Commands refused (non-finite, absurd or stale time stamp), cumulative.
    pub rejected_commands: u32,
    /// As [`HeaveSample::origin`].
    pub origin: u32,
}

/// Why the drive applies the brake ([`PlantSample::brake`]): the drive's rule, `ahc_task::drive`.
pub use ahc_types::BrakeCause;

/// Topic `command`, from rt-controller: the valve command for tick `seq`.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("ahc::ValveCommand.v4")]
#[repr(C)]
pub struct ValveCommand {
    pub seq: u64,
    pub t_ns: u64,
    /// Servo-valve current, A.
    pub valve_a: f64,
    /// The loops' set-points (telemetry): winch speed rad/s, piston m.
    pub winch_speed_ref_rad_s: f64,
    pub piston_ref_m: f64,
    /// Publication time of the newest input this command was computed from, ns.
    pub input_t_ns: u64,
    /// The brake asked for (the safe state) and how the drum is to be stopped first:
    /// `ahc_types::Stop::code` (0 none, 1 a lost input's safe stop 1, 2 a trip's halt).
    pub brake_request: u32,
    pub _pad: u32,
    /// The set-point buffer: the valve currents, A, the controller would publish at ticks
    /// `seq + 1 ..= seq + PLAN_TICKS` if its inputs stopped now (`ahc_task::plan`).
    pub plan_valve_a: [f64; ahc_types::PLAN_TICKS],
    /// The loops' set-points over the same ticks, rad/s and m (for the record of a tick the
    /// controller missed: [`ValveCommand::set_points_at`]).
    pub plan_winch_speed_ref_rad_s: [f64; ahc_types::PLAN_TICKS],
    pub plan_piston_ref_m: [f64; ahc_types::PLAN_TICKS],
}

/// Topic `telemetry`, from rt-controller, one per tick.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("ahc::ControllerTelemetry.v8")]
#[repr(C)]
pub struct Telemetry {
    pub seq: u64,
    pub t_ns: u64,
    /// Wake-up lateness past the tick's deadline, ns (0 in lockstep).
    pub wake_lateness_ns: u64,
    /// Time between this wake-up and the previous one, ns.
    pub period_ns: u64,
    /// Time from wake-up to the command's publication, ns.
    pub compute_ns: u64,
    /// Age of the heave and plant samples used (now - their t_ns), ns.
    pub heave_age_ns: u64,
    pub plant_age_ns: u64,
    /// Whole periods skipped because the loop woke too late (ros2_control style), cumulative.
    pub overruns: u64,
    /// Samples refused for a non-finite value, cumulative.
    pub rejected_nonfinite: u64,
    /// Samples refused for a value no real sensor gives ([`Plausible`]), cumulative.
    pub rejected_absurd: u64,
    /// Samples refused for a time stamp too old or in the future, cumulative (realtime).
    pub rejected_time: u64,
    /// Ticks on which an input was missing or stale, cumulative.
    pub stale_inputs: u64,
    /// Ticks the controller ran on an older sample than the tick's (ridden through), cumulative.
    pub bridged_ticks: u64,
    /// Loop set-points.
    pub winch_speed_ref_rad_s: f64,
    pub piston_ref_m: f64,
    /// Controller changes applied so far (switches and retunes), and the last one: its tick, the
    /// controller switched from (for a retune: the one retuned) and the valve-current bump it caused, A (the incoming controller's
    /// command minus what the outgoing one would have commanded on that tick).
    pub changes: u64,
    pub last_change_tick: u64,
    pub last_bump_a: f64,
    pub last_change_from: u32,
    /// [`ChangeKind`] of the last change, and who asked for it ([`Requester`]).
    pub last_change_kind: u32,
    pub last_requester: u32,
    /// Index of the active controller in the run's controller bank.
    pub active_controller: u32,
    /// 1 while the safe state is commanded.
    pub safe_state: u32,
    /// `ahc_rt::RtFlags` bits: which real-time settings took effect.
    pub rt_flags: u32,
    /// Safe-state episodes by cause (`ahc_task::SafeCause` as index), cumulative.
    pub safe_episodes: [u32; ahc_types::SafeCause::COUNT],
    /// Gaps in the controller's inputs by length (`ahc_task::STALL_BINS_TICKS`), cumulative.
    pub stall_lengths: [u32; 9],
    /// Ticks the outer reference was held at the compensation window's edge, and the alarms
    /// (each time it reached the edge), cumulative (`ahc_task::TaskCounters`).
    pub window_ticks: u64,
    pub window_alarms: u64,
    /// Ticks the winch's envelope cut the command (speed governor, tension floor), cumulative.
    pub winch_cuts: u64,
    /// The operator's payout at the tick, m (`ahc_task::operate`; 0 without operations): the
    /// load's earth-frame trajectory is this far below its start. v7: added.
    pub operator_payout_m: f64,
    /// The constant-tension law's set-point, N, while the load is landed (0 while it hangs;
    /// `ahc_task::landing`). v8: added.
    pub tension_set_n: f64,
    /// The operator's requests answered so far, and the last: its tick, its kind and values
    /// (`ahc_task::operate::OpCommand::code`), 1 if it was refused. v8: added.
    pub operations: u64,
    pub last_operation_tick: u64,
    pub last_operation_kind: u32,
    pub last_operation_refused: u32,
    pub last_operation_values: [f64; 2],
}

/// Topic `progress`, from monitor: the last tick it has recorded (lockstep back-pressure).
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("ahc::MonitorProgress.v1")]
#[repr(C)]
pub struct Progress {
    pub seq: u64,
    pub t_ns: u64,
}

/// Topic `live`, from monitor (not a real-time process): every [`LIVE_STRIDE`]-th recorded row,
/// for `ahc top` and the remote bridge. Readers attach to the monitor's topics only, so the
/// real-time processes never see them.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[type_name("ahc::MonitorLive.v1")]
#[repr(C)]
pub struct LiveRow {
    pub seq: u64,
    /// Tick time, s.
    pub t_s: f64,
    /// The ship's true heave (the measured one where the group has no truth), m, up.
    pub heave_m: f64,
    /// The heave the controller got, m.
    pub heave_measured_m: f64,
    /// Payout, m (down), and the load's position in the earth frame (heave − payout), m.
    pub payout_m: f64,
    pub load_m: f64,
    /// Servo-valve current, A; drum speed, rad/s; rope tension, N.
    pub valve_a: f64,
    pub winch_speed_rad_s: f64,
    pub tension_n: f64,
    pub active_controller: u32,
    /// 1 while the controller commands its safe state; the drive's brake (`BrakeCause`, 0: none).
    pub safe_state: u32,
    pub brake: u32,
    /// [`Quality`] of the heave sample, as u32.
    pub heave_quality: u32,
}

/// One row in this many goes on `live` (50 Hz).
pub const LIVE_STRIDE: u64 = 20;

/// Edges of the wake-up lateness histogram of [`WindowSummary`], µs: bin i counts the wake-ups
/// from edge i to edge i+1 (the last bin: from its edge up).
pub const LATENESS_BINS_US: [u64; 8] = [0, 10, 20, 50, 100, 200, 500, 1000];

/// Telegram reject kinds carried by number (`ahc_mru::Reject::ALL`, in that order).
pub const MRU_REJECT_KINDS: usize = 12;

/// Topic `window`, from monitor, once a second: the scores and the group's state, for `ahc top`
/// and the remote bridge.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[type_name("ahc::MonitorWindow.v5")]
#[repr(C)]
pub struct WindowSummary {
    /// The last tick of the second, and its end time, s.
    pub seq: u64,
    pub t_end_s: f64,
    /// ζ (fraction, 1 = perfect) and Δmax, m, over the last 10 s, over the run so far (from the
    /// evaluation start; NaN before it) and over the active controller's stretch.
    pub zeta_10s: f64,
    pub delta_max_10s_m: f64,
    pub zeta_run: f64,
    pub delta_max_run_m: f64,
    pub zeta_segment: f64,
    pub delta_max_segment_m: f64,
    /// When the active controller's stretch began, s.
    pub segment_from_s: f64,
    /// Controller wake-up lateness over the run, µs: p50, p99, p99.9, max (0 in lockstep).
    pub lateness_us: [f64; 4],
    /// Wake-ups by lateness ([`LATENESS_BINS_US`]), over the run.
    pub lateness_hist: [u64; 8],
    pub overruns: u64,
    /// Ticks bridged by the controller and by the drive.
    pub bridged_ticks: u64,
    pub drive_bridged_ticks: u64,
    /// Controller safe-state episodes by cause (`ahc_task::SafeCause`), brake episodes.
    pub safe_episodes: [u32; ahc_types::SafeCause::COUNT],
    pub brake_episodes: u32,
    pub active_controller: u32,
    pub safe_state: u32,
    pub brake: u32,
    pub heave_quality: u32,
    /// Time since the newest accepted telegram, s, and telegrams dropped by kind.
    pub telegram_age_s: f64,
    pub telegrams_rejected: [u64; MRU_REJECT_KINDS],
    /// Controller changes so far, and the last one (as [`Telemetry`]).
    pub changes: u64,
    pub last_change_tick: u64,
    pub last_bump_a: f64,
    pub last_change_from: u32,
    pub last_change_kind: u32,
    pub last_requester: u32,
    /// The core the controller's loop is pinned to (-1: none), for readers to keep off it.
    pub controller_core: i32,
    /// Rows recorded and given up so far.
    pub rows_recorded: u64,
    pub rows_missing: u64,
    /// When the monitor published it, CLOCK_REALTIME ns (wall clock, so that a reader on another
    /// host can tell how late it got it, to the two clocks' agreement).
    pub published_unix_ns: u64,
}

/// What happened, in a [`GroupEvent`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum EventKind {
    /// The active controller changed: `from` → `to` (bank indices); `value` = the valve bump, A.
    Switch = 1,
    /// A parameter of controller `from` (= `to`) was retuned; `value` = the valve bump, A.
    Retune = 2,
    /// The controller took its safe state (`from` = the cause, `ahc_task::SafeCause`), or left it.
    SafeStateEntered = 3,
    SafeStateLeft = 4,
    /// The drive set its brake (`from` = `BrakeCause`), or released it.
    BrakeSet = 5,
    BrakeReleased = 6,
    /// The outer reference reached the compensation window's edge: held there, not followed
    /// (`ahc_task`, issue 25).
    WindowAlarm = 7,
}

impl EventKind {
    pub const ALL: [EventKind; 7] = [
        Self::Switch,
        Self::Retune,
        Self::SafeStateEntered,
        Self::SafeStateLeft,
        Self::BrakeSet,
        Self::BrakeReleased,
        Self::WindowAlarm,
    ];

    pub fn from_u32(v: u32) -> Option<Self> {
        Self::ALL.into_iter().find(|k| *k as u32 == v)
    }

    /// The name readers show (and the remote bridge's JSON carries).
    pub fn name(self) -> &'static str {
        match self {
            Self::Switch => "switch",
            Self::Retune => "retune",
            Self::SafeStateEntered => "safe-state-entered",
            Self::SafeStateLeft => "safe-state-left",
            Self::BrakeSet => "brake-set",
            Self::BrakeReleased => "brake-released",
            Self::WindowAlarm => "window-alarm",
        }
    }
}

/// Topic `event`, from monitor: one per change of the group's state, as the monitor records it
/// (for `ahc top` and the remote bridge; the run's `summary.json` lists the controller changes).
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[type_name("ahc::MonitorEvent.v2")]
#[repr(C)]
pub struct GroupEvent {
    /// The tick it happened at, and its time, s.
    pub seq: u64,
    pub t_s: f64,
    /// [`EventKind`], as u32.
    pub kind: u32,
    pub from: u32,
    pub to: u32,
    /// Who asked, for a switch or retune (`Requester`).
    pub requester: u32,
    pub value: f64,
    /// As [`WindowSummary::published_unix_ns`].
    pub published_unix_ns: u64,
}

/// Why an input sample was refused (it is then treated as missing).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refusal {
    NonFinite,
    /// Finite, but beyond what the sensor or actuator can report ([`Plausible`]).
    Absurd,
    /// Published too long ago for its tick, or in the future.
    StaleTime,
}

/// Bounds beyond which a finite value is a fault, not a measurement (each several times what the
/// system can do, so that no real reading is refused).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plausible {
    /// m, m/s, m/s²: heave of any vessel.
    pub heave_m: f64,
    pub heave_rate_m_s: f64,
    pub heave_acc_m_s2: f64,
    /// m: twice the piston's stroke.
    pub piston_m: f64,
    /// rad/s: twice the winch's maximum speed.
    pub winch_speed_rad_s: f64,
    /// m: payout either way.
    pub payout_m: f64,
    /// A: ten times the valve's rated current.
    pub valve_a: f64,
}

impl Plausible {
    /// For a plant with stroke `x_gmax_m`, top winch speed `omega_max_rad_s` and rated valve
    /// current `i_max_a`.
    pub fn for_plant(x_gmax_m: f64, omega_max_rad_s: f64, i_max_a: f64) -> Self {
        Self {
            heave_m: 50.0,
            heave_rate_m_s: 20.0,
            heave_acc_m_s2: 100.0,
            piston_m: 2.0 * x_gmax_m,
            winch_speed_rad_s: 2.0 * omega_max_rad_s,
            payout_m: 1000.0,
            valve_a: 10.0 * i_max_a,
        }
    }

    /// With `rope_m` of rope on the drum: a payout up to twice that is a reading (a winch
    /// lowering to 1 200 m pays out more than the 1 000 m bound of [`Plausible::for_plant`]).
    pub fn with_rope(self, rope_m: f64) -> Self {
        Self {
            payout_m: self.payout_m.max(2.0 * rope_m),
            ..self
        }
    }
}

/// A realtime sample's time stamp against the reader's clock: at most `max_age_ns` old, and not
/// more than a tick in the future (CLOCK_MONOTONIC is shared by the processes of one machine).
#[inline]
pub fn check_time(t_ns: u64, now_ns: u64, max_age_ns: u64) -> Result<(), Refusal> {
    if t_ns > now_ns + 1_000_000 || now_ns.saturating_sub(t_ns) > max_age_ns {
        Err(Refusal::StaleTime)
    } else {
        Ok(())
    }
}

impl HeaveSample {
    /// Non-finite or absurd values refused (quality is the controller's business).
    #[inline]
    pub fn check(&self, p: &Plausible) -> Result<(), Refusal> {
        if !self.is_finite() {
            Err(Refusal::NonFinite)
        } else if self.heave_m.abs() > p.heave_m
            || self.heave_rate_m_s.abs() > p.heave_rate_m_s
            || self.heave_acc_m_s2.abs() > p.heave_acc_m_s2
        {
            Err(Refusal::Absurd)
        } else {
            Ok(())
        }
    }

    /// Finite and not flagged invalid by the feeder: fit to control from.
    pub fn is_usable(&self) -> bool {
        self.is_finite() && self.quality != Quality::Invalid as u32
    }

    pub fn is_finite(&self) -> bool {
        [self.heave_m, self.heave_rate_m_s, self.heave_acc_m_s2]
            .iter()
            .all(|v| v.is_finite())
    }
}

impl TruthSample {
    pub fn is_finite(&self) -> bool {
        [
            self.heave_m,
            self.heave_rate_m_s,
            self.heave_acc_m_s2,
            self.load_acc_mid_m_s2,
        ]
        .iter()
        .all(|v| v.is_finite())
    }
}

impl PlantSample {
    #[inline]
    pub fn check(&self, p: &Plausible) -> Result<(), Refusal> {
        if !self.is_finite() {
            Err(Refusal::NonFinite)
        } else if self.piston_m.abs() > p.piston_m
            || self.winch_speed_rad_s.abs() > p.winch_speed_rad_s
            || self.payout_m.abs() > p.payout_m
            || self.pressure_pa < -1e6
            || self.tension_n < -1e3
        {
            Err(Refusal::Absurd)
        } else {
            Ok(())
        }
    }

    pub fn is_finite(&self) -> bool {
        [
            self.piston_m,
            self.winch_speed_rad_s,
            self.payout_m,
            self.pressure_pa,
            self.tension_n,
        ]
        .iter()
        .all(|v| v.is_finite())
    }
}

impl ValveCommand {
    /// The set-points (winch speed rad/s, piston m) this command says for tick `k` (≥ `seq`):
    /// its own, then its buffer's ([`ahc_types::plan_entry`]).
    pub fn set_points_at(&self, k: u64) -> (f64, f64) {
        match ahc_types::plan_entry(self.seq, k) {
            None => (self.winch_speed_ref_rad_s, self.piston_ref_m),
            Some(j) => (
                self.plan_winch_speed_ref_rad_s[j],
                self.plan_piston_ref_m[j],
            ),
        }
    }

    /// The current and the whole buffer are finite.
    pub fn is_finite(&self) -> bool {
        self.valve_a.is_finite() && self.plan_valve_a.iter().all(|v| v.is_finite())
    }

    #[inline]
    pub fn check(&self, p: &Plausible) -> Result<(), Refusal> {
        if !self.is_finite() {
            Err(Refusal::NonFinite)
        } else if self.valve_a.abs() > p.valve_a
            || self.plan_valve_a.iter().any(|v| v.abs() > p.valve_a)
        {
            Err(Refusal::Absurd)
        } else {
            Ok(())
        }
    }
}

/// What a controller change was, and who asked for it (the controller task's own types).
pub use ahc_types::{ChangeKind, Requester};

/// Bytes of text in a control request or response.
pub const CTL_TEXT: usize = 128;
pub const CTL_REPLY_TEXT: usize = 1024;

/// Service `control` (request-response), `ahc ctl` → rt-controller.
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("ahc::ControlRequest.v2")]
#[repr(C)]
pub struct CtlRequest {
    /// [`CtlOp`].
    pub op: u32,
    pub arg_len: u32,
    /// `switch`: controller name; `set`: `NAME.loop.param`.
    pub arg: [u8; CTL_TEXT],
    /// `set`: the new value.
    pub value: f64,
    /// Set by the sender for each request; every reply carries it back ([`CtlResponse::request_id`]).
    pub id: u64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum CtlOp {
    List = 1,
    Status = 2,
    Switch = 3,
    Set = 4,
    /// The operator's requests (issue 30): `value` the speed, m/s (lower, hoist) or the
    /// wire-out, m (goto, whose speed, if given, is `arg` as decimal text).
    Lower = 5,
    Hoist = 6,
    Stop = 7,
    Goto = 8,
    /// The compensation engaged, disengaged (the drum held on the operator's trajectory).
    Engage = 9,
    Disengage = 10,
}

impl CtlOp {
    /// Every op with its name (`ahc ctl`'s word, the network's).
    pub const NAMED: [(&'static str, CtlOp); 10] = [
        ("list", CtlOp::List),
        ("status", CtlOp::Status),
        ("switch", CtlOp::Switch),
        ("set", CtlOp::Set),
        ("lower", CtlOp::Lower),
        ("hoist", CtlOp::Hoist),
        ("stop", CtlOp::Stop),
        ("goto", CtlOp::Goto),
        ("engage", CtlOp::Engage),
        ("disengage", CtlOp::Disengage),
    ];

    pub fn name(self) -> &'static str {
        Self::NAMED
            .iter()
            .find(|(_, o)| *o == self)
            .map_or("?", |(n, _)| n)
    }

    pub fn from_name(name: &str) -> Option<Self> {
        Self::NAMED
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, o)| *o)
    }

    pub fn from_u32(op: u32) -> Option<Self> {
        Self::NAMED
            .iter()
            .map(|(_, o)| *o)
            .find(|o| *o as u32 == op)
    }

    /// Whether it changes the group (over the network: `[remote] control = true` only).
    pub fn changes(self) -> bool {
        !matches!(self, CtlOp::List | CtlOp::Status)
    }
}

/// A reply to a [`CtlRequest`]; `list` streams one per controller, `last` = 1 on the final one.
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("ahc::ControlResponse.v2")]
#[repr(C)]
pub struct CtlResponse {
    /// 1 accepted, 0 refused.
    pub accepted: u32,
    pub last: u32,
    /// The tick at which the change took effect (accepted switch or set), else the current tick.
    pub tick: u64,
    /// The [`CtlRequest::id`] this answers. A reply to a request whose sender gave up waiting
    /// (a retune's check on a busy host) was seen delivered to the next client on the service,
    /// which printed it as the answer to its own request: the sender drops replies not to it.
    pub request_id: u64,
    pub text_len: u32,
    pub _pad: u32,
    pub text: [u8; CTL_REPLY_TEXT],
}

impl CtlRequest {
    pub fn new(op: CtlOp, arg: &str, value: f64) -> Self {
        let mut a = [0u8; CTL_TEXT];
        // Cut on a character boundary (`ahc ctl` refuses a longer argument before it gets here).
        let mut n = arg.len().min(CTL_TEXT);
        while !arg.is_char_boundary(n) {
            n -= 1;
        }
        a[..n].copy_from_slice(&arg.as_bytes()[..n]);
        Self {
            op: op as u32,
            arg_len: n as u32,
            arg: a,
            value,
            id: 0,
        }
    }

    pub fn arg(&self) -> &str {
        core::str::from_utf8(&self.arg[..(self.arg_len as usize).min(CTL_TEXT)]).unwrap_or("")
    }
}

impl CtlResponse {
    /// The reply to request `request_id`.
    pub fn new(request_id: u64, accepted: bool, last: bool, tick: u64, text: &str) -> Self {
        let mut t = [0u8; CTL_REPLY_TEXT];
        // Cut on a character boundary.
        let mut n = text.len().min(CTL_REPLY_TEXT);
        while !text.is_char_boundary(n) {
            n -= 1;
        }
        t[..n].copy_from_slice(&text.as_bytes()[..n]);
        Self {
            accepted: u32::from(accepted),
            last: u32::from(last),
            tick,
            request_id,
            text_len: n as u32,
            _pad: 0,
            text: t,
        }
    }

    pub fn text(&self) -> &str {
        core::str::from_utf8(&self.text[..(self.text_len as usize).min(CTL_REPLY_TEXT)])
            .unwrap_or("")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const P: Plausible = Plausible {
        heave_m: 50.0,
        heave_rate_m_s: 20.0,
        heave_acc_m_s2: 100.0,
        piston_m: 0.02,
        winch_speed_rad_s: 140.0,
        payout_m: 1000.0,
        valve_a: 0.1,
    };

    #[test]
    fn every_bad_value_on_every_topic_is_refused_by_kind() {
        let h = HeaveSample::default();
        assert_eq!(h.check(&P), Ok(()));
        for v in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            for f in 0..3 {
                let mut b = h;
                *[&mut b.heave_m, &mut b.heave_rate_m_s, &mut b.heave_acc_m_s2][f] = v;
                assert_eq!(b.check(&P), Err(Refusal::NonFinite));
            }
            let p = PlantSample {
                pressure_pa: v,
                ..Default::default()
            };
            assert_eq!(p.check(&P), Err(Refusal::NonFinite));
            let c = ValveCommand {
                valve_a: v,
                ..Default::default()
            };
            assert_eq!(c.check(&P), Err(Refusal::NonFinite));
        }
        let absurd_heave = HeaveSample { heave_m: 1e6, ..h };
        assert_eq!(absurd_heave.check(&P), Err(Refusal::Absurd));
        let absurd_plant = PlantSample {
            winch_speed_rad_s: -1e4,
            ..Default::default()
        };
        assert_eq!(absurd_plant.check(&P), Err(Refusal::Absurd));
        let absurd_cmd = ValveCommand {
            valve_a: 5.0,
            ..Default::default()
        };
        assert_eq!(absurd_cmd.check(&P), Err(Refusal::Absurd));
        assert_eq!(check_time(1_000, 2_000, 3_000_000), Ok(()));
        assert_eq!(
            check_time(0, 10_000_000, 3_000_000),
            Err(Refusal::StaleTime)
        );
        assert_eq!(
            check_time(20_000_000, 10_000_000, 3_000_000),
            Err(Refusal::StaleTime)
        );
        let p = Plausible::for_plant(0.01, 69.5, 0.01);
        assert!((p.piston_m - 0.02).abs() < 1e-15 && (p.valve_a - 0.1).abs() < 1e-15);
    }

    #[test]
    fn an_absurd_buffer_entry_makes_the_command_absurd() {
        let mut plan = [0.0; ahc_types::PLAN_TICKS];
        for (j, v) in plan.iter_mut().enumerate() {
            *v = 1e-4 * (j + 1) as f64;
        }
        let c = ValveCommand {
            seq: 100,
            valve_a: 5e-5,
            plan_valve_a: plan,
            ..Default::default()
        };
        assert_eq!(c.check(&P), Ok(()));
        // A buffer entry beyond what a valve can take makes the whole command absurd.
        let mut bad = c;
        bad.plan_valve_a[7] = 1.0;
        assert_eq!(bad.check(&P), Err(Refusal::Absurd));
        bad.plan_valve_a[7] = f64::NAN;
        assert_eq!(bad.check(&P), Err(Refusal::NonFinite));
    }
}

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

/// Topic `heave`, from mru-feeder: the ship's heave at tick `seq`.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("ahc::HeaveSample.v1")]
#[repr(C)]
pub struct HeaveSample {
    pub seq: u64,
    pub t_ns: u64,
    /// Measured heave, m, its rate m/s and acceleration m/s².
    pub heave_m: f64,
    pub heave_rate_m_s: f64,
    pub heave_acc_m_s2: f64,
    /// Heave acceleration at mid-tick that reaches the load (simulated plant only), m/s².
    pub load_acc_mid_m_s2: f64,
    /// [`Quality`] as u32.
    pub quality: u32,
    pub _pad: u32,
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
#[type_name("ahc::PlantSample.v1")]
#[repr(C)]
pub struct PlantSample {
    pub seq: u64,
    pub t_ns: u64,
    pub piston_m: f64,
    pub winch_speed_rad_s: f64,
    pub payout_m: f64,
    pub pressure_pa: f64,
    pub tension_n: f64,
    pub hydraulic_power_w: f64,
    /// Energy integrals since the start, J (motor mode drawn, pump mode recovered, dissipated).
    pub energy_motor_j: f64,
    pub energy_pump_j: f64,
    pub energy_diss_j: f64,
    /// Sensor-to-actuator latency of the command applied over the previous tick, ns: from the
    /// publication of the newest input of that command to its application here. 0 if none.
    pub s2a_ns: u64,
    /// 1 while the brake is applied.
    pub brake: u32,
    /// Ticks for which the command was missing or stale, cumulative.
    pub stale_commands: u32,
}

/// Topic `command`, from rt-controller: the valve command for tick `seq`.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("ahc::ValveCommand.v1")]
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
    /// 1: apply the brake (safe state).
    pub brake_request: u32,
    pub _pad: u32,
}

/// Topic `telemetry`, from rt-controller, one per tick.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("ahc::ControllerTelemetry.v1")]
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
    /// Ticks on which an input was missing or stale, cumulative.
    pub stale_inputs: u64,
    /// Loop set-points.
    pub winch_speed_ref_rad_s: f64,
    pub piston_ref_m: f64,
    /// Index of the active controller in the controller's configuration.
    pub active_controller: u32,
    /// 1 once the safe state is commanded (latched).
    pub safe_state: u32,
    /// [`RtFlags`] bits: which real-time settings took effect.
    pub rt_flags: u32,
    pub _pad: u32,
}

/// Which real-time settings took effect in a process (bits of [`Telemetry::rt_flags`]).
pub struct RtFlags;

impl RtFlags {
    pub const AFFINITY: u32 = 1;
    pub const FIFO: u32 = 2;
    pub const MLOCKALL: u32 = 4;
    pub const DMA_LATENCY: u32 = 8;
    pub const TIMER_SLACK: u32 = 16;
}

/// Topic `progress`, from monitor: the last tick it has recorded (lockstep back-pressure).
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("ahc::MonitorProgress.v1")]
#[repr(C)]
pub struct Progress {
    pub seq: u64,
    pub t_ns: u64,
}

impl HeaveSample {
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
    pub fn is_finite(&self) -> bool {
        self.valve_a.is_finite()
    }
}

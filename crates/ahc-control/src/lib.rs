//! Controllers of the heave-compensation winch: three nested loops (load position → winch speed →
//! piston position → valve current), each either Han's ADRC (eqs. 12-20 of Li et al. 2024) or a PID.
//!
//! Configuration and state are kept apart: a validated [`Controller`] is immutable and
//! [`Controller::process`] advances a separate [`ControllerState`]. Nothing here allocates, locks or
//! does I/O, so the same code runs in the offline simulator and in the 1 kHz real-time process.
//!
//! # What a controller reads and writes
//! Reads [`ControlInputs`] (measured heave, load payout, winch speed, piston position); writes
//! [`ControlOutputs`] (valve current, plus the two inner set-points for telemetry). Signs as in
//! `ahc-plant`: heave up, payout down (paying out), winch speed and piston positive hauling in.
//!
//! # The cascade
//! * outer: reference = measured heave `x_h`, measurement = payout `y` (the winch must pay out what the
//!   ship rises, so the load's earth-fixed position `x_h - y` stays put); output = winch speed in the
//!   paying-out direction, limited to ±n_max. The winch speed set-point is its negative.
//! * middle: reference = winch speed set-point, measurement = winch speed; output = piston set-point,
//!   limited to ±x_gmax.
//! * inner: reference = piston set-point, measurement = piston position; output = valve current,
//!   limited to ±I_max.

mod adrc;
mod cascade;
pub mod han;
mod params;
mod pid;
mod reference;
mod tension;

pub use adrc::{Adrc, AdrcConfig, AdrcState, Compensation, Prime, bandwidth_gains};
pub use cascade::{Cascade, ControlInputs, ControlOutputs, InputRates, OperatingPoint};
pub use params::{
    ADRC, PID, Param, ParamError, RetuneError, Sign, check_params, markdown_table, retune_keys,
};
pub use pid::{Pid, PidConfig, PidState};
pub use reference::{Reference, Shaping};
pub use tension::{TensionConfig, TensionState};

/// One loop of a cascade: a SISO controller with a saturated output.
pub trait Loop {
    type State: Copy + Default + core::fmt::Debug;
    /// One control period: reference `r` (with its rate and acceleration where the loop's
    /// [`Shaping`] uses them), measurement `y`; returns the applied (saturated) output.
    fn process(&self, st: &mut Self::State, r: Reference, y: f64) -> f64;
    /// Sets the state so that the loop continues from `p.u` at the current operating point
    /// (bumpless start, and the exact equilibrium at the start of a run).
    fn prime(&self, st: &mut Self::State, p: &Prime);
    /// The output last applied.
    fn output(&self, st: &Self::State) -> f64;
}

/// A whole controller, as the controller task drives it: one tick from the measurements to the
/// valve current, the outputs it applied last, a start from an operating point (bumpless: a
/// switch or a resume primes the incoming law), and the limits of its three outputs (checked
/// against the winch's envelope before it may run).
///
/// [`Controller`] (the shipped ADRC and PID) is one. `rt-controller/examples/custom_controller.rs`
/// writes a new one and runs it in the simulator (`ahc_sim::simulate`) and in the group. Rules of
/// the 1 kHz path: `process` must not allocate, lock or do I/O, and the state is `Copy` so that
/// the bump of a switch can be measured on a copy.
pub trait Law: Clone + Send + 'static {
    type State: Copy + Default + Send + core::fmt::Debug;
    /// One control period (1 ms): inputs in SI units, signs as in the crate docs.
    fn process(&self, st: &mut Self::State, inp: &ControlInputs) -> ControlOutputs;
    /// The outputs last applied (what the law is commanding now).
    fn last_output(&self, st: &Self::State) -> ControlOutputs;
    /// Sets the state so that the law continues from `op.outputs` at `op`.
    fn prime(&self, st: &mut Self::State, op: &OperatingPoint);
    /// Limits of the outer (winch speed, rad/s), middle (piston, m) and inner (valve current, A)
    /// outputs.
    fn output_limits(&self) -> [f64; 3];
    /// The outer loop's prediction horizon, s (0: none; the recorder scores the prediction).
    fn predict_s(&self) -> f64 {
        0.0
    }
    /// The spectral radii of the loops' discrete observers, if the law has any (named when a run
    /// diverges).
    fn eso_report(&self) -> Option<[f64; 3]> {
        None
    }
    /// What kind of law it is, for `ahc ctl list`.
    fn kind(&self) -> &'static str {
        "custom"
    }
    /// Its parameters in a line or a few, for `ahc ctl list`.
    fn describe(&self) -> String {
        String::new()
    }
    /// A copy with the parameter `path` (`outer.kp`) set to `value`, validated (`ahc ctl set`;
    /// off the real-time thread). Without an override, a law takes no retune while it runs.
    fn retuned(&self, path: &str, value: f64) -> Result<Self, String> {
        let _ = value;
        Err(format!(
            "'{path}': this {} controller takes no retune while it runs",
            self.kind()
        ))
    }
}

impl Law for Controller {
    type State = ControllerState;
    #[inline]
    fn process(&self, st: &mut ControllerState, inp: &ControlInputs) -> ControlOutputs {
        Controller::process(self, st, inp)
    }
    fn last_output(&self, st: &ControllerState) -> ControlOutputs {
        Controller::last_output(self, st)
    }
    fn prime(&self, st: &mut ControllerState, op: &OperatingPoint) {
        Controller::prime(self, st, op)
    }
    fn output_limits(&self) -> [f64; 3] {
        Controller::output_limits(self)
    }
    fn predict_s(&self) -> f64 {
        Controller::predict_s(self)
    }
    fn eso_report(&self) -> Option<[f64; 3]> {
        Controller::eso_report(self)
    }
    fn kind(&self) -> &'static str {
        Controller::kind(self)
    }
    fn describe(&self) -> String {
        Controller::describe(self)
    }
    fn retuned(&self, path: &str, value: f64) -> Result<Self, String> {
        self.with_param(path, value).map_err(|e| e.to_string())
    }
}

/// Names of the three loops, outermost first.
pub const LOOP_NAMES: [&str; 3] = ["outer", "middle", "inner"];

/// Why a controller was refused. [`ControlError::key`] is the key in the controller file
/// (`outer.td_r`), kept as data.
#[derive(Debug, Clone, PartialEq)]
pub enum ControlError {
    Param {
        loop_name: &'static str,
        source: ParamError,
    },
    EsoUnstable {
        loop_name: &'static str,
        spectral_radius: f64,
        h: f64,
    },
    PeriodMismatch {
        loop_name: &'static str,
        h: f64,
        h_outer: f64,
    },
}

impl ControlError {
    /// The key refused: `loop.field`, or the loop for an unstable ESO.
    pub fn key(&self) -> String {
        match self {
            ControlError::Param { loop_name, source } => format!("{loop_name}.{}", source.field()),
            ControlError::EsoUnstable { loop_name, .. } => (*loop_name).to_string(),
            ControlError::PeriodMismatch { loop_name, .. } => format!("{loop_name}.h"),
        }
    }

    /// Why, without the key.
    pub fn reason(&self) -> String {
        match self {
            ControlError::Param { source, .. } => source.reason(),
            ControlError::EsoUnstable {
                spectral_radius, h, ..
            } => format!(
                "the discrete ESO is unstable: spectral radius {spectral_radius:.3} >= 1 of its linearised error dynamics at h = {h} s (reduce beta01..03 or h)"
            ),
            ControlError::PeriodMismatch { h, h_outer, .. } => {
                format!("the loops run at one period; got {h} s, the outer loop has {h_outer} s")
            }
        }
    }
}

impl std::fmt::Display for ControlError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.key(), self.reason())
    }
}

impl std::error::Error for ControlError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            ControlError::Param { source, .. } => Some(source),
            _ => None,
        }
    }
}

/// Whether a controller whose discrete ESO is unstable is refused or only reported.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StabilityPolicy {
    Refuse,
    /// Build it anyway (to demonstrate the divergence); [`Controller::eso_report`] tells the radii.
    Allow,
}

/// The one controller interface: a validated three-loop ADRC or PID.
///
/// An enum rather than a trait object: dispatch is a match, and building or swapping one never
/// allocates. The variants differ in size (≈ 360 vs 144 bytes); boxing would cost an allocation.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum Controller {
    Adrc(Cascade<Adrc>),
    Pid(Cascade<Pid>),
}

/// State of any [`Controller`]. Holds the state of both kinds, so a state can never be of the wrong
/// kind for its controller (and a swap of kinds needs no allocation).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ControllerState {
    pub adrc: Cascade<AdrcState>,
    pub pid: Cascade<PidState>,
}

impl Controller {
    /// Validates a three-loop ADRC: every field's domain, one period for all loops, and the discrete
    /// stability of each ESO ([`AdrcConfig::eso_spectral_radius`]).
    pub fn adrc(cfg: &Cascade<AdrcConfig>, policy: StabilityPolicy) -> Result<Self, ControlError> {
        let loops = cfg
            .try_map(|c| Adrc::new(*c))
            .map_err(|(loop_name, source)| ControlError::Param { loop_name, source })?;
        check_periods(cfg.as_array().map(|c| c.h))?;
        check_outer_only(cfg.as_array().map(|c| c.shaping), "ff")?;
        if policy == StabilityPolicy::Refuse {
            for (loop_name, c) in LOOP_NAMES.iter().zip(cfg.as_array()) {
                let spectral_radius = c.eso_spectral_radius();
                if spectral_radius >= 1.0 {
                    return Err(ControlError::EsoUnstable {
                        loop_name,
                        spectral_radius,
                        h: c.h,
                    });
                }
            }
        }
        Ok(Self::Adrc(loops))
    }

    /// Validates a three-loop PID.
    pub fn pid(cfg: &Cascade<PidConfig>) -> Result<Self, ControlError> {
        let loops = cfg
            .try_map(|c| Pid::new(*c))
            .map_err(|(loop_name, source)| ControlError::Param { loop_name, source })?;
        check_periods(cfg.as_array().map(|c| c.h))?;
        check_outer_only(cfg.as_array().map(|c| c.shaping), "kff")?;
        Ok(Self::Pid(loops))
    }

    /// ESO spectral radius per loop (outer, middle, inner), for ADRC; `None` for PID.
    pub fn eso_report(&self) -> Option<[f64; 3]> {
        match self {
            Self::Adrc(c) => Some(c.as_array().map(|l| l.config().eso_spectral_radius())),
            Self::Pid(_) => None,
        }
    }

    /// Control period, s.
    pub fn period_s(&self) -> f64 {
        match self {
            Self::Adrc(c) => c.outer.config().h,
            Self::Pid(c) => c.outer.config().h,
        }
    }

    /// The outer loop's prediction horizon, s (0: none).
    pub fn predict_s(&self) -> f64 {
        match self {
            Self::Adrc(c) => c.outer.config().shaping.predict_s,
            Self::Pid(c) => c.outer.config().shaping.predict_s,
        }
    }

    pub fn kind(&self) -> &'static str {
        match self {
            Self::Adrc(_) => "adrc",
            Self::Pid(_) => "pid",
        }
    }

    /// One control tick. Deadline: well inside the 1 ms period (measured cost: see `ahc bench`).
    #[inline]
    pub fn process(&self, st: &mut ControllerState, inp: &ControlInputs) -> ControlOutputs {
        match self {
            Self::Adrc(c) => c.process(&mut st.adrc, inp),
            Self::Pid(c) => c.process(&mut st.pid, inp),
        }
    }

    /// The outputs last applied by each loop (what the controller is commanding now).
    pub fn last_output(&self, st: &ControllerState) -> ControlOutputs {
        fn out<L: Loop>(c: &Cascade<L>, s: &Cascade<L::State>) -> ControlOutputs {
            ControlOutputs {
                valve_a: c.inner.output(&s.inner),
                winch_speed_ref_rad_s: -c.outer.output(&s.outer),
                piston_ref_m: c.middle.output(&s.middle),
            }
        }
        match self {
            Self::Adrc(c) => out(c, &st.adrc),
            Self::Pid(c) => out(c, &st.pid),
        }
    }

    /// Starts the controller from an operating point (see [`Loop::prime`]).
    pub fn prime(&self, st: &mut ControllerState, op: &OperatingPoint) {
        match self {
            Self::Adrc(c) => c.prime(&mut st.adrc, op),
            Self::Pid(c) => c.prime(&mut st.pid, op),
        }
    }
}

/// Only the outer loop has a reference with derivatives (the heave): the inner two shape nothing.
fn check_outer_only(s: [Shaping; 3], ff_name: &'static str) -> Result<(), ControlError> {
    for (loop_name, si) in LOOP_NAMES.iter().zip(s).skip(1) {
        for (field, value) in [("predict_s", si.predict_s), (ff_name, si.ff)] {
            if value != 0.0 {
                return Err(ControlError::Param {
                    loop_name,
                    source: ParamError::OutOfRange {
                        field,
                        value,
                        range: "0 (only the outer loop predicts or feeds forward)",
                    },
                });
            }
        }
    }
    Ok(())
}

fn check_periods(h: [f64; 3]) -> Result<(), ControlError> {
    for (loop_name, hi) in LOOP_NAMES.iter().zip(h).skip(1) {
        if hi != h[0] {
            return Err(ControlError::PeriodMismatch {
                loop_name,
                h: hi,
                h_outer: h[0],
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests;

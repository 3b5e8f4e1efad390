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
pub mod han;
mod pid;
mod reference;

pub use adrc::{Adrc, AdrcConfig, AdrcState, Compensation, Prime, bandwidth_gains};
pub use pid::{Pid, PidConfig, PidState};
pub use reference::{Reference, Shaping};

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

/// A parameter outside its domain, named by its field.
#[derive(Debug, Clone, PartialEq)]
pub enum ParamError {
    NonFinite(&'static str),
    NotPositive(&'static str, f64),
    Negative(&'static str, f64),
    OutOfRange {
        field: &'static str,
        value: f64,
        range: &'static str,
    },
}

impl ParamError {
    /// The parameter refused (its key in a controller file's loop table).
    pub fn field(&self) -> &'static str {
        match self {
            ParamError::NonFinite(f)
            | ParamError::NotPositive(f, _)
            | ParamError::Negative(f, _) => f,
            ParamError::OutOfRange { field, .. } => field,
        }
    }

    /// Why, without the field's name.
    pub fn reason(&self) -> String {
        match self {
            ParamError::NonFinite(_) => "must be a finite number".into(),
            ParamError::NotPositive(_, v) => format!("must be > 0 (got {v})"),
            ParamError::Negative(_, v) => format!("must be >= 0 (got {v})"),
            ParamError::OutOfRange { value, range, .. } => {
                format!("must be in {range} (got {value})")
            }
        }
    }
}

impl std::fmt::Display for ParamError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.field(), self.reason())
    }
}

impl std::error::Error for ParamError {}

pub(crate) fn check_finite(name: &'static str, v: f64) -> Result<(), ParamError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(ParamError::NonFinite(name))
    }
}

pub(crate) fn check_positive(name: &'static str, v: f64) -> Result<(), ParamError> {
    if v > 0.0 {
        Ok(())
    } else {
        Err(ParamError::NotPositive(name, v))
    }
}

pub(crate) fn check_non_negative(name: &'static str, v: f64) -> Result<(), ParamError> {
    if v >= 0.0 {
        Ok(())
    } else {
        Err(ParamError::Negative(name, v))
    }
}

/// The domain of a tuning parameter: the orders of magnitude a physical tuning of any of the three
/// loops can have (the shipped controllers, the paper's Table 3 included, lie well inside). Outside
/// it a value is a typing error or an attack (`h1 = 1e308`, `kp = 1e-320`), refused at load and at
/// retune. Sign and finiteness are checked first; these are the magnitudes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Domain {
    pub name: &'static str,
    pub min: f64,
    pub max: f64,
    /// For the error message and the domains' table of docs/safety.md.
    pub range: &'static str,
}

/// ADRC (per loop; `alpha1`/`alpha2` are also ≤ 1, `limit` is bounded by the plant's envelope).
pub const ADRC_DOMAINS: [Domain; 12] = [
    Domain {
        name: "h",
        min: 1e-5,
        max: 1.0,
        range: "[1e-5, 1] s",
    },
    Domain {
        name: "td_r",
        min: 1e-3,
        max: 1e10,
        range: "[1e-3, 1e10]",
    },
    Domain {
        name: "td_h0",
        min: 1e-5,
        max: 10.0,
        range: "[1e-5, 10] s",
    },
    Domain {
        name: "beta01",
        min: 1e-6,
        max: 1e13,
        range: "[1e-6, 1e13]",
    },
    Domain {
        name: "beta02",
        min: 1e-6,
        max: 1e13,
        range: "[1e-6, 1e13]",
    },
    Domain {
        name: "beta03",
        min: 1e-6,
        max: 1e13,
        range: "[1e-6, 1e13]",
    },
    Domain {
        name: "delta",
        min: 1e-9,
        max: 1e3,
        range: "[1e-9, 1e3]",
    },
    Domain {
        name: "b0",
        min: 1e-9,
        max: 1e12,
        range: "[1e-9, 1e12]",
    },
    Domain {
        name: "nlsef_r",
        min: 1e-6,
        max: 1e12,
        range: "[1e-6, 1e12]",
    },
    Domain {
        name: "h1",
        min: 1e-5,
        max: 10.0,
        range: "[1e-5, 10] s",
    },
    Domain {
        name: "c",
        min: 1e-6,
        max: 1e6,
        range: "[1e-6, 1e6]",
    },
    Domain {
        name: "limit",
        min: 1e-12,
        max: 1e6,
        range: "(0, 1e6]",
    },
];

/// PID (per loop; the gains may be 0: a P or PI loop).
pub const PID_DOMAINS: [Domain; 6] = [
    Domain {
        name: "h",
        min: 1e-5,
        max: 1.0,
        range: "[1e-5, 1] s",
    },
    Domain {
        name: "kp",
        min: 0.0,
        max: 1e9,
        range: "0 or up to 1e9",
    },
    Domain {
        name: "ki",
        min: 0.0,
        max: 1e9,
        range: "0 or up to 1e9",
    },
    Domain {
        name: "kd",
        min: 0.0,
        max: 1e9,
        range: "0 or up to 1e9",
    },
    Domain {
        name: "tf",
        min: 0.0,
        max: 10.0,
        range: "[0, 10] s",
    },
    Domain {
        name: "limit",
        min: 1e-12,
        max: 1e6,
        range: "(0, 1e6]",
    },
];

/// `v` of the parameter `name` within its domain in `table` (a name not in it passes).
pub(crate) fn check_domain(table: &[Domain], name: &'static str, v: f64) -> Result<(), ParamError> {
    match table.iter().find(|d| d.name == name) {
        // A gain of exactly 0 switches a term off; any other value must have a physical size.
        Some(d) if v == 0.0 && d.min == 0.0 => Ok(()),
        Some(d) if !(v >= d.min.max(f64::MIN_POSITIVE) && v <= d.max) => {
            Err(ParamError::OutOfRange {
                field: d.name,
                value: v,
                range: d.range,
            })
        }
        _ => Ok(()),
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

/// Three loops of one kind, outermost first.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Cascade<L> {
    pub outer: L,
    pub middle: L,
    pub inner: L,
}

impl<L> Cascade<L> {
    pub fn as_array(&self) -> [&L; 3] {
        [&self.outer, &self.middle, &self.inner]
    }

    /// The same function applied to each loop.
    pub fn map<M>(&self, mut f: impl FnMut(&L) -> M) -> Cascade<M> {
        Cascade {
            outer: f(&self.outer),
            middle: f(&self.middle),
            inner: f(&self.inner),
        }
    }

    /// Loop `i` of [`LOOP_NAMES`] (0 outer, 1 middle, 2 inner).
    pub fn loop_mut(&mut self, i: usize) -> &mut L {
        match i {
            0 => &mut self.outer,
            1 => &mut self.middle,
            _ => &mut self.inner,
        }
    }

    /// Applies a fallible conversion to each loop, tagging an error with the loop's name.
    pub fn try_map<M, E>(
        &self,
        mut f: impl FnMut(&L) -> Result<M, E>,
    ) -> Result<Cascade<M>, (&'static str, E)> {
        Ok(Cascade {
            outer: f(&self.outer).map_err(|e| (LOOP_NAMES[0], e))?,
            middle: f(&self.middle).map_err(|e| (LOOP_NAMES[1], e))?,
            inner: f(&self.inner).map_err(|e| (LOOP_NAMES[2], e))?,
        })
    }
}

/// What every controller reads each tick. SI units, signs as in the crate docs.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ControlInputs {
    /// Ship heave as the controller knows it (the heave estimate), m, positive up.
    pub heave_m: f64,
    /// Its rate, m/s, and acceleration, m/s² (used by an outer loop that predicts or feeds forward).
    pub heave_rate_m_s: f64,
    pub heave_acc_m_s2: f64,
    /// Load payout below its initial ship-relative position, m, positive paying out.
    pub payout_m: f64,
    /// Winch (motor shaft) speed, rad/s, positive hauling in.
    pub winch_speed_rad_s: f64,
    /// Control piston position, m.
    pub piston_m: f64,
}

/// What every controller writes each tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ControlOutputs {
    /// Servo-valve current command, A.
    pub valve_a: f64,
    /// Winch speed set-point from the outer loop, rad/s, positive hauling in.
    pub winch_speed_ref_rad_s: f64,
    /// Piston set-point from the middle loop, m.
    pub piston_ref_m: f64,
}

/// The operating point a controller is started (or restarted) at: the inputs, their rates, and the
/// outputs of each loop to continue from.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OperatingPoint {
    pub inputs: ControlInputs,
    /// Rates of the inputs (heave rate m/s, payout rate m/s, winch acceleration rad/s², piston m/s).
    pub rates: ControlInputs,
    pub outputs: ControlOutputs,
}

impl<L: Loop> Cascade<L> {
    /// One tick of the cascade, outer to inner.
    #[inline]
    pub fn process(&self, st: &mut Cascade<L::State>, inp: &ControlInputs) -> ControlOutputs {
        let heave = Reference {
            r: inp.heave_m,
            r_dot: inp.heave_rate_m_s,
            r_ddot: inp.heave_acc_m_s2,
        };
        let payout_speed = self.outer.process(&mut st.outer, heave, inp.payout_m);
        let winch_speed_ref_rad_s = -payout_speed;
        let piston_ref_m = self.middle.process(
            &mut st.middle,
            Reference::at(winch_speed_ref_rad_s),
            inp.winch_speed_rad_s,
        );
        let valve_a = self
            .inner
            .process(&mut st.inner, Reference::at(piston_ref_m), inp.piston_m);
        ControlOutputs {
            valve_a,
            winch_speed_ref_rad_s,
            piston_ref_m,
        }
    }

    /// Primes every loop at the operating point.
    pub fn prime(&self, st: &mut Cascade<L::State>, op: &OperatingPoint) {
        let (i, r, o) = (&op.inputs, &op.rates, &op.outputs);
        self.outer.prime(
            &mut st.outer,
            &Prime {
                r: i.heave_m,
                r_dot: r.heave_m,
                r_ddot: r.heave_rate_m_s,
                y: i.payout_m,
                y_dot: r.payout_m,
                u: -o.winch_speed_ref_rad_s,
            },
        );
        // The inner loops are taken to be tracking: each reference moves at its measurement's rate
        // (a primed TD rate of 0 would make the fast inner TDs jump on the first tick).
        self.middle.prime(
            &mut st.middle,
            &Prime {
                r: o.winch_speed_ref_rad_s,
                r_dot: r.winch_speed_rad_s,
                r_ddot: 0.0,
                y: i.winch_speed_rad_s,
                y_dot: r.winch_speed_rad_s,
                u: o.piston_ref_m,
            },
        );
        self.inner.prime(
            &mut st.inner,
            &Prime {
                r: o.piston_ref_m,
                r_dot: r.piston_m,
                r_ddot: 0.0,
                y: i.piston_m,
                y_dot: r.piston_m,
                u: o.valve_a,
            },
        );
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

/// Why a retune was refused before validation (the path does not name a parameter).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RetuneError {
    #[error("'{0}': expected <loop>.<parameter>, loop one of outer, middle, inner")]
    Path(String),
    #[error("'{param}' is not a parameter of a {kind} loop (parameters: {known})")]
    UnknownParam {
        kind: &'static str,
        param: String,
        known: &'static str,
    },
    #[error(transparent)]
    Invalid(#[from] ControlError),
}

/// The parameters [`Controller::with_param`] knows, as the TOML keys of the controller files.
pub const ADRC_PARAMS: &str = "td_r, td_h0, eso_bandwidth, beta01, beta02, beta03, alpha1, alpha2, delta, b0, nlsef_r, h1, c, limit, predict_s, ff";
pub const PID_PARAMS: &str = "kp, ki, kd, tf, limit, predict_s, kff";

impl Controller {
    /// A copy of this controller with one parameter changed (`path` = `<loop>.<param>`, the keys of
    /// the controller files; `eso_bandwidth` sets beta01..03 by eq. 18 with the fal correction),
    /// validated exactly as a loaded file is. Allocates nothing, but call it off the real-time path:
    /// validation computes eigenvalues.
    /// Each loop's output limit: outer (winch speed set-point, rad/s), middle (piston set-point,
    /// m), inner (valve current, A).
    pub fn output_limits(&self) -> [f64; 3] {
        let c = match self {
            Self::Adrc(c) => c.map(|l| l.config().limit),
            Self::Pid(c) => c.map(|l| l.config().limit),
        };
        [c.outer, c.middle, c.inner]
    }

    pub fn with_param(&self, path: &str, value: f64) -> Result<Controller, RetuneError> {
        let (loop_name, param) = path
            .split_once('.')
            .ok_or_else(|| RetuneError::Path(path.into()))?;
        let idx = LOOP_NAMES
            .iter()
            .position(|l| *l == loop_name)
            .ok_or_else(|| RetuneError::Path(path.into()))?;
        match self {
            Self::Adrc(c) => {
                let mut cfg = c.map(|l| *l.config());
                let l = cfg.loop_mut(idx);
                match param {
                    "td_r" => l.td_r = value,
                    "td_h0" => l.td_h0 = value,
                    "beta01" => l.beta01 = value,
                    "beta02" => l.beta02 = value,
                    "beta03" => l.beta03 = value,
                    "alpha1" => l.alpha1 = value,
                    "alpha2" => l.alpha2 = value,
                    "delta" => l.delta = value,
                    "b0" => l.b0 = value,
                    "nlsef_r" => l.nlsef_r = value,
                    "h1" => l.h1 = value,
                    "c" => l.c = value,
                    "limit" => l.limit = value,
                    "predict_s" => l.shaping.predict_s = value,
                    "ff" => l.shaping.ff = value,
                    "eso_bandwidth" => {
                        if !value.is_finite() {
                            return Err(ControlError::Param {
                                loop_name: LOOP_NAMES[idx],
                                source: ParamError::NonFinite("eso_bandwidth"),
                            }
                            .into());
                        }
                        (l.beta01, l.beta02, l.beta03) =
                            bandwidth_gains(value, l.delta, l.alpha1, l.alpha2, true);
                    }
                    _ => {
                        return Err(RetuneError::UnknownParam {
                            kind: "adrc",
                            param: param.into(),
                            known: ADRC_PARAMS,
                        });
                    }
                }
                Ok(Controller::adrc(&cfg, StabilityPolicy::Refuse)?)
            }
            Self::Pid(c) => {
                let mut cfg = c.map(|l| *l.config());
                let l = cfg.loop_mut(idx);
                match param {
                    "kp" => l.kp = value,
                    "ki" => l.ki = value,
                    "kd" => l.kd = value,
                    "tf" => l.tf = value,
                    "limit" => l.limit = value,
                    "predict_s" => l.shaping.predict_s = value,
                    "kff" => l.shaping.ff = value,
                    _ => {
                        return Err(RetuneError::UnknownParam {
                            kind: "pid",
                            param: param.into(),
                            known: PID_PARAMS,
                        });
                    }
                }
                Ok(Controller::pid(&cfg)?)
            }
        }
    }

    /// The parameters of each loop, as `key = value` text (for `ahc ctl list`).
    pub fn describe(&self) -> String {
        use core::fmt::Write;
        let mut s = String::new();
        match self {
            Self::Adrc(c) => {
                for (n, l) in LOOP_NAMES.iter().zip(c.as_array()) {
                    let l = l.config();
                    let _ = writeln!(
                        s,
                        "  {n}: td_r {} td_h0 {} beta01 {} beta02 {} beta03 {} delta {} b0 {} nlsef_r {} h1 {} c {} limit {} predict_s {} ff {} (ESO radius {:.3})",
                        l.td_r,
                        l.td_h0,
                        l.beta01,
                        l.beta02,
                        l.beta03,
                        l.delta,
                        l.b0,
                        l.nlsef_r,
                        l.h1,
                        l.c,
                        l.limit,
                        l.shaping.predict_s,
                        l.shaping.ff,
                        l.eso_spectral_radius()
                    );
                }
            }
            Self::Pid(c) => {
                for (n, l) in LOOP_NAMES.iter().zip(c.as_array()) {
                    let l = l.config();
                    let _ = writeln!(
                        s,
                        "  {n}: kp {} ki {} kd {} tf {} limit {} predict_s {} kff {}",
                        l.kp, l.ki, l.kd, l.tf, l.limit, l.shaping.predict_s, l.shaping.ff
                    );
                }
            }
        }
        s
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

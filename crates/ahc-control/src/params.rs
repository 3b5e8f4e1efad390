//! The tuning parameters: their domains (refused outside at load and at retune), the errors that
//! name them, and a retune of one parameter by its key in the controller files.

use crate::{ControlError, Controller, LOOP_NAMES, StabilityPolicy, bandwidth_gains};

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

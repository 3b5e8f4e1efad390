//! The tuning parameters: their domains (refused outside at load and at retune), the errors that
//! name them, and a retune of one parameter by its key in the controller files.

use crate::pid::MAX_KFF;
use crate::reference::MAX_PREDICT_S;
use crate::{
    AdrcConfig, ControlError, Controller, LOOP_NAMES, PidConfig, StabilityPolicy, bandwidth_gains,
};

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

/// Whether a parameter must be above 0, or may be 0 (a term switched off). Checked after
/// finiteness and before the magnitudes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sign {
    Positive,
    NonNegative,
}

/// One tuning parameter of a loop, described once: its key in the controller files, in `ahc ctl
/// set` and in the docs; its unit and meaning; its domain; how to read and write it. From this
/// come the domain checks at load and at retune ([`check_params`]), a retune by key
/// ([`Controller::with_param`]), `ahc ctl list`'s text ([`Controller::describe`]) and the
/// parameter table of docs/controllers.md ([`markdown_table`], held equal to it by a test).
///
/// The domain: the orders of magnitude a physical tuning of any of the three loops can have (the
/// shipped controllers, the paper's Table 3 included, lie well inside). Outside it a value is a
/// typing error or an attack (`h1 = 1e308`, `kp = 1e-320`), refused at load and at retune.
#[derive(Clone, Copy)]
pub struct Param<C> {
    pub key: &'static str,
    /// The unit, with [y] the loop's output and [u] its control (m, rad/s, A by loop).
    pub unit: &'static str,
    pub doc: &'static str,
    pub sign: Sign,
    /// Magnitudes: `min ≤ v ≤ max`; a `NonNegative` parameter with `min` 0 may also be exactly 0.
    pub min: f64,
    pub max: f64,
    /// The domain as the error message and the docs write it.
    pub range: &'static str,
    /// Set per loop by `ahc ctl set` (`h` is the file's, one period for the three loops).
    pub retune: bool,
    pub get: fn(&C) -> f64,
    pub set: fn(&mut C, f64),
}

/// One [`Param`] of a table: `field: "key", unit, Sign in [min, max] "range", retune|file, "doc"`
/// (`file`: set in the file only, not by `ahc ctl set`). Written so that rustfmt leaves each
/// entry as it reads, its field and key first.
macro_rules! param {
    (@retune retune) => { true };
    (@retune file) => { false };
    ($($field:ident).+ : $key:literal, $unit:literal, $sign:ident in [$min:expr, $max:expr] $range:literal, $retune:ident, $doc:literal) => {
        Param {
            key: $key,
            unit: $unit,
            doc: $doc,
            sign: Sign::$sign,
            min: $min,
            max: $max,
            range: $range,
            retune: param!(@retune $retune),
            get: |c| c.$($field).+,
            set: |c, v| c.$($field).+ = v,
        }
    };
}

/// The ADRC loop's parameters (eqs. 12-20), in the order they are checked and listed.
pub const ADRC: [Param<AdrcConfig>; 16] = [
    param!(h: "h", "s", Positive in [1e-5, 1.0] "[1e-5, 1] s", file,
        "integration step of TD and ESO: the control period (the file's, for the three loops)"),
    param!(td_r: "td_r", "[y]/s²", Positive in [1e-3, 1e10] "[1e-3, 1e10]", retune,
        "TD speed factor r (eq. 12)"),
    param!(td_h0: "td_h0", "s", Positive in [1e-5, 10.0] "[1e-5, 10] s", retune,
        "TD filtering factor h0 (eq. 12; h0 > h reduces overshoot; default h)"),
    param!(beta01: "beta01", "1/s", Positive in [1e-6, 1e13] "[1e-6, 1e13]", retune,
        "ESO gain β01 (eq. 15), or all three from `eso_bandwidth` (eq. 18)"),
    param!(beta02: "beta02", "see eq. 15", Positive in [1e-6, 1e13] "[1e-6, 1e13]", retune,
        "ESO gain β02 (eq. 15)"),
    param!(beta03: "beta03", "see eq. 15", Positive in [1e-6, 1e13] "[1e-6, 1e13]", retune,
        "ESO gain β03 (eq. 15)"),
    param!(alpha1: "alpha1", "", Positive in [0.0, 1.0] "(0, 1]", retune,
        "fal exponent of the ESO's second equation (eq. 15; default 0.5)"),
    param!(alpha2: "alpha2", "", Positive in [0.0, 1.0] "(0, 1]", retune,
        "fal exponent of the ESO's third equation (eq. 15; default 0.25)"),
    param!(delta: "delta", "[y]", Positive in [1e-9, 1e3] "[1e-9, 1e3]", retune,
        "fal linear zone δ (eqs. 16-17)"),
    param!(b0: "b0", "[y]/(s²·[u])", Positive in [1e-9, 1e12] "[1e-9, 1e12]", retune,
        "control gain estimate b0 (eqs. 15, 20)"),
    param!(nlsef_r: "nlsef_r", "[y]/s²", Positive in [1e-6, 1e12] "[1e-6, 1e12]", retune,
        "NLSEF speed factor r (eq. 19)"),
    param!(h1: "h1", "s", Positive in [1e-5, 10.0] "[1e-5, 10] s", retune,
        "NLSEF precision factor h1 (eq. 19): the loop's poles at −1/h1"),
    param!(c: "c", "", Positive in [1e-6, 1e6] "[1e-6, 1e6]", retune,
        "NLSEF damping factor c (eq. 19)"),
    param!(limit: "limit", "[u]", Positive in [1e-12, 1e6] "(0, 1e6], and the envelope", retune,
        "symmetric output limit ±limit"),
    param!(shaping.predict_s: "predict_s", "s", NonNegative in [0.0, MAX_PREDICT_S] "[0, 1] s", retune,
        "prediction horizon of the heave (outer loop only; default 0)"),
    param!(shaping.ff: "ff", "", NonNegative in [0.0, 1.0] "[0, 1]", retune,
        "weight of the heave feedforward (outer loop only; default 0)"),
];

/// The PID loop's parameters, in the order they are checked and listed.
pub const PID: [Param<PidConfig>; 8] = [
    param!(h: "h", "s", Positive in [1e-5, 1.0] "[1e-5, 1] s", file,
        "control period (the file's, for the three loops)"),
    param!(kp: "kp", "[u]/[y]", NonNegative in [0.0, 1e9] "0 or up to 1e9", retune,
        "proportional gain"),
    param!(ki: "ki", "[u]/([y]·s)", NonNegative in [0.0, 1e9] "0 or up to 1e9", retune,
        "integral gain (default 0)"),
    param!(kd: "kd", "[u]·s/[y]", NonNegative in [0.0, 1e9] "0 or up to 1e9", retune,
        "derivative gain, on the measurement (default 0)"),
    param!(tf: "tf", "s", NonNegative in [0.0, 10.0] "[0, 10] s", retune,
        "time constant of the derivative's filter (default 0.01)"),
    param!(limit: "limit", "[u]", Positive in [1e-12, 1e6] "(0, 1e6], and the envelope", retune,
        "symmetric output limit ±limit"),
    param!(shaping.predict_s: "predict_s", "s", NonNegative in [0.0, MAX_PREDICT_S] "[0, 1] s", retune,
        "prediction horizon of the heave (outer loop only; default 0)"),
    param!(shaping.ff: "kff", "[u]/([y]/s)", NonNegative in [0.0, MAX_KFF] "[0, 1e4]", retune,
        "feedforward gain on the heave rate (outer loop only; default 0)"),
];

/// Checks every parameter of `cfg` against `table`, naming the first offending one: all finite
/// first, then each of the right sign, then each within its magnitudes.
pub fn check_params<C>(table: &[Param<C>], cfg: &C) -> Result<(), ParamError> {
    for p in table {
        let v = (p.get)(cfg);
        if !v.is_finite() {
            return Err(ParamError::NonFinite(p.key));
        }
    }
    for p in table {
        let v = (p.get)(cfg);
        match p.sign {
            Sign::Positive if v <= 0.0 => return Err(ParamError::NotPositive(p.key, v)),
            Sign::NonNegative if v < 0.0 => return Err(ParamError::Negative(p.key, v)),
            _ => {}
        }
    }
    for p in table {
        let v = (p.get)(cfg);
        // A gain of exactly 0 switches a term off; any other value must have a physical size.
        let off = v == 0.0 && p.sign == Sign::NonNegative && p.min == 0.0;
        let inside = v >= p.min.max(f64::MIN_POSITIVE) && v <= p.max;
        if !(off || inside) {
            return Err(ParamError::OutOfRange {
                field: p.key,
                value: v,
                range: p.range,
            });
        }
    }
    Ok(())
}

/// The keys `ahc ctl set` takes for a loop of this table, comma-separated.
pub fn retune_keys<C>(table: &[Param<C>]) -> String {
    let keys: Vec<&str> = table.iter().filter(|p| p.retune).map(|p| p.key).collect();
    keys.join(", ")
}

/// The table of docs/controllers.md: every parameter of both kinds, its unit, domain and meaning.
pub fn markdown_table() -> String {
    use core::fmt::Write;
    let mut s = String::from("| kind | key | unit | domain | what |\n|---|---|---|---|---|\n");
    let mut rows = |kind: &str, rows: &mut dyn Iterator<Item = (&str, &str, &str, &str)>| {
        for (key, unit, range, doc) in rows {
            let _ = writeln!(s, "| {kind} | `{key}` | {unit} | {range} | {doc} |");
        }
    };
    rows(
        "ADRC",
        &mut ADRC.iter().map(|p| (p.key, p.unit, p.range, p.doc)),
    );
    rows(
        "ADRC",
        &mut core::iter::once((
            "eso_bandwidth",
            "rad/s",
            "as β01..β03",
            "sets β01 = 3ω, β02 = 3ω², β03 = ω³ (eq. 18, corrected for fal's slope in its linear zone)",
        )),
    );
    rows(
        "PID",
        &mut PID.iter().map(|p| (p.key, p.unit, p.range, p.doc)),
    );
    s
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
        known: String,
    },
    #[error(transparent)]
    Invalid(#[from] ControlError),
}

/// Sets the retunable parameter `key` of `cfg` from `table`, or says which keys there are.
fn set_by_key<C>(
    table: &[Param<C>],
    kind: &'static str,
    cfg: &mut C,
    key: &str,
    value: f64,
) -> Result<(), RetuneError> {
    match table.iter().find(|p| p.retune && p.key == key) {
        Some(p) => {
            (p.set)(cfg, value);
            Ok(())
        }
        None => Err(RetuneError::UnknownParam {
            kind,
            param: key.into(),
            known: retune_keys(table)
                + if kind == "adrc" {
                    ", eso_bandwidth"
                } else {
                    ""
                },
        }),
    }
}

impl Controller {
    /// Each loop's output limit: outer (winch speed set-point, rad/s), middle (piston set-point,
    /// m), inner (valve current, A).
    pub fn output_limits(&self) -> [f64; 3] {
        let c = match self {
            Self::Adrc(c) => c.map(|l| l.config().limit),
            Self::Pid(c) => c.map(|l| l.config().limit),
        };
        [c.outer, c.middle, c.inner]
    }

    /// A copy of this controller with one parameter changed (`path` = `<loop>.<param>`, the keys of
    /// the controller files, [`ADRC`] and [`PID`]; `eso_bandwidth` sets beta01..03 by eq. 18 with
    /// the fal correction), validated exactly as a loaded file is. Call it off the real-time path:
    /// validation computes eigenvalues, and a refusal's message allocates.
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
                if param == "eso_bandwidth" {
                    if !value.is_finite() {
                        return Err(ControlError::Param {
                            loop_name: LOOP_NAMES[idx],
                            source: ParamError::NonFinite("eso_bandwidth"),
                        }
                        .into());
                    }
                    (l.beta01, l.beta02, l.beta03) =
                        bandwidth_gains(value, l.delta, l.alpha1, l.alpha2, true);
                } else {
                    set_by_key(&ADRC, "adrc", l, param, value)?;
                }
                Ok(Controller::adrc(&cfg, StabilityPolicy::Refuse)?)
            }
            Self::Pid(c) => {
                let mut cfg = c.map(|l| *l.config());
                set_by_key(&PID, "pid", cfg.loop_mut(idx), param, value)?;
                Ok(Controller::pid(&cfg)?)
            }
        }
    }

    /// The value of one parameter (`path` = `<loop>.<param>`, as [`Controller::with_param`] takes
    /// it; `h` included), or `None` for a path this controller's kind does not have.
    pub fn param(&self, path: &str) -> Option<f64> {
        fn get<C>(table: &[Param<C>], cfg: &C, key: &str) -> Option<f64> {
            table.iter().find(|p| p.key == key).map(|p| (p.get)(cfg))
        }
        let (loop_name, key) = path.split_once('.')?;
        let idx = LOOP_NAMES.iter().position(|l| *l == loop_name)?;
        match self {
            Self::Adrc(c) => get(&ADRC, c.as_array()[idx].config(), key),
            Self::Pid(c) => get(&PID, c.as_array()[idx].config(), key),
        }
    }

    /// The parameters of each loop, as `key value` text (for `ahc ctl list`), the ADRC's with its
    /// ESO's spectral radius.
    pub fn describe(&self) -> String {
        use core::fmt::Write;
        fn line<C>(s: &mut String, name: &str, table: &[Param<C>], cfg: &C) {
            let _ = write!(s, "  {name}:");
            for p in table.iter().filter(|p| p.retune) {
                let _ = write!(s, " {} {}", p.key, (p.get)(cfg));
            }
        }
        let mut s = String::new();
        match self {
            Self::Adrc(c) => {
                for (n, l) in LOOP_NAMES.iter().zip(c.as_array()) {
                    line(&mut s, n, &ADRC, l.config());
                    let _ = writeln!(s, " (ESO radius {:.3})", l.config().eso_spectral_radius());
                }
            }
            Self::Pid(c) => {
                for (n, l) in LOOP_NAMES.iter().zip(c.as_array()) {
                    line(&mut s, n, &PID, l.config());
                    s.push('\n');
                }
            }
        }
        s
    }
}

//! The FMI 2.0 C functions (fmi2Functions.h, co-simulation) over [`Instance`]. Every unsafe line
//! of the crate is here: the pointers the importer passes are read as the standard defines them
//! (arrays of `nvr` elements, NUL-terminated UTF-8 strings, the component this library returned).
//! A refusal is `fmi2Error` with its reason through the importer's logger; a panic is caught and
//! is `fmi2Fatal`.

#![allow(clippy::missing_safety_doc)]

use crate::{FmuError, Instance, Kind, Phase};
use std::ffi::{CStr, CString, c_char, c_int, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::PathBuf;

type Component = *mut c_void;
type Env = *mut c_void;
type Str = *const c_char;
type Status = c_int;

const OK: Status = 0;
const WARNING: Status = 1;
const ERROR: Status = 3;
const FATAL: Status = 4;
const CO_SIMULATION: c_int = 1;

type Logger = unsafe extern "C" fn(Env, Str, Status, Str, Str, ...);

/// `fmi2CallbackFunctions`.
#[repr(C)]
pub struct Callbacks {
    logger: Option<Logger>,
    allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    step_finished: Option<unsafe extern "C" fn(Env, Status)>,
    environment: Env,
}

/// What the component pointer points to.
struct Fmu {
    instance: Instance,
    name: CString,
    logger: Option<Logger>,
    environment: Env,
    logging: bool,
    /// The strings of the last `fmi2GetString` (valid until the next call, as FMI allows).
    strings: Vec<CString>,
}

impl Fmu {
    fn log(&self, status: Status, category: &CStr, message: &str) {
        log(
            self.logger,
            self.environment,
            &self.name,
            status,
            category,
            message,
        );
    }
}

/// A line through the importer's logger, if it gave one.
fn log(
    logger: Option<Logger>,
    env: Env,
    name: &CStr,
    status: Status,
    category: &CStr,
    message: &str,
) {
    let Some(logger) = logger else { return };
    let text = CString::new(message.replace('\0', " ")).unwrap_or_default();
    // SAFETY: the importer's logger, called as fmi2CallbackLogger is declared; the message
    // goes through "%s", so no '%' in it is read as a format.
    unsafe {
        logger(
            env,
            name.as_ptr(),
            status,
            category.as_ptr(),
            c"%s".as_ptr(),
            text.as_ptr(),
        )
    };
}

/// Runs `f` on the component `c`: `fmi2OK`, or `fmi2Error` with the reason logged, or
/// `fmi2Fatal` on a panic.
fn call(c: Component, what: &str, f: impl FnOnce(&mut Fmu) -> Result<(), FmuError>) -> Status {
    if c.is_null() {
        return ERROR;
    }
    // SAFETY: a non-null component is one fmi2Instantiate returned and fmi2FreeInstance has
    // not freed (the standard's contract); the importer calls one instance from one thread.
    let fmu = unsafe { &mut *(c as *mut Fmu) };
    match catch_unwind(AssertUnwindSafe(|| f(fmu))) {
        Ok(Ok(())) => OK,
        Ok(Err(e)) => {
            fmu.log(ERROR, c"logStatusError", &format!("{what}: {e}"));
            ERROR
        }
        Err(_) => {
            fmu.log(FATAL, c"logStatusFatal", &format!("{what}: panicked"));
            FATAL
        }
    }
}

/// The `n` elements at `p` (none for `n` = 0, where the pointer may be null).
unsafe fn slice<'a, T>(p: *const T, n: usize) -> &'a [T] {
    match n {
        0 => &[],
        // SAFETY: the caller passes an array of n elements (FMI 2.0 §2.1.7).
        n => unsafe { std::slice::from_raw_parts(p, n) },
    }
}

unsafe fn slice_mut<'a, T>(p: *mut T, n: usize) -> &'a mut [T] {
    match n {
        0 => &mut [],
        // SAFETY: as `slice`, writable.
        n => unsafe { std::slice::from_raw_parts_mut(p, n) },
    }
}

/// `fmi2Get<T>`: `get` of each of the `n` references at `vr` into `v`.
fn get_each<T>(
    c: Component,
    what: &'static str,
    (vr, v): (&[u32], &mut [T]),
    get: impl Fn(&Instance, u32) -> Result<T, FmuError>,
) -> Status {
    call(c, what, |f| {
        for (r, out) in vr.iter().zip(v) {
            *out = get(&f.instance, *r)?;
        }
        Ok(())
    })
}

/// `fmi2Set<T>`: `set` of each of the `n` references at `vr` to its value in `v`.
fn set_each<T: Copy>(
    c: Component,
    what: &'static str,
    (vr, v): (&[u32], &[T]),
    set: impl Fn(&mut Fmu, u32, T) -> Result<(), FmuError>,
) -> Status {
    call(c, what, |f| {
        for (r, x) in vr.iter().zip(v) {
            set(f, *r, *x)?;
        }
        Ok(())
    })
}

/// A C string as `&str` (`None`: null or not UTF-8).
unsafe fn text<'a>(s: Str) -> Option<&'a str> {
    if s.is_null() {
        return None;
    }
    // SAFETY: a NUL-terminated string from the importer.
    unsafe { CStr::from_ptr(s) }.to_str().ok()
}

/// `file:///a/b` (or `file:/a/b`, percent-encoded) as a path.
fn path_of_uri(uri: &str) -> Option<PathBuf> {
    let rest = uri
        .strip_prefix("file://")
        .or_else(|| uri.strip_prefix("file:"))?;
    let rest = rest.strip_prefix("localhost").unwrap_or(rest);
    let bytes = rest.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        match (bytes[i], bytes.get(i + 1..i + 3)) {
            (b'%', Some(hex)) => {
                let v = u8::from_str_radix(std::str::from_utf8(hex).ok()?, 16).ok()?;
                out.push(v);
                i += 3;
            }
            (b, _) => {
                out.push(b);
                i += 1;
            }
        }
    }
    Some(PathBuf::from(String::from_utf8(out).ok()?))
}

#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetTypesPlatform() -> Str {
    c"default".as_ptr()
}

#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetVersion() -> Str {
    c"2.0".as_ptr()
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Instantiate(
    instance_name: Str,
    fmu_type: c_int,
    guid: Str,
    resource_location: Str,
    functions: *const Callbacks,
    _visible: c_int,
    logging_on: c_int,
) -> Component {
    // SAFETY: the importer's callbacks struct, or null.
    let callbacks = unsafe { functions.as_ref() };
    let name = unsafe { text(instance_name) }.unwrap_or("ahc");
    let (logger, env) = match callbacks {
        Some(c) => (c.logger, c.environment),
        None => (None, std::ptr::null_mut()),
    };
    let cname = CString::new(name).unwrap_or_default();
    let fail = |why: String| {
        let text = format!("fmi2Instantiate: {why}");
        log(logger, env, &cname, ERROR, c"logStatusError", &text);
        std::ptr::null_mut()
    };
    if fmu_type != CO_SIMULATION {
        return fail("these FMUs are co-simulation FMUs only".into());
    }
    let resources = unsafe { text(resource_location) }.and_then(path_of_uri);
    let Some(config) = resources.map(|r| r.join("config")) else {
        return fail("no file:// resource location".into());
    };
    let guid = unsafe { text(guid) }.unwrap_or("");
    let built = catch_unwind(|| instantiate(guid, &config));
    let instance = match built {
        Ok(Ok(i)) => i,
        Ok(Err(why)) => return fail(why),
        Err(_) => return fail("panicked".into()),
    };
    let fmu = Box::new(Fmu {
        instance,
        name: cname.clone(),
        logger,
        environment: env,
        logging: logging_on != 0,
        strings: Vec::new(),
    });
    Box::into_raw(fmu) as Component
}

/// The model whose description carries `guid`, over `config`. A model whose variables cannot
/// be described from `config` (the controller's start values come from its files) is not the
/// one asked for unless none matches: then its reason is the answer.
fn instantiate(guid: &str, config: &std::path::Path) -> Result<Instance, String> {
    let mut unreadable = None;
    for kind in Kind::ALL {
        match kind.vars(config) {
            Ok(vars) if kind.guid(&vars) == guid => {
                return Instance::new(kind, config).map_err(|e| e.to_string());
            }
            Ok(_) => {}
            Err(e) => unreadable = Some(format!("{}: {e}", kind.model_name())),
        }
    }
    Err(unreadable.unwrap_or_else(|| {
        format!(
            "guid {guid} is none of this library's models (the FMU's description and binary are from different builds?)"
        )
    }))
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2FreeInstance(c: Component) {
    if !c.is_null() {
        // SAFETY: the box fmi2Instantiate made; the importer frees it once.
        drop(unsafe { Box::from_raw(c as *mut Fmu) });
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: Component,
    logging_on: c_int,
    _n: usize,
    _categories: *const Str,
) -> Status {
    call(c, "fmi2SetDebugLogging", |f| {
        f.logging = logging_on != 0;
        Ok(())
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: Component,
    _tolerance_defined: c_int,
    _tolerance: f64,
    start_time: f64,
    stop_time_defined: c_int,
    stop_time: f64,
) -> Status {
    let stop = (stop_time_defined != 0).then_some(stop_time);
    call(c, "fmi2SetupExperiment", |f| {
        f.instance.setup(start_time, stop)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: Component) -> Status {
    call(c, "fmi2EnterInitializationMode", |f| {
        f.instance.enter_initialisation()
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: Component) -> Status {
    call(c, "fmi2ExitInitializationMode", |f| {
        f.instance.exit_initialisation()
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Terminate(c: Component) -> Status {
    call(c, "fmi2Terminate", |f| f.instance.terminate())
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Reset(c: Component) -> Status {
    call(c, "fmi2Reset", |f| f.instance.reset())
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2DoStep(
    c: Component,
    current: f64,
    step: f64,
    _no_set_prior: c_int,
) -> Status {
    let mut warned = false;
    let status = call(c, "fmi2DoStep", |f| {
        if let Some(w) = f.instance.do_step(current, step)? {
            f.log(WARNING, c"logStatusWarning", &w);
            warned = true;
        }
        Ok(())
    });
    match (status, warned) {
        (OK, true) => WARNING,
        (s, _) => s,
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetReal(
    c: Component,
    vr: *const u32,
    n: usize,
    v: *mut f64,
) -> Status {
    let arrays = unsafe { (slice(vr, n), slice_mut(v, n)) };
    get_each(c, "fmi2GetReal", arrays, Instance::get_real)
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetInteger(
    c: Component,
    vr: *const u32,
    n: usize,
    v: *mut c_int,
) -> Status {
    let arrays = unsafe { (slice(vr, n), slice_mut(v, n)) };
    get_each(c, "fmi2GetInteger", arrays, Instance::get_integer)
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetBoolean(
    c: Component,
    vr: *const u32,
    n: usize,
    v: *mut c_int,
) -> Status {
    let arrays = unsafe { (slice(vr, n), slice_mut(v, n)) };
    get_each(c, "fmi2GetBoolean", arrays, |i, r| {
        i.get_boolean(r).map(c_int::from)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetString(
    c: Component,
    vr: *const u32,
    n: usize,
    v: *mut Str,
) -> Status {
    let (vr, v) = unsafe { (slice(vr, n), slice_mut(v, n)) };
    call(c, "fmi2GetString", |f| {
        f.strings.clear();
        for r in vr {
            let s = f.instance.get_string(*r)?;
            f.strings
                .push(CString::new(s.replace('\0', " ")).unwrap_or_default());
        }
        for (out, s) in v.iter_mut().zip(&f.strings) {
            *out = s.as_ptr();
        }
        Ok(())
    })
}

/// After a parameter set between steps (a retune admitted), a line in the log.
fn tuned(f: &Fmu, vr: u32, value: f64) {
    if f.logging
        && f.instance.phase() == Phase::Stepping
        && let Some(var) = f.instance.vars.get(0, vr)
        && var.causality == crate::vars::Causality::Parameter
    {
        let text = format!(
            "{} = {value} admitted: swapped in at the next step",
            var.name
        );
        f.log(OK, c"logAll", &text);
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetReal(
    c: Component,
    vr: *const u32,
    n: usize,
    v: *const f64,
) -> Status {
    let arrays = unsafe { (slice(vr, n), slice(v, n)) };
    set_each(c, "fmi2SetReal", arrays, |f, r, x| {
        f.instance.set_real(r, x)?;
        tuned(f, r, x);
        Ok(())
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetInteger(
    c: Component,
    vr: *const u32,
    n: usize,
    v: *const c_int,
) -> Status {
    let arrays = unsafe { (slice(vr, n), slice(v, n)) };
    set_each(c, "fmi2SetInteger", arrays, |f, r, x| {
        f.instance.set_integer(r, x)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetBoolean(
    c: Component,
    vr: *const u32,
    n: usize,
    v: *const c_int,
) -> Status {
    let arrays = unsafe { (slice(vr, n), slice(v, n)) };
    set_each(c, "fmi2SetBoolean", arrays, |f, r, x| {
        f.instance.set_boolean(r, x != 0)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetString(
    c: Component,
    vr: *const u32,
    n: usize,
    v: *const Str,
) -> Status {
    let (vr, v) = unsafe { (slice(vr, n), slice(v, n)) };
    call(c, "fmi2SetString", |f| {
        for (r, s) in vr.iter().zip(v) {
            let s = unsafe { text(*s) }
                .ok_or_else(|| FmuError::Model("a null or non-UTF-8 string".into()))?;
            f.instance.set_string(*r, s)?;
        }
        Ok(())
    })
}

/// What these FMUs do not offer (their capability flags say so): `fmi2Error`, logged.
fn unsupported(c: Component, what: &'static str) -> Status {
    call(c, what, |_| {
        Err(FmuError::Model(
            "not supported by this FMU (see its capability flags)".into(),
        ))
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetFMUstate(c: Component, _s: *mut *mut c_void) -> Status {
    unsupported(c, "fmi2GetFMUstate")
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetFMUstate(c: Component, _s: *mut c_void) -> Status {
    unsupported(c, "fmi2SetFMUstate")
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2FreeFMUstate(c: Component, _s: *mut *mut c_void) -> Status {
    unsupported(c, "fmi2FreeFMUstate")
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: Component,
    _s: *mut c_void,
    _size: *mut usize,
) -> Status {
    unsupported(c, "fmi2SerializedFMUstateSize")
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: Component,
    _s: *mut c_void,
    _bytes: *mut u8,
    _size: usize,
) -> Status {
    unsupported(c, "fmi2SerializeFMUstate")
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: Component,
    _bytes: *const u8,
    _size: usize,
    _s: *mut *mut c_void,
) -> Status {
    unsupported(c, "fmi2DeSerializeFMUstate")
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: Component,
    _unknown: *const u32,
    _n_unknown: usize,
    _known: *const u32,
    _n_known: usize,
    _dv_known: *const f64,
    _dv_unknown: *mut f64,
) -> Status {
    unsupported(c, "fmi2GetDirectionalDerivative")
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: Component,
    _vr: *const u32,
    _n: usize,
    _order: *const c_int,
    _v: *const f64,
) -> Status {
    unsupported(c, "fmi2SetRealInputDerivatives")
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: Component,
    _vr: *const u32,
    _n: usize,
    _order: *const c_int,
    _v: *mut f64,
) -> Status {
    unsupported(c, "fmi2GetRealOutputDerivatives")
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2CancelStep(c: Component) -> Status {
    unsupported(c, "fmi2CancelStep")
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetStatus(c: Component, _kind: c_int, _v: *mut c_int) -> Status {
    unsupported(c, "fmi2GetStatus")
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetRealStatus(c: Component, _kind: c_int, _v: *mut f64) -> Status {
    unsupported(c, "fmi2GetRealStatus")
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetIntegerStatus(
    c: Component,
    _kind: c_int,
    _v: *mut c_int,
) -> Status {
    unsupported(c, "fmi2GetIntegerStatus")
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetBooleanStatus(
    c: Component,
    _kind: c_int,
    _v: *mut c_int,
) -> Status {
    unsupported(c, "fmi2GetBooleanStatus")
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetStringStatus(c: Component, _kind: c_int, _v: *mut Str) -> Status {
    unsupported(c, "fmi2GetStringStatus")
}

#[cfg(test)]
mod tests {
    use super::path_of_uri;
    use std::path::PathBuf;

    #[test]
    fn resource_uris_are_paths() {
        let p = |s| path_of_uri(s);
        assert_eq!(
            p("file:///tmp/a%20b/resources"),
            Some(PathBuf::from("/tmp/a b/resources"))
        );
        assert_eq!(p("file:/tmp/r/"), Some(PathBuf::from("/tmp/r/")));
        assert_eq!(p("file://localhost/tmp/r"), Some(PathBuf::from("/tmp/r")));
        assert_eq!(p("http://x/r"), None);
    }
}

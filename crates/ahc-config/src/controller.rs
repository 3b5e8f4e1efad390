//! `controllers/<name>.toml` → [`NamedController`]: the file's loops into `Cascade` configurations,
//! then validated by `ahc-control` (domains, one period, the ESO's discrete stability).

use crate::{ConfigError, FieldError, parse_file, raw};
use ahc_control::{
    AdrcConfig, Cascade, Compensation, Controller, PidConfig, Shaping, StabilityPolicy,
    bandwidth_gains,
};
use std::path::Path;

/// A controller as configured: its validated form and what the file says about it.
#[derive(Debug, Clone)]
pub struct NamedController {
    pub name: String,
    pub description: String,
    pub controller: Controller,
}

/// Loads and validates a controller file. An ADRC whose discrete ESO is unstable is refused unless
/// `policy` is [`StabilityPolicy::Allow`].
pub fn load_controller(
    file: &Path,
    policy: StabilityPolicy,
) -> Result<NamedController, ConfigError> {
    let r: raw::ControllerFile = parse_file(file)?;
    let name = file
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("controller")
        .to_string();
    let built = match &r {
        raw::ControllerFile::Adrc(a) => Cascade::<AdrcConfig>::try_from(a)
            .and_then(|cfg| Ok(Controller::adrc(&cfg, policy)?))
            .map(|c| (a.description.clone(), c)),
        raw::ControllerFile::Pid(p) => Cascade::<PidConfig>::try_from(p)
            .and_then(|cfg| Ok(Controller::pid(&cfg)?))
            .map(|c| (p.description.clone(), c)),
    };
    let (description, controller) = built.map_err(|e| e.in_file(file))?;
    Ok(NamedController {
        name,
        description,
        controller,
    })
}

/// The period every loop runs at, s.
fn period(h: f64) -> Result<f64, FieldError> {
    if h.is_finite() && h > 0.0 {
        Ok(h)
    } else {
        Err(FieldError::new(
            "h",
            format!("must be a finite number > 0 (got {h})"),
        ))
    }
}

/// The three loops of a file, each converted by `f`, an error keyed by its loop.
fn loops<L, C>(
    outer: &L,
    middle: &L,
    inner: &L,
    mut f: impl FnMut(&L) -> Result<C, FieldError>,
) -> Result<Cascade<C>, FieldError> {
    let raw = Cascade {
        outer,
        middle,
        inner,
    };
    raw.try_map(|l| f(l))
        .map_err(|(loop_name, e)| e.under(loop_name))
}

impl TryFrom<&raw::AdrcFile> for Cascade<AdrcConfig> {
    type Error = FieldError;
    fn try_from(a: &raw::AdrcFile) -> Result<Self, FieldError> {
        let h = period(a.h)?;
        let compensation = match a.compensation {
            raw::CompensationKind::Han => Compensation::Han,
            raw::CompensationKind::Printed => Compensation::Printed,
        };
        loops(&a.outer, &a.middle, &a.inner, |l| {
            adrc_loop(l, h, compensation)
        })
    }
}

/// One ADRC loop; the ESO's gains either from its bandwidth (eq. 18) or given.
fn adrc_loop(
    l: &raw::AdrcLoop,
    h: f64,
    compensation: Compensation,
) -> Result<AdrcConfig, FieldError> {
    let (alpha1, alpha2) = (l.alpha1.unwrap_or(0.5), l.alpha2.unwrap_or(0.25));
    let (beta01, beta02, beta03) = match (l.eso_bandwidth, l.beta01, l.beta02, l.beta03) {
        (Some(w), None, None, None) => {
            bandwidth_gains(w, l.delta, alpha1, alpha2, l.fal_corrected.unwrap_or(true))
        }
        (None, Some(a), Some(b), Some(c)) => (a, b, c),
        _ => {
            return Err(FieldError::new(
                "eso_bandwidth",
                "give either eso_bandwidth (eq. 18) or all of beta01, beta02, beta03",
            ));
        }
    };
    Ok(AdrcConfig {
        h,
        td_r: l.td_r,
        td_h0: l.td_h0.unwrap_or(h),
        beta01,
        beta02,
        beta03,
        alpha1,
        alpha2,
        delta: l.delta,
        b0: l.b0,
        nlsef_r: l.nlsef_r,
        h1: l.h1,
        c: l.c,
        limit: l.limit,
        compensation,
        shaping: Shaping {
            predict_s: l.predict_s,
            ff: l.ff,
        },
    })
}

impl TryFrom<&raw::PidFile> for Cascade<PidConfig> {
    type Error = FieldError;
    fn try_from(p: &raw::PidFile) -> Result<Self, FieldError> {
        let h = period(p.h)?;
        loops(&p.outer, &p.middle, &p.inner, |l| {
            Ok(PidConfig {
                h,
                kp: l.kp,
                ki: l.ki,
                kd: l.kd,
                tf: l.tf,
                limit: l.limit,
                shaping: Shaping {
                    predict_s: l.predict_s,
                    ff: l.kff,
                },
            })
        })
    }
}

//! `[mru]` of a run file, validated into the settings of mru-feeder's signal path.

use crate::field::positive;
use crate::{ConfigError, FieldError, invalid, raw};
use ahc_heave::{HeaveConfig, HeaveSpec, Recording, Scale};
use ahc_mru::chain::{EstimatorConfig, ReceiverConfig};
use ahc_mru::estimate::KalmanConfig;
use ahc_mru::model::{HeaveFilterConfig, ModelFormat, MruModelConfig};
use ahc_mru::signal::{Conditioning, Format, Limits, ResampleConfig};
use ahc_mru::waves::WavesConfig;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Where the telegrams come from.
#[derive(Debug, Clone)]
pub enum MruSource {
    /// Datagrams received on this address (one or several telegrams each).
    Udp(SocketAddr),
    /// A recording, decoded at load, replayed by its own time stamps (at the recorded rate in
    /// realtime, tick by tick in lockstep).
    File {
        path: PathBuf,
        replay: Arc<ahc_mru::Replay>,
    },
    /// Lines on the launcher's standard input (a serial line through `socat`, a pipe).
    Stdin,
}

/// The validated `[mru]` section.
#[derive(Debug, Clone)]
pub struct MruConfig {
    pub source: MruSource,
    pub format: Format,
    pub conditioning: Conditioning,
    pub limits: Limits,
    /// The low-pass path's settings (used when `estimator` is `Lowpass`).
    pub resample: ResampleConfig,
    /// The estimator that turns the fixes into a 1 kHz signal (default: the Kalman filter).
    pub estimator: EstimatorConfig,
    /// Bad input is logged at most once per kind in this interval, s.
    pub log_interval_s: f64,
    /// Where a live unit is mounted and where the sheave is (`mounting_m`, `sheave_m`): the
    /// receiver takes the unit's heave to the sheave with the unit's roll and pitch. `None`: the
    /// unit's heave is used where it is (a unit set to report at the sheave itself).
    pub lever_arm: Option<ahc_heave::source::ReceiverLeverArm>,
}

impl MruConfig {
    /// The documented defaults of every optional key (what `[mru]` with only `source` and
    /// `format` means).
    pub const DEFAULT_LIMITS: Limits = Limits::DEFAULT;
    pub const DEFAULT_RESAMPLE: ResampleConfig = ResampleConfig {
        tick_s: 0.001,
        holdback_s: 0.06,
        cutoff_hz: 2.0,
        lead_s: 0.0,
        degraded_after_s: 0.15,
        timeout_s: 0.5,
    };
}

impl MruConfig {
    /// The receiving software's settings (what `ahc_mru::chain` builds its intake and estimator
    /// from).
    pub fn receiver(&self) -> ReceiverConfig {
        ReceiverConfig {
            format: self.format,
            limits: self.limits,
            conditioning: self.conditioning,
            estimator: self.estimator,
        }
    }
}

/// `[mru]`: where the telegrams come from (a recording read here), their conditioning, the
/// receiver's limits and resampling, and the estimator.
pub(crate) fn load_mru(file: &Path, m: &raw::Mru, tick_s: f64) -> Result<MruConfig, ConfigError> {
    let in_file = |e: FieldError| e.under("mru").in_file(file);
    let format = match m.format {
        raw::MruFormat::Tss1 => Format::Tss1,
        raw::MruFormat::Nmea => Format::Nmea,
        raw::MruFormat::Auto => Format::Auto,
    };
    if m.scale.is_some_and(|s| s < 0.0) {
        return Err(in_file(FieldError::new(
            "scale",
            "must be > 0; use invert = true to flip the sign",
        )));
    }
    let mut scale = or_default("scale", m.scale, 1.0).map_err(in_file)?;
    let source = match m.source {
        raw::MruSource::Udp => udp(m).map_err(in_file)?,
        raw::MruSource::Stdin => stdin(m).map_err(in_file)?,
        raw::MruSource::File => {
            let (source, rescale) = replay(file, m, format)?;
            scale = rescale.unwrap_or(scale);
            source
        }
    };
    let resample = resample(m, tick_s).map_err(in_file)?;
    let unit = KalmanConfig {
        latency_s: m.latency_s.unwrap_or(0.0),
        jerk_psd: m.jerk_psd.unwrap_or(KalmanConfig::DEFAULT.jerk_psd),
        heave_noise_m: m
            .heave_noise_m
            .unwrap_or(KalmanConfig::DEFAULT.heave_noise_m),
        acc_noise_m_s2: m
            .acc_noise_m_s2
            .unwrap_or(KalmanConfig::DEFAULT.acc_noise_m_s2),
        ..KalmanConfig::DEFAULT
    };
    Ok(MruConfig {
        format,
        conditioning: conditioning(m, scale).map_err(in_file)?,
        limits: limits(m, resample.timeout_s).map_err(in_file)?,
        resample,
        estimator: estimator_config(file, "mru", m.estimator, unit, resample)?,
        log_interval_s: or_default("log_interval_s", m.log_interval_s, 5.0).map_err(in_file)?,
        lever_arm: lever_arm(m, &source).map_err(in_file)?,
        source,
    })
}

/// `mounting_m` and `sheave_m`, both or neither: a live unit's lever arm to the sheave.
fn lever_arm(
    m: &raw::Mru,
    source: &MruSource,
) -> Result<Option<ahc_heave::source::ReceiverLeverArm>, FieldError> {
    let point = |key: &str, [x_m, y_m, z_m]: [f64; 3]| {
        if [x_m, y_m, z_m]
            .iter()
            .all(|c| c.is_finite() && c.abs() <= 500.0)
        {
            Ok(ahc_heave::vessel::Point { x_m, y_m, z_m })
        } else {
            Err(FieldError::new(key, "three coordinates within ±500 m"))
        }
    };
    match (m.mounting_m, m.sheave_m) {
        (None, None) => Ok(None),
        (Some(_), None) => Err(FieldError::new(
            "sheave_m",
            "missing: give it with mounting_m",
        )),
        (None, Some(_)) => Err(FieldError::new(
            "mounting_m",
            "missing: give it with sheave_m",
        )),
        (Some(_), Some(_)) if matches!(source, MruSource::File { .. }) => Err(FieldError::new(
            "sheave_m",
            "a recording's truth is the heave where its unit was mounted (the simulated load \
             moves with it): the lever arm is taken for a live unit (udp, stdin) only",
        )),
        (Some(a), Some(b)) => Ok(Some(ahc_heave::source::ReceiverLeverArm {
            mru: point("mounting_m", a)?,
            sheave: point("sheave_m", b)?,
            slews: Vec::new(),
        })),
    }
}

/// `v`, or `default` when absent, if it is finite and > 0.
fn or_default(key: &str, v: Option<f64>, default: f64) -> Result<f64, FieldError> {
    positive(key, v.unwrap_or(default))
}

/// A key that the source does not use, refused rather than ignored.
fn not_for(key: &str, given: bool, source: &str) -> Result<(), FieldError> {
    if given {
        Err(FieldError::new(
            key,
            format!("does not apply to source = \"{source}\""),
        ))
    } else {
        Ok(())
    }
}

fn udp(m: &raw::Mru) -> Result<MruSource, FieldError> {
    not_for("file", m.file.is_some(), "udp")?;
    not_for("rate_hz", m.rate_hz.is_some(), "udp")?;
    not_for("target_max_m", m.target_max_m.is_some(), "udp")?;
    let b = m
        .bind
        .as_deref()
        .ok_or_else(|| FieldError::new("bind", "missing: the address:port to listen on"))?;
    let addr: SocketAddr = b.parse().map_err(|_| {
        FieldError::new(
            "bind",
            format!("'{b}' is not address:port (e.g. 0.0.0.0:5602)"),
        )
    })?;
    Ok(MruSource::Udp(addr))
}

fn stdin(m: &raw::Mru) -> Result<MruSource, FieldError> {
    not_for("file", m.file.is_some(), "stdin")?;
    not_for("bind", m.bind.is_some(), "stdin")?;
    not_for("rate_hz", m.rate_hz.is_some(), "stdin")?;
    not_for("target_max_m", m.target_max_m.is_some(), "stdin")?;
    Ok(MruSource::Stdin)
}

/// A recording to replay, decoded here (relative to the run file's folder); with
/// `target_max_m`, the scale that makes its largest heave that.
fn replay(
    file: &Path,
    m: &raw::Mru,
    format: Format,
) -> Result<(MruSource, Option<f64>), ConfigError> {
    let in_file = |e: FieldError| e.under("mru").in_file(file);
    not_for("bind", m.bind.is_some(), "file").map_err(in_file)?;
    let f = m
        .file
        .as_deref()
        .ok_or_else(|| in_file(FieldError::new("file", "missing: the recording to replay")))?;
    let path = file.parent().unwrap_or(Path::new(".")).join(f);
    let unreadable =
        |e: String| in_file(FieldError::new("file", format!("{}: {e}", path.display())));
    let text = std::fs::read_to_string(&path).map_err(|e| unreadable(e.to_string()))?;
    let rate = or_default("rate_hz", m.rate_hz, 10.0).map_err(in_file)?;
    let replay =
        ahc_mru::prepare_replay(&text, format, rate).map_err(|e| unreadable(e.to_string()))?;
    let scale = match m.target_max_m {
        None => None,
        Some(_) if m.scale.is_some() => {
            return Err(in_file(FieldError::new(
                "target_max_m",
                "give scale or target_max_m, not both",
            )));
        }
        Some(_) if replay.peak_m <= 0.0 => {
            return Err(in_file(FieldError::new(
                "target_max_m",
                "the record's heave is zero throughout",
            )));
        }
        Some(t) => Some(positive("target_max_m", t).map_err(in_file)? / replay.peak_m),
    };
    let source = MruSource::File {
        path,
        replay: Arc::new(replay),
    };
    Ok((source, scale))
}

fn conditioning(m: &raw::Mru, scale: f64) -> Result<Conditioning, FieldError> {
    let offset_m = m.offset_m.unwrap_or(0.0);
    if !offset_m.is_finite() || offset_m.abs() > ahc_mru::MAX_HEAVE_M {
        return Err(FieldError::new(
            "offset_m",
            "must be a finite number of metres within ±50",
        ));
    }
    Ok(Conditioning {
        scale,
        invert: m.invert.unwrap_or(false),
        offset_m,
    })
}

/// The low-pass path's settings, checked against each other and the tick.
fn resample(m: &raw::Mru, tick_s: f64) -> Result<ResampleConfig, FieldError> {
    let d = MruConfig::DEFAULT_RESAMPLE;
    let r = ResampleConfig {
        tick_s,
        holdback_s: or_default("holdback_s", m.holdback_s, d.holdback_s)?,
        cutoff_hz: or_default("cutoff_hz", m.cutoff_hz, d.cutoff_hz)?,
        lead_s: m.lead_s.unwrap_or(0.0),
        degraded_after_s: or_default("degraded_after_s", m.degraded_after_s, d.degraded_after_s)?,
        timeout_s: or_default("timeout_s", m.timeout_s, d.timeout_s)?,
    };
    if r.cutoff_hz >= 0.1 / tick_s {
        return Err(FieldError::new(
            "cutoff_hz",
            format!(
                "must be below a tenth of the tick rate ({} Hz)",
                0.1 / tick_s
            ),
        ));
    }
    if !(r.lead_s.is_finite() && r.lead_s >= 0.0 && r.lead_s <= r.holdback_s + r.filter_delay_s()) {
        return Err(FieldError::new(
            "lead_s",
            "must be ≥ 0 and at most the chain's delay",
        ));
    }
    if r.degraded_after_s >= r.timeout_s {
        return Err(FieldError::new(
            "degraded_after_s",
            format!("must be shorter than timeout_s ({} s)", r.timeout_s),
        ));
    }
    Ok(r)
}

/// What the receiver accepts of a fix; a lost unit is taken back after `reacquire_s`.
fn limits(m: &raw::Mru, reacquire_s: f64) -> Result<Limits, FieldError> {
    let d = MruConfig::DEFAULT_LIMITS;
    Ok(Limits {
        max_heave_m: or_default("heave_range_m", m.heave_range_m, d.max_heave_m)?,
        max_rate_m_s: or_default("max_rate_m_s", m.max_rate_m_s, d.max_rate_m_s)?,
        max_acc_m_s2: or_default("max_acc_m_s2", m.max_acc_m_s2, d.max_acc_m_s2)?,
        margin_m: or_default("margin_m", m.margin_m, d.margin_m)?,
        min_interval_s: or_default("min_interval_s", m.min_interval_s, d.min_interval_s)?,
        reacquire_s,
    })
}

/// The estimator of a signal path: `estimator` (default `kalman`) with its settings; `lowpass`
/// takes `resample` as it is.
pub(crate) fn estimator_config(
    file: &Path,
    table: &str,
    kind: Option<raw::EstimatorKind>,
    unit: KalmanConfig,
    resample: ResampleConfig,
) -> Result<EstimatorConfig, ConfigError> {
    let key = |k: &str| format!("{table}.{k}");
    let check = |k: &str, v: f64, ok: bool, what: &str| {
        if v.is_finite() && ok {
            Ok(())
        } else {
            Err(invalid(file, key(k), format!("must be {what} (got {v})")))
        }
    };
    check(
        "latency_s",
        unit.latency_s,
        (0.0..=1.0).contains(&unit.latency_s),
        "in [0, 1] s",
    )?;
    check(
        "jerk_psd",
        unit.jerk_psd,
        unit.jerk_psd > 0.0 && unit.jerk_psd <= 1e4,
        "in (0, 1e4] m²/s⁵",
    )?;
    check(
        "heave_noise_m",
        unit.heave_noise_m,
        (0.0..=1.0).contains(&unit.heave_noise_m),
        "in [0, 1] m",
    )?;
    check(
        "acc_noise_m_s2",
        unit.acc_noise_m_s2,
        (0.0..=10.0).contains(&unit.acc_noise_m_s2),
        "in [0, 10] m/s²",
    )?;
    Ok(match kind.unwrap_or(raw::EstimatorKind::Kalman) {
        raw::EstimatorKind::Kalman => EstimatorConfig::Kalman(KalmanConfig {
            degraded_after_s: resample.degraded_after_s,
            timeout_s: resample.timeout_s,
            ..unit
        }),
        raw::EstimatorKind::Lowpass => EstimatorConfig::Lowpass(resample),
        raw::EstimatorKind::Oscillators => EstimatorConfig::Oscillators(
            KalmanConfig {
                degraded_after_s: resample.degraded_after_s,
                timeout_s: resample.timeout_s,
                ..unit
            },
            WavesConfig::DEFAULT,
        ),
    })
}

/// `[mru_model]` of a scenario, validated: the modelled unit and the receiver set up for it (the
/// estimator is told the unit's latency and noise, as its data sheet would).
pub(crate) fn load_mru_model(
    file: &Path,
    m: &raw::MruModel,
    tick_s: f64,
) -> Result<(MruModelConfig, ReceiverConfig), ConfigError> {
    let key = |k: &str| format!("mru_model.{k}");
    let range = |k: &str, v: f64, lo: f64, hi: f64| {
        if v.is_finite() && v >= lo && v <= hi {
            Ok(v)
        } else {
            Err(invalid(
                file,
                key(k),
                format!("must be in [{lo}, {hi}] (got {v})"),
            ))
        }
    };
    range("rate_hz", m.rate_hz, 0.1, 1000.0)?;
    let model = MruModelConfig {
        format: match m.format {
            raw::MruModelFormat::Tss1 => ModelFormat::Tss1,
            raw::MruModelFormat::Nmea => ModelFormat::Nmea,
        },
        rate_hz: m.rate_hz,
        latency_s: range("latency_s", m.latency_s, 0.0, 0.25)?,
        heave_noise_m: range("heave_noise_m", m.heave_noise_m, 0.0, 1.0)?,
        acc_noise_m_s2: range("acc_noise_m_s2", m.acc_noise_m_s2, 0.0, 10.0)?,
        bias_m: range("bias_m", m.bias_m, 0.0, 1.0)?,
        bias_tau_s: range("bias_tau_s", m.bias_tau_s.unwrap_or(60.0), 1.0, 1e5)?,
        heave_filter: heave_filter(m).map_err(|e| invalid(file, key(&e.key), e.reason))?,
        drop_prob: range("drop_prob", m.drop_prob, 0.0, 0.5)?,
        burst_len: m.burst_len.unwrap_or(1).clamp(1, 1000),
        bit_error_rate: range("bit_error_rate", m.bit_error_rate, 0.0, 0.01)?,
        seed: m.seed,
    };
    // The receiver: the validator's defaults; a low-pass path holds back at least one interval.
    let period = 1.0 / m.rate_hz;
    let d = MruConfig::DEFAULT_RESAMPLE;
    let resample = ResampleConfig {
        tick_s,
        holdback_s: d.holdback_s.max(1.1 * period),
        degraded_after_s: d.degraded_after_s.max(1.5 * period),
        timeout_s: d.timeout_s.max(3.0 * period),
        ..d
    };
    let unit = KalmanConfig {
        latency_s: model.latency_s,
        jerk_psd: m.jerk_psd.unwrap_or(KalmanConfig::DEFAULT.jerk_psd),
        // A noiseless model still sends 1 cm steps: the filter adds the quantisation itself.
        heave_noise_m: model.heave_noise_m,
        acc_noise_m_s2: match model.format {
            ModelFormat::Tss1 => model.acc_noise_m_s2.max(1e-3),
            ModelFormat::Nmea => 0.0,
        },
        ..KalmanConfig::DEFAULT
    };
    let estimator = estimator_config(file, "mru_model", m.estimator, unit, resample)?;
    let receiver = ReceiverConfig {
        format: match model.format {
            ModelFormat::Tss1 => Format::Tss1,
            ModelFormat::Nmea => Format::Nmea,
        },
        limits: Limits {
            reacquire_s: resample.timeout_s,
            ..MruConfig::DEFAULT_LIMITS
        },
        conditioning: Conditioning::IDENTITY,
        estimator,
    };
    Ok((model, receiver))
}

/// `heave_filter_period_s` and `heave_filter_order` of `[mru_model]`, validated.
fn heave_filter(m: &raw::MruModel) -> Result<Option<HeaveFilterConfig>, FieldError> {
    let order = m.heave_filter_order.unwrap_or(2);
    if ![1, 2, 4].contains(&order) {
        return Err(FieldError::new("heave_filter_order", "must be 1, 2 or 4"));
    }
    match m.heave_filter_period_s {
        None if m.heave_filter_order.is_some() => Err(FieldError::new(
            "heave_filter_order",
            "needs heave_filter_period_s (the filter's corner period)",
        )),
        None => Ok(None),
        Some(p) if p.is_finite() && (1.0..=1000.0).contains(&p) => {
            Ok(Some(HeaveFilterConfig { period_s: p, order }))
        }
        Some(_) => Err(FieldError::new(
            "heave_filter_period_s",
            "must be in [1, 1000] s",
        )),
    }
}

/// The true heave of a run whose telegrams come from a recording: the spline through the record's
/// accepted fixes ([`ahc_mru::truth_points`]). `Ok(None)` when the record does not cover the run
/// (the group then has no truth, as with a live unit); an error, naming the record and the time,
/// when those fixes accelerate as no vessel does ([`ahc_heave::MAX_VESSEL_ACC_M_S2`]).
pub(crate) fn record_truth(
    file: &Path,
    cfg: &MruConfig,
    tick_s: f64,
    duration_s: f64,
) -> Result<Option<HeaveConfig>, ConfigError> {
    let MruSource::File { replay, path } = &cfg.source else {
        return Ok(None);
    };
    let counters = Arc::new(ahc_mru::intake::Counters::new());
    let mut intake =
        ahc_mru::intake::Intake::new(cfg.format, cfg.limits, cfg.conditioning, counters);
    let Some((t_s, heave_m)) =
        ahc_mru::truth_points(replay, &mut intake, cfg.estimator.latency_s())
    else {
        return Ok(None);
    };
    let truth = HeaveConfig {
        spec: HeaveSpec::Recorded(Recording {
            t_s,
            heave_m,
            skipped: Default::default(),
        }),
        scale: Scale::Factor(1.0),
        fade_in_s: 0.0,
        tick_s,
        duration_s,
    };
    match ahc_heave::HeaveGenerator::new(&truth) {
        Ok(_) => Ok(Some(truth)),
        Err(e @ ahc_heave::HeaveError::Implausible { .. }) => Err(FieldError::new(
            "mru.file",
            format!("{}, its accepted fixes: {}", path.display(), e.reason()),
        )
        .in_file(file)),
        Err(_) => Ok(None),
    }
}

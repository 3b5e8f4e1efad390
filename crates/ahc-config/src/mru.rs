//! `[mru]` of a run file, validated into the settings of mru-feeder's signal path.

use crate::{ConfigError, invalid, raw};
use ahc_heave::{HeaveConfig, HeaveSpec, Recording, Scale};
use ahc_mru::chain::{EstimatorConfig, ReceiverConfig};
use ahc_mru::estimate::KalmanConfig;
use ahc_mru::model::{ModelFormat, MruModelConfig};
use ahc_mru::signal::{Conditioning, Format, Limits, ResampleConfig};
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

pub(crate) fn load_mru(
    file: &Path,
    m: &raw::Mru,
    tick_s: f64,
    live: &mut bool,
) -> Result<MruConfig, ConfigError> {
    let key = |k: &str| format!("mru.{k}");
    let pos = |k: &str, v: Option<f64>, default: f64| -> Result<f64, ConfigError> {
        let x = v.unwrap_or(default);
        if x.is_finite() && x > 0.0 {
            Ok(x)
        } else {
            Err(invalid(
                file,
                key(k),
                format!("must be a finite number > 0 (got {x})"),
            ))
        }
    };
    let not_for = |k: &str, v: bool, src: &str| -> Result<(), ConfigError> {
        if v {
            Err(invalid(
                file,
                key(k),
                format!("does not apply to source = \"{src}\""),
            ))
        } else {
            Ok(())
        }
    };
    let format = match m.format {
        raw::MruFormat::Tss1 => Format::Tss1,
        raw::MruFormat::Nmea => Format::Nmea,
        raw::MruFormat::Auto => Format::Auto,
    };
    let mut scale = pos("scale", m.scale.map(f64::abs), 1.0)?;
    if m.scale.is_some_and(|s| s < 0.0) {
        return Err(invalid(
            file,
            key("scale"),
            "must be > 0; use invert = true to flip the sign",
        ));
    }
    let source = match m.source {
        raw::MruSource::Udp => {
            not_for("file", m.file.is_some(), "udp")?;
            not_for("rate_hz", m.rate_hz.is_some(), "udp")?;
            not_for("target_max_m", m.target_max_m.is_some(), "udp")?;
            let b = m.bind.as_deref().ok_or_else(|| {
                invalid(file, key("bind"), "missing: the address:port to listen on")
            })?;
            let addr: SocketAddr = b.parse().map_err(|_| {
                invalid(
                    file,
                    key("bind"),
                    format!("'{b}' is not address:port (e.g. 0.0.0.0:5602)"),
                )
            })?;
            *live = true;
            MruSource::Udp(addr)
        }
        raw::MruSource::Stdin => {
            not_for("file", m.file.is_some(), "stdin")?;
            not_for("bind", m.bind.is_some(), "stdin")?;
            not_for("rate_hz", m.rate_hz.is_some(), "stdin")?;
            not_for("target_max_m", m.target_max_m.is_some(), "stdin")?;
            *live = true;
            MruSource::Stdin
        }
        raw::MruSource::File => {
            not_for("bind", m.bind.is_some(), "file")?;
            let f = m
                .file
                .as_deref()
                .ok_or_else(|| invalid(file, key("file"), "missing: the recording to replay"))?;
            let path = file.parent().unwrap_or(Path::new(".")).join(f);
            let text = std::fs::read_to_string(&path)
                .map_err(|e| invalid(file, key("file"), format!("{}: {e}", path.display())))?;
            let rate = pos("rate_hz", m.rate_hz, 10.0)?;
            let replay = ahc_mru::prepare_replay(&text, format, rate)
                .map_err(|e| invalid(file, key("file"), format!("{}: {e}", path.display())))?;
            if let Some(t) = m.target_max_m {
                if m.scale.is_some() {
                    return Err(invalid(
                        file,
                        key("target_max_m"),
                        "give scale or target_max_m, not both",
                    ));
                }
                let t = pos("target_max_m", Some(t), 1.0)?;
                if replay.peak_m <= 0.0 {
                    return Err(invalid(
                        file,
                        key("target_max_m"),
                        "the record's heave is zero throughout",
                    ));
                }
                scale = t / replay.peak_m;
            }
            MruSource::File {
                path,
                replay: Arc::new(replay),
            }
        }
    };
    let offset_m = m.offset_m.unwrap_or(0.0);
    if !offset_m.is_finite() || offset_m.abs() > ahc_mru::MAX_HEAVE_M {
        return Err(invalid(
            file,
            key("offset_m"),
            "must be a finite number of metres within ±50",
        ));
    }
    let d = MruConfig::DEFAULT_RESAMPLE;
    let resample = ResampleConfig {
        tick_s,
        holdback_s: pos("holdback_s", m.holdback_s, d.holdback_s)?,
        cutoff_hz: pos("cutoff_hz", m.cutoff_hz, d.cutoff_hz)?,
        lead_s: m.lead_s.unwrap_or(0.0),
        degraded_after_s: pos("degraded_after_s", m.degraded_after_s, d.degraded_after_s)?,
        timeout_s: pos("timeout_s", m.timeout_s, d.timeout_s)?,
    };
    if resample.cutoff_hz >= 0.1 / tick_s {
        return Err(invalid(
            file,
            key("cutoff_hz"),
            format!(
                "must be below a tenth of the tick rate ({} Hz)",
                0.1 / tick_s
            ),
        ));
    }
    if !(resample.lead_s.is_finite()
        && resample.lead_s >= 0.0
        && resample.lead_s <= resample.holdback_s + resample.filter_delay_s())
    {
        return Err(invalid(
            file,
            key("lead_s"),
            "must be ≥ 0 and at most the chain's delay",
        ));
    }
    if resample.degraded_after_s >= resample.timeout_s {
        return Err(invalid(
            file,
            key("degraded_after_s"),
            format!("must be shorter than timeout_s ({} s)", resample.timeout_s),
        ));
    }
    let dl = MruConfig::DEFAULT_LIMITS;
    let limits = Limits {
        max_rate_m_s: pos("max_rate_m_s", m.max_rate_m_s, dl.max_rate_m_s)?,
        max_acc_m_s2: pos("max_acc_m_s2", m.max_acc_m_s2, dl.max_acc_m_s2)?,
        margin_m: pos("margin_m", m.margin_m, dl.margin_m)?,
        min_interval_s: pos("min_interval_s", m.min_interval_s, dl.min_interval_s)?,
        reacquire_s: resample.timeout_s,
    };
    Ok(MruConfig {
        source,
        format,
        conditioning: Conditioning {
            scale,
            invert: m.invert.unwrap_or(false),
            offset_m,
        },
        limits,
        resample,
        estimator: estimator_config(
            file,
            "mru",
            m.estimator,
            KalmanConfig {
                latency_s: m.latency_s.unwrap_or(0.0),
                jerk_psd: m.jerk_psd.unwrap_or(KalmanConfig::DEFAULT.jerk_psd),
                heave_noise_m: m
                    .heave_noise_m
                    .unwrap_or(KalmanConfig::DEFAULT.heave_noise_m),
                acc_noise_m_s2: m
                    .acc_noise_m_s2
                    .unwrap_or(KalmanConfig::DEFAULT.acc_noise_m_s2),
                ..KalmanConfig::DEFAULT
            },
            resample,
        )?,
        log_interval_s: pos("log_interval_s", m.log_interval_s, 5.0)?,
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
        drop_prob: range("drop_prob", m.drop_prob, 0.0, 0.5)?,
        burst_len: m.burst_len.unwrap_or(1).clamp(1, 1000),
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

/// The true heave of a run whose telegrams come from a recording: the spline through the record's
/// accepted fixes ([`ahc_mru::truth_points`]). `None` when the record does not cover the run (the
/// group then has no truth, as with a live unit).
pub(crate) fn record_truth(cfg: &MruConfig, tick_s: f64, duration_s: f64) -> Option<HeaveConfig> {
    let MruSource::File { replay, .. } = &cfg.source else {
        return None;
    };
    let counters = Arc::new(ahc_mru::intake::Counters::new());
    let mut intake =
        ahc_mru::intake::Intake::new(cfg.format, cfg.limits, cfg.conditioning, counters);
    let (t_s, heave_m) = ahc_mru::truth_points(replay, &mut intake, cfg.estimator.latency_s())?;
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
    ahc_heave::HeaveGenerator::new(&truth).ok().map(|_| truth)
}

//! The configuration files as they are written: serde structs, unknown keys refused. Units are
//! those of the validated types (SI unless the key's comment says otherwise).

use crate::Mode;
use serde::{Deserialize, Serialize};

/// `plant.toml`. Keys are the symbols of the paper.
#[derive(Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Plant {
    /// m³/rev
    pub d_max: f64,
    /// rev/min
    pub n_max: f64,
    pub i_jt: f64,
    /// m
    pub r: f64,
    /// Pa
    pub p_s: f64,
    /// kg·m²
    pub j_er: f64,
    /// N·m·s/rad
    pub b_er: f64,
    /// m²
    pub a_g: f64,
    /// m
    pub x_gmax: f64,
    /// kg
    pub m_g: f64,
    /// N·s/m
    pub b_g: f64,
    /// N/m
    pub k_g: f64,
    /// N
    pub f_fg: f64,
    /// m³
    pub v_t: f64,
    /// Pa
    pub beta_e: f64,
    /// m³/(s·Pa)
    pub c_t: f64,
    /// m³/(s·A)
    pub k_v: f64,
    /// A
    pub i_max: f64,
    /// kg
    pub m_eq: f64,
    /// N/m
    pub k_l: f64,
    /// N·s/m
    pub c_l: f64,
    /// m
    pub rope_length: f64,
    /// m/s²
    pub g: f64,
    /// s, from the request to the brake gripping (not given: 0.15).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub brake_delay: Option<f64>,
    /// N·m at the motor shaft (not given: 150).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub brake_torque: Option<f64>,
    /// N: the winch envelope's slack-rope limit (not given: 10 % of m g).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub t_min: Option<f64>,
    /// N: its overload limit (not given: 30 kN).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub t_max: Option<f64>,
    /// m: the compensation window either side of the set-point (not given: 4 m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub window: Option<f64>,
    pub valve: Valve,
    /// The rope as a material (issue 30; not given: the paper's spring `k_l`, `c_l`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rope: Option<Rope>,
    /// The load in water (not given: in air).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub water: Option<Water>,
    /// A seabed to land on (not given: none; needs `[water]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seabed: Option<Seabed>,
}

/// `[seabed]` of `plant.toml` (`ahc_plant::Seabed`).
#[derive(Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Seabed {
    /// m below the sheave
    pub depth: f64,
    /// N/m
    pub stiffness: f64,
    /// N·s/m
    pub damping: f64,
}

/// `[rope]` of `plant.toml` (`ahc_plant::Rope`).
#[derive(Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Rope {
    /// N
    pub ea: f64,
    pub damping_ratio: f64,
    /// kg/m in air
    pub mass_per_m: f64,
    /// N/m in water
    pub weight_per_m: f64,
    /// m
    pub on_drum: f64,
}

/// `[water]` of `plant.toml` (`ahc_plant::Water`).
#[derive(Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Water {
    /// kg/m³
    pub rho: f64,
    /// m³
    pub volume: f64,
    pub added_mass: f64,
    pub drag: f64,
    /// m²
    pub area: f64,
}

#[derive(Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Valve {
    pub model: ValveKind,
    /// rad/s (second order only)
    #[serde(skip_serializing_if = "Option::is_none")]
    pub omega_n: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub zeta: Option<f64>,
}

#[derive(Debug, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ValveKind {
    Proportional,
    SecondOrder,
}

/// `controllers/<name>.toml`. (Parsed once at start-up; the size difference of the variants is harmless.)
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum ControllerFile {
    Adrc(AdrcFile),
    Pid(PidFile),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdrcFile {
    #[serde(default)]
    pub description: String,
    /// Control period of all loops, s.
    pub h: f64,
    pub compensation: CompensationKind,
    pub outer: AdrcLoop,
    pub middle: AdrcLoop,
    pub inner: AdrcLoop,
}

#[derive(Debug, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CompensationKind {
    Han,
    Printed,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdrcLoop {
    pub td_r: f64,
    /// s; defaults to h.
    pub td_h0: Option<f64>,
    /// rad/s: Gao's bandwidth (eq. 18) instead of beta01..03.
    pub eso_bandwidth: Option<f64>,
    /// With eso_bandwidth: correct for the slope of fal in its linear zone (default true).
    pub fal_corrected: Option<bool>,
    pub beta01: Option<f64>,
    pub beta02: Option<f64>,
    pub beta03: Option<f64>,
    pub alpha1: Option<f64>,
    pub alpha2: Option<f64>,
    pub delta: f64,
    pub b0: f64,
    pub nlsef_r: f64,
    pub h1: f64,
    pub c: f64,
    pub limit: f64,
    /// s: prediction horizon of the heave (outer loop only; default 0).
    #[serde(default)]
    pub predict_s: f64,
    /// Weight in [0, 1] of the heave feedforward (outer loop only; default 0).
    #[serde(default)]
    pub ff: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PidFile {
    #[serde(default)]
    pub description: String,
    pub h: f64,
    pub outer: PidLoop,
    pub middle: PidLoop,
    pub inner: PidLoop,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PidLoop {
    pub kp: f64,
    #[serde(default)]
    pub ki: f64,
    #[serde(default)]
    pub kd: f64,
    #[serde(default = "default_tf")]
    pub tf: f64,
    pub limit: f64,
    /// s: prediction horizon of the heave (outer loop only; default 0).
    #[serde(default)]
    pub predict_s: f64,
    /// Feedforward gain on the heave rate, (rad/s)/(m/s) (outer loop only; default 0).
    #[serde(default)]
    pub kff: f64,
}

fn default_tf() -> f64 {
    0.01
}

/// `scenarios/<name>.toml`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    #[serde(default)]
    pub description: String,
    /// s
    pub duration_s: f64,
    /// s; ζ and Δmax are evaluated from here on.
    #[serde(default)]
    pub eval_start_s: f64,
    /// s
    #[serde(default)]
    pub fade_in_s: f64,
    pub scale: Option<f64>,
    /// m
    pub target_max_m: Option<f64>,
    /// Read as a table first, then by its `kind` (see [`Heave::from_table`]).
    pub heave: toml::Table,
    pub bump: Option<Bump>,
    pub mru_model: Option<MruModel>,
    pub vessel: Option<Vessel>,
    /// Keys laid over the plant file for this scenario (a rope length, `[plant.rope]`,
    /// `[plant.water]`): what the case changes of the winch.
    pub plant: Option<toml::Table>,
    /// The operator's requests (`lower`, `hoist`, `stop`, `goto`; a scenario has no bank to
    /// switch).
    #[serde(default)]
    pub schedule: Vec<ScheduleEntry>,
}

/// `[vessel]` of a scenario: the ship between the sea of `[heave]` and the sheave.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Vessel {
    /// A hull under `vessels/` beside the scenarios' folder, by name.
    pub hull: String,
    /// deg: 180 head seas, 90 beam seas from starboard, 0 following.
    pub wave_heading_deg: f64,
    /// m/s
    #[serde(default)]
    pub speed_m_s: f64,
    /// m, ship frame [x forward, y port, z up].
    pub mru: [f64; 3],
    pub sheave: [f64; 3],
    /// `receiver` (default), `unit` or `none`.
    pub lever_arm: Option<String>,
    #[serde(default)]
    pub slew: Vec<Slew>,
    /// A transfer-function table under `vessels/`, by file name (`ahc_heave::rao`), in place of
    /// the hull's closed form.
    pub rao: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Slew {
    pub at_s: f64,
    pub duration_s: f64,
    /// m, ship frame.
    pub to: [f64; 3],
}

/// `vessels/<name>.toml`: a hull.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Hull {
    /// What the hull is and where its figures come from: for the reader of the file.
    #[serde(default)]
    #[allow(dead_code)]
    pub description: String,
    pub length_m: f64,
    pub beam_m: f64,
    pub draught_m: f64,
    pub block_coefficient: f64,
    pub roll_period_s: f64,
    pub roll_damping_ratio: f64,
}

/// `[heave]` of a scenario, by its `kind`.
#[derive(Debug)]
pub enum Heave {
    Still,
    Step { amplitude_m: f64, at_s: f64 },
    Sine { amplitude_m: f64, period_s: f64 },
    Jonswap(Jonswap),
    Recorded(Recorded),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct StepFields {
    amplitude_m: f64,
    at_s: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SineFields {
    amplitude_m: f64,
    period_s: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct NoFields {}

impl Heave {
    /// In two steps, so that an error names the key (`in amplitude_m`): serde's internally
    /// tagged enums lose it.
    pub fn from_table(t: &toml::Table) -> Result<Self, String> {
        let mut t = t.clone();
        let kind = match t.remove("kind") {
            Some(toml::Value::String(k)) => k,
            Some(_) => return Err("kind: must be a string".into()),
            None => return Err("kind: missing (still, step, sine, jonswap or recorded)".into()),
        };
        let e = |e: toml::de::Error| e.to_string().trim_end().replace('\n', " ");
        Ok(match kind.as_str() {
            "still" => {
                let _: NoFields = t.try_into().map_err(e)?;
                Heave::Still
            }
            "step" => {
                let f: StepFields = t.try_into().map_err(e)?;
                Heave::Step {
                    amplitude_m: f.amplitude_m,
                    at_s: f.at_s,
                }
            }
            "sine" => {
                let f: SineFields = t.try_into().map_err(e)?;
                Heave::Sine {
                    amplitude_m: f.amplitude_m,
                    period_s: f.period_s,
                }
            }
            "jonswap" => Heave::Jonswap(t.try_into().map_err(e)?),
            "recorded" => Heave::Recorded(t.try_into().map_err(e)?),
            other => {
                return Err(format!(
                    "kind: unknown '{other}' (still, step, sine, jonswap or recorded)"
                ));
            }
        })
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Jonswap {
    pub hs_m: f64,
    pub tp_s: f64,
    pub seed: u64,
    pub gamma: Option<f64>,
    pub sigma_a: Option<f64>,
    pub sigma_b: Option<f64>,
    pub components: Option<usize>,
    /// [low, high] as multiples of the peak frequency.
    pub band: Option<[f64; 2]>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Recorded {
    /// Relative to the scenario file's folder.
    pub file: String,
    pub format: RecordingKind,
    pub invert: Option<bool>,
    pub remove_mean: Option<bool>,
    pub start_s: Option<f64>,
    pub untimed_rate_hz: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RecordingKind {
    NmeaPsxn23,
    Csv,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Bump {
    /// A, added to the equilibrium current.
    pub step_a: f64,
    /// s
    pub at_s: f64,
}

/// A run of the process group (`config/default.toml`).
#[derive(Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RunFile {
    pub scenario: String,
    pub controller: String,
    /// The controller bank of rt-controller (the active one is added if missing).
    #[serde(default)]
    pub controllers: Vec<String>,
    /// Scripted switches and retunes.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub schedule: Vec<ScheduleEntry>,
    /// Faults `ahc sim` plays (`ahc_task::fault`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub fault: Vec<FaultEntry>,
    pub plant: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub duration_s: Option<f64>,
    pub mode: Mode,
    #[serde(default)]
    pub prefix: String,
    pub out: String,
    pub stale_ticks: u32,
    /// s: how long a process bridges missing samples (the controller on its last heave,
    /// extrapolated, and plant sample; the drive on its last command) before it takes its safe
    /// state. A late sample is not a lost peer.
    #[serde(default = "default_ride_through_s")]
    pub ride_through_s: f64,
    pub connect_timeout_s: f64,
    /// A process that publishes nothing for this long is hung (the launcher stops the group), s.
    pub heartbeat_timeout_s: f64,
    pub controller_rt: ControllerRt,
    pub peers_rt: ControllerRt,
    pub phases_us: Phases,
    /// Per process (`mru-feeder`, `rt-controller`, `plant-process`): what the launcher does when
    /// it dies or hangs. Not given: `stop-group`.
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub supervision: std::collections::BTreeMap<String, Supervise>,
    /// Heave from a motion reference unit instead of the scenario's generator.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mru: Option<Mru>,
    /// The unit that measures the scenario's heave, as a scenario's `[mru_model]`: replaces the
    /// scenario's own (so a run file can put any scenario through a modelled unit).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mru_model: Option<MruModel>,
    /// How the simulated plant is integrated (plant-process and `ahc sim` alike).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sim: Option<Sim>,
    /// The remote bridge (zenoh): off unless given with `enabled = true`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub remote: Option<Remote>,
}

/// `[remote]`: the group's telemetry, windows and events on zenoh, for another host.
#[derive(Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Remote {
    #[serde(default)]
    pub enabled: bool,
    /// zenoh endpoints the bridge listens on, e.g. `tcp/0.0.0.0:7447`, `tls/0.0.0.0:7448`.
    #[serde(default = "default_remote_listen")]
    pub listen: Vec<String>,
    /// Rows per second on `ahc/<prefix>/live` (the monitor's 50 Hz, decimated), Hz.
    #[serde(default = "default_remote_live_hz")]
    pub live_hz: f64,
    /// Accept `ahc ctl --remote switch|set`. Needs `[remote.tls]` and only `tls/` endpoints: every
    /// client must then present a certificate the CA signed.
    #[serde(default)]
    pub control: bool,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tls: Option<RemoteTls>,
}

/// `[remote.tls]`: PEM files, relative to the run file.
#[derive(Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RemoteTls {
    /// The CA that signed the clients' certificates (and the bridge's).
    pub ca: String,
    /// The bridge's certificate and private key.
    pub cert: String,
    pub key: String,
}

fn default_remote_listen() -> Vec<String> {
    vec!["tcp/127.0.0.1:7447".into()]
}

fn default_remote_live_hz() -> f64 {
    10.0
}

/// `[sim]`.
#[derive(Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Sim {
    /// "rk4" (the reference, 10 substeps a tick; the default) or "exact" (the zero-order-hold
    /// transition matrices where the plant is linear, RK4 for a tick where an event falls).
    pub integrator: IntegratorName,
}

#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum IntegratorName {
    Rk4,
    Exact,
}

/// `[supervision.<process>]`.
#[derive(Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Supervise {
    /// `stop-group` or `restart`.
    pub policy: SupervisePolicy,
    /// Restarts allowed over the run (restart only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_restarts: Option<u32>,
    /// Wait before the first restart, doubled for each further one, s (restart only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub backoff_s: Option<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum SupervisePolicy {
    StopGroup,
    Restart,
}

/// `[mru]` of a run file: where mru-feeder reads telegrams, and its signal path.
#[derive(Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Mru {
    /// `udp`, `file` or `stdin`.
    pub source: MruSource,
    /// `tss1`, `nmea` or `auto`.
    pub format: MruFormat,
    /// UDP: `address:port` to bind, e.g. `0.0.0.0:5602`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bind: Option<String>,
    /// File: the recording, relative to the run file's folder.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub file: Option<String>,
    /// File: rate of lines without a time stamp, Hz.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rate_hz: Option<f64>,
    /// File: scale so that the largest |heave| of the record is this, m (instead of `scale`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub target_max_m: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scale: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub invert: Option<bool>,
    /// m
    #[serde(skip_serializing_if = "Option::is_none")]
    pub offset_m: Option<f64>,
    /// s
    #[serde(skip_serializing_if = "Option::is_none")]
    pub holdback_s: Option<f64>,
    /// Hz
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cutoff_hz: Option<f64>,
    /// s
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lead_s: Option<f64>,
    /// s
    #[serde(skip_serializing_if = "Option::is_none")]
    pub degraded_after_s: Option<f64>,
    /// s
    #[serde(skip_serializing_if = "Option::is_none")]
    pub timeout_s: Option<f64>,
    /// m: the vessel's heave range (a fix beyond ± it is refused)
    #[serde(skip_serializing_if = "Option::is_none")]
    pub heave_range_m: Option<f64>,
    /// m/s
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_rate_m_s: Option<f64>,
    /// m/s²
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_acc_m_s2: Option<f64>,
    /// m
    #[serde(skip_serializing_if = "Option::is_none")]
    pub margin_m: Option<f64>,
    /// s
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min_interval_s: Option<f64>,
    /// s
    #[serde(skip_serializing_if = "Option::is_none")]
    pub log_interval_s: Option<f64>,
    /// `kalman` (default: zero lag), `oscillators` (the same, and a wave model for the heave
    /// ahead) or `lowpass` (interpolate `holdback_s` late, low-pass).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub estimator: Option<EstimatorKind>,
    /// s: the unit's latency, from its data sheet (the Kalman filter applies each fix at its time).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub latency_s: Option<f64>,
    /// m, ship frame [x forward, y port, z up]: where the unit is mounted. With `sheave_m`, the
    /// receiver takes the unit's heave to the sheave with its roll and pitch (a live unit).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mounting_m: Option<[f64; 3]>,
    /// m, ship frame: the sheave the load hangs from (with `mounting_m`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sheave_m: Option<[f64; 3]>,
    /// m²/s⁵: the Kalman filter's jerk power spectral density.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub jerk_psd: Option<f64>,
    /// m: the unit's heave noise (1σ).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub heave_noise_m: Option<f64>,
    /// m/s²: the unit's acceleration noise (1σ).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub acc_noise_m_s2: Option<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum EstimatorKind {
    Kalman,
    Lowpass,
    /// The Kalman filter, and a wave model beside it for the heave ahead (`ahc_mru::waves`).
    Oscillators,
}

/// `[mru_model]` of a scenario: the motion reference unit that measures the true heave, and the
/// estimator the receiving software runs for it (`ahc_mru::model`).
#[derive(Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MruModel {
    /// `tss1` (with its acceleration field) or `nmea` (`$PSXN,23`).
    pub format: MruModelFormat,
    pub rate_hz: f64,
    #[serde(default)]
    pub latency_s: f64,
    #[serde(default)]
    pub heave_noise_m: f64,
    #[serde(default)]
    pub acc_noise_m_s2: f64,
    #[serde(default)]
    pub bias_m: f64,
    pub bias_tau_s: Option<f64>,
    /// s: the corner period of the unit's own heave high-pass (absent: none).
    pub heave_filter_period_s: Option<f64>,
    /// Its order: 1, 2 (default) or 4.
    pub heave_filter_order: Option<u8>,
    #[serde(default)]
    pub drop_prob: f64,
    pub burst_len: Option<u32>,
    #[serde(default)]
    pub bit_error_rate: f64,
    #[serde(default)]
    pub seed: u64,
    pub estimator: Option<EstimatorKind>,
    pub jerk_psd: Option<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum MruModelFormat {
    Tss1,
    Nmea,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum MruSource {
    Udp,
    File,
    Stdin,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum MruFormat {
    Tss1,
    Nmea,
    Auto,
}

#[derive(Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerRt {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub core: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fifo_priority: Option<u8>,
    pub lock_memory: bool,
    pub dma_latency: bool,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub timer_slack_ns: Option<u64>,
    /// Not given: false (run files written before it existed).
    #[serde(default)]
    pub poll_idle: bool,
}

#[derive(Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Phases {
    pub feeder: u32,
    pub controller: u32,
    pub plant: u32,
}

#[derive(Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ScheduleEntry {
    /// s from the start of the run.
    pub at_s: f64,
    /// Controller to switch to…
    #[serde(skip_serializing_if = "Option::is_none")]
    pub switch: Option<String>,
    /// …or `NAME.loop.param` to set to `value`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub set: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub value: Option<f64>,
    /// …or the operator's request (issue 30): pay out at m/s, haul in at m/s, stop, or go to a
    /// wire-out, m.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lower: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hoist: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stop: Option<bool>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub goto: Option<f64>,
    /// m/s, with `goto` (not given: the operator's top speed).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub speed: Option<f64>,
    /// …or the compensation engaged or disengaged (`= true`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub engage: Option<bool>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub disengage: Option<bool>,
}

/// One `[[fault]]`: `kind` for `for_s` from `at_s`, again every `every_s` (if given) while the
/// start is before `until_s` (if given; else the run's end).
#[derive(Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FaultEntry {
    /// `stall-controller`, `drop-heave`, `drop-plant` or `drop-command`.
    pub kind: String,
    /// s from the start of the run.
    pub at_s: f64,
    /// s, a whole number of ticks.
    pub for_s: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub every_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub until_s: Option<f64>,
}

fn default_ride_through_s() -> f64 {
    ahc_task::DEFAULT_RIDE_THROUGH_S
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The keys a loop table takes, as serde lists them when refusing an unknown one.
    fn keys_of<T: serde::de::DeserializeOwned + std::fmt::Debug>() -> Vec<String> {
        let e = toml::from_str::<T>("not_a_parameter = 1.0").unwrap_err();
        let text = e.to_string();
        let list = text
            .split("expected one of ")
            .nth(1)
            .unwrap_or_else(|| panic!("{text}"));
        let mut keys: Vec<String> = list
            .split(',')
            .map(|k| k.trim().trim_matches('`').to_string())
            .filter(|k| !k.is_empty())
            .collect();
        keys.sort();
        keys
    }

    /// The controller files' loop tables take exactly the parameters of ahc-control's one
    /// description of them (`ahc_control::ADRC`, `PID`, the per-loop ones), with the file's
    /// two others: `eso_bandwidth` (β01..β03 from eq. 18) and `fal_corrected`.
    #[test]
    fn a_loop_table_takes_the_parameters_of_the_one_description() {
        let expected = |keys: Vec<&str>, extra: &[&str]| {
            let mut k: Vec<String> = keys
                .into_iter()
                .chain(extra.iter().copied())
                .map(String::from)
                .collect();
            k.sort();
            k
        };
        let adrc = ahc_control::ADRC
            .iter()
            .filter(|p| p.retune)
            .map(|p| p.key)
            .collect();
        assert_eq!(
            keys_of::<AdrcLoop>(),
            expected(adrc, &["eso_bandwidth", "fal_corrected"])
        );
        let pid = ahc_control::PID
            .iter()
            .filter(|p| p.retune)
            .map(|p| p.key)
            .collect();
        assert_eq!(keys_of::<PidLoop>(), expected(pid, &[]));
    }
}

//! A control law of one's own, run in the simulator and in the group.
//!
//! The law: the outer loop asks the winch to pay out at the ship's heave rate (velocity
//! feed-forward from the MRU) plus a proportional correction of the load's error,
//! `v = ẋ_h + kp (x_h − y)` [m/s]; the winch speed and piston loops are the shipped PID's
//! (`config/controllers/pid-overshoot.toml`). Everything the controller task needs of it is the
//! [`ahc_control::Law`] trait: one tick, the outputs last applied, a bumpless start from an
//! operating point, the limits of its three outputs. Admission (the envelope, the closed-loop check),
//! staleness, the safe state, switching and retunes are the task's and the control service's, the
//! same as for the shipped controllers.
//!
//! ```text
//! cargo run --release -p rt-controller --example custom_controller -- sim [SECONDS]
//! cargo build --release --workspace && \
//!   cargo run --release -p rt-controller --example custom_controller -- group [SECONDS]
//! ```
//!
//! `sim` scores it against the shipped ADRC and PID on the JONSWAP sea. `group` runs the four
//! processes in lockstep with this binary as their rt-controller (the launcher's `replace`), and
//! checks that the group's ζ equals the simulator's for the same run. `rt-controller/tests/
//! examples.rs` runs both.

use ahc_config::{ConfigDir, Mode, ProcessName, RunConfig, load_controller, load_run};
use ahc_control::{
    ControlInputs, ControlOutputs, Controller, Law, Loop, OperatingPoint, Pid, PidState, Prime,
    Reference, StabilityPolicy,
};
use ahc_sim::{Drive, Run, simulate};
use anyhow::{Context as _, Result, bail};
use std::path::{Path, PathBuf};

/// Heave feed-forward with a proportional correction, over the shipped PID's inner loops.
#[derive(Debug, Clone)]
struct FeedForwardP {
    /// Correction gain, 1/s: the load's error is taken out with this time constant's inverse.
    kp_per_s: f64,
    /// Rope paid out per radian of the motor shaft, m/rad (`Plant::rope_ratio`).
    m_per_rad: f64,
    /// The winch's top speed, rad/s (the outer output's limit).
    limit_rad_s: f64,
    middle: Pid,
    inner: Pid,
}

/// Its state: `Copy`, so that a switch's bump can be measured on a copy.
#[derive(Debug, Clone, Copy, Default)]
struct FfState {
    /// Paying-out speed asked last, rad/s.
    outer_u: f64,
    middle: PidState,
    inner: PidState,
}

impl FeedForwardP {
    fn new(kp_per_s: f64, plant: &ahc_plant::Plant, pid: &Controller) -> Result<Self> {
        let Controller::Pid(c) = pid else {
            bail!("the inner loops come from a PID controller file");
        };
        Ok(Self {
            kp_per_s,
            m_per_rad: plant.rope_ratio(),
            limit_rad_s: plant.params().omega_max_rad_s(),
            middle: c.middle,
            inner: c.inner,
        })
    }
}

impl Law for FeedForwardP {
    type State = FfState;

    fn process(&self, st: &mut FfState, inp: &ControlInputs) -> ControlOutputs {
        // Pay out what the ship rises, and take out what the load is off.
        let v_m_s = inp.heave_rate_m_s + self.kp_per_s * (inp.heave_m - inp.payout_m);
        st.outer_u = (v_m_s / self.m_per_rad).clamp(-self.limit_rad_s, self.limit_rad_s);
        let winch_speed_ref_rad_s = -st.outer_u;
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

    fn last_output(&self, st: &FfState) -> ControlOutputs {
        ControlOutputs {
            valve_a: self.inner.output(&st.inner),
            winch_speed_ref_rad_s: -st.outer_u,
            piston_ref_m: self.middle.output(&st.middle),
        }
    }

    fn prime(&self, st: &mut FfState, op: &OperatingPoint) {
        let (i, r, o) = (&op.inputs, &op.rates, &op.outputs);
        st.outer_u = -o.winch_speed_ref_rad_s;
        // The inner loops continue from the outputs applied, tracking their measurements.
        let prime = |r_: f64, y: f64, y_dot: f64, u: f64| Prime {
            r: r_,
            r_dot: y_dot,
            r_ddot: 0.0,
            y,
            y_dot,
            u,
        };
        let m = prime(
            o.winch_speed_ref_rad_s,
            i.winch_speed_rad_s,
            r.winch_rad_s2,
            o.piston_ref_m,
        );
        self.middle.prime(&mut st.middle, &m);
        let n = prime(o.piston_ref_m, i.piston_m, r.piston_m_s, o.valve_a);
        self.inner.prime(&mut st.inner, &n);
    }

    fn output_limits(&self) -> [f64; 3] {
        [
            self.limit_rad_s,
            self.middle.config().limit,
            self.inner.config().limit,
        ]
    }

    fn kind(&self) -> &'static str {
        "feed-forward-p"
    }

    fn describe(&self) -> String {
        format!(
            "outer: heave rate + {} 1/s x error; inner loops: PID",
            self.kp_per_s
        )
    }

    /// `ahc ctl set ff.outer.kp V` works on this law too.
    fn retuned(&self, path: &str, value: f64) -> Result<Self, String> {
        match path {
            "outer.kp" if value.is_finite() && value > 0.0 && value <= 50.0 => Ok(Self {
                kp_per_s: value,
                ..self.clone()
            }),
            "outer.kp" => Err(format!("outer.kp: must be in (0, 50] 1/s (got {value})")),
            _ => Err(format!("'{path}': this law has one parameter, outer.kp")),
        }
    }
}

/// The correction gain of the example, 1/s (≈ the shipped PID's outer kp of 700 rad/s per m).
const KP_PER_S: f64 = 5.0;

fn config() -> ConfigDir {
    ConfigDir::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../config"))
}

fn law_for(plant: &ahc_plant::Plant) -> Result<FeedForwardP> {
    let pid = load_controller(
        &config().resolve("controllers", "pid-overshoot")?,
        StabilityPolicy::Refuse,
    )?;
    FeedForwardP::new(KP_PER_S, plant, &pid.controller)
}

/// `run` simulated with `law` in place of its bank: ζ and Δmax, m.
fn simulate_run<C: Law>(run: &RunConfig, law: C) -> Result<(f64, f64)> {
    let r = Run {
        plant: run.plant.clone(),
        drive: Drive::Closed(law),
        heave: run.scenario.heave.clone(),
        eval_start_s: run.scenario.eval_start_s,
        step_at_s: None,
        integrator: run.integrator,
        sensing: run.scenario.measurement.into(),
        stale_ticks: u64::from(run.stale_ticks),
        ride_through_ticks: run.ride_through_ticks,
        faults: Vec::new(),
        operations: Vec::new(),
    };
    let s = simulate(&r, run.scenario.duration_s, |_| {})?;
    Ok((s.compensation.zeta, s.compensation.delta_max_m))
}

/// A run file for the example: the default one on `scenario` for `seconds`, in lockstep.
fn run_file(dir: &Path, scenario: &str, seconds: f64) -> Result<PathBuf> {
    let cfg = config().root;
    let text = format!(
        "base = \"{base}\"\nscenario = \"{cfg}/scenarios/{scenario}.toml\"\ncontroller = \"{cfg}/controllers/adrc.toml\"\ncontrollers = [\"{cfg}/controllers/adrc.toml\", \"{cfg}/controllers/pid-overshoot.toml\"]\nplant = \"{cfg}/plant.toml\"\nduration_s = {seconds}\nmode = \"lockstep\"\nout = \"{out}\"\n",
        base = cfg.join("default.toml").display(),
        cfg = cfg.display(),
        out = dir.join("run").display(),
    );
    let p = dir.join("custom.toml");
    std::fs::write(&p, text)?;
    Ok(p)
}

/// `sim`: the law against the shipped ADRC and PID on the same sea, first with the true heave,
/// then behind the modelled MRU (`sea-mru`: the unit's delay, noise and losses, the estimator).
fn sim(seconds: f64) -> Result<()> {
    let dir = std::env::temp_dir().join(format!("ahc-example-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    for (scenario, what) in [("sea", "the true heave"), ("sea-mru", "a modelled MRU")] {
        let run = load_run(&run_file(&dir, scenario, seconds)?, ahc_task::TICK_S)?;
        println!("{seconds} s of JONSWAP sea, {what}, simulated ({scenario}):");
        let law = law_for(&run.plant)?;
        ahc_task::check::Admission::for_plant(&run.plant)
            .admit(&law)
            .context("the closed-loop check")?;
        for c in &run.bank {
            let (z, d) = simulate_run(&run, c.controller.clone())?;
            println!(
                "  {:<16} zeta {:6.2} %  dmax {:6.1} mm",
                c.name,
                100.0 * z,
                1e3 * d
            );
        }
        let (z, d) = simulate_run(&run, law)?;
        println!(
            "  {:<16} zeta {:6.2} %  dmax {:6.1} mm",
            "feed-forward-p",
            100.0 * z,
            1e3 * d
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
    Ok(())
}

/// `group`: the four processes in lockstep, this binary as their rt-controller.
fn group(seconds: f64) -> Result<()> {
    let exe = std::env::current_exe()?;
    // The other three are the workspace's, next to the examples folder.
    let bin_dir = exe
        .parent()
        .and_then(Path::parent)
        .context("the binaries' folder")?
        .to_path_buf();
    ahc_launch::check_binaries(&bin_dir, false)?;
    let dir = std::env::temp_dir().join(format!("ahc-example-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let file = run_file(&dir, "sea", seconds)?;
    let run = load_run(&file, ahc_task::TICK_S)?;
    let prefix = format!("ahc-example-{}", std::process::id());
    let _claim = ahc_launch::claim_prefix(&prefix)?;
    let out = dir.join("run");
    ahc_launch::probe_out(&out)?;
    let l = ahc_launch::Launch {
        run,
        mode: Mode::Lockstep,
        prefix,
        out: out.clone(),
        cfg_abs: std::fs::canonicalize(&file)?,
        bin_dir,
        replace: vec![(ProcessName::RtController, exe)],
        echo: |name, line| println!("[{name}] {line}"),
    };
    let stop = ahc_rt::StopFlag::install()?;
    let mut g = ahc_launch::Group::start(&l)?;
    g.wait_connected(l.run.connect_timeout_s + 5.0, &stop)?;
    let t0 = g.start_clock();
    let o = g.supervise(&l, t0, &stop, None)?;
    if let Some(f) = o.failure {
        bail!("the group failed: {f}");
    }
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json"))?)?;
    let zeta = s["zeta"].as_f64().context("summary.json: zeta")?;
    let (z_sim, _) = simulate_run(&l.run, law_for(&l.run.plant)?)?;
    println!(
        "group, lockstep, feed-forward-p: zeta {:.4} %; the simulator: {:.4} %",
        100.0 * zeta,
        100.0 * z_sim
    );
    if (zeta - z_sim).abs() > 1e-9 {
        bail!("the group's zeta {zeta} differs from the simulator's {z_sim}");
    }
    let _ = std::fs::remove_dir_all(&dir);
    Ok(())
}

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let seconds = |i: usize| -> Result<f64> {
        args.get(i)
            .map_or(Ok(60.0), |s| s.parse().context("SECONDS"))
    };
    match args.first().map(String::as_str) {
        Some("sim") => sim(seconds(1)?),
        Some("group") => group(seconds(1)?),
        // Started by the launcher (`--config … --prefix …`): be the group's rt-controller, with
        // this law as the only controller of the bank.
        Some(a) if a.starts_with("--") => {
            use clap::Parser;
            #[derive(clap::Parser)]
            struct Args {
                #[command(flatten)]
                p: ahc_node::ProcessArgs,
            }
            rt_controller::process::run(&Args::parse().p, |run| {
                let law = law_for(&run.plant).map_err(|e| format!("{e:#}"))?;
                Ok(rt_controller::process::Bank {
                    laws: vec![("ff".into(), "heave feed-forward + P".into(), law)],
                    refused: Vec::new(),
                    schedule: Vec::new(),
                })
            })?;
            Ok(())
        }
        _ => bail!("usage: custom_controller sim|group [SECONDS]"),
    }
}

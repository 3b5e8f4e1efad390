//! mru-feeder: publishes `heave(k)` at phase 0 of every tick (realtime), or as fast as the monitor
//! lets it (lockstep: at most `LOCKSTEP_WINDOW` ticks ahead of what the monitor has recorded).
//!
//! The heave comes from the scenario's generator, or, with an `[mru]` section in the run file,
//! from a motion reference unit (UDP, stdin, a recording) through the signal path of [`mru`].

mod mru;

use ahc_config::Mode;
use ahc_heave::HeaveGenerator;
use ahc_ipc::{Group, LOCKSTEP_WINDOW, connected, describe, latest, send};
use ahc_mru::signal::SignalQuality;
use ahc_msg::{HeaveSample, Progress, Quality};
use ahc_node::{Context, ProcessArgs, TICK_NS, TICK_S};
use ahc_rt::{Periodic, now_ns};
use anyhow::{Context as _, Result};
use clap::Parser;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering::Relaxed};

#[derive(Parser)]
#[command(name = "mru-feeder", about = "AHC: ship heave at 1 kHz")]
struct Args {
    #[command(flatten)]
    p: ProcessArgs,
}

/// Where heave(k) comes from. (One value for the whole run: the size difference does not matter.)
#[allow(clippy::large_enum_variant)]
enum Source {
    Generated(HeaveGenerator),
    Mru(mru::MruHeave),
}

impl Source {
    /// heave(k). Called once for every tick, skipped ones included (the generator's and the
    /// filter's state advance by one tick per call).
    #[inline]
    fn sample(&mut self, k: u64) -> HeaveSample {
        match self {
            Source::Generated(g) => {
                let tick = g.next_tick();
                HeaveSample {
                    seq: k,
                    heave_m: tick.measured.pos_m,
                    heave_rate_m_s: tick.measured.vel_m_s,
                    heave_acc_m_s2: tick.measured.acc_m_s2,
                    load_acc_mid_m_s2: tick.load_acc_mid_m_s2,
                    quality: Quality::Good as u32,
                    ..Default::default()
                }
            }
            Source::Mru(m) => {
                let s = m.tick(k as f64 * TICK_S);
                HeaveSample {
                    seq: k,
                    heave_m: s.heave_m,
                    heave_rate_m_s: s.rate_m_s,
                    heave_acc_m_s2: s.acc_m_s2,
                    // A simulated plant moves with the only ship motion the group knows.
                    load_acc_mid_m_s2: s.acc_m_s2,
                    delay_s: m.delay_s,
                    telegram_age_s: s.age_s.min(1e9),
                    rejected: m.counters.total(),
                    quality: match s.quality {
                        SignalQuality::Good => Quality::Good,
                        SignalQuality::Degraded => Quality::Degraded,
                        SignalQuality::Invalid => Quality::Invalid,
                    } as u32,
                    ..Default::default()
                }
            }
        }
    }
}

fn main() -> Result<()> {
    let args = Args::parse();
    let ctx = Context::new("mru-feeder", &args.p)?;
    ctx.run.check_mode(ctx.mode)?;
    let generator = match &ctx.run.mru {
        None => Some(HeaveGenerator::new(&ctx.run.scenario.heave)?),
        Some(_) => None,
    };

    let creating = ctx.watchdog("creating the iceoryx2 node and services");
    let group = Group::join(&ctx.prefix, "mru-feeder")?;
    let svc = group.service::<HeaveSample>()?;
    let prog_svc = group.service::<Progress>()?;
    let publ = group.publisher(&svc)?;
    let progress = group.subscriber(&prog_svc)?;
    let rt = ctx.apply_rt(&ctx.run.peers_rt);
    drop(creating);
    let t0 = ctx.handshake(
        || connected(&svc) && connected(&prog_svc),
        || format!("{}; {}", describe(&svc), describe(&prog_svc)),
    )?;

    let launcher_stop = Arc::new(AtomicBool::new(false));
    let done = Arc::new(AtomicBool::new(false));
    let (mut source, reporter) = match (generator, &ctx.run.mru) {
        (Some(g), _) => (Source::Generated(g), None),
        (None, Some(cfg)) => {
            let m = mru::MruHeave::start(cfg, t0, ctx.stop.clone(), launcher_stop.clone())
                .context("starting the MRU source")?;
            ctx.say(format!(
                "heave from {}; {}; invalid after {} s without a telegram",
                describe_source(&cfg.source),
                describe_estimator(&cfg.estimator),
                cfg.resample.timeout_s
            ));
            let r = mru::report(
                m.counters.clone(),
                cfg.log_interval_s,
                cfg.resample.timeout_s,
                done.clone(),
            );
            (Source::Mru(m), Some(r))
        }
        (None, None) => unreachable!("a generator exists when there is no [mru]"),
    };

    let mut produced = 0u64;
    match ctx.mode {
        Mode::Realtime => {
            let mut clock = Periodic::new(t0, TICK_NS, u64::from(ctx.run.phases_us[0]) * 1000);
            while !ctx.stop.is_set() {
                let wake = clock.wait();
                if wake.k >= ctx.ticks {
                    break;
                }
                // Ticks skipped by an overrun are computed and dropped: the heave stays on time.
                let mut s = source.sample(produced);
                produced += 1;
                while produced <= wake.k {
                    s = source.sample(produced);
                    produced += 1;
                }
                s.t_ns = now_ns();
                send(&publ, s);
            }
        }
        Mode::Lockstep => {
            let mut recorded: i64 = -1;
            'ticks: for k in 0..ctx.ticks {
                while k as i64 > recorded + LOCKSTEP_WINDOW as i64 {
                    if let Some(p) = latest(&progress) {
                        recorded = p.seq as i64;
                    } else {
                        std::thread::yield_now();
                    }
                    if ctx.stop.is_set() {
                        break 'ticks;
                    }
                }
                let mut s = source.sample(k);
                s.t_ns = now_ns();
                send(&publ, s);
            }
        }
    }
    drop(rt);
    done.store(true, Relaxed);
    if let Some(r) = reporter {
        let _ = r.join();
    }
    if let Source::Mru(m) = &source {
        ctx.say(mru::totals(&m.counters));
        // Written then renamed, like every file of the run folder.
        let (tmp, dst) = (ctx.out.join("mru.json.tmp"), ctx.out.join("mru.json"));
        if let Err(e) = std::fs::create_dir_all(&ctx.out)
            .and_then(|_| std::fs::write(&tmp, mru::totals_json(&m.counters, m.delay_s)))
            .and_then(|_| std::fs::rename(&tmp, &dst))
        {
            ctx.say(format!("{}: {e}", dst.display()));
        }
    }
    if matches!(
        ctx.run.mru.as_ref().map(|m| &m.source),
        Some(ahc_config::MruSource::Stdin)
    ) {
        // stdin carries the telegrams; its reader sees STOP and raises this flag.
        while !launcher_stop.load(Relaxed) && !ctx.stop.is_set() {
            std::thread::sleep(std::time::Duration::from_millis(10));
        }
    } else {
        ctx.linger();
    }
    Ok(())
}

fn describe_estimator(e: &ahc_mru::chain::EstimatorConfig) -> String {
    use ahc_mru::chain::EstimatorConfig;
    match e {
        EstimatorConfig::Kalman(k) => format!(
            "Kalman estimate of the heave now (no stated delay; unit latency {} s compensated)",
            k.latency_s
        ),
        EstimatorConfig::Lowpass(r) => format!(
            "published {:.3} s behind the ship (holdback {} s + low-pass {:.3} s - lead {} s)",
            r.delay_s(),
            r.holdback_s,
            r.filter_delay_s(),
            r.lead_s
        ),
    }
}

fn describe_source(s: &ahc_config::MruSource) -> String {
    match s {
        ahc_config::MruSource::Udp(a) => format!("UDP {a}"),
        ahc_config::MruSource::File { path, replay } => format!(
            "the recording {} ({:.0} s, {} lines)",
            path.display(),
            replay.duration_s,
            replay.lines.len()
        ),
        ahc_config::MruSource::Stdin => "standard input".into(),
    }
}

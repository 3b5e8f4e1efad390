//! `ahc mru-sim`: a stand-in motion reference unit. Plays a scenario's heave or a recording out as
//! TSS1 or `$PSXN,23` telegrams over UDP at a chosen rate, so that the feeder's whole chain runs as
//! if a real unit were connected. A vessel scenario's unit sends the heave where it is mounted
//! with the ship's roll and pitch, as the modelled unit does.

use ahc_mru::signal::{Decoded, Format};
use ahc_mru::{Tss1, Tss1Status, format_psxn23, format_tss1};
use anyhow::{Context, Result, bail};
use std::net::UdpSocket;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct MruSimArgs {
    /// Scenario whose heave is sent (a name in config/scenarios/ or a path); default: sine.
    #[arg(long, conflicts_with = "file")]
    pub scenario: Option<String>,
    /// A recording to send instead ($PSXN,23 NMEA or TSS1 lines, optionally time-stamped).
    #[arg(long)]
    pub file: Option<PathBuf>,
    /// `tss1` or `nmea`.
    #[arg(long, default_value = "tss1")]
    pub format: String,
    /// Telegrams per second (a scenario; a recording keeps its own times unless given).
    #[arg(long)]
    pub rate: Option<f64>,
    /// Destination address:port.
    #[arg(long, default_value = "127.0.0.1:5602")]
    pub to: String,
    /// Telegrams per datagram.
    #[arg(long, default_value_t = 1)]
    pub per_datagram: usize,
    /// Stop after this many seconds (default: the scenario's duration, or the recording's).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Corrupt every Nth telegram (a flipped byte: wrong checksum, or a garbled TSS1 field).
    #[arg(long)]
    pub corrupt_every: Option<u64>,
    /// Configuration folder (default: ./config, else the repository's).
    #[arg(long)]
    pub config_dir: Option<PathBuf>,
}

/// One telegram to send.
#[derive(Clone, Copy)]
struct Point {
    /// From the start, s.
    t: f64,
    /// Heave where the unit is, m positive up, and its acceleration, m/s².
    heave_m: f64,
    acc_m_s2: f64,
    /// The ship's roll and pitch as the unit reports them (on a vessel scenario; else 0).
    attitude: ahc_mru::signal::Attitude,
}

pub fn main(a: MruSimArgs) -> Result<()> {
    let nmea = match a.format.as_str() {
        "tss1" => false,
        "nmea" => true,
        f => bail!("--format {f}: must be tss1 or nmea"),
    };
    if let Some(r) = a.rate
        && !(r.is_finite() && r > 0.0 && r <= 1000.0)
    {
        bail!("--rate {r}: must be in (0, 1000] telegrams per second");
    }
    if a.per_datagram == 0 {
        bail!("--per-datagram must be at least 1");
    }
    let points = match &a.file {
        Some(f) => recording(f, a.rate)?,
        None => scenario(&a, a.rate.unwrap_or(20.0))?,
    };
    let end = a
        .duration
        .unwrap_or_else(|| points.last().map_or(0.0, |p| p.t));
    let sock = UdpSocket::bind("0.0.0.0:0").context("binding a UDP socket")?;
    sock.connect(&a.to)
        .with_context(|| format!("--to {}: not an address:port", a.to))?;
    ahc_log::info!(
        "mru-sim: {} telegrams ({}) to {}, {} per datagram, {:.1} s",
        points.iter().filter(|p| p.t <= end).count(),
        if nmea { "$PSXN,23" } else { "TSS1" },
        a.to,
        a.per_datagram,
        end
    );
    let stop = ahc_rt::StopFlag::install()?;
    let t0 = ahc_rt::now_ns();
    // Printed so that a test can line the sent heave up with the group's record (same clock).
    ahc_log::info!("mru-sim: clock start {t0} ns (CLOCK_MONOTONIC)");
    let mut datagram = Vec::with_capacity(64 * a.per_datagram);
    let (mut sent, mut lost) = (0u64, 0u64);
    for (i, p) in points.iter().enumerate() {
        let t = p.t;
        if t > end || stop.is_set() {
            break;
        }
        let mut line = telegram(p, nmea).into_bytes();
        if a.corrupt_every
            .is_some_and(|n| n > 0 && (i as u64 + 1).is_multiple_of(n))
        {
            // Byte 10 is a heave digit in both formats: a checksum error (NMEA) or a jump (TSS1).
            line[10] = if line[10] == b'9' { b'1' } else { b'9' };
        }
        datagram.extend_from_slice(&line);
        if (i + 1) % a.per_datagram == 0 {
            ahc_rt::sleep_until_ns(t0 + (t * 1e9) as u64);
            match sock.send(&datagram) {
                Ok(_) => sent += 1,
                Err(_) => lost += 1, // nobody listening yet (ICMP refused): a real unit goes on too
            }
            datagram.clear();
        }
    }
    ahc_log::info!("mru-sim: {sent} datagrams sent, {lost} refused");
    Ok(())
}

/// The telegram of `p`: `$PSXN,23` or TSS1 (a settled, aided unit).
fn telegram(p: &Point, nmea: bool) -> String {
    let (roll_deg, pitch_deg) = p.attitude.unit_deg();
    if nmea {
        return format_psxn23(roll_deg, pitch_deg, 0.0, p.heave_m);
    }
    format_tss1(&Tss1 {
        horizontal_acc_m_s2: 0.0,
        vertical_acc_m_s2: p.acc_m_s2,
        heave_m: p.heave_m,
        status: Tss1Status {
            aiding: b'F',
            settled: true,
        },
        roll_deg,
        pitch_deg,
    })
}

fn scenario(a: &MruSimArgs, rate: f64) -> Result<Vec<Point>> {
    let dir = crate::sim::config_dir(a.config_dir.as_deref());
    let file = dir.resolve("scenarios", a.scenario.as_deref().unwrap_or("sine"))?;
    let sc = ahc_config::load_scenario(&file, crate::sim::TICK_S)?;
    let mut g = ahc_heave::HeaveGenerator::new(&sc.heave)?;
    let dur = a.duration.unwrap_or(sc.duration_s);
    let ticks = (dur / crate::sim::TICK_S).round() as u64;
    let mut out = Vec::new();
    let mut next = 0.0;
    for k in 0..ticks {
        let t = k as f64 * crate::sim::TICK_S;
        let s = g.next_tick();
        if t + 1e-9 >= next {
            // What the scenario's unit measures: on a vessel, where it is mounted, with the
            // ship's roll and pitch (a receiver with `[mru] mounting_m`/`sheave_m` takes it on).
            let ship = s.vessel.map(|v| v.ship);
            out.push(Point {
                t,
                heave_m: s.sensed.pos_m,
                acc_m_s2: s.sensed.acc_m_s2,
                attitude: ship.map_or_else(Default::default, |m| ahc_mru::signal::Attitude {
                    roll_rad: m.roll.pos_m,
                    pitch_rad: m.pitch.pos_m,
                }),
            });
            next += 1.0 / rate;
        }
    }
    Ok(out)
}

fn recording(f: &std::path::Path, rate: Option<f64>) -> Result<Vec<Point>> {
    let text = std::fs::read_to_string(f).with_context(|| f.display().to_string())?;
    let r = ahc_mru::prepare_replay(&text, Format::Auto, rate.unwrap_or(10.0))
        .with_context(|| f.display().to_string())?;
    let mut out: Vec<Point> = r
        .lines
        .iter()
        .filter_map(|l| match l.decoded {
            Ok(Decoded::Heave { heave_m, .. }) => Some(Point {
                t: l.t_s,
                heave_m,
                acc_m_s2: 0.0,
                attitude: Default::default(),
            }),
            _ => None,
        })
        .collect();
    if let Some(rate) = rate {
        for (i, p) in out.iter_mut().enumerate() {
            p.t = i as f64 / rate;
        }
    }
    Ok(out)
}

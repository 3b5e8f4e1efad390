//! `ahc mru-sim`: a stand-in motion reference unit. Plays a scenario's heave or a recording out as
//! TSS1 or `$PSXN,23` telegrams over UDP at a chosen rate, so that the feeder's whole chain runs as
//! if a real unit were connected. A vessel scenario's unit sends the heave where it is mounted
//! with the ship's roll and pitch, as the modelled unit does.

use ahc_mru::sender::{Sent, corrupt, from_recording};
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
        .unwrap_or_else(|| points.last().map_or(0.0, |p| p.t_s));
    let sock = UdpSocket::bind("0.0.0.0:0").context("binding a UDP socket")?;
    sock.connect(&a.to)
        .with_context(|| format!("--to {}: not an address:port", a.to))?;
    ahc_log::info!(
        "mru-sim: {} telegrams ({}) to {}, {} per datagram, {:.1} s",
        points.iter().filter(|p| p.t_s <= end).count(),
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
        let t = p.t_s;
        if t > end || stop.is_set() {
            break;
        }
        let mut line = p.telegram(nmea).into_bytes();
        if a.corrupt_every
            .is_some_and(|n| n > 0 && (i as u64 + 1).is_multiple_of(n))
        {
            corrupt(&mut line);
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

/// The scenario's unit's telegrams (`sine` by default), at `rate` per second.
fn scenario(a: &MruSimArgs, rate: f64) -> Result<Vec<Sent>> {
    let dir = crate::sim::config_dir(a.config_dir.as_deref());
    let file = dir.resolve("scenarios", a.scenario.as_deref().unwrap_or("sine"))?;
    let sc = ahc_config::load_scenario(&file, crate::sim::TICK_S)?;
    let mut g = ahc_heave::HeaveGenerator::new(&sc.heave)?;
    Ok(g.unit_samples(a.duration.unwrap_or(sc.duration_s), rate))
}

fn recording(f: &std::path::Path, rate: Option<f64>) -> Result<Vec<Sent>> {
    let text = std::fs::read_to_string(f).with_context(|| f.display().to_string())?;
    from_recording(&text, rate).with_context(|| f.display().to_string())
}

//! `ahc watch --remote ENDPOINT`: the group's windows and events read through its remote bridge,
//! as the shore office would: a line per window and per event with how late it arrived (from the
//! monitor's publication, wall clock, to its arrival here; on two hosts this includes the two
//! clocks' disagreement), and at the end the delays' p50, p99 and max.

use crate::ctl::{Link, RemoteArgs};
use ahc_msg::{BrakeCause, CtlOp, EventKind, GroupEvent, WindowSummary};
use ahc_remote::CtlQuery;
use ahc_task::SafeCause;
use anyhow::{Result, bail};
use std::time::{Duration, Instant};

#[derive(clap::Args)]
pub struct WatchArgs {
    /// The group's prefix (default: the one group that answers at the endpoint).
    #[arg(long)]
    pub prefix: Option<String>,
    #[command(flatten)]
    pub remote: RemoteArgs,
    /// Stop after this long, s (default: when no window has come for 5 s, or on Ctrl-C).
    #[arg(long = "for", value_name = "S")]
    pub for_s: Option<f64>,
}

/// No window for this long: the group has ended (or the link is gone).
const QUIET: Duration = Duration::from_secs(5);

pub fn main(args: WatchArgs) -> Result<()> {
    if args.remote.remote.is_none() {
        bail!(
            "ahc watch reads a group through its remote bridge: give --remote ENDPOINT (on this machine: ahc top)"
        );
    }
    let link = Link::open(args.prefix, &args.remote)?;
    let Link::Remote(client) = &link else {
        bail!("ahc watch needs --remote");
    };
    let names = crate::top::bank_names(
        link.request(&CtlQuery::new(CtlOp::List, "", 0.0))?
            .iter()
            .map(|r| r.text.as_str()),
    );
    let (windows, events) = (client.windows()?, client.events()?);
    let stop = ahc_rt::StopFlag::install()?;
    println!("watching group {} at {}", client.prefix, client.endpoint);
    let (mut window_ms, mut event_ms) = (Vec::new(), Vec::new());
    let (t0, mut last) = (Instant::now(), Instant::now());
    while !stop.is_set()
        && args.for_s.is_none_or(|s| t0.elapsed().as_secs_f64() < s)
        && last.elapsed() < QUIET
    {
        if let Some(w) = windows.next_timeout(Duration::from_millis(1)) {
            let w = w?;
            let d = delay_ms(w.published_unix_ns);
            window_ms.push(d);
            println!("{}  (+{d:.1} ms)", window_line(&w, &names));
            last = Instant::now();
        }
        while let Some(e) = events.try_next() {
            let e = e?;
            let d = delay_ms(e.published_unix_ns);
            event_ms.push(d);
            println!("{}  (+{d:.1} ms)", event_line(&e, &names));
        }
    }
    println!("windows: {}", summary(&mut window_ms));
    println!("events: {}", summary(&mut event_ms));
    Ok(())
}

/// From `published_unix_ns` to now, ms.
fn delay_ms(published_unix_ns: u64) -> f64 {
    (ahc_rt::unix_ns() as f64 - published_unix_ns as f64) / 1e6
}

fn name(names: &[String], i: u32) -> &str {
    names.get(i as usize).map_or("?", String::as_str)
}

fn window_line(w: &WindowSummary, names: &[String]) -> String {
    format!(
        "t = {:5.0} s  ζ(10 s) {:6.2} %  Δmax(10 s) {:6.1} mm  {}  lateness p99 {:.0} µs  safe state {}  brake {}",
        w.t_end_s,
        100.0 * w.zeta_10s,
        1000.0 * w.delta_max_10s_m,
        name(names, w.active_controller),
        w.lateness_us[1],
        if w.safe_state != 0 { "ON" } else { "off" },
        if w.brake != 0 { "SET" } else { "off" },
    )
}

fn event_line(e: &GroupEvent, names: &[String]) -> String {
    let what = match EventKind::from_u32(e.kind) {
        Some(EventKind::Switch) => format!(
            "switch {} → {} (bump {:.4} A)",
            name(names, e.from),
            name(names, e.to),
            e.value
        ),
        Some(EventKind::Retune) => {
            format!("retune {} (bump {:.4} A)", name(names, e.from), e.value)
        }
        Some(k @ EventKind::SafeStateEntered) => format!(
            "{} ({})",
            k.name(),
            SafeCause::ALL
                .get(e.from as usize)
                .map_or("?", |c| c.name())
        ),
        Some(k @ (EventKind::BrakeSet | EventKind::BrakeReleased)) => {
            let cause = match e.from {
                c if c == BrakeCause::NoCommand as u32 => "no command",
                c if c == BrakeCause::Requested as u32 => "the controller's request",
                _ => "?",
            };
            format!("{} ({cause})", k.name())
        }
        Some(k) => k.name().to_string(),
        None => format!("event of kind {}", e.kind),
    };
    format!("event at t = {:.3} s (tick {}): {what}", e.t_s, e.seq)
}

/// "N, delay p50 … p99 … max … ms" of `ms` (sorted in place).
fn summary(ms: &mut [f64]) -> String {
    if ms.is_empty() {
        return "0".into();
    }
    ms.sort_by(f64::total_cmp);
    let at = |p: f64| ms[((p * ms.len() as f64).ceil() as usize).clamp(1, ms.len()) - 1];
    format!(
        "{}, delay p50 {:.1} ms, p99 {:.1} ms, max {:.1} ms",
        ms.len(),
        at(0.5),
        at(0.99),
        ms[ms.len() - 1]
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_delay_summary_takes_nearest_rank_percentiles() {
        let mut ms: Vec<f64> = (1..=200).rev().map(f64::from).collect();
        assert_eq!(
            summary(&mut ms),
            "200, delay p50 100.0 ms, p99 198.0 ms, max 200.0 ms"
        );
        assert_eq!(summary(&mut []), "0");
    }
}

//! `ahc ctl`: talks to the rt-controller of a running group over iceoryx2 request-response.

use ahc_ipc::Group;
use ahc_msg::{CtlOp, CtlRequest, CtlResponse};
use anyhow::{Context, Result, bail};
use std::time::{Duration, Instant};

#[derive(clap::Args)]
pub struct CtlArgs {
    /// The group's prefix (default: the one running group).
    #[arg(long)]
    pub prefix: Option<String>,
    #[command(subcommand)]
    pub cmd: CtlCmd,
}

#[derive(clap::Subcommand)]
pub enum CtlCmd {
    /// The controllers of the bank, which is active, their parameters.
    List,
    /// Active controller, tick, overruns, safe state, last change.
    Status,
    /// Switch to another controller of the bank, bumplessly, at the next tick.
    Switch { name: String },
    /// Retune one parameter: `ahc ctl set adrc.outer.h1 0.15` (validated before it is applied;
    /// negative values are values, not options: `ahc ctl set pid-overshoot.outer.kff -1`).
    #[command(allow_negative_numbers = true)]
    Set { path: String, value: f64 },
}

pub fn main(args: CtlArgs) -> Result<()> {
    let prefix = resolve_prefix(args.prefix)?;
    let arg = match &args.cmd {
        CtlCmd::Switch { name } => name.as_str(),
        CtlCmd::Set { path, .. } => path.as_str(),
        _ => "",
    };
    if arg.len() > ahc_msg::CTL_TEXT {
        bail!(
            "'{arg}' is {} bytes long; a request carries at most {} (no controller has such a name)",
            arg.len(),
            ahc_msg::CTL_TEXT
        );
    }
    let req = match &args.cmd {
        CtlCmd::List => CtlRequest::new(CtlOp::List, "", 0.0),
        CtlCmd::Status => CtlRequest::new(CtlOp::Status, "", 0.0),
        CtlCmd::Switch { name } => CtlRequest::new(CtlOp::Switch, name, 0.0),
        CtlCmd::Set { path, value } => CtlRequest::new(CtlOp::Set, path, *value),
    };
    let replies = request(&prefix, req)?;
    for r in &replies {
        println!("{}", r.text());
    }
    if replies.iter().all(|r| r.accepted == 1) {
        Ok(())
    } else {
        bail!("refused")
    }
}

/// The group to talk to: `prefix` if given, else the one group running (an error naming them
/// when there are several, or saying plainly that none runs).
pub fn resolve_prefix(prefix: Option<String>) -> Result<String> {
    if let Some(p) = prefix {
        return Ok(p);
    }
    ahc_ipc::cleanup_dead_nodes();
    let groups = ahc_ipc::running_groups();
    match groups.as_slice() {
        [] => bail!(
            "no AHC group is running (no <prefix>/control service found); start one with `ahc run`"
        ),
        [one] => Ok(one.clone()),
        many => bail!(
            "several groups are running ({}): choose one with --prefix",
            many.join(", ")
        ),
    }
}

/// Sends `req` to the rt-controller of group `prefix` and returns its replies (all of them, up to
/// the one marked last), or an error if none comes within 3 s.
pub fn request(prefix: &str, req: CtlRequest) -> Result<Vec<CtlResponse>> {
    let group = Group::join(prefix, &format!("ahc-ctl-{}", std::process::id()))?;
    let Some(svc) = group.control_if_running()? else {
        bail!("no AHC group with prefix '{prefix}' is running");
    };
    let client = svc
        .client_builder()
        .create()
        .map_err(|e| anyhow::anyhow!("{e:?}"))?;
    let pending = client
        .send_copy(req)
        .map_err(|e| anyhow::anyhow!("sending the request: {e:?}"))?;
    let t0 = Instant::now();
    let mut replies = Vec::new();
    loop {
        match pending.receive() {
            Ok(Some(r)) => {
                let r: CtlResponse = *r;
                replies.push(r);
                if r.last == 1 {
                    return Ok(replies);
                }
            }
            Ok(None) => {
                if t0.elapsed() > Duration::from_secs(3) {
                    bail!(
                        "no reply from the group '{prefix}' within 3 s (is its rt-controller running?)"
                    );
                }
                std::thread::sleep(Duration::from_millis(1));
            }
            Err(e) => return Err(anyhow::anyhow!("{e:?}")).context("receiving the reply"),
        }
    }
}

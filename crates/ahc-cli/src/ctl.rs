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
    let prefix = match args.prefix {
        Some(p) => p,
        None => {
            ahc_ipc::cleanup_dead_nodes();
            let groups = ahc_ipc::running_groups();
            match groups.as_slice() {
                [] => bail!(
                    "no AHC group is running (no <prefix>/control service found); start one with `ahc run`"
                ),
                [one] => one.clone(),
                many => bail!(
                    "several groups are running ({}): choose one with --prefix",
                    many.join(", ")
                ),
            }
        }
    };
    let group = Group::join(&prefix, &format!("ahc-ctl-{}", std::process::id()))?;
    let Some(svc) = group.control_if_running()? else {
        bail!("no AHC group with prefix '{prefix}' is running");
    };
    let client = svc
        .client_builder()
        .create()
        .map_err(|e| anyhow::anyhow!("{e:?}"))?;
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
    let pending = client
        .send_copy(req)
        .map_err(|e| anyhow::anyhow!("sending the request: {e:?}"))?;
    let t0 = Instant::now();
    let mut all_ok = true;
    loop {
        match pending.receive() {
            Ok(Some(r)) => {
                let r: CtlResponse = *r;
                println!("{}", r.text());
                all_ok &= r.accepted == 1;
                if r.last == 1 {
                    break;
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
    if all_ok { Ok(()) } else { bail!("refused") }
}

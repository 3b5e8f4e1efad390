//! `ahc ctl`: talks to the rt-controller of a running group, over iceoryx2 request-response on this
//! machine, or through the group's remote bridge over zenoh (`--remote`, [`Link`]).

use ahc_ipc::Group;
use ahc_msg::{CtlOp, CtlRequest, CtlResponse};
use ahc_remote::{CtlQuery, Reply};
use anyhow::{Result, bail};
use std::path::PathBuf;
use std::time::Duration;

#[derive(clap::Args)]
pub struct CtlArgs {
    /// The group's prefix (default: the one running group).
    #[arg(long)]
    pub prefix: Option<String>,
    #[command(flatten)]
    pub remote: RemoteArgs,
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
    /// negative values are values, not options: `ahc ctl set pid-overshoot.outer.kff -1`); or
    /// slew the sheave on a vessel: `ahc ctl set sheave.y_m -5` (ship frame, m; docs/vessel.md).
    #[command(allow_negative_numbers = true)]
    Set { path: String, value: f64 },
    /// The parameters a loop of each kind takes: key, unit, domain, what it is (no group needed;
    /// the table of docs/controllers.md).
    Describe,
    /// Pay the load out at SPEED m/s while compensating (at most the operator's share of the
    /// winch's rope speed), until `stop`, `goto` or the deepest wire-out.
    Lower { speed: f64 },
    /// Haul the load in at SPEED m/s while compensating, until `stop`, `goto` or the shallowest
    /// wire-out.
    Hoist { speed: f64 },
    /// Bring the operator's payout to rest (the compensation goes on; the run does not stop).
    Stop,
    /// Go to WIRE_OUT m of rope out below the sheave, at `--speed` m/s (default: the operator's
    /// top speed).
    Goto {
        wire_out: f64,
        #[arg(long)]
        speed: Option<f64>,
    },
    /// Compensate the heave again (blended in over 3 s from where the drum is).
    Engage,
    /// Stop compensating (blended out over 3 s; then the drum holds the operator's trajectory
    /// and the load moves with the ship).
    Disengage,
}

/// How to reach a group: a remote bridge's zenoh endpoint, and the TLS files for it.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct RemoteArgs {
    /// Reach the group through its remote bridge (`[remote]` in its run file) at this zenoh
    /// endpoint, `tcp/HOST:PORT` or `tls/HOST:PORT`, instead of on this machine.
    #[arg(long, value_name = "ENDPOINT")]
    pub remote: Option<String>,
    /// TLS: the CA that signed the bridge's certificate (PEM).
    #[arg(long, value_name = "PEM", requires = "remote")]
    pub tls_ca: Option<PathBuf>,
    /// TLS: this client's certificate and private key (PEM), which a bridge with control on
    /// requires.
    #[arg(long, value_name = "PEM", requires_all = ["remote", "tls_key"])]
    pub tls_cert: Option<PathBuf>,
    #[arg(long, value_name = "PEM", requires = "tls_cert")]
    pub tls_key: Option<PathBuf>,
}

pub fn main(args: CtlArgs) -> Result<()> {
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
    let query = match &args.cmd {
        CtlCmd::List => CtlQuery::new(CtlOp::List, "", 0.0),
        CtlCmd::Status => CtlQuery::new(CtlOp::Status, "", 0.0),
        CtlCmd::Switch { name } => CtlQuery::new(CtlOp::Switch, name, 0.0),
        CtlCmd::Set { path, value } => CtlQuery::new(CtlOp::Set, path, *value),
        CtlCmd::Lower { speed } => CtlQuery::new(CtlOp::Lower, "", *speed),
        CtlCmd::Hoist { speed } => CtlQuery::new(CtlOp::Hoist, "", *speed),
        CtlCmd::Stop => CtlQuery::new(CtlOp::Stop, "", 0.0),
        CtlCmd::Engage => CtlQuery::new(CtlOp::Engage, "", 0.0),
        CtlCmd::Disengage => CtlQuery::new(CtlOp::Disengage, "", 0.0),
        CtlCmd::Goto { wire_out, speed } => {
            let speed = speed.map_or(String::new(), |v| v.to_string());
            CtlQuery::new(CtlOp::Goto, &speed, *wire_out)
        }
        CtlCmd::Describe => {
            print!("{}", ahc_control::markdown_table());
            return Ok(());
        }
    };
    let replies = Link::open(args.prefix, &args.remote)?.request(&query)?;
    for r in &replies {
        println!("{}", r.text);
    }
    if replies.iter().all(|r| r.accepted) {
        Ok(())
    } else {
        bail!("refused")
    }
}

/// A running group, on this machine (iceoryx2) or through its remote bridge (zenoh).
pub enum Link {
    Local(String),
    Remote(ahc_remote::Client),
}

impl Link {
    /// The group `prefix` (or the one running), where `remote` says.
    pub fn open(prefix: Option<String>, remote: &RemoteArgs) -> Result<Self> {
        let Some(endpoint) = &remote.remote else {
            return Ok(Self::Local(resolve_prefix(prefix)?));
        };
        let tls = ahc_remote::ClientTls {
            ca: remote.tls_ca.clone(),
            cert: remote.tls_cert.clone(),
            key: remote.tls_key.clone(),
        };
        let client = ahc_remote::Client::connect(endpoint, &tls, prefix.as_deref(), REPLY_TIMEOUT)
            .map_err(|e| match e {
                ahc_remote::RemoteError::Connect(..) if remote.tls_cert.is_none() => {
                    anyhow::anyhow!(
                        "{e}\n(refused or unreachable: a bridge with control on takes only clients that present a certificate its CA signed, --tls-cert and --tls-key)"
                    )
                }
                e => e.into(),
            })?;
        Ok(Self::Remote(client))
    }

    pub fn prefix(&self) -> &str {
        match self {
            Self::Local(p) => p,
            Self::Remote(c) => &c.prefix,
        }
    }

    /// rt-controller's replies to `q`.
    pub fn request(&self, q: &CtlQuery) -> Result<Vec<Reply>> {
        match self {
            Self::Local(prefix) => {
                let Some(req) = q.request() else {
                    bail!("unknown operation '{}'", q.op);
                };
                Ok(request(prefix, req)?.iter().map(Reply::from).collect())
            }
            Self::Remote(c) => Ok(c.request(q, REPLY_TIMEOUT)?),
        }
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

/// How long `ahc ctl` (and `ahc top`) wait for the group's replies.
pub const REPLY_TIMEOUT: Duration = Duration::from_secs(3);

/// Sends `req` to the rt-controller of group `prefix` and returns its replies (all of them, up to
/// the one marked last), or an error if none comes within [`REPLY_TIMEOUT`].
pub fn request(prefix: &str, req: CtlRequest) -> Result<Vec<CtlResponse>> {
    let group = Group::join(prefix, &format!("ahc-ctl-{}", std::process::id()))?;
    Ok(group.request(req, REPLY_TIMEOUT)?)
}

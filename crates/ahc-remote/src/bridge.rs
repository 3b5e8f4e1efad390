//! The bridge: the monitor's outward iceoryx2 topics → zenoh, and zenoh queries → rt-controller's
//! request-response. It runs in `remote-bridge`, a process of its own at normal priority, off the
//! controller's core; it subscribes only to the monitor's topics, which lose their oldest samples
//! when a reader falls behind (safe overflow), so a stalled network never reaches the group.

use crate::{CtlQuery, RemoteError, Reply, encode, from_cbor, keys, to_cbor, zerr};
use ahc_config::RemoteConfig;
use ahc_ipc::{Group, Sub, next};
use ahc_msg::{GroupEvent, LiveRow, WindowSummary};
use std::time::Duration;
use zenoh::handlers::FifoChannelHandler;
use zenoh::pubsub::Publisher;
use zenoh::qos::CongestionControl;
use zenoh::query::{Query, Queryable};
use zenoh::{Session, Wait};

/// How long the bridge waits for rt-controller's replies to one query.
pub const REPLY_TIMEOUT: Duration = Duration::from_secs(2);

/// Why a change was refused without asking the group.
pub const CONTROL_OFF: &str =
    "control over the network is off for this group ([remote] control = false in its run file)";

pub struct Bridge {
    prefix: String,
    group: Group,
    live: Sub<LiveRow>,
    window: Sub<WindowSummary>,
    event: Sub<GroupEvent>,
    out: Outputs,
    ctl: Queryable<FifoChannelHandler<Query>>,
    control: bool,
    live_every: u64,
    /// Kept last: the declarations above are undeclared before the session closes.
    _session: Session,
}

struct Outputs {
    live: Publisher<'static>,
    window: Publisher<'static>,
    event: Publisher<'static>,
}

/// What one [`Bridge::pump`] forwarded, and the control queries it answered.
#[derive(Debug, Default)]
pub struct Pumped {
    pub live: u64,
    pub windows: u64,
    pub events: u64,
    /// Each query, and whether the group accepted it (refusals included).
    pub queries: Vec<(CtlQuery, bool)>,
}

impl Bridge {
    /// Opens the zenoh session of `cfg` and joins group `group` (its monitor already running).
    pub fn open(group: Group, cfg: &RemoteConfig) -> Result<Self, RemoteError> {
        let session = zenoh::open(crate::bridge_config(cfg)?)
            .wait()
            .map_err(|e| RemoteError::Connect(cfg.listen.join(", "), e.to_string()))?;
        let prefix = group.prefix.clone();
        let publisher = |key: String, cc: CongestionControl| {
            session
                .declare_publisher(key)
                .congestion_control(cc)
                .express(true)
                .wait()
                .map_err(zerr)
        };
        // Live rows may be dropped on a congested link (the next comes in 1/live_hz s); windows
        // and events are few and wait for room.
        let out = Outputs {
            live: publisher(keys::live(&prefix), CongestionControl::Drop)?,
            window: publisher(keys::window(&prefix), CongestionControl::Block)?,
            event: publisher(keys::event(&prefix), CongestionControl::Block)?,
        };
        let ctl = session
            .declare_queryable(keys::ctl(&prefix))
            .wait()
            .map_err(zerr)?;
        let (l, w, e) = (
            group.service::<LiveRow>()?,
            group.service::<WindowSummary>()?,
            group.service::<GroupEvent>()?,
        );
        Ok(Self {
            live: group.subscriber(&l)?,
            window: group.subscriber(&w)?,
            event: group.subscriber(&e)?,
            prefix,
            group,
            out,
            ctl,
            control: cfg.control,
            live_every: cfg.live_every,
            _session: session,
        })
    }

    /// Forwards everything waiting on the monitor's topics and answers the waiting queries.
    /// Call it every few milliseconds (`remote-bridge` does every 5 ms).
    pub fn pump(&self) -> Result<Pumped, RemoteError> {
        let mut n = Pumped::default();
        while let Some(r) = next(&self.live) {
            if (r.seq / ahc_msg::LIVE_STRIDE).is_multiple_of(self.live_every) {
                self.out.live.put(encode(&r)).wait().map_err(zerr)?;
                n.live += 1;
            }
        }
        while let Some(w) = next(&self.window) {
            self.out.window.put(encode(&w)).wait().map_err(zerr)?;
            n.windows += 1;
        }
        while let Some(e) = next(&self.event) {
            self.out.event.put(encode(&e)).wait().map_err(zerr)?;
            n.events += 1;
        }
        while let Ok(Some(q)) = self.ctl.try_recv() {
            n.queries.push(self.answer(&q)?);
        }
        Ok(n)
    }

    /// One query: decoded, refused if it would change the group and control is off, else put to
    /// rt-controller; the replies go back as CBOR.
    fn answer(&self, q: &Query) -> Result<(CtlQuery, bool), RemoteError> {
        let query = q
            .payload()
            .map(|p| from_cbor::<CtlQuery>("control query", &p.to_bytes()));
        let refuse = |text: String| {
            vec![Reply {
                accepted: false,
                tick: 0,
                text,
            }]
        };
        let (query, replies) = match query {
            None => (None, refuse("a control query carries a CtlQuery".into())),
            Some(Err(e)) => (None, refuse(e.to_string())),
            Some(Ok(cq)) => {
                let replies = if cq.changes() && !self.control {
                    refuse(CONTROL_OFF.into())
                } else {
                    match cq.request() {
                        None => refuse(format!("unknown operation '{}'", cq.op)),
                        Some(req) => match self.group.request(req, REPLY_TIMEOUT) {
                            Ok(rs) => rs.iter().map(Reply::from).collect(),
                            Err(e) => refuse(e.to_string()),
                        },
                    }
                };
                (Some(cq), replies)
            }
        };
        q.reply(keys::ctl(&self.prefix), to_cbor(&replies))
            .wait()
            .map_err(zerr)?;
        let accepted = replies.iter().all(|r| r.accepted);
        let query = query.unwrap_or(CtlQuery {
            op: "?".into(),
            arg: String::new(),
            value: 0.0,
        });
        Ok((query, accepted))
    }
}

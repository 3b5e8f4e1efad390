//! The client side: a zenoh session on the bridge's endpoint, the group found by its prefix, its
//! topics as [`Feed`]s, its control as [`Client::request`].

use crate::{ClientTls, CtlQuery, RemoteError, Reply, decode, from_cbor, keys, to_cbor, zerr};
use ahc_msg::CtlOp;
use iceoryx2::prelude::ZeroCopySend;
use serde::de::DeserializeOwned;
use std::marker::PhantomData;
use std::time::Duration;
use zenoh::handlers::FifoChannelHandler;
use zenoh::pubsub::Subscriber;
use zenoh::sample::Sample;
use zenoh::{Session, Wait};

pub struct Client {
    session: Session,
    pub endpoint: String,
    pub prefix: String,
}

/// The samples of one topic of the group, as they arrive.
pub struct Feed<T> {
    sub: Subscriber<FifoChannelHandler<Sample>>,
    _t: PhantomData<T>,
}

impl<T: ZeroCopySend + DeserializeOwned> Feed<T> {
    /// The next sample waiting, if any (`Err`: one arrived that this program cannot read).
    pub fn try_next(&self) -> Option<Result<T, RemoteError>> {
        let s = self.sub.try_recv().ok().flatten()?;
        Some(decode(&s.payload().to_bytes()))
    }

    /// The next sample, waiting at most `timeout`.
    pub fn next_timeout(&self, timeout: Duration) -> Option<Result<T, RemoteError>> {
        let s = self.sub.recv_timeout(timeout).ok().flatten()?;
        Some(decode(&s.payload().to_bytes()))
    }
}

impl Client {
    /// Connects to the bridge at `endpoint` and finds the group: `prefix`, or the one group that
    /// answers there. Fails if the bridge refuses the session (mutual TLS without a certificate
    /// its CA signed) or cannot be reached.
    pub fn connect(
        endpoint: &str,
        tls: &ClientTls,
        prefix: Option<&str>,
        timeout: Duration,
    ) -> Result<Self, RemoteError> {
        let session = zenoh::open(crate::client_config(endpoint, tls)?)
            .wait()
            .map_err(|e| RemoteError::Connect(endpoint.into(), e.to_string()))?;
        let mut c = Self {
            session,
            endpoint: endpoint.into(),
            prefix: String::new(),
        };
        c.prefix = match prefix {
            Some(p) => p.into(),
            None => c.find_group(timeout)?,
        };
        Ok(c)
    }

    /// The prefix of the one group whose bridge answers on this session.
    fn find_group(&self, timeout: Duration) -> Result<String, RemoteError> {
        let replies = self
            .session
            .get(keys::ANY_CTL)
            .payload(to_cbor(&CtlQuery::new(CtlOp::Status, "", 0.0)))
            .timeout(timeout)
            .wait()
            .map_err(zerr)?;
        let mut found: Vec<String> = Vec::new();
        while let Ok(r) = replies.recv() {
            if let Ok(s) = r.result()
                && let Some(p) = keys::prefix_of(s.key_expr().as_str())
                && !found.iter().any(|f| f == p)
            {
                found.push(p.to_string());
            }
        }
        match found.as_slice() {
            [] => Err(RemoteError::NoGroup(format!(
                "no AHC group answers at {} (is its run file's [remote] enabled?)",
                self.endpoint
            ))),
            [one] => Ok(one.clone()),
            many => Err(RemoteError::NoGroup(format!(
                "several groups answer at {} ({}): choose one with --prefix",
                self.endpoint,
                many.join(", ")
            ))),
        }
    }

    /// Puts `q` to the group's rt-controller through its bridge; its replies.
    pub fn request(&self, q: &CtlQuery, timeout: Duration) -> Result<Vec<Reply>, RemoteError> {
        let replies = self
            .session
            .get(keys::ctl(&self.prefix))
            .payload(to_cbor(q))
            .timeout(timeout)
            .wait()
            .map_err(zerr)?;
        let Ok(r) = replies.recv() else {
            return Err(RemoteError::NoReply(
                format!("the group '{}' at {}", self.prefix, self.endpoint),
                timeout,
            ));
        };
        match r.result() {
            Ok(s) => from_cbor("control reply", &s.payload().to_bytes()),
            Err(e) => Err(RemoteError::Refused(
                String::from_utf8_lossy(&e.payload().to_bytes()).into_owned(),
            )),
        }
    }

    /// The samples on the group's key `key` (one of [`keys`]) from now on.
    pub fn feed<T>(&self, key: String) -> Result<Feed<T>, RemoteError> {
        let sub = self.session.declare_subscriber(key).wait().map_err(zerr)?;
        Ok(Feed {
            sub,
            _t: PhantomData,
        })
    }

    pub fn live(&self) -> Result<Feed<ahc_msg::LiveRow>, RemoteError> {
        self.feed(keys::live(&self.prefix))
    }

    pub fn windows(&self) -> Result<Feed<ahc_msg::WindowSummary>, RemoteError> {
        self.feed(keys::window(&self.prefix))
    }

    pub fn events(&self) -> Result<Feed<ahc_msg::GroupEvent>, RemoteError> {
        self.feed(keys::event(&self.prefix))
    }
}

//! The services of one AHC process group, all opened through [`Group::service`] with one set of
//! settings: iceoryx2 fixes a service's limits when the first process creates it and refuses an
//! opener that asks for more, so every process must ask for exactly the same.
//!
//! Service names are `<prefix>/<topic>`; two groups with different prefixes never see each other.

use ahc_msg::{CtlRequest, CtlResponse};
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::Service as _;
use iceoryx2::service::port_factory::PortFactory as _;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory;
use std::time::{Duration, Instant};

mod topology;
pub use topology::{Member, TOPICS, Timing, Topic, TopicInfo};

/// The settings of every service; fixed at creation. The buffer holds 256 samples per subscriber:
/// the monitor drains every 10 ms in realtime mode, and in lockstep the feeder runs at most
/// [`LOCKSTEP_WINDOW`] ticks ahead of the monitor.
pub const SUBSCRIBER_BUFFER: usize = 256;
pub const MAX_PUBLISHERS: usize = 2;
pub const MAX_SUBSCRIBERS: usize = 8;
pub const MAX_NODES: usize = 16;
/// How far (ticks) the feeder may run ahead of the monitor in lockstep.
pub const LOCKSTEP_WINDOW: u64 = 64;

#[derive(Debug, thiserror::Error)]
pub enum IpcError {
    #[error("service name '{0}': {1}")]
    Name(String, String),
    #[error("creating the iceoryx2 node '{0}': {1}")]
    Node(String, String),
    #[error("opening service '{0}': {1}")]
    Service(String, String),
    #[error("creating a port on '{0}': {1}")]
    Port(String, String),
    #[error(
        "{process} opens topic '{topic}' as its {role}, which the group's topology does not declare"
    )]
    Undeclared {
        process: &'static str,
        topic: &'static str,
        role: &'static str,
    },
    #[error("'{0}' did not get its peers within {1:?}: {2}")]
    NotConnected(String, Duration, String),
    #[error("no AHC group with prefix '{0}' is running")]
    NoGroup(String),
    #[error("no reply from the group '{0}' within {1:?} (is its rt-controller running?)")]
    NoReply(String, Duration),
    #[error("request to the group '{0}': {1}")]
    Request(String, String),
}

pub type Service<T> = PortFactory<ipc::Service, T, ()>;
pub type ControlService = iceoryx2::service::port_factory::request_response::PortFactory<
    ipc::Service,
    CtlRequest,
    (),
    CtlResponse,
    (),
>;
pub type Pub<T> = Publisher<ipc::Service, T, ()>;
pub type Sub<T> = Subscriber<ipc::Service, T, ()>;

/// One process's membership of a group: its iceoryx2 node and the group's prefix.
pub struct Group {
    pub node: Node<ipc::Service>,
    pub prefix: String,
}

/// iceoryx2's settings for this user, written once: iceoryx2's own (its config file if it finds
/// one, else its defaults), except that a user other than root, with iceoryx2's default folder,
/// gets a folder and a file prefix of their own (`/tmp/iceoryx2-<uid>/`, `iox2_<uid>_` in
/// `/dev/shm`): two users on one machine then never share, or block, each other's nodes and
/// shared memory (root's folder is mode 0750: another user's processes failed in it with an
/// `InternalError`). Root keeps iceoryx2's defaults, where iceoryx2's own tools look.
pub fn config() -> &'static Config {
    static CONFIG: std::sync::OnceLock<Config> = std::sync::OnceLock::new();
    CONFIG.get_or_init(|| {
        let mut c = Config::global_config().clone();
        // SAFETY: plain syscall.
        let uid = unsafe { libc::getuid() };
        if uid != 0 && c.global.root_path() == "/tmp/iceoryx2/" {
            let root = Path::new(format!("/tmp/iceoryx2-{uid}/").as_bytes());
            let prefix = FileName::new(format!("iox2_{uid}_").as_bytes());
            if let (Ok(root), Ok(prefix)) = (root, prefix) {
                c.global.set_root_path(&root);
                c.global.prefix = prefix;
            }
        }
        c
    })
}

impl Group {
    /// Creates the node `name` (creation also cleans up the resources of dead nodes). Signal
    /// handling is left to the process (it stops at a tick boundary).
    pub fn join(prefix: &str, name: &str) -> Result<Self, IpcError> {
        // iceoryx2 warns on every start that it runs without a config file; only errors matter here
        // (IOX2_LOG_LEVEL overrides).
        set_log_level_from_env_or(LogLevel::Error);
        let node_name =
            NodeName::new(name).map_err(|e| IpcError::Name(name.into(), format!("{e:?}")))?;
        let node = NodeBuilder::new()
            .config(config())
            .name(&node_name)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| IpcError::Node(name.into(), format!("{e:?}")))?;
        Ok(Self {
            node,
            prefix: prefix.into(),
        })
    }

    pub fn service_name<T: Topic>(&self) -> String {
        format!("{}/{}", self.prefix, T::NAME)
    }

    /// Opens (or creates) the service of topic `T` with the group's one set of settings.
    pub fn service<T: Topic>(&self) -> Result<Service<T>, IpcError> {
        let name = self.service_name::<T>();
        let sn =
            ServiceName::new(&name).map_err(|e| IpcError::Name(name.clone(), format!("{e:?}")))?;
        self.node
            .service_builder(&sn)
            .publish_subscribe::<T>()
            .max_publishers(MAX_PUBLISHERS)
            .max_subscribers(MAX_SUBSCRIBERS)
            .max_nodes(MAX_NODES)
            .history_size(0)
            .subscriber_max_buffer_size(SUBSCRIBER_BUFFER)
            .enable_safe_overflow(true)
            .open_or_create()
            .map_err(|e| IpcError::Service(name, format!("{e:?}")))
    }

    /// The service name of the control service (request-response, `ahc ctl` → rt-controller).
    pub fn control_name(&self) -> String {
        format!("{}/control", self.prefix)
    }

    /// Opens (or creates) the control service with its one set of settings.
    pub fn control(&self) -> Result<ControlService, IpcError> {
        let name = self.control_name();
        let sn =
            ServiceName::new(&name).map_err(|e| IpcError::Name(name.clone(), format!("{e:?}")))?;
        self.node
            .service_builder(&sn)
            .request_response::<CtlRequest, CtlResponse>()
            .max_clients(4)
            .max_servers(1)
            .max_nodes(MAX_NODES)
            .max_active_requests_per_client(2)
            .max_response_buffer_size(32)
            .open_or_create()
            .map_err(|e| IpcError::Service(name, format!("{e:?}")))
    }

    /// Opens the control service only if a group created it (`ahc ctl` must not create one).
    pub fn control_if_running(&self) -> Result<Option<ControlService>, IpcError> {
        let name = self.control_name();
        let sn =
            ServiceName::new(&name).map_err(|e| IpcError::Name(name.clone(), format!("{e:?}")))?;
        let exists = ipc::Service::does_exist(&sn, config(), MessagingPattern::RequestResponse)
            .map_err(|e| IpcError::Service(name.clone(), format!("{e:?}")))?;
        if !exists {
            return Ok(None);
        }
        self.control().map(Some)
    }

    /// Sends `req` to the group's rt-controller and returns its replies (all of them, up to the
    /// one marked last), or [`IpcError::NoReply`] if they do not come within `timeout`. Not for a
    /// real-time path: it creates a client port and sleeps 1 ms between polls.
    pub fn request(
        &self,
        req: CtlRequest,
        timeout: Duration,
    ) -> Result<Vec<CtlResponse>, IpcError> {
        let failed = |e: String| IpcError::Request(self.prefix.clone(), e);
        let Some(svc) = self.control_if_running()? else {
            return Err(IpcError::NoGroup(self.prefix.clone()));
        };
        let client = svc
            .client_builder()
            .create()
            .map_err(|e| failed(format!("{e:?}")))?;
        let req = CtlRequest {
            id: request_id(),
            ..req
        };
        let pending = client
            .send_copy(req)
            .map_err(|e| failed(format!("sending: {e:?}")))?;
        let t0 = Instant::now();
        let mut replies = Vec::new();
        loop {
            match pending.receive() {
                Ok(Some(r)) if r.request_id != req.id => {} // another's, late (CtlResponse)
                Ok(Some(r)) => {
                    let r: CtlResponse = *r;
                    replies.push(r);
                    if r.last == 1 {
                        return Ok(replies);
                    }
                }
                Ok(None) if t0.elapsed() > timeout => {
                    return Err(IpcError::NoReply(self.prefix.clone(), timeout));
                }
                Ok(None) => std::thread::sleep(Duration::from_millis(1)),
                Err(e) => return Err(failed(format!("receiving: {e:?}"))),
            }
        }
    }

    pub fn publisher<T: Topic>(&self, svc: &Service<T>) -> Result<Pub<T>, IpcError> {
        svc.publisher_builder()
            .create()
            .map_err(|e| IpcError::Port(self.service_name::<T>(), format!("{e:?}")))
    }

    pub fn subscriber<T: Topic>(&self, svc: &Service<T>) -> Result<Sub<T>, IpcError> {
        svc.subscriber_builder()
            .buffer_size(SUBSCRIBER_BUFFER)
            .create()
            .map_err(|e| IpcError::Port(self.service_name::<T>(), format!("{e:?}")))
    }
}

/// An id for a control request: the process id and a count in it, unique among the clients
/// alive on a machine (a late reply is for a client that has gone, with another pid).
fn request_id() -> u64 {
    static COUNT: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
    let n = COUNT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    (u64::from(std::process::id()) << 32) | u64::from(n)
}

/// Whether a service has its whole group on it: one publisher and the subscribers its topic
/// declares ([`Topic::SUBSCRIBED_BY`]; observers such as `ahc top` may add to them).
pub fn connected<T: Topic>(svc: &Service<T>) -> bool {
    let d = svc.dynamic_config();
    d.number_of_publishers() >= 1 && d.number_of_subscribers() >= T::SUBSCRIBED_BY.len()
}

/// Counts of a service, for error messages.
pub fn describe<T: Topic>(svc: &Service<T>) -> String {
    let d = svc.dynamic_config();
    format!(
        "{}: {} publisher(s), {}/{} subscriber(s)",
        T::NAME,
        d.number_of_publishers(),
        d.number_of_subscribers(),
        T::SUBSCRIBED_BY.len()
    )
}

/// Polls `ready` every millisecond until it holds or `timeout` passes.
pub fn wait_until(
    what: &str,
    timeout: Duration,
    mut ready: impl FnMut() -> bool,
    describe: impl Fn() -> String,
) -> Result<(), IpcError> {
    let t0 = Instant::now();
    while !ready() {
        if t0.elapsed() > timeout {
            return Err(IpcError::NotConnected(what.into(), timeout, describe()));
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    Ok(())
}

/// Sends a copy of `v`. Allocation-free. Returns false if the sample could not be sent.
#[inline]
pub fn send<T: Topic>(p: &Pub<T>, v: T) -> bool {
    p.send_copy(v).is_ok()
}

/// Drains `s` and returns the newest sample (realtime mode: the freshest value wins).
#[inline]
pub fn latest<T: Topic>(s: &Sub<T>) -> Option<T> {
    let mut last = None;
    while let Ok(Some(sample)) = s.receive() {
        last = Some(*sample);
    }
    last
}

/// The oldest sample not yet received (lockstep: samples are consumed in order).
#[inline]
pub fn next<T: Topic>(s: &Sub<T>) -> Option<T> {
    match s.receive() {
        Ok(Some(sample)) => Some(*sample),
        _ => None,
    }
}

/// Removes what dead nodes left behind (their ports and the services only they held).
/// Returns (cleaned, failed).
pub fn cleanup_dead_nodes() -> (usize, usize) {
    set_log_level_from_env_or(LogLevel::Error);
    let (mut ok, mut failed) = (0, 0);
    let _ = Node::<ipc::Service>::list(config(), |state| {
        if let NodeState::Dead(view) = state {
            // Bounded: a cleanup that cannot get the node's lock gives up instead of hanging.
            match view.blocking_remove_stale_resources(Duration::from_millis(500)) {
                Ok(()) => ok += 1,
                Err(_) => failed += 1,
            }
        }
        CallbackProgression::Continue
    });
    (ok, failed)
}

/// iceoryx2's folder for this machine (its nodes and service descriptions), and whether this user
/// may write it: a folder left by another user (root ran a group first: mode 0750) makes every
/// process fail with an `InternalError`. `Err` names the folder, its owner and its mode.
pub fn check_root_access() -> Result<std::path::PathBuf, String> {
    use std::os::unix::fs::MetadataExt;
    let root = std::path::PathBuf::from(config().global.root_path().to_string());
    let Ok(meta) = std::fs::metadata(&root) else {
        return Ok(root); // not there yet: the first node creates it
    };
    let c = std::ffi::CString::new(root.as_os_str().as_encoded_bytes()).unwrap_or_default();
    // SAFETY: access(2) on a NUL-terminated path we own.
    if unsafe { libc::access(c.as_ptr(), libc::W_OK | libc::X_OK) } == 0 {
        Ok(root)
    } else {
        Err(format!(
            "{} belongs to uid {} (mode {:o}) and this user (uid {}) cannot write it: iceoryx2 cannot create its nodes. Remove it as its owner, or run as that user",
            root.display(),
            meta.uid(),
            meta.mode() & 0o7777,
            // SAFETY: plain syscall.
            unsafe { libc::getuid() }
        ))
    }
}

/// The prefixes of the groups whose control service exists. It only looks: a group that was
/// killed still counts until [`cleanup_dead_nodes`] has run (`ahc ctl` and `ahc run` call it
/// first; `ahc doctor` reports and removes nothing).
pub fn running_groups() -> Vec<String> {
    let mut out = Vec::new();
    let _ = ipc::Service::list(config(), |s| {
        let name = s.static_details.name().as_str().to_string();
        // Only the control service is named `<prefix>/control`.
        if let Some(prefix) = name.strip_suffix("/control") {
            out.push(prefix.to_string());
        }
        CallbackProgression::Continue
    });
    out.sort();
    out.dedup();
    out
}

/// Leftovers of killed processes that iceoryx2's own dead-node cleanup does not remove.
#[derive(Debug, Default, Clone, PartialEq)]
pub struct Leftovers {
    /// Dead nodes whose resources were removed, and those that could not be (lock held).
    pub dead_nodes_cleaned: usize,
    pub dead_nodes_failed: usize,
    /// Service descriptions that were never finished (a process killed while creating the
    /// service: iceoryx2 then refuses the service for good, `HangsInCreation`), with the service
    /// name when the file has one.
    pub unfinished_services: Vec<(std::path::PathBuf, Option<String>)>,
    /// Empty iceoryx2 files in the shared-memory folder (one made every later node creation hang
    /// in dead-node cleanup on this VM).
    pub empty_files: Vec<std::path::PathBuf>,
    /// Services of groups (`ahc-<pid>/…`) whose launcher is no longer running.
    pub orphaned_groups: Vec<String>,
}

impl Leftovers {
    pub fn is_empty(&self) -> bool {
        self.dead_nodes_cleaned + self.dead_nodes_failed == 0
            && self.unfinished_services.is_empty()
            && self.empty_files.is_empty()
            && self.orphaned_groups.is_empty()
    }
}

/// A file this old cannot still be in the middle of its creation (which takes milliseconds).
const LEFTOVER_AGE: Duration = Duration::from_secs(1);

/// Finds (and with `remove`, removes) the leftovers of killed groups: dead nodes (bounded wait
/// for their locks), unfinished service descriptions, empty iceoryx2 files, services of groups
/// whose launcher is gone. Only files older than 1 s are touched, so a group starting right now
/// is safe. Never blocks for more than about a second per dead node.
pub fn scan_leftovers(remove: bool) -> Leftovers {
    set_log_level_from_env_or(LogLevel::Error);
    let mut out = Leftovers::default();
    if remove {
        (out.dead_nodes_cleaned, out.dead_nodes_failed) = cleanup_dead_nodes();
    } else {
        let _ = Node::<ipc::Service>::list(config(), |state| {
            if let NodeState::Dead(_) = state {
                out.dead_nodes_failed += 1;
            }
            CallbackProgression::Continue
        });
    }
    let global = &config().global;
    let prefix = global.prefix.to_string();
    let old = |m: &std::fs::Metadata| {
        m.modified().ok().and_then(|t| t.elapsed().ok()) >= Some(LEFTOVER_AGE)
    };
    let service_dir = std::path::PathBuf::from(global.service_dir().to_string());
    for e in std::fs::read_dir(&service_dir)
        .into_iter()
        .flatten()
        .flatten()
    {
        let path = e.path();
        let Ok(meta) = e.metadata() else { continue };
        // A finished description is made read-only; one still writable (or empty) is unfinished.
        if !meta.is_file() || !old(&meta) || (meta.permissions().readonly() && meta.len() > 0) {
            continue;
        }
        let name = std::fs::read_to_string(&path).ok().and_then(|t| {
            t.lines()
                .find_map(|l| l.strip_prefix("service_name = "))
                .map(|n| n.trim_matches('"').to_string())
        });
        if remove {
            let _ = std::fs::remove_file(&path);
        }
        out.unfinished_services.push((path, name));
    }
    for dir in ["/dev/shm", &global.root_path().to_string()] {
        for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
            let path = e.path();
            let Ok(meta) = e.metadata() else { continue };
            let ours = e.file_name().to_string_lossy().starts_with(&prefix);
            if ours && meta.is_file() && meta.len() == 0 && old(&meta) {
                if remove {
                    let _ = std::fs::remove_file(&path);
                }
                out.empty_files.push(path);
            }
        }
    }
    // Groups named after their launcher's pid whose launcher is gone (their nodes are dead and were
    // cleaned above, so their services are normally gone too; any left are listed here).
    let mut groups = Vec::new();
    let _ = ipc::Service::list(config(), |s| {
        let name = s.static_details.name().as_str().to_string();
        if let Some((prefix, _)) = name.split_once('/')
            && let Some(pid) = prefix
                .strip_prefix("ahc-")
                .and_then(|p| p.parse::<u32>().ok())
            && !std::path::Path::new(&format!("/proc/{pid}")).exists()
        {
            groups.push(prefix.to_string());
        }
        CallbackProgression::Continue
    });
    groups.sort();
    groups.dedup();
    out.orphaned_groups = groups;
    out
}

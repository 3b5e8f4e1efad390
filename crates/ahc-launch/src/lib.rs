//! The launcher of the AHC group as a library (`ahc run` is argument parsing and printing over
//! it): the four processes of [`ProcessName::ALL`] started as one process group, connected, put on
//! one clock, supervised (a death or a hang handled by the process's `[supervision]` policy) and
//! stopped together; the remote bridge beside them.
//!
//! ```text
//! claim_prefix → check_machine → Group::start → wait_connected → start_clock → supervise → Outcome
//! ```
//!
//! Nothing here runs at 1 kHz: the supervisor wakes every 2 ms, on the launcher's own thread.

mod claim;
mod group;
mod heartbeat;
mod procs;

pub use ahc_config::ProcessName;
pub use claim::{PrefixClaim, check_binaries, check_shm, claim_prefix, probe_out};
pub use group::{Group, Launch, Outcome};
pub use procs::{REMOTE_BRIDGE, describe_status};

use std::path::PathBuf;

/// Why the group could not be started or kept.
#[derive(Debug, thiserror::Error)]
pub enum LaunchError {
    #[error("starting {name}: {source}")]
    Spawn {
        name: &'static str,
        source: std::io::Error,
    },
    #[error("{0} before the group was connected")]
    DiedStarting(String),
    #[error("the processes did not connect within {0:.0} s")]
    ConnectTimeout(f64),
    #[error("interrupted while starting")]
    Interrupted,
    #[error("the launcher's heartbeat subscriptions: {0}")]
    Heartbeat(#[from] ahc_ipc::IpcError),
    #[error("--prefix '{0}': letters, digits, '-' and '_' only, 1 to {max} of them", max = ahc_config::MAX_PREFIX_LEN)]
    BadPrefix(String),
    #[error(
        "prefix '{prefix}' is in use by a running group (launcher pid {pid}; {}): choose another --prefix, or stop that group",
        lock.display()
    )]
    PrefixLocked {
        prefix: String,
        pid: String,
        lock: PathBuf,
    },
    #[error("prefix '{0}' is in use: a group's control service exists under it")]
    PrefixHasService(String),
    #[error("opening {}: {source}", path.display())]
    Lock {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error(
        "/dev/shm has {free_mb:.1} MB free; a group maps about 3 MB of shared memory and this launcher asks for {needed_mb} MB free (a full tmpfs kills a process with SIGBUS when it first touches a page): free it (`ahc clean`, or remove what fills it)"
    )]
    ShmFull { free_mb: f64, needed_mb: u64 },
    #[error("the run folder {} cannot be written: {source}", path.display())]
    OutNotWritable {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{} not found next to ahc: build the workspace first (cargo build --release)", .0.display())]
    MissingBinary(PathBuf),
    #[error("{0}")]
    Root(String),
}

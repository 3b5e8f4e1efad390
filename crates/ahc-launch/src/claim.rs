//! What is checked before anything is created: one group per prefix, room in `/dev/shm`, a
//! writable run folder, the binaries built.

use crate::{LaunchError, ProcessName, REMOTE_BRIDGE};
use std::path::{Path, PathBuf};

/// One group per prefix: the launcher holds an exclusive lock on `/tmp/ahc-<prefix>.lock` (with
/// its pid inside) for its lifetime; the kernel releases it when the launcher dies, however it
/// dies. A second launcher with the same prefix is refused before it creates anything, naming
/// the first; so is a prefix whose control service already exists (a group started otherwise).
pub fn claim_prefix(prefix: &str) -> Result<PrefixClaim, LaunchError> {
    use std::io::{Read, Seek, Write};
    use std::os::unix::io::AsRawFd;
    if prefix.is_empty()
        || prefix.len() > ahc_config::MAX_PREFIX_LEN
        || !ahc_config::prefix_chars_valid(prefix)
    {
        return Err(LaunchError::BadPrefix(prefix.into()));
    }
    let path = std::env::temp_dir().join(format!("ahc-{prefix}.lock"));
    let mut f = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(&path)
        .or_else(|_| std::fs::File::open(&path))
        .map_err(|source| LaunchError::Lock {
            path: path.clone(),
            source,
        })?;
    // SAFETY: plain syscall on an open descriptor.
    if unsafe { libc::flock(f.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) } != 0 {
        let mut pid = String::new();
        let _ = f.read_to_string(&mut pid);
        return Err(LaunchError::PrefixLocked {
            prefix: prefix.into(),
            pid: pid.trim().into(),
            lock: path,
        });
    }
    ahc_ipc::cleanup_dead_nodes();
    if ahc_ipc::running_groups().iter().any(|g| g == prefix) {
        return Err(LaunchError::PrefixHasService(prefix.into()));
    }
    let _ = f.set_len(0);
    let _ = f.rewind();
    let _ = write!(f, "{}", std::process::id());
    Ok(PrefixClaim { _file: f, path })
}

/// The held lock of [`claim_prefix`]; its file is removed when the launcher ends normally (after
/// a kill the lock is released by the kernel and the file is reused).
pub struct PrefixClaim {
    _file: std::fs::File,
    path: PathBuf,
}

impl Drop for PrefixClaim {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// What a group maps in `/dev/shm` (measured: about 2.4 MB touched, 30 files, for the default
/// run), with room to spare; less free space than this is refused before start, instead of a
/// process dying of SIGBUS when a page of a full tmpfs is first touched.
const SHM_NEEDED_BYTES: u64 = 16 << 20;

pub fn check_shm() -> Result<(), LaunchError> {
    let path = c"/dev/shm";
    // SAFETY: statvfs fills the struct we own; a zeroed one is a valid argument.
    let mut st: libc::statvfs = unsafe { std::mem::zeroed() };
    if unsafe { libc::statvfs(path.as_ptr(), &mut st) } != 0 {
        return Ok(()); // no /dev/shm to check (iceoryx2 will say what it misses)
    }
    let free = st.f_bavail as u64 * st.f_frsize as u64;
    if free < SHM_NEEDED_BYTES {
        return Err(LaunchError::ShmFull {
            free_mb: free as f64 / 1e6,
            needed_mb: SHM_NEEDED_BYTES >> 20,
        });
    }
    Ok(())
}

/// The run folder can be written: created, a probe file written and removed, before any process
/// starts (an unwritable folder found by the monitor only after start-up left dead nodes behind).
pub fn probe_out(out: &Path) -> Result<(), LaunchError> {
    let probe = out.join(format!(".ahc-probe-{}", std::process::id()));
    std::fs::create_dir_all(out)
        .and_then(|()| std::fs::write(&probe, b"probe"))
        .and_then(|()| std::fs::remove_file(&probe))
        .map_err(|source| LaunchError::OutNotWritable {
            path: out.to_path_buf(),
            source,
        })
}

/// The four binaries (and the bridge's, if asked for) are in `bin_dir`.
pub fn check_binaries(bin_dir: &Path, with_bridge: bool) -> Result<(), LaunchError> {
    let bridge = with_bridge.then_some(REMOTE_BRIDGE);
    for name in ProcessName::ALL
        .map(ProcessName::as_str)
        .iter()
        .chain(&bridge)
    {
        let p = bin_dir.join(name);
        if !p.exists() {
            return Err(LaunchError::MissingBinary(p));
        }
    }
    Ok(())
}

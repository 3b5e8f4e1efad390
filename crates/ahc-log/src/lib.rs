//! The log of the six binaries (`ahc`, `mru-feeder`, `rt-controller`, `plant-process`,
//! `monitor`, `remote-bridge`): `tracing` events written to stderr in one format,
//!
//! ```text
//! 2026-12-18T03:04:05.123456Z  WARN rt-controller: real-time setting not applied: …
//! ```
//!
//! the time (UTC), the level, the process name, the message and its fields. `RUST_LOG` filters
//! them (`RUST_LOG=debug`, `RUST_LOG=warn`; default `info`); the launcher forwards each child's
//! lines as they come, prefixed with `[name]`.
//!
//! Not for the 1 kHz paths: an event formats and writes to stderr. The real-time loops hand what
//! they have to say to reporter threads (`ahc_node::report_episodes`), which log it.

use std::fmt;
use tracing::{Event, Subscriber};
use tracing_subscriber::EnvFilter;
use tracing_subscriber::fmt::format::Writer;
use tracing_subscriber::fmt::time::{FormatTime, SystemTime};
use tracing_subscriber::fmt::{FmtContext, FormatEvent, FormatFields};
use tracing_subscriber::registry::LookupSpan;

pub use tracing::{debug, error, info, warn};

/// The level shown when `RUST_LOG` is not set: ours at info, the zenoh engine's (the remote
/// bridge and the `--remote` clients) only from warn (its info lines are its session ids).
pub const DEFAULT_FILTER: &str = "info,zenoh=warn";

/// The format: time, level, process name, message and fields; plain text (no colours: the
/// launcher forwards the lines, and a log on a vessel ends up in a file).
#[derive(Debug, Clone, Copy)]
pub struct Named(pub &'static str);

impl<S, N> FormatEvent<S, N> for Named
where
    S: Subscriber + for<'a> LookupSpan<'a>,
    N: for<'a> FormatFields<'a> + 'static,
{
    fn format_event(
        &self,
        ctx: &FmtContext<'_, S, N>,
        mut w: Writer<'_>,
        event: &Event<'_>,
    ) -> fmt::Result {
        SystemTime.format_time(&mut w)?;
        write!(w, " {:>5} {}: ", event.metadata().level(), self.0)?;
        ctx.field_format().format_fields(w.by_ref(), event)?;
        writeln!(w)
    }
}

/// The filter from `RUST_LOG`, or [`DEFAULT_FILTER`] (also when `RUST_LOG` does not parse).
fn filter() -> EnvFilter {
    EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new(DEFAULT_FILTER))
}

/// Installs the log for process `name` on stderr, once, at the start of `main` (a second call,
/// as in a test binary, keeps the first).
pub fn init(name: &'static str) {
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter())
        .with_ansi(false)
        .event_format(Named(name))
        .with_writer(std::io::stderr)
        .try_init();
}

/// As [`init`], on stdout: the launcher's own lines, in order with its children's that it
/// forwards there.
pub fn init_stdout(name: &'static str) {
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter())
        .with_ansi(false)
        .event_format(Named(name))
        .with_writer(std::io::stdout)
        .try_init();
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;
    use std::sync::{Arc, Mutex};

    #[derive(Clone, Default)]
    struct Buffer(Arc<Mutex<Vec<u8>>>);

    impl Write for Buffer {
        fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
            self.0
                .lock()
                .map_err(|_| std::io::ErrorKind::Other)?
                .extend_from_slice(b);
            Ok(b.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    fn logged(filter: &str, f: impl FnOnce()) -> String {
        let buf = Buffer::default();
        let out = buf.clone();
        let sub = tracing_subscriber::fmt()
            .with_env_filter(EnvFilter::new(filter))
            .with_ansi(false)
            .event_format(Named("rt-controller"))
            .with_writer(move || out.clone())
            .finish();
        tracing::subscriber::with_default(sub, f);
        let bytes = buf.0.lock().unwrap().clone();
        String::from_utf8(bytes).unwrap()
    }

    #[test]
    fn a_line_has_the_time_the_level_the_process_and_the_fields() {
        let text = logged("info", || {
            warn!(tick = 42, "real-time setting not applied");
            debug!("not shown at info");
        });
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 1, "{text}");
        let (time, rest) = lines[0].split_once(' ').unwrap();
        // RFC 3339, UTC.
        assert!(
            time.len() >= 20 && time.ends_with('Z') && time.as_bytes()[10] == b'T',
            "{time}"
        );
        assert_eq!(
            rest,
            " WARN rt-controller: real-time setting not applied tick=42"
        );
    }

    #[test]
    fn the_filter_lets_debug_through_when_asked() {
        let text = logged("debug", || debug!("shown"));
        assert!(text.contains("DEBUG rt-controller: shown"), "{text}");
    }
}

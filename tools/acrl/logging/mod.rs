//! The log lines of the role processes and of the supervisor, through `tracing`: each process
//! writes its events to its standard error (a role's is its `logs/<role>.log`) as lines of
//! [`line`]'s format, stamped with the wall clock and named by the process's role, filtered by
//! `RUST_LOG` (an `EnvFilter`; `info` when unset). The supervisor's children inherit its
//! environment, and so its `RUST_LOG`.
//!
//! Nothing is logged per tick: the lines are the process's start, its state, its end and what
//! goes wrong, so a disabled or enabled filter costs the tick nothing it did not cost before.

mod iceoryx;

pub use acrl_node::log_line as line;
pub use line::{Level, LogLine, parse_line, parse_log};

use acrl_shared::storage::{NO_SPACE_EXIT, is_no_space};
use std::time::{SystemTime, UNIX_EPOCH};
use tracing::{Event, Subscriber};
use tracing_subscriber::filter::{EnvFilter, LevelFilter};
use tracing_subscriber::fmt::format::Writer;
use tracing_subscriber::fmt::{FmtContext, FormatEvent, FormatFields, MakeWriter};
use tracing_subscriber::prelude::*;
use tracing_subscriber::registry::LookupSpan;

/// The variable that chooses which lines are written: `warn`, `debug`, `acrl=debug`, ...
pub const FILTER_VAR: &str = "RUST_LOG";

/// Makes this process write its log lines, named `name` (a role's name or `supervisor`), to its
/// standard error, and iceoryx2's too. A second call (a test in the same process) changes
/// nothing.
pub fn init(name: &str) {
    let spec = std::env::var(FILTER_VAR).unwrap_or_default();
    let _ = tracing_subscriber::registry().with(filter(&spec)).with(layer(name, std::io::stderr)).try_init();
    iceoryx::forward();
}

/// As [`init`] for a role process, whose standard error is its log file in the run folder: a
/// line that cannot be written for lack of space stops the role, as a full disk does wherever
/// the role writes (exit status [`NO_SPACE_EXIT`]), instead of going unseen.
pub fn init_role(name: &str) {
    let spec = std::env::var(FILTER_VAR).unwrap_or_default();
    let _ = tracing_subscriber::registry().with(filter(&spec)).with(layer(name, || RoleLog)).try_init();
    iceoryx::forward();
}

/// A role's standard error, which stops the role when its disk is full.
struct RoleLog;

impl std::io::Write for RoleLog {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        match std::io::stderr().write(buf) {
            Err(e) if is_no_space(&e) => std::process::exit(NO_SPACE_EXIT.into()),
            written => written,
        }
    }

    fn flush(&mut self) -> std::io::Result<()> {
        std::io::stderr().flush()
    }
}

/// The filter of `RUST_LOG`'s value `spec`: `info` when it is empty; a directive that does
/// not parse is left out (with a line saying so) rather than stopping the process.
fn filter(spec: &str) -> EnvFilter {
    EnvFilter::builder().with_default_directive(LevelFilter::INFO.into()).parse_lossy(spec)
}

/// The layer that writes the lines of process `name` to `writer`.
fn layer<S, W>(name: &str, writer: W) -> impl tracing_subscriber::Layer<S>
where
    S: Subscriber + for<'a> LookupSpan<'a>,
    W: for<'w> MakeWriter<'w> + 'static,
{
    // Each event is formatted whole and then written at once, so that the lines of processes
    // sharing a log file (the two sides of a swap) do not interleave.
    tracing_subscriber::fmt::layer()
        .with_ansi(false)
        .event_format(RoleFormat { name: name.to_string() })
        .with_writer(writer)
}

/// The line format: [`line::write_head`], then the event's message and fields.
struct RoleFormat {
    name: String,
}

impl<S, N> FormatEvent<S, N> for RoleFormat
where
    S: Subscriber + for<'a> LookupSpan<'a>,
    N: for<'a> FormatFields<'a> + 'static,
{
    fn format_event(
        &self,
        ctx: &FmtContext<'_, S, N>,
        mut writer: Writer<'_>,
        event: &Event<'_>,
    ) -> std::fmt::Result {
        let level = Level::from(*event.metadata().level());
        line::write_head(&mut writer, wall_ns(), level, &self.name)?;
        ctx.format_fields(writer.by_ref(), event)?;
        writeln!(writer)
    }
}

/// Now, ns since the Unix epoch: the wall clock, which a reader on another machine can place.
fn wall_ns() -> u64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_nanos() as u64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::{Arc, Mutex};

    /// What a subscriber of `spec`'s filter, named `name`, writes of the events `emit` sends.
    fn written(spec: &str, name: &str, emit: impl FnOnce()) -> String {
        let buf = Arc::new(Mutex::new(Vec::new()));
        let sink = buf.clone();
        let make = move || Sink(sink.clone());
        let subscriber = tracing_subscriber::registry().with(filter(spec)).with(layer(name, make));
        tracing::subscriber::with_default(subscriber, emit);
        String::from_utf8(buf.lock().unwrap().clone()).unwrap()
    }

    struct Sink(Arc<Mutex<Vec<u8>>>);

    impl std::io::Write for Sink {
        fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
            self.0.lock().unwrap().extend_from_slice(b);
            Ok(b.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn what_the_subscriber_writes_the_parser_reads_back() {
        let before = wall_ns() / 1000 * 1000;
        let text = written("", "learner", || {
            tracing::warn!("tick {}: the reward of generation {} is NaN; updates are skipped", 1000, 2);
            tracing::info!(pid = 42, "started");
            tracing::error!("the state file\nfails its checksum");
            tracing::debug!("below the default");
        });
        let after = wall_ns();
        let lines = parse_log(&text);
        let read: Vec<(Level, &str, &str)> =
            lines.iter().map(|l| (l.level, l.name.as_str(), l.message.as_str())).collect();
        assert_eq!(
            read,
            [
                (Level::Warn, "learner", "tick 1000: the reward of generation 2 is NaN; updates are skipped"),
                (Level::Info, "learner", "started pid=42"),
                (Level::Error, "learner", "the state file\nfails its checksum"),
            ],
            "{text}"
        );
        assert!(lines.iter().all(|l| (before..=after).contains(&l.stamp_ns)), "{text}");
        // Each line as the parser gives it back is the line written.
        for line in text.lines() {
            if let Some(l) = parse_line(line) {
                assert_eq!(line, l.to_string());
            }
        }
        assert!(text.contains("Z  WARN learner: tick 1000") && text.contains("Z ERROR learner: "), "{text}");
    }

    #[test]
    fn rust_log_chooses_the_lines() {
        let emit = || {
            tracing::warn!("w");
            tracing::info!("i");
            tracing::debug!("d");
        };
        let levels =
            |spec| parse_log(&written(spec, "arm", emit)).iter().map(|l| l.level).collect::<Vec<_>>();
        assert_eq!(levels(""), [Level::Warn, Level::Info]);
        assert_eq!(levels("warn"), [Level::Warn]);
        assert_eq!(levels("debug"), [Level::Warn, Level::Info, Level::Debug]);
        assert_eq!(levels("acrl=debug,warn"), [Level::Warn, Level::Info, Level::Debug]);
        assert_eq!(levels("off"), []);
    }
}

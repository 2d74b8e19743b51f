//! iceoryx2's own log lines (a service it cannot open, a node it cleans up) as `tracing`
//! events, so that they reach the process's log in its format and under its filter. iceoryx2
//! decides first by its own level (`IOX2_LOG_LEVEL`, errors by default; see
//! `ipc::init_logging`).

use iceoryx2_log::{Log, LogLevel};

/// Hands iceoryx2 the logger; a no-op once iceoryx2 has its logger (this or its own, taken at
/// its first line).
pub fn forward() {
    static TO_TRACING: ToTracing = ToTracing;
    let _ = iceoryx2::prelude::set_logger(&TO_TRACING);
}

struct ToTracing;

impl Log for ToTracing {
    fn log(&self, level: LogLevel, origin: std::fmt::Arguments, message: std::fmt::Arguments) {
        // The origin is the object that logs, as iceoryx2 debug-prints it: a field after the
        // message, where there is one.
        let origin = origin.to_string();
        let origin = Some(origin.as_str()).filter(|o| !o.is_empty());
        match level {
            LogLevel::Trace => tracing::trace!(target: "iceoryx2", origin, "{message}"),
            LogLevel::Debug => tracing::debug!(target: "iceoryx2", origin, "{message}"),
            LogLevel::Info => tracing::info!(target: "iceoryx2", origin, "{message}"),
            LogLevel::Warn => tracing::warn!(target: "iceoryx2", origin, "{message}"),
            LogLevel::Error | LogLevel::Fatal => {
                tracing::error!(target: "iceoryx2", origin, "{message}")
            }
        }
    }
}

//! A role process whose supervisor died: it notices at once (Linux's parent-death signal
//! turns the supervisor's death into the SIGTERM that ends a run), finishes as at a run's end,
//! and, with no supervisor left to clean up, the last role to exit removes what the run left
//! in shared memory.
//!
//! The supervisor tells its roles its process id in [`SUPERVISOR_PID_VAR`]; a role started by
//! hand (a person's keyboard) has none and is nobody's orphan.

use super::ipc::{self, Nodes, Svc};
use iceoryx2::prelude::*;
use rustix::process::{Pid, Signal};
use std::time::{Duration, Instant};

/// The environment variable in which `acrl run` gives each role process its own process id.
pub const SUPERVISOR_PID_VAR: &str = "ACRL_SUPERVISOR_PID";

/// How long an orphan waits, at most, for the other nodes of its run to settle (to be gone,
/// or cleaned by another orphan) before it gives up cleaning.
const SETTLE_LIMIT: Duration = Duration::from_secs(3);
/// The pause between two looks at the nodes left: nothing signals that another process's
/// cleanup has ended.
const SETTLE_PAUSE: Duration = Duration::from_millis(10);

/// Why a process could not set up how it learns of a stop request or its supervisor's death.
#[derive(Debug, thiserror::Error)]
pub enum WatchError {
    /// iceoryx2's handler of SIGTERM and SIGINT could not be installed.
    #[error("cannot create a WaitSet: {0}")]
    WaitSet(String),
    /// Linux did not take the parent-death signal.
    #[error("cannot ask to be told of the supervisor's death: {0}")]
    DeathSignal(rustix::io::Errno),
}

/// For the callers that still report messages (the supervisor, the commands).
impl From<WatchError> for String {
    fn from(e: WatchError) -> Self {
        e.to_string()
    }
}

/// The supervisor that started this process, if one did.
fn supervisor() -> Option<Pid> {
    let pid = std::env::var(SUPERVISOR_PID_VAR).ok()?.parse::<i32>().ok()?;
    Pid::from_raw(pid)
}

/// Makes the supervisor's death a SIGTERM for this process, which ends a role as at the end of
/// a run. To be called first thing in a role process, before anything can take a while.
pub fn watch_supervisor() -> Result<(), WatchError> {
    let Some(parent) = supervisor() else { return Ok(()) };
    // iceoryx2 takes SIGTERM as a request to stop only once its handler is installed, which it
    // does on its first look for one: until then SIGTERM would kill the process outright.
    take_termination_requests()?;
    rustix::process::set_parent_process_death_signal(Some(Signal::TERM)).map_err(WatchError::DeathSignal)?;
    // The supervisor may have died before the request: nobody will send the signal then.
    if rustix::process::getppid() != Some(parent) {
        let _ = rustix::process::kill_process(rustix::process::getpid(), Signal::TERM);
    }
    Ok(())
}

/// Installs iceoryx2's handler for SIGTERM and SIGINT, through a look for a request that cannot
/// have come yet (the handler was not there to take it).
pub fn take_termination_requests() -> Result<(), WatchError> {
    let ws = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
        .create::<Svc>()
        .map_err(|e| WatchError::WaitSet(format!("{e:?}")))?;
    // An empty WaitSet looks for a request and then refuses to wait: the look is all it takes.
    let _ = ws.wait_and_process_once_with_timeout(|_| CallbackProgression::Stop, Duration::ZERO);
    Ok(())
}

/// Whether the supervisor that started this process has died.
pub fn orphaned() -> bool {
    supervisor().is_some_and(|parent| rustix::process::getppid() != Some(parent))
}

/// With the supervisor dead, removes what the run left in shared memory once this process's
/// node is gone: the dead nodes' resources (the supervisor's above all) and, if no node is
/// left, iceoryx2's idle files. Race-free without a lock: every orphan does this after its own
/// node is gone, so the last one to drop its node finds no live node and cleans; an orphan that
/// finds another still alive leaves the rest to it. Nodes that are dead or being cleaned by
/// another orphan are looked at again until they settle.
pub fn clean_up_after_the_run() {
    let Ok(cfg) = ipc::config() else { return };
    let until = Instant::now() + SETTLE_LIMIT;
    loop {
        ipc::cleanup_dead_nodes_in(cfg);
        match ipc::nodes_in(cfg) {
            Nodes::Alive => return,
            Nodes::None => {
                ipc::remove_idle_iceoryx2_files_in(cfg);
                return;
            }
            Nodes::Unsettled if Instant::now() >= until => return,
            Nodes::Unsettled => std::thread::sleep(SETTLE_PAUSE),
        }
    }
}

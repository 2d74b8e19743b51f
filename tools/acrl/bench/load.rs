//! A CPU load on every core, for the realtime benchmarks' "under load" runs: `stress-ng --cpu N`
//! (N = the cores this process may use) if it is installed, else a pure-Rust busy loop in one
//! thread per core. The load stops when its [`Load`] is dropped, on every way out of the
//! benchmark: a normal end, an error, a panic (the drop runs while unwinding); and if the
//! benchmark is killed outright, `stress-ng` gets SIGKILL from the kernel (parent-death signal)
//! and, failing all else, ends by its own `--timeout`.

use std::os::unix::process::CommandExt;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// How long a stopped `stress-ng` gets to end its workers after SIGTERM before SIGKILL.
const STOP_GRACE: Duration = Duration::from_secs(3);

/// Why `stress-ng` could not be the load (the fallback then is).
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// `stress-ng` is not on the `PATH`.
    #[error("stress-ng is not installed")]
    NotInstalled(#[source] std::io::Error),
    /// The system refused to start `stress-ng`.
    #[error("cannot start stress-ng: {0}")]
    Start(#[source] std::io::Error),
    /// `stress-ng` ended at once (a bad option, no permission), so it loads nothing.
    #[error("stress-ng exited at once ({0})")]
    ExitedAtOnce(ExitStatus),
}

/// A running CPU load; stopped on drop.
pub struct Load {
    what: String,
    child: Option<Child>,
    stop: Arc<AtomicBool>,
    threads: Vec<JoinHandle<()>>,
}

/// The cores this process may run on.
pub fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

impl Load {
    /// Starts `stress-ng --cpu N` for at most `limit` (its own timeout) if it can be run, else
    /// the busy-loop fallback. Start it from a thread that outlives it (the main thread): the
    /// parent-death signal follows the thread that started `stress-ng`.
    pub fn start(limit: Duration) -> Load {
        Self::start_stress_ng(limit).unwrap_or_else(|why| {
            let mut load = Self::busy_loop();
            load.what = format!("{} ({why})", load.what);
            load
        })
    }

    /// `stress-ng --cpu N --timeout T`; an error says why it could not be started.
    pub fn start_stress_ng(limit: Duration) -> Result<Load, LoadError> {
        let n = cores();
        let timeout = format!("{}s", limit.as_secs().max(1) + 30);
        let mut cmd = Command::new("stress-ng");
        cmd.args(["--cpu", &n.to_string(), "--timeout", &timeout, "--quiet"])
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null());
        // SAFETY: between fork and exec only prctl(PR_SET_PDEATHSIG) runs, an async-signal-safe
        // system call that touches no memory of the parent.
        unsafe {
            cmd.pre_exec(|| {
                rustix::process::set_parent_process_death_signal(Some(rustix::process::Signal::KILL))
                    .map_err(std::io::Error::from)
            });
        }
        let mut child = cmd.spawn().map_err(|e| match e.kind() {
            std::io::ErrorKind::NotFound => LoadError::NotInstalled(e),
            _ => LoadError::Start(e),
        })?;
        // A stress-ng that exits at once (a bad option, no permission) is no load.
        std::thread::sleep(Duration::from_millis(200));
        if let Ok(Some(status)) = child.try_wait() {
            return Err(LoadError::ExitedAtOnce(status));
        }
        Ok(Load {
            what: format!("stress-ng --cpu {n} (pid {})", child.id()),
            child: Some(child),
            stop: Arc::new(AtomicBool::new(false)),
            threads: Vec::new(),
        })
    }

    /// One spinning thread per core, in this process.
    pub fn busy_loop() -> Load {
        let n = cores();
        let stop = Arc::new(AtomicBool::new(false));
        let threads = (0..n)
            .filter_map(|i| {
                let stop = stop.clone();
                std::thread::Builder::new().name(format!("bench-load-{i}")).spawn(move || spin(&stop)).ok()
            })
            .collect::<Vec<_>>();
        Load {
            what: format!("busy loop in {} thread(s) of this process", threads.len()),
            child: None,
            stop,
            threads,
        }
    }

    /// What the load is, e.g. `stress-ng --cpu 2 (pid 123)`.
    pub fn describe(&self) -> &str {
        &self.what
    }

    /// Whether the load is `stress-ng` (not the fallback).
    pub fn is_stress_ng(&self) -> bool {
        self.child.is_some()
    }

    /// Stops the load and waits until it is gone.
    pub fn stop(mut self) {
        self.shutdown();
    }

    fn shutdown(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
        if let Some(mut child) = self.child.take() {
            let pid = rustix::process::Pid::from_raw(child.id() as i32);
            if let Some(pid) = pid {
                // stress-ng ends its workers on SIGTERM.
                let _ = rustix::process::kill_process(pid, rustix::process::Signal::TERM);
            }
            let until = Instant::now() + STOP_GRACE;
            loop {
                match child.try_wait() {
                    Ok(Some(_)) | Err(_) => break,
                    Ok(None) if Instant::now() >= until => {
                        let _ = child.kill();
                        let _ = child.wait();
                        break;
                    }
                    Ok(None) => std::thread::sleep(Duration::from_millis(10)),
                }
            }
        }
    }
}

impl Drop for Load {
    fn drop(&mut self) {
        self.shutdown();
    }
}

/// Integer work that the compiler cannot remove, checking the stop flag now and then.
fn spin(stop: &AtomicBool) {
    let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
    while !stop.load(Ordering::Relaxed) {
        for _ in 0..10_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
        }
        std::hint::black_box(x);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cpu_ticks(pid: u32) -> Option<u64> {
        let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
        let fields: Vec<&str> = stat.rsplit_once(')')?.1.split_whitespace().collect();
        Some(fields.get(11)?.parse::<u64>().ok()? + fields.get(12)?.parse::<u64>().ok()?)
    }

    #[test]
    fn the_busy_loop_stops_on_drop() {
        let load = Load::busy_loop();
        assert_eq!(load.threads.len(), cores());
        assert!(load.describe().starts_with("busy loop"));
        let stop = load.stop.clone();
        drop(load);
        assert!(stop.load(Ordering::Relaxed));
    }

    #[test]
    fn stress_ng_is_stopped_even_by_a_panic() {
        let Ok(load) = Load::start_stress_ng(Duration::from_secs(5)) else {
            eprintln!("stress-ng is not installed: only the fallback is tested");
            return;
        };
        let pid = load.child.as_ref().map(Child::id).unwrap();
        assert!(load.is_stress_ng() && load.describe().starts_with("stress-ng --cpu"));
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(move || {
            let _load = load;
            panic!("a benchmark fails");
        }));
        assert!(r.is_err());
        // Reaped: the pid is gone (or, at worst, reused by an unrelated process with no CPU time yet).
        assert!(cpu_ticks(pid).is_none_or(|t| t == 0), "stress-ng {pid} still runs");
    }
}

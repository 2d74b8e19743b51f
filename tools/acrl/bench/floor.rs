//! The machine's own wake-up latency, the reference floor of every realtime figure: a
//! cyclictest-like timer loop that sleeps to absolute deadlines (`clock_nanosleep` with
//! `TIMER_ABSTIME`) at a given rate and records how late each wake-up is. A wake-up more than one
//! period late is a miss: the loop it stands for would have lost that tick whatever it did.
//!
//! The loop runs in a thread of its own, with the real-time settings it is given (those of the
//! arm, the pipeline's clock, so both are scheduled alike), alone or beside a pipeline run.

use crate::pipeline::rt::{self, RtObtained};
use acrl_shared::clock::{now_ns, sleep_until_ns};
use acrl_shared::latency::LatencyHistogram;
use acrl_shared::realtime::RoleRealtime;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, SystemTime};

/// What one timer loop measured.
#[derive(Debug, Clone)]
pub struct FloorFigures {
    /// The loop's rate, Hz.
    pub rate_hz: f64,
    /// Its period, ns.
    pub period_ns: u64,
    /// Wake-ups.
    pub wakes: u64,
    /// Wake-ups more than one period late.
    pub misses: u64,
    /// How late each wake-up was, ns.
    pub latency: LatencyHistogram,
    /// The real-time settings the loop's thread obtained.
    pub rt: RtObtained,
    /// When the loop began (wall clock), for the histogram's interval log.
    pub from: SystemTime,
    /// When it ended.
    pub to: SystemTime,
}

impl FloorFigures {
    /// Misses per wake-up.
    pub fn miss_rate(&self) -> f64 {
        self.misses as f64 / self.wakes.max(1) as f64
    }
}

/// Why a timer loop could not run to its end.
#[derive(Debug, thiserror::Error)]
pub enum FloorError {
    /// The system refused the loop's thread.
    #[error("cannot start the timer loop's thread: {0}")]
    Thread(#[source] std::io::Error),
    /// The loop's thread died before it returned its figures.
    #[error("the timer loop's thread panicked")]
    Panicked,
}

/// A timer loop running in its own thread.
pub struct Floor {
    stop: Arc<AtomicBool>,
    handle: JoinHandle<FloorFigures>,
}

/// Starts a timer loop called `name` (the histogram's name) at `rate_hz` for at most `limit`,
/// in a new thread with `settings` (less `mlockall`) applied to it.
pub fn start(
    name: &str,
    rate_hz: f64,
    limit: Duration,
    settings: &RoleRealtime,
) -> Result<Floor, FloorError> {
    let stop = Arc::new(AtomicBool::new(false));
    let (flag, settings, name) = (stop.clone(), settings.clone(), name.to_string());
    let handle = std::thread::Builder::new()
        .name("bench-floor".into())
        .spawn(move || timer_loop(&name, rate_hz, limit, &settings, &flag))
        .map_err(FloorError::Thread)?;
    Ok(Floor { stop, handle })
}

impl Floor {
    /// Stops the loop (after its current sleep) and returns what it measured.
    pub fn finish(self) -> Result<FloorFigures, FloorError> {
        self.stop.store(true, Ordering::Relaxed);
        self.handle.join().map_err(|_| FloorError::Panicked)
    }

    /// Waits for the loop to reach its time limit and returns what it measured.
    pub fn join(self) -> Result<FloorFigures, FloorError> {
        self.handle.join().map_err(|_| FloorError::Panicked)
    }
}

/// Runs a timer loop for `duration` in a new thread and returns what it measured.
pub fn run(
    name: &str,
    rate_hz: f64,
    duration: Duration,
    settings: &RoleRealtime,
) -> Result<FloorFigures, FloorError> {
    start(name, rate_hz, duration, settings)?.join()
}

fn timer_loop(
    name: &str,
    rate_hz: f64,
    limit: Duration,
    settings: &RoleRealtime,
    stop: &AtomicBool,
) -> FloorFigures {
    // Never mlockall: it would lock the whole benchmark process, and the loop touches a few
    // pages that its first wake-ups fault in anyway.
    let rt = rt::apply("bench-floor", &RoleRealtime { mlockall: false, ..settings.clone() });
    let period_ns = (1e9 / rate_hz).round() as u64;
    let ticks = (limit.as_nanos() as u64 / period_ns).max(1);
    let mut latency = LatencyHistogram::new(name);
    // Writes every counter once, so recording never page-faults.
    latency.reset();
    let (mut wakes, mut misses) = (0, 0);
    let from = SystemTime::now();
    let start = now_ns() + period_ns;
    for k in 0..ticks {
        if stop.load(Ordering::Relaxed) {
            break;
        }
        // Like the arm, the next deadline follows the schedule, not the last wake-up: a late
        // wake-up does not shift the ticks after it.
        let due = start + k * period_ns;
        sleep_until_ns(due);
        let late = now_ns().saturating_sub(due);
        latency.record(late);
        wakes += 1;
        if late > period_ns {
            misses += 1;
        }
    }
    FloorFigures { rate_hz, period_ns, wakes, misses, latency, rt, from, to: SystemTime::now() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn measures_every_wake_up() {
        let f = run("floor-test", 1000.0, Duration::from_millis(50), &RoleRealtime::default()).unwrap();
        assert_eq!(f.period_ns, 1_000_000);
        assert_eq!(f.wakes, 50);
        assert_eq!(f.latency.count(), 50);
        assert!(f.misses <= f.wakes);
        assert_eq!(f.rt.policy, "other");
        assert!(f.to.duration_since(f.from).unwrap() >= Duration::from_millis(49));
        // Stopping early ends the loop after its current sleep.
        let floor = start("floor-stop", 100.0, Duration::from_secs(60), &RoleRealtime::default()).unwrap();
        std::thread::sleep(Duration::from_millis(30));
        let f = floor.finish().unwrap();
        assert!(f.wakes >= 1 && f.wakes < 100, "{} wakes", f.wakes);
    }
}

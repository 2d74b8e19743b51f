//! Waiting: WaitSets that hand termination signals (SIGTERM, SIGINT) back to the caller, and
//! the one flag that remembers such a request (iceoryx2 hands a signal to one wait only).

use super::error::{RoleError, wait_error};
use crate::ipc::{Ipc, Svc};
use iceoryx2::prelude::*;
use std::time::Duration;

/// Whether the process was asked to terminate (SIGTERM or SIGINT), now or by a signal that an
/// earlier wait already took.
pub fn termination_requested(ipc: &Ipc) -> bool {
    if STOP_REQUESTED.load(std::sync::atomic::Ordering::Relaxed) {
        return true;
    }
    let stop = ipc.node().wait(Duration::ZERO).is_err();
    if stop {
        STOP_REQUESTED.store(true, std::sync::atomic::Ordering::Relaxed);
    }
    stop
}

/// Builds a WaitSet that hands termination signals back to the caller.
pub fn waitset() -> Result<WaitSet<Svc>, RoleError> {
    WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
        .create::<Svc>()
        .map_err(|e| RoleError::Wait { what: "cannot create a WaitSet", detail: format!("{e:?}") })
}

/// Set once this process has seen a request to stop (iceoryx2 hands a signal to one wait only).
pub(super) static STOP_REQUESTED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Whether a WaitSet wait ended because the process was asked to stop (SIGTERM, SIGINT).
pub fn asked_to_stop<E>(r: &Result<iceoryx2::waitset::WaitSetRunResult, E>) -> bool {
    use iceoryx2::waitset::WaitSetRunResult;
    let stop = matches!(r, Ok(WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt));
    if stop {
        STOP_REQUESTED.store(true, std::sync::atomic::Ordering::Relaxed);
    }
    stop
}

/// What woke a [`wait_once`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Woken {
    /// The process was asked to stop (SIGTERM, SIGINT).
    pub stop: bool,
    /// Bit i is set if the i-th attachment fired.
    pub fired: u32,
}

impl Woken {
    /// Whether attachment `i` fired.
    pub fn fired(&self, i: usize) -> bool {
        self.fired & (1 << i) != 0
    }
}

/// Waits once on `ws` (at most `timeout`, if given) and consumes the wake-ups of
/// `listeners`; returns true if the process was asked to stop.
pub fn wait_once(
    ws: &WaitSet<Svc>,
    listeners: &[&iceoryx2::port::listener::Listener<Svc>],
    timeout: Option<Duration>,
) -> Result<bool, RoleError> {
    let drain = |_| {
        for l in listeners {
            let _ = l.try_wait(|_| {});
        }
        CallbackProgression::Continue
    };
    let r = match timeout {
        Some(t) => ws.wait_and_process_once_with_timeout(drain, t),
        None => ws.wait_and_process_once(drain),
    };
    if asked_to_stop(&r) {
        return Ok(true);
    }
    r.map(|_| false).map_err(|e| RoleError::Wait { what: "waiting for samples", detail: format!("{e:?}") })
}

/// Waits once on `ws` (at most `timeout`, if given) and consumes the wake-ups of the
/// attachments that fired, saying which.
fn wait_attached(
    ws: &WaitSet<Svc>,
    attached: &[(WaitSetGuard<'_, '_, Svc>, &iceoryx2::port::listener::Listener<Svc>)],
    timeout: Option<Duration>,
) -> Result<Woken, RoleError> {
    let mut fired = 0u32;
    let on = |id: WaitSetAttachmentId<Svc>| {
        for (i, (guard, listener)) in attached.iter().enumerate() {
            if id.has_event_from(guard) {
                let _ = listener.try_wait(|_| {});
                fired |= 1 << i;
            }
        }
        CallbackProgression::Continue
    };
    let r = match timeout {
        Some(t) => ws.wait_and_process_once_with_timeout(on, t),
        None => ws.wait_and_process_once(on),
    };
    if asked_to_stop(&r) {
        return Ok(Woken { stop: true, fired });
    }
    r.map(|_| Woken { stop: false, fired })
        .map_err(|e| RoleError::Wait { what: "waiting for samples", detail: format!("{e:?}") })
}

/// The listeners a loop waits on, attached to its WaitSet: [`Wakeups::wait`] says which fired
/// (bit i for the i-th listener given) and consumes their wake-ups.
pub struct Wakeups<'ws, 'l> {
    attached: Vec<(WaitSetGuard<'ws, 'l, Svc>, &'l iceoryx2::port::listener::Listener<Svc>)>,
    ws: &'ws WaitSet<Svc>,
}

impl<'ws, 'l> Wakeups<'ws, 'l> {
    /// Attaches `listeners` to `ws`.
    pub fn attach(
        ws: &'ws WaitSet<Svc>,
        listeners: &[&'l iceoryx2::port::listener::Listener<Svc>],
    ) -> Result<Self, RoleError> {
        let attached = listeners
            .iter()
            .map(|l| {
                ws.attach_notification(*l).map(|g| (g, *l)).map_err(wait_error("cannot attach to a WaitSet"))
            })
            .collect::<Result<_, _>>()?;
        Ok(Self { attached, ws })
    }

    /// Waits once (at most `timeout`, if given).
    pub fn wait(&self, timeout: Option<Duration>) -> Result<Woken, RoleError> {
        wait_attached(self.ws, &self.attached, timeout)
    }
}

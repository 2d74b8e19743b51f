//! `acrl watch --run NAME --connect ENDPOINT`: the dashboard of a run on another host, fed by
//! its bridge's mirror on Zenoh ([`acrl_bridge::mirror`]) instead of the run's shared memory.
//! The same screen and keys as a local `acrl watch`; the run never waits for it (the bridge
//! drops what the network cannot carry). It leaves on `q`, Esc or Ctrl-C, or when the run's
//! end mark comes.

use super::watch::{End, ViewError, leave_key_within};
use crate::dashboard::{Chrome, DashboardState, TerminalGuard, is_tty, render};
use acrl_bridge::mirror::{Watched, Watcher};
use acrl_shared::clock::now_ns;
use std::time::Duration;

/// Time between frames.
const FRAME: Duration = Duration::from_millis(50);
/// How long the run's configuration is asked for.
const PATIENCE: Duration = Duration::from_secs(5);

/// Watches run `run` through the bridge at `endpoint` until the person leaves or the run ends;
/// returns what to tell them once the terminal is theirs again.
pub fn watch_remote(endpoint: &str, run: &str) -> Result<String, ViewError> {
    if !is_tty() {
        return Err(ViewError::NoTerminal { run: run.to_string() });
    }
    let watcher = Watcher::open(endpoint, run, PATIENCE)?;
    let mut state = DashboardState::new(&watcher.cfg, run);
    let chrome = Chrome::watch();
    let mut guard = TerminalGuard::enter()?;
    let end = loop {
        while let Ok(w) = watcher.samples.try_recv() {
            match w {
                Watched::Joint(s) => state.on_joint_state(&s),
                Watched::Action(s) => state.on_action(&s),
                Watched::Reward(s) => state.on_reward(&s),
                Watched::Status(s) => state.on_status(&s),
            }
        }
        state.refresh(now_ns());
        if state.numbers().ended {
            break End::RunEnded;
        }
        guard
            .terminal()
            .draw(|frame| render(frame, &state, &chrome))
            .map_err(|source| ViewError::Screen { what: "cannot draw the dashboard", source })?;
        if leave_key_within(FRAME, &mut state)? {
            break End::Left;
        }
    };
    drop(guard);
    watcher.close();
    let tick = state.numbers().tick.map_or_else(|| "-".to_string(), |k| k.to_string());
    Ok(match end {
        End::RunEnded => format!("acrl watch: run {run} on {endpoint} has ended (last tick seen {tick})"),
        _ => format!("acrl watch: left run {run} on {endpoint} at tick {tick}; it goes on"),
    })
}

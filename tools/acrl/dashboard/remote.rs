//! `acrl feedback --keyboard --connect ENDPOINT`: a person's keyboard on another host. Each
//! press goes to the run's `/feedback` on Zenoh ([`acrl_bridge::remote`]), where the run's
//! bridge (`bridge.feedback = true`) takes it as a press at the run's own keyboard; the screen
//! shows whether a run takes presses, the joints' newest angles and the presses sent.

use super::keys::{KeyAction, KeyBindings};
use super::terminal::{TerminalGuard, is_tty};
use acrl_bridge::remote::RemoteKeyboard;
use crossterm::event::{self, Event};
use ratatui::text::Line;
use ratatui::widgets::{Block, Borders, Paragraph};
use std::time::{Duration, Instant};

/// Time between frames, and how long a key is waited for in one.
const FRAME: Duration = Duration::from_millis(50);
/// How often the ROS 2 graph is asked whether a run takes presses.
const LOOK_EVERY: Duration = Duration::from_secs(1);

/// Why the remote keyboard stopped.
#[derive(Debug, thiserror::Error)]
pub enum RemoteKeyboardError {
    #[error("keyboard feedback needs a terminal")]
    NoTerminal,
    #[error(transparent)]
    Zenoh(#[from] acrl_bridge::role::BridgeError),
    #[error(transparent)]
    Terminal(#[from] super::terminal::TerminalError),
    #[error("cannot read the keyboard: {0}")]
    Keys(std::io::Error),
}

/// What the person has done and seen.
#[derive(Debug, Default)]
struct Tally {
    positive: u64,
    negative: u64,
    last: Option<f64>,
    /// Presses not sent because no run took them then.
    unsent: u64,
}

/// Presses keys onto the run at `endpoint` (ROS 2 domain `domain`) until the person leaves;
/// returns what to print in the terminal given back.
pub fn run(endpoint: &str, domain: u32, bindings: &KeyBindings) -> Result<String, RemoteKeyboardError> {
    if !is_tty() {
        return Err(RemoteKeyboardError::NoTerminal);
    }
    let mut keyboard = RemoteKeyboard::open(endpoint, domain)?;
    let mut guard = TerminalGuard::enter()?;
    let mut tally = Tally::default();
    let (mut taker, mut looked) = (false, None::<Instant>);
    let outcome = loop {
        if looked.is_none_or(|at| at.elapsed() >= LOOK_EVERY) {
            taker = keyboard.taker_present(Duration::from_millis(200));
            looked = Some(Instant::now());
        }
        let screen = screen(endpoint, domain, &keyboard, taker, &tally, bindings);
        if let Err(e) = guard.terminal().draw(|f| {
            let block = Block::default().borders(Borders::ALL).title(" acrl feedback (remote) ");
            f.render_widget(Paragraph::new(screen).block(block), f.area());
        }) {
            break Err(RemoteKeyboardError::Keys(e));
        }
        match event::poll(FRAME) {
            Ok(false) => continue,
            Ok(true) => {}
            Err(e) => break Err(RemoteKeyboardError::Keys(e)),
        }
        let key = match event::read() {
            Ok(Event::Key(key)) => key,
            Ok(_) => continue,
            Err(e) => break Err(RemoteKeyboardError::Keys(e)),
        };
        let action = bindings.action(&key);
        if matches!(action, KeyAction::Quit | KeyAction::Interrupt) {
            break Ok(());
        }
        let Some(value) = bindings.value(action) else { continue };
        if !taker {
            tally.unsent += 1;
            continue;
        }
        if let Err(e) = keyboard.press(value) {
            break Err(e.into());
        }
        tally.last = Some(value);
        if value >= 0.0 {
            tally.positive += 1;
        } else {
            tally.negative += 1;
        }
    };
    drop(guard);
    let key = keyboard.key.clone();
    keyboard.close();
    outcome.map(|()| {
        format!(
            "acrl feedback: left after {} positive and {} negative presses on {key} ({endpoint}){}",
            tally.positive,
            tally.negative,
            if tally.unsent > 0 {
                format!("; {} not sent (no run took presses then)", tally.unsent)
            } else {
                String::new()
            }
        )
    })
}

/// The lines of the screen.
fn screen(
    endpoint: &str,
    domain: u32,
    keyboard: &RemoteKeyboard,
    taker: bool,
    tally: &Tally,
    bindings: &KeyBindings,
) -> Vec<Line<'static>> {
    let run = if taker {
        "a run takes presses (its bridge subscribes to /feedback)".to_string()
    } else {
        "no run takes presses yet: start it with --zenoh --human keyboard --set bridge.feedback=true"
            .to_string()
    };
    let joints = match keyboard.joints() {
        Some(seen) => {
            let angles: Vec<String> =
                seen.names.iter().zip(&seen.theta).map(|(n, t)| format!("{n} {t:.3} rad")).collect();
            format!("joints: {}   ({} ms ago)", angles.join(", "), seen.at.elapsed().as_millis())
        }
        None => "joints: no /joint_states yet".to_string(),
    };
    let last = tally.last.map_or_else(|| "-".to_string(), |v| format!("{v:+}"));
    vec![
        Line::from(format!("Zenoh {endpoint}, ROS 2 domain {domain}: {run}")),
        Line::from(joints),
        Line::from(format!(
            "presses sent: {} positive, {} negative   last: {last}",
            tally.positive, tally.negative
        )),
        Line::from(""),
        Line::from(bindings.describe()),
    ]
}

//! The terminal the dashboard takes over: raw mode (keys arrive one by one, unechoed) on the
//! alternate screen, given back as it was on every way out: the guard's drop covers returns
//! and errors, the panic hook covers panics (it restores before the panic message prints, so
//! the message is readable).

use crossterm::terminal::{EnterAlternateScreen, LeaveAlternateScreen, disable_raw_mode, enable_raw_mode};
use ratatui::Terminal;
use ratatui::backend::CrosstermBackend;
use std::io::{IsTerminal, Stdout};
use std::sync::Once;
use std::sync::atomic::{AtomicBool, Ordering};

/// Whether the terminal is taken over now: the panic hook restores only then.
static TAKEN: AtomicBool = AtomicBool::new(false);
/// The panic hook is installed once per process.
static HOOK: Once = Once::new();

/// Whether both stdin and stdout are a terminal: keys can be read and the dashboard drawn.
pub fn is_tty() -> bool {
    std::io::stdin().is_terminal() && std::io::stdout().is_terminal()
}

/// Whether a [`TerminalGuard`] holds the terminal now (false again once it was given back,
/// also by the panic hook): what draws on it checks this first.
pub fn is_taken() -> bool {
    TAKEN.load(Ordering::SeqCst)
}

/// Gives the terminal back: leaves the alternate screen, shows the cursor, ends raw mode.
/// Does nothing unless a [`TerminalGuard`] has taken it; safe to call more than once.
pub fn restore() {
    if TAKEN.swap(false, Ordering::SeqCst) {
        let mut out = std::io::stdout();
        // Best effort: on the way out there is nobody to report a failure to.
        let _ = crossterm::execute!(out, LeaveAlternateScreen, crossterm::cursor::Show);
        let _ = disable_raw_mode();
    }
}

/// The terminal in raw mode on the alternate screen, for as long as the guard lives.
pub struct TerminalGuard {
    terminal: Terminal<CrosstermBackend<Stdout>>,
}

/// The person's terminal could not be taken over (`what`: which step failed).
#[derive(Debug, thiserror::Error)]
#[error("{what}: {source}")]
pub struct TerminalError {
    pub what: &'static str,
    pub source: std::io::Error,
}

/// A keyboard stops with its terminal's error.
impl From<TerminalError> for crate::pipeline::runtime::RoleError {
    fn from(e: TerminalError) -> Self {
        Self::Terminal { what: e.what, source: e.source }
    }
}

impl TerminalGuard {
    /// Takes over the terminal; on failure it is left as it was.
    pub fn enter() -> Result<Self, TerminalError> {
        HOOK.call_once(|| {
            let previous = std::panic::take_hook();
            std::panic::set_hook(Box::new(move |info| {
                restore();
                previous(info);
            }));
        });
        enable_raw_mode()
            .map_err(|source| TerminalError { what: "cannot put the terminal into raw mode", source })?;
        TAKEN.store(true, Ordering::SeqCst);
        let mut out = std::io::stdout();
        if let Err(e) = crossterm::execute!(out, EnterAlternateScreen) {
            restore();
            return Err(TerminalError { what: "cannot switch to the alternate screen", source: e });
        }
        match Terminal::new(CrosstermBackend::new(out)) {
            Ok(terminal) => Ok(Self { terminal }),
            Err(e) => {
                restore();
                Err(TerminalError { what: "cannot draw on the terminal", source: e })
            }
        }
    }

    /// The terminal to draw on.
    pub fn terminal(&mut self) -> &mut Terminal<CrosstermBackend<Stdout>> {
        &mut self.terminal
    }
}

impl Drop for TerminalGuard {
    fn drop(&mut self) {
        restore();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn restoring_an_untaken_terminal_does_nothing() {
        // Must not touch the test runner's terminal, however often it is called.
        restore();
        restore();
        assert!(!TAKEN.load(Ordering::SeqCst));
    }
}

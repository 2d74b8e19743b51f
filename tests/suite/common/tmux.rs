//! A real terminal for the tests of the dashboard: a tmux pane that a test types into and
//! reads from, and the readings of the dashboard's screen. Tests that need it skip, saying
//! so, where tmux is not installed.

use std::path::PathBuf;
use std::process::{Command, Output, Stdio};
use std::time::Duration;

/// The pane's size.
const COLUMNS: &str = "120";
const ROWS: &str = "40";
/// How often a pane is looked at: each look starts a tmux client.
const LOOK_EVERY: Duration = Duration::from_millis(50);

/// Whether tmux is installed; if not, says that `test` is skipped.
pub fn tmux_or_skip(test: &str) -> bool {
    let here = tmux_installed();
    if !here {
        eprintln!("SKIPPED {test}: tmux is not installed");
    }
    here
}

/// Whether tmux can be run here.
pub fn tmux_installed() -> bool {
    Command::new("tmux").arg("-V").output().is_ok_and(|o| o.status.success())
}

/// A tmux server of its own (a private socket, no configuration file) with one pane running
/// a plain POSIX shell, which leaves the terminal's modes exactly as the last program did.
/// The server is killed when this is dropped, also when a test fails.
pub struct Pane {
    socket: PathBuf,
}

impl Pane {
    pub fn start(name: &str) -> Self {
        // A short path: a socket's may not exceed about a hundred bytes.
        let socket = std::env::temp_dir().join(format!("acrl-{name}-{}.tmux", std::process::id()));
        let pane = Self { socket };
        let o = pane.tmux(&[
            "-f",
            "/dev/null",
            "new-session",
            "-d",
            "-s",
            "person",
            "-x",
            COLUMNS,
            "-y",
            ROWS,
            "env PS1='$ ' sh",
        ]);
        assert!(o.status.success(), "tmux new-session: {}", super::stderr(&o));
        // (The pane's lines come without their trailing blanks: the prompt is "$".)
        assert!(
            super::wait_every(LOOK_EVERY, Duration::from_secs(10), || has_line(&pane.screen(), "$")),
            "no prompt"
        );
        pane
    }

    pub fn tmux(&self, args: &[&str]) -> Output {
        Command::new("tmux")
            .arg("-S")
            .arg(&self.socket)
            .args(args)
            .env_remove("TMUX")
            .stdin(Stdio::null())
            .output()
            .unwrap()
    }

    /// Presses one key: a tmux key name (`Up`, `Enter`), or one character typed literally.
    pub fn key(&self, key: &str) {
        let o = if key.chars().count() == 1 {
            self.tmux(&["send-keys", "-t", "person", "-l", key])
        } else {
            self.tmux(&["send-keys", "-t", "person", key])
        };
        assert!(o.status.success(), "send-keys {key}: {}", super::stderr(&o));
    }

    /// Types `line` and Enter.
    pub fn type_line(&self, line: &str) {
        let o = self.tmux(&["send-keys", "-t", "person", "-l", line]);
        assert!(o.status.success(), "send-keys: {}", super::stderr(&o));
        self.key("Enter");
    }

    /// What the pane shows now.
    pub fn screen(&self) -> String {
        String::from_utf8_lossy(&self.tmux(&["capture-pane", "-p", "-t", "person"]).stdout).to_string()
    }

    /// A tmux format of the pane, e.g. `#{alternate_on}`.
    pub fn format(&self, f: &str) -> String {
        let o = self.tmux(&["display-message", "-p", "-t", "person", f]);
        String::from_utf8_lossy(&o.stdout).trim().to_string()
    }

    /// Waits until the screen satisfies `cond`, for at most `limit`; the screen then.
    pub fn wait_until(&self, what: &str, limit: Duration, cond: impl Fn(&str) -> bool) -> String {
        let mut last = String::new();
        let held = super::wait_every(LOOK_EVERY, limit, || {
            last = self.screen();
            cond(&last)
        });
        assert!(held, "waited {limit:?} for {what}; the pane shows:\n{last}");
        last
    }

    /// Asserts that the terminal was given back as it was: the main screen with the cursor
    /// shown, and a shell that takes commands as before (lines edited and echoed: canonical
    /// mode, echo on), whose output shows.
    pub fn assert_terminal_restored(&self) {
        assert_eq!(self.format("#{alternate_on} #{cursor_flag}"), "0 1", "main screen, cursor shown");
        self.type_line(
            "echo tty:$(stty -a | tr ' ;' '\\n\\n' | grep -x -E -e '-?(icanon|echo)' | tr '\\n' ' ')ok-$((40+2))",
        );
        let screen = self.wait_until("the shell to answer", Duration::from_secs(10), |s| {
            s.lines().any(|l| l.starts_with("tty:"))
        });
        assert!(has_line(&screen, "tty:icanon echo ok-42"), "the terminal is not restored:\n{screen}");
    }
}

impl Drop for Pane {
    fn drop(&mut self) {
        let _ = self.tmux(&["kill-server"]);
        let _ = std::fs::remove_file(&self.socket);
    }
}

/// The tick the dashboard shows on its `step` row.
pub fn dashboard_step(screen: &str) -> Option<u64> {
    let row = screen.lines().find(|l| l.contains("│step "))?;
    let after = &row[row.find("│step ")? + "│step ".len()..];
    after.split_whitespace().next()?.parse().ok()
}

/// A line of the screen that is exactly `text` (not the command line that typed it).
pub fn has_line(screen: &str, text: &str) -> bool {
    screen.lines().any(|l| l.trim_end() == text)
}

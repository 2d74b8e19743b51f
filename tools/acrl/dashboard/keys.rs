//! What a key press means to the keyboard feedback: the configured bindings
//! (`[feedback.keys]`) resolved to terminal keys, and the mapping of a terminal key event to
//! a positive press, a negative press, leaving, or nothing. Pure: no terminal is touched.

use acrl_feedback::{FeedbackParams, FeedbackParamsError, KeyName};
use crossterm::event::{KeyCode, KeyEvent, KeyEventKind, KeyModifiers};

/// What a key event asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KeyAction {
    /// A press of a positive key: `r_h = feedback.positive`.
    Positive,
    /// A press of a negative key: `r_h = feedback.negative`.
    Negative,
    /// A quit key: leave the feedback process, the run goes on.
    Quit,
    /// Tab (unless bound above): the presses and the charts go to the next joint (every
    /// joint, then each in turn).
    NextJoint,
    /// Ctrl-C: leave, and interrupt whatever Ctrl-C would have interrupted had the terminal
    /// not been in raw mode (raw mode turns the key into a character instead of a SIGINT).
    Interrupt,
    /// Any other key, a key release or repeat, or a key with Ctrl or Alt held.
    Ignored,
}

/// Why the bindings of `[feedback.keys]` cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum KeysError {
    /// A key name that is no key, bound twice, or a list with none: the parser names the key.
    #[error("feedback.{0}")]
    Binding(#[source] FeedbackParamsError),
}

/// The keys of the keyboard feedback and the values they give.
#[derive(Debug, Clone, PartialEq)]
pub struct KeyBindings {
    positive: Vec<KeyName>,
    negative: Vec<KeyName>,
    quit: Vec<KeyName>,
    positive_value: f64,
    negative_value: f64,
}

impl KeyBindings {
    /// The bindings of `[feedback.keys]`; the error names the key at fault, e.g.
    /// `feedback.keys.positive: 'Upp' is not a key: ...`.
    pub fn new(p: &FeedbackParams) -> Result<Self, KeysError> {
        let [positive, negative, quit] = p.keys.parse().map_err(KeysError::Binding)?;
        Ok(Self { positive, negative, quit, positive_value: p.positive, negative_value: p.negative })
    }

    /// What `event` asks for.
    pub fn action(&self, event: &KeyEvent) -> KeyAction {
        if event.kind != KeyEventKind::Press {
            return KeyAction::Ignored;
        }
        let ctrl = event.modifiers.contains(KeyModifiers::CONTROL);
        if ctrl && matches!(event.code, KeyCode::Char('c' | 'C')) {
            return KeyAction::Interrupt;
        }
        // Shift is part of the character ('+' is Shift-'=' on many layouts), so it is not
        // checked; Ctrl and Alt make another key.
        if ctrl || event.modifiers.contains(KeyModifiers::ALT) {
            return KeyAction::Ignored;
        }
        let Some(key) = key_name(event.code) else { return KeyAction::Ignored };
        if self.positive.contains(&key) {
            KeyAction::Positive
        } else if self.negative.contains(&key) {
            KeyAction::Negative
        } else if self.quit.contains(&key) {
            KeyAction::Quit
        } else if key == KeyName::Tab {
            KeyAction::NextJoint
        } else {
            KeyAction::Ignored
        }
    }

    /// `r_h` of a press: the positive or negative value, `None` for any other action.
    pub fn value(&self, action: KeyAction) -> Option<f64> {
        match action {
            KeyAction::Positive => Some(self.positive_value),
            KeyAction::Negative => Some(self.negative_value),
            _ => None,
        }
    }

    /// The keys and what they do, for the screen: `+ or Up: good (+1)   - or Down: bad (-0.5)
    /// q: leave (the run goes on)   Ctrl-C: interrupt`.
    pub fn describe(&self) -> String {
        let names = |keys: &[KeyName]| keys.iter().map(|k| k.to_string()).collect::<Vec<_>>().join(" or ");
        format!(
            "{}: good ({:+})   {}: bad ({:+})   {}: leave (the run goes on)   Ctrl-C: interrupt",
            names(&self.positive),
            self.positive_value,
            names(&self.negative),
            self.negative_value,
            names(&self.quit)
        )
    }
}

/// Whether `event` leaves a read-only dashboard (`acrl watch`): `q`, Esc or Ctrl-C. Fixed
/// keys: a watcher gives no feedback, so the feedback's bindings are not its own.
pub fn leaves_watch(event: &KeyEvent) -> bool {
    if event.kind != KeyEventKind::Press {
        return false;
    }
    let ctrl = event.modifiers.contains(KeyModifiers::CONTROL);
    match event.code {
        KeyCode::Char('c' | 'C') => ctrl,
        KeyCode::Char('q') | KeyCode::Esc => !ctrl && !event.modifiers.contains(KeyModifiers::ALT),
        _ => false,
    }
}

/// The configuration name of a terminal key, `None` for keys no binding can name.
fn key_name(code: KeyCode) -> Option<KeyName> {
    Some(match code {
        KeyCode::Char(c) => KeyName::Char(c),
        KeyCode::Up => KeyName::Up,
        KeyCode::Down => KeyName::Down,
        KeyCode::Left => KeyName::Left,
        KeyCode::Right => KeyName::Right,
        KeyCode::Enter => KeyName::Enter,
        KeyCode::Tab => KeyName::Tab,
        KeyCode::Backspace => KeyName::Backspace,
        KeyCode::Esc => KeyName::Esc,
        KeyCode::Home => KeyName::Home,
        KeyCode::End => KeyName::End,
        KeyCode::PageUp => KeyName::PageUp,
        KeyCode::PageDown => KeyName::PageDown,
        KeyCode::Insert => KeyName::Insert,
        KeyCode::Delete => KeyName::Delete,
        KeyCode::F(n) => KeyName::F(n),
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use acrl_shared::Config;

    fn paper() -> KeyBindings {
        KeyBindings::new(&Config::paper().feedback).unwrap()
    }

    fn key(code: KeyCode, modifiers: KeyModifiers) -> KeyEvent {
        KeyEvent::new(code, modifiers)
    }

    #[test]
    fn the_paper_keys_map_to_their_actions() {
        let b = paper();
        let none = KeyModifiers::NONE;
        assert_eq!(b.action(&key(KeyCode::Char('+'), none)), KeyAction::Positive);
        // '+' typed with Shift held, as on a US layout.
        assert_eq!(b.action(&key(KeyCode::Char('+'), KeyModifiers::SHIFT)), KeyAction::Positive);
        assert_eq!(b.action(&key(KeyCode::Up, none)), KeyAction::Positive);
        assert_eq!(b.action(&key(KeyCode::Char('-'), none)), KeyAction::Negative);
        assert_eq!(b.action(&key(KeyCode::Down, none)), KeyAction::Negative);
        assert_eq!(b.action(&key(KeyCode::Char('q'), none)), KeyAction::Quit);
        assert_eq!(b.action(&key(KeyCode::Char('c'), KeyModifiers::CONTROL)), KeyAction::Interrupt);
        for ignored in [
            key(KeyCode::Char('x'), none),
            key(KeyCode::Char('Q'), KeyModifiers::SHIFT),
            key(KeyCode::Left, none),
            key(KeyCode::Char('q'), KeyModifiers::CONTROL),
            key(KeyCode::Char('+'), KeyModifiers::ALT),
            KeyEvent::new_with_kind(KeyCode::Up, none, KeyEventKind::Release),
        ] {
            assert_eq!(b.action(&ignored), KeyAction::Ignored, "{ignored:?}");
        }
        assert_eq!(b.value(KeyAction::Positive), Some(1.0));
        assert_eq!(b.value(KeyAction::Negative), Some(-0.5));
        assert_eq!(b.value(KeyAction::Quit), None);
    }

    #[test]
    fn configured_keys_replace_the_defaults() {
        let mut p = Config::paper().feedback;
        p.keys.positive = vec!["F1".into(), "Space".into()];
        p.keys.negative = vec!["n".into()];
        p.keys.quit = vec!["Esc".into()];
        p.positive = 2.0;
        let b = KeyBindings::new(&p).unwrap();
        let none = KeyModifiers::NONE;
        assert_eq!(b.action(&key(KeyCode::F(1), none)), KeyAction::Positive);
        assert_eq!(b.action(&key(KeyCode::Char(' '), none)), KeyAction::Positive);
        assert_eq!(b.action(&key(KeyCode::Char('n'), none)), KeyAction::Negative);
        assert_eq!(b.action(&key(KeyCode::Esc, none)), KeyAction::Quit);
        assert_eq!(b.action(&key(KeyCode::Char('+'), none)), KeyAction::Ignored);
        assert_eq!(b.action(&key(KeyCode::Char('q'), none)), KeyAction::Ignored);
        assert_eq!(
            b.describe(),
            "F1 or Space: good (+2)   n: bad (-0.5)   Esc: leave (the run goes on)   Ctrl-C: interrupt"
        );
    }

    #[test]
    fn a_watcher_leaves_on_q_esc_and_ctrl_c_only() {
        let none = KeyModifiers::NONE;
        assert!(leaves_watch(&key(KeyCode::Char('q'), none)));
        assert!(leaves_watch(&key(KeyCode::Esc, none)));
        assert!(leaves_watch(&key(KeyCode::Char('c'), KeyModifiers::CONTROL)));
        for stays in [
            key(KeyCode::Char('c'), none),
            key(KeyCode::Char('+'), none),
            key(KeyCode::Up, none),
            key(KeyCode::Char('q'), KeyModifiers::CONTROL),
            KeyEvent::new_with_kind(KeyCode::Char('q'), none, KeyEventKind::Release),
        ] {
            assert!(!leaves_watch(&stays), "{stays:?}");
        }
    }

    #[test]
    fn a_bad_binding_is_refused_naming_the_key() {
        let mut p = Config::paper().feedback;
        p.keys.negative = vec!["Dwn".into()];
        let e = KeyBindings::new(&p).unwrap_err().to_string();
        assert!(e.starts_with("feedback.keys.negative: 'Dwn' is not a key"), "{e}");
    }

    #[test]
    fn the_bindings_line_names_every_key_and_value() {
        assert_eq!(
            paper().describe(),
            "+ or Up: good (+1)   - or Down: bad (-0.5)   q: leave (the run goes on)   Ctrl-C: interrupt"
        );
    }
}

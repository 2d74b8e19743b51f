//! Parameters of human feedback: the values of the two keys (Section 4), which keyboard keys
//! the person presses for them (ours: the paper names no keys), and the simulated teacher
//! (ours: the paper's human is a person; published human-feedback studies report reaction
//! delays of about 0.2 to 0.8 s, lapses of attention and mistaken keys).

use serde::{Deserialize, Serialize};

/// The key values and the simulated teacher.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FeedbackParams {
    /// `r_h` of the positive key (paper: 1).
    pub positive: f64,
    /// `r_h` of the negative key (paper: -0.5).
    pub negative: f64,
    /// The simulated teacher.
    pub teacher: TeacherParams,
    /// The keyboard keys a person presses.
    pub keys: KeyParams,
    /// Where feedback is asked for: everywhere, or only where `H` is uncertain (the teacher
    /// judges only there; the keyboard's dashboard prompts only there).
    pub ask: Ask,
    /// With several joints, whom the simulated teacher judges and the presses reward (one
    /// joint: the same).
    #[serde(default)]
    pub scope: Scope,
}

/// Whom a simulated teacher of an arm of several joints judges.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Scope {
    /// One person watching the first joint; each press goes to every joint.
    #[default]
    #[serde(rename = "arm")]
    Arm,
    /// A teacher per joint, each watching its joint; each press goes to its joint.
    #[serde(rename = "joint")]
    Joint,
}

/// What the simulated teacher judges.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Judge {
    /// The error against the tolerance (and, with `lookback_s`, the progress over it): the
    /// fixed reward's own test, so its presses carry nothing the fixed reward does not.
    #[default]
    #[serde(rename = "error")]
    Error,
    /// Whether the last motion brought the joint closer to the target or took it farther.
    #[serde(rename = "direction")]
    Direction,
    /// Events, not random moments: arriving in the band (good), leaving it or overshooting
    /// the target out of it (bad), at most `rate_hz` presses a second.
    #[serde(rename = "events")]
    Events,
    /// The motion against the policy's mean (COACH, MacGlashan et al. 2017): good where the
    /// action did better than the policy does on average, bad where worse.
    #[serde(rename = "policy")]
    Policy,
}

impl Judge {
    /// Every judge, the default first.
    pub const ALL: [Self; 4] = [Self::Error, Self::Direction, Self::Events, Self::Policy];

    /// The name used in configuration.
    pub fn name(self) -> &'static str {
        match self {
            Self::Error => "error",
            Self::Direction => "direction",
            Self::Events => "events",
            Self::Policy => "policy",
        }
    }

    /// Whether the judge needs the learner's action of the tick before.
    pub fn needs_action(self) -> bool {
        self == Self::Policy
    }
}

/// Where feedback is asked for.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Ask {
    /// Everywhere (the paper's person presses whenever they like).
    #[default]
    #[serde(rename = "always")]
    Always,
    /// Only where `H` is uncertain: presses are the burden the paper names.
    #[serde(rename = "uncertain")]
    Uncertain,
}

/// The keys of the keyboard feedback, by name: a single character (`+`, `q`, case-sensitive)
/// or a key name (`Up`, `Down`, `Left`, `Right`, `Enter`, `Space`, `Tab`, `Backspace`, `Esc`,
/// `Home`, `End`, `PageUp`, `PageDown`, `Insert`, `Delete`, `F1` to `F12`, in any case).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KeyParams {
    /// The keys that give the positive value.
    pub positive: Vec<String>,
    /// The keys that give the negative value.
    pub negative: Vec<String>,
    /// The keys that leave the feedback process (the run goes on).
    pub quit: Vec<String>,
}

/// A key named in [`KeyParams`], independent of any terminal library.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum KeyName {
    /// A character key (`Space` is `Char(' ')`).
    Char(char),
    /// Arrow up.
    Up,
    /// Arrow down.
    Down,
    /// Arrow left.
    Left,
    /// Arrow right.
    Right,
    /// Enter (Return).
    Enter,
    /// Tab.
    Tab,
    /// Backspace.
    Backspace,
    /// Escape.
    Esc,
    /// Home.
    Home,
    /// End.
    End,
    /// Page up.
    PageUp,
    /// Page down.
    PageDown,
    /// Insert.
    Insert,
    /// Delete.
    Delete,
    /// A function key, 1 to [`KeyName::MAX_F`].
    F(u8),
}

/// The named keys other than the function keys, as written in configuration.
const NAMED_KEYS: [(&str, KeyName); 15] = [
    ("Up", KeyName::Up),
    ("Down", KeyName::Down),
    ("Left", KeyName::Left),
    ("Right", KeyName::Right),
    ("Enter", KeyName::Enter),
    ("Space", KeyName::Char(' ')),
    ("Tab", KeyName::Tab),
    ("Backspace", KeyName::Backspace),
    ("Esc", KeyName::Esc),
    ("Home", KeyName::Home),
    ("End", KeyName::End),
    ("PageUp", KeyName::PageUp),
    ("PageDown", KeyName::PageDown),
    ("Insert", KeyName::Insert),
    ("Delete", KeyName::Delete),
];

impl KeyName {
    /// The highest function key.
    pub const MAX_F: u8 = 12;

    /// Parses a key name; the error says what names exist.
    pub fn parse(name: &str) -> Result<Self, KeyNameError> {
        let mut chars = name.chars();
        if let (Some(c), None) = (chars.next(), chars.next()) {
            return if c.is_control() {
                Err(KeyNameError::Control { character: c })
            } else {
                Ok(Self::Char(c))
            };
        }
        if let Some((_, key)) = NAMED_KEYS.iter().find(|(n, _)| n.eq_ignore_ascii_case(name)) {
            return Ok(*key);
        }
        let function = name
            .strip_prefix(['F', 'f'])
            .and_then(|n| n.parse::<u8>().ok())
            .filter(|n| (1..=Self::MAX_F).contains(n));
        function.map(Self::F).ok_or_else(|| KeyNameError::Unknown { name: name.to_string() })
    }
}

/// Why a name in `[feedback.keys]` is no key.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum KeyNameError {
    /// A single character that no key types, such as a tab.
    #[error("'{}' is a control character, not a key name", .character.escape_default())]
    Control {
        /// The character.
        character: char,
    },
    /// Neither a single character nor a named key.
    #[error(
        "'{name}' is not a key: use a single character or one of {}, F1 to F{}",
        key_names(),
        KeyName::MAX_F
    )]
    Unknown {
        /// The name given.
        name: String,
    },
}

/// The names of [`NAMED_KEYS`], for a message.
fn key_names() -> String {
    NAMED_KEYS.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", ")
}

impl std::fmt::Display for KeyName {
    /// The name as written in configuration (`+`, `Up`, `Space`, `F5`).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if let Some((name, _)) = NAMED_KEYS.iter().find(|(_, k)| k == self) {
            return f.write_str(name);
        }
        match self {
            Self::Char(c) => write!(f, "{c}"),
            Self::F(n) => write!(f, "F{n}"),
            // Every other key is in NAMED_KEYS.
            _ => write!(f, "{self:?}"),
        }
    }
}

impl KeyParams {
    /// The three lists with their keys below `feedback`.
    fn lists(&self) -> [(&'static str, &[String]); 3] {
        [("keys.positive", &self.positive), ("keys.negative", &self.negative), ("keys.quit", &self.quit)]
    }

    /// The parsed keys of `positive`, `negative` and `quit`, in that order.
    pub fn parse(&self) -> Result<[Vec<KeyName>; 3], FeedbackParamsError> {
        let mut parsed: [Vec<KeyName>; 3] = Default::default();
        let mut seen: Vec<(KeyName, &'static str)> = Vec::new();
        for ((key, names), keys) in self.lists().into_iter().zip(parsed.iter_mut()) {
            if names.is_empty() {
                return Err(FeedbackParamsError { key, problem: "no key bound: name at least one".into() });
            }
            for name in names {
                let k =
                    KeyName::parse(name).map_err(|e| FeedbackParamsError { key, problem: e.to_string() })?;
                if let Some((_, first)) = seen.iter().find(|(s, _)| *s == k) {
                    let problem = if *first == key {
                        format!("'{name}' is bound twice in {key}")
                    } else {
                        format!("'{name}' is already bound in feedback.{first}: a key can do one thing only")
                    };
                    return Err(FeedbackParamsError { key, problem });
                }
                seen.push((k, key));
                keys.push(k);
            }
        }
        Ok(parsed)
    }
}

/// How the simulated teacher watches and presses.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TeacherParams {
    /// What the teacher judges.
    pub judge: Judge,
    /// Presses per second while attentive, on average (the event judge: at most).
    pub rate_hz: f64,
    /// Shortest reaction delay from seeing to pressing, seconds.
    pub delay_min_s: f64,
    /// Longest reaction delay, seconds (delays are uniform in between).
    pub delay_max_s: f64,
    /// The teacher calls the arm "good" when it is within this distance of the target, rad ...
    pub tolerance: f64,
    /// ... or when it has come closer to the target by at least `progress` rad over the last
    /// `lookback_s` seconds: people reward progress, not only success. 0 turns this off.
    pub lookback_s: f64,
    /// The progress that counts as "getting there", rad.
    pub progress: f64,
    /// Probability of pressing the other key than intended.
    pub wrong_key_prob: f64,
    /// Mean length of a stretch of attention, seconds.
    pub attention_s: f64,
    /// Mean length of a lapse of attention (no presses), seconds; 0 for no lapses.
    pub lapse_s: f64,
}

/// A parameter at fault: its key below `feedback` and what is wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct FeedbackParamsError {
    /// The key, e.g. `teacher.rate_hz`.
    pub key: &'static str,
    /// What is wrong with its value.
    pub problem: String,
}

impl std::fmt::Display for FeedbackParamsError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.key, self.problem)
    }
}

impl std::error::Error for FeedbackParamsError {}

impl FeedbackParams {
    /// Checks every range.
    pub fn validate(&self) -> Result<(), FeedbackParamsError> {
        let err = |key, problem: String| Err(FeedbackParamsError { key, problem });
        if !(self.positive.is_finite() && self.positive > 0.0) {
            return err("positive", format!("{} must be > 0", self.positive));
        }
        if !(self.negative.is_finite() && self.negative < 0.0) {
            return err("negative", format!("{} must be < 0", self.negative));
        }
        let t = &self.teacher;
        for (key, v) in [
            ("teacher.rate_hz", t.rate_hz),
            ("teacher.delay_min_s", t.delay_min_s),
            ("teacher.tolerance", t.tolerance),
            ("teacher.attention_s", t.attention_s),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return err(key, format!("{v} must be > 0"));
            }
        }
        if !(t.delay_max_s.is_finite() && t.delay_max_s >= t.delay_min_s) {
            return err(
                "teacher.delay_max_s",
                format!("{} must be >= delay_min_s = {}", t.delay_max_s, t.delay_min_s),
            );
        }
        if !(0.0..=1.0).contains(&t.wrong_key_prob) {
            return err("teacher.wrong_key_prob", format!("{} must be in [0, 1]", t.wrong_key_prob));
        }
        for (key, v) in [("teacher.lookback_s", t.lookback_s), ("teacher.progress", t.progress)] {
            if !(v.is_finite() && v >= 0.0) {
                return err(key, format!("{v} must be >= 0"));
            }
        }
        if !(t.lapse_s.is_finite() && t.lapse_s >= 0.0) {
            return err("teacher.lapse_s", format!("{} must be >= 0", t.lapse_s));
        }
        self.keys.parse().map(|_| ())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn keys(positive: &[&str], negative: &[&str], quit: &[&str]) -> KeyParams {
        let own = |names: &[&str]| names.iter().map(|n| n.to_string()).collect();
        KeyParams { positive: own(positive), negative: own(negative), quit: own(quit) }
    }

    #[test]
    fn key_names_parse_and_print_back() {
        for (name, key) in [
            ("+", KeyName::Char('+')),
            ("q", KeyName::Char('q')),
            ("Q", KeyName::Char('Q')),
            ("Up", KeyName::Up),
            ("down", KeyName::Down),
            ("SPACE", KeyName::Char(' ')),
            (" ", KeyName::Char(' ')),
            ("PageUp", KeyName::PageUp),
            ("F1", KeyName::F(1)),
            ("f12", KeyName::F(12)),
        ] {
            assert_eq!(KeyName::parse(name), Ok(key), "{name}");
            assert_eq!(KeyName::parse(&key.to_string()), Ok(key), "{key}");
        }
        assert_eq!(KeyName::Char(' ').to_string(), "Space");
        assert_eq!(KeyName::Down.to_string(), "Down");
        for bad in ["", "Upp", "F0", "F13", "Ctrl-C", "\t", "++"] {
            let e = KeyName::parse(bad).unwrap_err().to_string();
            assert!(e.contains("not a key") || e.contains("control character"), "{bad}: {e}");
        }
        assert_eq!(
            KeyName::parse("Upp").unwrap_err().to_string(),
            "'Upp' is not a key: use a single character or one of Up, Down, Left, Right, Enter, Space, Tab, \
             Backspace, Esc, Home, End, PageUp, PageDown, Insert, Delete, F1 to F12"
        );
        assert_eq!(
            KeyName::parse("\t").unwrap_err().to_string(),
            "'\\t' is a control character, not a key name"
        );
    }

    #[test]
    fn the_paper_keys_parse() {
        let [p, n, q] = keys(&["+", "Up"], &["-", "Down"], &["q"]).parse().unwrap();
        assert_eq!(p, [KeyName::Char('+'), KeyName::Up]);
        assert_eq!(n, [KeyName::Char('-'), KeyName::Down]);
        assert_eq!(q, [KeyName::Char('q')]);
    }

    #[test]
    fn bad_bindings_name_the_list_at_fault() {
        let e = keys(&[], &["-"], &["q"]).parse().unwrap_err();
        assert_eq!(e.key, "keys.positive");
        let e = keys(&["+"], &["-", "Lft"], &["q"]).parse().unwrap_err();
        assert_eq!(e.key, "keys.negative");
        assert!(e.problem.contains("'Lft'"), "{e}");
        let e = keys(&["+", "Up"], &["-", "up"], &["q"]).parse().unwrap_err();
        assert_eq!(e.key, "keys.negative");
        assert!(e.problem.contains("keys.positive"), "{e}");
        let e = keys(&["+"], &["-"], &["q", "q"]).parse().unwrap_err();
        assert_eq!(e.key, "keys.quit");
        assert!(e.problem.contains("twice"), "{e}");
        // Space by name and by character is one key.
        let e = keys(&["Space"], &[" "], &["q"]).parse().unwrap_err();
        assert_eq!(e.key, "keys.negative");
    }
}

//! One log line of a role or of the supervisor, as text: how it is written and how it is read
//! back. Pure (no clock, no I/O), so that the writer and the reader are tested against each
//! other, and so that a reader of the logs (the recorder's `/rosout`, a script) needs nothing
//! of the subscriber that wrote them.
//!
//! A line is `STAMP LEVEL NAME: MESSAGE`: the wall-clock time in RFC 3339 UTC with
//! microseconds, the level right-aligned in five columns, the role's name, the message:
//!
//! ```text
//! 2026-12-22T03:42:33.123456Z  WARN learner: tick 1000: the reward process ... sent NaN
//! ```

use std::fmt;

/// How grave a line is, as `tracing` has it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Level {
    Error,
    Warn,
    Info,
    Debug,
    Trace,
}

impl Level {
    /// The word a line carries.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Error => "ERROR",
            Self::Warn => "WARN",
            Self::Info => "INFO",
            Self::Debug => "DEBUG",
            Self::Trace => "TRACE",
        }
    }

    fn from_word(word: &str) -> Option<Self> {
        [Self::Error, Self::Warn, Self::Info, Self::Debug, Self::Trace]
            .into_iter()
            .find(|l| l.as_str() == word)
    }

    /// The level of `rcl_interfaces/msg/Log` (DEBUG 10, INFO 20, WARN 30, ERROR 40), which
    /// has no trace: a trace line is a debug one there.
    pub fn rosout(self) -> u8 {
        match self {
            Self::Error => 40,
            Self::Warn => 30,
            Self::Info => 20,
            Self::Debug | Self::Trace => 10,
        }
    }
}

impl From<tracing::Level> for Level {
    fn from(l: tracing::Level) -> Self {
        match l {
            tracing::Level::ERROR => Self::Error,
            tracing::Level::WARN => Self::Warn,
            tracing::Level::INFO => Self::Info,
            tracing::Level::DEBUG => Self::Debug,
            _ => Self::Trace,
        }
    }
}

impl fmt::Display for Level {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // `pad`, so that `{:>5}` aligns the words as a column.
        f.pad(self.as_str())
    }
}

/// A log line read back: what `rcl_interfaces/msg/Log` needs of it (the file, function and line
/// of the call are not written, to keep the lines short for the person reading them).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LogLine {
    /// When it was written, ns since the Unix epoch (to the microsecond the line carries).
    pub stamp_ns: u64,
    pub level: Level,
    /// The role (`learner`, `arm`, ...) or `supervisor`.
    pub name: String,
    /// The message and its fields (`key=value`), as written.
    pub message: String,
}

impl fmt::Display for LogLine {
    /// The line as the subscriber writes it, without its newline.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write_head(f, self.stamp_ns, self.level, &self.name)?;
        f.write_str(&self.message)
    }
}

/// Writes the line's head, `STAMP LEVEL NAME: `, which the message follows.
pub fn write_head(out: &mut dyn fmt::Write, stamp_ns: u64, level: Level, name: &str) -> fmt::Result {
    let secs = stamp_ns / 1_000_000_000;
    let micros = stamp_ns % 1_000_000_000 / 1_000;
    let (y, mo, d) = civil_from_days((secs / 86_400) as i64);
    let s = secs % 86_400;
    write!(
        out,
        "{y:04}-{mo:02}-{d:02}T{:02}:{:02}:{:02}.{micros:06}Z {level:>5} {name}: ",
        s / 3600,
        s / 60 % 60,
        s % 60
    )
}

/// Reads one line (without its newline); `None` for a line that is not a log line (a program
/// of the user's printing as it likes, the second line of a message of several).
pub fn parse_line(line: &str) -> Option<LogLine> {
    let line = line.strip_suffix('\n').unwrap_or(line);
    let (stamp, rest) = line.split_once(' ')?;
    let stamp_ns = parse_stamp(stamp)?;
    let (word, rest) = rest.trim_start_matches(' ').split_once(' ')?;
    let level = Level::from_word(word)?;
    let (name, message) = match rest.split_once(": ") {
        Some(parts) => parts,
        // A message that is empty leaves the head's last space off when trimmed.
        None => (rest.strip_suffix(':')?, ""),
    };
    if name.is_empty() || name.contains(' ') {
        return None;
    }
    Some(LogLine { stamp_ns, level, name: name.to_string(), message: message.to_string() })
}

/// Reads a whole log: each log line with the lines after it that are not log lines (the rest
/// of a message of several lines), joined by newlines; what comes before the first log line is
/// left out.
pub fn parse_log(text: &str) -> Vec<LogLine> {
    let mut lines: Vec<LogLine> = Vec::new();
    for line in text.lines() {
        match (parse_line(line), lines.last_mut()) {
            (Some(l), _) => lines.push(l),
            (None, Some(last)) => {
                last.message.push('\n');
                last.message.push_str(line);
            }
            (None, None) => {}
        }
    }
    lines
}

/// `YYYY-MM-DDTHH:MM:SS[.fraction]Z` as ns since the epoch.
fn parse_stamp(s: &str) -> Option<u64> {
    let s = s.strip_suffix('Z')?;
    let (date, time) = s.split_once('T')?;
    let (clock, fraction) = time.split_once('.').unwrap_or((time, ""));
    let field = |t: &str, len: usize| {
        (t.len() == len && t.bytes().all(|b| b.is_ascii_digit())).then(|| t.parse::<u64>().ok()).flatten()
    };
    let mut ymd = date.split('-');
    let (y, mo, d) = (field(ymd.next()?, 4)?, field(ymd.next()?, 2)?, field(ymd.next()?, 2)?);
    let mut hms = clock.split(':');
    let (h, mi, sec) = (field(hms.next()?, 2)?, field(hms.next()?, 2)?, field(hms.next()?, 2)?);
    if ymd.next().is_some() || hms.next().is_some() || y < 1970 || !(1..=12).contains(&mo) {
        return None;
    }
    if !(1..=31).contains(&d) || h > 23 || mi > 59 || sec > 60 || fraction.len() > 9 {
        return None;
    }
    let frac_ns = if fraction.is_empty() {
        0
    } else {
        field(fraction, fraction.len())? * 10u64.pow(9 - fraction.len() as u32)
    };
    let days = u64::try_from(days_from_civil(y as i64, mo as u32, d as u32)).ok()?;
    Some(((days * 86_400 + h * 3600 + mi * 60 + sec) * 1_000_000_000) + frac_ns)
}

/// Days since 1970-01-01 of a date of the proleptic Gregorian calendar. The calendar repeats
/// every 400 years (146,097 days); counting years from March puts the leap day at the end of
/// a year, where it changes nothing after it.
fn days_from_civil(y: i64, m: u32, d: u32) -> i64 {
    let y = if m <= 2 { y - 1 } else { y };
    let era = y.div_euclid(400);
    let year_of_era = y.rem_euclid(400);
    let month_from_march = i64::from((m + 9) % 12);
    let day_of_year = (153 * month_from_march + 2) / 5 + i64::from(d) - 1;
    let day_of_era = year_of_era * 365 + year_of_era / 4 - year_of_era / 100 + day_of_year;
    era * 146_097 + day_of_era - 719_468
}

/// The date of day `days` since 1970-01-01: the inverse of [`days_from_civil`].
fn civil_from_days(days: i64) -> (i64, u32, u32) {
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let day_of_era = z.rem_euclid(146_097);
    let year_of_era = (day_of_era - day_of_era / 1460 + day_of_era / 36_524 - day_of_era / 146_096) / 365;
    let day_of_year = day_of_era - (365 * year_of_era + year_of_era / 4 - year_of_era / 100);
    let month_from_march = (5 * day_of_year + 2) / 153;
    let d = (day_of_year - (153 * month_from_march + 2) / 5 + 1) as u32;
    let m = if month_from_march < 10 { month_from_march + 3 } else { month_from_march - 9 } as u32;
    (if m <= 2 { era * 400 + year_of_era + 1 } else { era * 400 + year_of_era }, m, d)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(stamp_ns: u64, level: Level, name: &str, message: &str) -> LogLine {
        LogLine { stamp_ns, level, name: name.into(), message: message.into() }
    }

    #[test]
    fn a_line_reads_as_the_brief_shows_it() {
        // 2026-12-22T03:42:33.123456Z, counted by hand: 20,809 days to 2026-12-22.
        let stamp = (20_809 * 86_400 + 3 * 3600 + 42 * 60 + 33) * 1_000_000_000 + 123_456_000;
        let l = line(stamp, Level::Warn, "learner", "a reward of NaN");
        assert_eq!(l.to_string(), "2026-12-22T03:42:33.123456Z  WARN learner: a reward of NaN");
        assert_eq!(parse_line(&l.to_string()), Some(l));
    }

    #[test]
    fn every_level_and_a_message_of_many_words_round_trip() {
        let levels = [Level::Error, Level::Warn, Level::Info, Level::Debug, Level::Trace];
        for (i, level) in levels.into_iter().enumerate() {
            let l = line(1_766_374_953_000_001_000 + i as u64 * 86_400_000_000_000, level, "arm", "");
            assert_eq!(parse_line(&l.to_string()), Some(l.clone()), "{l}");
            let m = LogLine { message: "tick 12: a: b  c=1 (holding): ".into(), ..l };
            assert_eq!(parse_line(&format!("{m}\n")), Some(m));
        }
    }

    #[test]
    fn dates_round_trip_over_leap_days_and_centuries() {
        for (y, m, d) in [(1970, 1, 1), (2000, 2, 29), (2024, 2, 29), (2100, 3, 1), (2399, 12, 31)] {
            assert_eq!(civil_from_days(days_from_civil(y, m, d)), (y, m, d));
        }
        assert_eq!(days_from_civil(1970, 1, 1), 0);
        assert_eq!(days_from_civil(2000, 3, 1), 11_017);
        for day in (0..200_000).step_by(97) {
            let (y, m, d) = civil_from_days(day);
            assert_eq!(days_from_civil(y, m, d), day);
        }
    }

    #[test]
    fn a_stamp_of_fewer_digits_is_read_at_its_precision() {
        let l = parse_line("1970-01-02T00:00:01.5Z ERROR supervisor: x").unwrap();
        assert_eq!(l.stamp_ns, 86_401_500_000_000);
        assert_eq!(parse_line("1970-01-01T00:00:00Z  INFO emg: y").unwrap().stamp_ns, 0);
    }

    #[test]
    fn other_lines_are_none() {
        for text in [
            "",
            "the reward model file is missing",
            "acrl: no run named 'x' is running",
            "2026-12-22T03:42:33.123456Z",
            "2026-12-22T03:42:33.123456Z  LOUD learner: x",
            "2026-12-22 03:42:33.123456Z  INFO learner: x",
            "2026-13-22T03:42:33.123456Z  INFO learner: x",
            "2026-12-22T03:42:33.123456Z  INFO two words: x",
            "2026-12-22T03:42:33.123456Z  INFO learner x",
            "2026-12-22T03:42:33.1234567890Z  INFO learner: x",
            "  File \"relative_reward.py\", line 3, in reward",
        ] {
            assert_eq!(parse_line(text), None, "{text}");
        }
    }

    #[test]
    fn a_log_joins_the_lines_of_a_message_of_several() {
        let a = line(1_000, Level::Info, "supervisor", "the swap is given up:");
        let b = line(2_000, Level::Error, "reward", "gone");
        let text = format!("a program's line\n{a}\ncannot load\n  at line 3\n{b}\n");
        let read = parse_log(&text);
        assert_eq!(read, [LogLine { message: format!("{}\ncannot load\n  at line 3", a.message), ..a }, b]);
    }

    #[test]
    fn levels_map_to_rosout_and_from_tracing() {
        assert_eq!(
            [Level::Debug, Level::Info, Level::Warn, Level::Error].map(Level::rosout),
            [10, 20, 30, 40]
        );
        assert_eq!(Level::Trace.rosout(), 10);
        assert_eq!(Level::from(tracing::Level::WARN), Level::Warn);
        assert_eq!(Level::from(tracing::Level::TRACE), Level::Trace);
    }
}

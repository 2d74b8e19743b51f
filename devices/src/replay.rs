//! The `emg` role's replay backend: raw 8-channel EMG from a file instead of a person, either an
//! earlier run's `recording.mcap` (its `/emg` topic) or a CSV with a header line, a time column
//! in seconds and eight channel columns (read with the `csv` crate: delimited as its header
//! line is, by commas, semicolons or tabs, fields quoted or not). Samples come as `(time_s, channels)`, times from the
//! recording's first sample; the role paces them at the recorded times or by the ticks
//! (`devices.replay.pace`), optionally over and over (`devices.replay.repeat`).

use acrl_record::RecordError;
use acrl_shared::devices::{ReplayPace, ReplayParams};
use std::path::{Path, PathBuf};

/// Why an EMG file cannot be replayed: each names the file, and for a CSV the line, at fault.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The file cannot be read.
    #[error("{}: cannot read the EMG file: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A CSV that the `csv` crate cannot parse (a quote left open, say).
    #[error("{origin}{}: {source}", line.map_or_else(String::new, |l| format!(":{l}")))]
    Csv {
        /// The file.
        origin: String,
        /// Its line, if the parser knows it.
        line: Option<u64>,
        /// The parser's reason.
        source: csv::Error,
    },
    /// A line of a CSV that is no sample: its problem, in words.
    #[error("{origin}:{line}: {problem}")]
    Line {
        /// The file.
        origin: String,
        /// The line.
        line: u64,
        /// What is wrong with it.
        problem: String,
    },
    /// A recording that cannot be read.
    #[error(transparent)]
    Recording(#[from] RecordError),
    /// A recording whose `/emg` topic lacks a field.
    #[error("{}: /emg: no `{field}` field", path.display())]
    NoField {
        /// The recording.
        path: PathBuf,
        /// The field.
        field: String,
    },
    /// A file without a single sample.
    #[error("{origin}: no EMG samples")]
    Empty {
        /// The file.
        origin: String,
    },
}

/// The channels of a sample.
pub const CHANNELS: usize = acrl_emg::CHANNELS;

/// A sample: its time from the recording's first sample, seconds, and its channels.
pub type TimedSample = (f64, [f64; CHANNELS]);

/// The columns of a CSV: time, then the channels.
const CSV_COLUMNS: usize = 1 + CHANNELS;

/// The delimiters a CSV may use; its header line tells which.
const CSV_DELIMITERS: [u8; 3] = [b',', b';', b'\t'];

/// A CSV reader of the replay's format with `delimiter`: no header row of the crate's (the
/// header is checked here), `#` comments, fields trimmed, any number of fields a row (a row
/// of the wrong length is reported here, with the expected one).
fn csv_reader(delimiter: u8) -> csv::ReaderBuilder {
    let mut b = csv::ReaderBuilder::new();
    b.has_headers(false).delimiter(delimiter).comment(Some(b'#')).trim(csv::Trim::All).flexible(true);
    b
}

/// The delimiter of the header line (the first record neither blank nor a comment): the one of
/// [`CSV_DELIMITERS`] that splits it into the CSV's columns, else the one that splits it into
/// the most fields (the comma on a tie).
fn header_delimiter(text: &str) -> u8 {
    let fields = |d: u8| {
        let mut reader = csv_reader(d).from_reader(text.as_bytes());
        let mut record = csv::StringRecord::new();
        while let Ok(true) = reader.read_record(&mut record) {
            if !is_skipped(&record) {
                return record.len();
            }
        }
        0
    };
    let counts = CSV_DELIMITERS.map(|d| (d, fields(d)));
    if let Some(&(d, _)) = counts.iter().find(|(_, n)| *n == CSV_COLUMNS) {
        return d;
    }
    counts.iter().fold(counts[0], |best, &c| if c.1 > best.1 { c } else { best }).0
}

/// Whether a CSV record is a line of blanks or an indented comment (the csv crate skips empty
/// lines and those starting with `#` itself).
fn is_skipped(record: &csv::StringRecord) -> bool {
    record.iter().all(str::is_empty) || record[0].starts_with('#')
}

/// The line a record of `text` starts on, from the position the csv crate gives it: the
/// position after the record before, ahead of the empty and comment lines the crate skipped.
fn record_line(text: &str, pos: &csv::Position) -> u64 {
    let mut line = pos.line();
    let mut rest = usize::try_from(pos.byte()).ok().and_then(|b| text.get(b..)).unwrap_or("");
    while let Some((this, next)) = rest.split_once('\n') {
        let this = this.strip_suffix('\r').unwrap_or(this);
        if !this.is_empty() && !this.starts_with('#') {
            break;
        }
        line += 1;
        rest = next;
    }
    line
}

/// A delimiter, as an error message names it.
fn delimiter_name(d: u8) -> String {
    if d == b'\t' { "tabs".into() } else { format!("`{}`", char::from(d)) }
}

/// The Myo's (and the simulation's) EMG rate, for a recording too short to tell its own.
const FALLBACK_RATE_HZ: f64 = 200.0;

/// A recording, loaded.
#[derive(Debug, Clone, PartialEq)]
pub struct EmgRecording {
    /// Where it came from.
    pub source: String,
    /// Its samples, times from 0 and never decreasing.
    pub samples: Vec<TimedSample>,
    /// The typical time between samples, seconds (the median step).
    pub period_s: f64,
}

impl EmgRecording {
    /// Loads `path`: an MCAP recording if it ends in `.mcap`, else a CSV.
    pub fn load(path: &Path) -> Result<Self, ReplayError> {
        if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("mcap")) {
            Self::from_mcap(path)
        } else {
            let text = std::fs::read_to_string(path)
                .map_err(|source| ReplayError::Read { path: path.to_path_buf(), source })?;
            Self::from_csv(&text, &path.display().to_string())
        }
    }

    /// Parses a CSV: a header line, then one sample per line, `time_s, ch0, ..., ch7`. Fields
    /// may be quoted and are trimmed; the delimiter is the header line's (`,`, `;` or a tab);
    /// a UTF-8 byte-order mark at the start, blank lines and lines starting with `#` are
    /// skipped. Errors name `origin`, the line and the field.
    pub fn from_csv(text: &str, origin: &str) -> Result<Self, ReplayError> {
        // Spreadsheet programs start their UTF-8 exports with a byte-order mark.
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let delimiter = header_delimiter(text);
        let mut reader = csv_reader(delimiter).from_reader(text.as_bytes());
        let mut header: Option<Vec<String>> = None;
        let mut samples: Vec<TimedSample> = Vec::new();
        let mut record = csv::StringRecord::new();
        loop {
            match reader.read_record(&mut record) {
                Ok(true) => {}
                Ok(false) => break,
                Err(source) => {
                    let line = source.position().map(|p| record_line(text, p));
                    return Err(ReplayError::Csv { origin: origin.to_string(), line, source });
                }
            }
            let line = record.position().map_or(0, |p| record_line(text, p));
            let at = |problem: String| ReplayError::Line { origin: origin.to_string(), line, problem };
            if is_skipped(&record) {
                continue;
            }
            if record.len() != CSV_COLUMNS {
                return Err(at(format!(
                    "{} columns, expected {CSV_COLUMNS} (a time column in seconds, then {CHANNELS} channels, \
                     separated by {} as in the header line)",
                    record.len(),
                    delimiter_name(delimiter)
                )));
            }
            let Some(names) = &header else {
                if record[0].parse::<f64>().is_ok() {
                    return Err(at(
                        "expected a header line (e.g. time_s,ch0,...,ch7) before the samples".into()
                    ));
                }
                header = Some(record.iter().map(str::to_string).collect());
                continue;
            };
            let mut values = [0.0; CSV_COLUMNS];
            for (c, (v, text)) in values.iter_mut().zip(record.iter()).enumerate() {
                *v = text.parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| {
                    at(format!("column {} (`{}`): `{text}` is not a finite number", c + 1, names[c]))
                })?;
            }
            let t = values[0];
            if let Some(&(prev, _)) = samples.last()
                && t < prev
            {
                return Err(at(format!("time {t} s goes back from {prev} s")));
            }
            let mut raw = [0.0; CHANNELS];
            raw.copy_from_slice(&values[1..]);
            samples.push((t, raw));
        }
        Self::new(origin, samples)
    }

    /// Reads the `/emg` topic of an acrl recording: every sample's `raw[0..8]`, once per `seq`
    /// (a restarted process's repeats left out), timed by `t_origin_ns`; a lockstep run's
    /// samples (taken in bursts, one per tick) are timed by their index at the recorded EMG rate.
    /// A run's first segment (`recording.mcap`) stands for the whole run: its segments are read
    /// as one recording.
    pub fn from_mcap(path: &Path) -> Result<Self, ReplayError> {
        let segments = acrl_record::run_segments(path);
        let mut data = acrl_record::read_segments(&segments, &["emg"])?;
        let data = data.remove("emg").expect("read_segments returns every topic asked for");
        let no = |field: &str| ReplayError::NoField { path: path.to_path_buf(), field: field.to_string() };
        let seqs = data.column_u64("seq").ok_or_else(|| no("seq"))?;
        let origins = data.column_u64("t_origin_ns").ok_or_else(|| no("t_origin_ns"))?;
        let mut channels = Vec::with_capacity(CHANNELS);
        for c in 0..CHANNELS {
            let field = format!("raw[{c}]");
            channels.push(data.column(&field).ok_or_else(|| no(&field))?);
        }
        let lockstep_rate = lockstep_emg_rate(path);
        let mut samples = Vec::with_capacity(seqs.len());
        let mut last_seq = None;
        let (seq0, t0) = (seqs.first().copied().unwrap_or(0), origins.first().copied().unwrap_or(0));
        for i in 0..seqs.len() {
            if last_seq.is_some_and(|s| seqs[i] <= s) {
                continue;
            }
            last_seq = Some(seqs[i]);
            let t = match lockstep_rate {
                Some(rate) => (seqs[i] - seq0) as f64 / rate,
                None => origins[i].saturating_sub(t0) as f64 / 1e9,
            };
            let raw: [f64; CHANNELS] = std::array::from_fn(|c| channels[c][i]);
            samples.push((t, raw));
        }
        // Times of a realtime run never go back; if a clock did, keep the order, not the time.
        for i in 1..samples.len() {
            if samples[i].0 < samples[i - 1].0 {
                samples[i].0 = samples[i - 1].0;
            }
        }
        Self::new(&path.display().to_string(), samples)
    }

    fn new(origin: &str, samples: Vec<TimedSample>) -> Result<Self, ReplayError> {
        let Some(&(t0, _)) = samples.first() else {
            return Err(ReplayError::Empty { origin: origin.to_string() });
        };
        let samples: Vec<TimedSample> = samples.into_iter().map(|(t, raw)| (t - t0, raw)).collect();
        let mut steps: Vec<f64> = samples.windows(2).map(|w| w[1].0 - w[0].0).filter(|d| *d > 0.0).collect();
        steps.sort_by(f64::total_cmp);
        let period_s = steps.get(steps.len() / 2).copied().unwrap_or(1.0 / FALLBACK_RATE_HZ);
        Ok(Self { source: origin.to_string(), samples, period_s })
    }

    /// From the first sample to one period past the last, seconds.
    pub fn duration_s(&self) -> f64 {
        self.samples.last().map_or(0.0, |s| s.0) + self.period_s
    }
}

/// The EMG rate of a recording made in lockstep mode, from the configuration stored in it;
/// `None` for a realtime run or a file without it.
fn lockstep_emg_rate(path: &Path) -> Option<f64> {
    let summary = acrl_record::read_summary(path).ok()?;
    let text = summary.metadata.get(acrl_record::CONFIG_METADATA)?.get("toml")?;
    let table: toml::Table = text.parse().ok()?;
    let mode = table.get("run")?.get("mode")?.as_str()?;
    let rate = table.get("emg")?.get("sample_rate_hz")?.as_float()?;
    (mode == acrl_shared::Mode::Lockstep.name() && rate > 0.0).then_some(rate)
}

/// Replayed samples, in order, with the gain applied; with `repeat` the recording starts over
/// (times going on) when it ends.
#[derive(Debug, Clone)]
pub struct Replay {
    recording: EmgRecording,
    next: usize,
    lap: u64,
    repeat: bool,
    gain: f64,
    pace: ReplayPace,
}

impl Replay {
    /// Replays `recording` as `p` says.
    pub fn new(recording: EmgRecording, p: &ReplayParams) -> Self {
        Self { recording, next: 0, lap: 0, repeat: p.repeat, gain: p.gain, pace: p.pace }
    }

    /// Loads `path` and replays it.
    pub fn open(path: &Path, p: &ReplayParams) -> Result<Self, ReplayError> {
        Ok(Self::new(EmgRecording::load(path)?, p))
    }

    /// How the role should pace the samples.
    pub fn pace(&self) -> ReplayPace {
        self.pace
    }

    /// The recording.
    pub fn recording(&self) -> &EmgRecording {
        &self.recording
    }

    /// Times the recording has started over.
    pub fn laps(&self) -> u64 {
        self.lap
    }
}

impl Iterator for Replay {
    type Item = TimedSample;

    fn next(&mut self) -> Option<TimedSample> {
        if self.next == self.recording.samples.len() {
            if !self.repeat {
                return None;
            }
            self.next = 0;
            self.lap += 1;
        }
        let (t, raw) = self.recording.samples[self.next];
        self.next += 1;
        let t = t + self.lap as f64 * self.recording.duration_s();
        Some((t, raw.map(|v| v * self.gain)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use acrl_record::Recording;
    use acrl_shared::messages::{EmgSample, Header};
    use std::collections::BTreeMap;

    fn params(repeat: bool, gain: f64) -> ReplayParams {
        ReplayParams { pace: ReplayPace::Recorded, repeat, gain }
    }

    const CSV: &str = "\
# exported from a logger
time_s, ch0, ch1, ch2, ch3, ch4, ch5, ch6, ch7
10.000, 1, 2, 3, 4, 5, 6, 7, 8

10.005, -1, -2, -3, -4, -5, -6, -7, -8
10.010, 0.5, 0, 0, 0, 0, 0, 0, 0.25
";

    #[test]
    fn a_csv_replays_from_time_zero() {
        let r = EmgRecording::from_csv(CSV, "emg.csv").unwrap();
        assert_eq!(r.samples.len(), 3);
        assert_eq!(r.samples[0], (0.0, [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0]));
        assert!((r.samples[2].0 - 0.010).abs() < 1e-9);
        assert!((r.period_s - 0.005).abs() < 1e-9);
        let mut replay = Replay::new(r, &params(true, 2.0));
        let all: Vec<TimedSample> = replay.by_ref().take(4).collect();
        assert_eq!(all[1].1[0], -2.0, "the gain applies");
        assert!((all[3].0 - 0.015).abs() < 1e-9, "the second lap goes on in time: {}", all[3].0);
        assert_eq!(all[3].1, all[0].1);
        assert_eq!(replay.laps(), 1);
        let r = EmgRecording::from_csv(CSV, "emg.csv").unwrap();
        assert_eq!(Replay::new(r, &params(false, 1.0)).count(), 3, "without repeat it ends");
    }

    #[test]
    fn csv_errors_name_the_file_and_the_line() {
        let cases = [
            ("1,2,3,4,5,6,7,8,9\n", "emg.csv:1: expected a header line"),
            ("t,a,b,c,d,e,f,g,h\n0,1,2,3\n", "emg.csv:2: 4 columns, expected 9"),
            (
                "t,a,b,c,d,e,f,g,h\n0,1,2,x,4,5,6,7,8\n",
                "emg.csv:2: column 4 (`c`): `x` is not a finite number",
            ),
            (
                "t,a,b,c,d,e,f,g,h\n0,1,2,3,4,5,6,7,8\n# x\n-1,1,2,3,4,5,6,7,8\n",
                "emg.csv:4: time -1 s goes back from 0 s",
            ),
            ("t,a,b,c,d,e,f,g,h\n0,1,2,3,4,5,6,7,inf\n", "`inf` is not a finite number"),
            ("t,a,b,c,d,e,f,g,h\n", "emg.csv: no EMG samples"),
        ];
        for (text, want) in cases {
            let e = EmgRecording::from_csv(text, "emg.csv").unwrap_err().to_string();
            assert!(e.contains(want), "{e} lacks {want}");
        }
        let e = EmgRecording::load(Path::new("/nonexistent/emg.csv")).unwrap_err().to_string();
        assert!(e.contains("/nonexistent/emg.csv: cannot read"), "{e}");
    }

    /// The samples of [`CSV`], for comparison.
    fn csv_samples() -> Vec<TimedSample> {
        EmgRecording::from_csv(CSV, "emg.csv").unwrap().samples
    }

    #[test]
    fn a_csv_may_quote_its_fields() {
        let text = "\
\"time (s), from the start\",\"ch0\",ch1,ch2,ch3,ch4,ch5,ch6,\"ch7\"
\"10.000\",1,2,3,4,5,6,7,\" 8 \"
10.005,-1,-2,-3,-4,-5,-6,-7,-8
10.010,\"0.5\",0,0,0,0,0,0,0.25
";
        assert_eq!(EmgRecording::from_csv(text, "q.csv").unwrap().samples, csv_samples());
        // A quoted name is one column, its comma no delimiter; errors give it unquoted.
        let e = EmgRecording::from_csv(&text.replace("\"0.5\"", "\"0,5\""), "q.csv").unwrap_err().to_string();
        assert_eq!(e, "q.csv:4: column 2 (`ch0`): `0,5` is not a finite number");
        let e = EmgRecording::from_csv(&text.replace("\" 8 \"", "\"\""), "q.csv").unwrap_err().to_string();
        assert_eq!(e, "q.csv:2: column 9 (`ch7`): `` is not a finite number");
    }

    #[test]
    fn a_csv_may_use_semicolons_or_tabs_as_its_header_line_does() {
        for (d, name) in [(";", "semicolons"), ("\t", "tabs")] {
            let text = CSV.replace(", ", d);
            let r = EmgRecording::from_csv(&text, name).unwrap();
            assert_eq!(r.samples, csv_samples(), "{name}");
            let e = EmgRecording::from_csv(&text.replace(&format!("{d}3{d}"), &format!("{d}x{d}")), name)
                .unwrap_err()
                .to_string();
            assert_eq!(e, format!("{name}:3: column 4 (`ch2`): `x` is not a finite number"));
            // A line with commas in a file of another delimiter is one field short of nine.
            let e = EmgRecording::from_csv(&format!("{text}10.015,0,0,0,0,0,0,0,0\n"), name)
                .unwrap_err()
                .to_string();
            assert!(e.starts_with(&format!("{name}:7: 1 columns, expected 9")), "{e}");
            let shown = if d == ";" { "`;`" } else { "tabs" };
            assert!(e.contains(&format!("separated by {shown} as in the header line")), "{e}");
        }
        // Semicolons with decimal commas are not numbers: said so, with the field.
        let e = EmgRecording::from_csv("t;a;b;c;d;e;f;g;h\n0,5;1;2;3;4;5;6;7;8\n", "eu.csv")
            .unwrap_err()
            .to_string();
        assert_eq!(e, "eu.csv:2: column 1 (`t`): `0,5` is not a finite number");
    }

    #[test]
    fn csv_errors_count_every_line_before_them() {
        // Comments, empty and blank lines, indented comments, CRLF line ends and a quoted name
        // over two lines all count.
        let text = "# one\r\n\r\n\"time\ns\",a,b,c,d,e,f,g,h\r\n# four\r\n\r\n  \r\n  # seven\r\n\n0,1,2,3,4,5,6,7,8\r\n\
                    # ten\n\n1,1,2,3,4,5,6,7,x\n";
        let e = EmgRecording::from_csv(text, "lines.csv").unwrap_err().to_string();
        assert_eq!(e, "lines.csv:13: column 9 (`h`): `x` is not a finite number");
        let r = EmgRecording::from_csv(&text.replace(",x", ",8"), "lines.csv").unwrap();
        assert_eq!(r.samples.len(), 2);
        let e = EmgRecording::from_csv(&text.replace("\n0,1,2,3,4,5,6,7,8", "\n0,1,2"), "lines.csv")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("lines.csv:10: 3 columns, expected 9"), "{e}");
        // The same with semicolons: the header that tells the delimiter is the quoted record.
        let e = EmgRecording::from_csv(&text.replace(',', ";"), "lines.csv").unwrap_err().to_string();
        assert_eq!(e, "lines.csv:13: column 9 (`h`): `x` is not a finite number");
    }

    #[test]
    fn a_byte_order_mark_at_the_start_is_skipped() {
        let r = EmgRecording::from_csv(&format!("\u{feff}{CSV}"), "bom.csv").unwrap();
        assert_eq!(r.samples, csv_samples());
        let headed = CSV.replace("# exported from a logger\n", "");
        let text = format!("\u{feff}{}", headed.replace("10.005, -1", "10.005, -x"));
        // The first column's name is `time_s`, not the mark and `time_s`.
        let e = EmgRecording::from_csv(&text, "bom.csv").unwrap_err().to_string();
        assert_eq!(e, "bom.csv:4: column 2 (`ch0`): `-x` is not a finite number");
        let e = EmgRecording::from_csv(&format!("\u{feff}{}", headed.replace("10.000", "x")), "bom.csv")
            .unwrap_err()
            .to_string();
        assert_eq!(e, "bom.csv:2: column 1 (`time_s`): `x` is not a finite number");
        // A mark anywhere else is part of a field.
        let e = EmgRecording::from_csv(&CSV.replace("10.010", "\u{feff}10.010"), "bom.csv")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("bom.csv:6: column 1 (`time_s`)"), "{e}");
    }

    fn write_recording(path: &Path, mode: &str, samples: &[(u64, u64, [f64; 8])]) {
        let mut cfg = acrl_shared::Config::paper();
        cfg.run.mode =
            if mode == "lockstep" { acrl_shared::Mode::Lockstep } else { acrl_shared::Mode::Realtime };
        let mut rec = Recording::create(path, &cfg.to_toml(), &BTreeMap::new()).unwrap();
        let topic = rec.add_topic::<EmgSample>("emg").unwrap();
        for &(seq, t, raw) in samples {
            let s = EmgSample {
                header: Header::new(seq, t, t + 10),
                tick: 0,
                raw,
                s_emg: [0.0; acrl_shared::messages::MAX_JOINTS],
                closes_tick: 0,
                joints: 1,
            };
            rec.write(topic, &s, t + 20).unwrap();
        }
        rec.finish().unwrap();
    }

    #[test]
    fn an_earlier_runs_recording_replays_its_emg() {
        let path = std::env::temp_dir().join(format!("acrl-replay-{}-rt.mcap", std::process::id()));
        let raw = |k: f64| std::array::from_fn(|c| k + c as f64 / 10.0);
        let t0 = 5_000_000_000u64;
        let samples = [
            (0, t0, raw(0.0)),
            (1, t0 + 5_000_000, raw(1.0)),
            (1, t0 + 5_000_000, raw(9.0)), // a restarted process's repeat
            (2, t0 + 10_000_000, raw(2.0)),
        ];
        write_recording(&path, "realtime", &samples);
        let r = EmgRecording::load(&path).unwrap();
        std::fs::remove_file(&path).unwrap();
        assert_eq!(r.samples.len(), 3);
        assert_eq!(r.samples[1].1, raw(1.0));
        assert!((r.samples[2].0 - 0.010).abs() < 1e-9, "timed by t_origin_ns");

        // In lockstep the samples of a tick share one time: the index times them.
        let path = std::env::temp_dir().join(format!("acrl-replay-{}-ls.mcap", std::process::id()));
        let samples: Vec<(u64, u64, [f64; 8])> =
            (0..14).map(|n| (n, t0 + (n / 7) * 1000, raw(n as f64))).collect();
        write_recording(&path, "lockstep", &samples);
        let r = EmgRecording::load(&path).unwrap();
        std::fs::remove_file(&path).unwrap();
        assert_eq!(r.samples.len(), 14);
        assert!((r.samples[13].0 - 13.0 / 200.0).abs() < 1e-12, "{}", r.samples[13].0);
        assert!((r.period_s - 0.005).abs() < 1e-12);
    }

    #[test]
    fn a_recording_without_emg_is_a_clear_error() {
        let path = std::env::temp_dir().join(format!("acrl-replay-{}-none.mcap", std::process::id()));
        let rec = Recording::create(&path, "", &BTreeMap::new()).unwrap();
        rec.finish().unwrap();
        let e = EmgRecording::load(&path).unwrap_err().to_string();
        std::fs::remove_file(&path).unwrap();
        assert!(e.contains("no topic /emg"), "{e}");
    }
}

//! Latency accounting: the pipeline processes record inbound hop latencies and the arm's
//! sense-to-act latency, in nanoseconds, into [`LatencyHistogram`]s on the hot path; at the end of
//! a run each histogram is written as an HdrHistogram `.hgrm` percentile distribution
//! ([`LatencyHistogram::write_hgrm`]) and beside it as an HdrHistogram interval log `.hlog`
//! ([`LatencyHistogram::write_hlog`]), both by [`LatencyHistogram::write_files`] (for the roles
//! and `acrl bench` alike), summarised as a [`LatencySummary`] in `summary.json`, and printed
//! with [`latency_table`].

use std::fmt;
use std::path::{Path, PathBuf};
use std::time::SystemTime;

use hdrhistogram::Histogram;
use hdrhistogram::serialization::V2DeflateSerializer;
use hdrhistogram::serialization::interval_log::{IntervalLogWriterBuilder, Tag};

const NS_PER_US: u64 = 1_000;
const NS_PER_MS: u64 = 1_000_000;
const NS_PER_S: u64 = 1_000_000_000;

/// The smallest value a histogram tells apart, ns; smaller values (0) are recorded as this.
const LOWEST_NS: u64 = 1;
/// The largest value a histogram tracks, ns; larger values are recorded as this.
const HIGHEST_NS: u64 = 600 * NS_PER_S;
/// Significant decimal digits kept at every magnitude (0.1 % resolution).
const SIGNIFICANT_DIGITS: u8 = 3;
/// Percentile steps per halving of the distance to 100 % in the `.hgrm` output (HdrHistogram's
/// usual choice).
const TICKS_PER_HALF_DISTANCE: u32 = 5;
/// `.hgrm` values are in microseconds.
const NS_PER_HGRM_UNIT: f64 = NS_PER_US as f64;
/// An `.hlog` interval line gives its max in milliseconds (the Java `HistogramLogWriter`'s
/// default ratio for nanosecond values); the encoded histogram keeps nanoseconds.
const NS_PER_HLOG_MAX_UNIT: f64 = NS_PER_MS as f64;

/// When the values of a histogram were recorded, for its interval log: the log's `StartTime`
/// and `BaseTime` are `start`, and its one interval runs from `from` to `to`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Interval {
    /// What the log's timestamps count from (a run's start).
    pub start: SystemTime,
    /// When recording began (at or after `start`).
    pub from: SystemTime,
    /// When it ended.
    pub to: SystemTime,
}

/// A histogram file that could not be written: which, and why.
#[derive(Debug)]
pub struct WriteError {
    /// The `.hgrm` or `.hlog` file.
    pub path: PathBuf,
    /// What went wrong.
    pub source: std::io::Error,
}

impl fmt::Display for WriteError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.path.display(), self.source)
    }
}

impl std::error::Error for WriteError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        Some(&self.source)
    }
}

/// p50, p90, p99, p99.9, max (ns) and count, as summary.json and the terminal table show them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub struct LatencySummary {
    /// Median, ns.
    pub p50: u64,
    /// 90th percentile, ns.
    pub p90: u64,
    /// 99th percentile, ns.
    pub p99: u64,
    /// 99.9th percentile, ns.
    pub p999: u64,
    /// Largest recorded value, ns.
    pub max: u64,
    /// Number of recorded values.
    pub count: u64,
}

/// A named HdrHistogram of latencies in nanoseconds, from 1 ns to 600 s at 3 significant digits.
///
/// All its memory is allocated by [`LatencyHistogram::new`]; [`LatencyHistogram::record`] never
/// allocates, locks or makes a system call, so it is safe on the real-time path.
#[derive(Debug, Clone)]
pub struct LatencyHistogram {
    name: String,
    inner: Histogram<u64>,
}

impl LatencyHistogram {
    /// An empty histogram called `name` (the `.hgrm` file's stem and the table's row label).
    pub fn new(name: &str) -> Self {
        let inner = Histogram::new_with_bounds(LOWEST_NS, HIGHEST_NS, SIGNIFICANT_DIGITS)
            .expect("the latency histogram bounds are valid constants");
        Self { name: name.to_owned(), inner }
    }

    /// The histogram's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Records one latency of `ns` nanoseconds. Values above 600 s are recorded as 600 s, 0 as
    /// 1 ns. Never allocates, locks or makes a system call.
    #[inline]
    pub fn record(&mut self, ns: u64) {
        self.inner.saturating_record(ns.max(LOWEST_NS));
    }

    /// Number of recorded values.
    pub fn count(&self) -> u64 {
        self.inner.len()
    }

    /// The value (ns) at quantile `q` in [0, 1], to the histogram's resolution; 0 if empty.
    pub fn value_at_quantile(&self, q: f64) -> u64 {
        self.inner.value_at_quantile(q)
    }

    /// The largest recorded value (ns), to the histogram's resolution; 0 if empty.
    pub fn max(&self) -> u64 {
        self.inner.max()
    }

    /// The mean of the recorded values (ns); 0 if empty.
    pub fn mean(&self) -> f64 {
        self.inner.mean()
    }

    /// The percentiles, max and count that `summary.json` and [`latency_table`] show.
    pub fn summary(&self) -> LatencySummary {
        LatencySummary {
            p50: self.value_at_quantile(0.5),
            p90: self.value_at_quantile(0.9),
            p99: self.value_at_quantile(0.99),
            p999: self.value_at_quantile(0.999),
            max: self.max(),
            count: self.count(),
        }
    }

    /// Adds every value recorded in `other` to this histogram (e.g. the histograms of a restarted
    /// process); the name stays this one's.
    pub fn merge(&mut self, other: &LatencyHistogram) {
        // Every LatencyHistogram has the same bounds and saturates into them, so this cannot fail.
        self.inner.add(&other.inner).expect("latency histograms share their bounds");
    }

    /// Forgets every recorded value; keeps the name and the memory.
    pub fn reset(&mut self) {
        self.inner.reset();
    }

    /// The HdrHistogram "percentile distribution" text format, values in microseconds (as
    /// HdrHistogram's plotter and its HistogramLogProcessor output expect).
    ///
    /// The layout is that of Java's `outputPercentileDistribution(out, 5, 1000.0)`: a header, a
    /// blank line, one line per percentile step (value, percentile, total count, 1/(1-percentile)),
    /// then the mean/standard deviation, max/total count and bucket footer lines. The final 100 %
    /// line gives `inf` as its fourth column, as the C HdrHistogram and the plotter's example file
    /// do (Java leaves the column out), so that every step line has the same four columns.
    pub fn to_hgrm(&self) -> String {
        let mut out = String::new();
        self.write_percentile_distribution(&mut out).expect("writing to a String cannot fail");
        out
    }

    /// Writes [`LatencyHistogram::to_hgrm`] to `path`, creating its parent directories.
    pub fn write_hgrm(&self, path: &Path) -> std::io::Result<()> {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir)?;
        }
        crate::storage::write_atomic(path, self.to_hgrm().as_bytes())
    }

    /// An HdrHistogram interval log (`.hlog`, as Java's `HistogramLogWriter` writes and
    /// `HistogramLogReader`, `HistogramLogProcessor` and the Python `hdrh.log` read): comment
    /// lines with the format version, `StartTime` and `BaseTime` (both `interval.start`), then
    /// one interval line tagged with the histogram's name: its start and length in seconds
    /// since `BaseTime`, its max in milliseconds and the histogram, V2-encoded, deflated and in
    /// base64. Values stay in nanoseconds.
    pub fn to_hlog(&self, interval: &Interval) -> std::io::Result<Vec<u8>> {
        let since = |t: SystemTime| t.duration_since(interval.start).unwrap_or_default();
        let from = since(interval.from);
        let length = since(interval.to).saturating_sub(from);
        let tag = Tag::new(&self.name).ok_or_else(|| {
            std::io::Error::other(format!("{:?} has a comma, space or line break: not a tag", self.name))
        })?;
        let mut out = Vec::new();
        let mut serializer = V2DeflateSerializer::new();
        let mut log = IntervalLogWriterBuilder::new()
            .add_comment(&format!("acrl latency {}, ns", self.name))
            .add_comment("[Histogram log format version 1.3]")
            .with_start_time(interval.start)
            .with_base_time(interval.start)
            .with_max_value_divisor(NS_PER_HLOG_MAX_UNIT)
            .begin_log_with(&mut out, &mut serializer)?;
        log.write_histogram(&self.inner, from, length, Some(tag)).map_err(std::io::Error::other)?;
        Ok(out)
    }

    /// Writes [`LatencyHistogram::to_hlog`] to `path`, creating its parent directories.
    pub fn write_hlog(&self, path: &Path, interval: &Interval) -> std::io::Result<()> {
        let text = self.to_hlog(interval)?;
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir)?;
        }
        crate::storage::write_atomic(path, &text)
    }

    /// Writes both forms of the histogram into `dir` (created if need be), as every writer of
    /// histograms does, so that no `.hgrm` goes without its `.hlog`:
    /// `dir/<name>.hgrm` ([`LatencyHistogram::write_hgrm`]) and `dir/<name>.hlog`
    /// ([`LatencyHistogram::write_hlog`] with `interval`). Returns the two paths, in that order.
    pub fn write_files(&self, dir: &Path, interval: &Interval) -> Result<[PathBuf; 2], WriteError> {
        let (hgrm, hlog) = (dir.join(format!("{}.hgrm", self.name)), dir.join(format!("{}.hlog", self.name)));
        self.write_hgrm(&hgrm).map_err(|source| WriteError { path: hgrm.clone(), source })?;
        self.write_hlog(&hlog, interval).map_err(|source| WriteError { path: hlog.clone(), source })?;
        Ok([hgrm, hlog])
    }

    fn write_percentile_distribution(&self, out: &mut impl fmt::Write) -> fmt::Result {
        let h = &self.inner;
        let digits = usize::from(h.sigfig());
        let us = |ns: f64| ns / NS_PER_HGRM_UNIT;

        writeln!(
            out,
            "{:>12} {:>14} {:>10} {:>14}\n",
            "Value", "Percentile", "TotalCount", "1/(1-Percentile)"
        )?;
        let mut total_count = 0;
        for step in h.iter_quantiles(TICKS_PER_HALF_DISTANCE) {
            total_count += step.count_since_last_iteration();
            let value = us(step.value_iterated_to() as f64);
            let q = step.quantile_iterated_to();
            // At q = 1 the last column is infinite and prints as `inf`.
            let inverse = 1.0 / (1.0 - q);
            writeln!(out, "{value:12.digits$} {q:.12} {total_count:10} {inverse:14.2}")?;
        }
        let (mean, stdev, max) = (us(h.mean()), us(h.stdev()), us(h.max() as f64));
        writeln!(out, "#[Mean    = {mean:12.digits$}, StdDeviation   = {stdev:12.digits$}]")?;
        writeln!(out, "#[Max     = {max:12.digits$}, Total count    = {:12}]", h.len())?;
        writeln!(out, "#[Buckets = {:12}, SubBuckets     = {:12}]", h.buckets(), self.sub_bucket_count())
    }

    /// HdrHistogram's sub-bucket count, which the crate does not expose: the counts array holds
    /// half a bucket's sub-buckets for each bucket, plus one more half for bucket 0's lower half.
    fn sub_bucket_count(&self) -> usize {
        2 * self.inner.distinct_values() / (usize::from(self.inner.buckets()) + 1)
    }
}

/// A one-line-per-histogram table: name, p50, p90, p99, p99.9, max (human units: ns/us/ms, s from
/// one second), count, and an optional deadline-miss column.
///
/// Each row is `(name, summary, deadline misses)`; the `misses` column is shown when any row has
/// `Some`, with `-` for the rows that have `None`. The first line is the column header.
pub fn latency_table(rows: &[(&str, LatencySummary, Option<u64>)]) -> String {
    const NAME_HEADER: &str = "latency";
    const COLUMNS: [&str; 6] = ["p50", "p90", "p99", "p99.9", "max", "count"];
    const MISSES_HEADER: &str = "misses";
    const COLUMN_WIDTH: usize = 10;
    let name_width = rows.iter().map(|(name, ..)| name.chars().count()).fold(NAME_HEADER.len(), usize::max);
    let show_misses = rows.iter().any(|(.., misses)| misses.is_some());

    let line = |table: &mut String, name: &str, cells: &[String]| {
        table.push_str(&format!("{name:<name_width$}"));
        for cell in cells {
            table.push_str(&format!(" {cell:>COLUMN_WIDTH$}"));
        }
        table.push('\n');
    };

    let mut table = String::new();
    let mut header: Vec<String> = COLUMNS.map(String::from).into();
    if show_misses {
        header.push(MISSES_HEADER.to_owned());
    }
    line(&mut table, NAME_HEADER, &header);
    for (name, s, misses) in rows {
        let mut cells: Vec<String> = [s.p50, s.p90, s.p99, s.p999, s.max].map(human_ns).into();
        cells.push(s.count.to_string());
        if show_misses {
            cells.push(misses.map_or_else(|| "-".to_owned(), |m| m.to_string()));
        }
        line(&mut table, name, &cells);
    }
    table
}

/// `ns` in the largest unit (s, ms, us, ns) it reaches, to three significant digits.
fn human_ns(ns: u64) -> String {
    const UNITS: [(u64, &str); 3] = [(NS_PER_S, "s"), (NS_PER_MS, "ms"), (NS_PER_US, "us")];
    for (scale, unit) in UNITS {
        if ns >= scale {
            let v = ns as f64 / scale as f64;
            let decimals = if v < 10.0 {
                2
            } else if v < 100.0 {
                1
            } else {
                0
            };
            return format!("{v:.decimals$} {unit}");
        }
    }
    format!("{ns} ns")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 1..=n ns, once each.
    fn uniform(n: u64) -> LatencyHistogram {
        let mut h = LatencyHistogram::new("uniform");
        (1..=n).for_each(|ns| h.record(ns));
        h
    }

    /// True if `a` and `b` agree to the histogram's 0.1 % resolution.
    fn close(a: u64, b: u64) -> bool {
        a.abs_diff(b) as f64 <= b as f64 * 1e-3
    }

    #[test]
    fn percentiles_of_a_uniform_distribution() {
        let h = uniform(10_000);
        assert_eq!(h.name(), "uniform");
        assert_eq!(h.count(), 10_000);
        let s = h.summary();
        for (got, want) in [(s.p50, 5_000), (s.p90, 9_000), (s.p99, 9_900), (s.p999, 9_990), (s.max, 10_000)]
        {
            assert!(close(got, want), "{got} vs {want}");
        }
        assert_eq!(s.count, 10_000);
        assert_eq!(h.value_at_quantile(0.0), 1);
        assert!((h.mean() - 5_000.5).abs() < 5.0, "mean {}", h.mean());
    }

    #[test]
    fn out_of_range_values_saturate() {
        let mut h = LatencyHistogram::new("saturate");
        let buckets = h.inner.distinct_values();
        h.record(0);
        h.record(HIGHEST_NS + 1);
        h.record(u64::MAX);
        assert_eq!(h.count(), 3);
        assert_eq!(h.value_at_quantile(0.0), LOWEST_NS);
        assert!(h.max() >= HIGHEST_NS && close(h.max(), HIGHEST_NS), "max {}", h.max());
        assert_eq!(h.value_at_quantile(0.5), h.max());
        // Nothing grew: record() stays within the memory allocated up front.
        assert!(!h.inner.is_auto_resize());
        assert_eq!(h.inner.distinct_values(), buckets);
    }

    #[test]
    fn merge_adds_and_reset_forgets() {
        let mut a = LatencyHistogram::new("a");
        let mut b = LatencyHistogram::new("b");
        (1..=100).for_each(|ns| a.record(ns));
        (101..=200).for_each(|ns| b.record(ns));
        a.merge(&b);
        assert_eq!(a.name(), "a");
        assert_eq!(a.count(), 200);
        assert_eq!(a.max(), 200);
        assert_eq!(a.value_at_quantile(0.5), 100);
        assert_eq!(b.count(), 100);

        a.merge(&LatencyHistogram::new("empty"));
        assert_eq!(a.count(), 200);

        a.reset();
        assert_eq!(a.summary(), LatencySummary::default());
        assert_eq!(a.mean(), 0.0);
        a.record(7);
        assert_eq!(a.summary(), LatencySummary { p50: 7, p90: 7, p99: 7, p999: 7, max: 7, count: 1 });
    }

    /// A parsed `.hgrm`: the step lines (value in ns, percentile, total count, 1/(1-p)) and the
    /// footer's numbers by key.
    struct Hgrm {
        steps: Vec<(u64, f64, u64, f64)>,
        footer: Vec<(String, f64)>,
    }

    impl Hgrm {
        fn footer(&self, key: &str) -> f64 {
            self.footer.iter().find(|(k, _)| k == key).unwrap_or_else(|| panic!("no {key}")).1
        }
    }

    fn parse_hgrm(text: &str) -> Hgrm {
        let mut lines = text.lines();
        let header: Vec<_> = lines.next().expect("header").split_whitespace().collect();
        assert_eq!(header, ["Value", "Percentile", "TotalCount", "1/(1-Percentile)"]);
        assert_eq!(lines.next(), Some(""), "blank line after the header");
        let (mut steps, mut footer) = (Vec::new(), Vec::new());
        for line in lines {
            if let Some(body) = line.strip_prefix("#[") {
                let body = body.strip_suffix(']').expect("footer ends with ]");
                for field in body.split(',') {
                    let (key, value) = field.split_once('=').expect("key = value");
                    footer.push((key.trim().to_owned(), value.trim().parse().expect("footer number")));
                }
                continue;
            }
            assert!(footer.is_empty(), "step line after the footer: {line:?}");
            let cols: Vec<_> = line.split_whitespace().collect();
            assert_eq!(cols.len(), 4, "{line:?}");
            // Three decimals of microseconds are exactly nanoseconds.
            let (whole, frac) = cols[0].split_once('.').expect("value with decimals");
            assert_eq!(frac.len(), 3, "{line:?}");
            let ns = format!("{whole}{frac}").parse().expect("value");
            assert_eq!(cols[1].split_once('.').expect("percentile").1.len(), 12, "{line:?}");
            let p = cols[1].parse().expect("percentile");
            let inverse = cols[3].parse().expect("1/(1-p) or inf");
            steps.push((ns, p, cols[2].parse().expect("count"), inverse));
        }
        assert_eq!(footer.len(), 6, "three footer lines of two fields");
        Hgrm { steps, footer }
    }

    #[test]
    fn hgrm_round_trips() {
        let h = uniform(10_000);
        let text = h.to_hgrm();
        let hgrm = parse_hgrm(&text);
        assert!(hgrm.steps.len() > 20, "{} steps", hgrm.steps.len());

        let mut previous = (0, 0.0, 0);
        for &(ns, p, count, inverse) in &hgrm.steps {
            assert!(ns >= previous.0 && p >= previous.1 && count >= previous.2, "not monotonic");
            // Each value is a bucket's top; the count is the values at or below it, which covers p.
            assert_eq!(h.inner.highest_equivalent(ns), ns);
            assert_eq!(count, h.inner.count_between(0, ns));
            assert!(count as f64 >= p * h.count() as f64);
            if p < 1.0 {
                assert!(
                    (inverse - 1.0 / (1.0 - p)).abs() <= 0.005 * inverse.max(1.0),
                    "1/(1-{p}) = {inverse}"
                );
            }
            previous = (ns, p, count);
        }
        let &(ns, p, count, inverse) = hgrm.steps.last().expect("steps");
        assert_eq!((ns, p, count, inverse), (h.max(), 1.0, h.count(), f64::INFINITY));
        assert!(text.lines().nth(hgrm.steps.len() + 1).expect("last step").ends_with(" inf"));
        assert_eq!(hgrm.steps[0].1, 0.0);
        assert_eq!(hgrm.steps[0].0, 1);

        assert!((hgrm.footer("Mean") - h.mean() / 1e3).abs() < 1e-3);
        assert!((hgrm.footer("StdDeviation") - h.inner.stdev() / 1e3).abs() < 1e-3);
        assert_eq!(hgrm.footer("Max"), h.max() as f64 / 1e3);
        assert_eq!(hgrm.footer("Total count"), 10_000.0);
        assert_eq!(hgrm.footer("Buckets"), 30.0);
        assert_eq!(hgrm.footer("SubBuckets"), 2048.0);
    }

    #[test]
    fn hgrm_matches_hdrhistogram_layout() {
        let mut h = LatencyHistogram::new("one");
        h.record(1_500);
        let text = h.to_hgrm();
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some("       Value     Percentile TotalCount 1/(1-Percentile)"));
        assert_eq!(lines.next(), Some(""));
        assert_eq!(lines.next(), Some("       1.500 0.000000000000          1           1.00"));
        assert_eq!(lines.next(), Some("       1.500 1.000000000000          1            inf"));
        assert_eq!(lines.next(), Some("#[Mean    =        1.500, StdDeviation   =        0.000]"));
        assert_eq!(lines.next(), Some("#[Max     =        1.500, Total count    =            1]"));
        assert_eq!(lines.next(), Some("#[Buckets =           30, SubBuckets     =         2048]"));
        assert_eq!(lines.next(), None);
    }

    #[test]
    fn empty_histogram_writes_a_valid_file() {
        let h = LatencyHistogram::new("empty");
        assert_eq!(h.summary(), LatencySummary::default());
        let hgrm = parse_hgrm(&h.to_hgrm());
        assert!(hgrm.steps.is_empty());
        assert_eq!(hgrm.footer("Total count"), 0.0);
        assert_eq!(hgrm.footer("Max"), 0.0);
        assert_eq!(hgrm.footer("Mean"), 0.0);

        let dir = std::env::temp_dir().join(format!("acrl-latency-test-{}", std::process::id()));
        let path = dir.join("latency").join("empty.hgrm");
        h.write_hgrm(&path).expect("write");
        assert_eq!(std::fs::read_to_string(&path).expect("read"), h.to_hgrm());
        std::fs::remove_dir_all(&dir).expect("clean up");
    }

    /// An interval of an `.hlog`: tag, start, length, max, histogram.
    type Logged = (String, Duration, Duration, f64, Histogram<u64>);

    /// The entries of an `.hlog`, as the crate's own reader parses them: StartTime, BaseTime and
    /// each interval.
    fn read_hlog(bytes: &[u8]) -> (Vec<Duration>, Vec<Duration>, Vec<Logged>) {
        use base64::Engine as _;
        use hdrhistogram::serialization::Deserializer;
        use hdrhistogram::serialization::interval_log::{IntervalLogIterator, LogEntry};
        let (mut starts, mut bases, mut intervals) = (Vec::new(), Vec::new(), Vec::new());
        for entry in IntervalLogIterator::new(bytes) {
            match entry.expect("a valid interval log") {
                LogEntry::StartTime(t) => starts.push(t),
                LogEntry::BaseTime(t) => bases.push(t),
                LogEntry::Interval(i) => {
                    let raw = base64::engine::general_purpose::STANDARD
                        .decode(i.encoded_histogram())
                        .expect("base64");
                    let h: Histogram<u64> =
                        Deserializer::new().deserialize(&mut &raw[..]).expect("a histogram");
                    let tag = i.tag().expect("a tag").as_str().to_owned();
                    intervals.push((tag, i.start_timestamp(), i.duration(), i.max(), h));
                }
            }
        }
        (starts, bases, intervals)
    }

    use std::time::{Duration, UNIX_EPOCH};

    #[test]
    fn hlog_holds_the_histogram_its_interval_and_its_name() {
        let mut h = uniform(10_000);
        h.record(3 * NS_PER_MS);
        let h = LatencyHistogram { name: "joint_state-features".into(), inner: h.inner };
        let start = UNIX_EPOCH + Duration::from_millis(1_700_000_000_250);
        let interval = Interval {
            start,
            from: start + Duration::from_millis(1_500),
            to: start + Duration::from_millis(61_750),
        };
        let bytes = h.to_hlog(&interval).expect("encode");
        let text = std::str::from_utf8(&bytes).expect("text");
        assert!(text.contains("#[StartTime: 1700000000.250 (seconds since epoch)]\n"), "{text}");
        assert!(text.contains("#[BaseTime: 1700000000.250 (seconds since epoch)]\n"), "{text}");
        assert!(
            text.lines().last().unwrap().starts_with("Tag=joint_state-features,1.500,60.250,3.000,"),
            "{text}"
        );

        let (starts, bases, intervals) = read_hlog(&bytes);
        assert_eq!(starts, [Duration::from_millis(1_700_000_000_250)]);
        assert_eq!(bases, starts);
        assert_eq!(intervals.len(), 1);
        let (tag, from, length, max, back) = &intervals[0];
        assert_eq!(tag, "joint_state-features");
        assert_eq!((*from, *length), (Duration::from_millis(1_500), Duration::from_millis(60_250)));
        // The line's max is for people: milliseconds to three decimals.
        assert_eq!(format!("{max:.3}"), format!("{:.3}", h.max() as f64 / 1e6));
        // The same histogram: every bucket's count, the bounds and the precision.
        assert_eq!(back, &h.inner);
        assert_eq!((back.low(), back.high(), back.sigfig()), (LOWEST_NS, HIGHEST_NS, SIGNIFICANT_DIGITS));
        assert_eq!(back.value_at_quantile(0.99), h.summary().p99);
    }

    #[test]
    fn hlog_of_an_empty_histogram_and_of_a_bad_name() {
        let start = UNIX_EPOCH + Duration::from_secs(1_700_000_000);
        let interval = Interval { start, from: start, to: start };
        let empty = LatencyHistogram::new("empty");
        let (_, _, intervals) = read_hlog(&empty.to_hlog(&interval).expect("encode"));
        assert_eq!(intervals.len(), 1);
        assert_eq!(intervals[0].4.len(), 0);
        // Recording that began before the log's start counts from the start.
        let early = Interval { from: start - Duration::from_secs(1), ..interval };
        let (_, _, intervals) = read_hlog(&empty.to_hlog(&early).expect("encode"));
        assert_eq!(intervals[0].1, Duration::ZERO);

        let e = LatencyHistogram::new("two words").to_hlog(&interval).unwrap_err().to_string();
        assert!(e.contains("\"two words\"") && e.contains("not a tag"), "{e}");

        let dir = std::env::temp_dir().join(format!("acrl-hlog-test-{}", std::process::id()));
        let path = dir.join("latency").join("empty.hlog");
        empty.write_hlog(&path, &interval).expect("write");
        assert_eq!(std::fs::read(&path).expect("read"), empty.to_hlog(&interval).unwrap());
        std::fs::remove_dir_all(&dir).expect("clean up");
    }

    #[test]
    fn write_files_puts_the_hlog_beside_the_hgrm_and_names_what_fails() {
        let h = uniform(1_000);
        let start = UNIX_EPOCH + Duration::from_secs(1_700_000_000);
        let interval = Interval { start, from: start, to: start + Duration::from_secs(1) };
        let dir = std::env::temp_dir().join(format!("acrl-files-test-{}", std::process::id()));
        let latency = dir.join("latency");
        let [hgrm, hlog] = h.write_files(&latency, &interval).expect("write");
        assert_eq!(
            (hgrm.clone(), hlog.clone()),
            (latency.join("uniform.hgrm"), latency.join("uniform.hlog"))
        );
        assert_eq!(std::fs::read_to_string(&hgrm).expect("read"), h.to_hgrm());
        assert_eq!(std::fs::read(&hlog).expect("read"), h.to_hlog(&interval).unwrap());

        // A file where the folder should be: the error names the file it could not write.
        let blocked = dir.join("blocked");
        std::fs::write(&blocked, "").expect("write");
        let e = h.write_files(&blocked, &interval).unwrap_err();
        assert_eq!(e.path, blocked.join("uniform.hgrm"));
        assert!(e.to_string().starts_with(&format!("{}: ", e.path.display())), "{e}");
        let e = LatencyHistogram::new("a b").write_files(&latency, &interval).unwrap_err();
        assert_eq!(e.path, latency.join("a b.hlog"));
        std::fs::remove_dir_all(&dir).expect("clean up");
    }

    #[test]
    fn summary_serializes_with_its_field_names() {
        let s = uniform(100).summary();
        let text = toml::to_string(&s).expect("serialize");
        assert!(text.contains("p999 = "), "{text}");
        assert_eq!(toml::from_str::<LatencySummary>(&text).expect("deserialize"), s);
    }

    #[test]
    fn table_has_one_aligned_line_per_histogram() {
        let fast =
            LatencySummary { p50: 850, p90: 1_200, p99: 15_500, p999: 250_000, max: 3_000_000, count: 42 };
        let slow = LatencySummary { p50: 2 * NS_PER_S, ..LatencySummary::default() };
        let table = latency_table(&[("emg->features", fast, None), ("arm sense-to-act", slow, Some(3))]);
        let lines: Vec<_> = table.lines().collect();
        assert_eq!(lines.len(), 3, "{table}");
        let header: Vec<_> = lines[0].split_whitespace().collect();
        assert_eq!(header, ["latency", "p50", "p90", "p99", "p99.9", "max", "count", "misses"]);
        assert!(lines.iter().all(|l| l.chars().count() == lines[0].chars().count()), "{table}");
        assert!(lines[1].starts_with("emg->features "));
        for cell in ["850 ns", "1.20 us", "15.5 us", "250 us", "3.00 ms", " 42", " -"] {
            assert!(lines[1].contains(cell), "{cell:?} in {:?}", lines[1]);
        }
        assert!(lines[2].contains("2.00 s") && lines[2].ends_with(" 3"), "{:?}", lines[2]);

        let no_misses = latency_table(&[("emg->features", fast, None)]);
        assert!(!no_misses.contains("misses"), "{no_misses}");
        assert_eq!(latency_table(&[]).lines().count(), 1);
    }
}

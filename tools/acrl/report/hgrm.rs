//! Reading HdrHistogram percentile-distribution files (`.hgrm`) back: the step lines (value,
//! percentile, total count, 1/(1-percentile)) and the footer (mean, standard deviation, max,
//! total count), as [`LatencyHistogram::to_hgrm`] and HdrHistogram's own tools write them.
//! Values are in the file's unit, microseconds for every file acrl writes.

use acrl_shared::latency::LatencyHistogram;
use std::path::{Path, PathBuf};

/// A line of `.hgrm` text that does not parse.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("line {line}: {what}: `{text}`")]
pub struct LineError {
    /// Counted from 1.
    pub line: usize,
    pub what: String,
    pub text: String,
}

/// A percentile distribution that could not be read.
#[derive(Debug, thiserror::Error)]
pub enum HgrmError {
    #[error("{path}: cannot read: {source}")]
    Read { path: PathBuf, source: std::io::Error },
    #[error("{path}: {source}")]
    File { path: PathBuf, source: LineError },
    #[error("histogram {name}: {source}")]
    Histogram { name: String, source: LineError },
}

/// One step line of a percentile distribution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// The value at this percentile, us.
    pub value_us: f64,
    /// The percentile as a fraction, 0..=1.
    pub percentile: f64,
    /// How many values are at or below `value_us`.
    pub total_count: u64,
    /// 1/(1-percentile); infinite on the last (100 %) line.
    pub inverse: f64,
}

/// A parsed percentile distribution.
#[derive(Debug, Clone, PartialEq)]
pub struct Hgrm {
    /// The histogram's name (the file's stem).
    pub name: String,
    /// The step lines, in file order.
    pub steps: Vec<Step>,
    /// The mean, us (from the footer; 0 without one).
    pub mean_us: f64,
    /// The largest value, us (from the footer, else the last step's).
    pub max_us: f64,
    /// The number of values (from the footer, else the last step's total count).
    pub total_count: u64,
}

impl Hgrm {
    /// Reads and parses `path`; the name is the file's stem. Errors name the file and line.
    pub fn read(path: &Path) -> Result<Hgrm, HgrmError> {
        let text = std::fs::read_to_string(path)
            .map_err(|source| HgrmError::Read { path: path.to_path_buf(), source })?;
        let name = path.file_stem().map_or_else(String::new, |s| s.to_string_lossy().into_owned());
        Hgrm::parse(&name, &text).map_err(|source| HgrmError::File { path: path.to_path_buf(), source })
    }

    /// The distribution of a histogram, through the same text a `.hgrm` file holds.
    pub fn of(h: &LatencyHistogram) -> Result<Hgrm, HgrmError> {
        Hgrm::parse(h.name(), &h.to_hgrm())
            .map_err(|source| HgrmError::Histogram { name: h.name().to_string(), source })
    }

    /// Parses the text of a `.hgrm` file: an optional header line naming the columns, step
    /// lines of four numbers (the fourth may be `inf`), and `#[key = value, ...]` footer lines.
    /// Errors name the line.
    pub fn parse(name: &str, text: &str) -> Result<Hgrm, LineError> {
        let mut steps = Vec::new();
        let (mut mean, mut max, mut total) = (None, None, None);
        for (i, line) in text.lines().enumerate() {
            let at = |what: String| LineError { line: i + 1, what, text: line.to_string() };
            let line_t = line.trim();
            if line_t.is_empty() || line_t.starts_with("Value") {
                continue;
            }
            if let Some(body) = line_t.strip_prefix("#[") {
                let body =
                    body.strip_suffix(']').ok_or_else(|| at("a footer line must end with ]".into()))?;
                for field in body.split(',') {
                    let (key, value) =
                        field.split_once('=').ok_or_else(|| at("expected key = value".into()))?;
                    let value: f64 = value
                        .trim()
                        .parse()
                        .map_err(|_| at(format!("`{}` is not a number", value.trim())))?;
                    match key.trim() {
                        "Mean" => mean = Some(value),
                        "Max" => max = Some(value),
                        "Total count" => total = Some(value as u64),
                        _ => {}
                    }
                }
                continue;
            }
            if line_t.starts_with('#') {
                continue;
            }
            let cols: Vec<&str> = line_t.split_whitespace().collect();
            let [value, percentile, count, inverse] = cols[..] else {
                return Err(at(format!("expected 4 columns, found {}", cols.len())));
            };
            let num = |s: &str, what: &str| {
                s.parse::<f64>().map_err(|_| at(format!("{what} `{s}` is not a number")))
            };
            let step = Step {
                value_us: num(value, "value")?,
                percentile: num(percentile, "percentile")?,
                total_count: count
                    .parse()
                    .map_err(|_| at(format!("total count `{count}` is not a count")))?,
                inverse: num(inverse, "1/(1-percentile)")?,
            };
            if !(0.0..=1.0).contains(&step.percentile) {
                return Err(at(format!("percentile {} is outside 0..1", step.percentile)));
            }
            if steps
                .last()
                .is_some_and(|p: &Step| step.percentile < p.percentile || step.value_us < p.value_us)
            {
                return Err(at("the steps must not decrease".into()));
            }
            steps.push(step);
        }
        let last = steps.last().copied();
        Ok(Hgrm {
            name: name.to_string(),
            mean_us: mean.unwrap_or(0.0),
            max_us: max.or(last.map(|s| s.value_us)).unwrap_or(0.0),
            total_count: total.or(last.map(|s| s.total_count)).unwrap_or(0),
            steps,
        })
    }

    /// The curve the HdrHistogram plotter draws: (1/(1-percentile), value us) for every step
    /// with a finite x, then the maximum at x = the count (the finest percentile the count
    /// resolves, 1 - 1/count).
    pub fn curve(&self) -> Vec<(f64, f64)> {
        let mut points: Vec<(f64, f64)> = self
            .steps
            .iter()
            .filter(|s| s.inverse.is_finite())
            .map(|s| (s.inverse.max(1.0), s.value_us))
            .collect();
        if self.total_count > 1 {
            let x = self.total_count as f64;
            if points.last().is_none_or(|&(px, _)| px < x) {
                points.push((x, self.max_us));
            }
        }
        points
    }

    /// The value at percentile `p` (0..=1), us: the first step at or above it; the max beyond.
    pub fn value_at(&self, p: f64) -> f64 {
        self.steps.iter().find(|s| s.percentile >= p).map_or(self.max_us, |s| s.value_us)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_back_what_latency_histogram_writes() {
        let mut h = LatencyHistogram::new("uniform");
        (1..=10_000u64).for_each(|ns| h.record(ns * 1000));
        let g = Hgrm::of(&h).unwrap();
        assert_eq!(g.name, "uniform");
        assert_eq!(g.total_count, 10_000);
        assert!((g.max_us - 10_000.0).abs() < 10.0, "{}", g.max_us);
        assert!((g.mean_us - 5_000.5).abs() < 10.0, "{}", g.mean_us);
        assert!((g.value_at(0.99) - 9_900.0).abs() < 20.0, "{}", g.value_at(0.99));
        assert!(g.steps.last().unwrap().inverse.is_infinite());
        let c = g.curve();
        assert_eq!(c[0], (1.0, g.steps[0].value_us));
        assert_eq!(*c.last().unwrap(), (10_000.0, g.max_us));
        assert!(c.windows(2).all(|w| w[0].0 <= w[1].0 && w[0].1 <= w[1].1));
    }

    #[test]
    fn bad_lines_are_named() {
        let e = Hgrm::parse("x", "Value Percentile TotalCount 1/(1-Percentile)\n\n1.0 0.5 3\n").unwrap_err();
        assert_eq!(e.line, 3);
        assert!(e.to_string().starts_with("line 3: expected 4 columns"), "{e}");
        let e = Hgrm::parse("x", "1.0 0.5 3 2.0\n0.5 0.9 4 10.0\n").unwrap_err();
        assert!(e.line == 2 && e.what.contains("must not decrease"), "{e}");
        let e = Hgrm::parse("x", "1.0 0.5 3 2.0\n#[Max = lots]\n").unwrap_err();
        assert!(e.line == 2 && e.to_string().contains("lots"), "{e}");
        // Without a footer the last step gives the max and the count.
        let g = Hgrm::parse("x", "1.0 0.0 1 1.0\n2.0 1.0 2 inf\n").unwrap();
        assert_eq!((g.max_us, g.total_count), (2.0, 2));
        let e = Hgrm::read(Path::new("/nonexistent/x.hgrm")).unwrap_err().to_string();
        assert!(e.starts_with("/nonexistent/x.hgrm: cannot read"), "{e}");
    }
}

//! The latency histograms of a run folder, read by another implementation of HdrHistogram:
//! every `latency/<hop>.hgrm` has a `latency/<hop>.hlog` interval log beside it, which the
//! Python `hdrhistogram` package (pinned in `python/requirements.txt`) reads back to the
//! figures of `summary.json`.

use crate::common;

use common::{acrl, isolated, python};
use serde_json::Value;
use std::path::Path;
use std::process::Command;
use std::time::{SystemTime, UNIX_EPOCH};

/// Reads an `.hlog` twice with the Python package: through its log reader
/// (`hdrh.log.HistogramLogReader`) and by decoding the interval line's payload itself
/// (`HdrHistogram.decode`); prints what each found as JSON.
const READ_HLOG: &str = r##"
import json, sys
from hdrh.histogram import HdrHistogram
from hdrh.log import HistogramLogReader

path = sys.argv[1]
reader = HistogramLogReader(path, HdrHistogram(1, 600 * 10**9, 3))
h = reader.get_next_interval_histogram()
assert h is not None, "no interval in " + path
assert reader.get_next_interval_histogram() is None, "more than one interval in " + path
line = [l for l in open(path, encoding="utf-8") if not l.startswith("#")][0].rstrip("\n")
tag, start, length, max_ms, payload = line.split(",")
decoded = HdrHistogram.decode(payload)
print(json.dumps({
    "tag": h.get_tag(),
    "line_tag": tag,
    "start_time_s": reader.get_start_time_sec(),
    "interval_start_ms": h.get_start_time_stamp(),
    "interval_end_ms": h.get_end_time_stamp(),
    "count": h.get_total_count(),
    "p99": h.get_value_at_percentile(99),
    "max": h.get_max_value(),
    "decoded_count": decoded.get_total_count(),
    "decoded_p99": decoded.get_value_at_percentile(99),
    "significant_figures": decoded.significant_figures,
}))
"##;

fn read_hlog(path: &Path) -> Value {
    let out = Command::new(python()).args(["-c", READ_HLOG]).arg(path).output().unwrap();
    assert!(out.status.success(), "{}: {}", path.display(), String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

fn unix_s(t: SystemTime) -> f64 {
    t.duration_since(UNIX_EPOCH).unwrap().as_secs_f64()
}

#[test]
fn python_hdrhistogram_reads_the_run_s_interval_logs_to_the_summary_s_figures() {
    // Make the virtual environment before the run, outside of its time.
    python();
    let _g = isolated();
    let name = "hlog";
    let dir = common::scratch(name);
    let before = unix_s(SystemTime::now());
    // 3,000 ticks: 99% of the count is a whole number, where Python's rank (rounded) and
    // Rust's (rounded up) are the same sample.
    let o = acrl(&["run", "--quiet", "--name", name, "--out", dir.to_str().unwrap(), "--steps", "3000"])
        .output()
        .unwrap();
    let after = unix_s(SystemTime::now());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();

    // Every histogram is written both ways.
    let latency = dir.join("latency");
    let mut hops: Vec<String> = std::fs::read_dir(&latency)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "hgrm"))
        .map(|p| p.file_stem().unwrap().to_string_lossy().to_string())
        .collect();
    hops.sort();
    assert!(hops.contains(&"sense_to_act".to_string()), "{hops:?}");
    for hop in &hops {
        assert!(latency.join(format!("{hop}.hlog")).is_file(), "no {hop}.hlog beside {hop}.hgrm");
    }

    let want = &summary["latency_ns"]["sense_to_act"];
    let (p99, count) = (want["p99"].as_u64().unwrap(), want["count"].as_u64().unwrap());
    assert_eq!(count, 3000, "{want}");
    let got = read_hlog(&latency.join("sense_to_act.hlog"));
    assert_eq!(got["tag"], "sense_to_act", "{got}");
    assert_eq!(got["line_tag"], "Tag=sense_to_act", "{got}");
    assert_eq!(got["significant_figures"], 3, "{got}");
    for (key, p99_key) in [("count", "p99"), ("decoded_count", "decoded_p99")] {
        assert_eq!(got[key].as_u64(), Some(count), "{key}: {got}");
        let python_p99 = got[p99_key].as_u64().unwrap();
        // Within the histogram's precision (3 significant digits); the same bucket in fact.
        assert!(
            python_p99.abs_diff(p99) as f64 <= p99 as f64 * 1e-3,
            "{p99_key} {python_p99} vs summary {p99}"
        );
    }
    assert!(
        got["max"].as_u64().unwrap().abs_diff(want["max"].as_u64().unwrap()) as f64
            <= 1e-3 * got["max"].as_f64().unwrap()
    );

    // The log's start is the run's, its interval the process's time within the run.
    let start = got["start_time_s"].as_f64().unwrap();
    let (from, to) =
        (got["interval_start_ms"].as_f64().unwrap() / 1e3, got["interval_end_ms"].as_f64().unwrap() / 1e3);
    let slack = 0.01;
    assert!(
        before - slack <= start && start <= from && from < to && to <= after + slack,
        "{before} {start} {from} {to} {after}"
    );
}

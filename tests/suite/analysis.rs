//! `examples/analysis.py`, the analysis a researcher copies, run in the tests' Python
//! environment on a real run and a small study: it exits 0, draws real PNG files, and the
//! figures it prints from the recording are the run's own (every topic's count, the ticks,
//! the MAEs the arm computed).

use crate::common;

use common::{acrl, isolated, leftovers, python, repo, scratch, succeeded};
use serde_json::Value;
use std::path::Path;
use std::process::Command;

const STEPS: u64 = 3000;

/// The whitespace-separated fields of the line of `out` whose first field is `key`.
fn fields<'a>(out: &'a str, key: &str) -> Vec<&'a str> {
    let line = out.lines().find(|l| l.split_whitespace().next() == Some(key));
    line.unwrap_or_else(|| panic!("no line {key:?} in\n{out}")).split_whitespace().collect()
}

/// The number after `key` on its line.
fn number<T: std::str::FromStr>(out: &str, key: &str) -> T {
    let f = fields(out, key);
    f[1].parse().unwrap_or_else(|_| panic!("{key}: {:?} is not a number", f[1]))
}

/// Width and height of a PNG file, after checking its signature and its header chunk.
fn png_size(path: &Path) -> (u32, u32) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(bytes.len() > 20_000, "{}: only {} bytes", path.display(), bytes.len());
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{}: not a PNG", path.display());
    assert_eq!(&bytes[12..16], b"IHDR", "{}", path.display());
    let be = |i: usize| u32::from_be_bytes(bytes[i..i + 4].try_into().unwrap());
    (be(16), be(20))
}

#[test]
fn analysis_example_reads_a_run_and_a_study_to_their_own_figures() {
    // Make the virtual environment before the run, outside of its time.
    let python = python();
    let _g = isolated();
    let dir = scratch("run");
    let study = scratch("study");
    let figures = scratch("figures");
    let run = acrl(&[
        "run",
        "--quiet",
        "--mode",
        "lockstep",
        "--steps",
        &STEPS.to_string(),
        "--reward",
        "fixed+human",
        "--human",
        "teacher",
        "--name",
        "analysis",
        "--out",
        dir.to_str().unwrap(),
    ])
    .output()
    .unwrap();
    succeeded(&run, "acrl run");
    let steps = STEPS.to_string();
    let args = ["study", "--quiet", "--trials", "2", "--blocks", "1", "--steps", &steps, "--out"];
    succeeded(&acrl(&args).arg(&study).output().unwrap(), "acrl study");
    assert!(leftovers().is_empty(), "{:?}", leftovers());

    let script = repo().join("examples").join("analysis.py");
    let o = Command::new(python)
        .arg(&script)
        .args(["--run".as_ref(), dir.as_os_str(), "--study".as_ref(), study.as_os_str()])
        .args(["--out".as_ref(), figures.as_os_str()])
        .output()
        .unwrap();
    let out = succeeded(&o, "analysis.py");

    // Real figures: the four panels of Figure 2 and the learning curves.
    let (w, h) = png_size(&figures.join("figure2.png"));
    assert!(w >= 800 && h > w, "figure2.png is {w}x{h}");
    let (w, h) = png_size(&figures.join("learning_curves.png"));
    assert!(w >= 800 && h >= 400, "learning_curves.png is {w}x{h}");

    // Every topic as the recorder counted it; one tick per step, the closing sample aside.
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["steps"].as_u64(), Some(STEPS), "{summary}");
    let messages = summary["recording"]["messages"].as_object().expect("recording.messages");
    for topic in ["joint_state", "action", "reward", "features", "emg", "feedback", "status"] {
        let want = messages[topic].as_u64().unwrap_or_else(|| panic!("messages.{topic}"));
        assert_eq!(number::<u64>(&out, &format!("/{topic}")), want, "/{topic}\n{out}");
    }
    assert_eq!(number::<u64>(&out, "/joint_state"), STEPS + 1, "{out}");
    assert_eq!(number::<u64>(&out, "ticks"), STEPS, "{out}");
    assert_eq!(number::<u64>(&out, "/action"), STEPS, "{out}");

    // The MAEs from /joint_state are the arm's, to rounding.
    for key in ["mae_all", "mae_last10k", "mae_last5k"] {
        let (mine, arm) = (number::<f64>(&out, key), summary[key].as_f64().unwrap());
        assert!(arm > 0.0 && (mine - arm).abs() <= 1e-12, "{key}: {mine} vs summary {arm}\n{out}");
    }

    // The study: every trial of trials.csv, four conditions, the matched-scale control and
    // the three floors.
    let conditions = [
        "fixed",
        "relative",
        "human",
        "fixed+human",
        "fixed@fixed+human",
        "still-arm",
        "unlearned",
        "oracle",
    ];
    let rows = std::fs::read_to_string(study.join("trials.csv")).unwrap().lines().count() - 1;
    assert_eq!(rows, 2 * conditions.len());
    assert_eq!(fields(&out, "study")[2], format!("{rows}"), "{out}");
    for condition in conditions {
        assert_eq!(number::<u64>(&out, condition), 2, "{condition}\n{out}");
    }

    // A folder that is not a run: the message names the missing file, nothing is drawn.
    let o = Command::new(python).arg(&script).arg("--run").arg(&study).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{err}");
    assert!(err.contains(&study.join("summary.json").display().to_string()), "{err}");
    assert!(!study.join("figure2.png").exists());
}

//! `acrl study`: the claims the study shows in the three seed blocks of docs/study.md (seeds 1,
//! 1001 and 2001, 30 trials each) are checked on a fourth block, and nothing else is asserted of
//! the outcome; its outputs are reproducible to the bit, tidy and complete; bad sweeps are refused.

use acrl::study::analysis::StudyReport;
use acrl::study::claims::Verdict;
use acrl::study::design::Design;
use acrl::study::sweep::{Layout, points};
use acrl::study::{self, StudyPlan};
use acrl_shared::Config;
use std::path::PathBuf;
use std::process::Command;

use crate::common;

use common::scratch;

fn acrl() -> Command {
    Command::new(env!("CARGO_BIN_EXE_acrl"))
}

/// The verdicts of docs/study.md's study (three blocks, p < 0.01 in each) that a fourth block,
/// seeds 3001 to 3030, must give again. `human-feedback-helps` held in none of the three
/// blocks and is not asserted either way.
const SHOWN: [(&str, Verdict); 9] = [
    ("relative-beats-fixed", Verdict::Holds),
    ("human-alone-poorest-vs-fixed", Verdict::Holds),
    ("human-alone-poorest-vs-relative", Verdict::Holds),
    ("human-alone-poorest-vs-fixed+human", Verdict::Holds),
    ("near-optimal-by-15k", Verdict::Contradicted),
    ("fixed-learns", Verdict::Holds),
    ("relative-learns", Verdict::Holds),
    ("human-learns", Verdict::Contradicted),
    ("fixed+human-learns", Verdict::Holds),
];

#[test]
fn a_fourth_seed_block_gives_the_verdicts_the_first_three_showed() {
    let cfg = Config::paper();
    let plan = StudyPlan {
        design: Design::Paper,
        conditions: Design::Paper.conditions(),
        trials: 30,
        blocks: 1,
        steps: cfg.run.steps,
        seed: 3001,
        jobs: 2,
        progress: false,
    };
    let configured = points(&[], Layout::Grid).unwrap().remove(0);
    let trials = study::run(&[(configured, cfg)], &plan).unwrap();
    let report = StudyReport::new(&plan, &trials);
    assert_eq!(report.blocks, [[3001, 3030]]);
    let point = &report.points[0];
    let tables = acrl::study::output::markdown(&report);
    for (id, verdict) in SHOWN {
        let claim = point.claim(id).unwrap_or_else(|| panic!("no claim {id}"));
        assert_eq!(claim.verdict, verdict, "{id}\n{tables}");
    }
    let floors = (point.condition("still-arm").unwrap(), point.condition("oracle").unwrap());
    assert!(floors.1.mae_last5k.mean < floors.0.mae_last5k.mean, "{tables}");
    let names: Vec<&str> = point.conditions.iter().map(|c| c.condition.as_str()).collect();
    assert_eq!(
        names,
        [
            "fixed",
            "relative",
            "human",
            "fixed+human",
            "fixed@fixed+human",
            "still-arm",
            "unlearned",
            "oracle"
        ]
    );
    for c in &point.conditions {
        assert_eq!(c.mae_last5k.n, 30, "{}", c.condition);
        // Presses are reported for every learner: what it received.
        let pressed = c.presses.map(|p| p.mean > 0.0);
        let human = ["human", "fixed+human"].contains(&c.condition.as_str());
        assert_eq!(pressed, (!c.floor).then_some(human), "{}", c.condition);
        assert_eq!(c.reward_size.is_some(), !c.floor, "{}", c.condition);
    }
    // The matched control's scale is the ratio of the calibration block's mean reward sizes.
    let m = &point.matched_scales[0];
    assert_eq!((m.control.as_str(), m.of.as_str()), ("fixed@fixed+human", "fixed+human"));
    assert_eq!(m.fixed_scale, m.reward_size / m.fixed_reward_size);
    assert_eq!(report.calibration_block, [12001, 12030], "block 9 of seeds from 3001");
}

#[test]
fn the_feedback_design_tests_every_registered_hypothesis_in_every_block() {
    // The mechanics, on short trials (2,000 steps say nothing of the hypotheses).
    let out = scratch("feedback");
    let o = acrl()
        .args(["study", "--quiet", "--design", "feedback", "--trials", "3", "--steps", "2000", "--seed", "5"])
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("study.json")).unwrap()).unwrap();
    assert_eq!(json["design"], "feedback");
    let point = &json["points"][0];
    let claims = point["claims"].as_array().unwrap();
    assert_eq!(claims.len(), 59, "every hypothesis of docs/study.md");
    for c in claims {
        assert_eq!(c["blocks"].as_array().unwrap().len(), 3, "{}", c["id"]);
        assert!(["holds", "not-shown", "contradicted"].contains(&c["verdict"].as_str().unwrap()), "{c}");
    }
    let ids: Vec<&str> = claims.iter().map(|c| c["id"].as_str().unwrap()).collect();
    for id in ["fh-direction-vs-matched", "fh-direction-model-bias-vs-fh-direction", "ask-fewer-presses"] {
        assert!(ids.contains(&id), "{id}");
    }
    let scales: Vec<&str> =
        point["matched_scales"].as_array().unwrap().iter().map(|m| m["of"].as_str().unwrap()).collect();
    assert_eq!(scales, ["fh-direction", "fh-events", "fh-policy", "fh-progress"]);
    // 19 learner conditions, 4 matched controls, 3 floors; presses for every learner.
    let conditions = point["conditions"].as_array().unwrap();
    assert_eq!(conditions.len(), 26);
    for c in conditions {
        assert_eq!(c["presses"].is_null(), c["floor"].as_bool().unwrap(), "{}", c["condition"]);
    }
    let table = std::fs::read_to_string(out.join("study.md")).unwrap();
    assert!(
        table.contains("| fh-direction-model-bias-ask | 9 |") && table.contains("fixed@fh-policy x "),
        "{table}"
    );
}

fn study(out: &PathBuf, extra: &[&str]) -> std::process::Output {
    let args = ["study", "--quiet", "--trials", "3", "--blocks", "2", "--steps", "3000", "--seed", "7"];
    acrl().args(args).args(extra).arg("--out").arg(out).output().unwrap()
}

#[test]
fn a_sweep_writes_tidy_tables_and_figures_reproducible_to_the_bit() {
    let sweep = ["--conditions", "fixed,fixed+human", "--sweep", "reward.human_decay=0.01,0.5"];
    let (a, b, c) = (scratch("sweep-a"), scratch("sweep-b"), scratch("sweep-c"));
    for (dir, jobs) in [(&a, "1"), (&b, "2")] {
        let out = study(dir, &[&sweep[..], &["--jobs", jobs]].concat());
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let printed = String::from_utf8_lossy(&out.stdout);
        assert!(printed.contains("| reward.human_decay=0.5 |"), "the sweep table: {printed}");
    }
    let file = |d: &PathBuf, f: &str| std::fs::read(d.join(f)).unwrap();
    for f in ["study.json", "trials.csv", "curves.csv", "study.md"] {
        assert_eq!(file(&a, f), file(&b, f), "{f}: one worker or two, the same bytes");
    }
    assert!(study(&c, &sweep).status.success());
    assert_eq!(file(&a, "study.json"), file(&c, "study.json"), "the same seed, the same study");

    let trials_csv = file(&a, "trials.csv");
    let mut csv = csv::Reader::from_reader(&trials_csv[..]);
    let header: Vec<String> = csv.headers().unwrap().iter().map(String::from).collect();
    assert_eq!(header[..4], ["point", "reward.human_decay", "condition", "block"]);
    let rows: Vec<csv::StringRecord> = csv.records().map(Result::unwrap).collect();
    // 2 points x (2 conditions + the matched control + 3 floors) x 2 blocks x 3 trials.
    assert_eq!(rows.len(), 72);
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let seeds: Vec<&str> = rows.iter().take(6).map(|r| &r[col("seed")]).collect();
    assert_eq!(seeds, ["7", "8", "9", "1007", "1008", "1009"], "block b, trial i: seed S + 1000 b + i");
    for r in &rows {
        let mae: f64 = r[col("mae_last5k")].parse().unwrap();
        assert!(mae > 0.0 && mae < 1.6, "{r:?}");
        let floor = ["still-arm", "unlearned", "oracle"].contains(&&r[col("condition")]);
        let human = &r[col("condition")] == "fixed+human";
        let presses: Option<u64> = r[col("presses_positive")].parse().ok();
        assert_eq!(presses.is_some(), !floor, "presses of every learner: {r:?}");
        assert_eq!(presses.is_some_and(|n| n > 0), human, "presses where they are used: {r:?}");
        assert_eq!(r[col("reward_size")].is_empty(), floor, "{r:?}");
        assert_eq!(r[col("learner_digest")].len(), if floor { 0 } else { 64 });
    }
    let curves = csv::Reader::from_reader(&file(&a, "curves.csv")[..]).records().count();
    assert_eq!(curves, 72 * 3, "three windows of 1,000 steps per trial");

    let json: serde_json::Value = serde_json::from_slice(&file(&a, "study.json")).unwrap();
    assert_eq!(json["sweep_keys"], serde_json::json!(["reward.human_decay"]));
    assert_eq!(json["points"].as_array().unwrap().len(), 2);
    let claim = &json["points"][1]["claims"][0];
    assert_eq!(claim["id"], "human-feedback-helps");
    assert_eq!(claim["blocks"].as_array().unwrap().len(), 2);
    for key in ["diff", "p", "d", "t", "df"] {
        assert!(claim["pooled"][key].is_number(), "{key}: {claim}");
    }
    for png in ["figure3.png", "learning_curves.png", "sweep.png"] {
        assert_eq!(&file(&a, png)[..8], b"\x89PNG\r\n\x1a\n", "{png} is a PNG");
    }
}

#[test]
fn bad_sweeps_and_plans_are_refused_before_anything_runs() {
    let out_dir = scratch("bad");
    let cases: [(&[&str], &str); 4] = [
        (&["--sweep", "reward.nope=1,2"], "nope"),
        (&["--sweep", "reward.human_decay=0.5,1.5"], "human_decay"),
        (&["--sweep", "rate"], "KEY=V1,V2"),
        (&["--sweep", "reward.threshold=0.1", "--sweep", "reward.threshold=0.2"], "twice"),
    ];
    for (args, expected) in cases {
        let out = study(&out_dir, args);
        assert!(!out.status.success(), "{args:?} was accepted");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(expected), "{args:?}: {err}");
        assert!(!out_dir.exists(), "nothing written for {args:?}");
    }
    let err = String::from_utf8_lossy(&study(&out_dir, &["--sweep", "reward.human_decay=0.5,1.5"]).stderr)
        .to_string();
    assert!(err.contains("sweep point reward.human_decay=1.5"), "names the point: {err}");
    for (args, expected) in [
        (["--trials", "1001"], "share seeds"),
        (["--blocks", "0"], "at least 1"),
        (["--blocks", "10"], "calibrates the matched controls"),
        (["--conditions", "fixed,fh-sideways"], "unknown condition 'fh-sideways'"),
    ] {
        let out = acrl().args(["study", "--quiet"]).args(args).arg("--out").arg(&out_dir).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && err.contains(expected) && !out_dir.exists(), "{args:?}: {err}");
    }
}

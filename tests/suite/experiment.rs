//! The paper's experiment reproduced in one process (`acrl experiment`): its output is
//! reproducible to the bit and bad configuration is refused before anything runs. What its
//! outcome shows is tested with statistics in tests/study.rs.

use std::path::PathBuf;
use std::process::Command;

use crate::common;

use common::scratch;

fn acrl() -> Command {
    Command::new(env!("CARGO_BIN_EXE_acrl"))
}

#[test]
fn the_same_seed_gives_the_same_results_json_to_the_bit() {
    let run = |name: &str, seed: &str| {
        let out = scratch(name);
        let status = acrl()
            .args(["experiment", "--quiet", "--trials", "2", "--steps", "4000", "--seed", seed])
            .arg("--out")
            .arg(&out)
            .status()
            .unwrap();
        assert!(status.success());
        out
    };
    let (a, b, c) = (run("same-a", "5"), run("same-b", "5"), run("same-c", "6"));
    let json = |d: &PathBuf| std::fs::read(d.join("results.json")).unwrap();
    assert_eq!(json(&a), json(&b));
    assert_ne!(json(&a), json(&c));
    let v: serde_json::Value = serde_json::from_slice(&json(&a)).unwrap();
    assert_eq!(v["steps"], 4000);
    let names: Vec<&String> = v["conditions"].as_object().unwrap().keys().collect();
    assert_eq!(names, ["fixed", "relative", "human", "fixed+human"]);
    let trial = &v["conditions"]["relative"]["trials"][1];
    assert_eq!(trial["seed"], 6);
    assert_eq!(trial["learner_digest"].as_str().unwrap().len(), 64);
    for key in ["mae_all", "mae_last10k", "mae_last5k"] {
        assert!(trial[key].as_f64().unwrap() > 0.0);
        assert!(v["conditions"]["human"]["sd"][key].is_number());
    }
    for png in ["figure2.png", "figure3.png"] {
        let bytes = std::fs::read(a.join(png)).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{png} is a PNG");
    }
}

#[test]
fn bad_configuration_is_refused_naming_file_key_and_value() {
    let dir = scratch("bad-config");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("bad.toml");
    let cases = [
        ("[learner]\nalpha_mu = 0.0\n", "learner.alpha_mu", "0"),
        ("[learner]\nalpah_mu = 0.1\n", "alpah_mu", "alpah_mu"),
        ("[tiles]\nresolutions = [3, 0, 8]\n", "tiles.resolutions", "0"),
        ("[arm]\ntheta_min = 1.6\n", "arm.theta", "1.6"),
        ("[run]\nsteps = \"lots\"\n", "run.steps", "lots"),
    ];
    for (text, key, value) in cases {
        std::fs::write(&file, text).unwrap();
        let out = acrl()
            .args(["experiment", "--quiet", "--trials", "1"])
            .arg("--config")
            .arg(&file)
            .arg("--out")
            .arg(dir.join("out"))
            .output()
            .unwrap();
        assert!(!out.status.success(), "{text} was accepted");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(&file.display().to_string()), "names the file: {err}");
        assert!(err.contains(key), "names the key {key}: {err}");
        assert!(err.contains(value), "names the value {value}: {err}");
        assert!(!dir.join("out").exists(), "nothing ran on a bad config");
    }
}

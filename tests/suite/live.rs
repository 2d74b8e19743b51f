//! The live view and the recording's conventions: a run served with `--live` is decoded by a
//! client of the Foxglove WebSocket protocol while it goes on, and its recording, profile
//! `ros2`, is read by ROS 2's own decoder (mcap-ros2-support), standard topics (the joint, the
//! roles' health and their log lines) included, and by a ROS 2 type system given the shipped
//! `ros2/acrl_msgs` package; a
//! zstd recording holds the same messages in less space; a port that is taken is refused
//! before the run starts.

use crate::common;

use common::{acrl, isolated, leftovers, python, repo, scratch, succeeded, summary, wait_for};
use serde_json::Value;
use std::path::Path;
use std::process::Stdio;
use std::time::Duration;

fn json(text: &str) -> Value {
    serde_json::from_str(text).unwrap_or_else(|e| panic!("not JSON ({e}): {text}"))
}

/// The recording as ROS 2 tools read it (tests/python/read_recording.py).
fn read_as_ros2(recording: &Path) -> Value {
    let script = repo().join("tests").join("python").join("read_recording.py");
    let o = std::process::Command::new(python()).arg(script).arg(recording).output().unwrap();
    json(&succeeded(&o, "read_recording.py"))
}

const ROLES: [&str; 7] = ["arm", "emg", "features", "reward", "learner", "feedback", "record"];

#[test]
fn a_live_run_is_decoded_by_a_protocol_client_and_its_recording_by_ros2_tools() {
    let python = python();
    let _g = isolated();
    let name = "live-realtime";
    let dir = scratch(name);
    let steps = 300u64;
    let run = acrl(&[
        "run",
        "--quiet",
        "--mode",
        "realtime",
        "--steps",
        &steps.to_string(),
        "--live",
        "127.0.0.1:0",
        "--name",
        name,
        "--out",
        dir.to_str().unwrap(),
    ])
    .stdout(Stdio::piped())
    .stderr(Stdio::piped())
    .spawn()
    .unwrap();
    let url_file = dir.join("live.url");
    assert!(wait_for(Duration::from_secs(30), || url_file.exists()), "no {}", url_file.display());
    let url = std::fs::read_to_string(&url_file).unwrap().trim().to_string();
    assert!(url.starts_with("ws://127.0.0.1:"), "{url}");

    // A viewer connects while the run goes on and decodes what it subscribed to.
    let client = repo().join("tests").join("python").join("foxglove_client.py");
    let topics = ["/joint_state", "/action", "/joint_states"];
    let mut args = vec![client.display().to_string(), "--url".into(), url.clone()];
    for t in topics {
        args.extend(["--topic".into(), t.to_string()]);
    }
    args.extend(["--count".into(), "30".into(), "--timeout".into(), "60".into()]);
    let o = std::process::Command::new(python).args(&args).output().unwrap();
    let live = json(&succeeded(&o, "foxglove_client.py"));
    let out = run.wait_with_output().unwrap();
    succeeded(&out, "acrl run --live");

    assert_eq!(live["subprotocol"], "foxglove.sdk.v1", "{live}");
    assert_eq!(live["server"], format!("acrl {name}"));
    let advertised = live["channels"].as_object().unwrap();
    assert_eq!(advertised["/joint_state"], "acrl_msgs/msg/JointState");
    assert_eq!(advertised["/joint_states"], "sensor_msgs/msg/JointState");
    assert_eq!(advertised["/diagnostics"], "diagnostic_msgs/msg/DiagnosticArray");
    for t in topics {
        assert!(live["received"][t].as_u64().unwrap() >= 30, "{t}: {live}");
    }
    // Consecutive ticks, as the arm publishes them, and a policy that can be read.
    let seqs = |t: &str| -> Vec<u64> {
        live["samples"][t].as_array().unwrap().iter().map(|s| s["seq"].as_u64().unwrap()).collect()
    };
    for t in ["/joint_state", "/action"] {
        let s = seqs(t);
        assert!(s.len() >= 3 && s.windows(2).all(|w| w[1] == w[0] + 1), "{t}: {s:?}");
    }
    for js in live["samples"]["/joint_state"].as_array().unwrap() {
        let theta = js["theta"][0].as_f64().unwrap();
        assert!((0.0..=std::f64::consts::PI).contains(&theta), "{js}");
    }
    for a in live["samples"]["/action"].as_array().unwrap() {
        assert!(a["sigma"][0].as_f64().unwrap() > 0.0 && a["mu"][0].as_f64().unwrap().is_finite(), "{a}");
    }
    let standard = &live["samples"]["/joint_states"][0];
    assert_eq!(standard["name"], serde_json::json!(["elbow"]), "{standard}");

    // The recording, as ROS 2's decoder reads it: every message of every topic decodes.
    let s = summary(&dir);
    let rec = read_as_ros2(&dir.join("recording.mcap"));
    assert_eq!(rec["profile"], "ros2");
    let counted = s["recording"]["messages"].as_object().unwrap();
    let decoded = rec["topics"].as_object().unwrap();
    for (topic, n) in counted {
        if n.as_u64() > Some(0) {
            assert_eq!(decoded[&format!("/{topic}")]["messages"], *n, "/{topic}: {rec}");
        }
    }
    for topic in decoded.keys() {
        assert!(advertised.contains_key(topic), "{topic} is recorded but was not offered live");
    }
    // The standard joint is the project's joint, sample for sample.
    let theta = acrl::record::read_topic(&dir.join("recording.mcap"), "joint_state")
        .unwrap()
        .column("theta[0]")
        .unwrap();
    let positions: Vec<f64> =
        rec["joint_states"].as_array().unwrap().iter().map(|j| j[1][0].as_f64().unwrap()).collect();
    assert_eq!(positions, theta);
    assert_eq!(theta.len() as u64, steps + 1, "every tick and the final angle");
    // A ROS 2 type system given the shipped ros2/acrl_msgs package (and ROS 2's own standard
    // types) decodes every message of every topic, to the same values.
    let script = repo().join("tests").join("python").join("decode_with_acrl_msgs.py");
    let package = repo().join("ros2").join("acrl_msgs");
    let o =
        std::process::Command::new(python).arg(script).arg(package).arg(dir.join("recording.mcap")).output();
    let by_msgs = json(&succeeded(&o.unwrap(), "decode_with_acrl_msgs.py"));
    let per_schema = |topics: &Value| {
        let mut n = std::collections::BTreeMap::<String, u64>::new();
        for t in topics.as_object().unwrap().values() {
            *n.entry(t["schema"].as_str().unwrap().into()).or_default() += t["messages"].as_u64().unwrap();
        }
        n
    };
    let rosbags: std::collections::BTreeMap<String, u64> =
        serde_json::from_value(by_msgs["decoded"].clone()).unwrap();
    assert_eq!(rosbags, per_schema(&rec["topics"]));
    let by_msgs_theta: Vec<f64> = serde_json::from_value(by_msgs["theta"].clone()).unwrap();
    assert_eq!(by_msgs_theta, theta);
    // Every role's health, each OK while it ran.
    let diagnostics = rec["diagnostics"].as_array().unwrap();
    for role in ROLES {
        let ok_running = serde_json::json!([format!("acrl: {role}"), 0, "running"]);
        assert!(diagnostics.contains(&ok_running), "{role}: {diagnostics:?}");
    }
    // Every role's log lines, as Foxglove's log panel reads them: the start of each at INFO.
    let rosout = rec["rosout"].as_array().unwrap();
    for role in ROLES {
        let started = rosout.iter().any(|l| {
            l["name"] == role && l["level"] == 20 && l["msg"].as_str().unwrap().starts_with("started: pid ")
        });
        assert!(started, "{role}: {rosout:?}");
    }
    assert_eq!(advertised["/rosout"], "rcl_interfaces/msg/Log");
    assert!(leftovers().is_empty(), "{:?}", leftovers());
}

#[test]
fn a_zstd_recording_holds_the_same_messages_in_less_space() {
    let _python = python();
    let _g = isolated();
    let run = |label: &str, extra: &[&str]| {
        let dir = scratch(label);
        let mut args = vec!["run", "--quiet", "--mode", "lockstep", "--steps", "3000", "--name", label];
        let out = dir.display().to_string();
        args.extend(["--out", &out]);
        args.extend(extra);
        succeeded(&acrl(&args).output().unwrap(), label);
        dir
    };
    let plain = run("live-plain", &[]);
    let zstd = run("live-zstd", &["--set", "record.compression=\"zstd\""]);
    let (a, b) = (summary(&plain), summary(&zstd));
    assert_eq!(a["learner_digest"], b["learner_digest"], "the same run");
    let (ra, rb) = (read_as_ros2(&plain.join("recording.mcap")), read_as_ros2(&zstd.join("recording.mcap")));
    assert_eq!(ra["compression"], serde_json::json!([""]));
    assert_eq!(rb["compression"], serde_json::json!(["zstd"]));
    // The data topics hold the same messages; how often roles announce themselves is a matter
    // of the clock, not of the run.
    for (topic, t) in ra["topics"].as_object().unwrap() {
        if !["/status", "/diagnostics"].contains(&topic.as_str()) {
            assert_eq!(*t, rb["topics"][topic], "{topic}");
        }
    }
    assert_eq!(ra["joint_states"], rb["joint_states"]);
    // acrl's own reader (acrl report, replay) reads it too.
    let actions = |dir: &Path| acrl::record::read_topic(&dir.join("recording.mcap"), "action").unwrap();
    let (pa, za) = (actions(&plain), actions(&zstd));
    assert_eq!(pa.column("a[0]"), za.column("a[0]"));
    assert_eq!(pa.messages.len(), 3000);
    let size = |dir: &Path| std::fs::metadata(dir.join("recording.mcap")).unwrap().len() as f64;
    let ratio = size(&zstd) / size(&plain);
    assert!(ratio < 0.6, "zstd / none = {ratio:.3}");
    assert!(leftovers().is_empty(), "{:?}", leftovers());
}

#[test]
fn a_taken_port_is_refused_before_the_run_starts() {
    let _g = isolated();
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = taken.local_addr().unwrap().to_string();
    let dir = scratch("taken");
    let o = acrl(&["run", "--quiet", "--steps", "100", "--live", &addr, "--out", dir.to_str().unwrap()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{err}");
    assert!(err.contains(&format!("record.live: cannot listen on {addr}")), "{err}");
    assert!(!dir.exists(), "nothing is written for a run that cannot start");
    let o = acrl(&["run", "--live", "--no-record", "--steps", "100"]).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("--no-record"), "{err}");
    assert!(leftovers().is_empty(), "{:?}", leftovers());
}

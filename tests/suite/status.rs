//! `acrl status`, `acrl list`, `acrl logs` and `acrl stop` of a running pipeline, from another
//! terminal: as tables, and as JSON for scripts.

use crate::common;

use acrl::logging::{Level, parse_line};
use common::{acrl, isolated, leftovers, role_processes, signal, stderr, wait_for};
use serde_json::Value;
use std::collections::BTreeMap;
use std::process::Stdio;
use std::time::Duration;

/// `acrl status --json` of run `name`, parsed, if it answers.
fn status_json(name: &str) -> Option<Value> {
    let o = acrl(&["status", "--run", name, "--json"]).output().ok()?;
    if !o.status.success() {
        return None;
    }
    Some(serde_json::from_slice(&o.stdout).expect("acrl status --json prints JSON"))
}

const ROLES: [&str; 7] = ["arm", "emg", "features", "reward", "learner", "feedback", "record"];

#[test]
fn status_json_names_every_role_and_its_pid_and_refuses_a_stopped_run() {
    let _g = isolated();
    let name = "status-json";
    let dir = common::scratch(name);
    // Realtime at 33 Hz: long enough to look at, light on the machine.
    let run = acrl(&[
        "run",
        "--quiet",
        "--mode",
        "realtime",
        "--steps",
        "100000",
        "--name",
        name,
        "--out",
        dir.to_str().unwrap(),
    ])
    .stdout(Stdio::null())
    .stderr(Stdio::piped())
    .spawn()
    .unwrap();

    // Once every role runs and has ticked, the JSON names each with its process.
    let mut last = None;
    let running = wait_for(Duration::from_secs(30), || {
        last = status_json(name);
        last.as_ref().is_some_and(|s| {
            let p = s["processes"].as_array().unwrap();
            p.len() == ROLES.len()
                && p.iter().all(|p| p["state"] == "running")
                && s["tick"].as_u64() > Some(0)
        })
    });
    let s = last.expect("acrl status --json answered");
    assert!(running, "every role running: {s:#}");
    assert_eq!(s["schema_version"], 1, "{s:#}");
    assert_eq!(s["run"], name);
    assert_eq!(s["mode"], "realtime");
    assert_eq!(s["steps"], 100_000);
    assert_eq!((s["reward"].as_str(), s["human_feedback"].as_str()), (Some("fixed+human"), Some("teacher")));
    let pids: BTreeMap<String, u64> = s["processes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            assert_eq!((p["generation"].as_u64(), p["restarts"].as_u64()), (Some(0), Some(0)), "{p}");
            (p["role"].as_str().unwrap().to_string(), p["pid"].as_u64().expect("a pid"))
        })
        .collect();
    let mut roles: Vec<&str> = pids.keys().map(String::as_str).collect();
    roles.sort();
    let mut want = ROLES.to_vec();
    want.sort();
    assert_eq!(roles, want);
    // The pids are those of the supervisor's children, role by role.
    let children: BTreeMap<String, u64> =
        role_processes(run.id()).into_iter().map(|(role, pid)| (role, u64::from(pid))).collect();
    assert_eq!(pids, children);

    // The table gives the same processes.
    let table = acrl(&["status", "--run", name]).output().unwrap();
    assert!(table.status.success(), "{}", stderr(&table));
    let table = String::from_utf8_lossy(&table.stdout).to_string();
    for (role, pid) in &pids {
        let row = table.lines().find(|l| l.split_whitespace().next() == Some(role)).expect(role);
        assert_eq!(row.split_whitespace().nth(1), Some(pid.to_string().as_str()), "{table}");
    }

    // Stopped as `kill` stops it.
    signal(run.id(), rustix::process::Signal::TERM);
    let out = run.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(143), "{}", stderr(&out));

    // A run that is not running: the error of the table, and no JSON.
    let o = acrl(&["status", "--run", name, "--json"]).output().unwrap();
    assert!(!o.status.success());
    assert!(o.stdout.is_empty(), "{}", String::from_utf8_lossy(&o.stdout));
    assert!(stderr(&o).contains(&format!("no run named '{name}' is running")), "{}", stderr(&o));
    assert_eq!(leftovers(), Vec::<String>::new());
}

/// `acrl list --json`, parsed.
fn list_json() -> Value {
    let o = acrl(&["list", "--json"]).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    serde_json::from_slice(&o.stdout).expect("acrl list --json prints JSON")
}

#[test]
fn a_run_is_listed_its_logs_read_and_stopped_from_another_terminal() {
    let _g = isolated();
    let name = "list-stop";
    let dir = common::scratch(name);
    let out = dir.to_str().unwrap();
    let args = ["run", "--quiet", "--mode", "realtime", "--steps", "100000", "--name", name, "--out", out];
    let run = acrl(&args).stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap();

    // Listed under its name with the pid of `acrl run`, once its supervisor answers.
    let mut last = Value::Null;
    let listed = wait_for(Duration::from_secs(30), || {
        last = list_json();
        last["runs"]
            .as_array()
            .unwrap()
            .iter()
            .any(|r| r["run"] == name && r["status"]["tick"].as_u64() > Some(0))
    });
    assert!(listed, "{last:#}");
    assert_eq!(last["schema_version"], 1);
    let entry = last["runs"].as_array().unwrap().iter().find(|r| r["run"] == name).unwrap();
    assert_eq!(entry["pid"].as_u64(), Some(u64::from(run.id())), "{entry:#}");
    assert_eq!(entry["status"]["processes"].as_array().unwrap().len(), ROLES.len());
    let table = acrl(&["list"]).output().unwrap();
    let table = String::from_utf8_lossy(&table.stdout).to_string();
    let row = table.lines().find(|l| l.starts_with(name)).unwrap_or_else(|| panic!("{table}"));
    assert!(row.contains(&run.id().to_string()) && row.contains("7 of 7 running"), "{table}");

    // `acrl logs` prints what the roles write to their logs (here appended as a role appends),
    // one role's alone, or every role's after its name and, with --follow, until the run ends.
    // A role's own lines (`tracing`'s, which name it) come as they are.
    let append = |role: &str, line: &str| {
        use std::io::Write;
        let path = dir.join("logs").join(format!("{role}.log"));
        let mut f = std::fs::OpenOptions::new().append(true).open(&path).unwrap();
        writeln!(f, "{line}").unwrap();
    };
    append("learner", "a learner line");
    let one = acrl(&["logs", "--run", name, "learner"]).output().unwrap();
    assert!(one.status.success(), "{}", stderr(&one));
    let learner = String::from_utf8_lossy(&one.stdout).to_string();
    let (appended, own) =
        learner.lines().collect::<Vec<_>>().split_last().map(|(a, o)| (*a, o.to_vec())).unwrap();
    assert_eq!(appended, "a learner line", "{learner}");
    let own: Vec<_> = own.into_iter().map(parse_line).collect();
    assert!(own.iter().all(|l| l.as_ref().is_some_and(|l| l.name == "learner")), "{learner}");
    assert!(
        own.iter().flatten().any(|l| l.level == Level::Info && l.message.starts_with("started: pid ")),
        "the learner says it started: {learner}"
    );
    let mut follow = acrl(&["logs", "--run", name, "--follow"]).stdout(Stdio::piped()).spawn().unwrap();
    // Its lines as they come, read on a thread: the run is stopped only once it follows.
    let (lines_in, lines) = std::sync::mpsc::channel::<String>();
    let reader = std::io::BufReader::new(follow.stdout.take().unwrap());
    let reading = std::thread::spawn(move || {
        for line in std::io::BufRead::lines(reader).map_while(Result::ok) {
            let _ = lines_in.send(line);
        }
    });
    let mut followed = String::new();
    while !followed.contains("learner: a learner line\n") {
        let line = lines.recv_timeout(Duration::from_secs(30)).expect("acrl logs --follow printing the logs");
        followed += &(line + "\n");
    }
    append("arm", "an arm line");
    let bad = acrl(&["logs", "--run", name, "nope"]).output().unwrap();
    assert!(!bad.status.success() && stderr(&bad).contains("no role 'nope'"), "{}", stderr(&bad));

    // `acrl stop` returns once the run has ended, as Ctrl-C ends it.
    let stop = acrl(&["stop", "--run", name]).output().unwrap();
    assert!(stop.status.success(), "{}", stderr(&stop));
    let out = run.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(130), "{}", stderr(&out));
    let summary: Value = serde_json::from_slice(&std::fs::read(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["interrupted"], true, "{summary:#}");
    let steps = summary["steps"].as_u64().unwrap();
    assert!(steps > 0 && steps < 100_000, "{steps}");
    assert!(dir.join("recording.mcap").exists() && dir.join("latency/sense_to_act.hgrm").exists());
    // The follower has ended with the run, every line printed.
    let ended = wait_for(Duration::from_secs(10), || follow.try_wait().unwrap().is_some());
    if !ended {
        let _ = follow.kill();
    }
    let status = follow.wait().unwrap();
    reading.join().unwrap();
    followed.extend(lines.try_iter().map(|l| l + "\n"));
    assert!(ended && status.success(), "acrl logs --follow ended with the run ({status}): {followed}");
    assert!(
        followed.contains("learner: a learner line\n") && followed.contains("arm: an arm line\n"),
        "{followed}"
    );
    // Its own lines name each role once: no role's name before them.
    let own: Vec<_> = followed.lines().filter_map(parse_line).collect();
    assert!(
        ROLES.iter().all(|r| own.iter().any(|l| l.name == *r && l.message.starts_with("started: "))),
        "{followed}"
    );

    // Gone from the list; stopping it again names it.
    assert!(list_json()["runs"].as_array().unwrap().iter().all(|r| r["run"] != name));
    let again = acrl(&["stop", "--run", name]).output().unwrap();
    assert!(!again.status.success());
    assert!(stderr(&again).contains(&format!("no run named '{name}' is running")), "{}", stderr(&again));
    assert_eq!(leftovers(), Vec::<String>::new());
}

//! `acrl run --zenoh`: the run on Zenoh for ROS 2 and other hosts. A ROS 2 peer on a Zenoh
//! session of its own, in another process (`tests/python/ros2_peer.py`, written apart from the
//! bridge), finds the run's `/joint_states` through the liveliness tokens of the ROS 2 graph
//! and decodes it as `sensor_msgs/msg/JointState`; a ROS 2 teacher
//! (`tests/python/ros2_teacher.py`) finds the bridge's subscription to `/feedback` and presses.

use crate::common::{
    Progress, acrl, fail, isolated, kill9, leftovers, python, repo, role_processes, scratch, start_run,
    status_tick, summary, wait_for, wait_past, wait_status,
};
use acrl::record::read_topics;
use acrl_shared::messages::HumanFeedback;
use serde_json::Value;
use std::path::Path;
use std::process::{Child, Command, Output};
use std::time::Duration;

/// A TCP port free on the loopback interface now.
fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

/// Starts a realtime run `name` whose bridge listens on a free loopback port, and waits until
/// it ticks; the run and the bridge's endpoint.
fn start_bridged_run(name: &str, dir: &Path) -> (Child, String) {
    start_bridged_run_with(name, dir, &["--human", "none"])
}

/// As [`start_bridged_run`], with `args` added to `acrl run`'s.
fn start_bridged_run_with(name: &str, dir: &Path, args: &[&str]) -> (Child, String) {
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let listen = format!("bridge.listen=[\"{endpoint}\"]");
    let mut all = vec!["--mode", "realtime", "--steps", "100000", "--zenoh", "--set", &listen];
    all.extend_from_slice(args);
    let mut run = start_run(name, dir, &all);
    if wait_past(&mut run, name, 10) != Progress::Past {
        fail(run, dir, "the run did not tick");
    }
    (run, endpoint)
}

/// What `tests/python/ros2_peer.py` found on `endpoint` once it had `count` joint states.
fn ros2_peer(endpoint: &str, count: usize) -> (Value, Output) {
    ros2_peer_of(endpoint, "/joint_states", count)
}

/// What `tests/python/ros2_peer.py` found on `endpoint` once it had `count` samples of `topic`.
fn ros2_peer_of(endpoint: &str, topic: &str, count: usize) -> (Value, Output) {
    peer_found(spawn_peer(endpoint, topic, count))
}

/// `tests/python/ros2_peer.py` started on `endpoint`, to read `count` samples of `topic`; its
/// findings are [`peer_found`]. Peers of several topics run side by side.
fn spawn_peer(endpoint: &str, topic: &str, count: usize) -> Child {
    Command::new(python())
        .arg(repo().join("tests").join("python").join("ros2_peer.py"))
        .args(["--connect", endpoint, "--topic", topic, "--count", &count.to_string()])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap()
}

/// What the peer found, once it ended.
fn peer_found(peer: Child) -> (Value, Output) {
    let peer = peer.wait_with_output().unwrap();
    let printed = String::from_utf8_lossy(&peer.stdout).to_string();
    let found = serde_json::from_str(&printed)
        .unwrap_or_else(|e| panic!("{e}: {printed}\n{}", String::from_utf8_lossy(&peer.stderr)));
    (found, peer)
}

/// What a ROS 2 peer on `endpoint` reads on `/rosout` once it is subscribed and `acrl swap`
/// replaces run `name`'s reward process (whose lines the old and the new process log).
fn rosout_after_a_swap(endpoint: &str, name: &str) -> Value {
    use std::io::BufRead;
    let mut peer = Command::new(python())
        .arg(repo().join("tests").join("python").join("ros2_peer.py"))
        .args(["--connect", endpoint, "--topic", "/rosout", "--count", "2"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut said = std::io::BufReader::new(peer.stderr.take().unwrap()).lines();
    let subscribed = said.by_ref().map_while(Result::ok).any(|l| l.starts_with("subscribed "));
    assert!(subscribed, "the peer did not subscribe to /rosout");
    let swapped = acrl(&["swap", "--run", name, "reward", "relative"]).output().unwrap();
    assert!(swapped.status.success(), "{}", String::from_utf8_lossy(&swapped.stderr));
    let out = peer.wait_with_output().unwrap();
    let printed = String::from_utf8_lossy(&out.stdout).to_string();
    serde_json::from_str(&printed).unwrap_or_else(|e| panic!("{e}: {printed}"))
}

/// Stops run `name` (`acrl stop`) and waits for `acrl run` to end as stopped.
fn stop(name: &str, run: Child) {
    let stopped = acrl(&["stop", "--run", name]).output().unwrap();
    assert!(stopped.status.success(), "{}", String::from_utf8_lossy(&stopped.stderr));
    let ended = run.wait_with_output().unwrap();
    assert_eq!(ended.status.code(), Some(130), "stopped: {}", String::from_utf8_lossy(&ended.stderr));
}

/// The bridge's entry in the summary of run folder `dir`.
fn bridge_process(dir: &Path) -> Value {
    let s = summary(dir);
    let found = s["processes"].as_array().unwrap().iter().find(|p| p["role"] == "bridge").cloned();
    found.unwrap_or_else(|| panic!("no bridge in {}", s["processes"]))
}

#[test]
fn a_ros2_peer_finds_the_runs_joint_states_by_its_tokens_and_decodes_them() {
    let _g = isolated();
    let name = "zenoh";
    let dir = scratch(name);
    let (run, endpoint) = start_bridged_run(name, &dir);
    let [states, health, rewards] = [("/joint_states", 20), ("/diagnostics", 2), ("/acrl/reward", 5)]
        .map(|(topic, count)| spawn_peer(&endpoint, topic, count));
    // The health as it is before the swap below, which restarts the reward role.
    let (health, health_peer) = peer_found(health);
    let logs = rosout_after_a_swap(&endpoint, name);
    let [(found, peer), (rewards, rewards_peer)] = [states, rewards].map(peer_found);
    // Another host asks the run's status and lists it through the bridge: the swap shows.
    let mut remote = String::new();
    let swapped = wait_status(Duration::from_secs(10), || {
        let o = acrl(&["status", "--run", name, "--connect", &endpoint]).output().unwrap();
        remote = String::from_utf8_lossy(&o.stdout).to_string();
        o.status.success() && remote.contains("reward relative")
    });
    assert!(swapped, "{remote}");
    assert!(remote.starts_with(&format!("run {name} (via {endpoint}): realtime, tick ")), "{remote}");
    assert!(remote.lines().any(|l| l.starts_with("arm ") && l.contains(" running ")), "{remote}");
    let listed = acrl(&["list", "--connect", &endpoint, "--json"]).output().unwrap();
    let runs: Value = serde_json::from_slice(&listed.stdout).unwrap();
    assert_eq!(runs.as_array().map(|r| r.len()), Some(1), "{runs}");
    assert_eq!((&runs[0]["run"], &runs[0]["mode"]), (&Value::from(name), &Value::from("realtime")));
    let nobody = acrl(&["status", "--run", "elsewhere", "--connect", &endpoint]).output().unwrap();
    assert!(String::from_utf8_lossy(&nobody.stderr).contains("no run elsewhere answered"), "{nobody:?}");
    stop(name, run);
    assert!(peer.status.success(), "{found}\n{}", String::from_utf8_lossy(&peer.stderr));
    assert!(health_peer.status.success(), "{health}\n{}", String::from_utf8_lossy(&health_peer.stderr));

    // Found through the graph: the node and its publisher, rmw_zenoh's key expression.
    let token = found["token"].as_str().unwrap();
    assert!(
        token.starts_with("@ros2_lv/0/") && token.contains("/MP/%/%/acrl_bridge/%joint_states/"),
        "{token}"
    );
    let nodes = found["node_tokens"].as_array().unwrap();
    assert!(nodes.iter().any(|t| t.as_str().unwrap().ends_with("/NN/%/%/acrl_bridge")), "{nodes:?}");
    assert_eq!(
        found["key"],
        "0/joint_states/sensor_msgs::msg::dds_::JointState_/\
         RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e"
    );
    // Decoded: the paper's joint by name, angles within a turn, stamps in wall-clock time.
    let samples = found["samples"].as_array().unwrap();
    assert_eq!(samples.len(), 20);
    let now = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().as_nanos() as f64;
    for s in samples {
        assert_eq!(s["name"], serde_json::json!(["elbow"]), "{s}");
        let theta = s["position"][0].as_f64().unwrap();
        assert!((-std::f64::consts::PI..=std::f64::consts::PI).contains(&theta), "{s}");
        let age_s = (now - s["stamp_ns"].as_f64().unwrap()) / 1e9;
        assert!((0.0..600.0).contains(&age_s), "stamped {age_s} s ago: {s}");
    }
    // Each sample carries rmw_zenoh's attachment, its sequence numbers rising one by one.
    let attachments = found["attachments"].as_array().unwrap();
    let seqs: Vec<i64> = attachments.iter().map(|a| a["seq"].as_i64().unwrap()).collect();
    assert_eq!(seqs.len(), 20);
    assert!(seqs.windows(2).all(|w| w[1] == w[0] + 1), "{seqs:?}");
    assert!(attachments.iter().all(|a| a["gid_len"] == 16), "{attachments:?}");

    // The rewards as acrl_msgs, as the recording has them: the type hash the one ROS 2 computes
    // from the shipped definitions, the ticks in order, one joint's reward each.
    assert!(rewards_peer.status.success(), "{rewards}\n{}", String::from_utf8_lossy(&rewards_peer.stderr));
    assert_eq!(rewards["hash_ok"], true, "{rewards}");
    assert!(rewards["key"].as_str().unwrap().starts_with("0/acrl/reward/acrl_msgs::msg::dds_::Reward_/"));
    let ticks: Vec<u64> =
        rewards["samples"].as_array().unwrap().iter().map(|r| r["seq"].as_u64().unwrap()).collect();
    assert_eq!(ticks.len(), 5, "{rewards}");
    assert!(ticks.windows(2).all(|w| w[0] < w[1]), "{ticks:?}");
    for r in rewards["samples"].as_array().unwrap() {
        assert_eq!((r["joints"].as_u64(), r["total"].as_array().map(Vec::len)), (Some(1), Some(1)), "{r}");
        assert!(r["total"][0].as_f64().is_some_and(f64::is_finite), "{r}");
    }

    // Each role's health on /diagnostics, as ROS 2's DiagnosticArray: the loop's roles all
    // running, none restarted.
    assert_eq!(
        health["key"],
        "0/diagnostics/diagnostic_msgs::msg::dds_::DiagnosticArray_/\
         RIHS01_5a8a36efb05fb25070fa0fb3810290c0e6cd4862b54a8fb975a1ee8dc55a333e"
    );
    let last = &health["samples"][1]["status"];
    for role in ["arm", "emg", "features", "reward", "learner", "record", "bridge"] {
        let status = last.as_array().unwrap().iter().find(|s| s["name"] == format!("acrl: {role}"));
        let status = status.unwrap_or_else(|| panic!("no status of the {role} in {last}"));
        assert_eq!(
            (status["level"].as_u64(), &status["values"]["state"]),
            (Some(0), &Value::from("running")),
            "{status}"
        );
    }
    // The run's log lines on /rosout, as ROS 2's Log: the swapped reward processes' lines,
    // named by their role.
    assert_eq!(
        logs["key"],
        "0/rosout/rcl_interfaces::msg::dds_::Log_/\
         RIHS01_e28ce254ca8abc06abf92773b74602cdbf116ed34fbaf294fb9f81da9f318eac"
    );
    let lines = logs["samples"].as_array().unwrap();
    assert!(
        lines.iter().any(|l| l["name"] == "reward"
            && l["level"] == 20
            && ["started: pid ", "stopped after tick "]
                .iter()
                .any(|m| l["msg"].as_str().unwrap().starts_with(m))),
        "{lines:?}"
    );
    // The bridge ran as a role, and counted what it published: at most every tick sensed.
    assert_eq!(bridge_process(&dir)["restarts"], 0);
    let results: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("results").join("bridge.json")).unwrap())
            .unwrap();
    let published = results["published"].as_u64().unwrap();
    let sensed = summary(&dir)["steps"].as_u64().unwrap() + 1;
    assert!(published >= 20 && published <= sensed, "{results}, {sensed} ticks sensed");
    // Its hop has a histogram like every hop: one value per joint state it published.
    assert_eq!(results["latency_ns"]["joint_state-bridge"]["count"].as_u64(), Some(published), "{results}");
    assert!(dir.join("latency").join("joint_state-bridge.hgrm").is_file());
    assert_eq!(leftovers(), Vec::<String>::new());
}

#[test]
fn a_killed_bridge_is_restarted_and_publishes_again() {
    let _g = isolated();
    let name = "zenoh-kill";
    let dir = scratch(name);
    let (run, endpoint) = start_bridged_run(name, &dir);
    let bridge = || role_processes(run.id()).into_iter().find(|(r, _)| r == "bridge").map(|(_, p)| p);
    let first = bridge().expect("a bridge process");
    kill9(first);
    if !wait_for(Duration::from_secs(10), || bridge().is_some_and(|p| p != first)) {
        fail(run, &dir, "the bridge was not restarted");
    }
    let (found, peer) = ros2_peer(&endpoint, 5);
    stop(name, run);
    assert!(peer.status.success(), "{found}\n{}", String::from_utf8_lossy(&peer.stderr));
    assert_eq!(bridge_process(&dir)["restarts"], 1);
    assert_eq!(leftovers(), Vec::<String>::new());
}

#[test]
fn a_ros2_teachers_presses_reach_the_reward_and_the_rest_is_dropped_and_counted() {
    let _g = isolated();
    let name = "zenoh-teacher";
    let dir = scratch(name);
    let args = ["--rate", "100", "--human", "keyboard", "--reward", "human", "--set", "bridge.feedback=true"];
    let (run, endpoint) = start_bridged_run_with(name, &dir, &args);
    let teacher = Command::new(python())
        .arg(repo().join("tests").join("python").join("ros2_teacher.py"))
        .args(["--connect", &endpoint, "--presses", "4"])
        .output()
        .unwrap();
    let printed = String::from_utf8_lossy(&teacher.stdout).to_string();
    let sent: Value = serde_json::from_str(&printed)
        .unwrap_or_else(|e| panic!("{e}: {printed}\n{}", String::from_utf8_lossy(&teacher.stderr)));
    assert!(teacher.status.success(), "{sent}\n{}", String::from_utf8_lossy(&teacher.stderr));
    // The teacher found the bridge's subscription in the ROS 2 graph, with Float64's type hash.
    assert!(sent["token"].as_str().unwrap().contains("/MS/%/%/acrl_bridge/%feedback/"), "{sent}");
    assert_eq!(
        sent["key"],
        "0/feedback/std_msgs::msg::dds_::Float64_/\
         RIHS01_705ba9c3d1a09df43737eb67095534de36fd426c0587779bda2bc51fe790182a"
    );
    // The bridge logs each press it sends on: the run is stopped once all four are in.
    let log = dir.join("logs").join("bridge.log");
    let pressed = |n: usize| {
        std::fs::read_to_string(&log).is_ok_and(|t| t.matches("from /feedback (press").count() >= n)
    };
    if !wait_for(Duration::from_secs(20), || pressed(4)) {
        fail(run, &dir, "the bridge did not send the four presses on");
    }
    stop(name, run);

    // Every sample counted by what became of it.
    let results: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("results").join("bridge.json")).unwrap())
            .unwrap();
    let f = &results["feedback"];
    let counted = ["taken", "duplicate", "malformed", "old", "refused", "not_taken", "overflow"]
        .map(|k| f[k].as_u64().unwrap_or_else(|| panic!("no {k} in {results}")));
    assert_eq!(
        counted,
        [4, 1, 2, 1, 1, 0, 0],
        "taken, duplicate, malformed, old, refused, not taken, overflow"
    );
    // The presses went into the run as a remote person's, live, with the values sent.
    let rec = read_topics(&dir.join("recording.mcap"), &["feedback", "reward"]).unwrap();
    let source = rec["feedback"].column_u64("source").unwrap();
    assert_eq!(source, vec![u64::from(HumanFeedback::REMOTE); 4]);
    let due = rec["feedback"].column_u64("due_tick").unwrap();
    assert!(due.iter().all(|&d| d == HumanFeedback::NEXT_TICK), "{due:?}");
    let values = rec["feedback"].column("value").unwrap();
    let expected: Vec<f64> = sent["values"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    assert_eq!(values, expected);
    // And the human reward carried each of them.
    let carried: u64 = rec["reward"].column_u64("presses").unwrap().iter().sum();
    assert_eq!(carried, 4);
    assert_eq!(leftovers(), Vec::<String>::new());
}

#[test]
fn a_keyboard_on_another_zenoh_session_rewards_the_arm() {
    use crate::common::tmux::{Pane, tmux_or_skip};
    if !tmux_or_skip("a_keyboard_on_another_zenoh_session_rewards_the_arm") {
        return;
    }
    let _g = isolated();
    let name = "remotekeys";
    let dir = scratch(name);
    let (run, endpoint) =
        start_bridged_run_with(name, &dir, &["--human", "keyboard", "--set", "bridge.feedback=true"]);
    // The person's terminal shares nothing with the run but the bridge's endpoint: no
    // iceoryx2 domain, no run name, as on another host.
    let pane = Pane::start(name);
    let exe = env!("CARGO_BIN_EXE_acrl");
    pane.type_line(&format!("'{exe}' feedback --keyboard --connect {endpoint}; echo acrl-exit-$?"));
    let screen = pane.wait_until("the run found and its joints seen", Duration::from_secs(20), |s| {
        s.contains("a run takes presses") && s.contains("joints: elbow ")
    });
    assert!(screen.contains("+ or Up: good (+1)   - or Down: bad (-0.5)"), "{screen}");
    for key in ["+", "Down", "Up"] {
        pane.key(key);
    }
    pane.wait_until("the presses sent", Duration::from_secs(5), |s| {
        s.contains("presses sent: 2 positive, 1 negative")
    });
    // The run's bridge says each press it takes.
    let log = dir.join("logs").join("bridge.log");
    let taken = wait_for(Duration::from_secs(10), || {
        std::fs::read_to_string(&log).is_ok_and(|l| l.contains("from /feedback (press 3)"))
    });
    assert!(
        taken,
        "the bridge did not take three presses: {}",
        std::fs::read_to_string(&log).unwrap_or_default()
    );
    pane.key("q");
    let screen = pane.wait_until("the farewell", Duration::from_secs(10), |s| {
        s.lines().any(|l| l.trim_end() == "acrl-exit-0")
    });
    assert!(screen.contains("acrl feedback: left after 2 positive and 1 negative presses"), "{screen}");
    pane.assert_terminal_restored();
    // A press reaches a tick's reward once the feedback mark has closed that tick, some ticks
    // after the bridge took it: the run goes on a second (33 ticks) before it is stopped.
    let at = status_tick(name).unwrap_or(0);
    let went_on = wait_status(Duration::from_secs(30), || status_tick(name).is_some_and(|t| t > at + 33));
    assert!(went_on, "the run did not go on after the presses");
    stop(name, run);

    let rec = read_topics(&dir.join("recording.mcap"), &["feedback", "reward"]).unwrap();
    assert_eq!(rec["feedback"].column("value").unwrap(), vec![1.0, -0.5, 1.0]);
    let source = rec["feedback"].column_u64("source").unwrap();
    assert_eq!(source, vec![u64::from(HumanFeedback::REMOTE); 3]);
    let carried: u64 = rec["reward"].column_u64("presses").unwrap().iter().sum();
    assert_eq!(carried, 3, "each press is in a tick's reward");
    assert_eq!(leftovers(), Vec::<String>::new());
}

/// Whether `openssl` can be run here; if not, says that `test` is skipped.
fn openssl_or_skip(test: &str) -> bool {
    let here = Command::new("openssl").arg("version").output().is_ok_and(|o| o.status.success());
    if !here {
        eprintln!("SKIPPED {test}: openssl is not installed");
    }
    here
}

/// A certificate authority (`ca.pem`) and a certificate it signed for `localhost`
/// (`server.pem`, `server.key`) in `dir`, made with `openssl`.
fn make_certificates(dir: &Path) {
    std::fs::create_dir_all(dir).unwrap();
    std::fs::write(dir.join("san.ext"), "subjectAltName=DNS:localhost,IP:127.0.0.1\n").unwrap();
    let steps = [
        "req -x509 -newkey rsa:2048 -nodes -keyout ca.key -out ca.pem -days 1 -subj /CN=acrl-test-ca",
        "req -newkey rsa:2048 -nodes -keyout server.key -out server.csr -subj /CN=localhost",
        "x509 -req -in server.csr -CA ca.pem -CAkey ca.key -CAcreateserial -out server.pem -days 1 -extfile san.ext",
    ];
    for step in steps {
        let o = Command::new("openssl").args(step.split(' ')).current_dir(dir).output().unwrap();
        assert!(o.status.success(), "openssl {step:?}: {}", String::from_utf8_lossy(&o.stderr));
    }
}

/// The Zenoh configuration of docs/zenoh.md's access control: a bridge on `endpoint` that takes
/// no press from the network (`put` on `*/feedback/**` denied on the loopback interface).
fn no_presses_config(endpoint: &str) -> String {
    format!(
        "{{ mode: \"peer\", listen: {{ endpoints: [\"{endpoint}\"] }},\n  \
         scouting: {{ multicast: {{ enabled: false }} }},\n  access_control: {{ enabled: true, \
         default_permission: \"allow\",\n    rules: [{{ id: \"no presses\", permission: \"deny\", \
         flows: [\"ingress\"], messages: [\"put\"], key_exprs: [\"*/feedback/**\"] }}],\n    \
         subjects: [{{ id: \"loopback\", interfaces: [\"lo\"] }}],\n    \
         policies: [{{ rules: [\"no presses\"], subjects: [\"loopback\"] }}] }} }}\n"
    )
}

#[test]
fn access_control_keeps_presses_out_and_only_the_chosen_topics_go_out() {
    let _g = isolated();
    let name = "zenoh-acl";
    let dir = scratch(name);
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let config = dir.with_file_name("zenoh-acl.json5");
    std::fs::write(&config, no_presses_config(&endpoint)).unwrap();
    let args = [
        "--mode",
        "realtime",
        "--steps",
        "100000",
        "--rate",
        "100",
        "--human",
        "keyboard",
        "--reward",
        "human",
        "--zenoh",
        config.to_str().unwrap(),
        "--set",
        "bridge.feedback=true",
        "--set",
        "bridge.topics=[\"joint_states\"]",
    ];
    let mut run = start_run(name, &dir, &args);
    if wait_past(&mut run, name, 10) != Progress::Past {
        fail(run, &dir, "the run did not tick");
    }
    // The teacher of the test above, whose four presses the bridge takes without the rule: it
    // still finds the bridge's subscription, and sends all it sends.
    let teacher = Command::new(python())
        .arg(repo().join("tests").join("python").join("ros2_teacher.py"))
        .args(["--connect", &endpoint, "--presses", "4"])
        .output()
        .unwrap();
    let sent: Value = serde_json::from_slice(&teacher.stdout).unwrap_or_else(|e| panic!("{e}: {teacher:?}"));
    assert_eq!(sent["sent"]["press"], 4, "{sent}");
    // The joint states still go out, after the presses on the same kind of link; the topics
    // not chosen (`bridge.topics`) are not in the graph.
    let (found, peer) = ros2_peer(&endpoint, 3);
    let unchosen = Command::new(python())
        .arg(repo().join("tests").join("python").join("ros2_peer.py"))
        .args(["--connect", &endpoint, "--topic", "/rosout", "--count", "1", "--timeout", "2"])
        .output()
        .unwrap();
    stop(name, run);
    let unchosen: Value = serde_json::from_slice(&unchosen.stdout).unwrap();
    assert_eq!(unchosen["token"], Value::Null, "{unchosen}");
    assert!(peer.status.success(), "{found}");
    let results: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("results").join("bridge.json")).unwrap())
            .unwrap();
    let f = &results["feedback"];
    let counted = ["taken", "duplicate", "malformed", "old", "refused"].map(|k| f[k].as_u64());
    assert_eq!(counted, [Some(0); 5], "no sample on /feedback reached the bridge: {results}");
    let rec = read_topics(&dir.join("recording.mcap"), &["reward"]).unwrap();
    assert_eq!(rec["reward"].column_u64("presses").unwrap().iter().sum::<u64>(), 0);
    assert_eq!(leftovers(), Vec::<String>::new());
}

#[test]
fn a_bridge_on_tls_is_read_with_the_authoritys_certificate_and_not_without_tls() {
    if !openssl_or_skip("a_bridge_on_tls_is_read_with_the_authoritys_certificate_and_not_without_tls") {
        return;
    }
    let _g = isolated();
    let name = "tls";
    let dir = scratch(name);
    let certs = dir.with_file_name("tls-certificates");
    make_certificates(&certs);
    let port = free_port();
    let config = certs.join("zenoh.json5");
    let path = |f: &str| certs.join(f).display().to_string();
    std::fs::write(
        &config,
        format!(
            "{{ mode: \"peer\", listen: {{ endpoints: [\"tls/localhost:{port}\"] }},\n  \
             scouting: {{ multicast: {{ enabled: false }} }},\n  transport: {{ link: {{ tls: {{ \
             listen_private_key: {:?}, listen_certificate: {:?} }} }} }} }}\n",
            path("server.key"),
            path("server.pem")
        ),
    )
    .unwrap();
    let mut run = start_run(
        name,
        &dir,
        &["--mode", "realtime", "--steps", "100000", "--human", "none", "--zenoh", config.to_str().unwrap()],
    );
    if wait_past(&mut run, name, 10) != Progress::Past {
        fail(run, &dir, "the run did not tick");
    }
    let peer = |endpoint: &str, ca: Option<&str>, timeout: &str| {
        let mut c = Command::new(python());
        c.arg(repo().join("tests").join("python").join("ros2_peer.py"));
        c.args(["--connect", endpoint, "--count", "5", "--timeout", timeout]);
        if let Some(ca) = ca {
            c.args(["--root-ca", ca]);
        }
        let o = c.output().unwrap();
        serde_json::from_slice::<Value>(&o.stdout).unwrap_or_else(|e| panic!("{e}: {o:?}"))
    };
    let over_tls = peer(&format!("tls/localhost:{port}"), Some(&path("ca.pem")), "20");
    // Plain TCP to the same port finds nothing: the bridge speaks TLS only.
    let plain = peer(&format!("tcp/localhost:{port}"), None, "3");
    // acrl's own clients of another host take TLS from the Zenoh configuration ZENOH_CONFIG names.
    let client = certs.join("client.json5");
    let ca = path("ca.pem");
    std::fs::write(
        &client,
        format!("{{ transport: {{ link: {{ tls: {{ root_ca_certificate: {ca:?} }} }} }} }}\n"),
    )
    .unwrap();
    let asked = acrl(&["status", "--run", name, "--connect", &format!("tls/localhost:{port}")])
        .env("ZENOH_CONFIG", &client)
        .output()
        .unwrap();
    let status = String::from_utf8_lossy(&asked.stdout).to_string();
    stop(name, run);
    assert!(status.starts_with(&format!("run {name} (via tls/localhost:{port}): realtime")), "{asked:?}");
    assert_eq!(over_tls["received"], 5, "{over_tls}");
    assert_eq!(over_tls["samples"][0]["name"], serde_json::json!(["elbow"]), "{over_tls}");
    assert_eq!((&plain["token"], &plain["received"]), (&Value::Null, &Value::from(0)), "{plain}");
    assert_eq!(leftovers(), Vec::<String>::new());
}

#[test]
fn a_run_on_another_host_is_watched_through_its_bridge() {
    use crate::common::tmux::{Pane, dashboard_step, tmux_or_skip};
    if !tmux_or_skip("a_run_on_another_host_is_watched_through_its_bridge") {
        return;
    }
    let _g = isolated();
    let name = "remotewatch";
    let dir = scratch(name);
    let (run, endpoint) = start_bridged_run(name, &dir);
    // The watcher shares nothing with the run but the bridge's endpoint.
    let pane = Pane::start(name);
    let exe = env!("CARGO_BIN_EXE_acrl");
    pane.type_line(&format!("'{exe}' watch --run {name} --connect {endpoint}; echo acrl-exit-$?"));
    let first = pane.wait_until("the run's dashboard", Duration::from_secs(20), |s| {
        s.contains("acrl watch")
            && s.contains(&format!("run {name} · realtime"))
            && dashboard_step(s).is_some()
    });
    let at = dashboard_step(&first).unwrap();
    // The loop goes on on the screen: the step moves.
    pane.wait_until("the step to move", Duration::from_secs(10), |s| {
        dashboard_step(s).is_some_and(|k| k > at + 10)
    });
    pane.key("q");
    let screen = pane.wait_until("the farewell", Duration::from_secs(10), |s| {
        s.lines().any(|l| l.trim_end() == "acrl-exit-0")
    });
    assert!(screen.contains(&format!("acrl watch: left run {name} on {endpoint} at tick ")), "{screen}");
    pane.assert_terminal_restored();
    stop(name, run);
    assert_eq!(leftovers(), Vec::<String>::new());
}

//! Devices on ROS 2 and Zenoh. `acrl run --arm ros2:CONTROLLER`: the arm of a run is a
//! ros2_control arm; a simulated forward position controller and joint_state_broadcaster in a
//! process of their own (`tests/python/ros2_controller.py`, written apart from acrl) stand for
//! ROS 2 on another host. `--emg zenoh:TOPIC`: the EMG comes from an acquisition process on
//! another host (`tests/python/emg_publisher.py`). Each is reached through a TCP link the test
//! cuts and restores (`tests/python/tcp_link.py`); the arm also across a network namespace,
//! where the machine allows one, whose veth link goes down and up. `--reward ros2`: the reward
//! of every tick comes from a ROS 2 node (`tests/python/ros2_reward.py`).

use crate::common::{
    Progress, acrl, fail, in_process_outcome, isolated, leftovers, live_nodes, python, repo, scratch, signal,
    start_run, summary, wait_every, wait_for, wait_past,
};
use acrl::record::read_topics;
use serde_json::Value;
use std::io::{BufRead, BufReader, Write};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{Receiver, channel};
use std::time::{Duration, Instant};

/// How long any one step of the test may take.
const LIMIT: Duration = Duration::from_secs(30);

/// A TCP port free on the loopback interface now.
fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

/// A helper script of `tests/python` at work: its stdin, and its stdout's lines as they come.
struct Script {
    child: Child,
    stdin: Option<ChildStdin>,
    lines: Receiver<String>,
}

impl Script {
    fn start(script: &str, args: &[&str]) -> Self {
        Self::from(Command::new(python()).arg(repo().join("tests").join("python").join(script)).args(args))
    }

    /// `command` started with its stdin and stdout piped.
    fn from(command: &mut Command) -> Self {
        let mut child = command.stdin(Stdio::piped()).stdout(Stdio::piped()).spawn().unwrap();
        let (tx, lines) = channel();
        let out = BufReader::new(child.stdout.take().unwrap());
        std::thread::spawn(move || {
            for line in out.lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        Self { stdin: child.stdin.take(), child, lines }
    }

    /// The first line for which `take` gives something, within [`LIMIT`].
    fn until<T>(&self, what: &str, mut take: impl FnMut(&str) -> Option<T>) -> T {
        let until = Instant::now() + LIMIT;
        while let Ok(line) = self.lines.recv_timeout(until.saturating_duration_since(Instant::now())) {
            if let Some(found) = take(&line) {
                return found;
            }
        }
        panic!("{what}: not within {LIMIT:?}");
    }

    fn say(&mut self, command: &str) {
        writeln!(self.stdin.as_mut().unwrap(), "{command}").unwrap();
    }

    /// Ends the script (its stdin closed) and returns its last line.
    fn end(mut self) -> String {
        drop(self.stdin.take());
        let last = self.lines.iter().last().unwrap_or_default();
        let _ = self.child.wait();
        last
    }
}

/// The commands the controller had taken, by one of its report lines.
fn commands(line: &str) -> Option<u64> {
    serde_json::from_str::<Value>(line).ok()?["commands"].as_u64()
}

#[test]
fn a_ros2_arm_moves_the_controller_holds_through_a_cut_link_and_goes_on() {
    let _g = isolated();
    let controller_port = free_port();
    let controller = Script::start(
        "ros2_controller.py",
        &[
            "--listen",
            &format!("tcp/127.0.0.1:{controller_port}"),
            "--joints",
            "elbow=0.5",
            "--report",
            "0.1",
            "--stdin",
        ],
    );
    let link_port = free_port();
    let link_to = format!("127.0.0.1:{controller_port}");
    let mut link =
        Script::start("tcp_link.py", &["--listen", &format!("127.0.0.1:{link_port}"), "--to", &link_to]);
    link.until("the link listening", |l| (l == "listening").then_some(()));
    let mut set_link = |up: bool| {
        if up {
            link.say("restore");
            link.until("the link restored", |l| (l == "restored").then_some(()));
            link.until("Zenoh connected again", |l| (l == "connected").then_some(()));
        } else {
            link.say("cut");
            link.until("the cut", |l| (l == "cut").then_some(()));
        }
    };
    through_an_outage("ros2arm", controller, &format!("tcp/127.0.0.1:{link_port}"), &mut set_link);
    link.end();
}

/// Whether this machine lets a test make network namespaces and a veth pair (root, with
/// `unshare`, `nsenter` and `ip`); if not, says that `test` is skipped.
fn namespaces_or_skip(test: &str) -> bool {
    let can = Command::new("unshare")
        .args(["-n", "ip", "link", "show", "lo"])
        .output()
        .is_ok_and(|o| o.status.success())
        && Command::new("nsenter").arg("--version").output().is_ok_and(|o| o.status.success());
    if !can {
        eprintln!("SKIPPED {test}: no network namespaces here (needs root, unshare, nsenter and ip)");
    }
    can
}

/// Runs `ip ARGS` (in the network namespace of process `pid`, if given), asserting it worked.
fn ip(pid: Option<&str>, args: &str) {
    let mut c = match pid {
        Some(pid) => {
            let mut c = Command::new("nsenter");
            c.args(["-t", pid, "-n", "ip"]);
            c
        }
        None => Command::new("ip"),
    };
    let o = c.args(args.split(' ')).output().unwrap();
    assert!(o.status.success(), "ip {args}: {}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn a_ros2_arm_on_another_network_holds_while_the_link_is_down_and_goes_on() {
    if !namespaces_or_skip("a_ros2_arm_on_another_network_holds_while_the_link_is_down_and_goes_on") {
        return;
    }
    let _g = isolated();
    // The controller's "host": a network namespace of its own, joined to this one by a veth
    // pair. Its interface is set up before it listens (it waits for a line on stdin).
    let script = repo().join("tests").join("python").join("ros2_controller.py");
    let (here, there) = ("10.200.77.1", "10.200.77.2");
    let port = 7447;
    let shell = format!(
        "echo $$; read go; ip link set lo up; exec '{}' '{}' --listen tcp/{there}:{port} --joints elbow=0.5 \
         --report 0.1 --stdin",
        python().display(),
        script.display()
    );
    let mut controller = Script::from(Command::new("unshare").args(["-n", "sh", "-c", &shell]));
    let pid = controller.until("the namespace's shell", |l| Some(l.to_string()));
    let (host_end, far_end) = (format!("acrl{}h", std::process::id() % 100_000), "acrl-far");
    ip(None, &format!("link add {host_end} type veth peer name {far_end} netns {pid}"));
    ip(None, &format!("addr add {here}/30 dev {host_end}"));
    ip(None, &format!("link set {host_end} up"));
    ip(Some(&pid), &format!("addr add {there}/30 dev {far_end}"));
    ip(Some(&pid), &format!("link set {far_end} up"));
    controller.say("go");
    // A link pulled and put back: the TCP connection goes silent, then carries on.
    let mut set_link =
        |up: bool| ip(None, &format!("link set {host_end} {}", if up { "up" } else { "down" }));
    through_an_outage("ros2netns", controller, &format!("tcp/{there}:{port}"), &mut set_link);
    // The pair went with the namespace, when the controller ended.
    let gone = wait_for(LIMIT, || {
        !Command::new("ip").args(["link", "show", &host_end]).output().is_ok_and(|o| o.status.success())
    });
    assert!(gone, "{host_end} is left behind");
}

/// A realtime run `name` at 33 Hz whose arm is `controller`'s, reached at `endpoint`: the
/// goals flow, `set_link(false)` takes the link down, the goals stop, `set_link(true)` brings
/// it back, the goals flow again; then the run is stopped and what it did checked.
fn through_an_outage(name: &str, controller: Script, endpoint: &str, set_link: &mut dyn FnMut(bool)) {
    let dir = scratch(name);
    controller.until("the controller's first report", commands);
    let connect = format!("devices.ros2.connect=[\"{endpoint}\"]");
    let args = ["--mode", "realtime", "--rate", "33", "--steps", "100000", "--human", "none"];
    let mut run = start_run(
        name,
        &dir,
        &[&args[..], &["--arm", "ros2:/forward_position_controller", "--set", &connect]].concat(),
    );
    if wait_past(&mut run, name, 5) != Progress::Past {
        fail(run, &dir, "the run did not tick");
    }
    // The arm's goals reach the controller, 33 a second.
    controller.until("30 goals taken", |l| commands(l).filter(|&n| n >= 30));

    set_link(false);
    // The outage: the goals stop (the controller's count stays put for a few reports).
    let at_cut = controller.until("the goals stopping", {
        let mut last = (None, 0);
        move |l| {
            let n = commands(l)?;
            last = if last.0 == Some(n) { (Some(n), last.1 + 1) } else { (Some(n), 0) };
            (last.1 >= 5).then_some(n)
        }
    });
    set_link(true);
    controller.until("the goals again", |l| commands(l).filter(|&n| n >= at_cut + 30));
    let stopped = acrl(&["stop", "--run", name]).output().unwrap();
    assert!(stopped.status.success(), "{}", String::from_utf8_lossy(&stopped.stderr));
    let ended = run.wait_with_output().unwrap();
    assert_eq!(ended.status.code(), Some(130), "stopped: {}", String::from_utf8_lossy(&ended.stderr));
    let last: Value = serde_json::from_str(&controller.end()).unwrap();

    let s = summary(&dir);
    let ros2 = &s["devices"]["ros2"];
    let arm = s["processes"].as_array().unwrap().iter().find(|p| p["role"] == "arm").unwrap();
    assert_eq!(arm["restarts"], 0, "the arm went on through the outage");
    let held = ros2["errors"].as_u64().unwrap();
    // Ticks are held from the state timeout (100 ms) after the cut until Zenoh reconnects.
    assert!(held >= 10, "the cut held the arm: {ros2}");
    let (sent, taken) = (ros2["commands"].as_u64().unwrap(), last["commands"].as_u64().unwrap());
    // Only the goals sent into the dead link before its angles went stale are lost.
    assert!(taken <= sent && sent - taken <= 10, "sent {sent}, the controller took {taken}");
    assert!(
        ros2["joint_states"].as_u64().unwrap() > 0 && ros2["malformed"] == 0 && ros2["refused"] == 0,
        "{ros2}"
    );
    // Mock hardware stands where it was commanded: the first goal is one step from the start.
    let first = last["first"][0].as_f64().unwrap();
    assert!(first != 0.5 && (first - 0.5).abs() <= 0.05 + 1e-9, "first goal {first}");

    // Nothing is lost from the recording: every tick up to the last is there, once.
    let rec = read_topics(&dir.join("recording.mcap"), &["joint_state"]).unwrap();
    let ticks = &rec["joint_state"];
    let flags = ticks.column_u64("flags").unwrap();
    // The last joint state is the arm's closing mark.
    assert_eq!(flags.iter().filter(|&&f| f != 0).count(), 1, "one closing mark: {flags:?}");
    let seq = &ticks.column_u64("seq").unwrap()[..flags.len() - 1];
    assert!(seq.len() as u64 > sent, "{} joint states, {sent} goals", seq.len());
    let gaps: Vec<(usize, u64)> =
        seq.iter().copied().enumerate().filter(|&(i, k)| k != i as u64).take(5).collect();
    assert!(gaps.is_empty(), "ticks in order, none missing: {gaps:?} of {}", seq.len());
    // While the link was cut the angle stood still: the held ticks are in the recording.
    let theta = ticks.column("theta[0]").unwrap();
    let still = theta.windows(2).filter(|w| w[0] == w[1]).count() as u64;
    assert!(still >= held, "{still} ticks without motion, {held} held");
    assert_eq!(leftovers(), Vec::<String>::new());
}

/// The tick role `role` of run `name` reports last (`acrl status --json`).
fn role_tick(name: &str, role: &str) -> Option<u64> {
    let o = acrl(&["status", "--run", name, "--json"]).output().ok()?;
    let status: Value = serde_json::from_slice(&o.stdout).ok()?;
    let processes = status["processes"].as_array()?;
    processes.iter().find(|p| p["role"] == role)?["tick"].as_u64()
}

#[test]
fn emg_from_another_host_drives_the_run_and_comes_back_after_a_cut_link() {
    let _g = isolated();
    let name = "remoteemg";
    let dir = scratch(name);
    let (publisher_port, link_port) = (free_port(), free_port());
    let publisher_at = format!("tcp/127.0.0.1:{publisher_port}");
    let publisher = Script::start("emg_publisher.py", &["--listen", &publisher_at, "--stdin"]);
    let mut link = Script::start(
        "tcp_link.py",
        &["--listen", &format!("127.0.0.1:{link_port}"), "--to", &format!("127.0.0.1:{publisher_port}")],
    );
    link.until("the link listening", |l| (l == "listening").then_some(()));
    let connect = format!("devices.ros2.connect=[\"tcp/127.0.0.1:{link_port}\"]");
    let args =
        ["--mode", "realtime", "--rate", "33", "--steps", "100000", "--human", "none", "--emg", "zenoh:/emg"];
    let mut run = start_run(name, &dir, &[&args[..], &["--set", &connect]].concat());
    if wait_past(&mut run, name, 30) != Progress::Past {
        fail(run, &dir, "the run did not tick on the remote EMG");
    }
    link.say("cut");
    link.until("the cut", |l| (l == "cut").then_some(()));
    // The outage: the EMG stops coming, and the emg role's tick with it (the same in two
    // looks a quarter of a second apart, eight ticks at 33 Hz).
    let mut last = None;
    let stalled = wait_every(Duration::from_millis(250), LIMIT, || {
        let now = role_tick(name, "emg");
        let same = now.is_some() && now == last;
        last = now;
        same
    });
    assert!(stalled, "the EMG went on through the cut");
    let at_cut = last.unwrap();
    link.say("restore");
    link.until("the link restored", |l| (l == "restored").then_some(()));
    let resumed = wait_for(LIMIT, || role_tick(name, "emg").is_some_and(|t| t > at_cut + 30));
    assert!(resumed, "the EMG did not come back after the link");

    let stopped = acrl(&["stop", "--run", name]).output().unwrap();
    assert!(stopped.status.success(), "{}", String::from_utf8_lossy(&stopped.stderr));
    let ended = run.wait_with_output().unwrap();
    assert_eq!(ended.status.code(), Some(130), "stopped: {}", String::from_utf8_lossy(&ended.stderr));
    let sent: Value = serde_json::from_str(&publisher.end()).unwrap();
    link.end();

    let s = summary(&dir);
    let remote = &s["devices"]["remote_emg"];
    let taken = remote["samples"].as_u64().unwrap();
    assert!(taken > 0 && taken <= sent["sent"].as_u64().unwrap(), "{remote} of {sent}");
    assert_eq!(
        (&remote["malformed"], &remote["refused"], &remote["duplicate"]),
        (&Value::from(0), &Value::from(0), &Value::from(0))
    );
    // While the EMG was stale the arm held.
    let arm: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("results").join("arm.json")).unwrap())
            .unwrap();
    assert!(arm["held_ticks"].as_u64().unwrap() > 0, "{arm}");
    // The recording has the publisher's samples as it sent them: channel c of each is c plus
    // the sample's number in thousandths.
    let rec = read_topics(&dir.join("recording.mcap"), &["emg"]).unwrap();
    let raw0 = rec["emg"].column("raw[0]").unwrap();
    let raw5 = rec["emg"].column("raw[5]").unwrap();
    assert!(!raw0.is_empty());
    for (a, b) in raw0.iter().zip(&raw5) {
        assert!((0.0..1.0).contains(a) && (b - a - 5.0).abs() < 1e-9, "{a} {b}");
    }
    assert_eq!(leftovers(), Vec::<String>::new());
}

#[test]
fn a_ros2_reward_node_gives_the_built_in_result_through_its_own_and_the_relays_restarts() {
    let _g = isolated();
    let listen = format!("tcp/127.0.0.1:{}", free_port());
    let node = |exit_after: &str| {
        let node = Script::start("ros2_reward.py", &["--listen", &listen, "--exit-after", exit_after]);
        node.until("the reward node subscribed", |l| (l == "ready").then_some(()));
        node
    };
    let first = node("300");
    let (name, steps, seed) = ("ros2reward", 1200u64, 3u64);
    let dir = scratch(name);
    let connect = format!("devices.ros2.connect=[\"{listen}\"]");
    let args =
        ["--mode", "lockstep", "--steps", "1200", "--seed", "3", "--reward", "ros2", "--set", &connect];
    let mut run = start_run(name, &dir, &args);
    // The node ends after 300 ticks, as one that crashes: the run waits for a new one. The
    // warm-up round is no tick: it is not offered.
    let report: Value = first.until("the first node's report", |l| serde_json::from_str(l).ok());
    assert_eq!((report["answered"].as_u64(), report["warmups"].as_u64()), (Some(300), Some(0)), "{report}");
    let second = node("0");
    // The relay killed mid-run: its next process goes on from its last tick.
    assert_eq!(wait_past(&mut run, name, 600), Progress::Past, "the run goes on with the second node");
    let relay = live_nodes(&format!("acrl/{name}/reward")).first().map(|&(_, pid)| pid).expect("the relay");
    signal(relay, rustix::process::Signal::KILL);
    let out = run.wait_with_output().unwrap();
    assert!(out.status.success(), "{}", crate::common::stderr(&out));
    let s = summary(&dir);
    let o =
        in_process_outcome(&acrl_shared::Config::paper(), acrl_reward::RewardSource::Relative, seed, steps);
    assert_eq!(s["learner_digest"], o.learner_digest, "{s}");
    let reward = s["processes"].as_array().unwrap().iter().find(|p| p["role"] == "reward").unwrap();
    assert!(reward["restarts"].as_u64() >= Some(1), "{reward}");
    let rec = read_topics(&dir.join("recording.mcap"), &["reward"]).unwrap();
    let sources = rec["reward"].column_u64("source").unwrap();
    assert_eq!(sources.len() as u64, steps, "one reward per tick");
    assert!(sources.iter().all(|&c| c == 100), "each from the user's source");
    // What the last relay took: the ticks after its restart, each once, none refused.
    let results: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("results").join("reward.json")).unwrap())
            .unwrap();
    assert_eq!(results["late"], 0, "{results}");
    assert!(results["reward_key"].as_str().unwrap().contains("acrl_msgs::msg::dds_::Reward_/RIHS01_"));
    let c = &results["replies"];
    assert_eq!((c["refused"].as_u64(), c["malformed"].as_u64()), (Some(0), Some(0)), "{results}");
    let last: Value = serde_json::from_str(&second.end()).unwrap();
    let answered = last["answered"].as_u64().unwrap();
    assert!(answered >= steps - 300, "the second node answered the rest: {last}");
    assert_eq!(last["ticks"][1].as_u64(), Some(steps - 1), "{last}");
    assert_eq!(leftovers(), Vec::<String>::new());
}

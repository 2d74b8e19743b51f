//! The paper's robot: realtime runs whose arm moves a Nao's left elbow roll, and five joints
//! of its left arm, through NAOqi, against `acrl sim-device nao`, a simulated Nao on libqi (the
//! official binding on both ends, in the Python environment the tests make). Every commanded
//! angle arrives, all joints' in one `setAngles` a tick and none on a held tick, each joint
//! follows with its sign within its limits, the stiffness goes on at the start and off at the
//! end, and a Nao that vanishes mid-run is held and reported.

use crate::common;

use acrl::record::read_topics;
use acrl_shared::Config;
use acrl_shared::devices::nao_joint;
use common::{acrl, isolated, leftovers, python, repo, signal, stderr, summary};
use serde_json::Value;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Stdio};

/// A simulated Nao serving at a free port, logging every ALMotion call.
struct SimNao {
    child: Child,
    url: String,
    log: PathBuf,
}

impl SimNao {
    fn start(dir: &Path) -> Self {
        Self::start_with(dir, &[])
    }

    /// [`SimNao::start`] with more arguments of `acrl sim-device nao`.
    fn start_with(dir: &Path, args: &[&str]) -> Self {
        std::fs::create_dir_all(dir).unwrap();
        // A port nobody listens on now.
        let port = std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
        let url = format!("tcp://127.0.0.1:{port}");
        let log = dir.join("almotion.jsonl");
        let python_set = format!("devices.nao.python={:?}", python().display().to_string());
        let mut child = acrl(&["sim-device", "nao", "--url", &url, "--log", log.to_str().unwrap()])
            .args(["--set", &python_set])
            .args(args)
            .env("PYTHONPATH", repo().join("python"))
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        // It says `ready URL` once it listens.
        let mut line = String::new();
        BufReader::new(child.stdout.take().unwrap()).read_line(&mut line).unwrap();
        assert!(line.starts_with("ready "), "the simulated Nao did not start: {line:?}");
        Self { child, url, log }
    }

    /// The ALMotion calls it served: (method, args).
    fn calls(&self) -> Vec<(String, Vec<Value>)> {
        std::fs::read_to_string(&self.log)
            .unwrap_or_default()
            .lines()
            .map(|l| {
                let v: Value = serde_json::from_str(l).unwrap();
                (v["method"].as_str().unwrap().to_string(), v["args"].as_array().unwrap().clone())
            })
            .collect()
    }
}

impl Drop for SimNao {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn run_against(nao: &SimNao, name: &str, dir: &Path, steps: &str) -> Child {
    run_with(nao, name, dir, steps, &[])
}

/// [`run_against`] with more arguments of `acrl run`.
fn run_with(nao: &SimNao, name: &str, dir: &Path, steps: &str, args: &[&str]) -> Child {
    let arm = format!("nao:{}", nao.url);
    let python_set = format!("devices.nao.python={:?}", python().display().to_string());
    acrl(&["run", "--quiet", "--name", name, "--out", dir.to_str().unwrap(), "--mode", "realtime"])
        .args(["--steps", steps, "--arm", &arm, "--set", &python_set])
        .args(args)
        .env("PYTHONPATH", repo().join("python"))
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn held_ticks(dir: &Path) -> u64 {
    let arm: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("results").join("arm.json")).unwrap())
            .unwrap();
    arm["held_ticks"].as_u64().unwrap()
}

/// Asserts that the Nao got `set` setAngles for a run of `steps` ticks: one for each tick
/// applied, none for one held, except that a call whose answer came too late (one of the Nao's
/// `errors`) may have been carried out although its tick counts as held.
fn assert_one_set_a_tick_applied(set: usize, steps: u64, dir: &Path) {
    let (held, late) = (held_ticks(dir), summary(dir)["devices"]["nao"]["errors"].as_u64().unwrap());
    let set = set as u64;
    assert!(
        steps - held <= set && set <= steps - held + late,
        "{set} setAngles, {held} ticks held, {late} late"
    );
}

/// The calls of `method`, as their arguments.
fn calls_of<'a>(calls: &'a [(String, Vec<Value>)], method: &str) -> Vec<&'a [Value]> {
    calls.iter().filter(|(m, _)| m == method).map(|(_, a)| &a[..]).collect()
}

/// A JSON list of numbers.
fn numbers(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
}

#[test]
fn a_realtime_run_moves_the_nao_elbow_with_every_command_and_the_right_sign() {
    let _g = isolated();
    let (name, steps) = ("nao", 300u64);
    let dir = common::scratch(name);
    let nao = SimNao::start(&dir.join("sim"));
    let out = run_against(&nao, name, &dir, "300").wait_with_output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let s = summary(&dir);
    assert_eq!(s["steps"], steps);
    assert_eq!(s["devices"]["nao"]["joints"], serde_json::json!(["LElbowRoll"]), "{s}");
    assert_eq!(s["devices"]["nao"]["stiffness_off"], true, "{s}");
    let calls = nao.calls();
    // Stiff first, limp last.
    let stiffness: Vec<Vec<f64>> =
        calls_of(&calls, "setStiffnesses").iter().map(|a| numbers(&a[1])).collect();
    assert_eq!(stiffness, [[1.0], [0.0]], "{calls:?}");
    assert_eq!(calls.first().unwrap().0, "setStiffnesses");
    assert_eq!(calls.last().unwrap().0, "setStiffnesses");
    // One setAngles per applied tick, none on a held one.
    let angles: Vec<f64> = calls_of(&calls, "setAngles").iter().map(|a| numbers(&a[1])[0]).collect();
    assert_one_set_a_tick_applied(angles.len(), steps, &dir);
    let rec = read_topics(&dir.join("recording.mcap"), &["joint_state"]).unwrap();
    // NAOqi's angles are the paper's theta negated, within the left elbow roll's range.
    assert!(angles.iter().all(|a| (-1.5446..=-0.0349).contains(a)), "{angles:?}");
    let theta = rec["joint_state"].column("theta[0]").unwrap();
    assert!(theta.iter().all(|t| (0.0349..=1.5446).contains(t)), "sensed theta out of range");
    // The joint follows: each sensed angle is near the one commanded a tick before.
    let (first_theta, first_angle) = (theta[1], angles[0]);
    assert!((first_theta + first_angle).abs() < 0.06, "theta {first_theta} after a command of {first_angle}");
    assert_eq!(leftovers(), Vec::<String>::new());
}

#[test]
fn a_realtime_run_moves_five_joints_of_the_left_arm_with_one_call_a_tick() {
    let _g = isolated();
    let (name, steps) = ("naoarm", 200u64);
    let dir = common::scratch(name);
    let config = repo().join("config/nao_left_arm.toml");
    // The Nao stands at the run's start angles, as it is posed before a run.
    let nao = SimNao::start_with(&dir.join("sim"), &["--config", config.to_str().unwrap()]);
    let out = run_with(&nao, name, &dir, "200", &["--config", config.to_str().unwrap()])
        .wait_with_output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let joints = Config::load(Some(&config), &[]).unwrap().joints();
    let names: Vec<&str> = joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, ["LShoulderPitch", "LShoulderRoll", "LElbowYaw", "LElbowRoll", "LWristYaw"]);
    let s = summary(&dir);
    assert_eq!(s["steps"], steps);
    assert_eq!(s["devices"]["nao"]["joints"], serde_json::json!(names), "{s}");
    assert_eq!(s["devices"]["nao"]["stiffness_off"], true, "{s}");

    // Every call names all five joints; the stiffness goes on for them first and off last.
    let calls = nao.calls();
    assert!(calls.iter().all(|(_, a)| a[0] == serde_json::json!(names)), "a call for fewer joints");
    let stiffness: Vec<Vec<f64>> =
        calls_of(&calls, "setStiffnesses").iter().map(|a| numbers(&a[1])).collect();
    assert_eq!(stiffness, [[1.0; 5], [0.0; 5]]);
    assert_eq!(
        (calls.first().unwrap().0.as_str(), calls.last().unwrap().0.as_str()),
        ("setStiffnesses", "setStiffnesses")
    );
    // One getAngles a tick (and at the start and the end), one setAngles a tick applied.
    assert_eq!(calls_of(&calls, "getAngles").len() as u64, steps + 2);
    let set = calls_of(&calls, "setAngles");
    assert_one_set_a_tick_applied(set.len(), steps, &dir);

    // NAOqi's angles are each joint's theta times its sign, within the joint's limits.
    let rec = read_topics(&dir.join("recording.mcap"), &["joint_state"]).unwrap();
    for (i, j) in joints.iter().enumerate() {
        let sign = nao_joint(&j.name).unwrap().sign;
        let angles: Vec<f64> = set.iter().map(|a| numbers(&a[1])[i]).collect();
        assert!(
            angles.iter().all(|a| (j.arm.theta_min..=j.arm.theta_max).contains(&(sign * a))),
            "{}",
            j.name
        );
        let theta = rec["joint_state"].column(&format!("theta[{i}]")).unwrap();
        assert!(
            theta.iter().all(|t| (j.arm.theta_min..=j.arm.theta_max).contains(t)),
            "{}: sensed out of range",
            j.name
        );
        // The joint follows: the angle sensed after the first command is near it.
        assert!(
            (theta[1] - sign * angles[0]).abs() < 0.06,
            "{}: theta {} after {}",
            j.name,
            theta[1],
            angles[0]
        );
        let (lo, hi) = theta.iter().fold((f64::MAX, f64::MIN), |(l, h), t| (l.min(*t), h.max(*t)));
        assert!(hi - lo > 0.02, "{} moved: {lo}..{hi}", j.name);
    }
    assert_eq!(leftovers(), Vec::<String>::new());
}

#[test]
fn an_unreachable_nao_is_an_error_naming_the_url_before_any_process_starts() {
    let _g = isolated();
    let dir = common::scratch("nonao");
    let port = std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
    let url = format!("nao:tcp://127.0.0.1:{port}");
    let out =
        acrl(&["run", "--quiet", "--name", "nonao", "--out", dir.to_str().unwrap(), "--mode", "realtime"])
            .args(["--arm", &url])
            .output()
            .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let text = stderr(&out);
    assert!(text.contains(&format!("devices.arm = {url}: NAOqi is not reachable")), "{text}");
    assert!(!dir.join("logs").exists(), "no process started");
}

#[test]
fn a_nao_lost_mid_run_is_held_and_reported() {
    let _g = isolated();
    let name = "naolost";
    let dir = common::scratch(name);
    let mut nao = SimNao::start(&dir.join("sim"));
    let mut run = run_against(&nao, name, &dir, "600");
    // Three seconds in (tick 100 at 33 Hz), the Nao goes.
    let ticked = || common::status_tick(name).is_some_and(|k| k >= 100);
    assert!(common::wait_for(common::PROGRESS_LIMIT, ticked), "the run ticked");
    signal(nao.child.id(), rustix::process::Signal::KILL);
    let _ = nao.child.wait();
    let status = run.wait().unwrap();
    assert_eq!(status.code(), Some(1), "a run whose device is lost fails");
    let s = summary(&dir);
    let at = s["device_lost_at_tick"].as_u64().expect("the tick the Nao was lost at");
    assert!((50..600).contains(&at), "lost at tick {at}");
    assert!(s["device_fault"].as_str().unwrap().contains(&nao.url), "{s}");
    let rec = read_topics(&dir.join("recording.mcap"), &["joint_state"]).unwrap();
    assert!(rec["joint_state"].complete, "the recording is finished");
    assert_eq!(leftovers(), Vec::<String>::new());
}

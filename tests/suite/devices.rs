//! The hardware backends through real `acrl run`s, each against the simulated device that
//! `acrl sim-device` serves on a pty: the arm role drives a simulated Dynamixel servo and a
//! chain of five, the emg role streams a simulated Myo through its BLED112 dongle (for one
//! joint, and for five, each from its own channel group), an earlier run's recording and a CSV
//! are replayed, and a servo unplugged mid-run (the adapter, or one servo of the chain) leads to
//! a safe hold, a clear message naming it and a summary that reports it. Nothing is left in
//! shared memory.

use crate::common;

use acrl::record::read_topics;
use acrl_shared::Config;
use acrl_shared::joints::JointSpec;
use common::{acrl, isolated, leftovers, repo, scratch, stderr, summary};
use serde_json::Value;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Output, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::time::{Duration, Instant};

/// How long anything in these tests may take at most.
const LIMIT: Duration = Duration::from_secs(60);

fn results(dir: &Path, role: &str) -> Value {
    let path = dir.join("results").join(format!("{role}.json"));
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn run_args<'a>(name: &'a str, out: &'a Path, args: &[&'a str]) -> Vec<&'a str> {
    let mut all = vec!["run", "--quiet", "--name", name, "--out", out.to_str().unwrap()];
    all.extend_from_slice(args);
    all
}

fn run(name: &str, args: &[&str]) -> (Output, PathBuf) {
    let out = scratch(name);
    (acrl(&run_args(name, &out, args)).output().unwrap(), out)
}

fn signal(child: &Child, sig: rustix::process::Signal) {
    let pid = rustix::process::Pid::from_raw(child.id() as i32).unwrap();
    let _ = rustix::process::kill_process(pid, sig);
}

/// Waits for `child` to exit, for at most [`LIMIT`].
fn wait_exit(child: &mut Child) -> std::process::ExitStatus {
    let until = Instant::now() + LIMIT;
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            return status;
        }
        if Instant::now() > until {
            let _ = child.kill();
            panic!("process {} did not exit within {LIMIT:?}", child.id());
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// An `acrl sim-device` process and the lines it prints.
struct SimDevice {
    child: Child,
    lines: Receiver<String>,
}

impl SimDevice {
    /// Starts a simulated `kind` at `link` and waits until it says where it serves.
    fn start(kind: &str, link: &Path) -> Self {
        Self::start_with(kind, link, &[])
    }

    /// [`SimDevice::start`] with more arguments of `acrl sim-device`.
    fn start_with(kind: &str, link: &Path, args: &[&str]) -> Self {
        std::fs::create_dir_all(link.parent().unwrap()).unwrap();
        let mut child = acrl(&["sim-device", kind, "--link", link.to_str().unwrap()])
            .args(args)
            .stdout(Stdio::piped())
            .spawn()
            .unwrap();
        let stdout = child.stdout.take().unwrap();
        let (tx, lines) = channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        let me = Self { child, lines };
        let first = me.lines.recv_timeout(LIMIT).expect("the simulated device says where it serves");
        assert!(first.contains(link.to_str().unwrap()) && first.contains("/dev/pts/"), "{first}");
        assert!(std::fs::symlink_metadata(link).is_ok(), "the link is there");
        me
    }

    /// Stops the device (it closes its line, as an unplugged adapter does) and returns what it
    /// printed after its first line.
    fn stop(mut self) -> Vec<String> {
        signal(&self.child, rustix::process::Signal::TERM);
        let status = wait_exit(&mut self.child);
        assert!(status.success(), "the simulated device ended with {status}");
        let mut rest = Vec::new();
        loop {
            match self.lines.recv_timeout(LIMIT) {
                Ok(line) => rest.push(line),
                Err(RecvTimeoutError::Disconnected) => return rest,
                Err(RecvTimeoutError::Timeout) => panic!("the simulated device's output did not end"),
            }
        }
    }
}

impl Drop for SimDevice {
    fn drop(&mut self) {
        if self.child.try_wait().ok().flatten().is_none() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// The `key=value` of a device's last line, as a number or a word.
fn field<'a>(line: &'a str, key: &str) -> &'a str {
    line.split_whitespace()
        .find_map(|kv| kv.strip_prefix(key)?.strip_prefix('='))
        .unwrap_or_else(|| panic!("no {key}= in `{line}`"))
}

/// The simulated servos answer from a process that shares the machine with the whole suite:
/// a transfer is given longer than real servos take (50 ms, the configuration's), so that a
/// servo is found lost only when it is.
const LOADED_BUS: &str = "devices.dynamixel.timeout_ms=500.0";

/// The servo tick of an angle under the paper's configuration (zero_tick 2048, 4096 per turn).
fn tick_of(theta: f64) -> f64 {
    let d = Config::paper().devices.dynamixel;
    d.tick_of(d.servo(), theta)
}

#[test]
fn the_arm_role_drives_a_simulated_servo_through_a_realtime_run() {
    let _g = isolated();
    let link = scratch("servo-link").join("ttyDXL");
    let device = SimDevice::start("dynamixel", &link);
    let arm = format!("dynamixel:{}", link.display());
    let steps = 100;
    let (o, dir) =
        run("servo", &["--mode", "realtime", "--steps", "100", "--arm", &arm, "--set", LOADED_BUS]);
    let end = device.stop();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains(&format!("arm {arm}, emg sim")), "{}", stderr(&o));
    let s = summary(&dir);
    assert_eq!(s["steps"], steps);
    assert_eq!(s["devices"]["arm"], arm.as_str());
    assert_eq!(s["devices"]["servo"]["servos"][0]["model"], "XM430-W350");
    assert_eq!(s["devices"]["servo"]["servos"][0]["id"], 1);
    assert_eq!(s["devices"]["servo"]["torque_off"], true);
    assert_eq!(s["device_fault"], Value::Null);

    // The angles are the servo's present positions: whole ticks, starting homed at theta_0.
    let cfg = Config::paper();
    let rec = read_topics(&dir.join("recording.mcap"), &["joint_state", "action"]).unwrap();
    let theta = rec["joint_state"].column("theta[0]").unwrap();
    let a = rec["action"].column("a[0]").unwrap();
    let hold = rec["action"].column("hold").unwrap();
    assert_eq!((theta.len(), a.len()), (steps + 1, steps), "every tick and the closing sample");
    for (k, t) in theta.iter().enumerate() {
        let tick = tick_of(*t);
        assert!((tick - tick.round()).abs() < 1e-6, "tick {k}: {t} rad is no servo position");
    }
    assert!((theta[0] - cfg.arm.theta_0).abs() <= acrl::devices::HOME_TOLERANCE, "homed: {}", theta[0]);

    // Each tick the servo goes where the action sends it (to the nearest tick), or holds. The
    // closing sample is read at once after the last goal, before the servo has had a tick to
    // get there, so the last tick is not judged by it.
    let joint = acrl_arm::Joint::new(&cfg.arm);
    let half_tick = std::f64::consts::PI / 4096.0 + 1e-9;
    let (mut followed, mut held) = (0u64, 0u64);
    for k in 0..steps - 1 {
        let goal = joint.command(theta[k], a[k]);
        if hold[k] == 0.0 && (theta[k + 1] - goal).abs() <= half_tick {
            followed += 1;
        } else {
            assert!((theta[k + 1] - theta[k]).abs() < 1e-12, "tick {k}: neither followed nor held");
            held += 1;
        }
    }
    // The arm's count has the last tick too, if that one held.
    let arm_held = results(&dir, "arm")["held_ticks"].as_u64().unwrap();
    assert!(arm_held == held || arm_held == held + 1, "{held} held ticks seen, {arm_held} counted");
    assert!(followed >= steps as u64 * 9 / 10, "only {followed} of {steps} ticks followed");
    let (lo, hi) = theta.iter().fold((f64::MAX, f64::MIN), |(l, h), t| (l.min(*t), h.max(*t)));
    assert!(tick_of(hi) - tick_of(lo) >= 10.0, "the joint moved: {lo}..{hi}");

    // At the end the torque is off and the servo stands where it was last sensed.
    let last = end.last().expect("the device's final state");
    assert_eq!(field(last, "torque"), "off", "{last}");
    assert_eq!(field(last, "position").parse::<f64>().unwrap(), tick_of(theta[steps]).round(), "{last}");
    assert!(field(last, "position_reads").parse::<u64>().unwrap() > steps as u64, "{last}");
    assert_eq!(leftovers(), Vec::<String>::new(), "nothing left in shared memory");
}

#[test]
fn the_emg_role_streams_a_simulated_myo_through_its_dongle() {
    let _g = isolated();
    let link = scratch("myo-link").join("ttyBLED");
    let device = SimDevice::start("myo", &link);
    let emg = format!("myo:{}", link.display());
    let (o, dir) = run("myo", &["--mode", "realtime", "--steps", "100", "--emg", &emg]);
    let end = device.stop();
    assert!(o.status.success(), "{}", stderr(&o));
    let s = summary(&dir);
    assert_eq!(s["steps"], 100);
    assert_eq!(s["devices"]["emg"], emg.as_str());
    assert!(s["devices"]["myo"]["address"].as_str().is_some_and(|a| a.len() == 17), "{}", s["devices"]);
    assert_eq!(s["device_fault"], Value::Null);

    // About 3 s of the armband's 200 Hz, every value an int8 / 128, conditioned into s_emg.
    let samples = results(&dir, "emg")["samples"].as_u64().unwrap();
    assert!((400..=800).contains(&samples), "{samples} samples in 3 s");
    let rec = read_topics(&dir.join("recording.mcap"), &["emg"]).unwrap();
    let mut moving = false;
    for c in 0..8 {
        let raw = rec["emg"].column(&format!("raw[{c}]")).unwrap();
        assert!(raw.len() as u64 >= samples * 9 / 10, "{} of {samples} recorded", raw.len());
        for v in &raw {
            assert!((v * 128.0).fract() == 0.0 && v.abs() <= 1.0, "channel {c}: {v} is no Myo value");
        }
        moving |= raw.iter().any(|v| *v != raw[0]);
    }
    assert!(moving, "the armband's channels vary");
    let s_emg = rec["emg"].column("s_emg[0]").unwrap();
    assert!(s_emg.iter().all(|v| v.is_finite()) && s_emg.iter().any(|v| *v != s_emg[0]));
    // The learner was not made to hold for stale EMG beyond the first ticks.
    assert!(results(&dir, "learner")["held_for_stale_emg"].as_u64().unwrap() <= 3);

    let last = end.last().expect("the dongle's final state");
    assert!(field(last, "notifications").parse::<u64>().unwrap() * 2 >= samples, "{last}");
    assert_eq!(leftovers(), Vec::<String>::new(), "nothing left in shared memory");
}

#[test]
fn the_emg_role_conditions_each_joints_channel_group_of_a_simulated_myo() {
    let _g = isolated();
    let link = scratch("myo-joints-link").join("ttyBLED");
    // The simulated person moves the five joints of the chain, each with its own pods.
    let config = chain_config();
    let device = SimDevice::start_with("myo", &link, &["--config", config.to_str().unwrap()]);
    let emg = format!("myo:{}", link.display());
    let args = [
        "--mode",
        "realtime",
        "--steps",
        "100",
        "--arm",
        "sim",
        "--emg",
        &emg,
        "--config",
        config.to_str().unwrap(),
    ];
    let (o, dir) = run("myo-joints", &args);
    device.stop();
    assert!(o.status.success(), "{}", stderr(&o));
    let rec = read_topics(&dir.join("recording.mcap"), &["emg"]).unwrap();
    assert!(rec["emg"].column_u64("joints").unwrap().iter().all(|&n| n == 5));
    let s_emg: Vec<Vec<f64>> = (0..5).map(|j| rec["emg"].column(&format!("s_emg[{j}]")).unwrap()).collect();
    for (j, s) in s_emg.iter().enumerate() {
        assert!(s.iter().all(|v| v.is_finite()) && s.iter().any(|v| *v != s[0]), "joint {j}: {:?}", &s[..5]);
    }
    // Each joint's signal is its own pods' (the hand's shares the wrists'), not one signal copied.
    for j in 1..5 {
        assert_ne!(s_emg[j], s_emg[0], "joint {j} has joint 0's signal");
    }
    assert!(results(&dir, "learner")["held_for_stale_emg"].as_u64().unwrap() <= 3);
    assert_eq!(leftovers(), Vec::<String>::new(), "nothing left in shared memory");
}

/// The `/emg` raw samples of a recording, by `seq`.
fn raw_emg(dir: &Path) -> Vec<(u64, [f64; 8])> {
    let rec = read_topics(&dir.join("recording.mcap"), &["emg"]).unwrap();
    let seq = rec["emg"].column_u64("seq").unwrap();
    let channels: Vec<Vec<f64>> = (0..8).map(|c| rec["emg"].column(&format!("raw[{c}]")).unwrap()).collect();
    (0..seq.len()).map(|i| (seq[i], std::array::from_fn(|c| channels[c][i]))).collect()
}

/// Asserts that every sample of the replaying run `dir` is sample `seq` of `original`, to the bit.
fn assert_replayed(dir: &Path, original: &[(u64, [f64; 8])]) -> Vec<u64> {
    let replayed = raw_emg(dir);
    assert!(!replayed.is_empty());
    for (seq, raw) in &replayed {
        let (n, want) = original[*seq as usize];
        assert_eq!(n, *seq);
        assert_eq!(raw.map(f64::to_bits), want.map(f64::to_bits), "sample {seq}");
    }
    let rec = read_topics(&dir.join("recording.mcap"), &["emg"]).unwrap();
    rec["emg"].column_u64("t_origin_ns").unwrap()
}

#[test]
fn an_earlier_recording_and_a_csv_are_replayed_in_lockstep_and_realtime() {
    let _g = isolated();
    let common = ["--steps", "300", "--seed", "5"];
    let (o, source) = run("replay-source", &[&common[..], &["--mode", "lockstep"]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    let want = summary(&source);
    let original = raw_emg(&source);
    assert_eq!(
        original.iter().map(|s| s.0).collect::<Vec<_>>(),
        (0..original.len() as u64).collect::<Vec<_>>()
    );

    // The same samples give the same run: in lockstep a replay is the simulated person, to the bit.
    let mcap = format!("replay:{}", source.join("recording.mcap").display());
    let (o, dir) = run("replay-mcap", &[&common[..], &["--mode", "lockstep", "--emg", &mcap]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    let s = summary(&dir);
    for key in ["mae_all", "mae_last5k", "learner_digest"] {
        assert_eq!(s[key], want[key], "{key}");
    }
    assert_eq!(s["devices"]["replay"]["recorded_samples"], original.len());
    assert_replayed(&dir, &original);

    // The same EMG as a CSV (time, 8 channels; Rust prints every f64 so that it reads back
    // exactly).
    let csv_path = scratch("replay-csv-file").join("emg.csv");
    std::fs::create_dir_all(csv_path.parent().unwrap()).unwrap();
    let mut text = String::from("time_s,ch0,ch1,ch2,ch3,ch4,ch5,ch6,ch7\n");
    for (seq, raw) in &original {
        let ch: Vec<String> = raw.iter().map(f64::to_string).collect();
        text += &format!("{},{}\n", *seq as f64 / 200.0, ch.join(","));
    }
    std::fs::write(&csv_path, text).unwrap();
    let csv = format!("replay:{}", csv_path.display());
    let (o, dir) = run("replay-csv", &[&common[..], &["--mode", "lockstep", "--emg", &csv]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(summary(&dir)["learner_digest"], want["learner_digest"]);

    // ... and as a spreadsheet exports it: a byte-order mark, semicolons, every field quoted.
    let sheet_path = csv_path.with_file_name("sheet.csv");
    let quoted = |fields: &[String]| fields.iter().map(|f| format!("\"{f}\"")).collect::<Vec<_>>().join(";");
    let names: Vec<String> =
        ["time_s", "ch0", "ch1", "ch2", "ch3", "ch4", "ch5", "ch6", "ch7"].map(String::from).into();
    let mut sheet = format!("\u{feff}{}\r\n", quoted(&names));
    for (seq, raw) in &original {
        let mut fields = vec![(*seq as f64 / 200.0).to_string()];
        fields.extend(raw.iter().map(f64::to_string));
        sheet += &format!("{}\r\n", quoted(&fields));
    }
    std::fs::write(&sheet_path, sheet).unwrap();
    let sheet = format!("replay:{}", sheet_path.display());
    let (o, dir) = run("replay-sheet", &[&common[..], &["--mode", "lockstep", "--emg", &sheet]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(summary(&dir)["learner_digest"], want["learner_digest"]);

    // In realtime at the recorded pace: the samples go out 5 ms apart, as recorded.
    let (o, dir) = run("replay-rt", &["--mode", "realtime", "--steps", "60", "--emg", &mcap]);
    assert!(o.status.success(), "{}", stderr(&o));
    let t = assert_replayed(&dir, &original);
    let pace = (t[t.len() - 1] - t[0]) as f64 / (t.len() - 1) as f64;
    assert!((pace - 5e6).abs() < 0.5e6, "{pace} ns between samples");
    // ... and by the ticks: each tick takes its 6 or 7 samples as it senses.
    let by_ticks =
        ["--mode", "realtime", "--steps", "60", "--emg", &csv, "--set", "devices.replay.pace=\"lockstep\""];
    let (o, dir) = run("replay-rt-ticks", &by_ticks);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_replayed(&dir, &original);
    let samples = results(&dir, "emg")["samples"].as_u64().unwrap();
    // Through the run's last tick, 59 (nothing is sampled for a tick after the end).
    assert_eq!(samples, acrl_emg::samples_through_tick(59, 200.0, 33.0), "samples through the last tick");
    // (Tick 0's samples go out as the role starts, before the run's first tick: at most that
    // tick finds its EMG old.)
    assert!(results(&dir, "learner")["held_for_stale_emg"].as_u64().unwrap() <= 1);
    assert_eq!(leftovers(), Vec::<String>::new(), "nothing left in shared memory");
}

/// The tick a running pipeline is at, from `acrl status`.
fn status_tick(name: &str) -> Option<u64> {
    let o = acrl(&["status", "--run", name]).output().ok()?;
    let text = String::from_utf8_lossy(&o.stdout);
    let rest = &text[text.find(", tick ")? + ", tick ".len()..];
    rest[..rest.find('/')?].parse().ok()
}

#[test]
fn a_servo_unplugged_mid_run_is_held_reported_and_the_run_ends_cleanly() {
    let _g = isolated();
    let link = scratch("unplug-link").join("ttyDXL");
    let device = SimDevice::start("dynamixel", &link);
    let arm = format!("dynamixel:{}", link.display());
    let (name, dir) = ("unplug", scratch("unplug"));
    let mut pipeline = acrl(&run_args(
        name,
        &dir,
        &["--mode", "realtime", "--steps", "1000", "--arm", &arm, "--set", LOADED_BUS],
    ))
    .stdout(Stdio::null())
    .stderr(Stdio::piped())
    .spawn()
    .unwrap();
    // Pull the plug once the run is well under way.
    let until = Instant::now() + LIMIT;
    while status_tick(name).is_none_or(|t| t < 30) {
        assert!(Instant::now() < until, "the run never reached tick 30");
        if let Some(status) = pipeline.try_wait().unwrap() {
            let mut err = String::new();
            std::io::Read::read_to_string(&mut pipeline.stderr.take().unwrap(), &mut err).unwrap();
            panic!("the run ended ({status}) before the unplug:\n{err}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let end = device.stop();
    assert!(std::fs::symlink_metadata(&link).is_err(), "the device is gone");
    let status = wait_exit(&mut pipeline);
    let mut err = String::new();
    std::io::Read::read_to_string(&mut pipeline.stderr.take().unwrap(), &mut err).unwrap();

    // A clear message, and a non-zero exit: the run did not do what it was asked.
    assert!(!status.success(), "{err}");
    let message = err.lines().find(|l| l.contains("device lost at tick")).unwrap_or_else(|| panic!("{err}"));
    assert!(message.contains(&format!("Dynamixel servo id 1 on {}", link.display())), "{message}");
    let s = summary(&dir);
    let lost = s["device_lost_at_tick"].as_u64().unwrap();
    assert!((30..1000).contains(&lost), "lost at tick {lost}");
    // The loss is found by the tick's read (the tick is never sensed: `lost` ticks ran) or by
    // the write of its action (the tick ran, held: `lost + 1`), whichever transfer the unplug
    // falls before; either way the run ends there.
    let steps = s["steps"].as_u64().unwrap();
    assert!(
        steps == lost || steps == lost + 1,
        "the run ended at tick {steps}, the servo was lost at {lost}"
    );
    assert!(s["device_fault"].as_str().unwrap().contains(link.to_str().unwrap()), "{}", s["device_fault"]);
    assert_eq!(s["devices"]["servo"]["torque_off"], false, "a gone servo cannot be let go");
    assert_eq!(s["interrupted"], false);
    let log = std::fs::read_to_string(dir.join("logs").join("arm.log")).unwrap();
    assert!(log.contains(&format!("holding, the run ends at tick {lost}")), "{log}");
    // Every role finished: the closing sample went round, the recording is complete.
    let rec = read_topics(&dir.join("recording.mcap"), &["joint_state", "action"]).unwrap();
    // Each tick run, and the closing sample.
    assert_eq!(rec["joint_state"].column("theta[0]").unwrap().len() as u64, steps + 1);
    assert_eq!(s["recording"]["dropped"], 0);
    // The servo was left holding its last goal, torque on, until its line went.
    assert_eq!(field(end.last().unwrap(), "torque"), "on");
    assert_eq!(leftovers(), Vec::<String>::new(), "nothing left in shared memory");
}

/// The shipped chain of five servos.
fn chain_config() -> PathBuf {
    repo().join("config/dynamixel_chain.toml")
}

/// The joints of the shipped chain.
fn chain_joints() -> Vec<JointSpec> {
    Config::load(Some(&chain_config()), &[]).unwrap().joints()
}

/// The last lines of a simulated chain: the bus's, then each servo's by id.
fn chain_end(end: &[String]) -> (&str, Vec<&str>) {
    let bus = end.iter().position(|l| l.starts_with("bus at the end:")).expect("the bus's line");
    (&end[bus], end[bus + 1..].iter().map(String::as_str).collect())
}

/// The goals a joint's servo may take, ticks: its limits mapped, rounded inwards.
fn goal_range(j: &JointSpec) -> (f64, f64) {
    let d = Config::paper().devices.dynamixel;
    let (a, b) = (d.tick_of(j.servo, j.arm.theta_min), d.tick_of(j.servo, j.arm.theta_max));
    (a.min(b).ceil(), a.max(b).floor())
}

#[test]
fn a_five_servo_chain_moves_every_joint_with_one_sync_write_a_tick() {
    let _g = isolated();
    let link = scratch("chain-link").join("ttyDXL");
    let device = SimDevice::start_with("dynamixel", &link, &["--ids", "1,2,3,4,5"]);
    let arm = format!("dynamixel:{}", link.display());
    let steps = 100;
    let config = chain_config();
    let config = config.to_str().unwrap();
    let args =
        ["--mode", "realtime", "--steps", "100", "--arm", &arm, "--config", config, "--set", LOADED_BUS];
    let (o, dir) = run("chain", &args);
    let end = device.stop();
    assert!(o.status.success(), "{}", stderr(&o));
    let s = summary(&dir);
    assert_eq!(s["steps"], steps);
    assert_eq!(s["device_fault"], Value::Null);
    let servo = &s["devices"]["servo"];
    let joints = chain_joints();
    let ids: Vec<u64> =
        servo["servos"].as_array().unwrap().iter().map(|v| v["id"].as_u64().unwrap()).collect();
    assert_eq!(ids, [1, 2, 3, 4, 5]);
    assert_eq!(servo["torque_off"], true, "{servo}");

    // One Sync Write a tick (the action's goals, or the hold's) and one to home; one Sync Read
    // a tick of every position, as the simulated line counted them.
    let (bus, servos) = chain_end(&end);
    let sync_writes: u64 = field(bus, "sync_writes").parse().unwrap();
    assert_eq!(sync_writes, steps as u64 + 1, "{bus}");
    assert_eq!(servo["sync_writes"], sync_writes);
    let sync_reads: u64 = field(bus, "sync_reads").parse().unwrap();
    assert_eq!(servo["sync_reads"], sync_reads);
    assert!(sync_reads > steps as u64, "{bus}");

    // Every goal each servo took lies within its joint's limits; every torque is off.
    assert_eq!(servos.len(), 5);
    for (j, line) in joints.iter().zip(&servos) {
        assert_eq!(field(line, "id"), j.servo.id.to_string(), "{line}");
        assert_eq!(field(line, "torque"), "off", "{}: {line}", j.name);
        let (lo, hi) = goal_range(j);
        let (min, max): (f64, f64) =
            (field(line, "goal_min").parse().unwrap(), field(line, "goal_max").parse().unwrap());
        assert!(lo <= min && max <= hi, "{}: goals {min}..{max} outside {lo}..{hi}", j.name);
        assert!(field(line, "goals").parse::<u64>().unwrap() > steps as u64, "{line}");
    }

    // Each applied tick moves every joint where the action sends it (to the nearest tick).
    let rec = read_topics(&dir.join("recording.mcap"), &["joint_state", "action"]).unwrap();
    let hold = rec["action"].column("hold").unwrap();
    let half_tick = std::f64::consts::PI / 4096.0 + 1e-9;
    let held = results(&dir, "arm")["held_ticks"].as_u64().unwrap();
    for (i, j) in joints.iter().enumerate() {
        let theta = rec["joint_state"].column(&format!("theta[{i}]")).unwrap();
        let a = rec["action"].column(&format!("a[{i}]")).unwrap();
        assert!(
            (theta[0] - j.arm.theta_0).abs() <= acrl::devices::HOME_TOLERANCE,
            "{} homed: {}",
            j.name,
            theta[0]
        );
        let joint = acrl_arm::Joint::new(&j.arm);
        let followed = (0..steps)
            .filter(|&k| hold[k] == 0.0 && (theta[k + 1] - joint.command(theta[k], a[k])).abs() <= half_tick)
            .count() as u64;
        assert!(
            followed + held >= steps as u64 * 9 / 10,
            "{}: {followed} ticks followed, {held} held",
            j.name
        );
        assert!(
            theta.iter().all(|t| (j.arm.theta_min - half_tick..=j.arm.theta_max + half_tick).contains(t)),
            "{}",
            j.name
        );
    }
    assert_eq!(leftovers(), Vec::<String>::new(), "nothing left in shared memory");
}

#[test]
fn a_servo_of_the_chain_unplugged_mid_run_is_named_by_its_id() {
    let _g = isolated();
    let link = scratch("chain-unplug-link").join("ttyDXL");
    let unplug = ["--ids", "1,2,3,4,5", "--unplug-id", "3", "--unplug-after", "3"];
    let device = SimDevice::start_with("dynamixel", &link, &unplug);
    let arm = format!("dynamixel:{}", link.display());
    let config = chain_config();
    let config = config.to_str().unwrap();
    let args =
        ["--mode", "realtime", "--steps", "1000", "--arm", &arm, "--config", config, "--set", LOADED_BUS];
    let (o, dir) = run("chain-unplug", &args);
    let end = device.stop();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    let message = err.lines().find(|l| l.contains("device lost at tick")).unwrap_or_else(|| panic!("{err}"));
    assert!(message.contains(&format!("Dynamixel servo id 3 on {}", link.display())), "{message}");
    assert!(message.contains("giving the chain up"), "{message}");
    let s = summary(&dir);
    let lost = s["device_lost_at_tick"].as_u64().unwrap();
    assert!((10..1000).contains(&lost), "lost at tick {lost}");
    assert_eq!(s["steps"], lost, "the tick whose read found it lost was never sensed");
    assert!(s["device_fault"].as_str().unwrap().contains("servo id 3 on"), "{}", s["device_fault"]);
    // The others are let go; the one gone cannot be.
    let torque_off: Vec<bool> = s["devices"]["servo"]["servos"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v["torque_off"].as_bool().unwrap())
        .collect();
    assert_eq!(torque_off, [true, true, false, true, true]);
    assert_eq!(s["interrupted"], false);
    // Every role finished: the closing sample went round, the recording is complete.
    let rec = read_topics(&dir.join("recording.mcap"), &["joint_state"]).unwrap();
    assert!(rec["joint_state"].complete, "the recording is finished");
    assert_eq!(rec["joint_state"].column("theta[4]").unwrap().len() as u64, lost + 1);
    assert_eq!(s["recording"]["dropped"], 0);
    let (_, servos) = chain_end(&end);
    let state: Vec<(&str, &str)> =
        servos.iter().map(|l| (field(l, "torque"), field(l, "answering"))).collect();
    assert_eq!(state, [("off", "yes"), ("off", "yes"), ("on", "no"), ("off", "yes"), ("off", "yes")]);
    assert_eq!(leftovers(), Vec::<String>::new(), "nothing left in shared memory");
}

#[test]
fn bad_or_missing_devices_are_refused_before_anything_starts() {
    let _g = isolated();
    let (o, _) = run("bad-arm", &["--arm", "nao"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("--arm") && stderr(&o).contains("nao"), "{}", stderr(&o));
    let (o, _) = run("bad-emg", &["--emg", "bluetooth:x"]);
    assert!(stderr(&o).contains("--emg") && stderr(&o).contains("bluetooth:x"), "{}", stderr(&o));
    let started = Instant::now();
    let missing = scratch("missing").join("ttyUSB9");
    let (o, dir) = run("missing", &["--arm", &format!("dynamixel:{}", missing.display())]);
    assert!(!o.status.success());
    let want = format!("devices.arm: {}: no such serial device", missing.display());
    assert!(stderr(&o).contains(&want), "{}", stderr(&o));
    assert!(!dir.join("logs").exists(), "no process was started");
    let (o, _) = run("lockstep-myo", &["--mode", "lockstep", "--emg", "myo:/dev/null"]);
    assert!(stderr(&o).contains("needs run.mode = \"realtime\""), "{}", stderr(&o));
    assert!(started.elapsed() < Duration::from_secs(5), "refused at once");
    assert_eq!(leftovers(), Vec::<String>::new());
}

//! The multi-process pipeline (`acrl run`): every role in its own process over iceoryx2,
//! reproducing the in-process experiment to the bit in lockstep, on time in realtime, and
//! well-behaved on bad input, leaving nothing in shared memory.

use crate::common;

use acrl::experiment::trial::Trial;
use acrl::record::read_topics;
use acrl_reward::{RewardParts, RewardSource};
use acrl_shared::Config;
use common::{
    PROGRESS_LIMIT, TimerProbe, acrl, isolated, leftovers, live_nodes, misses_allowed, scratch, status_tick,
    stderr, summary, wait_for, wait_status,
};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Output, Stdio};
use std::time::Duration;

fn run(name: &str, args: &[&str]) -> (Output, PathBuf) {
    let out = scratch(name);
    let mut all = vec!["run", "--quiet", "--name", name, "--out", out.to_str().unwrap()];
    all.extend_from_slice(args);
    (acrl(&all).output().unwrap(), out)
}

/// The in-process experiment's trial for the same seed and condition.
fn in_process(
    source: RewardSource,
    seed: u64,
    steps: u64,
) -> (Vec<acrl::experiment::trial::TickRecord>, Value) {
    in_process_with(&Config::paper(), source, seed, steps)
}

/// The in-process experiment's trial under `cfg`.
fn in_process_with(
    cfg: &Config,
    source: RewardSource,
    seed: u64,
    steps: u64,
) -> (Vec<acrl::experiment::trial::TickRecord>, Value) {
    let mut trial = Trial::new(cfg, source, seed, steps);
    let ticks: Vec<_> = (0..steps).map(|_| trial.step()).collect();
    let o = trial.outcome();
    let v = serde_json::json!({
        "mae_all": o.mae.mae_all, "mae_last10k": o.mae.mae_last10k, "mae_last5k": o.mae.mae_last5k,
        "learner_digest": o.learner_digest,
    });
    (ticks, v)
}

fn assert_same_as_experiment(dir: &Path, s: &Value, source: RewardSource, seed: u64, steps: u64) {
    assert_same_as_experiment_with(&Config::paper(), dir, s, source, seed, steps);
}

fn assert_same_as_experiment_with(
    cfg: &Config,
    dir: &Path,
    s: &Value,
    source: RewardSource,
    seed: u64,
    steps: u64,
) {
    let (ticks, expected) = in_process_with(cfg, source, seed, steps);
    for key in ["mae_all", "mae_last10k", "mae_last5k", "learner_digest"] {
        assert_eq!(s[key], expected[key], "{key} differs from the in-process trial");
    }
    let rec = read_topics(&dir.join("recording.mcap"), &["joint_state", "action", "reward"]).unwrap();
    let joints = cfg.joint_count();
    // The whole arm's reward of each recorded tick: the mean of its joints'.
    let totals: Vec<Vec<f64>> =
        (0..joints).map(|j| rec["reward"].column(&format!("total[{j}]")).unwrap()).collect();
    let reward: Vec<f64> = (0..totals[0].len())
        .map(|k| {
            let parts: Vec<RewardParts> =
                totals.iter().map(|t| RewardParts { total: t[k], env: 0.0, human: 0.0 }).collect();
            RewardParts::mean_of(&parts).total
        })
        .collect();
    for j in 0..joints {
        let theta = rec["joint_state"].column(&format!("theta[{j}]")).unwrap();
        let a = rec["action"].column(&format!("a[{j}]")).unwrap();
        let mu = rec["action"].column(&format!("mu[{j}]")).unwrap();
        let h = rec["action"].column(&format!("h[{j}]")).unwrap();
        assert_eq!(theta.len() as u64, steps + 1, "every tick and the closing sample");
        assert_eq!(a.len() as u64, steps);
        for (k, t) in ticks.iter().enumerate() {
            assert_eq!(theta[k].to_bits(), t.theta[j].to_bits(), "angle of joint {j}, tick {k}");
            assert_eq!(a[k].to_bits(), t.a[j].to_bits(), "action of joint {j}, tick {k}");
            assert_eq!(mu[k].to_bits(), t.mu[j].to_bits(), "mu of joint {j}, tick {k}");
            let h_k = t.h.map_or(0.0, |h| h[j]);
            assert_eq!(h[k].to_bits(), h_k.to_bits(), "H's prediction of joint {j}, tick {k}");
        }
    }
    for (k, t) in ticks.iter().enumerate() {
        assert_eq!(reward[k].to_bits(), t.reward.to_bits(), "reward of tick {k}");
    }
}

#[test]
fn lockstep_runs_of_two_and_of_three_joints_are_their_in_process_experiment_to_the_bit() {
    let _g = isolated();
    // The two joints also with a teacher per joint, each pressing for its own.
    let runs = [
        ("twojoints", "two_joints.toml", None),
        ("twoteachers", "two_joints.toml", Some("feedback.scope=joint")),
        ("threelink", "three_link.toml", None),
    ];
    for (name, config, set) in runs {
        let file = common::repo().join("config").join(config);
        let mut args = vec!["--steps", "5000", "--seed", "2", "--config", file.to_str().unwrap()];
        args.extend(set.iter().flat_map(|s| ["--set", s]));
        let (o, dir) = run(name, &args);
        assert!(o.status.success(), "{config}: {}", stderr(&o));
        let s = summary(&dir);
        let sets: Vec<String> = set.iter().map(|s| s.to_string()).collect();
        let cfg = Config::load(Some(&file), &sets).unwrap();
        assert_same_as_experiment_with(&cfg, &dir, &s, RewardSource::FixedPlusHuman, 2, 5000);
        let names: Vec<&str> =
            s["joints"].as_array().unwrap().iter().map(|j| j["name"].as_str().unwrap()).collect();
        let want: Vec<String> = cfg.joints().iter().map(|j| j.name.clone()).collect();
        assert_eq!(names, want, "{config}: each joint's MAEs in the summary");
        let rec = read_topics(&dir.join("recording.mcap"), &["feedback"]).unwrap();
        let (kind, joint) =
            (rec["feedback"].column_u64("kind").unwrap(), rec["feedback"].column_u64("joint").unwrap());
        let pressed: std::collections::BTreeSet<u64> = (0..kind.len())
            .filter(|&i| kind[i] == u64::from(acrl_shared::messages::HumanFeedback::PRESS))
            .map(|i| joint[i])
            .collect();
        let every = u64::from(acrl_shared::messages::ALL_JOINTS);
        let expected = if set.is_some() { vec![0, 1] } else { vec![every] };
        assert_eq!(pressed.into_iter().collect::<Vec<_>>(), expected, "{name}: the joints pressed for");
        assert_eq!(s["recording"]["dropped"], 0);
    }
    // `--arm sim:three_link` alone takes the arm's own three joints.
    let (o, dir) = run("threelinkflag", &["--steps", "500", "--arm", "sim:three_link"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(summary(&dir)["joints"].as_array().unwrap().len(), 3);
    assert_eq!(leftovers(), Vec::<String>::new());
}

#[test]
fn a_lockstep_run_is_the_in_process_experiment_to_the_bit() {
    let _g = isolated();
    let (o, dir) = run("determinism", &["--mode", "lockstep", "--steps", "40000", "--seed", "3"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s = summary(&dir);
    assert_eq!(s["steps"], 40000);
    assert_eq!(s["mode"], "lockstep");
    assert_eq!(s["reward"], "fixed+human", "the default condition");
    // Every role in its own process.
    let procs = s["processes"].as_array().unwrap();
    let mut roles: Vec<&str> = procs.iter().map(|p| p["role"].as_str().unwrap()).collect();
    roles.sort();
    assert_eq!(roles, ["arm", "emg", "features", "feedback", "learner", "record", "reward"]);
    let mut pids: Vec<u64> = procs.iter().map(|p| p["pid"].as_u64().unwrap()).collect();
    pids.sort();
    pids.dedup();
    assert_eq!(pids.len(), 7, "distinct pids");
    assert_same_as_experiment(&dir, &s, RewardSource::FixedPlusHuman, 3, 40_000);
    // The recorder lost nothing and every hop was measured.
    assert_eq!(s["recording"]["dropped"], 0);
    assert_eq!(s["recording"]["messages"]["action"], 40000);
    assert_eq!(s["recording"]["messages"]["features"], 40000);
    for hop in [
        "sense_to_act",
        "joint_state-features",
        "emg-features",
        "features-learner",
        "reward-learner",
        "action-arm",
    ] {
        assert!(s["latency_ns"][hop]["count"].as_u64().unwrap() >= 40000, "{hop}");
        assert!(dir.join("latency").join(format!("{hop}.hgrm")).exists(), "{hop}.hgrm");
    }
    assert!(dir.join("config.toml").exists());
    assert_eq!(leftovers(), Vec::<String>::new(), "nothing left in shared memory");

    let (o, dir) = run(
        "determinism-rel",
        &["--mode", "lockstep", "--steps", "6000", "--seed", "8", "--reward", "relative"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert_same_as_experiment(&dir, &summary(&dir), RewardSource::Relative, 8, 6000);
    assert_eq!(leftovers(), Vec::<String>::new());
}

#[test]
fn window_credit_and_shaping_in_lockstep_are_the_in_process_experiment_to_the_bit() {
    let _g = isolated();
    let (steps, seed) = (4000u64, 9u64);
    let trace = in_process(RewardSource::FixedPlusHuman, seed, steps).1;
    for credit in ["window", "shaping"] {
        let set = format!("learner.human_credit={credit}");
        let args = ["--mode", "lockstep", "--steps", "4000", "--seed", "9", "--set", &set];
        let (o, dir) = run(&format!("{credit}-credit"), &args);
        assert!(o.status.success(), "{}", stderr(&o));
        let s = summary(&dir);
        let cfg = Config::load(None, std::slice::from_ref(&set)).unwrap();
        assert_same_as_experiment_with(&cfg, &dir, &s, RewardSource::FixedPlusHuman, seed, steps);
        // The presses were not in the reward as the paper's trace: what was learned differs.
        assert_ne!(s["learner_digest"], trace["learner_digest"], "{credit}");
        // The reward's human part is each tick's raw presses: 0 wherever none came.
        let rec = read_topics(&dir.join("recording.mcap"), &["reward"]).unwrap();
        let human = rec["reward"].column("human[0]").unwrap();
        let presses = rec["reward"].column_u64("presses").unwrap();
        assert!(presses.iter().sum::<u64>() > 20, "the teacher pressed");
        for (k, (h, n)) in human.iter().zip(&presses).enumerate() {
            assert!(*n > 0 || *h == 0.0, "{credit}: tick {k}: human {h} without a press");
        }
    }
    assert_eq!(leftovers(), Vec::<String>::new());
}

/// Each feedback option in lockstep gives the in-process experiment to the bit.
mod every_feedback_option_in_lockstep_is_the_in_process_experiment_to_the_bit {
    crate::common::each_feedback_option!(super::lockstep_is_in_process);
}

fn lockstep_is_in_process(source: &str, sets: &[&str], label: &str) {
    let _g = isolated();
    let (steps, seed) = (4000u64, 11u64);
    let mut args = vec!["--mode", "lockstep", "--steps", "4000", "--seed", "11"];
    args.extend(common::option_args(source, sets));
    let (o, dir) = run(&format!("options-{label}"), &args);
    assert!(o.status.success(), "{sets:?}: {}", stderr(&o));
    let s = summary(&dir);
    let overrides: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let cfg = Config::load(None, &overrides).unwrap();
    let source: RewardSource = source.parse().unwrap();
    assert_same_as_experiment_with(&cfg, &dir, &s, source, seed, steps);
    // H's prediction is published where it is learned.
    let h = read_topics(&dir.join("recording.mcap"), &["action"]).unwrap()["action"].column("h[0]").unwrap();
    assert_eq!(h.iter().any(|&v| v != 0.0), cfg.learner.learns_model(), "{sets:?}");
    assert_eq!(leftovers(), Vec::<String>::new());
}

#[test]
fn a_realtime_run_at_33_hz_keeps_its_deadlines_as_the_machine_allows() {
    let _g = isolated();
    // A thread that wakes as the run's clock does, beside it: a tick's path is three hops, so
    // a wake-up later than a third of the deadline may cost the run its deadline.
    let probe = TimerProbe::start(Duration::from_millis(30), Duration::from_millis(10));
    let (o, dir) = run("realtime", &["--mode", "realtime", "--rate", "33", "--steps", "330"]);
    let machine = probe.stop();
    assert!(o.status.success(), "{}", stderr(&o));
    let s = summary(&dir);
    assert_eq!(s["steps"], 330);
    let misses = s["deadline_misses"].as_u64().unwrap();
    let latency = serde_json::to_string_pretty(&s["latency_ns"]).unwrap();
    eprintln!("deadline misses {misses}; the machine's own timer: {machine:?}");
    assert!(misses <= misses_allowed(&machine, 330), "{misses} misses, the machine {machine:?}: {latency}");
    assert_eq!(s["deadline_ns"], 30_000_000);
    let sps = s["steps_per_second"].as_f64().unwrap();
    assert!((30.0..36.0).contains(&sps), "ticks at 33 Hz: {sps}");
    // A tick's work is far inside its deadline: the median sense-to-act is a tenth of it.
    assert!(s["latency_ns"]["sense_to_act"]["p50"].as_u64().unwrap() < 3_000_000, "{latency}");
    assert_eq!(leftovers(), Vec::<String>::new());
}

#[test]
fn an_unknown_run_name_is_refused_clearly() {
    let _g = isolated();
    let out = acrl(&["learner", "--run", "no-such-run"]).output().unwrap();
    assert!(!out.status.success());
    assert!(stderr(&out).contains("no run named 'no-such-run' is running"), "{}", stderr(&out));
    let out = acrl(&["status", "--run", "no-such-run"]).output().unwrap();
    assert!(stderr(&out).contains("no run named 'no-such-run' is running"), "{}", stderr(&out));
    assert_eq!(leftovers(), Vec::<String>::new(), "asking leaves nothing in shared memory");
    let out = acrl(&["run", "--name", "bad/name", "--steps", "10"]).output().unwrap();
    assert_eq!(out.status.code(), Some(1), "a run that failed");
    assert!(stderr(&out).contains("run name 'bad/name'"), "{}", stderr(&out));
}

#[test]
fn a_service_with_another_payload_layout_is_reported_as_a_stale_build() {
    use iceoryx2::prelude::*;
    let _g = isolated();
    {
        // A process of "another build": the same service name with another payload type.
        set_log_level(LogLevel::Error);
        let node = NodeBuilder::new().config(&common::domain().config()).create::<ipc::Service>().unwrap();
        let name: ServiceName = "acrl/stale/joint_state".try_into().unwrap();
        let _svc = node.service_builder(&name).publish_subscribe::<u64>().open_or_create().unwrap();
        let (o, _) = run("stale", &["--steps", "100"]);
        assert_eq!(o.status.code(), Some(1), "a failed run: {}", stderr(&o));
        let err = stderr(&o);
        assert!(err.contains("another payload layout") && err.contains("acrl/stale/joint_state"), "{err}");
    }
    // The failed run cleaned up after itself; this test's own node is gone too.
    acrl::pipeline::ipc::remove_idle_iceoryx2_files_in(&common::domain().config());
    assert_eq!(leftovers(), Vec::<String>::new());
}

#[test]
fn shared_memory_of_a_killed_run_is_cleaned_at_the_next_start() {
    use std::os::unix::process::CommandExt;
    let _g = isolated();
    let dir = scratch("killed");
    let mut child =
        acrl(&["run", "--quiet", "--name", "killed", "--steps", "2000000", "--out", dir.to_str().unwrap()])
            .process_group(0)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
    // Running: the supervisor and its seven roles are live iceoryx2 nodes.
    let running = wait_for(Duration::from_secs(30), || live_nodes("acrl/killed/").len() == 8);
    assert!(running, "the run started");
    // kill -9 the whole run: supervisor and every role.
    common::kill_run_group(&mut child);
    assert!(!leftovers().is_empty(), "a killed run leaves shared memory behind");
    let (o, dir) = run("killed", &["--steps", "500"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("removed the shared memory"), "{}", stderr(&o));
    assert_eq!(summary(&dir)["steps"], 500);
    assert_eq!(leftovers(), Vec::<String>::new());
}

#[test]
fn two_runs_under_different_names_do_not_cross() {
    let _g = isolated();
    let start = |name: &str, seed: &str| {
        let dir = scratch(name);
        let child = acrl(&[
            "run",
            "--quiet",
            "--name",
            name,
            "--steps",
            "5000",
            "--seed",
            seed,
            "--out",
            dir.to_str().unwrap(),
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
        (child, dir)
    };
    let (a, dir_a) = start("twin-a", "5");
    let (b, dir_b) = start("twin-b", "6");
    let (oa, ob) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
    assert!(oa.status.success(), "{}", stderr(&oa));
    assert!(ob.status.success(), "{}", stderr(&ob));
    let (sa, sb) = (summary(&dir_a), summary(&dir_b));
    assert_eq!(sa["learner_digest"], in_process(RewardSource::FixedPlusHuman, 5, 5000).1["learner_digest"]);
    assert_eq!(sb["learner_digest"], in_process(RewardSource::FixedPlusHuman, 6, 5000).1["learner_digest"]);
    assert_eq!(leftovers(), Vec::<String>::new());
}

#[test]
fn a_second_run_with_a_running_name_is_refused() {
    let _g = isolated();
    let dir = scratch("busy");
    let mut first = acrl(&[
        "run",
        "--quiet",
        "--name",
        "busy",
        "--mode",
        "realtime",
        "--steps",
        "100000",
        "--out",
        dir.to_str().unwrap(),
    ])
    .stdout(Stdio::null())
    .stderr(Stdio::null())
    .spawn()
    .unwrap();
    assert!(wait_for(Duration::from_secs(30), || std::fs::read_to_string(dir.join("logs").join("arm.log"))
        .is_ok()));
    let (o, _) = run("busy-again", &["--steps", "10"]);
    assert!(o.status.success(), "another name runs alongside: {}", stderr(&o));
    let out = acrl(&[
        "run",
        "--quiet",
        "--name",
        "busy",
        "--steps",
        "10",
        "--out",
        scratch("busy-2").to_str().unwrap(),
    ])
    .output()
    .unwrap();
    assert!(!out.status.success());
    assert!(stderr(&out).contains("a run named 'busy' is already running"), "{}", stderr(&out));
    // The first run went on through both: it is still there to be stopped.
    let stopped = acrl(&["stop", "--run", "busy"]).output().unwrap();
    assert!(stopped.status.success(), "{}", stderr(&stopped));
    assert_eq!(first.wait().unwrap().code(), Some(130));
    assert_eq!(leftovers(), Vec::<String>::new());
}

/// Starts a long lockstep run in its own process group (as a shell starts a command).
fn start_long_run(name: &str) -> (std::process::Child, PathBuf) {
    use std::os::unix::process::CommandExt;
    let dir = scratch(name);
    let child =
        acrl(&["run", "--quiet", "--name", name, "--steps", "2000000", "--out", dir.to_str().unwrap()])
            .process_group(0)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
    (child, dir)
}

/// A terminal's Ctrl-C: SIGINT to the whole foreground process group.
fn ctrl_c(child: &std::process::Child) {
    let pgid = rustix::process::Pid::from_raw(child.id() as i32).unwrap();
    rustix::process::kill_process_group(pgid, rustix::process::Signal::INT).unwrap();
}

#[test]
fn ctrl_c_and_sigterm_stop_every_role_and_keep_what_the_run_did() {
    let _g = isolated();
    let (child, dir) = start_long_run("ctrl-c");
    let ticking = wait_status(PROGRESS_LIMIT, || status_tick("ctrl-c").is_some_and(|t| t > 2000));
    assert!(ticking, "the run started ticking");
    ctrl_c(&child);
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(130), "the shell's code for an interrupt: {}", stderr(&o));
    assert!(stderr(&o).contains("interrupted"), "{}", stderr(&o));
    let s = summary(&dir);
    assert_eq!(s["interrupted"], true);
    let steps = s["steps"].as_u64().unwrap();
    assert!(steps > 2000 && steps < 2_000_000, "partial: {steps} steps");
    // The recording is finished (a summary section) and holds every tick the arm completed.
    let topics = read_topics(&dir.join("recording.mcap"), &["joint_state", "action"]).unwrap();
    assert!(topics["joint_state"].complete, "the recorder finished the file");
    let recorded = topics["action"].messages.len() as u64;
    assert!(recorded + 1 >= steps && recorded <= steps + 1, "{recorded} actions for {steps} steps");
    assert_eq!(s["recording"]["dropped"], 0);
    assert_eq!(leftovers(), Vec::<String>::new(), "nothing left in shared memory");

    // Ctrl-C while the roles are still starting is an interrupt too, not a failed start.
    let (child, dir) = start_long_run("ctrl-c-early");
    let up = wait_for(Duration::from_secs(30), || live_nodes("acrl/ctrl-c-early/").len() >= 4);
    assert!(up, "the roles are starting");
    ctrl_c(&child);
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(130), "{}", stderr(&o));
    assert_eq!(summary(&dir)["interrupted"], true);
    assert_eq!(leftovers(), Vec::<String>::new(), "nothing left in shared memory");

    // SIGTERM to `acrl run` alone (as `kill` or a service manager sends it) stops the run the
    // same way, with the shell's code for SIGTERM.
    let (child, dir) = start_long_run("sigterm");
    let ticking = wait_status(PROGRESS_LIMIT, || status_tick("sigterm").is_some_and(|t| t > 1000));
    assert!(ticking, "the run started ticking");
    common::signal(child.id(), rustix::process::Signal::TERM);
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(143), "the shell's code for SIGTERM: {}", stderr(&o));
    let s = summary(&dir);
    assert_eq!(s["interrupted"], true);
    assert!(read_topics(&dir.join("recording.mcap"), &["joint_state"]).unwrap()["joint_state"].complete);
    assert_eq!(leftovers(), Vec::<String>::new(), "nothing left in shared memory");
}

#[test]
fn a_status_query_while_a_run_starts_does_not_take_its_name() {
    use iceoryx2::prelude::*;
    let _g = isolated();
    let name = "asked";
    let dir = scratch(name);
    // `acrl status` and `acrl swap` have a node of their own under the run's name while they ask.
    let cfg = common::domain().config();
    let asking = NodeBuilder::new()
        .config(&cfg)
        .name(&NodeName::new(&format!("acrl/{name}/cli-1")).unwrap())
        .create::<acrl::pipeline::ipc::Svc>()
        .unwrap();
    let out = acrl(&["run", "--quiet", "--name", name, "--steps", "300", "--out", dir.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(summary(&dir)["steps"], 300);
    drop(asking);
    // The run cleaned up while the query's node was there; now the domain is idle.
    assert!(acrl::pipeline::ipc::remove_idle_iceoryx2_files_in(&cfg));
    assert_eq!(leftovers(), Vec::<String>::new());
}

//! Processes of the user's own in a run (`exec:`): through the Python package
//! `python/acrl_node` on iceoryx2's Python binding, whose payloads match this build's to the
//! byte, and in Rust on the role runtime (`node/examples/reward_node.rs`). A source of the built-in
//! formula gives the built-in source's lockstep result to the bit, and a Python source swapped
//! in mid-run and killed twice leaves every tick exactly one reward.
//!
//! The tests make their own Python environment (a virtual environment under the target
//! folder, from `python/requirements.txt`) and run the package from the repository.

use crate::common;

use acrl::record::read_topics;
use acrl_reward::RewardSource;
use acrl_shared::Config;
use acrl_shared::messages::{Action, Reward};
use common::{
    PROGRESS_LIMIT, Progress, acrl, isolated, leftovers, live_nodes, process_alive, python, repo, signal,
    status_tick, stderr, summary, wait_for, wait_past, wait_status, with_longer_runs,
};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

/// `exec:` with the tests' interpreter running `script` from the repository's examples.
fn exec_source(script: &str) -> String {
    let path = repo().join("examples").join("python").join(script);
    format!("exec:{} {}", python().display(), path.display())
}

/// `acrl` with the package of the repository on the Python path.
fn acrl_py(args: &[&str]) -> Command {
    let mut c = acrl(args);
    c.env("PYTHONPATH", repo().join("python"));
    c
}

fn start(name: &str, dir: &Path, args: &[&str]) -> Child {
    let mut all = vec!["run", "--quiet", "--name", name, "--out", dir.to_str().unwrap()];
    all.extend_from_slice(args);
    acrl_py(&all).stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap()
}

/// The in-process trial of `source`: what a lockstep run of `steps` ticks with `seed` gives.
fn in_process(source: RewardSource, seed: u64, steps: u64) -> acrl::experiment::trial::TrialOutcome {
    in_process_with(&Config::paper(), source, seed, steps)
}

/// The same under `cfg`.
fn in_process_with(
    cfg: &Config,
    source: RewardSource,
    seed: u64,
    steps: u64,
) -> acrl::experiment::trial::TrialOutcome {
    common::in_process_outcome(cfg, source, seed, steps)
}

/// The pids of the run's `role` processes that run Python.
fn python_processes(name: &str, role: &str) -> Vec<u32> {
    live_nodes(&format!("acrl/{name}/{role}"))
        .into_iter()
        .map(|(_, pid)| pid)
        .filter(|pid| {
            std::fs::read(format!("/proc/{pid}/cmdline"))
                .is_ok_and(|c| String::from_utf8_lossy(&c).contains("python"))
        })
        .collect()
}

/// Once run `name` (process `run`) is past tick `mark` with a Python process as its `role`,
/// that process; `None` if the run ended first.
fn python_node_past(run: &mut Child, name: &str, role: &str, mark: u64) -> Option<u32> {
    let started = wait_for(PROGRESS_LIMIT, || {
        !python_processes(name, role).is_empty() || run.try_wait().ok().flatten().is_some()
    });
    assert!(started, "a Python {role} process runs");
    match wait_past(run, name, mark) {
        Progress::Past => {}
        Progress::Ended => return None,
        Progress::Late => panic!("the run was not past tick {mark} in time"),
    }
    Some(*python_processes(name, role).first().unwrap_or_else(|| panic!("a Python {role} process")))
}

/// The pids of the run's reward processes that run Python.
fn python_rewards(name: &str) -> Vec<u32> {
    python_processes(name, "reward")
}

#[test]
fn the_python_payloads_and_service_settings_match_this_build() {
    let layouts = acrl(&["layouts"]).output().unwrap();
    assert!(layouts.status.success(), "{}", stderr(&layouts));
    let mut check = Command::new(python())
        .args(["-m", "acrl_node.layouts"])
        .env("PYTHONPATH", repo().join("python"))
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    use std::io::Write;
    check.stdin.take().unwrap().write_all(&layouts.stdout).unwrap();
    let out = check.wait_with_output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    // The comparison sees a difference when there is one.
    let text = String::from_utf8(layouts.stdout).unwrap();
    let changed = text.replacen("\"acrl::Reward.v3\"", "\"acrl::Reward.v9\"", 1);
    let mut check = Command::new(python())
        .args(["-m", "acrl_node.layouts"])
        .env("PYTHONPATH", repo().join("python"))
        .stdin(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    check.stdin.take().unwrap().write_all(changed.as_bytes()).unwrap();
    let out = check.wait_with_output().unwrap();
    assert!(!out.status.success());
    assert!(stderr(&out).contains("Reward: type name"), "{}", stderr(&out));
}

#[test]
fn a_python_relative_source_gives_the_built_in_relative_result_to_the_bit() {
    let _g = isolated();
    let (name, steps, seed) = ("pyrelative", 4000u64, 3u64);
    let dir = common::scratch(name);
    let source = exec_source("relative_reward.py");
    let args = ["--mode", "lockstep", "--steps", "4000", "--seed", "3", "--reward", &source];
    let out = start(name, &dir, &args).wait_with_output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let s = summary(&dir);
    let o = in_process(RewardSource::Relative, seed, steps);
    assert_eq!(s["steps"], steps);
    assert_eq!(s["learner_digest"], o.learner_digest, "{s}");
    assert_eq!(s["mae_all"].as_f64().unwrap().to_bits(), o.mae.mae_all.to_bits());
    // Its hops are in the summary and its rewards in the recording, like a built-in source's.
    assert_eq!(s["latency_ns"]["joint_state-reward"]["count"], steps + 1, "{s}");
    assert!(dir.join("latency").join("joint_state-reward.hgrm").exists());
    let rec = read_topics(&dir.join("recording.mcap"), &["reward"]).unwrap();
    let sources = rec["reward"].column_u64("source").unwrap();
    assert_eq!(sources.len() as u64, steps);
    assert!(sources.iter().all(|&c| c == u64::from(Reward::EXTERNAL_SOURCE)));
    assert_eq!(leftovers(), Vec::<String>::new());
}

#[test]
fn a_python_relative_source_of_two_joints_gives_the_built_in_result_to_the_bit() {
    let _g = isolated();
    let (name, steps, seed) = ("pyrelative2", 4000u64, 3u64);
    let dir = common::scratch(name);
    let source = exec_source("relative_reward.py");
    let config = repo().join("config").join("two_joints.toml");
    let args = ["--steps", "4000", "--seed", "3", "--reward", &source, "--config", config.to_str().unwrap()];
    let out = start(name, &dir, &args).wait_with_output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let s = summary(&dir);
    let cfg = Config::load(Some(&config), &[]).unwrap();
    let o = in_process_with(&cfg, RewardSource::Relative, seed, steps);
    assert_eq!(s["learner_digest"], o.learner_digest, "{s}");
    assert_eq!(s["joints"].as_array().unwrap().len(), 2, "{s}");
    let rec = read_topics(&dir.join("recording.mcap"), &["reward"]).unwrap();
    let wrist = rec["reward"].column("total[1]").unwrap();
    assert_eq!(wrist.len() as u64, steps, "a reward of the wrist every tick");
    assert_eq!(leftovers(), Vec::<String>::new());
}

#[test]
fn the_rust_example_node_gives_the_built_in_relative_result_to_the_bit() {
    let _g = isolated();
    let (name, steps, seed) = ("rsrelative", 4000u64, 3u64);
    let dir = common::scratch(name);
    // `cargo test` builds the examples beside the binaries.
    let exe = PathBuf::from(env!("CARGO_BIN_EXE_acrl")).with_file_name("examples").join("reward_node");
    assert!(exe.exists(), "{} is built", exe.display());
    let source = format!("exec:{}", exe.display());
    let args = ["--mode", "lockstep", "--steps", "4000", "--seed", "3", "--reward", &source];
    let out = start(name, &dir, &args).wait_with_output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let s = summary(&dir);
    assert_eq!(s["learner_digest"], in_process(RewardSource::Relative, seed, steps).learner_digest, "{s}");
    assert_eq!(leftovers(), Vec::<String>::new());
}

#[test]
fn a_python_reward_swapped_in_and_killed_twice_leaves_every_tick_one_reward() {
    let _g = isolated();
    let name = "pyswap";
    let dir = common::scratch(name);
    // Longer than the test needs, however slowly the Python processes start: the built-in source
    // goes on at full speed until the swap completes. The run is stopped with Ctrl-C below.
    let run = start(name, &dir, &["--mode", "lockstep", "--steps", "2000000", "--seed", "4"]);
    assert!(wait_status(PROGRESS_LIMIT, || status_tick(name).is_some_and(|t| t > 2000)), "the run ticks");
    let swap =
        acrl_py(&["swap", "--run", name, "reward", &exec_source("presses_reward.py")]).output().unwrap();
    assert!(swap.status.success(), "{}", stderr(&swap));
    for kill in 0..2 {
        let mut victim = None;
        let found = wait_for(PROGRESS_LIMIT, || {
            victim = python_rewards(name).first().copied();
            victim.is_some()
        });
        if !found {
            common::fail(run, &dir, &format!("no Python reward process ran (kill {kill})"));
        }
        // The first dies as soon as it is there, most likely before the swap completes; the
        // second once it delivers: the built-in process it replaces is gone, and the run,
        // which waits for its rewards, goes on.
        if kill == 1 {
            let alone = wait_for(Duration::from_secs(30), || {
                let python = python_rewards(name);
                live_nodes(&format!("acrl/{name}/reward")).iter().all(|(_, pid)| python.contains(pid))
            });
            if !alone {
                common::fail(run, &dir, "the swap did not complete");
            }
            let at = status_tick(name).unwrap_or(0);
            if !wait_status(PROGRESS_LIMIT, || status_tick(name).is_some_and(|t| t > at + 1000)) {
                common::fail(run, &dir, "the run did not go on with the Python reward");
            }
        }
        let pid = victim.unwrap();
        signal(pid, rustix::process::Signal::KILL);
        assert!(wait_for(Duration::from_secs(5), || !process_alive(pid)), "the Python process died");
    }
    // The restarted Python process delivers and the run goes on; then Ctrl-C ends it.
    let at = status_tick(name).unwrap_or(0);
    assert!(wait_status(PROGRESS_LIMIT, || status_tick(name).is_some_and(|t| t > at + 1000)));
    signal(run.id(), rustix::process::Signal::INT);
    let out = run.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(130), "{}", stderr(&out));
    let s = summary(&dir);
    let steps = s["steps"].as_u64().unwrap();
    assert!(steps > at + 1000, "{s}");
    let reward = s["processes"].as_array().unwrap().iter().find(|p| p["role"] == "reward").unwrap().clone();
    assert_eq!(reward["restarts"], 2, "{reward}");
    // Every tick has one action, and every update but the first tick's had its reward.
    let rec = read_topics(&dir.join("recording.mcap"), &["action"]).unwrap();
    let seq = rec["action"].column_u64("seq").unwrap();
    // Ctrl-C stops the recorder with the others, so its last few ticks may be missing; every
    // tick through the kills and the 1,000 after them is there.
    let n = seq.len() as u64;
    assert!(n > at + 1000 && n <= steps + 1, "{n} actions recorded of {steps} ticks");
    assert!(seq.iter().enumerate().all(|(k, &q)| q == k as u64), "one action per tick, in order");
    let update = rec["action"].column_u64("update").unwrap();
    let skipped: Vec<u64> =
        seq.iter().zip(&update).filter(|(_, u)| **u == u64::from(Action::SKIPPED)).map(|(k, _)| *k).collect();
    assert_eq!(skipped, Vec::<u64>::new(), "ticks whose update had no reward");
    // The rewards come from the built-in source, then from the Python one's three processes,
    // never going back to an older one.
    let generation = rec["action"].column_u64("reward_generation").unwrap();
    assert!(generation.windows(2).all(|w| w[0] <= w[1]), "a tick took an older generation's reward");
    let source = rec["action"].column_u64("reward_source").unwrap();
    let external = u64::from(Reward::EXTERNAL_SOURCE);
    let first_external = source.iter().position(|&c| c == external).expect("Python rewards were used");
    assert!(source[first_external..].iter().all(|&c| c == external), "back to the built-in source");
    assert_eq!(generation.last(), Some(&3), "the swap and two restarts");
    assert_eq!(leftovers(), Vec::<String>::new());
}

#[test]
fn a_python_reward_of_nan_skips_those_updates_and_is_named() {
    let _g = isolated();
    let (name, steps) = ("pynan", 3000u64);
    let dir = common::scratch(name);
    std::fs::create_dir_all(&dir).unwrap();
    let script = dir.join("nan_reward.py");
    std::fs::write(
        &script,
        "from acrl_node import reward\n\
         def broken(js, presses):\n    \
             return float('nan') if 1000 <= js.header.seq < 1100 else 1.0\n\
         reward.serve(broken)\n",
    )
    .unwrap();
    let source = format!("exec:{} {}", python().display(), script.display());
    let out = start(name, &dir, &["--steps", "3000", "--reward", &source]).wait_with_output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let learner: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("results").join("learner.json")).unwrap())
            .unwrap();
    assert_eq!(learner["non_finite_rewards"], 100, "{learner}");
    assert_eq!(learner["skipped_updates"], 100, "{learner}");
    let log = std::fs::read_to_string(dir.join("logs").join("learner.log")).unwrap();
    assert!(
        log.contains("tick 1000: the reward process of generation 0 (exec) sent a reward of NaN"),
        "{log}"
    );
    let log = std::fs::read_to_string(dir.join("logs").join("reward.log")).unwrap();
    assert!(log.contains("returned nan on tick 1000"), "{log}");
    assert_eq!(summary(&dir)["steps"], steps);
    assert_eq!(leftovers(), Vec::<String>::new());
}

#[test]
fn a_killed_python_reward_gives_way_to_the_configured_built_in_source() {
    let _g = isolated();
    let name = "pyfallback";
    let dir = common::scratch(name);
    let source = exec_source("presses_reward.py");
    let (out, steps) = with_longer_runs(20_000, |steps| {
        let steps_arg = steps.to_string();
        let fallback = "supervisor.fallback_reward=\"relative\"";
        let mut run = start(name, &dir, &["--steps", &steps_arg, "--reward", &source, "--set", fallback]);
        let victim = python_node_past(&mut run, name, "reward", 2000)?;
        signal(victim, rustix::process::Signal::KILL);
        Some((run.wait_with_output().unwrap(), steps))
    });
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stderr(&out).contains("the built-in relative source takes over"), "{}", stderr(&out));
    let rec = read_topics(&dir.join("recording.mcap"), &["action"]).unwrap();
    let update = rec["action"].column_u64("update").unwrap();
    assert_eq!(update.len() as u64, steps);
    assert!(update[1..].iter().all(|&u| u == u64::from(Action::UPDATED)), "every tick had its reward");
    let source = rec["action"].column_u64("reward_source").unwrap();
    assert_eq!(source[0], u64::from(Reward::EXTERNAL_SOURCE));
    assert_eq!(source.last(), Some(&u64::from(RewardSource::Relative.code())));
    assert_eq!(leftovers(), Vec::<String>::new());
}

#[test]
fn a_python_teacher_killed_mid_run_gives_the_uninterrupted_result() {
    let _g = isolated();
    let teacher = exec_source("teacher.py");
    // The paper's trace, then H by action biasing: the learner's options take a teacher of
    // the user's presses as they take the built-in one's.
    let mut digests = Vec::new();
    for (i, sets) in [&[][..], &["--set", "learner.human_credit=model-bias"][..]].into_iter().enumerate() {
        let args = |steps: u64| {
            let mut args =
                ["--mode", "lockstep", "--steps", &steps.to_string(), "--seed", "6", "--human", &teacher]
                    .map(String::from)
                    .to_vec();
            args.extend(sets.iter().map(|s| s.to_string()));
            args
        };
        let name = format!("pyteacherkill-{i}");
        let dir = common::scratch(&name);
        let (out, steps) = with_longer_runs(10_000, |steps| {
            let mut run = start(&name, &dir, &args(steps).iter().map(String::as_str).collect::<Vec<_>>());
            let victim = python_node_past(&mut run, &name, "feedback", 3000)?;
            signal(victim, rustix::process::Signal::KILL);
            Some((run.wait_with_output().unwrap(), steps))
        });
        assert!(out.status.success(), "{}", stderr(&out));
        let s = summary(&dir);
        let feedback =
            s["processes"].as_array().unwrap().iter().find(|p| p["role"] == "feedback").unwrap().clone();
        assert_eq!(feedback["restarts"], 1, "{feedback}");
        assert_eq!(s["steps"], steps);

        // The same run without the kill.
        let dir = common::scratch(&format!("pyteacher-{i}"));
        let whole_args = args(steps);
        let whole_args: Vec<&str> = whole_args.iter().map(String::as_str).collect();
        let out = start(&format!("pyteacher-{i}"), &dir, &whole_args).wait_with_output().unwrap();
        assert!(out.status.success(), "{}", stderr(&out));
        let whole = summary(&dir);
        let presses: Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("results").join("reward.json")).unwrap())
                .unwrap();
        assert!(presses["presses"].as_u64().unwrap() > 100, "the teacher pressed: {presses}");
        assert_eq!(
            s["learner_digest"], whole["learner_digest"],
            "{sets:?}: the kill changed what was learned"
        );
        assert_eq!(s["recording"]["dropped"], 0, "{s}");
        digests.push(whole["learner_digest"].clone());
    }
    assert_ne!(digests[0], digests[1], "H learned the Python teacher's presses");
    assert_eq!(leftovers(), Vec::<String>::new());
}

/// Writes a Python node of the test's own into the run folder `dir`; its `exec:` source.
fn script(dir: &Path, name: &str, text: &str) -> String {
    std::fs::create_dir_all(dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    format!("exec:{} {}", python().display(), path.display())
}

#[test]
fn a_program_that_fails_at_start_stops_the_run_with_its_message() {
    let _g = isolated();
    let dir = common::scratch("badstart");
    let source = "exec:sh -c 'echo the reward model file is missing >&2; exit 3'";
    let out = start("badstart", &dir, &["--steps", "1000", "--reward", source]).wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let text = stderr(&out);
    assert!(text.contains("the reward process exited during start-up (exit status: 3)"), "{text}");
    assert!(text.contains("the reward model file is missing"), "{text}");
    assert_eq!(leftovers(), Vec::<String>::new());
}

#[test]
fn a_program_with_another_payload_layout_is_refused_naming_the_service() {
    let _g = isolated();
    let dir = common::scratch("badlayout");
    let source = script(
        &dir,
        "layout.py",
        "import ctypes\nfrom acrl_node import Session\n\
         class Reward(ctypes.Structure):\n    _fields_ = [('total', ctypes.c_double)]\n    \
         @staticmethod\n    def type_name():\n        return 'acrl::Reward.v3'\n\
         Session().outbox(Reward, 'reward')\n",
    );
    let out = start("badlayout", &dir, &["--steps", "1000", "--reward", &source]).wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let text = stderr(&out);
    assert!(
        text.contains("cannot open service acrl/badlayout/reward with payload acrl::Reward.v3 (8 bytes)"),
        "{text}"
    );
    assert_eq!(leftovers(), Vec::<String>::new());
}

#[test]
fn a_swap_to_a_program_that_fails_is_given_up_and_the_old_source_goes_on() {
    let _g = isolated();
    let name = "badswap";
    let dir = common::scratch(name);
    let (out, steps) = with_longer_runs(20_000, |steps| {
        let mut run = start(name, &dir, &["--steps", &steps.to_string()]);
        match wait_past(&mut run, name, 2000) {
            Progress::Past => {}
            Progress::Ended => return None,
            Progress::Late => panic!("the run did not tick"),
        }
        let swap = acrl_py(&["swap", "--run", name, "reward", "exec:sh -c 'echo cannot load >&2; exit 2'"])
            .output()
            .unwrap();
        if !swap.status.success() && run.try_wait().ok().flatten().is_some() {
            return None;
        }
        assert!(swap.status.success(), "{}", stderr(&swap));
        Some((run.wait_with_output().unwrap(), steps))
    });
    assert!(out.status.success(), "{}", stderr(&out));
    let text = stderr(&out);
    assert!(text.contains("the swap is given up and the fixed+human source goes on"), "{text}");
    assert!(text.contains("cannot load"), "{text}");
    let rec = read_topics(&dir.join("recording.mcap"), &["action"]).unwrap();
    let update = rec["action"].column_u64("update").unwrap();
    assert_eq!(update.len() as u64, steps);
    assert!(update[1..].iter().all(|&u| u == u64::from(Action::UPDATED)), "every tick had its reward");
    let source = rec["action"].column_u64("reward_source").unwrap();
    assert!(source.iter().all(|&c| c == u64::from(RewardSource::FixedPlusHuman.code())));
    assert_eq!(leftovers(), Vec::<String>::new());
}

#[test]
fn a_program_that_stops_answering_is_named_and_a_kill_lets_the_run_finish() {
    let _g = isolated();
    let (name, steps) = ("hang", 3000u64);
    let dir = common::scratch(name);
    let source = script(
        &dir,
        "hang.py",
        "import os, time\nfrom acrl_node import reward\n\
         def r(js, presses):\n    \
             if js.header.seq == 500 and os.environ['ACRL_GENERATION'] == '0':\n        time.sleep(3600)\n    \
             return 1.0\n\
         reward.serve(r)\n",
    );
    let mut run = start(name, &dir, &["--steps", "3000", "--reward", &source]);
    // The supervisor's report, read as it comes.
    let (tx, rx) = std::sync::mpsc::channel();
    let err = run.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        use std::io::BufRead;
        let mut all = String::new();
        for line in std::io::BufReader::new(err).lines().map_while(Result::ok) {
            if line.contains("has not answered for") {
                let _ = tx.send(line.clone());
            }
            all += &line;
            all += "\n";
        }
        all
    });
    let report = rx.recv_timeout(Duration::from_secs(30)).expect("the silent process is reported");
    assert!(report.contains("the reward process (pid") && report.contains("since tick"), "{report}");
    assert!(report.contains("the loop waits for it"), "{report}");
    let pids = python_rewards(name);
    assert_eq!(pids.len(), 1, "{pids:?}");
    signal(pids[0], rustix::process::Signal::KILL);
    let status = run.wait().unwrap();
    let text = reader.join().unwrap();
    assert!(status.success(), "{text}");
    let s = summary(&dir);
    assert_eq!(s["steps"], steps);
    let learner: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("results").join("learner.json")).unwrap())
            .unwrap();
    assert_eq!(learner["skipped_updates"], 0, "{learner}");
    assert_eq!(leftovers(), Vec::<String>::new());
}

#[test]
fn a_sigterm_to_a_node_mid_run_restarts_it_and_the_result_stays() {
    let _g = isolated();
    let seed = 3u64;
    let (name, dir) = ("pyterm", common::scratch("pyterm"));
    let source = exec_source("relative_reward.py");
    let (out, steps) = with_longer_runs(20_000, |steps| {
        let mut run = start(name, &dir, &["--steps", &steps.to_string(), "--seed", "3", "--reward", &source]);
        let victim = python_node_past(&mut run, name, "reward", 3000)?;
        // Stopped from outside, it finishes cleanly and exits 0; the run is not over: a restart.
        signal(victim, rustix::process::Signal::TERM);
        Some((run.wait_with_output().unwrap(), steps))
    });
    assert!(out.status.success(), "{}", stderr(&out));
    let s = summary(&dir);
    let reward = s["processes"].as_array().unwrap().iter().find(|p| p["role"] == "reward").unwrap().clone();
    assert_eq!(reward["restarts"], 1, "{reward}");
    assert_eq!(s["learner_digest"], in_process(RewardSource::Relative, seed, steps).learner_digest, "{s}");
    assert_eq!(leftovers(), Vec::<String>::new());
}

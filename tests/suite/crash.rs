//! Crash isolation, crash-safe state and hot swaps, each through a real `acrl run` with real
//! processes: a role killed with SIGKILL is restarted from its state file and the run ends as
//! if nothing had happened; the reward source is replaced while the learner learns.

use crate::common;

use acrl::record::read_topics;
use acrl_reward::RewardSource;
use acrl_shared::Config;
use common::{
    Lcg, PROGRESS_LIMIT, Progress, acrl, fail, isolated, kill9, leftovers, live_nodes, process_alive,
    role_processes, scratch, start_run, status_tick, stderr, summary, wait_every, wait_for, wait_past,
    wait_status, with_longer_runs,
};
use serde_json::Value;

use std::time::{Duration, Instant};

/// The pid of the live process of `role` in run `name`.
fn pid_of(name: &str, role: &str) -> Option<u32> {
    live_nodes(&format!("acrl/{name}/{role}")).into_iter().map(|(_, p)| p).next()
}

/// The in-process trial's results for the default condition: what an uninterrupted lockstep
/// run of `steps` ticks with `seed` gives.
fn uninterrupted(seed: u64, steps: u64) -> acrl::experiment::trial::TrialOutcome {
    uninterrupted_with(&Config::paper(), seed, steps)
}

/// The same under `cfg`.
fn uninterrupted_with(cfg: &Config, seed: u64, steps: u64) -> acrl::experiment::trial::TrialOutcome {
    common::in_process_outcome(cfg, RewardSource::FixedPlusHuman, seed, steps)
}

/// Whether `role` of the run in `dir` (summary `s`) was never restarted because it had
/// finished its part of the run before the test's kill reached it.
fn ended_before_its_kill(s: &Value, dir: &std::path::Path, role: &str) -> bool {
    let p = s["processes"].as_array().unwrap().iter().find(|p| p["role"] == role).unwrap();
    let log = std::fs::read_to_string(dir.join("logs").join(format!("{role}.log"))).unwrap_or_default();
    p["restarts"] == 0 && log.contains("stopped after tick")
}

/// Kills one of the role processes of the run (supervisor `supervisor`) at random and waits
/// until it is gone (a process being torn down could be picked again); the role killed and
/// its process id, if there was one to kill.
fn kill_a_role(supervisor: u32, rng: &mut Lcg) -> Option<(String, u32)> {
    let roles = role_processes(supervisor);
    if roles.is_empty() {
        return None;
    }
    let (role, pid) = roles[rng.next(roles.len() as u64) as usize].clone();
    kill9(pid);
    assert!(wait_for(Duration::from_secs(10), || !process_alive(pid)), "{role} ({pid}) outlived kill -9");
    Some((role, pid))
}

#[test]
fn twenty_kills_at_random_leave_a_lockstep_run_bit_identical() {
    twenty_kills("chaos", None);
}

#[test]
fn twenty_kills_at_random_leave_a_two_joint_lockstep_run_bit_identical() {
    twenty_kills("chaos2", Some("two_joints.toml"));
}

/// Twenty role processes killed at random moments of a lockstep run (of the paper's joint, or
/// of the shipped configuration `config`): the run ends as the uninterrupted in-process trial.
fn twenty_kills(name: &str, config: Option<&str>) {
    let _g = isolated();
    let seed = 4u64;
    let dir = scratch(name);
    let file = config.map(|f| common::repo().join("config").join(f));
    let cfg = Config::load(file.as_deref(), &[]).unwrap();
    // Long enough, as a rule, for twenty kills 30-150 ms apart at full lockstep speed.
    let (killed_pids, steps) = with_longer_runs(50_000, |steps| {
        let _ = std::fs::remove_dir_all(&dir);
        let started = Instant::now();
        let steps_arg = steps.to_string();
        let mut args = vec!["--mode", "lockstep", "--steps", &steps_arg, "--seed", "4"];
        if let Some(f) = &file {
            args.extend(["--config", f.to_str().unwrap()]);
        }
        let mut run = start_run(name, &dir, &args);
        let supervisor = run.id();
        let mut rng = Lcg(2026);
        let mut kills = 0;
        // Start-up: four kills at random moments of the first second, while the roles are still
        // starting (opening their nodes, their ports, their state files) or just ready.
        let mut moments: Vec<u64> = (0..4).map(|_| rng.next(1000)).collect();
        moments.sort_unstable();
        let mut early = Vec::new();
        let mut killed_pids = Vec::new();
        for at in moments {
            std::thread::sleep(
                (started + Duration::from_millis(at)).saturating_duration_since(Instant::now()),
            );
            // The first processes appear a few milliseconds after `acrl run` starts (later on a
            // loaded machine: the kill is then as soon as one is there).
            let mut killed = None;
            wait_for(Duration::from_secs(10), || {
                killed = kill_a_role(supervisor, &mut rng);
                killed.is_some()
            });
            if let Some((role, pid)) = killed {
                killed_pids.push((role.clone(), pid));
                let ticking = pid_of(name, "arm").is_some();
                early.push(format!(
                    "{role} at {} ms{}",
                    started.elapsed().as_millis(),
                    if ticking { "" } else { " (arm not up)" }
                ));
                kills += 1;
            }
        }
        eprintln!("start-up kills: {}", early.join(", "));
        while kills < 20 {
            // A random moment: the run goes on for 30 to 150 ms between kills.
            std::thread::sleep(Duration::from_millis(30 + rng.next(120)));
            if run.try_wait().unwrap().is_some() {
                break;
            }
            if let Some(killed) = kill_a_role(supervisor, &mut rng) {
                killed_pids.push(killed);
                kills += 1;
            }
        }
        let out = run.wait_with_output().unwrap();
        assert!(out.status.success(), "{}", stderr(&out));
        assert!(early.len() >= 4, "four kills in the first second: {early:?}");
        (kills >= 20).then_some((killed_pids, steps))
    });
    let s = summary(&dir);
    let restarts: u64 =
        s["processes"].as_array().unwrap().iter().map(|p| p["restarts"].as_u64().unwrap()).sum();
    let kills = killed_pids.len();
    assert!(restarts >= 20, "{restarts} restarts for {kills} kills: {killed_pids:?}; {}", s["processes"]);
    assert_eq!(s["steps"], steps);
    // Bit-identical to an uninterrupted run: the in-process trial of the same seed.
    let o = uninterrupted_with(&cfg, seed, steps);
    assert_eq!(s["mae_all"].as_f64().unwrap().to_bits(), o.mae.mae_all.to_bits());
    assert_eq!(s["mae_last10k"].as_f64().unwrap().to_bits(), o.mae.mae_last10k.to_bits());
    assert_eq!(s["mae_last5k"].as_f64().unwrap().to_bits(), o.mae.mae_last5k.to_bits());
    assert_eq!(s["learner_digest"], o.learner_digest);
    assert_eq!(leftovers(), Vec::<String>::new(), "nothing left in shared memory after the kills");
}

#[test]
fn a_killed_supervisor_lets_every_role_finish_and_a_second_run_resumes_from_the_newest_state() {
    let _g = isolated();
    let (name, seed) = ("orphans", 5u64);
    let dir = scratch(name);
    let (mut run, steps) = with_longer_runs(60_000, |steps| {
        let _ = std::fs::remove_dir_all(&dir);
        let steps_arg = steps.to_string();
        let mut run = start_run(name, &dir, &["--mode", "lockstep", "--steps", &steps_arg, "--seed", "5"]);
        match wait_past(&mut run, name, 5000) {
            Progress::Past => {}
            Progress::Ended => return None,
            Progress::Late => fail(run, &dir, "the run was not past tick 5000 in time"),
        }
        // A restart first: the newest state of the learner is then its second generation's.
        let first_learner =
            role_processes(run.id()).into_iter().find(|(r, _)| r == "learner").expect("a learner");
        kill9(first_learner.1);
        let restarted = wait_for(Duration::from_secs(30), || {
            role_processes(run.id()).iter().any(|(r, pid)| r == "learner" && *pid != first_learner.1)
        });
        if !restarted {
            fail(run, &dir, "the learner was not restarted");
        }
        let at = status_tick(name).unwrap_or(0);
        match wait_past(&mut run, name, at + 2000) {
            Progress::Past => Some((run, steps)),
            Progress::Ended => None,
            Progress::Late => fail(run, &dir, "the run did not go on after the restart"),
        }
    });
    let steps_arg = steps.to_string();
    let args = ["--mode", "lockstep", "--steps", &steps_arg, "--seed", "5"];
    let roles = role_processes(run.id());
    assert_eq!(roles.len(), 7, "every role runs: {roles:?}");
    // kill -9 of `acrl run` alone: its roles are left without a supervisor.
    let killed = Instant::now();
    kill9(run.id());
    let _ = run.wait();
    let finished = wait_for(Duration::from_secs(5), || roles.iter().all(|(_, pid)| common::reaped(*pid)));
    let left: Vec<&(String, u32)> = roles.iter().filter(|(_, pid)| process_alive(*pid)).collect();
    assert!(finished, "roles still running 5 s after their supervisor died: {left:?}");
    eprintln!("every role ended {} ms after the supervisor's death", killed.elapsed().as_millis());
    // They finished as at a run's end: results written, the recording closed.
    for role in ["arm", "learner", "record"] {
        assert!(dir.join("results").join(format!("{role}.json")).exists(), "{role} wrote its results");
    }
    let rec = read_topics(&dir.join("recording.mcap"), &["joint_state"]).unwrap();
    assert!(rec["joint_state"].complete, "the recorder finished its file");
    assert_eq!(leftovers(), Vec::<String>::new(), "the last role cleaned up after the run");
    // The same run again resumes from the state files and ends as an uninterrupted run would.
    let o = start_run(name, &dir, &args).wait_with_output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("resuming from the state files"), "{}", stderr(&o));
    let s = summary(&dir);
    assert_eq!(s["learner_digest"], uninterrupted(seed, steps).learner_digest, "{s}");
    assert_eq!(leftovers(), Vec::<String>::new());
}

#[test]
fn a_killed_learner_in_realtime_leaves_the_arm_holding_and_resumes() {
    let _g = isolated();
    let name = "outage";
    let dir = scratch(name);
    let run = start_run(name, &dir, &["--mode", "realtime", "--rate", "33", "--steps", "330"]);
    assert!(wait_for(Duration::from_secs(30), || pid_of(name, "arm").is_some()), "the run started");
    // Two seconds in (tick 66 at 33 Hz), the learner dies.
    assert!(wait_status(PROGRESS_LIMIT, || status_tick(name).is_some_and(|k| k >= 66)), "the run ticked");
    kill9(pid_of(name, "learner").expect("a learner"));
    let out = run.wait_with_output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let s = summary(&dir);
    let learner = s["processes"].as_array().unwrap().iter().find(|p| p["role"] == "learner").unwrap().clone();
    assert_eq!(learner["restarts"], 1);
    let misses = s["deadline_misses"].as_u64().unwrap();
    assert!(misses > 0, "the outage is counted as misses");
    let rec = read_topics(&dir.join("recording.mcap"), &["joint_state", "action"]).unwrap();
    let theta = rec["joint_state"].column("theta[0]").unwrap();
    let js_seq = rec["joint_state"].column_u64("seq").unwrap();
    let act_seq = rec["action"].column_u64("seq").unwrap();
    let updates = rec["action"].column_u64("update").unwrap();
    let acted: std::collections::BTreeSet<u64> = act_seq.iter().copied().collect();
    let missing: Vec<u64> = (0..330).filter(|k| !acted.contains(k)).collect();
    assert!(!missing.is_empty(), "ticks without an action while the learner was down");
    assert!(missing.len() as u64 <= misses, "{} ticks without action, {misses} misses", missing.len());
    // The arm holds on every tick the learner did not answer: the angle does not move.
    let theta_at: std::collections::BTreeMap<u64, f64> =
        js_seq.iter().copied().zip(theta.iter().copied()).collect();
    for k in &missing {
        if let (Some(a), Some(b)) = (theta_at.get(k), theta_at.get(&(k + 1))) {
            assert_eq!(a.to_bits(), b.to_bits(), "the arm moved on tick {k} without an action");
        }
    }
    // The restarted learner continued from its last update: its count of updates covers both
    // of its processes.
    let recorded_updates = updates.iter().filter(|u| **u == 1).count() as u64;
    let learner_results: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("results/learner.json")).unwrap()).unwrap();
    let counted = learner_results["updates"].as_u64().unwrap();
    assert!(
        counted + 2 >= recorded_updates && counted <= recorded_updates,
        "{counted} vs {recorded_updates}"
    );
}

#[test]
fn ten_reward_swaps_give_every_tick_exactly_one_reward() {
    let _g = isolated();
    let name = "swaps";
    let dir = scratch(name);
    // Longer than ten swaps take, each a process start, at full speed; stopped after them.
    let mut run = start_run(name, &dir, &["--mode", "lockstep", "--steps", "3000000", "--seed", "2"]);
    assert!(wait_for(Duration::from_secs(30), || pid_of(name, "arm").is_some()), "the run started");
    let sources = ["relative", "fixed", "human", "fixed+human"];
    for i in 0..10 {
        let source = sources[i % sources.len()];
        let out = acrl(&["swap", "--run", name, "reward", source]).output().unwrap();
        assert!(out.status.success(), "swap {i}: {}", stderr(&out));
        // The swap is done when the status names the new source.
        let done = wait_every(Duration::from_millis(50), PROGRESS_LIMIT, || {
            let o = acrl(&["status", "--run", name]).output().unwrap();
            String::from_utf8_lossy(&o.stdout).contains(&format!("reward {source},"))
        });
        if !done {
            fail(run, &dir, &format!("swap {i} to {source} did not complete"));
        }
        assert!(run.try_wait().unwrap().is_none(), "swap {i} happened while the run went on");
    }
    // The last source delivers for a while before the run is stopped.
    let at = status_tick(name).unwrap_or(0);
    if wait_past(&mut run, name, at + 2000) != Progress::Past {
        fail(run, &dir, "the run did not go on after the swaps");
    }
    let stop = acrl(&["stop", "--run", name]).output().unwrap();
    assert!(stop.status.success(), "{}", stderr(&stop));
    let out = run.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(130), "{}", stderr(&out));
    let rec = read_topics(&dir.join("recording.mcap"), &["action"]).unwrap();
    let seq = rec["action"].column_u64("seq").unwrap();
    let update = rec["action"].column_u64("update").unwrap();
    let generation = rec["action"].column_u64("reward_generation").unwrap();
    assert_eq!(seq.len() as u64, summary(&dir)["steps"].as_u64().unwrap(), "every tick's action recorded");
    assert_eq!(seq, (0..seq.len() as u64).collect::<Vec<_>>(), "one action per tick");
    assert_eq!(update[0], 0, "nothing to learn on the first tick");
    assert!(update[1..].iter().all(|u| *u == 1), "every later tick learned from a reward");
    // The generation of the reward used changes at the swaps, never back.
    let changes = generation.windows(2).filter(|w| w[1] != w[0]).count();
    assert!(generation.windows(2).all(|w| w[1] >= w[0]), "generations never go back");
    assert_eq!(changes, 10, "the reward's generation changes at each of the 10 swaps");
}

#[test]
fn a_teacher_swapped_into_a_lockstep_run_without_feedback_takes_over() {
    let _g = isolated();
    let name = "teach-in";
    let dir = scratch(name);
    let mut run = start_run(name, &dir, &["--mode", "lockstep", "--human", "none", "--steps", "3000000"]);
    assert!(wait_for(Duration::from_secs(30), || pid_of(name, "arm").is_some()), "the run started");
    let out = acrl(&["swap", "--run", name, "feedback", "teacher"]).output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(run.try_wait().unwrap().is_none(), "the swap happened while the run went on");
    // From the swap on the reward of every tick waits for the teacher's marks: the teacher,
    // new to the run, must see the ticks it joined at, or the loop waits for it forever.
    let taken_over = wait_every(Duration::from_millis(50), Duration::from_secs(30), || {
        let o = acrl(&["status", "--run", name]).output().unwrap();
        String::from_utf8_lossy(&o.stdout).contains("human feedback teacher")
    });
    if !taken_over {
        fail(run, &dir, "the teacher did not take over");
    }
    let at = status_tick(name).unwrap_or(0);
    if wait_past(&mut run, name, at + 5000) != Progress::Past {
        fail(run, &dir, "the run stopped ticking after the swap");
    }
    let stop = acrl(&["stop", "--run", name]).output().unwrap();
    assert!(stop.status.success(), "{}", stderr(&stop));
    let out = run.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(130), "{}", stderr(&out));
    let rec = read_topics(&dir.join("recording.mcap"), &["reward", "feedback"]).unwrap();
    let presses: u64 = rec["reward"].column_u64("presses").unwrap().iter().sum();
    assert!(presses > 0, "the teacher's presses reached the reward");
    // The teacher marks every tick it has seen: the loop went on with it.
    let marks = rec["feedback"].column_u64("seq").unwrap().len();
    assert!(marks > 5000, "{marks} ticks marked by the teacher");
}

#[test]
fn a_corrupted_state_file_is_refused_and_fresh_starts_anew() {
    let _g = isolated();
    let name = "corrupt";
    let dir = scratch(name);
    let run = |extra: &[&str]| {
        let mut args =
            vec!["run", "--quiet", "--name", name, "--out", dir.to_str().unwrap(), "--steps", "2000"];
        args.extend_from_slice(extra);
        acrl(&args).output().unwrap()
    };
    let o = run(&[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let first = summary(&dir);
    // Both slots of the learner's state damaged.
    let file = dir.join("state/learner.g0.state");
    let mut bytes = std::fs::read(&file).unwrap();
    let n = bytes.len();
    for i in (64..n).step_by(97) {
        bytes[i] ^= 0x5A;
    }
    std::fs::write(&file, &bytes).unwrap();
    let o = run(&[]);
    assert!(!o.status.success(), "a corrupted state file is refused");
    let err = stderr(&o);
    assert!(err.contains(&file.display().to_string()) || err.contains("learner.g0.state"), "{err}");
    assert!(err.contains("refused") && err.contains("--fresh"), "{err}");
    assert_eq!(std::fs::read(&file).unwrap(), bytes, "the refused file is left as it was");
    let o = run(&["--fresh"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(summary(&dir)["learner_digest"], first["learner_digest"], "a fresh run learns the same");
}

#[test]
fn a_role_stopped_by_sigterm_mid_run_is_restarted_and_the_run_stays_bit_identical() {
    let _g = isolated();
    let (name, seed) = ("sigterm", 7u64);
    let (out, dir, steps) = with_longer_runs(20_000, |steps| {
        let dir = scratch(name);
        let steps_arg = steps.to_string();
        let mut run = start_run(name, &dir, &["--mode", "lockstep", "--steps", &steps_arg, "--seed", "7"]);
        match wait_past(&mut run, name, 3000) {
            Progress::Past => {}
            Progress::Ended => return None,
            Progress::Late => fail(run, &dir, "the run was not past tick 3000 in time"),
        }
        // A stray SIGTERM: the learner finishes as at a run's end and exits 0, before the end.
        let learner = pid_of(name, "learner").expect("a learner");
        common::signal(learner, rustix::process::Signal::TERM);
        let out = run.wait_with_output().unwrap();
        let late = out.status.success() && ended_before_its_kill(&summary(&dir), &dir, "learner");
        (!late).then_some((out, dir, steps))
    });
    assert!(out.status.success(), "{}", stderr(&out));
    let s = summary(&dir);
    let p = s["processes"].as_array().unwrap().iter().find(|p| p["role"] == "learner").unwrap().clone();
    assert_eq!(p["restarts"], 1, "{p}");
    assert_eq!(s["learner_digest"], uninterrupted(seed, steps).learner_digest);
    assert_eq!(leftovers(), Vec::<String>::new());
}

/// A learner and a teacher killed mid-run, under each credit and feedback option: the learner
/// dies holding a full window of states and actions that later presses credit, H, or a
/// potential that later ticks shape with; then the teacher, holding the presses it has
/// decided and the learner's actions it judges with. The run ends as the in-process trial.
mod a_learner_and_a_teacher_killed_mid_run_resume_bit_identically {
    #[test]
    fn window_credit() {
        super::kill_learner_and_teacher("fixed+human", &["learner.human_credit=window"], "window");
    }

    #[test]
    fn shaping_credit() {
        super::kill_learner_and_teacher("fixed+human", &["learner.human_credit=shaping"], "shaping");
    }

    crate::common::each_feedback_option!(super::kill_learner_and_teacher);
}

fn kill_learner_and_teacher(source: &str, sets: &[&str], label: &str) {
    let _g = isolated();
    let seed = 6u64;
    let name = format!("options-kill-{label}");
    let (s, steps) = with_longer_runs(10_000, |steps| {
        let dir = scratch(&name);
        let steps_arg = steps.to_string();
        let mut args = vec!["--mode", "lockstep", "--steps", &steps_arg, "--seed", "6"];
        args.extend(common::option_args(source, sets));
        let mut run = start_run(&name, &dir, &args);
        for (role, at) in [("learner", 2000), ("feedback", 5000)] {
            match wait_past(&mut run, &name, at) {
                Progress::Past => kill9(pid_of(&name, role).unwrap_or_else(|| panic!("{sets:?}: a {role}"))),
                Progress::Ended => return None,
                Progress::Late => {
                    fail(run, &dir, &format!("{sets:?}: the run was not past tick {at} in time"))
                }
            }
        }
        let out = run.wait_with_output().unwrap();
        assert!(out.status.success(), "{sets:?}: {}", stderr(&out));
        let s = summary(&dir);
        (!["learner", "feedback"].iter().any(|role| ended_before_its_kill(&s, &dir, role)))
            .then_some((s, steps))
    });
    for role in ["learner", "feedback"] {
        let p = s["processes"].as_array().unwrap().iter().find(|p| p["role"] == role).unwrap().clone();
        assert_eq!(p["restarts"], 1, "{sets:?}: {p}");
    }
    let overrides: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let cfg = Config::load(None, &overrides).unwrap();
    let o = common::in_process_outcome(&cfg, source.parse().unwrap(), seed, steps);
    assert_eq!(s["learner_digest"], o.learner_digest, "{sets:?}");
    assert_eq!(s["mae_all"].as_f64().unwrap().to_bits(), o.mae.mae_all.to_bits(), "{sets:?}");
    assert_eq!(leftovers(), Vec::<String>::new());
}

/// The reward away and back, the teacher out and in again, under each feedback option: the
/// learner keeps its options (window, H, potentials) through every swap, and every tick has
/// exactly one reward.
mod swaps_of_the_reward_and_the_teacher_leave_one_reward_a_tick {
    crate::common::each_feedback_option!(super::swap_reward_and_teacher);
}

fn swap_reward_and_teacher(source: &str, sets: &[&str], label: &str) {
    let _g = isolated();
    let name = format!("options-swap-{label}");
    let dir = scratch(&name);
    // Longer than the swaps take, however slowly the new processes start; stopped below.
    let mut args = vec!["--mode", "lockstep", "--steps", "3000000", "--seed", "3"];
    args.extend(common::option_args(source, sets));
    let run = start_run(&name, &dir, &args);
    if !wait_status(PROGRESS_LIMIT, || status_tick(&name).is_some_and(|t| t > 2000)) {
        fail(run, &dir, &format!("{sets:?}: the run did not tick"));
    }
    // The reward away and back, the teacher out and in again: the learner keeps its
    // options (window, H, potentials) through every swap.
    let swaps = [
        ("reward", "relative", "reward relative,"),
        ("feedback", "none", "feedback none"),
        ("reward", source, ""),
        ("feedback", "teacher", "feedback teacher"),
    ];
    for (role, to, shown) in swaps {
        let out = acrl(&["swap", "--run", &name, role, to]).output().unwrap();
        assert!(out.status.success(), "{sets:?}: swap {role} {to}: {}", stderr(&out));
        let shown = if shown.is_empty() { format!("reward {to},") } else { shown.to_string() };
        let done = wait_every(Duration::from_millis(50), PROGRESS_LIMIT, || {
            let o = acrl(&["status", "--run", &name]).output().unwrap();
            String::from_utf8_lossy(&o.stdout).contains(&shown)
        });
        if !done {
            fail(run, &dir, &format!("{sets:?}: the swap of {role} to {to} did not complete"));
        }
    }
    let at = status_tick(&name).unwrap_or(0);
    if !wait_status(PROGRESS_LIMIT, || status_tick(&name).is_some_and(|t| t > at + 2000)) {
        fail(run, &dir, &format!("{sets:?}: the run did not go on after the swaps"));
    }
    let stop = acrl(&["stop", "--run", &name]).output().unwrap();
    assert!(stop.status.success(), "{}", stderr(&stop));
    let out = run.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(130), "{sets:?}: {}", stderr(&out));
    let rec = read_topics(&dir.join("recording.mcap"), &["action", "feedback"]).unwrap();
    let seq = rec["action"].column_u64("seq").unwrap();
    let update = rec["action"].column_u64("update").unwrap();
    let generation = rec["action"].column_u64("reward_generation").unwrap();
    assert!(seq.len() as u64 > at, "{sets:?}: {} actions", seq.len());
    assert!(seq.iter().enumerate().all(|(k, &q)| q == k as u64), "{sets:?}: one action per tick");
    assert!(update[1..].iter().all(|u| *u == 1), "{sets:?}: every later tick learned from a reward");
    assert!(generation.windows(2).all(|w| w[1] >= w[0]), "{sets:?}: generations never go back");
    assert_eq!(generation.windows(2).filter(|w| w[1] != w[0]).count(), 2, "{sets:?}: two reward swaps");
    let teachers: std::collections::BTreeSet<u64> =
        rec["feedback"].column_u64("generation").unwrap().into_iter().collect();
    assert_eq!(teachers.len(), 2, "{sets:?}: the teacher before and after its swap: {teachers:?}");
    assert_eq!(leftovers(), Vec::<String>::new());
}

//! Human feedback from a real keyboard (`acrl run --human keyboard`): a person's key presses,
//! typed into a real terminal (a tmux pane) during a realtime run, are in the recording, each
//! in the reward of the tick after it as the paper's decayed trace, and the terminal is given
//! back usable, whether the person leaves with `q`, the run ends or a swap gives the feedback
//! to the simulated teacher; without a terminal,
//! keyboard mode is refused with a message that suggests the simulated teacher.
//!
//! Every wait polls for a condition (the pane's content, a file) under a deadline; the only
//! pauses are a person's between two key presses.

use crate::common;

use acrl::record::{TopicData, read_topics};
use acrl_shared::Config;
use acrl_shared::messages::HumanFeedback;
use common::tmux::{Pane, dashboard_step, has_line, tmux_or_skip};
use common::{
    TimerProbe, TimerStalls, acrl, isolated, leftovers, misses_allowed, scratch, status_tick, stderr,
    wait_status,
};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::Duration;

/// The run: 10 s at the paper's 33 Hz.
const STEPS: u64 = 330;
/// Presses of each key.
const N: usize = 3;
/// The keys, as tmux names them, in the order pressed: N positive (`+`, Up) and N negative
/// (`-`, Down), mixed. A one-character name is typed literally.
const KEYS: [&str; 2 * N] = ["+", "Down", "Up", "-", "+", "-"];
/// A person's pause between two presses.
const BETWEEN_PRESSES: Duration = Duration::from_millis(150);

/// How the person leaves the run.
#[derive(Clone, Copy, PartialEq)]
enum Leave {
    /// `q` right after the last press; the run goes on without the keyboard.
    Quit,
    /// The run ends while the dashboard is up.
    RunEnds,
}

/// Starts a realtime run with the keyboard in the pane, presses [`KEYS`], leaves as `leave`
/// says, waits for the run to end, and checks the terminal; returns the run folder.
fn press_during_a_run(name: &str, leave: Leave) -> PathBuf {
    let dir = scratch(name);
    let pane = Pane::start(name);
    let exe = env!("CARGO_BIN_EXE_acrl");
    pane.type_line(&format!(
        "{} '{exe}' run --mode realtime --rate 33 --human keyboard --reward human --steps {STEPS} \
         --name {name} --out '{}' --quiet; echo acrl-exit-$?",
        common::domain().shell_env(),
        dir.display()
    ));
    // The dashboard is up and the loop ticks.
    let screen = pane.wait_until("the dashboard of a running loop", Duration::from_secs(30), |s| {
        s.contains("acrl keyboard feedback")
            && s.contains("· running")
            && dashboard_step(s).is_some_and(|k| k >= 10)
    });
    assert!(screen.contains("+ or Up: good (+1)   - or Down: bad (-0.5)   q: leave"), "{screen}");
    assert_eq!(pane.format("#{alternate_on}"), "1", "the dashboard draws on the alternate screen");

    for (i, key) in KEYS.iter().enumerate() {
        if i > 0 {
            std::thread::sleep(BETWEEN_PRESSES);
        }
        pane.key(key);
    }
    let counted = format!("+{N}  -{N}");
    let screen = pane.wait_until("the dashboard to count the presses", Duration::from_secs(5), |s| {
        s.lines().any(|l| l.contains("│presses ") && l.contains(&counted))
    });
    let pressed_at = dashboard_step(&screen).unwrap();
    assert!(pressed_at + 33 < STEPS, "the presses came too late to test: tick {pressed_at}");

    if leave == Leave::Quit {
        pane.key("q");
        // The terminal is back at once, while the run goes on.
        let screen = pane.wait_until("the farewell after q", Duration::from_secs(5), |s| {
            s.contains("acrl feedback: left at tick")
        });
        assert!(screen.contains(&format!("after {N} positive and {N} negative presses; run {name} goes on")));
        assert!(!screen.contains("acrl-exit-0"), "q does not stop the run:\n{screen}");
        assert_eq!(pane.format("#{alternate_on}"), "0", "q leaves the alternate screen");
    }
    let screen = pane.wait_until("the run to end", Duration::from_secs(40), |s| {
        s.lines().any(|l| l.trim_end().starts_with("acrl-exit-") && !l.contains('$'))
    });
    assert!(has_line(&screen, "acrl-exit-0"), "acrl run failed:\n{screen}");
    if leave == Leave::RunEnds {
        assert!(
            screen.contains(&format!("acrl feedback: run {name} has ended at tick {}", STEPS - 1)),
            "{screen}"
        );
    }
    // The dashboard is gone and the terminal takes commands as before: lines are edited and
    // echoed (canonical mode, echo on), and a command's output shows.
    assert!(!screen.contains("acrl keyboard feedback"), "the dashboard is left on screen:\n{screen}");
    pane.assert_terminal_restored();
    dir
}

/// The recording's messages of `topic`, over every segment (`recording*.mcap`).
fn recorded(dir: &Path, topic: &str) -> Vec<TopicData> {
    let mut segments: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            let name = p.file_name().unwrap().to_string_lossy();
            name.starts_with("recording") && name.ends_with(".mcap")
        })
        .collect();
    segments.sort();
    assert!(!segments.is_empty(), "no recording in {}", dir.display());
    segments.iter().map(|p| read_topics(p, &[topic]).unwrap().remove(topic).unwrap()).collect()
}

/// The columns `fields` of `topic` as rows, over every segment.
fn rows(dir: &Path, topic: &str, fields: &[&str]) -> Vec<Vec<f64>> {
    let mut out = Vec::new();
    for t in recorded(dir, topic) {
        let cols: Vec<Vec<f64>> = fields.iter().map(|f| t.column(f).unwrap()).collect();
        out.extend((0..t.messages.len()).map(|i| cols.iter().map(|c| c[i]).collect::<Vec<f64>>()));
    }
    out
}

/// One column of exact integers of `topic`, over every segment.
fn column_u64(dir: &Path, topic: &str, field: &str) -> Vec<u64> {
    recorded(dir, topic).iter().flat_map(|t| t.column_u64(field).unwrap()).collect()
}

/// The recording holds exactly N positive and N negative presses from the keyboard, and the
/// reward carries each within one tick, as the decayed human trace of the paper.
fn check_recording(dir: &Path) {
    let cfg = Config::paper();
    let decay = cfg.reward.human_decay;

    // The presses, in the order given.
    let f_seq = column_u64(dir, "feedback", "seq");
    let f_pub = column_u64(dir, "feedback", "t_pub_ns");
    let f_due = column_u64(dir, "feedback", "due_tick");
    let f = rows(dir, "feedback", &["value", "kind", "source"]);
    let mut presses: Vec<(u64, u64, f64)> = Vec::new();
    for i in 0..f.len() {
        assert_eq!(f[i][1], f64::from(HumanFeedback::PRESS), "only presses: message {i}");
        assert_eq!(f[i][2], f64::from(HumanFeedback::KEYBOARD), "only the keyboard: message {i}");
        assert_eq!(f_due[i], HumanFeedback::NEXT_TICK, "a live press is due on the next tick");
        presses.push((f_seq[i], f_pub[i], f[i][0]));
    }
    presses.sort_by_key(|p| p.0);
    let positive = presses.iter().filter(|p| p.2 == cfg.feedback.positive).count();
    let negative = presses.iter().filter(|p| p.2 == cfg.feedback.negative).count();
    assert_eq!((positive, negative, presses.len()), (N, N, 2 * N), "{presses:?}");

    // The ticks: when each joint state went out.
    let j_seq = column_u64(dir, "joint_state", "seq");
    let j_flags = column_u64(dir, "joint_state", "flags");
    let j_pub = column_u64(dir, "joint_state", "t_pub_ns");
    let mut sensed: Vec<(u64, u64)> =
        (0..j_seq.len()).filter(|&i| j_flags[i] == 0).map(|i| (j_seq[i], j_pub[i])).collect();
    sensed.sort();
    assert_eq!(sensed.iter().map(|s| s.0).collect::<Vec<_>>(), (0..STEPS).collect::<Vec<_>>());

    // Every tick's reward, in order.
    let r_seq = column_u64(dir, "reward", "seq");
    let r_pub = column_u64(dir, "reward", "t_pub_ns");
    let r = rows(dir, "reward", &["total[0]", "env[0]", "human[0]", "presses"]);
    let mut rewards: Vec<(u64, u64, [f64; 4])> =
        (0..r.len()).map(|i| (r_seq[i], r_pub[i], [r[i][0], r[i][1], r[i][2], r[i][3]])).collect();
    rewards.sort_by_key(|r| r.0);
    assert_eq!(rewards.iter().map(|r| r.0).collect::<Vec<_>>(), (0..STEPS).collect::<Vec<_>>());

    // Each reward takes the next presses it counts, in the order given; its human part is
    // r(t+1) = decay r(t) + r_h, r_h the sum of those presses.
    let mut next = 0;
    let mut trace = 0.0f64;
    for &(k, published, [total, env, human, count]) in &rewards {
        let mut r_h = 0.0;
        for _ in 0..count as usize {
            assert!(next < presses.len(), "tick {k} carries more presses than were given");
            let (seq, sent, value) = presses[next];
            next += 1;
            r_h += value;
            // Within one tick: the first tick sensed after the press carries it, or the tick
            // the reward process was handling when the press arrived.
            let first_after = sensed.iter().find(|s| s.1 >= sent).map(|s| s.0);
            assert!(
                first_after.is_some_and(|m| k == m || k + 1 == m),
                "press {seq} (sent at {sent} ns) is in the reward of tick {k}, the first tick after it is {first_after:?}"
            );
            assert!(published >= sent, "the reward of tick {k} was sent before press {seq}");
        }
        trace = decay * trace + r_h;
        assert_eq!(human.to_bits(), trace.to_bits(), "the human reward of tick {k}: {human} != {trace}");
        assert_eq!((total, env), (human, 0.0), "the human condition: tick {k}");
    }
    assert_eq!(next, presses.len(), "every press is in a reward");
}

/// What the run folder says about the run and the keyboard process.
fn check_results(dir: &Path, exit: &str, machine: &TimerStalls) {
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["interrupted"], false);
    assert_eq!(summary["steps"], STEPS);
    assert_eq!(summary["human"], "keyboard");
    assert_eq!(summary["recording"]["dropped"], 0, "the recorder lost nothing");
    // The dashboard only reads: the loop kept its deadlines as the machine allowed.
    let misses = summary["deadline_misses"].as_u64().unwrap();
    assert!(misses <= misses_allowed(machine, STEPS), "{misses} misses, the machine {machine:?}: {summary}");
    let keyboard: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("results").join("feedback.json")).unwrap())
            .unwrap();
    assert_eq!(keyboard["exit"], exit, "{keyboard}");
    assert_eq!(
        (keyboard["presses_positive"].as_u64(), keyboard["presses_negative"].as_u64()),
        (Some(N as u64), Some(N as u64))
    );
    let fps = keyboard["frames_per_second"].as_f64().unwrap();
    assert!(fps >= 10.0, "the dashboard redrew at {fps:.1} Hz: {keyboard}");
}

#[test]
fn key_presses_in_a_terminal_reach_the_reward_and_q_gives_the_terminal_back() {
    if !tmux_or_skip("key_presses_in_a_terminal_reach_the_reward_and_q_gives_the_terminal_back") {
        return;
    }
    let _g = isolated();
    // The machine's own timer beside the run (see `TimerProbe`).
    let probe = TimerProbe::start(Duration::from_millis(30), Duration::from_millis(10));
    let dir = press_during_a_run("kb-quit", Leave::Quit);
    let machine = probe.stop();
    check_recording(&dir);
    check_results(&dir, "quit key", &machine);
    assert_eq!(leftovers(), Vec::<String>::new(), "nothing left in shared memory");
}

#[test]
fn key_presses_reach_the_reward_and_the_run_end_gives_the_terminal_back() {
    if !tmux_or_skip("key_presses_reach_the_reward_and_the_run_end_gives_the_terminal_back") {
        return;
    }
    let _g = isolated();
    // The machine's own timer beside the run (see `TimerProbe`).
    let probe = TimerProbe::start(Duration::from_millis(30), Duration::from_millis(10));
    let dir = press_during_a_run("kb-end", Leave::RunEnds);
    let machine = probe.stop();
    check_recording(&dir);
    check_results(&dir, "run ended", &machine);
    assert_eq!(leftovers(), Vec::<String>::new(), "nothing left in shared memory");
}

#[test]
fn without_a_terminal_keyboard_mode_is_refused_and_suggests_the_teacher() {
    let _g = isolated();
    let dir = scratch("no-tty");
    let out = dir.to_str().unwrap();
    // `acrl run`, its output not a terminal (stdin closed, stdout and stderr captured).
    let o = acrl(&["run", "--mode", "realtime", "--human", "keyboard", "--name", "kb-notty", "--out", out])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("keyboard feedback needs a terminal") && e.contains("--human teacher"), "{e}");
    assert!(!dir.join("summary.json").exists(), "nothing ran");
    // Lockstep is refused too: a person cannot keep up with it.
    let o = acrl(&["run", "--human", "keyboard", "--name", "kb-notty", "--out", out]).output().unwrap();
    assert!(!o.status.success());
    assert!(stderr(&o).contains("--human keyboard needs --mode realtime"), "{}", stderr(&o));

    // Attached to a running pipeline from somewhere without a terminal.
    let run = acrl(&[
        "run", "--quiet", "--mode", "realtime", "--human", "none", "--steps", "100000", "--name", "kb-notty",
        "--out", out,
    ])
    .stdout(Stdio::null())
    .stderr(Stdio::piped())
    .spawn()
    .unwrap();
    let running = wait_status(Duration::from_secs(30), || {
        acrl(&["status", "--run", "kb-notty"]).output().is_ok_and(|o| o.status.success())
    });
    let o = acrl(&["feedback", "--run", "kb-notty", "--keyboard"]).output().unwrap();
    // The refusal leaves the run going: it is there to be stopped.
    let stopped = acrl(&["stop", "--run", "kb-notty"]).output().unwrap();
    let finished = run.wait_with_output().unwrap();
    assert!(running, "the run did not start: {}", stderr(&finished));
    assert!(stopped.status.success(), "{}", stderr(&stopped));
    assert_eq!(finished.status.code(), Some(130), "{}", stderr(&finished));
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("keyboard feedback needs a terminal")
            && e.contains("acrl swap --run kb-notty feedback teacher"),
        "{e}"
    );
    assert_eq!(leftovers(), Vec::<String>::new(), "nothing left in shared memory");
}

#[test]
fn a_swap_to_the_teacher_gives_an_attached_keyboard_its_terminal_back() {
    if !tmux_or_skip("a_swap_to_the_teacher_gives_an_attached_keyboard_its_terminal_back") {
        return;
    }
    let _g = isolated();
    let name = "kb-swap";
    let dir = scratch(name);
    // The run, with the simulated teacher, in the background, until it is stopped below. The
    // teacher has no lapses of attention, so it presses (at 2 Hz) in the seconds waited for.
    let mut run = Background(Some(
        acrl(&["run", "--quiet", "--mode", "realtime", "--rate", "33", "--steps", "100000", "--name", name])
            .args(["--set", "feedback.teacher.lapse_s=0", "--out"])
            .arg(&dir)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    ));
    let running = wait_status(Duration::from_secs(30), || {
        acrl(&["status", "--run", name]).output().is_ok_and(|o| o.status.success())
    });
    assert!(running, "the run did not start: {}", run.interrupt());
    let swap = |to: &str| {
        let o = acrl(&["swap", "--run", name, "feedback", to]).output().unwrap();
        assert!(o.status.success(), "swap to {to}: {}", stderr(&o));
    };
    swap("keyboard");

    // A person attaches from another terminal and presses a key.
    let pane = Pane::start(name);
    let exe = env!("CARGO_BIN_EXE_acrl");
    let env = common::domain().shell_env();
    pane.type_line(&format!("{env} '{exe}' feedback --run {name} --keyboard; echo acrl-exit-$?"));
    pane.wait_until("the dashboard of a running loop", Duration::from_secs(30), |s| {
        s.contains("acrl keyboard feedback") && s.contains("· running")
    });
    pane.key("+");
    pane.wait_until("the dashboard to count the press", Duration::from_secs(5), |s| {
        s.lines().any(|l| l.contains("│presses ") && l.contains("+1  -0"))
    });

    // The teacher takes over: the keyboard says so and gives the terminal back; the run goes on.
    swap("teacher");
    let screen = pane.wait_until("the keyboard to leave", Duration::from_secs(10), |s| {
        s.lines().any(|l| l.trim_end().starts_with("acrl-exit-") && !l.contains('$'))
    });
    assert!(has_line(&screen, "acrl-exit-0"), "{screen}");
    let said = |text: &str| screen.lines().any(|l| l.contains(text));
    assert!(
        said(&format!("run {name} was swapped at tick")) && said("the simulated teacher gives its feedback"),
        "{screen}"
    );
    assert!(said("1 positive and 0 negative presses from this keyboard"), "{screen}");
    assert_eq!(pane.format("#{alternate_on} #{cursor_flag}"), "0 1", "main screen, cursor shown");
    // The run goes on with the teacher for 200 ticks (6 s), then is stopped.
    let at = status_tick(name).unwrap_or(0);
    let went_on = wait_status(Duration::from_secs(60), || status_tick(name).is_some_and(|t| t > at + 200));
    assert!(went_on, "the run did not go on after the swap: {}", run.interrupt());
    let stopped = acrl(&["stop", "--run", name]).output().unwrap();
    assert!(stopped.status.success(), "{}", stderr(&stopped));
    let finished = run.0.take().unwrap().wait_with_output().unwrap();
    assert_eq!(finished.status.code(), Some(130), "stopped: {}", stderr(&finished));
    // The teacher gave feedback after the keyboard: both are in the recording.
    let sources: Vec<u64> = column_u64(&dir, "feedback", "source");
    assert!(sources.contains(&u64::from(HumanFeedback::KEYBOARD)), "the keyboard's press is recorded");
    let last_keyboard = sources.iter().rposition(|s| *s == u64::from(HumanFeedback::KEYBOARD)).unwrap();
    assert!(
        sources[last_keyboard..].contains(&u64::from(HumanFeedback::TEACHER)),
        "the teacher gives feedback after the keyboard"
    );
    assert_eq!(leftovers(), Vec::<String>::new(), "nothing left in shared memory");
}

/// A run in the background, interrupted (as Ctrl-C would) if a failed test leaves it running.
struct Background(Option<std::process::Child>);

impl Background {
    /// Interrupts the run and returns what it wrote to its standard error.
    fn interrupt(&mut self) -> String {
        let Some(child) = self.0.take() else { return String::new() };
        if let Some(pid) = rustix::process::Pid::from_raw(child.id() as i32) {
            let _ = rustix::process::kill_process(pid, rustix::process::Signal::INT);
        }
        child.wait_with_output().map(|o| stderr(&o)).unwrap_or_else(|e| e.to_string())
    }
}

impl Drop for Background {
    fn drop(&mut self) {
        self.interrupt();
    }
}

/// The value the dashboard shows beside `label`, if the row is on the screen.
fn row_value<'a>(screen: &'a str, label: &str) -> Option<&'a str> {
    let row = screen.lines().find(|l| l.contains(&format!("│{label} ")))?;
    let after = &row[row.find(label)? + label.len()..];
    Some(after.trim_end_matches([' ', '│']).trim())
}

#[test]
fn the_dashboard_shows_what_the_model_predicts_and_asks_where_it_is_unsure() {
    if !tmux_or_skip("the_dashboard_shows_what_the_model_predicts_and_asks_where_it_is_unsure") {
        return;
    }
    let _g = isolated();
    let name = "kb-model";
    let dir = scratch(name);
    let pane = Pane::start(name);
    let exe = env!("CARGO_BIN_EXE_acrl");
    pane.type_line(&format!(
        "{} '{exe}' run --mode realtime --rate 33 --human keyboard --reward human --steps {STEPS} \
         --set learner.model=true --set feedback.ask=uncertain --name {name} --out '{}' --quiet; echo acrl-exit-$?",
        common::domain().shell_env(),
        dir.display()
    ));
    // Before any press H knows nothing: it predicts 0, unsure, and asks for feedback.
    let screen = pane.wait_until("the model's rows on a running dashboard", Duration::from_secs(30), |s| {
        s.contains("· running")
            && row_value(s, "Ĥ predicts").is_some()
            && dashboard_step(s).is_some_and(|k| k >= 10)
    });
    assert_eq!(row_value(&screen, "Ĥ predicts"), Some("+0.000 (unsure)"), "{screen}");
    assert_eq!(row_value(&screen, "feedback"), Some("wanted here"), "{screen}");
    for (i, key) in ["+", "+", "+"].iter().enumerate() {
        if i > 0 {
            std::thread::sleep(BETWEEN_PRESSES);
        }
        pane.key(key);
    }
    pane.wait_until("the dashboard to count the presses", Duration::from_secs(5), |s| {
        row_value(s, "presses") == Some("+3  -0")
    });
    // The presses teach H: what it predicts of the arm's actions is no longer 0.
    let screen = pane.wait_until("H to predict the presses", Duration::from_secs(10), |s| {
        row_value(s, "Ĥ predicts").is_some_and(|v| !v.starts_with("+0.000") && !v.starts_with("-0.000"))
    });
    assert!(row_value(&screen, "  when asked").is_some_and(|v| v.ends_with("of 3")), "{screen}");
    let screen = pane.wait_until("the run to end", Duration::from_secs(40), |s| {
        s.lines().any(|l| l.trim_end().starts_with("acrl-exit-") && !l.contains('$'))
    });
    assert!(has_line(&screen, "acrl-exit-0"), "acrl run failed:\n{screen}");
    pane.assert_terminal_restored();
    // The keyboard counted the ticks it asked on and the presses given while it asked: the
    // first press came before H knew anything.
    let keyboard: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("results").join("feedback.json")).unwrap())
            .unwrap();
    assert!(keyboard["asked_ticks"].as_u64().unwrap() > 0, "{keyboard}");
    let asked = keyboard["presses_asked"].as_u64().unwrap();
    assert!((1..=3).contains(&asked), "{keyboard}");
    // The recording has what H predicted of every action.
    let h = column_u64(&dir, "action", "seq").len();
    assert_eq!(h as u64, STEPS);
    assert!(rows(&dir, "action", &["h[0]"]).iter().any(|r| r[0] != 0.0), "H's predictions are recorded");
    assert_eq!(leftovers(), Vec::<String>::new(), "nothing left in shared memory");
}

//! `acrl watch --run NAME`: the dashboard of a running run, read-only, in a real terminal (a
//! tmux pane) beside a realtime run with the simulated teacher. The watcher shows the tick
//! advancing, leaves on `q` with the run still ticking, says so and exits 0 when the run ends,
//! and gives the terminal back; an unknown run or a missing terminal is refused clearly.
//!
//! Every wait polls for a condition (the pane's content, the run's status) under a deadline.

use crate::common;

use common::tmux::{Pane, dashboard_step, has_line, tmux_or_skip};
use common::{
    PROGRESS_LIMIT, acrl, isolated, leftovers, live_nodes, status_tick, stderr, wait_for, wait_status,
};
use serde_json::Value;
use std::path::PathBuf;
use std::process::{Child, Stdio};
use std::time::Duration;

/// Starts a realtime run named `name` with the simulated teacher, long enough never to end by
/// itself here, and waits until it ticks; the run and its folder.
fn start_run(name: &str) -> (Child, PathBuf) {
    let dir = common::scratch(name);
    let args = ["run", "--quiet", "--mode", "realtime", "--steps", "1000000", "--name", name, "--out"];
    let run = acrl(&args)
        .arg(&dir)
        .args(["--human", "teacher"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    assert!(
        wait_status(PROGRESS_LIMIT, || status_tick(name).is_some_and(|k| k > 0)),
        "run {name} does not tick"
    );
    (run, dir)
}

/// Types `acrl watch --run NAME` into `pane`, in the test's domain, with its exit code after.
fn start_watch(pane: &Pane, name: &str) {
    let exe = env!("CARGO_BIN_EXE_acrl");
    pane.type_line(&format!(
        "{} '{exe}' watch --run {name}; echo watch-exit-$?",
        common::domain().shell_env()
    ));
}

/// Waits until the pane's dashboard shows run `name` running and its tick advancing (read
/// twice, the second larger); returns the second tick.
fn wait_for_ticks(pane: &Pane, name: &str) -> u64 {
    let heading = format!("acrl watch · run {name} · realtime 33 Hz · running");
    let screen = pane.wait_until("the watcher's dashboard", Duration::from_secs(30), |s| {
        s.contains(&heading) && dashboard_step(s).is_some()
    });
    let first = dashboard_step(&screen).unwrap();
    // The roles' rows come with their next announcements (ten a second at most).
    let screen = pane.wait_until("the tick to advance and the roles' rows", Duration::from_secs(10), |s| {
        dashboard_step(s).is_some_and(|k| k > first)
            && ["arm", "learner", "record"].iter().all(|r| s.contains(&format!("│{r:<15}running at tick")))
    });
    assert!(screen.contains("q, Esc or Ctrl-C: leave"), "{screen}");
    assert_eq!(pane.format("#{alternate_on}"), "1", "the dashboard draws on the alternate screen");
    dashboard_step(&screen).unwrap()
}

/// Waits until the watcher in `pane` has exited; the screen then.
fn wait_for_exit(pane: &Pane) -> String {
    pane.wait_until("the watcher to exit", Duration::from_secs(20), |s| {
        s.lines().any(|l| l.trim_end().starts_with("watch-exit-") && !l.contains('$'))
    })
}

/// The live nodes of the watchers of run `name`.
fn watchers(name: &str) -> Vec<(String, u32)> {
    live_nodes(&format!("acrl/{name}/cli-watch-"))
}

#[test]
fn a_watcher_follows_the_tick_leaves_on_q_and_the_run_goes_on_to_its_stop() {
    if !tmux_or_skip("a_watcher_follows_the_tick_leaves_on_q_and_the_run_goes_on_to_its_stop") {
        return;
    }
    let _g = isolated();
    let name = "watch-q";
    let (mut run, dir) = start_run(name);

    // Without a terminal it refuses; a name that is not running is named, beside the runs that are.
    let piped = acrl(&["watch", "--run", name]).output().unwrap();
    assert!(!piped.status.success() && stderr(&piped).contains("needs a terminal"), "{}", stderr(&piped));
    let unknown = acrl(&["watch", "--run", "nope"]).output().unwrap();
    assert!(!unknown.status.success());
    assert!(
        stderr(&unknown).contains(&format!("no run named 'nope' is running (running: {name})")),
        "{}",
        stderr(&unknown)
    );

    // The dashboard follows the run; `q` leaves it, and the run goes on ticking.
    let pane = Pane::start(name);
    start_watch(&pane, name);
    let seen = wait_for_ticks(&pane, name);
    pane.key("q");
    let screen = wait_for_exit(&pane);
    assert!(has_line(&screen, "watch-exit-0"), "{screen}");
    assert!(screen.contains(&format!("acrl watch: left run {name} at tick")), "{screen}");
    assert!(!screen.contains("acrl watch ·"), "the dashboard is left on screen:\n{screen}");
    pane.assert_terminal_restored();
    assert!(wait_for(Duration::from_secs(5), || watchers(name).is_empty()), "{:?}", watchers(name));
    assert!(run.try_wait().unwrap().is_none(), "leaving the watcher stopped the run");
    // The status may trail the dashboard's last sample by a tick; it reaches it.
    assert!(
        wait_status(Duration::from_secs(5), || status_tick(name).is_some_and(|k| k >= seen)),
        "the run is no longer past tick {seen}"
    );
    let after = status_tick(name).expect("the run answers");
    assert!(
        wait_status(Duration::from_secs(10), || status_tick(name).is_some_and(|k| k > after)),
        "the run's tick no longer advances after the watcher left"
    );

    // A second watcher sees the run end (stopped from a third terminal), says so and exits 0.
    let pane = Pane::start("watch-end");
    start_watch(&pane, name);
    wait_for_ticks(&pane, name);
    let stop = acrl(&["stop", "--run", name]).output().unwrap();
    assert!(stop.status.success(), "{}", stderr(&stop));
    let screen = wait_for_exit(&pane);
    assert!(has_line(&screen, "watch-exit-0"), "{screen}");
    assert!(screen.contains(&format!("acrl watch: run {name} has ended")), "{screen}");
    pane.assert_terminal_restored();

    // The run finished as `acrl stop` finishes one: summary, recording, nothing lost.
    let out = run.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(130), "{}", stderr(&out));
    let summary: Value = serde_json::from_slice(&std::fs::read(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["interrupted"], true, "{summary:#}");
    assert!(summary["steps"].as_u64().is_some_and(|k| k > after), "{summary:#}");
    assert_eq!(summary["recording"]["dropped"], 0, "the recorder lost nothing: {summary:#}");
    assert!(dir.join("recording.mcap").exists());
    assert!(wait_for(Duration::from_secs(5), || leftovers().is_empty()), "{:?}", leftovers());
}

#[test]
fn watching_a_run_that_is_not_running_names_it() {
    let _g = isolated();
    let o = acrl(&["watch", "--run", "absent"]).output().unwrap();
    assert!(!o.status.success());
    assert!(stderr(&o).contains("no run named 'absent' is running (no run is running)"), "{}", stderr(&o));
    let bad = acrl(&["watch", "--run", "a/b"]).output().unwrap();
    assert!(!bad.status.success() && stderr(&bad).contains("run name 'a/b'"), "{}", stderr(&bad));
    assert_eq!(leftovers(), Vec::<String>::new());
}

//! What the tests that start real `acrl` processes share: an iceoryx2 domain and a scratch
//! folder of each test's own, which every process it starts inherits (so tests run side by
//! side, in one test binary's threads or in processes of their own as under nextest), the
//! check that nothing of that domain is left on the machine, and the command.

#![allow(dead_code)]

pub mod tmux;

use acrl::pipeline::ipc;
use std::cell::RefCell;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::OnceLock;
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

thread_local! {
    /// The domain of the test running on this thread (libtest runs each test on a thread).
    static DOMAIN: RefCell<Option<Domain>> = const { RefCell::new(None) };
}

/// A test's own iceoryx2 domain: a root folder and a file prefix no other test and no other
/// run uses, so that what the test finds in shared memory is its own.
#[derive(Debug, Clone)]
pub struct Domain {
    /// iceoryx2's root folder (`ACRL_IPC_ROOT`).
    pub root: PathBuf,
    /// The prefix of every iceoryx2 file (`ACRL_IPC_PREFIX`), those in /dev/shm among them.
    pub prefix: String,
}

impl Domain {
    /// A domain no other test of any test process uses. (Short: a listener's socket lives in
    /// the root, and a socket's path may not exceed about a hundred bytes.)
    fn new() -> Self {
        static NEXT: AtomicU32 = AtomicU32::new(0);
        let n = NEXT.fetch_add(1, Ordering::Relaxed);
        let pid = std::process::id();
        Self {
            root: std::env::temp_dir().join(format!("acrl-t{pid}-{n}")),
            prefix: format!("iox2_t{pid}x{n}_"),
        }
    }

    /// The iceoryx2 configuration of the domain, for a look from the test itself.
    pub fn config(&self) -> iceoryx2::config::Config {
        ipc::domain_config(self.root.to_str(), Some(&self.prefix)).expect("a valid test domain")
    }

    /// The environment that puts a process into the domain, as `NAME='value' ...` for a shell.
    pub fn shell_env(&self) -> String {
        format!("{}='{}' {}='{}'", ipc::ROOT_VAR, self.root.display(), ipc::PREFIX_VAR, self.prefix)
    }
}

/// The feedback options (teachers, credit, H and its combinations, the reward's scale), each
/// in at least one of these sets of `--set` overrides, with the reward source they run with;
/// the tests of lockstep, crashes and swaps go through every set.
pub const FEEDBACK_OPTIONS: [(&str, &[&str]); 8] = [
    (
        "fixed+human",
        &["feedback.teacher.judge=policy", "learner.human_credit=model-bias", "feedback.ask=uncertain"],
    ),
    ("fixed+human", &["feedback.teacher.judge=direction", "learner.human_credit=model-control"]),
    ("fixed+human", &["feedback.teacher.judge=events", "learner.human_credit=model-shaping"]),
    ("fixed+human", &["learner.human_credit=model-augment"]),
    ("fixed+human", &["feedback.teacher.judge=direction", "learner.human_credit=advice"]),
    (
        "fixed+human",
        &[
            "feedback.teacher.lookback_s=0.5",
            "learner.human_credit=window",
            "learner.window_baseline=model",
            "learner.credit_span_s=0.5",
        ],
    ),
    ("human", &["learner.model=true"]),
    ("fixed", &["reward.fixed_scale=1.25"]),
];

/// One test for each set of [`FEEDBACK_OPTIONS`], `option_0` to `option_7`, each calling
/// `$check(source, sets, label)`: the sets run side by side, and a failure names its set.
macro_rules! each_feedback_option {
    ($check:path) => {
        $crate::common::each_feedback_option!(@ $check; option_0 0, option_1 1, option_2 2, option_3 3,
            option_4 4, option_5 5, option_6 6, option_7 7);
    };
    (@ $check:path; $($test:ident $i:literal),*) => {
        $(
            #[test]
            fn $test() {
                let (source, sets) = $crate::common::FEEDBACK_OPTIONS[$i];
                $check(source, sets, concat!("option-", $i));
            }
        )*
    };
}
pub(crate) use each_feedback_option;

/// The `acrl run` arguments of an option set: `--reward SOURCE --set KEY=VALUE ...`.
pub fn option_args<'a>(source: &'a str, sets: &'a [&'a str]) -> Vec<&'a str> {
    let mut args = vec!["--reward", source];
    for s in sets {
        args.extend(["--set", s]);
    }
    args
}

/// The test's own iceoryx2 domain while it is held: every `acrl` the test starts runs in it.
pub struct Isolated(());

impl Drop for Isolated {
    fn drop(&mut self) {
        DOMAIN.with(|d| *d.borrow_mut() = None);
    }
}

/// Gives the test a fresh iceoryx2 domain of its own (see [`domain`]) until the guard drops.
pub fn isolated() -> Isolated {
    DOMAIN.with(|d| *d.borrow_mut() = Some(Domain::new()));
    Isolated(())
}

/// The iceoryx2 domain of the running test (a fresh one of the thread's own when the test
/// holds no [`Isolated`]).
pub fn domain() -> Domain {
    DOMAIN.with(|d| d.borrow_mut().get_or_insert_with(Domain::new).clone())
}

/// A fresh scratch folder `<test file>/<name>` under the build's temporary directory (the file
/// of the caller: each file names its tests' folders).
#[track_caller]
pub fn scratch(name: &str) -> PathBuf {
    let file = Path::new(std::panic::Location::caller().file()).file_stem().unwrap_or_default();
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(file).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// The `acrl` executable with `args`, stdin closed, in the test's iceoryx2 domain.
pub fn acrl(args: &[&str]) -> Command {
    let d = domain();
    let mut c = Command::new(env!("CARGO_BIN_EXE_acrl"));
    c.args(args).stdin(Stdio::null()).env(ipc::ROOT_VAR, &d.root).env(ipc::PREFIX_VAR, &d.prefix);
    c
}

/// The iceoryx2 files of the test's domain: in shared memory, and its root folder (none once
/// every run of the test has ended).
pub fn leftovers() -> Vec<String> {
    let d = domain();
    let mut found: Vec<String> = std::fs::read_dir("/dev/shm")
        .map(|dir| dir.flatten().map(|e| e.file_name().to_string_lossy().to_string()).collect())
        .unwrap_or_default();
    found.retain(|n| n.starts_with(&d.prefix));
    if d.root.exists() {
        found.push(d.root.display().to_string());
    }
    found
}

/// The names and process ids of the live iceoryx2 nodes of the test's domain whose name
/// starts with `prefix`.
pub fn live_nodes(prefix: &str) -> Vec<(String, u32)> {
    ipc::live_nodes_in(&domain().config(), prefix)
}

/// The role processes that `acrl run` (process `supervisor`) has started and that are still
/// there, as (role, pid): from the moment they exist, before they have a node.
pub fn role_processes(supervisor: u32) -> Vec<(String, u32)> {
    let Ok(entries) = std::fs::read_dir("/proc") else { return Vec::new() };
    entries
        .flatten()
        .filter_map(|e| e.file_name().to_str()?.parse::<u32>().ok())
        .filter(|pid| parent_of(*pid) == Some(supervisor))
        .filter_map(|pid| {
            let cmdline = std::fs::read(format!("/proc/{pid}/cmdline")).ok()?;
            let role = cmdline.split(|b| *b == 0).nth(1)?;
            Some((String::from_utf8_lossy(role).to_string(), pid))
        })
        .collect()
}

/// Kills `acrl run` (process `supervisor`) with SIGKILL and returns the role processes it had
/// started. The supervisor is stopped first, so that no role it starts between the look and
/// the kill is missed (at start-up it starts them one after another).
pub fn kill9_supervisor(supervisor: u32) -> Vec<(String, u32)> {
    signal(supervisor, rustix::process::Signal::STOP);
    let stopped = wait_for(Duration::from_secs(10), || process_state(supervisor).is_none_or(|s| s == "T"));
    assert!(stopped, "acrl run ({supervisor}) did not stop");
    let roles = role_processes(supervisor);
    kill9(supervisor);
    roles
}

/// The state letter of process `pid` (the third field of `/proc/<pid>/stat`), if it is there.
fn process_state(pid: u32) -> Option<String> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    Some(stat[stat.rfind(')')? + 1..].split_whitespace().next()?.to_string())
}

/// The parent of process `pid` (the fourth field of `/proc/<pid>/stat`, after the command in
/// parentheses), unless it is a zombie.
fn parent_of(pid: u32) -> Option<u32> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    let mut fields = stat[stat.rfind(')')? + 1..].split_whitespace();
    let state = fields.next()?;
    if state == "Z" {
        return None;
    }
    fields.next()?.parse().ok()
}

/// Whether process `pid` is gone, zombie and all: a zombie (an orphan its new parent has not
/// reaped yet) still holds its iceoryx2 node's lock, and its run's name counts as taken.
pub fn reaped(pid: u32) -> bool {
    !Path::new(&format!("/proc/{pid}")).exists()
}

/// Whether process `pid` is still there (and not a zombie).
pub fn process_alive(pid: u32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .ok()
        .and_then(|s| s.rfind(')').map(|i| s[i + 1..].split_whitespace().next() != Some("Z")))
        .unwrap_or(false)
}

/// Sends `sig` to process `pid`.
pub fn signal(pid: u32, sig: rustix::process::Signal) {
    if let Some(pid) = rustix::process::Pid::from_raw(pid as i32) {
        let _ = rustix::process::kill_process(pid, sig);
    }
}

/// How often a test asks `acrl status`: each request costs a process, which a test polling
/// faster would take from the runs it watches.
pub const STATUS_EVERY: Duration = Duration::from_millis(50);

/// [`wait_for`] of a condition that asks `acrl status`, looking every [`STATUS_EVERY`].
pub fn wait_status(limit: Duration, cond: impl FnMut() -> bool) -> bool {
    wait_every(STATUS_EVERY, limit, cond)
}

/// The tick `acrl status` gives for run `name`, if it answers.
pub fn status_tick(name: &str) -> Option<u64> {
    let o = acrl(&["status", "--run", name]).output().ok()?;
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    let tick = text.split(", tick ").nth(1)?.split('/').next()?;
    tick.parse().ok()
}

/// How long a test waits for a run's tick, as `acrl status` reports it, to pass a mark. That
/// tick is the newest state on the disk, and a state file's sync can wait behind what other
/// processes wrote (ext4 commits every file's dirty data in one journal): under a parallel
/// suite's recordings, seconds pass between two reported ticks of a run that goes on.
pub const PROGRESS_LIMIT: Duration = Duration::from_secs(120);

/// The in-process experiment's trial of `source` under `cfg`: what an uninterrupted lockstep
/// run of `steps` ticks with `seed` gives.
pub fn in_process_outcome(
    cfg: &acrl_shared::Config,
    source: acrl_reward::RewardSource,
    seed: u64,
    steps: u64,
) -> acrl::experiment::trial::TrialOutcome {
    let mut trial = acrl::experiment::trial::Trial::new(cfg, source, seed, steps);
    for _ in 0..steps {
        trial.step();
    }
    trial.outcome()
}

/// What became of a wait for a run's progress.
#[derive(Debug, PartialEq, Eq)]
pub enum Progress {
    /// `acrl status` reported the run past the mark.
    Past,
    /// The run ended first.
    Ended,
    /// [`PROGRESS_LIMIT`] passed first.
    Late,
}

/// Waits until `acrl status` reports run `name` (process `run`) past tick `mark`, looking
/// every [`STATUS_EVERY`], and no longer than the run lasts.
pub fn wait_past(run: &mut Child, name: &str, mark: u64) -> Progress {
    let until = Instant::now() + PROGRESS_LIMIT;
    loop {
        if status_tick(name).is_some_and(|t| t > mark) {
            return Progress::Past;
        }
        if run.try_wait().ok().flatten().is_some() {
            return Progress::Ended;
        }
        if Instant::now() >= until {
            return Progress::Late;
        }
        std::thread::sleep(STATUS_EVERY);
    }
}

/// Calls `attempt` with `steps`, then with four and sixteen times as many while it gives
/// `None`: on a loaded machine a run can end before its progress is reported past the tick a
/// test acts at (a state file's sync waits behind the other tests' writes), and the test is
/// then made again with a longer run rather than failed or passed without acting.
pub fn with_longer_runs<T>(steps: u64, mut attempt: impl FnMut(u64) -> Option<T>) -> T {
    for steps in [steps, 4 * steps, 16 * steps] {
        if let Some(done) = attempt(steps) {
            return done;
        }
        eprintln!("the run of {steps} steps ended before the test could act: once more, longer");
    }
    panic!("three runs, the last of {} steps, each ended before the test could act", 16 * steps);
}

/// Polls `cond` until it holds, for at most `limit`; whether it came to hold.
pub fn wait_for(limit: Duration, cond: impl FnMut() -> bool) -> bool {
    wait_every(Duration::from_millis(10), limit, cond)
}

/// As [`wait_for`], looking every `every` (a look that costs, such as starting a tmux client,
/// is made less often).
pub fn wait_every(every: Duration, limit: Duration, mut cond: impl FnMut() -> bool) -> bool {
    let until = Instant::now() + limit;
    while Instant::now() < until {
        if cond() {
            return true;
        }
        std::thread::sleep(every);
    }
    cond()
}

/// A command's standard error, as text.
pub fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).to_string()
}

/// The standard output of a command that must have succeeded; else fails naming `what`, with
/// both outputs.
pub fn succeeded(o: &std::process::Output, what: &str) -> String {
    let stdout = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(o.status.success(), "{what}: {}\n{stdout}\n{}", o.status, stderr(o));
    stdout
}

/// The repository's folder.
pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The tests' Python interpreter, in a virtual environment made once from the pinned
/// requirements (made again when they change).
pub fn python() -> &'static Path {
    static VENV: OnceLock<PathBuf> = OnceLock::new();
    VENV.get_or_init(|| {
        let venv = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("python-venv");
        let requirements = repo().join("python").join("requirements.txt");
        let wanted = std::fs::read_to_string(&requirements).expect("python/requirements.txt");
        let stamp = venv.join("requirements.txt");
        if std::fs::read_to_string(&stamp).ok().as_deref() != Some(wanted.as_str()) {
            let _ = std::fs::remove_dir_all(&venv);
            let made = Command::new("python3").args(["-m", "venv"]).arg(&venv).status();
            assert!(made.is_ok_and(|s| s.success()), "python3 -m venv {} failed", venv.display());
            let pip = venv.join("bin").join("pip");
            let installed = Command::new(&pip)
                .args(["install", "--quiet", "--disable-pip-version-check", "-r"])
                .arg(&requirements)
                .status();
            assert!(installed.is_ok_and(|s| s.success()), "pip install -r {} failed", requirements.display());
            std::fs::write(&stamp, &wanted).unwrap();
        }
        venv.join("bin").join("python")
    })
}

/// `acrl run --quiet --name NAME --out DIR ARGS...`, started with its standard error piped.
pub fn start_run(name: &str, dir: &Path, args: &[&str]) -> Child {
    let mut all = vec!["run", "--quiet", "--name", name, "--out", dir.to_str().unwrap()];
    all.extend_from_slice(args);
    acrl(&all).stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap()
}

/// The `summary.json` of run folder `dir`.
pub fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

/// Stops `run` (a [`start_run`]) and fails the test with `what`, the run's own messages and
/// the last lines of its roles' logs.
pub fn fail(run: Child, dir: &Path, what: &str) -> ! {
    // What `acrl status` says of the run at that moment, before it is stopped.
    let name = dir.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
    let status = acrl(&["status", "--run", &name]).output().map_or_else(
        |e| format!("acrl status: {e}"),
        |o| format!("acrl status ({}): {}{}", o.status, String::from_utf8_lossy(&o.stdout), stderr(&o)),
    );
    signal(run.id(), rustix::process::Signal::INT);
    let out = run.wait_with_output().unwrap();
    let mut logs = String::new();
    for entry in std::fs::read_dir(dir.join("logs")).into_iter().flatten().flatten() {
        let text = std::fs::read_to_string(entry.path()).unwrap_or_default();
        let tail: Vec<&str> = text.lines().rev().take(5).collect();
        logs += &format!("{}:\n  {}\n", entry.path().display(), tail.join("\n  "));
    }
    panic!("{what}; the run said:\n{}\n{status}\n{logs}", stderr(&out));
}

/// `kill -9` of the process group that `run` leads (started with `process_group(0)`): the
/// supervisor and every role at once; returns when none of them is left, not even as a
/// zombie that its new parent has not reaped yet (a zombie still holds its iceoryx2 node's
/// lock: the node counts as alive).
pub fn kill_run_group(run: &mut Child) {
    let roles = role_processes(run.id());
    let pgid = rustix::process::Pid::from_raw(run.id() as i32).expect("a process id");
    rustix::process::kill_process_group(pgid, rustix::process::Signal::KILL).unwrap();
    let _ = run.wait();
    let gone = wait_for(Duration::from_secs(10), || roles.iter().all(|(_, p)| reaped(*p)));
    assert!(gone, "roles outlived kill -9 of their group: {roles:?}");
}

/// `kill -9 PID`.
pub fn kill9(pid: u32) {
    signal(pid, rustix::process::Signal::KILL);
}

/// A small deterministic random source for a test's kill schedules (the test's own seed).
pub struct Lcg(pub u64);

impl Lcg {
    /// A number in `0..n`.
    pub fn next(&mut self, n: u64) -> u64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 33) % n
    }
}

/// What this machine's scheduler allows while a realtime run goes on: a thread of the test
/// that wakes every `period`, as the run's clock does, and counts the periods it woke too late
/// to have kept a deadline (by more than `late`). A realtime test asserts the run's misses
/// against these stalls of the same moments, not zero on a host whose load it cannot control.
pub struct TimerProbe {
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    thread: std::thread::JoinHandle<TimerStalls>,
}

/// What a [`TimerProbe`] saw.
#[derive(Debug, Clone, Copy)]
pub struct TimerStalls {
    /// The periods it woke in.
    pub periods: u64,
    /// The periods lost to wake-ups later than `late` (a stall of several periods counts each).
    pub late: u64,
    /// Its latest wake-up.
    pub worst: Duration,
}

impl TimerProbe {
    /// Starts waking every `period`, counting wake-ups later than `late`.
    pub fn start(period: Duration, late: Duration) -> Self {
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let stopped = stop.clone();
        let thread = std::thread::spawn(move || {
            let mut seen = TimerStalls { periods: 0, late: 0, worst: Duration::ZERO };
            let mut due = Instant::now() + period;
            while !stopped.load(Ordering::Relaxed) {
                std::thread::sleep(due.saturating_duration_since(Instant::now()));
                let lateness = Instant::now().saturating_duration_since(due);
                seen.periods += 1;
                if lateness > late {
                    // A stall that spans periods costs the run's clock each of them.
                    seen.late += 1 + (lateness.as_nanos() / period.as_nanos()) as u64;
                }
                seen.worst = seen.worst.max(lateness);
                while due <= Instant::now() {
                    due += period;
                }
            }
            seen
        });
        Self { stop, thread }
    }

    /// Stops the probe; what it saw.
    pub fn stop(self) -> TimerStalls {
        self.stop.store(true, Ordering::Relaxed);
        self.thread.join().expect("the timer probe")
    }
}

/// The deadline misses a realtime run of `steps` ticks may have had for what `probe` saw of the
/// machine: one per period the probe lost, and one in five hundred ticks for the stalls that a
/// thread of the test can miss and a chain of processes cannot.
pub fn misses_allowed(probe: &TimerStalls, steps: u64) -> u64 {
    probe.late + steps / 500
}

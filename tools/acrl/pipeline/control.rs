//! `acrl status` and `acrl swap`: the command line's side of the supervisor's control service
//! (an iceoryx2 request-response service under `acrl/<run>/control`).

use super::ipc::{self, Ipc, Svc};
use acrl_reward::RewardSource;
use acrl_shared::HumanSource;
use acrl_shared::messages::{COMMAND_LEN, ControlRequest, ControlResponse, EXTERNAL_SOURCE, ProcessRow};
use acrl_shared::services::{Role, RunNameError, Topic, check_run_name, service_name};
use acrl_shared::status_table::{StatusRow, status_table};
use iceoryx2::prelude::*;
use serde::{Deserialize, Serialize};
use std::time::{Duration, Instant};

/// The start of the node name of a command line that talks to a run's supervisor.
pub const CLI_NODE_PREFIX: &str = "cli-";

/// How long the command line waits for the supervisor's answer.
const ANSWER_TIMEOUT: Duration = Duration::from_secs(5);

/// Why a question to a run's supervisor got no answer.
#[derive(Debug, thiserror::Error)]
pub enum ControlError {
    /// A run name that no run can have.
    #[error(transparent)]
    BadName(#[from] RunNameError),
    /// This process's own iceoryx2 node or the domain could not be opened.
    #[error(transparent)]
    Ipc(#[from] ipc::IpcError),
    /// No run of that name.
    #[error("no run named '{run}' is running")]
    NoSuchRun {
        /// The name asked for.
        run: String,
    },
    /// The run is there but its control service cannot be opened.
    #[error("cannot reach the supervisor of run '{run}' ({service}: {detail})")]
    Unreachable {
        /// The run.
        run: String,
        /// Its control service.
        service: String,
        /// iceoryx2's reason.
        detail: String,
    },
    /// A step of the request that failed on the service.
    #[error("{service}: {what}{detail}")]
    Request {
        /// The control service.
        service: String,
        /// What failed.
        what: &'static str,
        /// iceoryx2's reason.
        detail: String,
    },
    /// The supervisor did not answer in time.
    #[error("the supervisor of run '{run}' did not answer within {within:?}")]
    NoAnswer {
        /// The run.
        run: String,
        /// How long it was given.
        within: Duration,
    },
    /// A signal ended the wait.
    #[error("interrupted")]
    Interrupted,
    /// A program to swap in whose command does not fit the request.
    #[error("the command is longer than {COMMAND_LEN} bytes")]
    CommandTooLong,
}

/// Sends `req` to the supervisor of run `run` and returns its answer.
pub fn request(run: &str, req: ControlRequest) -> Result<ControlResponse, ControlError> {
    let answer = ask(run, req);
    // A question about a run that is not running leaves a domain without a node: its files go.
    ipc::remove_idle_iceoryx2_files();
    answer
}

fn ask(run: &str, req: ControlRequest) -> Result<ControlResponse, ControlError> {
    ipc::init_logging();
    check_run_name(run)?;
    let me = Ipc::new(run, &format!("{CLI_NODE_PREFIX}{}", std::process::id()))?;
    if !me.run_exists(run)? {
        return Err(ControlError::NoSuchRun { run: run.to_string() });
    }
    let service = service_name(run, Topic::Control);
    let failed = |what: &'static str, e: &dyn std::fmt::Debug| ControlError::Request {
        service: service.clone(),
        what,
        detail: format!("{e:?}"),
    };
    let client = me
        .node()
        .service_builder(&ServiceName::new(&service).map_err(|e| failed("", &e))?)
        .request_response::<ControlRequest, ControlResponse>()
        .open()
        .map_err(|e| ControlError::Unreachable {
            run: run.to_string(),
            service: service.clone(),
            detail: format!("{e:?}"),
        })?
        .client_builder()
        .create()
        .map_err(|e| failed("", &e))?;
    let pending = client.send_copy(req).map_err(|e| failed("cannot send: ", &e))?;
    let until = Instant::now() + ANSWER_TIMEOUT;
    loop {
        if let Some(resp) = pending.receive().map_err(|e| failed("", &e))? {
            return Ok(*resp);
        }
        if Instant::now() > until {
            return Err(ControlError::NoAnswer { run: run.to_string(), within: ANSWER_TIMEOUT });
        }
        // A command-line client waiting for one answer: a short sleep between looks.
        if me.node().wait(Duration::from_millis(5)).is_err() {
            return Err(ControlError::Interrupted);
        }
    }
}

/// Asks for the status of run `run`.
pub fn status(run: &str) -> Result<ControlResponse, ControlError> {
    request(run, ControlRequest::new(ControlRequest::STATUS, 0))
}

/// Asks the supervisor of `run` to swap the reward source.
pub fn swap_reward(run: &str, source: RewardSource) -> Result<ControlResponse, ControlError> {
    request(run, ControlRequest::new(ControlRequest::SWAP_REWARD, u32::from(source.code())))
}

/// Asks the supervisor of `run` to swap the reward source (`SWAP_REWARD`) or the feedback
/// source (`SWAP_FEEDBACK`) to a process of the user's, `command` (run by `sh -c`).
pub fn swap_to_command(run: &str, kind: u32, command: &str) -> Result<ControlResponse, ControlError> {
    let req = ControlRequest::new(kind, EXTERNAL_SOURCE)
        .with_command(command)
        .ok_or(ControlError::CommandTooLong)?;
    request(run, req)
}

/// Asks the supervisor of `run` to swap the human feedback source.
pub fn swap_feedback(run: &str, source: HumanSource) -> Result<ControlResponse, ControlError> {
    request(run, ControlRequest::new(ControlRequest::SWAP_FEEDBACK, source.code()))
}

/// The name of a reward source code: a built-in source's, or `exec` for a user's process.
pub use acrl_shared::messages::reward_source_name;

fn state_name(state: u32) -> &'static str {
    match state {
        ProcessRow::STARTING => "starting",
        ProcessRow::RUNNING => "running",
        ProcessRow::RETIRING => "retiring",
        ProcessRow::FINISHED => "finished",
        ProcessRow::DOWN => "down",
        _ => "?",
    }
}

/// The version of the layout of `acrl status --json`: raised when a field goes or changes its
/// meaning (a new field does not raise it).
pub const STATUS_SCHEMA: u32 = 1;

/// What `acrl status` tells of a running pipeline: `--json` prints it as it is, the table
/// ([`format_status`]) shows the same facts.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct StatusReport {
    /// [`STATUS_SCHEMA`].
    pub schema_version: u32,
    /// The run's name.
    pub run: String,
    /// `lockstep` or `realtime`.
    pub mode: String,
    /// The tick the arm has reached.
    pub tick: u64,
    /// The run's length in ticks.
    pub steps: u64,
    /// The active reward source (`fixed`, `relative`, `human`, `fixed+human`, `exec`).
    pub reward: String,
    /// The active human feedback source (`teacher`, `keyboard`, `none`).
    pub human_feedback: String,
    /// Every process of the run, one per role, two for a role in the middle of a swap.
    pub processes: Vec<ProcessStatus>,
}

/// One process of a running pipeline.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ProcessStatus {
    /// Its role (`arm`, `emg`, `features`, `reward`, `learner`, `feedback`, `record`).
    pub role: String,
    /// Its process id; none while it is down.
    pub pid: Option<u32>,
    /// Its generation, counted over restarts and swaps.
    pub generation: u32,
    /// How often its role was restarted.
    pub restarts: u32,
    /// `starting`, `running`, `retiring`, `finished` or `down`.
    pub state: String,
    /// The last tick it reported.
    pub tick: u64,
}

impl StatusReport {
    /// The supervisor's answer about run `run`, in words.
    pub fn new(run: &str, r: &ControlResponse) -> Self {
        let processes = r
            .rows()
            .iter()
            .map(|row| ProcessStatus {
                role: Role::from_code(row.role).map_or("?", Role::name).to_string(),
                pid: (row.pid != 0).then_some(row.pid),
                generation: row.generation,
                restarts: row.restarts,
                state: state_name(row.state).to_string(),
                tick: row.tick,
            })
            .collect();
        Self {
            schema_version: STATUS_SCHEMA,
            run: run.to_string(),
            mode: if r.mode == 1 { "realtime" } else { "lockstep" }.to_string(),
            tick: r.tick,
            steps: r.steps,
            reward: reward_source_name(r.reward_source).to_string(),
            human_feedback: HumanSource::from_code(r.human_source).map_or("?", HumanSource::name).to_string(),
            processes,
        }
    }

    /// The report as pretty-printed JSON, with a final line break.
    pub fn to_json(&self) -> String {
        let mut text = serde_json::to_string_pretty(self).expect("a status report serializes");
        text.push('\n');
        text
    }
}

/// The status as a table.
pub fn format_status(run: &str, r: &ControlResponse) -> String {
    let report = StatusReport::new(run, r);
    let heading = format!(
        "run {run}: {}, tick {}/{}, reward {}, human feedback {}",
        report.mode, report.tick, report.steps, report.reward, report.human_feedback
    );
    status_table(
        &heading,
        report.processes.iter().map(|p| StatusRow {
            role: &p.role,
            pid: p.pid,
            generation: p.generation,
            restarts: p.restarts,
            state: &p.state,
            tick: p.tick,
        }),
    )
}

/// The iceoryx2 flavour, for callers that name it.
pub type Service = Svc;

#[cfg(test)]
mod tests {
    use super::*;

    /// An answer about a realtime run in the middle of a reward swap, one role down.
    fn answer() -> ControlResponse {
        let mut r = ControlResponse {
            tick: 1234,
            steps: 40_000,
            n: 3,
            reward_source: u32::from(RewardSource::Relative.code()),
            human_source: HumanSource::Teacher.code(),
            mode: 1,
            ..ControlResponse::default()
        };
        let row = |role: Role, pid, generation, state| ProcessRow {
            tick: 1230,
            role: role.code(),
            pid,
            generation,
            restarts: generation,
            state,
            reserved: 0,
        };
        r.rows[0] = row(Role::Arm, 4001, 0, ProcessRow::RUNNING);
        r.rows[1] = row(Role::Reward, 4002, 0, ProcessRow::RETIRING);
        r.rows[2] = row(Role::Reward, 0, 1, ProcessRow::DOWN);
        r
    }

    #[test]
    fn the_json_report_has_every_fact_of_the_table() {
        let r = answer();
        let json = StatusReport::new("demo", &r).to_json();
        let v: serde_json::Value = serde_json::from_str(&json).unwrap();
        assert_eq!(v["schema_version"], STATUS_SCHEMA);
        assert_eq!(v["run"], "demo");
        assert_eq!(v["mode"], "realtime");
        assert_eq!((v["tick"].as_u64(), v["steps"].as_u64()), (Some(1234), Some(40_000)));
        assert_eq!((v["reward"].as_str(), v["human_feedback"].as_str()), (Some("relative"), Some("teacher")));
        let p = v["processes"].as_array().unwrap();
        assert_eq!(p.len(), 3);
        assert_eq!(
            p[0],
            serde_json::json!({"role": "arm", "pid": 4001, "generation": 0, "restarts": 0, "state": "running", "tick": 1230})
        );
        assert_eq!((p[1]["role"].as_str(), p[1]["state"].as_str()), (Some("reward"), Some("retiring")));
        assert_eq!((p[2]["pid"].is_null(), p[2]["state"].as_str()), (true, Some("down")));
        assert_eq!(serde_json::from_str::<StatusReport>(&json).unwrap(), StatusReport::new("demo", &r));

        let table = format_status("demo", &r);
        assert!(
            table.starts_with(
                "run demo: realtime, tick 1234/40000, reward relative, human feedback teacher\n"
            )
        );
        let lines: Vec<Vec<&str>> = table.lines().skip(2).map(|l| l.split_whitespace().collect()).collect();
        assert_eq!(lines[0], ["arm", "4001", "0", "0", "running", "1230"]);
        assert_eq!(lines[2], ["reward", "-", "1", "1", "down", "1230"]);
    }
}

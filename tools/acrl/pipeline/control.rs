//! `acrl status` and `acrl swap`: the command line's side of the supervisor's control service
//! (an iceoryx2 request-response service under `acrl/<run>/control`).

use super::ipc::{self, Ipc, Svc};
use acrl_reward::RewardSource;
use acrl_shared::HumanSource;
use acrl_shared::messages::{COMMAND_LEN, ControlRequest, ControlResponse, EXTERNAL_SOURCE, ProcessRow};
use acrl_shared::services::{Role, Topic, check_run_name, service_name};
use iceoryx2::prelude::*;
use std::time::{Duration, Instant};

/// The start of the node name of a command line that talks to a run's supervisor.
pub const CLI_NODE_PREFIX: &str = "cli-";

/// How long the command line waits for the supervisor's answer.
const ANSWER_TIMEOUT: Duration = Duration::from_secs(5);

/// Sends `req` to the supervisor of run `run` and returns its answer.
pub fn request(run: &str, req: ControlRequest) -> Result<ControlResponse, String> {
    let answer = ask(run, req);
    // A question about a run that is not running leaves a domain without a node: its files go.
    ipc::remove_idle_iceoryx2_files();
    answer
}

fn ask(run: &str, req: ControlRequest) -> Result<ControlResponse, String> {
    ipc::init_logging();
    check_run_name(run)?;
    let me = Ipc::new(run, &format!("{CLI_NODE_PREFIX}{}", std::process::id()))?;
    if !me.run_exists(run)? {
        return Err(format!("no run named '{run}' is running"));
    }
    let name = service_name(run, Topic::Control);
    let client = me
        .node()
        .service_builder(&ServiceName::new(&name).map_err(|e| format!("{name}: {e:?}"))?)
        .request_response::<ControlRequest, ControlResponse>()
        .open()
        .map_err(|e| format!("cannot reach the supervisor of run '{run}' ({name}: {e:?})"))?
        .client_builder()
        .create()
        .map_err(|e| format!("{name}: {e:?}"))?;
    let pending = client.send_copy(req).map_err(|e| format!("{name}: cannot send: {e:?}"))?;
    let until = Instant::now() + ANSWER_TIMEOUT;
    loop {
        if let Some(resp) = pending.receive().map_err(|e| format!("{name}: {e:?}"))? {
            return Ok(*resp);
        }
        if Instant::now() > until {
            return Err(format!("the supervisor of run '{run}' did not answer within {ANSWER_TIMEOUT:?}"));
        }
        // A command-line client waiting for one answer: a short sleep between looks.
        if me.node().wait(Duration::from_millis(5)).is_err() {
            return Err("interrupted".into());
        }
    }
}

/// Asks for the status of run `run`.
pub fn status(run: &str) -> Result<ControlResponse, String> {
    request(run, ControlRequest::new(ControlRequest::STATUS, 0))
}

/// Asks the supervisor of `run` to swap the reward source.
pub fn swap_reward(run: &str, source: RewardSource) -> Result<ControlResponse, String> {
    request(run, ControlRequest::new(ControlRequest::SWAP_REWARD, u32::from(source.code())))
}

/// Asks the supervisor of `run` to swap the reward source (`SWAP_REWARD`) or the feedback
/// source (`SWAP_FEEDBACK`) to a process of the user's, `command` (run by `sh -c`).
pub fn swap_to_command(run: &str, kind: u32, command: &str) -> Result<ControlResponse, String> {
    let req = ControlRequest::new(kind, EXTERNAL_SOURCE)
        .with_command(command)
        .ok_or_else(|| format!("the command is longer than {COMMAND_LEN} bytes"))?;
    request(run, req)
}

/// Asks the supervisor of `run` to swap the human feedback source.
pub fn swap_feedback(run: &str, source: HumanSource) -> Result<ControlResponse, String> {
    request(run, ControlRequest::new(ControlRequest::SWAP_FEEDBACK, source.code()))
}

/// The name of a reward source code: a built-in source's, or `exec` for a user's process.
pub fn reward_source_name(code: u32) -> &'static str {
    if code == EXTERNAL_SOURCE {
        return "exec";
    }
    u8::try_from(code).ok().and_then(RewardSource::from_code).map_or("?", RewardSource::name)
}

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

/// The status as a table.
pub fn format_status(run: &str, r: &ControlResponse) -> String {
    let reward = reward_source_name(r.reward_source);
    let human = HumanSource::from_code(r.human_source).map_or("?", HumanSource::name);
    let mode = if r.mode == 1 { "realtime" } else { "lockstep" };
    let mut s = format!(
        "run {run}: {mode}, tick {}/{}, reward {reward}, human feedback {human}\n{:<10} {:>8} {:>5} {:>9} {:<9} {:>8}\n",
        r.tick, r.steps, "role", "pid", "gen", "restarts", "state", "tick"
    );
    for row in r.rows() {
        let role = Role::from_code(row.role).map_or("?", Role::name);
        let pid = if row.pid == 0 { "-".to_string() } else { row.pid.to_string() };
        s += &format!(
            "{role:<10} {pid:>8} {:>5} {:>9} {:<9} {:>8}\n",
            row.generation,
            row.restarts,
            state_name(row.state),
            row.tick
        );
    }
    s
}

/// The iceoryx2 flavour, for callers that name it.
pub type Service = Svc;

//! The samples the pipeline's processes exchange: fixed-size `#[repr(C)]` payloads that
//! iceoryx2 moves through shared memory without copying or serializing.
//!
//! Every sample starts with a [`Header`]: the publisher's sequence number, the origin time of
//! the tick (or EMG sample) it belongs to, and the time it was published, all on
//! CLOCK_MONOTONIC, so that any receiver can measure its hop and the arm its sense-to-act
//! latency. Each payload has a stable iceoryx2 type name with a layout version: a process
//! built with an older layout cannot open the service and says so.

use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// The most features a block of a [`Features`] sample can carry (the tile coder's limit).
pub const MAX_ACTIVE: usize = acrl_features::MAX_ACTIVE;

/// The most joints a sample carries; a sample says how many of its slots are in use.
pub use acrl_arm::MAX_JOINTS;

/// [`HumanFeedback::joint`] of a press for every joint.
pub const ALL_JOINTS: u32 = u32::MAX;

/// The per-joint slots of a sample holding `values` in its first slots, 0 after (at most
/// [`MAX_JOINTS`] are taken).
pub fn slots(values: &[f64]) -> [f64; MAX_JOINTS] {
    std::array::from_fn(|j| values.get(j).copied().unwrap_or(0.0))
}

/// The length of the run folder path in [`RunInfo`].
pub const RUN_DIR_LEN: usize = 512;

/// What every sample starts with.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend, Serialize, Deserialize)]
#[repr(C)]
pub struct Header {
    /// The publisher's sequence number: the tick for per-tick samples, the sample index for
    /// EMG, a message counter for feedback.
    pub seq: u64,
    /// When the tick (or EMG sample) this sample belongs to began, CLOCK_MONOTONIC ns.
    pub t_origin_ns: u64,
    /// When this sample was published, CLOCK_MONOTONIC ns.
    pub t_pub_ns: u64,
    /// [`Header::END`], [`Header::WARMUP`] or 0 for an ordinary sample.
    pub flags: u32,
    /// Reserved, 0.
    pub reserved: u32,
}

impl Header {
    /// The sample closes the run: no tick follows (on the joint state its `seq` is the tick
    /// count), every role finishes.
    pub const END: u32 = 1;
    /// The sample belongs to the warm-up round before tick 0, which goes once around the loop
    /// so that every connection exists before the clock starts; it carries no data.
    pub const WARMUP: u32 = 2;

    /// An ordinary sample's header.
    pub fn new(seq: u64, t_origin_ns: u64, t_pub_ns: u64) -> Self {
        Self { seq, t_origin_ns, t_pub_ns, flags: 0, reserved: 0 }
    }

    /// The same header with `flags`.
    pub fn with_flags(self, flags: u32) -> Self {
        Self { flags, ..self }
    }

    /// Whether the sample closes the run.
    pub fn is_end(&self) -> bool {
        self.flags & Self::END != 0
    }

    /// Whether the sample belongs to the warm-up round.
    pub fn is_warmup(&self) -> bool {
        self.flags & Self::WARMUP != 0
    }
}

/// The arm's state at the start of a tick: each joint's sensed angle, demonstrated target and
/// velocity.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("acrl::JointState.v3")]
#[repr(C)]
pub struct JointState {
    /// `seq` is the tick, `t_origin_ns` the sensing time.
    pub header: Header,
    /// Each joint's sensed angle, rad.
    pub theta: [f64; MAX_JOINTS],
    /// Each joint's target angle, rad.
    pub target: [f64; MAX_JOINTS],
    /// Each joint's velocity since the tick before, rad/s.
    pub velocity: [f64; MAX_JOINTS],
    /// Deadline misses so far.
    pub misses: u32,
    /// How many joints the slots hold.
    pub joints: u32,
}

/// One raw EMG sample with each joint's conditioned control signal after it.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("acrl::EmgSample.v3")]
#[repr(C)]
pub struct EmgSample {
    /// `seq` is the sample index, `t_origin_ns` the acquisition time.
    pub header: Header,
    /// The control tick whose state this sample belongs to.
    pub tick: u64,
    /// The raw sample, one value per channel.
    pub raw: [f64; acrl_emg::CHANNELS],
    /// Each joint's `s_emg` after this sample (Section 3.1).
    pub s_emg: [f64; MAX_JOINTS],
    /// 1 on the last sample of `tick`: the tick's `s_emg` is final.
    pub closes_tick: u32,
    /// How many joints the slots hold.
    pub joints: u32,
}

/// The learner's input for a tick: the state and its tile coding `x(s)`, one block of active
/// features per joint or one of the whole state (`tiles.state`).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("acrl::Features.v3")]
#[repr(C)]
pub struct Features {
    /// `seq` is the tick.
    pub header: Header,
    /// Each joint's sensed angle, rad.
    pub theta: [f64; MAX_JOINTS],
    /// Each joint's EMG control signal.
    pub s_emg: [f64; MAX_JOINTS],
    /// `theta` normalized to [0, 1].
    pub u_theta: [f64; MAX_JOINTS],
    /// `s_emg` normalized to [0, 1].
    pub u_emg: [f64; MAX_JOINTS],
    /// The active feature indices of each block; block `b`'s first `n_active[b]` are valid.
    pub active: [[u32; MAX_ACTIVE]; MAX_JOINTS],
    /// How many indices of each block are valid.
    pub n_active: [u32; MAX_JOINTS],
    /// How many joints the slots hold.
    pub joints: u32,
    /// How many blocks of features there are: one per joint, or one.
    pub blocks: u32,
    /// How many ticks old the EMG value is (0 when fresh).
    pub emg_age: u32,
    /// Reserved, 0.
    pub reserved: u32,
}

impl Default for Features {
    fn default() -> Self {
        Self {
            header: Header::default(),
            theta: [0.0; MAX_JOINTS],
            s_emg: [0.0; MAX_JOINTS],
            u_theta: [0.0; MAX_JOINTS],
            u_emg: [0.0; MAX_JOINTS],
            active: [[0; MAX_ACTIVE]; MAX_JOINTS],
            n_active: [0; MAX_JOINTS],
            joints: 0,
            blocks: 0,
            emg_age: 0,
            reserved: 0,
        }
    }
}

impl Features {
    /// The valid indices of block `b` (none past the blocks in use).
    pub fn block(&self, b: usize) -> &[u32] {
        match (self.active.get(b), self.n_active.get(b)) {
            (Some(a), Some(&n)) if b < self.blocks as usize => &a[..(n as usize).min(MAX_ACTIVE)],
            _ => &[],
        }
    }
}

/// The reward of a tick, per joint (with `reward.scope = "arm"` the learner takes their mean).
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("acrl::Reward.v3")]
#[repr(C)]
pub struct Reward {
    /// `seq` is the tick.
    pub header: Header,
    /// What each joint's learner receives.
    pub total: [f64; MAX_JOINTS],
    /// The environment's part.
    pub env: [f64; MAX_JOINTS],
    /// The human part: the decayed trace of presses, or the tick's raw presses with
    /// `learner.human_credit = "window"`.
    pub human: [f64; MAX_JOINTS],
    /// Key presses that arrived for this tick.
    pub presses: u32,
    /// The reward source ([`acrl_reward::RewardSource::code`]).
    pub source: u32,
    /// The generation of the reward process that produced it (hot swap).
    pub generation: u32,
    /// How many joints the slots hold.
    pub joints: u32,
}

/// The source code of a process of the user's (an `exec:` source), not a built-in one: in
/// [`Reward::source`] and in a [`ControlRequest`] that swaps a reward or feedback source to one.
pub const EXTERNAL_SOURCE: u32 = 100;

impl Reward {
    /// [`Reward::source`] of a reward from a process of the user's.
    pub const EXTERNAL_SOURCE: u32 = EXTERNAL_SOURCE;
}

/// The name of reward source `code` (of [`Sources::reward_source`]): a built-in source's, `exec`
/// for a process of the user's, `?` for none known.
pub fn reward_source_name(code: u32) -> &'static str {
    if code == EXTERNAL_SOURCE {
        return "exec";
    }
    u8::try_from(code)
        .ok()
        .and_then(acrl_reward::RewardSource::from_code)
        .map_or("?", acrl_reward::RewardSource::name)
}

/// The learner's action for a tick: each joint's increment and the policy it was drawn from.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("acrl::Action.v4")]
#[repr(C)]
pub struct Action {
    /// `seq` is the tick the action is for.
    pub header: Header,
    /// Each joint's sampled angular increment `a`, before the arm clips it.
    pub a: [f64; MAX_JOINTS],
    /// Each joint's policy mean `mu`.
    pub mu: [f64; MAX_JOINTS],
    /// Each joint's policy standard deviation `sigma`.
    pub sigma: [f64; MAX_JOINTS],
    /// The TD error of each critic's update this tick (0 if none): one shared critic's in the
    /// first slot, or one per joint.
    pub delta: [f64; MAX_JOINTS],
    /// Each joint's `H(s, a)`, the press the learner's model of the person expects for this
    /// action (0 where the learner learns no model).
    pub h: [f64; MAX_JOINTS],
    /// Per joint, the least credit of presses any of this state's features has had in `H`:
    /// below `learner.model_known` it is uncertain there (0 without a model).
    pub h_known: [f64; MAX_JOINTS],
    /// What the update did: [`Action::FIRST_TICK`], [`Action::UPDATED`], [`Action::SKIPPED`].
    pub update: u32,
    /// 1 if the arm must hold instead of applying `a` (stale input).
    pub hold: u32,
    /// The source of the reward this tick's update used ([`acrl_reward::RewardSource::code`]).
    pub reward_source: u32,
    /// The generation of the reward process that produced it.
    pub reward_generation: u32,
    /// How many joints the slots hold.
    pub joints: u32,
    /// How many critics' TD errors `delta` holds.
    pub critics: u32,
}

impl Action {
    /// The first tick: nothing learned yet.
    pub const FIRST_TICK: u32 = 0;
    /// Lines 7-13 ran.
    pub const UPDATED: u32 = 1;
    /// No reward arrived in time: the update was skipped.
    pub const SKIPPED: u32 = 2;
}

/// One key press, or the mark that closes a tick's presses.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("acrl::HumanFeedback.v3")]
#[repr(C)]
pub struct HumanFeedback {
    /// `seq` counts this source's messages; `t_origin_ns` is the press time.
    pub header: Header,
    /// The tick whose reward carries the press ([`HumanFeedback::NEXT_TICK`]: the next one).
    pub due_tick: u64,
    /// `r_h`: the key's value (0 for a mark).
    pub value: f64,
    /// [`HumanFeedback::PRESS`] or [`HumanFeedback::CLOSED`].
    pub kind: u32,
    /// [`HumanFeedback::TEACHER`], [`HumanFeedback::KEYBOARD`] or [`HumanFeedback::REMOTE`].
    pub source: u32,
    /// The generation of the feedback process (hot swap).
    pub generation: u32,
    /// The joint the press is about, or [`ALL_JOINTS`].
    pub joint: u32,
}

impl HumanFeedback {
    /// A key press.
    pub const PRESS: u32 = 0;
    /// Every press due at or before `due_tick` has been sent.
    pub const CLOSED: u32 = 1;
    /// The simulated teacher.
    pub const TEACHER: u32 = 0;
    /// A person at the keyboard.
    pub const KEYBOARD: u32 = 1;
    /// A teacher on ROS 2 (or another host), through the bridge.
    pub const REMOTE: u32 = 2;
    /// `due_tick` of a live press: the first tick after it arrives.
    pub const NEXT_TICK: u64 = u64::MAX;
}

/// A sample of one of the loop's data topics: it starts with a [`Header`]. The role runtime
/// reads the header (de-duplication, hops, end marks) and sends the warm-up and end marks as
/// otherwise empty samples.
pub trait Stamped: Copy + Default + std::fmt::Debug + ZeroCopySend + 'static {
    /// The sample's header.
    fn header(&self) -> &Header;
    /// The sample's header, to set.
    fn header_mut(&mut self) -> &mut Header;
    /// The generation of the process that sent it, where the topic's `seq` counts messages
    /// per process rather than ticks (the feedback topic): receivers order its samples by
    /// generation, then `seq`. 0 for the others.
    fn generation(&self) -> u32 {
        0
    }
    /// An empty sample that carries only `header` (a warm-up echo, an end mark).
    fn marker(header: Header) -> Self {
        let mut s = Self::default();
        *s.header_mut() = header;
        s
    }
}

macro_rules! stamped {
    ($($t:ty),*) => {$(
        impl Stamped for $t {
            fn header(&self) -> &Header {
                &self.header
            }
            fn header_mut(&mut self) -> &mut Header {
                &mut self.header
            }
        }
    )*};
}

stamped!(JointState, EmgSample, Features, Reward, Action, Sources, RoleStatus, Recorded);

impl Stamped for HumanFeedback {
    fn header(&self) -> &Header {
        &self.header
    }
    fn header_mut(&mut self) -> &mut Header {
        &mut self.header
    }
    fn generation(&self) -> u32 {
        self.generation
    }
}

/// What the supervisor says is active: the reward source and the human feedback source, with
/// the generations of the processes that provide them.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend)]
#[type_name("acrl::Sources.v2")]
#[repr(C)]
pub struct Sources {
    /// `seq` counts the supervisor's announcements.
    pub header: Header,
    /// [`acrl_reward::RewardSource::code`] of the active reward process.
    pub reward_source: u32,
    /// Its generation.
    pub reward_generation: u32,
    /// [`crate::HumanSource::code`] of the active feedback source.
    pub human_source: u32,
    /// Its generation.
    pub feedback_generation: u32,
}

/// The length of a [`ControlRequest`]'s command.
pub const COMMAND_LEN: usize = 1024;

/// A request to the supervisor (`acrl status`, `acrl swap`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[type_name("acrl::ControlRequest.v3")]
#[repr(C)]
pub struct ControlRequest {
    /// [`ControlRequest::STATUS`], [`ControlRequest::SWAP_REWARD`] or [`ControlRequest::SWAP_FEEDBACK`].
    pub kind: u32,
    /// For a reward swap the [`acrl_reward::RewardSource::code`], for a feedback swap the
    /// [`crate::HumanSource::code`]; [`EXTERNAL_SOURCE`] for a process of the user's,
    /// `command`.
    pub arg: u32,
    /// Bytes of `command` in use.
    pub command_len: u32,
    /// Reserved, 0.
    pub reserved: u32,
    /// The command line of a user's process (UTF-8), for [`EXTERNAL_SOURCE`].
    pub command: [u8; COMMAND_LEN],
}

impl ControlRequest {
    /// What is running.
    pub const STATUS: u32 = 0;
    /// Replace the reward process with one of another source.
    pub const SWAP_REWARD: u32 = 1;
    /// Replace the human feedback source.
    pub const SWAP_FEEDBACK: u32 = 2;

    /// A request of `kind` with `arg` and no command.
    pub fn new(kind: u32, arg: u32) -> Self {
        Self { kind, arg, command_len: 0, reserved: 0, command: [0; COMMAND_LEN] }
    }

    /// The same request carrying `command`; `None` if it is longer than [`COMMAND_LEN`] bytes.
    pub fn with_command(self, command: &str) -> Option<Self> {
        let bytes = command.as_bytes();
        let mut out = Self { command_len: u32::try_from(bytes.len()).ok()?, ..self };
        out.command.get_mut(..bytes.len())?.copy_from_slice(bytes);
        Some(out)
    }

    /// The command it carries.
    pub fn command(&self) -> Option<&str> {
        let bytes = self.command.get(..self.command_len as usize)?;
        std::str::from_utf8(bytes).ok().filter(|c| !c.is_empty())
    }
}

/// The most processes a [`ControlResponse`] lists.
pub const MAX_PROCESSES: usize = 16;
/// The length of a [`ControlResponse`]'s message.
pub const MESSAGE_LEN: usize = 256;

/// One process in a [`ControlResponse`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend)]
#[type_name("acrl::ProcessRow.v2")]
#[repr(C)]
pub struct ProcessRow {
    /// The last tick it reported.
    pub tick: u64,
    /// [`crate::services::Role::code`].
    pub role: u32,
    /// Its process id.
    pub pid: u32,
    /// Its generation.
    pub generation: u32,
    /// How often its role was restarted.
    pub restarts: u32,
    /// [`ProcessRow::STARTING`], [`ProcessRow::RUNNING`], [`ProcessRow::RETIRING`], [`ProcessRow::FINISHED`], [`ProcessRow::DOWN`].
    pub state: u32,
    /// Reserved, 0.
    pub reserved: u32,
}

impl ProcessRow {
    /// Started, not ready yet.
    pub const STARTING: u32 = 0;
    /// Ready or running.
    pub const RUNNING: u32 = 1;
    /// Being replaced by a newer generation.
    pub const RETIRING: u32 = 2;
    /// Done.
    pub const FINISHED: u32 = 3;
    /// Crashed, waiting to be restarted.
    pub const DOWN: u32 = 4;
}

/// The supervisor's answer to a [`ControlRequest`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[type_name("acrl::ControlResponse.v2")]
#[repr(C)]
pub struct ControlResponse {
    /// The tick the arm has reached.
    pub tick: u64,
    /// The run's length.
    pub steps: u64,
    /// The processes, the first `n` valid.
    pub rows: [ProcessRow; MAX_PROCESSES],
    /// 1 if the request was carried out (or is under way), 0 if refused.
    pub ok: u32,
    /// Valid rows.
    pub n: u32,
    /// The active reward source.
    pub reward_source: u32,
    /// The active human feedback source.
    pub human_source: u32,
    /// [`crate::Mode`]: 0 lockstep, 1 realtime.
    pub mode: u32,
    /// Bytes of `message` in use.
    pub message_len: u32,
    /// What happened, in words (UTF-8).
    pub message: [u8; MESSAGE_LEN],
}

impl Default for ControlResponse {
    fn default() -> Self {
        Self {
            tick: 0,
            steps: 0,
            rows: [ProcessRow::default(); MAX_PROCESSES],
            ok: 0,
            n: 0,
            reward_source: 0,
            human_source: 0,
            mode: 0,
            message_len: 0,
            message: [0; MESSAGE_LEN],
        }
    }
}

impl ControlResponse {
    /// Sets the message, cut to fit.
    pub fn set_message(&mut self, text: &str) {
        let mut n = text.len().min(MESSAGE_LEN);
        while !text.is_char_boundary(n) {
            n -= 1;
        }
        self.message[..n].copy_from_slice(&text.as_bytes()[..n]);
        self.message_len = n as u32;
    }

    /// The message.
    pub fn message(&self) -> &str {
        std::str::from_utf8(&self.message[..(self.message_len as usize).min(MESSAGE_LEN)]).unwrap_or("")
    }

    /// The valid rows.
    pub fn rows(&self) -> &[ProcessRow] {
        &self.rows[..(self.n as usize).min(MAX_PROCESSES)]
    }
}

/// A role's announcement to the supervisor and to `acrl status`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("acrl::RoleStatus.v2")]
#[repr(C)]
pub struct RoleStatus {
    /// `seq` counts the role's announcements.
    pub header: Header,
    /// The last tick the role completed.
    pub tick: u64,
    /// The role ([`crate::services::Role::code`]).
    pub role: u32,
    /// The process id.
    pub pid: u32,
    /// [`RoleStatus::READY`], [`RoleStatus::RUNNING`], [`RoleStatus::FINISHED`], [`RoleStatus::FAILED`].
    pub state: u32,
    /// The role's generation.
    pub generation: u32,
}

impl RoleStatus {
    /// Ports open, waiting for the first tick.
    pub const READY: u32 = 0;
    /// Processing ticks.
    pub const RUNNING: u32 = 1;
    /// Done, results written.
    pub const FINISHED: u32 = 2;
    /// Gave up with an error.
    pub const FAILED: u32 = 3;
}

/// How far the run's recording is on the disk: every sample of the ticks before `header.seq`
/// is in a closed chunk of a segment. The recorder sends it after each chunk it closes; the
/// supervisor sends [`Recorded::UNRECORDED`] for a run without a recorder, or whose recorder it
/// gave up. The lockstep arm runs only so far ahead of it (see `pace::record_window`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend)]
#[type_name("acrl::Recorded.v1")]
#[repr(C)]
pub struct Recorded {
    /// `seq`: the first tick not yet durable.
    pub header: Header,
}

impl Recorded {
    /// No recorder: nothing to wait for.
    pub const UNRECORDED: u64 = u64::MAX;
}

/// What the supervisor tells every role about the run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[type_name("acrl::RunInfo.v2")]
#[repr(C)]
pub struct RunInfo {
    /// `t_origin_ns` is the epoch: tick k of a realtime run senses at `epoch + k / rate`.
    pub header: Header,
    /// The supervisor's process id.
    pub supervisor_pid: u32,
    /// Bytes of `dir` in use.
    pub dir_len: u32,
    /// The run folder (UTF-8), where the resolved `config.toml` is.
    pub dir: [u8; RUN_DIR_LEN],
}

impl RunInfo {
    /// The run folder.
    pub fn dir(&self) -> Option<std::path::PathBuf> {
        let bytes = self.dir.get(..self.dir_len as usize)?;
        std::str::from_utf8(bytes).ok().map(std::path::PathBuf::from)
    }

    /// Info for a run in `dir`; `None` if the path is longer than [`RUN_DIR_LEN`] bytes.
    pub fn new(dir: &std::path::Path, epoch_ns: u64, supervisor_pid: u32) -> Option<Self> {
        let text = dir.to_str()?.as_bytes();
        if text.len() > RUN_DIR_LEN {
            return None;
        }
        let mut buf = [0u8; RUN_DIR_LEN];
        buf[..text.len()].copy_from_slice(text);
        Some(Self {
            header: Header::new(0, epoch_ns, 0),
            supervisor_pid,
            dir_len: text.len() as u32,
            dir: buf,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn payloads_have_no_hidden_padding() {
        // Fields are laid out largest first, so the sizes are the sums of the fields.
        assert_eq!(size_of::<Header>(), 32);
        let j = MAX_JOINTS;
        assert_eq!(size_of::<JointState>(), 32 + 3 * 8 * j + 8);
        assert_eq!(size_of::<EmgSample>(), 32 + 8 + 64 + 8 * j + 8);
        assert_eq!(size_of::<Features>(), 32 + 4 * 8 * j + 4 * MAX_ACTIVE * j + 4 * j + 16);
        assert_eq!(size_of::<Reward>(), 32 + 3 * 8 * j + 16);
        assert_eq!(size_of::<Action>(), 32 + 6 * 8 * j + 24);
        assert_eq!(size_of::<Sources>(), 32 + 16);
        assert_eq!(size_of::<HumanFeedback>(), 32 + 16 + 16);
        assert_eq!(size_of::<RoleStatus>(), 32 + 8 + 16);
    }

    #[test]
    fn run_info_carries_the_run_folder() {
        let info = RunInfo::new(std::path::Path::new("/data/runs/a"), 5, 7).unwrap();
        assert_eq!(info.dir().unwrap(), std::path::PathBuf::from("/data/runs/a"));
        let long = "x".repeat(RUN_DIR_LEN + 1);
        assert!(RunInfo::new(std::path::Path::new(&long), 0, 0).is_none());
    }
}

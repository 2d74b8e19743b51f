//! The one typed configuration of a run, loaded from TOML.
//!
//! `config/paper.toml` holds every parameter of the paper and `config/realtime.toml` the
//! scheduling of the role processes (`[realtime]`, tuned for a 2-core machine); both are built
//! into the binary, the second laid over the first. A user's file is laid over them (only the
//! keys it names change), then `--set key=value` overrides, then the command line's typed
//! flags ([`crate::flags`], `--mode`, `--rate`, ...). `realtime = "kernel"`, in the
//! user's file or as `--set realtime=kernel`, drops `config/realtime.toml`: every role then
//! runs with the kernel's scheduling. Unknown keys, wrong types and out-of-range values are
//! refused with the file, the key and the value at fault, before anything runs.

use acrl_arm::{ArmParams, TrajectoryParams};
use acrl_emg::EmgParams;
use acrl_features::TileParams;
use acrl_feedback::FeedbackParams;
use acrl_learner::LearnerParams;
use acrl_reward::{RewardParams, RewardSource};
use serde::{Deserialize, Serialize};
use std::path::Path;

use crate::devices::ArmBackend;
use crate::flags::Flags;
use crate::joints::{JointEntry, JointSpec, MAX_JOINTS, PAPER_JOINT};

/// The paper's parameters, as shipped in `config/paper.toml`.
pub const PAPER_TOML: &str = include_str!("../../config/paper.toml");

/// The `[realtime]` settings laid over [`PAPER_TOML`] by default, as shipped in
/// `config/realtime.toml`.
pub const REALTIME_TOML: &str = include_str!("../../config/realtime.toml");

/// The three-link arm's joints, as shipped in `config/three_link.toml`: a run on
/// `devices.arm = "sim:three_link"` that names no joints of its own has these.
pub const THREE_LINK_TOML: &str = include_str!("../../config/three_link.toml");

/// The value of `realtime` (`realtime = "kernel"` in a file, `--set realtime=kernel`) that
/// drops [`REALTIME_TOML`]: every role gets the kernel's scheduling, and later keys under
/// `realtime` apply on top of that.
pub const REALTIME_KERNEL: &str = "kernel";

/// How the control loop is clocked.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// The next tick starts when the last tick's action has arrived, as fast as the loop closes.
    Lockstep,
    /// Ticks start on absolute deadlines at `rate_hz`.
    Realtime,
}

impl Mode {
    /// The name used in configuration and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Lockstep => "lockstep",
            Self::Realtime => "realtime",
        }
    }
}

/// Who gives the human feedback.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum HumanSource {
    /// The simulated teacher.
    Teacher,
    /// A person at the keyboard.
    Keyboard,
    /// Nobody.
    None,
}

impl HumanSource {
    /// Every source.
    pub const ALL: [Self; 3] = [Self::Teacher, Self::Keyboard, Self::None];

    /// A small stable number for messages.
    pub fn code(self) -> u32 {
        match self {
            Self::Teacher => 0,
            Self::Keyboard => 1,
            Self::None => 2,
        }
    }

    /// The inverse of [`HumanSource::code`].
    pub fn from_code(code: u32) -> Option<Self> {
        Self::ALL.into_iter().find(|s| s.code() == code)
    }

    /// The inverse of [`HumanSource::name`].
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|s| s.name() == name)
    }

    /// The name used in configuration and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Teacher => "teacher",
            Self::Keyboard => "keyboard",
            Self::None => "none",
        }
    }
}

/// How a run is driven.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunParams {
    /// Control rate (paper: ~33 Hz); also sets the simulated time of a tick, `k / rate_hz`.
    pub rate_hz: f64,
    /// Ticks in a run (paper: 40,000).
    pub steps: u64,
    /// The seed every random stream derives from.
    pub seed: u64,
    /// Sense-to-act deadline, milliseconds (paper: every ~30 ms).
    pub deadline_ms: f64,
    /// In realtime, EMG older than this makes the arm hold, milliseconds.
    pub emg_stale_ms: f64,
    /// Lockstep or realtime.
    pub mode: Mode,
    /// The reward condition.
    pub reward: RewardSource,
    /// The source of human feedback.
    pub human: HumanSource,
}

/// When the supervisor restarts a role process that has exited.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RestartPolicy {
    /// Whenever it exits before the run is over.
    Always,
    /// When it exits with an error or is killed.
    OnFailure,
    /// Never: the run goes on without it if it can (the recorder), and stops otherwise.
    Never,
}

/// How `acrl run` supervises its role processes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SupervisorParams {
    /// The restart policy of every role not named in `roles`.
    pub restart: RestartPolicy,
    /// Per-role restart policies, by role name (`arm`, `learner`, ...).
    pub roles: std::collections::BTreeMap<String, RestartPolicy>,
    /// Delay before the first restart of a role, milliseconds; doubled for every further
    /// restart that follows a crash before the role became ready again.
    pub backoff_ms: f64,
    /// The longest delay between restarts, milliseconds.
    pub max_backoff_ms: f64,
    /// Restarts of one role after which the run is given up.
    pub max_restarts: u32,
    /// Failures of one role in a row, each the same way (the same exit status and last log
    /// line, without a tick of progress between), after which the run is given up: a restart
    /// cannot help a role that fails the same way each time.
    pub max_same_failures: u32,
    /// When a reward process of the user's (`exec:`) dies, swap to this built-in source
    /// instead of restarting it; unset: restart it by its policy.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fallback_reward: Option<acrl_reward::RewardSource>,
}

/// The role names a `supervisor.roles` entry may use.
pub const ROLE_NAMES: [&str; 7] = ["emg", "features", "reward", "learner", "arm", "feedback", "record"];

impl SupervisorParams {
    /// The policy of the role named `role`.
    pub fn policy(&self, role: &str) -> RestartPolicy {
        self.roles.get(role).copied().unwrap_or(self.restart)
    }
}

/// Every parameter of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// How the run is driven.
    pub run: RunParams,
    /// Tile coding (Section 4).
    pub tiles: TileParams,
    /// Algorithm 1's parameters (Section 4).
    pub learner: LearnerParams,
    /// The joint (Section 4).
    pub arm: ArmParams,
    /// The demonstrated target trajectory.
    pub target: TrajectoryParams,
    /// EMG conditioning (Section 3.1) and the simulated EMG.
    pub emg: EmgParams,
    /// Rewards (Section 4).
    pub reward: RewardParams,
    /// Human feedback: key values and the simulated teacher.
    pub feedback: FeedbackParams,
    /// How the role processes are supervised.
    pub supervisor: SupervisorParams,
    /// Real-time settings of the role processes.
    pub realtime: crate::realtime::RealtimeParams,
    /// The hardware backends.
    pub devices: crate::devices::DeviceParams,
    /// The recording and the live view.
    #[serde(default)]
    pub record: crate::recording::RecordParams,
    /// The joints, in order; none: the paper's one joint of `[arm]`, `[target]` and `[emg]`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub joints: Vec<JointEntry>,
    /// The bridge to Zenoh.
    #[serde(default, skip_serializing_if = "crate::bridge::BridgeParams::is_default")]
    pub bridge: crate::bridge::BridgeParams,
}

/// A configuration that cannot be used: where it came from, the key and what is wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigError {
    /// The file (or `--set` on the command line) that holds the bad value.
    pub origin: String,
    /// The dotted key, e.g. `learner.alpha_mu`; empty when the whole file is unreadable.
    pub key: String,
    /// What is wrong.
    pub message: String,
}

impl std::fmt::Display for ConfigError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.key.is_empty() {
            write!(f, "{}: {}", self.origin, self.message)
        } else {
            write!(f, "{}: {}: {}", self.origin, self.key, self.message)
        }
    }
}

impl std::error::Error for ConfigError {}

/// The origin name of the built-in parameters.
const BUILT_IN: &str = "config/paper.toml (built in)";
/// The origin name of the built-in `[realtime]` settings.
const REALTIME_BUILT_IN: &str = "config/realtime.toml (built in)";
/// The origin name of command-line overrides.
const COMMAND_LINE: &str = "--set";

impl Config {
    /// The paper's configuration, with the built-in `[realtime]` settings.
    pub fn paper() -> Self {
        Self::load(None, &[]).expect("the built-in config/paper.toml is valid")
    }

    /// Loads the built-in paper parameters and `[realtime]` settings, lays `file` over them if
    /// given, then the `key=value` overrides, and validates the result. A `realtime = "kernel"`
    /// in either drops the built-in `[realtime]` settings ([`REALTIME_KERNEL`]).
    pub fn load(file: Option<&Path>, overrides: &[String]) -> Result<Self, ConfigError> {
        Self::load_with(file, overrides, &Flags::default())
    }

    /// [`Config::load`] with the command line's typed `flags` laid over the overrides: they win
    /// over the file and `--set`, and a key they set is reported as set by `--set`.
    pub fn load_with(file: Option<&Path>, overrides: &[String], flags: &Flags) -> Result<Self, ConfigError> {
        let flagged = flags.keys();
        let mut table = parse(PAPER_TOML, BUILT_IN)?;
        merge(&mut table, parse(REALTIME_TOML, REALTIME_BUILT_IN)?);
        let mut user = toml::Table::new();
        let mut origin = BUILT_IN.to_string();
        if let Some(path) = file {
            origin = path.display().to_string();
            let text = std::fs::read_to_string(path).map_err(|e| ConfigError {
                origin: origin.clone(),
                key: String::new(),
                message: format!("cannot read: {e}"),
            })?;
            user = parse(&text, &origin)?;
            if let Some(value) = user.remove("realtime") {
                match realtime_layer(value, &origin)? {
                    Some(layer) => {
                        user.insert("realtime".into(), layer);
                    }
                    None => reset_realtime(&mut table),
                }
            }
            mask(&mut user, &flagged);
            merge(&mut table, user.clone());
        }
        let mut set = toml::Table::new();
        for kv in overrides {
            let (key, value) = parse_override(kv)?;
            if key == "realtime" {
                // `--set realtime=kernel` resets the section before every other `--set` key.
                match realtime_layer(value, COMMAND_LINE)? {
                    Some(layer) => insert_dotted(&mut set, &key, layer),
                    None => reset_realtime(&mut table),
                }
                continue;
            }
            insert_dotted(&mut set, &key, value);
        }
        mask(&mut set, &flagged);
        merge(&mut table, set.clone());
        with_three_link_joints(&mut table, flags.arm.as_ref())?;
        // The origin of a bad key: whoever set it, or else whoever set something beside it
        // (reversed limits are reported on one key of the pair).
        let whose = |key: &str| -> String {
            // `joints[1].theta_0` was set by whoever set `joints`.
            let key = key.split('[').next().unwrap_or(key);
            let mut prefix = key;
            loop {
                if has_dotted(&set, prefix) || flagged.iter().any(|k| within(k, prefix)) {
                    return COMMAND_LINE.into();
                }
                if has_dotted(&user, prefix) {
                    return origin.clone();
                }
                match prefix.rsplit_once('.') {
                    Some((parent, _)) => prefix = parent,
                    None if prefix == "realtime" => return REALTIME_BUILT_IN.into(),
                    None => return BUILT_IN.into(),
                }
            }
        };
        let mut cfg: Config = serde_path_to_error::deserialize(toml::Value::Table(table)).map_err(|e| {
            let key = e.path().to_string();
            let key = if key == "." { String::new() } else { key };
            ConfigError { origin: whose(&key), key, message: e.inner().to_string() }
        })?;
        flags.apply(&mut cfg);
        cfg.validate().map_err(|(key, message)| ConfigError { origin: whose(&key), key, message })?;
        Ok(cfg)
    }

    /// Checks every section; the error names the dotted key and says what is wrong.
    pub fn validate(&self) -> Result<(), (String, String)> {
        let r = &self.run;
        let positive = [
            ("run.rate_hz", r.rate_hz),
            ("run.deadline_ms", r.deadline_ms),
            ("run.steps", r.steps as f64),
            ("run.emg_stale_ms", r.emg_stale_ms),
        ];
        for (key, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err((key.into(), format!("{v} must be > 0")));
            }
        }
        // A configuration is laid over as a TOML table ([`Config::with`]), whose integers are i64.
        for (key, v) in [("run.steps", r.steps), ("run.seed", r.seed)] {
            if i64::try_from(v).is_err() {
                return Err((key.into(), format!("{v} is more than a TOML integer holds ({})", i64::MAX)));
            }
        }
        let at = |section: &str, key: &str| format!("{section}.{key}");
        let sv = &self.supervisor;
        for (key, v) in
            [("supervisor.backoff_ms", sv.backoff_ms), ("supervisor.max_backoff_ms", sv.max_backoff_ms)]
        {
            if !(v.is_finite() && v >= 0.0) {
                return Err((key.into(), format!("{v} must be >= 0")));
            }
        }
        if sv.max_same_failures == 0 {
            return Err(("supervisor.max_same_failures".into(), "0 must be >= 1".into()));
        }
        if let Some(role) = sv.roles.keys().find(|r| !ROLE_NAMES.contains(&r.as_str())) {
            return Err((
                format!("supervisor.roles.{role}"),
                format!("'{role}' is not a role (expected one of: {})", ROLE_NAMES.join(", ")),
            ));
        }
        self.tiles.validate().map_err(|e| {
            let key = match e {
                acrl_features::TileParamsError::NoTilings
                | acrl_features::TileParamsError::TooManyActive { .. } => "tilings",
                _ => "resolutions",
            };
            (at("tiles", key), e.to_string())
        })?;
        self.learner.validate().map_err(|e| (at("learner", e.field), e.to_string()))?;
        self.arm.validate().map_err(|e| (at("arm", e.key), e.problem))?;
        self.target.validate(&self.arm).map_err(|e| (at("target", e.key), e.problem))?;
        self.emg.validate().map_err(|e| (at("emg", e.key), e.problem))?;
        self.reward.validate().map_err(|e| (at("reward", e.key), e.problem))?;
        self.feedback.validate().map_err(|e| (at("feedback", e.key), e.problem))?;
        if self.feedback.ask == acrl_feedback::Ask::Uncertain && !self.learner.learns_model() {
            return Err((
                "feedback.ask".into(),
                "\"uncertain\" asks where H, the learner's model of the presses, is uncertain: set \
                 learner.model = true or a learner.human_credit of \"model-*\""
                    .into(),
            ));
        }
        self.devices.validate().map_err(|e| (at("devices", e.key), e.problem))?;
        if matches!(self.devices.emg, crate::devices::EmgBackend::Zenoh { .. })
            && self.run.mode == Mode::Lockstep
        {
            return Err((
                "devices.emg".into(),
                format!(
                    "{}: EMG from another host comes in real time, which a lockstep tick cannot wait for: \
                     use --mode realtime",
                    self.devices.emg
                ),
            ));
        }
        if matches!(self.devices.arm, ArmBackend::Ros2 { .. }) && self.run.mode == Mode::Lockstep {
            return Err((
                "devices.arm".into(),
                format!(
                    "{}: a ROS 2 arm moves in real time, which a lockstep tick cannot wait for: use \
                     --mode realtime",
                    self.devices.arm
                ),
            ));
        }
        self.realtime.validate().map_err(|e| (at("realtime", &e.key), e.problem))?;
        self.bridge.validate(self.run.mode).map_err(|(key, problem)| (at("bridge", key), problem))?;
        self.validate_joints()
    }

    /// Checks the joints: how many, their names, each one's limits, target and channels, and
    /// what the arm's device needs of them.
    fn validate_joints(&self) -> Result<(), (String, String)> {
        if self.joints.len() > MAX_JOINTS {
            return Err((
                "joints".into(),
                format!("{} joints exceed the limit of {MAX_JOINTS}", self.joints.len()),
            ));
        }
        let joints = self.joints();
        let key = |i: usize, k: &str| {
            if self.joints.is_empty() { k.to_string() } else { format!("joints[{i}].{k}") }
        };
        for (i, j) in joints.iter().enumerate() {
            if j.name.trim().is_empty() {
                return Err((key(i, "name"), "a joint needs a name".into()));
            }
            if let Some(first) = joints[..i].iter().position(|o| o.name == j.name) {
                return Err((key(i, "name"), format!("'{}' is also the name of joint {first}", j.name)));
            }
            if self.joints.is_empty() {
                continue;
            }
            j.arm.validate().map_err(|e| (key(i, e.key), e.problem))?;
            j.target.validate(&j.arm).map_err(|e| (key(i, &format!("target.{}", e.key)), e.problem))?;
            j.channels.validate().map_err(|e| (key(i, e.key), e.problem))?;
        }
        if joints.len() > 1 {
            use acrl_features::StateLayout;
            use acrl_learner::CriticLayout;
            let shared = self.learner.critic == CriticLayout::Shared;
            if shared && self.tiles.state == StateLayout::PerJoint {
                return Err((
                    "learner.critic".into(),
                    format!(
                        "\"shared\" learns one value of the whole arm's state, but tiles.state = \"per_joint\" \
                         codes {} states apart: set tiles.state = \"whole\" or learner.critic = \"per_joint\"",
                        joints.len()
                    ),
                ));
            }
            if shared && self.reward.scope == acrl_reward::RewardScope::Joint {
                return Err((
                    "reward.scope".into(),
                    "\"joint\" gives each joint its own reward, which needs learner.critic = \"per_joint\" \
                     (a shared critic learns the arm's)"
                        .into(),
                ));
            }
        }
        if self.devices.arm == ArmBackend::ThreeLink && joints.len() != 3 {
            return Err((
                "joints".into(),
                format!(
                    "devices.arm = \"sim:three_link\" moves 3 joints (shoulder, elbow, wrist); {} are configured",
                    joints.len()
                ),
            ));
        }
        self.devices.validate_joints(&joints).map_err(|e| {
            let k = match e.joint {
                Some(i) if !self.joints.is_empty() => format!("joints[{i}].{}", e.key),
                _ => format!("devices.{}", e.key),
            };
            (k, e.problem)
        })
    }

    /// The joints of the run, every key resolved (see [`crate::joints`]).
    pub fn joints(&self) -> Vec<JointSpec> {
        let servo = self.devices.dynamixel.servo();
        let channels = self.emg.group();
        if self.joints.is_empty() {
            let name = match &self.devices.arm {
                ArmBackend::Nao { .. } => self.devices.nao.joint.clone(),
                _ => PAPER_JOINT.to_string(),
            };
            return vec![JointSpec {
                name,
                arm: self.arm.clone(),
                target: self.target.clone(),
                channels,
                servo,
            }];
        }
        self.joints
            .iter()
            .enumerate()
            .map(|(i, e)| e.resolve(i, &self.arm, &self.target, &channels, &servo))
            .collect()
    }

    /// How many joints the run has.
    pub fn joint_count(&self) -> usize {
        self.joints.len().max(1)
    }

    /// This configuration with `key=value` overrides laid over it, as `--set` lays them, and
    /// validated; an error names the key.
    pub fn with(&self, overrides: &[String]) -> Result<Self, ConfigError> {
        let mut table = parse(&self.to_toml(), BUILT_IN)?;
        let mut set = toml::Table::new();
        for kv in overrides {
            let (key, value) = parse_override(kv)?;
            insert_dotted(&mut set, &key, value);
        }
        merge(&mut table, set);
        let cfg: Config =
            serde_path_to_error::deserialize(toml::Value::Table(table)).map_err(|e| ConfigError {
                origin: COMMAND_LINE.into(),
                key: e.path().to_string(),
                message: e.inner().to_string(),
            })?;
        cfg.validate().map_err(|(key, message)| ConfigError { origin: COMMAND_LINE.into(), key, message })?;
        Ok(cfg)
    }

    /// The configuration as TOML, as written into a run folder.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a Config always serializes")
    }

    /// Parses a complete configuration written by [`Config::to_toml`].
    pub fn from_resolved(text: &str, origin: &str) -> Result<Self, ConfigError> {
        let cfg: Config = toml::from_str(text).map_err(|e| ConfigError {
            origin: origin.into(),
            key: String::new(),
            message: e.to_string(),
        })?;
        cfg.validate().map_err(|(key, message)| ConfigError { origin: origin.into(), key, message })?;
        Ok(cfg)
    }
}

/// Gives a run on the three-link arm that names no joints the arm's own
/// ([`THREE_LINK_TOML`]); the arm is `flag`'s (`--arm`) if given, else the table's.
fn with_three_link_joints(table: &mut toml::Table, flag: Option<&ArmBackend>) -> Result<(), ConfigError> {
    let three_link = match flag {
        Some(arm) => *arm == ArmBackend::ThreeLink,
        None => {
            let arm = table.get("devices").and_then(|d| d.get("arm")).and_then(|a| a.as_str());
            arm == Some(ArmBackend::ThreeLink.to_string().as_str())
        }
    };
    if !three_link || table.contains_key("joints") {
        return Ok(());
    }
    let mut built_in = parse(THREE_LINK_TOML, "config/three_link.toml (built in)")?;
    if let Some(joints) = built_in.remove("joints") {
        table.insert("joints".into(), joints);
    }
    Ok(())
}

fn parse(text: &str, origin: &str) -> Result<toml::Table, ConfigError> {
    text.parse::<toml::Table>().map_err(|e| ConfigError {
        origin: origin.into(),
        key: String::new(),
        message: e.to_string().trim_end().to_string(),
    })
}

/// A layer's value of `realtime`: `Some` table to lay over the section, or `None` for
/// [`REALTIME_KERNEL`], which resets it.
fn realtime_layer(value: toml::Value, origin: &str) -> Result<Option<toml::Value>, ConfigError> {
    match value {
        toml::Value::String(s) if s == REALTIME_KERNEL => Ok(None),
        v @ toml::Value::Table(_) => Ok(Some(v)),
        other => Err(ConfigError {
            origin: origin.into(),
            key: "realtime".into(),
            message: format!("{other}: expected a table or \"{REALTIME_KERNEL}\""),
        }),
    }
}

/// Resets `[realtime]` to the kernel's scheduling for every role (an empty section).
fn reset_realtime(table: &mut toml::Table) {
    table.insert("realtime".into(), toml::Value::Table(toml::Table::new()));
}

/// `key=value`, the value read as TOML (a number, a boolean, an array, a quoted string) or,
/// failing that, as a bare string (`--set run.reward=relative`).
fn parse_override(kv: &str) -> Result<(String, toml::Value), ConfigError> {
    let Some((key, value)) = kv.split_once('=') else {
        return Err(ConfigError {
            origin: COMMAND_LINE.into(),
            key: kv.into(),
            message: "expected key=value".into(),
        });
    };
    let (key, value) = (key.trim(), value.trim());
    let parsed = format!("v = {value}")
        .parse::<toml::Table>()
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(value.to_string()));
    Ok((key.to_string(), parsed))
}

fn insert_dotted(table: &mut toml::Table, key: &str, value: toml::Value) {
    match key.split_once('.') {
        None => {
            table.insert(key.into(), value);
        }
        Some((head, rest)) => {
            let entry = table.entry(head).or_insert_with(|| toml::Value::Table(toml::Table::new()));
            if !entry.is_table() {
                *entry = toml::Value::Table(toml::Table::new());
            }
            insert_dotted(entry.as_table_mut().expect("a table"), rest, value);
        }
    }
}

/// Leaves the flags' keys out of a layer: the built-in value stays under a flag until it is
/// laid over the loaded configuration, so a bad value in the layer is overridden, not refused,
/// as when the flags were the last `--set`.
fn mask(layer: &mut toml::Table, flagged: &[&str]) {
    fn remove_dotted(table: &mut toml::Table, key: &str) {
        match key.split_once('.') {
            None => {
                table.remove(key);
            }
            Some((head, rest)) => {
                if let Some(toml::Value::Table(t)) = table.get_mut(head) {
                    remove_dotted(t, rest);
                }
            }
        }
    }
    for key in flagged {
        remove_dotted(layer, key);
    }
}

/// Whether the dotted `key` is `prefix` or lies under it (`run.seed` within `run`).
fn within(key: &str, prefix: &str) -> bool {
    key.strip_prefix(prefix).is_some_and(|rest| rest.is_empty() || rest.starts_with('.'))
}

fn has_dotted(table: &toml::Table, key: &str) -> bool {
    match key.split_once('.') {
        None => table.contains_key(key),
        Some((head, rest)) => table.get(head).and_then(|v| v.as_table()).is_some_and(|t| has_dotted(t, rest)),
    }
}

/// Lays `over` onto `base`: tables merge key by key, anything else replaces.
fn merge(base: &mut toml::Table, over: toml::Table) {
    for (k, v) in over {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    fn file(text: &str) -> tempfile_lite::TempFile {
        tempfile_lite::TempFile::new(text)
    }

    /// A minimal temporary file for these tests (removed on drop).
    mod tempfile_lite {
        use super::*;
        pub struct TempFile(pub std::path::PathBuf);
        impl TempFile {
            pub fn new(text: &str) -> Self {
                static N: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
                let n = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let path =
                    std::env::temp_dir().join(format!("acrl-config-test-{}-{n}.toml", std::process::id()));
                std::fs::File::create(&path).unwrap().write_all(text.as_bytes()).unwrap();
                Self(path)
            }
        }
        impl Drop for TempFile {
            fn drop(&mut self) {
                let _ = std::fs::remove_file(&self.0);
            }
        }
    }

    #[test]
    fn the_paper_parameters_load() {
        let c = Config::paper();
        assert_eq!(c.learner, acrl_learner::LearnerParams::paper());
        assert_eq!(c.tiles, acrl_features::TileParams::paper());
        assert_eq!(c.reward, acrl_reward::RewardParams::paper());
        assert_eq!(c.run.steps, 40_000);
        assert_eq!(c.run.reward, RewardSource::FixedPlusHuman);
        assert_eq!((c.arm.theta_min, c.arm.theta_max, c.arm.max_step), (0.0349, 1.5446, 0.05));
        assert_eq!(c.emg.tau, 0.05);
    }

    #[test]
    fn an_overlay_changes_only_what_it_names() {
        let f = file("[learner]\nalpha_mu = 0.01\n");
        let c = Config::load(Some(&f.0), &[]).unwrap();
        assert_eq!(c.learner.alpha_mu, 0.01);
        assert_eq!(c.learner.alpha_v, 0.01);
        let c = Config::load(Some(&f.0), &["learner.alpha_mu=0.02".into(), "run.reward=relative".into()])
            .unwrap();
        assert_eq!(c.learner.alpha_mu, 0.02);
        assert_eq!(c.run.reward, RewardSource::Relative);
    }

    #[test]
    fn unknown_keys_are_refused_naming_file_and_key() {
        let f = file("[learner]\nalpah_mu = 0.01\n");
        let e = Config::load(Some(&f.0), &[]).unwrap_err();
        assert_eq!(e.origin, f.0.display().to_string());
        assert!(e.key.starts_with("learner"), "{e}");
        assert!(e.message.contains("alpah_mu"), "{e}");
        let e = Config::load(None, &["nosuch.key=1".into()]).unwrap_err();
        assert_eq!(e.origin, "--set");
    }

    #[test]
    fn wrong_types_are_refused_naming_the_key() {
        let f = file("[run]\nsteps = \"many\"\n");
        let e = Config::load(Some(&f.0), &[]).unwrap_err();
        assert_eq!(e.key, "run.steps");
        assert_eq!(e.origin, f.0.display().to_string());
        assert!(e.to_string().contains("many"), "{e}");
    }

    #[test]
    fn out_of_range_values_are_refused_with_the_value() {
        for (set, key, value) in [
            ("learner.alpha_mu=0", "learner.alpha_mu", "0"),
            ("learner.alpha_v=-0.1", "learner.alpha_v", "-0.1"),
            ("tiles.resolutions=[3, 0, 8]", "tiles.resolutions", "0"),
            ("arm.theta_min=2.0", "arm.theta_max", "2"),
            ("run.rate_hz=0", "run.rate_hz", "0"),
            ("realtime.arm.priority=120", "realtime.arm.priority", "120"),
        ] {
            let e = Config::load(None, &[set.into()]).unwrap_err();
            assert_eq!(e.key, key, "{e}");
            assert_eq!(e.origin, "--set");
            assert!(e.message.contains(value), "{e}");
        }
    }

    #[test]
    fn the_human_credit_is_set_by_name_and_a_bad_name_refused_naming_key_and_value() {
        use acrl_learner::HumanCredit;
        assert_eq!(Config::paper().learner.human_credit, HumanCredit::Trace, "the paper's");
        let c = Config::load(None, &["learner.human_credit=window".into()]).unwrap();
        assert_eq!(c.learner.human_credit, HumanCredit::Window);
        assert_eq!(Config::from_resolved(&c.to_toml(), "x").unwrap(), c);
        let c = Config::load(None, &["learner.human_credit=\"trace\"".into()]).unwrap();
        assert_eq!(c.learner.human_credit, HumanCredit::Trace);
        let e = Config::load(None, &["learner.human_credit=windows".into()]).unwrap_err();
        assert_eq!((e.origin.as_str(), e.key.as_str()), ("--set", "learner.human_credit"), "{e}");
        assert!(e.message.contains("windows") && e.message.contains("window"), "{e}");
        let e = Config::load(None, &["learner.credit_delay_max_s=0.1".into()]).unwrap_err();
        assert_eq!(e.key, "learner.credit_delay_max_s", "{e}");
        assert!(e.message.contains("0.1"), "{e}");
    }

    #[test]
    fn the_feedback_options_are_set_by_name_and_asking_where_h_is_uncertain_needs_h() {
        use acrl_feedback::{Ask, Judge};
        use acrl_learner::{HumanCredit, WindowBaseline};
        let c = Config::paper();
        assert_eq!((c.feedback.teacher.judge, c.feedback.ask), (Judge::Error, Ask::Always), "today's");
        assert!(!c.learner.learns_model() && c.reward.fixed_scale == 1.0);
        let c = Config::load(
            None,
            &[
                "feedback.teacher.judge=policy".into(),
                "learner.human_credit=model-bias".into(),
                "feedback.ask=uncertain".into(),
            ],
        )
        .unwrap();
        assert_eq!(
            (c.feedback.teacher.judge, c.learner.human_credit),
            (Judge::Policy, HumanCredit::ModelBias)
        );
        assert_eq!(Config::from_resolved(&c.to_toml(), "x").unwrap(), c);
        let e = Config::load(None, &["feedback.ask=uncertain".into()]).unwrap_err();
        assert_eq!(e.key, "feedback.ask", "{e}");
        assert!(e.message.contains("learner.model = true"), "{e}");
        assert!(Config::load(None, &["feedback.ask=uncertain".into(), "learner.model=true".into()]).is_ok());
        let e = Config::load(None, &["learner.window_baseline=model".into()]).unwrap_err();
        assert_eq!(e.key, "learner.window_baseline", "{e}");
        let c = Config::load(
            None,
            &["learner.human_credit=window".into(), "learner.window_baseline=model".into()],
        );
        assert_eq!(c.unwrap().learner.window_baseline, WindowBaseline::Model);
        let e = Config::load(None, &["learner.credit_span_s=0.5".into()]).unwrap_err();
        assert_eq!(e.key, "learner.credit_span_s", "{e}");
        let e = Config::load(None, &["feedback.teacher.judge=mood".into()]).unwrap_err();
        assert!(e.key.starts_with("feedback.teacher") && e.message.contains("mood"), "{e}");
        let e = Config::load(None, &["reward.fixed_scale=0".into()]).unwrap_err();
        assert_eq!(e.key, "reward.fixed_scale", "{e}");
    }

    #[test]
    fn overrides_laid_over_a_configuration_change_only_what_they_name() {
        let base = Config::load(None, &["run.steps=1234".into()]).unwrap();
        let c = base
            .with(&["reward.fixed_scale=1.5".into(), "feedback.teacher.judge=\"events\"".into()])
            .unwrap();
        assert_eq!((c.run.steps, c.reward.fixed_scale), (1234, 1.5));
        assert_eq!(c.feedback.teacher.judge, acrl_feedback::Judge::Events);
        assert_eq!(base.with(&[]).unwrap(), base);
        let e = base.with(&["learner.alpha_mu=0".into()]).unwrap_err();
        assert_eq!((e.origin.as_str(), e.key.as_str()), ("--set", "learner.alpha_mu"));
    }

    #[test]
    fn a_malformed_file_names_the_file() {
        let f = file("[learner\n");
        let e = Config::load(Some(&f.0), &[]).unwrap_err();
        assert_eq!(e.origin, f.0.display().to_string());
        let e = Config::load(Some(Path::new("/nonexistent/acrl.toml")), &[]).unwrap_err();
        assert!(e.message.contains("cannot read"));
    }

    #[test]
    fn the_realtime_settings_are_laid_over_the_paper_and_can_be_reset() {
        use crate::realtime::{Policy, RealtimeParams};
        use crate::services::Role;
        // config/paper.toml holds no scheduling; config/realtime.toml is laid over it by default.
        assert!(!parse(PAPER_TOML, BUILT_IN).unwrap().contains_key("realtime"));
        let built_in: toml::Table = parse(REALTIME_TOML, REALTIME_BUILT_IN).unwrap();
        let tuned = Config::paper().realtime;
        assert_eq!(tuned, built_in["realtime"].clone().try_into::<RealtimeParams>().unwrap());
        assert_eq!(tuned.for_role(Role::Arm).policy, Policy::Fifo);
        // A file's [realtime] keys change only what they name.
        let f = file("[realtime.arm]\npriority = 60\n");
        let arm = Config::load(Some(&f.0), &[]).unwrap().realtime.for_role(Role::Arm);
        assert_eq!((arm.policy, arm.priority, arm.cpus.as_slice()), (Policy::Fifo, 60, &[1][..]));
        // `realtime = "kernel"` resets the section, from a file or from the command line.
        let kernel = RealtimeParams::default();
        let f = file("realtime = \"kernel\"\n[run]\nsteps = 10\n");
        let c = Config::load(Some(&f.0), &[]).unwrap();
        assert_eq!((c.realtime, c.run.steps), (kernel.clone(), 10));
        assert_eq!(Config::load(None, &["realtime=kernel".into()]).unwrap().realtime, kernel);
        // Other `--set` keys apply on top of the reset, whatever their order.
        for sets in
            [["realtime=kernel", "realtime.arm.cpus=[1]"], ["realtime.arm.cpus=[1]", "realtime=kernel"]]
        {
            let sets: Vec<String> = sets.map(String::from).to_vec();
            let p = Config::load(None, &sets).unwrap().realtime;
            assert_eq!(p.for_role(Role::Arm).cpus, [1], "{sets:?}");
            assert_eq!(p.for_role(Role::Arm).policy, Policy::Other, "{sets:?}");
            assert_eq!(p.for_role(Role::Learner), kernel.default, "{sets:?}");
        }
        // The reset survives the run folder's config.toml.
        let c = Config::load(None, &["realtime=kernel".into()]).unwrap();
        assert_eq!(Config::from_resolved(&c.to_toml(), "x").unwrap(), c);
        // Anything else is refused, naming the key.
        let e = Config::load(None, &["realtime=fast".into()]).unwrap_err();
        assert_eq!((e.origin.as_str(), e.key.as_str()), ("--set", "realtime"));
        assert!(e.message.contains("kernel"), "{e}");
    }

    #[test]
    fn the_flags_resolve_as_the_same_keys_given_last_as_set_would() {
        use crate::devices::EmgBackend;
        let sets: Vec<String> =
            ["run.mode=lockstep", "run.rate_hz=0", "devices.arm=nonsense"].map(String::from).to_vec();
        for rate in [33.0, 0.1 + 0.2, 1e-7, 123456.789] {
            let flags = Flags {
                mode: Some(Mode::Realtime),
                rate_hz: Some(rate),
                steps: Some(77),
                seed: Some(9),
                reward: Some(RewardSource::Relative),
                human: Some(HumanSource::None),
                arm: Some(ArmBackend::ThreeLink),
                emg: Some(EmgBackend::Replay { file: "runs/a/recording.mcap".into() }),
                live: Some("[::1]:8765".parse().unwrap()),
                bridge: true,
                zenoh_config: Some("zenoh.json5".into()),
            };
            let as_sets = [
                "run.mode=\"realtime\"".to_string(),
                format!("run.rate_hz={rate:?}"),
                "run.steps=77".into(),
                "run.seed=9".into(),
                "run.reward=\"relative\"".into(),
                "run.human=\"none\"".into(),
                "devices.arm=\"sim:three_link\"".into(),
                "devices.emg=\"replay:runs/a/recording.mcap\"".into(),
                "record.live=\"[::1]:8765\"".into(),
                "bridge.enabled=true".into(),
                "bridge.zenoh_config=\"zenoh.json5\"".into(),
            ];
            let typed = Config::load_with(None, &sets, &flags).unwrap();
            let strings = Config::load(None, &[sets.clone(), as_sets.to_vec()].concat()).unwrap();
            assert_eq!(typed.to_toml(), strings.to_toml(), "rate {rate:?}");
            assert_eq!(typed.joint_count(), 3, "--arm sim:three_link brings its joints");
        }
        // A flag's bad value is refused naming its key, as `--set` gave it.
        let e = Config::load_with(None, &[], &Flags { rate_hz: Some(0.0), ..Flags::default() }).unwrap_err();
        assert_eq!(e.to_string(), "--set: run.rate_hz: 0 must be > 0");
        let e =
            Config::load_with(None, &[], &Flags { seed: Some(u64::MAX), ..Flags::default() }).unwrap_err();
        assert_eq!((e.origin.as_str(), e.key.as_str()), ("--set", "run.seed"), "{e}");
        // A file's three-link arm gives way to the flag's, joints and all.
        let f = file("[devices]\narm = \"sim:three_link\"\n");
        let c = Config::load_with(Some(&f.0), &[], &Flags { arm: Some(ArmBackend::Sim), ..Flags::default() });
        assert_eq!(c.unwrap().joint_count(), 1);
    }

    #[test]
    fn resolved_config_round_trips() {
        let c = Config::paper();
        assert_eq!(Config::from_resolved(&c.to_toml(), "x").unwrap(), c);
    }
}

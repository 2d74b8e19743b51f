//! Service names and the roles of the pipeline: every service of a run lives under
//! `acrl/<run>/`, so runs with different names never cross.

/// The environment a role process of the user's (`exec:COMMAND`) is started in: its run, its
/// role and its generation (with `ACRL_SUPERVISOR_PID` and, if the run has a domain of its
/// own, `ACRL_IPC_ROOT` and `ACRL_IPC_PREFIX`, as every role).
pub const RUN_VAR: &str = "ACRL_RUN";
pub const ROLE_VAR: &str = "ACRL_ROLE";
pub const GENERATION_VAR: &str = "ACRL_GENERATION";

/// A role whose source is `exec:COMMAND` runs COMMAND, a process of the user's.
pub const EXEC_PREFIX: &str = "exec:";

/// A pipeline role, each a separate OS process.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Role {
    /// EMG acquisition and conditioning.
    Emg,
    /// State normalization and tile coding.
    Features,
    /// The reward source.
    Reward,
    /// The actor-critic learner.
    Learner,
    /// Arm actuation; the clock of the loop.
    Arm,
    /// Human feedback (simulated teacher or keyboard).
    Feedback,
    /// The MCAP recorder.
    Record,
    /// The bridge to Zenoh (`acrl run --zenoh`): the run's topics for other hosts and ROS 2.
    Bridge,
}

impl Role {
    /// Every role of the loop, in start order: consumers before producers, the arm (the clock)
    /// last.
    pub const ALL: [Role; 7] =
        [Role::Record, Role::Emg, Role::Feedback, Role::Reward, Role::Features, Role::Learner, Role::Arm];

    /// Every role a run can have: those of the loop and the bridge, which a run has only when
    /// asked for and which starts before the loop's roles, a reader as the recorder is.
    pub const EVERY: [Role; 8] = [
        Role::Bridge,
        Role::Record,
        Role::Emg,
        Role::Feedback,
        Role::Reward,
        Role::Features,
        Role::Learner,
        Role::Arm,
    ];

    /// The name on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            Role::Emg => "emg",
            Role::Features => "features",
            Role::Reward => "reward",
            Role::Learner => "learner",
            Role::Arm => "arm",
            Role::Feedback => "feedback",
            Role::Record => "record",
            Role::Bridge => "bridge",
        }
    }

    /// A small stable number for messages.
    pub fn code(self) -> u32 {
        match self {
            Role::Emg => 0,
            Role::Features => 1,
            Role::Reward => 2,
            Role::Learner => 3,
            Role::Arm => 4,
            Role::Feedback => 5,
            Role::Record => 6,
            Role::Bridge => 7,
        }
    }

    /// The inverse of [`Role::code`].
    pub fn from_code(code: u32) -> Option<Role> {
        Role::EVERY.into_iter().find(|r| r.code() == code)
    }

    /// The inverse of [`Role::name`].
    pub fn from_name(name: &str) -> Option<Role> {
        Role::EVERY.into_iter().find(|r| r.name() == name)
    }
}

/// The data services (each also has an event service of the same name to wake receivers).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Topic {
    /// [`crate::messages::JointState`], arm to everyone.
    JointState,
    /// [`crate::messages::EmgSample`], emg to features.
    Emg,
    /// [`crate::messages::Features`], features to learner.
    Features,
    /// [`crate::messages::Reward`], reward to learner.
    Reward,
    /// [`crate::messages::Action`], learner to arm.
    Action,
    /// [`crate::messages::HumanFeedback`], feedback to reward.
    Feedback,
    /// [`crate::messages::RoleStatus`], every role to the supervisor.
    Status,
    /// [`crate::messages::RunInfo`], supervisor to every role.
    Info,
    /// An event only: the supervisor asks every role to offer its recent samples again (a
    /// restarted process's new subscribers receive them as history).
    Refresh,
    /// An event only: the arm wakes the roles that run ahead of the loop (emg, feedback),
    /// which read the joint states without a wake-up of their own, every few lockstep ticks.
    Ticks,
    /// An event only: the arm wakes the recorder, which reads every topic without a wake-up
    /// of its own, every many lockstep ticks.
    RecordTicks,
    /// Request-response: `acrl status` and `acrl swap` talk to the supervisor.
    Control,
    /// [`crate::messages::Sources`], supervisor to every role: the active reward and feedback
    /// sources and their generations.
    Sources,
    /// [`crate::messages::Recorded`], recorder (and supervisor) to the arm: how far the
    /// recording is on the disk.
    Recorded,
}

impl Topic {
    /// The topics the loop's data flows through (the recorder records these).
    pub const DATA: [Topic; 6] =
        [Topic::JointState, Topic::Emg, Topic::Features, Topic::Reward, Topic::Action, Topic::Feedback];

    /// The last part of the service name, and the recording's topic name.
    pub fn name(self) -> &'static str {
        match self {
            Topic::JointState => "joint_state",
            Topic::Emg => "emg",
            Topic::Features => "features",
            Topic::Reward => "reward",
            Topic::Action => "action",
            Topic::Feedback => "feedback",
            Topic::Status => "status",
            Topic::Info => "info",
            Topic::Refresh => "refresh",
            Topic::Ticks => "ticks",
            Topic::RecordTicks => "record_ticks",
            Topic::Control => "control",
            Topic::Sources => "sources",
            Topic::Recorded => "recorded",
        }
    }
}

/// The longest run name accepted.
pub const MAX_RUN_NAME: usize = 48;

/// Why a run name cannot be used: it would not make a service name of its own.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RunNameError {
    /// Empty, too long, or with a character other than a letter, a digit, `-` or `_`.
    #[error("run name '{name}' must be 1 to {max} letters, digits, '-' or '_'", max = MAX_RUN_NAME)]
    Invalid {
        /// The name given.
        name: String,
    },
}

/// Checks a run name: 1 to 48 letters, digits, `-` or `_`.
pub fn check_run_name(name: &str) -> Result<(), RunNameError> {
    let ok = !name.is_empty()
        && name.len() <= MAX_RUN_NAME
        && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
    if ok { Ok(()) } else { Err(RunNameError::Invalid { name: name.to_string() }) }
}

/// The service name of `topic` in run `run`: `acrl/<run>/<topic>`.
pub fn service_name(run: &str, topic: Topic) -> String {
    format!("acrl/{run}/{}", topic.name())
}

/// The topics a dashboard from another terminal (`acrl watch`) reads. Their publishers also
/// send each sample to a lossy copy of the topic, [`watch_service_name`], so that a watcher
/// never makes the loop wait (the topics themselves never drop a sample: a subscriber that
/// falls behind holds its publisher up).
pub const WATCHED: [Topic; 3] = [Topic::JointState, Topic::Action, Topic::Reward];

/// The service name of the lossy copy of `topic` in run `run`: `acrl/<run>/watch/<topic>`.
pub fn watch_service_name(run: &str, topic: Topic) -> String {
    format!("acrl/{run}/watch/{}", topic.name())
}

/// The iceoryx2 node name of a role in a run: `acrl/<run>/<role>`.
pub fn node_name(run: &str, role: &str) -> String {
    format!("acrl/{run}/{role}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_are_namespaced() {
        for r in Role::EVERY {
            assert_eq!(Role::from_name(r.name()), Some(r));
            assert_eq!(Role::from_code(r.code()), Some(r));
        }
        assert_eq!(service_name("a", Topic::Action), "acrl/a/action");
        assert_ne!(service_name("a", Topic::Action), service_name("b", Topic::Action));
        assert_eq!(watch_service_name("a", Topic::Action), "acrl/a/watch/action");
        // A run name has no '/': no run's topic is another run's copy.
        assert!(check_run_name("a/watch").is_err());
    }

    #[test]
    fn run_names_are_checked() {
        assert!(check_run_name("paper-1_a").is_ok());
        for bad in ["", "a/b", "a b", "x".repeat(49).as_str(), "ä"] {
            assert!(check_run_name(bad).is_err(), "{bad}");
        }
        let e = check_run_name("a/b").unwrap_err();
        assert_eq!(e.to_string(), "run name 'a/b' must be 1 to 48 letters, digits, '-' or '_'");
    }
}

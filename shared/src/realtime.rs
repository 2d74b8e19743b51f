//! Real-time settings of the role processes, from the `[realtime]` section of the
//! configuration: per role, the scheduling policy and priority, the CPUs it may run on,
//! whether it locks its memory, whether it pre-faults what the hot path touches, and how fast
//! an idle CPU must be able to wake while it runs.
//!
//! `[realtime.default]` applies to every role; `[realtime.<role>]` (`arm`, `emg`, `features`,
//! `reward`, `learner`, `feedback`, `record`) overrides any of its keys for one role. The
//! settings are requests: the role process applies what the system grants and records what it
//! obtained (`node/src/rt.rs`). The built-in settings are `config/realtime.toml`
//! (see [`crate::config`]); an empty section is the kernel's defaults.

use crate::services::Role;
use serde::{Deserialize, Serialize};

/// The scheduling policy of a role's thread.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Policy {
    /// `SCHED_OTHER`, the kernel's fair scheduler; `priority` is the nice value.
    Other,
    /// `SCHED_FIFO`: runs until it blocks, ahead of every `SCHED_OTHER` thread.
    Fifo,
    /// `SCHED_RR`: `SCHED_FIFO` with a time slice among threads of equal priority.
    Rr,
}

impl Policy {
    /// The name used in configuration and in results.
    pub fn name(self) -> &'static str {
        match self {
            Self::Other => "other",
            Self::Fifo => "fifo",
            Self::Rr => "rr",
        }
    }

    /// Whether this is a real-time policy (FIFO or RR), whose priority is 1..=99.
    pub fn is_realtime(self) -> bool {
        matches!(self, Self::Fifo | Self::Rr)
    }

    /// The priorities this policy accepts: 1..=99 for FIFO and RR (Linux's range), the nice
    /// values -20..=19 for OTHER.
    pub fn priority_range(self) -> std::ops::RangeInclusive<i32> {
        if self.is_realtime() { 1..=99 } else { -20..=19 }
    }
}

/// The settings one role runs with (the default with the role's overrides applied).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoleRealtime {
    /// The scheduling policy.
    pub policy: Policy,
    /// For `fifo` and `rr` the real-time priority, 1..=99; for `other` the nice value,
    /// -20..=19 (0 is the usual).
    pub priority: i32,
    /// The CPUs the role may run on; empty means any.
    pub cpus: Vec<usize>,
    /// Lock every current and future page in memory (`mlockall`), so the hot path never
    /// waits for a page to come back.
    pub mlockall: bool,
    /// Touch a stack reserve and a heap reserve before the loop starts, so their first use on
    /// the hot path does not page-fault.
    pub prefault: bool,
    /// While the role runs, keep every CPU out of the idle states that take longer than this
    /// to wake from (a Linux PM QoS request, `/dev/cpu_dma_latency`); 0 makes an idle CPU
    /// poll instead of halting.
    #[serde(default, skip_serializing_if = "WakeupLatency::is_kernel")]
    pub wakeup_latency_us: WakeupLatency,
}

/// The `wakeup_latency_us` setting: a bound in microseconds, or `"kernel"`, no request (the
/// kernel's choice, the default).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum WakeupLatency {
    /// No request.
    #[default]
    Kernel,
    /// No CPU enters an idle state slower than this many microseconds to wake from.
    Us(u32),
}

impl WakeupLatency {
    /// Whether no request is made.
    pub fn is_kernel(&self) -> bool {
        *self == Self::Kernel
    }

    /// The bound, if one is requested.
    pub fn us(self) -> Option<u32> {
        match self {
            Self::Kernel => None,
            Self::Us(us) => Some(us),
        }
    }
}

impl Serialize for WakeupLatency {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Self::Kernel => s.serialize_str("kernel"),
            Self::Us(us) => s.serialize_u32(*us),
        }
    }
}

fn out_of_range<E: serde::de::Error>(v: impl std::fmt::Display) -> E {
    E::custom(format!("{v}: expected microseconds from 0 to {} or \"kernel\"", u32::MAX))
}

impl<'de> Deserialize<'de> for WakeupLatency {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl serde::de::Visitor<'_> for V {
            type Value = WakeupLatency;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("microseconds (0 or more) or \"kernel\"")
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<Self::Value, E> {
                u32::try_from(v).map(WakeupLatency::Us).map_err(|_| out_of_range(v))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<Self::Value, E> {
                u32::try_from(v).map(WakeupLatency::Us).map_err(|_| out_of_range(v))
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<Self::Value, E> {
                match v {
                    "kernel" => Ok(WakeupLatency::Kernel),
                    other => Err(E::custom(format!(
                        "\"{other}\": expected microseconds (0 or more) or \"kernel\""
                    ))),
                }
            }
        }
        d.deserialize_any(V)
    }
}

impl Default for RoleRealtime {
    /// The kernel's defaults: SCHED_OTHER at nice 0, any CPU, nothing locked or pre-faulted.
    fn default() -> Self {
        Self {
            policy: Policy::Other,
            priority: 0,
            cpus: Vec::new(),
            mlockall: false,
            prefault: false,
            wakeup_latency_us: WakeupLatency::Kernel,
        }
    }
}

/// One role's overrides: every key it names replaces the default's.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoleOverride {
    /// Replaces `default.policy`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub policy: Option<Policy>,
    /// Replaces `default.priority`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub priority: Option<i32>,
    /// Replaces `default.cpus`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cpus: Option<Vec<usize>>,
    /// Replaces `default.mlockall`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mlockall: Option<bool>,
    /// Replaces `default.prefault`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prefault: Option<bool>,
    /// Replaces `default.wakeup_latency_us`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wakeup_latency_us: Option<WakeupLatency>,
}

impl RoleOverride {
    /// Whether it overrides nothing.
    pub fn is_empty(&self) -> bool {
        self == &Self::default()
    }

    /// `base` with these overrides applied.
    pub fn over(&self, base: &RoleRealtime) -> RoleRealtime {
        RoleRealtime {
            policy: self.policy.unwrap_or(base.policy),
            priority: self.priority.unwrap_or(base.priority),
            cpus: self.cpus.clone().unwrap_or_else(|| base.cpus.clone()),
            mlockall: self.mlockall.unwrap_or(base.mlockall),
            prefault: self.prefault.unwrap_or(base.prefault),
            wakeup_latency_us: self.wakeup_latency_us.unwrap_or(base.wakeup_latency_us),
        }
    }
}

/// The `[realtime]` section: a default and per-role overrides.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RealtimeParams {
    /// What every role gets unless it overrides a key.
    #[serde(default)]
    pub default: RoleRealtime,
    /// Overrides of the arm (the clock of the loop).
    #[serde(default, skip_serializing_if = "RoleOverride::is_empty")]
    pub arm: RoleOverride,
    /// Overrides of the EMG role.
    #[serde(default, skip_serializing_if = "RoleOverride::is_empty")]
    pub emg: RoleOverride,
    /// Overrides of the features role.
    #[serde(default, skip_serializing_if = "RoleOverride::is_empty")]
    pub features: RoleOverride,
    /// Overrides of the reward role.
    #[serde(default, skip_serializing_if = "RoleOverride::is_empty")]
    pub reward: RoleOverride,
    /// Overrides of the learner.
    #[serde(default, skip_serializing_if = "RoleOverride::is_empty")]
    pub learner: RoleOverride,
    /// Overrides of the feedback role.
    #[serde(default, skip_serializing_if = "RoleOverride::is_empty")]
    pub feedback: RoleOverride,
    /// Overrides of the recorder.
    #[serde(default, skip_serializing_if = "RoleOverride::is_empty")]
    pub record: RoleOverride,
    /// Overrides of the bridge to Zenoh.
    #[serde(default, skip_serializing_if = "RoleOverride::is_empty")]
    pub bridge: RoleOverride,
}

/// A setting at fault: its key below `realtime` (e.g. `arm.priority`) and what is wrong.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RealtimeError {
    /// The key below `realtime`, e.g. `default.cpus` or `arm.priority`.
    pub key: String,
    /// What is wrong with its value.
    pub problem: String,
}

impl std::fmt::Display for RealtimeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.key, self.problem)
    }
}

impl std::error::Error for RealtimeError {}

/// The most CPUs an affinity mask can name (glibc's and the kernel's `CPU_SETSIZE`).
pub const MAX_CPUS: usize = 1024;

impl RealtimeParams {
    /// The overrides of `role`.
    pub fn overrides(&self, role: Role) -> &RoleOverride {
        match role {
            Role::Arm => &self.arm,
            Role::Emg => &self.emg,
            Role::Features => &self.features,
            Role::Reward => &self.reward,
            Role::Learner => &self.learner,
            Role::Feedback => &self.feedback,
            Role::Record => &self.record,
            Role::Bridge => &self.bridge,
        }
    }

    /// The settings `role` runs with: the default with the role's overrides applied.
    pub fn for_role(&self, role: Role) -> RoleRealtime {
        self.overrides(role).over(&self.default)
    }

    /// Checks the default and every role's resolved settings. The key named is the one to
    /// change: the role's own if it set it, else the default's.
    pub fn validate(&self) -> Result<(), RealtimeError> {
        check("default", &self.default, &RoleOverride::default())?;
        for role in Role::EVERY {
            let o = self.overrides(role);
            check(role.name(), &o.over(&self.default), o)?;
        }
        Ok(())
    }
}

/// Checks one role's resolved settings; `own` says which keys the role set itself. The default
/// is checked first, so a role's settings can only fail on a key it set (or, for the priority,
/// on a policy it set that the default's priority does not suit).
fn check(section: &str, s: &RoleRealtime, own: &RoleOverride) -> Result<(), RealtimeError> {
    let range = s.policy.priority_range();
    if !range.contains(&s.priority) {
        let (lo, hi) = (range.start(), range.end());
        let problem = if own.policy.is_some() && own.priority.is_none() {
            format!(
                "policy \"{}\" needs a priority in {lo}..={hi}, and the one inherited from default.priority is {}",
                s.policy.name(),
                s.priority
            )
        } else {
            let meaning = if s.policy.is_realtime() { "real-time priority" } else { "nice value" };
            format!(
                "{} is out of range for policy \"{}\" (a {meaning} in {lo}..={hi})",
                s.priority,
                s.policy.name()
            )
        };
        return Err(RealtimeError { key: format!("{section}.priority"), problem });
    }
    for (i, &cpu) in s.cpus.iter().enumerate() {
        let problem = if cpu >= MAX_CPUS {
            format!("CPU {cpu} is beyond the largest CPU number, {}", MAX_CPUS - 1)
        } else if s.cpus[..i].contains(&cpu) {
            format!("CPU {cpu} is listed twice")
        } else {
            continue;
        };
        return Err(RealtimeError { key: format!("{section}.cpus"), problem });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<RealtimeParams, toml::de::Error> {
        toml::from_str(text)
    }

    #[test]
    fn overrides_replace_only_the_keys_they_name() {
        let p = parse(
            "[default]\npolicy = \"other\"\npriority = 0\ncpus = []\nmlockall = true\nprefault = true\n\
             [arm]\npolicy = \"fifo\"\npriority = 80\n[record]\ncpus = [1]\nmlockall = false\n",
        )
        .unwrap();
        p.validate().unwrap();
        let arm = p.for_role(Role::Arm);
        assert_eq!((arm.policy, arm.priority, arm.mlockall, arm.prefault), (Policy::Fifo, 80, true, true));
        assert!(arm.cpus.is_empty());
        let rec = p.for_role(Role::Record);
        assert_eq!((rec.policy, rec.cpus.as_slice(), rec.mlockall), (Policy::Other, &[1][..], false));
        assert_eq!(p.for_role(Role::Learner), p.default);
    }

    #[test]
    fn the_wakeup_latency_is_microseconds_or_kernel() {
        let base =
            "[default]\npolicy = \"other\"\npriority = 0\ncpus = []\nmlockall = false\nprefault = false\n";
        let p = parse(&format!("{base}[arm]\nwakeup_latency_us = 0\n")).unwrap();
        assert_eq!(p.for_role(Role::Arm).wakeup_latency_us, WakeupLatency::Us(0));
        assert_eq!(p.for_role(Role::Emg).wakeup_latency_us, WakeupLatency::Kernel, "unset: no request");
        // An override can take the request back, as the benchmark's kernel-default runs do.
        let p =
            parse(&format!("{base}wakeup_latency_us = 5\n[arm]\nwakeup_latency_us = \"kernel\"\n")).unwrap();
        assert_eq!(
            (p.default.wakeup_latency_us.us(), p.for_role(Role::Arm).wakeup_latency_us.us()),
            (Some(5), None)
        );
        let again: RealtimeParams = toml::from_str(&toml::to_string(&p).unwrap()).unwrap();
        assert_eq!(again, p, "written as read");
        for bad in ["-1", "\"fast\"", "1.5", "4294967296"] {
            let e = parse(&format!("{base}[arm]\nwakeup_latency_us = {bad}\n")).unwrap_err().to_string();
            assert!(e.contains("wakeup_latency_us") && e.contains("kernel"), "{bad}: {e}");
        }
    }

    #[test]
    fn the_built_in_defaults_of_realtime_toml() {
        let p = crate::Config::paper().realtime;
        p.validate().unwrap();
        // The tick's path shares CPU 1 under SCHED_FIFO; the rest runs on CPU 0.
        for role in [Role::Arm, Role::Features, Role::Learner, Role::Reward] {
            let s = p.for_role(role);
            assert_eq!((s.policy, s.priority, s.cpus.as_slice()), (Policy::Fifo, 50, &[1][..]), "{role:?}");
        }
        for role in [Role::Emg, Role::Feedback, Role::Record] {
            assert_eq!(p.for_role(role).cpus, [0], "{role:?}");
        }
        assert!(p.default.mlockall && p.default.prefault);
        // A resolved configuration carries the section through config.toml unchanged.
        let cfg = crate::Config::paper();
        assert_eq!(crate::Config::from_resolved(&cfg.to_toml(), "test").unwrap().realtime, p);
    }

    #[test]
    fn round_trips_through_toml_without_empty_overrides() {
        let mut p = RealtimeParams::default();
        p.learner.policy = Some(Policy::Rr);
        p.learner.priority = Some(10);
        let text = toml::to_string(&p).unwrap();
        assert!(!text.contains("[arm]"), "{text}");
        assert!(text.contains("[learner]"), "{text}");
        assert_eq!(parse(&text).unwrap(), p);
        // An empty section is the kernel's defaults.
        assert_eq!(parse("").unwrap(), RealtimeParams::default());
    }

    #[test]
    fn bad_values_name_their_key() {
        let err = |text: &str| parse(text).unwrap().validate().unwrap_err();
        let e = err(
            "[default]\npolicy = \"fifo\"\npriority = 0\ncpus = []\nmlockall = false\nprefault = false\n",
        );
        assert_eq!(e.key, "default.priority");
        assert!(e.problem.contains("1..=99"), "{e}");
        // The role changed the policy only: its priority (inherited) must be set.
        let e = err("[arm]\npolicy = \"fifo\"\n");
        assert_eq!(e.key, "arm.priority");
        assert!(e.problem.contains("inherited from default.priority is 0"), "{e}");
        let e = err("[learner]\npriority = 120\npolicy = \"rr\"\n");
        assert_eq!(e.key, "learner.priority");
        let e = err("[emg]\npriority = -21\n");
        assert_eq!(e.key, "emg.priority");
        assert!(e.problem.contains("nice value"), "{e}");
        let e = err("[features]\ncpus = [0, 0]\n");
        assert_eq!(e.key, "features.cpus");
        assert!(e.problem.contains("twice"), "{e}");
        let e = err(
            "[default]\npolicy = \"other\"\npriority = 0\ncpus = [4096]\nmlockall = false\nprefault = false\n",
        );
        assert_eq!(e.key, "default.cpus");
        // Unknown keys and roles are refused by the parser, naming them.
        assert!(parse("[arm]\nprio = 3\n").unwrap_err().to_string().contains("prio"));
        assert!(parse("[supervisor]\npolicy = \"fifo\"\n").unwrap_err().to_string().contains("supervisor"));
        assert!(parse("[arm]\npolicy = \"deadline\"\n").unwrap_err().to_string().contains("deadline"));
    }
}

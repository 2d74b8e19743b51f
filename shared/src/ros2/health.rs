//! Each role's health as `/diagnostics` shows it (in the recording and on Zenoh): the newest status each role
//! announced, turned into one `diagnostic_msgs/DiagnosticStatus` per role. A role that failed
//! is an error; one that was restarted (a generation above its first) is a warning.

use crate::messages::RoleStatus;
use crate::services::Role;

use super::standard::{DiagnosticLevel, DiagnosticStatus};

/// What the recorder last heard from one role.
#[derive(Debug, Clone, Copy)]
struct Seen {
    first_generation: u32,
    last: RoleStatus,
}

/// The newest status of every role heard from, in [`Role::ALL`]'s order.
#[derive(Debug, Default)]
pub struct Health {
    roles: Vec<(Role, Seen)>,
    /// When the statuses were last published, and how many times (kept for the publisher).
    pub published_ns: u64,
    pub published: u32,
}

impl Health {
    /// Takes in one announcement; returns whether a role's state or process changed (a role
    /// first heard from included); an announcement of no known role changes nothing.
    pub fn update(&mut self, status: &RoleStatus) -> bool {
        let Some(role) = Role::from_code(status.role) else { return false };
        match self.roles.iter_mut().find(|(r, _)| *r == role) {
            Some((_, seen)) => {
                let changed = (seen.last.state, seen.last.generation) != (status.state, status.generation);
                seen.first_generation = seen.first_generation.min(status.generation);
                seen.last = *status;
                changed
            }
            None => {
                self.roles.push((role, Seen { first_generation: status.generation, last: *status }));
                let order = |r: &Role| Role::ALL.iter().position(|a| a == r);
                self.roles.sort_by_key(|(r, _)| order(r));
                true
            }
        }
    }

    /// Each role heard from, with its newest announcement and how many times it was restarted.
    pub fn roles(&self) -> impl Iterator<Item = (Role, RoleStatus, u32)> + '_ {
        self.roles.iter().map(|(role, seen)| {
            (*role, seen.last, seen.last.generation.saturating_sub(seen.first_generation))
        })
    }

    /// The word for a role's state, as the statuses say it.
    pub fn state_name(state: u32) -> &'static str {
        match state {
            RoleStatus::READY => "ready",
            RoleStatus::RUNNING => "running",
            RoleStatus::FINISHED => "finished",
            RoleStatus::FAILED => "failed",
            _ => "unknown",
        }
    }

    /// One status per role heard from.
    pub fn statuses(&self) -> Vec<DiagnosticStatus> {
        self.roles.iter().map(|(role, seen)| diagnostic(*role, seen)).collect()
    }
}

fn diagnostic(role: Role, seen: &Seen) -> DiagnosticStatus {
    let s = &seen.last;
    let state = Health::state_name(s.state);
    let restarts = s.generation.saturating_sub(seen.first_generation);
    let (level, message) = if s.state == RoleStatus::FAILED {
        (DiagnosticLevel::Error, format!("failed at tick {}", s.tick))
    } else if restarts > 0 {
        (DiagnosticLevel::Warn, format!("{state}, restarted {restarts} time(s)"))
    } else {
        (DiagnosticLevel::Ok, state.to_string())
    };
    DiagnosticStatus {
        level,
        name: format!("acrl: {}", role.name()),
        message,
        hardware_id: String::new(),
        values: vec![
            ("state".into(), state.into()),
            ("tick".into(), s.tick.to_string()),
            ("pid".into(), s.pid.to_string()),
            ("generation".into(), s.generation.to_string()),
            ("restarts".into(), restarts.to_string()),
        ],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn status(role: Role, state: u32, generation: u32, tick: u64) -> RoleStatus {
        RoleStatus { role: role.code(), pid: 7, state, generation, tick, ..Default::default() }
    }

    #[test]
    fn a_restarted_role_warns_a_failed_one_errs_and_roles_keep_their_start_order() {
        let mut h = Health::default();
        assert!(h.update(&status(Role::Arm, RoleStatus::RUNNING, 0, 10)));
        assert!(h.update(&status(Role::Learner, RoleStatus::RUNNING, 0, 9)));
        assert!(!h.update(&status(Role::Learner, RoleStatus::RUNNING, 0, 15)), "only the tick moved");
        assert!(h.update(&status(Role::Learner, RoleStatus::RUNNING, 1, 20)));
        assert!(h.update(&status(Role::Emg, RoleStatus::FAILED, 0, 5)));
        assert!(!h.update(&RoleStatus { role: 99, ..Default::default() }));
        let s = h.statuses();
        let names: Vec<_> = s.iter().map(|d| d.name.as_str()).collect();
        assert_eq!(names, ["acrl: emg", "acrl: learner", "acrl: arm"]);
        assert_eq!(s[0].level, DiagnosticLevel::Error);
        assert_eq!(
            (s[1].level, s[1].message.as_str()),
            (DiagnosticLevel::Warn, "running, restarted 1 time(s)")
        );
        assert_eq!(s[2].level, DiagnosticLevel::Ok);
        assert!(s[1].values.contains(&("tick".into(), "20".into())));
    }
}

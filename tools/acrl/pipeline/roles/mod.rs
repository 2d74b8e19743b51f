//! The role processes: each declares its wiring, its state and its step, and the role runtime
//! ([`super::runtime`]) runs it; none knows the tick protocol, nor the mathematics it runs.

mod arm;
mod emg;
mod features;
mod feedback;
pub mod keyboard;
mod learner;
mod record;
mod reward;

use super::runtime::{RoleError, Session, clock, free, reader, tick};
use acrl_reward::RewardSource;
use acrl_shared::HumanSource;
use acrl_shared::messages::RoleStatus;
use acrl_shared::services::Role;

/// How a role process is started.
#[derive(Debug, Clone, Default)]
pub struct RoleOptions {
    /// Its generation: 0 for the first process of a role, one more for every restart or swap.
    pub generation: u32,
    /// For `reward`, the reward source; for `feedback`, `teacher` or `keyboard`; otherwise
    /// unused. `None`: the run's configuration.
    pub source: Option<String>,
}

/// Runs `role` in this process as part of run `run`.
pub fn run(role: Role, run: &str, opts: &RoleOptions) -> Result<(), RoleError> {
    let mut session = Session::attach(role, run, opts.generation)?;
    let source = opts.source.as_deref().map_or(String::new(), |s| format!(", source {s}"));
    tracing::info!(
        "started: pid {}, generation {}, run '{run}'{source}",
        std::process::id(),
        opts.generation
    );
    let mut keyboard = false;
    let cfg = session.cfg.clone();
    let outcome = match role {
        Role::Arm => clock::run(&mut session, arm::ArmRole::new(&cfg)),
        Role::Emg => {
            let emg = emg::EmgRole::new(&session);
            if emg::EmgRole::driven_by_ticks(&cfg) {
                tick::run(&mut session, emg)
            } else {
                free::run(&mut session, emg)
            }
        }
        Role::Features => tick::run(&mut session, features::FeaturesRole::new(&cfg)),
        Role::Reward => {
            let source = opts.source.as_deref().map(str::parse::<RewardSource>).transpose();
            let source = source.map_err(|e| RoleError::Usage(e.to_string()))?;
            tick::run(&mut session, reward::RewardRole::new(&cfg, source, opts.generation))
        }
        Role::Learner => {
            let learner = learner::LearnerRole::new(&cfg)?;
            tick::run(&mut session, learner)
        }
        Role::Feedback => {
            let source = match opts.source.as_deref() {
                None => cfg.run.human,
                Some(s) => HumanSource::from_name(s)
                    .ok_or_else(|| RoleError::Usage(format!("unknown feedback source '{s}'")))?,
            };
            keyboard = source == HumanSource::Keyboard;
            if keyboard {
                keyboard::run(&mut session)
            } else {
                let teacher = feedback::TeacherRole::new(&session);
                tick::run(&mut session, teacher)
            }
        }
        Role::Record => reader::run(&mut session, record::Recorder::open),
        Role::Bridge => reader::run(&mut session, acrl_bridge::Bridge::open),
    };
    match &outcome {
        Ok(tick) => {
            // The recorder counts the messages it wrote, the others their ticks.
            if role == Role::Record {
                tracing::info!("stopped after writing {tick} messages");
            } else {
                tracing::info!("stopped after tick {tick}");
            }
            session.announce(RoleStatus::FINISHED, *tick);
            // The samples this process published stay readable only while it lives: it waits
            // until the supervisor lets it go, once the recorder has taken everything. (The
            // recorder is the last reader; a person's keyboard process, which the recorder
            // reads continuously, may be attached by hand: nobody would let it go.)
            if role != Role::Record && !keyboard {
                session.linger();
            }
        }
        Err(_) => session.announce(RoleStatus::FAILED, 0),
    }
    outcome.map(|_| ())
}

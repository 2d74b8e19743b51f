//! The role processes: each binds one pure core to its iceoryx2 services, the clock and the
//! run folder, and knows nothing of the mathematics it runs.

mod arm;
mod emg;
mod features;
mod feedback;
pub mod keyboard;
mod learner;
mod record;
mod reward;

use super::context::RoleContext;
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
pub fn run(role: Role, run: &str, opts: &RoleOptions) -> Result<(), String> {
    let mut ctx = RoleContext::attach(role, run, opts.generation)?;
    let mut keyboard = false;
    let outcome = match role {
        Role::Arm => arm::run(&mut ctx),
        Role::Emg => emg::run(&mut ctx),
        Role::Features => features::run(&mut ctx),
        Role::Reward => {
            let source = opts.source.as_deref().map(str::parse::<RewardSource>).transpose();
            reward::run(&mut ctx, source.map_err(|e| e.to_string())?)
        }
        Role::Learner => learner::run(&mut ctx),
        Role::Feedback => {
            let source = match opts.source.as_deref() {
                None => ctx.cfg.run.human,
                Some(s) => {
                    HumanSource::from_name(s).ok_or_else(|| format!("unknown feedback source '{s}'"))?
                }
            };
            keyboard = source == HumanSource::Keyboard;
            if keyboard { keyboard::run(&mut ctx) } else { feedback::run(&mut ctx) }
        }
        Role::Record => record::run(&mut ctx),
    };
    match &outcome {
        Ok(tick) => {
            ctx.announce(RoleStatus::FINISHED, *tick);
            // The samples this process published stay readable only while it lives: it waits
            // until the supervisor lets it go, once the recorder has taken everything. (The
            // recorder is the last reader; a person's keyboard process, which the recorder
            // reads continuously, may be attached by hand: nobody would let it go.)
            if role != Role::Record && !keyboard {
                ctx.linger();
            }
        }
        Err(_) => ctx.announce(RoleStatus::FAILED, 0),
    }
    outcome.map(|_| ())
}

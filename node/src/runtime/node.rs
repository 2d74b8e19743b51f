//! A node of the user's, written in Rust on this runtime: a program that `acrl run --reward
//! exec:PROGRAM` (or `acrl swap`) starts as a role's next generation. [`serve`] does what the
//! `acrl` binary does around a built-in role: it reads the run, role and generation the
//! supervisor put in its environment, finishes as at the run's end if the supervisor dies,
//! joins the run, runs the role's tick loop, says it finished and lingers until it is let go.
//! `node/examples/reward_node.rs` is one; `docs/nodes.md` is the contract.

use super::error::RoleError;
use super::session::Session;
use super::tick::{self, TickRole};
use crate::{orphan, rt};
use acrl_shared::messages::RoleStatus;
use acrl_shared::services::{GENERATION_VAR, RUN_VAR, Role};

/// Runs the tick role that `make` builds from its session as role `role` of the run named in
/// the environment; returns the next tick it would have stepped.
pub fn serve<R: TickRole>(
    role: Role,
    make: impl FnOnce(&Session) -> Result<R, RoleError>,
) -> Result<u64, RoleError> {
    let var = |name: &str| {
        std::env::var(name).map_err(|_| {
            RoleError::Usage(format!(
                "{name} is not set: start this program through `acrl run` or `acrl swap`"
            ))
        })
    };
    let run = var(RUN_VAR)?;
    let generation = var(GENERATION_VAR)?
        .parse::<u32>()
        .map_err(|e| RoleError::Usage(format!("{GENERATION_VAR}: {e}")))?;
    orphan::watch_supervisor()?;
    let outcome = attach_and_run(role, &run, generation, make);
    rt::leave();
    if orphan::orphaned() {
        orphan::clean_up_after_the_run();
    }
    outcome
}

fn attach_and_run<R: TickRole>(
    role: Role,
    run: &str,
    generation: u32,
    make: impl FnOnce(&Session) -> Result<R, RoleError>,
) -> Result<u64, RoleError> {
    let mut session = Session::attach(role, run, generation)?;
    let outcome = make(&session).and_then(|r| tick::run(&mut session, r));
    match &outcome {
        Ok(tick) => {
            session.announce(RoleStatus::FINISHED, *tick);
            session.linger();
        }
        Err(_) => session.announce(RoleStatus::FAILED, 0),
    }
    outcome
}

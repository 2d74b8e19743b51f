//! A reward source of your own in Rust, on the role runtime: the paper's relative reward
//! (Section 4), one reward per joint and tick from the tick's joint state. The runtime does the rest of
//! the node contract (docs/nodes.md). Build it and swap it into a run:
//!
//! ```sh
//! cargo build --release -p acrl-node --example reward_node
//! acrl run --reward exec:target/release/examples/reward_node
//! ```
//!
//! In lockstep it gives the learner digest of `--reward relative`, to the bit.

use acrl_node::runtime::{Emit, RoleError, Tick, TickRole, Wiring, serve};
use acrl_reward::RewardParams;
use acrl_shared::messages::{HumanFeedback, JointState, MAX_JOINTS, Reward};
use acrl_shared::services::{Role, Topic};

struct Relative {
    params: RewardParams,
    generation: u32,
}

impl TickRole for Relative {
    type Ticks = JointState;
    type Reads = HumanFeedback;
    type Out = Reward;
    type State = ();
    type Results = ();
    const OUT: Topic = Topic::Reward;

    fn wiring(&self) -> Wiring {
        Wiring::on_the_path(Topic::JointState, Topic::Feedback)
    }

    fn fresh(&self) {}

    fn step(
        &mut self,
        _: &mut (),
        tick: &Tick<JointState>,
        out: &mut Emit<'_, Reward>,
    ) -> Result<(), RoleError> {
        let (js, p) = (&tick.sample, &self.params);
        let mut r = Reward {
            header: tick.header(),
            source: Reward::EXTERNAL_SOURCE,
            generation: self.generation,
            joints: js.joints,
            ..Reward::default()
        };
        for j in 0..(js.joints as usize).min(MAX_JOINTS) {
            let error = (js.theta[j] - js.target[j]).abs();
            let total = if error <= p.threshold { p.on_target } else { -error };
            (r.total[j], r.env[j]) = (total, total);
        }
        out.send(r)
    }

    fn finish(&mut self, _: &()) {}
}

fn main() -> std::process::ExitCode {
    let served = serve(Role::Reward, |session| {
        Ok(Relative { params: session.cfg.reward.clone(), generation: session.generation })
    });
    match served {
        Ok(_) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("reward_node: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}

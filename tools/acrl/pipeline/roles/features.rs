//! The `features` role: normalizes the state `<theta, s_emg>` of each joint of each tick and
//! tile-codes it into the active features `x(s)` (one block per joint, or one of the whole
//! state). In lockstep it uses the EMG sample that closes the tick
//! (taken ticks ahead, so normally already there); in realtime it uses the latest EMG value
//! and says how old it is.

use crate::pipeline::results::FeaturesResults;
use crate::pipeline::runtime::{Emit, Ready, RoleError, Tick, TickRole, Wiring};
use acrl_arm::JointVec;
use acrl_features::{ActiveFeatures, StateCoder};
use acrl_shared::messages::{EmgSample, Features, JointState, MAX_JOINTS};
use acrl_shared::services::Topic;
use acrl_shared::world::{StateNormalizer, state_coder};
use acrl_shared::{Config, Mode};
use serde::{Deserialize, Serialize};

/// `s_emg` of the last ticks whose EMG is complete, by tick.
const CLOSED: usize = 64;

/// The EMG seen so far: all this role must not lose.
#[derive(Serialize, Deserialize)]
pub struct EmgSeen {
    /// `(tick, s_emg)` of the ticks whose EMG is complete, at `tick % CLOSED`.
    closed: Vec<(u64, JointVec)>,
    latest: JointVec,
    latest_t: Option<u64>,
    /// The newest EMG sample taken (a restarted EMG process sends some again).
    emg_seq: Option<u64>,
    stale_ticks: u64,
}

impl EmgSeen {
    fn closed(&self, tick: u64) -> Option<JointVec> {
        let (t, s) = self.closed[(tick % CLOSED as u64) as usize];
        (t == tick).then_some(s)
    }
}

/// The features role.
pub struct FeaturesRole {
    lockstep: bool,
    period_ns: f64,
    coder: StateCoder,
    norm: StateNormalizer,
    joints: usize,
}

impl FeaturesRole {
    pub fn new(cfg: &Config) -> Self {
        Self {
            lockstep: cfg.run.mode == Mode::Lockstep,
            period_ns: 1e9 / cfg.run.rate_hz,
            coder: state_coder(cfg),
            norm: StateNormalizer::new(cfg),
            joints: cfg.joint_count(),
        }
    }
}

impl TickRole for FeaturesRole {
    type Ticks = JointState;
    type Reads = EmgSample;
    type Out = Features;
    type State = EmgSeen;
    type Results = FeaturesResults;
    const OUT: Topic = Topic::Features;

    fn wiring(&self) -> Wiring {
        Wiring { forward_end: true, ..Wiring::on_the_path(Topic::JointState, Topic::Emg) }
    }

    fn fresh(&self) -> EmgSeen {
        EmgSeen {
            closed: vec![(u64::MAX, JointVec::zeros()); CLOSED],
            latest: JointVec::zeros(),
            latest_t: None,
            emg_seq: None,
            stale_ticks: 0,
        }
    }

    fn take(&mut self, st: &mut EmgSeen, _next_tick: u64, e: &EmgSample) {
        if st.emg_seq.is_some_and(|s| e.header.seq <= s) {
            return;
        }
        st.emg_seq = Some(e.header.seq);
        st.latest = JointVec::from(e.s_emg);
        st.latest_t = Some(e.header.t_origin_ns);
        if e.closes_tick != 0 {
            st.closed[(e.tick % CLOSED as u64) as usize] = (e.tick, st.latest);
        }
    }

    /// In lockstep a tick waits for the EMG sample that closes it.
    fn ready(&self, st: &EmgSeen, tick: &Tick<JointState>) -> Ready {
        if self.lockstep && st.closed(tick.k).is_none() { Ready::Wait(None) } else { Ready::Now }
    }

    fn step(
        &mut self,
        st: &mut EmgSeen,
        tick: &Tick<JointState>,
        out: &mut Emit<'_, Features>,
    ) -> Result<(), RoleError> {
        let js = &tick.sample;
        let (s_emg, age) = match st.closed(tick.k) {
            Some(s) if self.lockstep => (s, 0),
            _ => {
                let age = st.latest_t.map_or(u32::MAX, |t| {
                    (js.header.t_origin_ns.saturating_sub(t) as f64 / self.period_ns) as u32
                });
                (st.latest, age)
            }
        };
        if age > 0 {
            st.stale_ticks += 1;
        }
        let theta = JointVec::from(js.theta);
        let (u_theta, u_emg) = self.norm.normalize(&theta, &s_emg);
        let mut x = [ActiveFeatures::EMPTY; MAX_JOINTS];
        let n = self.joints;
        let blocks = self.coder.encode(&u_theta.as_slice()[..n], &u_emg.as_slice()[..n], &mut x);
        let mut f = Features {
            header: tick.header(),
            theta: js.theta,
            s_emg: s_emg.into(),
            u_theta: u_theta.into(),
            u_emg: u_emg.into(),
            joints: n as u32,
            blocks: blocks as u32,
            emg_age: age,
            ..Features::default()
        };
        for (b, block) in x[..blocks].iter().enumerate() {
            f.active[b][..block.len()].copy_from_slice(block.as_slice());
            f.n_active[b] = block.len() as u32;
        }
        out.send(f)
    }

    fn finish(&mut self, st: &EmgSeen) -> FeaturesResults {
        FeaturesResults { stale_emg_ticks: st.stale_ticks }
    }
}

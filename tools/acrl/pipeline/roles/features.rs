//! The `features` role: normalizes the state `<theta, s_emg>` of each tick and tile-codes it
//! into the active features `x(s)`. In lockstep it uses the EMG sample that closes the tick
//! (taken ticks ahead, so normally already there); in realtime it uses the latest EMG value
//! and says how old it is.

use crate::pipeline::results::FeaturesResults;
use crate::pipeline::runtime::{Emit, Ready, RoleError, Tick, TickRole, Wiring};
use acrl_features::TileCoder;
use acrl_shared::messages::{EmgSample, Features, JointState, MAX_ACTIVE};
use acrl_shared::services::Topic;
use acrl_shared::world::{StateNormalizer, tile_coder};
use acrl_shared::{Config, Mode};
use serde::{Deserialize, Serialize};

/// `s_emg` of the last ticks whose EMG is complete, by tick.
const CLOSED: usize = 64;

/// The EMG seen so far: all this role must not lose.
#[derive(Serialize, Deserialize)]
pub struct EmgSeen {
    /// `(tick, s_emg)` of the ticks whose EMG is complete, at `tick % CLOSED`.
    closed: Vec<(u64, f64)>,
    latest: f64,
    latest_t: Option<u64>,
    /// The newest EMG sample taken (a restarted EMG process sends some again).
    emg_seq: Option<u64>,
    stale_ticks: u64,
}

impl EmgSeen {
    fn closed(&self, tick: u64) -> Option<f64> {
        let (t, s) = self.closed[(tick % CLOSED as u64) as usize];
        (t == tick).then_some(s)
    }
}

/// The features role.
pub struct FeaturesRole {
    lockstep: bool,
    period_ns: f64,
    tiles: TileCoder,
    norm: StateNormalizer,
}

impl FeaturesRole {
    pub fn new(cfg: &Config) -> Self {
        Self {
            lockstep: cfg.run.mode == Mode::Lockstep,
            period_ns: 1e9 / cfg.run.rate_hz,
            tiles: tile_coder(cfg),
            norm: StateNormalizer::new(cfg),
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
            closed: vec![(u64::MAX, 0.0); CLOSED],
            latest: 0.0,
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
        st.latest = e.s_emg;
        st.latest_t = Some(e.header.t_origin_ns);
        if e.closes_tick != 0 {
            st.closed[(e.tick % CLOSED as u64) as usize] = (e.tick, e.s_emg);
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
        let (u_theta, u_emg) = self.norm.normalize(js.theta, s_emg);
        let x = self.tiles.encode(u_theta, u_emg);
        let mut active = [0u32; MAX_ACTIVE];
        active[..x.len()].copy_from_slice(x.as_slice());
        out.send(Features {
            header: tick.header(),
            theta: js.theta,
            s_emg,
            u_theta,
            u_emg,
            active,
            n_active: x.len() as u32,
            emg_age: age,
        })
    }

    fn finish(&mut self, st: &EmgSeen) -> FeaturesResults {
        FeaturesResults { stale_emg_ticks: st.stale_ticks }
    }
}

//! The `arm` role: the clock of the loop. Each tick it senses every joint and its target, and
//! applies the learner's action for that tick. In realtime an action that misses the deadline
//! is not applied: the arm holds and the miss is counted.
//!
//! The joint is the simulated one of `processes/arm` or, with `devices.arm = dynamixel:PATH`,
//! a Dynamixel servo: its present position is the sensed angle, the action's increment its
//! goal, a hold makes the sensed angle the goal, and its torque goes off when the role ends.
//! A servo that is lost (gone, silent, or failing `devices.dynamixel.max_failures` transfers in
//! a row) ends the run at the tick it was lost: the arm says so, holds (it sends nothing more),
//! ends the loop as at the last tick and reports the fault in its results.

use crate::devices::actuator::Actuator;
use crate::pipeline::results::{ArmResults, JointMae};
use crate::pipeline::runtime::{ClockRole, ClockRun, RoleError};
use acrl_arm::{ArmTracking, JointVec, SimArm, Targets};
use acrl_shared::Config;
use acrl_shared::clock::now_ns;
use acrl_shared::messages::{Action, JointState};
use acrl_shared::world::{self, tick_time};
use serde::{Deserialize, Serialize};

/// What the arm must not lose across a crash.
#[derive(Serialize, Deserialize)]
pub struct ArmState {
    arm: SimArm,
    tracking: ArmTracking,
    misses: u64,
    held: u64,
    /// Each joint's error of the tick sensed last.
    error: JointVec,
    /// The angles sensed last, for the velocity.
    sensed: Option<JointVec>,
}

/// The arm: the joints, the targets they follow and the deadline.
pub struct ArmRole {
    cfg: Config,
    targets: Targets,
    joints: usize,
    /// The deadline of an action: in realtime only. A lockstep tick waits for its action, and
    /// a slow one (a loaded machine) is no miss: the recording stays the same however long
    /// the ticks took.
    deadline_ns: Option<u64>,
    act: Actuator,
}

impl ArmRole {
    pub fn new(cfg: &Config) -> Self {
        Self {
            cfg: cfg.clone(),
            targets: world::targets(cfg),
            joints: cfg.joint_count(),
            deadline_ns: (cfg.run.mode == acrl_shared::Mode::Realtime)
                .then_some((cfg.run.deadline_ms * 1e6) as u64),
            act: Actuator::Sim,
        }
    }
}

impl ClockRole for ArmRole {
    type State = ArmState;
    type Results = ArmResults;

    fn fresh(&self) -> ArmState {
        ArmState {
            arm: world::sim_arm(&self.cfg, self.cfg.run.seed),
            tracking: ArmTracking::new(self.joints, self.cfg.run.steps),
            misses: 0,
            held: 0,
            error: JointVec::zeros(),
            sensed: None,
        }
    }

    fn open(&mut self, _st: &ArmState, resumed: bool) -> Result<(), RoleError> {
        self.act = Actuator::open(&self.cfg, resumed).map_err(|e| RoleError::Device(e.to_string()))?;
        Ok(())
    }

    fn sense(&mut self, st: &mut ArmState, k: u64) -> Option<JointState> {
        let theta = self.act.sense(&st.arm, k);
        if self.act.lost() {
            return None;
        }
        let target = self.targets.at(tick_time(k, self.cfg.run.rate_hz));
        st.error = theta - target;
        let velocity =
            st.sensed.map_or_else(JointVec::zeros, |before| (theta - before) * self.cfg.run.rate_hz);
        st.sensed = Some(theta);
        Some(JointState {
            theta: theta.into(),
            target: target.into(),
            velocity: velocity.into(),
            misses: st.misses as u32,
            joints: self.joints as u32,
            ..Default::default()
        })
    }

    fn act(&mut self, st: &mut ArmState, k: u64, action: Option<Action>, t_sense: u64) -> Option<u64> {
        st.tracking.record(k, &st.error);
        match action {
            Some(a) if a.hold == 0 => {
                if self.act.apply(&mut st.arm, &JointVec::from(a.a), k) {
                    let latency = now_ns() - t_sense;
                    if self.deadline_ns.is_some_and(|deadline| latency > deadline) {
                        st.misses += 1;
                    }
                    return Some(latency);
                }
                st.held += 1;
            }
            Some(_) => {
                self.act.hold(k);
                st.held += 1;
            }
            None => {
                // Missed in realtime: hold position; a late action for this tick is ignored.
                self.act.hold(k);
                st.misses += 1;
                st.held += 1;
            }
        }
        None
    }

    fn missed(&mut self, st: &mut ArmState, n: u64) {
        st.misses += n;
        st.held += n;
    }

    fn lost(&self) -> bool {
        self.act.lost()
    }

    fn last(&mut self, st: &ArmState) -> JointState {
        JointState {
            theta: self.act.final_theta(&st.arm).into(),
            misses: st.misses as u32,
            joints: self.joints as u32,
            ..Default::default()
        }
    }

    fn finish(&mut self, st: &ArmState, run: ClockRun) -> ArmResults {
        let mae = st.tracking.mae();
        let per_joint = st.tracking.per_joint();
        let (report, fault) = std::mem::replace(&mut self.act, Actuator::Sim).close();
        ArmResults {
            mae_all: mae.mae_all,
            mae_last10k: mae.mae_last10k,
            mae_last5k: mae.mae_last5k,
            joints: self.cfg.joints().iter().zip(per_joint).map(|(j, m)| JointMae::new(&j.name, m)).collect(),
            deadline_ns: run.deadline_ns,
            deadline_misses: st.misses,
            held_ticks: st.held,
            elapsed_s: run.elapsed_s,
            steps_per_second: run.stepped as f64 / run.elapsed_s.max(1e-9),
            interrupted: run.interrupted,
            device: self.cfg.devices.arm.to_string(),
            servo: report.servo,
            nao: report.nao,
            ros2: report.ros2,
            fault,
        }
    }
}

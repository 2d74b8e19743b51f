//! Joints of an Aldebaran Nao's left arm, the paper's robot, through NAOqi's `ALMotion`. No
//! NAOqi client for Rust is published, so the arm talks to a bridge process on the official
//! Python binding (`python -m acrl_node.nao bridge`, over its stdin and stdout, one line a call),
//! which keeps the clock, the deadline and the hold logic here, in the arm. Each tick is one
//! `getAngles` and one `setAngles` of every joint, their names in one list.
//!
//! Each joint's sign from the paper's `theta` to NAOqi's angle and its NAOqi range are those of
//! [`NAO_LEFT_ARM`]: the paper's `theta` is the magnitude of the left elbow roll, which NAOqi
//! reports negative ([-1.5446, -0.0349] rad).

use super::{DeviceError, FaultKind, seconds};
use acrl_arm::{Joint, JointVec};
use acrl_shared::devices::{NAO_LEFT_ARM, NaoJoint, NaoParams, nao_joint};
use acrl_shared::joints::JointSpec;
use std::io::{BufRead, BufReader, Write};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::time::{Duration, Instant};

/// What the arm knows of the Nao it moves.
#[derive(Debug, Clone)]
pub struct NaoInfo {
    pub url: String,
    /// NAOqi's names of the joints, in the joints' order.
    pub joints: Vec<String>,
}

/// One joint of the arm: NAOqi's joint, and the clip of the increments.
struct NaoArmJoint {
    nao: NaoJoint,
    joint: Joint,
}

/// A Nao's joints, moved through the bridge process.
pub struct NaoArm {
    bridge: Child,
    to_bridge: ChildStdin,
    replies: Receiver<String>,
    joints: Vec<NaoArmJoint>,
    /// How long a call of a tick may take.
    timeout: Duration,
    /// How long connecting, and letting go at the end, may take: off the ticks' deadline.
    patience: Duration,
    theta: JointVec,
    info: NaoInfo,
    lost: bool,
    /// Replies still to come to calls that timed out: the bridge answers every command, in
    /// order, so each is dropped when it comes rather than taken for the answer to a later call.
    late: usize,
}

/// The left-arm joint named `name`, or an error naming the arm's joints.
fn left_arm_joint(name: &str) -> Result<NaoJoint, DeviceError> {
    nao_joint(name).ok_or_else(|| {
        let names: Vec<&str> = NAO_LEFT_ARM.iter().map(|j| j.name).collect();
        DeviceError::lost(
            FaultKind::Unavailable,
            format!("'{name}' is not a joint of the Nao's left arm ({})", names.join(", ")),
        )
    })
}

impl NaoArm {
    /// Starts the bridge to NAOqi at `url` for the joints `joints` (NAOqi's names): it
    /// connects, turns their stiffness on and says where they are.
    pub fn open(url: &str, p: &NaoParams, joints: &[JointSpec]) -> Result<Self, DeviceError> {
        let unavailable = |what: String| DeviceError::lost(FaultKind::Unavailable, what);
        let joints = joints
            .iter()
            .map(|j| Ok(NaoArmJoint { nao: left_arm_joint(&j.name)?, joint: Joint::new(&j.arm) }))
            .collect::<Result<Vec<_>, DeviceError>>()?;
        let names: Vec<String> = joints.iter().map(|j| j.nao.name.to_string()).collect();
        let mut bridge = Command::new(&p.python)
            .args(["-m", "acrl_node.nao", "bridge", "--url", url, "--joints", &names.join(",")])
            .args(["--speed", &p.speed.to_string(), "--stiffness", &p.stiffness.to_string()])
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
            .map_err(|e| {
                unavailable(format!("devices.nao.python = {}: cannot start the NAOqi bridge: {e}", p.python))
            })?;
        let to_bridge = bridge.stdin.take().expect("a piped stdin");
        let from_bridge = bridge.stdout.take().expect("a piped stdout");
        // Replies are read on a thread of their own, so that a call can time out.
        let (tx, replies) = channel();
        std::thread::spawn(move || {
            for line in BufReader::new(from_bridge).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        let mut theta = JointVec::zeros();
        for (t, j) in theta.iter_mut().zip(&joints) {
            *t = j.joint.theta();
        }
        let info = NaoInfo { url: url.to_string(), joints: names };
        let mut nao = Self {
            bridge,
            to_bridge,
            replies,
            joints,
            timeout: seconds(p.timeout_ms / 1e3),
            patience: seconds(p.connect_timeout_s),
            theta,
            info,
            lost: false,
            late: 0,
        };
        let ready = nao.reply(nao.patience).map_err(|e| {
            nao.kill();
            DeviceError::lost(FaultKind::Unavailable, e.message)
        })?;
        match ready.strip_prefix("ready ").and_then(|a| nao.thetas(a)) {
            Some(theta) => nao.theta = theta,
            None => {
                nao.kill();
                return Err(unavailable(format!("NAOqi at {url}: the bridge said `{ready}`")));
            }
        }
        Ok(nao)
    }

    /// The Nao and its joints.
    pub fn info(&self) -> &NaoInfo {
        &self.info
    }

    /// The last sensed angles (`theta`).
    pub fn theta(&self) -> JointVec {
        self.theta
    }

    /// Reads the joints' angles (one `getAngles(names, True)`) as `theta`.
    pub fn sense(&mut self) -> Result<JointVec, DeviceError> {
        let reply = self.call("sense")?;
        let theta = reply
            .strip_prefix("angles ")
            .and_then(|a| self.thetas(a))
            .ok_or_else(|| self.protocol(&reply))?;
        self.theta = theta;
        Ok(theta)
    }

    /// Sends each joint toward its last sensed angle plus its increment in `a`, clipped as the
    /// simulated joint clips it, in one `setAngles` (which does not wait for the move).
    pub fn apply(&mut self, a: &JointVec) -> Result<JointVec, DeviceError> {
        let mut goals = JointVec::zeros();
        let mut angles = Vec::with_capacity(self.joints.len());
        for (i, j) in self.joints.iter().enumerate() {
            goals[i] = j.joint.command(self.theta[i], a[i]);
            angles.push(format!("{:?}", j.nao.sign * goals[i]));
        }
        let reply = self.call(&format!("set {}", angles.join(" ")))?;
        if reply != "ok" {
            return Err(self.protocol(&reply));
        }
        Ok(goals)
    }

    /// Turns the stiffness off and ends the bridge.
    pub fn close(mut self) -> Result<(), DeviceError> {
        let outcome = if self.lost { Ok(()) } else { self.call_within("close", self.patience).map(|_| ()) };
        let _ = self.bridge.wait();
        outcome
    }

    /// The paper's angles of NAOqi's angles `text` (one a joint, separated by spaces), `None`
    /// unless there is one number for every joint.
    fn thetas(&self, text: &str) -> Option<JointVec> {
        let angles: Vec<f64> = text.split_whitespace().map(str::parse).collect::<Result<_, _>>().ok()?;
        if angles.len() != self.joints.len() {
            return None;
        }
        let mut theta = JointVec::zeros();
        for (i, (j, angle)) in self.joints.iter().zip(angles).enumerate() {
            theta[i] = j.nao.sign * angle;
        }
        Some(theta)
    }

    fn call(&mut self, command: &str) -> Result<String, DeviceError> {
        self.call_within(command, self.timeout)
    }

    fn call_within(&mut self, command: &str, timeout: Duration) -> Result<String, DeviceError> {
        if self.lost {
            return Err(DeviceError::lost(FaultKind::Gone, format!("NAOqi at {}: given up", self.info.url)));
        }
        if writeln!(self.to_bridge, "{command}").and_then(|_| self.to_bridge.flush()).is_err() {
            return Err(self.give_up("the bridge is gone".into()));
        }
        self.reply(timeout)
    }

    /// The bridge's reply to the last command, within `timeout` (late replies to earlier ones
    /// are dropped); an `error` reply or a bridge that ended gives the Nao up.
    fn reply(&mut self, timeout: Duration) -> Result<String, DeviceError> {
        let until = Instant::now() + timeout;
        loop {
            match self.replies.recv_timeout(until.saturating_duration_since(Instant::now())) {
                Ok(line) => match line.strip_prefix("error ") {
                    Some(message) => return Err(self.give_up(message.to_string())),
                    None if self.late > 0 => self.late -= 1,
                    None => return Ok(line),
                },
                Err(RecvTimeoutError::Timeout) => {
                    self.late += 1;
                    return Err(DeviceError::new(
                        FaultKind::NoAnswer,
                        format!("NAOqi at {}: no answer within {timeout:?}", self.info.url),
                    ));
                }
                Err(RecvTimeoutError::Disconnected) => return Err(self.give_up("the bridge ended".into())),
            }
        }
    }

    fn give_up(&mut self, why: String) -> DeviceError {
        self.lost = true;
        self.kill();
        DeviceError::lost(FaultKind::Gone, format!("NAOqi at {}: {why}", self.info.url))
    }

    fn protocol(&self, reply: &str) -> DeviceError {
        DeviceError::new(
            FaultKind::Protocol,
            format!("NAOqi at {}: the bridge said `{reply}`", self.info.url),
        )
    }

    fn kill(&mut self) {
        let _ = self.bridge.kill();
        let _ = self.bridge.wait();
    }
}

/// The simulated Nao's joints as `acrl_node.nao sim --joints` takes them: `NAME:MIN:MAX:START`
/// of every joint of the left arm, NAOqi's ranges, separated by commas. A joint of `joints`
/// stands at its `theta_0` at power-up (as a Nao posed for the run), any other in the middle of
/// its range.
pub fn sim_joints_arg(joints: &[JointSpec]) -> String {
    let start = |j: &NaoJoint| {
        joints.iter().find(|s| s.name == j.name).map_or((j.min + j.max) / 2.0, |s| j.sign * s.arm.theta_0)
    };
    NAO_LEFT_ARM
        .iter()
        .map(|j| format!("{}:{:?}:{:?}:{:?}", j.name, j.min, j.max, start(j)))
        .collect::<Vec<_>>()
        .join(",")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_papers_theta_is_the_magnitude_of_the_left_elbow_roll() {
        let arm = acrl_shared::Config::paper().arm;
        let elbow = left_arm_joint("LElbowRoll").unwrap();
        // The paper's joint range is the Nao's, negated.
        assert_eq!(elbow.sign * arm.theta_min, elbow.max);
        assert_eq!(elbow.sign * arm.theta_max, elbow.min);
        assert_eq!(elbow.limits(), (arm.theta_min, arm.theta_max));
        for theta in [arm.theta_min, 0.7, arm.theta_max] {
            assert!(elbow.sign * theta < 0.0, "the left elbow roll is negative");
        }
        let e = left_arm_joint("RElbowRoll").unwrap_err();
        assert!(e.message.contains("not a joint of the Nao's left arm (LShoulderPitch, "), "{e}");
    }

    /// A bridge that answers as `acrl_node.nao` does, its first `sense` late.
    const SLOW_BRIDGE: &str = r#"#!/bin/sh
echo "ready -0.5 0.1"
late=1
while read command rest; do
  case $command in
    sense) [ $late = 1 ] && sleep 0.2; late=0; echo "angles -0.6 0.2" ;;
    set) echo ok ;;
    close) echo closed; exit 0 ;;
  esac
done
"#;

    #[test]
    fn a_late_answer_is_dropped_not_taken_for_the_next_one() {
        use std::os::unix::fs::PermissionsExt;
        let dir = std::env::temp_dir().join(format!("acrl-nao-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let bridge = dir.join("bridge");
        std::fs::write(&bridge, SLOW_BRIDGE).unwrap();
        std::fs::set_permissions(&bridge, std::fs::Permissions::from_mode(0o755)).unwrap();
        let cfg = acrl_shared::Config::paper();
        let mut joints = cfg.joints();
        joints[0].name = "LElbowRoll".into();
        let mut pitch = joints[0].clone();
        (pitch.name, pitch.arm.theta_0) = ("LShoulderPitch".into(), 0.1);
        joints.push(pitch);
        let mut p = cfg.devices.nao.clone();
        (p.python, p.timeout_ms) = (bridge.display().to_string(), 20.0);
        let mut nao = NaoArm::open("tcp://127.0.0.1:9559", &p, &joints).unwrap();
        assert_eq!((nao.theta()[0], nao.theta()[1]), (0.5, 0.1), "the elbow roll's sign is undone");
        let e = nao.sense().unwrap_err();
        assert_eq!(e.kind, FaultKind::NoAnswer, "{e}");
        // Until the late answer has come, the calls time out; then each gets its own answer.
        let start = Instant::now();
        let theta = loop {
            match nao.sense() {
                Ok(theta) => break theta,
                Err(e) => assert_eq!(e.kind, FaultKind::NoAnswer, "{e}"),
            }
            assert!(start.elapsed() < Duration::from_secs(5), "no answer came");
        };
        assert_eq!((theta[0], theta[1]), (0.6, 0.2));
        let mut a = JointVec::zeros();
        a[0] = 0.01;
        let goals = nao.apply(&a).unwrap();
        assert!((goals[0] - 0.61).abs() < 1e-12 && goals[1] == 0.2, "{goals}");
        nao.close().unwrap();
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn the_simulated_nao_serves_every_joint_of_the_table_posed_at_the_start() {
        let mut cfg = acrl_shared::Config::paper();
        cfg.devices.arm = "nao:tcp://127.0.0.1:9559".parse().unwrap();
        let arg = sim_joints_arg(&cfg.joints());
        assert!(
            arg.starts_with("LShoulderPitch:-2.0857:2.0857:0.0,LShoulderRoll:-0.3142:1.3265:0.5061"),
            "{arg}"
        );
        assert_eq!(arg.split(',').count(), NAO_LEFT_ARM.len());
        assert!(arg.contains(",LElbowRoll:-1.5446:-0.0349:-0.5,"), "the paper's joint at its theta_0: {arg}");
    }
}

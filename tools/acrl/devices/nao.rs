//! One joint of an Aldebaran Nao, the paper's robot, through NAOqi's `ALMotion`. No NAOqi
//! client for Rust is published, so the arm talks to a bridge process on the official Python
//! binding (`python -m acrl_node.nao bridge`, over its stdin and stdout, one line a call),
//! which keeps the clock, the deadline and the hold logic here, in the arm.
//!
//! The paper's `theta` is the magnitude of the left elbow roll, which NAOqi reports negative
//! ([-1.5446, -0.0349] rad): [`joint_angle`] and [`theta_of`] are the one place that maps them.

use super::{DeviceError, FaultKind, seconds};
use acrl_arm::{ArmParams, Joint};
use acrl_shared::devices::NaoParams;
use std::io::{BufRead, BufReader, Write};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::time::Duration;

/// The Nao's left elbow roll range, rad: minus the paper's `theta` range.
pub const LELBOWROLL_LIMITS: (f64, f64) = (-1.5446, -0.0349);

/// NAOqi's angle of the joint for the paper's `theta`.
pub fn joint_angle(theta: f64) -> f64 {
    -theta
}

/// The paper's `theta` for NAOqi's angle of the joint.
pub fn theta_of(joint_angle: f64) -> f64 {
    -joint_angle
}

/// What the arm knows of the Nao it moves.
#[derive(Debug, Clone)]
pub struct NaoInfo {
    pub url: String,
    pub joint: String,
}

/// A Nao's joint, moved through the bridge process.
pub struct NaoArm {
    bridge: Child,
    to_bridge: ChildStdin,
    replies: Receiver<String>,
    joint: Joint,
    timeout: Duration,
    theta: f64,
    info: NaoInfo,
    lost: bool,
}

impl NaoArm {
    /// Starts the bridge to NAOqi at `url`: it connects, turns the joint's stiffness on and
    /// says where the joint is.
    pub fn open(url: &str, p: &NaoParams, arm: &ArmParams) -> Result<Self, DeviceError> {
        let unavailable = |what: String| DeviceError::lost(FaultKind::Unavailable, what);
        let mut bridge = Command::new(&p.python)
            .args(["-m", "acrl_node.nao", "bridge", "--url", url, "--joint", &p.joint])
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
        let info = NaoInfo { url: url.to_string(), joint: p.joint.clone() };
        let mut nao = Self {
            bridge,
            to_bridge,
            replies,
            joint: Joint::new(arm),
            timeout: seconds(p.timeout_ms / 1e3),
            theta: arm.theta_0,
            info,
            lost: false,
        };
        let ready = nao.reply(seconds(p.connect_timeout_s)).map_err(|e| {
            nao.kill();
            DeviceError::lost(FaultKind::Unavailable, e.message)
        })?;
        match ready.strip_prefix("ready ").and_then(|a| a.trim().parse::<f64>().ok()) {
            Some(angle) => nao.theta = theta_of(angle),
            None => {
                nao.kill();
                return Err(unavailable(format!("NAOqi at {url}: the bridge said `{ready}`")));
            }
        }
        Ok(nao)
    }

    /// The Nao and joint.
    pub fn info(&self) -> &NaoInfo {
        &self.info
    }

    /// The last sensed angle (`theta`).
    pub fn theta(&self) -> f64 {
        self.theta
    }

    /// Reads the joint's angle (`getAngles(joint, True)`) as `theta`.
    pub fn sense(&mut self) -> Result<f64, DeviceError> {
        let reply = self.call("sense")?;
        let angle = reply
            .strip_prefix("angle ")
            .and_then(|a| a.trim().parse::<f64>().ok())
            .ok_or_else(|| self.protocol(&reply))?;
        self.theta = theta_of(angle);
        Ok(self.theta)
    }

    /// Sends the joint toward the last sensed angle plus the increment `a`, clipped as the
    /// simulated joint clips it (`setAngles`, which does not wait for the move).
    pub fn apply(&mut self, a: f64) -> Result<f64, DeviceError> {
        let goal = self.joint.command(self.theta, a);
        let reply = self.call(&format!("set {:?}", joint_angle(goal)))?;
        if reply != "ok" {
            return Err(self.protocol(&reply));
        }
        Ok(goal)
    }

    /// Turns the stiffness off and ends the bridge.
    pub fn close(mut self) -> Result<(), DeviceError> {
        let outcome = if self.lost { Ok(()) } else { self.call("close").map(|_| ()) };
        let _ = self.bridge.wait();
        outcome
    }

    fn call(&mut self, command: &str) -> Result<String, DeviceError> {
        if self.lost {
            return Err(DeviceError::lost(FaultKind::Gone, format!("NAOqi at {}: given up", self.info.url)));
        }
        if writeln!(self.to_bridge, "{command}").and_then(|_| self.to_bridge.flush()).is_err() {
            return Err(self.give_up("the bridge is gone".into()));
        }
        self.reply(self.timeout)
    }

    /// The bridge's next reply; an `error` reply or a bridge that ended gives the Nao up.
    fn reply(&mut self, timeout: Duration) -> Result<String, DeviceError> {
        match self.replies.recv_timeout(timeout) {
            Ok(line) => match line.strip_prefix("error ") {
                Some(message) => Err(self.give_up(message.to_string())),
                None => Ok(line),
            },
            Err(RecvTimeoutError::Timeout) => Err(DeviceError::new(
                FaultKind::NoAnswer,
                format!("NAOqi at {}: no answer within {timeout:?}", self.info.url),
            )),
            Err(RecvTimeoutError::Disconnected) => Err(self.give_up("the bridge ended".into())),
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_papers_theta_is_the_magnitude_of_the_left_elbow_roll() {
        let arm = acrl_shared::Config::paper().arm;
        // The paper's joint range is the Nao's, negated.
        assert_eq!(joint_angle(arm.theta_min), LELBOWROLL_LIMITS.1);
        assert_eq!(joint_angle(arm.theta_max), LELBOWROLL_LIMITS.0);
        for theta in [arm.theta_min, 0.7, arm.theta_max] {
            assert_eq!(theta_of(joint_angle(theta)), theta);
            assert!(joint_angle(theta) < 0.0, "the left elbow roll is negative");
        }
    }
}

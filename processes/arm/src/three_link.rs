//! A planar three-link arm (shoulder, elbow, wrist) with rigid-body dynamics, after the arm
//! simulation beside Pilarski et al.'s two-joint experiment (ICRA 2011): uniform links of the
//! configured masses and lengths, joint torques from one position servo per joint (its goal is
//! the sensed angle plus the tick's clipped increment), torque limits, viscous friction and
//! joint limits.
//!
//! The equations of motion are `M(q) q'' + h(q, q') + g(q) = tau - b q'`, with `M` from the
//! links' centre-of-mass Jacobians, `h` their velocity-product accelerations and `g` gravity,
//! stepped by semi-implicit Euler at `substeps` steps a tick.

use crate::{ArmParams, JointVec, ThreeLinkParams};
use nalgebra::{Matrix2x3, Matrix3, Vector2, Vector3};
use serde::{Deserialize, Serialize};

/// The three-link arm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ThreeLinkArm {
    p: ThreeLinkParams,
    /// Joint angles `q` (relative: each link's angle to the one before), rad.
    q: Vector3<f64>,
    /// Joint velocities `q'`, rad/s.
    qd: Vector3<f64>,
    lo: Vector3<f64>,
    hi: Vector3<f64>,
    max_step: Vector3<f64>,
    /// One integration step, s.
    dt: f64,
}

/// `(cos phi, sin phi)` and its derivative `(-sin phi, cos phi)`.
fn unit(phi: f64) -> (Vector2<f64>, Vector2<f64>) {
    let (s, c) = phi.sin_cos();
    (Vector2::new(c, s), Vector2::new(-s, c))
}

impl ThreeLinkArm {
    /// The arm at rest at each joint's `theta_0`, stepped for ticks of `tick_s` seconds.
    pub fn new(p: &ThreeLinkParams, joints: &[ArmParams; 3], tick_s: f64) -> Self {
        let each = |f: fn(&ArmParams) -> f64| Vector3::from_iterator(joints.iter().map(f));
        Self {
            p: p.clone(),
            q: each(|j| j.theta_0),
            qd: Vector3::zeros(),
            lo: each(|j| j.theta_min),
            hi: each(|j| j.theta_max),
            max_step: each(|j| j.max_step),
            dt: tick_s / f64::from(p.substeps.max(1)),
        }
    }

    /// The joint angles, shoulder to wrist.
    pub fn theta(&self) -> JointVec {
        let mut out = JointVec::zeros();
        out.fixed_rows_mut::<3>(0).copy_from(&self.q);
        out
    }

    /// The joint velocities, rad/s.
    pub fn velocity(&self) -> Vector3<f64> {
        self.qd
    }

    /// One tick: each servo's goal is its sensed angle plus `a` (clipped to the step and the
    /// range; a non-finite increment holds), then the arm moves under the servos' torques.
    pub fn apply(&mut self, a: &JointVec) -> JointVec {
        let step = Vector3::from_fn(|j, _| if a[j].is_finite() { a[j] } else { 0.0 });
        let step = step.zip_map(&self.max_step, |a, m| a.clamp(-m, m));
        let goal = (self.q + step).zip_zip_map(&self.lo, &self.hi, |g, lo, hi| g.clamp(lo, hi));
        for _ in 0..self.p.substeps.max(1) {
            let tau = self.servo_torque(&goal);
            self.integrate(&tau);
        }
        self.theta()
    }

    /// The servos' torques toward `goal`, within the motors' limits.
    fn servo_torque(&self, goal: &Vector3<f64>) -> Vector3<f64> {
        let p = &self.p;
        Vector3::from_fn(|j, _| {
            let t = p.kp[j] * (goal[j] - self.q[j]) - p.kd[j] * self.qd[j];
            t.clamp(-p.max_torque[j], p.max_torque[j])
        })
    }

    /// One semi-implicit Euler step under the joint torques `tau`; the limits stop a joint.
    fn integrate(&mut self, tau: &Vector3<f64>) {
        let (m, bias) = self.dynamics();
        let friction = Vector3::from(self.p.damping).component_mul(&self.qd);
        let rhs = tau - bias - friction;
        // `M` is symmetric positive definite for positive masses and lengths.
        let qdd = m.cholesky().map_or_else(Vector3::zeros, |c| c.solve(&rhs));
        self.qd += qdd * self.dt;
        self.q += self.qd * self.dt;
        for j in 0..3 {
            if self.q[j] < self.lo[j] {
                self.q[j] = self.lo[j];
                self.qd[j] = self.qd[j].max(0.0);
            } else if self.q[j] > self.hi[j] {
                self.q[j] = self.hi[j];
                self.qd[j] = self.qd[j].min(0.0);
            }
        }
    }

    /// The mass matrix `M(q)` and the bias `h(q, q') + g(q)`.
    fn dynamics(&self) -> (Matrix3<f64>, Vector3<f64>) {
        let p = &self.p;
        // Each link's absolute angle and angular velocity.
        let phi = Vector3::new(self.q[0], self.q[0] + self.q[1], self.q[0] + self.q[1] + self.q[2]);
        let phid = Vector3::new(self.qd[0], self.qd[0] + self.qd[1], self.qd[0] + self.qd[1] + self.qd[2]);
        let mut m = Matrix3::zeros();
        let mut bias = Vector3::zeros();
        for i in 0..3 {
            // The link's centre-of-mass Jacobian and its acceleration with q'' = 0: every link
            // up to i contributes its length (link i half of it).
            let mut jv = Matrix2x3::zeros();
            let mut centripetal = Vector2::zeros();
            for k in 0..=i {
                let r = if k < i { p.lengths[k] } else { p.lengths[i] / 2.0 };
                let (u, du) = unit(phi[k]);
                for j in 0..=k {
                    jv.column_mut(j).axpy(r, &du, 1.0);
                }
                centripetal -= u * (r * phid[k] * phid[k]);
            }
            let inertia = p.masses[i] * p.lengths[i] * p.lengths[i] / 12.0;
            let jw = Vector3::from_fn(|j, _| if j <= i { 1.0 } else { 0.0 });
            m += jv.transpose() * jv * p.masses[i] + jw * jw.transpose() * inertia;
            bias += jv.transpose() * centripetal * p.masses[i];
            // Gravity pulls along -y: the y row of the Jacobian, times m g.
            bias += jv.row(1).transpose() * (p.masses[i] * p.gravity);
        }
        (m, bias)
    }

    /// The kinetic energy `q'^T M q' / 2`, J.
    pub fn kinetic_energy(&self) -> f64 {
        let (m, _) = self.dynamics();
        0.5 * self.qd.dot(&(m * self.qd))
    }

    /// Sets the joint velocities (for tests of the dynamics).
    #[cfg(test)]
    fn set_velocity(&mut self, qd: Vector3<f64>) {
        self.qd = qd;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::PhysicalParams;

    fn joint(lo: f64, hi: f64, theta_0: f64) -> ArmParams {
        ArmParams {
            theta_min: lo,
            theta_max: hi,
            max_step: 0.05,
            theta_0,
            physical: false,
            physics: PhysicalParams { stiffness: 1.0, inertia: 0.0, jitter: 0.0, backlash: 0.0 },
            three_link: ThreeLinkParams::default(),
        }
    }

    /// The ICRA 2011 joint ranges.
    fn icra() -> [ArmParams; 3] {
        [joint(0.0, 2.8, 1.0), joint(-2.5, 0.0, -1.2), joint(-1.5, 1.5, 0.0)]
    }

    fn increments(a: [f64; 3]) -> JointVec {
        let mut v = JointVec::zeros();
        v.fixed_rows_mut::<3>(0).copy_from_slice(&a);
        v
    }

    #[test]
    fn a_free_arm_keeps_its_energy() {
        // No torque, friction or gravity: the links only exchange momentum.
        let p = ThreeLinkParams { damping: [0.0; 3], substeps: 2000, ..ThreeLinkParams::default() };
        let wide = [joint(-10.0, 10.0, 0.3), joint(-10.0, 10.0, 0.5), joint(-10.0, 10.0, -0.4)];
        let mut arm = ThreeLinkArm::new(&p, &wide, 0.03);
        arm.set_velocity(Vector3::new(1.0, -0.5, 2.0));
        let e0 = arm.kinetic_energy();
        for _ in 0..30 {
            for _ in 0..2000 {
                arm.integrate(&Vector3::zeros());
            }
        }
        let e1 = arm.kinetic_energy();
        assert!((e1 - e0).abs() < 0.01 * e0, "energy {e0} -> {e1}");
    }

    #[test]
    fn the_mass_matrix_is_the_textbook_one_for_two_links() {
        // With the wrist a negligible link, the first two links are the classic two-link arm:
        // M11 = I1 + I2 + m1 r1^2 + m2 (l1^2 + r2^2 + 2 l1 r2 cos q2), M12 = I2 + m2 (r2^2 + l1 r2 cos q2),
        // M22 = I2 + m2 r2^2, with r = l / 2 and I = m l^2 / 12.
        let p = ThreeLinkParams { masses: [1.8, 1.1, 1e-12], ..ThreeLinkParams::default() };
        let mut arm = ThreeLinkArm::new(&p, &icra(), 0.03);
        arm.q = Vector3::new(0.7, -1.1, 0.0);
        let (m, _) = arm.dynamics();
        let (m1, m2, l1, l2) = (1.8, 1.1, 1.0, 1.0);
        let (r1, r2, i1, i2) = (l1 / 2.0, l2 / 2.0, m1 * l1 * l1 / 12.0, m2 * l2 * l2 / 12.0);
        let c2 = (-1.1f64).cos();
        let m11 = i1 + i2 + m1 * r1 * r1 + m2 * (l1 * l1 + r2 * r2 + 2.0 * l1 * r2 * c2);
        let m12 = i2 + m2 * (r2 * r2 + l1 * r2 * c2);
        let m22 = i2 + m2 * r2 * r2;
        for (got, want) in [(m[(0, 0)], m11), (m[(0, 1)], m12), (m[(1, 0)], m12), (m[(1, 1)], m22)] {
            assert!((got - want).abs() < 1e-9, "{got} != {want}");
        }
    }

    #[test]
    fn the_servos_reach_their_goals_within_torque_and_joint_limits() {
        let p = ThreeLinkParams::default();
        let mut arm = ThreeLinkArm::new(&p, &icra(), 1.0 / 33.0);
        // Up on the shoulder, down on the elbow at the step limit, for two seconds.
        for _ in 0..66 {
            let goal = arm.q + Vector3::new(0.02, -0.05, 0.0);
            let tau = arm.servo_torque(&goal);
            for j in 0..3 {
                assert!(tau[j].abs() <= p.max_torque[j], "joint {j}: {}", tau[j]);
            }
            arm.apply(&increments([0.02, -0.05, 0.0]));
            assert!(arm.q[1] >= -2.5, "never past the limit: {}", arm.q[1]);
        }
        for _ in 0..66 {
            arm.apply(&increments([0.0, 0.0, 0.0]));
        }
        let q = arm.theta();
        // The servo lags its goals, which start from the sensed angle each tick, but goes most
        // of the 1.32 rad commanded, and holds where it got to.
        assert!(q[0] > 1.0 + 0.6 * 1.32 && q[0] < 2.4, "shoulder {}", q[0]);
        assert!((q[1] + 2.5).abs() < 0.01, "the elbow stops at its limit: {}", q[1]);
        assert!(q[2].abs() < 0.05, "the wrist stays near its start: {}", q[2]);
        assert!(arm.velocity().norm() < 0.05, "settled: {}", arm.velocity().norm());
        // A large or non-finite increment is clipped to the step, or holds.
        let before = arm.theta();
        let after = arm.apply(&increments([f64::NAN, 10.0, -10.0]));
        assert!((after[0] - before[0]).abs() < 0.02, "a NaN holds");
        assert!((after[2] - before[2]) > -0.06, "clipped to the step");
    }

    #[test]
    fn gravity_pulls_an_unpowered_arm_down() {
        let p = ThreeLinkParams { gravity: 9.81, ..ThreeLinkParams::default() };
        let mut arm = ThreeLinkArm::new(&p, &icra(), 0.03);
        arm.q = Vector3::new(1.0, -0.5, 0.0);
        for _ in 0..10 {
            arm.integrate(&Vector3::zeros());
        }
        assert!(arm.qd[0] < 0.0, "the shoulder falls: {}", arm.qd[0]);
    }
}

//! Inverse dynamics by the recursive Newton–Euler algorithm.

use nalgebra::Vector3;

use super::kinematics::JointRotation;
use super::products::{cross, times};
use super::{Scalar, Workspace, check_dof, check_lengths, vector};
use crate::robot::Robot;

/// Joint torques τ = M(q)q̈ + C(q,q̇)q̇ + g(q) (N·m) that move the rigid arm
/// with q, q̇, q̈ under gravity `gravity_mps2` (base frame), by the recursive
/// Newton–Euler algorithm in link frames (Luh, Walker, Paul, "On-line
/// computational scheme for mechanical manipulators", ASME JDSMC 1980;
/// the form of Siciliano et al., *Robotics: Modelling, Planning and
/// Control*, 2009, eqs. 7.107–7.111, for standard DH frames).
///
/// Outward, with ^{i−1}R_i, z₀ = (0, 0, 1), r_i = ^{i−1}R_iᵀ p_i the
/// vector from o_{i−1} to o_i and c_i the centre of mass, all in frame i,
/// and the base accelerating by −g (which brings gravity in):
///
/// ```text
/// ω_i = Rᵀ(ω_{i−1} + q̇_i z₀)
/// ω̇_i = Rᵀ(ω̇_{i−1} + q̈_i z₀ + q̇_i ω_{i−1} × z₀)
/// a_i = Rᵀ a_{i−1} + ω̇_i × r_i + ω_i × (ω_i × r_i)
/// a_ci = a_i + ω̇_i × c_i + ω_i × (ω_i × c_i)
/// ```
///
/// inward, with f_i and μ_i the force and moment (about o_{i−1}) that link
/// i−1 exerts on link i:
///
/// ```text
/// f_i = R_{i+1} f_{i+1} + m_i a_ci
/// μ_i = R_{i+1} μ_{i+1} + r_i × f_i + c_i × m_i a_ci + I_i ω̇_i + ω_i × I_i ω_i
/// τ_i = μ_iᵀ Rᵀ z₀
/// ```
///
/// # Panics
/// If a vector does not have one entry per joint.
pub fn inverse_dynamics<D: Scalar>(
    robot: &Robot,
    q: &[D],
    qd: &[D],
    qdd: &[D],
    gravity_mps2: &[f64; 3],
) -> Vec<D> {
    check_dof(robot, &[q, qd, qdd]);
    let mut tau = vec![D::from(0.0); robot.dof()];
    super::workspace::cached(robot, |w| {
        w.inverse_dynamics(q, qd, qdd, gravity_mps2, &mut tau);
    });
    tau
}

/// The axes a vector of the arm is given in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Axes {
    /// The base frame's.
    Base,
    /// The last link frame's (the flange's).
    Flange,
}

/// The acceleration (m/s²) of the tool-centre point — the point `tool_m`
/// of the last link frame — when the arm moves with q, q̇, q̈:
/// J(q)q̈ + J̇(q, q̇)q̇ of [`crate::dynamics::tcp_jacobian`], without forming
/// J or J̇. The outward pass of [`inverse_dynamics`] without gravity gives
/// it in the flange's axes, carried from the last link's origin to the
/// tool; in the base frame's it is that vector turned by the joint
/// rotations, ^0R_n = ^0R_1 ·…· ^{n−1}R_n applied to it. A dual number
/// through it costs a few times the real-valued pass. In the flange's
/// axes it does not depend on q₁ at all (a turn of the whole arm about the
/// first joint's axis does not change the motion seen from the arm), not
/// even through rounding; its norm is the same in both.
///
/// # Panics
/// If a vector does not have one entry per joint.
pub fn tcp_acceleration<D: Scalar>(
    robot: &Robot,
    q: &[D],
    qd: &[D],
    qdd: &[D],
    tool_m: &[f64; 3],
    axes: Axes,
) -> Vector3<D> {
    check_dof(robot, &[q, qd, qdd]);
    super::workspace::cached(robot, |w| {
        let mut accel = w.tcp_acceleration_in_flange(q, qd, qdd, tool_m);
        if axes == Axes::Base {
            for transform in w.local.iter().rev() {
                accel = transform.rotation.times(&accel);
            }
        }
        accel
    })
}

/// What the outward pass leaves for the inward one, per link, in frame i.
#[derive(Debug, Clone, Copy)]
pub(super) struct Outward<D: Scalar> {
    /// m_i a_ci.
    force: Vector3<D>,
    /// c_i × m_i a_ci + I_i ω̇_i + ω_i × I_i ω_i.
    moment: Vector3<D>,
}

impl<D: Scalar> Default for Outward<D> {
    fn default() -> Self {
        Outward {
            force: Vector3::zeros(),
            moment: Vector3::zeros(),
        }
    }
}

impl<D: Scalar> Workspace<D> {
    /// [`inverse_dynamics`] into `tau`.
    ///
    /// # Panics
    /// If a vector does not have one entry per joint.
    pub fn inverse_dynamics(
        &mut self,
        q: &[D],
        qd: &[D],
        qdd: &[D],
        gravity_mps2: &[f64; 3],
        tau: &mut [D],
    ) {
        check_lengths(self.dof(), &[qd, qdd, tau]);
        self.set_configuration(q, false);
        self.newton_euler(qd, Some(qdd), gravity_mps2, tau);
    }

    /// [`tcp_acceleration`] in the flange's axes.
    ///
    /// # Panics
    /// If a vector does not have one entry per joint.
    pub fn tcp_acceleration_in_flange(
        &mut self,
        q: &[D],
        qd: &[D],
        qdd: &[D],
        tool_m: &[f64; 3],
    ) -> Vector3<D> {
        check_lengths(self.dof(), &[qd, qdd]);
        self.set_configuration(q, false);
        let mut motion = LinkMotion::base(Vector3::zeros());
        let links = self.joints.iter().zip(&self.local);
        for ((joint, transform), (&rate, &rate_dot)) in links.zip(qd.iter().zip(qdd)) {
            motion = motion.outward(&transform.rotation, &joint.r, rate, rate_dot);
        }
        motion.point_acceleration(&Vector3::from(*tool_m))
    }

    /// The Newton–Euler passes of [`inverse_dynamics`] at the joint
    /// transforms of the last [`Workspace::set_configuration`], q̈ = 0 if
    /// `qdd` is `None` (the bias torques C(q,q̇)q̇ + g(q) under gravity).
    pub(super) fn newton_euler(
        &mut self,
        qd: &[D],
        qdd: Option<&[D]>,
        gravity_mps2: &[f64; 3],
        tau: &mut [D],
    ) {
        let zero = D::from(0.0);
        let mut motion = LinkMotion::base(-vector::<D>(gravity_mps2));
        let links = self.joints.iter().zip(&self.local).zip(&mut self.outward);
        for (i, ((joint, transform), out)) in links.enumerate() {
            let (rate, rate_dot) = (qd[i], qdd.map_or(zero, |qdd| qdd[i]));
            motion = motion.outward(&transform.rotation, &joint.r, rate, rate_dot);
            let LinkMotion {
                omega, omega_dot, ..
            } = motion;
            let c = &joint.com;
            let force = motion.point_acceleration(c).map(|a| a * joint.mass);
            out.force = force;
            // c × f = −(f × c), c a constant.
            out.moment = -cross(&force, c)
                + times(&joint.inertia, &omega_dot)
                + cross(&omega, &times(&joint.inertia, &omega));
        }
        let mut force = Vector3::<D>::zeros();
        let mut moment = Vector3::<D>::zeros();
        for i in (0..self.dof()).rev() {
            let (joint, out) = (&self.joints[i], &self.outward[i]);
            match self.local.get(i + 1) {
                Some(outer) => {
                    force = outer.rotation.times(&force) + out.force;
                    moment = outer.rotation.times(&moment) - cross(&force, &joint.r) + out.moment;
                }
                None => {
                    force = out.force;
                    moment = -cross(&force, &joint.r) + out.moment;
                }
            }
            let axis = &joint.axis;
            tau[i] = moment.x * axis.x + moment.y * axis.y + moment.z * axis.z;
        }
    }
}

/// The motion of a link's frame i in its own axes: the angular velocity
/// ω_i, its rate ω̇_i and the acceleration a_i of the origin o_i, as the
/// outward pass of [`inverse_dynamics`] carries them.
#[derive(Debug, Clone, Copy)]
pub(super) struct LinkMotion<D: Scalar> {
    omega: Vector3<D>,
    omega_dot: Vector3<D>,
    accel: Vector3<D>,
}

impl<D: Scalar> LinkMotion<D> {
    /// The base frame, not turning, its origin accelerating by `accel`.
    pub(super) fn base(accel: Vector3<D>) -> Self {
        LinkMotion {
            omega: Vector3::zeros(),
            omega_dot: Vector3::zeros(),
            accel,
        }
    }

    /// The motion of the next link, turned by ^{i−1}R_i = `rotation` from
    /// this one, its origin at `r` (frame i, from o_{i−1}), its joint
    /// moving at q̇_i = `rate`, q̈_i = `rate_dot` (the outward equations of
    /// [`inverse_dynamics`]).
    pub(super) fn outward(
        &self,
        rotation: &JointRotation<D>,
        r: &Vector3<f64>,
        rate: D,
        rate_dot: D,
    ) -> Self {
        let (omega, omega_dot) = (&self.omega, &self.omega_dot);
        // With z₀ = (0, 0, 1): ω_{i−1} + q̇_i z₀ and
        // ω̇_{i−1} + q̈_i z₀ + q̇_i ω_{i−1} × z₀, ω × z₀ = (ω_y, −ω_x, 0).
        let turning = Vector3::new(omega.x, omega.y, omega.z + rate);
        let turning_dot = Vector3::new(
            omega_dot.x + omega.y * rate,
            omega_dot.y - omega.x * rate,
            omega_dot.z + rate_dot,
        );
        let omega_dot = rotation.transpose_times(&turning_dot);
        let omega = rotation.transpose_times(&turning);
        let accel = rotation.transpose_times(&self.accel)
            + cross(&omega_dot, r)
            + cross(&omega, &cross(&omega, r));
        LinkMotion {
            omega,
            omega_dot,
            accel,
        }
    }

    /// The acceleration of the point `p` fixed in the link (its axes):
    /// a_i + ω̇_i × p + ω_i × (ω_i × p).
    pub(super) fn point_acceleration(&self, p: &Vector3<f64>) -> Vector3<D> {
        self.accel + cross(&self.omega_dot, p) + cross(&self.omega, &cross(&self.omega, p))
    }
}

/// The Coriolis and centrifugal torques C(q,q̇)q̇ (N·m): [`inverse_dynamics`]
/// with q̈ = 0 and no gravity.
pub fn coriolis_torque<D: Scalar>(robot: &Robot, q: &[D], qd: &[D]) -> Vec<D> {
    let zero = vec![D::from(0.0); q.len()];
    inverse_dynamics(robot, q, qd, &zero, &[0.0; 3])
}

/// The gravity torques g(q) (N·m) under the robot's own gravity:
/// [`inverse_dynamics`] at rest, g(q) = ∂V/∂q.
pub fn gravity_torque<D: Scalar>(robot: &Robot, q: &[D]) -> Vec<D> {
    let zero = vec![D::from(0.0); q.len()];
    inverse_dynamics(robot, q, &zero, &zero, &robot.gravity_mps2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::mass_matrix;
    use crate::dynamics::testing::{Lcg, relative_error, torque_from_lagrangian};
    use crate::robot::presets;
    use nalgebra::{DVector, SVector};
    use num_dual::{DualSVec64, jacobian};

    /// The tool's acceleration is the second time derivative of its
    /// position along q(t) = q + t q̇ + t²/2 q̈ at t = 0: the ε₁ε₂ part of a
    /// hyper-dual position at q + (ε₁ + ε₂) q̇ + ε₁ε₂ q̈, forward
    /// kinematics alone. It is also J q̈ + J̇ q̇ of the geometric Jacobian, J̇
    /// by a dual number along q̇.
    #[test]
    fn the_tool_acceleration_is_the_second_derivative_of_its_position() {
        // In the flange's axes it is the same vector turned, and the same to
        // the bit whatever the first joint's angle.
        use crate::dynamics::{link_frames, tcp_jacobian, tcp_position};
        use num_dual::{Dual64, HyperDual64};
        let mut rng = Lcg(23);
        for robot in [presets::ur16e(), presets::wafer_robot()] {
            let n = robot.dof();
            for _ in 0..20 {
                let (q, qd, qdd) = (
                    rng.vector(n, -3.0, 3.0),
                    rng.vector(n, -2.0, 2.0),
                    rng.vector(n, -5.0, 5.0),
                );
                let tool = [
                    rng.uniform(-0.2, 0.2),
                    rng.uniform(-0.2, 0.2),
                    rng.uniform(0.0, 0.3),
                ];
                let a = tcp_acceleration(&robot, &q, &qd, &qdd, &tool, Axes::Base);
                let along: Vec<HyperDual64> = (0..n)
                    .map(|i| HyperDual64::new(q[i], qd[i], qd[i], qdd[i]))
                    .collect();
                let taylor = tcp_position(&robot, &along, &tool).map(|p| p.eps1eps2);
                let moving: Vec<Dual64> = (0..n).map(|i| Dual64::new(q[i], qd[i])).collect();
                let j = tcp_jacobian(&robot, &moving, &tool);
                let mut jacobian = Vector3::zeros();
                for i in 0..n {
                    for r in 0..3 {
                        jacobian[r] += (j[(r, i)] * Dual64::new(qd[i], qdd[i])).eps;
                    }
                }
                let scale = 1.0 + taylor.norm();
                assert!((a - taylor).norm() < 1e-13 * scale, "{a} vs {taylor}");
                let flange = link_frames(&robot, &q).last().unwrap().rotation;
                let local = flange * tcp_acceleration(&robot, &q, &qd, &qdd, &tool, Axes::Flange);
                assert!(
                    (local - taylor).norm() < 1e-13 * scale,
                    "{local} vs {taylor}"
                );
                let turned: Vec<f64> = (0..n)
                    .map(|i| q[i] + if i == 0 { 0.7 } else { 0.0 })
                    .collect();
                assert_eq!(
                    tcp_acceleration(&robot, &turned, &qd, &qdd, &tool, Axes::Flange),
                    tcp_acceleration(&robot, &q, &qd, &qdd, &tool, Axes::Flange),
                    "the first joint's angle enters"
                );
                assert!((a - jacobian).norm() < 1e-13 * scale, "{a} vs {jacobian}");
            }
        }
    }

    /// The free function runs on a workspace kept for the thread: calls
    /// that alternate robots and scalar types, one inside another, each give
    /// a new workspace's torques to the bit.
    #[test]
    fn a_kept_workspace_gives_a_new_ones_torques_for_each_robot_and_scalar() {
        let robots = [presets::ur16e(), presets::planar_2link()];
        let mut rng = Lcg(7);
        for round in 0..6 {
            let robot = &robots[round % 2];
            let n = robot.dof();
            let (q, qd, qdd) = (
                rng.vector(n, -3.0, 3.0),
                rng.vector(n, -2.0, 2.0),
                rng.vector(n, -5.0, 5.0),
            );
            let g = &robot.gravity_mps2;
            let mut fresh = vec![0.0; n];
            Workspace::new(robot).inverse_dynamics(&q, &qd, &qdd, g, &mut fresh);
            assert_eq!(inverse_dynamics(robot, &q, &qd, &qdd, g), fresh);
            let dual = |v: &[f64]| -> Vec<num_dual::Dual64> {
                v.iter().map(|&x| num_dual::Dual64::new(x, 1.0)).collect()
            };
            let (dq, dqd, dqdd) = (dual(&q), dual(&qd), dual(&qdd));
            let mut fresh = vec![num_dual::Dual64::from_re(0.0); n];
            Workspace::new(robot).inverse_dynamics(&dq, &dqd, &dqdd, g, &mut fresh);
            assert_eq!(inverse_dynamics(robot, &dq, &dqd, &dqdd, g), fresh);
        }
        // A call inside another for the same robot and scalar.
        let robot = &robots[0];
        let q = rng.vector(6, -3.0, 3.0);
        let outer = super::super::workspace::cached(robot, |_: &mut Workspace<f64>| {
            inverse_dynamics(robot, &q, &q, &q, &robot.gravity_mps2)
        });
        assert_eq!(
            outer,
            inverse_dynamics(robot, &q, &q, &q, &robot.gravity_mps2)
        );
    }

    /// RNEA against Lagrange's equations on seeded random states.
    fn agrees_with_the_lagrangian(robot: &Robot, seed: u64) {
        let n = robot.dof();
        let mut rng = Lcg(seed);
        for _ in 0..25 {
            let q = rng.vector(n, -3.0, 3.0);
            let qd = rng.vector(n, -2.0, 2.0);
            let qdd = rng.vector(n, -5.0, 5.0);
            let rnea = inverse_dynamics(robot, &q, &qd, &qdd, &robot.gravity_mps2);
            let lagrange = torque_from_lagrangian(robot, &q, &qd, &qdd);
            let e = relative_error(&rnea, &lagrange);
            assert!(
                e < 1e-10,
                "{}: relative error {e:e}\n{rnea:?}\n{lagrange:?}",
                robot.name
            );
        }
    }

    #[test]
    fn rnea_agrees_with_the_lagrangian_on_the_planar_arm() {
        agrees_with_the_lagrangian(&presets::planar_2link(), 1);
    }

    #[test]
    fn rnea_agrees_with_the_lagrangian_on_the_ur16e() {
        agrees_with_the_lagrangian(&presets::ur16e(), 2);
    }

    #[test]
    fn rnea_agrees_with_the_lagrangian_on_the_wafer_robot() {
        agrees_with_the_lagrangian(&presets::wafer_robot(), 3);
    }

    #[test]
    fn planar_arm_matches_the_textbook_closed_form() {
        // Spong, Hutchinson, Vidyasagar 2006, §7.4.1 (two-link planar elbow
        // arm, q from the horizontal, gravity along −y):
        // d₁₁ = m₁l_c1² + m₂(l₁² + l_c2² + 2l₁l_c2 cos q₂) + I₁ + I₂,
        // d₁₂ = m₂(l_c2² + l₁l_c2 cos q₂) + I₂, d₂₂ = m₂l_c2² + I₂,
        // φ₁ = (m₁l_c1 + m₂l₁) g cos q₁ + m₂l_c2 g cos(q₁ + q₂),
        // φ₂ = m₂l_c2 g cos(q₁ + q₂),
        // C q̇ = (h(2q̇₁q̇₂ + q̇₂²), −h q̇₁²) with h = −m₂l₁l_c2 sin q₂.
        let robot = presets::planar_2link();
        let [j1, j2] = [&robot.joints[0], &robot.joints[1]];
        let (m1, m2) = (j1.link.mass_kg, j2.link.mass_kg);
        let l1 = j1.dh.a_m;
        // Frame i sits at the far end of link i: the COM is at l_ci − l_i on x_i.
        let lc1 = l1 + j1.link.com_m[0];
        let lc2 = j2.dh.a_m + j2.link.com_m[0];
        let (i1, i2) = (j1.link.inertia_kgm2[2], j2.link.inertia_kgm2[2]);
        let g = -robot.gravity_mps2[1];
        let mut rng = Lcg(5);
        for _ in 0..25 {
            let q = rng.vector(2, -3.0, 3.0);
            let qd = rng.vector(2, -2.0, 2.0);
            let qdd = rng.vector(2, -5.0, 5.0);
            let c2 = q[1].cos();
            let d11 = m1 * lc1 * lc1 + m2 * (l1 * l1 + lc2 * lc2 + 2.0 * l1 * lc2 * c2) + i1 + i2;
            let d12 = m2 * (lc2 * lc2 + l1 * lc2 * c2) + i2;
            let d22 = m2 * lc2 * lc2 + i2;
            let m = mass_matrix(&robot, &q);
            let expected_m = [[d11, d12], [d12, d22]];
            for (i, row) in expected_m.iter().enumerate() {
                for (j, &e) in row.iter().enumerate() {
                    assert!(
                        (m[(i, j)] - e).abs() < 1e-12,
                        "M[{i}][{j}] = {} vs {e}",
                        m[(i, j)]
                    );
                }
            }
            let c12 = (q[0] + q[1]).cos();
            let phi = [
                (m1 * lc1 + m2 * l1) * g * q[0].cos() + m2 * lc2 * g * c12,
                m2 * lc2 * g * c12,
            ];
            let h = -m2 * l1 * lc2 * q[1].sin();
            let coriolis = [
                h * (2.0 * qd[0] * qd[1] + qd[1] * qd[1]),
                -h * qd[0] * qd[0],
            ];
            let tau = inverse_dynamics(&robot, &q, &qd, &qdd, &robot.gravity_mps2);
            for i in 0..2 {
                let e =
                    expected_m[i][0] * qdd[0] + expected_m[i][1] * qdd[1] + coriolis[i] + phi[i];
                assert!(
                    (tau[i] - e).abs() < 1e-10 * e.abs().max(1.0),
                    "τ{i} = {} vs {e}",
                    tau[i]
                );
            }
            let gravity = gravity_torque(&robot, &q);
            assert!(relative_error(&gravity, &phi) < 1e-12);
        }
    }

    #[test]
    fn dual_jacobian_of_rnea_matches_finite_differences() {
        // ∂τ/∂q by DualSVec64<6> through the RNEA, against central
        // differences with h = 1e-6 (error O(h²) ≈ 1e-12 plus round-off).
        let robot = presets::ur16e();
        let mut rng = Lcg(9);
        let q = rng.vector(6, -3.0, 3.0);
        let qd = rng.vector(6, -2.0, 2.0);
        let qdd = rng.vector(6, -5.0, 5.0);
        let (tau, dtau) = jacobian(
            |x: SVector<DualSVec64<6>, 6>| {
                let lift = |v: &[f64]| {
                    v.iter()
                        .map(|&v| DualSVec64::from_re(v))
                        .collect::<Vec<_>>()
                };
                let t = inverse_dynamics(
                    &robot,
                    x.as_slice(),
                    &lift(&qd),
                    &lift(&qdd),
                    &robot.gravity_mps2,
                );
                SVector::<DualSVec64<6>, 6>::from_column_slice(&t)
            },
            &SVector::<f64, 6>::from_column_slice(&q),
        );
        let plain = inverse_dynamics(&robot, &q, &qd, &qdd, &robot.gravity_mps2);
        assert_eq!(
            tau.as_slice(),
            plain.as_slice(),
            "dual real part differs from f64"
        );
        let h = 1e-6;
        let scale = dtau.abs().max().max(1.0);
        for k in 0..6 {
            let (mut plus, mut minus) = (q.clone(), q.clone());
            plus[k] += h;
            minus[k] -= h;
            let difference = (DVector::from_vec(inverse_dynamics(
                &robot,
                &plus,
                &qd,
                &qdd,
                &robot.gravity_mps2,
            )) - DVector::from_vec(inverse_dynamics(
                &robot,
                &minus,
                &qd,
                &qdd,
                &robot.gravity_mps2,
            ))) / (2.0 * h);
            for i in 0..6 {
                let e = (dtau[(i, k)] - difference[i]).abs() / scale;
                assert!(
                    e < 1e-7,
                    "∂τ{i}/∂q{k}: dual {} vs difference {} ",
                    dtau[(i, k)],
                    difference[i]
                );
            }
        }
    }
}

//! A serial arm with flexible joints, Spong's reduced model, integrated as
//! an ODE: the analytic reference that the rapier arms are checked against.

use std::sync::{Mutex, PoisonError};

use nalgebra::{DMatrix, DVector, Rotation3, SymmetricEigen, UnitQuaternion, Vector3};

use super::{
    Body, Gravity, InvalidParameter, Plant, PlantError, Pose, Shape, finite, non_negative, positive,
};
use crate::dynamics::{
    Frame, Workspace, gravity_torque, kinetic_energy, link_frames, mass_matrix, potential_energy,
    tool_jacobian, tool_point,
};
use crate::ode::Rk84;
use crate::port::{Layout, Port};
use crate::robot::Robot;

/// The velocity scale ε of the smoothed Coulomb friction
/// τ_c·tanh(θ̇/ε) (rad/s): below it the friction torque falls linearly to
/// zero instead of switching sign, which keeps the ODE smooth for the
/// integrator.
pub const COULOMB_SMOOTHING_RAD_S: f64 = 1e-3;

/// The default bound on ω_max·h, the highest natural frequency times the
/// substep: [`Rk84::ACCURATE_OMEGA_H`], the phase per step up to which the
/// integrator was designed to keep an oscillation's frequency within 0.16 %
/// and to damp it numerically by ζ ≤ 1.6·10⁻³, a thirtieth of a drive's
/// 5 % (it stays stable to ω h = 4). The UR16e's 552 Hz wrist mode then
/// takes one substep per 1 ms tick, eight evaluations of the dynamics.
pub const DEFAULT_MAX_OMEGA_H: f64 = Rk84::ACCURATE_OMEGA_H;

/// A serial arm with flexible joints, Spong's model (M. W. Spong, "Modeling
/// and control of elastic joint robots", ASME JDSMC 1987), link angles q and
/// motor angles θ (link side), n joints:
///
/// ```text
/// M(q) q̈ + C(q,q̇) q̇ + g(q) = K (θ − q) + D (θ̇ − q̇)
/// J θ̈ + K (θ − q) + D (θ̇ − q̇) = τ − τ_f(θ̇),  τ_f = b θ̇ + τ_c tanh(θ̇/ε)
/// ```
///
/// with K, D, J, b, τ_c the diagonal drive parameters of the [`Robot`] and
/// ε = [`COULOMB_SMOOTHING_RAD_S`]. M, C and g come from
/// [`crate::dynamics`]; q̈ by Cholesky of M.
///
/// Each [`Plant::step`] of dt integrates by the eight-stage, fourth-order
/// [`Rk84`] in
/// [`FlexibleJointArm::substeps`] equal substeps, as many as keep
/// ω_max·h ≤ [`DEFAULT_MAX_OMEGA_H`] (or the bound set with
/// [`FlexibleJointArm::with_max_omega_h`]), ω_max the highest natural
/// frequency of the undamped model linearized at the initial pose; the input
/// is held over the step.
///
/// Input `tau` (N·m, n). Outputs `q`, `qd`, `theta`, `thetad` (n each),
/// `spring_torque` K(θ − q) + D(θ̇ − q̇) (n), `tcp_position` and
/// `tcp_velocity` (3 each, base frame) of the tool-centre point.
#[derive(Debug, Clone)]
pub struct FlexibleJointArm {
    robot: Robot,
    /// x = [q, q̇, θ, θ̇].
    state: Vec<f64>,
    /// The state being integrated, which becomes `state` if it stays finite.
    next_state: Vec<f64>,
    /// The link frames at `state`'s q, for the outputs and poses.
    frames: Vec<Frame<f64>>,
    /// M(q), C(q,q̇)q̇ and g(q) on reused buffers.
    dynamics: Workspace,
    /// The transmitted torques at the state of the last derivative.
    spring: Vec<f64>,
    tool_m: [f64; 3],
    omega_max_rad_s: f64,
    max_omega_h: f64,
    integrator: Rk84,
    inputs: Layout,
    outputs: Layout,
    bodies: Vec<Body>,
    /// Each body's frame in its link's DH frame.
    body_offsets: Vec<Frame<f64>>,
}

/// The energy stored in a [`FlexibleJointArm`], each part in joules.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmEnergy {
    /// Kinetic energy of the links, ½ q̇ᵀ M(q) q̇.
    pub link_kinetic_j: f64,
    /// Potential energy of the links in gravity.
    pub link_potential_j: f64,
    /// Kinetic energy of the rotors, Σ ½ J θ̇².
    pub rotor_kinetic_j: f64,
    /// Energy in the joint springs, Σ ½ K (θ − q)².
    pub spring_j: f64,
}

impl ArmEnergy {
    /// The sum of all four.
    pub fn total_j(&self) -> f64 {
        self.link_kinetic_j + self.link_potential_j + self.rotor_kinetic_j + self.spring_j
    }
}

impl FlexibleJointArm {
    /// The arm at rest at link angles `q0`, each motor at the static spring
    /// deflection that holds gravity, θ = q + K⁻¹ g(q): held by τ = g(q0) it
    /// stays there. The tool-centre point is the last link frame's origin.
    pub fn new(robot: &Robot, q0: &[f64]) -> Result<Self, InvalidParameter> {
        validate(robot, q0)?;
        let n = robot.dof();
        let hold = gravity_torque(robot, q0);
        let theta = q0
            .iter()
            .zip(&hold)
            .zip(&robot.joints)
            .map(|((q, g), joint)| q + g / joint.drive.stiffness_nm_per_rad);
        let state: Vec<f64> = q0
            .iter()
            .copied()
            .chain(std::iter::repeat_n(0.0, n))
            .chain(theta)
            .chain(std::iter::repeat_n(0.0, n))
            .collect();
        let (bodies, body_offsets) = link_bodies(robot);
        let mut arm = FlexibleJointArm {
            robot: robot.clone(),
            next_state: state.clone(),
            frames: link_frames(robot, q0),
            state,
            dynamics: Workspace::new(robot),
            spring: vec![0.0; n],
            tool_m: [0.0; 3],
            omega_max_rad_s: 0.0,
            max_omega_h: DEFAULT_MAX_OMEGA_H,
            integrator: Rk84::new(4 * n),
            inputs: Layout::new(vec![Port::new("tau", "N·m", n, "motor torque")]),
            outputs: Layout::new(vec![
                Port::new("q", "rad", n, "link angle"),
                Port::new("qd", "rad/s", n, "link angular velocity"),
                Port::new("theta", "rad", n, "motor angle (link side)"),
                Port::new("thetad", "rad/s", n, "motor angular velocity"),
                Port::new("spring_torque", "N·m", n, "torque through the transmission"),
                Port::new(
                    "tcp_position",
                    "m",
                    3,
                    "tool-centre point in the base frame",
                ),
                Port::new(
                    "tcp_velocity",
                    "m/s",
                    3,
                    "tool-centre-point velocity in the base frame",
                ),
            ]),
            bodies,
            body_offsets,
        };
        arm.omega_max_rad_s = *arm
            .natural_frequencies_rad_s()
            .last()
            .expect("validated: at least one joint");
        Ok(arm)
    }

    /// The same arm with its tool-centre point at `tool_m` in the last link
    /// frame (m).
    pub fn with_tool_offset(mut self, tool_m: [f64; 3]) -> Self {
        self.tool_m = tool_m;
        self
    }

    /// The same arm integrated with substeps of ω_max·h ≤ `max_omega_h`
    /// (below the integrator's stability limit [`Rk84::STABLE_OMEGA_H`];
    /// smaller is more accurate).
    ///
    /// # Panics
    /// If `max_omega_h` is not in (0, [`Rk84::STABLE_OMEGA_H`]].
    pub fn with_max_omega_h(mut self, max_omega_h: f64) -> Self {
        assert!(
            max_omega_h > 0.0 && max_omega_h <= Rk84::STABLE_OMEGA_H,
            "ω h = {max_omega_h} is outside the integrator's stable (0, {}]",
            Rk84::STABLE_OMEGA_H
        );
        self.max_omega_h = max_omega_h;
        self
    }

    /// The robot the arm was built from.
    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// The flexible modes' natural frequencies at the current pose (rad/s,
    /// ascending, one per joint): ω² the non-zero eigenvalues of
    /// 𝕄⁻¹𝕂 with 𝕄 = diag(M(q), J), 𝕂 = [K −K; −K K], the undamped model
    /// linearized about rest (gravity's stiffness left out, small beside K).
    pub fn natural_frequencies_rad_s(&self) -> Vec<f64> {
        let n = self.robot.dof();
        let mut mass = DMatrix::zeros(2 * n, 2 * n);
        mass.view_mut((0, 0), (n, n))
            .copy_from(&mass_matrix(&self.robot, &self.state[..n]));
        let mut stiffness = DMatrix::zeros(2 * n, 2 * n);
        for (i, joint) in self.robot.joints.iter().enumerate() {
            let (j, k) = (
                joint.drive.motor_inertia_kgm2,
                joint.drive.stiffness_nm_per_rad,
            );
            mass[(n + i, n + i)] = j;
            stiffness[(i, i)] = k;
            stiffness[(n + i, n + i)] = k;
            stiffness[(i, n + i)] = -k;
            stiffness[(n + i, i)] = -k;
        }
        let l = mass
            .cholesky()
            .expect("validated: M(q) and J are positive definite")
            .l();
        let half = l.solve_lower_triangular(&stiffness).expect("L is regular");
        let symmetric = l
            .solve_lower_triangular(&half.transpose())
            .expect("L is regular");
        let mut omega: Vec<f64> = SymmetricEigen::new(symmetric)
            .eigenvalues
            .iter()
            .map(|&l| l.max(0.0).sqrt())
            .collect();
        omega.sort_by(f64::total_cmp);
        omega.split_off(n)
    }

    /// The number of substeps a step of `dt_s` takes:
    /// ⌈ω_max·dt / max ω h⌉, at least one.
    pub fn substeps(&self, dt_s: f64) -> usize {
        ((self.omega_max_rad_s * dt_s / self.max_omega_h).ceil() as usize).max(1)
    }

    /// Sets the state: link angles and rates, motor angles and rates.
    ///
    /// # Panics
    /// If a slice does not have one entry per joint.
    pub fn set_state(&mut self, q: &[f64], qd: &[f64], theta: &[f64], thetad: &[f64]) {
        let n = self.robot.dof();
        for (k, part) in [q, qd, theta, thetad].into_iter().enumerate() {
            self.state[k * n..(k + 1) * n].copy_from_slice(part);
        }
        self.update_frames();
    }

    /// The link frames at the state's q, into `frames`.
    fn update_frames(&mut self) {
        let q = &self.state[..self.robot.dof()];
        self.frames.copy_from_slice(self.dynamics.link_frames(q));
    }

    /// The energy stored in links, rotors and springs.
    pub fn energy(&self) -> ArmEnergy {
        let n = self.robot.dof();
        let (q, qd) = (&self.state[..n], &self.state[n..2 * n]);
        let (theta, thetad) = (&self.state[2 * n..3 * n], &self.state[3 * n..]);
        let mut energy = ArmEnergy {
            link_kinetic_j: kinetic_energy(&self.robot, q, qd),
            link_potential_j: potential_energy(&self.robot, q),
            rotor_kinetic_j: 0.0,
            spring_j: 0.0,
        };
        for (i, joint) in self.robot.joints.iter().enumerate() {
            let deflection = theta[i] - q[i];
            energy.rotor_kinetic_j += 0.5 * joint.drive.motor_inertia_kgm2 * thetad[i] * thetad[i];
            energy.spring_j += 0.5 * joint.drive.stiffness_nm_per_rad * deflection * deflection;
        }
        energy
    }

    /// The gravity model of this arm's links, for controllers that
    /// compensate g(q).
    pub fn gravity(&self) -> ArmGravity {
        ArmGravity::new(self.robot.clone())
    }
}

/// Checks what the model needs: one initial angle per joint and at least
/// one joint, finite geometry, positive rotor inertias and stiffnesses,
/// non-negative damping, friction and masses.
fn validate(robot: &Robot, q0: &[f64]) -> Result<(), InvalidParameter> {
    if robot.dof() == 0 || q0.len() != robot.dof() {
        return Err(InvalidParameter {
            field: "initial_q",
            allowed: "one angle per joint, at least one joint",
            value: q0.len() as f64,
        });
    }
    for &q in q0 {
        finite("initial_q", q)?;
    }
    for &g in &robot.gravity_mps2 {
        finite("gravity_mps2", g)?;
    }
    for joint in &robot.joints {
        let (dh, link, drive) = (&joint.dh, &joint.link, &joint.drive);
        for (field, v) in [
            ("a_m", dh.a_m),
            ("alpha_rad", dh.alpha_rad),
            ("d_m", dh.d_m),
            ("theta_offset_rad", dh.theta_offset_rad),
        ] {
            finite(field, v)?;
        }
        non_negative("mass_kg", link.mass_kg)?;
        for v in link.com_m {
            finite("com_m", v)?;
        }
        for v in link.inertia_kgm2 {
            finite("inertia_kgm2", v)?;
        }
        positive("motor_inertia_kgm2", drive.motor_inertia_kgm2)?;
        positive("stiffness_nm_per_rad", drive.stiffness_nm_per_rad)?;
        non_negative("damping_nms_per_rad", drive.damping_nms_per_rad)?;
        non_negative(
            "viscous_friction_nms_per_rad",
            drive.viscous_friction_nms_per_rad,
        )?;
        non_negative("coulomb_friction_nm", drive.coulomb_friction_nm)?;
    }
    if mass_matrix(robot, q0).cholesky().is_none() {
        return Err(InvalidParameter {
            field: "mass_kg",
            allowed: "links whose masses and inertias make M(q) positive definite",
            value: robot.joints.iter().map(|j| j.link.mass_kg).sum(),
        });
    }
    Ok(())
}

/// Transmitted torque K(θ − q) + D(θ̇ − q̇) of every joint at state x, into
/// `spring`.
fn spring_torques_into(robot: &Robot, x: &[f64], spring: &mut [f64]) {
    let n = robot.dof();
    for (i, (s, joint)) in spring.iter_mut().zip(&robot.joints).enumerate() {
        *s = joint.drive.stiffness_nm_per_rad * (x[2 * n + i] - x[i])
            + joint.drive.damping_nms_per_rad * (x[3 * n + i] - x[n + i]);
    }
}

/// ẋ of Spong's model at x = [q, q̇, θ, θ̇] under motor torques τ, on the
/// buffers of `dynamics` and `spring` (no allocation); NaN where M(q) cannot
/// be factorized, so that the step fails as not finite.
fn derivative(
    robot: &Robot,
    dynamics: &mut Workspace,
    spring: &mut [f64],
    tau: &[f64],
    x: &[f64],
    dx: &mut [f64],
) {
    let n = robot.dof();
    spring_torques_into(robot, x, spring);
    let (q, qd) = (&x[..n], &x[n..2 * n]);
    let (dq, rest) = dx.split_at_mut(n);
    let (qdd, motor) = rest.split_at_mut(n);
    dq.copy_from_slice(qd);
    if !dynamics.forward_dynamics(q, qd, spring, qdd) {
        qdd.fill(f64::NAN);
    }
    motor[..n].copy_from_slice(&x[3 * n..]);
    for (i, joint) in robot.joints.iter().enumerate() {
        let d = &joint.drive;
        let thetad = x[3 * n + i];
        let mut friction = d.viscous_friction_nms_per_rad * thetad;
        // Without Coulomb friction its term is 0·tanh(θ̇/ε) = 0, no tanh needed
        // (a NaN θ̇ makes the state NaN anyway).
        if d.coulomb_friction_nm != 0.0 {
            friction += d.coulomb_friction_nm * (thetad / COULOMB_SMOOTHING_RAD_S).tanh();
        }
        motor[n + i] = (tau[i] - spring[i] - friction) / d.motor_inertia_kgm2;
    }
}

impl Plant for FlexibleJointArm {
    fn inputs(&self) -> &Layout {
        &self.inputs
    }

    fn outputs(&self) -> &Layout {
        &self.outputs
    }

    fn step(&mut self, input: &[f64], dt_s: f64) -> Result<(), PlantError> {
        let substeps = self.substeps(dt_s);
        let h = dt_s / substeps as f64;
        let x = &mut self.next_state;
        x.copy_from_slice(&self.state);
        let (robot, dynamics, spring) = (&self.robot, &mut self.dynamics, &mut self.spring);
        for _ in 0..substeps {
            self.integrator.step(x, h, |x, dx| {
                derivative(robot, dynamics, spring, input, x, dx)
            });
        }
        if x.iter().any(|v| !v.is_finite()) {
            return Err(PlantError::NotFinite(format!("q, q̇, θ, θ̇ = {x:?}")));
        }
        std::mem::swap(&mut self.state, &mut self.next_state);
        self.update_frames();
        Ok(())
    }

    fn output(&self, out: &mut [f64]) {
        let n = self.robot.dof();
        let qd = &self.state[n..2 * n];
        out[..4 * n].copy_from_slice(&self.state);
        spring_torques_into(&self.robot, &self.state, &mut out[4 * n..5 * n]);
        let p = tool_point(&self.frames, &self.tool_m);
        let v = tool_jacobian(&self.frames, &self.tool_m).fixed_rows::<3>(0)
            * DVector::from_column_slice(qd);
        out[5 * n..5 * n + 3].copy_from_slice(p.as_slice());
        out[5 * n + 3..].copy_from_slice(v.as_slice());
    }

    fn bodies(&self) -> &[Body] {
        &self.bodies
    }

    fn poses(&self, out: &mut [Pose]) {
        for ((pose, frame), offset) in out.iter_mut().zip(&self.frames).zip(&self.body_offsets) {
            let body = frame.compose(offset);
            let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
                body.rotation,
            ));
            *pose = Pose {
                translation_m: body.position.into(),
                rotation_xyzw: rotation.coords.into(),
            };
        }
    }
}

/// One body per link: a cylinder from the joint before it (o_{i−1}) to the
/// link's frame (o_i) with a sphere on that joint, and where each body's
/// frame sits in its DH frame — centred on the segment, z along it. The
/// segment o_{i−1} → o_i is r_i = (a, d sin α, d cos α) in frame i, the same
/// for every q. Radius 0.1·|r_i| within [2, 6] cm; a link of zero length is
/// the sphere alone.
fn link_bodies(robot: &Robot) -> (Vec<Body>, Vec<Frame<f64>>) {
    robot
        .joints
        .iter()
        .enumerate()
        .map(|(i, joint)| {
            let (sa, ca) = joint.dh.alpha_rad.sin_cos();
            let r = Vector3::new(joint.dh.a_m, joint.dh.d_m * sa, joint.dh.d_m * ca);
            let length = r.norm();
            let radius = (0.1 * length).clamp(0.02, 0.06);
            let along = UnitQuaternion::rotation_between(&Vector3::z(), &r).unwrap_or_else(|| {
                // r is along −z (or zero): a half turn about x points z down.
                UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
            });
            let mut shapes = vec![Shape::Sphere {
                radius_m: 1.3 * radius,
                center_m: [0.0, 0.0, -length / 2.0],
            }];
            if length > 1e-9 {
                shapes.push(Shape::Cylinder {
                    radius_m: radius,
                    length_m: length,
                    center_m: [0.0; 3],
                });
            }
            let shade = if i % 2 == 0 { 0.55 } else { 0.75 };
            let body = Body {
                name: format!("link{}", i + 1),
                shapes,
                color_rgba: [shade, shade, 0.85, 1.0],
            };
            let offset = Frame {
                rotation: along.to_rotation_matrix().into_inner(),
                position: -r / 2.0,
            };
            (body, offset)
        })
        .unzip()
}

/// The gravity torques g(q) of a [`Robot`]'s links (the `Gravity` a
/// PD-plus-gravity controller compensates), by [`gravity_torque`]'s
/// Newton–Euler at rest on buffers kept from one call to the next.
#[derive(Debug)]
pub struct ArmGravity {
    gravity_mps2: [f64; 3],
    workspace: Mutex<Workspace>,
    /// q̇ = q̈ = 0.
    rest: Vec<f64>,
}

impl ArmGravity {
    /// The gravity model of `robot`.
    pub fn new(robot: Robot) -> Self {
        ArmGravity {
            gravity_mps2: robot.gravity_mps2,
            workspace: Mutex::new(Workspace::new(&robot)),
            rest: vec![0.0; robot.dof()],
        }
    }
}

impl Gravity for ArmGravity {
    /// g(q) = ∂V/∂q, from Newton–Euler at rest.
    fn torque(&self, q: &[f64], out: &mut [f64]) {
        // A panic elsewhere cannot leave the buffers inconsistent: every
        // call overwrites them.
        let mut workspace = self
            .workspace
            .lock()
            .unwrap_or_else(PoisonError::into_inner);
        workspace.inverse_dynamics(q, &self.rest, &self.rest, &self.gravity_mps2, out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::testing::Lcg;
    use crate::plant::{FlexibleJoint, FlexibleJointParams};
    use crate::robot::presets;
    use crate::robot::{Dh, Drive, Joint, LinkInertia};

    /// `robot` without gravity, damping or friction.
    fn conservative(mut robot: Robot) -> Robot {
        robot.gravity_mps2 = [0.0; 3];
        for joint in &mut robot.joints {
            joint.drive.damping_nms_per_rad = 0.0;
            joint.drive.viscous_friction_nms_per_rad = 0.0;
            joint.drive.coulomb_friction_nm = 0.0;
        }
        robot
    }

    #[test]
    fn undamped_free_motion_conserves_energy() {
        // UR16e, no gravity, damping or friction, τ = 0, from link rates of
        // 0.5–1 rad/s and spring deflections holding 0.05 J per joint, for
        // 10 s. Steps of 1 ms in substeps with ω_max h ≤ 0.2 (18 substeps of
        // 55.6 µs for ω_max ≈ 3.51·10³ rad/s at this pose): Rk84 then
        // loses 1 − |R(0.2i)|² ≈ 3.5·10⁻⁸ of the highest mode's energy per
        // substep, 0.6 % of that mode's share over 10 s.
        let robot = conservative(presets::ur16e());
        let mut rng = Lcg(17);
        let q = rng.vector(6, -2.0, 2.0);
        let mut arm = FlexibleJointArm::new(&robot, &q)
            .unwrap()
            .with_max_omega_h(0.2);
        assert_eq!(arm.substeps(1e-3), 18);
        let qd = rng.vector(6, 0.5, 1.0);
        let theta: Vec<f64> = q
            .iter()
            .zip(&robot.joints)
            .map(|(q, j)| q + (2.0 * 0.05 / j.drive.stiffness_nm_per_rad).sqrt())
            .collect();
        arm.set_state(&q, &qd, &theta, &[0.0; 6]);
        let e0 = arm.energy().total_j();
        let mut worst: f64 = 0.0;
        for _ in 0..10_000 {
            arm.step(&[0.0; 6], 1e-3).unwrap();
            worst = worst.max((arm.energy().total_j() - e0).abs() / e0);
        }
        assert!(
            worst < 0.005,
            "energy drifted by {:.3} % of {e0} J",
            100.0 * worst
        );
    }

    #[test]
    fn at_rest_holding_gravity_it_stays_at_rest() {
        // θ = q + K⁻¹g(q) and τ = g(q): every torque balances, for 2 s.
        let robot = presets::ur16e();
        let q0 = [0.3, -1.0, 1.2, -0.5, 1.0, 0.3];
        let mut arm = FlexibleJointArm::new(&robot, &q0).unwrap();
        let mut hold = [0.0; 6];
        arm.gravity().torque(&q0, &mut hold);
        assert!(
            hold.iter().any(|g| g.abs() > 10.0),
            "pose not loaded: {hold:?}"
        );
        for _ in 0..2000 {
            arm.step(&hold, 1e-3).unwrap();
        }
        let mut out = arm.outputs().zeros();
        arm.output(&mut out);
        for i in 0..6 {
            assert!((out[i] - q0[i]).abs() < 1e-9, "q{i} drifted to {}", out[i]);
            assert!(out[6 + i].abs() < 1e-9, "q̇{i} = {}", out[6 + i]);
            assert!(
                (out[24 + i] - hold[i]).abs() < 1e-6,
                "spring torque {}",
                out[24 + i]
            );
        }
    }

    /// A one-joint arm: a point-like link of inertia `link_inertia` about a
    /// vertical axis, on the drive of `params`.
    fn one_joint(params: &FlexibleJointParams, coulomb_nm: f64) -> Robot {
        Robot {
            name: "one joint".into(),
            joints: vec![Joint {
                dh: Dh {
                    a_m: 0.5,
                    alpha_rad: 0.0,
                    d_m: 0.0,
                    theta_offset_rad: 0.0,
                },
                link: LinkInertia {
                    mass_kg: params.link_inertia_kgm2 / 0.25,
                    com_m: [0.0; 3],
                    inertia_kgm2: [0.0; 6],
                },
                drive: Drive {
                    motor_inertia_kgm2: params.motor_inertia_kgm2,
                    stiffness_nm_per_rad: params.stiffness_nm_per_rad,
                    damping_nms_per_rad: params.damping_nms_per_rad,
                    viscous_friction_nms_per_rad: 0.0,
                    coulomb_friction_nm: coulomb_nm,
                },
            }],
            gravity_mps2: [0.0, 0.0, -9.81],
        }
    }

    fn two_mass() -> FlexibleJointParams {
        FlexibleJointParams {
            motor_inertia_kgm2: 0.5,
            link_inertia_kgm2: 2.0,
            stiffness_nm_per_rad: 2000.0,
            damping_nms_per_rad: 3.0,
            gravity_load_nm: 0.0,
            initial_angle_rad: 0.0,
        }
    }

    #[test]
    fn one_joint_arm_is_the_two_mass_joint() {
        // The same torque pulse into the analytic two-mass joint and into a
        // one-joint arm with the same inertias: the same trajectory, and the
        // mode at √(K(1/J + 1/I)).
        let params = two_mass();
        let mut reference = FlexibleJoint::new(params.clone()).unwrap();
        let mut arm = FlexibleJointArm::new(&one_joint(&params, 0.0), &[0.0]).unwrap();
        let omega = arm.natural_frequencies_rad_s()[0];
        assert!((omega - params.natural_frequency_rad_s()).abs() < 1e-9 * omega);
        let (mut a, mut b) = (arm.outputs().zeros(), reference.outputs().zeros());
        for k in 0..2000 {
            let tau = if k < 20 { 50.0 } else { 0.0 };
            for _ in 0..arm.substeps(1e-3) {
                reference
                    .step(&[tau], 1e-3 / arm.substeps(1e-3) as f64)
                    .unwrap();
            }
            arm.step(&[tau], 1e-3).unwrap();
            arm.output(&mut a);
            reference.output(&mut b);
            for i in 0..5 {
                assert!(
                    (a[i] - b[i]).abs() < 1e-9 * (1.0 + b[i].abs()),
                    "{a:?} vs {b:?}"
                );
            }
        }
    }

    #[test]
    fn coulomb_friction_decelerates_at_its_torque() {
        // A joint spinning at ω₀ with Coulomb friction τ_c on the rotor slows
        // at τ_c/(J + I): half speed at t = ω₀(J + I)/(2τ_c).
        let params = two_mass();
        let robot = one_joint(&params, 10.0);
        let mut arm = FlexibleJointArm::new(&robot, &[0.0]).unwrap();
        arm.set_state(&[0.0], &[2.0], &[0.0], &[2.0]);
        let half: f64 = 2.0 * 2.5 / (2.0 * 10.0);
        let steps = (half / 1e-3).round() as usize;
        for _ in 0..steps {
            arm.step(&[0.0], 1e-3).unwrap();
        }
        // The spring and damper are internal: the momentum-weighted mean
        // rate (J θ̇ + I q̇)/(J + I) falls exactly linearly while θ̇ ≫ ε.
        let mut out = arm.outputs().zeros();
        arm.output(&mut out);
        let mean = (0.5 * out[3] + 2.0 * out[1]) / 2.5;
        assert!(
            (mean - 1.0).abs() < 1e-6,
            "mean rate {mean} at the half-stop time"
        );
    }

    #[test]
    fn tcp_velocity_is_the_rate_of_the_tcp_position() {
        let robot = presets::ur16e();
        let mut arm = FlexibleJointArm::new(&robot, &[0.1, -1.2, 1.0, 0.4, -0.6, 0.2])
            .unwrap()
            .with_tool_offset([0.0, 0.0, 0.1]);
        let mut out = arm.outputs().zeros();
        let tcp = arm.outputs().range("tcp_position").unwrap();
        let v = arm.outputs().range("tcp_velocity").unwrap();
        let tau = [5.0, -20.0, 10.0, 2.0, -1.0, 0.5];
        for _ in 0..300 {
            arm.step(&tau, 1e-3).unwrap();
        }
        let h = 1e-5;
        arm.output(&mut out);
        let (p0, v0) = (out[tcp.clone()].to_vec(), out[v.clone()].to_vec());
        arm.step(&tau, h).unwrap();
        arm.output(&mut out);
        for k in 0..3 {
            let rate = (out[tcp.start + k] - p0[k]) / h;
            let mean = 0.5 * (v0[k] + out[v.start + k]);
            assert!(
                (rate - mean).abs() < 1e-6 * (1.0 + mean.abs()),
                "{k}: {rate} vs {mean}"
            );
        }
    }

    #[test]
    fn link_bodies_run_from_joint_to_joint() {
        // Each cylinder's ends are the joint before the link and the link's
        // frame origin, in the world.
        let robot = presets::ur16e();
        let q = [0.4, -0.9, 1.3, -0.2, 0.8, -1.1];
        let arm = FlexibleJointArm::new(&robot, &q).unwrap();
        let mut poses = vec![Pose::IDENTITY; arm.bodies().len()];
        arm.poses(&mut poses);
        let frames = link_frames(&robot, &q);
        for (i, (body, pose)) in arm.bodies().iter().zip(&poses).enumerate() {
            let Some(Shape::Cylinder { length_m, .. }) = body.shapes.get(1).copied() else {
                panic!("link {} has no cylinder", i + 1);
            };
            let [x, y, z, w] = pose.rotation_xyzw;
            let rotation = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
            let centre = Vector3::from(pose.translation_m);
            let half = rotation * Vector3::new(0.0, 0.0, length_m / 2.0);
            let start = if i == 0 {
                Vector3::zeros()
            } else {
                frames[i - 1].position
            };
            assert!(
                (centre - half - start).norm() < 1e-12,
                "link {} start",
                i + 1
            );
            assert!(
                (centre + half - frames[i].position).norm() < 1e-12,
                "link {} end",
                i + 1
            );
        }
    }

    #[test]
    fn a_joint_without_stiffness_is_refused() {
        let mut robot = presets::planar_2link();
        robot.joints[1].drive.stiffness_nm_per_rad = 0.0;
        let err = FlexibleJointArm::new(&robot, &[0.0, 0.0]).unwrap_err();
        assert_eq!(err.field, "stiffness_nm_per_rad");
        let err = FlexibleJointArm::new(&presets::planar_2link(), &[0.0]).unwrap_err();
        assert_eq!(err.field, "initial_q");
    }
}

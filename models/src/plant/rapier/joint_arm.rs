//! A serial arm with flexible joints from a [`Robot`] description.

use rapier3d_f64::math::Pose as Iso;
use serde::{Deserialize, Serialize};

use super::arm::{Arm, Parts, Source, arm_plant};
use super::drive::Transmission;
use super::payload::PayloadParams;
use super::sim::{Sim, dh_transform, mass_properties};
use crate::plant::{Body, InvalidParameter, Shape, finite, non_negative, positive};
use crate::robot::{Dh, Robot};

/// The flexible-joint arm as a scenario file names it
/// (`[plant] kind = "rapier.flexible_joint_arm"`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlexibleJointArmParams {
    /// The robot: kinematics, link inertias, drives, gravity.
    pub robot: Robot,
    /// Whether the robot's gravity acts (default) or the arm moves in
    /// free space.
    #[serde(default = "gravity_on")]
    pub gravity: bool,
    /// Link angles at the start (rad), at rest, each rotor at
    /// θ = q + g(q)/K so that τ = g(q) holds the arm; all zero if absent.
    #[serde(default)]
    pub initial_q_rad: Option<Vec<f64>>,
    /// A flexible payload on the flange (frame n).
    #[serde(default)]
    pub payload: Option<PayloadParams>,
}

fn gravity_on() -> bool {
    true
}

impl FlexibleJointArmParams {
    /// `robot` with gravity, from q = 0, no payload.
    pub fn new(robot: Robot) -> Self {
        FlexibleJointArmParams {
            robot,
            gravity: true,
            initial_q_rad: None,
            payload: None,
        }
    }

    /// Checks the robot against what the rapier model allows (the payload
    /// and initial angles are checked when the arm is built).
    pub fn validate(&self) -> Result<(), InvalidParameter> {
        if self.robot.joints.is_empty() {
            return Err(InvalidParameter {
                field: "robot.joints",
                allowed: "must have at least one joint",
                value: 0.0,
            });
        }
        for g in self.robot.gravity_mps2 {
            finite("robot.gravity_mps2", g)?;
        }
        for joint in &self.robot.joints {
            let Dh {
                a_m,
                alpha_rad,
                d_m,
                theta_offset_rad,
            } = joint.dh;
            for x in [a_m, alpha_rad, d_m, theta_offset_rad] {
                finite("robot.joints.dh", x)?;
            }
            let link = &joint.link;
            non_negative("robot.joints.link.mass_kg", link.mass_kg)?;
            for x in link.com_m.into_iter().chain(link.inertia_kgm2) {
                finite("robot.joints.link", x)?;
            }
            let [xx, yy, zz, ..] = link.inertia_kgm2;
            positive("robot.joints.link.inertia_kgm2 (trace)", xx + yy + zz)?;
            let drive = &joint.drive;
            positive(
                "robot.joints.drive.motor_inertia_kgm2",
                drive.motor_inertia_kgm2,
            )?;
            positive(
                "robot.joints.drive.stiffness_nm_per_rad",
                drive.stiffness_nm_per_rad,
            )?;
            non_negative(
                "robot.joints.drive.damping_nms_per_rad",
                drive.damping_nms_per_rad,
            )?;
            non_negative(
                "robot.joints.drive.viscous_friction_nms_per_rad",
                drive.viscous_friction_nms_per_rad,
            )?;
            non_negative(
                "robot.joints.drive.coulomb_friction_nm",
                drive.coulomb_friction_nm,
            )?;
        }
        Ok(())
    }
}

/// A serial arm of flexible joints (Spong's model, see the
/// [module](super)) on rapier: per joint a rotor and a link body, the link
/// bodies jointed in reduced coordinates.
///
/// Link i's body frame is the Denavit–Hartenberg frame i of the robot
/// description (distal: at the far end of link i), so its mass, centre of
/// mass and inertia tensor go to rapier as given, in frame i about the
/// centre of mass; joint i turns link i about the z axis of frame i−1 by
/// child pose = frame_{i−1} · Rot_z(q_i) · Rot_z(offset_i) · Trans_z(d_i) ·
/// Trans_x(a_i) · Rot_x(α_i). The tool centre point is the origin of
/// frame n (the flange).
///
/// Input `tau` (N·m, one per joint). Outputs `q`, `qd`, `theta`, `thetad`,
/// `spring_torque` (one per joint), `tcp_position` (m), `tcp_velocity`
/// (m/s), `tcp_acceleration` (m/s², over the last step) in the world (=
/// base) frame, and with a payload `payload_deflection` (m, mount frame)
/// and `payload_acceleration` (m/s², world frame).
///
/// # Example
///
/// ```
/// use models::Plant;
/// use models::plant::rapier::{FlexibleJointArmParams, RapierFlexibleJointArm};
/// use models::robot::presets;
///
/// let params = FlexibleJointArmParams::new(presets::ur16e());
/// let mut arm = RapierFlexibleJointArm::new(&params).unwrap();
/// // One 1 ms step at the advised substeps, held against gravity.
/// let hold = arm.holding_torque_nm().to_vec();
/// let substeps = arm.substeps_for(1e-3);
/// for _ in 0..substeps {
///     arm.step(&hold, 1e-3 / substeps as f64).unwrap();
/// }
/// let mut out = arm.outputs().zeros();
/// arm.output(&mut out);
/// let q = &out[arm.outputs().range("q").unwrap()];
/// assert!(q.iter().all(|q| q.abs() < 1e-9));
/// ```
pub struct RapierFlexibleJointArm {
    arm: Arm,
}

arm_plant!(RapierFlexibleJointArm);

impl RapierFlexibleJointArm {
    /// The arm at rest at `params.initial_q_rad`, the springs wound to hold
    /// gravity ([`Self::holding_torque_nm`]).
    pub fn new(params: &FlexibleJointArmParams) -> Result<Self, InvalidParameter> {
        params.validate()?;
        let robot = &params.robot;
        let gravity_mps2 = if params.gravity {
            robot.gravity_mps2
        } else {
            [0.0; 3]
        };
        let mut sim = Sim::new(gravity_mps2);
        let base = sim.fixed();
        let width = picture_width_m(robot);
        let mut joints = Vec::with_capacity(robot.dof());
        let mut pictures = Vec::with_capacity(2 * robot.dof());
        let mut parent = base;
        for (i, joint) in robot.joints.iter().enumerate() {
            let link = &joint.link;
            let body = sim.body(mass_properties(link.mass_kg, link.com_m, link.inertia_kgm2));
            let dh = joint.dh;
            let child_in_joint = dh_transform(dh.theta_offset_rad, dh.d_m, dh.a_m, dh.alpha_rad);
            joints.push(Transmission::new(
                &mut sim,
                parent,
                body,
                Iso::IDENTITY,
                child_in_joint,
                joint.drive,
            ));
            pictures.push((link_picture(i, &dh, width), Source::Body(body)));
            pictures.push((rotor_picture(i, width), Source::Rotor(i)));
            parent = body;
        }
        let parts = Parts {
            sim,
            gravity_mps2,
            joints,
            beams: Vec::new(),
            tool: (parent, Iso::IDENTITY),
            pictures,
        };
        let arm = Arm::assemble(
            parts,
            params.initial_q_rad.as_deref(),
            params.payload.as_ref(),
        )?;
        Ok(RapierFlexibleJointArm { arm })
    }
}

/// Thickness of the drawn links: a twentieth of the summed link lengths
/// and offsets (m).
fn picture_width_m(robot: &Robot) -> f64 {
    let reach: f64 = robot
        .joints
        .iter()
        .map(|j| j.dh.a_m.abs() + j.dh.d_m.abs())
        .sum();
    if reach > 0.0 { reach / 20.0 } else { 0.05 }
}

/// Link i drawn in its frame i: a bar along x from the joint-i end of the
/// link (−a, 0, 0), and a bar along z_{i−1} = (0, sin α, cos α) for the
/// offset d (axis-aligned, so exact for α a multiple of 90°).
fn link_picture(i: usize, dh: &Dh, width: f64) -> Body {
    let (a, d) = (dh.a_m, dh.d_m);
    let (s, c) = dh.alpha_rad.sin_cos();
    let mut shapes = Vec::new();
    if a != 0.0 {
        shapes.push(Shape::Cuboid {
            size_m: [a.abs(), width, width],
            center_m: [-0.5 * a, 0.0, 0.0],
        });
    }
    if d != 0.0 {
        shapes.push(Shape::Cuboid {
            size_m: [width, (d * s).abs() + width, (d * c).abs() + width],
            center_m: [-a, -0.5 * d * s, -0.5 * d * c],
        });
    }
    if shapes.is_empty() {
        shapes.push(Shape::Sphere {
            radius_m: 0.5 * width,
            center_m: [0.0; 3],
        });
    }
    Body {
        name: format!("link{}", i + 1),
        shapes,
        color_rgba: [0.55, 0.6, 0.68, 1.0],
    }
}

/// The rotor of joint i: a drum on the joint axis.
pub(super) fn rotor_picture(i: usize, width: f64) -> Body {
    Body {
        name: format!("rotor{}", i + 1),
        shapes: vec![Shape::Cylinder {
            radius_m: 0.8 * width,
            length_m: 1.4 * width,
            center_m: [0.0; 3],
        }],
        color_rgba: [0.95, 0.55, 0.1, 1.0],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Plant;
    use crate::plant::rapier::testing::{frequency_rad_s, output};
    use crate::plant::{FlexibleJoint, FlexibleJointParams, Pose};
    use crate::robot::{Drive, Joint, LinkInertia};
    use rapier3d_f64::math::Vector;

    fn drive(j: f64, k: f64) -> Drive {
        Drive {
            motor_inertia_kgm2: j,
            stiffness_nm_per_rad: k,
            damping_nms_per_rad: 0.0,
            viscous_friction_nms_per_rad: 0.0,
            coulomb_friction_nm: 0.0,
        }
    }

    /// A link of mass m and length a along x_i, its centre in the middle:
    /// a slender bar of inertia `about_joint` about the joint axis.
    fn bar(mass_kg: f64, a: f64, about_joint: f64) -> LinkInertia {
        let izz = about_joint - mass_kg * 0.25 * a * a;
        LinkInertia {
            mass_kg,
            com_m: [-0.5 * a, 0.0, 0.0],
            inertia_kgm2: [0.01 * izz, izz, izz, 0.0, 0.0, 0.0],
        }
    }

    fn planar(links: &[(f64, LinkInertia, Drive)]) -> Robot {
        Robot {
            name: "planar test arm".into(),
            joints: links
                .iter()
                .map(|&(a, link, drive)| Joint {
                    dh: Dh {
                        a_m: a,
                        alpha_rad: 0.0,
                        d_m: 0.0,
                        theta_offset_rad: 0.0,
                    },
                    link,
                    drive,
                })
                .collect(),
            gravity_mps2: [0.0, -9.81, 0.0],
        }
    }

    /// The seed's two-mass joint: J = 0.5, I = 2 kg·m², K = 2000 N·m/rad,
    /// ω = √(K (1/J + 1/I)) ≈ 70.7 rad/s; no gravity.
    fn one_joint() -> FlexibleJointArmParams {
        let mut params =
            FlexibleJointArmParams::new(planar(&[(1.0, bar(2.0, 1.0, 2.0), drive(0.5, 2000.0))]));
        params.gravity = false;
        params
    }

    /// Runs `plant` for `steps` steps of `h` under `tau(k)`, recording the
    /// whole output buffer after every step.
    fn run(
        plant: &mut impl Plant,
        steps: usize,
        h: f64,
        tau: impl Fn(usize) -> Vec<f64>,
    ) -> Vec<Vec<f64>> {
        let mut out = plant.outputs().zeros();
        (0..steps)
            .map(|k| {
                plant.step(&tau(k), h).unwrap();
                plant.output(&mut out);
                out.clone()
            })
            .collect()
    }

    /// 50 N·m on the motor for the first 10 ms, then nothing.
    fn pulse(h: f64) -> impl Fn(usize) -> Vec<f64> {
        move |k| {
            vec![if (k as f64) * h < 0.01 - 1e-12 {
                50.0
            } else {
                0.0
            }]
        }
    }

    #[test]
    fn one_flexible_joint_oscillates_at_the_two_mass_frequency() {
        let params = one_joint();
        let omega = (2000.0f64 * (1.0 / 0.5 + 1.0 / 2.0)).sqrt();
        let mut plant = RapierFlexibleJointArm::new(&params).unwrap();
        let h = 1e-3;
        let outputs = run(&mut plant, 4000, h, pulse(h));
        let layout = plant.outputs();
        let (q, theta) = (
            layout.range("q").unwrap().start,
            layout.range("theta").unwrap().start,
        );
        let deflection: Vec<f64> = outputs.iter().map(|o| o[theta] - o[q]).collect();
        let measured = frequency_rad_s(&deflection, h);
        assert!(
            (measured - omega).abs() / omega < 0.01,
            "ω = {measured} rad/s, expected {omega}"
        );
    }

    #[test]
    fn one_flexible_joint_follows_the_analytic_plant_for_two_seconds() {
        // Same torque pulse from rest into this plant and into the Rk84
        // two-mass joint. The explicit spring is symplectic Euler: no
        // amplitude loss, phase error (ωh)²/24 per radian, and velocities
        // lagging half a step (error ≈ ωh/2 of their amplitude); at h =
        // 0.1 ms (ωh = 0.007) all stay within 1 %. rapier's implicit spring
        // would lose amplitude as exp(−ω²h t / 2): 39 % in these 2 s.
        let mut plant = RapierFlexibleJointArm::new(&one_joint()).unwrap();
        let mut reference = FlexibleJoint::new(FlexibleJointParams {
            motor_inertia_kgm2: 0.5,
            link_inertia_kgm2: 2.0,
            stiffness_nm_per_rad: 2000.0,
            damping_nms_per_rad: 0.0,
            gravity_load_nm: 0.0,
            initial_angle_rad: 0.0,
        })
        .unwrap();
        let h = 1e-4;
        let ours = run(&mut plant, 20_000, h, pulse(h));
        let theirs = run(&mut reference, 20_000, h, pulse(h));
        for port in ["q", "qd", "theta", "thetad", "spring_torque"] {
            let i = plant.outputs().range(port).unwrap().start;
            let j = reference.outputs().range(port).unwrap().start;
            let peak = theirs.iter().map(|o| o[j].abs()).fold(0.0, f64::max);
            let error = ours
                .iter()
                .zip(&theirs)
                .map(|(a, b)| (a[i] - b[j]).abs())
                .fold(0.0, f64::max);
            assert!(
                error < 0.01 * peak,
                "{port}: max error {error}, peak {peak}"
            );
        }
    }

    /// A planar two-link arm, the second drive's rotor on the base.
    fn two_links() -> FlexibleJointArmParams {
        let mut params = FlexibleJointArmParams::new(planar(&[
            (0.6, bar(3.0, 0.6, 0.4), drive(0.1, 800.0)),
            (0.5, bar(2.0, 0.5, 0.2), drive(0.05, 400.0)),
        ]));
        params.gravity = false;
        params
    }

    /// Kinetic energy of links and rotors plus the springs' potential
    /// energy Σ ½ K (θ − q)² (J).
    fn energy(plant: &mut RapierFlexibleJointArm, stiffness: &[f64]) -> f64 {
        let (q, theta) = (output(plant, "q"), output(plant, "theta"));
        let springs: f64 = (0..q.len())
            .map(|i| 0.5 * stiffness[i] * (theta[i] - q[i]).powi(2))
            .sum();
        plant.arm.sim().kinetic_energy() + springs
    }

    #[test]
    fn undamped_two_link_arm_conserves_energy_for_ten_seconds() {
        // Torque pulses set both links spinning (Coriolis and centrifugal
        // coupling) and both springs ringing; then the free motion must keep
        // its energy within 0.5 %. Symplectic Euler keeps a modified energy
        // exactly; the true one oscillates by ≈ ωh/2 of the spring modes'
        // share (ω ≈ 120 rad/s, h = 0.1 ms: 0.6 % of that share at most).
        let params = two_links();
        let stiffness = [800.0, 400.0];
        let mut plant = RapierFlexibleJointArm::new(&params).unwrap();
        let h = 1e-4;
        for _ in 0..1000 {
            plant.step(&[20.0, -8.0], h).unwrap();
        }
        let start = energy(&mut plant, &stiffness);
        let mut worst: f64 = 0.0;
        for _ in 0..100_000 {
            plant.step(&[0.0, 0.0], h).unwrap();
            worst = worst.max((energy(&mut plant, &stiffness) - start).abs() / start);
        }
        assert!(worst < 0.005, "energy drifted by {:.3} %", 100.0 * worst);
    }

    /// A six-joint arm with UR16e-like Denavit–Hartenberg parameters
    /// (α = ±90°, offsets d and a, an angle offset), for the kinematics.
    fn six_joints() -> Robot {
        let dh = [
            (0.0, std::f64::consts::FRAC_PI_2, 0.1807, 0.0),
            (-0.4784, 0.0, 0.0, 0.1),
            (-0.36, 0.0, 0.0, 0.0),
            (0.0, std::f64::consts::FRAC_PI_2, 0.17415, 0.0),
            (0.0, -std::f64::consts::FRAC_PI_2, 0.11985, 0.0),
            (0.0, 0.0, 0.11655, 0.0),
        ];
        Robot {
            name: "six-joint test arm".into(),
            joints: dh
                .iter()
                .map(|&(a_m, alpha_rad, d_m, theta_offset_rad)| Joint {
                    dh: Dh {
                        a_m,
                        alpha_rad,
                        d_m,
                        theta_offset_rad,
                    },
                    link: LinkInertia {
                        mass_kg: 2.0,
                        com_m: [0.02, -0.01, 0.03],
                        inertia_kgm2: [0.03, 0.04, 0.02, 0.001, -0.002, 0.0015],
                    },
                    drive: drive(0.5, 20_000.0),
                })
                .collect(),
            gravity_mps2: [0.0, 0.0, -9.81],
        }
    }

    #[test]
    fn tcp_and_link_frames_follow_the_dh_chain() {
        let robot = six_joints();
        let q = [0.3, -1.1, 0.7, 2.0, -0.4, 1.3];
        let mut params = FlexibleJointArmParams::new(robot.clone());
        params.initial_q_rad = Some(q.to_vec());
        let plant = RapierFlexibleJointArm::new(&params).unwrap();
        let mut frame = Iso::IDENTITY;
        let mut poses = vec![Pose::IDENTITY; plant.bodies().len()];
        plant.poses(&mut poses);
        for (i, (joint, qi)) in robot.joints.iter().zip(q).enumerate() {
            let dh = joint.dh;
            frame *= dh_transform(qi + dh.theta_offset_rad, dh.d_m, dh.a_m, dh.alpha_rad);
            let link = poses[plant
                .bodies()
                .iter()
                .position(|b| b.name == format!("link{}", i + 1))
                .unwrap()];
            let offset = Vector::from_array(link.translation_m) - frame.translation;
            assert!(offset.length() < 1e-12, "link{} at {:?}", i + 1, link);
            let r = frame.rotation;
            let same = r
                .dot(rapier3d_f64::math::Rotation::from_array(link.rotation_xyzw))
                .abs();
            assert!(
                (same - 1.0).abs() < 1e-12,
                "link{} turned {:?}",
                i + 1,
                link
            );
        }
        let tcp = output(&plant, "tcp_position");
        let offset = Vector::new(tcp[0], tcp[1], tcp[2]) - frame.translation;
        assert!(offset.length() < 1e-12, "tcp {tcp:?}");
    }

    #[test]
    fn tcp_acceleration_of_a_steady_spin_is_centripetal() {
        // Link and rotor spinning together at 3 rad/s: the tool 1 m out
        // accelerates at ω² r = 9 m/s² towards the axis.
        let mut plant = RapierFlexibleJointArm::new(&one_joint()).unwrap();
        for dof in plant.arm.joint_dofs(0) {
            plant.arm.sim().set_velocity(dof, 3.0);
        }
        let h = 1e-4;
        for _ in 0..1000 {
            plant.step(&[0.0], h).unwrap();
        }
        let (p, a) = (
            output(&plant, "tcp_position"),
            output(&plant, "tcp_acceleration"),
        );
        let radial = -(a[0] * p[0] + a[1] * p[1]) / (p[0].hypot(p[1]));
        assert!(
            (radial - 9.0).abs() < 1e-3,
            "centripetal {radial} m/s², a = {a:?}"
        );
        assert!(a[2].abs() < 1e-9);
    }

    #[test]
    fn the_holding_torque_keeps_the_arm_still_against_gravity() {
        // A horizontal link in a vertical plane: g = m g l_c = 9.81 N·m, and
        // the rotor starts wound by g/K. Held by τ = g nothing moves;
        // without it the link falls.
        let mut params = one_joint();
        params.gravity = true;
        for hold in [true, false] {
            let mut plant = RapierFlexibleJointArm::new(&params).unwrap();
            let g = plant.holding_torque_nm()[0];
            assert!((g - 2.0 * 9.81 * 0.5).abs() < 1e-12, "g = {g}");
            let tau = if hold { g } else { 0.0 };
            for _ in 0..1000 {
                plant.step(&[tau], 1e-3).unwrap();
            }
            let q = output(&plant, "q")[0];
            if hold {
                assert!(q.abs() < 1e-9, "held: q = {q}");
            } else {
                assert!(q < -0.1, "the link did not fall: q = {q}");
            }
        }
    }

    #[test]
    fn coulomb_friction_holds_the_rotor_below_its_level() {
        let mut params = one_joint();
        params.robot.joints[0].drive.coulomb_friction_nm = 5.0;
        for (tau, moves) in [(4.0, false), (6.0, true)] {
            let mut plant = RapierFlexibleJointArm::new(&params).unwrap();
            for _ in 0..500 {
                plant.step(&[tau], 1e-3).unwrap();
            }
            let theta = output(&plant, "theta")[0];
            assert_eq!(theta.abs() > 1e-6, moves, "τ = {tau}: θ = {theta}");
        }
    }

    #[test]
    fn ur16e_agrees_with_the_ode_arm_of_the_same_spong_model() {
        // Two independent implementations of the same model — rapier's
        // reduced-coordinate multibody with symplectic Euler substeps, and
        // the RNEA/CRBA dynamics of `crate::dynamics` with Rk84 — from the
        // same state (at rest, springs wound to hold gravity) under the same
        // torques: holding torque plus a sine on every joint, 1 ms zero-order
        // hold, each with the substeps it advises.
        let robot = crate::robot::presets::ur16e();
        let q0 = [0.2, -1.3, 1.1, -0.9, -1.4, 0.4];
        let mut ode = crate::plant::FlexibleJointArm::new(&robot, &q0).unwrap();
        let mut params = FlexibleJointArmParams::new(robot.clone());
        params.initial_q_rad = Some(q0.to_vec());
        let mut plant = RapierFlexibleJointArm::new(&params).unwrap();
        let hold = crate::dynamics::gravity_torque(&robot, &q0);
        for (ours, theirs) in plant.holding_torque_nm().iter().zip(&hold) {
            assert!(
                (ours - theirs).abs() < 1e-9,
                "g(q₀): {:?} vs {hold:?}",
                plant.holding_torque_nm()
            );
        }
        let step = 1e-3;
        let substeps = plant.substeps_for(step);
        let amplitude = [20.0, 20.0, 10.0, 3.0, 3.0, 1.0];
        let tau = |k: usize| -> Vec<f64> {
            let t = k as f64 * step;
            (0..6)
                .map(|i| {
                    hold[i]
                        + amplitude[i]
                            * (2.0 * std::f64::consts::PI * (1.0 + 0.7 * i as f64) * t).sin()
                })
                .collect()
        };
        let (mut ours, mut theirs) = (plant.outputs().zeros(), ode.outputs().zeros());
        let (mut q_error, mut tcp_error, mut q_motion): (f64, f64, f64) = (0.0, 0.0, 0.0);
        for k in 0..2000 {
            let input = tau(k);
            for _ in 0..substeps {
                plant.step(&input, step / substeps as f64).unwrap();
            }
            ode.step(&input, step).unwrap();
            plant.output(&mut ours);
            ode.output(&mut theirs);
            let q = plant.outputs().range("q").unwrap();
            for i in q.clone() {
                q_error = q_error.max((ours[i] - theirs[i]).abs());
                q_motion = q_motion.max((theirs[i] - q0[i - q.start]).abs());
            }
            let p = plant.outputs().range("tcp_position").unwrap();
            let p_ode = ode.outputs().range("tcp_position").unwrap();
            let d: f64 = p
                .zip(p_ode)
                .map(|(i, j)| (ours[i] - theirs[j]).powi(2))
                .sum();
            tcp_error = tcp_error.max(d.sqrt());
        }
        assert!(
            q_motion > 0.05,
            "the torques hardly moved the arm: {q_motion} rad"
        );
        assert!(q_error < 1e-3, "joint angles differ by up to {q_error} rad");
        assert!(
            tcp_error < 1e-3,
            "tool centre points differ by up to {tcp_error} m"
        );
    }

    #[test]
    fn a_step_too_long_for_the_stiffest_spring_is_refused() {
        let mut plant = RapierFlexibleJointArm::new(&one_joint()).unwrap();
        let omega = plant.highest_mode_rad_s();
        assert!((omega - 5000f64.sqrt()).abs() < 1e-6 * omega, "ω = {omega}");
        assert!(plant.step(&[0.0], 2.5 / omega).is_err());
        assert_eq!(plant.substeps_for(1e-3), 1);
        assert_eq!(plant.substeps_for(0.1), 8);
    }
}

//! What the rapier arms share: flexible transmissions, optional lumped
//! beams and payload, the tool centre point, the step and the ports.

use rapier3d_f64::math::{Pose as Iso, Vector};
use rapier3d_f64::prelude::RigidBodyHandle;

use super::beam::LumpedBeam;
use super::drive::Transmission;
use super::payload::{Accelerometer, Payload, PayloadParams};
use super::sim::{Sim, picture_pose};
use crate::plant::{Body, InvalidParameter, PlantError, Pose, Shape, finite};
use crate::port::{Layout, Port};

/// Where a body of the 3D picture takes its pose from.
#[derive(Debug, Clone, Copy)]
pub(super) enum Source {
    /// A rapier body's frame.
    Body(RigidBodyHandle),
    /// The rotor of joint i, drawn on its joint axis.
    Rotor(usize),
}

/// An arm as its constructor built it, before [`Arm::assemble`].
pub(super) struct Parts {
    /// The world, bodies and joints in place, not finished.
    pub sim: Sim,
    /// Gravity of the world (m/s²).
    pub gravity_mps2: [f64; 3],
    /// One transmission per joint, base outwards.
    pub joints: Vec<Transmission>,
    /// The flexible links' beams, if any.
    pub beams: Vec<LumpedBeam>,
    /// The body carrying the tool frame, and the tool frame in it.
    pub tool: (RigidBodyHandle, Iso),
    /// The 3D picture.
    pub pictures: Vec<(Body, Source)>,
}

/// A serial arm of flexible joints on rapier; see [the module](super).
pub(super) struct Arm {
    sim: Sim,
    joints: Vec<Transmission>,
    beams: Vec<LumpedBeam>,
    tool: (RigidBodyHandle, Iso),
    tcp: Accelerometer,
    payload: Option<Payload>,
    highest_mode_rad_s: f64,
    holding_torque_nm: Vec<f64>,
    inputs: Layout,
    outputs: Layout,
    bodies: Vec<Body>,
    sources: Vec<Source>,
}

/// The ω_max·h per substep that [`Arm::substeps_for`] advises: half the
/// stability limit of symplectic Euler (ωh < 2); the highest explicit mode
/// then runs 4.7 % fast (ω_num = 2 asin(ωh/2)/h), a mode at half its
/// frequency ≈ 1 % ((ωh)²/24).
const ADVISED_OMEGA_H: f64 = 1.0;

impl Arm {
    /// Finishes `parts` into an arm at rest at joint angles `initial_q_rad`
    /// (zeros if `None`), the payload (if any) mounted on the tool and
    /// hanging at its static equilibrium, each rotor at θ = q + g(q)/K: held
    /// by τ = g(q) ([`Arm::holding_torque_nm`]) the links stay still (a
    /// flexible link still sags and rings, its beam starting straight).
    pub fn assemble(
        parts: Parts,
        initial_q_rad: Option<&[f64]>,
        payload: Option<&PayloadParams>,
    ) -> Result<Arm, InvalidParameter> {
        let Parts {
            mut sim,
            gravity_mps2,
            joints,
            beams,
            tool,
            mut pictures,
        } = parts;
        let n = joints.len();
        if let Some(q) = initial_q_rad {
            if q.len() != n {
                return Err(InvalidParameter {
                    field: "initial_q_rad",
                    allowed: "must have one angle per joint",
                    value: q.len() as f64,
                });
            }
            for &x in q {
                finite("initial_q_rad", x)?;
            }
        }
        let payload = match payload {
            Some(params) => {
                params.validate()?;
                let p = Payload::attach(&mut sim, tool.0, tool.1, params);
                let (body, radius_m) = p.body();
                pictures.push((
                    Body {
                        name: "payload".into(),
                        shapes: vec![Shape::Sphere {
                            radius_m,
                            center_m: [0.0; 3],
                        }],
                        color_rgba: [0.85, 0.2, 0.15, 1.0],
                    },
                    Source::Body(body),
                ));
                Some(p)
            }
            None => None,
        };
        sim.finish();
        for joint in &joints {
            joint.configure(&mut sim);
        }
        for beam in &beams {
            beam.configure(&mut sim);
        }
        if let Some(q) = initial_q_rad {
            for (joint, &x) in joints.iter().zip(q) {
                joint.place(&mut sim, x);
            }
            sim.update_kinematics();
        }
        if let Some(p) = &payload {
            p.settle(&mut sim, gravity_mps2);
            sim.update_kinematics();
        }
        let holding_torque_nm = joints.iter().map(|j| j.preload(&mut sim)).collect();
        sim.update_kinematics();
        let mut modes: Vec<f64> = joints.iter().map(|j| j.mode_squared(&mut sim)).collect();
        if let Some(p) = &payload {
            modes.extend(p.modes_squared(&mut sim));
        }
        let highest_mode_rad_s = modes.into_iter().fold(0.0, f64::max).sqrt();
        let outputs = output_layout(n, beams.len(), payload.is_some());
        let (bodies, sources) = pictures.into_iter().unzip();
        Ok(Arm {
            sim,
            joints,
            beams,
            tool,
            tcp: Accelerometer::new(Vector::ZERO),
            payload,
            highest_mode_rad_s,
            holding_torque_nm,
            inputs: Layout::new(vec![Port::new("tau", "N·m", n, "motor torque")]),
            outputs,
            bodies,
            sources,
        })
    }

    /// A lower bound of the arm's highest explicitly integrated mode (rad/s):
    /// the largest of the transmissions' and the payload springs' own
    /// frequencies at the initial configuration (see
    /// [`Transmission::mode_squared`]).
    pub fn highest_mode_rad_s(&self) -> f64 {
        self.highest_mode_rad_s
    }

    /// The motor torques g(q₀) that hold the arm still at its initial
    /// configuration, payload included (N·m).
    pub fn holding_torque_nm(&self) -> &[f64] {
        &self.holding_torque_nm
    }

    /// The substeps a communication step of `step_s` needs for ωh ≤ 1 at
    /// the highest explicit mode (see [`ADVISED_OMEGA_H`]).
    pub fn substeps_for(&self, step_s: f64) -> usize {
        (self.highest_mode_rad_s * step_s / ADVISED_OMEGA_H)
            .ceil()
            .max(1.0) as usize
    }

    /// The input layout: `tau`.
    pub fn inputs(&self) -> &Layout {
        &self.inputs
    }

    /// The output layout (see [`output_layout`]).
    pub fn outputs(&self) -> &Layout {
        &self.outputs
    }

    /// One substep: the step order of [the module](super).
    pub fn step(&mut self, tau: &[f64], dt_s: f64) -> Result<(), PlantError> {
        let omega_h = self.highest_mode_rad_s * dt_s;
        if omega_h >= 2.0 {
            return Err(PlantError::Other(format!(
                "a step of {dt_s} s is unstable for the explicit springs \
                 (ω·h = {omega_h:.2} ≥ 2 at ω = {:.0} rad/s): split it into {} substeps",
                self.highest_mode_rad_s,
                self.substeps_for(dt_s)
            )));
        }
        for (joint, &t) in self.joints.iter().zip(tau) {
            joint.apply(&mut self.sim, t);
        }
        if let Some(p) = &self.payload {
            p.apply(&mut self.sim);
        }
        self.sim.step(dt_s)?;
        let v = self.tcp_velocity();
        self.tcp.update(v, dt_s);
        if let Some(p) = &mut self.payload {
            p.record(&self.sim, dt_s);
        }
        Ok(())
    }

    fn tcp_position(&self) -> Vector {
        (self.sim.pose(self.tool.0) * self.tool.1).translation
    }

    fn tcp_velocity(&self) -> Vector {
        self.sim.point_velocity(self.tool.0, self.tcp_position())
    }

    /// Writes the outputs, laid out as [`Arm::outputs`].
    pub fn output(&self, out: &mut [f64]) {
        let sim = &self.sim;
        let payload = self.payload.iter().flat_map(|p| {
            p.deflection(sim)
                .to_array()
                .into_iter()
                .chain(p.acceleration().to_array())
        });
        let values = self
            .joints
            .iter()
            .map(|j| j.q(sim))
            .chain(self.joints.iter().map(|j| j.qd(sim)))
            .chain(self.joints.iter().map(|j| j.theta(sim)))
            .chain(self.joints.iter().map(|j| j.thetad(sim)))
            .chain(self.joints.iter().map(|j| j.spring_torque(sim)))
            .chain(self.tcp_position().to_array())
            .chain(self.tcp_velocity().to_array())
            .chain(self.tcp.acceleration().to_array())
            .chain(self.beams.iter().map(|b| b.tip_deflection(sim)))
            .chain(payload);
        for (o, v) in out.iter_mut().zip(values) {
            *o = v;
        }
    }

    /// The bodies of the 3D picture.
    pub fn bodies(&self) -> &[Body] {
        &self.bodies
    }

    /// The world pose of each of [`Arm::bodies`].
    pub fn poses(&self, out: &mut [Pose]) {
        for (pose, source) in out.iter_mut().zip(&self.sources) {
            let iso = match *source {
                Source::Body(body) => self.sim.pose(body),
                Source::Rotor(i) => self.joints[i].rotor_pose(&self.sim),
            };
            *pose = picture_pose(&iso);
        }
    }

    /// The link and rotor DoFs of joint `i`, for tests that set up initial
    /// states.
    #[cfg(test)]
    pub fn joint_dofs(&self, i: usize) -> [super::sim::Dof; 2] {
        self.joints[i].dofs()
    }

    /// The world, for tests that set up initial velocities or measure energy.
    #[cfg(test)]
    pub fn sim(&mut self) -> &mut Sim {
        &mut self.sim
    }
}

/// The arms' output ports: `q`, `qd`, `theta`, `thetad`, `spring_torque`
/// (n each), `tcp_position`, `tcp_velocity`, `tcp_acceleration` (3 each,
/// world frame); `tip_deflection` (one per flexible link) if there are
/// beams; `payload_deflection` (mount frame) and `payload_acceleration`
/// (world frame, 3 each) if there is a payload.
fn output_layout(n: usize, beams: usize, payload: bool) -> Layout {
    let mut ports = vec![
        Port::new("q", "rad", n, "link angle"),
        Port::new("qd", "rad/s", n, "link angular velocity"),
        Port::new("theta", "rad", n, "motor angle (link side)"),
        Port::new("thetad", "rad/s", n, "motor angular velocity"),
        Port::new("spring_torque", "N·m", n, "torque through the transmission"),
        Port::new("tcp_position", "m", 3, "tool centre point, world frame"),
        Port::new(
            "tcp_velocity",
            "m/s",
            3,
            "tool centre point velocity, world frame",
        ),
        Port::new(
            "tcp_acceleration",
            "m/s²",
            3,
            "tool centre point acceleration over the last step, world frame",
        ),
    ];
    if beams > 0 {
        ports.push(Port::new(
            "tip_deflection",
            "m",
            beams,
            "deflection of each flexible link's tip across the link",
        ));
    }
    if payload {
        ports.push(Port::new(
            "payload_deflection",
            "m",
            3,
            "payload deflection from its relaxed position, mount frame",
        ));
        ports.push(Port::new(
            "payload_acceleration",
            "m/s²",
            3,
            "payload acceleration over the last step, world frame, gravity not included",
        ));
    }
    Layout::new(ports)
}

/// Implements [`crate::plant::Plant`] and the substep advice for a plant
/// that wraps an [`Arm`] in its field `arm`.
macro_rules! arm_plant {
    ($plant:ty) => {
        impl $plant {
            /// A lower bound of the highest explicitly integrated mode
            /// (transmissions, payload) at the initial configuration
            /// (rad/s): a substep h is stable for ωh < 2.
            pub fn highest_mode_rad_s(&self) -> f64 {
                self.arm.highest_mode_rad_s()
            }

            /// The motor torques g(q₀) that hold the arm still at its
            /// initial configuration, payload included (N·m): each rotor
            /// starts at θ = q₀ + g(q₀)/K.
            pub fn holding_torque_nm(&self) -> &[f64] {
                self.arm.holding_torque_nm()
            }
        }

        impl $crate::plant::Plant for $plant {
            fn inputs(&self) -> &$crate::port::Layout {
                self.arm.inputs()
            }

            fn outputs(&self) -> &$crate::port::Layout {
                self.arm.outputs()
            }

            fn step(&mut self, input: &[f64], dt_s: f64) -> Result<(), $crate::plant::PlantError> {
                self.arm.step(input, dt_s)
            }

            fn output(&self, out: &mut [f64]) {
                self.arm.output(out)
            }

            fn bodies(&self) -> &[$crate::plant::Body] {
                self.arm.bodies()
            }

            fn poses(&self, out: &mut [$crate::plant::Pose]) {
                self.arm.poses(out)
            }

            /// ωh ≤ 1 at [`Self::highest_mode_rad_s`], half the stability
            /// limit of the symplectic Euler steps. That mode then runs
            /// 4.7 % fast (2 asin(ωh/2)/h), modes at half its frequency
            /// ≈ 1 % ((ωh)²/24); for 1 % at the highest mode take twice as
            /// many.
            fn substeps_for(&self, step_s: f64) -> usize {
                self.arm.substeps_for(step_s)
            }
        }
    };
}

pub(super) use arm_plant;

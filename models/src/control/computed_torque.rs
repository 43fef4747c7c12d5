//! Rigid computed torque: the baseline that ignores the joints' flexibility.

use serde::{Deserialize, Serialize};

use super::friction::rotor_friction;
use super::{ControlError, ControlInput, ControlLaw, LawPorts};
use crate::dynamics::Workspace;
use crate::port::Port;
use crate::robot::Robot;

/// Computed-torque gains per joint: the error dynamics
/// ë + K_d ė + K_p e = 0 they set are those of a rigid arm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ComputedTorqueGains {
    /// K_p (1/s²): ω² of each joint's error dynamics.
    pub kp: Vec<f64>,
    /// K_d (1/s): 2ζω of each joint's error dynamics.
    pub kd: Vec<f64>,
}

/// Computed torque on the rigid model of a flexible-joint arm (Spong,
/// Hutchinson, Vidyasagar, *Robot Modeling and Control*, 2006, §8.3): the
/// controller believes the link sits on its motor, q = θ, so it feeds
/// back the motor encoders (θ, θ̇), as an industrial drive does, and
/// inverts the rigid model, rotor inertias added to the diagonal:
///
/// ```text
/// v = q̈_d + K_d (q̇_d − θ̇) + K_p (q_d − θ)
/// τ = M(θ) v + C(θ,θ̇) θ̇ + g(θ) + J v + τ_f(θ̇)
/// ```
///
/// with M, C, g, J and the friction τ_f of the nominal [`Robot`]. The
/// springs' deflection (K⁻¹ g at rest, more in motion) and their
/// oscillation are what it leaves for the flexible-joint laws to remove.
///
/// Internal signals: `error` = q_d − q (link tracking error as sensed) and
/// `motor_error` = q_d − θ (the error the law sees).
#[derive(Debug, Clone)]
pub struct ComputedTorque {
    model: Robot,
    gains: ComputedTorqueGains,
    ports: LawPorts,
}

impl ComputedTorque {
    /// Computed torque with the nominal model `model`.
    ///
    /// # Panics
    /// If `kp` and `kd` do not have one gain per joint of `model` (the
    /// scenario loader checks this before).
    pub fn new(model: Robot, gains: ComputedTorqueGains) -> Self {
        let n = model.dof();
        assert!(
            gains.kp.len() == n && gains.kd.len() == n,
            "one gain per joint"
        );
        ComputedTorque {
            model,
            gains,
            ports: LawPorts::motor_torque(
                &["q", "theta", "thetad"],
                n,
                vec![
                    Port::new("error", "rad", n, "link tracking error q_d − q"),
                    Port::new("motor_error", "rad", n, "motor-side error q_d − θ"),
                ],
            ),
        }
    }
}

impl ControlLaw for ComputedTorque {
    /// The Newton–Euler buffers of the nominal model (no memory of the
    /// past: the law itself is static).
    type State = Workspace;

    fn initial_state(&self) -> Workspace {
        Workspace::new(&self.model)
    }

    fn ports(&self) -> &LawPorts {
        &self.ports
    }

    fn update(
        &self,
        workspace: &mut Workspace,
        input: &ControlInput,
        command: &mut [f64],
        internal: &mut [f64],
    ) -> Result<(), ControlError> {
        let n = self.model.dof();
        let reference = input.reference;
        let (q, theta, thetad) = (
            input.measurement.get("q"),
            input.measurement.get("theta"),
            input.measurement.get("thetad"),
        );
        let (error, motor_error) = internal.split_at_mut(n);
        let mut v = vec![0.0; n];
        for i in 0..n {
            motor_error[i] = reference.q[i] - theta[i];
            error[i] = reference.q[i] - q[i];
            v[i] = reference.qdd[i]
                + self.gains.kd[i] * (reference.qd[i] - thetad[i])
                + self.gains.kp[i] * motor_error[i];
        }
        workspace.inverse_dynamics(theta, thetad, &v, &self.model.gravity_mps2, command);
        for (i, joint) in self.model.joints.iter().enumerate() {
            command[i] +=
                joint.drive.motor_inertia_kgm2 * v[i] + rotor_friction(&joint.drive, thetad[i]);
        }
        if command.iter().all(|t| t.is_finite()) {
            Ok(())
        } else {
            Err(ControlError(format!(
                "computed torque is not finite: {command:?}"
            )))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::{Controller, Stateful};
    use crate::dynamics::{gravity_torque, mass_matrix};
    use crate::port::Signals;
    use crate::reference::ReferenceSample;
    use crate::robot::presets;

    #[test]
    fn on_the_motor_side_it_is_the_rigid_inverse_model() {
        // At rest on the reference the command is g(θ); with the motors
        // short of it by δ, still at rest, it adds (M(θ) + J) K_p δ.
        let robot = presets::planar_2link();
        let law = ComputedTorque::new(
            robot.clone(),
            ComputedTorqueGains {
                kp: vec![100.0, 100.0],
                kd: vec![20.0, 20.0],
            },
        );
        let mut controller = Stateful::new(law);
        let layout = crate::port::Layout::new(vec![
            Port::new("q", "rad", 2, ""),
            Port::new("theta", "rad", 2, ""),
            Port::new("thetad", "rad/s", 2, ""),
        ]);
        let reference = ReferenceSample {
            q: vec![0.3, -0.4],
            ..ReferenceSample::zeros(2)
        };
        let command = |controller: &mut Stateful<ComputedTorque>, theta: [f64; 2]| {
            let values = [0.3, -0.4, theta[0], theta[1], 0.0, 0.0];
            let (mut tau, mut internal) = ([0.0; 2], [0.0; 4]);
            let input = ControlInput {
                t_s: 0.0,
                reference: &reference,
                measurement: Signals::new(&layout, &values),
            };
            controller.update(&input, &mut tau, &mut internal).unwrap();
            tau
        };
        let g = gravity_torque(&robot, &[0.3, -0.4]);
        let on = command(&mut controller, [0.3, -0.4]);
        let theta = [0.29, -0.42];
        let short = command(&mut controller, theta);
        let m = mass_matrix(&robot, &theta);
        let g_short = gravity_torque(&robot, &theta);
        let delta = [0.01, 0.02];
        for i in 0..2 {
            assert!((on[i] - g[i]).abs() < 1e-12, "{on:?} vs {g:?}");
            let j = robot.joints[i].drive.motor_inertia_kgm2;
            let expected = g_short[i]
                + 100.0 * (m[(i, 0)] * delta[0] + m[(i, 1)] * delta[1])
                + j * 100.0 * delta[i];
            assert!(
                (short[i] - expected).abs() < 1e-9,
                "{short:?}, joint {i}: {expected}"
            );
        }
    }
}

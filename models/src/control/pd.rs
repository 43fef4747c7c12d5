//! Motor-side PD control with optional constant gravity compensation.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use super::{ControlError, ControlInput, ControlLaw, LawPorts};
use crate::plant::Gravity;
use crate::port::Port;

/// PD gains per joint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PdGains {
    /// Proportional gain on the motor angle error (N·m/rad), one per joint.
    pub kp: Vec<f64>,
    /// Derivative gain on the motor velocity error (N·m·s/rad), one per joint.
    pub kd: Vec<f64>,
}

/// The nominal model a PD controller compensates gravity with.
#[derive(Clone)]
pub struct GravityCompensation {
    /// g(q) of the nominal model.
    pub gravity: Arc<dyn Gravity>,
    /// Nominal joint stiffnesses K (N·m/rad), one per joint.
    pub stiffness_nm_per_rad: Vec<f64>,
}

impl std::fmt::Debug for GravityCompensation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GravityCompensation")
            .field("stiffness_nm_per_rad", &self.stiffness_nm_per_rad)
            .finish_non_exhaustive()
    }
}

/// Motor-side PD with constant gravity compensation at the desired
/// position (P. Tomei, "A simple PD controller for robots with elastic
/// joints", IEEE TAC 1991):
///
/// ```text
/// θ_d = q_d + K⁻¹ g(q_d)
/// τ   = K_p (θ_d − θ) + K_d (q̇_d − θ̇) + g(q_d)
/// ```
///
/// Without gravity compensation g ≡ 0 and θ_d = q_d. Only motor-side
/// measurements (θ, θ̇) are fed back, which keeps the loop passive and
/// stable for any positive gains (for gravity, K_p large enough that
/// K_p K (K_p + K)⁻¹ dominates ∂g/∂q).
///
/// Internal signals: `theta_d` (the motor-angle set point) and
/// `error` = q_d − q (link tracking error as sensed).
#[derive(Debug, Clone)]
pub struct Pd {
    gains: PdGains,
    gravity: Option<GravityCompensation>,
    ports: LawPorts,
}

impl Pd {
    /// A PD controller for `gains.kp.len()` joints.
    ///
    /// # Panics
    /// If `kp`, `kd` and the stiffnesses do not have one entry per joint
    /// (the scenario loader checks this before).
    pub fn new(gains: PdGains, gravity: Option<GravityCompensation>) -> Self {
        let n = gains.kp.len();
        assert_eq!(gains.kd.len(), n, "kd must have one gain per joint");
        if let Some(g) = &gravity {
            assert_eq!(g.stiffness_nm_per_rad.len(), n, "one stiffness per joint");
        }
        Pd {
            gains,
            gravity,
            ports: LawPorts::motor_torque(
                &["q", "theta", "thetad"],
                n,
                vec![
                    Port::new("theta_d", "rad", n, "motor-angle set point"),
                    Port::new("error", "rad", n, "link tracking error q_d − q"),
                ],
            ),
        }
    }
}

impl ControlLaw for Pd {
    /// A PD law is memoryless.
    type State = ();

    fn initial_state(&self) {}

    fn ports(&self) -> &LawPorts {
        &self.ports
    }

    fn update(
        &self,
        _state: &mut (),
        input: &ControlInput,
        command: &mut [f64],
        internal: &mut [f64],
    ) -> Result<(), ControlError> {
        let n = self.gains.kp.len();
        let reference = input.reference;
        let theta = input.measurement.get("theta");
        let thetad = input.measurement.get("thetad");
        let q = input.measurement.get("q");
        let (theta_d, error) = internal.split_at_mut(n);
        match &self.gravity {
            Some(g) => g.gravity.torque(&reference.q, command),
            None => command.fill(0.0),
        }
        for i in 0..n {
            let g_i = command[i];
            let k = self
                .gravity
                .as_ref()
                .map_or(f64::INFINITY, |g| g.stiffness_nm_per_rad[i]);
            theta_d[i] = reference.q[i] + g_i / k;
            command[i] = self.gains.kp[i] * (theta_d[i] - theta[i])
                + self.gains.kd[i] * (reference.qd[i] - thetad[i])
                + g_i;
            error[i] = reference.q[i] - q[i];
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::{Controller, Stateful};
    use crate::plant::{FlexibleJoint, FlexibleJointParams, Plant};
    use crate::port::Signals;
    use crate::reference::ReferenceSample;

    /// Runs PD on a flexible joint with a 30 N·m gravity load holding
    /// q_d = 1 rad for 20 s; returns the final link angle.
    fn hold(gravity_compensation: bool) -> f64 {
        let params = FlexibleJointParams {
            motor_inertia_kgm2: 0.5,
            link_inertia_kgm2: 2.0,
            stiffness_nm_per_rad: 2000.0,
            damping_nms_per_rad: 10.0,
            gravity_load_nm: 30.0,
            initial_angle_rad: 0.0,
        };
        let gravity = gravity_compensation.then(|| GravityCompensation {
            gravity: Arc::new(params.clone()),
            stiffness_nm_per_rad: vec![2000.0],
        });
        let gains = PdGains {
            kp: vec![400.0],
            kd: vec![40.0],
        };
        let mut pd = Stateful::new(Pd::new(gains, gravity));
        let mut plant = FlexibleJoint::new(params).unwrap();
        let reference = ReferenceSample {
            q: vec![1.0],
            ..ReferenceSample::zeros(1)
        };
        let (mut y, mut u, mut internal) = (plant.outputs().zeros(), [0.0], [0.0; 2]);
        for k in 0..20_000 {
            plant.output(&mut y);
            let input = ControlInput {
                t_s: k as f64 * 1e-3,
                reference: &reference,
                measurement: Signals::new(plant.outputs(), &y),
            };
            pd.update(&input, &mut u, &mut internal).unwrap();
            for _ in 0..4 {
                plant.step(&u, 2.5e-4).unwrap();
            }
        }
        plant.output(&mut y);
        y[0]
    }

    #[test]
    fn gravity_compensation_removes_the_steady_state_error() {
        // Tomei's PD: the equilibrium is exactly q = q_d, θ = q_d + g(q_d)/K.
        assert!((hold(true) - 1.0).abs() < 1e-9, "q = {}", hold(true));
    }

    #[test]
    fn without_compensation_gravity_leaves_the_static_error_of_the_springs_in_series() {
        // Equilibrium: Kp(q_d − θ) = m g l sin q and K(θ − q) = m g l sin q, so
        // q_d − q = m g l sin q (1/Kp + 1/K): solve by fixed-point iteration.
        let mut q: f64 = 1.0;
        for _ in 0..100 {
            q = 1.0 - 30.0 * q.sin() * (1.0 / 400.0 + 1.0 / 2000.0);
        }
        let simulated = hold(false);
        assert!(
            (simulated - q).abs() < 1e-9,
            "q = {simulated}, expected {q}"
        );
        assert!(q < 0.95, "the error is visible: {q}");
    }
}

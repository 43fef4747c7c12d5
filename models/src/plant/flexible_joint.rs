//! The analytic single flexible joint: a motor and a link coupled by a
//! torsional spring-damper (the two-mass model).

use serde::{Deserialize, Serialize};

use super::{Gravity, InvalidParameter, Plant, PlantError, finite, non_negative, positive};
use crate::ode::Rk84;
use crate::port::{Layout, Port};

/// Physical parameters of one flexible joint, as a scenario file names them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlexibleJointParams {
    /// Motor (rotor) inertia J, reflected to the link side (kg·m²).
    pub motor_inertia_kgm2: f64,
    /// Link inertia I about the joint axis (kg·m²).
    pub link_inertia_kgm2: f64,
    /// Torsional stiffness K of the transmission (N·m/rad).
    pub stiffness_nm_per_rad: f64,
    /// Torsional damping D of the transmission (N·m·s/rad).
    #[serde(default)]
    pub damping_nms_per_rad: f64,
    /// Gravity load m·g·l of the link (N·m): the gravity torque is
    /// m·g·l·sin q, with q = 0 hanging straight down.
    #[serde(default)]
    pub gravity_load_nm: f64,
    /// Initial link and motor angle (rad), at rest.
    #[serde(default)]
    pub initial_angle_rad: f64,
}

impl FlexibleJointParams {
    /// Checks every parameter against what the model allows.
    pub fn validate(&self) -> Result<(), InvalidParameter> {
        positive("motor_inertia_kgm2", self.motor_inertia_kgm2)?;
        positive("link_inertia_kgm2", self.link_inertia_kgm2)?;
        positive("stiffness_nm_per_rad", self.stiffness_nm_per_rad)?;
        non_negative("damping_nms_per_rad", self.damping_nms_per_rad)?;
        finite("gravity_load_nm", self.gravity_load_nm)?;
        finite("initial_angle_rad", self.initial_angle_rad)
    }

    /// Natural frequency of the free, undamped joint without gravity:
    /// ω = √(K (1/J + 1/I)) (rad/s), the antiresonance of the motor and
    /// link inertias on the spring.
    pub fn natural_frequency_rad_s(&self) -> f64 {
        (self.stiffness_nm_per_rad * (1.0 / self.motor_inertia_kgm2 + 1.0 / self.link_inertia_kgm2))
            .sqrt()
    }
}

impl Gravity for FlexibleJointParams {
    /// g(q) = m·g·l·sin q.
    fn torque(&self, q: &[f64], out: &mut [f64]) {
        out[0] = self.gravity_load_nm * q[0].sin();
    }
}

/// One flexible joint, Spong's model for a single joint (M. W. Spong,
/// "Modeling and control of elastic joint robots", ASME JDSMC 1987), with
/// link angle q and motor angle θ:
///
/// ```text
/// I q̈ + m g l sin q = K (θ − q) + D (θ̇ − q̇)
/// J θ̈ + K (θ − q) + D (θ̇ − q̇) = τ
/// ```
///
/// integrated by the fixed-step [`Rk84`] over whatever step the master
/// asks for.
/// Input `tau` (N·m); outputs `q`, `qd`, `theta`, `thetad`, and the
/// transmitted torque `spring_torque` K(θ − q) + D(θ̇ − q̇).
#[derive(Debug, Clone)]
pub struct FlexibleJoint {
    params: FlexibleJointParams,
    /// x = [q, q̇, θ, θ̇].
    state: [f64; 4],
    integrator: Rk84,
    inputs: Layout,
    outputs: Layout,
}

impl FlexibleJoint {
    /// The joint at rest at its initial angle, spring relaxed.
    pub fn new(params: FlexibleJointParams) -> Result<Self, InvalidParameter> {
        params.validate()?;
        let a = params.initial_angle_rad;
        Ok(FlexibleJoint {
            state: [a, 0.0, a, 0.0],
            params,
            integrator: Rk84::new(4),
            inputs: Layout::new(vec![Port::new("tau", "N·m", 1, "motor torque")]),
            outputs: Layout::new(vec![
                Port::new("q", "rad", 1, "link angle"),
                Port::new("qd", "rad/s", 1, "link angular velocity"),
                Port::new("theta", "rad", 1, "motor angle (link side)"),
                Port::new("thetad", "rad/s", 1, "motor angular velocity"),
                Port::new("spring_torque", "N·m", 1, "torque through the transmission"),
            ]),
        })
    }

    /// The parameters the joint was built with.
    pub fn params(&self) -> &FlexibleJointParams {
        &self.params
    }
}

/// Transmitted torque K(θ − q) + D(θ̇ − q̇) at state x = [q, q̇, θ, θ̇].
fn spring_torque(p: &FlexibleJointParams, x: &[f64]) -> f64 {
    p.stiffness_nm_per_rad * (x[2] - x[0]) + p.damping_nms_per_rad * (x[3] - x[1])
}

/// ẋ of the two-mass model at state x = [q, q̇, θ, θ̇] under motor torque τ.
fn derivative(p: &FlexibleJointParams, tau: f64, x: &[f64], dx: &mut [f64]) {
    let spring = spring_torque(p, x);
    dx[0] = x[1];
    dx[1] = (spring - p.gravity_load_nm * x[0].sin()) / p.link_inertia_kgm2;
    dx[2] = x[3];
    dx[3] = (tau - spring) / p.motor_inertia_kgm2;
}

impl Plant for FlexibleJoint {
    fn inputs(&self) -> &Layout {
        &self.inputs
    }

    fn outputs(&self) -> &Layout {
        &self.outputs
    }

    fn step(&mut self, input: &[f64], dt_s: f64) -> Result<(), PlantError> {
        let mut x = self.state;
        let params = &self.params;
        self.integrator
            .step(&mut x, dt_s, |x, dx| derivative(params, input[0], x, dx));
        if x.iter().any(|v| !v.is_finite()) {
            return Err(PlantError::NotFinite(format!("q, q̇, θ, θ̇ = {x:?}")));
        }
        self.state = x;
        Ok(())
    }

    fn output(&self, out: &mut [f64]) {
        let [q, qd, theta, thetad] = self.state;
        out.copy_from_slice(&[
            q,
            qd,
            theta,
            thetad,
            spring_torque(&self.params, &self.state),
        ]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn joint() -> FlexibleJointParams {
        FlexibleJointParams {
            motor_inertia_kgm2: 0.5,
            link_inertia_kgm2: 2.0,
            stiffness_nm_per_rad: 2000.0,
            damping_nms_per_rad: 0.0,
            gravity_load_nm: 0.0,
            initial_angle_rad: 0.0,
        }
    }

    /// Times where `x` crosses zero upwards, linearly interpolated.
    fn upward_crossings(t: &[f64], x: &[f64]) -> Vec<f64> {
        (1..x.len())
            .filter(|&i| x[i - 1] < 0.0 && x[i] >= 0.0)
            .map(|i| t[i - 1] + (t[i] - t[i - 1]) * (-x[i - 1] / (x[i] - x[i - 1])))
            .collect()
    }

    #[test]
    fn free_oscillation_has_the_two_mass_frequency() {
        // A torque pulse excites the flexible mode; the deflection θ − q then
        // oscillates freely at ω = √(K (1/J + 1/I)) = √5000 ≈ 70.7 rad/s.
        let params = joint();
        let omega = params.natural_frequency_rad_s();
        let mut plant = FlexibleJoint::new(params).unwrap();
        let h = 1e-4;
        let mut out = plant.outputs().zeros();
        let (mut t, mut deflection) = (Vec::new(), Vec::new());
        for n in 0..40_000 {
            let tau = if n < 10 { 50.0 } else { 0.0 };
            plant.step(&[tau], h).unwrap();
            plant.output(&mut out);
            t.push((n + 1) as f64 * h);
            deflection.push(out[2] - out[0]);
        }
        let crossings = upward_crossings(&t, &deflection);
        let periods = (crossings.len() - 1) as f64;
        let measured =
            2.0 * std::f64::consts::PI * periods / (crossings.last().unwrap() - crossings[0]);
        let relative = (measured - omega).abs() / omega;
        assert!(periods >= 40.0, "only {periods} periods");
        assert!(
            relative < 1e-3,
            "ω = {measured}, expected {omega} (relative error {relative:e})"
        );
    }

    #[test]
    fn gravity_holds_the_link_at_its_static_deflection() {
        // Held by a constant motor torque m g l sin q*, the joint at rest at
        // q* with θ* = q* + m g l sin q* / K stays there.
        let mut params = joint();
        params.gravity_load_nm = 30.0;
        params.damping_nms_per_rad = 5.0;
        params.initial_angle_rad = 0.7;
        let hold = 30.0 * 0.7f64.sin();
        let mut plant = FlexibleJoint::new(params).unwrap();
        plant.state[2] += hold / 2000.0;
        let mut out = plant.outputs().zeros();
        for _ in 0..10_000 {
            plant.step(&[hold], 1e-4).unwrap();
        }
        plant.output(&mut out);
        assert!((out[0] - 0.7).abs() < 1e-12, "q drifted to {}", out[0]);
        assert!((out[4] - hold).abs() < 1e-9, "spring torque {}", out[4]);
    }

    #[test]
    fn non_positive_stiffness_is_refused() {
        let mut params = joint();
        params.stiffness_nm_per_rad = 0.0;
        let err = FlexibleJoint::new(params).unwrap_err();
        assert_eq!(err.field, "stiffness_nm_per_rad");
    }
}

//! Plants on rapier3d (`rapier3d-f64`, multibody joints in reduced
//! coordinates, built with `enhanced-determinism`): the flexible-joint arm
//! [`RapierFlexibleJointArm`] (from a [`crate::robot::Robot`]), the
//! flexible-link arm [`RapierFlexibleLinkArm`], and the flexible payload
//! ([`PayloadParams`]) either can carry on its tool.
//!
//! Behind the `rapier` feature (on by default): controllers, shapers and
//! planners build without it.
//!
//! # The model
//!
//! Each joint is Spong's flexible joint (M. W. Spong, "Modeling and control
//! of elastic joint robots", ASME JDSMC 1987), link angles q, rotor angles
//! θ reflected to the link side:
//!
//! ```text
//! M(q) q̈ + C(q, q̇) q̇ + g(q) = K (θ − q) + D (θ̇ − q̇)
//! J θ̈ + K (θ − q) + D (θ̇ − q̇) = τ − b θ̇ − f sign θ̇
//! ```
//!
//! The links are rapier bodies jointed in one multibody (reduced
//! coordinates), so M, C and g are rapier's. The transmission torque
//! T = K (θ − q) + D (θ̇ − q̇) acts as +T about the joint axis on link i and
//! −T on link i−1 (or the base): exactly the generalized force T on q_i.
//! Each rotor is a body of inertia J about its axis (no mass: Spong takes
//! the rotors' masses as part of the links), jointed to a fixed anchor of
//! its own, feeling τ − T; viscous friction b is rapier's implicit joint
//! damping on it, Coulomb friction f rapier's dry joint friction (a solver
//! constraint, so the rotor also sticks). Why a fixed anchor rather than
//! the previous link: Spong's reduced model takes the rotor's angular
//! velocity to be its own spin θ̇ alone; a rapier rotor carried by link i−1
//! would add J·(ẑ·ω_{i−1}) to it, which for a geared drive of ratio N
//! (J = N² J_m) is N times the true coupling J_m·N — right only for a
//! direct drive. The rotor is drawn on its joint, turned by θ from link
//! i−1. A flexible link is a beam lumped into rigid segments joined by
//! revolute spring-dampers ([`BeamParams`]); a payload is a mass on a
//! spring-damper, isotropic along its flexible axes ([`PayloadParams`]).
//! Every arm starts at rest, each rotor at θ = q + g(q)/K, so that τ = g(q₀)
//! (`holding_torque_nm`) holds it, as the ODE arm
//! [`crate::plant::FlexibleJointArm`] starts.
//!
//! # Explicit transmissions, implicit beams
//!
//! rapier offers an implicit joint spring (`MultibodyJoint::set_spring`:
//! backward Euler, unconditionally stable, frequency atan(ωh)/h, numerical
//! damping ratio ≈ ωh/2) and explicit torques that the plant computes each
//! step (with rapier's semi-implicit Euler: symplectic Euler, no numerical
//! damping, frequency error +(ωh)²/24, stable for ωh < 2).
//!
//! - Transmissions and the payload are **explicit**. The accuracy tests
//!   compare against an undamped reference (the Rk84 two-mass joint within
//!   1 % over 2 s; energy within 0.5 % over 10 s): an implicit spring loses
//!   amplitude as exp(−ω²h t/2) — 39 % in 2 s for the seed's joint (ω =
//!   70.7 rad/s) even at h = 0.1 ms — where the explicit one loses none.
//!   Numerical damping would also flatter every controller judged on
//!   residual vibration, and it would add a fifth to the payload's ζ = 0.04
//!   (ωh/2 = 0.008 at h = 1 ms). Explicit is also what lets the rotors be
//!   Spong's (on fixed anchors): a spring across two multibodies cannot be
//!   a rapier joint spring.
//! - Beam joints are **implicit**: the lumped chain's highest modes (≈
//!   5500 rad/s for a 16-segment beam) are spurious and far too
//!   stiff for explicit springs at 1 ms; backward Euler damps them, and the
//!   first mode keeps its frequency (atan(ωh)/h: −0.02 % at 4 Hz, h =
//!   1 ms), which is what the convergence test judges.
//!
//! # Step order and substeps
//!
//! The master calls [`crate::Plant::step`] `plant_substeps` times per
//! communication step, each with h = step / plant_substeps, the input held.
//! One call is one rapier step with `num_solver_iterations = 1` (rapier's
//! solver iterations are its substeps: more of them would hold
//! the explicit spring torques fixed across rapier's own substeps and feed
//! the system energy, so the substepping is left to the master, which
//! recomputes the torques every substep):
//!
//! ```text
//! step(τ, h):
//!   if ω_max·h ≥ 2: fail (explicit springs unstable)      ω_max: highest_mode_rad_s
//!   for each joint i, at the state (q, q̇, θ, θ̇) of the step's start:
//!       T_i = K_i (θ_i − q_i) + D_i (θ̇_i − q̇_i)
//!       torque +T_i ẑ_i on link i, −T_i ẑ_i on its parent, τ_i − T_i on rotor i
//!   payload: F = −k s − c ṡ on the mass, −F on the tool at the mass
//!   rapier step of h (semi-implicit Euler in reduced coordinates):
//!       v⁺ = v + h M(q)⁻¹ (forces(q, v) incl. gravity, Coriolis; beam springs,
//!            beam and friction dampers implicit; Coulomb friction as a constraint)
//!       q⁺ = q + h v⁺
//!   clear the applied forces
//!   a_tcp = (v_tcp⁺ − v_tcp)/h,  a_payload likewise
//! ```
//!
//! [`RapierFlexibleJointArm::substeps_for`] advises the substeps for a
//! communication step: ωh ≤ 1 at the highest explicit mode, half the
//! stability limit (that mode 4.7 % fast, modes at half its frequency ≈ 1 %).
//!
//! # In a scenario
//!
//! The parameter structs are the `[plant]` tables (the harness resolves a
//! robot preset into [`FlexibleJointArmParams::robot`]); the seed's ch. 4
//! setup, a payload of 2.55 Hz and ζ = 0.04 on the flange of an arm
//! moving rest-to-rest, reads
//!
//! ```toml
//! [plant]
//! kind = "rapier.flexible_joint_arm"
//! gravity = true
//! initial_q_rad = [0.0, -1.2, 1.0, -1.4, -1.57, 0.0]
//! # robot = the UR16e preset, or a [plant.robot] table (crate::robot::Robot)
//!
//! [plant.payload]
//! mass_kg = 2.0
//! natural_frequency_hz = 2.55
//! damping_ratio = 0.04
//! offset_m = [0.0, 0.0, 0.3]   # where the mass hangs in the flange frame
//! ```
//!
//! and the seed's tip accelerometer is the output `payload_acceleration`
//! (kinematic, world frame: an accelerometer reads a − g in its own axes).

mod arm;
mod beam;
mod drive;
mod joint_arm;
mod link_arm;
mod payload;
mod sim;
#[cfg(test)]
mod testing;

pub use beam::{BeamParams, CANTILEVER_BETA1_L};
pub use joint_arm::{FlexibleJointArmParams, RapierFlexibleJointArm};
pub use link_arm::{FlexibleLinkArmParams, FlexibleLinkParams, RapierFlexibleLinkArm};
pub use payload::{Axes, PayloadParams};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Plant;
    use crate::robot::Drive;
    use crate::robot::presets;

    /// Every output bit of 2 s of `plant` at 1 kHz in its advised
    /// substeps, under a torque varying on every joint.
    fn run_bits(mut plant: impl Plant, substeps: usize, hold: Vec<f64>) -> Vec<u64> {
        let h = 1e-3 / substeps as f64;
        let mut out = plant.outputs().zeros();
        let mut bits = Vec::new();
        for k in 0..2000 {
            let tau: Vec<f64> = hold
                .iter()
                .enumerate()
                .map(|(i, g)| g + 5.0 * (k as f64 * 0.003 + i as f64).sin())
                .collect();
            for _ in 0..substeps {
                plant.step(&tau, h).unwrap();
            }
            plant.output(&mut out);
            assert!(out.iter().all(|x| x.is_finite()));
            bits.extend(out.iter().map(|x| x.to_bits()));
        }
        bits
    }

    fn payload() -> PayloadParams {
        PayloadParams {
            mass_kg: 1.0,
            natural_frequency_hz: 2.55,
            damping_ratio: 0.04,
            offset_m: [0.0, 0.0, 0.2],
            radius_m: 0.05,
            flexible_axes: Default::default(),
        }
    }

    /// The UR16e with friction on every rotor and a payload, at a pose.
    fn joint_arm() -> RapierFlexibleJointArm {
        let mut params = FlexibleJointArmParams::new(presets::ur16e());
        params.initial_q_rad = Some(vec![0.1, -0.8, 0.5, 0.2, 0.3, -0.1]);
        for joint in &mut params.robot.joints {
            joint.drive.viscous_friction_nms_per_rad = 0.5;
            joint.drive.coulomb_friction_nm = 0.3;
        }
        params.payload = Some(payload());
        RapierFlexibleJointArm::new(&params).unwrap()
    }

    /// Two damped flexible links in a vertical plane, a tip mass and a
    /// payload.
    fn link_arm() -> RapierFlexibleLinkArm {
        let link = FlexibleLinkParams {
            drive: Drive {
                motor_inertia_kgm2: 0.05,
                stiffness_nm_per_rad: 800.0,
                damping_nms_per_rad: 1.0,
                viscous_friction_nms_per_rad: 0.2,
                coulomb_friction_nm: 0.1,
            },
            hub_inertia_kgm2: 0.02,
            beam: testing::strip(0.02),
            tip_mass_kg: 0.3,
            tip_inertia_kgm2: 1e-4,
        };
        RapierFlexibleLinkArm::new(&FlexibleLinkArmParams {
            links: vec![link.clone(), link],
            segments: 8,
            gravity_mps2: [0.0, -9.81, 0.0],
            initial_q_rad: Some(vec![0.3, -0.5]),
            payload: Some(payload()),
        })
        .unwrap()
    }

    #[test]
    fn runs_are_bit_identical() {
        let joint = || {
            let arm = joint_arm();
            let (substeps, hold) = (arm.substeps_for(1e-3), arm.holding_torque_nm().to_vec());
            run_bits(arm, substeps, hold)
        };
        assert_eq!(
            joint(),
            joint(),
            "two runs of the flexible-joint arm differ"
        );
        let link = || {
            let arm = link_arm();
            let (substeps, hold) = (arm.substeps_for(1e-3), arm.holding_torque_nm().to_vec());
            run_bits(arm, substeps, hold)
        };
        assert_eq!(link(), link(), "two runs of the flexible-link arm differ");
    }
}

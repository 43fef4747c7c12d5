//! A planar serial arm whose links are flexible beams.

use rapier3d_f64::math::{Pose as Iso, Vector};
use rapier3d_f64::prelude::MassProperties;
use serde::{Deserialize, Serialize};

use super::arm::{Arm, Parts, Source, arm_plant};
use super::beam::{BeamParams, LumpedBeam};
use super::drive::Transmission;
use super::joint_arm::rotor_picture;
use super::payload::PayloadParams;
use super::sim::{Sim, mass_properties};
use crate::plant::{Body, InvalidParameter, Shape, finite, non_negative, positive};
use crate::robot::Drive;

/// One flexible link and the joint that drives it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlexibleLinkParams {
    /// The joint's flexible transmission (a stiff K for a practically
    /// rigid gearbox; mind the substeps it then needs).
    pub drive: Drive,
    /// Inertia of the hub the beam is clamped to, about the joint axis
    /// (kg·m²); the link angle q is the hub's.
    pub hub_inertia_kgm2: f64,
    /// The beam.
    pub beam: BeamParams,
    /// A point mass at the beam's tip: the next joint's motor and housing,
    /// or a load (kg).
    #[serde(default)]
    pub tip_mass_kg: f64,
    /// Inertia of the tip mass about its centre (kg·m², the same about
    /// every axis).
    #[serde(default)]
    pub tip_inertia_kgm2: f64,
}

/// The flexible-link arm as a scenario file names it
/// (`[plant] kind = "rapier.flexible_link_arm"`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlexibleLinkArmParams {
    /// The links from the base outwards.
    pub links: Vec<FlexibleLinkParams>,
    /// Rigid segments n each beam is lumped into (the first mode is within
    /// 1 % of Euler–Bernoulli from n ≈ 8 on).
    pub segments: usize,
    /// Gravity in the base frame (m/s²). The arm moves in the base's x-y
    /// plane; a component along z is carried by the joints (the beams bend
    /// in the plane only).
    pub gravity_mps2: [f64; 3],
    /// Joint angles at the start (rad), at rest, beams straight, each rotor
    /// at θ = q + g(q)/K (the straight arm's gravity torque); all zero if
    /// absent.
    #[serde(default)]
    pub initial_q_rad: Option<Vec<f64>>,
    /// A flexible payload on the last beam's tip.
    #[serde(default)]
    pub payload: Option<PayloadParams>,
}

impl FlexibleLinkArmParams {
    /// Checks every parameter against what the model allows (the payload
    /// and initial angles are checked when the arm is built).
    pub fn validate(&self) -> Result<(), InvalidParameter> {
        if self.links.is_empty() {
            return Err(InvalidParameter {
                field: "links",
                allowed: "must have at least one link",
                value: 0.0,
            });
        }
        if self.segments == 0 {
            return Err(InvalidParameter {
                field: "segments",
                allowed: "must be at least 1",
                value: 0.0,
            });
        }
        for g in self.gravity_mps2 {
            finite("gravity_mps2", g)?;
        }
        for link in &self.links {
            let drive = &link.drive;
            positive("links.drive.motor_inertia_kgm2", drive.motor_inertia_kgm2)?;
            positive(
                "links.drive.stiffness_nm_per_rad",
                drive.stiffness_nm_per_rad,
            )?;
            non_negative("links.drive.damping_nms_per_rad", drive.damping_nms_per_rad)?;
            non_negative(
                "links.drive.viscous_friction_nms_per_rad",
                drive.viscous_friction_nms_per_rad,
            )?;
            non_negative("links.drive.coulomb_friction_nm", drive.coulomb_friction_nm)?;
            positive("links.hub_inertia_kgm2", link.hub_inertia_kgm2)?;
            link.beam.validate()?;
            non_negative("links.tip_mass_kg", link.tip_mass_kg)?;
            non_negative("links.tip_inertia_kgm2", link.tip_inertia_kgm2)?;
        }
        Ok(())
    }
}

/// A planar serial arm of flexible links (see the [module](super)): joint
/// i turns hub i about the base's z axis through a flexible transmission
/// (rotor, spring-damper); beam i is clamped to hub i along its x axis and
/// lumped into [`FlexibleLinkArmParams::segments`] rigid segments joined by
/// revolute spring-dampers about z ([`BeamParams::joint_stiffness_nm_per_rad`],
/// [`BeamParams::joint_damping_nms_per_rad`]); joint i+1 sits at the tip of
/// beam i, with the tip mass. At q = 0 the arm lies along the base's x axis.
/// The tool centre point is the last beam's tip.
///
/// The beams' springs are rapier's implicit joint springs (the lumped
/// chain's highest modes are far too stiff for explicit springs), so each
/// beam mode r also loses amplitude to a numerical damping ratio ≈ ω_r h/2:
/// 1.3 % at the 4 Hz first mode of the tests' strip at h = 1 ms. The
/// transmissions and the payload are explicit as in
/// [`super::RapierFlexibleJointArm`].
///
/// Input `tau` (N·m, one per joint). Outputs those of
/// [`super::RapierFlexibleJointArm`] and `tip_deflection` (m, one per link):
/// the displacement of the beam's tip across the beam, in the hub's frame
/// (positive towards the hub's y axis, i.e. ahead of a positive rotation).
pub struct RapierFlexibleLinkArm {
    arm: Arm,
}

arm_plant!(RapierFlexibleLinkArm);

impl RapierFlexibleLinkArm {
    /// The arm at rest at `params.initial_q_rad`, beams straight, the
    /// transmissions wound to hold the straight arm against gravity
    /// ([`Self::holding_torque_nm`]); under gravity the beams then sag and
    /// ring.
    pub fn new(params: &FlexibleLinkArmParams) -> Result<Self, InvalidParameter> {
        params.validate()?;
        let mut sim = Sim::new(params.gravity_mps2);
        let base = sim.fixed();
        let n = params.links.len();
        let width = params.links.iter().map(|l| l.beam.length_m).sum::<f64>() / 20.0;
        let mut joints = Vec::with_capacity(n);
        let mut beams = Vec::with_capacity(n);
        let mut pictures = Vec::new();
        let (mut parent, mut joint_frame) = (base, Iso::IDENTITY);
        for (i, link) in params.links.iter().enumerate() {
            let h = link.hub_inertia_kgm2;
            let hub = sim.body(mass_properties(0.0, [0.0; 3], [h, h, h, 0.0, 0.0, 0.0]));
            joints.push(Transmission::new(
                &mut sim,
                parent,
                hub,
                joint_frame,
                Iso::IDENTITY,
                link.drive,
            ));
            let tip = MassProperties::new(
                Vector::ZERO,
                link.tip_mass_kg,
                Vector::splat(link.tip_inertia_kgm2),
            );
            let beam = LumpedBeam::new(
                &mut sim,
                hub,
                Iso::IDENTITY,
                &link.beam,
                params.segments,
                tip,
            );
            pictures.push((hub_picture(i, width), Source::Body(hub)));
            pictures.push((rotor_picture(i, width), Source::Rotor(i)));
            pictures.extend(segment_pictures(i, &beam));
            (parent, joint_frame) = beam.tip();
            beams.push(beam);
        }
        let parts = Parts {
            sim,
            gravity_mps2: params.gravity_mps2,
            joints,
            beams,
            tool: (parent, joint_frame),
            pictures,
        };
        let arm = Arm::assemble(
            parts,
            params.initial_q_rad.as_deref(),
            params.payload.as_ref(),
        )?;
        Ok(RapierFlexibleLinkArm { arm })
    }
}

/// Hub i: a disc on the joint axis.
fn hub_picture(i: usize, width: f64) -> Body {
    Body {
        name: format!("hub{}", i + 1),
        shapes: vec![Shape::Cylinder {
            radius_m: 0.6 * width,
            length_m: 0.6 * width,
            center_m: [0.0; 3],
        }],
        color_rgba: [0.55, 0.6, 0.68, 1.0],
    }
}

/// The segments of beam i, each a box of the beam's section, so that the
/// bend shows.
fn segment_pictures(i: usize, beam: &LumpedBeam) -> Vec<(Body, Source)> {
    let (t, b) = beam.params().section_m();
    let l = beam.params().length_m / beam.segments().len() as f64;
    beam.segments()
        .iter()
        .enumerate()
        .map(|(j, &segment)| {
            let body = Body {
                name: format!("link{}_segment{}", i + 1, j + 1),
                shapes: vec![Shape::Cuboid {
                    size_m: [l, t, b],
                    center_m: [0.5 * l, 0.0, 0.0],
                }],
                color_rgba: [0.75, 0.78, 0.82, 1.0],
            };
            (body, Source::Body(segment))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Plant;
    use crate::plant::rapier::testing::{output, strip};

    fn one_link(segments: usize, gravity_mps2: [f64; 3]) -> FlexibleLinkArmParams {
        FlexibleLinkArmParams {
            links: vec![FlexibleLinkParams {
                drive: Drive {
                    motor_inertia_kgm2: 0.05,
                    stiffness_nm_per_rad: 500.0,
                    damping_nms_per_rad: 2.0,
                    viscous_friction_nms_per_rad: 0.0,
                    coulomb_friction_nm: 0.0,
                },
                hub_inertia_kgm2: 0.02,
                beam: strip(0.3),
                tip_mass_kg: 0.0,
                tip_inertia_kgm2: 0.0,
            }],
            segments,
            gravity_mps2,
            initial_q_rad: None,
            payload: None,
        }
    }

    #[test]
    fn a_link_held_level_sags_by_its_own_weight() {
        // A horizontal link in a vertical plane held by a motor-side PD:
        // under its weight ρAg per length the tip deflects, relative to the
        // hub, by the cantilever's ρAg L⁴ / (8 EI) (down: towards −y).
        let params = one_link(16, [0.0, -9.81, 0.0]);
        let beam = &params.links[0].beam;
        let mut plant = RapierFlexibleLinkArm::new(&params).unwrap();
        let substeps = plant.substeps_for(1e-3);
        let h = 1e-3 / substeps as f64;
        let weight_torque = beam.density_kg_per_m3 * beam.cross_section_area_m2 * 9.81 * 0.5;
        for _ in 0..4000 * substeps {
            let (theta, thetad) = (output(&plant, "theta")[0], output(&plant, "thetad")[0]);
            let tau = weight_torque - 200.0 * theta - 20.0 * thetad;
            plant.step(&[tau], h).unwrap();
        }
        let ei = beam.youngs_modulus_pa * beam.second_moment_of_area_m4;
        let rho_a_g = beam.density_kg_per_m3 * beam.cross_section_area_m2 * 9.81;
        let expected = -rho_a_g * beam.length_m.powi(4) / (8.0 * ei);
        let w = output(&plant, "tip_deflection")[0];
        assert!(
            (w - expected).abs() / expected.abs() < 0.01,
            "w = {w} m, expected {expected} m"
        );
        let q = output(&plant, "q")[0];
        assert!(q.abs() < 0.02, "the PD let the link droop to {q} rad");
    }

    #[test]
    fn a_torque_pulse_bends_the_link_against_the_motion_and_the_picture_shows_it() {
        let params = one_link(8, [0.0; 3]);
        let mut plant = RapierFlexibleLinkArm::new(&params).unwrap();
        let substeps = plant.substeps_for(1e-3);
        let h = 1e-3 / substeps as f64;
        for _ in 0..20 * substeps {
            plant.step(&[20.0], h).unwrap();
        }
        // Accelerated counter-clockwise, the beam lags: its tip is behind
        // (−y of the hub), and the segments' frames turn less and less
        // along the beam.
        assert!(output(&plant, "tip_deflection")[0] < -1e-4);
        let names: Vec<&str> = plant.bodies().iter().map(|b| b.name.as_str()).collect();
        assert_eq!(names[..3], ["hub1", "rotor1", "link1_segment1"]);
        assert_eq!(plant.bodies().len(), 2 + 8);
        let mut poses = vec![crate::plant::Pose::IDENTITY; plant.bodies().len()];
        plant.poses(&mut poses);
        let yaw = |p: &crate::plant::Pose| 2.0 * p.rotation_xyzw[2].atan2(p.rotation_xyzw[3]);
        let (root, tip) = (yaw(&poses[2]), yaw(&poses[9]));
        assert!(
            tip < root,
            "segment yaw {root} at the root, {tip} at the tip"
        );
    }
}

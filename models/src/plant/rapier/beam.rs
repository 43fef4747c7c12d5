//! A flexible link as a lumped beam: n rigid segments joined by revolute
//! spring-dampers, converging to an Euler–Bernoulli beam bending in one
//! plane.

use rapier3d_f64::math::{Pose as Iso, Vector};
use rapier3d_f64::prelude::{MassProperties, RigidBodyHandle};
use serde::{Deserialize, Serialize};

use super::sim::{Dof, Sim, mass_properties};
use crate::plant::{InvalidParameter, non_negative, positive};

/// β₁L of the first clamped-free mode of an Euler–Bernoulli beam, the first
/// root of cos βL · cosh βL = −1.
pub const CANTILEVER_BETA1_L: f64 = 1.875_104_068_711_961;

/// A uniform, straight, slender beam as a scenario file names it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BeamParams {
    /// Length L (m).
    pub length_m: f64,
    /// Young's modulus E (Pa).
    pub youngs_modulus_pa: f64,
    /// Second moment of area I of the cross-section about the bending axis
    /// (m⁴); b t³/12 for a strip of width b bending across its thickness t.
    pub second_moment_of_area_m4: f64,
    /// Density ρ (kg/m³).
    pub density_kg_per_m3: f64,
    /// Cross-section area A (m²).
    pub cross_section_area_m2: f64,
    /// Structural damping ratio ζ of the first clamped-free mode
    /// (stiffness-proportional damping, see [`BeamParams::joint_damping_nms_per_rad`]).
    #[serde(default)]
    pub damping_ratio: f64,
}

impl BeamParams {
    /// Checks every parameter against what the model allows.
    pub fn validate(&self) -> Result<(), InvalidParameter> {
        positive("beam.length_m", self.length_m)?;
        positive("beam.youngs_modulus_pa", self.youngs_modulus_pa)?;
        positive(
            "beam.second_moment_of_area_m4",
            self.second_moment_of_area_m4,
        )?;
        positive("beam.density_kg_per_m3", self.density_kg_per_m3)?;
        positive("beam.cross_section_area_m2", self.cross_section_area_m2)?;
        non_negative("beam.damping_ratio", self.damping_ratio)
    }

    /// Flexural rigidity EI (N·m²).
    fn flexural_rigidity_nm2(&self) -> f64 {
        self.youngs_modulus_pa * self.second_moment_of_area_m4
    }

    /// Mass per length ρA (kg/m).
    fn linear_density_kg_per_m(&self) -> f64 {
        self.density_kg_per_m3 * self.cross_section_area_m2
    }

    /// First natural frequency of the beam clamped at its root and free at
    /// its tip, Euler–Bernoulli: ω₁ = (β₁L)² √(EI / (ρA L⁴)), β₁L = 1.8751
    /// (rad/s).
    pub fn cantilever_first_mode_rad_s(&self) -> f64 {
        CANTILEVER_BETA1_L.powi(2)
            * (self.flexural_rigidity_nm2()
                / (self.linear_density_kg_per_m() * self.length_m.powi(4)))
            .sqrt()
    }

    /// Stiffness of joint `j` (0 at the root) of the beam lumped into `n`
    /// segments of length l = L/n (N·m/rad):
    ///
    /// ```text
    /// k_0 = 2 EI / l,   k_j = EI / l  (j = 1 … n−1)
    /// ```
    ///
    /// Each joint at x_j = j·l stands for the bending compliance of the
    /// length of beam around it, [x_j − l/2, x_j + l/2]: a rotational spring
    /// M = (EI/l)·Δφ. The root joint only has the half [0, l/2] on the beam
    /// side of the clamp, hence 2EI/l — the half-length end element of the
    /// rigid finite element method (J. Wittbrodt, I. Adamiec-Wójcik,
    /// S. Wojciech, *Dynamics of Flexible Multibody Systems*, Springer 2006,
    /// ch. 4), of which the pseudo-rigid-body model (L. L. Howell,
    /// *Compliant Mechanisms*, Wiley 2001) is the one-joint case. With it
    /// the static tip compliance under a tip force is
    /// L³/(3EI) · (1 + 1/(2n²)) (second order in 1/n) instead of
    /// L³/(3EI) · (1 + 3/(2n) + 1/(2n²)), and the first mode comes within
    /// −2.8 / −0.7 / −0.2 % of ω₁ at n = 4 / 8 / 16 instead of −20 % /
    /// … / −5.9 %.
    pub fn joint_stiffness_nm_per_rad(&self, n: usize, j: usize) -> f64 {
        let k = self.flexural_rigidity_nm2() * n as f64 / self.length_m;
        if j == 0 { 2.0 * k } else { k }
    }

    /// Damping of joint `j`: c_j = β k_j with β = 2ζ/ω₁ (N·m·s/rad), Rayleigh
    /// stiffness-proportional damping, which gives each mode r the ratio
    /// ζ_r = β ω_r / 2: ζ at the first mode, more at the higher ones.
    pub fn joint_damping_nms_per_rad(&self, n: usize, j: usize) -> f64 {
        2.0 * self.damping_ratio / self.cantilever_first_mode_rad_s()
            * self.joint_stiffness_nm_per_rad(n, j)
    }

    /// Mass properties of one of `n` segments, frame at its root, x along
    /// the beam: a slender rod of mass ρAl, centre at l/2, inertia m l²/12
    /// about the two bending axes (Euler–Bernoulli neglects the rotary
    /// inertia of the section), 2ρIl about the beam axis (the polar moment
    /// of a section symmetric in its two bending axes).
    fn segment_mass_properties(&self, n: usize) -> MassProperties {
        let l = self.length_m / n as f64;
        let m = self.linear_density_kg_per_m() * l;
        let bend = m * l * l / 12.0;
        let axial = 2.0 * self.density_kg_per_m3 * self.second_moment_of_area_m4 * l;
        mass_properties(m, [0.5 * l, 0.0, 0.0], [axial, bend, bend, 0.0, 0.0, 0.0])
    }

    /// Thickness t and width b of the rectangular section with this A and I
    /// (t = √(12 I / A), b = A / t), to draw the segments (m).
    pub(super) fn section_m(&self) -> (f64, f64) {
        let t = (12.0 * self.second_moment_of_area_m4 / self.cross_section_area_m2).sqrt();
        (t, self.cross_section_area_m2 / t)
    }
}

/// A beam lumped into n rigid segments in a rapier multibody. Frames: the
/// root frame on the body the beam is clamped to has x along the beam and z
/// the bending axis; segment j's frame sits at its root, x along it; joint
/// j (at the root of segment j) turns about z. Springs and dampers are
/// rapier's implicit joint springs and damping: backward Euler, which damps
/// the high, stiff lumped modes (≈ 5500 rad/s at n = 16 for a 1 m strip)
/// that an explicit spring at 1 ms could not carry, at the price of a
/// numerical damping ratio ≈ ωh/2 on each mode.
pub(super) struct LumpedBeam {
    params: BeamParams,
    root: RigidBodyHandle,
    root_frame: Iso,
    segments: Vec<RigidBodyHandle>,
    joints: Vec<Dof>,
}

impl LumpedBeam {
    /// Clamps a beam of `n` segments to `root` at `root_frame`, with
    /// `tip` (mass properties in a frame at the beam's tip, x along it)
    /// fixed to its end. Call before [`Sim::finish`].
    pub fn new(
        sim: &mut Sim,
        root: RigidBodyHandle,
        root_frame: Iso,
        params: &BeamParams,
        n: usize,
        tip: MassProperties,
    ) -> Self {
        let l = params.length_m / n as f64;
        let to_next = Iso::from_translation(Vector::new(l, 0.0, 0.0));
        let mut segments = Vec::with_capacity(n);
        let mut joints = Vec::with_capacity(n);
        let (mut parent, mut frame) = (root, root_frame);
        for j in 0..n {
            let mut mprops = params.segment_mass_properties(n);
            if j == n - 1 {
                mprops += tip.transform_by(&to_next);
            }
            let segment = sim.body(mprops);
            joints.push(sim.revolute(parent, segment, frame, Iso::IDENTITY));
            segments.push(segment);
            (parent, frame) = (segment, to_next);
        }
        LumpedBeam {
            params: params.clone(),
            root,
            root_frame,
            segments,
            joints,
        }
    }

    /// Sets the joint springs and dampers; call after [`Sim::finish`].
    pub fn configure(&self, sim: &mut Sim) {
        let n = self.joints.len();
        for (j, &dof) in self.joints.iter().enumerate() {
            sim.set_spring(dof, self.params.joint_stiffness_nm_per_rad(n, j));
            sim.set_damping(dof, self.params.joint_damping_nms_per_rad(n, j));
        }
    }

    /// The last segment and the tip frame in it (x along the beam).
    pub fn tip(&self) -> (RigidBodyHandle, Iso) {
        let l = self.params.length_m / self.segments.len() as f64;
        (
            self.segments[self.segments.len() - 1],
            Iso::from_translation(Vector::new(l, 0.0, 0.0)),
        )
    }

    /// The segments, root first.
    pub fn segments(&self) -> &[RigidBodyHandle] {
        &self.segments
    }

    /// The beam's parameters.
    pub fn params(&self) -> &BeamParams {
        &self.params
    }

    /// Tip deflection w(L): the tip's displacement along y of the root
    /// frame, across the beam and the bending axis (m).
    pub fn tip_deflection(&self, sim: &Sim) -> f64 {
        let (segment, at) = self.tip();
        let tip = (sim.pose(segment) * at).translation;
        (sim.pose(self.root) * self.root_frame)
            .inverse_transform_point(tip)
            .y
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::rapier::testing::{frequency_rad_s, strip};

    /// First natural frequency of the `n`-segment cantilever, from the zero
    /// crossings of its tip after a release from the static shape under a
    /// tip force (mostly the first mode; the implicit springs damp the
    /// rest within a few of their periods).
    fn lumped_first_mode_rad_s(params: &BeamParams, n: usize) -> f64 {
        let mut sim = Sim::new([0.0; 3]);
        let clamp = sim.fixed();
        let beam = LumpedBeam::new(
            &mut sim,
            clamp,
            Iso::IDENTITY,
            params,
            n,
            MassProperties::default(),
        );
        sim.finish();
        beam.configure(&mut sim);
        // Slope of the tip-loaded cantilever, θ(x) = P x (2L − x) / (2EI),
        // scaled to a 1 cm tip deflection; segment j takes the slope at its
        // middle, joint j the difference to the segment before.
        let big_l = params.length_m;
        let slope = |x: f64| 0.01 * 1.5 * x * (2.0 * big_l - x) / big_l.powi(3);
        let l = big_l / n as f64;
        for (j, &dof) in beam.joints.iter().enumerate() {
            let before = if j == 0 {
                0.0
            } else {
                slope((j as f64 - 0.5) * l)
            };
            sim.displace(dof, slope((j as f64 + 0.5) * l) - before);
        }
        sim.update_kinematics();
        let h = 1e-3;
        let tip: Vec<f64> = (0..2000)
            .map(|_| {
                sim.step(h).unwrap();
                beam.tip_deflection(&sim)
            })
            .collect();
        frequency_rad_s(&tip, h)
    }

    #[test]
    fn lumped_cantilever_converges_to_euler_bernoulli() {
        let params = strip(0.0);
        let exact = params.cantilever_first_mode_rad_s();
        let errors: Vec<f64> = [4, 8, 16]
            .iter()
            .map(|&n| lumped_first_mode_rad_s(&params, n) / exact - 1.0)
            .collect();
        assert!(
            errors[0].abs() > errors[1].abs() && errors[1].abs() > errors[2].abs(),
            "relative errors at n = 4, 8, 16 do not shrink: {errors:?}"
        );
        assert!(
            errors[2].abs() < 0.01,
            "relative error at n = 16: {}",
            errors[2]
        );
    }

    #[test]
    fn static_tip_compliance_is_second_order_in_the_segment_count() {
        // Under a held tip force P the lumped tip deflects by
        // P L³/(3EI) · (1 + 1/(2n²)), exactly (see joint_stiffness_nm_per_rad).
        let params = strip(1.0);
        let n = 8;
        let force = 0.5;
        let mut sim = Sim::new([0.0; 3]);
        let clamp = sim.fixed();
        let beam = LumpedBeam::new(
            &mut sim,
            clamp,
            Iso::IDENTITY,
            &params,
            n,
            MassProperties::default(),
        );
        sim.finish();
        beam.configure(&mut sim);
        let (segment, at) = beam.tip();
        for _ in 0..5000 {
            let tip = (sim.pose(segment) * at).translation;
            sim.add_force_at(segment, Vector::new(0.0, force, 0.0), tip);
            sim.step(1e-3).unwrap();
        }
        let ei = params.youngs_modulus_pa * params.second_moment_of_area_m4;
        let small = force * params.length_m.powi(3) / (3.0 * ei) * (1.0 + 0.5 / (n * n) as f64);
        let w = beam.tip_deflection(&sim);
        // The force stays along y while the beam turns by ~w/L: a
        // geometrically nonlinear correction of order (w/L)².
        assert!(
            (w - small).abs() / small < 1e-3,
            "w = {w} m, small-deflection {small} m"
        );
    }
}

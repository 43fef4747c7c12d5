//! The description of a serial robot arm with flexible joints: what every
//! plant (analytic or rapier), every model-based controller and the planner
//! build their own representation from.
//!
//! Kinematics by standard (distal) Denavit–Hartenberg parameters: frame i
//! sits at the far end of link i, and the transform from frame i−1 to
//! frame i is Rot_z(θ_i + offset_i) · Trans_z(d_i) · Trans_x(a_i) · Rot_x(α_i)
//! (every joint revolute about the z axis of frame i−1). Inertia of link i is
//! given in frame i about the link's centre of mass.

use serde::{Deserialize, Serialize};

pub mod presets;

/// Standard Denavit–Hartenberg parameters of one revolute joint and link.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Dh {
    /// Link length a_i along x_i (m).
    pub a_m: f64,
    /// Link twist α_i about x_i (rad).
    pub alpha_rad: f64,
    /// Link offset d_i along z_{i−1} (m).
    pub d_m: f64,
    /// Joint angle offset added to q_i (rad).
    #[serde(default)]
    pub theta_offset_rad: f64,
}

/// Mass properties of one link.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkInertia {
    /// Mass (kg).
    pub mass_kg: f64,
    /// Centre of mass in frame i (m).
    pub com_m: [f64; 3],
    /// Inertia tensor about the centre of mass, in frame i's axes (kg·m²):
    /// [Ixx, Iyy, Izz, Ixy, Ixz, Iyz].
    pub inertia_kgm2: [f64; 6],
}

impl LinkInertia {
    /// This link with a point mass `mass_kg` at `at_m` (its frame): the
    /// centre of mass moves to the combined one and both inertias are
    /// shifted to it (parallel axes, I + m(|d|²·1 − d dᵀ)).
    pub fn with_point_mass(&self, mass_kg: f64, at_m: [f64; 3]) -> LinkInertia {
        let total = self.mass_kg + mass_kg;
        let com: [f64; 3] =
            std::array::from_fn(|k| (self.mass_kg * self.com_m[k] + mass_kg * at_m[k]) / total);
        let shift = |m: f64, p: [f64; 3]| {
            let d: [f64; 3] = std::array::from_fn(|k| p[k] - com[k]);
            let d2 = d.iter().map(|x| x * x).sum::<f64>();
            [
                m * (d2 - d[0] * d[0]),
                m * (d2 - d[1] * d[1]),
                m * (d2 - d[2] * d[2]),
                -m * d[0] * d[1],
                -m * d[0] * d[2],
                -m * d[1] * d[2],
            ]
        };
        let (a, b) = (shift(self.mass_kg, self.com_m), shift(mass_kg, at_m));
        LinkInertia {
            mass_kg: total,
            com_m: com,
            inertia_kgm2: std::array::from_fn(|k| self.inertia_kgm2[k] + a[k] + b[k]),
        }
    }
}

/// The flexible transmission of one joint (Spong's model): a rotor of
/// inertia J (reflected to the link side) coupled to the link by a
/// torsional spring K and damper D; friction acts on the rotor.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Drive {
    /// Rotor inertia J reflected to the link side (kg·m²).
    pub motor_inertia_kgm2: f64,
    /// Joint stiffness K (N·m/rad).
    pub stiffness_nm_per_rad: f64,
    /// Joint damping D (N·m·s/rad).
    #[serde(default)]
    pub damping_nms_per_rad: f64,
    /// Viscous friction on the rotor (N·m·s/rad).
    #[serde(default)]
    pub viscous_friction_nms_per_rad: f64,
    /// Coulomb friction on the rotor (N·m).
    #[serde(default)]
    pub coulomb_friction_nm: f64,
}

/// One joint of the arm: its kinematics, the link it moves, its drive.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Joint {
    /// Denavit–Hartenberg parameters.
    pub dh: Dh,
    /// The link distal to the joint.
    pub link: LinkInertia,
    /// The flexible transmission driving it.
    pub drive: Drive,
}

/// A serial arm of revolute, flexible joints.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Robot {
    /// The robot's name and where its numbers come from.
    pub name: String,
    /// Joints from the base outwards.
    pub joints: Vec<Joint>,
    /// Gravity in the base frame (m/s²), e.g. [0, 0, −9.81].
    pub gravity_mps2: [f64; 3],
}

impl Robot {
    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.joints.len()
    }
}

//! Forward kinematics and the geometric Jacobian from standard DH parameters.

use nalgebra::{Matrix3, Matrix6xX, Vector3};

use super::products::{product, times};
use super::{Scalar, Workspace, vector};
use crate::robot::{Dh, Robot};

/// A rigid transform: the pose of a frame in an outer frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame<D: Scalar> {
    /// The frame's axes in the outer frame (columns x, y, z).
    pub rotation: Matrix3<D>,
    /// The frame's origin in the outer frame (m).
    pub position: Vector3<D>,
}

impl<D: Scalar> Frame<D> {
    /// The outer frame itself.
    pub fn identity() -> Self {
        Frame {
            rotation: Matrix3::identity(),
            position: Vector3::zeros(),
        }
    }

    /// The pose of `inner`, given in this frame, in the outer frame:
    /// (R₁, p₁)·(R₂, p₂) = (R₁R₂, p₁ + R₁p₂).
    pub fn compose(&self, inner: &Frame<D>) -> Frame<D> {
        Frame {
            rotation: product(&self.rotation, &inner.rotation),
            position: self.transform_point(&inner.position),
        }
    }

    /// [`Frame::compose`] with a joint's transform.
    pub(super) fn then(&self, joint: &JointTransform<D>) -> Frame<D> {
        Frame {
            rotation: joint.rotation.after(&self.rotation),
            position: self.transform_point(&joint.position),
        }
    }

    /// A point given in this frame, in the outer frame: R p + o.
    pub fn transform_point(&self, p: &Vector3<D>) -> Vector3<D> {
        times(&self.rotation, p) + self.position
    }
}

/// The transform ^{i−1}T_i of one joint at angle q by standard DH (Spong,
/// Hutchinson, Vidyasagar 2006, eq. 3.10):
/// Rot_z(q + offset)·Trans_z(d)·Trans_x(a)·Rot_x(α), i.e.
///
/// ```text
/// R = [cθ  −sθ cα   sθ sα]      p = [a cθ]
///     [sθ   cθ cα  −cθ sα]          [a sθ]
///     [0     sα      cα  ]          [d   ]
/// ```
pub fn dh_transform<D: Scalar>(dh: &Dh, q: D) -> Frame<D> {
    DhGeometry::new(dh).transform(q).frame()
}

/// A joint's DH parameters with sin α and cos α worked out once: what
/// [`dh_transform`] needs beside the angle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct DhGeometry {
    pub(super) a_m: f64,
    pub(super) d_m: f64,
    pub(super) theta_offset_rad: f64,
    pub(super) sin_alpha: f64,
    pub(super) cos_alpha: f64,
}

impl DhGeometry {
    pub(super) fn new(dh: &Dh) -> Self {
        let (sin_alpha, cos_alpha) = dh.alpha_rad.sin_cos();
        DhGeometry {
            a_m: dh.a_m,
            d_m: dh.d_m,
            theta_offset_rad: dh.theta_offset_rad,
            sin_alpha,
            cos_alpha,
        }
    }

    /// ^{i−1}T_i at angle q, as [`dh_transform`] documents it.
    pub(super) fn transform<D: Scalar>(&self, q: D) -> JointTransform<D> {
        let (s, c) = (q + self.theta_offset_rad).sin_cos();
        JointTransform {
            rotation: JointRotation {
                c,
                s,
                sin_alpha: self.sin_alpha,
                cos_alpha: self.cos_alpha,
            },
            position: Vector3::new(c * self.a_m, s * self.a_m, D::from(self.d_m)),
        }
    }
}

/// A joint's transform ^{i−1}T_i: its rotation in the DH form and the
/// origin o_i in frame i−1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct JointTransform<D: Scalar> {
    pub(super) rotation: JointRotation<D>,
    pub(super) position: Vector3<D>,
}

impl<D: Scalar> JointTransform<D> {
    /// The transform as a [`Frame`].
    pub(super) fn frame(&self) -> Frame<D> {
        Frame {
            rotation: self.rotation.matrix(),
            position: self.position,
        }
    }
}

/// A joint's rotation ^{i−1}R_i = Rot_z(θ)·Rot_x(α) by cos θ, sin θ (of
/// the joint's scalar) and sin α, cos α (constants):
///
/// ```text
/// R = [cθ  −sθ cα   sθ sα]
///     [sθ   cθ cα  −cθ sα]
///     [0     sα      cα  ]
/// ```
///
/// Its products are written for that form: R v and Rᵀ v take four products
/// of the scalar and four scalings by a constant, where a 3 × 3 matrix of
/// dual numbers takes nine products.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct JointRotation<D: Scalar> {
    c: D,
    s: D,
    sin_alpha: f64,
    cos_alpha: f64,
}

impl<D: Scalar> JointRotation<D> {
    /// R as a matrix.
    pub(super) fn matrix(&self) -> Matrix3<D> {
        let (c, s, sa, ca) = (self.c, self.s, self.sin_alpha, self.cos_alpha);
        Matrix3::new(
            c,
            -s * ca,
            s * sa,
            s,
            c * ca,
            -c * sa,
            D::from(0.0),
            D::from(sa),
            D::from(ca),
        )
    }

    /// R v = (c v₀ − s y, s v₀ + c y, sα v₁ + cα v₂), y = cα v₁ − sα v₂.
    pub(super) fn times(&self, v: &Vector3<D>) -> Vector3<D> {
        let (c, s, sa, ca) = (self.c, self.s, self.sin_alpha, self.cos_alpha);
        let y = v.y * ca - v.z * sa;
        Vector3::new(c * v.x - s * y, s * v.x + c * y, v.y * sa + v.z * ca)
    }

    /// Rᵀ v = (c v₀ + s v₁, cα w + sα v₂, cα v₂ − sα w), w = c v₁ − s v₀.
    pub(super) fn transpose_times(&self, v: &Vector3<D>) -> Vector3<D> {
        let (c, s, sa, ca) = (self.c, self.s, self.sin_alpha, self.cos_alpha);
        let w = c * v.y - s * v.x;
        Vector3::new(c * v.x + s * v.y, w * ca + v.z * sa, v.z * ca - w * sa)
    }

    /// A R for a matrix A, column by column: A R = [c a₀ + s a₁,
    /// cα u + sα a₂, cα a₂ − sα u] with u = c a₁ − s a₀ (a_k A's columns).
    pub(super) fn after(&self, a: &Matrix3<D>) -> Matrix3<D> {
        let (c, s, sa, ca) = (self.c, self.s, self.sin_alpha, self.cos_alpha);
        let (a0, a1, a2) = (a.column(0), a.column(1), a.column(2));
        let first = Vector3::from_fn(|r, _| c * a0[r] + s * a1[r]);
        let u = Vector3::from_fn(|r, _| c * a1[r] - s * a0[r]);
        let second = Vector3::from_fn(|r, _| u[r] * ca + a2[r] * sa);
        let third = Vector3::from_fn(|r, _| a2[r] * ca - u[r] * sa);
        Matrix3::from_columns(&[first, second, third])
    }
}

/// The pose of every link frame 1…n in the base frame:
/// ^0T_i = ^0T_1 ·…· ^{i−1}T_i.
///
/// # Panics
/// If `q` does not have one angle per joint.
pub fn link_frames<D: Scalar>(robot: &Robot, q: &[D]) -> Vec<Frame<D>> {
    super::workspace::cached(robot, |w: &mut Workspace<D>| w.link_frames(q).to_vec())
}

/// The tool-centre point in the base frame (m): the point `tool_m` given in
/// the last link frame (zero for the flange itself).
pub fn tcp_position<D: Scalar>(robot: &Robot, q: &[D], tool_m: &[f64; 3]) -> Vector3<D> {
    tool_point(&link_frames(robot, q), tool_m)
}

/// The point `tool_m` of the last of the link `frames` ([`link_frames`]),
/// in the base frame (m).
pub fn tool_point<D: Scalar>(frames: &[Frame<D>], tool_m: &[f64; 3]) -> Vector3<D> {
    flange(frames).transform_point(&vector(tool_m))
}

/// The geometric Jacobian of the tool-centre point, 6 × n, rows
/// [linear velocity (m/s); angular velocity (rad/s)] in the base frame: for
/// revolute joint i about z_{i−1} through o_{i−1} its column is
/// [z_{i−1} × (p − o_{i−1}); z_{i−1}] (Spong, Hutchinson, Vidyasagar 2006,
/// eq. 4.64), so that [v; ω] = J(q) q̇.
///
/// # Panics
/// If `q` does not have one angle per joint.
pub fn tcp_jacobian<D: Scalar>(robot: &Robot, q: &[D], tool_m: &[f64; 3]) -> Matrix6xX<D> {
    tool_jacobian(&link_frames(robot, q), tool_m)
}

/// [`tcp_jacobian`] from the link `frames` ([`link_frames`]).
pub fn tool_jacobian<D: Scalar>(frames: &[Frame<D>], tool_m: &[f64; 3]) -> Matrix6xX<D> {
    let p = tool_point(frames, tool_m);
    let mut jacobian = Matrix6xX::zeros(frames.len());
    for i in 0..frames.len() {
        let (z, o) = joint_axis(frames, i);
        jacobian
            .fixed_view_mut::<3, 1>(0, i)
            .copy_from(&z.cross(&(p - o)));
        jacobian.fixed_view_mut::<3, 1>(3, i).copy_from(&z);
    }
    jacobian
}

/// The axis z_{i−1} and a point o_{i−1} on it of joint i (0-based: the
/// base frame's z for the first joint), from the link frames.
#[inline]
pub(super) fn joint_axis<D: Scalar>(frames: &[Frame<D>], i: usize) -> (Vector3<D>, Vector3<D>) {
    match i.checked_sub(1) {
        Some(k) => (
            frames[k].rotation.column(2).into_owned(),
            frames[k].position,
        ),
        None => (Vector3::z(), Vector3::zeros()),
    }
}

/// The last of the link frames (the base frame for an arm of no joint).
fn flange<D: Scalar>(frames: &[Frame<D>]) -> Frame<D> {
    frames.last().copied().unwrap_or_else(Frame::identity)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::testing::Lcg;
    use crate::robot::presets;
    use nalgebra::SVector;
    use num_dual::{DualSVec64, jacobian};
    use std::f64::consts::FRAC_PI_2;

    /// A joint rotation's written-out products are those of its matrix,
    /// within rounding, for every twist of the bundled robots and more.
    #[test]
    fn a_joint_rotation_multiplies_as_its_matrix() {
        let mut rng = Lcg(3);
        for alpha in [0.0, FRAC_PI_2, -FRAC_PI_2, 0.7, -2.9] {
            let dh = Dh {
                a_m: 0.3,
                alpha_rad: alpha,
                d_m: 0.1,
                theta_offset_rad: 0.2,
            };
            for _ in 0..20 {
                let joint = DhGeometry::new(&dh).transform(rng.uniform(-3.0, 3.0));
                let matrix = joint.rotation.matrix();
                let v = Vector3::from_vec(rng.vector(3, -2.0, 2.0));
                let a = Matrix3::from_vec(rng.vector(9, -2.0, 2.0));
                assert!((joint.rotation.times(&v) - matrix * v).norm() < 1e-14);
                assert!((joint.rotation.transpose_times(&v) - matrix.tr_mul(&v)).norm() < 1e-14);
                assert!((joint.rotation.after(&a) - a * matrix).norm() < 1e-14);
            }
        }
    }

    #[test]
    fn planar_arm_tip_is_the_sum_of_its_links() {
        // Two links in the base x-y plane: p = (l₁c₁ + l₂c₁₂, l₁s₁ + l₂s₁₂).
        let robot = presets::planar_2link();
        let (l1, l2) = (robot.joints[0].dh.a_m, robot.joints[1].dh.a_m);
        let q = [0.3f64, -1.1];
        let p = tcp_position(&robot, &q, &[0.0; 3]);
        let expected = [
            l1 * q[0].cos() + l2 * (q[0] + q[1]).cos(),
            l1 * q[0].sin() + l2 * (q[0] + q[1]).sin(),
            0.0,
        ];
        for k in 0..3 {
            assert!((p[k] - expected[k]).abs() < 1e-15, "{p:?} vs {expected:?}");
        }
    }

    #[test]
    fn ur16e_at_zero_is_stretched_along_minus_x() {
        // UR's DH at q = 0: the arm lies along −x (a₂ + a₃), the flange at
        // y = −(d₄ + d₆), z = d₁ − d₅ (UR's DH diagram).
        let robot = presets::ur16e();
        let p = tcp_position(&robot, &[0.0f64; 6], &[0.0; 3]);
        let expected = [-0.4784 - 0.36, -(0.17415 + 0.11655), 0.1807 - 0.11985];
        for k in 0..3 {
            assert!((p[k] - expected[k]).abs() < 1e-12, "{p:?} vs {expected:?}");
        }
    }

    #[test]
    fn jacobian_is_the_derivative_of_forward_kinematics() {
        // Linear rows: ∂p/∂q by dual numbers (exact). Angular rows: ω from
        // Ṙ Rᵀ for a unit rate of each joint, by central differences.
        let robot = presets::ur16e();
        let tool = [0.01, -0.02, 0.15];
        let mut rng = Lcg(11);
        for _ in 0..20 {
            let q = rng.vector(6, -3.0, 3.0);
            let j = tcp_jacobian(&robot, &q, &tool);
            let (_, dp) = jacobian(
                |x: SVector<DualSVec64<6>, 6>| tcp_position(&robot, x.as_slice(), &tool),
                &SVector::<f64, 6>::from_column_slice(&q),
            );
            let linear = j.fixed_rows::<3>(0).into_owned();
            assert!((linear - dp).abs().max() < 1e-13, "linear rows differ");
            let h = 1e-6;
            let rotation = |q: &[f64]| link_frames(&robot, q).last().unwrap().rotation;
            for i in 0..6 {
                let (mut plus, mut minus) = (q.clone(), q.clone());
                plus[i] += h;
                minus[i] -= h;
                let r_dot = (rotation(&plus) - rotation(&minus)) / (2.0 * h);
                let w = r_dot * rotation(&q).transpose();
                let omega = Vector3::new(w[(2, 1)], w[(0, 2)], w[(1, 0)]);
                let column = j.fixed_view::<3, 1>(3, i).into_owned();
                assert!((column - omega).abs().max() < 1e-8, "angular column {i}");
            }
        }
    }
}

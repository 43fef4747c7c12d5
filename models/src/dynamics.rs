//! Rigid-body dynamics of a serial arm of revolute joints, from its
//! [`Robot`] description (standard DH, link inertia in
//! frame i about the centre of mass).
//!
//! Every function is generic over the scalar `D:` [`Scalar`], which is
//! `f64` itself or any of num-dual's `Copy` dual numbers (`Dual64`,
//! `DualSVec64<N>`, nested `Dual<Dual64>` …), so that exact derivatives of
//! kinematics and dynamics come out of the same code (the planner's torque
//! constraints, the tests' Lagrangian). The robot's numbers stay `f64` and
//! enter the computation as constants.
//!
//! - [`link_frames`], [`tcp_position`], [`tcp_jacobian`]: forward kinematics
//!   and the geometric Jacobian.
//! - [`inverse_dynamics`]: recursive Newton–Euler, τ = M(q)q̈ + C(q,q̇)q̇ + g(q);
//!   [`coriolis_torque`] and [`gravity_torque`] are its two halves;
//!   [`tcp_acceleration`] is its
//!   outward pass carried to the tool.
//! - [`mass_matrix`]: M(q) by composite rigid bodies; [`forward_dynamics`]
//!   solves for q̈ by Cholesky.
//! - [`kinetic_energy`], [`potential_energy`]: the Lagrangian's two terms.
//! - [`Workspace`]: the same computations on buffers kept from call to call
//!   (no allocation), with [`Workspace::forward_dynamics`] taking the link
//!   frames once for both the bias torques and M(q): what a simulation
//!   evaluating the dynamics at every step uses.
//!
//! The joint-space model is M(q)q̈ + C(q,q̇)q̇ + g(q) = τ (Spong, Hutchinson,
//! Vidyasagar, *Robot Modeling and Control*, 2006, eq. 7.61).

mod energy;
mod kinematics;
mod mass_matrix;
mod newton_euler;
mod products;
mod workspace;

pub use energy::{kinetic_energy, potential_energy};
pub use kinematics::{
    Frame, dh_transform, link_frames, tcp_jacobian, tcp_position, tool_jacobian, tool_point,
};
pub use mass_matrix::{forward_dynamics, mass_matrix};
pub use newton_euler::{Axes, coriolis_torque, gravity_torque, inverse_dynamics, tcp_acceleration};
pub use workspace::Workspace;

use nalgebra::{Matrix3, Vector3};
use num_dual::DualNum;

use crate::robot::{LinkInertia, Robot};

/// The scalar the dynamics computes in: `f64` or a `Copy` dual number of
/// num-dual 0.15 over `f64` (there `DualNum` has no type parameter; its
/// primitive is the associated type `Primitive`).
pub trait Scalar: DualNum<Primitive = f64> + Copy + 'static {}

impl<T: DualNum<Primitive = f64> + Copy + 'static> Scalar for T {}

/// A vector of robot constants in the scalar `D`.
fn vector<D: Scalar>(v: &[f64; 3]) -> Vector3<D> {
    Vector3::new(D::from(v[0]), D::from(v[1]), D::from(v[2]))
}

/// The link's inertia tensor about its centre of mass, in frame i's axes,
/// from [Ixx, Iyy, Izz, Ixy, Ixz, Iyz] (tensor elements, as URDF gives them).
fn inertia_tensor<D: Scalar>(link: &LinkInertia) -> Matrix3<D> {
    let [xx, yy, zz, xy, xz, yz] = link.inertia_kgm2.map(D::from);
    Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz)
}

/// Panics unless every joint-space vector has one entry per joint: a wrong
/// length is a programming error of the caller.
fn check_dof<D>(robot: &Robot, vectors: &[&[D]]) {
    check_lengths(robot.dof(), vectors);
}

/// Panics unless every vector has `dof` entries.
fn check_lengths<D>(dof: usize, vectors: &[&[D]]) {
    for v in vectors {
        assert_eq!(
            v.len(),
            dof,
            "joint-space vector of length {} for a robot of {} joints",
            v.len(),
            dof
        );
    }
}

/// What the tests of this module share: seeded random states and an
/// independent Lagrangian formulation of the same dynamics.
#[cfg(test)]
pub(crate) mod testing {
    use super::*;
    use nalgebra::DMatrix;
    use num_dual::Dual;

    /// A tiny portable LCG (Knuth's MMIX constants), uniform in [lo, hi).
    pub(crate) struct Lcg(pub u64);

    impl Lcg {
        pub(crate) fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            lo + (hi - lo) * ((self.0 >> 11) as f64 / (1u64 << 53) as f64)
        }

        pub(crate) fn vector(&mut self, n: usize, lo: f64, hi: f64) -> Vec<f64> {
            (0..n).map(|_| self.uniform(lo, hi)).collect()
        }
    }

    /// Kinetic energy from forward kinematics alone, without the recursions
    /// under test: each link's centre-of-mass velocity and angular velocity
    /// are the time derivatives of its FK pose along q(t) = q + t·q̇, taken
    /// exactly with a dual number ([ω]× = Ṙ Rᵀ), and
    /// T = Σ ½ m vᵀv + ½ ωᵀ (R I Rᵀ) ω.
    pub(crate) fn kinetic_energy_from_fk<D: Scalar>(robot: &Robot, q: &[D], qd: &[D]) -> D {
        let moving: Vec<Dual<D>> = q.iter().zip(qd).map(|(&q, &v)| Dual::new(q, v)).collect();
        let frames = link_frames(robot, &moving);
        let mut t = D::from(0.0);
        for (frame, joint) in frames.iter().zip(&robot.joints) {
            let c = frame.transform_point(&vector(&joint.link.com_m));
            let v = c.map(|x| x.eps);
            let r = frame.rotation.map(|x| x.re);
            let w = frame.rotation.map(|x| x.eps) * r.transpose();
            let omega = Vector3::new(w[(2, 1)], w[(0, 2)], w[(1, 0)]);
            let inertia = r * inertia_tensor::<D>(&joint.link) * r.transpose();
            let m = D::from(joint.link.mass_kg);
            t += (v.dot(&v) * m + omega.dot(&(inertia * omega))) * 0.5;
        }
        t
    }

    /// M(q) from the kinetic energy, T being quadratic in q̇:
    /// M_ii = 2T(e_i), M_ij = T(e_i + e_j) − T(e_i) − T(e_j).
    pub(crate) fn mass_matrix_from_energy<D: Scalar>(robot: &Robot, q: &[D]) -> DMatrix<D> {
        let n = robot.dof();
        let t = |i: usize, j: usize| {
            let mut v = vec![D::from(0.0); n];
            v[i] += 1.0;
            v[j] += 1.0;
            kinetic_energy_from_fk(robot, q, &v)
        };
        let diagonal: Vec<D> = (0..n).map(|i| t(i, i) * 0.25).collect();
        DMatrix::from_fn(n, n, |i, j| {
            if i == j {
                diagonal[i] * 2.0
            } else {
                t(i, j) - diagonal[i] - diagonal[j]
            }
        })
    }

    /// τ from Lagrange's equations, d/dt ∂L/∂q̇ − ∂L/∂q = τ with L = T − V:
    /// τ = M q̈ + Ṁ q̇ − ∂T/∂q + ∂V/∂q, every derivative exact by dual
    /// numbers (Ṁ = dM/dt along q̇).
    pub(crate) fn torque_from_lagrangian(
        robot: &Robot,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
    ) -> Vec<f64> {
        let n = robot.dof();
        let along = |dir: &[f64]| -> Vec<Dual<f64>> {
            q.iter().zip(dir).map(|(&q, &d)| Dual::new(q, d)).collect()
        };
        let m = mass_matrix_from_energy(robot, q);
        let m_dot = mass_matrix_from_energy(robot, &along(qd)).map(|x| x.eps);
        let qd_v = nalgebra::DVector::from_column_slice(qd);
        let qdd_v = nalgebra::DVector::from_column_slice(qdd);
        let inertial = m * qdd_v + m_dot * &qd_v;
        let qd_dual: Vec<Dual<f64>> = qd.iter().map(|&v| Dual::from_re(v)).collect();
        (0..n)
            .map(|k| {
                let mut e = vec![0.0; n];
                e[k] = 1.0;
                let dt_dq = kinetic_energy_from_fk(robot, &along(&e), &qd_dual).eps;
                let dv_dq = potential_energy(robot, &along(&e)).eps;
                inertial[k] - dt_dq + dv_dq
            })
            .collect()
    }

    /// max |a − b| / max(1, max |b|).
    pub(crate) fn relative_error(a: &[f64], b: &[f64]) -> f64 {
        let scale = b.iter().fold(1.0f64, |s, x| s.max(x.abs()));
        a.iter()
            .zip(b)
            .fold(0.0f64, |e, (x, y)| e.max((x - y).abs()))
            / scale
    }
}

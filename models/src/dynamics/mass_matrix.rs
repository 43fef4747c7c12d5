//! The joint-space mass matrix and forward dynamics.

use nalgebra::{DMatrix, Matrix3, Vector3};

use super::kinematics::joint_axis;
use super::{Scalar, Workspace, check_lengths};
use crate::robot::Robot;

/// The joint-space mass matrix M(q) (kg·m²), symmetric positive definite
/// for an arm of massive links, by composite rigid bodies (Walker and Orin,
/// "Efficient dynamic computer simulation of robotic mechanisms", ASME
/// JDSMC 1982, method 3; Featherstone, *Rigid Body Dynamics Algorithms*,
/// 2008, §6.2).
///
/// Column i is the generalized momentum of the arm when only joint i turns,
/// at unit rate: then links i…n move as one body C_i with angular velocity
/// z_{i−1} and, at the base origin, velocity s_{i−1} = o_{i−1} × z_{i−1}
/// ((z, s) the joint's Plücker axis). Its linear momentum is
/// L = z_{i−1} × Σm p + Σm·s_{i−1} and its angular momentum about the
/// origin H = J z_{i−1} + Σm p × s_{i−1}, J = Σ (I_k + m_k(|p_k|²·1 −
/// p_k p_kᵀ)) the inertia of C_i about the origin (I_k in base axes, p_k
/// the centres of mass; running sums Σm, Σm p, J from the last link in),
/// and M_ji = z_{j−1}·H + s_{j−1}·L for j ≤ i, the power of that momentum
/// along joint j. No division by a composite mass, so massless links are
/// allowed.
///
/// # Panics
/// If `q` does not have one angle per joint.
pub fn mass_matrix<D: Scalar>(robot: &Robot, q: &[D]) -> DMatrix<D> {
    let mut workspace = Workspace::new(robot);
    workspace.mass_matrix(q);
    workspace.mass
}

/// Forward dynamics of the rigid arm, q̈ = M(q)⁻¹ (τ − C(q,q̇)q̇ − g(q)), by a
/// Cholesky factorization M = L D Lᵀ (Spong, Hutchinson, Vidyasagar 2006,
/// eq. 7.61 solved for q̈). `None` if M(q) is not positive definite (an arm
/// with a joint that moves no mass).
///
/// # Panics
/// If a vector does not have one entry per joint.
pub fn forward_dynamics<D: Scalar>(robot: &Robot, q: &[D], qd: &[D], tau: &[D]) -> Option<Vec<D>> {
    let mut qdd = vec![D::from(0.0); q.len()];
    Workspace::new(robot)
        .forward_dynamics(q, qd, tau, &mut qdd)
        .then_some(qdd)
}

impl<D: Scalar> Workspace<D> {
    /// [`mass_matrix`] at `q`.
    ///
    /// # Panics
    /// If `q` does not have one angle per joint.
    pub fn mass_matrix(&mut self, q: &[D]) -> &DMatrix<D> {
        self.set_configuration(q, true);
        self.composite_inertia();
        self.mass.fill_lower_triangle_with_upper_triangle();
        &self.mass
    }

    /// [`forward_dynamics`] into `qdd`, under the robot's gravity: one sine
    /// and cosine per joint for both the bias torques C(q,q̇)q̇ + g(q)
    /// (Newton–Euler with q̈ = 0, in the joint transforms) and M(q) (in the
    /// link frames composed from them), M then factorized in place.
    /// `false`, `qdd` unspecified, if M(q) is not positive definite.
    ///
    /// # Panics
    /// If a vector does not have one entry per joint.
    #[must_use]
    pub fn forward_dynamics(&mut self, q: &[D], qd: &[D], tau: &[D], qdd: &mut [D]) -> bool {
        check_lengths(self.dof(), &[qd, tau, qdd]);
        self.set_configuration(q, true);
        let gravity = self.gravity_mps2;
        self.newton_euler(qd, None, &gravity, qdd);
        for (a, &t) in qdd.iter_mut().zip(tau) {
            *a = t - *a;
        }
        self.composite_inertia();
        if !cholesky_in_place(&mut self.mass) {
            return false;
        }
        cholesky_solve(&self.mass, qdd);
        true
    }

    /// The upper triangle of M(q) into `self.mass`, from the link frames of
    /// the last [`Workspace::set_configuration`], by the composite bodies of
    /// [`mass_matrix`].
    fn composite_inertia(&mut self) {
        let n = self.dof();
        let frames = &self.frames;
        for (j, axis) in self.axes.iter_mut().enumerate() {
            let (z, o) = joint_axis(frames, j);
            *axis = (z, o.cross(&z));
        }
        let m = &mut self.mass;
        let mut mass = D::from(0.0);
        let mut first = Vector3::<D>::zeros();
        let mut inertia = Matrix3::<D>::zeros();
        for (i, (frame, joint)) in frames.iter().zip(&self.joints).enumerate().rev() {
            let p = frame.transform_point(&joint.com.map(D::from));
            let moment = p.map(|p| p * joint.mass);
            mass += joint.mass;
            first += moment;
            // R I Rᵀ + m(|p|²·1 − p pᵀ), symmetric: the upper triangle.
            let turned = frame.rotation * joint.inertia.map(D::from);
            let spin = moment.dot(&p);
            for c in 0..3 {
                for r in 0..=c {
                    let mut e = turned.row(r).dot(&frame.rotation.row(c)) - moment[r] * p[c];
                    if r == c {
                        e += spin;
                    }
                    inertia[(r, c)] += e;
                }
            }
            let (z, s) = self.axes[i];
            let linear = z.cross(&first) + s * mass;
            let angular = symmetric_times(&inertia, &z) + first.cross(&s);
            let column = &mut m.as_mut_slice()[i * n..=i * n + i];
            for (mji, (zj, sj)) in column.iter_mut().zip(&self.axes) {
                *mji = zj.dot(&angular) + sj.dot(&linear);
            }
        }
    }
}

/// The Cholesky factorization M = L D Lᵀ in place (L unit lower
/// triangular, D diagonal; the square-root-free form of L Lᵀ, Golub and Van
/// Loan, *Matrix Computations*, 4th ed., 2013, §4.1.2): L_ji (j > i) into
/// the upper triangle of `m` at (i, j), so that each column of it is
/// contiguous in nalgebra's column-major storage, and 1/D_jj on the
/// diagonal; one division per row, here and in [`cholesky_solve`]. Reads
/// only the upper triangle of M; leaves the strict lower triangle as it
/// was. `false` if a pivot D_jj is not positive (M not positive definite,
/// or not finite).
fn cholesky_in_place<D: Scalar>(m: &mut DMatrix<D>) -> bool {
    let n = m.nrows();
    let data = m.as_mut_slice();
    for j in 0..n {
        let (left, right) = data.split_at_mut(j * n);
        // M_kj for k ≤ j, becoming L_jk and 1/D_jj.
        let column = &mut right[..=j];
        // a_i = L_ji D_ii = M_ji − Σ_{k<i} a_k L_ik.
        for i in 0..j {
            column[i] -= dot(&left[i * n..i * n + i], &column[..i]);
        }
        let mut pivot = column[j];
        for (i, a) in column[..j].iter_mut().enumerate() {
            let l = *a * left[i * n + i];
            pivot -= *a * l;
            *a = l;
        }
        // Not greater than 0, or not comparable (NaN): not positive definite.
        if pivot.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return false;
        }
        column[j] = pivot.recip();
    }
    true
}

/// Solves L D Lᵀ x = b in place (`b` becomes x), L and D as
/// [`cholesky_in_place`] leaves them in `ld`.
fn cholesky_solve<D: Scalar>(ld: &DMatrix<D>, b: &mut [D]) {
    let n = b.len();
    let data = ld.as_slice();
    // L y = b row by row, then D⁻¹ y.
    for i in 0..n {
        b[i] -= dot(&data[i * n..i * n + i], &b[..i]);
    }
    for (i, y) in b.iter_mut().enumerate() {
        *y *= data[i * n + i];
    }
    // Lᵀ x = D⁻¹ y, column by column from the last.
    for i in (0..n).rev() {
        let x = b[i];
        for (bk, &l) in b[..i].iter_mut().zip(&data[i * n..i * n + i]) {
            *bk -= l * x;
        }
    }
}

/// A z for A symmetric, of which only the upper triangle is read.
fn symmetric_times<D: Scalar>(a: &Matrix3<D>, z: &Vector3<D>) -> Vector3<D> {
    Vector3::new(
        a[(0, 0)] * z.x + a[(0, 1)] * z.y + a[(0, 2)] * z.z,
        a[(0, 1)] * z.x + a[(1, 1)] * z.y + a[(1, 2)] * z.z,
        a[(0, 2)] * z.x + a[(1, 2)] * z.y + a[(2, 2)] * z.z,
    )
}

/// Σ a_k b_k.
fn dot<D: Scalar>(a: &[D], b: &[D]) -> D {
    a.iter()
        .zip(b)
        .fold(D::from(0.0), |sum, (&x, &y)| sum + x * y)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::inverse_dynamics;
    use crate::dynamics::testing::{Lcg, mass_matrix_from_energy};
    use crate::robot::presets;

    #[test]
    fn mass_matrix_is_the_hessian_of_the_kinetic_energy() {
        // M from T = ½ q̇ᵀ M q̇ with T computed from FK velocities alone.
        for (seed, robot) in [
            presets::planar_2link(),
            presets::ur16e(),
            presets::wafer_robot(),
        ]
        .iter()
        .enumerate()
        {
            let mut rng = Lcg(seed as u64 + 20);
            for _ in 0..25 {
                let q = rng.vector(robot.dof(), -3.0, 3.0);
                let m = mass_matrix(robot, &q);
                let reference = mass_matrix_from_energy(robot, &q);
                let e = (&m - &reference).abs().max() / reference.abs().max();
                assert!(e < 1e-12, "{}: relative error {e:e}", robot.name);
                assert!(
                    m.clone().cholesky().is_some(),
                    "{}: M not positive definite",
                    robot.name
                );
            }
        }
    }

    #[test]
    fn forward_dynamics_inverts_inverse_dynamics() {
        let robot = presets::ur16e();
        let mut rng = Lcg(31);
        for _ in 0..25 {
            let q = rng.vector(6, -3.0, 3.0);
            let qd = rng.vector(6, -2.0, 2.0);
            let qdd = rng.vector(6, -5.0, 5.0);
            let tau = inverse_dynamics(&robot, &q, &qd, &qdd, &robot.gravity_mps2);
            let back = forward_dynamics(&robot, &q, &qd, &tau).unwrap();
            for (a, b) in back.iter().zip(&qdd) {
                assert!((a - b).abs() < 1e-9, "q̈ {back:?} vs {qdd:?}");
            }
        }
    }

    #[test]
    fn a_reused_workspace_gives_what_the_free_functions_give() {
        // One workspace through many states, the factorization in between
        // overwriting its M: every call depends on its arguments alone.
        let robot = presets::ur16e();
        let mut workspace = Workspace::new(&robot);
        let mut rng = Lcg(33);
        let (mut qdd, mut tau) = (vec![0.0; 6], vec![0.0; 6]);
        for _ in 0..25 {
            let q = rng.vector(6, -3.0, 3.0);
            let qd = rng.vector(6, -2.0, 2.0);
            let torque = rng.vector(6, -50.0, 50.0);
            assert!(workspace.forward_dynamics(&q, &qd, &torque, &mut qdd));
            assert_eq!(qdd, forward_dynamics(&robot, &q, &qd, &torque).unwrap());
            assert_eq!(*workspace.mass_matrix(&q), mass_matrix(&robot, &q));
            workspace.inverse_dynamics(&q, &qd, &qdd, &robot.gravity_mps2, &mut tau);
            assert_eq!(
                tau,
                inverse_dynamics(&robot, &q, &qd, &qdd, &robot.gravity_mps2)
            );
            assert_eq!(
                workspace.link_frames(&q),
                crate::dynamics::link_frames(&robot, &q)
            );
        }
    }

    #[test]
    fn the_in_place_factorization_solves_as_nalgebra_does() {
        // L D Lᵀ in place against nalgebra's Cholesky, on M(q) of every
        // preset.
        for (seed, robot) in [
            presets::planar_2link(),
            presets::ur16e(),
            presets::wafer_robot(),
        ]
        .iter()
        .enumerate()
        {
            let n = robot.dof();
            let mut rng = Lcg(seed as u64 + 50);
            for _ in 0..25 {
                let m = mass_matrix(robot, &rng.vector(n, -3.0, 3.0));
                let b = rng.vector(n, -10.0, 10.0);
                let expected = m
                    .clone()
                    .cholesky()
                    .unwrap()
                    .solve(&nalgebra::DVector::from_column_slice(&b));
                let mut factor = m.clone();
                assert!(cholesky_in_place(&mut factor));
                let mut x = b.clone();
                cholesky_solve(&factor, &mut x);
                let scale = expected.abs().max();
                for (a, e) in x.iter().zip(expected.iter()) {
                    assert!((a - e).abs() < 1e-12 * scale, "{x:?} vs {expected}");
                }
            }
        }
    }

    #[test]
    fn an_arm_with_a_joint_that_moves_no_mass_has_no_forward_dynamics() {
        let mut robot = presets::planar_2link();
        robot.joints[1].link.mass_kg = 0.0;
        robot.joints[1].link.inertia_kgm2 = [0.0; 6];
        assert!(forward_dynamics(&robot, &[0.1, 0.2], &[0.0; 2], &[1.0; 2]).is_none());
        let mut nan = presets::planar_2link();
        nan.joints[1].link.mass_kg = f64::NAN;
        assert!(forward_dynamics(&nan, &[0.1, 0.2], &[0.0; 2], &[1.0; 2]).is_none());
    }

    #[test]
    fn dual_forward_dynamics_differentiates_to_the_inverse_mass_matrix() {
        // ∂q̈/∂τ = M(q)⁻¹, by DualSVec64<6> through the in-place factorization.
        use nalgebra::SVector;
        use num_dual::{DualSVec64, jacobian};
        let robot = presets::ur16e();
        let mut rng = Lcg(61);
        let q = rng.vector(6, -3.0, 3.0);
        let qd = rng.vector(6, -2.0, 2.0);
        let tau = rng.vector(6, -50.0, 50.0);
        let lift = |v: &[f64]| {
            v.iter()
                .map(|&v| DualSVec64::from_re(v))
                .collect::<Vec<_>>()
        };
        let (qdd, dqdd) = jacobian(
            |t: SVector<DualSVec64<6>, 6>| {
                let qdd = forward_dynamics(&robot, &lift(&q), &lift(&qd), t.as_slice()).unwrap();
                SVector::<DualSVec64<6>, 6>::from_column_slice(&qdd)
            },
            &SVector::<f64, 6>::from_column_slice(&tau),
        );
        assert_eq!(
            qdd.as_slice(),
            forward_dynamics(&robot, &q, &qd, &tau).unwrap().as_slice(),
            "dual real part differs from f64"
        );
        let identity =
            mass_matrix(&robot, &q) * nalgebra::DMatrix::from_column_slice(6, 6, dqdd.as_slice());
        let e = (identity - nalgebra::DMatrix::<f64>::identity(6, 6))
            .abs()
            .max();
        assert!(e < 1e-10, "M ∂q̈/∂τ − 1 = {e:e}");
    }
}

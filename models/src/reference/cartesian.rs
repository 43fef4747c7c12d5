//! Cartesian straight-line motion of a tool point, parametrized by the
//! normalized arc length (seed eq. 3.10), and the inverse kinematics that
//! takes it back to joints.
//!
//! Shaping the arc length s(t) instead of each joint keeps the path (seed
//! §3.3, Fig. 3.3): every commanded point lies on the line, only the timing
//! along it changes. The joint reference is q(t) = IK(p(s(t))) with
//! p(s) = p₀ + s (p₁ − p₀).
//!
//! An arm of six joints or more also keeps the tool's orientation, as an
//! industrial robot's linear move does: the tool then translates rigidly,
//! so every point of it — a payload's mount as well as the tool point —
//! runs the same shaped straight line. The IK moves three points of the
//! last link frame (the tool point and two at [`ORIENTATION_ARM_M`] from it
//! along the frame's x and y axes) by the same displacement; three
//! non-collinear points fix a rigid pose.

use nalgebra::{DMatrix, DVector, Dyn, SVD, Vector3};
use num_dual::Dual3_64;

use super::{Profile, Reference, ReferenceError, ReferenceSample};
use crate::dynamics::{tcp_jacobian, tcp_position};
use crate::robot::Robot;

/// Position tolerance of the inverse kinematics (m): the largest error
/// of all the points it moves.
pub const IK_TOLERANCE_M: f64 = 1e-12;

/// How far the two orientation points are from the tool point (m).
pub const ORIENTATION_ARM_M: f64 = 0.1;

/// The fewest joints with which a line keeps the tool's orientation.
const POSE_JOINTS: usize = 6;

/// The points of the last link frame that the inverse kinematics places
/// (m, in that frame): `tool_m` alone for an arm of fewer than six joints
/// (position only; the minimum-norm step leaves the remaining freedom
/// where the seed has it), and with it the two orientation points for
/// one of six or more.
pub fn task_points(robot: &Robot, tool_m: &[f64; 3]) -> Vec<[f64; 3]> {
    let mut points = vec![*tool_m];
    if robot.dof() >= POSE_JOINTS {
        for axis in 0..2 {
            let mut p = *tool_m;
            p[axis] += ORIENTATION_ARM_M;
            points.push(p);
        }
    }
    points
}

/// The joint angles that put each of `points` (in the last link frame) at
/// its target in `targets`, by damped least squares (Levenberg–Marquardt
/// on the stacked position rows of the points' Jacobians) from `seed`;
/// `None` if it does not converge to [`IK_TOLERANCE_M`] (out of reach, or
/// a singularity).
pub fn inverse_kinematics(
    robot: &Robot,
    points: &[[f64; 3]],
    targets: &[Vector3<f64>],
    seed: &[f64],
) -> Option<Vec<f64>> {
    let error_at = |q: &DVector<f64>| {
        let mut e = DVector::zeros(3 * points.len());
        for (k, (point, target)) in points.iter().zip(targets).enumerate() {
            e.fixed_rows_mut::<3>(3 * k)
                .copy_from(&(target - tcp_position(robot, q.as_slice(), point)));
        }
        e
    };
    let mut q = DVector::from_column_slice(seed);
    let mut error = error_at(&q);
    let mut lambda = 1e-6;
    for _ in 0..200 {
        if error.amax() < IK_TOLERANCE_M {
            return Some(q.iter().copied().collect());
        }
        let j = points_jacobian(robot, q.as_slice(), points);
        let trial = &q + damped_step(j, &error, lambda);
        let trial_error = error_at(&trial);
        if trial_error.norm() < error.norm() {
            (q, error) = (trial, trial_error);
            lambda = (lambda * 0.1).max(1e-12);
        } else {
            lambda *= 10.0;
        }
    }
    None
}

/// The stacked 3 × n linear-velocity Jacobians of `points`.
fn points_jacobian(robot: &Robot, q: &[f64], points: &[[f64; 3]]) -> DMatrix<f64> {
    let mut j = DMatrix::zeros(3 * points.len(), robot.dof());
    for (k, point) in points.iter().enumerate() {
        let full = tcp_jacobian(robot, q, point);
        for (r, c) in (0..3).flat_map(|r| (0..robot.dof()).map(move |c| (r, c))) {
            j[(3 * k + r, c)] = full[(r, c)];
        }
    }
    j
}

/// The damped least-squares step Jᵀ(J Jᵀ + λ1)⁻¹ e, by the SVD of J:
/// Σ σᵢ/(σᵢ² + λ) vᵢ uᵢᵀ e, which is the minimum-norm step as λ → 0.
fn damped_step(j: DMatrix<f64>, e: &DVector<f64>, lambda: f64) -> DVector<f64> {
    let svd = j.svd(true, true);
    let (u, v_t) = (svd.u.expect("U computed"), svd.v_t.expect("Vᵀ computed"));
    let gains = (u.transpose() * e).zip_map(&svd.singular_values, |c, sigma| {
        c * sigma / (sigma * sigma + lambda)
    });
    v_t.transpose() * gains
}

/// The minimum-norm least-squares x of J x = b (J⁺ b), from the SVD of J.
fn solve_min_norm(svd: &SVD<f64, Dyn, Dyn>, b: &DVector<f64>) -> Vec<f64> {
    svd.solve(b, 1e-10)
        .expect("SVD with both factors computed")
        .iter()
        .copied()
        .collect()
}

/// The k-th time derivative (k = 2, 3) of the stacked positions of
/// `points` along the curve with q's derivatives `qd`, `qdd` and the k-th
/// and higher set to zero: what the chain rule adds to J q⁽ᵏ⁾ in
/// d^k p/dt^k (by num-dual's third-order dual numbers, exactly).
fn curvature_terms(
    robot: &Robot,
    points: &[[f64; 3]],
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    k: usize,
) -> DVector<f64> {
    let curve: Vec<Dual3_64> = (0..q.len())
        .map(|i| Dual3_64::new(q[i], qd[i], if k == 3 { qdd[i] } else { 0.0 }, 0.0))
        .collect();
    let stacked = points.iter().flat_map(|point| {
        let p = tcp_position(robot, &curve, point);
        [p.x, p.y, p.z].map(|c| if k == 2 { c.v2 } else { c.v3 })
    });
    DVector::from_iterator(3 * points.len(), stacked)
}

/// A straight line of the tool point from `from_m` to `to_m`, timed by a
/// normalized profile s(t), as a joint-space [`Reference`].
#[derive(Debug, Clone)]
pub struct CartesianLine<P> {
    robot: Robot,
    tool_m: [f64; 3],
    /// The points the IK moves ([`task_points`]).
    points: Vec<[f64; 3]>,
    /// Where each of them is at the start of the line.
    starts: Vec<Vector3<f64>>,
    from_m: Vector3<f64>,
    to_m: Vector3<f64>,
    start_s: f64,
    profile: P,
    /// The IK solution at the start, the seed of every other.
    q_start: Vec<f64>,
}

impl<P: Profile> CartesianLine<P> {
    /// The line from `from_m` to `to_m`, starting at `start_s`, with the
    /// arm's joints near `seed` at the start (and, with six joints or
    /// more, the tool's orientation there held all along); `None` if the
    /// start is not reachable from there.
    pub fn new(
        robot: Robot,
        tool_m: [f64; 3],
        from_m: [f64; 3],
        to_m: [f64; 3],
        start_s: f64,
        profile: P,
        seed: &[f64],
    ) -> Option<Self> {
        let from = Vector3::from(from_m);
        let points = task_points(&robot, &tool_m);
        let seed_tool = tcp_position(&robot, seed, &tool_m);
        let starts: Vec<_> = points
            .iter()
            .map(|p| from + tcp_position(&robot, seed, p) - seed_tool)
            .collect();
        let q_start = inverse_kinematics(&robot, &points, &starts, seed)?;
        Some(CartesianLine {
            robot,
            tool_m,
            points,
            starts,
            from_m: from,
            to_m: Vector3::from(to_m),
            start_s,
            profile,
            q_start,
        })
    }

    /// The joint angles at normalized arc length `s`, `None` where the IK
    /// fails.
    fn joints_at(&self, s: f64) -> Option<Vec<f64>> {
        let shift = (self.to_m - self.from_m) * s;
        let targets: Vec<_> = self.starts.iter().map(|p| p + shift).collect();
        inverse_kinematics(&self.robot, &self.points, &targets, &self.q_start)
    }

    /// The first normalized arc length, of `samples` + 1 evenly spaced,
    /// where the inverse kinematics fails (the line leaves the arm's reach
    /// or meets a singularity); `None` if it succeeds everywhere.
    pub fn unreachable_at(&self, samples: usize) -> Option<f64> {
        (0..=samples)
            .map(|k| k as f64 / samples as f64)
            .find(|&s| self.joints_at(s).is_none())
    }

    /// The point at normalized arc length `s`.
    pub fn point(&self, s: f64) -> Vector3<f64> {
        self.from_m + (self.to_m - self.from_m) * s
    }

    /// Distance of the tool point at joints `q` from the line (m).
    pub fn distance_from_path(&self, q: &[f64]) -> f64 {
        let p = tcp_position(&self.robot, q, &self.tool_m);
        let axis = (self.to_m - self.from_m).normalize();
        let offset = p - self.from_m;
        (offset - axis * offset.dot(&axis)).norm()
    }

    /// The tool point at joints `q`.
    pub fn tool_point(&self, q: &[f64]) -> Vector3<f64> {
        tcp_position(&self.robot, q, &self.tool_m)
    }
}

impl<P: Profile + Send> Reference for CartesianLine<P> {
    fn dim(&self) -> usize {
        self.robot.dof()
    }

    /// q = IK(p(s)); q̇ = J⁺ṗ; q̈ = J⁺(p̈ − [d²p/dt²]_{q̈=0}); q⃛ likewise,
    /// with ṗ = (p₁ − p₀)ṡ for every point the IK moves, and so on.
    fn sample(&self, t_s: f64, out: &mut ReferenceSample) -> Result<(), ReferenceError> {
        let [s, ds, dds, ddds] = self.profile.eval(t_s - self.start_s);
        let along = |rate: f64| {
            let step = (self.to_m - self.from_m) * rate;
            DVector::from_iterator(
                3 * self.points.len(),
                self.points.iter().flat_map(|_| [step.x, step.y, step.z]),
            )
        };
        let q = self
            .joints_at(s)
            .ok_or(ReferenceError::Unreachable { t_s, s })?;
        let j = points_jacobian(&self.robot, &q, &self.points).svd(true, true);
        let qd = solve_min_norm(&j, &along(ds));
        let zero = vec![0.0; q.len()];
        let qdd = solve_min_norm(
            &j,
            &(along(dds) - curvature_terms(&self.robot, &self.points, &q, &qd, &zero, 2)),
        );
        let qddd = solve_min_norm(
            &j,
            &(along(ddds) - curvature_terms(&self.robot, &self.points, &q, &qd, &qdd, 3)),
        );
        out.q.copy_from_slice(&q);
        out.qd.copy_from_slice(&qd);
        out.qdd.copy_from_slice(&qdd);
        out.qddd.copy_from_slice(&qddd);
        Ok(())
    }

    fn start_s(&self) -> f64 {
        self.start_s
    }

    fn end_s(&self) -> f64 {
        self.start_s + self.profile.duration_s()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reference::SCurve;
    use crate::robot::presets::{planar_2link, ur16e};
    use crate::shaping::apply::{Shaped, ShapedReference};
    use crate::shaping::{Mode, design::zvd};

    /// A diagonal line across the planar arm's workspace, in 0.8 s.
    fn line<P: Profile>(profile: P) -> CartesianLine<P> {
        let robot = planar_2link();
        let reach: f64 = robot.joints.iter().map(|j| j.dh.a_m).sum();
        let from = [0.3 * reach, 0.5 * reach, 0.0];
        let to = [0.7 * reach, -0.2 * reach, 0.0];
        CartesianLine::new(robot, [0.0; 3], from, to, 0.1, profile, &[0.3, 1.2]).expect("reachable")
    }

    /// Checks q̇, q̈ and q⃛ of `r` against central differences of the
    /// samples below them, and that the tool stays on the line, at 40
    /// times inside (`t0`, `t0 + span`); returns the samples.
    fn assert_exact_derivatives_on_the_line<P: Profile + Send>(
        r: &CartesianLine<P>,
        t0: f64,
        span: f64,
    ) -> Vec<ReferenceSample> {
        let n = r.dim();
        let sample = |t: f64| {
            let mut s = ReferenceSample::zeros(n);
            r.sample(t, &mut s).unwrap();
            s
        };
        let h = 1e-5;
        (0..40)
            .map(|k| {
                let t = t0 + span * (k as f64 + 0.31) / 40.0;
                let (lo, mid, hi) = (sample(t - h), sample(t), sample(t + h));
                for i in 0..n {
                    let fd = [
                        (hi.q[i] - lo.q[i]),
                        (hi.qd[i] - lo.qd[i]),
                        (hi.qdd[i] - lo.qdd[i]),
                    ]
                    .map(|d| d / (2.0 * h));
                    let exact = [mid.qd[i], mid.qdd[i], mid.qddd[i]];
                    for d in 0..3 {
                        assert!(
                            (fd[d] - exact[d]).abs() < 1e-4 * (1.0 + exact[d].abs()),
                            "t {t} joint {i} derivative {}: {} vs {}",
                            d + 1,
                            fd[d],
                            exact[d]
                        );
                    }
                }
                assert!(r.distance_from_path(&mid.q) < 1e-11);
                mid
            })
            .collect()
    }

    #[test]
    fn joint_derivatives_are_the_derivatives_of_the_joint_path() {
        assert_exact_derivatives_on_the_line(&line(SCurve::new(0.8, 0.3, 0.3)), 0.1, 0.8);
    }

    #[test]
    fn a_six_axis_line_keeps_the_tools_orientation() {
        let robot = ur16e();
        let seed = [0.0, -1.2, 1.0, -1.4, -1.57, 0.0];
        let tool = [0.0; 3];
        let from = tcp_position(&robot, &seed, &tool);
        let to = from + Vector3::new(0.4, 0.0, 0.0);
        let r = CartesianLine::new(
            robot.clone(),
            tool,
            from.into(),
            to.into(),
            0.1,
            SCurve::new(0.7, 0.5, 0.5),
            &seed,
        )
        .expect("reachable");
        // The orientation points keep their offsets from the tool point:
        // the tool translates rigidly.
        let offsets = |q: &[f64]| {
            task_points(&robot, &tool)
                .iter()
                .map(|p| tcp_position(&robot, q, p) - tcp_position(&robot, q, &tool))
                .collect::<Vec<_>>()
        };
        let start = offsets(&seed);
        assert_eq!(start.len(), 3);
        for sample in assert_exact_derivatives_on_the_line(&r, 0.1, 0.7) {
            for (now, then) in offsets(&sample.q).iter().zip(&start) {
                assert!(
                    (now - then).norm() < 1e-11,
                    "the tool turned: {now} vs {then}"
                );
            }
        }
        // Without the orientation points the minimum-norm IK turns the tool
        // (the wrist is left out of the motion), which is what held them.
        let position_only = inverse_kinematics(&robot, &[tool], &[to], &seed).expect("reachable");
        let turned = offsets(&position_only)
            .iter()
            .zip(&start)
            .map(|(a, b)| (a - b).norm())
            .fold(0.0, f64::max);
        assert!(
            turned > 1e-3,
            "position-only IK turned the tool by only {turned} m at 0.1 m"
        );
    }

    #[test]
    fn arc_length_shaping_keeps_the_path_and_joint_space_shaping_leaves_it() {
        let shaper = zvd(Mode::from_hz(2.0, 0.05)).unwrap();
        let arc = line(Shaped::new(SCurve::new(0.8, 0.3, 0.3), shaper.clone()));
        let joint = ShapedReference::new(line(SCurve::new(0.8, 0.3, 0.3)), shaper);
        let (mut a, mut j) = (ReferenceSample::zeros(2), ReferenceSample::zeros(2));
        let (mut arc_worst, mut joint_worst) = (0.0f64, 0.0f64);
        for k in 0..=2000 {
            let t = 0.1 + 1.4 * k as f64 / 2000.0;
            arc.sample(t, &mut a).unwrap();
            joint.sample(t, &mut j).unwrap();
            arc_worst = arc_worst.max(arc.distance_from_path(&a.q));
            joint_worst = joint_worst.max(arc.distance_from_path(&j.q));
        }
        eprintln!("path deviation: arc-length {arc_worst:e} m, joint-space {joint_worst:e} m");
        assert!(
            arc_worst < 1e-9,
            "arc-length shaping leaves the path by {arc_worst} m"
        );
        assert!(
            joint_worst > 1e-3,
            "joint-space shaping stays within {joint_worst} m"
        );
        // Both end at the same place, at rest.
        assert_eq!(arc.end_s(), joint.end_s());
        arc.sample(arc.end_s() + 0.1, &mut a).unwrap();
        joint.sample(joint.end_s() + 0.1, &mut j).unwrap();
        for i in 0..2 {
            assert!((a.q[i] - j.q[i]).abs() < 1e-9 && a.qd[i].abs() < 1e-12);
        }
    }
}

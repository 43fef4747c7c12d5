//! The arm model of the seed's §5.4: the joints as a chain of integrators
//! driven by jerk (eq. 5.34–5.35), with the limits of both examples as path
//! constraints — joint velocity, acceleration and jerk, the tool-centre
//! point's acceleration (the wafer robot), joint torque and torque rate
//! through the rigid-body dynamics (the 6-axis arm).
//!
//! The chain holds joint velocities and accelerations as ζ-derivatives,
//! ṽ = (t_f/2) q̇, ã = (t_f/2)² q̈, j̃ = (t_f/2)³ q⃛, so that its collocation
//! constraints are linear (D q = ṽ, D ṽ = ã, D ã = j̃, seed eq. 5.32) and
//! t_f only enters the limits.
//!
//! The seed plans the 6-axis arm with x = (q, q̇), u = τ (eq. 5.37), so that
//! its collocation constraints carry the forward dynamics; the same problem
//! in this model has τ = M(q)q̈ + C(q, q̇)q̇ + g(q) by Newton–Euler as a
//! function of the chain's state, bounded at the knots. The two agree on
//! every trajectory with a twice differentiable q; this one keeps the free
//! final time out of the dynamics, where (t_f/2)²·M⁻¹(τ − g) would make
//! every collocation row nonlinear in (t_f, τ), and the torque rate is the
//! exact time derivative of τ along the chain.

use std::ops::Range;

use nalgebra::Vector3;
use num_dual::Dual;

use super::problem::{Model, Needed, PathConstraint};
use super::workcell::Workcell;
use crate::dynamics::{Axes, Scalar, inverse_dynamics, tcp_acceleration};

/// (t_f/2)^k in the scalar D.
fn half_tf_power<D: Scalar>(tf: D, k: i32) -> D {
    (tf * 0.5).powi(k)
}

/// The bounds |q^(k)| ≤ limit of every joint for the ζ-scaled values
/// x̃ = `scaled` of derivative order k = `order` (k = 0: physical values),
/// written in physical units, q^(k) = x̃/(t_f/2)^k, into `out` (2 per
/// joint): (±x̃/(t_f/2)^k − limit)/limit, the fraction by which |q^(k)|
/// exceeds the limit.
///
/// In this form a row's value is the excess itself, of order one at every
/// t_f, where x̃ − (t_f/2)^k·limit would shrink with (t_f/2)^k and weigh the
/// limits of a short plan less than those of a long one.
fn bounded<D: Scalar>(scaled: &[D], tf: D, order: i32, limits: &[f64], out: &mut [D]) {
    for ((pair, &v), &limit) in out.chunks_mut(2).zip(scaled).zip(limits) {
        let physical = v / half_tf_power(tf, order);
        pair[0] = (physical - limit) / limit;
        pair[1] = (-physical - limit) / limit;
    }
}

/// Per-joint limits of the chain's derivatives and of the joint torques; a
/// limit left out is no limit.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct JointLimits {
    /// |q̇| (rad/s).
    pub velocity: Option<Vec<f64>>,
    /// |q̈| (rad/s²).
    pub acceleration: Option<Vec<f64>>,
    /// |q⃛| (rad/s³).
    pub jerk: Option<Vec<f64>>,
    /// |τ| (N·m), τ by Newton–Euler (needs a workcell's robot).
    pub torque: Option<Vec<f64>>,
    /// |τ̇| (N·m/s).
    pub torque_rate: Option<Vec<f64>>,
}

impl JointLimits {
    /// The limits there are, with the time-derivative order k that scales
    /// them into ζ-units, (t_f/2)^k: velocity 1, acceleration 2, jerk 3,
    /// torque 2 ((t_f/2)²τ = M ã + C(q, ṽ)ṽ + (t_f/2)² g), torque rate 3.
    fn present(&self) -> impl Iterator<Item = (Limited, &[f64])> {
        [
            (Limited::Derivative(1), &self.velocity),
            (Limited::Derivative(2), &self.acceleration),
            (Limited::Derivative(3), &self.jerk),
            (Limited::Torque, &self.torque),
            (Limited::TorqueRate, &self.torque_rate),
        ]
        .into_iter()
        .filter_map(|(what, l)| l.as_deref().map(|l| (what, l)))
    }

    /// [`JointLimits::present`] with the range of each limit's path values
    /// (two per joint).
    fn ranges(&self) -> impl Iterator<Item = (Limited, Range<usize>, &[f64])> {
        self.present().scan(0, |at, (what, limits)| {
            let range = *at..*at + 2 * limits.len();
            *at = range.end;
            Some((what, range, limits))
        })
    }

    /// The number of path values: two per joint and limit.
    fn len(&self) -> usize {
        self.present().map(|(_, l)| 2 * l.len()).sum()
    }

    /// Whether torque or torque rate is limited.
    fn on_torque(&self) -> bool {
        self.torque.is_some() || self.torque_rate.is_some()
    }
}

/// What a limit bounds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Limited {
    /// The k-th time derivative of q.
    Derivative(i32),
    /// τ.
    Torque,
    /// τ̇.
    TorqueRate,
}

impl Limited {
    /// The order k of (t_f/2)^k that brings it into ζ-units.
    fn order(self) -> i32 {
        match self {
            Limited::Derivative(k) => k,
            Limited::Torque => 2,
            Limited::TorqueRate => 3,
        }
    }
}

/// The joints as triple integrators (seed eq. 5.34–5.35): the state is
/// (q, ṽ, ã), the control j̃ (ζ-derivatives, see the module), and
/// dx/dζ = (ṽ, ã, j̃) — "the robot dynamics formulated by differential
/// kinematics". Path constraints: the [`JointLimits`]; in a [`Workcell`], no
/// collision and, if given, the magnitude of the tool-centre point's
/// acceleration a = J(q)q̈ + J̇(q, q̇)q̇ (the wafer-centre acceleration of
/// §5.4).
#[derive(Debug, Clone, PartialEq)]
pub struct JerkArm {
    dof: usize,
    limits: JointLimits,
    workcell: Option<Workcell>,
    tcp_acceleration_limit_mps2: Option<f64>,
}

impl JerkArm {
    /// `dof` triple integrators with `limits` and no geometry.
    ///
    /// # Panics
    /// If torque or torque rate is limited: that needs a robot.
    pub fn free(dof: usize, limits: JointLimits) -> Self {
        assert!(!limits.on_torque(), "torque limits need a robot");
        JerkArm {
            dof,
            limits,
            workcell: None,
            tcp_acceleration_limit_mps2: None,
        }
    }

    /// The robot of `workcell` as triple integrators, with collision
    /// constraints and, if given, ‖a_tcp‖ ≤ `tcp_acceleration_limit_mps2`.
    pub fn new(
        workcell: Workcell,
        limits: JointLimits,
        tcp_acceleration_limit_mps2: Option<f64>,
    ) -> Self {
        JerkArm {
            dof: workcell.robot.dof(),
            limits,
            workcell: Some(workcell),
            tcp_acceleration_limit_mps2,
        }
    }

    /// The workcell, if the chain has one.
    pub fn workcell(&self) -> Option<&Workcell> {
        self.workcell.as_ref()
    }

    /// The tool-centre point's acceleration J(q)q̈ + J̇q̇ (m/s², base frame),
    /// by the outward Newton–Euler pass ([`tcp_acceleration`]). (With ṽ and
    /// ã for q̇ and q̈ it is the ζ-derivative (t_f/2)² a.)
    ///
    /// # Panics
    /// If the chain has no workcell.
    pub fn tcp_acceleration<D: Scalar>(&self, q: &[D], qd: &[D], qdd: &[D]) -> Vector3<D> {
        let cell = self.workcell.as_ref().expect("a TCP needs a robot");
        tcp_acceleration(&cell.robot, q, qd, qdd, &cell.tool_m, Axes::Base)
    }

    /// (t_f/2)²τ and (t_f/2)³τ̇ (ζ-units) at the chain's state (q, ṽ, ã)
    /// and control j̃: τ = M(q)q̈ + C(q, q̇)q̇ + g(q) by Newton–Euler at the
    /// physical q̇ = (2/t_f)ṽ, q̈ = (2/t_f)²ã, and τ̇ its exact time derivative
    /// along q(t) = q + t q̇, q̇(t) = q̇ + t q̈, q̈(t) = q̈ + t q⃛ (a dual
    /// number through the Newton–Euler recursion).
    ///
    /// # Panics
    /// If the chain has no workcell.
    fn torque<D: Scalar>(
        &self,
        q: &[D],
        qd: &[D],
        qdd: &[D],
        qddd: &[D],
        tf: D,
    ) -> (Vec<D>, Vec<D>) {
        let robot = &self.workcell.as_ref().expect("torque needs a robot").robot;
        let physical = |scaled: &[D], k: i32| -> Vec<D> {
            let f = half_tf_power(tf, k).recip();
            scaled.iter().map(|&v| v * f).collect()
        };
        let (v, a, j) = (physical(qd, 1), physical(qdd, 2), physical(qddd, 3));
        let along = |x: &[D], dx: &[D]| -> Vec<Dual<D>> {
            x.iter().zip(dx).map(|(&x, &d)| Dual::new(x, d)).collect()
        };
        let tau = inverse_dynamics(
            robot,
            &along(q, &v),
            &along(&v, &a),
            &along(&a, &j),
            &robot.gravity_mps2,
        );
        let (two, three) = (half_tf_power(tf, 2), half_tf_power(tf, 3));
        (
            tau.iter().map(|t| t.re * two).collect(),
            tau.iter().map(|t| t.eps * three).collect(),
        )
    }
}

impl Model for JerkArm {
    fn states(&self) -> usize {
        3 * self.dof
    }

    fn controls(&self) -> usize {
        self.dof
    }

    fn rate<D: Scalar>(&self, x: &[D], u: &[D], _tf: D, rate: &mut [D]) {
        rate[..2 * self.dof].copy_from_slice(&x[self.dof..]);
        rate[2 * self.dof..].copy_from_slice(u);
    }

    fn affine(&self) -> bool {
        true
    }

    fn path_constraints(&self) -> Vec<PathConstraint> {
        let collisions = self.workcell.as_ref().map_or(0, Workcell::len);
        let mut groups = vec![PathConstraint::NonPositive; self.limits.len() + collisions];
        if self.tcp_acceleration_limit_mps2.is_some() {
            groups.push(PathConstraint::Ball(3));
        }
        groups
    }

    fn path<D: Scalar>(&self, x: &[D], u: &[D], tf: D, values: &mut [D], needed: Needed<'_>) {
        let n = self.dof;
        let (q, qd, qdd) = (&x[..n], &x[n..2 * n], &x[2 * n..]);
        let torque_needed = self.limits.ranges().any(|(what, range, _)| {
            matches!(what, Limited::Torque | Limited::TorqueRate) && needed.any(range)
        });
        let torque = torque_needed.then(|| self.torque(q, qd, qdd, u, tf));
        for (what, range, limits) in self.limits.ranges() {
            if !needed.any(range.clone()) {
                continue;
            }
            let scaled: &[D] = match what {
                Limited::Derivative(3) => u,
                Limited::Derivative(k) => &x[k as usize * n..][..n],
                Limited::Torque => &torque.as_ref().expect("computed when needed").0,
                Limited::TorqueRate => &torque.as_ref().expect("computed when needed").1,
            };
            bounded(scaled, tf, what.order(), limits, &mut values[range]);
        }
        let Some(cell) = &self.workcell else {
            return;
        };
        let collisions = self.limits.len()..self.limits.len() + cell.len();
        if needed.any(collisions.clone()) {
            cell.constraints(q, &mut values[collisions.clone()]);
        }
        let at = collisions.end;
        if let Some(limit) = self.tcp_acceleration_limit_mps2
            && needed.any(at..at + 4)
        {
            // ‖a‖ ≤ limit in physical units: r = 1, h = (t_f/2)² a over
            // (t_f/2)² limit, a in the flange's axes (the same norm, and no
            // dependence on q₁ to differentiate).
            let a = tcp_acceleration(&cell.robot, q, qd, qdd, &cell.tool_m, Axes::Flange);
            let bound = half_tf_power(tf, 2) * limit;
            values[at] = D::one();
            for (v, a) in values[at + 1..].iter_mut().zip(a.iter()) {
                *v = *a / bound;
            }
        }
    }

    fn dof(&self) -> usize {
        self.dof
    }

    fn motion(&self, x: &[f64], u: &[f64], tf_s: f64) -> Vec<Vec<f64>> {
        let n = self.dof;
        let physical = |scaled: &[f64], k: i32| -> Vec<f64> {
            let f = (2.0 / tf_s).powi(k);
            scaled.iter().map(|v| v * f).collect()
        };
        vec![
            x[..n].to_vec(),
            physical(&x[n..2 * n], 1),
            physical(&x[2 * n..], 2),
            physical(u, 3),
        ]
    }

    fn state_control(&self, motion: &[&[f64]; 4], tf_s: f64, x: &mut [f64], u: &mut [f64]) {
        let n = self.dof;
        for (k, values) in motion.iter().enumerate() {
            let f = (0.5 * tf_s).powi(k as i32);
            let target = if k == 3 {
                &mut u[..]
            } else {
                &mut x[k * n..(k + 1) * n]
            };
            for (t, v) in target.iter_mut().zip(*values) {
                *t = v * f;
            }
        }
    }
}

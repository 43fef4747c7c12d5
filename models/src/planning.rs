//! Time-optimal motion planning by Chebyshev pseudospectral trajectory
//! optimization (seed ch. 5).
//!
//! Motion planning is posed as an optimal-control problem (seed §5.2) —
//! states, controls, dynamics, bounds, boundary conditions, path constraints
//! such as sphere–sphere collision avoidance, the cost t_f plus a
//! regularization μ — and transcribed by the Chebyshev pseudospectral
//! method (§5.3): the states and controls at N + 1 Chebyshev–Lobatto knots
//! and t_f are the unknowns, the dynamics become D X = (t_f/2) F (eq. 5.32;
//! a [`Model`] states the right-hand side on ζ, which lets the arm hold its
//! derivatives time-scaled and keep t_f out of the dynamics).
//! The transcribed problem is one nonlinear program, solved by the
//! primal-dual interior-point method of [`crate::nlp`] with the exact
//! Jacobian and Hessian of the Lagrangian from dual numbers (num-dual's,
//! and its dual numbers over [`lanes::Lanes`]) through [`crate::dynamics`]
//! (seed §5.3, "Automatic
//! Differentiation"); the seed used CasADi and IPOPT for the same
//! transcription. Limits exceeded between the knots are then tightened at
//! the knots and the problem solved again, warm, until they hold.
//!
//! - [`Grid`]: knots (eq. 5.14–5.15), barycentric interpolation
//!   (5.16–5.21), Clenshaw–Curtis weights (5.26–5.27), the differentiation
//!   matrix (5.30).
//! - [`Model`], [`Problem`]: the problem; [`JerkArm`] (eq. 5.34–5.35) the
//!   arm model with its [`JointLimits`] (velocity, acceleration, jerk,
//!   torque, torque rate) in a [`Workcell`] of spheres (Fig. 5.1, 5.7).
//! - [`solve`]: the planner, from a straight line or a previous
//!   [`Solution`] ([`Guess`]), with a [`Report`] of iterations, refinement
//!   rounds, violations at and between the knots and time; a [`Planner`]
//!   keeps the KKT matrix's analysis from one plan to the next.
//! - [`Trajectory`]: the interpolated solution as a
//!   [`Reference`](crate::Reference).
//! - [`ArmTask`]: an arm's planning task as a scenario file writes it,
//!   [`ArmPlan`] the task solved once, on first use; [`examples`]: the
//!   seed's §5.4 examples with our numbers.
//!
//! ```
//! use models::planning::{Guess, JerkArm, JointLimits, Problem, PlanOptions, Status, solve};
//!
//! // A rest-to-rest move of 1 rad of one triple integrator, |q⃛| ≤ 10 rad/s³.
//! let limits = JointLimits { jerk: Some(vec![10.0]), ..Default::default() };
//! let mut problem = Problem::new(JerkArm::free(1, limits), 20);
//! problem.initial_state = vec![Some(0.0), Some(0.0), Some(0.0)];
//! problem.final_state = vec![Some(1.0), Some(0.0), Some(0.0)];
//! let solution = solve(&problem, Guess::StraightLine { tf_s: 10.0 }, &PlanOptions::default())
//!     .unwrap();
//! assert_eq!(solution.report.status, Status::Converged);
//! // Bang-bang jerk: t_f = (32 Δq / j)^(1/3) = 1.474 s.
//! assert!((solution.tf_s - (32.0f64 / 10.0).cbrt()).abs() < 0.02 * solution.tf_s);
//! ```

mod arm;
mod chebyshev;
pub mod examples;
mod lanes;
mod problem;
mod solver;
mod task;
mod trajectory;
mod transcribed;
mod transcription;
mod workcell;

#[cfg(test)]
mod tests;

pub use arm::{JerkArm, JointLimits};
pub use chebyshev::Grid;
pub use problem::{Bound, Model, Needed, PathConstraint, Problem};
pub use solver::{
    Guess, PlanOptions, Planner, Report, Round, Solution, SolveError, Status, Violations, solve,
};
pub use task::{ArmPlan, ArmTask, Planned, TaskError};
pub use trajectory::Trajectory;
pub use workcell::{Aabb, LinkSphere, Sphere, Workcell};

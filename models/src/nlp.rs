//! A primal-dual interior-point method for nonlinear programs
//!
//! ```text
//! minimize f(x)   subject to   c_L ≤ c(x) ≤ c_U,   x_L ≤ x ≤ x_U
//! ```
//!
//! in the form of A. Wächter, L. T. Biegler, "On the implementation of an
//! interior-point filter line-search algorithm for large-scale nonlinear
//! programming", Math. Programming 106 (2006) — the algorithm of IPOPT:
//!
//! - a row with c_L = c_U is an equality; every other row gets a slack s,
//!   c(x) − s = 0 with c_L ≤ s ≤ c_U, and the bounds of x and s are kept by
//!   a logarithmic barrier whose parameter μ is chosen at every iteration
//!   by Mehrotra's probing heuristic, falling back to the monotone
//!   (Fiacco–McCormick) rule where the optimality error stops falling
//!   (the adaptive rule of Nocedal, Wächter & Waltz 2009: [`barrier`]);
//! - one Newton step of the primal-dual equations per iteration, from one
//!   sparse LDLᵀ factorization of the KKT matrix ([`kkt`]), its inertia
//!   corrected by δ_w on the Hessian block (the constraint block always
//!   carries a small −δ_c);
//! - the fraction-to-the-boundary rule for primal and bound-multiplier
//!   steps, which keeps the multipliers positive;
//! - a backtracking line search on a filter of (constraint violation,
//!   barrier objective) pairs, with second-order corrections
//!   ([`filter`]);
//! - a feasibility restoration phase when the line search fails, itself an
//!   interior-point solve of min ‖c(x) − s‖₁ near the current point
//!   ([`restoration`]); when it ends at a point that is stationary for the
//!   infeasibility but not feasible, the problem is reported
//!   [`Status::Infeasible`].
//!
//! The derivatives are the caller's ([`Nlp`]): exact first derivatives
//! and the Hessian of the Lagrangian σ f + Σ y_r c_r.
//!
//! [`solve`] solves one problem. A [`Solver`] solves a sequence: what
//! depends only on the problem's structure (the patterns, which rows are
//! equalities, the KKT matrix's ordering and symbolic factorization) is
//! built for the first and kept for the next of the same structure.

mod barrier;
mod filter;
mod ipm;
mod kkt;
mod restoration;
mod sparse;
#[cfg(test)]
mod tests;

pub use ipm::{Solver, solve};

/// lo ≤ value ≤ hi; ±∞ for a side without a bound.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bound {
    /// The lower bound.
    pub lo: f64,
    /// The upper bound.
    pub hi: f64,
}

impl Bound {
    /// No bound.
    pub const FREE: Bound = Bound {
        lo: f64::NEG_INFINITY,
        hi: f64::INFINITY,
    };

    /// lo ≤ value ≤ hi.
    pub fn between(lo: f64, hi: f64) -> Self {
        Bound { lo, hi }
    }

    /// value = v.
    pub fn equal(v: f64) -> Self {
        Bound { lo: v, hi: v }
    }

    /// value ≤ hi.
    pub fn at_most(hi: f64) -> Self {
        Bound {
            lo: f64::NEG_INFINITY,
            hi,
        }
    }

    /// By how much `value` lies outside, as a fraction of `scale`.
    pub fn excess(&self, value: f64, scale: f64) -> f64 {
        ((self.lo - value).max(value - self.hi) / scale).max(0.0)
    }

    /// Whether both sides are the same number: an equality.
    pub fn is_equality(&self) -> bool {
        self.lo == self.hi
    }

    /// Whether neither side is finite.
    pub fn is_free(&self) -> bool {
        !self.lo.is_finite() && !self.hi.is_finite()
    }
}

/// A nonlinear program: its sizes and bounds, and its functions with their
/// first derivatives and the Hessian of the Lagrangian. Sparse matrices
/// are triplets: a structure given once, values in its order at each point;
/// a repeated (row, column) pair is summed.
pub trait Nlp {
    /// Bounds on each variable; their number is the number of variables.
    fn variable_bounds(&self) -> Vec<Bound>;
    /// Bounds on each constraint function; their number is the number of
    /// constraints. A row with lo = hi is an equality; a row free on both
    /// sides is ignored.
    fn constraint_bounds(&self) -> Vec<Bound>;
    /// f(x).
    fn objective(&self, x: &[f64]) -> f64;
    /// ∇f(x) into `gradient`.
    fn gradient(&self, x: &[f64], gradient: &mut [f64]);
    /// c(x) into `values`.
    fn constraints(&self, x: &[f64], values: &mut [f64]);
    /// The (row, column) of every entry of the constraint Jacobian.
    fn jacobian_structure(&self) -> Vec<(usize, usize)>;
    /// The Jacobian's entries at x, in the structure's order.
    fn jacobian(&self, x: &[f64], values: &mut [f64]);
    /// The (row, column) of every entry of the Hessian of the Lagrangian's
    /// lower triangle (row ≥ column).
    fn hessian_structure(&self) -> Vec<(usize, usize)>;
    /// The entries of ∇²(σ f + Σ_r y_r c_r) at x, in the structure's order.
    fn hessian(&self, x: &[f64], sigma: f64, y: &[f64], values: &mut [f64]);
}

/// How the interior-point method iterates.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// Converged when the optimality error, its dual part scaled as in
    /// IPOPT (s_d, s_c with s_max = 100), is at most this (default 10⁻⁸).
    pub tolerance: f64,
    /// … and no constraint is violated by more than this (default 10⁻⁸).
    pub feasibility_tolerance: f64,
    /// At most this many iterations, restoration included (default 200).
    pub max_iterations: usize,
    /// The initial barrier parameter μ₀ (default 0.1; a warm start takes a
    /// small one, such as 10⁻⁵).
    pub initial_barrier: f64,
    /// How far a start is pushed inside its bounds, relative to
    /// max(1, |bound|) and to the bounds' gap (IPOPT's κ₁ = κ₂, default
    /// 10⁻²; a warm start takes a small one).
    pub bound_push: f64,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            tolerance: 1e-8,
            feasibility_tolerance: 1e-8,
            max_iterations: 200,
            initial_barrier: 0.1,
            bound_push: 1e-2,
        }
    }
}

/// Where the iterations start: a point and, for a warm start, the
/// multipliers of a previous solve.
#[derive(Debug, Clone, PartialEq)]
pub struct Start {
    /// The primal point (moved inside its bounds by the bound push).
    pub x: Vec<f64>,
    /// Multipliers to start from; none: y = 0 and bound multipliers 1.
    pub multipliers: Option<Multipliers>,
}

/// The multipliers of a solution: one per constraint row and, per
/// variable, one for each of its bounds (0 where it has none).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Multipliers {
    /// y, one per constraint row (0 for an ignored row).
    pub constraints: Vec<f64>,
    /// z_L, one per variable.
    pub lower: Vec<f64>,
    /// z_U, one per variable.
    pub upper: Vec<f64>,
}

/// How a solve ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Status {
    /// A point within the tolerances of a local optimum.
    Optimal,
    /// The restoration phase converged to a point that minimizes the
    /// constraint violation locally without making it vanish.
    Infeasible,
    /// The iteration limit came first.
    MaxIterations,
    /// The caller's test ended the iteration early
    /// ([`Solver::solve_until`]).
    Stopped,
    /// A numerical failure: the message says which.
    Failed(String),
}

/// The result of a solve.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// How it ended.
    pub status: Status,
    /// The last point.
    pub x: Vec<f64>,
    /// Its multipliers.
    pub multipliers: Multipliers,
    /// f at x.
    pub objective: f64,
    /// The largest violation of a constraint row at x (absolute).
    pub violation: f64,
    /// Iterations, restoration included.
    pub iterations: usize,
    /// Of those, iterations in the restoration phase.
    pub restoration_iterations: usize,
}

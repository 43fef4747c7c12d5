//! The optimal-control problem (seed §5.2, eq. 5.1–5.12): states, controls
//! and dynamics ([`Model`]), bounds on states, controls and their rates,
//! boundary conditions, path constraints and the cost t_f + μ∫‖u‖² dt
//! ([`Problem`]).

use std::ops::Range;

use crate::dynamics::Scalar;

pub use crate::nlp::Bound;

/// One group of a model's path constraints, in the order of the values
/// [`Model::path`] writes. Every value is dimensionless: the model divides
/// by the constraint's own scale (a limit, a sum of radii), so that a
/// violation of 0.01 is 1 % of it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PathConstraint {
    /// One value g ≤ 0 (seed eq. 5.3).
    NonPositive,
    /// `dim` + 1 values (r, h₁ … h_dim) with ‖h‖ ≤ r, r > 0: a magnitude
    /// bound (the wafer-centre acceleration of seed §5.4), which the
    /// solver imposes in the smooth form ½(‖h‖² − r²) ≤ 0.
    Ball(usize),
}

impl PathConstraint {
    /// How many values the group takes.
    pub fn len(self) -> usize {
        match self {
            PathConstraint::NonPositive => 1,
            PathConstraint::Ball(dim) => dim + 1,
        }
    }

    /// Whether the group takes no value (never).
    pub fn is_empty(self) -> bool {
        false
    }

    /// By how much `values` (of this group) break it: max(0, g) or
    /// max(0, ‖h‖ − r).
    pub(super) fn excess(self, values: &[f64]) -> f64 {
        match self {
            PathConstraint::NonPositive => values[0].max(0.0),
            PathConstraint::Ball(_) => {
                let norm = values[1..].iter().map(|h| h * h).sum::<f64>().sqrt();
                (norm - values[0]).max(0.0)
            }
        }
    }
}

/// Which of a model's path values a caller reads: all, or those whose flag
/// is set. A second-order pass along a row's variable and some columns'
/// reads only the values that depend on the row's and on one of the
/// columns'; a model skips what no read value needs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Needed<'a> {
    /// Every value.
    All,
    /// The values whose flag is set (one flag per value).
    Only(&'a [bool]),
}

impl Needed<'_> {
    /// Whether any of the values `range` is read.
    pub fn any(self, range: Range<usize>) -> bool {
        match self {
            Needed::All => true,
            Needed::Only(flags) => flags[range].iter().any(|&f| f),
        }
    }
}

/// The dynamical system of an optimal-control problem and its path
/// constraints (seed eq. 5.2–5.3), every function generic over the scalar
/// so that dual numbers give their exact Jacobians (seed §5.3, "Automatic
/// Differentiation").
///
/// The dynamics are stated on the transcription's interval ζ ∈ [−1, 1]:
/// dx/dζ = G(x, u, t_f), so that the collocation constraints read
/// D X = G (seed eq. 5.32, where G = (t_f/2) F). A model in physical time
/// writes G = (t_f/2) f(x, u); a model may instead hold time derivatives
/// as ζ-derivatives, (t_f/2)^k d^k q/dt^k, which turns a chain of
/// integrators into dx/dζ = linear in x, u — the time scaling that keeps the
/// free final time out of the dynamics (the classical time-dilation of
/// free-final-time problems).
pub trait Model: Sync {
    /// The dimension n of the state.
    fn states(&self) -> usize;
    /// The dimension m of the control.
    fn controls(&self) -> usize;
    /// dx/dζ = G(x, u, t_f) into `rate` (n values).
    fn rate<D: Scalar>(&self, x: &[D], u: &[D], tf: D, rate: &mut [D]);
    /// Whether G is affine in (x, u, t_f) (a chain of integrators): then
    /// the collocation constraints are linear and add no curvature to the
    /// Hessian of the Lagrangian. False by default.
    fn affine(&self) -> bool {
        false
    }
    /// The groups of path constraints; none by default.
    fn path_constraints(&self) -> Vec<PathConstraint> {
        Vec::new()
    }
    /// The path-constraint values at (x, u, t_f) into `values`, as
    /// [`Model::path_constraints`] lays them out: those `needed`, at least
    /// (a value not needed may be left as it was).
    fn path<D: Scalar>(&self, x: &[D], u: &[D], tf: D, values: &mut [D], needed: Needed<'_>) {
        let _ = (x, u, tf, needed);
        debug_assert!(
            values.is_empty(),
            "a model with path constraints writes them"
        );
    }
    /// The number of joints.
    fn dof(&self) -> usize;
    /// The joint motion at one knot: q and as many of its time derivatives
    /// q̇, q̈, q⃛ (per second) as the model knows, in that order.
    fn motion(&self, x: &[f64], u: &[f64], tf_s: f64) -> Vec<Vec<f64>>;
    /// The state and control that move the joints with q, q̇, q̈, q⃛ when the
    /// motion takes `tf_s` (the initial guess, seed §5.4: a straight line
    /// in joint space).
    fn state_control(&self, motion: &[&[f64]; 4], tf_s: f64, x: &mut [f64], u: &mut [f64]);
}

/// A time-optimal control problem over a model: minimize
/// J = t_f + μ ∫₀^{t_f} Σ_j (u_j/s_j)² dt (seed eq. 5.1 with the
/// regularization weight μ of §5.4; s_j the control scales) subject to the
/// model's dynamics and path constraints, bounds on states and controls
/// (seed eq. 5.4–5.12) and boundary conditions on the state at t = 0 and
/// t_f. Bounds that the free final time enters (a velocity bound on a
/// ζ-scaled state, a torque, its rate) are the model's path constraints.
#[derive(Debug, Clone, PartialEq)]
pub struct Problem<M: Model> {
    /// The dynamical system.
    pub model: M,
    /// The degree N of the transcription (N + 1 knots).
    pub degree: usize,
    /// Bounds on each state component at every knot.
    pub state_bounds: Vec<Bound>,
    /// Bounds on each control component at every knot.
    pub control_bounds: Vec<Bound>,
    /// x(0), component by component (`None`: free).
    pub initial_state: Vec<Option<f64>>,
    /// x(t_f), component by component (`None`: free).
    pub final_state: Vec<Option<f64>>,
    /// The range of t_f (s), lo > 0.
    pub final_time: Bound,
    /// The regularization weight μ (s⁻¹ · s⁻¹ of the scaled control).
    pub regularization: f64,
    /// The size of each state component: the unit of its collocation
    /// defects and of its bounds' margins.
    pub state_scales: Vec<f64>,
    /// The size of each control component.
    pub control_scales: Vec<f64>,
}

impl<M: Model> Problem<M> {
    /// The problem over `model` with `degree` = N: no bounds, no boundary
    /// condition, scales 1, t_f ∈ [10⁻³, 10³] s, μ = 0.
    pub fn new(model: M, degree: usize) -> Self {
        let (n, m) = (model.states(), model.controls());
        Problem {
            model,
            degree,
            state_bounds: vec![Bound::FREE; n],
            control_bounds: vec![Bound::FREE; m],
            initial_state: vec![None; n],
            final_state: vec![None; n],
            final_time: Bound::between(1e-3, 1e3),
            regularization: 0.0,
            state_scales: vec![1.0; n],
            control_scales: vec![1.0; m],
        }
    }

    /// What is wrong with the problem's sizes and numbers, if anything.
    pub fn check(&self) -> Result<(), String> {
        let (n, m) = (self.model.states(), self.model.controls());
        if self.degree < 2 {
            return Err(format!("degree N = {} is below 2", self.degree));
        }
        let lengths = [
            ("state_bounds", self.state_bounds.len(), n),
            ("control_bounds", self.control_bounds.len(), m),
            ("initial_state", self.initial_state.len(), n),
            ("final_state", self.final_state.len(), n),
            ("state_scales", self.state_scales.len(), n),
            ("control_scales", self.control_scales.len(), m),
        ];
        for (name, len, expected) in lengths {
            if len != expected {
                return Err(format!("{name} has {len} entries, expected {expected}"));
            }
        }
        let bounds = self.state_bounds.iter().chain(&self.control_bounds);
        if let Some(b) = bounds
            .clone()
            .find(|b| b.lo.is_nan() || b.hi.is_nan() || b.lo > b.hi)
        {
            return Err(format!("bound {b:?} is empty"));
        }
        let scales = self.state_scales.iter().chain(&self.control_scales);
        if scales.clone().any(|s| !(s.is_finite() && *s > 0.0)) {
            return Err("every scale must be finite and > 0".into());
        }
        let t = self.final_time;
        if !(t.lo > 0.0 && t.lo <= t.hi && t.hi.is_finite()) {
            return Err(format!("final time range {t:?} must be 0 < lo ≤ hi < ∞"));
        }
        if !(self.regularization.is_finite() && self.regularization >= 0.0) {
            return Err(format!(
                "regularization μ = {} must be ≥ 0",
                self.regularization
            ));
        }
        for (name, conditions) in [
            ("initial", &self.initial_state),
            ("final", &self.final_state),
        ] {
            for (i, (c, b)) in conditions.iter().zip(&self.state_bounds).enumerate() {
                if let Some(v) = c
                    && !(v.is_finite() && b.lo <= *v && *v <= b.hi)
                {
                    return Err(format!(
                        "{name} state {i} = {v} is outside its bounds {b:?}"
                    ));
                }
            }
        }
        Ok(())
    }
}

//! The planned motion as a [`Reference`]: the interpolated solution (seed
//! eq. 5.16), sampled at any time.

use super::chebyshev::Grid;
use super::problem::{Model, Problem};
use super::solver::Solution;
use crate::reference::{Reference, ReferenceError, ReferenceSample};

/// A planned joint motion: q, q̇, q̈ and q⃛ at the knots, interpolated by
/// barycentric Lagrange polynomials in between (seed eq. 5.16–5.21). The
/// derivatives the model does not give ([`Model::motion`]: q⃛ of a
/// torque-driven arm) are those of the interpolating polynomials, (2/t_f)·D
/// applied to the order below (seed eq. 5.29). Before the start the motion rests at its
/// first knot, after t_f at its last.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    grid: Grid,
    tf_s: f64,
    start_s: f64,
    dof: usize,
    /// `knots[order][k * dof + j]`: derivative `order` of joint j at knot k.
    knots: [Vec<f64>; 4],
}

impl Trajectory {
    /// The joint motion of `solution` of `problem`, starting at t = 0.
    pub fn new<M: Model>(problem: &Problem<M>, solution: &Solution) -> Self {
        let model = &problem.model;
        let (dof, grid, tf) = (model.dof(), solution.grid().clone(), solution.tf_s);
        let (n, m) = (model.states(), model.controls());
        let mut knots: [Vec<f64>; 4] = Default::default();
        let mut known = 4;
        for (x, u) in solution.states.chunks(n).zip(solution.controls.chunks(m)) {
            let motion = model.motion(x, u, tf);
            known = known.min(motion.len());
            for (order, values) in motion.into_iter().take(4).enumerate() {
                knots[order].extend(values);
            }
        }
        for order in known..4 {
            let lower = &knots[order - 1];
            let mut derived = vec![0.0; lower.len()];
            for j in 0..dof {
                let column: Vec<f64> = lower.iter().skip(j).step_by(dof).copied().collect();
                for (k, v) in grid.derivative(&column).iter().enumerate() {
                    derived[k * dof + j] = 2.0 / tf * v;
                }
            }
            knots[order] = derived;
        }
        Trajectory {
            grid,
            tf_s: tf,
            start_s: 0.0,
            dof,
            knots,
        }
    }

    /// The same motion starting at `start_s`.
    pub fn starting_at(mut self, start_s: f64) -> Self {
        self.start_s = start_s;
        self
    }

    /// Its duration t_f (s).
    pub fn duration_s(&self) -> f64 {
        self.tf_s
    }
}

impl Reference for Trajectory {
    fn dim(&self) -> usize {
        self.dof
    }

    fn sample(&self, t_s: f64, out: &mut ReferenceSample) -> Result<(), ReferenceError> {
        let tau = t_s - self.start_s;
        let last = self.grid.len() - 1;
        let mut l = vec![0.0; self.grid.len()];
        let outputs = [&mut out.q, &mut out.qd, &mut out.qdd, &mut out.qddd];
        if tau <= 0.0 || tau >= self.tf_s {
            let k = if tau <= 0.0 { 0 } else { last };
            for (order, values) in outputs.into_iter().enumerate() {
                for (j, v) in values.iter_mut().enumerate() {
                    *v = if order == 0 {
                        self.knots[0][k * self.dof + j]
                    } else {
                        0.0
                    };
                }
            }
            return Ok(());
        }
        self.grid.lagrange(Grid::zeta(tau, self.tf_s), &mut l);
        for (values, knots) in outputs.into_iter().zip(&self.knots) {
            for (j, v) in values.iter_mut().enumerate() {
                *v = l
                    .iter()
                    .enumerate()
                    .map(|(k, lk)| lk * knots[k * self.dof + j])
                    .sum();
            }
        }
        Ok(())
    }

    fn start_s(&self) -> f64 {
        self.start_s
    }

    fn end_s(&self) -> f64 {
        self.start_s + self.tf_s
    }
}

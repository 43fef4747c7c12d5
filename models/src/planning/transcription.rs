//! The pseudospectral transcription of a [`Problem`] (seed §5.3): the
//! decision vector z = (x(T_k), u(T_k), k = 0…N; t_f), the collocation
//! defects (D X_i − G_i)_k / s_i (seed eq. 5.32), the knot functions
//! [G; path] with their Jacobians by forward-mode dual numbers, the
//! straight-line and warm-start guesses, and the check of a solution at and
//! between the knots.

use nalgebra::Const;

use super::chebyshev::Grid;
use super::lanes::Lanes;
use super::problem::{Bound, Model, Needed, PathConstraint, Problem};
use super::solver::{Guess, SolveError, Violations};
use crate::dynamics::Scalar;

/// Σ_k l_k v[k·w … k·w + w]: one interpolated vector of width w from
/// knot-major `values`.
fn combine(l: &[f64], values: &[f64]) -> Vec<f64> {
    let width = values.len() / l.len();
    let mut out = vec![0.0; width];
    for (lk, row) in l.iter().zip(values.chunks(width)) {
        for (o, v) in out.iter_mut().zip(row) {
            *o += lk * v;
        }
    }
    out
}

/// Input directions per dual-number evaluation: the Jacobian of a knot's
/// functions takes ⌈(n + m)/CHUNK⌉ evaluations (forward mode, dual numbers
/// with CHUNK derivative lanes, which are `Copy` and allocate nothing).
pub(super) const CHUNK: usize = 8;
pub(super) type Chunk = Lanes<f64, Const<CHUNK>>;

/// A knot's functions [G(x, u, t_f); path(x, u, t_f)] of w = [x; u; t_f],
/// the path values those `needed` at least.
fn knot_functions<M: Model, D: Scalar>(model: &M, w: &[D], out: &mut [D], needed: Needed<'_>) {
    let (n, m) = (model.states(), model.controls());
    let (x, rest) = w.split_at(n);
    let (u, tf) = rest.split_at(m);
    let (rate, path) = out.split_at_mut(n);
    model.rate(x, u, tf[0], rate);
    model.path(x, u, tf[0], path, needed);
}

/// The values and the Jacobian (row-major, outputs × inputs) at `w` of a
/// knot's function `f`, by forward-mode dual numbers, CHUNK directions at a
/// time.
pub(super) fn knot_jacobian(
    f: impl Fn(&[Chunk], &mut [Chunk]),
    w: &[f64],
    value: &mut [f64],
    jacobian: &mut [f64],
) {
    let d = w.len();
    let mut input: Vec<Chunk> = w.iter().map(|&v| Chunk::from_re(v)).collect();
    let mut out = vec![Chunk::from_re(0.0); value.len()];
    for first in (0..d).step_by(CHUNK) {
        let seeded = first..(first + CHUNK).min(d);
        for (c, j) in seeded.clone().enumerate() {
            input[j].eps.0[c] = 1.0;
        }
        f(&input, &mut out);
        for (row, o) in out.iter().enumerate() {
            value[row] = o.re;
            for (c, j) in seeded.clone().enumerate() {
                jacobian[row * d + j] = o.eps.0[c];
            }
        }
        for j in seeded {
            input[j] = Chunk::from_re(w[j]);
        }
    }
}

/// A solution sampled between the knots.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Sampled {
    /// The largest violation of each kind.
    pub(super) worst: Violations,
    /// The largest excess of each path-constraint group.
    pub(super) groups: Vec<f64>,
    /// The largest bound excess of each state component.
    pub(super) states: Vec<f64>,
    /// The largest bound excess of each control component.
    pub(super) controls: Vec<f64>,
}

/// The knot functions at every knot, in f64.
#[derive(Debug, Clone)]
pub(super) struct Evaluation {
    /// [G; path] per knot, knot-major.
    values: Vec<f64>,
    /// The collocation defects (D X_i − G_i)_k / s_i, knot-major.
    defects: Vec<f64>,
}

/// The transcription of a problem: its sizes, the grid and the index of
/// every decision variable.
pub(super) struct Transcription<'p, M: Model> {
    pub(super) problem: &'p Problem<M>,
    pub(super) grid: Grid,
    pub(super) n: usize,
    pub(super) m: usize,
    pub(super) knots: usize,
    pub(super) groups: Vec<PathConstraint>,
    /// Number of path values per knot.
    pub(super) p: usize,
}

impl<'p, M: Model> Transcription<'p, M> {
    pub(super) fn new(problem: &'p Problem<M>) -> Self {
        let groups = problem.model.path_constraints();
        Transcription {
            grid: Grid::new(problem.degree),
            n: problem.model.states(),
            m: problem.model.controls(),
            knots: problem.degree + 1,
            p: groups.iter().map(|g| g.len()).sum(),
            groups,
            problem,
        }
    }

    /// [G; path] of w = [x; u; t_f] by the problem's model, the path values
    /// those `needed` at least.
    pub(super) fn knot_functions<D: Scalar>(&self, w: &[D], out: &mut [D], needed: Needed<'_>) {
        knot_functions(&self.problem.model, w, out, needed);
    }

    /// The index of x_i(T_k) in z.
    pub(super) fn x(&self, k: usize, i: usize) -> usize {
        k * self.n + i
    }

    /// The index of u_j(T_k) in z.
    pub(super) fn u(&self, k: usize, j: usize) -> usize {
        self.knots * self.n + k * self.m + j
    }

    /// The index of t_f in z (the last).
    pub(super) fn tf(&self) -> usize {
        self.knots * (self.n + self.m)
    }

    /// w_k = [x(T_k); u(T_k); t_f] of z.
    pub(super) fn knot(&self, z: &[f64], k: usize) -> Vec<f64> {
        let mut w = z[self.x(k, 0)..self.x(k, 0) + self.n].to_vec();
        w.extend_from_slice(&z[self.u(k, 0)..self.u(k, 0) + self.m]);
        w.push(z[self.tf()]);
        w
    }

    /// The index in z of entry c of w_k.
    pub(super) fn column(&self, k: usize, c: usize) -> usize {
        if c < self.n {
            self.x(k, c)
        } else if c < self.n + self.m {
            self.u(k, c - self.n)
        } else {
            self.tf()
        }
    }

    /// Bound and scale of every state and control entry of z, in z's order.
    pub(super) fn entries(&self) -> impl Iterator<Item = (usize, Bound, f64)> + '_ {
        let pr = self.problem;
        let states = (0..self.knots).flat_map(move |k| {
            (0..self.n).map(move |i| (self.x(k, i), pr.state_bounds[i], pr.state_scales[i]))
        });
        let controls = (0..self.knots).flat_map(move |k| {
            (0..self.m).map(move |j| (self.u(k, j), pr.control_bounds[j], pr.control_scales[j]))
        });
        states.chain(controls)
    }

    /// The starting point of `guess`.
    pub(super) fn initial(&self, guess: Guess<'_>) -> Result<Vec<f64>, SolveError> {
        let mut z = vec![0.0; self.tf() + 1];
        match guess {
            Guess::StraightLine { tf_s } => {
                if !(tf_s.is_finite() && tf_s > 0.0) {
                    return Err(SolveError::Invalid(format!("guessed t_f = {tf_s} s")));
                }
                let model = &self.problem.model;
                let ends = |conditions: &[Option<f64>]| -> Option<Vec<f64>> {
                    let x: Option<Vec<f64>> = conditions.iter().copied().collect();
                    x.map(|x| model.motion(&x, &vec![0.0; self.m], tf_s).swap_remove(0))
                };
                let (Some(q0), Some(qf)) = (
                    ends(&self.problem.initial_state),
                    ends(&self.problem.final_state),
                ) else {
                    return Err(SolveError::Invalid(
                        "a straight-line guess needs the whole initial and final states".into(),
                    ));
                };
                let times = self.grid.times(tf_s);
                for (k, &t) in times.iter().enumerate() {
                    let s = smoothstep7(t / tf_s);
                    let motion: Vec<Vec<f64>> = (0..4)
                        .map(|order| {
                            let scale = s[order] / tf_s.powi(order as i32);
                            let offset = if order == 0 { 1.0 } else { 0.0 };
                            q0.iter()
                                .zip(&qf)
                                .map(|(a, b)| offset * a + (b - a) * scale)
                                .collect()
                        })
                        .collect();
                    let motion = [&motion[0][..], &motion[1], &motion[2], &motion[3]];
                    let (mut x, mut u) = (vec![0.0; self.n], vec![0.0; self.m]);
                    model.state_control(&motion, tf_s, &mut x, &mut u);
                    z[self.x(k, 0)..][..self.n].copy_from_slice(&x);
                    z[self.u(k, 0)..][..self.m].copy_from_slice(&u);
                }
                z[self.tf()] = tf_s;
            }
            Guess::Previous(previous) => {
                if previous.states.len() != previous.grid().len() * self.n
                    || previous.controls.len() != previous.grid().len() * self.m
                {
                    return Err(SolveError::Invalid(
                        "the previous solution has other state or control dimensions".into(),
                    ));
                }
                let mut l = vec![0.0; previous.grid().len()];
                for (k, &zeta) in self.grid.nodes().iter().enumerate() {
                    previous.grid().lagrange(zeta, &mut l);
                    let x = combine(&l, &previous.states);
                    let u = combine(&l, &previous.controls);
                    z[self.x(k, 0)..self.x(k, 0) + self.n].copy_from_slice(&x);
                    z[self.u(k, 0)..self.u(k, 0) + self.m].copy_from_slice(&u);
                }
                z[self.tf()] = previous.tf_s;
            }
        }
        Ok(z)
    }

    /// The knot functions at every knot of z, and the collocation defects.
    pub(super) fn evaluate(&self, z: &[f64]) -> Evaluation {
        let width = self.n + self.p;
        let mut values = vec![0.0; self.knots * width];
        for (k, out) in values.chunks_mut(width).enumerate() {
            knot_functions(&self.problem.model, &self.knot(z, k), out, Needed::All);
        }
        let d = self.grid.differentiation();
        let mut defects = vec![0.0; self.knots * self.n];
        for k in 0..self.knots {
            for i in 0..self.n {
                let dx: f64 = (0..self.knots).map(|l| d[(k, l)] * z[self.x(l, i)]).sum();
                let g = values[k * width + i];
                defects[k * self.n + i] = (dx - g) / self.problem.state_scales[i];
            }
        }
        Evaluation { values, defects }
    }

    /// Q(u) = Σ_k w_k Σ_j (u_kj/s_j)².
    pub(super) fn control_energy(&self, z: &[f64]) -> f64 {
        let w = self.grid.quadrature_weights();
        (0..self.knots)
            .map(|k| {
                let scales = &self.problem.control_scales;
                w[k] * (0..self.m)
                    .map(|j| (z[self.u(k, j)] / scales[j]).powi(2))
                    .sum::<f64>()
            })
            .sum()
    }

    /// J = t_f + μ (t_f/2) Q(u).
    pub(super) fn cost(&self, z: &[f64]) -> f64 {
        let tf = z[self.tf()];
        tf + 0.5 * self.problem.regularization * tf * self.control_energy(z)
    }

    /// The largest excess of a path constraint ([`PathConstraint::excess`])
    /// at each knot.
    pub(super) fn path_excess<'a>(&'a self, values: &'a [f64]) -> impl Iterator<Item = f64> + 'a {
        let width = self.n + self.p;
        values.chunks(width).map(move |knot| {
            let mut at = self.n;
            self.groups.iter().fold(0.0f64, |worst, group| {
                let v = &knot[at..at + group.len()];
                at += group.len();
                worst.max(group.excess(v))
            })
        })
    }

    /// The largest violation of the linear constraints (bounds, boundary
    /// conditions, the range of t_f), per scale.
    pub(super) fn linear_violation(&self, z: &[f64]) -> f64 {
        let pr = self.problem;
        let tf = z[self.tf()];
        let bounds = self
            .entries()
            .map(|(j, bound, scale)| bound.excess(z[j], scale));
        let mut worst = bounds.fold(pr.final_time.excess(tf, pr.final_time.lo), f64::max);
        for (conditions, k) in [(&pr.initial_state, 0), (&pr.final_state, self.knots - 1)] {
            for (i, c) in conditions.iter().enumerate() {
                if let Some(v) = c {
                    worst = worst.max((z[self.x(k, i)] - v).abs() / pr.state_scales[i]);
                }
            }
        }
        worst
    }

    /// Violations at the knots.
    pub(super) fn violations(&self, z: &[f64], eval: &Evaluation) -> Violations {
        Violations {
            dynamics: eval.defects.iter().fold(0.0, |m, d| m.max(d.abs())),
            bounds: self.linear_violation(z),
            path: self.path_excess(&eval.values).fold(0.0, f64::max),
        }
    }

    /// Violations on the interpolated solution at `samples` evenly spaced
    /// times strictly inside (0, t_f), between the knots: the largest of
    /// each kind and, constraint by constraint, the largest excess.
    pub(super) fn between_knots(&self, z: &[f64], samples: usize) -> Sampled {
        let pr = self.problem;
        let n = self.n;
        let tf = z[self.tf()];
        let states = &z[..self.knots * n];
        let controls = &z[self.knots * n..self.tf()];
        // dx/dζ at the knots, D·X, knot-major.
        let mut state_rates = vec![0.0; self.knots * n];
        for i in 0..n {
            let values: Vec<f64> = (0..self.knots).map(|k| z[self.x(k, i)]).collect();
            for (k, v) in self.grid.derivative(&values).into_iter().enumerate() {
                state_rates[k * n + i] = v;
            }
        }
        let mut sampled = Sampled {
            worst: Violations::default(),
            groups: vec![0.0; self.groups.len()],
            states: vec![0.0; n],
            controls: vec![0.0; self.m],
        };
        let mut l = vec![0.0; self.knots];
        let mut values = vec![0.0; n + self.p];
        for s in 0..samples {
            let t = tf * (s as f64 + 0.5) / samples as f64;
            self.grid.lagrange(Grid::zeta(t, tf), &mut l);
            let (x, u) = (combine(&l, states), combine(&l, controls));
            let xdot = combine(&l, &state_rates);
            let mut w = x.clone();
            w.extend_from_slice(&u);
            w.push(tf);
            knot_functions(&pr.model, &w, &mut values, Needed::All);
            for i in 0..n {
                let residual = (xdot[i] - values[i]).abs() / pr.state_scales[i];
                sampled.worst.dynamics = sampled.worst.dynamics.max(residual);
                let excess = pr.state_bounds[i].excess(x[i], pr.state_scales[i]);
                sampled.states[i] = sampled.states[i].max(excess);
            }
            for (j, (worst, &u)) in sampled.controls.iter_mut().zip(&u).enumerate() {
                let excess = pr.control_bounds[j].excess(u, pr.control_scales[j]);
                *worst = worst.max(excess);
            }
            let mut at = n;
            for (worst, group) in sampled.groups.iter_mut().zip(&self.groups) {
                *worst = worst.max(group.excess(&values[at..at + group.len()]));
                at += group.len();
            }
        }
        let largest = |v: &[f64]| v.iter().fold(0.0f64, |a, b| a.max(*b));
        sampled.worst.bounds = largest(&sampled.states).max(largest(&sampled.controls));
        sampled.worst.path = largest(&sampled.groups);
        sampled
    }
}

/// [s, s′, s″, s‴] of s(τ) = 35τ⁴ − 84τ⁵ + 70τ⁶ − 20τ⁷ (derivatives in τ):
/// 0 → 1 with zero velocity, acceleration and jerk at both ends.
fn smoothstep7(tau: f64) -> [f64; 4] {
    let t = tau.clamp(0.0, 1.0);
    let (t2, t3) = (t * t, t * t * t);
    [
        t2 * t2 * (35.0 - 84.0 * t + 70.0 * t2 - 20.0 * t3),
        t3 * (140.0 - 420.0 * t + 420.0 * t2 - 140.0 * t3),
        t2 * (420.0 - 1680.0 * t + 2100.0 * t2 - 840.0 * t3),
        t * (840.0 - 5040.0 * t + 8400.0 * t2 - 4200.0 * t3),
    ]
}

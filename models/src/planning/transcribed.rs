//! The transcription as a nonlinear program for [`crate::nlp`]:
//!
//! ```text
//! minimize   J(z) = t_f + μ (t_f/2) Σ_k w_k Σ_j (u_kj/s_j)²
//! subject to ((D X_i)_k − G_i(w_k)) / s_i = 0        (collocation, eq. 5.32)
//!            x_i(T_0) = x_i(0), x_i(T_N) = x_i(t_f)  (boundary conditions)
//!            g(w_k) + m_g ≤ 0                        (each path value)
//!            ½(‖h(w_k)‖² − (r(w_k) − m_g)²) ≤ 0      (each magnitude bound)
//!            state, control and t_f bounds, each moved in by its margin
//! ```
//!
//! with w_k = (x_k, u_k, t_f). The margins m are zero but where the
//! refinement found a constraint exceeded between the knots. Every knot
//! function depends on its own w_k only, so the Jacobian is the dense
//! collocation pattern of D plus one d × d block per knot, d = n + m + 1,
//! and the Hessian of the Lagrangian is one d × d block per knot (coupled
//! through t_f), taken exactly by second-order dual numbers through the
//! model (seed §5.3, "Automatic Differentiation"): the path constraints,
//! the collocation rows of a model whose G is not affine, and the cost.
//! Each pass gives up to [`LANES`] entries of one row of the block, and
//! evaluates only the path constraints that depend on its row's variable
//! and on one of its columns' (the collisions, on the joint angles alone,
//! in few of them).

use std::ops::Range;

use nalgebra::Const;
use num_dual::Dual;
use rayon::prelude::*;

use super::lanes::{Derivatives, Lanes};
use super::problem::{Model, Needed, PathConstraint};
use super::transcription::{Transcription, knot_jacobian};
use crate::dynamics::Scalar;
use crate::nlp::{Bound, Nlp};

/// How far inside its limit each constraint must hold at the knots, as a
/// fraction of its scale.
#[derive(Debug, Clone, Default, PartialEq)]
pub(super) struct Margins {
    /// Per path-constraint group.
    pub(super) path: Vec<f64>,
    /// Per state component.
    pub(super) states: Vec<f64>,
    /// Per control component.
    pub(super) controls: Vec<f64>,
}

impl Margins {
    /// No margin anywhere.
    pub(super) fn none(groups: usize, n: usize, m: usize) -> Self {
        Margins {
            path: vec![0.0; groups],
            states: vec![0.0; n],
            controls: vec![0.0; m],
        }
    }
}

/// The NLP of a transcription with margins.
pub(super) struct Transcribed<'t, 'p, M: Model> {
    t: &'t Transcription<'p, M>,
    margins: Margins,
    /// The entries (a, b ≤ a) of a knot's Hessian block that are not zero
    /// (the same at every knot).
    pairs: Vec<(usize, usize)>,
    /// The passes that evaluate them.
    passes: Vec<Pass>,
}

/// How many entries of one row of a knot's Hessian block a pass gives.
/// Measured in instructions executed by `scenario plan` (cachegrind, the
/// Jacobian then by num-dual's vector duals), 2, 4, 6, 8 and 16 lanes:
/// the UR16e 9.55, 8.41, 7.97, 8.73 and 12.3·10⁹, wafer case 1 2.47,
/// 2.39, 2.40, 2.42 and 2.63·10⁹, against 10.3 and 2.59·10⁹ with one
/// scalar hyper-dual pass per entry. (Wider passes carry
/// lanes that a row's short last run leaves empty: the wafer robot's rows
/// have at most 13 entries, the UR16e's 25.)
const LANES: usize = 6;

/// The scalar of a pass: ε₁ (the outer dual) along the row's variable, lane
/// c of ε₂ along the column of the pass's c-th entry; an entry is lane c of
/// the ε₁ part's derivatives.
type RowDual = Dual<Lanes<f64, Const<LANES>>>;

/// One pass of [`Transcribed::knot_hessian`]: the entries `entries` of
/// `pairs`, all in row `row`, and the path constraints it evaluates (all
/// without `needs`).
#[derive(Debug, Clone)]
struct Pass {
    row: usize,
    entries: Range<usize>,
    needs: Option<Needs>,
}

/// The path-constraint groups whose second derivative along one of a
/// pass's pairs (a, b) can be non-zero — those that depend on w_a and on
/// one of its w_b — and their values, a flag per value as
/// [`Needed::Only`] reads them. A group that does not depend on w_a has no
/// ε₁ part in the pass, nor one that depends on none of its w_b an ε₂ part,
/// so leaving it out changes no entry.
#[derive(Debug, Clone)]
struct Needs {
    groups: Vec<bool>,
    values: Vec<bool>,
}

/// The passes over `pairs` (sorted by row, then column): each row's
/// entries in runs of at most [`LANES`], each run with the [`Needs`] of
/// its entries — the groups that depend on the row's variable and on
/// one of the run's columns — when `depends` is given, else every
/// group.
fn passes(
    pairs: &[(usize, usize)],
    depends: Option<&[Vec<bool>]>,
    groups: &[PathConstraint],
) -> Vec<Pass> {
    let mut passes: Vec<Pass> = Vec::new();
    for (p, &(a, _)) in pairs.iter().enumerate() {
        match passes.last_mut() {
            Some(pass) if pass.row == a && pass.entries.len() < LANES => pass.entries.end = p + 1,
            _ => passes.push(Pass {
                row: a,
                entries: p..p + 1,
                needs: None,
            }),
        }
    }
    if let Some(depends) = depends {
        for pass in &mut passes {
            let columns = &pairs[pass.entries.clone()];
            let needed: Vec<bool> = depends
                .iter()
                .map(|on| on[pass.row] && columns.iter().any(|&(_, b)| on[b]))
                .collect();
            let values = groups
                .iter()
                .zip(&needed)
                .flat_map(|(group, &need)| std::iter::repeat_n(need, group.len()))
                .collect();
            pass.needs = Some(Needs {
                groups: needed,
                values,
            });
        }
    }
    passes
}

impl<'t, 'p, M: Model> Transcribed<'t, 'p, M> {
    pub(super) fn new(t: &'t Transcription<'p, M>, margins: Margins) -> Self {
        let mut nlp = Transcribed {
            t,
            margins,
            pairs: Vec::new(),
            passes: Vec::new(),
        };
        nlp.pairs = nlp.nonzero_pairs();
        let depends = nlp.dependencies();
        nlp.passes = passes(&nlp.pairs, Some(&depends), &t.groups);
        nlp
    }

    /// The margins, to be moved between solves: the sparsity the probes
    /// found does not depend on them.
    pub(super) fn margins_mut(&mut self) -> &mut Margins {
        &mut self.margins
    }

    /// The margins.
    pub(super) fn margins(&self) -> &Margins {
        &self.margins
    }

    /// Two generic points w at which [`Self::nonzero_pairs`] and
    /// [`Self::dependencies`] probe a knot's functions.
    fn probe_points(&self) -> [Vec<f64>; 2] {
        [0.4, 2.1].map(|phase| {
            (0..self.width())
                .map(|j| 1.0 + 0.3 * (1.7 * j as f64 + phase).sin())
                .collect()
        })
    }

    /// Per path-constraint group, the variables of w it depends on: those
    /// of a non-zero entry of its Jacobian row at either probe point (a
    /// first derivative exactly zero at a generic point is zero
    /// everywhere: the knot functions read the same variables at every
    /// point).
    fn dependencies(&self) -> Vec<Vec<bool>> {
        let (d, n, groups) = (self.width(), self.t.n, self.t.groups.len());
        let mut depends = vec![vec![false; d]; groups];
        let (mut values, mut jacobian) = (vec![0.0; n + groups], vec![0.0; (n + groups) * d]);
        for w in self.probe_points() {
            knot_jacobian(
                |w, out| self.knot_rows(w, out, None),
                &w,
                &mut values,
                &mut jacobian,
            );
            for (on, row) in depends.iter_mut().zip(jacobian[n * d..].chunks(d)) {
                for (on, entry) in on.iter_mut().zip(row) {
                    *on |= *entry != 0.0;
                }
            }
        }
        depends
    }

    /// The entries of a knot's Hessian block that are not zero, found by
    /// probing: every pair (a, b ≤ a) evaluated at two generic points with
    /// multipliers on every row, kept where either value is not exactly
    /// zero. A second derivative is exactly zero at a generic point only
    /// where no operation of the model combines w_a and w_b — the knot
    /// functions read the same variables at every point (no branch on a
    /// value changes which); the test against differences of the gradient
    /// holds the pattern too. On the bundled arms 53 of the 91 pairs (the
    /// wafer robot) and 195 of the 325 (the UR16e) are kept: fewer passes,
    /// and fewer entries in the KKT matrix.
    fn nonzero_pairs(&self) -> Vec<(usize, usize)> {
        let d = self.width();
        let rows = self.t.n + self.t.groups.len();
        let all: Vec<(usize, usize)> = (0..d).flat_map(|a| (0..=a).map(move |b| (a, b))).collect();
        let affine = self.t.problem.model.affine();
        let lambda: Vec<f64> = (0..rows)
            .map(|r| {
                if affine && r < self.t.n {
                    0.0
                } else {
                    1.0 + 0.5 * (1.3 * r as f64 + 0.2).sin()
                }
            })
            .collect();
        let passes = passes(&all, None, &self.t.groups);
        let mut nonzero = vec![false; all.len()];
        for w in self.probe_points() {
            let mut values = vec![0.0; all.len()];
            self.knot_hessian(0, &w, 1.0, &lambda, &all, &passes, &mut values);
            for (keep, v) in nonzero.iter_mut().zip(&values) {
                *keep |= *v != 0.0;
            }
        }
        all.into_iter()
            .zip(nonzero)
            .filter_map(|(pair, keep)| keep.then_some(pair))
            .collect()
    }

    /// The width d of a knot's w.
    fn width(&self) -> usize {
        self.t.n + self.t.m + 1
    }

    /// The number of boundary-condition rows.
    fn boundary_rows(&self) -> Vec<(usize, f64)> {
        let pr = self.t.problem;
        let last = self.t.knots - 1;
        let mut rows = Vec::new();
        for (conditions, k) in [(&pr.initial_state, 0), (&pr.final_state, last)] {
            for (i, c) in conditions.iter().enumerate() {
                if let Some(v) = c {
                    rows.push((self.t.x(k, i), *v));
                }
            }
        }
        rows
    }

    /// The first path row.
    fn path_start(&self) -> usize {
        self.t.knots * self.t.n + self.boundary_rows().len()
    }

    /// A knot's rows [G(w); one value per path-constraint group] of w: the
    /// groups `needs` names, or all (a group not needed keeps its value).
    fn knot_rows<D: Scalar>(&self, w: &[D], out: &mut [D], needs: Option<&Needs>) {
        let (n, p) = (self.t.n, self.t.p);
        let mut values = vec![w[0] * 0.0; n + p];
        let needed = needs.map_or(Needed::All, |needs| Needed::Only(&needs.values));
        self.t.knot_functions(w, &mut values, needed);
        out[..n].copy_from_slice(&values[..n]);
        let mut at = n;
        for (g, (group, margin)) in self.t.groups.iter().zip(&self.margins.path).enumerate() {
            if needs.is_some_and(|needs| !needs.groups[g]) {
                at += group.len();
                continue;
            }
            let v = &values[at..at + group.len()];
            out[n + g] = match group {
                PathConstraint::NonPositive => v[0] + *margin,
                PathConstraint::Ball(_) => {
                    let r = v[0] - *margin;
                    let hh = v[1..].iter().fold(w[0] * 0.0, |s, h| s + *h * *h);
                    (hh - r * r) * 0.5
                }
            };
            at += group.len();
        }
    }

    /// The cost's part at knot k that is not linear: μ (t_f/2) w_k Σ_j (u_j/s_j)².
    fn knot_cost<D: Scalar>(&self, k: usize, w: &[D]) -> D {
        let pr = self.t.problem;
        let (n, m) = (self.t.n, self.t.m);
        let weight = 0.5 * pr.regularization * self.t.grid.quadrature_weights()[k];
        let energy = (0..m).fold(w[0] * 0.0, |s, j| {
            let u = w[n + j] / pr.control_scales[j];
            s + u * u
        });
        w[n + m] * energy * weight
    }

    /// The entries `pairs` (a, b ≤ a) of the Hessian of
    /// L_k(w) = σ cost_k + Σ_r λ_r row_r(w) at w, by `passes` over them:
    /// one evaluation per pass, in dual numbers (ε₁ along the row's w_a)
    /// over [`Lanes`] (lane c along the w_b of the pass's c-th entry), each
    /// entry the ε₁ε₂ part of its lane. A pass gives up to [`LANES`]
    /// entries of a row for what one pass per entry spends on each
    /// evaluation's shared part (the real and ε₁ parts, the sines and
    /// cosines of the joint angles), and skips the path constraints its
    /// [`Needs`] leave out.
    #[allow(clippy::too_many_arguments)]
    fn knot_hessian(
        &self,
        k: usize,
        w: &[f64],
        sigma: f64,
        lambda: &[f64],
        pairs: &[(usize, usize)],
        passes: &[Pass],
        out: &mut [f64],
    ) {
        let n = self.t.n;
        let plain: Vec<RowDual> = w
            .iter()
            .map(|&v| RowDual::from_re(Lanes::from_re(v)))
            .collect();
        let mut input = plain.clone();
        let mut values = vec![RowDual::from_re(Lanes::from_re(0.0)); lambda.len()];
        for pass in passes {
            let entries = &pairs[pass.entries.clone()];
            input[pass.row].eps = Lanes::from_re(1.0);
            for (lane, &(_, b)) in entries.iter().enumerate() {
                input[b].re.eps.0[lane] = 1.0;
            }
            let need = pass.needs.as_ref();
            self.knot_rows(&input, &mut values, need);
            let mut l = self.knot_cost(k, &input) * sigma;
            for (r, (v, y)) in values.iter().zip(lambda).enumerate() {
                let read = r < n || need.is_none_or(|need| need.groups[r - n]);
                if *y != 0.0 && read {
                    l += *v * *y;
                }
            }
            let Derivatives(second) = l.eps.eps;
            out[pass.entries.clone()].copy_from_slice(&second.as_slice()[..entries.len()]);
            input[pass.row] = plain[pass.row];
            for &(_, b) in entries {
                input[b] = plain[b];
            }
        }
    }
}

impl<M: Model> Nlp for Transcribed<'_, '_, M> {
    fn variable_bounds(&self) -> Vec<Bound> {
        let t = self.t;
        let pr = t.problem;
        let mut bounds = vec![Bound::FREE; t.tf() + 1];
        let shrink = |b: Bound, margin: f64, scale: f64| {
            Bound::between(b.lo + margin * scale, b.hi - margin * scale)
        };
        for k in 0..t.knots {
            for i in 0..t.n {
                let s = pr.state_scales[i];
                bounds[t.x(k, i)] = shrink(pr.state_bounds[i], self.margins.states[i], s);
            }
            for j in 0..t.m {
                let s = pr.control_scales[j];
                bounds[t.u(k, j)] = shrink(pr.control_bounds[j], self.margins.controls[j], s);
            }
        }
        bounds[t.tf()] = pr.final_time;
        bounds
    }

    fn constraint_bounds(&self) -> Vec<Bound> {
        let t = self.t;
        let mut rows = vec![Bound::equal(0.0); t.knots * t.n];
        rows.extend(
            self.boundary_rows()
                .into_iter()
                .map(|(_, v)| Bound::equal(v)),
        );
        rows.extend(std::iter::repeat_n(
            Bound::at_most(0.0),
            t.knots * t.groups.len(),
        ));
        rows
    }

    fn objective(&self, z: &[f64]) -> f64 {
        self.t.cost(z)
    }

    fn gradient(&self, z: &[f64], gradient: &mut [f64]) {
        let t = self.t;
        let pr = t.problem;
        gradient.fill(0.0);
        let mu = pr.regularization;
        let tf = z[t.tf()];
        for (k, w) in t.grid.quadrature_weights().iter().enumerate() {
            for (j, s) in pr.control_scales.iter().enumerate() {
                gradient[t.u(k, j)] = mu * tf * w * z[t.u(k, j)] / (s * s);
            }
        }
        gradient[t.tf()] = 1.0 + 0.5 * mu * t.control_energy(z);
    }

    fn constraints(&self, z: &[f64], values: &mut [f64]) {
        let t = self.t;
        let (n, groups) = (t.n, t.groups.len());
        let dm = t.grid.differentiation();
        let mut rows = vec![0.0; n + groups];
        let path = self.path_start();
        for k in 0..t.knots {
            self.knot_rows(&t.knot(z, k), &mut rows, None);
            for i in 0..n {
                let dx: f64 = (0..t.knots).map(|l| dm[(k, l)] * z[t.x(l, i)]).sum();
                values[k * n + i] = (dx - rows[i]) / t.problem.state_scales[i];
            }
            values[path + k * groups..][..groups].copy_from_slice(&rows[n..]);
        }
        for (r, (j, _)) in self.boundary_rows().into_iter().enumerate() {
            values[t.knots * n + r] = z[j];
        }
    }

    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        let t = self.t;
        let (n, d, groups) = (t.n, self.width(), t.groups.len());
        let mut structure = Vec::new();
        for k in 0..t.knots {
            for i in 0..n {
                let row = k * n + i;
                structure.extend((0..t.knots).map(|l| (row, t.x(l, i))));
                structure.extend((0..d).map(|c| (row, t.column(k, c))));
            }
        }
        let boundary = self.boundary_rows();
        for (r, (j, _)) in boundary.iter().enumerate() {
            structure.push((t.knots * n + r, *j));
        }
        let path = t.knots * n + boundary.len();
        for k in 0..t.knots {
            for g in 0..groups {
                structure.extend((0..d).map(|c| (path + k * groups + g, t.column(k, c))));
            }
        }
        structure
    }

    fn jacobian(&self, z: &[f64], values: &mut [f64]) {
        let t = self.t;
        let (n, d, groups) = (t.n, self.width(), t.groups.len());
        let dm = t.grid.differentiation();
        let rows = n + groups;
        let mut jacobians = vec![0.0; t.knots * rows * d];
        jacobians
            .par_chunks_mut(rows * d)
            .enumerate()
            .for_each(|(k, jacobian)| {
                let mut row_values = vec![0.0; rows];
                knot_jacobian(
                    |w, out| self.knot_rows(w, out, None),
                    &t.knot(z, k),
                    &mut row_values,
                    jacobian,
                );
            });
        let mut at = 0;
        for k in 0..t.knots {
            for i in 0..n {
                let s = t.problem.state_scales[i];
                for l in 0..t.knots {
                    values[at] = dm[(k, l)] / s;
                    at += 1;
                }
                for c in 0..d {
                    values[at] = -jacobians[(k * rows + i) * d + c] / s;
                    at += 1;
                }
            }
        }
        for _ in self.boundary_rows() {
            values[at] = 1.0;
            at += 1;
        }
        for k in 0..t.knots {
            for g in 0..groups {
                values[at..at + d].copy_from_slice(&jacobians[(k * rows + n + g) * d..][..d]);
                at += d;
            }
        }
    }

    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        let t = self.t;
        let mut structure = Vec::new();
        for k in 0..t.knots {
            for &(a, b) in &self.pairs {
                let (za, zb) = (t.column(k, a), t.column(k, b));
                structure.push((za.max(zb), za.min(zb)));
            }
        }
        structure
    }

    fn hessian(&self, z: &[f64], sigma: f64, y: &[f64], values: &mut [f64]) {
        let t = self.t;
        let (n, groups) = (t.n, t.groups.len());
        let path = self.path_start();
        let affine = t.problem.model.affine();
        values
            .par_chunks_mut(self.pairs.len())
            .enumerate()
            .for_each(|(k, out)| {
                // The collocation row is (D X − G)/s: G enters with −1/s.
                let mut lambda: Vec<f64> = (0..n)
                    .map(|i| {
                        if affine {
                            0.0
                        } else {
                            -y[k * n + i] / t.problem.state_scales[i]
                        }
                    })
                    .collect();
                lambda.extend_from_slice(&y[path + k * groups..][..groups]);
                let w = t.knot(z, k);
                self.knot_hessian(k, &w, sigma, &lambda, &self.pairs, &self.passes, out);
            });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::examples::{self, Example};
    use crate::planning::{Guess, JerkArm, Problem};

    /// ∇f + Jᵀy at z.
    fn lagrangian_gradient(nlp: &dyn Nlp, z: &[f64], y: &[f64]) -> Vec<f64> {
        let mut g = vec![0.0; z.len()];
        nlp.gradient(z, &mut g);
        let structure = nlp.jacobian_structure();
        let mut values = vec![0.0; structure.len()];
        nlp.jacobian(z, &mut values);
        for (&(r, c), v) in structure.iter().zip(&values) {
            g[c] += y[r] * v;
        }
        g
    }

    /// The problem of `example`.
    fn problem_of(example: &Example) -> Problem<JerkArm> {
        example
            .task
            .problem(&example.robot, example.tool_m, &example.from, &example.to)
            .unwrap()
    }

    /// The straight-line guess of `t`, perturbed off its symmetries.
    fn perturbed_guess(t: &Transcription<'_, JerkArm>, example: &Example) -> Vec<f64> {
        let mut z = t
            .initial(Guess::StraightLine {
                tf_s: example.task.initial_tf_s,
            })
            .unwrap();
        for (i, v) in z.iter_mut().enumerate() {
            *v += 1e-2 * ((i as f64 * 0.7).sin());
        }
        z
    }

    /// The largest difference between the exact Hessian of the Lagrangian
    /// and central differences of its exact gradient, relative to the
    /// Hessian's largest entry, at a perturbed straight-line guess with
    /// multipliers of both signs.
    fn hessian_error(example: &Example) -> f64 {
        let problem = problem_of(example);
        let t = Transcription::new(&problem);
        let z = perturbed_guess(&t, example);
        let nlp = Transcribed::new(&t, Margins::none(t.groups.len(), t.n, t.m));
        let d = nlp.width();
        eprintln!(
            "{} of {} pairs of a knot's Hessian block kept, in {} passes",
            nlp.pairs.len(),
            d * (d + 1) / 2,
            nlp.passes.len()
        );
        // Two jerks meet in no row and not in the (diagonal) cost.
        let (j0, j1) = (t.n, t.n + 1);
        assert!(!nlp.pairs.contains(&(j1, j0)), "{:?}", nlp.pairs);
        let rows = nlp.constraint_bounds().len();
        let y: Vec<f64> = (0..rows).map(|r| (r as f64 * 1.3).cos()).collect();
        let structure = nlp.hessian_structure();
        let mut exact = vec![0.0; structure.len()];
        nlp.hessian(&z, 0.7, &y, &mut exact);
        let mut dense = vec![vec![0.0; z.len()]; z.len()];
        for (&(r, c), v) in structure.iter().zip(&exact) {
            dense[r][c] += v;
        }
        let scale = exact.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let mut worst = 0.0f64;
        let h = 1e-6;
        let sigma_gradient = |z: &[f64]| {
            let mut f = vec![0.0; z.len()];
            nlp.gradient(z, &mut f);
            let g = lagrangian_gradient(&nlp, z, &y);
            // σ∇f + Jᵀy = (∇f + Jᵀy) − (1 − σ)∇f.
            g.iter()
                .zip(&f)
                .map(|(g, f)| g - 0.3 * f)
                .collect::<Vec<_>>()
        };
        for c in 0..z.len() {
            let (mut up, mut down) = (z.clone(), z.clone());
            up[c] += h;
            down[c] -= h;
            let (gu, gd) = (sigma_gradient(&up), sigma_gradient(&down));
            for r in c..z.len() {
                let fd = (gu[r] - gd[r]) / (2.0 * h);
                worst = worst.max((fd - dense[r][c]).abs());
            }
        }
        worst / scale
    }

    /// The passes that evaluate only the path constraints depending on
    /// their variables give the entries of the passes that evaluate all of
    /// them, to the bit, at every knot; and they do leave some out.
    #[test]
    fn passes_that_skip_independent_constraints_give_the_full_entries() {
        for example in [examples::wafer_case(1), examples::ur16e_obstacle()] {
            let problem = problem_of(&example);
            let t = Transcription::new(&problem);
            let z = perturbed_guess(&t, &example);
            let nlp = Transcribed::new(&t, Margins::none(t.groups.len(), t.n, t.m));
            let rows = t.n + t.groups.len();
            let lambda: Vec<f64> = (0..rows).map(|r| (r as f64 * 1.3).cos()).collect();
            let skipped = nlp
                .passes
                .iter()
                .flat_map(|pass| &pass.needs.as_ref().expect("needs").groups)
                .filter(|g| !**g);
            assert!(skipped.count() > 0, "every pass evaluates every group");
            let full_passes = passes(&nlp.pairs, None, &t.groups);
            for k in 0..t.knots {
                let w = t.knot(&z, k);
                let mut full = vec![0.0; nlp.pairs.len()];
                let mut skipping = full.clone();
                nlp.knot_hessian(k, &w, 0.7, &lambda, &nlp.pairs, &full_passes, &mut full);
                nlp.knot_hessian(k, &w, 0.7, &lambda, &nlp.pairs, &nlp.passes, &mut skipping);
                assert_eq!(full, skipping, "knot {k}");
            }
        }
    }

    #[test]
    fn the_hessian_of_the_lagrangian_matches_differences_of_its_gradient() {
        for (name, example) in [
            ("wafer case 1", examples::wafer_case(1)),
            ("UR16e", examples::ur16e_obstacle()),
        ] {
            let error = hessian_error(&example);
            assert!(error < 1e-6, "{name}: relative error {error:e}");
        }
    }
}

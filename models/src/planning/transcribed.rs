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
//! through t_f), taken exactly by hyper-dual numbers through the model
//! (seed §5.3, "Automatic Differentiation"): the path constraints, the
//! collocation rows of a model whose G is not affine, and the cost. Each
//! pass along (w_a, w_b) evaluates only the path constraints that depend
//! on both (the collisions, on the joint angles alone, in few of them).

use num_dual::HyperDual64;
use rayon::prelude::*;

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
    /// Per entry of `pairs`, the path constraints its pass evaluates.
    needs: Vec<Needs>,
}

/// The path-constraint groups whose second derivative along a pair (a, b)
/// can be non-zero — those that depend on both w_a and w_b — and their
/// values, a flag per value as [`Needed::Only`] reads them. A group that
/// does not depend on w_a has no ε₁ part in the pass, so leaving it out
/// changes no entry.
#[derive(Debug, Clone)]
struct Needs {
    groups: Vec<bool>,
    values: Vec<bool>,
}

impl<'t, 'p, M: Model> Transcribed<'t, 'p, M> {
    pub(super) fn new(t: &'t Transcription<'p, M>, margins: Margins) -> Self {
        let mut nlp = Transcribed {
            t,
            margins,
            pairs: Vec::new(),
            needs: Vec::new(),
        };
        nlp.pairs = nlp.nonzero_pairs();
        nlp.needs = nlp.pair_needs();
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

    /// The [`Needs`] of each entry of `pairs`.
    fn pair_needs(&self) -> Vec<Needs> {
        let depends = self.dependencies();
        self.pairs
            .iter()
            .map(|&(a, b)| {
                let groups: Vec<bool> = depends.iter().map(|on| on[a] && on[b]).collect();
                let values = self
                    .t
                    .groups
                    .iter()
                    .zip(&groups)
                    .flat_map(|(group, &need)| std::iter::repeat_n(need, group.len()))
                    .collect();
                Needs { groups, values }
            })
            .collect()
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
        let mut nonzero = vec![false; all.len()];
        for w in self.probe_points() {
            let mut values = vec![0.0; all.len()];
            self.knot_hessian(0, &w, 1.0, &lambda, &all, None, &mut values);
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
    /// L_k(w) = σ cost_k + Σ_r λ_r row_r(w) at w: one pass of scalar
    /// hyper-dual numbers (ε₁ along w_a, ε₂ along w_b) per entry, the entry
    /// being the ε₁ε₂ part. Scalar hyper-duals are plain `Copy` values; measured
    /// on the bundled plans they take less time per Hessian than vector
    /// hyper-duals over chunks of directions, whose derivative matrices are
    /// moved in memory at every operation. With `needs` (one per pair) a
    /// pass evaluates only the path constraints that depend on both its
    /// variables; without, all of them.
    #[allow(clippy::too_many_arguments)]
    fn knot_hessian(
        &self,
        k: usize,
        w: &[f64],
        sigma: f64,
        lambda: &[f64],
        pairs: &[(usize, usize)],
        needs: Option<&[Needs]>,
        out: &mut [f64],
    ) {
        let n = self.t.n;
        let mut input: Vec<HyperDual64> = w.iter().map(|&v| HyperDual64::from_re(v)).collect();
        let mut values = vec![HyperDual64::from_re(0.0); lambda.len()];
        for (p, (&(a, b), entry)) in pairs.iter().zip(out).enumerate() {
            for (j, v) in input.iter_mut().enumerate() {
                let along = |direction: usize| if j == direction { 1.0 } else { 0.0 };
                *v = HyperDual64::new(w[j], along(a), along(b), 0.0);
            }
            let need = needs.map(|needs| &needs[p]);
            self.knot_rows(&input, &mut values, need);
            let mut l = self.knot_cost(k, &input) * sigma;
            for (r, (v, y)) in values.iter().zip(lambda).enumerate() {
                let read = r < n || need.is_none_or(|need| need.groups[r - n]);
                if *y != 0.0 && read {
                    l += *v * *y;
                }
            }
            *entry = l.eps1eps2;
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
                let needs = Some(self.needs.as_slice());
                self.knot_hessian(k, &t.knot(z, k), sigma, &lambda, &self.pairs, needs, out);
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
            "{} of {} pairs of a knot's Hessian block kept",
            nlp.pairs.len(),
            d * (d + 1) / 2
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
    /// both their variables give the entries of the passes that evaluate
    /// all of them, to the bit, at every knot; and they do leave some out.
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
                .needs
                .iter()
                .flat_map(|need| &need.groups)
                .filter(|g| !**g);
            assert!(skipped.count() > 0, "every pass evaluates every group");
            for k in 0..t.knots {
                let w = t.knot(&z, k);
                let mut full = vec![0.0; nlp.pairs.len()];
                let mut skipping = full.clone();
                nlp.knot_hessian(k, &w, 0.7, &lambda, &nlp.pairs, None, &mut full);
                let needs = Some(nlp.needs.as_slice());
                nlp.knot_hessian(k, &w, 0.7, &lambda, &nlp.pairs, needs, &mut skipping);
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

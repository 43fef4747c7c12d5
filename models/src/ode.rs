//! Fixed-step integration of ordinary differential equations.

/// An eight-stage, fourth-order Runge–Kutta method in 2N-storage form
/// (J. H. Williamson, "Low-storage Runge–Kutta schemes", *J. Comput. Phys.*
/// 35 (1980) 48–56), designed here for the flexible plants: one step of it
/// carries the fastest mode of a stiff arm through up to 3.6 rad of phase.
/// For ẋ = f(x, u) with u held over the step (zero-order hold), w ← 0, then
/// for each stage i
///
/// ```text
/// w ← a_i w + h f(x),   x ← x + b_i w
/// ```
///
/// Its design follows the low-dissipation, low-dispersion schemes of
/// acoustics (J. Berland, C. Bogey and C. Bailly, "Low-dissipation and
/// low-dispersion fourth-order Runge–Kutta algorithm", *Computers & Fluids*
/// 35 (2006) 1459–1463, whose six-stage RK46-NL this replaces), in two
/// steps that `bench/design_runge_kutta.py` carries out:
///
/// 1. The stability polynomial R(z) = Σ_{k≤4} z^k/k! + Σ_{k=5}^{8} γ_k z^k
///    (fourth order fixes the first five terms) with γ_5…γ_8 chosen to
///    minimize max |R(ix) − e^{ix}| over 0 ≤ x ≤ 3.6 subject to
///    |R(ix)| ≤ 1 up to x = 4 ([`Rk84::STABLE_OMEGA_H`]): on the undamped
///    oscillator ẍ = −ω²x, one step of ωh ≤ 3.6 loses at most 0.51 % of the
///    amplitude (ζ ≤ 1.6·10⁻³) and shifts the frequency by at most 0.16 %.
/// 2. The fifteen a_i, b_i solving the eight conditions for fourth order on
///    nonlinear f (Butcher's trees up to order four) and those four γ_k: of
///    the solutions found with every stage time c_i in [0, 1], the one with
///    the smallest fifth-order error coefficients (its 2N coefficients b_i are
///    all positive and its c_i increase; two of the Butcher weights they
///    make, the first and the third, are negative).
///
/// RK46-NL needed two steps for the 3.47 rad a 1 ms tick turns the UR16e's
/// 552 Hz wrist mode, twelve evaluations of f, and shifted that mode's
/// frequency by −0.57 %; this takes one step of eight evaluations and shifts
/// it by −0.12 %, at a numerical damping ζ ≈ 8·10⁻⁴ (RK46-NL: 3·10⁻⁵)
/// beside the drives' physical 5 %.
///
/// The stage buffers are kept, so that a step allocates nothing.
#[derive(Debug, Clone)]
pub struct Rk84 {
    /// The 2N-storage register w.
    register: Vec<f64>,
    /// f(x) at the current stage.
    rate: Vec<f64>,
}

/// a_i of the 2N-storage form (`bench/design_runge_kutta.py`).
const A: [f64; 8] = [
    0.0,
    -0.32236935901535324,
    -1.0179538125763872,
    -2.863449359533377,
    -2.5255461912921326,
    -0.6712260017340339,
    -1.5734661316454075,
    -1.1949717196557832,
];

/// b_i of the 2N-storage form (`bench/design_runge_kutta.py`).
const B: [f64; 8] = [
    0.10353136562947336,
    0.12792800932810328,
    0.39768725349493894,
    0.7708115545843719,
    0.3257548360665626,
    0.4227323366640406,
    0.2996281557041701,
    0.11814531699738617,
];

impl Rk84 {
    /// The largest ω h at which the undamped oscillator stays bounded, |R(iωh)| ≤ 1.
    pub const STABLE_OMEGA_H: f64 = 4.0;

    /// The largest ω h of the accuracy the method was designed for: an
    /// oscillation of up to this phase per step keeps its frequency within
    /// 0.16 % and loses at most 0.51 % of its amplitude (0.508 % at 3.6).
    pub const ACCURATE_OMEGA_H: f64 = 3.6;

    /// An integrator for states of dimension `n`.
    pub fn new(n: usize) -> Self {
        Rk84 {
            register: vec![0.0; n],
            rate: vec![0.0; n],
        }
    }

    /// Advances `x` by `h` under `f(x, ẋ)`, which writes the derivative at `x`.
    pub fn step(&mut self, x: &mut [f64], h: f64, mut f: impl FnMut(&[f64], &mut [f64])) {
        self.register.fill(0.0);
        for (a, b) in A.iter().zip(&B) {
            f(x, &mut self.rate);
            for ((w, xi), r) in self.register.iter_mut().zip(x.iter_mut()).zip(&self.rate) {
                *w = a * *w + h * r;
                *xi += b * *w;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// x(t) of ẋ = f(x) from `x0`, in `n` equal steps of `t / n`.
    fn integrate(x0: &[f64], t: f64, n: usize, f: impl Fn(&[f64], &mut [f64])) -> Vec<f64> {
        let mut rk = Rk84::new(x0.len());
        let mut x = x0.to_vec();
        for _ in 0..n {
            rk.step(&mut x, t / n as f64, &f);
        }
        x
    }

    #[test]
    fn a_nonlinear_equation_converges_at_fourth_order() {
        // ẋ = x² from x(0) = 1: x(t) = 1/(1 − t), 2 at t = 1/2. Halving the
        // step divides the global error by 2⁴ as the step shrinks (a
        // third-order method would give 2³): here by 16.4 and then 16.3, the
        // fifth-order term fading.
        let error =
            |n: usize| (integrate(&[1.0], 0.5, n, |x, dx| dx[0] = x[0] * x[0])[0] - 2.0).abs();
        for n in [10, 20] {
            let ratio = error(n) / error(2 * n);
            assert!(
                (16.0..32.0).contains(&ratio),
                "error ratio {ratio} at n = {n}, expected 2⁴ to 2⁵"
            );
        }
    }

    /// The amplification of one step of the undamped oscillator ẍ = −x at
    /// h = ωh < 2π: the amplitude ratio and the phase advanced, from a step
    /// of (x, ẋ) = (1, 0) and one of (0, 1).
    fn oscillator_step(omega_h: f64) -> (f64, f64) {
        let f = |x: &[f64], dx: &mut [f64]| {
            dx[0] = x[1];
            dx[1] = -x[0];
        };
        let (c, s) = {
            let x = integrate(&[1.0, 0.0], omega_h, 1, f);
            (x[0], -x[1])
        };
        // On the linear oscillator the step is a 2×2 map [[c, s], [−s, c]]
        // (it commutes with the rotation): check it, then read R = c + i s.
        let y = integrate(&[0.0, 1.0], omega_h, 1, f);
        assert!((y[0] - s).abs() < 1e-15 && (y[1] - c).abs() < 1e-15);
        (c.hypot(s), s.atan2(c).rem_euclid(std::f64::consts::TAU))
    }

    #[test]
    fn the_2n_coefficients_are_positive_and_two_butcher_weights_are_not() {
        // The Butcher weight of stage j: b_j + Σ_{i>j} b_i Π_{k=j+1..i} a_k
        // (the increment stage j's rate reaches x through, in w).
        let weights: Vec<f64> = (0..8)
            .map(|j| {
                (j..8)
                    .map(|i| B[i] * A[j + 1..=i].iter().product::<f64>())
                    .sum()
            })
            .collect();
        assert!((weights.iter().sum::<f64>() - 1.0).abs() < 1e-14);
        assert!(B.iter().all(|&b| b > 0.0));
        let negative: Vec<usize> = (0..8).filter(|&j| weights[j] < 0.0).collect();
        assert_eq!(negative, [0, 2], "{weights:?}");
    }

    #[test]
    fn the_oscillator_keeps_its_amplitude_and_nearly_its_frequency() {
        // The properties the flexible plants' substeps are chosen by, from
        // the stability polynomial: at ωh = 1, at the UR16e's fastest mode
        // in a 1 ms step, and at the design's bound ACCURATE_OMEGA_H.
        let cases = [
            (1.0, 2.1e-4, -1.52e-4),
            (3.468, 2.8e-3, -1.19e-3),
            (Rk84::ACCURATE_OMEGA_H, 5.2e-3, -6.44e-4),
        ];
        for (omega_h, max_loss, frequency_shift) in cases {
            let (amplitude, phase) = oscillator_step(omega_h);
            assert!(
                amplitude <= 1.0 && 1.0 - amplitude < max_loss,
                "ωh = {omega_h}: |R| = {amplitude}"
            );
            let shift = phase / omega_h - 1.0;
            assert!(
                (shift - frequency_shift).abs() < 0.05 * frequency_shift.abs(),
                "ωh = {omega_h}: frequency shifted by {shift}"
            );
        }
        // Bounded up to STABLE_OMEGA_H, growing beyond it.
        assert!(oscillator_step(Rk84::STABLE_OMEGA_H).0 <= 1.0);
        assert!(oscillator_step(4.05).0 > 1.0);
    }
}

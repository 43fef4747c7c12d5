//! Fixed-step integration of ordinary differential equations.

/// The six-stage, fourth-order, low-dissipation and low-dispersion
/// Runge–Kutta method RK46-NL of J. Berland, C. Bogey and C. Bailly,
/// "Low-dissipation and low-dispersion fourth-order Runge–Kutta
/// algorithm", *Computers & Fluids* 35 (2006) 1459–1463, in its 2N-storage
/// form (J. H. Williamson, "Low-storage Runge–Kutta schemes", *J. Comput.
/// Phys.* 35 (1980) 48–56): for ẋ = f(x, u) with u held over the step
/// (zero-order hold), w ← 0, then for each stage i
///
/// ```text
/// w ← a_i w + h f(x),   x ← x + b_i w
/// ```
///
/// It is fourth order for nonlinear f as well (the "NL"), and its two spare
/// stages are spent on oscillations: on the undamped oscillator
/// ẍ = −ω²x its amplification factor R(iωh) loses less than 10⁻⁴ of the
/// amplitude per step up to ωh = 1.8 and shifts the frequency by −0.05 % at
/// ωh = 1 and −0.7 % at ωh = 1.8; its stability interval on the imaginary
/// axis reaches ωh ≈ 3.8 ([`Rk46::STABLE_OMEGA_H`]). Classical RK4, for
/// comparison, damps that oscillator by (ωh)⁶/144 of its amplitude per step
/// — ζ ≈ 0.6 % at ωh = 1 — and is stable to ωh = 2√2. At ωh = 1.8, RK46-NL
/// costs 6 evaluations per 1.8 rad of the fastest mode's phase where RK4 at
/// ωh = 1 costs 7.2, with a hundredth of the numerical damping.
///
/// The stage buffers are kept, so that a step allocates nothing.
#[derive(Debug, Clone)]
pub struct Rk46 {
    /// The 2N-storage register w.
    register: Vec<f64>,
    /// f(x) at the current stage.
    rate: Vec<f64>,
}

/// a_i of the 2N-storage form (Berland, Bogey, Bailly 2006).
const A: [f64; 6] = [
    0.0,
    -0.737101392796,
    -1.634740794341,
    -0.744739003780,
    -1.469897351522,
    -2.813971388035,
];

/// b_i of the 2N-storage form (Berland, Bogey, Bailly 2006).
const B: [f64; 6] = [
    0.032918605146,
    0.823256998200,
    0.381530948900,
    0.200092213184,
    1.718581042715,
    0.27,
];

impl Rk46 {
    /// The largest ω h at which the undamped oscillator stays bounded, |R(iωh)| ≤ 1.
    pub const STABLE_OMEGA_H: f64 = 3.8;

    /// An integrator for states of dimension `n`.
    pub fn new(n: usize) -> Self {
        Rk46 {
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
        let mut rk = Rk46::new(x0.len());
        let mut x = x0.to_vec();
        for _ in 0..n {
            rk.step(&mut x, t / n as f64, &f);
        }
        x
    }

    #[test]
    fn a_nonlinear_equation_converges_at_fourth_order() {
        // ẋ = x² from x(0) = 1: x(t) = 1/(1 − t), 2 at t = 1/2. Halving the
        // step divides the global error by at least 2⁴ (a third-order method
        // would give 2³): here by 21–24, the fifth-order term still showing
        // beside a fourth-order one that the method's design keeps small.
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
    /// h = ωh: the amplitude ratio and the phase advanced, from a step of
    /// (x, ẋ) = (1, 0) and one of (0, 1).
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
        (c.hypot(s), s.atan2(c))
    }

    #[test]
    fn the_oscillator_keeps_its_amplitude_and_nearly_its_frequency() {
        // The properties the flexible plants' substeps are chosen by.
        for (omega_h, max_loss, frequency_shift) in [(1.0, 2e-5, -4.9e-4), (1.8, 1e-4, -6.8e-3)] {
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
        assert!(oscillator_step(Rk46::STABLE_OMEGA_H).0 <= 1.0);
        assert!(oscillator_step(3.85).0 > 1.0);
    }
}

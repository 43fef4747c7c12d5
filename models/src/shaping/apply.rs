//! Applying a shaper to a rest-to-rest profile: plain shaping,
//! zero-time-delay shaping (seed ch. 3) and modified zero-time-delay
//! shaping (seed ch. 4).
//!
//! Each is a [`Profile`] built from another, so it shapes any rest-to-rest
//! reference — a joint-space motion (every joint follows the same
//! normalized profile, so shaping the profile is shaping each joint) or
//! the normalized arc length of a Cartesian path (seed eq. 3.10). Every
//! derivative is shaped with it: convolution and time scaling commute with
//! d/dt, so velocity, acceleration and jerk stay exact.

use super::{Mode, Shaper};
use crate::reference::{Profile, Reference, ReferenceError, ReferenceSample};

/// A profile that can be shared between threads and boxed.
pub type BoxedProfile = Box<dyn Profile + Send + Sync>;

impl Profile for BoxedProfile {
    fn duration_s(&self) -> f64 {
        self.as_ref().duration_s()
    }

    fn eval(&self, tau: f64) -> [f64; 4] {
        self.as_ref().eval(tau)
    }
}

/// Σ_i w_i · p(τ − t_i) for the derivatives [s, ṡ, s̈, s⃛] of `p`.
fn superpose(p: &impl Profile, tau: f64, terms: impl Iterator<Item = (f64, f64)>) -> [f64; 4] {
    let mut out = [0.0; 4];
    for (t, w) in terms {
        let v = p.eval(tau - t);
        for k in 0..4 {
            out[k] += w * v[k];
        }
    }
    out
}

/// A profile convolved with a shaper: s_IS(τ) = Σ A_i s(τ − t_i) (seed eq.
/// 3.3, 3.12). It ends Δₙ after the original.
#[derive(Debug, Clone)]
pub struct Shaped<P> {
    base: P,
    shaper: Shaper,
}

impl<P: Profile> Shaped<P> {
    /// `base` convolved with `shaper`.
    pub fn new(base: P, shaper: Shaper) -> Self {
        Shaped { base, shaper }
    }
}

impl<P: Profile> Profile for Shaped<P> {
    fn duration_s(&self) -> f64 {
        self.base.duration_s() + self.shaper.delay_s()
    }

    fn eval(&self, tau: f64) -> [f64; 4] {
        let terms = self.shaper.impulses().iter().map(|i| (i.t_s, i.amplitude));
        superpose(&self.base, tau, terms)
    }
}

/// A whole joint-space reference convolved with a shaper, joint by joint:
/// q_IS(t) = Σ A_i q(t − t_i) for every joint and derivative. Applied to
/// a Cartesian motion this is "joint-space shaping", which leaves the path
/// (seed §3.3, Fig. 3.3); the arc-length method shapes the profile instead.
pub struct ShapedReference<R> {
    base: R,
    shaper: Shaper,
    scratch: std::sync::Mutex<ReferenceSample>,
}

impl<R: Reference> ShapedReference<R> {
    /// `base` convolved with `shaper`.
    pub fn new(base: R, shaper: Shaper) -> Self {
        let scratch = std::sync::Mutex::new(ReferenceSample::zeros(base.dim()));
        ShapedReference {
            base,
            shaper,
            scratch,
        }
    }
}

impl<R: Reference> Reference for ShapedReference<R> {
    fn dim(&self) -> usize {
        self.base.dim()
    }

    fn sample(&self, t_s: f64, out: &mut ReferenceSample) -> Result<(), ReferenceError> {
        let mut one = self.scratch.lock().expect("not poisoned");
        for v in [&mut out.q, &mut out.qd, &mut out.qdd, &mut out.qddd] {
            v.fill(0.0);
        }
        for impulse in self.shaper.impulses() {
            self.base.sample(t_s - impulse.t_s, &mut one)?;
            let parts = [
                (&mut out.q, &one.q),
                (&mut out.qd, &one.qd),
                (&mut out.qdd, &one.qdd),
                (&mut out.qddd, &one.qddd),
            ];
            for (sum, term) in parts {
                for (s, v) in sum.iter_mut().zip(term) {
                    *s += impulse.amplitude * v;
                }
            }
        }
        Ok(())
    }

    fn start_s(&self) -> f64 {
        self.base.start_s()
    }

    fn end_s(&self) -> f64 {
        self.base.end_s() + self.shaper.delay_s()
    }
}

/// A profile run faster by the time scale k < 1: s_acc(kt) = s(t) (seed
/// eq. 3.11, 4.9), so s_acc(τ) = s(τ/k) and its n-th derivative is
/// s⁽ⁿ⁾(τ/k)/kⁿ. It lasts k·T.
#[derive(Debug, Clone)]
pub struct TimeScaled<P> {
    base: P,
    k: f64,
}

impl<P: Profile> TimeScaled<P> {
    /// `base` with time scaled by `k` > 0.
    pub fn new(base: P, k: f64) -> Self {
        assert!(k > 0.0, "time scale must be > 0");
        TimeScaled { base, k }
    }
}

impl<P: Profile> Profile for TimeScaled<P> {
    fn duration_s(&self) -> f64 {
        self.k * self.base.duration_s()
    }

    fn eval(&self, tau: f64) -> [f64; 4] {
        let [s, v, a, j] = self.base.eval(tau / self.k);
        let k = self.k;
        [s, v / k, a / (k * k), j / (k * k * k)]
    }
}

/// The time scales of zero-time-delay shaping for a motion of duration T
/// and a shaper of delay Δₙ: α = (T − Δₙ)/T (seed eq. 3.11, 4.5) and of
/// the modified method α′ = T/(T + Δₙ) > α (seed eq. 4.11).
pub fn time_scales(duration_s: f64, delay_s: f64) -> (f64, f64) {
    (
        (duration_s - delay_s) / duration_s,
        duration_s / (duration_s + delay_s),
    )
}

/// Zero-time-delay shaping (seed §3.3): accelerate the profile by
/// α = (T − Δₙ)/T, then shape it, so that it ends at T, as the unshaped
/// one. `None` if the shaper's delay is not shorter than the motion.
pub fn zero_time_delay<P: Profile>(base: P, shaper: Shaper) -> Option<Shaped<TimeScaled<P>>> {
    let (alpha, _) = time_scales(base.duration_s(), shaper.delay_s());
    (alpha > 0.0).then(|| Shaped::new(TimeScaled::new(base, alpha), shaper))
}

/// Modified zero-time-delay shaping (seed §4.3, Fig. 4.5): the profile is
/// accelerated by α′ = T/(T + Δₙ) (eq. 4.9, 4.11), passed through the
/// compensator
///
/// ```text
/// F(s) = (s² + 2ζω₀s + ω₀²) / ((α′s)² + 2α′ζω₀s + ω₀²)      (eq. 4.17)
/// ```
///
/// and shaped by ISf, the shaper designed for (ω₀, ζ) with its times
/// scaled by α′ (eq. 4.13). Then F·G is G accelerated by α′ (eq. 4.16,
/// 4.18), and ISf suppresses its vibration; the shaped profile ends at
/// α′(T + Δₙ) = T.
///
/// The compensator is applied exactly, as a convolution: F = 1/α′² + R(s)
/// with R strictly proper, so ISf ∗ f has the impulses A_i/α′² at α′t_i
/// and the kernel Σ_i A_i r(τ − α′t_i), which vanishes after α′Δₙ because
/// ISf's zeros cancel R's poles (the lightly damped poles of the
/// accelerated mode). The kernel's integral against the profile is taken
/// by Gauss–Legendre quadrature between consecutive impulse times, where
/// the kernel is smooth. The static gain F(0)·ΣA = 1 holds exactly only for
/// shapers with zero vibration at the mode (ZV, ZVD); for EI or SI the
/// kernel's tail beyond α′Δₙ (of relative size V) is cut, and the gain
/// that remains is divided out so that the profile still ends at 1.
#[derive(Debug, Clone)]
pub struct ModifiedZeroTimeDelay<P> {
    accelerated: TimeScaled<P>,
    shaper: Shaper,
    alpha_prime: f64,
    /// The static gain Σ A_i/α′² + ∫₀^{α′Δₙ} kernel, divided out.
    gain: f64,
    /// R(s) = (b₁s + b₀)/(α′²(s² + 2σs + ω′²)): b₁, b₀, σ, ω_d′.
    remainder: [f64; 4],
}

impl<P: Profile> ModifiedZeroTimeDelay<P> {
    /// Modified zero-time-delay shaping of `base` with `shaper`, designed
    /// for `mode`.
    pub fn new(base: P, shaper: &Shaper, mode: Mode) -> Self {
        let (_, alpha_prime) = time_scales(base.duration_s(), shaper.delay_s());
        let (w, z, a) = (mode.omega_rad_s, mode.damping, alpha_prime);
        let accelerated_omega = w / a;
        let remainder = [
            2.0 * z * w * (1.0 - 1.0 / a),
            w * w * (1.0 - 1.0 / (a * a)),
            z * accelerated_omega,
            accelerated_omega * (1.0 - z * z).sqrt(),
        ];
        let mut shaped = ModifiedZeroTimeDelay {
            accelerated: TimeScaled::new(base, alpha_prime),
            shaper: shaper.time_scaled(alpha_prime),
            alpha_prime,
            gain: 1.0,
            remainder,
        };
        shaped.gain = shaped.weights().map(|(_, w)| w).sum();
        shaped
    }

    /// The time scale α′.
    pub fn alpha_prime(&self) -> f64 {
        self.alpha_prime
    }

    /// r(t), the impulse response of R(s), for t ≥ 0.
    fn r(&self, t: f64) -> f64 {
        let [b1, b0, sigma, wd] = self.remainder;
        let a2 = self.alpha_prime * self.alpha_prime;
        (-sigma * t).exp() * (b1 * (wd * t).cos() + (b0 - b1 * sigma) / wd * (wd * t).sin()) / a2
    }

    /// The compensator-and-shaper kernel Σ_{t_i ≤ τ} A_i r(τ − t_i).
    fn kernel(&self, tau: f64) -> f64 {
        self.shaper
            .impulses()
            .iter()
            .take_while(|i| i.t_s <= tau)
            .map(|i| i.amplitude * self.r(tau - i.t_s))
            .sum()
    }
}

impl<P: Profile> ModifiedZeroTimeDelay<P> {
    /// The discrete convolution weights of ISf ∗ f: the impulses A_i/α′² at
    /// their times, then the kernel at the quadrature nodes times the
    /// quadrature weights.
    fn weights(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        let a2 = self.alpha_prime * self.alpha_prime;
        let impulses = self
            .shaper
            .impulses()
            .iter()
            .map(move |i| (i.t_s, i.amplitude / a2));
        let intervals = self
            .shaper
            .impulses()
            .windows(2)
            .map(|w| (w[0].t_s, w[1].t_s));
        let nodes = intervals.flat_map(|(t0, t1)| {
            let h = (t1 - t0) / PANELS as f64;
            (0..PANELS).flat_map(move |p| {
                let mid = t0 + (p as f64 + 0.5) * h;
                GAUSS_8
                    .iter()
                    .map(move |&(x, g)| (mid + 0.5 * h * x, 0.5 * h * g))
            })
        });
        impulses.chain(nodes.map(|(t, g)| (t, g * self.kernel(t))))
    }
}

/// 8-point Gauss–Legendre nodes and weights on [−1, 1].
const GAUSS_8: [(f64, f64); 8] = [
    (-0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
    (-0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (-0.525_532_409_916_329, 0.313_706_645_877_887),
    (-0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.525_532_409_916_329, 0.313_706_645_877_887),
    (0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
];

/// Quadrature panels per interval between impulses.
const PANELS: usize = 4;

impl<P: Profile> Profile for ModifiedZeroTimeDelay<P> {
    fn duration_s(&self) -> f64 {
        self.accelerated.duration_s() + self.shaper.delay_s()
    }

    fn eval(&self, tau: f64) -> [f64; 4] {
        let mut out = superpose(&self.accelerated, tau, self.weights());
        out.iter_mut().for_each(|v| *v /= self.gain);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reference::SCurve;
    use crate::shaping::design::zvd;

    /// The seed's ch. 4 setup: 2.55 Hz, ζ = 0.04, a rest-to-rest motion of
    /// T = 0.734 s.
    const T: f64 = 0.734;

    fn mode() -> Mode {
        Mode::from_hz(2.55, 0.04)
    }

    fn motion() -> SCurve {
        SCurve::new(T, 0.5, 0.5)
    }

    /// Peak of |x| after the profile ends, x the deflection of a payload
    /// mode carried by a base that follows the profile:
    /// ẍ + 2ζω₀ẋ + ω₀²x = −s̈(t) (Rk84, 0.1 ms, 3 s past the end).
    fn residual(p: &impl Profile) -> f64 {
        let m = mode();
        let (w, z) = (m.omega_rad_s, m.damping);
        let h = 1e-4;
        let mut x = [0.0, 0.0];
        let mut integrator = crate::ode::Rk84::new(2);
        let end = p.duration_s();
        let mut peak: f64 = 0.0;
        let mut t = 0.0;
        while t < end + 3.0 {
            let t0 = t;
            integrator.step(&mut x, h, |x, dx| {
                // The base acceleration is taken at the step's start (ZOH):
                // the profile's own accuracy is not what is tested here.
                dx[0] = x[1];
                dx[1] = -2.0 * z * w * x[1] - w * w * x[0] - p.eval(t0)[2];
            });
            t += h;
            if t > end {
                peak = peak.max(x[0].abs());
            }
        }
        peak
    }

    fn peak_jerk(p: &impl Profile) -> f64 {
        (0..20_000)
            .map(|k| p.eval(p.duration_s() * k as f64 / 20_000.0)[3].abs())
            .fold(0.0, f64::max)
    }

    #[test]
    fn the_seeds_time_scales() {
        let shaper = zvd(mode()).unwrap();
        let (alpha, alpha_prime) = time_scales(T, shaper.delay_s());
        assert!((alpha - 0.4653).abs() < 5e-5, "α = {alpha}");
        assert!((alpha_prime - 0.6516).abs() < 5e-5, "α′ = {alpha_prime}");
    }

    #[test]
    fn shaped_profiles_end_at_rest_where_they_should() {
        let shaper = zvd(mode()).unwrap();
        let plain = Shaped::new(motion(), shaper.clone());
        assert!((plain.duration_s() - (T + shaper.delay_s())).abs() < 1e-12);
        let ztd = zero_time_delay(motion(), shaper.clone()).unwrap();
        let mztd = ModifiedZeroTimeDelay::new(motion(), &shaper, mode());
        for p in [&plain as &dyn Profile, &ztd, &mztd] {
            let end = p.duration_s();
            let [s, v, a, _] = p.eval(end + 1e-9);
            assert!(
                (s - 1.0).abs() < 1e-9 && v.abs() < 1e-7 && a.abs() < 1e-5,
                "{:?}",
                p.eval(end)
            );
            assert_eq!(p.eval(-1e-9)[0], 0.0);
        }
        assert!((ztd.duration_s() - T).abs() < 1e-12);
        assert!((mztd.duration_s() - T).abs() < 1e-12);
    }

    #[test]
    fn the_modified_compensator_kernel_vanishes_after_the_shaper() {
        let shaper = zvd(mode()).unwrap();
        let mztd = ModifiedZeroTimeDelay::new(motion(), &shaper, mode());
        let end = mztd.shaper.delay_s();
        for k in 1..50 {
            assert!(mztd.kernel(end + 0.05 * k as f64).abs() < 1e-12);
        }
        assert!((mztd.gain - 1.0).abs() < 1e-9, "gain {}", mztd.gain);
    }

    #[test]
    fn every_shaping_cuts_residual_vibration_tenfold_and_modified_is_smoother() {
        let shaper = zvd(mode()).unwrap();
        let unshaped = residual(&motion());
        let plain = residual(&Shaped::new(motion(), shaper.clone()));
        let ztd_profile = zero_time_delay(motion(), shaper.clone()).unwrap();
        let mztd_profile = ModifiedZeroTimeDelay::new(motion(), &shaper, mode());
        let (ztd, mztd) = (residual(&ztd_profile), residual(&mztd_profile));
        for (name, r) in [("ZVD", plain), ("ZTD", ztd), ("MZTD", mztd)] {
            assert!(r < unshaped / 10.0, "{name}: {r} vs unshaped {unshaped}");
            // On the very mode it was designed for, each cancels it but for
            // the integration's error (measured: ZVD 7e-8, ZTD 1e-6, MZTD
            // 3e-7 of the unshaped residual).
            assert!(r < 1e-5 * unshaped, "{name}: {r} vs unshaped {unshaped}");
        }
        assert!(peak_jerk(&mztd_profile) < peak_jerk(&ztd_profile));
    }
}

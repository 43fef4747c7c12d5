//! Impulse sequences and their residual vibration.

use serde::{Deserialize, Serialize};

/// A lightly damped second-order mode: natural frequency ω₀ and damping
/// ratio ζ ∈ [0, 1) of G(s) = K ω₀² / (s² + 2ζω₀ s + ω₀²) (seed eq. 3.1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Mode {
    /// Natural frequency ω₀ (rad/s).
    pub omega_rad_s: f64,
    /// Damping ratio ζ.
    pub damping: f64,
}

impl Mode {
    /// The mode of natural frequency `freq_hz` (Hz) and damping ratio `damping`.
    pub fn from_hz(freq_hz: f64, damping: f64) -> Self {
        Mode {
            omega_rad_s: 2.0 * std::f64::consts::PI * freq_hz,
            damping,
        }
    }

    /// The damped natural frequency ω_d = ω₀ √(1 − ζ²).
    pub fn damped_omega(&self) -> f64 {
        self.omega_rad_s * (1.0 - self.damping * self.damping).sqrt()
    }

    /// The damped period T_d = 2π / ω_d.
    pub fn damped_period_s(&self) -> f64 {
        2.0 * std::f64::consts::PI / self.damped_omega()
    }
}

/// One impulse of a shaper.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Impulse {
    /// Time of the impulse t_i (s), from the first.
    pub t_s: f64,
    /// Amplitude A_i.
    pub amplitude: f64,
}

/// An input shaper: impulses in increasing time, the first at t = 0,
/// amplitudes summing to 1 (unity static gain, seed eq. 3.4, 3.8).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Shaper {
    impulses: Vec<Impulse>,
}

impl Shaper {
    /// A shaper of these impulses.
    ///
    /// # Panics
    /// If the impulses are empty, not in increasing time from 0, or their
    /// amplitudes do not sum to 1 (to 1e-9): a design error.
    pub fn new(impulses: Vec<Impulse>) -> Self {
        assert!(!impulses.is_empty(), "a shaper has at least one impulse");
        assert!(
            impulses[0].t_s.abs() < 1e-12,
            "the first impulse is at t = 0"
        );
        assert!(
            impulses.windows(2).all(|w| w[1].t_s > w[0].t_s),
            "impulse times must increase"
        );
        let sum: f64 = impulses.iter().map(|i| i.amplitude).sum();
        assert!((sum - 1.0).abs() < 1e-9, "amplitudes sum to {sum}, not 1");
        Shaper { impulses }
    }

    /// The identity shaper: one unit impulse at 0.
    pub fn identity() -> Self {
        Shaper::new(vec![Impulse {
            t_s: 0.0,
            amplitude: 1.0,
        }])
    }

    /// The impulses.
    pub fn impulses(&self) -> &[Impulse] {
        &self.impulses
    }

    /// The delay Δₙ = tₙ the shaper adds to a motion.
    pub fn delay_s(&self) -> f64 {
        self.impulses.last().map_or(0.0, |i| i.t_s)
    }

    /// The same amplitudes at times scaled by `k` (seed eq. 4.13: the
    /// shaper ISf of modified zero-time-delay shaping uses k = α′).
    pub fn time_scaled(&self, k: f64) -> Shaper {
        assert!(k > 0.0, "time scale must be > 0");
        Shaper::new(
            self.impulses
                .iter()
                .map(|i| Impulse {
                    t_s: k * i.t_s,
                    amplitude: i.amplitude,
                })
                .collect(),
        )
    }

    /// The percentage of residual vibration (as a fraction) of the shaped
    /// impulse response of `mode` relative to the unshaped one after tₙ
    /// (seed eq. 3.6–3.7):
    ///
    /// ```text
    /// A = Σ A_i e^{ζω t_i} cos(ω_d t_i),  B = Σ A_i e^{ζω t_i} sin(ω_d t_i)
    /// V = e^{−ζω tₙ} √(A² + B²)
    /// ```
    ///
    /// (evaluated with e^{−ζω (tₙ − t_i)} inside the sums, which is the same
    /// and does not overflow).
    pub fn residual_vibration(&self, mode: Mode) -> f64 {
        let (c, s) = self.vibration_components(mode);
        c.hypot(s)
    }

    /// The two components of V's vector sum: e^{−ζω tₙ}·(A, B).
    pub fn vibration_components(&self, mode: Mode) -> (f64, f64) {
        let (zw, wd, tn) = (
            mode.damping * mode.omega_rad_s,
            mode.damped_omega(),
            self.delay_s(),
        );
        self.impulses.iter().fold((0.0, 0.0), |(c, s), i| {
            let weight = i.amplitude * (-zw * (tn - i.t_s)).exp();
            (
                c + weight * (wd * i.t_s).cos(),
                s + weight * (wd * i.t_s).sin(),
            )
        })
    }

    /// The sensitivity curve: V at each frequency of `omegas_rad_s`, with
    /// damping ratio `damping`.
    pub fn sensitivity(&self, omegas_rad_s: &[f64], damping: f64) -> Vec<f64> {
        omegas_rad_s
            .iter()
            .map(|&w| {
                self.residual_vibration(Mode {
                    omega_rad_s: w,
                    damping,
                })
            })
            .collect()
    }
}

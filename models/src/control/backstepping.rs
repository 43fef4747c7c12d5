//! Model-based backstepping for flexible-joint arms (seed ch. 2, eq. 2.6),
//! on the nominal Spong model.

use nalgebra::DVector;
use num_dual::{Dual2_64, Dual64};
use serde::{Deserialize, Serialize};

use super::friction::rotor_friction;
use super::{ControlError, ControlInput, ControlLaw, LawPorts};
use crate::dynamics::Workspace;
use crate::port::Port;
use crate::robot::Robot;

/// Backstepping gains per joint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BacksteppingGains {
    /// Λ (1/s): the filtered link error r = ė + Λe.
    pub lambda: Vec<f64>,
    /// K_r (N·m·s/rad): the link stage, L̇ ∋ −rᵀK_r r.
    pub kr: Vec<f64>,
    /// K_ζ (1/s): the spring stage, L̇ ∋ −ζᵀK K_ζ ζ.
    pub kz: Vec<f64>,
    /// K_s (N·m·s/rad): the motor stage, L̇ ∋ −sᵀK_s s.
    pub ks: Vec<f64>,
}

/// Backstepping for a flexible-joint arm on the nominal Spong model
/// (seed ch. 2, eq. 2.6, the model of M. W. Spong, ASME JDSMC 1987):
///
/// ```text
/// M(q) q̈ + C(q,q̇) q̇ + g(q) = τ_s,   τ_s = K (θ − q) + D (θ̇ − q̇)
/// J θ̈ = τ − τ_s − τ_f(θ̇)
/// ```
///
/// The excerpt's eq. 2.6 is one step of backstepping: a virtual control
/// y_d for the variable the link stage is driven by, and τ = h + r + K_s s,
/// the "+ r" cancelling the cross term of the Lyapunov derivative. From τ
/// to q the Spong model is a chain of two integrators more than the link
/// alone (relative degree 4), so the step is taken through the spring to
/// the motor velocity y = θ̇, which τ drives; each error is desired minus
/// actual:
///
/// ```text
/// e = q_d − q,  r = ė + Λ e,  q̇_r = q̇_d + Λ e,  q̈_r = q̈_d + Λ ė
/// f   = M q̈_r + C(q,q̇) q̇_r + g                 (Slotine–Li, Ṁ − 2C skew)
/// u   = f + K_r r                  desired transmitted torque (eq. 2.6a)
/// θ_a = q + K⁻¹ u,  ζ = θ_a − θ   desired motor angle, spring error
/// y_d = θ̇_a + (1 − D K_ζ K⁻¹) r + K_ζ ζ,  s = y_d − θ̇         (eq. 2.6a)
/// h   = τ_s + τ_f(θ̇) + J ẏ_d
/// τ   = h + D r + K ζ + K_s s                                   (eq. 2.6b)
/// ```
///
/// With L = ½ rᵀM r + ½ ζᵀK ζ + ½ sᵀJ s every cross term cancels — the
/// link's K ζ against the "+ r" of y_d (the damper's D K_ζ ζ included),
/// the damper's D s against the "+ D r" of τ, the spring's K s against the
/// "+ K ζ" of τ — and (K, D, J, the gains diagonal)
///
/// ```text
/// L̇ = −rᵀ(K_r + D − D² K_ζ K⁻¹) r − ζᵀ K K_ζ ζ − sᵀ K_s s − rᵀ D K⁻¹ u̇
/// ```
///
/// negative definite but for the last term: the damper's share D K⁻¹ u̇ of
/// the transmitted torque along the virtual motion, left out of θ_a
/// because it would make θ_a depend on θ̈ — D/K ≈ 0.6 ms on the UR16e's
/// and the planar arm's base joints, so ≈ 0.2 N·m on the UR16e's
/// scenario move, and zero at rest.
///
/// The derivatives come from the model, not from differences: q̈ =
/// M⁻¹(τ_s − C q̇ − g) at the measured state; q⃛ = M⁻¹(τ̇_s − Ṁ q̈ −
/// d/dt(C q̇ + g)) with τ̇_s = K(θ̇ − q̇) + D(θ̈ − q̈), θ̈ from the motor
/// equation with the last command (the one sample old torque enters only
/// through D); f, ḟ and f̈ from Newton–Euler in second-order dual numbers
/// along q(t) (q, q̇, q̈), q̇(t) (q̇, q̈, q⃛), q̈_r(t) (q̈_r, q⃛_r, Λe⃛), the
/// reference giving up to q⃛_d and its fourth derivative taken as 0 (it
/// would enter τ only through J K⁻¹ M, ≈ 3·10⁻⁴ s² on the UR16e's
/// shoulder). f = M q̈_r + C(q,q̇)q̇ + g + C(q,q̇)r: one pass, and C(q,q̇)r,
/// the symmetric Christoffel form, by polarization of Newton–Euler's
/// c(v) = C(q,v)v in two more: [c(q̇ + r) − c(q̇ − r)]/4.
///
/// Internal signals: `error` e, `r`, `u`, `theta_a`, `y_d`, `zeta` ζ, `s`.
#[derive(Debug, Clone)]
pub struct Backstepping {
    model: Robot,
    stiffness: Vec<f64>,
    damping: Vec<f64>,
    rotor_inertia: Vec<f64>,
    gains: BacksteppingGains,
    ports: LawPorts,
}

/// The state of a [`Backstepping`] law: the last command, and buffers.
#[derive(Debug, Clone)]
pub struct BacksteppingState {
    /// The torque commanded at the last sample (N·m), for θ̈ in q⃛; none
    /// before the first (θ̈ = 0 then).
    last_tau: Option<Vec<f64>>,
    /// Newton–Euler buffers of the nominal model in f64, first- and
    /// second-order dual numbers: they carry nothing from one sample to
    /// the next.
    f64_dynamics: Workspace,
    dual_dynamics: Workspace<Dual64>,
    dual2_dynamics: Workspace<Dual2_64>,
}

/// The plant outputs a backstepping law measures.
pub(super) const MEASURED: &[&str] = &["q", "qd", "theta", "thetad"];

/// The ports of a backstepping law's internal signals, `n` joints each.
pub(super) fn internal_ports(n: usize) -> Vec<Port> {
    vec![
        Port::new("error", "rad", n, "link tracking error e = q_d − q"),
        Port::new("r", "rad/s", n, "filtered link error r = ė + Λe"),
        Port::new("u", "N·m", n, "desired transmitted torque f + K_r r"),
        Port::new("theta_a", "rad", n, "desired motor angle q + K⁻¹u"),
        Port::new("y_d", "rad/s", n, "virtual control: desired motor velocity"),
        Port::new("zeta", "rad", n, "spring error ζ = θ_a − θ"),
        Port::new("s", "rad/s", n, "motor error s = y_d − θ̇"),
    ]
}

impl Backstepping {
    /// Backstepping with the nominal model `model` (its drives give K, D,
    /// J and the friction).
    ///
    /// # Panics
    /// If a gain does not have one entry per joint of `model` (the scenario
    /// loader checks this before).
    pub fn new(model: Robot, gains: BacksteppingGains) -> Self {
        let n = model.dof();
        let g = &gains;
        assert!(
            [&g.lambda, &g.kr, &g.kz, &g.ks]
                .iter()
                .all(|v| v.len() == n),
            "one gain per joint"
        );
        let drive = |f: fn(&crate::robot::Drive) -> f64| -> Vec<f64> {
            model.joints.iter().map(|j| f(&j.drive)).collect()
        };
        Backstepping {
            stiffness: drive(|d| d.stiffness_nm_per_rad),
            damping: drive(|d| d.damping_nms_per_rad),
            rotor_inertia: drive(|d| d.motor_inertia_kgm2),
            ports: LawPorts::motor_torque(MEASURED, n, internal_ports(n)),
            model,
            gains,
        }
    }

    /// The nominal model.
    pub fn model(&self) -> &Robot {
        &self.model
    }

    /// One sample with auxiliary model terms added (seed eq. 2.7): `f_aux`
    /// (value, first and second time derivative) to f in the virtual
    /// control, `h_aux` to h in the torque (zero for the plain law). Writes
    /// τ into `command` and the internal signals, laid out as
    /// [`internal_ports`], into `internal`.
    pub(super) fn step(
        &self,
        state: &mut BacksteppingState,
        input: &ControlInput,
        (f_aux, h_aux): ([&[f64]; 3], &[f64]),
        command: &mut [f64],
        internal: &mut [f64],
    ) -> Result<(), ControlError> {
        let n = self.model.dof();
        let m = input.measurement;
        let (q, qd, theta, thetad) = (m.get("q"), m.get("qd"), m.get("theta"), m.get("thetad"));
        let reference = input.reference;
        let (k, d, j) = (&self.stiffness, &self.damping, &self.rotor_inertia);
        let g = &self.gains;
        let gravity = self.model.gravity_mps2;

        // The model's accelerations at the measured state.
        let spring: Vec<f64> = (0..n)
            .map(|i| k[i] * (theta[i] - q[i]) + d[i] * (thetad[i] - qd[i]))
            .collect();
        let friction: Vec<f64> = (0..n)
            .map(|i| rotor_friction(&self.model.joints[i].drive, thetad[i]))
            .collect();
        let mut bias = vec![0.0; n];
        let zero = vec![0.0; n];
        state
            .f64_dynamics
            .inverse_dynamics(q, qd, &zero, &gravity, &mut bias);
        let mass = state
            .f64_dynamics
            .mass_matrix(q)
            .clone()
            .cholesky()
            .ok_or_else(|| {
                ControlError("the nominal mass matrix is not positive definite".into())
            })?;
        let qdd = mass
            .solve(&DVector::from_fn(n, |i, _| spring[i] - bias[i]))
            .as_slice()
            .to_vec();
        let thetadd: Vec<f64> = match &state.last_tau {
            Some(tau) => (0..n)
                .map(|i| (tau[i] - spring[i] - friction[i]) / j[i])
                .collect(),
            None => zero.clone(),
        };
        // d/dt (M q̈ + C q̇ + g) with q⃛ = 0, then M q⃛ = τ̇_s − that.
        let lift = |a: &[f64], b: &[f64]| -> Vec<Dual64> {
            a.iter().zip(b).map(|(&a, &b)| Dual64::new(a, b)).collect()
        };
        let mut rate = vec![Dual64::from(0.0); n];
        state.dual_dynamics.inverse_dynamics(
            &lift(q, qd),
            &lift(qd, &qdd),
            &lift(&qdd, &zero),
            &gravity,
            &mut rate,
        );
        let qddd = mass
            .solve(&DVector::from_fn(n, |i, _| {
                k[i] * (thetad[i] - qd[i]) + d[i] * (thetadd[i] - qdd[i]) - rate[i].eps
            }))
            .as_slice()
            .to_vec();

        // Link errors and their rates.
        let mut e = [vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]];
        for i in 0..n {
            e[0][i] = reference.q[i] - q[i];
            e[1][i] = reference.qd[i] - qd[i];
            e[2][i] = reference.qdd[i] - qdd[i];
            e[3][i] = reference.qddd[i] - qddd[i];
        }
        let filtered = |order: usize, i: usize| e[order + 1][i] + g.lambda[i] * e[order][i];
        let r: Vec<f64> = (0..n).map(|i| filtered(0, i)).collect();
        let rd: Vec<f64> = (0..n).map(|i| filtered(1, i)).collect();
        let rdd: Vec<f64> = (0..n).map(|i| filtered(2, i)).collect();

        // f = M q̈_r + C q̇_r + g and its two time derivatives, in Dual2.
        let curve = |a: &[f64], b: &[f64], c: &[f64]| -> Vec<Dual2_64> {
            (0..n).map(|i| Dual2_64::new(a[i], b[i], c[i])).collect()
        };
        let q2 = curve(q, qd, &qdd);
        let qd2 = curve(qd, &qdd, &qddd);
        let qdd_r = curve(
            &(0..n)
                .map(|i| reference.qdd[i] + g.lambda[i] * e[1][i])
                .collect::<Vec<_>>(),
            &(0..n)
                .map(|i| reference.qddd[i] + g.lambda[i] * e[2][i])
                .collect::<Vec<_>>(),
            &(0..n).map(|i| g.lambda[i] * e[3][i]).collect::<Vec<_>>(),
        );
        let r2 = curve(&r, &rd, &rdd);
        let mut f = vec![Dual2_64::from(0.0); n];
        state
            .dual2_dynamics
            .inverse_dynamics(&q2, &qd2, &qdd_r, &gravity, &mut f);
        let zero2 = vec![Dual2_64::from(0.0); n];
        let (mut plus, mut minus) = (zero2.clone(), zero2.clone());
        let shifted =
            |sign: f64| -> Vec<Dual2_64> { (0..n).map(|i| qd2[i] + r2[i] * sign).collect() };
        state
            .dual2_dynamics
            .inverse_dynamics(&q2, &shifted(1.0), &zero2, &[0.0; 3], &mut plus);
        state
            .dual2_dynamics
            .inverse_dynamics(&q2, &shifted(-1.0), &zero2, &[0.0; 3], &mut minus);

        let [error, r_out, u_out, theta_a_out, y_d_out, zeta_out, s_out] = split7(internal, n);
        for i in 0..n {
            let f = f[i] + (plus[i] - minus[i]) * 0.25;
            let u = f.re + f_aux[0][i] + g.kr[i] * r[i];
            let ud = f.v1 + f_aux[1][i] + g.kr[i] * rd[i];
            let udd = f.v2 + f_aux[2][i] + g.kr[i] * rdd[i];
            let theta_a = q[i] + u / k[i];
            let theta_ad = qd[i] + ud / k[i];
            let theta_add = qdd[i] + udd / k[i];
            let (zeta, zetad) = (theta_a - theta[i], theta_ad - thetad[i]);
            let beta = 1.0 - d[i] * g.kz[i] / k[i];
            let y_d = theta_ad + beta * r[i] + g.kz[i] * zeta;
            let y_dd = theta_add + beta * rd[i] + g.kz[i] * zetad;
            let s = y_d - thetad[i];
            let h = spring[i] + friction[i] + j[i] * y_dd;
            command[i] = h + h_aux[i] + d[i] * r[i] + k[i] * zeta + g.ks[i] * s;
            (error[i], r_out[i], u_out[i]) = (e[0][i], r[i], u);
            (theta_a_out[i], y_d_out[i], zeta_out[i], s_out[i]) = (theta_a, y_d, zeta, s);
        }
        if !command.iter().all(|t| t.is_finite()) {
            return Err(ControlError(format!(
                "backstepping torque is not finite: {command:?}"
            )));
        }
        state.last_tau = Some(command.to_vec());
        Ok(())
    }
}

/// `internal` cut into its seven ports of `n` elements.
fn split7(internal: &mut [f64], n: usize) -> [&mut [f64]; 7] {
    let mut parts = internal[..7 * n].chunks_mut(n);
    std::array::from_fn(|_| parts.next().expect("seven ports"))
}

impl ControlLaw for Backstepping {
    type State = BacksteppingState;

    fn initial_state(&self) -> BacksteppingState {
        BacksteppingState {
            last_tau: None,
            f64_dynamics: Workspace::new(&self.model),
            dual_dynamics: Workspace::new(&self.model),
            dual2_dynamics: Workspace::new(&self.model),
        }
    }

    fn ports(&self) -> &LawPorts {
        &self.ports
    }

    fn update(
        &self,
        state: &mut BacksteppingState,
        input: &ControlInput,
        command: &mut [f64],
        internal: &mut [f64],
    ) -> Result<(), ControlError> {
        let zero = vec![0.0; self.model.dof()];
        self.step(state, input, ([&zero; 3], &zero), command, internal)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::testing::simulate;
    use crate::control::{Controller, Stateful};
    use crate::dynamics::gravity_torque;
    use crate::plant::{FlexibleJointArm, Plant};
    use crate::port::Signals;
    use crate::reference::{Quintic, ReferenceSample, RestToRest};
    use crate::robot::presets;

    /// The planar arm's gains of `scenarios/ctrl_planar_bs_*.toml`.
    fn planar() -> (Robot, BacksteppingGains) {
        let gains = BacksteppingGains {
            lambda: vec![20.0; 2],
            kr: vec![32.0, 2.7],
            kz: vec![100.0; 2],
            ks: vec![50.0, 20.0],
        };
        (presets::planar_2link(), gains)
    }

    #[test]
    fn at_rest_on_its_reference_it_holds_gravity_with_no_error() {
        // θ = q + K⁻¹g(q), everything at rest, q_d = q: τ = g(q), and every
        // error and the desired motor angle are where they must be.
        let (robot, gains) = planar();
        let q0 = [0.4, -0.3];
        let arm = FlexibleJointArm::new(&robot, &q0).unwrap();
        let mut y = arm.outputs().zeros();
        arm.output(&mut y);
        let reference = ReferenceSample {
            q: q0.to_vec(),
            ..ReferenceSample::zeros(2)
        };
        let mut controller = Stateful::new(Backstepping::new(robot.clone(), gains));
        let (mut tau, mut internal) = ([0.0; 2], vec![0.0; 14]);
        let input = ControlInput {
            t_s: 0.0,
            reference: &reference,
            measurement: Signals::new(arm.outputs(), &y),
        };
        controller.update(&input, &mut tau, &mut internal).unwrap();
        let g = gravity_torque(&robot, &q0);
        for i in 0..2 {
            assert!(
                (tau[i] - g[i]).abs() < 1e-9 * g[0].abs(),
                "{tau:?} vs {g:?}"
            );
            assert!((internal[6 + i] - y[4 + i]).abs() < 1e-12, "θ_a is θ");
        }
        for (k, v) in internal
            .iter()
            .enumerate()
            .filter(|(k, _)| !(4..8).contains(k))
        {
            assert!(v.abs() < 1e-9, "internal[{k}] = {v}");
        }
    }

    #[test]
    fn on_the_exact_model_it_tracks_the_move_and_the_error_then_decays_at_the_rate_lambda() {
        let (robot, gains) = planar();
        let q0 = vec![0.0, 0.0];
        let mut plant = FlexibleJointArm::new(&robot, &q0).unwrap();
        let mut controller = Stateful::new(Backstepping::new(robot, gains));
        let reference = RestToRest::new(q0, vec![0.8, -0.6], 0.2, Quintic::new(1.5));
        let run = simulate(&mut plant, &mut controller, &reference, 2.6, 1e-3);
        let worst = run
            .error
            .iter()
            .flatten()
            .fold(0.0f64, |a, e| a.max(e.abs()));
        assert!(worst < 2e-5, "{worst:e} rad during the move");
        // After the move (1.7 s) every neglected term is gone and the
        // linear closed loop is left; with K_r = M_ii Λ the link stage's
        // r and e both decay at Λ = 20 /s, a double pole: e ∝ (a + bt)e^{−Λt},
        // whose log falls at Λ − b/(a + bt), a little slower than Λ.
        let at = |t: f64| run.error[(t * 1e3).round() as usize][0];
        let rate = (at(2.0) / at(2.5)).ln() / 0.5;
        assert!((15.0..=20.5).contains(&rate), "e falls at {rate} /s");
    }

    #[test]
    fn the_virtual_controls_rates_are_their_time_derivatives() {
        // θ̇_a = y_d − (1 − DK_ζ/K) r − K_ζ ζ, from the model's q̈ and dual
        // numbers, against central differences of θ_a along a run on the
        // exact model: O(dt²) apart.
        let (robot, gains) = planar();
        let q0 = vec![0.0, 0.0];
        let mut plant = FlexibleJointArm::new(&robot, &q0).unwrap();
        let law = Backstepping::new(robot.clone(), gains.clone());
        let layout = law.ports().internal.clone();
        let mut controller = Stateful::new(law);
        let reference = RestToRest::new(q0, vec![0.8, -0.6], 0.2, Quintic::new(1.5));
        let dt = 1e-3;
        let run = simulate(&mut plant, &mut controller, &reference, 1.5, dt);
        let port = |name: &str, k: usize, i: usize| run.internal[k][layout.range(name).unwrap()][i];
        let mut worst: f64 = 0.0;
        for k in 400..1400 {
            for i in 0..2 {
                let d = &robot.joints[i].drive;
                let beta = 1.0 - d.damping_nms_per_rad * gains.kz[i] / d.stiffness_nm_per_rad;
                let rate =
                    port("y_d", k, i) - beta * port("r", k, i) - gains.kz[i] * port("zeta", k, i);
                let difference =
                    (port("theta_a", k + 1, i) - port("theta_a", k - 1, i)) / (2.0 * dt);
                worst = worst.max((rate - difference).abs());
            }
        }
        assert!(worst < 1e-5, "θ̇_a off its difference by {worst:e} rad/s");
    }
}

//! The values a scenario may hold: every check that needs more than a type.
//!
//! Each check yields a [`Problem`] naming the field by its dotted path; the
//! loader turns the path back into a line and column.

use super::Problem;
use super::spec::{
    BacksteppingSpec, ControllerSpec, PerJoint, PlantSpec, ReferenceKind, ReferenceSpec,
    RobotChanges, Scenario, ShaperKind, ShapingMethod, ShapingSpace,
};
use crate::metrics;

/// The longest motion a reference may take (s): its profile's powers of
/// the duration stay far from overflowing.
const LONGEST_MOTION_S: f64 = 1e9;

/// Collects problems.
#[derive(Default)]
struct Checks(Vec<Problem>);

impl Checks {
    fn fail(
        &mut self,
        path: impl Into<String>,
        message: impl Into<String>,
        allowed: impl Into<String>,
    ) {
        self.0.push(Problem {
            path: path.into(),
            message: message.into(),
            allowed: allowed.into(),
        });
    }

    fn positive(&mut self, path: &str, value: f64) {
        if !(value.is_finite() && value > 0.0) {
            self.fail(
                path,
                format!("{value} is not allowed"),
                "a finite number > 0",
            );
        }
    }

    fn non_negative(&mut self, path: &str, value: f64) {
        if !(value.is_finite() && value >= 0.0) {
            self.fail(
                path,
                format!("{value} is not allowed"),
                "a finite number ≥ 0",
            );
        }
    }

    /// A per-joint setting: one number, or one per joint, each checked by `each`.
    fn per_joint(
        &mut self,
        path: &str,
        value: &PerJoint,
        joints: usize,
        each: fn(&mut Self, &str, f64),
    ) {
        if value.for_joints(joints).is_none() {
            self.fail(
                path,
                format!("{} values for {joints} joint(s)", value.0.len()),
                format!("one number, or an array of {joints}"),
            );
        }
        for v in &value.0 {
            each(self, path, *v);
        }
    }
}

/// Every problem with the values of a `[plant]` read alone.
pub(super) fn check_plant_alone(plant: &PlantSpec) -> Vec<Problem> {
    let mut c = Checks::default();
    check_plant(&mut c, plant);
    c.0
}

/// Every problem with the values of `scenario` that is found without
/// building it (types, ranges, units, which tables go together); what
/// needs the model, the network, the FMU or the plan is found by
/// [`crate::build::build`].
pub fn check(scenario: &Scenario) -> Vec<Problem> {
    let mut c = Checks::default();
    check_timing(&mut c, scenario);
    check_plant(&mut c, &scenario.plant);
    check_driven(&mut c, scenario);
    let joints = scenario.plant.joints();
    check_controller(&mut c, &scenario.controller, joints);
    check_model_error(&mut c, scenario, joints);
    check_model(&mut c, scenario, joints);
    match &scenario.reference {
        Some(r) => {
            // An open loop commands no joints: its reference, a target to
            // score against, has as many as it says.
            let joints = match scenario.controller {
                ControllerSpec::None(_) => r.from.as_ref().map_or(joints, Vec::len),
                _ => joints,
            };
            check_reference(&mut c, scenario, r, joints);
            check_plan_section(&mut c, scenario, r);
            check_shaper(&mut c, r);
        }
        None if !matches!(scenario.controller, ControllerSpec::None(_)) => c.fail(
            "reference",
            "missing table `[reference]`",
            "a [reference] table (kind, from, to, …): only `[controller] kind = \"none\"` runs \
             without one",
        ),
        None => {}
    }
    check_sensors_and_actuators(&mut c, scenario, joints);
    check_score_settings(&mut c, scenario);
    c.0
}

fn check_timing(c: &mut Checks, s: &Scenario) {
    let t = &s.timing;
    c.positive("duration_s", s.duration_s);
    c.positive("timing.step_s", t.step_s);
    if t.step_s > 0.0 && crate::cosim::whole_nanoseconds(t.step_s).is_none() {
        c.fail(
            "timing.step_s",
            format!("{} s is not a whole number of nanoseconds", t.step_s),
            "a whole number of nanoseconds ≥ 1 ns",
        );
    }
    if let Some(step_ns) = crate::cosim::whole_nanoseconds(t.step_s) {
        let largest_s = (u64::MAX - step_ns) as f64 / 1e9;
        if s.duration_s.is_finite() && s.duration_s > largest_s {
            c.fail(
                "duration_s",
                format!("{} s has more ticks than the clock counts", s.duration_s),
                format!("at most {largest_s:.4e} s at a step of {} s", t.step_s),
            );
        }
    }
    if s.duration_s.is_finite() && t.step_s > 0.0 && s.duration_s < t.step_s {
        c.fail(
            "duration_s",
            format!("{} s is shorter than one step", s.duration_s),
            "at least timing.step_s",
        );
    }
    if t.plant_substeps == 0 {
        c.fail("timing.plant_substeps", "0 substeps", "an integer ≥ 1");
    }
    if let Some(period) = t.controller_period_s {
        let ratio = period / t.step_s;
        if !(period > 0.0 && ratio.round() >= 1.0 && (ratio - ratio.round()).abs() < 1e-9 * ratio) {
            c.fail(
                "timing.controller_period_s",
                format!(
                    "{period} s is not a whole multiple of timing.step_s = {} s",
                    t.step_s
                ),
                "k × timing.step_s for an integer k ≥ 1",
            );
        }
    }
    c.positive("limits.max_abs_output", s.limits.max_abs_output);
}

fn check_plant(c: &mut Checks, plant: &PlantSpec) {
    if let Some(arm) = plant.arm() {
        let dof = arm.robot.robot().dof();
        if arm.initial_q_rad.len() != dof {
            let message = format!(
                "{} angles for the {dof} joints of {:?}",
                arm.initial_q_rad.len(),
                arm.robot
            );
            c.fail(
                "plant.initial_q_rad",
                message,
                format!("an array of {dof} angles (rad)"),
            );
        }
        if arm.tool_m.iter().any(|v| !v.is_finite()) {
            c.fail("plant.tool_m", "not finite", "three finite numbers (m)");
        }
    }
    if let PlantSpec::Fmu(fmu) = plant {
        c.positive("plant.step_timeout_s", fmu.step_timeout_s);
        if fmu.step_timeout_s > 0.0
            && std::time::Duration::try_from_secs_f64(fmu.step_timeout_s).is_err()
        {
            c.fail(
                "plant.step_timeout_s",
                format!("{} s is longer than a timeout can be", fmu.step_timeout_s),
                format!("at most {:e} s", std::time::Duration::MAX.as_secs_f64()),
            );
        }
        if fmu.file.is_some() == fmu.export.is_some() {
            c.fail(
                "plant.file",
                "give exactly one of `file` and `export`",
                "`file = \"X.fmu\"`, or `export = \"SCENARIO.toml\"` for that scenario's plant",
            );
        }
    }
}

fn check_controller(c: &mut Checks, controller: &ControllerSpec, joints: usize) {
    match controller {
        ControllerSpec::Pd(pd) => {
            c.per_joint("controller.kp", &pd.kp, joints, Checks::non_negative);
            c.per_joint("controller.kd", &pd.kd, joints, Checks::non_negative);
        }
        ControllerSpec::ComputedTorque(ct) => {
            c.per_joint("controller.kp", &ct.kp, joints, Checks::positive);
            c.per_joint("controller.kd", &ct.kd, joints, Checks::positive);
        }
        ControllerSpec::Backstepping(b) | ControllerSpec::Neuroadaptive(b) => {
            let gains = [
                ("lambda", &b.lambda),
                ("kr", &b.kr),
                ("kz", &b.kz),
                ("ks", &b.ks),
            ];
            for (name, gain) in gains {
                let path = format!("controller.{name}");
                c.per_joint(&path, gain, joints, Checks::positive);
            }
            let adaptive = matches!(controller, ControllerSpec::Neuroadaptive(_));
            check_adaptation(c, b, adaptive, joints);
        }
        ControllerSpec::None(_) => {}
    }
}

/// The neuroadaptive law's `[controller.network]` and
/// `[controller.adaptation]`: both present, and only for it.
fn check_adaptation(c: &mut Checks, b: &BacksteppingSpec, adaptive: bool, joints: usize) {
    let tables = [
        ("network", b.network.is_some()),
        ("adaptation", b.adaptation.is_some()),
    ];
    for (table, present) in tables {
        match (adaptive, present) {
            (false, true) => c.fail(
                format!("controller.{table}"),
                format!("`[controller.{table}]` is a table of neuroadaptive_backstepping only"),
                "remove it, or kind = \"neuroadaptive_backstepping\"",
            ),
            (true, false) => c.fail(
                "controller",
                format!("missing table `[controller.{table}]`"),
                match table {
                    "network" => "file = \"NET.json\" (of `scenario train`), or neurons = U",
                    _ => "kappa1, kappa2, f1, f2, gamma1, gamma2",
                },
            ),
            _ => {}
        }
    }
    if let (true, Some(a)) = (adaptive, &b.adaptation) {
        for (name, kappa) in [("kappa1", &a.kappa1), ("kappa2", &a.kappa2)] {
            let path = format!("controller.adaptation.{name}");
            c.per_joint(&path, kappa, joints, Checks::positive);
        }
        c.positive("controller.adaptation.f1", a.f1);
        c.positive("controller.adaptation.f2", a.f2);
        c.non_negative("controller.adaptation.gamma1", a.gamma1);
        c.non_negative("controller.adaptation.gamma2", a.gamma2);
        if let Some(filter) = a.filter_rad_s {
            c.positive("controller.adaptation.filter_rad_s", filter);
        }
    }
    if let (true, Some(n)) = (adaptive, &b.network) {
        let training = [
            ("neurons", n.neurons.is_some()),
            ("energy", n.energy.is_some()),
            ("rank", n.rank.is_some()),
            ("placement", n.placement.is_some()),
            ("width_scale", n.width_scale.is_some()),
        ];
        for (name, present) in training {
            if n.file.is_some() && present {
                c.fail(
                    format!("controller.network.{name}"),
                    format!("`{name}` places a network along the reference, but a `file` is given"),
                    "either file = \"NET.json\" or the training settings",
                );
            }
        }
        if n.neurons == Some(0) || n.rank == Some(0) {
            c.fail(
                "controller.network",
                "0 neurons or a plane of rank 0",
                "neurons and rank ≥ 1",
            );
        }
        if let Some(energy) = n.energy.filter(|e| !(*e > 0.0 && *e <= 1.0)) {
            c.fail(
                "controller.network.energy",
                format!("{energy} is not allowed"),
                "a fraction in (0, 1]",
            );
        }
        if let Some(scale) = n.width_scale {
            c.positive("controller.network.width_scale", scale);
        }
    }
}

/// An FMU's inputs, which set its number of joints: some, unless it runs
/// open loop.
fn check_driven(c: &mut Checks, s: &Scenario) {
    let open_loop = matches!(s.controller, ControllerSpec::None(_));
    if let PlantSpec::Fmu(fmu) = &s.plant
        && fmu.inputs.is_empty()
        && !open_loop
    {
        c.fail(
            "plant.inputs",
            "no inputs, and the controller commands one torque per joint",
            "`inputs = { tau = [\"<FMU input>\", …] }`, one per joint; or \
             `[controller] kind = \"none\"` to run the FMU open loop",
        );
    }
}

/// `[model_error]`: an arm plant to apply it to, and values that make one.
fn check_model_error(c: &mut Checks, s: &Scenario, joints: usize) {
    let Some(error) = &s.model_error else {
        return;
    };
    if !matches!(s.plant, PlantSpec::FlexibleJointArm(_)) {
        c.fail(
            "model_error",
            "a model error applies to the Spong arm plant only",
            "plant kind = \"flexible_joint_arm\", or remove [model_error]",
        );
    }
    check_changes(c, &error.changes(), joints);
}

/// `[model]`: a robot of the plant's joints, and values that make one.
fn check_model(c: &mut Checks, s: &Scenario, joints: usize) {
    let Some(model) = &s.model else {
        return;
    };
    let dof = model.robot.robot().dof();
    if dof != joints {
        c.fail(
            "model.robot",
            format!("{:?} has {dof} joints, the plant {joints}", model.robot),
            format!("a robot of {joints} joint(s)"),
        );
    }
    if model.tool_m.iter().any(|v| !v.is_finite()) {
        c.fail("model.tool_m", "not finite", "three finite numbers (m)");
    }
    check_changes(c, &model.changes(), dof);
}

/// Changes to a robot of `joints` joints: positive scales, non-negative
/// friction and payload, one value or one per joint.
fn check_changes(c: &mut Checks, changes: &RobotChanges, joints: usize) {
    for (name, value) in changes.per_joint {
        let Some(value) = value else { continue };
        let each = if name.ends_with("_scale") {
            Checks::positive
        } else {
            Checks::non_negative
        };
        c.per_joint(&format!("{}.{name}", changes.section), value, joints, each);
    }
    c.non_negative(
        &format!("{}.payload_kg", changes.section),
        changes.payload_kg,
    );
}

/// A `planned` reference: a `[plan]`, joint positions, no
/// shaper; and `[plan]` only with one.
fn check_plan_section(c: &mut Checks, s: &Scenario, r: &ReferenceSpec) {
    if r.kind != ReferenceKind::Planned {
        if s.plan.is_some() {
            c.fail(
                "plan",
                "a [plan] without a planned reference",
                "reference kind = \"planned\", or remove [plan]",
            );
        }
        return;
    }
    if s.plan.is_none() {
        c.fail(
            "reference",
            "a planned reference without a [plan] table",
            "a [plan] table (see README, Planning)",
        );
    }
    if r.path.is_some() {
        c.fail(
            "reference.path",
            "a planned reference moves between joint positions",
            "from = […], to = […] instead",
        );
    }
    if r.shaper.is_some() {
        c.fail(
            "reference.shaper",
            "a planned reference is not shaped",
            "remove it",
        );
    }
}

fn check_reference(c: &mut Checks, s: &Scenario, r: &ReferenceSpec, joints: usize) {
    match (&r.path, &r.from, &r.to) {
        (Some(path), from, to) => {
            if from.is_some() || to.is_some() {
                c.fail(
                    "reference.path",
                    "a path and joint positions `from`/`to` both given",
                    "either [reference.path] or from/to",
                );
            }
            if s.plant.arm().is_none() {
                c.fail(
                    "reference.path",
                    "a Cartesian path needs an arm plant",
                    "plant kind = \"flexible_joint_arm\"",
                );
            }
            let points = [("from_m", path.from_m), ("to_m", Some(path.to_m))];
            for (name, point) in points.iter().filter_map(|(n, p)| Some((n, (*p)?))) {
                if point.iter().any(|v| !v.is_finite()) {
                    c.fail(
                        format!("reference.path.{name}"),
                        "not finite",
                        "three finite numbers (m)",
                    );
                }
            }
            let starts_at_its_end = |arm: &super::spec::ArmSpec| {
                arm.initial_q_rad.len() == arm.robot.robot().dof() && path.start_m(arm) == path.to_m
            };
            if s.plant.arm().is_some_and(|arm| starts_at_its_end(&arm)) {
                c.fail(
                    "reference.path.to_m",
                    "the line has no length",
                    "a point other than where the line starts (from_m, or the tool at the initial angles)",
                );
            }
        }
        (None, Some(from), Some(to)) => {
            for (name, values) in [("from", from), ("to", to)] {
                if values.len() != joints {
                    c.fail(
                        format!("reference.{name}"),
                        format!("{} values for {joints} joint(s)", values.len()),
                        format!("an array of {joints} numbers (rad)"),
                    );
                }
                if values.iter().any(|v| !v.is_finite()) {
                    c.fail(
                        format!("reference.{name}"),
                        "not finite",
                        "finite numbers (rad)",
                    );
                }
            }
        }
        (None, from, _) => {
            let missing = if from.is_none() { "from" } else { "to" };
            c.fail(
                "reference",
                format!("missing field `{missing}`"),
                "from = […], to = […] (rad, one per joint), or a [reference.path]",
            );
        }
    }
    c.non_negative("reference.start_s", r.start_s);
    if r.start_s.is_finite() && r.start_s >= s.duration_s {
        c.fail(
            "reference.start_s",
            format!("starts at {} s, after the run ends", r.start_s),
            "less than duration_s",
        );
    }
    let needs = |setting: &str| match (r.kind, setting) {
        (ReferenceKind::Step | ReferenceKind::Planned, _) => false,
        (_, "duration_s") => true,
        (ReferenceKind::Trapezoid | ReferenceKind::SCurve, "accel_fraction") => true,
        (ReferenceKind::SCurve, "jerk_fraction") => true,
        _ => false,
    };
    for (setting, value) in [
        ("duration_s", r.duration_s),
        ("accel_fraction", r.accel_fraction),
        ("jerk_fraction", r.jerk_fraction),
    ] {
        let path = format!("reference.{setting}");
        match value {
            Some(_) if !needs(setting) => c.fail(
                path,
                format!("a {:?} reference has no `{setting}`", r.kind),
                "remove it",
            ),
            None if setting == "duration_s" && needs(setting) => c.fail(
                "reference",
                "missing field `duration_s`",
                "duration_s = a number > 0 (s)",
            ),
            Some(v) if setting == "duration_s" => {
                c.positive(&path, v);
                if v.is_finite() && v > LONGEST_MOTION_S {
                    c.fail(
                        path,
                        format!("{v} s is longer than a motion can be"),
                        format!("at most {LONGEST_MOTION_S:e} s"),
                    );
                }
            }
            Some(v) if !(v > 0.0 && v <= 0.5) => {
                c.fail(path, format!("{v} is not allowed"), "a number in (0, 0.5]")
            }
            _ => {}
        }
    }
}

fn check_shaper(c: &mut Checks, r: &ReferenceSpec) {
    let Some(shaper) = &r.shaper else {
        return;
    };
    c.positive("reference.shaper.freq_hz", shaper.freq_hz);
    if !(0.0..1.0).contains(&shaper.damping) {
        c.fail(
            "reference.shaper.damping",
            format!("{} is not allowed", shaper.damping),
            "a damping ratio in [0, 1)",
        );
    }
    let only = |c: &mut Checks, setting: &str, present: bool, kind: &str| {
        if present {
            c.fail(
                format!("reference.shaper.{setting}"),
                format!("`{setting}` is a setting of {kind} shapers only"),
                "remove it",
            );
        }
    };
    let (is_ei, is_si) = (shaper.kind == ShaperKind::Ei, shaper.kind == ShaperKind::Si);
    only(c, "vtol", shaper.vtol.is_some() && !is_ei, "ei");
    for (setting, present) in [
        ("band_hz", shaper.band_hz.is_some()),
        ("vmax", shaper.vmax.is_some()),
        ("impulses", shaper.impulses.is_some()),
        ("samples", shaper.samples.is_some()),
    ] {
        only(c, setting, present && !is_si, "si");
    }
    if shaper.space == ShapingSpace::Joints {
        if r.path.is_none() {
            c.fail(
                "reference.shaper.space",
                "joint-space shaping of a joint motion is the default shaping",
                "remove it, or give a [reference.path]",
            );
        }
        if shaper.method == ShapingMethod::ModifiedZeroTimeDelay {
            c.fail(
                "reference.shaper.method",
                "modified zero-time-delay shaping is applied to the arc length only",
                "plain or zero_time_delay with space = \"joints\"",
            );
        }
    }
}

fn check_sensors_and_actuators(c: &mut Checks, s: &Scenario, joints: usize) {
    if let Some(e) = &s.sensors.encoder {
        if e.counts_per_rev == Some(0) {
            c.fail(
                "sensors.encoder.counts_per_rev",
                "0 counts",
                "an integer ≥ 1",
            );
        }
        c.non_negative("sensors.encoder.noise_std_rad", e.noise_std_rad);
    }
    if let Some(v) = &s.sensors.velocity {
        c.non_negative(
            "sensors.velocity.noise_std_rad_per_s",
            v.noise_std_rad_per_s,
        );
    }
    if let Some(limit) = &s.actuators.torque_limit_nm {
        c.per_joint("actuators.torque_limit_nm", limit, joints, Checks::positive);
    }
    if let Some(limit) = &s.actuators.torque_rate_limit_nm_per_s {
        c.per_joint(
            "actuators.torque_rate_limit_nm_per_s",
            limit,
            joints,
            Checks::positive,
        );
    }
}

fn check_score_settings(c: &mut Checks, s: &Scenario) {
    let band = s.score.settling_band;
    if !(band > 0.0 && band < 1.0) {
        c.fail(
            "score.settling_band",
            format!("{band} is not allowed"),
            "a fraction in (0, 1), e.g. 0.02",
        );
    }
    for (name, tolerance) in &s.gate {
        if !metrics::SCORE_NAMES.contains(&name.as_str()) {
            c.fail(
                format!("gate.{name}"),
                format!("no score is called `{name}`"),
                metrics::SCORE_NAMES.join(", "),
            );
        }
        c.non_negative(&format!("gate.{name}.abs"), tolerance.abs);
        c.non_negative(&format!("gate.{name}.rel"), tolerance.rel);
    }
}

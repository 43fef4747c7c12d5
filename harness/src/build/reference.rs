//! The reference of a scenario: a profile, shaped or not, along joint
//! positions or a Cartesian line, or a time-optimal plan.

use std::sync::Arc;

use models::Reference;
use models::planning::{ArmPlan, Model, Planned};
use models::reference::{
    CartesianLine, Profile, Quintic, ReferenceError, ReferenceSample, RestToRest, SCurve, Step,
    Trapezoid,
};
use models::shaping::Shaper;
use models::shaping::apply::{
    BoxedProfile, ModifiedZeroTimeDelay, Shaped, ShapedReference, TimeScaled, time_scales,
    zero_time_delay,
};

use super::model::required_arm_model;
use crate::scenario::{
    PathSpec, PlantSpec, Problem, ReferenceKind, ReferenceSpec, Scenario, ShapingMethod,
    ShapingSpace,
};

/// Default acceleration fraction of trapezoid and S-curve references.
const DEFAULT_ACCEL_FRACTION: f64 = 0.25;
/// Default jerk fraction of S-curve references.
const DEFAULT_JERK_FRACTION: f64 = 0.25;
/// How many points of a Cartesian line are checked to be within reach.
const REACH_SAMPLES: usize = 200;

/// A built reference, with its plan when it is planned.
type BuiltReference = (Box<dyn Reference>, Option<Arc<ArmPlan>>);

/// The reference of `scenario`, with its plan when it is planned; an
/// open-loop run without a `[reference]` follows none (no joints).
pub(super) fn reference(scenario: &Scenario) -> Result<BuiltReference, Vec<Problem>> {
    let Some(spec) = &scenario.reference else {
        return Ok((
            Box::new(RestToRest::new(Vec::new(), Vec::new(), 0.0, Step)),
            None,
        ));
    };
    if spec.kind == ReferenceKind::Planned {
        let plan = arm_plan(scenario).map_err(|p| vec![p])?;
        let reference = PlannedReference {
            plan: plan.clone(),
            start_s: spec.start_s,
        };
        return Ok((Box::new(reference), Some(plan)));
    }
    let shaper = match &spec.shaper {
        Some(shaping) => Some(shaping.design().map_err(|e| {
            vec![Problem::new(
                "reference.shaper",
                e.to_string(),
                "a shaper that can be designed",
            )]
        })?),
        None => None,
    };
    let profile = shaped_profile(spec, shaper.clone()).map_err(|message| {
        vec![Problem::new(
            "reference.shaper",
            message,
            "a shaper that can be designed and applied to this motion",
        )]
    })?;
    let Some(path) = &spec.path else {
        let (from, to) = (
            spec.from.clone().unwrap_or_default(),
            spec.to.clone().unwrap_or_default(),
        );
        return Ok((
            Box::new(RestToRest::new(from, to, spec.start_s, profile)),
            None,
        ));
    };
    let line = line(&scenario.plant, path, spec.start_s, profile).map_err(|message| {
        vec![Problem::new(
            "reference.path",
            message,
            "a line the arm reaches all along, from its initial angles",
        )]
    })?;
    let joint_space = spec
        .shaper
        .as_ref()
        .is_some_and(|s| s.space == ShapingSpace::Joints);
    Ok(match shaper.filter(|_| joint_space) {
        Some(shaper) => (Box::new(ShapedReference::new(line, shaper)), None),
        None => (Box::new(line), None),
    })
}

/// When the reference of `scenario` would end without shaping (s).
pub(super) fn unshaped_end_s(scenario: &Scenario, plan: Option<&ArmPlan>) -> f64 {
    let Some(spec) = &scenario.reference else {
        return 0.0;
    };
    match plan {
        Some(plan) => spec.start_s + plan.planned().solution.tf_s,
        None => spec.start_s + profile(spec).duration_s(),
    }
}

/// The plan of a `planned` reference: `[plan]` for the arm model
/// ([`required_arm_model`]) from `reference.from` to `reference.to`, not
/// yet solved.
pub fn arm_plan(scenario: &Scenario) -> Result<Arc<ArmPlan>, Problem> {
    let r = scenario.reference.as_ref();
    let (Some(task), Some(from), Some(to)) = (
        &scenario.plan,
        r.and_then(|r| r.from.as_ref()),
        r.and_then(|r| r.to.as_ref()),
    ) else {
        return Err(Problem::new(
            "reference",
            "a planned reference needs a [plan], `from` and `to`",
            "a [plan] table and joint positions `from`, `to`",
        ));
    };
    let model = required_arm_model(
        scenario,
        "reference.kind",
        "a planned reference needs an arm model to plan on",
    )?;
    ArmPlan::new(task, &model.robot, model.tool_m, from, to)
        .map(Arc::new)
        .map_err(|e| {
            let field = match e.field {
                "from" | "to" => format!("reference.{}", e.field),
                field => format!("plan.{field}"),
            };
            Problem::new(field, e.message, e.allowed)
        })
}

/// The unshaped profile of `spec`, which is not planned.
fn profile(spec: &ReferenceSpec) -> BoxedProfile {
    let duration = spec.duration_s.unwrap_or(0.0);
    let accel = spec.accel_fraction.unwrap_or(DEFAULT_ACCEL_FRACTION);
    match spec.kind {
        ReferenceKind::Step | ReferenceKind::Planned => Box::new(Step),
        ReferenceKind::Trapezoid => Box::new(Trapezoid::new(duration, accel)),
        ReferenceKind::SCurve => {
            let jerk = spec.jerk_fraction.unwrap_or(DEFAULT_JERK_FRACTION);
            Box::new(SCurve::new(duration, accel, jerk))
        }
        ReferenceKind::Quintic => Box::new(Quintic::new(duration)),
    }
}

/// The profile of `spec`, shaped by `shaper` (its `[reference.shaper]`,
/// designed) as the table says when the shaper acts on the profile (a
/// joint motion, or the arc length of a path); for joint-space shaping of
/// a path, only the time scaling.
fn shaped_profile(spec: &ReferenceSpec, shaper: Option<Shaper>) -> Result<BoxedProfile, String> {
    let base = profile(spec);
    let (Some(shaping), Some(shaper)) = (&spec.shaper, shaper) else {
        return Ok(base);
    };
    let (delay, duration) = (shaper.delay_s(), base.duration_s());
    let too_long =
        || format!("the shaper's delay {delay:.4} s is not shorter than the motion's {duration} s");
    if shaping.space == ShapingSpace::Joints {
        let (alpha, _) = time_scales(duration, delay);
        return Ok(match shaping.method {
            ShapingMethod::ZeroTimeDelay if alpha <= 0.0 => return Err(too_long()),
            ShapingMethod::ZeroTimeDelay => Box::new(TimeScaled::new(base, alpha)),
            _ => base,
        });
    }
    Ok(match shaping.method {
        ShapingMethod::Plain => Box::new(Shaped::new(base, shaper)),
        ShapingMethod::ZeroTimeDelay => {
            Box::new(zero_time_delay(base, shaper).ok_or_else(too_long)?)
        }
        ShapingMethod::ModifiedZeroTimeDelay => {
            Box::new(ModifiedZeroTimeDelay::new(base, &shaper, shaping.mode()))
        }
    })
}

/// The Cartesian line of `path` for the arm of `plant`, timed by `profile`,
/// checked to stay within the arm's reach at [`REACH_SAMPLES`] points.
fn line(
    plant: &PlantSpec,
    path: &PathSpec,
    start_s: f64,
    profile: BoxedProfile,
) -> Result<CartesianLine<BoxedProfile>, String> {
    let Some(arm) = plant.arm() else {
        return Err("a Cartesian path needs an arm plant".into());
    };
    let from_m = path.start_m(&arm);
    let line = CartesianLine::new(
        arm.robot(),
        arm.tool_m,
        from_m,
        path.to_m,
        start_s,
        profile,
        &arm.initial_q_rad,
    )
    .ok_or_else(|| format!("the arm cannot reach {from_m:?} from its initial angles"))?;
    match line.unreachable_at(REACH_SAMPLES) {
        Some(s) => Err(format!(
            "the line leaves the arm's reach at normalized arc length {s:.3}"
        )),
        None => Ok(line),
    }
}

/// A planned reference: the plan's joint motion from `start_s`, the plan
/// solved when the motion is first asked for.
struct PlannedReference {
    plan: Arc<ArmPlan>,
    start_s: f64,
}

impl Reference for PlannedReference {
    fn dim(&self) -> usize {
        self.plan.problem().model.dof()
    }

    fn sample(&self, t_s: f64, out: &mut ReferenceSample) -> Result<(), ReferenceError> {
        self.plan
            .planned()
            .trajectory
            .sample(t_s - self.start_s, out)
    }

    fn start_s(&self) -> f64 {
        self.start_s
    }

    fn end_s(&self) -> f64 {
        self.start_s + self.plan.planned().trajectory.duration_s()
    }
}

/// A plan's summary: `{"tf_s", "iterations", "solve_time_s",
/// "max_violation", "status"}` with the violations at and between the knots
/// (`"violation_at_knots"`, `"violation_between_knots"`, each a fraction of
/// its constraint's scale) and the solves it took (`"rounds"`: the first,
/// then each refinement, each `{"tf_s", "iterations",
/// "violation_between_knots"}`), what `scenario plan --json` prints and a run's
/// metadata records.
pub fn plan_summary(planned: &Planned) -> serde_json::Value {
    let r = &planned.solution.report;
    serde_json::json!({
        "tf_s": planned.solution.tf_s,
        "iterations": r.iterations,
        "solve_time_s": r.solve_time_s,
        "max_violation": r.max_violation(),
        "violation_at_knots": r.at_knots.max(),
        "violation_between_knots": r.between_knots.max(),
        "status": r.status.as_str(),
        "rounds": r.rounds.iter().map(|round| serde_json::json!({
            "tf_s": round.tf_s,
            "iterations": round.iterations,
            "violation_between_knots": round.between_knots,
        })).collect::<Vec<_>>(),
    })
}

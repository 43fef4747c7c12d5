//! The 3D picture of a plant as Foxglove's well-known messages:
//! `foxglove.SceneUpdate` (what each body looks like, once) and
//! `foxglove.FrameTransforms` (where each body's frame is, over time).
//!
//! Each body is a frame `world → <body>`; its entity is locked to that
//! frame, so only the transforms change as the arm moves and bends. The
//! JSON schemas are those of `@foxglove/schemas` 2.1.0 (MIT), shipped in
//! `foxglove/`.

use models::plant::{Body, Pose, Shape};
use serde::Serialize;
use serde_json::{Value, json};

use crate::cosim::NS_PER_S;

/// The world frame every body's pose is given in.
pub const WORLD_FRAME: &str = "world";

/// `foxglove.FrameTransforms` schema.
pub const FRAME_TRANSFORMS_SCHEMA: &str = include_str!("foxglove/FrameTransforms.json");
/// `foxglove.SceneUpdate` schema.
pub const SCENE_UPDATE_SCHEMA: &str = include_str!("foxglove/SceneUpdate.json");
/// `foxglove.Log` schema.
pub const LOG_SCHEMA: &str = include_str!("foxglove/Log.json");

fn time(t_ns: u64) -> Value {
    json!({"sec": t_ns / NS_PER_S, "nsec": t_ns % NS_PER_S})
}

fn vector(v: &[f64; 3]) -> Value {
    json!({"x": v[0], "y": v[1], "z": v[2]})
}

/// A pose at `center` with the frame's own orientation.
fn offset(center: &[f64; 3]) -> Value {
    json!({"position": vector(center), "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}})
}

/// A `foxglove.Time`. The fields of these messages are declared in
/// alphabetical order, the order `serde_json`'s maps give the rest of the
/// recording.
#[derive(Serialize)]
struct Time {
    nsec: u64,
    sec: u64,
}

impl Time {
    fn at(t_ns: u64) -> Self {
        Time {
            nsec: t_ns % NS_PER_S,
            sec: t_ns / NS_PER_S,
        }
    }
}

/// A `foxglove.Vector3`.
#[derive(Serialize)]
struct Vector3 {
    x: f64,
    y: f64,
    z: f64,
}

/// A `foxglove.Quaternion`.
#[derive(Serialize)]
struct Quaternion {
    w: f64,
    x: f64,
    y: f64,
    z: f64,
}

/// A `foxglove.FrameTransform`.
#[derive(Serialize)]
struct FrameTransform<'a> {
    child_frame_id: &'a str,
    parent_frame_id: &'a str,
    rotation: Quaternion,
    timestamp: Time,
    translation: Vector3,
}

/// A `foxglove.FrameTransforms`, serialized straight from its fields
/// (it is written every [`super::TF_INTERVAL_NS`]).
#[derive(Serialize)]
pub struct FrameTransforms<'a> {
    transforms: Vec<FrameTransform<'a>>,
}

/// The poses of `bodies` at `t_ns`, as one `foxglove.FrameTransforms`.
pub fn frame_transforms<'a>(t_ns: u64, bodies: &'a [Body], poses: &[Pose]) -> FrameTransforms<'a> {
    let transforms = bodies
        .iter()
        .zip(poses)
        .map(|(body, pose)| {
            let [x, y, z, w] = pose.rotation_xyzw;
            let [tx, ty, tz] = pose.translation_m;
            FrameTransform {
                child_frame_id: &body.name,
                parent_frame_id: WORLD_FRAME,
                rotation: Quaternion { w, x, y, z },
                timestamp: Time::at(t_ns),
                translation: Vector3 {
                    x: tx,
                    y: ty,
                    z: tz,
                },
            }
        })
        .collect();
    FrameTransforms { transforms }
}

/// One entity per body, locked to the body's frame, as one
/// `foxglove.SceneUpdate` at `t_ns` (lifetime 0: until replaced).
pub fn scene_update(t_ns: u64, bodies: &[Body]) -> Value {
    let entities: Vec<Value> = bodies.iter().map(|body| entity(t_ns, body)).collect();
    json!({ "deletions": [], "entities": entities })
}

fn entity(t_ns: u64, body: &Body) -> Value {
    let [r, g, b, a] = body.color_rgba;
    let color = json!({"r": r, "g": g, "b": b, "a": a});
    let (mut cubes, mut spheres, mut cylinders) = (Vec::new(), Vec::new(), Vec::new());
    for shape in &body.shapes {
        match *shape {
            Shape::Cuboid { size_m, center_m } => {
                cubes.push(
                    json!({"pose": offset(&center_m), "size": vector(&size_m), "color": color}),
                );
            }
            Shape::Sphere { radius_m, center_m } => {
                let d = 2.0 * radius_m;
                spheres.push(
                    json!({"pose": offset(&center_m), "size": vector(&[d, d, d]), "color": color}),
                );
            }
            Shape::Cylinder {
                radius_m,
                length_m,
                center_m,
            } => {
                let d = 2.0 * radius_m;
                cylinders.push(json!({
                    "pose": offset(&center_m),
                    "size": vector(&[d, d, length_m]),
                    "bottom_scale": 1.0,
                    "top_scale": 1.0,
                    "color": color,
                }));
            }
        }
    }
    json!({
        "timestamp": time(t_ns),
        "frame_id": body.name,
        "id": body.name,
        "lifetime": {"sec": 0, "nsec": 0},
        "frame_locked": true,
        "metadata": [],
        "arrows": [],
        "cubes": cubes,
        "spheres": spheres,
        "cylinders": cylinders,
        "lines": [],
        "triangles": [],
        "texts": [],
        "models": [],
    })
}

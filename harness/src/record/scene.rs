//! The 3D picture of a plant and the run's log as Foxglove's well-known
//! messages, protobuf-encoded: `foxglove.SceneUpdate` (what each body looks
//! like, once), `foxglove.FrameTransforms` (where each body's frame is,
//! over time) and `foxglove.Log` (the events).
//!
//! Each body is a frame `world → <body>`; its entity is locked to that
//! frame, so only the transforms change as the arm moves and bends.
//! Protobuf rather than JSON because Rerun 0.41 decodes these messages only
//! in protobuf; Foxglove and Lichtblick read either. The types and
//! their schemas (`FileDescriptorSet`s) are those of the `foxglove` crate.

use foxglove::messages::{
    Color, CubePrimitive, CylinderPrimitive, Duration, FrameTransform, FrameTransforms, Log,
    Pose as FoxglovePose, Quaternion, SceneEntity, SceneUpdate, SpherePrimitive, Timestamp,
    Vector3,
};
use models::plant::{Body, Pose, Shape};

use crate::cosim::{Level, NS_PER_S};

/// The world frame every body's pose is given in.
pub const WORLD_FRAME: &str = "world";

/// Simulation time `t_ns` as a `foxglove.Time` (seconds from the run's
/// start, as the log times are).
fn timestamp(t_ns: u64) -> Timestamp {
    let sec = u32::try_from(t_ns / NS_PER_S).expect("a run shorter than 136 years");
    Timestamp::new(sec, (t_ns % NS_PER_S) as u32)
}

fn vector(v: &[f64; 3]) -> Vector3 {
    Vector3 {
        x: v[0],
        y: v[1],
        z: v[2],
    }
}

/// A pose at `center` with the frame's own orientation.
fn offset(center: &[f64; 3]) -> FoxglovePose {
    FoxglovePose {
        position: Some(vector(center)),
        orientation: Some(Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }),
    }
}

/// The poses of `bodies` at `t_ns`, as one `foxglove.FrameTransforms`.
pub fn frame_transforms(t_ns: u64, bodies: &[Body], poses: &[Pose]) -> FrameTransforms {
    let transforms = bodies
        .iter()
        .zip(poses)
        .map(|(body, pose)| {
            let [x, y, z, w] = pose.rotation_xyzw;
            FrameTransform {
                timestamp: Some(timestamp(t_ns)),
                parent_frame_id: WORLD_FRAME.into(),
                child_frame_id: body.name.clone(),
                translation: Some(vector(&pose.translation_m)),
                rotation: Some(Quaternion { x, y, z, w }),
            }
        })
        .collect();
    FrameTransforms { transforms }
}

/// One entity per body, locked to the body's frame, as one
/// `foxglove.SceneUpdate` at `t_ns` (lifetime 0: until replaced).
pub fn scene_update(t_ns: u64, bodies: &[Body]) -> SceneUpdate {
    SceneUpdate {
        deletions: Vec::new(),
        entities: bodies.iter().map(|body| entity(t_ns, body)).collect(),
    }
}

fn entity(t_ns: u64, body: &Body) -> SceneEntity {
    let [r, g, b, a] = body.color_rgba;
    let color = Some(Color { r, g, b, a });
    let mut entity = SceneEntity {
        timestamp: Some(timestamp(t_ns)),
        frame_id: body.name.clone(),
        id: body.name.clone(),
        lifetime: Some(Duration::new(0, 0)),
        frame_locked: true,
        ..SceneEntity::default()
    };
    for shape in &body.shapes {
        match *shape {
            Shape::Cuboid { size_m, center_m } => entity.cubes.push(CubePrimitive {
                pose: Some(offset(&center_m)),
                size: Some(vector(&size_m)),
                color,
            }),
            Shape::Sphere { radius_m, center_m } => {
                let d = 2.0 * radius_m;
                entity.spheres.push(SpherePrimitive {
                    pose: Some(offset(&center_m)),
                    size: Some(vector(&[d, d, d])),
                    color,
                });
            }
            Shape::Cylinder {
                radius_m,
                length_m,
                center_m,
            } => {
                let d = 2.0 * radius_m;
                entity.cylinders.push(CylinderPrimitive {
                    pose: Some(offset(&center_m)),
                    size: Some(vector(&[d, d, length_m])),
                    bottom_scale: 1.0,
                    top_scale: 1.0,
                    color,
                });
            }
        }
    }
    entity
}

/// `message` at `t_ns` as a `foxglove.Log` from settle (its levels are
/// Foxglove's: info 2, warning 3, error 4).
pub fn log(t_ns: u64, level: Level, message: &str) -> Log {
    Log {
        timestamp: Some(timestamp(t_ns)),
        level: level as i32,
        message: message.into(),
        name: "settle".into(),
        file: String::new(),
        line: 0,
    }
}

//! The schemas of the recorded messages: protobuf for the per-tick
//! signals, JSON for the scores.

use std::collections::BTreeMap;

use models::port::Layout;
use prost::Message;
use prost_types::field_descriptor_proto::{Label, Type};
use prost_types::{DescriptorProto, FieldDescriptorProto, FileDescriptorProto, FileDescriptorSet};
use serde_json::{Value, json};

use crate::metrics::{SCORES, Score};

/// The protobuf field number of a layout's `k`-th port (from 0).
pub fn field_number(k: usize) -> u32 {
    u32::try_from(k + 1).expect("a layout of fewer than 2³² ports")
}

/// The schema of a per-tick message in `layout` as MCAP's protobuf profile
/// wants it, a serialized `FileDescriptorSet`: one proto3 file declaring
/// the message `name` (`settle.PlantState`: package `settle`, message
/// `PlantState`) with one `repeated double` field per port, named as the
/// port and numbered by [`field_number`], in the port order. Proto3 packs
/// repeated doubles, so a tick is per port a key, a length and the values
/// as little-endian doubles ([`super::wire`]).
///
/// # Panics
/// If `name` has no package (no dot).
pub fn frame(name: &str, layout: &Layout) -> Vec<u8> {
    let (package, message) = name.rsplit_once('.').expect("a name with its package");
    let field = |(k, port): (usize, &models::port::Port)| FieldDescriptorProto {
        name: Some(port.name.into()),
        number: Some(i32::try_from(field_number(k)).expect("fewer than 2³¹ ports")),
        label: Some(Label::Repeated.into()),
        r#type: Some(Type::Double.into()),
        ..Default::default()
    };
    let file = FileDescriptorProto {
        name: Some(format!("{}.proto", name.replace('.', "/"))),
        package: Some(package.into()),
        message_type: vec![DescriptorProto {
            name: Some(message.into()),
            field: layout.ports().iter().enumerate().map(field).collect(),
            ..Default::default()
        }],
        syntax: Some("proto3".into()),
        ..Default::default()
    };
    FileDescriptorSet { file: vec![file] }.encode_to_vec()
}

/// What the schema cannot say of each port of `layout`, for its channel's
/// metadata: port name → "description (unit)".
pub fn ports(layout: &Layout) -> BTreeMap<String, String> {
    layout
        .ports()
        .iter()
        .map(|p| {
            (
                p.name.to_string(),
                format!("{} ({})", p.description, p.unit),
            )
        })
        .collect()
}

/// The `/metrics` message: the scores of the run, a score left out where it
/// is not defined (a signal that never settles has no settling time).
///
/// Every property has exactly one `type` and every object its
/// `properties`, the form the JSON-schema parsers of Foxglove and
/// Lichtblick accept.
pub fn metrics() -> Value {
    let per_score = |property: fn(&Score) -> Value| -> Value {
        Value::Object(
            SCORES
                .iter()
                .map(|s| (s.name.to_string(), property(s)))
                .collect(),
        )
    };
    json!({
        "title": "settle.Metrics",
        "type": "object",
        "properties": {
            "signal": {"type": "string", "description": "the scored signal (plot path)"},
            "target": {"type": "string", "description": "what it should follow: a plot path, or a constant written as a number"},
            "outcome": {"type": "string", "enum": ["completed", "failed", "interrupted"]},
            "metrics": {
                "type": "object",
                "properties": per_score(|s| json!({"type": "number", "description": s.meaning})),
                "additionalProperties": false,
                "description": "score name → value; a score that is not defined is left out"
            },
            "units": {
                "type": "object",
                "properties": per_score(|s| json!({"type": "string", "description": format!("the unit of {}", s.name)})),
                "additionalProperties": false
            }
        },
        "required": ["signal", "target", "outcome", "metrics", "units"],
        "additionalProperties": false
    })
}

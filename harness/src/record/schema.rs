//! The schemas of the recorded messages: protobuf for the per-tick
//! signals, JSON for the scores.

use std::collections::BTreeMap;

use models::port::Layout;
use prost::Message;
use prost_types::field_descriptor_proto::{Label, Type};
use prost_types::{DescriptorProto, FieldDescriptorProto, FileDescriptorProto, FileDescriptorSet};
use serde_json::{Value, json};

use super::topics;
use crate::metrics::{SCORES, Score};

/// The protobuf field number of a layout's `k`-th port (from 0), and of
/// `settle.Tick`'s `k`-th group.
pub fn field_number(k: usize) -> u32 {
    u32::try_from(k + 1).expect("fewer than 2³² fields")
}

/// The name of each group's message in package `settle`, in
/// [`topics::FRAME`]'s order.
const GROUP_MESSAGES: [&str; 6] = [
    "Reference",
    "PlantState",
    "Sensors",
    "Command",
    "Actuators",
    "ControlInternal",
];

/// The full name of the per-tick message, the `/tick` channel's schema.
pub const TICK: &str = "settle.Tick";

/// The schema of `/tick` as MCAP's protobuf profile wants it, a serialized
/// `FileDescriptorSet`: one proto3 file of package `settle` declaring a
/// message per signal group in `layouts` ([`signals_message`]) and the
/// message `Tick`, whose field `k` (numbered by [`field_number`], named as
/// the group's field, `plant`) is the `k`-th group's message.
pub fn tick(layouts: &[Layout; 6]) -> Vec<u8> {
    let mut messages: Vec<DescriptorProto> = GROUP_MESSAGES
        .iter()
        .zip(layouts)
        .map(|(name, layout)| signals_message(name, layout))
        .collect();
    let group = |(k, (group, message)): (usize, (&&str, &&str))| FieldDescriptorProto {
        name: Some(topics::field(group).expect("a group of /tick").into()),
        number: Some(proto_number(k)),
        label: Some(Label::Optional.into()),
        r#type: Some(Type::Message.into()),
        type_name: Some(format!(".settle.{message}")),
        ..Default::default()
    };
    messages.push(DescriptorProto {
        name: Some("Tick".into()),
        field: topics::FRAME
            .iter()
            .zip(&GROUP_MESSAGES)
            .enumerate()
            .map(group)
            .collect(),
        ..Default::default()
    });
    file_set("settle", messages)
}

/// A serialized `FileDescriptorSet` of one proto3 file declaring `messages`
/// in `package`.
pub fn file_set(package: &str, messages: Vec<DescriptorProto>) -> Vec<u8> {
    let file = FileDescriptorProto {
        name: Some(format!("{package}/tick.proto")),
        package: Some(package.into()),
        message_type: messages,
        syntax: Some("proto3".into()),
        ..Default::default()
    };
    FileDescriptorSet { file: vec![file] }.encode_to_vec()
}

/// The message `name` of a signal group in `layout`: one `repeated double`
/// field per port, named as the port and numbered by [`field_number`], in
/// the port order. Proto3 packs repeated doubles, so a tick is per port a
/// key, a length and the values as little-endian doubles ([`super::wire`]).
pub fn signals_message(name: &str, layout: &Layout) -> DescriptorProto {
    let field = |(k, port): (usize, &models::port::Port)| FieldDescriptorProto {
        name: Some(port.name.into()),
        number: Some(proto_number(k)),
        label: Some(Label::Repeated.into()),
        r#type: Some(Type::Double.into()),
        ..Default::default()
    };
    DescriptorProto {
        name: Some(name.into()),
        field: layout.ports().iter().enumerate().map(field).collect(),
        ..Default::default()
    }
}

/// [`field_number`] as a descriptor holds it.
fn proto_number(k: usize) -> i32 {
    i32::try_from(field_number(k)).expect("fewer than 2³¹ fields")
}

/// What the schema cannot say of each port of the groups in `layouts`, for
/// the `/tick` channel's metadata: `group.port` (`plant.q`) →
/// "description (unit)".
pub fn ports(layouts: &[Layout; 6]) -> BTreeMap<String, String> {
    topics::FRAME
        .iter()
        .zip(layouts)
        .flat_map(|(group, layout)| {
            let field = topics::field(group).expect("a group of /tick");
            layout.ports().iter().map(move |p| {
                (
                    format!("{field}.{}", p.name),
                    format!("{} ({})", p.description, p.unit),
                )
            })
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

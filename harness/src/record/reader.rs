//! Reading a recorded run back: metadata and signals, from the file alone.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use prost::Message;
use prost_types::field_descriptor_proto::{Label, Type};
use prost_types::{DescriptorProto, FieldDescriptorProto, FileDescriptorSet};
use serde_json::Value;

use super::salvage::{Cut, complete_summary, salvage};
use super::{SignalPath, topics, wire};
use crate::cosim::seconds;

/// Why a recording could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The file could not be read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// The file is not a readable MCAP.
    #[error("{}: not a readable MCAP file: {source}", path.display())]
    Mcap {
        /// The file.
        path: PathBuf,
        /// What the reader said.
        source: mcap::McapError,
    },
    /// The file is MCAP but not what settle records.
    #[error("{}: {message}", path.display())]
    Content {
        /// The file.
        path: PathBuf,
        /// What is missing or wrong.
        message: String,
    },
}

/// A recorded run, read whole into memory.
pub struct Recording {
    path: PathBuf,
    bytes: Vec<u8>,
    metadata: BTreeMap<String, BTreeMap<String, String>>,
    cut: Option<Cut>,
    /// Whether the signals are on `/tick` (else a topic per group).
    ticks: bool,
}

/// One port at every tick: the times (s) and one vector per tick.
pub type Vectors = (Vec<f64>, Vec<Vec<f64>>);

/// Where a signal group is in a recording.
struct Source<'a> {
    /// The topic of its messages.
    topic: &'a str,
    /// The field of those messages that holds the group (`plant` of
    /// `/tick`); `None` where the messages are the group's own.
    field: Option<&'a str>,
}

impl Recording {
    /// Opens the recording at `path` and reads its metadata; a recording
    /// cut short (its run killed) is read up to its last complete chunk,
    /// as [`salvage`] saves it, and says so in [`Recording::cut`].
    pub fn open(path: &Path) -> Result<Self, ReadError> {
        let bytes = std::fs::read(path).map_err(|source| ReadError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let mcap_error = |source| ReadError::Mcap {
            path: path.to_path_buf(),
            source,
        };
        let summary_of = |bytes: &[u8]| {
            mcap::Summary::read(bytes)
                .map_err(mcap_error)?
                .ok_or_else(|| ReadError::Content {
                    path: path.to_path_buf(),
                    message: "no summary section: the run did not finish".into(),
                })
        };
        let (bytes, summary, cut) = match complete_summary(&bytes) {
            Some(summary) => (bytes, summary, None),
            None if bytes.starts_with(mcap::MAGIC) => {
                let (repaired, cut) = salvage(&bytes).map_err(|message| ReadError::Content {
                    path: path.to_path_buf(),
                    message,
                })?;
                let summary = summary_of(&repaired)?;
                (repaired, summary, Some(cut))
            }
            // Not MCAP: the reader's own error says why.
            None => {
                let summary = summary_of(&bytes)?;
                (bytes, summary, None)
            }
        };
        let mut metadata = BTreeMap::new();
        for index in &summary.metadata_indexes {
            let record = mcap::read::metadata(&bytes, index).map_err(mcap_error)?;
            metadata.insert(record.name, record.metadata);
        }
        let ticks = summary.channels.values().any(|c| c.topic == topics::TICK);
        Ok(Recording {
            path: path.to_path_buf(),
            bytes,
            metadata,
            cut,
            ticks,
        })
    }

    /// Where the file was cut short, if it was: what is read of it is what
    /// was whole before the cut.
    pub fn cut(&self) -> Option<&Cut> {
        self.cut.as_ref()
    }

    /// The file read.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Metadata record `name`.
    pub fn metadata(&self, name: &str) -> Result<&BTreeMap<String, String>, ReadError> {
        self.metadata
            .get(name)
            .ok_or_else(|| self.content(format!("no metadata record `{name}`")))
    }

    /// Where signal group `group` (`/tick.plant`, or its topic in a
    /// recording of a topic per group, `/plant/state`) is in this file; a
    /// name that is neither is taken as a topic.
    fn source<'a>(&self, group: &'a str) -> Source<'a> {
        match topics::group_index(group) {
            Some(k) if self.ticks => Source {
                topic: topics::TICK,
                field: topics::field(topics::FRAME[k]),
            },
            Some(k) => Source {
                topic: topics::LEGACY[k],
                field: None,
            },
            None => Source {
                topic: group,
                field: None,
            },
        }
    }

    /// The ports of signal group `group`, in the order recorded (sorted by
    /// name in a recording whose signals are JSON).
    pub fn ports(&self, group: &str) -> Result<Vec<String>, ReadError> {
        let source = self.source(group);
        let stream = mcap::MessageStream::new(&self.bytes).map_err(|e| self.mcap_error(e))?;
        for message in stream {
            let message = message.map_err(|e| self.mcap_error(e))?;
            if message.channel.topic == source.topic {
                let (_, ports) = channel_ports(&message.channel, &message.data, source.field)
                    .map_err(|e| self.content(e))?;
                return Ok(ports.into_iter().map(|(name, _)| name).collect());
            }
        }
        Err(self.content(format!("no messages on {group}")))
    }

    /// The unit of the element at `path`, as its channel's metadata gives
    /// it (`description (unit)` per port, keyed `group.port` on `/tick`);
    /// `None` where the channel says none (a recording whose signals are
    /// JSON).
    pub fn unit(&self, path: &SignalPath) -> Result<Option<String>, ReadError> {
        let summary = mcap::Summary::read(&self.bytes)
            .map_err(|e| self.mcap_error(e))?
            .ok_or_else(|| self.content("no summary".to_string()))?;
        let source = self.source(&path.group);
        let channel = summary
            .channels
            .values()
            .find(|c| c.topic == source.topic)
            .ok_or_else(|| self.content(format!("no channel {}", source.topic)))?;
        let key = match source.field {
            Some(field) => format!("{field}.{}", path.port),
            None => path.port.clone(),
        };
        Ok(channel.metadata.get(&key).and_then(|text| {
            let (_, unit) = text.rsplit_once(" (")?;
            unit.strip_suffix(')').map(str::to_string)
        }))
    }

    /// Port `port` of signal group `group` at every tick: times (s), which
    /// must increase from tick to tick, and one vector per tick. The
    /// group's messages are settle's protobuf signal messages (the port a
    /// `repeated double` field of the group's message), within `/tick` or,
    /// as settle recorded them before, on a topic of their own, protobuf or
    /// JSON objects of arrays.
    pub fn vectors(&self, group: &str, port: &str) -> Result<Vectors, ReadError> {
        let mut read = self.vectors_of(&[(group, port)])?;
        Ok(read.pop().expect("one port asked, one read"))
    }

    /// [`Recording::vectors`] of each `(group, port)` of `wanted`, in
    /// order, read in one pass over the file.
    pub fn vectors_of(&self, wanted: &[(&str, &str)]) -> Result<Vec<Vectors>, ReadError> {
        let sources: Vec<Source<'_>> = wanted.iter().map(|(g, _)| self.source(g)).collect();
        let stream = mcap::MessageStream::new(&self.bytes).map_err(|e| self.mcap_error(e))?;
        let mut decoders: Vec<Option<(u16, Decoder)>> = wanted.iter().map(|_| None).collect();
        let mut read: Vec<Vectors> = vec![(Vec::new(), Vec::new()); wanted.len()];
        for message in stream {
            let message = message.map_err(|e| self.mcap_error(e))?;
            let channel = &message.channel;
            for (k, &(group, port)) in wanted.iter().enumerate() {
                if channel.topic != sources[k].topic {
                    continue;
                }
                let decoder = &mut decoders[k];
                if decoder.as_ref().is_none_or(|(id, _)| *id != channel.id) {
                    let new = Decoder::of(channel, &message.data, sources[k].field, group, port)
                        .map_err(|e| self.content(e))?;
                    *decoder = Some((channel.id, new));
                }
                let (_, decoder) = decoder.as_ref().expect("set for this channel above");
                let vector = decoder
                    .read(&message.data)
                    .map_err(|e| self.content(format!("a message on {group}: {e}")))?;
                read[k].0.push(seconds(message.log_time));
                read[k].1.push(vector);
            }
        }
        for (&(group, _), (times, _)) in wanted.iter().zip(&read) {
            if times.is_empty() {
                return Err(self.content(format!("no messages on {group}")));
            }
            if let Some(k) = (1..times.len()).find(|&k| times[k] <= times[k - 1]) {
                return Err(self.content(format!(
                    "{group}: its log times do not increase (t = {} s, then {} s)",
                    times[k - 1],
                    times[k]
                )));
            }
        }
        Ok(read)
    }

    /// The element `path` over time: times (s) and values.
    pub fn series(&self, path: &SignalPath) -> Result<(Vec<f64>, Vec<f64>), ReadError> {
        let read = self.vectors(&path.group, &path.port)?;
        self.element(path, read)
    }

    /// Element `path.index` of the port `path` names, from its vectors
    /// `read`: times (s) and values.
    pub fn element(
        &self,
        path: &SignalPath,
        (times, vectors): Vectors,
    ) -> Result<(Vec<f64>, Vec<f64>), ReadError> {
        let values = vectors
            .iter()
            .map(|v| v.get(path.index).copied())
            .collect::<Option<Vec<f64>>>()
            .ok_or_else(|| self.content(format!("{path}: index out of range")))?;
        Ok((times, values))
    }

    fn mcap_error(&self, source: mcap::McapError) -> ReadError {
        ReadError::Mcap {
            path: self.path.clone(),
            source,
        }
    }

    fn content(&self, message: String) -> ReadError {
        ReadError::Content {
            path: self.path.clone(),
            message,
        }
    }
}

/// Where one port's values are in a signal channel's messages: in the
/// group's field of each message, if the group is one (`/tick`'s).
struct Decoder {
    group: Option<u32>,
    port: Field,
}

impl Decoder {
    /// Port `port` of the group `field` of `channel`'s messages (the
    /// messages themselves without a field; `first` the first of them),
    /// or why they have none; `group` names the group in that error.
    fn of(
        channel: &mcap::Channel,
        first: &[u8],
        field: Option<&str>,
        group: &str,
        port: &str,
    ) -> Result<Self, String> {
        let (number, ports) = channel_ports(channel, first, field)?;
        if let Some((_, found)) = ports.iter().find(|(name, _)| name == port) {
            return Ok(Decoder {
                group: number,
                port: found.clone(),
            });
        }
        let names: Vec<&str> = ports.iter().map(|(name, _)| name.as_str()).collect();
        Err(format!(
            "{group} has no port `{port}` (its ports: {})",
            names.join(", ")
        ))
    }

    /// The port's values in one message.
    fn read(&self, data: &[u8]) -> Result<Vec<f64>, String> {
        match self.group {
            Some(number) => self.port.read(&wire::message(data, number)?),
            None => self.port.read(data),
        }
    }
}

/// Where one port's values are in a signal group's message.
#[derive(Clone)]
enum Field {
    /// Field `number` of settle's protobuf signal message.
    Protobuf(u32),
    /// The array under key `port` of a JSON object.
    Json(String),
}

impl Field {
    /// The port's values in one group's message.
    fn read(&self, data: &[u8]) -> Result<Vec<f64>, String> {
        match self {
            Field::Protobuf(number) => wire::doubles(data, *number),
            Field::Json(port) => {
                let value: Value =
                    serde_json::from_slice(data).map_err(|e| format!("not JSON: {e}"))?;
                value[port.as_str()]
                    .as_array()
                    .and_then(|a| a.iter().map(Value::as_f64).collect::<Option<Vec<f64>>>())
                    .ok_or_else(|| format!("no numeric port `{port}`"))
            }
        }
    }
}

/// The ports of a signal group, each with where it is in the group's message.
type Ports = Vec<(String, Field)>;

/// The ports of a signal group and where each is in its messages, with the
/// number of the group's field in `channel`'s messages if `field` names
/// one: from the schema of a protobuf channel, in the order recorded; from
/// the keys of the first message (`first`) of a JSON one, sorted. An error
/// names what the channel holds if it holds no such group.
fn channel_ports(
    channel: &mcap::Channel,
    first: &[u8],
    field: Option<&str>,
) -> Result<(Option<u32>, Ports), String> {
    let topic = &channel.topic;
    let schema = channel.schema.as_deref();
    let schema_name = schema.map_or("no schema", |s| s.name.as_str());
    let not_signals = || {
        format!(
            "{topic} holds {} messages ({schema_name}), not {}",
            channel.message_encoding,
            field.map_or("a signal topic".to_string(), |f| format!(
                "a signal group {f}"
            ))
        )
    };
    match (channel.message_encoding.as_str(), schema, field) {
        ("protobuf", Some(schema), _) => {
            let in_schema = |e: String| format!("{topic}'s schema {}: {e}", schema.name);
            let (number, message) = match field {
                Some(field) => {
                    let (number, message) =
                        group_field(&schema.data, &schema.name, field).map_err(in_schema)?;
                    (Some(number), message)
                }
                None => (None, schema.name.clone()),
            };
            let fields = signal_fields(&schema.data, &message).map_err(in_schema)?;
            if fields.is_empty() && field.is_none() {
                return Err(not_signals());
            }
            let ports = fields
                .into_iter()
                .map(|(name, number)| (name, Field::Protobuf(number)))
                .collect();
            Ok((number, ports))
        }
        ("json", _, None) => {
            let value: Value = serde_json::from_slice(first)
                .map_err(|e| format!("a message on {topic} is not JSON: {e}"))?;
            let object = value.as_object().ok_or_else(not_signals)?;
            let ports = object
                .keys()
                .map(|k| (k.clone(), Field::Json(k.clone())))
                .collect();
            Ok((None, ports))
        }
        _ => Err(not_signals()),
    }
}

/// The number and the message type (package and message) of the message
/// field `field` of message `name` in a serialized `FileDescriptorSet`.
fn group_field(data: &[u8], name: &str, field: &str) -> Result<(u32, String), String> {
    let message = message_type(data, name)?;
    let found = message
        .field
        .iter()
        .find(|f| f.name() == field && f.r#type() == Type::Message)
        .ok_or_else(|| format!("{name} has no message field {field}"))?;
    let number = u32::try_from(found.number()).map_err(|_| format!("field {field}'s number"))?;
    Ok((
        number,
        found.type_name().trim_start_matches('.').to_string(),
    ))
}

/// The message `name` (package and message, `settle.PlantState`) of a
/// serialized `FileDescriptorSet`.
fn message_type(data: &[u8], name: &str) -> Result<DescriptorProto, String> {
    let set =
        FileDescriptorSet::decode(data).map_err(|e| format!("not a FileDescriptorSet: {e}"))?;
    set.file
        .into_iter()
        .flat_map(|file| {
            let package = file.package().to_string();
            file.message_type
                .into_iter()
                .map(move |m| (format!("{package}.{}", m.name()), m))
        })
        .find_map(|(full, m)| (full.trim_start_matches('.') == name).then_some(m))
        .ok_or_else(|| format!("declares no message {name}"))
}

/// The `repeated double` fields of message `name` in a serialized
/// `FileDescriptorSet`, name and number: the ports of a settle signal
/// message, none in any other.
fn signal_fields(data: &[u8], name: &str) -> Result<Vec<(String, u32)>, String> {
    let message = message_type(data, name)?;
    Ok(message
        .field
        .iter()
        .filter(|f| is_signal(f))
        .filter_map(|f| Some((f.name().to_string(), u32::try_from(f.number()).ok()?)))
        .collect())
}

/// Whether a field holds a port's values: a `repeated double`.
fn is_signal(field: &FieldDescriptorProto) -> bool {
    field.r#type() == Type::Double && field.label() == Label::Repeated
}

#[cfg(test)]
mod tests {
    use std::io::Cursor;

    use mcap::records::MessageHeader;

    use super::super::schema;
    use super::*;

    /// A recording of two messages on `/plant/state`, in `encoding` with
    /// `schema` (name, encoding, data), written by the mcap crate alone.
    fn recording(encoding: &str, schema: (&str, &str, &[u8]), messages: [&[u8]; 2]) -> Recording {
        recording_on("/plant/state", &BTreeMap::new(), encoding, schema, messages)
    }

    /// A recording of two messages on `topic`, its channel's metadata
    /// `metadata`, otherwise as [`recording`].
    fn recording_on(
        topic: &str,
        metadata: &BTreeMap<String, String>,
        encoding: &str,
        schema: (&str, &str, &[u8]),
        messages: [&[u8]; 2],
    ) -> Recording {
        let mut mcap = mcap::Writer::new(Cursor::new(Vec::new())).unwrap();
        let (name, schema_encoding, data) = schema;
        let schema_id = mcap.add_schema(name, schema_encoding, data).unwrap();
        let channel = mcap
            .add_channel(schema_id, topic, encoding, metadata)
            .unwrap();
        for (k, data) in messages.into_iter().enumerate() {
            let t_ns = k as u64 * 1_000_000;
            let header = MessageHeader {
                channel_id: channel,
                sequence: k as u32,
                log_time: t_ns,
                publish_time: t_ns,
            };
            mcap.write_to_known_channel(&header, data).unwrap();
        }
        mcap.finish().unwrap();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.mcap");
        std::fs::write(&path, mcap.into_inner().into_inner()).unwrap();
        Recording::open(&path).unwrap()
    }

    #[test]
    fn json_signals_of_earlier_recordings_read_as_the_protobuf_ones() {
        let json = recording(
            "json",
            ("settle.PlantState", "jsonschema", b"{}"),
            [
                br#"{"q":[0.1,-2.0],"tau":[3.0]}"#,
                br#"{"q":[0.2,-1.0],"tau":[4.0]}"#,
            ],
        );
        assert_eq!(json.ports("/plant/state").unwrap(), ["q", "tau"]);
        let (t_s, q) = json.vectors("/plant/state", "q").unwrap();
        assert_eq!(t_s, [0.0, 0.001]);
        assert_eq!(q, [vec![0.1, -2.0], vec![0.2, -1.0]]);

        let layout = models::port::Layout::new(vec![
            models::port::Port::new("q", "rad", 2, ""),
            models::port::Port::new("tau", "N·m", 1, ""),
        ]);
        let encoded = |values: &[f64]| {
            let mut out = Vec::new();
            wire::encode(&models::port::Signals::new(&layout, values), &mut out);
            out
        };
        let schema = schema::file_set(
            "settle",
            vec![schema::signals_message("PlantState", &layout)],
        );
        let (a, b) = (encoded(&[0.1, -2.0, 3.0]), encoded(&[0.2, -1.0, 4.0]));
        let protobuf = recording(
            "protobuf",
            ("settle.PlantState", "protobuf", &schema),
            [&a, &b],
        );
        assert_eq!(protobuf.ports("/plant/state").unwrap(), ["q", "tau"]);
        assert_eq!(protobuf.vectors("/plant/state", "q").unwrap(), (t_s, q));
    }

    #[test]
    fn a_tick_holds_every_group_and_reads_as_a_topic_per_group_did() {
        use models::port::{Layout, Port, Signals};
        let layouts: [Layout; 6] = std::array::from_fn(|k| match k {
            1 => Layout::new(vec![
                Port::new("q", "rad", 2, "angle"),
                Port::new("tau", "N·m", 1, "torque"),
            ]),
            _ => Layout::new(vec![]),
        });
        let tick = |values: &[f64]| {
            let (mut group, mut out) = (Vec::new(), Vec::new());
            for (k, layout) in layouts.iter().enumerate() {
                let group_values = if k == 1 { values } else { &[] };
                wire::encode(&Signals::new(layout, group_values), &mut group);
                wire::put_message(&mut out, schema::field_number(k), &group);
            }
            out
        };
        let (a, b) = (tick(&[0.1, -2.0, 3.0]), tick(&[0.2, -1.0, 4.0]));
        let schema = schema::tick(&layouts);
        let r = recording_on(
            "/tick",
            &schema::ports(&layouts),
            "protobuf",
            (schema::TICK, "protobuf", &schema),
            [&a, &b],
        );
        assert_eq!(r.ports("/tick.plant").unwrap(), ["q", "tau"]);
        assert_eq!(r.ports("/tick.sensors").unwrap(), Vec::<String>::new());
        let expected = (vec![0.0, 0.001], vec![vec![0.1, -2.0], vec![0.2, -1.0]]);
        assert_eq!(r.vectors("/tick.plant", "q").unwrap(), expected);
        // The plan of a recording with a topic per group names a group by
        // its topic: the same group.
        assert_eq!(r.vectors("/plant/state", "q").unwrap(), expected);
        let unit = |path: &str| r.unit(&SignalPath::parse(path).unwrap()).unwrap();
        assert_eq!(unit("/tick.plant.tau[0]").as_deref(), Some("N·m"));
        assert_eq!(unit("/plant/state.q[1]").as_deref(), Some("rad"));
        let error = r.vectors("/tick.plant", "qd").err().unwrap().to_string();
        assert!(
            error.ends_with("/tick.plant has no port `qd` (its ports: q, tau)"),
            "{error}"
        );
    }

    #[test]
    fn a_port_that_is_not_there_is_named_beside_the_ports_that_are() {
        let json = recording(
            "json",
            ("settle.PlantState", "jsonschema", b"{}"),
            [br#"{"q":[0.1]}"#, br#"{"q":[0.2]}"#],
        );
        let error = json
            .vectors("/plant/state", "qd")
            .err()
            .unwrap()
            .to_string();
        assert!(
            error.ends_with("/plant/state has no port `qd` (its ports: q)"),
            "{error}"
        );
        let error = json.vectors("/sensors", "q").err().unwrap().to_string();
        assert!(error.ends_with("no messages on /sensors"), "{error}");
    }

    #[test]
    fn a_message_that_breaks_its_schema_fails_the_read_with_where() {
        let layout = models::port::Layout::new(vec![models::port::Port::new("q", "rad", 1, "")]);
        let schema = schema::file_set(
            "settle",
            vec![schema::signals_message("PlantState", &layout)],
        );
        let good = [0x0a, 8, 0, 0, 0, 0, 0, 0, 0xf0, 0x3f];
        let cut: &[u8] = &good[..6];
        let bad = recording(
            "protobuf",
            ("settle.PlantState", "protobuf", &schema),
            [&good, cut],
        );
        let error = bad.vectors("/plant/state", "q").err().unwrap().to_string();
        assert!(
            error.ends_with("a message on /plant/state: the message ends 4 bytes short"),
            "{error}"
        );
    }
}

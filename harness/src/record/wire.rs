//! The protobuf wire form of the per-tick messages (protobuf's "Encoding"
//! guide, protobuf.dev/programming-guides/encoding): each port a packed
//! `repeated double`, that is a key (field number << 3 | 2, a varint), the
//! byte length (a varint) and the values as little-endian IEEE doubles.
//! A tick nests each group as a length-delimited field. A few dozen
//! lines do it: prost's own field encoders are not public API, and
//! the messages' fields are known only when a run assembles its layouts.

use models::port::Signals;

use super::schema::field_number;

/// Wire type 0: a varint.
const VARINT: u64 = 0;
/// Wire type 1: a 64-bit value, a double standing alone.
const FIXED64: u64 = 1;
/// Wire type 2: length-delimited, here a packed run of doubles.
const LENGTH_DELIMITED: u64 = 2;
/// Wire type 5: a 32-bit value.
const FIXED32: u64 = 5;

/// One group of `signals` into `out` (cleared first), its fields numbered
/// as [`super::schema::signals_message`] declares them. A port of no values
/// is left out, as proto3 leaves out an empty repeated field.
pub fn encode(signals: &Signals, out: &mut Vec<u8>) {
    out.clear();
    for (k, (_, range)) in signals.layout().ranges().enumerate() {
        let values = &signals.values()[range];
        if values.is_empty() {
            continue;
        }
        put_varint(out, u64::from(field_number(k)) << 3 | LENGTH_DELIMITED);
        put_varint(out, 8 * values.len() as u64);
        for v in values {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
}

/// Appends `message`, an encoded message, to `out` as field `number` of
/// the message `out` holds (a key, the length, the bytes): how a
/// `settle.Tick` holds its groups. An empty message is written too, so
/// every tick has every group.
pub fn put_message(out: &mut Vec<u8>, number: u32, message: &[u8]) {
    put_varint(out, u64::from(number) << 3 | LENGTH_DELIMITED);
    put_varint(out, message.len() as u64);
    out.extend_from_slice(message);
}

/// One field of a message as it is on the wire.
enum Value<'a> {
    Varint,
    Fixed64(&'a [u8]),
    LengthDelimited(&'a [u8]),
    Fixed32,
}

/// The fields of `message` in order, number and value; an error where the
/// bytes are not protobuf's.
fn fields(mut message: &[u8]) -> impl Iterator<Item = Result<(u64, Value<'_>), String>> {
    std::iter::from_fn(move || {
        if message.is_empty() {
            return None;
        }
        let field = take_field(&mut message);
        if field.is_err() {
            message = &[];
        }
        Some(field)
    })
}

/// Takes one field off the front of `bytes`.
fn take_field<'a>(bytes: &mut &'a [u8]) -> Result<(u64, Value<'a>), String> {
    let key = take_varint(bytes)?;
    let (field, wire_type) = (key >> 3, key & 7);
    let value = match wire_type {
        VARINT => {
            take_varint(bytes)?;
            Value::Varint
        }
        FIXED64 => Value::Fixed64(take(bytes, 8)?),
        LENGTH_DELIMITED => {
            let len = usize::try_from(take_varint(bytes)?)
                .map_err(|_| "a length beyond memory".to_string())?;
            Value::LengthDelimited(take(bytes, len)?)
        }
        FIXED32 => {
            take(bytes, 4)?;
            Value::Fixed32
        }
        other => {
            return Err(format!(
                "wire type {other} of field {field} is not protobuf's"
            ));
        }
    };
    Ok((field, value))
}

/// The doubles of field `number` in one message, in order, read as any
/// protobuf parser reads a `repeated double`: packed runs and lone doubles
/// alike, concatenated; other fields skipped whatever their wire type.
pub fn doubles(message: &[u8], number: u32) -> Result<Vec<f64>, String> {
    let mut values = Vec::new();
    for field in fields(message) {
        let (field, value) = field?;
        if field != u64::from(number) {
            continue;
        }
        match value {
            Value::Fixed64(bytes) => {
                values.push(f64::from_le_bytes(bytes.try_into().expect("8 bytes")))
            }
            Value::LengthDelimited(bytes) => {
                if bytes.len() % 8 != 0 {
                    return Err(format!(
                        "field {number} packs {} bytes, not a whole number of doubles",
                        bytes.len()
                    ));
                }
                values.extend(
                    bytes
                        .chunks_exact(8)
                        .map(|b| f64::from_le_bytes(b.try_into().expect("8 bytes"))),
                );
            }
            Value::Varint => return Err(not_a(number, "double", VARINT)),
            Value::Fixed32 => return Err(not_a(number, "double", FIXED32)),
        }
    }
    Ok(values)
}

/// The message in field `number` of `message`: every occurrence of the
/// field concatenated, which is how protobuf merges a message field that
/// occurs more than once; empty where the field is absent.
pub fn message(message: &[u8], number: u32) -> Result<Vec<u8>, String> {
    let mut inner = Vec::new();
    for field in fields(message) {
        let (field, value) = field?;
        if field != u64::from(number) {
            continue;
        }
        match value {
            Value::LengthDelimited(bytes) => inner.extend_from_slice(bytes),
            Value::Varint => return Err(not_a(number, "message", VARINT)),
            Value::Fixed64(_) => return Err(not_a(number, "message", FIXED64)),
            Value::Fixed32 => return Err(not_a(number, "message", FIXED32)),
        }
    }
    Ok(inner)
}

/// The error of field `number` not being a `what` but of `wire_type`.
fn not_a(number: u32, what: &str, wire_type: u64) -> String {
    format!("field {number} is not a {what} (wire type {wire_type})")
}

/// Appends `value` as a base-128 varint, low group first.
fn put_varint(out: &mut Vec<u8>, mut value: u64) {
    while value >= 0x80 {
        out.push((value as u8 & 0x7f) | 0x80);
        value >>= 7;
    }
    out.push(value as u8);
}

/// Takes a varint off the front of `bytes`.
fn take_varint(bytes: &mut &[u8]) -> Result<u64, String> {
    let mut value = 0u64;
    for shift in (0..64).step_by(7) {
        let [byte, rest @ ..] = *bytes else {
            return Err("the message ends inside a varint".into());
        };
        *bytes = rest;
        value |= u64::from(byte & 0x7f) << shift;
        if byte & 0x80 == 0 {
            return Ok(value);
        }
    }
    Err("a varint longer than ten bytes".into())
}

/// Takes `n` bytes off the front of `bytes`.
fn take<'a>(bytes: &mut &'a [u8], n: usize) -> Result<&'a [u8], String> {
    if bytes.len() < n {
        return Err(format!("the message ends {} bytes short", n - bytes.len()));
    }
    let (head, rest) = bytes.split_at(n);
    *bytes = rest;
    Ok(head)
}

#[cfg(test)]
mod tests {
    use super::*;
    use models::port::{Layout, Port};

    fn layout() -> Layout {
        Layout::new(vec![
            Port::new("q", "rad", 2, ""),
            Port::new("none", "", 0, ""),
            Port::new("tau", "N·m", 1, ""),
        ])
    }

    #[test]
    fn a_tick_is_packed_doubles_keyed_by_port() {
        let values = [0.1, -2.0, 1e-20];
        let mut out = Vec::new();
        encode(&Signals::new(&layout(), &values), &mut out);
        // Field 1 (q), wire type 2: key 0x0a, 16 bytes; the empty port (field
        // 2) is absent; field 3 (tau): key 0x1a, 8 bytes.
        let mut expected = vec![0x0a, 16];
        expected.extend_from_slice(&0.1f64.to_le_bytes());
        expected.extend_from_slice(&(-2.0f64).to_le_bytes());
        expected.extend_from_slice(&[0x1a, 8]);
        expected.extend_from_slice(&1e-20f64.to_le_bytes());
        assert_eq!(out, expected);
        assert_eq!(doubles(&out, 1).unwrap(), [0.1, -2.0]);
        assert_eq!(doubles(&out, 2).unwrap(), Vec::<f64>::new());
        assert_eq!(doubles(&out, 3).unwrap(), [1e-20]);
    }

    #[test]
    fn lone_doubles_and_other_fields_read_as_protobuf_reads_them() {
        // Field 3 as a lone double, a varint field 4, then field 3 packed:
        // a repeated field is the concatenation of all its occurrences.
        let mut message = vec![0x19];
        message.extend_from_slice(&1.5f64.to_le_bytes());
        message.extend_from_slice(&[0x20, 0x96, 0x01, 0x1a, 8]);
        message.extend_from_slice(&2.5f64.to_le_bytes());
        assert_eq!(doubles(&message, 3).unwrap(), [1.5, 2.5]);
        assert_eq!(
            doubles(&message, 4).unwrap_err(),
            "field 4 is not a double (wire type 0)"
        );
    }

    #[test]
    fn a_cut_message_is_an_error_not_a_short_vector() {
        let mut out = Vec::new();
        encode(&Signals::new(&layout(), &[0.1, -2.0, 3.0]), &mut out);
        let cut = &out[..out.len() - 3];
        assert_eq!(
            doubles(cut, 3).unwrap_err(),
            "the message ends 3 bytes short"
        );
        assert!(
            doubles(&[0x0a, 3, 0, 0, 0], 1)
                .unwrap_err()
                .contains("not a whole number")
        );
        assert!(doubles(&[0x80], 1).unwrap_err().contains("inside a varint"));
    }

    #[test]
    fn a_group_is_a_length_delimited_field_and_reads_back_merged() {
        let mut group = Vec::new();
        encode(&Signals::new(&layout(), &[0.1, -2.0, 3.0]), &mut group);
        let mut tick = Vec::new();
        put_message(&mut tick, 1, &[]);
        put_message(&mut tick, 2, &group);
        // Field 1, empty: key 0x0a and length 0; field 2: key 0x12, its length.
        assert_eq!(tick[..4], [0x0a, 0, 0x12, group.len() as u8]);
        assert_eq!(tick[4..], group);
        assert_eq!(message(&tick, 1).unwrap(), Vec::<u8>::new());
        assert_eq!(message(&tick, 2).unwrap(), group);
        assert_eq!(message(&tick, 3).unwrap(), Vec::<u8>::new());
        // A message field that occurs twice is one message: its repeated
        // fields concatenated.
        let mut second = Vec::new();
        encode(&Signals::new(&layout(), &[4.0, 5.0, 6.0]), &mut second);
        put_message(&mut tick, 2, &second);
        let merged = message(&tick, 2).unwrap();
        assert_eq!(doubles(&merged, 1).unwrap(), [0.1, -2.0, 4.0, 5.0]);
        assert_eq!(
            message(&[0x10, 1], 2).unwrap_err(),
            "field 2 is not a message (wire type 0)"
        );
    }

    #[test]
    fn varints_round_trip_at_their_group_boundaries() {
        for value in [0, 1, 127, 128, 300, 16_383, 16_384, u64::MAX] {
            let mut out = Vec::new();
            put_varint(&mut out, value);
            let mut bytes = out.as_slice();
            assert_eq!(take_varint(&mut bytes).unwrap(), value);
            assert!(bytes.is_empty());
        }
    }
}

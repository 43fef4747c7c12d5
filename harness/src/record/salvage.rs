//! What can be saved of a recording cut short: a run killed mid-write
//! leaves its records up to the last chunk it flushed, then part of a chunk
//! (whose length is still the writer's placeholder) and no summary. The
//! complete records are read front to back and written again, whole, to a
//! new MCAP with its indexes, statistics and summary; the `outcome` record
//! the run never wrote says `interrupted` and where the file was cut.

use std::collections::BTreeMap;
use std::io::Cursor;

use mcap::McapError;
use mcap::read::ChunkReader;
use mcap::records::{Metadata, Record};

use super::writer::{OUTCOME, write_options};
use crate::cosim::seconds;

/// Where a recording was cut, and what was kept of it.
#[derive(Debug, Clone, PartialEq)]
pub struct Cut {
    /// Bytes of the file that were whole records.
    pub kept_bytes: u64,
    /// Bytes of the file.
    pub file_bytes: u64,
    /// Messages kept.
    pub messages: u64,
    /// Log time of the last message kept (ns), none without messages.
    pub last_ns: Option<u64>,
}

impl std::fmt::Display for Cut {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "cut short after byte {} of {}: {} messages kept",
            self.kept_bytes, self.file_bytes, self.messages
        )?;
        if let Some(ns) = self.last_ns {
            write!(f, ", the last at t = {} s", seconds(ns))?;
        }
        Ok(())
    }
}

/// A recording whose summary section is whole: every run that finished.
pub fn is_complete(bytes: &[u8]) -> bool {
    complete_summary(bytes).is_some()
}

/// The summary of a recording whose summary section is whole.
pub(super) fn complete_summary(bytes: &[u8]) -> Option<mcap::Summary> {
    if bytes.len() < 2 * mcap::MAGIC.len() || !bytes.ends_with(mcap::MAGIC) {
        return None;
    }
    mcap::Summary::read(bytes).ok().flatten()
}

/// The complete records of the recording `bytes` (which starts with the
/// MCAP magic but has no readable summary), written again as a complete
/// MCAP, and where the original was cut.
pub fn salvage(bytes: &[u8]) -> Result<(Vec<u8>, Cut), String> {
    let body = bytes
        .strip_prefix(mcap::MAGIC)
        .ok_or("not an MCAP file: it does not start with the MCAP magic")?;
    let mut copy = Copy::new().map_err(|e| e.to_string())?;
    let mut at = 0;
    while let Some((record, len)) = next_record(&body[at..]) {
        if matches!(record, Record::DataEnd(_) | Record::Footer(_)) {
            break;
        }
        let records = match record {
            Record::Chunk { header, data } => match chunk_records(header, &data) {
                Some(records) => records,
                None => break,
            },
            other => vec![other],
        };
        for record in records {
            copy.record(record).map_err(|e| e.to_string())?;
        }
        at += len;
    }
    let cut = Cut {
        kept_bytes: (mcap::MAGIC.len() + at) as u64,
        file_bytes: bytes.len() as u64,
        messages: copy.messages,
        last_ns: copy.last_ns,
    };
    let repaired = copy.finish(&cut).map_err(|e| e.to_string())?;
    Ok((repaired, cut))
}

/// The record at the start of `bytes` and its length on disk, or none if
/// it is not whole (its length runs past the end, or it does not parse).
fn next_record(bytes: &[u8]) -> Option<(Record<'_>, usize)> {
    let opcode = *bytes.first()?;
    let len = u64::from_le_bytes(bytes.get(1..9)?.try_into().ok()?);
    let end = usize::try_from(len).ok()?.checked_add(9)?;
    let record = mcap::parse_record(opcode, bytes.get(9..end)?).ok()?;
    Some((record, end))
}

/// The records of a chunk, or none if it does not decompress whole.
fn chunk_records(header: mcap::records::ChunkHeader, data: &[u8]) -> Option<Vec<Record<'static>>> {
    ChunkReader::new(header, data)
        .ok()?
        .map(|r| r.map(Record::into_owned))
        .collect::<Result<Vec<_>, McapError>>()
        .ok()
}

/// The new file, as the complete records are copied into it.
struct Copy {
    mcap: mcap::Writer<Cursor<Vec<u8>>>,
    has_outcome: bool,
    messages: u64,
    last_ns: Option<u64>,
}

impl Copy {
    fn new() -> Result<Self, McapError> {
        Ok(Copy {
            mcap: write_options().create(Cursor::new(Vec::new()))?,
            has_outcome: false,
            messages: 0,
            last_ns: None,
        })
    }

    /// Copies one record; indexes, statistics and the summary are the new
    /// writer's own.
    fn record(&mut self, record: Record<'_>) -> Result<(), McapError> {
        match record {
            Record::Schema { header, data } => {
                self.mcap
                    .add_schema_with_id(header.id, &header.name, &header.encoding, &data)?;
            }
            Record::Channel(c) => {
                self.mcap.add_channel_with_id(
                    c.id,
                    c.schema_id,
                    &c.topic,
                    &c.message_encoding,
                    &c.metadata,
                )?;
            }
            Record::Message { header, data } => {
                self.mcap.write_to_known_channel(&header, &data)?;
                self.messages += 1;
                self.last_ns = Some(
                    self.last_ns
                        .map_or(header.log_time, |t| t.max(header.log_time)),
                );
            }
            Record::Attachment { header, data, .. } => {
                self.mcap.attach(&mcap::Attachment {
                    log_time: header.log_time,
                    create_time: header.create_time,
                    name: header.name,
                    media_type: header.media_type,
                    data,
                })?;
            }
            Record::Metadata(metadata) => {
                self.has_outcome |= metadata.name == OUTCOME;
                self.mcap.write_metadata(&metadata)?;
            }
            _ => {}
        }
        Ok(())
    }

    /// The `outcome` the run did not write (`interrupted`, at the last
    /// message kept), then the summary; the new file's bytes.
    fn finish(mut self, cut: &Cut) -> Result<Vec<u8>, McapError> {
        if !self.has_outcome {
            let t_s = seconds(cut.last_ns.unwrap_or(0));
            let metadata = BTreeMap::from([
                ("status".to_string(), "interrupted".to_string()),
                ("t_s".to_string(), t_s.to_string()),
                (
                    "reason".to_string(),
                    format!("the recording was {cut}; recovered"),
                ),
            ]);
            self.mcap.write_metadata(&Metadata {
                name: OUTCOME.into(),
                metadata,
            })?;
        }
        self.mcap.finish()?;
        Ok(self.mcap.into_inner().into_inner())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mcap::records::MessageHeader;

    /// A recording of 40 messages on two channels, 10 to a chunk, with a
    /// metadata record and an attachment, written by the mcap crate; and
    /// where each chunk of messages ends (byte offset).
    fn recording() -> (Vec<u8>, Vec<u64>) {
        let mut mcap = write_options().create(Cursor::new(Vec::new())).unwrap();
        let schema = mcap.add_schema("s", "jsonschema", b"{}").unwrap();
        let channels = ["/a", "/b"].map(|t| {
            mcap.add_channel(schema, t, "json", &BTreeMap::new())
                .unwrap()
        });
        mcap.write_metadata(&Metadata {
            name: "scenario".into(),
            metadata: BTreeMap::from([("name".into(), "cut".into())]),
        })
        .unwrap();
        mcap.attach(&mcap::Attachment {
            log_time: 0,
            create_time: 0,
            name: "s.toml".into(),
            media_type: "application/toml".into(),
            data: b"x = 1".into(),
        })
        .unwrap();
        for k in 0..40u64 {
            let header = MessageHeader {
                channel_id: channels[(k % 2) as usize],
                sequence: k as u32,
                log_time: k * 1_000_000,
                publish_time: k * 1_000_000,
            };
            mcap.write_to_known_channel(&header, format!("{{\"k\":{k}}}").as_bytes())
                .unwrap();
            if k % 10 == 9 {
                mcap.flush().unwrap();
            }
        }
        let summary = mcap.finish().unwrap();
        let ends = summary
            .chunk_indexes
            .iter()
            .filter(|c| !c.message_index_offsets.is_empty())
            .map(|c| c.chunk_start_offset + c.chunk_length)
            .collect();
        (mcap.into_inner().into_inner(), ends)
    }

    /// The messages of a complete MCAP: (topic, log time, data).
    fn messages(bytes: &[u8]) -> Vec<(String, u64, Vec<u8>)> {
        mcap::MessageStream::new(bytes)
            .unwrap()
            .map(|m| {
                let m = m.unwrap();
                (m.channel.topic.clone(), m.log_time, m.data.into_owned())
            })
            .collect()
    }

    #[test]
    fn a_cut_file_keeps_every_chunk_before_the_cut_and_nothing_after() {
        let (bytes, chunk_ends) = recording();
        assert!(is_complete(&bytes));
        let all = messages(&bytes);
        assert_eq!(all.len(), 40);
        assert_eq!(chunk_ends.len(), 4);
        for (k, &end) in chunk_ends.iter().enumerate() {
            // Cut right after chunk k, and halfway into the chunk after it.
            let next = chunk_ends.get(k + 1).copied().unwrap_or(bytes.len() as u64);
            for at in [end, end + (next - end) / 2] {
                let cut_bytes = &bytes[..at as usize];
                assert!(!is_complete(cut_bytes));
                let (repaired, cut) = salvage(cut_bytes).unwrap();
                let kept = 10 * (k + 1);
                assert_eq!(messages(&repaired), all[..kept], "cut at byte {at}");
                assert_eq!(cut.messages, kept as u64);
                assert_eq!(cut.last_ns, Some((kept as u64 - 1) * 1_000_000));
                assert_eq!(cut.file_bytes, at);
                let summary = mcap::Summary::read(&repaired).unwrap().unwrap();
                let outcome = summary
                    .metadata_indexes
                    .iter()
                    .map(|i| mcap::read::metadata(&repaired, i).unwrap())
                    .find(|m| m.name == OUTCOME)
                    .unwrap();
                assert_eq!(outcome.metadata["status"], "interrupted");
                assert_eq!(
                    outcome.metadata["t_s"],
                    seconds(cut.last_ns.unwrap()).to_string()
                );
                assert_eq!(summary.attachment_indexes.len(), 1);
                assert_eq!(summary.stats.unwrap().message_count, kept as u64);
            }
        }
    }

    #[test]
    fn a_file_that_is_not_mcap_is_refused() {
        assert!(salvage(b"not an mcap file").is_err());
        assert!(!is_complete(b""));
    }
}

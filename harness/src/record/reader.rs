//! Reading a recorded run back: metadata and signals, from the file alone.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde_json::Value;

use super::SignalPath;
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
}

impl Recording {
    /// Opens the recording at `path` and reads its metadata.
    pub fn open(path: &Path) -> Result<Self, ReadError> {
        let bytes = std::fs::read(path).map_err(|source| ReadError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let mcap_error = |source| ReadError::Mcap {
            path: path.to_path_buf(),
            source,
        };
        let summary = mcap::Summary::read(&bytes)
            .map_err(mcap_error)?
            .ok_or_else(|| ReadError::Content {
                path: path.to_path_buf(),
                message: "no summary section: the run did not finish".into(),
            })?;
        let mut metadata = BTreeMap::new();
        for index in &summary.metadata_indexes {
            let record = mcap::read::metadata(&bytes, index).map_err(mcap_error)?;
            metadata.insert(record.name, record.metadata);
        }
        Ok(Recording {
            path: path.to_path_buf(),
            bytes,
            metadata,
        })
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

    /// Every message on `topic`: log time (ns) and the decoded JSON.
    pub fn messages(&self, topic: &str) -> Result<Vec<(u64, Value)>, ReadError> {
        let stream = mcap::MessageStream::new(&self.bytes).map_err(|source| ReadError::Mcap {
            path: self.path.clone(),
            source,
        })?;
        let mut out = Vec::new();
        for message in stream {
            let message = message.map_err(|source| ReadError::Mcap {
                path: self.path.clone(),
                source,
            })?;
            if message.channel.topic == topic {
                if message.channel.message_encoding != "json" {
                    let schema = message.channel.schema.as_ref().map_or("", |s| s.name.as_str());
                    return Err(self.content(format!(
                        "{topic} holds {} messages ({schema}), not a JSON signal topic",
                        message.channel.message_encoding
                    )));
                }
                let value = serde_json::from_slice(&message.data)
                    .map_err(|e| self.content(format!("a message on {topic} is not JSON: {e}")))?;
                out.push((message.log_time, value));
            }
        }
        Ok(out)
    }

    /// Port `port` of every message on `topic`: times (s) and one vector
    /// per message.
    pub fn vectors(&self, topic: &str, port: &str) -> Result<(Vec<f64>, Vec<Vec<f64>>), ReadError> {
        let messages = self.messages(topic)?;
        if messages.is_empty() {
            return Err(self.content(format!("no messages on {topic}")));
        }
        let mut times = Vec::with_capacity(messages.len());
        let mut values = Vec::with_capacity(messages.len());
        for (t_ns, message) in messages {
            let vector = message[port]
                .as_array()
                .and_then(|a| a.iter().map(Value::as_f64).collect::<Option<Vec<f64>>>())
                .ok_or_else(|| self.content(format!("{topic} has no numeric port `{port}`")))?;
            times.push(seconds(t_ns));
            values.push(vector);
        }
        Ok((times, values))
    }

    /// The element `path` over time: times (s) and values.
    pub fn series(&self, path: &SignalPath) -> Result<(Vec<f64>, Vec<f64>), ReadError> {
        let (times, vectors) = self.vectors(&path.topic, &path.port)?;
        let values = vectors
            .iter()
            .map(|v| v.get(path.index).copied())
            .collect::<Option<Vec<f64>>>()
            .ok_or_else(|| self.content(format!("{path}: index out of range")))?;
        Ok((times, values))
    }

    fn content(&self, message: String) -> ReadError {
        ReadError::Content {
            path: self.path.clone(),
            message,
        }
    }
}

//! rosbag2 bag folder reader (MCAP storage).

use std::collections::HashMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use mcap::sans_io::{LinearReaderOptions, MessageReadEvent, MessageReader};

use crate::metadata::{BagMetadata, TopicInfo};
use crate::BagError;

/// One recorded message.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BagMessage {
    /// Topic name.
    pub topic: Arc<str>,
    /// Message type, `pkg/msg/Type` (the MCAP schema name).
    pub type_name: Arc<str>,
    /// Receive time, ns since the Unix epoch.
    pub log_time_ns: u64,
    /// Publish time, ns since the Unix epoch.
    pub publish_time_ns: u64,
    /// Serialized message incl. the 4-byte CDR encapsulation header.
    pub data: Vec<u8>,
}

/// Counts taken from the MCAP summary's Statistics record.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct McapStats {
    /// Total messages.
    pub message_count: u64,
    /// Messages per topic name.
    pub per_topic: HashMap<String, u64>,
    /// Earliest log time, ns.
    pub message_start_time_ns: u64,
    /// Latest log time, ns.
    pub message_end_time_ns: u64,
}

struct StorageFile {
    name: String,
    bytes: Vec<u8>,
    /// Largest record length the streaming parser may accept (bounds its allocations).
    record_limit: usize,
}

/// A bag folder opened for reading: metadata.yaml plus its storage files.
///
/// The storage files are read into memory on open (simple and panic-free; a recorded
/// flight is tens of MB). Use [`messages`](Self::messages) to iterate in file order.
pub struct BagReader {
    dir: PathBuf,
    metadata: BagMetadata,
    files: Vec<StorageFile>,
    definitions: HashMap<String, String>,
}

impl BagReader {
    /// Opens `dir/metadata.yaml` and the MCAP files it lists.
    pub fn open(dir: &Path) -> Result<BagReader, BagError> {
        let meta_path = dir.join("metadata.yaml");
        let text = fs::read_to_string(&meta_path).map_err(|e| BagError::io(&meta_path, e))?;
        let metadata = BagMetadata::from_yaml(&text)?;
        if metadata.storage_identifier != "mcap" {
            return Err(BagError::UnsupportedStorage(metadata.storage_identifier));
        }
        if !metadata.compression_mode.is_empty() && metadata.compression_mode != "none" {
            return Err(BagError::UnsupportedCompression(metadata.compression_mode));
        }
        let mut files = Vec::with_capacity(metadata.relative_file_paths.len());
        let mut definitions = HashMap::new();
        for rel in &metadata.relative_file_paths {
            // Older rosbag2 wrote `<bag>/<file>`; only the file name is meaningful.
            let name = Path::new(rel)
                .file_name()
                .and_then(|n| n.to_str())
                .ok_or_else(|| BagError::InvalidPath(PathBuf::from(rel)))?
                .to_owned();
            let path = dir.join(&name);
            let bytes = fs::read(&path).map_err(|e| BagError::io(&path, e))?;
            let record_limit = check_chunk_sizes(&name, &bytes)?;
            let summary =
                mcap::read::Summary::read(&bytes).map_err(|source| BagError::CorruptMcap {
                    file: name.clone(),
                    source,
                })?;
            if let Some(summary) = &summary {
                for schema in summary.schemas.values() {
                    if schema.encoding == "ros2msg" {
                        definitions
                            .entry(schema.name.clone())
                            .or_insert_with(|| String::from_utf8_lossy(&schema.data).into_owned());
                    }
                }
            }
            files.push(StorageFile {
                name,
                bytes,
                record_limit,
            });
        }
        Ok(BagReader {
            dir: dir.to_path_buf(),
            metadata,
            files,
            definitions,
        })
    }

    /// The bag folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Parsed metadata.yaml.
    pub fn metadata(&self) -> &BagMetadata {
        &self.metadata
    }

    /// Topics with types, QoS and counts (from metadata.yaml).
    pub fn topics(&self) -> &[TopicInfo] {
        &self.metadata.topics
    }

    /// Message count of `topic` per metadata.yaml.
    pub fn topic_message_count(&self, topic: &str) -> Option<u64> {
        self.metadata
            .topics
            .iter()
            .find(|t| t.name == topic)
            .map(|t| t.message_count)
    }

    /// The `ros2msg` schema text stored for `type_name`, if any.
    pub fn definition(&self, type_name: &str) -> Option<&str> {
        self.definitions.get(type_name).map(String::as_str)
    }

    /// Counts from the MCAP summaries (independent of metadata.yaml), summed over files.
    pub fn mcap_stats(&self) -> Result<McapStats, BagError> {
        let mut out = McapStats {
            message_start_time_ns: u64::MAX,
            ..McapStats::default()
        };
        for StorageFile { name, bytes, .. } in &self.files {
            let corrupt = |source| BagError::CorruptMcap {
                file: name.clone(),
                source,
            };
            let summary = mcap::read::Summary::read(bytes)
                .map_err(corrupt)?
                .ok_or_else(|| BagError::MissingSummary(name.clone()))?;
            let stats = summary
                .stats
                .ok_or_else(|| BagError::MissingSummary(name.clone()))?;
            out.message_count += stats.message_count;
            if stats.message_count > 0 {
                out.message_start_time_ns = out.message_start_time_ns.min(stats.message_start_time);
                out.message_end_time_ns = out.message_end_time_ns.max(stats.message_end_time);
            }
            for (channel_id, count) in &stats.channel_message_counts {
                if let Some(channel) = summary.channels.get(channel_id) {
                    *out.per_topic.entry(channel.topic.clone()).or_insert(0) += count;
                }
            }
        }
        if out.message_count == 0 {
            out.message_start_time_ns = 0;
        }
        Ok(out)
    }

    /// All messages, file by file in file order. Yields an error and then stops at the
    /// first damaged record.
    pub fn messages(&self) -> Messages<'_> {
        Messages {
            reader: self,
            file_index: 0,
            stream: None,
            names: HashMap::new(),
            done: false,
        }
    }
}

/// Largest uncompressed chunk accepted, bytes. rosbag2's presets use at most 4 MiB
/// chunks and this crate 1 MiB; the cap exists because the `mcap` reader allocates a
/// chunk's declared `uncompressed_size` up front, so one corrupt header could abort the
/// process with an out-of-memory error.
pub const MAX_CHUNK_UNCOMPRESSED_BYTES: u64 = 256 * 1024 * 1024;

/// Scans the records (without decompressing) and rejects implausible chunk headers.
/// Returns the record length limit for streaming: the file size or the largest declared
/// uncompressed chunk, whichever is larger.
fn check_chunk_sizes(name: &str, bytes: &[u8]) -> Result<usize, BagError> {
    let mut limit = bytes.len();
    let reader = mcap::read::LinearReader::new(bytes).map_err(|source| BagError::CorruptMcap {
        file: name.to_owned(),
        source,
    })?;
    for record in reader {
        let record = record.map_err(|source| BagError::CorruptMcap {
            file: name.to_owned(),
            source,
        })?;
        if let mcap::records::Record::Chunk { header, .. } = record {
            let plausible = if header.compression.is_empty() {
                header.uncompressed_size == header.compressed_size
            } else {
                header.uncompressed_size <= MAX_CHUNK_UNCOMPRESSED_BYTES
            };
            if !plausible {
                return Err(BagError::ImplausibleChunk {
                    file: name.to_owned(),
                    uncompressed_size: header.uncompressed_size,
                });
            }
            limit = limit.max(usize::try_from(header.uncompressed_size).unwrap_or(usize::MAX));
        }
    }
    Ok(limit)
}

/// Iterator returned by [`BagReader::messages`].
pub struct Messages<'a> {
    reader: &'a BagReader,
    file_index: usize,
    /// Parser of the current file and the bytes not yet fed to it.
    stream: Option<(MessageReader, &'a [u8])>,
    /// channel id -> (topic, type) of the current file, so each message clones two Arcs.
    names: HashMap<u16, (Arc<str>, Arc<str>)>,
    done: bool,
}

impl Messages<'_> {
    fn fail(
        &mut self,
        file: &str,
        source: mcap::McapError,
    ) -> Option<Result<BagMessage, BagError>> {
        self.done = true;
        Some(Err(BagError::CorruptMcap {
            file: file.to_owned(),
            source,
        }))
    }
}

impl Iterator for Messages<'_> {
    type Item = Result<BagMessage, BagError>;

    fn next(&mut self) -> Option<Self::Item> {
        // Drives mcap's sans-io reader ourselves (instead of `mcap::MessageStream`) so we
        // can set a record length limit: without one, a corrupt length inside a compressed
        // chunk makes the parser allocate that length and abort the process.
        let mut empty_reads = 0u32;
        loop {
            if self.done {
                return None;
            }
            let Some(file) = self.reader.files.get(self.file_index) else {
                self.done = true;
                return None;
            };
            let (parser, rest) = self.stream.get_or_insert_with(|| {
                let options =
                    LinearReaderOptions::default().with_record_length_limit(file.record_limit);
                (
                    MessageReader::new_with_options(options),
                    file.bytes.as_slice(),
                )
            });
            match parser.next_event() {
                None => {
                    self.stream = None;
                    self.names.clear();
                    self.file_index += 1;
                }
                Some(Err(source)) => return self.fail(&file.name, source),
                Some(Ok(MessageReadEvent::ReadRequest(need))) => {
                    let n = need.min(rest.len());
                    if n == 0 {
                        empty_reads += 1;
                        if empty_reads > 1 {
                            return self.fail(&file.name, mcap::McapError::UnexpectedEof);
                        }
                    }
                    parser.insert(n).copy_from_slice(&rest[..n]);
                    parser.notify_read(n);
                    *rest = &rest[n..];
                }
                Some(Ok(MessageReadEvent::Message(msg))) => {
                    let (topic, type_name) = self
                        .names
                        .entry(msg.channel.id)
                        .or_insert_with(|| {
                            let type_name =
                                msg.channel.schema.as_ref().map_or("", |s| s.name.as_str());
                            (Arc::from(msg.channel.topic.as_str()), Arc::from(type_name))
                        })
                        .clone();
                    return Some(Ok(BagMessage {
                        topic,
                        type_name,
                        log_time_ns: msg.log_time,
                        publish_time_ns: msg.publish_time,
                        data: msg.data.into_owned(),
                    }));
                }
            }
        }
    }
}

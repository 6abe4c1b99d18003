//! rosbag2 bag folder writer: `<dir>/<dirname>_0.mcap` + `<dir>/metadata.yaml`.

use std::collections::{BTreeMap, HashMap};
use std::fs::{self, File};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use mcap::records::MessageHeader;

use crate::metadata::{BagMetadata, FileInfo, TopicInfo, METADATA_VERSION};
use crate::qos::{serialize_qos_profiles, TopicQos};
use crate::BagError;

/// MCAP chunk compression.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ChunkCompression {
    /// No compression (rosbag2_storage_mcap's own default).
    None,
    /// Zstandard, default level (rosbag2's `zstd_fast`/`zstd_small` presets use this).
    #[default]
    Zstd,
    /// LZ4 frame.
    Lz4,
}

/// Options for [`BagWriter::create`].
#[derive(Debug, Clone)]
pub struct WriterOptions {
    /// Chunk compression.
    pub compression: ChunkCompression,
    /// Target uncompressed chunk size, bytes. A chunk is compressed and written when it
    /// exceeds this, so it bounds both memory and what a crash can lose.
    pub chunk_size_bytes: u64,
    /// Value of `ros_distro` in metadata.
    pub ros_distro: String,
    /// `custom_data` key/values in metadata.
    pub custom_data: BTreeMap<String, String>,
    /// `fsync` the MCAP and metadata.yaml in `finish()`.
    pub sync_on_finish: bool,
}

impl Default for WriterOptions {
    fn default() -> Self {
        WriterOptions {
            compression: ChunkCompression::Zstd,
            chunk_size_bytes: 1024 * 1024,
            ros_distro: "jazzy".to_owned(),
            custom_data: BTreeMap::new(),
            sync_on_finish: true,
        }
    }
}

/// Handle of a topic added with [`BagWriter::add_topic`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct TopicId(u32);

/// What [`BagWriter::finish`] wrote.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BagSummary {
    /// The bag folder.
    pub dir: PathBuf,
    /// The MCAP file inside it.
    pub mcap_path: PathBuf,
    /// The metadata exactly as written to metadata.yaml.
    pub metadata: BagMetadata,
}

struct TopicState {
    name: String,
    type_name: String,
    qos: TopicQos,
    type_hash: String,
    channel_id: u16,
    count: u64,
}

struct Inner {
    dir: PathBuf,
    file_name: String,
    sync_on_finish: bool,
    ros_distro: String,
    custom_data: BTreeMap<String, String>,
    mcap: mcap::Writer<BufWriter<File>>,
    topics: Vec<TopicState>,
    by_name: HashMap<String, TopicId>,
    schemas: HashMap<String, u16>,
    /// (earliest, latest) log time, ns.
    bounds: Option<(u64, u64)>,
    count: u64,
}

/// Writes one rosbag2 bag folder with MCAP storage.
///
/// Per message, [`write`](Self::write) does an index lookup and appends to the current
/// chunk buffer; compression and disk I/O happen once per chunk. Not `Sync`: use it from
/// one recorder thread.
///
/// Dropping without [`finish`](Self::finish) still finishes the MCAP (summary, footer)
/// and writes metadata.yaml, logging any error with `tracing` since `Drop` cannot return
/// it. A killed process (no `Drop`) leaves an MCAP without summary and no metadata.yaml;
/// call [`flush`](Self::flush) periodically to bound what such a crash loses.
pub struct BagWriter {
    inner: Option<Inner>,
}

/// `pkg/msg/Type` (also `pkg/srv/...`, `pkg/action/...` for introspection topics).
fn valid_type_name(t: &str) -> bool {
    let parts: Vec<&str> = t.split('/').collect();
    let ident = |s: &str| {
        s.chars().next().is_some_and(|c| c.is_ascii_alphabetic())
            && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
    };
    parts.len() == 3 && ident(parts[0]) && ident(parts[1]) && ident(parts[2])
}

impl BagWriter {
    /// Creates the bag folder `dir` (it may exist only if empty) and opens
    /// `<dirname>_0.mcap` in it.
    pub fn create(dir: &Path, options: WriterOptions) -> Result<BagWriter, BagError> {
        let dirname = dir
            .file_name()
            .and_then(|n| n.to_str())
            .filter(|n| !n.is_empty() && *n != "." && *n != "..")
            .ok_or_else(|| BagError::InvalidPath(dir.to_path_buf()))?
            .to_owned();
        match fs::read_dir(dir) {
            Ok(mut entries) => {
                if entries.next().is_some() {
                    return Err(BagError::DirectoryNotEmpty(dir.to_path_buf()));
                }
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                fs::create_dir_all(dir).map_err(|e| BagError::io(dir, e))?;
            }
            Err(e) => return Err(BagError::io(dir, e)),
        }
        let file_name = format!("{dirname}_0.mcap");
        let path = dir.join(&file_name);
        let file = File::create_new(&path).map_err(|e| BagError::io(&path, e))?;
        let compression = match options.compression {
            ChunkCompression::None => None,
            ChunkCompression::Zstd => Some(mcap::Compression::Zstd),
            ChunkCompression::Lz4 => Some(mcap::Compression::Lz4),
        };
        let mcap = mcap::WriteOptions::new()
            .profile("ros2")
            .library(concat!("bag ", env!("CARGO_PKG_VERSION")))
            .compression(compression)
            .chunk_size(Some(options.chunk_size_bytes.max(1)))
            // Compress on the caller's thread: no worker pool per bag, predictable CPU.
            .compression_threads(0)
            .create(BufWriter::with_capacity(256 * 1024, file))?;
        tracing::debug!(path = %path.display(), "opened bag");
        Ok(BagWriter {
            inner: Some(Inner {
                dir: dir.to_path_buf(),
                file_name,
                sync_on_finish: options.sync_on_finish,
                ros_distro: options.ros_distro,
                custom_data: options.custom_data,
                mcap,
                topics: Vec::new(),
                by_name: HashMap::new(),
                schemas: HashMap::new(),
                bounds: None,
                count: 0,
            }),
        })
    }

    fn inner(&mut self) -> Result<&mut Inner, BagError> {
        self.inner.as_mut().ok_or(BagError::Finished)
    }

    /// Adds a topic. `type_name` is `pkg/msg/Type`; `definition_text` is the full
    /// `ros2msg` text including dependencies (see [`crate::ros2msg_full_text`]).
    /// Adding the same name and type again returns the existing id.
    pub fn add_topic(
        &mut self,
        name: &str,
        type_name: &str,
        definition_text: &str,
        qos: TopicQos,
    ) -> Result<TopicId, BagError> {
        self.add_topic_with_hash(name, type_name, definition_text, qos, "")
    }

    /// As [`add_topic`](Self::add_topic), also recording the `RIHS01_…` type
    /// description hash (stored as `type_description_hash` and channel `topic_type_hash`).
    pub fn add_topic_with_hash(
        &mut self,
        name: &str,
        type_name: &str,
        definition_text: &str,
        qos: TopicQos,
        type_description_hash: &str,
    ) -> Result<TopicId, BagError> {
        let inner = self.inner()?;
        if name.is_empty() {
            return Err(BagError::InvalidTopicName(name.to_owned()));
        }
        if !valid_type_name(type_name) {
            return Err(BagError::InvalidTypeName(type_name.to_owned()));
        }
        if let Some(&id) = inner.by_name.get(name) {
            let existing = &inner.topics[id.0 as usize];
            if existing.type_name == type_name {
                return Ok(id);
            }
            return Err(BagError::TopicTypeConflict {
                topic: name.to_owned(),
                existing: existing.type_name.clone(),
                requested: type_name.to_owned(),
            });
        }
        let schema_id = match inner.schemas.get(type_name) {
            Some(&id) => id,
            None => {
                let id = inner
                    .mcap
                    .add_schema(type_name, "ros2msg", definition_text.as_bytes())?;
                inner.schemas.insert(type_name.to_owned(), id);
                id
            }
        };
        // Channel metadata keys as rosbag2_storage_mcap's create_topic writes them.
        let mut metadata = BTreeMap::new();
        metadata.insert(
            "offered_qos_profiles".to_owned(),
            serialize_qos_profiles(&[qos]),
        );
        metadata.insert(
            "topic_type_hash".to_owned(),
            type_description_hash.to_owned(),
        );
        let channel_id = inner.mcap.add_channel(schema_id, name, "cdr", &metadata)?;
        let id = TopicId(u32::try_from(inner.topics.len()).map_err(|_| BagError::TooManyTopics)?);
        inner.topics.push(TopicState {
            name: name.to_owned(),
            type_name: type_name.to_owned(),
            qos,
            type_hash: type_description_hash.to_owned(),
            channel_id,
            count: 0,
        });
        inner.by_name.insert(name.to_owned(), id);
        Ok(id)
    }

    /// Records one message. `log_time_ns` is the receive time (rosbag2 `recv_timestamp`,
    /// what `ros2 bag` orders and reports by), `publish_time_ns` the send time, both ns
    /// since the Unix epoch; `cdr_bytes` is the serialized message incl. its 4-byte
    /// encapsulation header.
    pub fn write(
        &mut self,
        topic: TopicId,
        log_time_ns: u64,
        publish_time_ns: u64,
        cdr_bytes: &[u8],
    ) -> Result<(), BagError> {
        let inner = self.inner()?;
        let state = inner
            .topics
            .get_mut(topic.0 as usize)
            .ok_or(BagError::UnknownTopic(topic.0))?;
        let header = MessageHeader {
            channel_id: state.channel_id,
            // rosbag2 fills this from the message sequence number; per-topic counter here.
            sequence: state.count as u32,
            log_time: log_time_ns,
            publish_time: publish_time_ns,
        };
        inner.mcap.write_to_known_channel(&header, cdr_bytes)?;
        state.count += 1;
        inner.count += 1;
        inner.bounds = Some(match inner.bounds {
            None => (log_time_ns, log_time_ns),
            Some((lo, hi)) => (lo.min(log_time_ns), hi.max(log_time_ns)),
        });
        Ok(())
    }

    /// Closes the current chunk and flushes it to the OS, so a later crash keeps all
    /// messages written so far readable by tools that recover truncated MCAPs.
    pub fn flush(&mut self) -> Result<(), BagError> {
        let inner = self.inner()?;
        inner.mcap.flush()?;
        Ok(())
    }

    /// Messages written so far.
    pub fn message_count(&self) -> u64 {
        self.inner.as_ref().map_or(0, |i| i.count)
    }

    /// Writes the `rosbag2` metadata record, the MCAP summary and metadata.yaml.
    pub fn finish(mut self) -> Result<BagSummary, BagError> {
        match self.inner.take() {
            Some(inner) => inner.finish(),
            None => Err(BagError::Finished),
        }
    }
}

impl Inner {
    fn metadata(&self) -> BagMetadata {
        let (start, end) = self.bounds.unwrap_or((0, 0));
        let duration = end - start;
        BagMetadata {
            version: METADATA_VERSION,
            storage_identifier: "mcap".to_owned(),
            duration_ns: duration,
            starting_time_ns: start,
            message_count: self.count,
            topics: self
                .topics
                .iter()
                .map(|t| TopicInfo {
                    name: t.name.clone(),
                    type_name: t.type_name.clone(),
                    serialization_format: "cdr".to_owned(),
                    offered_qos_profiles: vec![t.qos],
                    type_description_hash: t.type_hash.clone(),
                    message_count: t.count,
                })
                .collect(),
            compression_format: String::new(),
            compression_mode: String::new(),
            relative_file_paths: vec![self.file_name.clone()],
            files: vec![FileInfo {
                path: self.file_name.clone(),
                starting_time_ns: start,
                duration_ns: duration,
                message_count: self.count,
            }],
            custom_data: self.custom_data.clone(),
            ros_distro: self.ros_distro.clone(),
        }
    }

    fn finish(mut self) -> Result<BagSummary, BagError> {
        let metadata = self.metadata();
        // rosbag2 (SequentialWriter::close -> update_metadata) stores the same metadata
        // inside the MCAP so the file alone can be reindexed.
        let record = mcap::records::Metadata {
            name: "rosbag2".to_owned(),
            metadata: BTreeMap::from([(
                "serialized_metadata".to_owned(),
                metadata.to_serialized_metadata(),
            )]),
        };
        self.mcap.write_metadata(&record)?;
        self.mcap.finish()?;
        let mcap_path = self.dir.join(&self.file_name);
        let mut buf = self.mcap.into_inner();
        buf.flush().map_err(|e| BagError::io(&mcap_path, e))?;
        let file = buf
            .into_inner()
            .map_err(|e| BagError::io(&mcap_path, e.into_error()))?;
        if self.sync_on_finish {
            file.sync_all().map_err(|e| BagError::io(&mcap_path, e))?;
        }
        drop(file);

        // Write-then-rename so a reader never sees half a metadata.yaml.
        let meta_path = self.dir.join("metadata.yaml");
        let tmp_path = self.dir.join(".metadata.yaml.tmp");
        {
            let mut f = File::create(&tmp_path).map_err(|e| BagError::io(&tmp_path, e))?;
            f.write_all(metadata.to_yaml().as_bytes())
                .map_err(|e| BagError::io(&tmp_path, e))?;
            if self.sync_on_finish {
                f.sync_all().map_err(|e| BagError::io(&tmp_path, e))?;
            }
        }
        fs::rename(&tmp_path, &meta_path).map_err(|e| BagError::io(&meta_path, e))?;
        tracing::debug!(dir = %self.dir.display(), messages = metadata.message_count, "finished bag");
        Ok(BagSummary {
            dir: self.dir,
            mcap_path,
            metadata,
        })
    }
}

impl Drop for BagWriter {
    fn drop(&mut self) {
        if let Some(inner) = self.inner.take() {
            let dir = inner.dir.clone();
            if let Err(e) = inner.finish() {
                tracing::error!(dir = %dir.display(), error = %e, "bag dropped without finish() and finishing it failed");
            } else {
                tracing::warn!(dir = %dir.display(), "bag dropped without finish(); finished it in Drop");
            }
        }
    }
}

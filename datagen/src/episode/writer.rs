//! [`EpisodeWriter`]: one MCAP episode file, written under a temporary name
//! and published by [`EpisodeWriter::finish`].

use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use foxglove::Encode;
use vtla::episode::FILE_METADATA;
use vtla::episode::format::{
    DEMO_SCHEMA, Domain, FORMAT_VERSION, PROFILE, RECORD_SCHEMA, ROBUSTNESS_SCHEMA,
};

use super::error::{EpisodeWriteError, Result, io};

/// Target uncompressed chunk size (bytes): small enough that reading one
/// record decompresses little, large enough for zstd to share strings.
pub const CHUNK_SIZE: u64 = 256 * 1024;

/// Builder of an [`EpisodeWriter`].
#[derive(Clone, Debug)]
pub struct EpisodeWriterBuilder {
    domain: Domain,
    compression_level: u32,
    chunk_size: u64,
}

impl EpisodeWriterBuilder {
    /// Zstd level (default: 3).
    pub fn compression_level(mut self, level: u32) -> Self {
        self.compression_level = level;
        self
    }

    /// Target chunk size in bytes (default: [`CHUNK_SIZE`]).
    pub fn chunk_size(mut self, bytes: u64) -> Self {
        self.chunk_size = bytes;
        self
    }

    /// Creates `path`'s temporary sibling `.<name>.tmp` with `create_new`;
    /// fails if `path` exists. Nothing appears under `path` before
    /// [`EpisodeWriter::finish`].
    pub fn create(self, path: &Path) -> Result<EpisodeWriter> {
        if path.exists() {
            return Err(EpisodeWriteError::Exists(path.to_owned()));
        }
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "episodes.mcap".into());
        let tmp = path.with_file_name(format!(".{name}.tmp"));
        // A temporary file left by a crashed run is ours to replace.
        if tmp.exists() {
            std::fs::remove_file(&tmp).map_err(io(&tmp))?;
        }
        let file = OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)
            .map_err(io(&tmp))?;
        let opts = mcap::WriteOptions::new()
            .profile(PROFILE)
            .library(format!("vtla-datagen {}", env!("CARGO_PKG_VERSION")))
            .compression(Some(mcap::Compression::Zstd))
            .compression_level(self.compression_level)
            // Single-threaded zstd: multi-threaded output depends on the thread count.
            .compression_threads(0)
            .chunk_size(Some(self.chunk_size));
        let mut w =
            opts.create(BufWriter::new(file))
                .map_err(|source| EpisodeWriteError::Mcap {
                    path: tmp.clone(),
                    source,
                })?;
        let channels =
            Channels::register(&mut w, self.domain).map_err(|source| EpisodeWriteError::Mcap {
                path: tmp.clone(),
                source,
            })?;
        Ok(EpisodeWriter {
            writer: Some(w),
            channels,
            domain: self.domain,
            tmp,
            path: path.to_owned(),
            records: Vec::new(),
            sequence: 0,
        })
    }
}

/// Channel ids by topic, registered in a fixed order (deterministic ids).
struct Channels {
    by_topic: BTreeMap<String, u16>,
    schema_ids: BTreeMap<&'static str, u16>,
}

impl Channels {
    fn register(w: &mut mcap::Writer<BufWriter<File>>, _domain: Domain) -> mcap::McapResult<Self> {
        let mut schema_ids = BTreeMap::new();
        let mut add = |w: &mut mcap::Writer<BufWriter<File>>,
                       key: &'static str,
                       s: Option<foxglove::Schema>|
         -> mcap::McapResult<()> {
            if let Some(s) = s {
                let id = w.add_schema(&s.name, &s.encoding, &s.data)?;
                schema_ids.insert(key, id);
            }
            Ok(())
        };
        // Our versioned JSON schemas, then Foxglove's well-known protobuf ones.
        for (key, name, schema) in [
            ("record", "vtla.Record", RECORD_SCHEMA),
            ("demo", "vtla.Demonstration", DEMO_SCHEMA),
            ("robustness", "vtla.Robustness", ROBUSTNESS_SCHEMA),
        ] {
            let s = foxglove::Schema::new(name, "jsonschema", schema.as_bytes().to_vec());
            add(w, key, Some(s))?;
        }
        add(
            w,
            "image",
            foxglove::messages::CompressedImage::get_schema(),
        )?;
        add(
            w,
            "calibration",
            foxglove::messages::CameraCalibration::get_schema(),
        )?;
        add(w, "scene", foxglove::messages::SceneUpdate::get_schema())?;
        add(w, "tf", foxglove::messages::FrameTransforms::get_schema())?;
        add(w, "log", foxglove::messages::Log::get_schema())?;
        Ok(Channels {
            by_topic: BTreeMap::new(),
            schema_ids,
        })
    }

    fn channel(
        &mut self,
        w: &mut mcap::Writer<BufWriter<File>>,
        topic: &str,
        kind: &'static str,
    ) -> mcap::McapResult<u16> {
        if let Some(&id) = self.by_topic.get(topic) {
            return Ok(id);
        }
        let schema = self.schema_ids.get(kind).copied().unwrap_or(0);
        let encoding = match kind {
            "record" | "demo" | "robustness" => "json",
            _ => "protobuf",
        };
        let id = w.add_channel(schema, topic, encoding, &BTreeMap::new())?;
        self.by_topic.insert(topic.to_owned(), id);
        Ok(id)
    }
}

/// An open episode file. Write messages with [`EpisodeWriter::json`] /
/// [`EpisodeWriter::proto`] (log time = simulation time in ns), mark each
/// record with [`EpisodeWriter::add_record`], then call
/// [`EpisodeWriter::finish`]; dropping it without `finish` leaves only the
/// temporary file.
#[must_use = "call finish() to publish the file"]
pub struct EpisodeWriter {
    writer: Option<mcap::Writer<BufWriter<File>>>,
    channels: Channels,
    domain: Domain,
    tmp: PathBuf,
    path: PathBuf,
    records: Vec<u64>,
    sequence: u32,
}

impl EpisodeWriter {
    /// A builder for `domain`.
    pub fn builder(domain: Domain) -> EpisodeWriterBuilder {
        EpisodeWriterBuilder {
            domain,
            compression_level: 3,
            chunk_size: CHUNK_SIZE,
        }
    }

    fn mcap_err(&self, source: mcap::McapError) -> EpisodeWriteError {
        EpisodeWriteError::Mcap {
            path: self.tmp.clone(),
            source,
        }
    }

    fn write_raw(
        &mut self,
        topic: &str,
        kind: &'static str,
        log_time: u64,
        data: &[u8],
    ) -> Result<()> {
        let Some(w) = self.writer.as_mut() else {
            return Err(EpisodeWriteError::Config("writer already finished".into()));
        };
        let channel_id = match self.channels.channel(w, topic, kind) {
            Ok(id) => id,
            Err(e) => return Err(self.mcap_err(e)),
        };
        self.sequence = self.sequence.wrapping_add(1);
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence: self.sequence,
            log_time,
            publish_time: log_time,
        };
        let r = w.write_to_known_channel(&header, data);
        r.map_err(|e| self.mcap_err(e))
    }

    /// Writes a JSON message (`kind` = `record`, `demo` or `robustness`).
    pub fn json<T: serde::Serialize>(
        &mut self,
        topic: &str,
        kind: &'static str,
        log_time: u64,
        msg: &T,
    ) -> Result<()> {
        let data = serde_json::to_vec(msg).map_err(|e| EpisodeWriteError::Encode {
            topic: topic.to_owned(),
            reason: e.to_string(),
        })?;
        self.write_raw(topic, kind, log_time, &data)
    }

    /// Writes a Foxglove protobuf message (`kind` = `image`, `calibration`,
    /// `scene`, `tf`, `log`).
    pub fn proto<T: Encode>(
        &mut self,
        topic: &str,
        kind: &'static str,
        log_time: u64,
        msg: &T,
    ) -> Result<()> {
        let mut data = Vec::with_capacity(msg.encoded_len().unwrap_or(256));
        msg.encode(&mut data)
            .map_err(|e| EpisodeWriteError::Encode {
                topic: topic.to_owned(),
                reason: e.to_string(),
            })?;
        self.write_raw(topic, kind, log_time, &data)
    }

    /// Notes that record `index` was written (goes into the file metadata).
    pub fn add_record(&mut self, index: u64) {
        self.records.push(index);
    }

    /// Records written so far.
    pub fn records(&self) -> &[u64] {
        &self.records
    }

    /// Writes the metadata and summary, syncs, and moves the file to its
    /// final name (a hard link, so an existing file is never replaced).
    pub fn finish(mut self) -> Result<PathBuf> {
        let Some(mut w) = self.writer.take() else {
            return Err(EpisodeWriteError::Config("writer already finished".into()));
        };
        let records: Vec<String> = self.records.iter().map(u64::to_string).collect();
        let meta = mcap::records::Metadata {
            name: FILE_METADATA.to_owned(),
            metadata: BTreeMap::from([
                ("format_version".to_owned(), FORMAT_VERSION.to_string()),
                ("domain".to_owned(), self.domain.name().to_owned()),
                ("window_ns".to_owned(), self.domain.window_ns().to_string()),
                ("records".to_owned(), records.join(",")),
            ]),
        };
        w.write_metadata(&meta).map_err(|e| self.mcap_err(e))?;
        w.finish().map_err(|e| self.mcap_err(e))?;
        let buf = w.into_inner();
        let file = buf.into_inner().map_err(|e| EpisodeWriteError::Io {
            path: self.tmp.clone(),
            source: e.into_error(),
        })?;
        file.sync_all().map_err(io(&self.tmp))?;
        drop(file);
        publish(&self.tmp, &self.path)?;
        Ok(self.path.clone())
    }
}

/// Moves `tmp` to `path` without ever replacing an existing `path`.
pub fn publish(tmp: &Path, path: &Path) -> Result<()> {
    match std::fs::hard_link(tmp, path) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
            return Err(EpisodeWriteError::Exists(path.to_owned()));
        }
        Err(_) => {
            // File systems without hard links: check, then rename.
            if path.exists() {
                return Err(EpisodeWriteError::Exists(path.to_owned()));
            }
            std::fs::rename(tmp, path).map_err(io(path))?;
            return Ok(());
        }
    }
    std::fs::remove_file(tmp).map_err(io(tmp))
}

/// Writes `bytes` to `path` via a `create_new` temporary and [`publish`]
/// (never replacing); with `replace`, atomically replaces an existing file
/// (used for derived files: `index.json`, `summary.json`).
pub fn write_file(path: &Path, bytes: &[u8], replace: bool) -> Result<()> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.tmp"));
    if tmp.exists() {
        std::fs::remove_file(&tmp).map_err(io(&tmp))?;
    }
    let mut f = OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&tmp)
        .map_err(io(&tmp))?;
    f.write_all(bytes)
        .and_then(|()| f.sync_all())
        .map_err(io(&tmp))?;
    drop(f);
    if replace {
        std::fs::rename(&tmp, path).map_err(io(path))
    } else {
        publish(&tmp, path)
    }
}

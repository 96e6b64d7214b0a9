//! Reading a run's MCAP file back: for `inspect`, `replay`, `export` and `--resume`.
//!
//! The records are walked one by one from the start, so a truncated or corrupted
//! file still yields every frame before the damage, and the damage is reported
//! with its byte offset instead of failing the whole read.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use foxglove::Decode;
use foxglove::messages::PointCloud;
use sph_integrate::Checkpoint;

use crate::stream::{
    DIAGNOSTICS_TOPIC, KIND_WALL, METADATA_NAME, PARTICLES_TOPIC, POINT_FIELDS, POINT_STRIDE, STATE_TOPIC,
    TRANSFORM_TOPIC, WALL_GHOSTS_TOPIC,
};

const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// The channels sph-cli writes.
const TOPICS: [&str; 5] = [PARTICLES_TOPIC, WALL_GHOSTS_TOPIC, TRANSFORM_TOPIC, DIAGNOSTICS_TOPIC, STATE_TOPIC];

#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// `cause` is not a `source`: the message already says it, and error chains would
    /// print it twice.
    #[error("cannot read {path}: {cause}")]
    Io { path: String, cause: std::io::Error },
    #[error("{path} is not an MCAP file (it does not start with the MCAP magic bytes)")]
    NotMcap { path: String },
    #[error("{path}: {message}")]
    Content { path: String, message: String },
}

/// One channel as the file declares it, with its message count.
#[derive(Clone, Debug, PartialEq)]
pub struct ChannelInfo {
    pub topic: String,
    /// Empty when the channel has no schema.
    pub schema_name: String,
    pub schema_encoding: String,
    pub message_encoding: String,
    pub messages: u64,
}

/// One message: its channel (index into [`RunFile::channels`]), log time (ns) and bytes.
#[derive(Clone, Debug)]
pub struct StoredMessage {
    pub channel: usize,
    pub log_time: u64,
    pub data: Vec<u8>,
}

/// A run's file as read: its channels, metadata and messages, and where it is damaged.
#[derive(Debug)]
pub struct RunFile {
    pub path: PathBuf,
    pub size: u64,
    pub channels: Vec<ChannelInfo>,
    /// The [`METADATA_NAME`] record (empty if absent).
    pub metadata: BTreeMap<String, String>,
    pub messages: Vec<StoredMessage>,
    /// What stopped the read before the end, and where; `None` for an intact file.
    pub damage: Option<String>,
    /// Whether the footer was reached (the writer closed the file).
    pub closed: bool,
}

/// The viewer fields of one `/particles` message, as written (float32).
#[derive(Clone, Debug, PartialEq)]
pub struct ParticleFrame {
    /// Simulated time, s.
    pub time: f64,
    /// m (z = 0 in 2D).
    pub position: Vec<[f32; 3]>,
    /// °C.
    pub temperature: Vec<f32>,
    /// kg/m^D.
    pub density: Vec<f32>,
    /// Pa.
    pub pressure: Vec<f32>,
    /// m/s.
    pub speed: Vec<f32>,
    /// `KIND_SOLID`, `KIND_FLUID` or `KIND_WALL`.
    pub kind: Vec<u8>,
    /// Baked red, green, blue, alpha.
    pub colour: Vec<[u8; 4]>,
}

impl ParticleFrame {
    /// The values of a field by its name in the point cloud, if it is one of the four scalars.
    pub fn field(&self, name: &str) -> Option<&[f32]> {
        match name {
            "temperature" => Some(&self.temperature),
            "density" => Some(&self.density),
            "pressure" => Some(&self.pressure),
            "speed" => Some(&self.speed),
            _ => None,
        }
    }

    pub fn is_wall(&self, i: usize) -> bool {
        self.kind[i] == KIND_WALL
    }

    /// Appends the points of `other` (a frame's wall ghosts to its material).
    pub fn extend(&mut self, other: ParticleFrame) {
        self.position.extend(other.position);
        self.temperature.extend(other.temperature);
        self.density.extend(other.density);
        self.pressure.extend(other.pressure);
        self.speed.extend(other.speed);
        self.kind.extend(other.kind);
        self.colour.extend(other.colour);
    }
}

/// Where every particle of a static scene sits (they never move, so `/state` leaves
/// positions out), and its density, rebuilt from the case the file stores.
#[derive(Clone, Debug, PartialEq)]
pub struct StaticLayout {
    /// m, `dimension` values a particle, material first, then wall ghosts.
    pub position: Vec<f64>,
    /// kg/m^D.
    pub density: Vec<f64>,
    pub dimension: usize,
}

impl RunFile {
    /// Reads `path`. Fails only if the file cannot be read or is not MCAP at all;
    /// damage after the start is recorded in [`RunFile::damage`].
    pub fn open(path: &Path) -> Result<RunFile, ReadError> {
        let bytes = std::fs::read(path).map_err(|cause| ReadError::Io { path: path.display().to_string(), cause })?;
        Self::parse(&bytes, path)
    }

    /// Reads a run file's `bytes`; `path` names it in messages. Fails only if the bytes
    /// are not MCAP at all; damage after the start is recorded in [`RunFile::damage`].
    pub fn parse(bytes: &[u8], path: &Path) -> Result<RunFile, ReadError> {
        if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
            return Err(ReadError::NotMcap { path: path.display().to_string() });
        }
        let mut file = RunFile {
            path: path.to_path_buf(),
            size: bytes.len() as u64,
            channels: Vec::new(),
            metadata: BTreeMap::new(),
            messages: Vec::new(),
            damage: None,
            closed: false,
        };
        let mut reader = Walker::default();
        if let Err((offset, message)) = reader.walk(bytes, &mut file) {
            file.damage = Some(format!("{message} (at byte offset {offset} of {})", bytes.len()));
        } else if !file.closed {
            file.damage = Some(format!("the file ends at byte {} without its footer: it was not closed", bytes.len()));
        }
        Ok(file)
    }

    fn content_error(&self, message: String) -> ReadError {
        ReadError::Content { path: self.path.display().to_string(), message }
    }

    fn topic_messages<'a>(&'a self, topic: &'a str) -> impl DoubleEndedIterator<Item = &'a StoredMessage> + 'a {
        self.messages.iter().filter(move |m| self.channels[m.channel].topic == topic)
    }

    /// Log times (ns) of the `/particles` frames, in order.
    pub fn frame_times(&self) -> Vec<u64> {
        self.topic_messages(PARTICLES_TOPIC).map(|m| m.log_time).collect()
    }

    /// Index of the frame nearest to `seconds` of simulated time: the last frame for any
    /// time after it, the first for any time before; `None` for NaN or a file without frames.
    pub fn frame_at_time(&self, seconds: f64) -> Option<usize> {
        let times = self.frame_times();
        if seconds.is_nan() || times.is_empty() {
            return None;
        }
        // Compared in seconds, not ns (1e300 s has no ns value), and clamped to the
        // frames' range, where every difference would round to the same number.
        let at = |k: usize| times[k] as f64 * 1e-9;
        let last = times.len() - 1;
        if seconds >= at(last) {
            return Some(last);
        }
        let after = times.partition_point(|&t| (t as f64 * 1e-9) < seconds);
        if after == 0 {
            return Some(0);
        }
        // Ties go to the earlier frame.
        Some(if seconds - at(after - 1) <= at(after) - seconds { after - 1 } else { after })
    }

    /// The `/particles` message of frame `k`, decoded.
    pub fn particle_frame(&self, k: usize) -> Result<ParticleFrame, ReadError> {
        let count = self.frame_times().len();
        let message = self.topic_messages(PARTICLES_TOPIC).nth(k).ok_or_else(|| {
            self.content_error(format!("frame {k} does not exist ({count} frames, 0 to {})", count.max(1) - 1))
        })?;
        decode_cloud(&message.data, message.log_time).map_err(|e| self.content_error(format!("frame {k}: {e}")))
    }

    /// The wall ghosts of frame `k`: from `/wall_ghosts` where the run wrote it, else
    /// from the frame's full state (which every file holds), as float32 like the cloud.
    pub fn wall_ghost_frame(&self, k: usize) -> Result<ParticleFrame, ReadError> {
        let times = self.frame_times();
        let nanos = *times.get(k).ok_or_else(|| self.content_error(format!("frame {k} does not exist")))?;
        if let Some(m) = self.topic_messages(WALL_GHOSTS_TOPIC).find(|m| m.log_time == nanos) {
            return decode_cloud(&m.data, nanos)
                .map_err(|e| self.content_error(format!("wall ghosts of frame {k}: {e}")));
        }
        let saved = self.checkpoint_at(nanos)?;
        let layout = if saved.position.is_empty() { Some(self.static_layout()?) } else { None };
        let (d, first, n) = (saved.dimension, saved.material_count, saved.temperature.len());
        let position = layout.as_ref().map_or(&saved.position, |l| &l.position);
        let (low, high) = crate::stream::colour_range(self.temperature_range().unwrap_or((0.0, 100.0)));
        let span = high - low;
        let mut frame = ParticleFrame {
            time: nanos as f64 * 1e-9,
            position: Vec::new(),
            temperature: Vec::new(),
            density: Vec::new(),
            pressure: Vec::new(),
            speed: Vec::new(),
            kind: Vec::new(),
            colour: Vec::new(),
        };
        for i in first..n {
            let mut xyz = [0.0f32; 3];
            for (a, c) in xyz.iter_mut().enumerate().take(d) {
                *c = position.get(i * d + a).copied().unwrap_or(f64::NAN) as f32;
            }
            let speed = (0..d).map(|a| saved.velocity.get(i * d + a).map_or(0.0, |v| v * v)).sum::<f64>().sqrt();
            let (density, pressure) = match (&saved.fluid, &layout) {
                (Some(f), _) => (f.density.get(i).copied(), f.pressure.get(i).copied()),
                (None, Some(l)) => (l.density.get(i).copied(), Some(0.0)),
                (None, None) => (None, None),
            };
            let c = crate::picture::colour_map((saved.temperature[i] - low) / span);
            frame.position.push(xyz);
            frame.temperature.push(saved.temperature[i] as f32);
            frame.density.push(density.unwrap_or(f64::NAN) as f32);
            frame.pressure.push(pressure.unwrap_or(f64::NAN) as f32);
            frame.speed.push(speed as f32);
            frame.kind.push(KIND_WALL);
            frame.colour.push([c.0, c.1, c.2, 255]);
        }
        Ok(frame)
    }

    /// The particles of a static scene, rebuilt from the stored case (`case_toml`).
    pub fn static_layout(&self) -> Result<StaticLayout, ReadError> {
        let name = self.path.display().to_string();
        let toml = self.metadata.get("case_toml").ok_or_else(|| self.content_error("no stored case".into()))?;
        let case = sph_setup::Case::from_toml(toml, &name, &[])
            .map_err(|e| self.content_error(format!("the stored case does not load: {e}")))?;
        fn build<const D: usize>(case: &sph_setup::Case, name: &str) -> Result<StaticLayout, sph_setup::CaseError> {
            let setup = sph_setup::build_scene::<D>(case, name)?;
            let p = &setup.particles;
            let materials = &setup.scene.materials;
            Ok(StaticLayout {
                position: p.position.iter().flat_map(|x| x.iter().copied().collect::<Vec<_>>()).collect(),
                density: p.material.iter().map(|&m| materials[m as usize].density).collect(),
                dimension: D,
            })
        }
        let layout = match case.case.dimension {
            2 => build::<2>(&case, &name),
            _ => build::<3>(&case, &name),
        };
        layout.map_err(|e| self.content_error(format!("the stored case does not build: {e}")))
    }

    /// The full states (`/state`), by log time.
    fn states(&self) -> impl DoubleEndedIterator<Item = &StoredMessage> {
        self.topic_messages(STATE_TOPIC)
    }

    /// Refuses full states of another layout than this program's (an older sph-cli's).
    fn check_state_encoding(&self) -> Result<(), ReadError> {
        match self.channels.iter().find(|c| c.topic == STATE_TOPIC) {
            Some(c) if c.message_encoding != crate::stream::STATE_ENCODING => Err(self.content_error(format!(
                "its full states are `{}`, written by another version of sph-cli; this one reads `{}`: \
                 inspect, replay and export still read the frames, but the run cannot resume from it",
                c.message_encoding,
                crate::stream::STATE_ENCODING
            ))),
            _ => Ok(()),
        }
    }

    /// The full state saved with the frame at log time `nanos`.
    pub fn checkpoint_at(&self, nanos: u64) -> Result<Checkpoint, ReadError> {
        self.check_state_encoding()?;
        let message = self
            .states()
            .rfind(|m| m.log_time == nanos)
            .ok_or_else(|| self.content_error(format!("no /state message at t = {} s", nanos as f64 * 1e-9)))?;
        decode_state(&message.data)
            .map_err(|e| self.content_error(format!("/state at t = {} s does not decode: {e}", nanos as f64 * 1e-9)))
    }

    /// The last frame whose full state decodes: what `--resume` continues from.
    pub fn last_complete_state(&self) -> Result<Checkpoint, ReadError> {
        self.check_state_encoding()?;
        let particle_times: std::collections::BTreeSet<u64> = self.frame_times().into_iter().collect();
        let last = self
            .states()
            .rev()
            .filter(|m| particle_times.contains(&m.log_time))
            .find_map(|m| decode_state(&m.data).ok());
        last.ok_or_else(|| {
            self.content_error(format!(
                "no complete frame (a /particles and a /state message at the same time) to resume from{}",
                self.damage.as_ref().map(|d| format!("; {d}")).unwrap_or_default()
            ))
        })
    }

    /// The `/diagnostics` messages as JSON values.
    pub fn diagnostics(&self) -> Vec<serde_json::Value> {
        self.topic_messages(DIAGNOSTICS_TOPIC).filter_map(|m| serde_json::from_slice(&m.data).ok()).collect()
    }

    /// Simulated time of the first and last message, s.
    pub fn time_range(&self) -> Option<(f64, f64)> {
        let low = self.messages.iter().map(|m| m.log_time).min()?;
        let high = self.messages.iter().map(|m| m.log_time).max()?;
        Some((low as f64 * 1e-9, high as f64 * 1e-9))
    }

    /// A metadata entry parsed as a number.
    pub fn metadata_number(&self, key: &str) -> Option<f64> {
        self.metadata.get(key)?.parse().ok()
    }

    /// The colour map's temperature range the run used, °C.
    pub fn temperature_range(&self) -> Option<(f64, f64)> {
        let (a, b) = self.metadata.get("temperature_range")?.split_once(',')?;
        Some((a.parse().ok()?, b.parse().ok()?))
    }
}

/// Decodes a `/particles` message written by [`crate::RunWriter`].
pub fn decode_cloud(data: &[u8], log_time: u64) -> Result<ParticleFrame, String> {
    let cloud = PointCloud::decode(data).map_err(|e| format!("not a foxglove.PointCloud: {e}"))?;
    let layout: Vec<(String, u32, i32)> = cloud.fields.iter().map(|f| (f.name.clone(), f.offset, f.r#type)).collect();
    let expected: Vec<(String, u32, i32)> =
        POINT_FIELDS.iter().map(|&(n, o, t)| (n.to_string(), o, t as i32)).collect();
    if layout != expected || cloud.point_stride != POINT_STRIDE {
        return Err("the point layout is not the one sph-cli writes".into());
    }
    let stride = POINT_STRIDE as usize;
    if !cloud.data.len().is_multiple_of(stride) {
        return Err(format!("{} data bytes are not a whole number of {stride}-byte points", cloud.data.len()));
    }
    let n = cloud.data.len() / stride;
    let mut frame = ParticleFrame {
        time: log_time as f64 * 1e-9,
        position: Vec::with_capacity(n),
        temperature: Vec::with_capacity(n),
        density: Vec::with_capacity(n),
        pressure: Vec::with_capacity(n),
        speed: Vec::with_capacity(n),
        kind: Vec::with_capacity(n),
        colour: Vec::with_capacity(n),
    };
    for point in cloud.data.chunks_exact(stride) {
        let f = |k: usize| f32::from_le_bytes(point[4 * k..4 * k + 4].try_into().expect("4 bytes"));
        frame.position.push([f(0), f(1), f(2)]);
        frame.temperature.push(f(3));
        frame.density.push(f(4));
        frame.pressure.push(f(5));
        frame.speed.push(f(6));
        frame.kind.push(point[28]);
        frame.colour.push([point[29], point[30], point[31], point[32]]);
    }
    Ok(frame)
}

/// A chunk's records, decompressed and checked against the chunk's own size and
/// checksum. Nothing here trusts the header's sizes for an allocation: the output grows
/// with what the compressed bytes really hold, so a damaged size field is reported as
/// damage, never taken as a request for memory.
fn decompress_chunk(header: &mcap::records::ChunkHeader, data: &[u8]) -> Result<Vec<u8>, String> {
    use std::io::Read;
    let claimed = header.uncompressed_size;
    let mut raw = Vec::new();
    let read = match header.compression.as_str() {
        "" => {
            raw.extend_from_slice(data);
            Ok(raw.len())
        }
        "zstd" => zstd::stream::read::Decoder::new(data)
            .and_then(|d| d.take(claimed.saturating_add(1)).read_to_end(&mut raw))
            .map_err(|e| format!("a chunk does not decompress: {}", e.kind())),
        other => Err(format!("a chunk is compressed with `{other}`, which this reader does not know")),
    }?;
    if read as u64 != claimed {
        return Err(format!("a chunk holds {read} bytes where its header says {claimed}: it is corrupted"));
    }
    if header.uncompressed_crc != 0 && crc32fast::hash(&raw) != header.uncompressed_crc {
        return Err("a chunk's checksum does not match its contents: it is corrupted".into());
    }
    Ok(raw)
}

/// The record at `offset` of `bytes`, its length checked against what is left before
/// it is used: (opcode, body, the offset after it). `cut` says what a record running
/// past the end means where the bytes come from.
fn record_at<'a>(bytes: &'a [u8], offset: usize, cut: &str) -> Result<(u8, &'a [u8], usize), (usize, String)> {
    if bytes.len() - offset < 9 {
        return Err((offset, format!("a record header is cut off: {cut}")));
    }
    let opcode = bytes[offset];
    let length = u64::from_le_bytes(bytes[offset + 1..offset + 9].try_into().expect("8 bytes"));
    let start = offset + 9;
    let available = (bytes.len() - start) as u64;
    if length > available {
        return Err((
            offset,
            format!("a record (opcode {opcode:#04x}) of {length} bytes has only {available} left: {cut}"),
        ));
    }
    let end = start + length as usize;
    Ok((opcode, &bytes[start..end], end))
}

/// A record's body parsed by its opcode.
fn parse_at<'a>(opcode: u8, body: &'a [u8], offset: usize) -> Result<mcap::records::Record<'a>, (usize, String)> {
    mcap::read::parse_record(opcode, body)
        .map_err(|e| (offset, format!("a record (opcode {opcode:#04x}) does not parse: {e}")))
}

/// The records of a decompressed chunk, each with its offset in it.
fn parse_records(raw: &[u8]) -> Result<Vec<(u64, mcap::records::Record<'static>)>, (usize, String)> {
    let mut records = Vec::new();
    let mut offset = 0;
    while offset < raw.len() {
        let (opcode, body, next) = record_at(raw, offset, "the chunk is corrupted")?;
        records.push((offset as u64, parse_at(opcode, body, offset)?.into_owned()));
        offset = next;
    }
    Ok(records)
}

/// The messages of the last chunk that its message index records have not yet
/// accounted for: channel id -> (log time, offset in the chunk) of each.
type Unindexed = BTreeMap<u16, Vec<(u64, u64)>>;

/// Walks the records, collecting schemas, channels and messages.
///
/// A damaged byte can turn one record into another that still parses (a chunk's
/// opcode into a message index's, a channel's into a message's), so the walk also
/// holds the file to the layout sph-cli writes: messages only inside chunks, each
/// chunk's messages accounted for exactly by the message indexes after it, each record
/// in its section (data, or summary after the data end), and the summary's statistics
/// agreeing with what was read. What breaks the layout is reported as damage.
#[derive(Default)]
struct Walker {
    /// Schema id -> (name, encoding).
    schemas: BTreeMap<u16, (String, String)>,
    /// Channel id -> index into `RunFile::channels`.
    channels: BTreeMap<u16, usize>,
    /// The last chunk's messages not yet found in a message index, while the records
    /// after it are message indexes; `None` where no chunk came just before.
    unindexed: Option<Unindexed>,
    /// Past the data end record: in the summary section.
    in_summary: bool,
    chunks: u64,
    statistics: Option<mcap::records::Statistics>,
}

impl Walker {
    fn walk(&mut self, bytes: &[u8], file: &mut RunFile) -> Result<(), (usize, String)> {
        use mcap::records::Record;
        let mut offset = MAGIC.len();
        while offset < bytes.len() {
            let (opcode, body, next) = record_at(bytes, offset, "the file is truncated")?;
            let record = parse_at(opcode, body, offset)?;
            let at = |m: String| (offset, m);
            if !matches!(record, Record::MessageIndex(_)) {
                self.all_indexed().map_err(at)?;
            }
            self.in_section(&record, offset == MAGIC.len()).map_err(at)?;
            match record {
                Record::Chunk { header, data } => {
                    // Parse the whole chunk before keeping any of it: a damaged chunk
                    // is dropped whole, like a frame that was never written.
                    let raw = decompress_chunk(&header, &data).map_err(at)?;
                    let records =
                        parse_records(&raw).map_err(|(inner, m)| at(format!("inside a chunk at {inner}: {m}")))?;
                    let mut unindexed = Unindexed::new();
                    for (inner, record) in records {
                        if let Record::Message { header, .. } = &record {
                            unindexed.entry(header.channel_id).or_default().push((header.log_time, inner));
                        } else if !matches!(record, Record::Schema { .. } | Record::Channel(_)) {
                            return Err(at(format!("a record (opcode {:#04x}) inside a chunk", record.opcode())));
                        }
                        self.take(record, file).map_err(at)?;
                    }
                    self.unindexed = Some(unindexed);
                    self.chunks += 1;
                }
                Record::MessageIndex(index) => self.indexed(&index).map_err(at)?,
                Record::Message { .. } => {
                    return Err(at("a message outside a chunk: sph-cli writes every message in one".into()));
                }
                Record::DataEnd(_) => self.in_summary = true,
                Record::Statistics(statistics) => self.statistics = Some(statistics),
                Record::Footer(_) => {
                    let end = next;
                    if bytes.len() < end + MAGIC.len() || &bytes[end..end + MAGIC.len()] != MAGIC {
                        return Err((end, "the closing magic bytes after the footer are missing".into()));
                    }
                    self.counts_agree(file).map_err(at)?;
                    file.closed = true;
                    return Ok(());
                }
                Record::Unknown { opcode, .. } => {
                    return Err(at(format!("a record of unknown opcode {opcode:#04x}: sph-cli writes none")));
                }
                other => self.take(other, file).map_err(at)?,
            }
            offset = next;
        }
        Ok(())
    }

    /// Whether `record` belongs where it stands: the header first and only there;
    /// chunks, their indexes and metadata in the data section; the summary's own
    /// records (statistics, chunk and metadata indexes, summary offsets) after it.
    fn in_section(&self, record: &mcap::records::Record<'_>, first: bool) -> Result<(), String> {
        use mcap::records::Record;
        let data =
            matches!(record, Record::Chunk { .. } | Record::MessageIndex(_) | Record::Metadata(_) | Record::DataEnd(_));
        let summary = matches!(
            record,
            Record::Statistics(_)
                | Record::ChunkIndex(_)
                | Record::MetadataIndex(_)
                | Record::SummaryOffset(_)
                | Record::AttachmentIndex(_)
                | Record::Footer(_)
        );
        let placed = match record {
            Record::Header(_) => first,
            Record::Schema { .. } | Record::Channel(_) | Record::Unknown { .. } | Record::Message { .. } => !first,
            _ => !first && if self.in_summary { summary } else { data },
        };
        if placed {
            Ok(())
        } else {
            let section = if first {
                "the start"
            } else if self.in_summary {
                "the summary"
            } else {
                "the data section"
            };
            Err(format!("a record (opcode {:#04x}) out of place in {section}", record.opcode()))
        }
    }

    /// A message index after a chunk: it must list exactly that chunk's messages on its channel.
    fn indexed(&mut self, index: &mcap::records::MessageIndex) -> Result<(), String> {
        let unindexed = self.unindexed.as_mut().ok_or("a message index with no chunk before it")?;
        let mut listed: Vec<(u64, u64)> = index.records.iter().map(|e| (e.log_time, e.offset)).collect();
        let mut held = unindexed.remove(&index.channel_id).unwrap_or_default();
        listed.sort_unstable();
        held.sort_unstable();
        if listed != held {
            return Err(format!(
                "the message index of channel {} does not list its chunk's messages",
                index.channel_id
            ));
        }
        Ok(())
    }

    /// After the last chunk's indexes: every one of its messages was listed.
    fn all_indexed(&mut self) -> Result<(), String> {
        match self.unindexed.take() {
            Some(left) if !left.is_empty() => {
                let missing: usize = left.values().map(Vec::len).sum();
                Err(format!("{missing} message(s) of the chunk before this record are in no message index"))
            }
            _ => Ok(()),
        }
    }

    /// At the footer: the summary's statistics (where written) count what was read.
    fn counts_agree(&self, file: &RunFile) -> Result<(), String> {
        let Some(statistics) = &self.statistics else { return Ok(()) };
        let read = file.messages.len() as u64;
        let per_channel: BTreeMap<u16, u64> =
            self.channels.iter().map(|(&id, &k)| (id, file.channels[k].messages)).filter(|&(_, n)| n > 0).collect();
        let written: BTreeMap<u16, u64> =
            statistics.channel_message_counts.iter().map(|(&id, &n)| (id, n)).filter(|&(_, n)| n > 0).collect();
        if statistics.message_count != read
            || written != per_channel
            || u64::from(statistics.chunk_count) != self.chunks
        {
            return Err(format!(
                "the summary counts {} messages in {} chunks, the data section holds {read} in {}",
                statistics.message_count, statistics.chunk_count, self.chunks
            ));
        }
        Ok(())
    }

    fn take(&mut self, record: mcap::records::Record<'_>, file: &mut RunFile) -> Result<(), String> {
        use mcap::records::Record;
        match record {
            Record::Schema { header, .. } => {
                self.schemas.insert(header.id, (header.name, header.encoding));
            }
            Record::Channel(channel) => {
                if let Some(&known) = self.channels.get(&channel.id) {
                    // Repeated in the summary section: it must say what the data section said.
                    let first = &file.channels[known];
                    if (first.topic.as_str(), first.message_encoding.as_str())
                        != (channel.topic.as_str(), channel.message_encoding.as_str())
                    {
                        return Err(format!(
                            "channel {} is `{}` in the data section and `{}` in the summary: one of them is damaged",
                            channel.id, first.topic, channel.topic
                        ));
                    }
                    return Ok(());
                }
                if !TOPICS.contains(&channel.topic.as_str()) {
                    return Err(format!("a channel `{}`, which sph-cli does not write", channel.topic));
                }
                let (schema_name, schema_encoding) = match channel.schema_id {
                    0 => (String::new(), String::new()),
                    id => self.schemas.get(&id).cloned().ok_or(format!(
                        "channel {} refers to schema {id}, which was not declared before it",
                        channel.topic
                    ))?,
                };
                self.channels.insert(channel.id, file.channels.len());
                file.channels.push(ChannelInfo {
                    topic: channel.topic,
                    schema_name,
                    schema_encoding,
                    message_encoding: channel.message_encoding,
                    messages: 0,
                });
            }
            Record::Message { header, data } => {
                let &channel = self
                    .channels
                    .get(&header.channel_id)
                    .ok_or(format!("a message on channel {}, which was not declared", header.channel_id))?;
                file.channels[channel].messages += 1;
                file.messages.push(StoredMessage { channel, log_time: header.log_time, data: data.into_owned() });
            }
            Record::Metadata(m) if m.name == METADATA_NAME => file.metadata = m.metadata,
            _ => {}
        }
        Ok(())
    }
}

/// A `/state` message's checkpoint, which must fill the message exactly: postcard reads a
/// prefix and ignores the rest, so a message with bytes left over (damaged, or of another
/// layout whose first fields happen to decode) is refused rather than resumed from.
fn decode_state(data: &[u8]) -> Result<Checkpoint, String> {
    let (state, rest) = postcard::take_from_bytes::<Checkpoint>(data).map_err(|e| e.to_string())?;
    if !rest.is_empty() {
        return Err(format!(
            "{} of its {} bytes are left over after the state ends (damaged, or another layout)",
            rest.len(),
            data.len()
        ));
    }
    Ok(state)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A file whose full states have another layout (an older sph-cli's): it reads, but
    /// it does not resume, and the message says why.
    #[test]
    fn states_of_another_version_are_refused_for_resuming_by_name() {
        let file = RunFile {
            path: PathBuf::from("old.mcap"),
            size: 0,
            channels: vec![ChannelInfo {
                topic: STATE_TOPIC.into(),
                schema_name: String::new(),
                schema_encoding: String::new(),
                message_encoding: "sph.Checkpoint/postcard-1".into(),
                messages: 1,
            }],
            metadata: BTreeMap::new(),
            messages: vec![StoredMessage { channel: 0, log_time: 0, data: vec![0; 16] }],
            damage: None,
            closed: true,
        };
        let e = file.last_complete_state().unwrap_err().to_string();
        assert!(e.contains("postcard-1") && e.contains(crate::stream::STATE_ENCODING), "{e}");
        assert!(e.contains("cannot resume"), "{e}");
        assert!(file.checkpoint_at(0).is_err());
    }

    /// A file of one frame whose full state is `state` (postcard bytes).
    fn one_frame(state: Vec<u8>) -> RunFile {
        let channel = |topic: &str, encoding: &str| ChannelInfo {
            topic: topic.into(),
            schema_name: String::new(),
            schema_encoding: String::new(),
            message_encoding: encoding.into(),
            messages: 1,
        };
        RunFile {
            path: PathBuf::from("run.mcap"),
            size: 0,
            channels: vec![channel(PARTICLES_TOPIC, "protobuf"), channel(STATE_TOPIC, crate::stream::STATE_ENCODING)],
            metadata: BTreeMap::new(),
            messages: vec![
                StoredMessage { channel: 0, log_time: 0, data: Vec::new() },
                StoredMessage { channel: 1, log_time: 0, data: state },
            ],
            damage: None,
            closed: true,
        }
    }

    /// A state with bytes after its end does not resume (postcard alone would read the
    /// prefix and drop the rest); the same state without them does, unchanged.
    #[test]
    fn a_state_with_bytes_left_over_is_refused() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../cases/plate-conduction/plate-conduction.toml");
        let case = sph_setup::Case::load(Path::new(path), &["resolution.spacing=0.05".into()]).unwrap();
        let saved = sph_integrate::Simulation::new(sph_setup::build_scene::<2>(&case, path).unwrap()).checkpoint();
        let bytes = postcard::to_allocvec(&saved).unwrap();
        assert_eq!(one_frame(bytes.clone()).last_complete_state().unwrap(), saved);
        assert_eq!(one_frame(bytes.clone()).checkpoint_at(0).unwrap(), saved);
        let mut longer = bytes;
        longer.extend_from_slice(&[0, 7]);
        let file = one_frame(longer);
        let e = file.checkpoint_at(0).unwrap_err().to_string();
        assert!(e.contains("2 of its") && e.contains("left over"), "{e}");
        assert!(file.last_complete_state().unwrap_err().to_string().contains("no complete frame"));
    }

    #[test]
    fn frame_at_time_clamps_and_refuses_nan() {
        let mut file = RunFile {
            path: PathBuf::from("run.mcap"),
            size: 0,
            channels: vec![ChannelInfo {
                topic: PARTICLES_TOPIC.into(),
                schema_name: String::new(),
                schema_encoding: String::new(),
                message_encoding: "protobuf".into(),
                messages: 3,
            }],
            metadata: BTreeMap::new(),
            messages: Vec::new(),
            damage: None,
            closed: true,
        };
        for t in [0, 10_000_000_000, 20_000_000_000u64] {
            file.messages.push(StoredMessage { channel: 0, log_time: t, data: Vec::new() });
        }
        let at = |s: f64| file.frame_at_time(s);
        assert_eq!(
            [at(-1.0), at(4.0), at(5.0), at(6.0), at(1e300), at(f64::INFINITY)],
            [Some(0), Some(0), Some(0), Some(1), Some(2), Some(2)]
        );
        assert_eq!(at(f64::NAN), None);
    }
}

//! Writing a run as an MCAP file that Foxglove and Rerun replay.
//!
//! Channels (all at log time = simulated time, in ns):
//! - `/particles`: `foxglove.PointCloud` (protobuf), one per output frame, in frame
//!   [`PARTICLES_FRAME`], of the material particles only: x, y, z (z = 0 in 2D),
//!   temperature (°C), density (kg/m^D), pressure (Pa), speed (m/s) as float32, `kind`
//!   as uint8 ([`KIND_SOLID`], [`KIND_FLUID`]), and red, green, blue, alpha as uint8
//!   baked from the temperature colour map over the case's temperature range, so
//!   viewers without colour maps (Rerun) still show temperature;
//! - `/wall_ghosts`: only on request (`sph-cli run --wall-ghosts`), the wall ghost
//!   particles in the same layout (`kind` = [`KIND_WALL`]). They are kept off
//!   `/particles` because their mirrored temperatures lie outside the physical range
//!   and, in 3D, they enclose the material and hide it in a viewer; `/state` holds
//!   them anyway, so `sph-cli replay --walls` draws them from any file;
//! - `/tf`: `foxglove.FrameTransform` (protobuf), the identity from `world` to
//!   [`PARTICLES_FRAME`], with every frame, so both viewers place the cloud;
//! - `/diagnostics`: JSON (schema `sph.Diagnostics`, JSON Schema) with the scalar
//!   series of [`sph_integrate::Diagnostics`] and the probe readings, which
//!   Foxglove's Plot panel plots by path (`/diagnostics.nusselt.x_min`);
//! - `/state`: the full state ([`sph_integrate::Checkpoint`], postcard-encoded, no
//!   schema) that `sph-cli run --resume` continues from bitwise.
//!
//! One metadata record, [`METADATA_NAME`], holds the resolved case (TOML), the
//! program version, the git revision when known and the thread count.
//!
//! Why `mcap` with the `foxglove` crate's message types, rather than the `foxglove`
//! crate's own writer: the protobuf schemas must come from Foxglove (Rerun draws
//! points only from protobuf `foxglove.PointCloud`, and a hand-written descriptor
//! set would drift), but the SDK's writer logs through a process-wide context with
//! its own threads and sinks. One `mcap::Writer` owned by the run keeps the output
//! explicit, writes the non-Foxglove channels (`/state`) beside the others, and
//! closes each frame's chunk so a killed run loses at most the frame in flight.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use foxglove::Encode;
use foxglove::messages::{
    FrameTransform, PackedElementField, PointCloud, Pose, Quaternion, Timestamp, Vector3,
    packed_element_field::NumericType,
};
use rayon::prelude::*;
use sph_integrate::{Control, Diagnostics, End, Observer, ObserverError, Simulation, Stop};

use crate::OutputError;

pub const PARTICLES_TOPIC: &str = "/particles";
pub const WALL_GHOSTS_TOPIC: &str = "/wall_ghosts";
pub const TRANSFORM_TOPIC: &str = "/tf";
pub const DIAGNOSTICS_TOPIC: &str = "/diagnostics";
pub const STATE_TOPIC: &str = "/state";
/// The frame the particle cloud lives in (identity to `world`).
pub const PARTICLES_FRAME: &str = "simulation";
pub const WORLD_FRAME: &str = "world";
pub const DIAGNOSTICS_SCHEMA: &str = "sph.Diagnostics";
/// Message encoding of `/state`, with the version of the checkpoint's layout: 2 since
/// the diagnostics records carry probe samples, 3 since the fluid state carries the
/// particle-shifting and renormalised density-gradient arrays (files of earlier
/// versions read, but do not resume: postcard stores no field names to fill in).
pub const STATE_ENCODING: &str = "sph.Checkpoint/postcard-3";
/// Name of the run's metadata record.
pub const METADATA_NAME: &str = "sph-run";

/// `kind` field values.
pub const KIND_SOLID: u8 = 0;
pub const KIND_FLUID: u8 = 1;
pub const KIND_WALL: u8 = 2;

/// The `/particles` point layout: (name, byte offset, type). Stride [`POINT_STRIDE`].
pub const POINT_FIELDS: [(&str, u32, NumericType); 12] = [
    ("x", 0, NumericType::Float32),
    ("y", 4, NumericType::Float32),
    ("z", 8, NumericType::Float32),
    ("temperature", 12, NumericType::Float32),
    ("density", 16, NumericType::Float32),
    ("pressure", 20, NumericType::Float32),
    ("speed", 24, NumericType::Float32),
    ("kind", 28, NumericType::Uint8),
    ("red", 29, NumericType::Uint8),
    ("green", 30, NumericType::Uint8),
    ("blue", 31, NumericType::Uint8),
    ("alpha", 32, NumericType::Uint8),
];
pub const POINT_STRIDE: u32 = 33;

/// The JSON Schema of `/diagnostics` messages.
const DIAGNOSTICS_JSON_SCHEMA: &str = r#"{
  "title": "sph.Diagnostics",
  "description": "Scalar state of an SPH run at one output time (sph_integrate::Diagnostics)",
  "type": "object",
  "properties": {
    "time": {"type": "number", "description": "simulated time, s"},
    "dt": {"type": "number", "description": "the step that led here, s"},
    "limiter": {"type": "string", "description": "what limited it: cfl, viscous, force, diffusion, stability, fixed, end_time"},
    "thermal_energy": {"type": "number", "description": "sum m c T over material particles, J (2D: J/m)"},
    "wall_heat": {"type": "number", "description": "heat in through the walls since t = 0, J (2D: J/m)"},
    "kinetic_energy": {"type": ["number", "null"], "description": "sum 1/2 m v^2, J (2D: J/m); null without fluid"},
    "max_speed": {"type": ["number", "null"], "description": "largest particle speed, m/s"},
    "density_deviation_min": {"type": ["number", "null"], "description": "smallest (rho - rho0)/rho0"},
    "density_deviation_max": {"type": ["number", "null"], "description": "largest (rho - rho0)/rho0"},
    "min_spacing_ratio": {"type": ["number", "null"], "description": "closest pair / dx"},
    "wall_penetration_ratio": {"type": ["number", "null"], "description": "deepest particle beyond a wall / dx"},
    "nusselt": {"type": "object", "additionalProperties": {"type": "number"}, "description": "Nusselt number of each fixed-temperature face, by face name"},
    "probes": {
      "type": "array",
      "description": "every probe's samples, in the case's order: plot /diagnostics.probes[K].values.temperature[0]",
      "items": {
        "type": "object",
        "properties": {
          "name": {"type": "string"},
          "values": {
            "type": "object",
            "description": "by field (temperature degC, velocity_x, velocity_y, velocity_z m/s, pressure Pa, density kg/m^D): one value per point of the probe, null where no particle is near",
            "additionalProperties": {"type": "array", "items": {"type": ["number", "null"]}}
          }
        }
      }
    }
  }
}"#;

/// What the metadata record says about a run.
#[derive(Clone, Debug)]
pub struct RunMetadata {
    pub case_name: String,
    pub case_file: String,
    /// The case as resolved after `--set` overrides (TOML text).
    pub case_toml: String,
    pub threads: usize,
    /// Processes (MPI ranks) the run was spread over; 1 unless run under `mpirun`.
    pub ranks: usize,
    pub dimension: usize,
    /// Lattice spacing dx, m.
    pub spacing: f64,
    /// The temperatures the colour map spans, °C.
    pub temperature_range: (f64, f64),
    /// The file a resumed run continued from, if any.
    pub resumed_from: Option<String>,
    /// Whether the wall ghosts get their own channel, [`WALL_GHOSTS_TOPIC`].
    pub wall_ghosts: bool,
}

impl RunMetadata {
    fn entries(&self) -> BTreeMap<String, String> {
        let mut m = BTreeMap::new();
        m.insert("case_name".into(), self.case_name.clone());
        m.insert("case_file".into(), self.case_file.clone());
        m.insert("case_toml".into(), self.case_toml.clone());
        m.insert("program".into(), "sph-cli".into());
        m.insert("version".into(), env!("CARGO_PKG_VERSION").into());
        m.insert("git_revision".into(), option_env!("SPH_GIT_REVISION").unwrap_or("unknown").into());
        m.insert("threads".into(), self.threads.to_string());
        m.insert("ranks".into(), self.ranks.to_string());
        m.insert("dimension".into(), self.dimension.to_string());
        m.insert("spacing".into(), format!("{:e}", self.spacing));
        m.insert("temperature_range".into(), format!("{:e},{:e}", self.temperature_range.0, self.temperature_range.1));
        if let Some(r) = &self.resumed_from {
            m.insert("resumed_from".into(), r.clone());
        }
        m.insert("wall_ghosts".into(), self.wall_ghosts.to_string());
        m
    }
}

/// The colour map's span for the case's temperatures, °C: a case at one temperature
/// gets a degree around it.
pub(crate) fn colour_range((low, high): (f64, f64)) -> (f64, f64) {
    if high > low { (low, high) } else { (low - 0.5, low + 0.5) }
}

/// Simulated time in s to MCAP log time in ns.
pub fn log_time(seconds: f64) -> u64 {
    (seconds.max(0.0) * 1e9).round() as u64
}

fn timestamp(nanos: u64) -> Timestamp {
    Timestamp::new((nanos / 1_000_000_000) as u32, (nanos % 1_000_000_000) as u32)
}

/// An open MCAP file that a run writes its frames into: an observer of the run loop
/// (`sph_integrate::run`), which writes every diagnostics record, a frame every
/// `time.frame_interval` and at the end, and on Ctrl-C a last record and frame of the
/// state after the last complete step.
///
/// Messages are encoded on the caller's thread and handed to a writer thread that
/// compresses and writes them, so the time loop does not wait for zstd or the disk.
/// Dropping a writer without [`RunWriter::finish`] still closes the file.
pub struct RunWriter {
    path: PathBuf,
    particles: u16,
    wall_ghosts: Option<u16>,
    transform: u16,
    diagnostics: u16,
    state: u16,
    colour_range: (f64, f64),
    jobs: Option<std::sync::mpsc::SyncSender<Job>>,
    worker: Option<std::thread::JoinHandle<Result<(), OutputError>>>,
    /// Frames written so far.
    pub frames: usize,
    /// Log times (ns) of the last frame and the last diagnostics record written, so
    /// that a Ctrl-C landing right after a scheduled frame does not write it twice.
    last_frame: Option<u64>,
    last_record: Option<u64>,
    /// The frame schedule: every `frame_interval` s of simulated time, at diagnostics records.
    frame_interval: Option<f64>,
    next_frame: f64,
    /// Whether the run starts here (its first record and frame are written at the
    /// start) rather than resuming frames copied from an earlier file.
    fresh: bool,
}

/// Work for the writer thread.
enum Job {
    Message {
        channel: u16,
        log_time: u64,
        data: Vec<u8>,
    },
    /// Close the current chunk and flush the file: a frame is complete.
    Flush,
}

/// The writer thread: writes jobs in order, then the summary section when the
/// sending side closes.
fn write_jobs(
    mut writer: mcap::Writer<BufWriter<File>>,
    jobs: std::sync::mpsc::Receiver<Job>,
    path: String,
) -> Result<(), OutputError> {
    let error = |e: mcap::McapError| OutputError::Mcap { path: path.clone(), message: crate::mcap_message(&e) };
    let mut sequence = 0u32;
    for job in jobs {
        match job {
            Job::Message { channel, log_time, data } => {
                sequence = sequence.wrapping_add(1);
                let header =
                    mcap::records::MessageHeader { channel_id: channel, sequence, log_time, publish_time: log_time };
                writer.write_to_known_channel(&header, &data).map_err(error)?;
            }
            Job::Flush => writer.flush().map_err(error)?,
        }
    }
    writer.finish().map_err(error)?;
    Ok(())
}

impl RunWriter {
    /// Creates `path` (and its folder), replacing a file there unless another run holds
    /// it, and writes the schemas, channels and metadata.
    pub fn create(path: &Path, meta: &RunMetadata) -> Result<RunWriter, OutputError> {
        Self::new(crate::claim::claim(path, crate::claim::Existing::Replace)?, meta)
    }

    /// Writes the schemas, channels and metadata into a claimed file, which stays
    /// locked until the writer finishes.
    pub fn new(claim: crate::claim::Claim, meta: &RunMetadata) -> Result<RunWriter, OutputError> {
        let crate::claim::Claim { file, path, .. } = claim;
        let path = path.as_path();
        let io = |cause| OutputError::Write { path: path.display().to_string(), cause };
        let mcap_error = |e: mcap::McapError| OutputError::Mcap {
            path: path.display().to_string(),
            message: crate::mcap_message(&e),
        };
        let mut writer = mcap::WriteOptions::new()
            // zstd level 1 on the writer thread: within 20 % of level 3's size, cheaper;
            // zstd's own worker threads only add hand-offs at these chunk sizes.
            .compression(Some(mcap::Compression::Zstd))
            .compression_level(1)
            .compression_threads(0)
            .library(format!("sph-cli {}", env!("CARGO_PKG_VERSION")))
            .create(BufWriter::new(file))
            .map_err(mcap_error)?;
        let mut protobuf_channel = |topic: &str, schema: Option<foxglove::Schema>| -> Result<u16, OutputError> {
            let schema = schema.expect("Foxglove's well-known messages carry their schema");
            let id = writer.add_schema(&schema.name, &schema.encoding, &schema.data).map_err(mcap_error)?;
            writer.add_channel(id, topic, "protobuf", &BTreeMap::new()).map_err(mcap_error)
        };
        let particles = protobuf_channel(PARTICLES_TOPIC, PointCloud::get_schema())?;
        let wall_ghosts =
            meta.wall_ghosts.then(|| protobuf_channel(WALL_GHOSTS_TOPIC, PointCloud::get_schema())).transpose()?;
        let transform = protobuf_channel(TRANSFORM_TOPIC, FrameTransform::get_schema())?;
        let schema = writer
            .add_schema(DIAGNOSTICS_SCHEMA, "jsonschema", DIAGNOSTICS_JSON_SCHEMA.as_bytes())
            .map_err(mcap_error)?;
        let diagnostics =
            writer.add_channel(schema, DIAGNOSTICS_TOPIC, "json", &BTreeMap::new()).map_err(mcap_error)?;
        let state = writer.add_channel(0, STATE_TOPIC, STATE_ENCODING, &BTreeMap::new()).map_err(mcap_error)?;
        writer
            .write_metadata(&mcap::records::Metadata { name: METADATA_NAME.into(), metadata: meta.entries() })
            .map_err(mcap_error)?;
        let colour_range = colour_range(meta.temperature_range);
        // A few frames in flight at most: memory stays bounded if the disk is slow.
        let (jobs, receiver) = std::sync::mpsc::sync_channel(16);
        let name = path.display().to_string();
        let worker = std::thread::Builder::new()
            .name("mcap-writer".into())
            .spawn(move || write_jobs(writer, receiver, name))
            .map_err(io)?;
        Ok(RunWriter {
            path: path.to_path_buf(),
            particles,
            wall_ghosts,
            transform,
            diagnostics,
            state,
            colour_range,
            jobs: Some(jobs),
            worker: Some(worker),
            frames: 0,
            last_frame: None,
            last_record: None,
            frame_interval: None,
            next_frame: 0.0,
            fresh: meta.resumed_from.is_none(),
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Hands a job to the writer thread; if that thread has stopped, its error.
    fn send(&mut self, job: Job) -> Result<(), OutputError> {
        let sent = self.jobs.as_ref().is_some_and(|jobs| jobs.send(job).is_ok());
        if sent { Ok(()) } else { Err(self.close().err().unwrap_or_else(|| self.stopped())) }
    }

    fn stopped(&self) -> OutputError {
        OutputError::Mcap { path: self.path.display().to_string(), message: "the writer thread has stopped".into() }
    }

    fn write(&mut self, channel: u16, log_time: u64, data: Vec<u8>) -> Result<(), OutputError> {
        self.send(Job::Message { channel, log_time, data })
    }

    /// Closes the job queue and waits for the writer thread to finish the file.
    fn close(&mut self) -> Result<(), OutputError> {
        self.jobs = None;
        match self.worker.take().map(|w| w.join()) {
            Some(Ok(result)) => result,
            Some(Err(_)) => Err(self.stopped()),
            None => Ok(()),
        }
    }

    /// Frames every `seconds` of simulated time instead of the scene's `time.frame_interval`.
    pub fn set_frame_interval(&mut self, seconds: f64) {
        self.frame_interval = Some(seconds);
    }

    /// Starts the schedule at the simulation's current time. A fresh run gets its first
    /// record and frame now; a resumed one already has them (copied).
    fn begin<const D: usize>(&mut self, sim: &Simulation<D>) -> Result<(), OutputError> {
        let interval = *self.frame_interval.get_or_insert(sim.scene().time.frame_interval);
        if self.fresh {
            if let Some(record) = sim.diagnostics.last() {
                self.write_diagnostics(sim, record)?;
            }
            self.write_frame(sim)?;
        }
        // The same schedule whether or not the run was resumed.
        self.next_frame = 0.0;
        self.schedule_after(sim.time, interval);
        Ok(())
    }

    /// After a step that took a diagnostics record: the record, and a frame when one
    /// is due (or the run has ended).
    fn after_record<const D: usize>(&mut self, sim: &Simulation<D>, record: &Diagnostics) -> Result<(), OutputError> {
        self.write_diagnostics(sim, record)?;
        if sim.time >= self.next_frame * (1.0 - 1e-12) || sim.finished() {
            self.write_frame(sim)?;
            self.schedule_after(sim.time, self.frame_interval.unwrap_or(sim.scene().time.frame_interval));
        }
        Ok(())
    }

    /// Moves the next frame time past `time` in steps of `interval`, s.
    fn schedule_after(&mut self, time: f64, interval: f64) {
        while self.next_frame <= time * (1.0 + 1e-12) {
            self.next_frame += interval;
        }
    }

    /// Writes a diagnostics record, its probe samples with it, to `/diagnostics`.
    pub fn write_diagnostics<const D: usize>(
        &mut self,
        _sim: &Simulation<D>,
        record: &Diagnostics,
    ) -> Result<(), OutputError> {
        let json = serde_json::to_vec(record).expect("diagnostics serialise");
        self.last_record = Some(log_time(record.time));
        self.write(self.diagnostics, log_time(record.time), json)
    }

    /// Writes one frame of the simulation's current state: transform, particle cloud
    /// and full state. The frame's chunk is closed and flushed, so the file holds it
    /// even if the run dies after.
    pub fn write_frame<const D: usize>(&mut self, sim: &Simulation<D>) -> Result<(), OutputError> {
        let nanos = log_time(sim.time);
        let transform = FrameTransform {
            timestamp: Some(timestamp(nanos)),
            parent_frame_id: WORLD_FRAME.into(),
            child_frame_id: PARTICLES_FRAME.into(),
            translation: Some(Vector3 { x: 0.0, y: 0.0, z: 0.0 }),
            rotation: Some(Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 }),
        };
        let mut buffer = Vec::with_capacity(64);
        transform.encode(&mut buffer).expect("a Vec grows as needed");
        self.write(self.transform, nanos, buffer)?;
        let material = sim.scene().material_count;
        self.write(self.particles, nanos, point_cloud(sim, nanos, self.colour_range, 0..material))?;
        if let Some(channel) = self.wall_ghosts {
            let all = sim.particles().len();
            self.write(channel, nanos, point_cloud(sim, nanos, self.colour_range, material..all))?;
        }
        let state = postcard::to_allocvec(&sim.checkpoint()).expect("checkpoints serialise");
        self.write(self.state, nanos, state)?;
        self.send(Job::Flush)?;
        self.frames += 1;
        self.last_frame = Some(nanos);
        Ok(())
    }

    /// Copies a message of an earlier file (a resumed run keeps the frames it continues from).
    pub fn copy_message(&mut self, topic: &str, nanos: u64, data: &[u8]) -> Result<(), OutputError> {
        let channel = match topic {
            PARTICLES_TOPIC => self.particles,
            WALL_GHOSTS_TOPIC => match self.wall_ghosts {
                Some(channel) => channel,
                None => return Ok(()),
            },
            TRANSFORM_TOPIC => self.transform,
            DIAGNOSTICS_TOPIC => self.diagnostics,
            STATE_TOPIC => self.state,
            _ => return Ok(()),
        };
        self.write(channel, nanos, data.to_vec())?;
        match topic {
            PARTICLES_TOPIC => {
                self.frames += 1;
                self.last_frame = Some(nanos);
            }
            DIAGNOSTICS_TOPIC => self.last_record = Some(nanos),
            _ => {}
        }
        Ok(())
    }

    /// Writes the summary section and closes the file.
    pub fn finish(mut self) -> Result<PathBuf, OutputError> {
        self.close()?;
        Ok(self.path.clone())
    }
}

impl<const D: usize> Observer<D> for RunWriter {
    fn start(&mut self, sim: &Simulation<D>) -> Result<(), ObserverError> {
        Ok(self.begin(sim)?)
    }

    fn step(&mut self, sim: &Simulation<D>, record: Option<&Diagnostics>) -> Result<Control, ObserverError> {
        if let Some(record) = record {
            self.after_record(sim, record)?;
        }
        Ok(Control::Continue)
    }

    /// On Ctrl-C: the state after the last complete step, off the output schedule, so a
    /// resumed run loses no work; nothing when that step's frame is already written.
    fn finish(&mut self, sim: &Simulation<D>, end: &End) -> Result<(), ObserverError> {
        if *end == End::Stopped(Stop::Interrupted) {
            let now = Some(log_time(sim.time));
            if self.last_record != now {
                self.write_diagnostics(sim, &sim.diagnostics())?;
            }
            if self.last_frame != now {
                self.write_frame(sim)?;
            }
        }
        Ok(())
    }
}

impl Drop for RunWriter {
    /// An early return (an error elsewhere) still leaves a closed, readable file.
    fn drop(&mut self) {
        let _ = self.close();
    }
}

/// The particle cloud of particles `which` of the simulation's current state, encoded.
///
/// The header fields are encoded by prost with `data` empty, and `data` (field 6,
/// length-delimited) is appended after them and filled in place: protobuf accepts
/// fields in any order, and the points are built once, straight into the message.
fn point_cloud<const D: usize>(
    sim: &Simulation<D>,
    nanos: u64,
    (low, high): (f64, f64),
    which: std::ops::Range<usize>,
) -> Vec<u8> {
    let s = sim.scene();
    let p = sim.particles();
    let fluid = sim.fluid();
    let length = which.len() * POINT_STRIDE as usize;
    let header = PointCloud {
        timestamp: Some(timestamp(nanos)),
        frame_id: PARTICLES_FRAME.into(),
        pose: Some(Pose {
            position: Some(Vector3 { x: 0.0, y: 0.0, z: 0.0 }),
            orientation: Some(Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 }),
        }),
        point_stride: POINT_STRIDE,
        fields: POINT_FIELDS
            .iter()
            .map(|&(name, offset, kind)| PackedElementField { name: name.into(), offset, r#type: kind as i32 })
            .collect(),
        data: Default::default(),
    };
    let mut message = Vec::with_capacity(length + 512);
    header.encode(&mut message).expect("a Vec grows as needed");
    message.push((6 << 3) | 2); // field 6, wire type 2 (length-delimited)
    let mut rest = length as u64;
    while rest >= 0x80 {
        message.push((rest as u8 & 0x7f) | 0x80);
        rest >>= 7;
    }
    message.push(rest as u8);
    let start = message.len();
    message.resize(start + length, 0);
    let first = which.start;
    message[start..].par_chunks_mut(POINT_STRIDE as usize).enumerate().with_min_len(1024).for_each(|(k, point)| {
        let i = first + k;
        let mut xyz = [0.0f32; 3];
        for (a, c) in xyz.iter_mut().enumerate().take(D) {
            *c = p.position[i][a] as f32;
        }
        let material = i < s.material_count;
        let density = fluid.map_or(s.materials[p.material[i] as usize].density, |f| f.density[i]);
        let pressure = fluid.map_or(0.0, |f| f.pressure[i]);
        let speed = p.velocity[i].norm();
        let kind = match (material, fluid.is_some()) {
            (false, _) => KIND_WALL,
            (true, true) => KIND_FLUID,
            (true, false) => KIND_SOLID,
        };
        let colour = crate::picture::colour_map((p.temperature[i] - low) / (high - low));
        let values = [xyz[0], xyz[1], xyz[2], p.temperature[i] as f32, density as f32, pressure as f32, speed as f32];
        for (k, v) in values.iter().enumerate() {
            point[4 * k..4 * k + 4].copy_from_slice(&v.to_le_bytes());
        }
        point[28..33].copy_from_slice(&[kind, colour.0, colour.1, colour.2, 255]);
    });
    message
}

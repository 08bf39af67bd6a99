//! Checkpoints: the complete state of a run (the simulation's [`SimulationState`] and the run
//! driver's counters, sums and output rows) in one binary file, written atomically.
//!
//! Layout (little-endian):
//!
//! | bytes | content |
//! |---|---|
//! | 8 | magic `MPSFSWCK` |
//! | 4 | format version ([`FORMAT_VERSION`]) |
//! | 2 + n | the writing crate's version string (`fsw-case` `CARGO_PKG_VERSION`) |
//! | 8 | the scene hash ([`ValidatedScene::hash`](crate::ValidatedScene::hash)) |
//! | 4 | dimension `D` |
//! | 8 | step of the state |
//! | 8 + n | payload length and payload |
//! | 8 | FNV-1a 64 checksum of everything before it |
//!
//! A checkpoint is refused with a clear error when it is not one, is truncated or corrupted
//! (checksum), was written by another format or crate version, or belongs to another scene or
//! dimension. The checksum detects corruption, not tampering.

use crate::output::write_atomic;
use crate::simulation::{EnergyTotals, HeatSplit, SimulationState};
use mps_solvers::{ParticleKind, Particles};
use nalgebra::{SMatrix, SVector};
use std::path::Path;

/// File name of a run directory's checkpoint.
pub const CHECKPOINT_FILE: &str = "checkpoint.bin";

/// Version of the checkpoint layout; bumped whenever the payload changes.
pub const FORMAT_VERSION: u32 = 3;

const MAGIC: &[u8; 8] = b"MPSFSWCK";

/// Errors of writing, reading or using a checkpoint.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// The file could not be read or written.
    #[error("checkpoint {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// Underlying error.
        source: std::io::Error,
    },
    /// The file is not a checkpoint, or it is truncated or corrupted.
    #[error("checkpoint {path} is unusable: {reason}; start the run again (mps-fsw run ... --overwrite)")]
    Corrupt {
        /// The file.
        path: String,
        /// What is wrong.
        reason: String,
    },
    /// Written by another format or crate version.
    #[error("checkpoint {path} was written by mps-fsw {found} (checkpoint format {found_format}); this is mps-fsw {expected} (format {FORMAT_VERSION}): resume it with that version, or start the run again")]
    Version {
        /// The file.
        path: String,
        /// Crate version that wrote it.
        found: String,
        /// Its format version.
        found_format: u32,
        /// This crate's version.
        expected: &'static str,
    },
    /// Written for another scene (its hash differs) or dimension.
    #[error("checkpoint {path} belongs to another scene (scene hash {found:016x}, this scene {expected:016x}): a run resumes only with the scene it started with; restore that scene.toml or start a new run")]
    SceneMismatch {
        /// The file.
        path: String,
        /// Hash stored in the checkpoint.
        found: u64,
        /// Hash of the scene given.
        expected: u64,
    },
}

/// The run driver's state at a checkpoint: everything beyond the simulation that the rest of
/// the run and its outputs depend on.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DriverState {
    /// Steps of the whole run.
    pub total_steps: u64,
    /// Sums over the second half of the run so far: torque, `omega M`, dissipation, friction
    /// heat.
    pub half_sums: [f64; 4],
    /// Steps summed in [`half_sums`](Self::half_sums).
    pub half_count: u64,
    /// Viscous and pressure iterations summed over all steps.
    pub iterations: (u64, u64),
    /// Peak temperature and largest workpiece speed of the last step (NaN before the first).
    pub last_peak: f64,
    /// Largest workpiece speed after the last step (m/s; NaN before the first).
    pub last_max_speed: f64,
    /// Wall-clock seconds of the run so far (all sessions).
    pub wall_seconds: f64,
    /// Rows of `series.csv` so far.
    pub series_rows: Vec<Vec<f64>>,
    /// Entries of `particles.pvd` so far: time (s) and frame file name.
    pub frames: Vec<(f64, String)>,
    /// Rows of `probes.csv` so far (time, phase, one temperature per probe).
    pub probe_rows: Vec<Vec<f64>>,
    /// Samples of the tracer paths so far (time, then the positions of the seeded particles).
    pub tracer_rows: Vec<Vec<f64>>,
}

/// A whole checkpoint: the simulation state and the driver state.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Checkpoint<const D: usize> {
    /// The simulation.
    pub sim: SimulationState<D>,
    /// The run driver.
    pub driver: DriverState,
}

/// The FNV-1a 64-bit hash of `bytes` (scene hashes and checksums; not cryptographic).
pub fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// Appends little-endian values to a byte buffer.
struct Writer(Vec<u8>);

impl Writer {
    fn u64(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f64s(&mut self, v: impl ExactSizeIterator<Item = f64>) {
        self.u64(v.len() as u64);
        for x in v {
            self.f64(x);
        }
    }
    fn vectors<const R: usize, const C: usize>(&mut self, v: &[SMatrix<f64, R, C>]) {
        self.u64((v.len() * R * C) as u64);
        for x in v.iter().flat_map(|m| m.iter()) {
            self.f64(*x);
        }
    }
    fn bytes(&mut self, b: &[u8]) {
        self.u64(b.len() as u64);
        self.0.extend_from_slice(b);
    }
}

/// Reads little-endian values, failing on a short buffer.
struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.bytes.len());
        let end = end.ok_or_else(|| "the file ends early (truncated)".to_string())?;
        let s = &self.bytes[self.at..end];
        self.at = end;
        Ok(s)
    }
    fn u64(&mut self) -> Result<u64, String> {
        let b = self.take(8)?;
        Ok(u64::from_le_bytes(b.try_into().map_err(|_| "short u64")?))
    }
    fn f64(&mut self) -> Result<f64, String> {
        Ok(f64::from_bits(self.u64()?))
    }
    fn len(&mut self, item: usize) -> Result<usize, String> {
        let n = self.u64()?;
        let left = (self.bytes.len() - self.at) as u64;
        if n.checked_mul(item as u64).is_none_or(|b| b > left) {
            return Err(format!("a length of {n} exceeds the file"));
        }
        Ok(n as usize)
    }
    fn f64s(&mut self) -> Result<Vec<f64>, String> {
        let n = self.len(8)?;
        (0..n).map(|_| self.f64()).collect()
    }
    fn vectors<const R: usize, const C: usize>(
        &mut self,
    ) -> Result<Vec<SMatrix<f64, R, C>>, String> {
        let flat = self.f64s()?;
        if flat.len() % (R * C) != 0 {
            return Err(format!("{} values do not form {R}x{C} blocks", flat.len()));
        }
        Ok(flat
            .chunks_exact(R * C)
            .map(SMatrix::<f64, R, C>::from_column_slice)
            .collect())
    }
    fn bytes(&mut self) -> Result<&'a [u8], String> {
        let n = self.len(1)?;
        self.take(n)
    }
}

fn kind_code(k: ParticleKind) -> u8 {
    match k {
        ParticleKind::Fluid => 0,
        ParticleKind::Wall => 1,
        ParticleKind::Dummy => 2,
    }
}

/// Checks the header and checksum of checkpoint `bytes` for the scene with hash `scene_hash`
/// in `dim` dimensions; returns the state's step and the payload.
fn check_header<'a>(
    bytes: &'a [u8],
    scene_hash: u64,
    dim: usize,
    path: &str,
) -> Result<(u64, &'a [u8]), CheckpointError> {
    let corrupt = |reason: String| CheckpointError::Corrupt {
        path: path.to_string(),
        reason,
    };
    if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
        return Err(corrupt(
            "not an mps-fsw checkpoint (no MPSFSWCK header)".into(),
        ));
    }
    let mut r = Reader { bytes, at: 8 };
    let u32_at = |r: &mut Reader<'a>| -> Result<u32, CheckpointError> {
        let b = r.take(4).map_err(corrupt)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    };
    let format = u32_at(&mut r)?;
    let vlen = r.take(2).map_err(corrupt)?;
    let vlen = u16::from_le_bytes([vlen[0], vlen[1]]) as usize;
    let version = String::from_utf8_lossy(r.take(vlen).map_err(corrupt)?).into_owned();
    if format != FORMAT_VERSION || version != env!("CARGO_PKG_VERSION") {
        return Err(CheckpointError::Version {
            path: path.to_string(),
            found: version,
            found_format: format,
            expected: env!("CARGO_PKG_VERSION"),
        });
    }
    let (body, sum) = bytes.split_at(bytes.len().saturating_sub(8));
    let stored = <[u8; 8]>::try_from(sum).ok().map(u64::from_le_bytes);
    if stored != Some(fnv1a(body)) {
        return Err(corrupt(
            "the checksum does not match (truncated or corrupted file)".into(),
        ));
    }
    let hash = r.u64().map_err(corrupt)?;
    let found_dim = u32_at(&mut r)?;
    if hash != scene_hash || found_dim as usize != dim {
        return Err(CheckpointError::SceneMismatch {
            path: path.to_string(),
            found: hash,
            expected: scene_hash,
        });
    }
    let step = r.u64().map_err(corrupt)?;
    let payload = r.bytes().map_err(corrupt)?;
    Ok((step, payload))
}

/// Checks the checkpoint file at `path` (header, version, checksum, scene hash, dimension)
/// without decoding the state; returns its step.
pub fn verify(path: &Path, scene_hash: u64, dim: usize) -> Result<u64, CheckpointError> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| CheckpointError::Io {
        path: name.clone(),
        source,
    })?;
    check_header(&bytes, scene_hash, dim, &name).map(|(step, _)| step)
}

impl<const D: usize> Checkpoint<D> {
    /// The file's bytes for a run of the scene with hash `scene_hash`.
    pub fn to_bytes(&self, scene_hash: u64) -> Vec<u8> {
        let mut w = Writer(Vec::new());
        let s = &self.sim;
        let p = &s.particles;
        w.f64(s.time);
        w.u64(s.steps);
        w.vectors(&p.position);
        w.vectors(&p.velocity);
        w.f64s(p.pressure.iter().copied());
        w.f64s(p.number_density.iter().copied());
        w.bytes(&p.kind.iter().map(|&k| kind_code(k)).collect::<Vec<_>>());
        w.f64s(s.temperature.iter().copied());
        w.f64s(s.viscosity.iter().copied());
        w.f64s(s.strain_rate.iter().copied());
        w.vectors(&s.velocity_gradient);
        let t = &s.totals;
        for v in [
            t.mechanical_work,
            t.dissipation,
            t.plastic_heat,
            t.heat_into_tool,
            t.heat_to_air,
        ] {
            w.f64(v);
        }
        w.vectors(&s.neighbor_reference);
        w.f64s(s.viscous_warm_start.iter().copied());
        w.f64s(s.contact_state.iter().copied());
        let h = &s.heat_split;
        for v in [h.generated, h.workpiece, h.tool, h.backing] {
            w.f64(v);
        }
        let d = &self.driver;
        w.u64(d.total_steps);
        w.f64s(d.half_sums.iter().copied());
        w.u64(d.half_count);
        w.u64(d.iterations.0);
        w.u64(d.iterations.1);
        w.f64(d.last_peak);
        w.f64(d.last_max_speed);
        w.f64(d.wall_seconds);
        w.u64(d.series_rows.len() as u64);
        for r in &d.series_rows {
            w.f64s(r.iter().copied());
        }
        w.u64(d.frames.len() as u64);
        for (t, name) in &d.frames {
            w.f64(*t);
            w.bytes(name.as_bytes());
        }
        for rows in [&d.probe_rows, &d.tracer_rows] {
            w.u64(rows.len() as u64);
            for r in rows {
                w.f64s(r.iter().copied());
            }
        }
        let payload = w.0;

        let mut out = Writer(Vec::with_capacity(payload.len() + 64));
        out.0.extend_from_slice(MAGIC);
        out.0.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        let version = env!("CARGO_PKG_VERSION").as_bytes();
        out.0
            .extend_from_slice(&(version.len() as u16).to_le_bytes());
        out.0.extend_from_slice(version);
        out.u64(scene_hash);
        out.0.extend_from_slice(&(D as u32).to_le_bytes());
        out.u64(self.sim.steps);
        out.bytes(&payload);
        let sum = fnv1a(&out.0);
        out.u64(sum);
        out.0
    }

    /// Parses a checkpoint of the scene with hash `scene_hash`; `path` labels the errors.
    pub fn from_bytes(bytes: &[u8], scene_hash: u64, path: &str) -> Result<Self, CheckpointError> {
        let (_, payload) = check_header(bytes, scene_hash, D, path)?;
        Self::parse_payload(payload).map_err(|reason| CheckpointError::Corrupt {
            path: path.to_string(),
            reason,
        })
    }

    fn parse_payload(payload: &[u8]) -> Result<Self, String> {
        let mut r = Reader {
            bytes: payload,
            at: 0,
        };
        let time = r.f64()?;
        let steps = r.u64()?;
        let position: Vec<SVector<f64, D>> = r.vectors()?;
        let velocity: Vec<SVector<f64, D>> = r.vectors()?;
        let pressure = r.f64s()?;
        let number_density = r.f64s()?;
        let kind = r
            .bytes()?
            .iter()
            .map(|&b| match b {
                0 => Ok(ParticleKind::Fluid),
                1 => Ok(ParticleKind::Wall),
                2 => Ok(ParticleKind::Dummy),
                other => Err(format!("unknown particle kind {other}")),
            })
            .collect::<Result<Vec<_>, _>>()?;
        let temperature = r.f64s()?;
        let viscosity = r.f64s()?;
        let strain_rate = r.f64s()?;
        let velocity_gradient: Vec<SMatrix<f64, D, D>> = r.vectors()?;
        let totals = EnergyTotals {
            mechanical_work: r.f64()?,
            dissipation: r.f64()?,
            plastic_heat: r.f64()?,
            heat_into_tool: r.f64()?,
            heat_to_air: r.f64()?,
        };
        let neighbor_reference: Vec<SVector<f64, D>> = r.vectors()?;
        let viscous_warm_start = r.f64s()?;
        let contact_state = r.f64s()?;
        let heat_split = HeatSplit {
            generated: r.f64()?,
            workpiece: r.f64()?,
            tool: r.f64()?,
            backing: r.f64()?,
            air: 0.0,
        };
        let total_steps = r.u64()?;
        let sums = r.f64s()?;
        let half_sums: [f64; 4] = sums
            .try_into()
            .map_err(|_| "the second-half sums are not four values".to_string())?;
        let half_count = r.u64()?;
        let iterations = (r.u64()?, r.u64()?);
        let last_peak = r.f64()?;
        let last_max_speed = r.f64()?;
        let wall_seconds = r.f64()?;
        let rows = r.len(8)?;
        let series_rows = (0..rows).map(|_| r.f64s()).collect::<Result<Vec<_>, _>>()?;
        let frames_len = r.len(16)?;
        let frames = (0..frames_len)
            .map(|_| {
                let t = r.f64()?;
                let name = String::from_utf8(r.bytes()?.to_vec())
                    .map_err(|_| "a frame name is not UTF-8".to_string())?;
                Ok((t, name))
            })
            .collect::<Result<Vec<_>, String>>()?;
        let mut rows = || -> Result<Vec<Vec<f64>>, String> {
            let n = r.len(8)?;
            (0..n).map(|_| r.f64s()).collect()
        };
        let probe_rows = rows()?;
        let tracer_rows = rows()?;
        if r.at != payload.len() {
            return Err(format!(
                "{} bytes left over after the state",
                payload.len() - r.at
            ));
        }
        Ok(Self {
            sim: SimulationState {
                time,
                steps,
                particles: Particles {
                    position,
                    velocity,
                    pressure,
                    number_density,
                    kind,
                },
                temperature,
                viscosity,
                strain_rate,
                velocity_gradient,
                totals,
                neighbor_reference,
                viscous_warm_start,
                contact_state,
                heat_split,
            },
            driver: DriverState {
                total_steps,
                half_sums,
                half_count,
                iterations,
                last_peak,
                last_max_speed,
                wall_seconds,
                series_rows,
                frames,
                probe_rows,
                tracer_rows,
            },
        })
    }

    /// Writes the checkpoint to `path` atomically (temporary sibling, then rename).
    pub fn write(&self, path: &Path, scene_hash: u64) -> Result<(), CheckpointError> {
        write_atomic(path, &self.to_bytes(scene_hash)).map_err(|source| CheckpointError::Io {
            path: path.display().to_string(),
            source,
        })
    }

    /// Reads the checkpoint at `path` for the scene with hash `scene_hash`.
    pub fn read(path: &Path, scene_hash: u64) -> Result<Self, CheckpointError> {
        let name = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|source| CheckpointError::Io {
            path: name.clone(),
            source,
        })?;
        Self::from_bytes(&bytes, scene_hash, &name)
    }
}

#[cfg(test)]
mod tests;

//! VTK `.vtu` particle files (XML UnstructuredGrid, raw appended binary, one vertex cell per
//! particle) and the `.pvd` time index that ParaView opens as a time series.
//!
//! Binary appended data keeps files small and fast to write; 2-D data is written with `z = 0`.

use crate::atomic::write_output;
use crate::OutputError;
use nalgebra::SVector;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// One output frame of particle data in `D` dimensions.
#[derive(Debug, Clone)]
pub struct ParticleFrame<'a, const D: usize> {
    positions: &'a [SVector<f64, D>],
    scalars: Vec<(&'a str, &'a [f64])>,
    vectors: Vec<(&'a str, &'a [SVector<f64, D>])>,
    labels: Vec<(&'a str, &'a [i32])>,
}

impl<'a, const D: usize> ParticleFrame<'a, D> {
    /// A frame of the particles at `positions` (m).
    pub fn new(positions: &'a [SVector<f64, D>]) -> Self {
        Self {
            positions,
            scalars: Vec::new(),
            vectors: Vec::new(),
            labels: Vec::new(),
        }
    }

    fn check(&self, name: &str, len: usize) -> Result<(), OutputError> {
        if len == self.positions.len() {
            Ok(())
        } else {
            Err(OutputError::LengthMismatch {
                field: name.to_string(),
                expected: self.positions.len(),
                found: len,
            })
        }
    }

    /// Adds a per-particle scalar field (its unit belongs in `name`, e.g. `"temperature_K"`).
    pub fn scalar(mut self, name: &'a str, values: &'a [f64]) -> Result<Self, OutputError> {
        self.check(name, values.len())?;
        self.scalars.push((name, values));
        Ok(self)
    }

    /// Adds a per-particle vector field.
    pub fn vector(
        mut self,
        name: &'a str,
        values: &'a [SVector<f64, D>],
    ) -> Result<Self, OutputError> {
        self.check(name, values.len())?;
        self.vectors.push((name, values));
        Ok(self)
    }

    /// Adds a per-particle integer label (particle kind, tracer colour).
    pub fn label(mut self, name: &'a str, values: &'a [i32]) -> Result<Self, OutputError> {
        self.check(name, values.len())?;
        self.labels.push((name, values));
        Ok(self)
    }

    /// The `.vtu` file contents.
    pub fn to_bytes(&self) -> Vec<u8> {
        let n = self.positions.len();
        let mut xml = String::new();
        let mut blob: Vec<u8> = Vec::new();
        let array = |xml: &mut String,
                     blob: &mut Vec<u8>,
                     ty: &str,
                     name: &str,
                     comps: usize,
                     data: Vec<u8>| {
            let _ = writeln!(
                xml,
                r#"        <DataArray type="{ty}" Name="{name}" NumberOfComponents="{comps}" format="appended" offset="{}"/>"#,
                blob.len()
            );
            blob.extend_from_slice(&(data.len() as u64).to_le_bytes());
            blob.extend_from_slice(&data);
        };
        let pad3 = |v: &SVector<f64, D>| {
            let mut out = Vec::with_capacity(24);
            for k in 0..3 {
                out.extend_from_slice(&(if k < D { v[k] } else { 0.0 }).to_le_bytes());
            }
            out
        };
        xml.push_str("<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n  <UnstructuredGrid>\n");
        let _ = writeln!(
            xml,
            r#"    <Piece NumberOfPoints="{n}" NumberOfCells="{n}">"#
        );
        xml.push_str("      <PointData>\n");
        for (name, v) in &self.scalars {
            array(
                &mut xml,
                &mut blob,
                "Float64",
                name,
                1,
                v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            );
        }
        for (name, v) in &self.vectors {
            array(
                &mut xml,
                &mut blob,
                "Float64",
                name,
                3,
                v.iter().flat_map(pad3).collect(),
            );
        }
        for (name, v) in &self.labels {
            array(
                &mut xml,
                &mut blob,
                "Int32",
                name,
                1,
                v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            );
        }
        xml.push_str("      </PointData>\n      <Points>\n");
        array(
            &mut xml,
            &mut blob,
            "Float64",
            "Points",
            3,
            self.positions.iter().flat_map(pad3).collect(),
        );
        xml.push_str("      </Points>\n      <Cells>\n");
        array(
            &mut xml,
            &mut blob,
            "Int64",
            "connectivity",
            1,
            (0..n as i64).flat_map(|i| i.to_le_bytes()).collect(),
        );
        array(
            &mut xml,
            &mut blob,
            "Int64",
            "offsets",
            1,
            (1..=n as i64).flat_map(|i| i.to_le_bytes()).collect(),
        );
        array(&mut xml, &mut blob, "UInt8", "types", 1, vec![1u8; n]);
        xml.push_str("      </Cells>\n    </Piece>\n  </UnstructuredGrid>\n  <AppendedData encoding=\"raw\">\n    _");
        let mut bytes = xml.into_bytes();
        bytes.extend_from_slice(&blob);
        bytes.extend_from_slice(b"\n  </AppendedData>\n</VTKFile>\n");
        bytes
    }

    /// Writes the frame to `path` atomically.
    pub fn write(&self, path: &Path) -> Result<(), OutputError> {
        write_output(path, &self.to_bytes())
    }
}

/// A ParaView `.pvd` collection: one `(time, file)` entry per frame, rewritten atomically after
/// every frame so that an interrupted run still leaves a valid index.
#[derive(Debug, Clone)]
pub struct PvdIndex {
    path: PathBuf,
    entries: Vec<(f64, String)>,
}

impl PvdIndex {
    /// An empty index to be written at `path`.
    pub fn new(path: impl Into<PathBuf>) -> Self {
        Self {
            path: path.into(),
            entries: Vec::new(),
        }
    }
    /// Records `file` (relative to the index's folder) at simulated time `time` (s) and
    /// rewrites the index.
    pub fn push(&mut self, time: f64, file: &str) -> Result<(), OutputError> {
        self.entries.push((time, file.to_string()));
        self.write()
    }
    /// Writes the index (atomically) with the entries so far.
    pub fn write(&self) -> Result<(), OutputError> {
        let mut xml = String::from("<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"1.0\" byte_order=\"LittleEndian\">\n  <Collection>\n");
        for (t, f) in &self.entries {
            let _ = writeln!(
                xml,
                r#"    <DataSet timestep="{t:e}" group="" part="0" file="{f}"/>"#
            );
        }
        xml.push_str("  </Collection>\n</VTKFile>\n");
        write_output(&self.path, xml.as_bytes())
    }
    /// Number of frames recorded.
    pub fn len(&self) -> usize {
        self.entries.len()
    }
    /// The entries so far: time (s) and file.
    pub fn entries(&self) -> &[(f64, String)] {
        &self.entries
    }
    /// Replaces the entries (a resumed run's from its checkpoint); the file is written at the
    /// next [`push`](Self::push) or [`write`](Self::write).
    pub fn set_entries(&mut self, entries: Vec<(f64, String)>) {
        self.entries = entries;
    }
    /// `true` before the first frame.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }
}

/// A particle frame read back from a `.vtu` file written by [`ParticleFrame`] (for
/// post-processing): every point array as `f64` values, `components` per point.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FrameData {
    /// Number of points.
    pub points: usize,
    /// `(name, components, values)` of every array, the positions as `"Points"` (3 components).
    pub arrays: Vec<(String, usize, Vec<f64>)>,
}

impl FrameData {
    /// The values of array `name` (`components` per point), if present.
    pub fn array(&self, name: &str) -> Option<(usize, &[f64])> {
        self.arrays
            .iter()
            .find(|(n, _, _)| n == name)
            .map(|(_, c, v)| (*c, v.as_slice()))
    }

    /// The 3-vector array `name` (positions: `"Points"`), one per point.
    pub fn vectors(&self, name: &str) -> Option<Vec<nalgebra::Vector3<f64>>> {
        let (c, v) = self.array(name)?;
        (c == 3).then(|| {
            v.chunks_exact(3)
                .map(|w| nalgebra::Vector3::new(w[0], w[1], w[2]))
                .collect()
        })
    }
}

/// Reads a `.vtu` file in the layout [`ParticleFrame`] writes (raw appended data, UInt64
/// headers, Float64 / Int32 / Int64 / UInt8 arrays).
///
/// # Errors
/// [`OutputError::Io`] when the file cannot be read, [`OutputError::Parse`] when it is not in
/// that layout.
pub fn read_frame(path: &Path) -> Result<FrameData, OutputError> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| OutputError::Io {
        path: name.clone(),
        source,
    })?;
    let bad = |what: &str| OutputError::Parse {
        path: name.clone(),
        message: what.to_string(),
    };
    let marker = b"<AppendedData encoding=\"raw\">";
    let at = bytes
        .windows(marker.len())
        .position(|w| w == marker)
        .ok_or_else(|| bad("no raw AppendedData section"))?;
    let underscore = bytes[at..]
        .iter()
        .position(|&b| b == b'_')
        .ok_or_else(|| bad("no '_' opening the appended data"))?
        + at
        + 1;
    let header = String::from_utf8_lossy(&bytes[..at]);
    let attr = |line: &str, key: &str| -> Option<String> {
        let k = format!("{key}=\"");
        let s = line.find(&k)? + k.len();
        let e = line[s..].find('"')? + s;
        Some(line[s..e].to_string())
    };
    let mut frame = FrameData::default();
    for line in header.lines() {
        if let Some(n) = attr(line, "NumberOfPoints") {
            frame.points = n.parse().map_err(|_| bad("NumberOfPoints"))?;
        }
        if !line.trim_start().starts_with("<DataArray") {
            continue;
        }
        let (Some(ty), Some(arr), Some(comps), Some(off)) = (
            attr(line, "type"),
            attr(line, "Name"),
            attr(line, "NumberOfComponents"),
            attr(line, "offset"),
        ) else {
            return Err(bad(
                "DataArray without type, Name, NumberOfComponents or offset",
            ));
        };
        let comps: usize = comps.parse().map_err(|_| bad("NumberOfComponents"))?;
        let off: usize = off.parse().map_err(|_| bad("offset"))?;
        let start = underscore + off;
        let len_bytes = bytes
            .get(start..start + 8)
            .ok_or_else(|| bad("array header beyond the end of the file"))?;
        let len = u64::from_le_bytes(len_bytes.try_into().map_err(|_| bad("header"))?) as usize;
        let data = bytes
            .get(start + 8..start + 8 + len)
            .ok_or_else(|| bad("array data beyond the end of the file"))?;
        let values: Vec<f64> = match ty.as_str() {
            "Float64" => data
                .chunks_exact(8)
                .map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8])))
                .collect(),
            "Int64" => data
                .chunks_exact(8)
                .map(|c| i64::from_le_bytes(c.try_into().unwrap_or([0; 8])) as f64)
                .collect(),
            "Int32" => data
                .chunks_exact(4)
                .map(|c| i32::from_le_bytes(c.try_into().unwrap_or([0; 4])) as f64)
                .collect(),
            "UInt8" => data.iter().map(|&b| b as f64).collect(),
            other => return Err(bad(&format!("unsupported array type {other}"))),
        };
        frame.arrays.push((arr, comps, values));
    }
    Ok(frame)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    #[test]
    fn vtu_layout_round_trips() {
        let pos = vec![Vector2::new(1.0, 2.0), Vector2::new(3.0, 4.0)];
        let t = vec![300.0, 400.0];
        let kind = vec![0, 2];
        let frame = ParticleFrame::new(&pos)
            .scalar("temperature_K", &t)
            .unwrap()
            .vector("velocity_m_s", &pos)
            .unwrap()
            .label("kind", &kind)
            .unwrap();
        let bytes = frame.to_bytes();
        let text = String::from_utf8_lossy(&bytes);
        assert!(text.contains(r#"NumberOfPoints="2""#));
        assert!(text.contains(r#"Name="temperature_K""#));
        // the first appended array is the temperature: u64 length then two f64
        let start = bytes.windows(5).position(|w| w == b"    _").unwrap() + 5;
        let len = u64::from_le_bytes(bytes[start..start + 8].try_into().unwrap());
        assert_eq!(len, 16);
        let t0 = f64::from_le_bytes(bytes[start + 8..start + 16].try_into().unwrap());
        assert_eq!(t0, 300.0);
        assert!(ParticleFrame::new(&pos).scalar("bad", &[1.0]).is_err());
        // and back
        let path = std::env::temp_dir().join(format!("fsw-vtu-{}.vtu", std::process::id()));
        frame.write(&path).unwrap();
        let back = read_frame(&path).unwrap();
        std::fs::remove_file(&path).unwrap();
        assert_eq!(back.points, 2);
        assert_eq!(back.array("temperature_K").unwrap(), (1, &t[..]));
        assert_eq!(back.array("kind").unwrap().1, &[0.0, 2.0]);
        let pts = back.vectors("Points").unwrap();
        assert_eq!(pts[1], nalgebra::Vector3::new(3.0, 4.0, 0.0));
    }

    #[test]
    fn pvd_lists_frames() {
        let dir = std::env::temp_dir().join(format!("fsw-pvd-{}", std::process::id()));
        let mut pvd = PvdIndex::new(dir.join("run.pvd"));
        pvd.push(0.0, "frame_0000.vtu").unwrap();
        pvd.push(0.1, "frame_0001.vtu").unwrap();
        let text = std::fs::read_to_string(dir.join("run.pvd")).unwrap();
        assert_eq!(text.matches("<DataSet").count(), 2);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

//! The checkpoint file: the complete state of a run, so that a resumed run continues bit for bit.
//!
//! ## Format (version [`FORMAT_VERSION`])
//!
//! All integers are little-endian; every f64 is stored as its IEEE-754 bit pattern (`f64::to_bits`, LE), so
//! a restored value is the saved value exactly, NaN payloads included.
//!
//! | offset | size | field |
//! | --- | --- | --- |
//! | 0 | 8 | magic `SWFSICKP` |
//! | 8 | 4 | format version (u32) |
//! | 12 | 4 | reserved, 0 |
//! | 16 | 8 | FNV-1a 64 of the case's TOML ([`case_hash`]): a checkpoint only restores its own case |
//! | 24 | 8 | step of the state (u64) |
//! | 32 | 8 | payload length P in bytes (u64) |
//! | 40 | P | payload: tagged sections, one per module |
//! | 40 + P | 8 | FNV-1a 64 over bytes 0 .. 40 + P |
//!
//! The payload is a sequence of sections, each a 4-byte ASCII tag followed by that module's fields in the
//! order its `save_state` writes them (u64 counts, f64 scalars, and f64 arrays as a u64 length then the
//! values). Each module serialises its own state where it is defined (`Beam::save_state`,
//! `PanelMethod::save_state`, `Coupler::save_state`, `Actuator::save_state`, `Simulation::save_state`, the
//! run's recorder); the tags make a reader that is out of step fail with the section's name.
//!
//! A file of another version, with a wrong length or checksum, of another case, or whose arrays do not fit
//! the case's sizes is refused with a [`CheckpointError`]; restoring happens into a freshly built
//! simulation that is dropped on any error, so a refused checkpoint is never half-loaded.
//!
//! Files are written atomically ([`crate::io::write_atomic`]) as `DIR/checkpoints/step-NNNNNNNNNN.ckpt`; the
//! newest two are kept.

use crate::io::{FNV_OFFSET, fnv1a};
use std::path::{Path, PathBuf};

/// The file's magic bytes.
pub const MAGIC: [u8; 8] = *b"SWFSICKP";

/// Version of the layout and of every section; bumped whenever any module's saved fields change.
/// 2: the run recorder's section `RECD` also holds the window's tail y (for the heave rig's amplitude ratio);
/// the fluid's section holds the far-wake account, the reflection count and the previous shed particle.
/// 3: the fluid's section also holds the count and circulation of the particles absorbed by the body.
pub const FORMAT_VERSION: u32 = 3;

const HEADER: usize = 40;

/// A checkpoint that could not be written, read or applied.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// Reading or writing failed.
    #[error("checkpoint {path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    /// Not a checkpoint file at all.
    #[error("checkpoint {path}: not a swimfsi checkpoint (bad magic bytes)")]
    Magic { path: PathBuf },
    /// Written by another version of the format.
    #[error("checkpoint {path}: format version {found}, this build reads only version {expected}")]
    Version { path: PathBuf, found: u32, expected: u32 },
    /// The file is shorter or longer than its header says, or its checksum does not match: damaged.
    #[error("checkpoint {path}: damaged ({what})")]
    Damaged { path: PathBuf, what: String },
    /// The checkpoint belongs to another case than DIR/case.toml.
    #[error("checkpoint {path}: written for another case (case hash {found:016x}, case.toml has {expected:016x})")]
    CaseMismatch { path: PathBuf, found: u64, expected: u64 },
    /// The payload does not fit the case (a section out of order, an array of the wrong length...).
    #[error("checkpoint payload: {0}")]
    Payload(String),
}

/// The hash identifying a case in a checkpoint: FNV-1a 64 of its TOML serialisation.
pub fn case_hash(case: &crate::Case) -> u64 {
    fnv1a(FNV_OFFSET, case.to_toml_string().as_bytes())
}

/// Serialises a payload. Reuses its buffer between checkpoints.
#[derive(Debug, Default)]
pub struct StateWriter {
    buf: Vec<u8>,
    file: Vec<u8>,
}

impl StateWriter {
    /// Starts a new payload, keeping the allocation.
    pub fn clear(&mut self) {
        self.buf.clear();
    }

    /// Starts a section.
    pub fn section(&mut self, tag: &[u8; 4]) {
        self.buf.extend_from_slice(tag);
    }

    /// A count or flag.
    pub fn u64(&mut self, v: u64) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// A count.
    pub fn usize(&mut self, v: usize) {
        self.u64(v as u64);
    }

    /// A flag.
    pub fn bool(&mut self, v: bool) {
        self.u64(v as u64);
    }

    /// A number, bit for bit.
    pub fn f64(&mut self, v: f64) {
        self.u64(v.to_bits());
    }

    /// An array: its length, then its values.
    pub fn f64s(&mut self, v: &[f64]) {
        self.usize(v.len());
        for x in v {
            self.f64(*x);
        }
    }

    /// The payload so far.
    pub fn bytes(&self) -> &[u8] {
        &self.buf
    }

    /// The whole file: header, payload, checksum (in a second buffer, also reused).
    pub fn file_bytes(&mut self, case_hash: u64, step: u64) -> &[u8] {
        let out = &mut self.file;
        out.clear();
        out.extend_from_slice(&MAGIC);
        out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        out.extend_from_slice(&0u32.to_le_bytes());
        out.extend_from_slice(&case_hash.to_le_bytes());
        out.extend_from_slice(&step.to_le_bytes());
        out.extend_from_slice(&(self.buf.len() as u64).to_le_bytes());
        out.extend_from_slice(&self.buf);
        let sum = fnv1a(FNV_OFFSET, out);
        out.extend_from_slice(&sum.to_le_bytes());
        out
    }
}

/// Reads a payload back; every read checks the remaining length.
#[derive(Debug)]
pub struct StateReader<'a> {
    data: &'a [u8],
    pos: usize,
}

fn payload_err(what: impl Into<String>) -> CheckpointError {
    CheckpointError::Payload(what.into())
}

impl<'a> StateReader<'a> {
    /// A reader over a payload.
    pub fn new(data: &'a [u8]) -> Self {
        StateReader { data, pos: 0 }
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], CheckpointError> {
        if self.data.len() - self.pos < n {
            return Err(payload_err(format!("ends early at byte {}", self.pos)));
        }
        let s = &self.data[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }

    /// Expects the section `tag` next.
    pub fn section(&mut self, tag: &[u8; 4]) -> Result<(), CheckpointError> {
        let got = self.take(4)?;
        if got != tag {
            return Err(payload_err(format!(
                "expected section {:?}, found {:?}",
                String::from_utf8_lossy(tag),
                String::from_utf8_lossy(got)
            )));
        }
        Ok(())
    }

    /// A u64.
    pub fn u64(&mut self) -> Result<u64, CheckpointError> {
        let b = self.take(8)?;
        Ok(u64::from_le_bytes(b.try_into().expect("8 bytes")))
    }

    /// A count, at most `max` (named `what` in errors).
    pub fn usize_at_most(&mut self, what: &str, max: usize) -> Result<usize, CheckpointError> {
        let v = self.u64()?;
        if v > max as u64 {
            return Err(payload_err(format!("{what} = {v} exceeds {max}")));
        }
        Ok(v as usize)
    }

    /// A count.
    pub fn usize(&mut self, what: &str) -> Result<usize, CheckpointError> {
        self.usize_at_most(what, usize::MAX)
    }

    /// A flag (0 or 1).
    pub fn bool(&mut self, what: &str) -> Result<bool, CheckpointError> {
        match self.u64()? {
            0 => Ok(false),
            1 => Ok(true),
            v => Err(payload_err(format!("{what} = {v} is not a flag"))),
        }
    }

    /// A number.
    pub fn f64(&mut self) -> Result<f64, CheckpointError> {
        Ok(f64::from_bits(self.u64()?))
    }

    /// An array whose length must be `out.len()`, into `out`.
    pub fn f64s_into(&mut self, what: &str, out: &mut [f64]) -> Result<(), CheckpointError> {
        let n = self.usize(what)?;
        if n != out.len() {
            return Err(payload_err(format!(
                "{what} has {n} values, this case needs {}",
                out.len()
            )));
        }
        for x in out.iter_mut() {
            *x = self.f64()?;
        }
        Ok(())
    }

    /// An array of at most `max` values, replacing the contents of `out` (allocates only beyond its
    /// capacity).
    pub fn f64s_vec(&mut self, what: &str, max: usize, out: &mut Vec<f64>) -> Result<(), CheckpointError> {
        let n = self.usize_at_most(what, max)?;
        if (self.data.len() - self.pos) / 8 < n {
            return Err(payload_err(format!(
                "{what}: {n} values do not fit the rest of the file"
            )));
        }
        out.clear();
        for _ in 0..n {
            out.push(self.f64()?);
        }
        Ok(())
    }

    /// Fails unless the whole payload was read.
    pub fn finish(&self) -> Result<(), CheckpointError> {
        if self.pos != self.data.len() {
            return Err(payload_err(format!(
                "{} bytes left over after the last section",
                self.data.len() - self.pos
            )));
        }
        Ok(())
    }
}

/// A checked checkpoint file in memory.
#[derive(Debug)]
pub struct CheckpointFile {
    /// Where it was read from.
    pub path: PathBuf,
    /// The step of the state.
    pub step: u64,
    /// The case hash of the header.
    pub case_hash: u64,
    bytes: Vec<u8>,
}

impl CheckpointFile {
    /// Reads and checks `path` (magic, version, length, checksum, case hash); the payload is not interpreted
    /// yet.
    pub fn read(path: &Path, expected_case: u64) -> Result<Self, CheckpointError> {
        let bytes = std::fs::read(path).map_err(|source| CheckpointError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_bytes(path, bytes, expected_case)
    }

    /// Checks the bytes of a file.
    pub fn from_bytes(path: &Path, bytes: Vec<u8>, expected_case: u64) -> Result<Self, CheckpointError> {
        let p = || path.to_path_buf();
        let damaged = |what: String| CheckpointError::Damaged { path: p(), what };
        if bytes.len() < 12 || bytes[..8] != MAGIC {
            return Err(CheckpointError::Magic { path: p() });
        }
        let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
        if version != FORMAT_VERSION {
            return Err(CheckpointError::Version {
                path: p(),
                found: version,
                expected: FORMAT_VERSION,
            });
        }
        if bytes.len() < HEADER + 8 {
            return Err(damaged(format!("{} bytes, shorter than the header", bytes.len())));
        }
        let word = |at: usize| u64::from_le_bytes(bytes[at..at + 8].try_into().expect("8 bytes"));
        let payload = word(32);
        let expected_len = (HEADER as u64).checked_add(payload).and_then(|l| l.checked_add(8));
        if expected_len != Some(bytes.len() as u64) {
            return Err(damaged(format!(
                "{} bytes, the header announces a payload of {payload}",
                bytes.len()
            )));
        }
        let end = bytes.len() - 8;
        let sum = fnv1a(FNV_OFFSET, &bytes[..end]);
        if sum != word(end) {
            return Err(damaged(format!(
                "checksum {:016x} does not match the content's {sum:016x}",
                word(end)
            )));
        }
        let case_hash = word(16);
        if case_hash != expected_case {
            return Err(CheckpointError::CaseMismatch {
                path: p(),
                found: case_hash,
                expected: expected_case,
            });
        }
        Ok(CheckpointFile {
            path: path.to_path_buf(),
            step: word(24),
            case_hash,
            bytes,
        })
    }

    /// A reader over the payload.
    pub fn reader(&self) -> StateReader<'_> {
        StateReader::new(&self.bytes[HEADER..self.bytes.len() - 8])
    }
}

/// The checkpoint directory of a run directory.
pub fn dir_of(run_dir: &Path) -> PathBuf {
    run_dir.join("checkpoints")
}

/// The file name of the checkpoint of `step`.
pub fn file_name(step: usize) -> String {
    format!("step-{step:010}.ckpt")
}

/// The checkpoint files in `dir`, newest (highest step) first.
pub fn list(dir: &Path) -> Vec<(usize, PathBuf)> {
    let mut found: Vec<(usize, PathBuf)> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let step = name.strip_prefix("step-")?.strip_suffix(".ckpt")?.parse().ok()?;
            Some((step, e.path()))
        })
        .collect();
    found.sort_by_key(|c| std::cmp::Reverse(c.0));
    found
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_every_damage_is_refused() {
        let mut w = StateWriter::default();
        w.section(b"TEST");
        w.f64(-0.0);
        w.f64(f64::NAN);
        w.f64s(&[1.0, 2.5]);
        let bytes = w.file_bytes(7, 3).to_vec();
        let p = Path::new("x.ckpt");
        let f = CheckpointFile::from_bytes(p, bytes.clone(), 7).unwrap();
        assert_eq!(f.step, 3);
        let mut r = f.reader();
        r.section(b"TEST").unwrap();
        assert_eq!(r.f64().unwrap().to_bits(), (-0.0f64).to_bits());
        assert!(r.f64().unwrap().is_nan());
        let mut v = vec![0.0; 2];
        r.f64s_into("v", &mut v).unwrap();
        assert_eq!(v, [1.0, 2.5]);
        r.finish().unwrap();
        // Every single-byte change is caught by some check.
        for i in 0..bytes.len() {
            let mut b = bytes.clone();
            b[i] ^= 0x10;
            assert!(CheckpointFile::from_bytes(p, b, 7).is_err(), "byte {i}");
        }
        assert!(CheckpointFile::from_bytes(p, bytes[..bytes.len() - 1].to_vec(), 7).is_err());
        assert!(matches!(
            CheckpointFile::from_bytes(p, bytes.clone(), 8),
            Err(CheckpointError::CaseMismatch { .. })
        ));
        let mut b = bytes;
        let other = FORMAT_VERSION + 1;
        b[8] = other as u8;
        assert!(matches!(
            CheckpointFile::from_bytes(p, b, 7),
            Err(CheckpointError::Version { found, .. }) if found == other
        ));
    }
}

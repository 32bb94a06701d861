//! The checkpoint file: the complete state of a run, so that a resumed run continues bit for bit.
//!
//! ## Format (version [`FORMAT_VERSION`])
//!
//! | offset | size | field |
//! | --- | --- | --- |
//! | 0 | 8 | magic `SWFSICKP` |
//! | 8 | 4 | format version (u32 LE) |
//! | 12 | 4 | reserved, 0 |
//! | 16 | 8 | FNV-1a 64 of the case's TOML ([`case_hash`]) (u64 LE): a checkpoint only restores its own case |
//! | 24 | 8 | step of the state (u64 LE) |
//! | 32 | 8 | payload length P in bytes (u64 LE) |
//! | 40 | P | payload: the state, one postcard encoding of a serde value |
//! | 40 + P | 8 | FNV-1a 64 over bytes 0 .. 40 + P (u64 LE) |
//!
//! The payload is whatever plain-data state the caller hands over; a run's is [`crate::run::RunState`] (the
//! simulation's [`crate::sim::SimulationState`] and the recorder's [`crate::run::RecorderState`]). The parts
//! expose their state as serde structs ([`crate::state`]) and know nothing of this file. The version sits in
//! the header and not in the payload because postcard is not self-describing: a payload of another layout
//! cannot be decoded far enough to find a version inside it. [`FORMAT_VERSION`] is bumped whenever the
//! header or any field of the payload's types changes.
//!
//! ## Why postcard
//!
//! The encoding must give every f64 back bit for bit, NaN payloads and signed zeros included, and the same
//! bytes for the same state. postcard writes an f64 as the little-endian bytes of `f64::to_bits` and reads it
//! back with `f64::from_bits`, and it has no maps or padding whose order or content could vary. Its wire format
//! is specified and stable for all 1.x releases, and it is maintained. bincode 2 would serve as well
//! technically, but it is no longer maintained (its last release, 3.0.0, is an empty crate announcing so).
//! postcard is also small: with `default-features = false` and `use-std` it pulls in only serde and `cobs` (the
//! crate behind its COBS framing, which this file does not use). Integers are varints, so counts take a byte
//! or two.
//!
//! A file of another version, with a wrong length or checksum, of another case, or whose payload does not
//! decode is refused with a [`CheckpointError`] naming the file; the caller restores into a freshly built
//! simulation that it drops on any error (a payload whose arrays do not fit the case is refused there, naming
//! the field), so a refused checkpoint is never half-loaded.
//!
//! Files are written atomically ([`crate::io::write_atomic`]) as `DIR/checkpoints/step-NNNNNNNNNN.ckpt`; the
//! runner keeps the newest two.

use crate::io::{FNV_OFFSET, OutputError, fnv1a};
use serde::Serialize;
use serde::de::DeserializeOwned;
use std::path::{Path, PathBuf};

/// The file's magic bytes.
pub const MAGIC: [u8; 8] = *b"SWFSICKP";

/// Version of the header and of the payload's layout; bumped whenever either changes.
/// 2: the run recorder's section also holds the window's tail y (for the heave rig's amplitude ratio);
/// the fluid's section holds the far-wake account, the reflection count and the previous shed particle.
/// 3: the fluid's section also holds the count and circulation of the particles absorbed by the body.
/// 4: the payload is one postcard encoding of the run's state instead of hand-written tagged sections.
/// 5: the clocks derived from the step count leave the state (the beam's time, the coupler's step count,
/// the fluid's committed time); the fluid's last step size is `last_dt`.
/// 6: the run recorder's samples are the history of the stopping rule (`history_*`, the swimming speed
/// added) and it holds the CPU time so far.
/// 7: the run recorder's section holds the rule that ended the run (`stopped_by`), for a finished run's
/// final state.
/// 8: the run recorder's section also holds the window's energetics, the body-shape samples of the body
/// wave and the energy budget.
/// 9: the coupler carries its first guess and quasi-Newton differences (`history`, `secants`).
pub const FORMAT_VERSION: u32 = 9;

/// Header length (bytes).
const HEADER: usize = 40;

/// Checksum length (bytes).
const CHECKSUM: usize = 8;

/// A checkpoint that could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// Reading failed.
    #[error("checkpoint {path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    /// Writing failed.
    #[error(transparent)]
    Write(#[from] OutputError),
    /// Not a checkpoint file at all.
    #[error("checkpoint {path}: not a swimfsi checkpoint (bad magic bytes)")]
    Magic { path: PathBuf },
    /// Written by another version of the format.
    #[error(
        "checkpoint {path}: format version {found}, this build reads only version {expected}{}",
        if found < expected { " (written by an older swimfsi: resume with that build, or rerun)" } else { "" }
    )]
    Version { path: PathBuf, found: u32, expected: u32 },
    /// The file's length or checksum does not match its content: damaged.
    #[error("checkpoint {path}: damaged ({damage})")]
    Damaged { path: PathBuf, damage: Damage },
    /// The checkpoint belongs to another case than DIR/case.toml.
    #[error("checkpoint {path}: written for another case (case hash {found:016x}, case.toml has {expected:016x})")]
    CaseMismatch { path: PathBuf, found: u64, expected: u64 },
    /// The payload passed the checksum but does not decode as this version's state.
    #[error("checkpoint {path}: the state does not decode: {source}")]
    Decode { path: PathBuf, source: postcard::Error },
    /// The payload decoded with bytes left over.
    #[error("checkpoint {path}: {count} bytes left over after the state")]
    TrailingBytes { path: PathBuf, count: usize },
    /// The state could not be encoded.
    #[error("checkpoint {path}: the state does not encode: {source}")]
    Encode { path: PathBuf, source: postcard::Error },
}

/// How a checkpoint file is damaged.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum Damage {
    /// Too short to hold the header and the checksum.
    #[error("{len} bytes, shorter than the header")]
    Short { len: usize },
    /// The length does not match the payload length the header announces.
    #[error("{len} bytes, the header announces a payload of {payload}")]
    Length { len: usize, payload: u64 },
    /// The stored checksum does not match the content's.
    #[error("checksum {stored:016x} does not match the content's {computed:016x}")]
    Checksum { stored: u64, computed: u64 },
}

/// The hash identifying a case in a checkpoint: FNV-1a 64 of its TOML serialisation.
pub fn case_hash(case: &crate::Case) -> u64 {
    fnv1a(FNV_OFFSET, case.to_toml_string().as_bytes())
}

/// Encodes the file of `state` at `step` of the case hashed `case_hash` into `out` (cleared first; its
/// allocation is reused).
pub fn encode<T: Serialize>(
    path: &Path,
    state: &T,
    case_hash: u64,
    step: u64,
    out: &mut Vec<u8>,
) -> Result<(), CheckpointError> {
    out.clear();
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&0u32.to_le_bytes());
    out.extend_from_slice(&case_hash.to_le_bytes());
    out.extend_from_slice(&step.to_le_bytes());
    out.extend_from_slice(&0u64.to_le_bytes());
    *out = postcard::to_extend(state, std::mem::take(out)).map_err(|source| CheckpointError::Encode {
        path: path.to_path_buf(),
        source,
    })?;
    let payload = (out.len() - HEADER) as u64;
    out[32..HEADER].copy_from_slice(&payload.to_le_bytes());
    let sum = fnv1a(FNV_OFFSET, out);
    out.extend_from_slice(&sum.to_le_bytes());
    Ok(())
}

/// Writes the file of `state` to `path` atomically, encoding it in `buf` (reused between checkpoints).
pub fn write<T: Serialize>(
    path: &Path,
    state: &T,
    case_hash: u64,
    step: u64,
    buf: &mut Vec<u8>,
) -> Result<(), CheckpointError> {
    encode(path, state, case_hash, step, buf)?;
    crate::io::write_atomic(path, buf)?;
    Ok(())
}

/// A checked, decoded checkpoint.
#[derive(Debug, Clone, PartialEq)]
pub struct Checkpoint<T> {
    /// Where it was read from.
    pub path: PathBuf,
    /// The step of the state, from the header.
    pub step: u64,
    /// The state.
    pub state: T,
}

/// Reads `path`, checks it (magic, version, length, checksum, case hash) and decodes its state.
pub fn read<T: DeserializeOwned>(path: &Path, expected_case: u64) -> Result<Checkpoint<T>, CheckpointError> {
    let bytes = std::fs::read(path).map_err(|source| CheckpointError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    decode(path, &bytes, expected_case)
}

/// Checks and decodes the bytes of a file read from `path`.
pub fn decode<T: DeserializeOwned>(
    path: &Path,
    bytes: &[u8],
    expected_case: u64,
) -> Result<Checkpoint<T>, CheckpointError> {
    let p = || path.to_path_buf();
    let damaged = |damage| CheckpointError::Damaged { path: p(), damage };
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
    let len = bytes.len();
    if len < HEADER + CHECKSUM {
        return Err(damaged(Damage::Short { len }));
    }
    let word = |at: usize| u64::from_le_bytes(bytes[at..at + 8].try_into().expect("8 bytes"));
    let payload = word(32);
    let expected_len = (HEADER as u64)
        .checked_add(payload)
        .and_then(|l| l.checked_add(CHECKSUM as u64));
    if expected_len != Some(len as u64) {
        return Err(damaged(Damage::Length { len, payload }));
    }
    let end = len - CHECKSUM;
    let computed = fnv1a(FNV_OFFSET, &bytes[..end]);
    let stored = word(end);
    if computed != stored {
        return Err(damaged(Damage::Checksum { stored, computed }));
    }
    let case_hash = word(16);
    if case_hash != expected_case {
        return Err(CheckpointError::CaseMismatch {
            path: p(),
            found: case_hash,
            expected: expected_case,
        });
    }
    let (state, rest) = postcard::take_from_bytes(&bytes[HEADER..end])
        .map_err(|source| CheckpointError::Decode { path: p(), source })?;
    if !rest.is_empty() {
        return Err(CheckpointError::TrailingBytes {
            path: p(),
            count: rest.len(),
        });
    }
    Ok(Checkpoint {
        path: p(),
        step: word(24),
        state,
    })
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

    #[derive(Debug, PartialEq, serde::Serialize, serde::Deserialize)]
    struct Sample {
        count: usize,
        values: Vec<f64>,
        pair: [f64; 2],
    }

    fn sample() -> Sample {
        // A NaN with a payload and the sign bit, a signed zero, a subnormal and the extremes.
        let odd_nan = f64::from_bits(0xfff8_0000_dead_beef);
        Sample {
            count: 300,
            values: vec![odd_nan, -0.0, f64::MIN_POSITIVE / 3.0, f64::MAX, f64::NEG_INFINITY, 0.1],
            pair: [f64::from_bits(0x7ff0_0000_0000_0001), 1.0],
        }
    }

    fn bits(s: &Sample) -> Vec<u64> {
        s.values.iter().chain(&s.pair).map(|v| v.to_bits()).collect()
    }

    #[test]
    fn every_f64_round_trips_bit_for_bit_and_every_damage_is_refused() {
        let p = Path::new("x.ckpt");
        let mut bytes = Vec::new();
        encode(p, &sample(), 7, 3, &mut bytes).unwrap();
        let f: Checkpoint<Sample> = decode(p, &bytes, 7).unwrap();
        assert_eq!(f.step, 3);
        assert_eq!(f.state.count, 300);
        assert_eq!(bits(&f.state), bits(&sample()));
        // Same state, same bytes.
        let mut again = vec![1, 2, 3];
        encode(p, &sample(), 7, 3, &mut again).unwrap();
        assert_eq!(again, bytes);
        // Every single-byte change is caught by some check.
        for i in 0..bytes.len() {
            let mut b = bytes.clone();
            b[i] ^= 0x10;
            assert!(decode::<Sample>(p, &b, 7).is_err(), "byte {i}");
        }
        assert!(matches!(
            decode::<Sample>(p, &bytes[..bytes.len() - 1], 7),
            Err(CheckpointError::Damaged {
                damage: Damage::Length { .. },
                ..
            })
        ));
        assert!(matches!(
            decode::<Sample>(p, &bytes, 8),
            Err(CheckpointError::CaseMismatch { .. })
        ));
        let mut b = bytes.clone();
        b[8] = 3;
        let e = decode::<Sample>(p, &b, 7).unwrap_err();
        assert!(matches!(e, CheckpointError::Version { found: 3, .. }), "{e}");
        assert_eq!(
            e.to_string(),
            format!(
                "checkpoint x.ckpt: format version 3, this build reads only version {FORMAT_VERSION} (written by an \
                 older swimfsi: resume with that build, or rerun)"
            )
        );
    }

    #[test]
    fn a_payload_of_another_layout_is_refused_not_misread() {
        let p = Path::new("x.ckpt");
        let mut bytes = Vec::new();
        encode(p, &(1u8, 2u8), 7, 3, &mut bytes).unwrap();
        assert!(matches!(
            decode::<Sample>(p, &bytes, 7),
            Err(CheckpointError::Decode { .. })
        ));
        encode(p, &sample(), 7, 3, &mut bytes).unwrap();
        assert!(matches!(
            decode::<(usize, Vec<f64>)>(p, &bytes, 7),
            Err(CheckpointError::TrailingBytes { .. })
        ));
    }
}

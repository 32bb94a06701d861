//! Files a run writes: atomic writes, output directories, CSV time series.

pub mod npy;
pub mod snapshot;
pub mod vtk;

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

/// An output file or directory could not be written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// The directory holds a previous run and overwriting was not asked for.
    #[error("{0} already holds results (found {1}); choose another --out or pass --force to overwrite")]
    Occupied(PathBuf, String),
    /// An I/O operation failed.
    #[error("cannot write {path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    /// A file to be continued does not hold what its checkpoint recorded.
    #[error("{path}: {what}")]
    Inconsistent { path: PathBuf, what: String },
}

/// FNV-1a 64 over `bytes`, continuing from `h` (start from [`FNV_OFFSET`]): the integrity hash of the files a
/// run writes (the time series' running hash, the checkpoint's checksum and case hash). Not cryptographic: it
/// catches damage and mix-ups, not tampering.
pub fn fnv1a(mut h: u64, bytes: &[u8]) -> u64 {
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The FNV-1a 64 offset basis.
pub const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> OutputError + '_ {
    move |source| OutputError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Writes `bytes` to `path` atomically: a temporary file in the same directory, synced, then renamed, so a
/// reader (or a crash) never sees a half-written file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    fs::create_dir_all(dir).map_err(io_err(dir))?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    {
        let mut f = fs::File::create(&tmp).map_err(io_err(&tmp))?;
        f.write_all(bytes).map_err(io_err(&tmp))?;
        f.sync_all().map_err(io_err(&tmp))?;
    }
    fs::rename(&tmp, path).map_err(io_err(path))
}

/// Prepares a run's output directory: creates it, and refuses one that holds any of `markers` (files a
/// previous run wrote) unless `force`, in which case those files are removed first.
pub fn prepare_output_dir(dir: &Path, markers: &[&str], force: bool) -> Result<(), OutputError> {
    fs::create_dir_all(dir).map_err(io_err(dir))?;
    for m in markers {
        let p = dir.join(m);
        if p.exists() {
            if !force {
                return Err(OutputError::Occupied(dir.to_path_buf(), m.to_string()));
            }
            if p.is_dir() {
                fs::remove_dir_all(&p).map_err(io_err(&p))?;
            } else {
                fs::remove_file(&p).map_err(io_err(&p))?;
            }
        }
    }
    Ok(())
}

/// A CSV file written row by row through a buffer; `finish` flushes and renames it into place, so the final
/// name only ever holds a complete series (a failing run calls `finish` too, keeping what it had).
///
/// It counts the bytes and rows written and keeps a running FNV-1a hash of them, so a checkpoint can record
/// exactly where the file stood and a resumed run can verify the prefix and continue it
/// ([`CsvWriter::resume`]).
pub struct CsvWriter {
    tmp: PathBuf,
    path: PathBuf,
    out: std::io::BufWriter<fs::File>,
    line: String,
    position: CsvPosition,
}

/// Where a [`CsvWriter`] stands: bytes and rows written (the header included) and the FNV-1a 64 of the bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CsvPosition {
    /// Bytes written.
    pub bytes: u64,
    /// Lines written, the header included.
    pub rows: u64,
    /// FNV-1a 64 of the bytes written.
    pub hash: u64,
}

impl CsvWriter {
    /// Starts `path` with the given header columns.
    pub fn create(path: &Path, header: &[&str]) -> Result<Self, OutputError> {
        let tmp = path.with_extension("csv.partial");
        let f = fs::File::create(&tmp).map_err(io_err(&tmp))?;
        let mut w = CsvWriter {
            tmp,
            path: path.to_path_buf(),
            out: std::io::BufWriter::new(f),
            line: String::new(),
            position: CsvPosition {
                bytes: 0,
                rows: 0,
                hash: FNV_OFFSET,
            },
        };
        w.line = header.join(",");
        w.line.push('\n');
        w.write_line()?;
        Ok(w)
    }

    /// Continues the series a checkpoint recorded at `at`: takes `path`'s partial file (or `path` itself, left
    /// by a run that stopped), checks that its first `at.bytes` bytes hash to `at.hash`, cuts off whatever was
    /// written after the checkpoint and appends from there.
    pub fn resume(path: &Path, at: CsvPosition) -> Result<Self, OutputError> {
        let tmp = path.with_extension("csv.partial");
        let source = if tmp.exists() { tmp.clone() } else { path.to_path_buf() };
        let inconsistent = |what: String| OutputError::Inconsistent {
            path: source.clone(),
            what,
        };
        let bytes = fs::read(&source).map_err(io_err(&source))?;
        if (bytes.len() as u64) < at.bytes {
            return Err(inconsistent(format!(
                "{} bytes, shorter than the {} the checkpoint recorded",
                bytes.len(),
                at.bytes
            )));
        }
        let prefix = &bytes[..at.bytes as usize];
        let hash = fnv1a(FNV_OFFSET, prefix);
        let rows = prefix.iter().filter(|&&b| b == b'\n').count() as u64;
        if hash != at.hash || rows != at.rows {
            return Err(inconsistent(format!(
                "the first {} bytes are not those the checkpoint recorded ({rows} rows, hash {hash:016x}; \
                 expected {} rows, hash {:016x})",
                at.bytes, at.rows, at.hash
            )));
        }
        if source != tmp {
            fs::rename(&source, &tmp).map_err(io_err(&tmp))?;
        }
        let f = fs::OpenOptions::new().write(true).open(&tmp).map_err(io_err(&tmp))?;
        f.set_len(at.bytes).map_err(io_err(&tmp))?;
        let mut f = f;
        std::io::Seek::seek(&mut f, std::io::SeekFrom::Start(at.bytes)).map_err(io_err(&tmp))?;
        Ok(CsvWriter {
            tmp,
            path: path.to_path_buf(),
            out: std::io::BufWriter::new(f),
            line: String::new(),
            position: at,
        })
    }

    /// Where the file stands.
    pub fn position(&self) -> CsvPosition {
        self.position
    }

    /// Flushes and syncs the partial file, so that everything up to [`CsvWriter::position`] is on disk.
    pub fn sync(&mut self) -> Result<(), OutputError> {
        self.out.flush().map_err(io_err(&self.tmp))?;
        self.out.get_ref().sync_data().map_err(io_err(&self.tmp))
    }

    fn write_line(&mut self) -> Result<(), OutputError> {
        let b = self.line.as_bytes();
        self.position.bytes += b.len() as u64;
        self.position.rows += 1;
        self.position.hash = fnv1a(self.position.hash, b);
        self.out.write_all(b).map_err(io_err(&self.path))
    }

    /// Appends one row of numbers, each in shortest round-trip form.
    pub fn row(&mut self, values: &[f64]) -> Result<(), OutputError> {
        use std::fmt::Write as _;
        self.line.clear();
        for (i, v) in values.iter().enumerate() {
            if i > 0 {
                self.line.push(',');
            }
            let _ = write!(self.line, "{v}");
        }
        self.line.push('\n');
        self.write_line()
    }

    /// Flushes to disk and moves the file to its final name.
    pub fn finish(mut self) -> Result<(), OutputError> {
        self.out.flush().map_err(io_err(&self.tmp))?;
        self.out.get_ref().sync_all().map_err(io_err(&self.tmp))?;
        fs::rename(&self.tmp, &self.path).map_err(io_err(&self.path))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atomic_write_replaces_and_leaves_no_temporary() {
        let dir = std::env::temp_dir().join(format!("swimfsi-io-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        let p = dir.join("a.json");
        write_atomic(&p, b"one").unwrap();
        write_atomic(&p, b"two").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"two");
        assert_eq!(fs::read_dir(&dir).unwrap().count(), 1);
        assert!(matches!(
            prepare_output_dir(&dir, &["a.json"], false),
            Err(OutputError::Occupied(..))
        ));
        prepare_output_dir(&dir, &["a.json"], true).unwrap();
        assert!(!p.exists());
        fs::remove_dir_all(&dir).unwrap();
    }
}

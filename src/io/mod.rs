//! Files a run writes: atomic writes, output directories, CSV time series.

pub mod keep;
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
    /// The directory holds what another command (or another case) wrote, per its marker ([`MARKER`]).
    #[error(
        "{} {}; choose another --out{}",
        dir.display(),
        match (found == wanted, case) {
            (true, Some(c)) => format!("already holds results of `swimfsi {found}` for another case (hash {c})"),
            (true, None) => format!("already holds results of `swimfsi {found}` for another case"),
            (false, Some(c)) => format!("holds the output of `swimfsi {found}` (case {c}), not of `swimfsi {wanted}`"),
            (false, None) => format!("holds the output of `swimfsi {found}`, not of `swimfsi {wanted}`"),
        },
        if *forceable { " or pass --force to replace it" } else { "" }
    )]
    OtherKind {
        dir: PathBuf,
        found: String,
        case: Option<String>,
        wanted: &'static str,
        forceable: bool,
    },
    /// A file in the directory was not written by swimfsi and would be overwritten.
    #[error(
        "{} is not a file swimfsi wrote (no {MARKER} marker beside it and no results), and `swimfsi {command}` \
         would overwrite it; move it or choose another --out (swimfsi never overwrites a file it did not write)",
        path.display()
    )]
    NotOurs { path: PathBuf, command: &'static str },
    /// A picture's output directory holds files of someone else's, or a picture file is already there.
    #[error(
        "--out {}: {what}; {advice} (`swimfsi {command}` never writes over or among files it did not write)",
        path.display()
    )]
    Foreign {
        path: PathBuf,
        what: String,
        command: &'static str,
        /// What to do instead.
        advice: &'static str,
    },
    /// `swimfsi keep` refused its source or its destination ([`keep::keep`]).
    #[error("{}: {what}; {advice} (`swimfsi keep` never writes over or among files it did not write)", path.display())]
    KeepRefused {
        path: PathBuf,
        what: String,
        /// What to do instead.
        advice: &'static str,
    },
    /// `--out` names something that is not a directory.
    #[error("--out {}: is a file, not a directory; give a directory (it is created if missing)", .0.display())]
    NotADirectory(PathBuf),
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
    // Unique per writer: the process id and a number no other write of this process takes (two threads
    // writing the same file, as two points of a sweep once did, never share a temporary file).
    static WRITES: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let serial = WRITES.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let tmp = dir.join(format!(".{name}.{}-{serial}.tmp", std::process::id()));
    {
        let mut f = fs::File::create(&tmp).map_err(io_err(&tmp))?;
        f.write_all(bytes).map_err(io_err(&tmp))?;
        f.sync_all().map_err(io_err(&tmp))?;
    }
    fs::rename(&tmp, path).map_err(io_err(path))
}

/// The marker file every command that writes a directory leaves in it: which command wrote the directory
/// and for which case (`{"command": "run", "case": "<16 hex digits>"}`, the case's [`crate::checkpoint::case_hash`];
/// for a sweep the hash of its resolved points). [`claim_output_dir`] reads it before anything is written.
pub const MARKER: &str = "swimfsi.json";

/// The files and folders a command writes into its output directory: the ones `--force` clears, and the
/// only ones it clears.
pub fn owned_files(command: &str) -> &'static [&'static str] {
    match command {
        "run" => &[
            "timeseries.csv",
            "timeseries.csv.partial",
            "summary.json",
            "envelope.csv",
            "envelope.csv.partial",
            "final.ckpt",
            "case.toml",
            "failure.json",
            "checkpoints",
            "snapshots",
            "snapshots.pvd",
            "plots",
        ],
        "fluid" => &[
            "timeseries.csv",
            "timeseries.csv.partial",
            "summary.json",
            "failure.json",
            "plots",
        ],
        "sweep" => &["results.csv", "sweep.json", "points", "plots"],
        "onset" => &[
            "onset.csv",
            "windows.csv",
            "onset.json",
            "measure.csv",
            "passive.csv",
            "calibration.csv",
            "plots",
        ],
        _ => &[],
    }
}

/// Files that show a directory holds results: a markerless directory holding one of them was written by
/// a swimfsi from before the marker.
const RESULT_FILES: [&str; 9] = [
    "onset.csv",
    "onset.json",
    "timeseries.csv",
    "timeseries.csv.partial",
    "summary.json",
    "failure.json",
    "checkpoints",
    "results.csv",
    "points",
];

/// What a directory's marker says.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Marker {
    /// The command that wrote the directory (`run`, `fluid`, `sweep`).
    pub command: String,
    /// The hash of its case (16 hex digits), if it recorded one.
    pub case: Option<String>,
}

/// Reads `dir`'s marker, if it has a readable one.
pub fn read_marker(dir: &Path) -> Option<Marker> {
    let text = fs::read_to_string(dir.join(MARKER)).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    Some(Marker {
        command: v["command"].as_str()?.to_string(),
        case: v["case"].as_str().map(str::to_string),
    })
}

/// Writes `dir`'s marker.
pub fn write_marker(dir: &Path, command: &str, case: &str) -> Result<(), OutputError> {
    let json = serde_json::json!({ "command": command, "case": case, "swimfsi": env!("CARGO_PKG_VERSION") });
    write_atomic(&dir.join(MARKER), json.to_string().as_bytes())
}

/// Removes `dir/name`, a file or a folder, if it is there.
fn remove_entry(dir: &Path, name: &str) -> Result<(), OutputError> {
    let p = dir.join(name);
    let r = match fs::symlink_metadata(&p) {
        Err(_) => return Ok(()),
        Ok(m) if m.is_dir() => fs::remove_dir_all(&p),
        Ok(_) => fs::remove_file(&p),
    };
    r.map_err(io_err(&p))
}

/// The output-directory contract of a command that writes (`run`, `fluid`): creates `dir` if missing and
/// refuses it, before anything is written, when
/// - it is not a directory;
/// - its marker ([`MARKER`]) names another command or another case (`case`, 16 hex digits), unless
///   `force`: then what that command and this one own ([`owned_files`]) is cleared;
/// - it holds results of this command (a previous run), unless `force`: then they are cleared;
/// - it has no marker but holds results (`RESULT_FILES`: a swimfsi from before the marker wrote it),
///   unless `force`: then what this command owns is cleared;
/// - a file this command writes is there, with no marker and no results beside it: a user's file (say
///   the case file itself in `--out .`), never overwritten, not even with `force`.
///
/// On success the marker names `command` and `case`. Nothing but the owned files is ever removed.
pub fn claim_output_dir(dir: &Path, command: &'static str, case: &str, force: bool) -> Result<(), OutputError> {
    if dir.exists() && !dir.is_dir() {
        return Err(OutputError::NotADirectory(dir.to_path_buf()));
    }
    fs::create_dir_all(dir).map_err(io_err(dir))?;
    let owned = owned_files(command);
    let present = |names: &[&'static str]| {
        names
            .iter()
            .find(|n| fs::symlink_metadata(dir.join(n)).is_ok())
            .copied()
    };
    match read_marker(dir) {
        Some(m) if m.command != command || m.case.as_deref().is_some_and(|c| c != case) => {
            let theirs = owned_files(&m.command);
            if present(theirs).or(present(owned)).is_some() {
                if !force {
                    return Err(OutputError::OtherKind {
                        dir: dir.to_path_buf(),
                        found: m.command,
                        case: m.case,
                        wanted: command,
                        forceable: true,
                    });
                }
                for n in theirs.iter().chain(owned) {
                    remove_entry(dir, n)?;
                }
            }
        }
        Some(_) => {
            if let Some(found) = present(owned) {
                if !force {
                    return Err(OutputError::Occupied(dir.to_path_buf(), found.to_string()));
                }
                for n in owned {
                    remove_entry(dir, n)?;
                }
            }
        }
        None => match present(&RESULT_FILES) {
            Some(found) if !force => return Err(OutputError::Occupied(dir.to_path_buf(), found.to_string())),
            Some(_) => {
                for n in owned {
                    remove_entry(dir, n)?;
                }
            }
            None => {
                if let Some(theirs) = present(owned) {
                    return Err(OutputError::NotOurs {
                        path: dir.join(theirs),
                        command,
                    });
                }
            }
        },
    }
    write_marker(dir, command, case)
}

/// The output-directory contract of the commands that write a fixed set of files and have no `--force`
/// (`plot`, `stability`, `reproduce` of a figure that is not a sweep; `animate` through
/// [`claim_picture_file`]): `dir` must be a directory (created if missing) that `command` marked before,
/// new or empty, or the `plots/` folder of the result directory drawn (`owned`: the result's command owns
/// it); a directory marked by another command (a run's, a sweep's) or holding someone else's files is
/// refused. Its files are then rewritten in place, so there is nothing to `--force`. The marker names
/// `command` and `case` (for `plot`, the drawn directory's case).
pub fn claim_unforced_dir(dir: &Path, command: &'static str, case: &str, owned: bool) -> Result<(), OutputError> {
    if dir.exists() && !dir.is_dir() {
        return Err(OutputError::NotADirectory(dir.to_path_buf()));
    }
    match read_marker(dir) {
        Some(m) if m.command == command => {}
        Some(m) => {
            return Err(OutputError::OtherKind {
                dir: dir.to_path_buf(),
                found: m.command,
                case: m.case,
                wanted: command,
                forceable: false,
            });
        }
        None if owned => {}
        None => refuse_if_not_empty(dir, command, "give a new or empty directory")?,
    }
    fs::create_dir_all(dir).map_err(io_err(dir))?;
    write_marker(dir, command, case)
}

/// Refuses the unmarked directory `dir` for `command` if it holds anything (all of it the user's: swimfsi
/// writes its marker first), with `advice` on what to give instead; a missing or empty directory passes.
pub fn refuse_if_not_empty(dir: &Path, command: &'static str, advice: &'static str) -> Result<(), OutputError> {
    match fs::read_dir(dir).map_or(0, |e| e.count()) {
        0 => Ok(()),
        others => Err(OutputError::Foreign {
            path: dir.to_path_buf(),
            what: match others {
                1 => "it holds a file or folder swimfsi did not write".to_string(),
                n => format!("it holds {n} files or folders swimfsi did not write"),
            },
            command,
            advice,
        }),
    }
}

/// The contract of a picture written to a file the user names (`animate --out FILE`, `--still FILE`): the
/// file must not exist unless it is in a directory `plot` marked ([`claim_unforced_dir`]) or the drawn
/// directory's `plots/` (`owned`), where swimfsi drew it before. Its folder is created if missing.
pub fn claim_picture_file(file: &Path, command: &'static str, owned: bool) -> Result<(), OutputError> {
    let dir = file
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    if file.is_dir() {
        return Err(OutputError::Foreign {
            path: file.to_path_buf(),
            what: "it is a directory, not a file name".to_string(),
            command,
            advice: "give the name of the file to write",
        });
    }
    let ours = owned || read_marker(dir).is_some_and(|m| m.command == "plot");
    if file.exists() && !ours {
        return Err(OutputError::Foreign {
            path: file.to_path_buf(),
            what: "the file exists and swimfsi did not write it here".to_string(),
            command,
            advice: "remove it or give another file name",
        });
    }
    fs::create_dir_all(dir).map_err(io_err(dir))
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
        let source = CsvWriter::check_prefix(path, at)?;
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

    /// The file [`CsvWriter::resume`] continues (`path`'s partial file, or `path` itself), checked against
    /// the position a checkpoint recorded, `at`; reads only.
    pub fn check_prefix(path: &Path, at: CsvPosition) -> Result<PathBuf, OutputError> {
        let tmp = path.with_extension("csv.partial");
        let source = if tmp.exists() { tmp } else { path.to_path_buf() };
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
        Ok(source)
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
        fs::remove_dir_all(&dir).unwrap();
    }
}

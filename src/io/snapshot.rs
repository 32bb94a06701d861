//! Snapshots of the body and the wake, streamed to disk on the schedule of the case's `[output]` section.
//!
//! Layout of a run directory `DIR` (snapshot numbers `k` count from 0, six digits or more):
//!
//! - `DIR/snapshots/body_k.npy`: float64 array of shape (N+1, 7), one row per node from the head, columns
//!   [`BODY_COLUMNS`]: x (m), y (m), u (m/s), v (m/s), kappa (1/m, spline curvature), s (m, arc length of
//!   the undeformed body from the head), gamma (m^2/s, the node's bound vortex).
//! - `DIR/snapshots/wake_k.npy`: float64 array of shape (M, 3), columns [`WAKE_COLUMNS`]: x (m), y (m),
//!   gamma (m^2/s, positive counter-clockwise), in shedding order; only in snapshots that hold the wake.
//! - `DIR/snapshots/index.csv`: one row per snapshot, columns [`INDEX_COLUMNS`].
//! - with `output.vtk`: `DIR/snapshots/body_k.vtp` (polyline with point fields velocity, curvature,
//!   circulation, arc_length), `DIR/snapshots/wake_k.vtp` (vertices with the field circulation), and
//!   `DIR/snapshots.pvd`, the collection ParaView opens as an animation (part 0 the body, part 1 the wake).
//!
//! Every buffer is sized at the start for the largest snapshot of the run (the wake's capacity is one
//! particle per step), so memory stays bounded however long the run, and the time step itself never
//! allocates for snapshots. Each file appears under its final name only when complete.

use super::npy::{self, Matrix, NpyError};
use super::vtk::{PolyData, PvdWriter, Topology};
use super::{CsvWriter, OutputError};
use crate::Case;
use crate::sim::Simulation;
use crate::wake::Particles;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// Columns of a body snapshot.
pub const BODY_COLUMNS: [&str; 7] = ["x_m", "y_m", "u_m_s", "v_m_s", "kappa_1_m", "s_m", "gamma_m2_s"];
/// Columns of a wake snapshot.
pub const WAKE_COLUMNS: [&str; 3] = ["x_m", "y_m", "gamma_m2_s"];
/// Columns of `snapshots/index.csv`: snapshot number, step, time (s), nodes, wake particles written (0 when
/// the snapshot has no wake file) and whether it has one (1 or 0).
pub const INDEX_COLUMNS: [&str; 6] = ["snapshot", "step", "t_s", "nodes", "wake_particles", "has_wake"];
/// Folder of the snapshot files inside a run directory.
pub const SNAPSHOT_DIR: &str = "snapshots";
/// The ParaView collection inside a run directory.
pub const PVD_FILE: &str = "snapshots.pvd";

/// When snapshots are taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Schedule {
    /// A snapshot every this many steps (>= 1).
    pub every: usize,
    /// The wake in every this-many-th snapshot (0 = never, except the last snapshot).
    pub wake_every: usize,
    /// Also write VTK files.
    pub vtk: bool,
}

impl Schedule {
    /// The schedule of a (validated) case; `None` when snapshots are off.
    pub fn from_case(case: &Case) -> Option<Schedule> {
        let o = &case.output;
        let every = if o.snapshot_every > 0 {
            o.snapshot_every
        } else if o.snapshot_interval > 0.0 {
            crate::config::whole_steps(o.snapshot_interval, case.numerics.dt)?
        } else {
            return None;
        };
        (every > 0).then_some(Schedule {
            every,
            wake_every: o.snapshot_wake_every,
            vtk: o.vtk,
        })
    }
}

/// Writes the snapshots of one run. Does nothing when the case's snapshots are off.
pub struct SnapshotRecorder {
    inner: Option<Active>,
}

struct Active {
    schedule: Schedule,
    dir: PathBuf,
    run_dir: PathBuf,
    total_steps: usize,
    count: usize,
    index: CsvWriter,
    pvd: Option<PvdWriter>,
    npy: Vec<u8>,
    body_vtp: PolyData,
    wake_vtp: PolyData,
    arc: Vec<f64>,
    name: String,
}

impl SnapshotRecorder {
    /// A recorder that writes nothing.
    pub fn none() -> Self {
        SnapshotRecorder { inner: None }
    }

    /// Whether the case asks for snapshots.
    pub fn enabled(case: &Case) -> bool {
        Schedule::from_case(case).is_some()
    }

    /// Prepares `run_dir/snapshots` for the run of `case` of `total_steps` steps: a previous run's snapshots
    /// there are an error without `force` and are removed with it (also when this run takes none).
    pub fn create(case: &Case, run_dir: &Path, total_steps: usize, force: bool) -> Result<Self, OutputError> {
        let dir = run_dir.join(SNAPSHOT_DIR);
        let pvd_path = run_dir.join(PVD_FILE);
        for p in [&dir, &pvd_path] {
            if p.exists() {
                if !force {
                    return Err(OutputError::Occupied(run_dir.to_path_buf(), p.display().to_string()));
                }
                let r = if p.is_dir() {
                    std::fs::remove_dir_all(p)
                } else {
                    std::fs::remove_file(p)
                };
                r.map_err(|source| OutputError::Io {
                    path: p.clone(),
                    source,
                })?;
            }
        }
        let Some(schedule) = Schedule::from_case(case) else {
            return Ok(SnapshotRecorder { inner: None });
        };
        std::fs::create_dir_all(&dir).map_err(|source| OutputError::Io {
            path: dir.clone(),
            source,
        })?;
        let nodes = case.structure.elements + 1;
        // The wake gains at most one particle per step.
        let particles = total_steps + 2;
        let h = case.structure.length / case.structure.elements as f64;
        Ok(SnapshotRecorder {
            inner: Some(Active {
                schedule,
                index: CsvWriter::create(&dir.join("index.csv"), &INDEX_COLUMNS)?,
                pvd: if schedule.vtk {
                    Some(PvdWriter::create(&pvd_path)?)
                } else {
                    None
                },
                npy: Vec::with_capacity(128 + 8 * (7 * nodes).max(3 * particles)),
                body_vtp: PolyData::with_capacity(nodes, 3 + 3),
                wake_vtp: PolyData::with_capacity(particles, 1),
                arc: (0..nodes).map(|i| i as f64 * h).collect(),
                name: String::with_capacity(64),
                dir,
                run_dir: run_dir.to_path_buf(),
                total_steps,
                count: 0,
            }),
        })
    }

    /// Whether snapshots are being written.
    pub fn is_active(&self) -> bool {
        self.inner.is_some()
    }

    /// Snapshots written so far.
    pub fn count(&self) -> usize {
        self.inner.as_ref().map_or(0, |a| a.count)
    }

    /// Takes a snapshot of `sim` after step `step` if the schedule says so (step 0 and the last step always
    /// do; the last one always with the wake). Call it after every step with the simulation observed.
    pub fn record(&mut self, sim: &Simulation, step: usize) -> Result<(), OutputError> {
        let Some(a) = self.inner.as_mut() else {
            return Ok(());
        };
        let last = step == a.total_steps;
        if !step.is_multiple_of(a.schedule.every) && !last {
            return Ok(());
        }
        let with_wake = last || (a.schedule.wake_every > 0 && a.count.is_multiple_of(a.schedule.wake_every));
        a.write(sim, step, with_wake)
    }

    /// Takes the last snapshot, with the wake, after step `step` of a run that ends before the step count
    /// it was created for (a stopping rule ended it); call it instead of [`SnapshotRecorder::record`].
    pub fn record_last(&mut self, sim: &Simulation, step: usize) -> Result<(), OutputError> {
        match self.inner.as_mut() {
            Some(a) => a.write(sim, step, true),
            None => Ok(()),
        }
    }

    /// Closes the index and the ParaView collection (also after a failed run, keeping what was written).
    pub fn finish(self) -> Result<(), OutputError> {
        let Some(a) = self.inner else { return Ok(()) };
        a.index.finish()?;
        if let Some(p) = a.pvd {
            p.finish()?;
        }
        Ok(())
    }
}

impl Active {
    fn write(&mut self, sim: &Simulation, step: usize, with_wake: bool) -> Result<(), OutputError> {
        let (x, y, u, v) = sim.nodes();
        let kappa = sim.curvature();
        let (_, _, bound) = sim.fluid().bound_vortices();
        let n = x.len();
        let k = self.count;
        let t = sim.time();

        npy::encode_header(n, BODY_COLUMNS.len(), &mut self.npy);
        for i in 0..n {
            for val in [x[i], y[i], u[i], v[i], kappa[i], self.arc[i], bound[i]] {
                self.npy.extend_from_slice(&val.to_le_bytes());
            }
        }
        self.file_name("body", k, "npy");
        write_file(&self.dir, &self.name, &self.npy)?;

        let wake = sim.fluid().wake();
        if with_wake {
            let m = wake.len();
            npy::encode_header(m, WAKE_COLUMNS.len(), &mut self.npy);
            for j in 0..m {
                for val in [wake.x[j], wake.y[j], wake.gamma[j]] {
                    self.npy.extend_from_slice(&val.to_le_bytes());
                }
            }
            self.file_name("wake", k, "npy");
            write_file(&self.dir, &self.name, &self.npy)?;
        }

        if let Some(pvd) = self.pvd.as_mut() {
            let b = &mut self.body_vtp;
            b.begin(x, y, Topology::Polyline);
            b.vector("velocity", u, v);
            b.scalar("curvature", kappa);
            b.scalar("circulation", bound);
            b.scalar("arc_length", &self.arc);
            let text = b.finish();
            self.name.clear();
            let _ = write!(self.name, "{SNAPSHOT_DIR}/body_{k:06}.vtp");
            write_file(&self.run_dir, &self.name, text.as_bytes())?;
            pvd.dataset(t, 0, &self.name)?;
            if with_wake {
                let w = &mut self.wake_vtp;
                w.begin(&wake.x, &wake.y, Topology::Vertices);
                w.scalar("circulation", &wake.gamma);
                let text = w.finish();
                self.name.clear();
                let _ = write!(self.name, "{SNAPSHOT_DIR}/wake_{k:06}.vtp");
                write_file(&self.run_dir, &self.name, text.as_bytes())?;
                pvd.dataset(t, 1, &self.name)?;
            }
        }

        self.index.row(&[
            k as f64,
            step as f64,
            t,
            n as f64,
            if with_wake { wake.len() as f64 } else { 0.0 },
            f64::from(u8::from(with_wake)),
        ])?;
        self.count += 1;
        Ok(())
    }

    fn file_name(&mut self, what: &str, k: usize, ext: &str) {
        self.name.clear();
        let _ = write!(self.name, "{what}_{k:06}.{ext}");
    }
}

/// Writes `dir/name` through a temporary name and a rename, so a reader never sees a partial file. Not
/// synced: snapshots are many and small, and a crash loses at most the last ones.
fn write_file(dir: &Path, name: &str, bytes: &[u8]) -> Result<(), OutputError> {
    let path = dir.join(name);
    let tmp = path.with_extension("partial");
    let io = |p: &Path| {
        let p = p.to_path_buf();
        move |source| OutputError::Io { path: p, source }
    };
    let mut f = std::fs::File::create(&tmp).map_err(io(&tmp))?;
    f.write_all(bytes).map_err(io(&tmp))?;
    drop(f);
    std::fs::rename(&tmp, &path).map_err(io(&path))
}

/// Snapshot files that could not be read back.
#[derive(Debug, thiserror::Error)]
pub enum SnapshotError {
    /// A file could not be read.
    #[error("cannot read {path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    /// An array file is malformed.
    #[error(transparent)]
    Npy(#[from] NpyError),
    /// The index or an array does not have the expected layout.
    #[error("{path}: {message}")]
    Format { path: PathBuf, message: String },
}

/// One row of `snapshots/index.csv`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IndexEntry {
    /// Snapshot number (file suffix).
    pub snapshot: usize,
    /// Step after which it was taken.
    pub step: usize,
    /// Time (s).
    pub t: f64,
    /// Whether `wake_k.npy` exists.
    pub has_wake: bool,
}

/// A body snapshot read back: per-node columns as in [`BODY_COLUMNS`].
#[derive(Debug, Clone, PartialEq)]
pub struct BodySnapshot {
    /// Positions (m).
    pub x: Vec<f64>,
    /// See `x`.
    pub y: Vec<f64>,
    /// Velocities (m/s).
    pub u: Vec<f64>,
    /// See `u`.
    pub v: Vec<f64>,
    /// Spline curvature (1/m).
    pub kappa: Vec<f64>,
    /// Arc length of the undeformed body from the head (m).
    pub s: Vec<f64>,
    /// Bound vortex circulation at the node (m^2/s).
    pub gamma: Vec<f64>,
}

/// The snapshots of a run directory.
#[derive(Debug, Clone)]
pub struct SnapshotReader {
    dir: PathBuf,
    /// The index, in order of snapshot number.
    pub entries: Vec<IndexEntry>,
}

impl SnapshotReader {
    /// Opens `run_dir/snapshots` and reads its index.
    pub fn open(run_dir: &Path) -> Result<Self, SnapshotError> {
        let dir = run_dir.join(SNAPSHOT_DIR);
        let path = dir.join("index.csv");
        let text = std::fs::read_to_string(&path).map_err(|source| SnapshotError::Io {
            path: path.clone(),
            source,
        })?;
        let bad = |line: usize, message: String| SnapshotError::Format {
            path: path.clone(),
            message: format!("line {line}: {message}"),
        };
        let mut lines = text.lines();
        let header = lines.next().unwrap_or_default();
        if header != INDEX_COLUMNS.join(",") {
            return Err(bad(
                1,
                format!("header `{header}` is not `{}`", INDEX_COLUMNS.join(",")),
            ));
        }
        let mut entries = Vec::new();
        for (i, line) in lines.enumerate() {
            let vals: Vec<f64> = line
                .split(',')
                .map(|f| f.trim().parse::<f64>())
                .collect::<Result<_, _>>()
                .map_err(|e| bad(i + 2, format!("`{line}`: {e}")))?;
            if vals.len() != INDEX_COLUMNS.len() {
                return Err(bad(
                    i + 2,
                    format!("{} fields, expected {}", vals.len(), INDEX_COLUMNS.len()),
                ));
            }
            entries.push(IndexEntry {
                snapshot: vals[0] as usize,
                step: vals[1] as usize,
                t: vals[2],
                has_wake: vals[5] != 0.0,
            });
        }
        Ok(SnapshotReader { dir, entries })
    }

    /// The body of snapshot `k`.
    pub fn body(&self, k: usize) -> Result<BodySnapshot, SnapshotError> {
        let m = self.matrix("body", k, BODY_COLUMNS.len())?;
        Ok(BodySnapshot {
            x: m.column(0),
            y: m.column(1),
            u: m.column(2),
            v: m.column(3),
            kappa: m.column(4),
            s: m.column(5),
            gamma: m.column(6),
        })
    }

    /// The wake of snapshot `k` (an error when that snapshot has none).
    pub fn wake(&self, k: usize) -> Result<Particles, SnapshotError> {
        let m = self.matrix("wake", k, WAKE_COLUMNS.len())?;
        Ok(Particles {
            x: m.column(0),
            y: m.column(1),
            gamma: m.column(2),
        })
    }

    /// Path of a snapshot file, e.g. `("wake", 3, "vtp")`.
    pub fn path(&self, what: &str, k: usize, ext: &str) -> PathBuf {
        self.dir.join(format!("{what}_{k:06}.{ext}"))
    }

    fn matrix(&self, what: &str, k: usize, cols: usize) -> Result<Matrix, SnapshotError> {
        let path = self.path(what, k, "npy");
        let m = npy::read(&path)?;
        if m.cols != cols {
            return Err(SnapshotError::Format {
                path,
                message: format!("{} columns, expected {cols}", m.cols),
            });
        }
        Ok(m)
    }
}

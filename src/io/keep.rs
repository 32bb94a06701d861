//! `swimfsi keep DIR DEST`: a result directory copied without its large outputs (time series, checkpoints,
//! snapshots), the part worth keeping of a sweep. What is kept is what a sweep needs to be drawn again and
//! continued: each point's case, summary, labels ([`crate::reproduce`] reads the labels back where the
//! time series is gone) and body-wave envelope, the sweep's list of points, its tables and its pictures. A
//! kept sweep copied into a new directory continues there: its finished points are not run again. The final
//! states ([`crate::run::FINAL_STATE`]) are left out with the time series: an extension continues both
//! together, so a copy without its series could not be extended from them, and they are the largest file of
//! a finished point (about 3 MB for the default case: its analysis window's samples of the motion, the
//! energetics and the body's shape).
//!
//! In place of each time series the copy holds a decimated one ([`DECIMATED_SERIES`]): every
//! [`DECIMATE_EVERY`]th row of the columns [`DECIMATED_COLUMNS`] to six significant digits, about 85 kB for
//! a 300 s run at the default output rate (a row every 8 steps), so that the trends, window means and
//! energetics the documents quote from a run stay recomputable from what is kept.
//!
//! Of a sweep, only the points that have finished or failed are copied: one still running (or stopped with
//! a checkpoint, which is left out) would be a case file and nothing else, a point that reads as started
//! in the copy though nothing of its run is there; the copy runs it from the start when continued.
//!
//! The copy keeps the source's marker ([`super::MARKER`]), so it is the same sweep (or run) to every
//! command. It writes into a directory that is new, empty, or an earlier copy of the same result (its
//! marker names the same command and case), and there overwrites only the files the source has: a file
//! of the destination that the source lacks (a README beside the results, say) stays.

use super::{MARKER, OutputError, io_err, read_marker, write_atomic};
use std::fs;
use std::path::{Path, PathBuf};

/// The names left out of a kept copy, at every depth: the time series (its finished and its partial file),
/// the final state that continues it, the checkpoints and the snapshots. They are the large outputs, and
/// each can be computed again from the case kept beside it.
pub const LEFT_OUT: [&str; 6] = [
    "timeseries.csv",
    "timeseries.csv.partial",
    "final.ckpt",
    "checkpoints",
    "snapshots",
    "snapshots.pvd",
];

/// The decimated time series a kept copy holds beside where `timeseries.csv` was.
pub const DECIMATED_SERIES: &str = "timeseries_decimated.csv";

/// Rows of the time series per row of the decimated one: the first row and every this-many after it.
pub const DECIMATE_EVERY: usize = 16;

/// The columns of the time series the decimated one keeps, those of them the series has, in this order.
pub const DECIMATED_COLUMNS: [&str; 6] = [
    "t_s",
    "x_cm_m",
    "v_par_m_s",
    "tail_lateral_m",
    "power_actuator_w_per_m",
    "power_fluid_w_per_m",
];

/// The decimated copy of a time series' CSV text ([`DECIMATED_COLUMNS`], every [`DECIMATE_EVERY`]th row,
/// six significant digits); `None` when the header names none of the columns. A field that is not a
/// number is copied as it is.
pub fn decimate_series(text: &str) -> Option<String> {
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next()?.split(',').collect();
    let columns: Vec<(usize, &str)> = DECIMATED_COLUMNS
        .iter()
        .filter_map(|c| header.iter().position(|h| h == c).map(|i| (i, *c)))
        .collect();
    if columns.is_empty() {
        return None;
    }
    let mut out = columns.iter().map(|c| c.1).collect::<Vec<_>>().join(",");
    out.push('\n');
    for line in lines.step_by(DECIMATE_EVERY) {
        let fields: Vec<&str> = line.split(',').collect();
        let row: Vec<String> = columns
            .iter()
            .map(|&(i, _)| {
                let field = fields.get(i).copied().unwrap_or("");
                match field.parse::<f64>() {
                    Ok(0.0) => "0".to_string(),
                    Ok(v) => format!("{v:.5e}"),
                    Err(_) => field.to_string(),
                }
            })
            .collect();
        out.push_str(&row.join(","));
        out.push('\n');
    }
    Some(out)
}

/// What [`keep`] copied.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Kept {
    /// Files copied.
    pub files: usize,
    /// Their size (bytes).
    pub bytes: u64,
    /// Entries left out ([`LEFT_OUT`]), each counted once (a folder as one).
    pub left_out: usize,
    /// Point directories of a sweep left out because their point had neither finished nor failed.
    pub unfinished: usize,
}

/// Copies the result directory `src` (one that a swimfsi command wrote: it has the marker) into `dest`,
/// leaving out the [`LEFT_OUT`] entries and the temporary files of writes in progress, so that a sweep still
/// running in `src` is copied as far as it has finished. Refuses, before writing anything, a `src` without
/// the marker, a `dest` inside `src` (or `src` itself), and a `dest` that holds files but is not an earlier
/// copy of the same result (module docs).
pub fn keep(src: &Path, dest: &Path) -> Result<Kept, OutputError> {
    let refuse = |path: &Path, what: String, advice: &'static str| OutputError::KeepRefused {
        path: path.to_path_buf(),
        what,
        advice,
    };
    let Some(marker) = read_marker(src) else {
        return Err(refuse(
            src,
            format!("has no {MARKER} marker, so it is not a directory a swimfsi command wrote"),
            "give the --out directory of a run, a sweep or a swept figure",
        ));
    };
    let src_real = fs::canonicalize(src).map_err(io_err(src))?;
    if let Some(dest_real) = nearest_existing(dest).and_then(|p| fs::canonicalize(p).ok())
        && dest_real.starts_with(&src_real)
    {
        return Err(refuse(
            dest,
            format!("is {} itself or inside it", src.display()),
            "keep into a directory outside the result",
        ));
    }
    if dest.exists() {
        if !dest.is_dir() {
            return Err(refuse(
                dest,
                "is a file".into(),
                "give a directory (it is created if missing)",
            ));
        }
        let empty = fs::read_dir(dest).map_err(io_err(dest))?.next().is_none();
        let theirs = read_marker(dest);
        if !empty && theirs.as_ref() != Some(&marker) {
            let what = match theirs {
                Some(m) => format!(
                    "holds the output of `swimfsi {}`{}, not a copy of {}",
                    m.command,
                    m.case.map(|c| format!(" (case {c})")).unwrap_or_default(),
                    src.display()
                ),
                None => format!(
                    "holds files and no {MARKER} marker, so it is not a copy of {}",
                    src.display()
                ),
            };
            return Err(refuse(dest, what, "keep into a new or empty directory"));
        }
    }
    let mut kept = Kept::default();
    let points = src.join("points");
    let sweep = marker.command == "sweep";
    let unfinished = |d: &Path| {
        sweep
            && d.parent() == Some(points.as_path())
            && !d.join("summary.json").is_file()
            && !d.join("error.txt").is_file()
    };
    copy_dir(src, dest, &unfinished, &mut kept)?;
    Ok(kept)
}

/// `path` or its nearest ancestor that exists.
fn nearest_existing(path: &Path) -> Option<PathBuf> {
    let absolute = std::path::absolute(path).ok()?;
    absolute.ancestors().find(|p| p.exists()).map(Path::to_path_buf)
}

/// Copies the entries of `src` into `dest` (created), recursively, but the left-out ones and the
/// `unfinished` directories.
fn copy_dir(src: &Path, dest: &Path, unfinished: &dyn Fn(&Path) -> bool, kept: &mut Kept) -> Result<(), OutputError> {
    fs::create_dir_all(dest).map_err(io_err(dest))?;
    let mut entries: Vec<fs::DirEntry> = fs::read_dir(src)
        .map_err(io_err(src))?
        .collect::<Result<_, _>>()
        .map_err(io_err(src))?;
    entries.sort_by_key(|e| e.file_name());
    for entry in entries {
        let name = entry.file_name().to_string_lossy().into_owned();
        let from = entry.path();
        if LEFT_OUT.contains(&name.as_str()) {
            kept.left_out += 1;
            if name == "timeseries.csv" && from.is_file() {
                let text = fs::read_to_string(&from).map_err(io_err(&from))?;
                if let Some(decimated) = decimate_series(&text) {
                    write_atomic(&dest.join(DECIMATED_SERIES), decimated.as_bytes())?;
                    kept.files += 1;
                    kept.bytes += decimated.len() as u64;
                }
            }
            continue;
        }
        // A write in progress ([`write_atomic`]'s temporary file).
        if name.starts_with('.') && name.ends_with(".tmp") {
            continue;
        }
        let kind = entry.file_type().map_err(io_err(&from))?;
        let to = dest.join(&name);
        if kind.is_dir() && unfinished(&from) {
            kept.unfinished += 1;
        } else if kind.is_dir() {
            copy_dir(&from, &to, unfinished, kept)?;
        } else if kind.is_file() {
            let bytes = fs::read(&from).map_err(io_err(&from))?;
            write_atomic(&to, &bytes)?;
            kept.files += 1;
            kept.bytes += bytes.len() as u64;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("swimfsi-keep-{}-{name}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        d
    }

    /// A sweep directory as a run leaves it: the marker, the sweep's tables, a finished point with its time
    /// series and checkpoints, a point still running (partial series, a write in progress).
    fn sweep_dir(at: &Path) {
        let point = at.join("points/aaaa");
        fs::create_dir_all(point.join("checkpoints")).unwrap();
        fs::write(at.join(MARKER), r#"{"command":"sweep","case":"0123456789abcdef"}"#).unwrap();
        for f in ["results.csv", "labels.csv", "sweep.json", "fig.png"] {
            fs::write(at.join(f), f).unwrap();
        }
        for f in ["case.toml", "point.json", "summary.json", "labels.json", "final.ckpt"] {
            fs::write(point.join(f), f).unwrap();
        }
        let mut series = String::from("t_s,x_cm_m,v_par_m_s,coupling_iterations,tail_lateral_m\n");
        for i in 0..40 {
            let t = i as f64 * 0.01;
            series.push_str(&format!("{t},{},{},5,{}\n", 0.5 - t, 1.0 / 3.0 + t, -0.0));
        }
        fs::write(point.join("timeseries.csv"), series).unwrap();
        fs::write(point.join("checkpoints/step-1.ckpt"), "state").unwrap();
        let running = at.join("points/bbbb");
        fs::create_dir_all(&running).unwrap();
        fs::write(running.join("case.toml"), "case").unwrap();
        fs::write(running.join("timeseries.csv.partial"), "t").unwrap();
        fs::write(running.join(".summary.json.1-0.tmp"), "half").unwrap();
    }

    /// The copy holds the small files, the marker among them, none of the large ones and nothing of the
    /// point still running; a second copy over the first overwrites what the source has and keeps what only
    /// the copy has.
    #[test]
    fn a_kept_sweep_has_its_small_files_and_no_time_series() {
        let (src, dest) = (scratch("src"), scratch("dest"));
        sweep_dir(&src);
        let kept = keep(&src, &dest).unwrap();
        assert_eq!(kept.files, 10, "nine files and the decimated series");
        assert_eq!(kept.left_out, 3);
        assert_eq!(kept.unfinished, 1);
        assert_eq!(read_marker(&dest), read_marker(&src));
        for f in [
            "results.csv",
            "labels.csv",
            "sweep.json",
            "fig.png",
            "points/aaaa/summary.json",
        ] {
            assert_eq!(fs::read(dest.join(f)).unwrap(), fs::read(src.join(f)).unwrap(), "{f}");
        }
        // The decimated series: rows 0, 16 and 32 of the kept columns, to six digits.
        let decimated = fs::read_to_string(dest.join("points/aaaa").join(DECIMATED_SERIES)).unwrap();
        let rows: Vec<&str> = decimated.lines().collect();
        assert_eq!(rows[0], "t_s,x_cm_m,v_par_m_s,tail_lateral_m");
        assert_eq!(rows.len(), 4);
        let values: Vec<f64> = rows[2].split(',').map(|v| v.parse().unwrap()).collect();
        let expected = [0.16, 0.5 - 0.16, 1.0 / 3.0 + 0.16, 0.0];
        for (v, e) in values.iter().zip(expected) {
            assert!((v - e).abs() <= 5e-6 * e.abs(), "{v} against {e}");
        }
        assert_eq!(rows[1].split(',').next_back(), Some("0"));
        for f in [
            "points/aaaa/timeseries.csv",
            "points/aaaa/final.ckpt",
            "points/aaaa/checkpoints",
            // The running point: nothing of it, its case neither.
            "points/bbbb",
        ] {
            assert!(!dest.join(f).exists(), "{f}");
        }

        fs::write(src.join("results.csv"), "newer").unwrap();
        fs::write(dest.join("README.md"), "notes").unwrap();
        keep(&src, &dest).unwrap();
        assert_eq!(fs::read_to_string(dest.join("results.csv")).unwrap(), "newer");
        assert_eq!(fs::read_to_string(dest.join("README.md")).unwrap(), "notes");
        let _ = fs::remove_dir_all(&src);
        let _ = fs::remove_dir_all(&dest);
    }

    /// Refused before anything is written: a source no swimfsi command wrote, a destination inside the
    /// source, one holding someone's files, one holding another result.
    #[test]
    fn keep_refuses_what_it_must_not_write_over() {
        let (src, other) = (scratch("refuse-src"), scratch("refuse-other"));
        sweep_dir(&src);
        fs::create_dir_all(&other).unwrap();
        fs::write(other.join("mine.txt"), "a user's file").unwrap();
        let message = |r: Result<Kept, OutputError>| r.unwrap_err().to_string();

        let m = message(keep(&other, &scratch("refuse-new")));
        assert!(m.contains("no swimfsi.json marker"), "{m}");
        let m = message(keep(&src, &src.join("kept")));
        assert!(m.contains("inside it"), "{m}");
        assert!(!src.join("kept").exists());
        let m = message(keep(&src, &other));
        assert!(m.contains("holds files and no swimfsi.json marker"), "{m}");
        assert_eq!(fs::read_dir(&other).unwrap().count(), 1);

        fs::write(other.join(MARKER), r#"{"command":"run","case":"fedcba9876543210"}"#).unwrap();
        let m = message(keep(&src, &other));
        assert!(m.contains("`swimfsi run` (case fedcba9876543210)"), "{m}");
        assert_eq!(fs::read_dir(&other).unwrap().count(), 2);
        let _ = fs::remove_dir_all(&src);
        let _ = fs::remove_dir_all(&other);
    }
}

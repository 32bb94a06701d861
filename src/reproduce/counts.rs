//! The counts docs/reproduction.md quotes of the committed swept results, computed from their `labels.csv`:
//! points, swimmers, modes, quasi-steady windows, which rule ended each run, how each ended (`end_state`,
//! where the labels have it) and the CPU time. `cargo run --release --example counts` prints the table;
//! `tests/results_counts.rs` checks that the document holds the table the committed files give, so the
//! two cannot drift apart.

use anyhow::Context;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// The counts of one swept folder.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FolderCounts {
    /// Finished points (rows of `labels.csv`).
    pub points: usize,
    /// Points that swim (`swims` true).
    pub swims: usize,
    /// Points in mode 1, 2, 3 and above, and without a mode.
    pub modes: [usize; 4],
    /// Points whose final window's halves agree (`quasi_steady` true).
    pub quasi_steady_window: usize,
    /// Which rule ended each run (`stop_reason`), counted per reason.
    pub stop_reasons: BTreeMap<String, usize>,
    /// How each run ended (`end_state`), per state; empty where the labels predate it.
    pub end_states: BTreeMap<String, usize>,
    /// CPU time of the points together (h).
    pub cpu_hours: f64,
}

/// The counts of the `labels.csv` text `csv` (comma-separated, a header row, no quoted fields).
pub fn count_labels(csv: &str) -> anyhow::Result<FolderCounts> {
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().context("no header")?.split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name);
    let need = |name: &str| col(name).with_context(|| format!("no column {name}"));
    let (mode, swims, steady, stop) = (
        need("mode")?,
        need("swims")?,
        need("quasi_steady")?,
        need("stop_reason")?,
    );
    let (end, cpu) = (col("end_state"), col("cpu_time_s"));
    let mut c = FolderCounts::default();
    for (k, line) in lines.enumerate() {
        let f: Vec<&str> = line.split(',').collect();
        anyhow::ensure!(
            f.len() == header.len(),
            "row {} has {} fields, the header {}",
            k + 1,
            f.len(),
            header.len()
        );
        c.points += 1;
        c.swims += usize::from(f[swims] == "true");
        c.quasi_steady_window += usize::from(f[steady] == "true");
        let m = match f[mode].parse::<usize>() {
            Ok(m @ 1..=2) => m - 1,
            Ok(_) => 2,
            Err(_) => 3,
        };
        c.modes[m] += 1;
        *c.stop_reasons.entry(f[stop].to_string()).or_default() += 1;
        if let Some(e) = end.map(|i| f[i]).filter(|e| !e.is_empty()) {
            *c.end_states.entry(e.to_string()).or_default() += 1;
        }
        c.cpu_hours += cpu.and_then(|i| f[i].parse::<f64>().ok()).unwrap_or(0.0) / 3600.0;
    }
    Ok(c)
}

/// The markdown table of every folder of `results` that holds a `labels.csv`, by name.
pub fn counts_table(results: &Path) -> anyhow::Result<String> {
    let mut folders: Vec<String> = std::fs::read_dir(results)
        .with_context(|| format!("reading {}", results.display()))?
        .filter_map(Result::ok)
        .filter(|e| e.path().join("labels.csv").is_file())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    folders.sort();
    let mut table = String::from(
        "| folder | points | swim | mode 1 / 2 / 3+ / none | quasi-steady window | stopped by | end state | CPU hours |\n\
         |---|---|---|---|---|---|---|---|\n",
    );
    let tally = |m: &BTreeMap<String, usize>| {
        let parts: Vec<String> = m.iter().map(|(k, n)| format!("{k} {n}")).collect();
        if parts.is_empty() {
            "-".to_string()
        } else {
            parts.join(", ")
        }
    };
    for folder in folders {
        let path = results.join(&folder).join("labels.csv");
        let text = std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
        let c = count_labels(&text).with_context(|| format!("{}", path.display()))?;
        let [m1, m2, m3, none] = c.modes;
        writeln!(
            table,
            "| `{folder}` | {} | {} | {m1} / {m2} / {m3} / {none} | {} | {} | {} | {:.1} |",
            c.points,
            c.swims,
            c.quasi_steady_window,
            tally(&c.stop_reasons),
            tally(&c.end_states),
            c.cpu_hours
        )
        .expect("writing to a string");
    }
    Ok(table)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_row_is_counted_once_in_each_tally() {
        let csv = "id,x,mode,swims,quasi_steady,stop_reason,end_state,cpu_time_s\n\
                   a,1,1,true,true,quasi-steady,quasi-steady,3600\n\
                   b,2,2,true,false,duration,settling,1800\n\
                   c,3,,false,true,at-rest,at-rest,900\n\
                   d,4,3,true,false,duration,mode-switch,\n\
                   e,5,4,true,false,duration,,900\n";
        let c = count_labels(csv).unwrap();
        assert_eq!(c.points, 5);
        assert_eq!(c.swims, 4);
        assert_eq!(c.modes, [1, 1, 2, 1]);
        assert_eq!(c.quasi_steady_window, 2);
        let reasons: Vec<(&str, usize)> = c.stop_reasons.iter().map(|(k, n)| (k.as_str(), *n)).collect();
        assert_eq!(reasons, [("at-rest", 1), ("duration", 3), ("quasi-steady", 1)]);
        assert_eq!(c.end_states.values().sum::<usize>(), 4, "the row without an end state");
        assert!((c.cpu_hours - 2.0).abs() < 1e-12);
        assert!(count_labels("id,mode,swims,quasi_steady,stop_reason\na,1,true\n").is_err());
        assert!(count_labels("id,swims\n").is_err(), "a missing column");
    }
}

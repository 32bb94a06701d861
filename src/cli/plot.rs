//! `swimfsi plot DIR`: the pictures of a finished run, or of a sweep.

use crate::viz::{self, ResultKind};
use std::path::{Path, PathBuf};
use std::time::Instant;

pub fn run(dir: &Path, out: Option<PathBuf>) -> anyhow::Result<()> {
    let started = Instant::now();
    let default = out.is_none();
    let out = out.unwrap_or_else(|| dir.join("plots"));
    let fluid = crate::io::read_marker(dir).is_some_and(|m| m.command == "fluid")
        || std::fs::read_to_string(dir.join("summary.json")).is_ok_and(|t| t.contains("\"mean_thrust\""));
    anyhow::ensure!(
        !fluid,
        "{} is the output of `swimfsi fluid` (a rigid plate: thrust and lift per unit span, N/m), which `plot` \
         does not draw; its timeseries.csv has a header row naming each column, for any plotting tool",
        dir.display()
    );
    let case = crate::io::read_marker(dir).and_then(|m| m.case).unwrap_or_default();
    crate::io::claim_unforced_dir(&out, "plot", &case, default)?;
    let (files, notes) = match viz::detect(dir)? {
        ResultKind::Run => viz::plot_run(dir, &out)?,
        ResultKind::Sweep => (viz::plot_sweep(dir, &out)?, vec![]),
    };
    for n in notes {
        eprintln!("note: {n}");
    }
    for f in &files {
        println!("wrote {}", f.display());
    }
    eprintln!("{} files in {:.2} s", files.len(), started.elapsed().as_secs_f64());
    Ok(())
}

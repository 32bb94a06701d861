//! `swimfsi animate DIR`: an animated GIF of the swimmer and its wake from a run's snapshots.

use crate::viz::{AnimateOptions, animate};
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `swimfsi animate`.
#[derive(clap::Args)]
pub struct Args {
    /// Run directory with snapshots (output.snapshot_every or output.snapshot_interval set).
    pub dir: PathBuf,
    /// The GIF to write (default DIR/plots/animation.gif).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Frames per second of playback.
    #[arg(long, default_value_t = 20.0)]
    pub fps: f64,
    /// At most this many frames (the snapshots are subsampled evenly).
    #[arg(long, default_value_t = 400)]
    pub max_frames: usize,
    /// Picture width (px); the height is half of it.
    #[arg(long, default_value_t = 800)]
    pub width: u32,
    /// Width of a view that follows the body (body lengths); default: a fixed view of the whole run when
    /// it fits in 6 body lengths, else a following view 6 body lengths wide.
    #[arg(long)]
    pub view: Option<f64>,
    /// Also write one frame as a PNG here (see --still-frame).
    #[arg(long)]
    pub still: Option<PathBuf>,
    /// The frame --still writes (0-based; default, and beyond the end: the last).
    #[arg(long)]
    pub still_frame: Option<usize>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

pub fn run(a: &Args) -> anyhow::Result<()> {
    anyhow::ensure!(a.fps > 0.0 && a.fps.is_finite(), "--fps {} must be > 0", a.fps);
    anyhow::ensure!(
        a.width >= 100 && a.width <= 4000,
        "--width {} must be in [100, 4000] px",
        a.width
    );
    if let Some(v) = a.view {
        anyhow::ensure!(v > 0.0 && v.is_finite(), "--view {v} must be > 0 (body lengths)");
    }
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| a.dir.join("plots").join("animation.gif"));
    crate::io::claim_picture_file(&out, "animate", a.out.is_none())?;
    if let Some(still) = &a.still {
        crate::io::claim_picture_file(still, "animate", false)?;
    }
    let mut o = AnimateOptions::new(out.clone());
    o.fps = a.fps;
    o.max_frames = a.max_frames.max(1);
    o.size = (a.width, a.width / 2);
    o.view_lengths = a.view;
    o.progress = !a.quiet;
    o.still = a.still.clone().map(|p| (a.still_frame.unwrap_or(usize::MAX), p));
    let started = Instant::now();
    let frames = animate(&a.dir, &o)?;
    println!(
        "wrote {} ({frames} frames in {:.1} s)",
        out.display(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

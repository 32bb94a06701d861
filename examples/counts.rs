//! Prints the counts table of the committed swept results (`results/*/labels.csv`), the one
//! docs/reproduction.md holds between its `counts` markers (`tests/results_counts.rs` checks it):
//! `cargo run --release --example counts [RESULTS_DIR]`.

fn main() -> anyhow::Result<()> {
    let dir = std::env::args().nth(1).unwrap_or_else(|| "results".into());
    print!(
        "{}",
        swimfsi::reproduce::counts::counts_table(std::path::Path::new(&dir))?
    );
    Ok(())
}

//! `swimfsi check [CASE]`: validate a case without running it.

use crate::Case;
use std::path::Path;

pub fn run(case: Option<&Path>) -> anyhow::Result<()> {
    let c = Case::load(case)?;
    // What `run` would refuse before it starts, `check` refuses too.
    crate::run::refuse_under_resolved(&c)?;
    for w in crate::run::resolution_warnings(&c) {
        eprintln!("WARNING (numerics.allow_under_resolved = true): {w}");
    }
    let name = case.map_or("default case".to_string(), |p| p.display().to_string());
    println!(
        "{name}: valid ({:?} actuation, {} elements, dt = {} s, {} steps)",
        c.actuation.kind,
        c.structure.elements,
        c.numerics.dt,
        c.total_steps()
    );
    Ok(())
}

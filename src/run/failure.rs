//! `DIR/failure.json`: what a failed run writes beside its partial time series.

use crate::io::{self, OutputError};
use crate::sim::{Observation, SimError, Simulation};
use serde::Serialize;
use std::path::Path;

/// `DIR/failure.json`: what failed, where, and the state it left.
#[derive(Serialize)]
struct Failure<'a> {
    error: String,
    kind: &'static str,
    step: usize,
    t: f64,
    last_observation: Option<ObservationJson>,
    nodes: Nodes<'a>,
    wake_particles: usize,
}

#[derive(Serialize)]
struct Nodes<'a> {
    x: &'a [f64],
    y: &'a [f64],
    u: &'a [f64],
    v: &'a [f64],
}

#[derive(Serialize)]
struct ObservationJson {
    t: f64,
    x_cm: f64,
    y_cm: f64,
    v_par: f64,
    v_perp: f64,
    tail_lateral: f64,
    head_curvature: f64,
    tail_curvature: f64,
    coupling_iterations: usize,
}

pub(super) fn write_failure(
    out: &Path,
    e: &SimError,
    sim: &Simulation,
    last: Option<&Observation>,
) -> Result<(), OutputError> {
    let (x, y, u, v) = sim.nodes();
    let step = e.step();
    let f = Failure {
        error: e.to_string(),
        kind: e.kind(),
        step,
        t: step as f64 * sim.case().numerics.dt,
        last_observation: last.map(|o| ObservationJson {
            t: o.t,
            x_cm: o.centroid[0],
            y_cm: o.centroid[1],
            v_par: o.v_par,
            v_perp: o.v_perp,
            tail_lateral: o.tail_lateral,
            head_curvature: o.head_curvature,
            tail_curvature: o.tail_curvature,
            coupling_iterations: o.coupling_iterations,
        }),
        nodes: Nodes { x, y, u, v },
        wake_particles: sim.fluid().wake().len(),
    };
    let json = serde_json::to_string_pretty(&f).expect("failure serialises");
    io::write_atomic(&out.join("failure.json"), json.as_bytes())
}

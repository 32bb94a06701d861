//! The heave test rig of `tests/rig.rs`, which `tests/stopping.rs` also runs (heaved faster, with a
//! stopping rule).

/// The test rig: a 1 m plate of 10 elements, m / (rho L) = 0.01, EI set for F1 near 1 Hz, in a 0.3 m/s
/// stream (reduced frequency pi F1 L / U about 10 at F1: the added mass dominates the fluid load, the
/// wake damps the resonance to a peak about 4.5 A high); A = 0.01 m (A / L = 0.01, a linear response).
/// dt = 1/40 s (40 steps per period at F1), 30 s runs (30 periods), the last 8 s analysed.
pub const RIG: &str = r#"
[structure]
length = 1.0
mass_per_length = 10.0
bending_stiffness = 2100.0
elements = 10
damping = 0.0
axial_stiffness = 1.0e7
[fluid]
stream_velocity = [0.3, 0.0]
friction_drag = false
[wake]
core_radius = 0.05
[actuation]
kind = "heave"
[actuation.heave]
amplitude = 0.01
frequency = 1.0
[initial]
curvature = 0.0
velocity = 0.0
[numerics]
dt = 0.025
duration = 30.0
[analysis]
window_steps = 320
[output]
timeseries_every = 4
"#;

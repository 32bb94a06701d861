//! # swimfsi
//!
//! A simulator of flexible self-propelled 2D swimmers after Gross, Roux & Argentina (2019): a co-rotational
//! Euler–Bernoulli beam coupled by a quasi-monolithic scheme to an unsteady panel method with a free
//! vortex-particle wake, driven by delayed curvature feedback, an imposed travelling moment wave or a
//! prescribed leading-edge heave.
//!
//! ## Conventions (followed everywhere in the crate)
//!
//! - **Units**: SI throughout; 2D quantities are per unit span (force N/m is written N, mass per length kg/m).
//! - **Frame**: inertial (x, y), right-handed; angles and circulation positive counter-clockwise.
//! - **Body**: a curve parametrised by arc length s in [0, L]. s = 0 is the **head** (leading edge), s = L the
//!   **tail** (trailing edge, where the Kutta condition holds and the wake is shed). The straight reference
//!   body lies on the x axis with the head at the origin and the tail at x = L, so swimming **forward**
//!   (head first) is towards -x at the start.
//! - **Discretisation**: nodes i = 0..=N (N elements, node 0 the head); panels are the element segments.
//!   Each node carries 3 degrees of freedom, ordered (x_i, y_i, theta_i) at indices 3i, 3i+1, 3i+2.
//! - **Curvature** kappa = d(theta)/ds with theta the tangent angle (tangent pointing head to tail).
//! - **Active moment**: a positive active moment M_a bends the body towards positive curvature; the internal
//!   bending moment is EI (kappa + eta dkappa/dt) - M_a. Delayed feedback with chi > 0 and tau = 0 thus lowers
//!   the effective stiffness to EI - chi.
//! - **Swimming velocity**: V is the mean of the node velocities; V_par its component along the mean body
//!   orientation (tail to head, so positive when swimming head first), V_perp the lateral one (V_par rotated
//!   +90 degrees). V-bar is V_par averaged over the analysis window.
//! - **Delays and periods** are quoted relative to T1 = 1/F1 with F1 = `analysis.first_natural_frequency`
//!   (the paper's 1.071 Hz unless a case says otherwise).
//!
//! ## Map
//!
//! - [`config`]: the case file (TOML), defaults and validation.
//! - [`beam`]: the co-rotational beam, lumped mass, Bossak integrator, modal analysis.
//! - [`fluid`]: panels, influence system, Kutta condition and shedding, unsteady Bernoulli loads, added mass.
//! - [`wake`]: vortex particles, the desingularised kernel, direct and fast (multipole) summation, far wake.
//! - [`coupling`]: the quasi-monolithic fluid–structure step, friction drag, fluid-loaded modes.
//! - [`actuation`]: the `Actuator` trait; delayed spline-curvature feedback, travelling wave, heave rig.
//! - [`sim`]: the `Simulation` that owns the state and advances it one step at a time.
//! - [`run`]: a whole run with its outputs; [`analysis`]: body frame, FFT, window statistics.
//! - [`sweep`]: parallel, resumable, shardable parameter studies.
//! - [`delay`]: linear delay systems, semi-discretization and D-subdivision stability charts.
//! - [`viz`]: snapshots, VTK, pictures of runs and sweeps (`swimfsi plot`), the animation (`swimfsi animate`).
//! - [`io`], [`plot`]: atomic files, CSV, charts; [`cli`]: the `swimfsi` command line.

pub mod actuation;
pub mod analysis;
pub mod beam;
pub mod checkpoint;
#[cfg(feature = "cli")]
pub mod cli;
pub mod config;
pub mod coupling;
pub mod delay;
pub mod fluid;
pub mod io;
mod linalg;
#[cfg(feature = "cli")]
pub mod plot;
#[cfg(feature = "cli")]
pub mod reproduce;
pub mod run;
pub mod sim;
pub mod sweep;
#[cfg(feature = "cli")]
pub mod viz;
pub mod wake;

pub use config::Case;

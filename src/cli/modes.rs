//! `swimfsi modes [CASE] --vacuum [--json]`: natural frequencies of the case's beam, free-free for a swimmer
//! and clamped at the head for the heave rig (`actuation.kind = "heave"`, whose head is held in x, y and theta):
//! in vacuum, or in still fluid with the potential-flow added mass of the body alone (the rig's stream is
//! ignored; see [`crate::coupling::fluid_loaded_frequencies_supported`]).

use crate::Case;
use crate::beam::{BeamParams, Support, natural_frequencies_supported};
use crate::coupling::{case_support, fluid_loaded_frequencies_supported};
use anyhow::Context;
use std::path::Path;

/// beta_n L of the n-th (n >= 1) free-free Euler–Bernoulli bending mode: the root of cos x cosh x = 1 near
/// (n + 1/2) pi, by Newton on cos x - 1 / cosh x (same roots, well scaled).
pub fn free_free_root(n: usize) -> f64 {
    let mut x = (n as f64 + 0.5) * std::f64::consts::PI;
    for _ in 0..50 {
        let f = x.cos() - 1.0 / x.cosh();
        let df = -x.sin() + x.tanh() / x.cosh();
        let step = f / df;
        x -= step;
        if step.abs() < 1e-15 * x {
            break;
        }
    }
    x
}

/// beta_n L of the n-th (n >= 1) clamped-free (cantilever) Euler–Bernoulli bending mode: the root of
/// cos x cosh x = -1 near (n - 1/2) pi, by Newton on cos x + 1 / cosh x.
pub fn clamped_free_root(n: usize) -> f64 {
    let mut x = (n as f64 - 0.5) * std::f64::consts::PI;
    for _ in 0..50 {
        let f = x.cos() + 1.0 / x.cosh();
        let df = -x.sin() - x.tanh() / x.cosh();
        let step = f / df;
        x -= step;
        if step.abs() < 1e-15 * x {
            break;
        }
    }
    x
}

pub fn run(case: Option<&Path>, vacuum: bool, json: bool) -> anyhow::Result<()> {
    let c = Case::load(case)?;
    let params = BeamParams::from_case(&c);
    let support = case_support(&c);
    let (medium, freqs) = if vacuum {
        (
            "vacuum",
            natural_frequencies_supported(&params, None, support).context("modal analysis of the beam in vacuum")?,
        )
    } else {
        (
            "fluid",
            fluid_loaded_frequencies_supported(&c, support).context("fluid-loaded modal analysis")?,
        )
    };
    let (support_name, ends) = match support {
        Support::Free => ("free-free", "Free-free"),
        Support::ClampedHead => ("clamped-head", "Clamped-head (heave rig: head held in x, y, theta)"),
    };
    if json {
        #[derive(serde::Serialize)]
        struct Out<'a> {
            medium: &'a str,
            support: &'a str,
            frequencies_hz: &'a [f64],
        }
        println!(
            "{}",
            serde_json::to_string(&Out {
                medium,
                support: support_name,
                frequencies_hz: &freqs
            })?
        );
        return Ok(());
    }
    let s = &c.structure;
    if vacuum {
        println!(
            "{ends} bending modes in vacuum: L = {} m, m = {} kg/m, EI = {} N m^2, {} elements (lumped mass)",
            s.length, s.mass_per_length, s.bending_stiffness, s.elements
        );
        println!(
            "{:>4}  {:>12}  {:>16}  {:>9}",
            "mode", "f (Hz)", "continuum (Hz)", "error"
        );
        let scale = (s.bending_stiffness / s.mass_per_length).sqrt() / (2.0 * std::f64::consts::PI);
        for (k, f) in freqs.iter().enumerate() {
            let bl = match support {
                Support::Free => free_free_root(k + 1),
                Support::ClampedHead => clamped_free_root(k + 1),
            };
            let exact = bl * bl / (s.length * s.length) * scale;
            println!(
                "{:>4}  {:>12.6}  {:>16.6}  {:>+8.3}%",
                k + 1,
                f,
                exact,
                100.0 * (f - exact) / exact
            );
        }
    } else {
        println!(
            "{ends} bending modes in still fluid (rho = {} kg/m^3, potential-flow added mass of the body alone, \
             zero net circulation): L = {} m, m = {} kg/m, EI = {} N m^2, {} elements",
            c.fluid.density, s.length, s.mass_per_length, s.bending_stiffness, s.elements
        );
        if support == Support::ClampedHead && c.fluid.stream_velocity != [0.0, 0.0] {
            println!(
                "(the stream fluid.stream_velocity = [{}, {}] m/s is ignored: still fluid, no wake, undamped)",
                c.fluid.stream_velocity[0], c.fluid.stream_velocity[1]
            );
        }
        // T1 here is the period of the first mode computed above, not analysis.first_natural_frequency (the
        // paper's measured F1, which `run` reports T/T1 against): the header says which.
        let f1 = freqs.first().copied().unwrap_or(f64::NAN);
        println!(
            "(T1 = 1/f1 with f1 = {f1:.4} Hz, the first mode computed here; `run` reports T/T1 against \
             analysis.first_natural_frequency = {} Hz)",
            c.analysis.first_natural_frequency
        );
        println!("{:>4}  {:>12}  {:>12}", "mode", "f (Hz)", "T/T1 (f1/f)");
        for (k, f) in freqs.iter().enumerate() {
            println!("{:>4}  {:>12.6}  {:>12.4}", k + 1, f, f1 / f);
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    #[test]
    fn free_free_roots_match_the_textbook_values() {
        for (n, v) in [(1, 4.7300), (2, 7.8532), (3, 10.9956)] {
            let x = super::free_free_root(n);
            assert!((x - v).abs() < 1e-4, "root {n}: {x}");
            assert!((x.cos() * x.cosh() - 1.0).abs() < 1e-9 * x.cosh());
        }
    }

    #[test]
    fn clamped_free_roots_match_the_textbook_values() {
        for (n, v) in [(1, 1.8751), (2, 4.6941), (3, 7.8548)] {
            let x = super::clamped_free_root(n);
            assert!((x - v).abs() < 1e-4, "root {n}: {x}");
            assert!((x.cos() * x.cosh() + 1.0).abs() < 1e-9 * x.cosh());
        }
    }
}

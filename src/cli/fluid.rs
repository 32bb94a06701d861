//! `swimfsi fluid CASE.toml --out DIR`: the panel method on a rigid flat plate moving as `[plate]` says
//! through the uniform stream `fluid.stream_velocity`; writes `DIR/timeseries.csv` and `DIR/summary.json`
//! (each written to a temporary file, then renamed).
//!
//! Each step is checked: a failed solve, a non-finite load, a Kelvin defect above round-off (1e-9 of the
//! summed magnitudes of all circulations) or, with `health.wake_crossing`, a wake particle crossing the plate (the
//! driver neither mirrors nor absorbs particles: it is the bare panel method of the validation) stops the
//! run with `DIR/failure.json` (what failed, at which step and time) and the rows so far in
//! `DIR/timeseries.csv.partial`; no summary is written.
//!
//! Lift is the force component along the stream direction rotated +90 degrees, thrust the component
//! against the stream, moment the counter-clockwise moment about the (heaving) pitch axis (a nose-up
//! pitching moment is negative for a plate whose leading edge points upstream along -x); all per unit span.

use crate::Case;
use crate::config::PlateMotion;
use crate::fluid::plate::{Motion, Plate};
use crate::fluid::{BodyKinematics, PanelMethod, theory};
use anyhow::{Context, bail};
use serde_json::json;
use std::f64::consts::PI;
use std::fmt::Write as _;
use std::path::Path;

pub fn run(case_path: &Path, out: &Path) -> anyhow::Result<()> {
    let case = Case::from_file(case_path)?;
    let [ux, uy] = case.fluid.stream_velocity;
    let speed = ux.hypot(uy);
    if speed <= 0.0 {
        bail!("fluid.stream_velocity = [{ux}, {uy}]: the plate driver needs a non-zero stream (m/s)");
    }
    let (ex, ey) = (ux / speed, uy / speed);
    let pl = &case.plate;
    let motion = match pl.motion {
        PlateMotion::Impulsive => Motion::Impulsive {
            alpha: pl.angle_of_attack,
        },
        PlateMotion::Heave => Motion::Heave {
            alpha: pl.angle_of_attack,
            amplitude: pl.amplitude,
            frequency: pl.frequency,
        },
        PlateMotion::Pitch => Motion::Pitch {
            alpha: pl.angle_of_attack,
            amplitude: pl.amplitude,
            frequency: pl.frequency,
        },
    };
    let plate = Plate {
        chord: pl.chord,
        panels: pl.panels,
        pitch_axis: pl.pitch_axis,
        motion,
    };
    let nodes = pl.panels + 1;
    let mut fluid = PanelMethod::from_case(&case, nodes, pl.steps + 1);
    let (mut x, mut y, mut u, mut v) = (vec![0.0; nodes], vec![0.0; nodes], vec![0.0; nodes], vec![0.0; nodes]);
    plate.kinematics(0.0, &mut x, &mut y, &mut u, &mut v);
    fluid.start(
        0.0,
        &BodyKinematics {
            x: &x,
            y: &y,
            u: &u,
            v: &v,
        },
    )?;

    // What a previous run into the same directory left must not be mistaken for this run's.
    for stale in [
        "summary.json",
        "timeseries.csv",
        "timeseries.csv.partial",
        "failure.json",
    ] {
        let _ = std::fs::remove_file(out.join(stale));
    }
    let clock = std::time::Instant::now();
    let dt = pl.dt;
    let mut csv = String::from("t,lift,thrust,moment,bound_circulation,wake_circulation,power\n");
    let (mut ts, mut lifts, mut thrusts) = (Vec::new(), Vec::new(), Vec::new());
    let mut kelvin: f64 = 0.0;
    let fail = |csv: &str, step: usize, t: f64, what: String| -> anyhow::Error {
        let failure = json!({ "error": what, "step": step, "t": t });
        // write_atomic creates the directory if the run had not yet.
        let written = crate::io::write_atomic(&out.join("timeseries.csv.partial"), csv.as_bytes())
            .map_err(anyhow::Error::from)
            .and_then(|()| {
                let text = serde_json::to_string_pretty(&failure)?;
                Ok(crate::io::write_atomic(&out.join("failure.json"), text.as_bytes())?)
            });
        match written {
            Ok(()) => anyhow::anyhow!(
                "{what} (step {step}, t = {t} s; rows so far in {}, diagnostics in failure.json)",
                out.join("timeseries.csv.partial").display()
            ),
            Err(e) => anyhow::anyhow!("{what} (step {step}, t = {t} s); the partial output could not be written: {e}"),
        }
    };
    for k in 1..=pl.steps {
        let t = k as f64 * dt;
        plate.kinematics(t, &mut x, &mut y, &mut u, &mut v);
        let loads = match fluid.solve(
            t,
            dt,
            &BodyKinematics {
                x: &x,
                y: &y,
                u: &u,
                v: &v,
            },
        ) {
            Ok(loads) => loads,
            Err(e) => return Err(fail(&csv, k, t, format!("fluid solve failed: {e}"))),
        };
        let [fx, fy] = loads.force;
        let lift = -ey * fx + ex * fy;
        let thrust = -(ex * fx + ey * fy);
        let (h, _, _, _) = plate.state(t);
        let moment = loads.moment_about([pl.pitch_axis * pl.chord, h]);
        let power = loads.power;
        if ![lift, thrust, moment, power].iter().all(|v| v.is_finite()) {
            return Err(fail(
                &csv,
                k,
                t,
                format!("non-finite load: lift {lift}, thrust {thrust}, moment {moment}, power {power}"),
            ));
        }
        if case.health.wake_crossing
            && let Some(c) = fluid.wake_crossing(1)
        {
            return Err(fail(
                &csv,
                k,
                t,
                format!(
                    "wake particle {} crossed panel {} of the plate, from ({:.6}, {:.6}) to ({:.6}, {:.6}) m \
                     (health.wake_crossing = false turns this check off)",
                    c.particle, c.panel, c.from[0], c.from[1], c.to[0], c.to[1]
                ),
            ));
        }
        fluid.commit();
        let (bound, wake) = fluid.circulation();
        kelvin = kelvin.max((bound + wake).abs());
        // Round-off grows with the sum of the magnitudes that were added, not with their signed total.
        let magnitude = fluid
            .wake()
            .gamma
            .iter()
            .chain(fluid.bound_vortices().2)
            .map(|g| g.abs())
            .sum::<f64>()
            + fluid.far_wake().removed_circulation().abs();
        if (bound + wake).abs() > 1e-9 * magnitude.max(f64::MIN_POSITIVE) {
            return Err(fail(
                &csv,
                k,
                t,
                format!(
                    "Kelvin's theorem broken: bound + wake circulation = {:.3e} m^2/s against a total magnitude of {magnitude:.3e}",
                    bound + wake
                ),
            ));
        }
        ts.push(t);
        lifts.push(lift);
        thrusts.push(thrust);
        if k % case.output.timeseries_every == 0 || k == pl.steps {
            writeln!(
                csv,
                "{t:.9e},{lift:.9e},{thrust:.9e},{moment:.9e},{bound:.9e},{wake:.9e},{power:.9e}"
            )?;
        }
    }
    let elapsed = clock.elapsed().as_secs_f64();

    let rho = case.fluid.density;
    let q = 0.5 * rho * speed * speed * pl.chord;
    let b = 0.5 * pl.chord;
    let omega = 2.0 * PI * pl.frequency;
    let k_red = omega * b / speed;
    let t_end = pl.steps as f64 * dt;
    // Last whole period of the motion (or the last tenth of the run for the impulsive start).
    let window = match pl.motion {
        PlateMotion::Impulsive => (pl.steps / 10).max(1),
        _ => ((1.0 / pl.frequency / dt).round() as usize).clamp(1, pl.steps),
    };
    let i0 = pl.steps - window;
    let mean = |s: &[f64]| s[i0..].iter().sum::<f64>() / window as f64;
    let (mut amplitude, mut phase) = (f64::NAN, f64::NAN);
    if pl.motion != PlateMotion::Impulsive && window >= 4 {
        let (a, c) = fit_sin_cos(&ts[i0..], &lifts[i0..], omega);
        amplitude = a.hypot(c);
        phase = c.atan2(a).to_degrees();
    }
    let theory = match pl.motion {
        PlateMotion::Impulsive => {
            let phi = theory::Wagner::new().eval(speed * t_end / b);
            json!({
                "wagner_lift_coefficient_at_end": 2.0 * PI * pl.angle_of_attack * phi,
                "steady_lift_coefficient": 2.0 * PI * pl.angle_of_attack,
            })
        }
        PlateMotion::Heave => {
            let l = theory::theodorsen_heave_lift(rho, speed, b, omega, pl.amplitude);
            json!({
                "theodorsen_lift_amplitude": l.norm(),
                "theodorsen_lift_phase_deg": l.im.atan2(l.re).to_degrees(),
                "garrick_mean_thrust": theory::garrick_heave_thrust(rho, speed, b, omega, pl.amplitude),
            })
        }
        PlateMotion::Pitch => {
            let a = 2.0 * pl.pitch_axis - 1.0;
            let l = theory::theodorsen_pitch_lift(rho, speed, b, a, omega, pl.amplitude);
            json!({
                "theodorsen_lift_amplitude": l.norm(),
                "theodorsen_lift_phase_deg": l.im.atan2(l.re).to_degrees(),
            })
        }
    };
    let summary = json!({
        "case": case_path.display().to_string(),
        "motion": pl.motion,
        "chord": pl.chord,
        "panels": pl.panels,
        "dt": dt,
        "steps": pl.steps,
        "stream_speed": speed,
        "reduced_frequency": k_red,
        "window_steps": window,
        "mean_lift": mean(&lifts),
        "mean_thrust": mean(&thrusts),
        "mean_lift_coefficient": mean(&lifts) / q,
        "mean_thrust_coefficient": mean(&thrusts) / q,
        "final_lift_coefficient": lifts[pl.steps - 1] / q,
        "lift_amplitude": amplitude,
        "lift_phase_deg": phase,
        "theory": theory,
        "max_kelvin_defect": kelvin,
        "wake_particles": fluid.wake().len(),
        "wake_removed_particles": fluid.far_wake().removed_count(),
        "wake_removed_circulation": fluid.far_wake().removed_circulation(),
        "elapsed_s": elapsed,
    });
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    crate::io::write_atomic(&out.join("timeseries.csv"), csv.as_bytes())?;
    crate::io::write_atomic(
        &out.join("summary.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    println!(
        "{} steps in {elapsed:.2} s; mean thrust {:.6e} N, mean lift {:.6e} N -> {}",
        pl.steps,
        mean(&thrusts),
        mean(&lifts),
        out.display()
    );
    Ok(())
}

/// Least-squares y ~ a sin(w t) + c cos(w t) + d + e t; returns (a, c).
fn fit_sin_cos(t: &[f64], y: &[f64], w: f64) -> (f64, f64) {
    use nalgebra::{Matrix4, Vector4};
    let mut m = Matrix4::zeros();
    let mut r = Vector4::zeros();
    for (&ti, &yi) in t.iter().zip(y) {
        let phi = Vector4::new((w * ti).sin(), (w * ti).cos(), 1.0, ti - t[0]);
        m += phi * phi.transpose();
        r += phi * yi;
    }
    match m.lu().solve(&r) {
        Some(c) => (c[0], c[1]),
        None => (f64::NAN, f64::NAN),
    }
}

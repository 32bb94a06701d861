//! Delay-equation stability (the paper's §3.4 and Fig. 8): the semi-discretization of
//! x' = A x + B x(t - tau) against closed forms, first-order perturbation theory and the D-subdivision.
//!
//! `cargo test --release --test delay -- --nocapture` prints the measured figures.

mod common;

use common::fit::observed_order;
use nalgebra::DMatrix;
use std::f64::consts::PI;
use swimfsi::delay::{Chart, ChartSpec, Critical, DelayError, DelaySystem, RankOneFamily, SdConfig, dsubdivision};

const DELTA: f64 = 45.3;

fn t1() -> f64 {
    2.0 * PI / DELTA.sqrt()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// Perturbation theory for eta*delta = 0: the neutral roots +-i omega0 move by
/// dlambda/db = e^{-i omega0 tau} / (2 i omega0), so Re lambda = -b sin(omega0 tau) / (2 omega0) + O(b^2).
#[test]
fn undamped_stable_side_flips_at_half_periods() {
    let w0 = DELTA.sqrt();
    let cfg = SdConfig::new(1, t1() / 40.0);
    let fam = RankOneFamily::oscillator(DELTA, 0.0).unwrap();
    // Small enough that the O(b^2) shift stays below 0.3% of the first-order one at every sampled delay.
    let b = 1e-4 * DELTA;
    let mut worst_rate: f64 = 0.0;
    for k in 0..6 {
        for frac in [0.1, 0.25, 0.4] {
            let x = 0.5 * k as f64 + 0.5 * frac;
            let tau = x * t1();
            let positive_stable = k % 2 == 0; // tau/T1 in (j, j + 1/2)
            let rate = |bb: f64| {
                DelaySystem::oscillator(DELTA, 0.0, bb, tau)
                    .unwrap()
                    .semi_discretize(&cfg)
                    .unwrap()
                    .growth_rate()
            };
            let (gp, gn) = (rate(b), rate(-b));
            assert_eq!(gp < 0.0, positive_stable, "tau/T1 = {x}: b = +{b} growth {gp}");
            assert_eq!(gn < 0.0, !positive_stable, "tau/T1 = {x}: b = -{b} growth {gn}");
            let predicted = -b * (w0 * tau).sin() / (2.0 * w0);
            let e = rel(gp, predicted);
            worst_rate = worst_rate.max(e);
            // SD error (omega0 dt)^2 / 12 = 2e-3 at 40 steps per T1, plus the O(b) term.
            assert!(e < 6e-3, "tau/T1 = {x}: growth {gp} vs first-order {predicted}");
            // The chart's critical gains exist exactly on the stable side.
            let c = fam
                .sd_critical(tau, &SdConfig::new(1, t1() / 200.0), 10.0 * DELTA)
                .unwrap();
            assert_eq!(c.pos.is_some(), positive_stable, "tau/T1 = {x}: {c:?}");
            assert_eq!(c.neg.is_some(), !positive_stable, "tau/T1 = {x}: {c:?}");
        }
    }
    // At tau/T1 = k/2 the band has closed on both sides.
    for k in 1..=6 {
        let tau = 0.5 * k as f64 * t1();
        let c = fam
            .sd_critical(tau, &SdConfig::new(1, t1() / 200.0), 10.0 * DELTA)
            .unwrap();
        assert_eq!(c, Critical::default(), "tau/T1 = {}", 0.5 * k as f64);
        assert_eq!(
            dsubdivision::critical(DELTA, 0.0, tau, 10.0 * DELTA),
            Critical::default()
        );
    }
    println!("undamped flip: SD growth rate vs first-order perturbation, worst relative difference {worst_rate:.2e}");
}

/// b/delta = (-1)^n (1 - (n T1 / (2 tau))^2) and b = delta, written out here from the formula.
fn undamped_expected(tau: f64) -> Critical {
    let w0 = DELTA.sqrt();
    let s = (w0 * tau).sin();
    let mut cands = vec![DELTA];
    for n in 1..200 {
        let sign = if n % 2 == 0 { 1.0 } else { -1.0 };
        cands.push(sign * DELTA * (1.0 - (n as f64 * t1() / (2.0 * tau)).powi(2)));
    }
    let nearest = |sg: f64| {
        cands
            .iter()
            .copied()
            .filter(|b| b * sg > 0.0)
            .min_by(|a, b| a.abs().total_cmp(&b.abs()))
    };
    Critical {
        pos: if s > 0.0 { nearest(1.0) } else { None },
        neg: if s < 0.0 { nearest(-1.0) } else { None },
    }
}

#[test]
fn undamped_marginal_curves_follow_closed_form() {
    let fam = RankOneFamily::oscillator(DELTA, 0.0).unwrap();
    let cfg = SdConfig::new(1, t1() / 200.0);
    let (mut worst_sd, mut worst_ds): (f64, f64) = (0.0, 0.0);
    for k in 1..=300 {
        if k % 50 == 0 {
            continue; // tau/T1 = k/2: checked in the flip test
        }
        let x = k as f64 * 0.01;
        let tau = x * t1();
        let want = undamped_expected(tau);
        let sd = fam.sd_critical(tau, &cfg, 10.0 * DELTA).unwrap();
        let ds = dsubdivision::critical(DELTA, 0.0, tau, 10.0 * DELTA);
        for (got, w, name, is_sd) in [
            (sd.pos, want.pos, "SD pos", true),
            (sd.neg, want.neg, "SD neg", true),
            (ds.pos, want.pos, "D pos", false),
            (ds.neg, want.neg, "D neg", false),
        ] {
            let worst = if is_sd { &mut worst_sd } else { &mut worst_ds };
            match (got, w) {
                (Some(g), Some(w)) => *worst = worst.max(rel(g, w)),
                (None, None) => {}
                _ => panic!("tau/T1 = {x}: {name} {got:?} vs closed form {w:?}"),
            }
        }
    }
    assert!(worst_sd < 1e-3, "semi-discretization vs closed form: {worst_sd:e}");
    assert!(worst_ds < 1e-12, "D-subdivision vs closed form: {worst_ds:e}");
    // tau = 0: roots +-i sqrt(delta - b) stay neutral below b = delta.
    let c0 = fam.sd_critical(0.0, &cfg, 10.0 * DELTA).unwrap();
    assert!(rel(c0.pos.unwrap(), DELTA) < 1e-9 && c0.neg.is_none(), "{c0:?}");
    println!(
        "undamped closed form: SD (order 1, 200 steps/T1) worst {worst_sd:.2e}, D-subdivision worst {worst_ds:.2e}"
    );
}

#[test]
fn damped_sd_agrees_with_d_subdivision_over_the_chart() {
    let cfg = SdConfig::new(1, t1() / 200.0);
    for c in [0.1, 0.2, 0.3] {
        let fam = RankOneFamily::oscillator(DELTA, c).unwrap();
        let mut worst: (f64, f64) = (0.0, 0.0);
        for k in 0..=300 {
            let x = k as f64 * 0.01;
            let tau = x * t1();
            let sd = fam.sd_critical(tau, &cfg, 10.0 * DELTA).unwrap();
            let ds = dsubdivision::critical(DELTA, c, tau, 10.0 * DELTA);
            // Damped: b = 0 is stable, so b = delta bounds the positive side and, for tau > 0, a Hopf
            // branch (m = 1) the negative one.
            assert!(ds.pos.is_some() && (ds.neg.is_some() || k == 0), "tau/T1 = {x}: {ds:?}");
            for (s, d) in [(sd.pos, ds.pos), (sd.neg, ds.neg)] {
                match (s, d) {
                    (Some(s), Some(d)) => {
                        if rel(s, d) > worst.0 {
                            worst = (rel(s, d), x);
                        }
                    }
                    (None, None) => {}
                    _ => panic!("eta*delta = {c}, tau/T1 = {x}: SD {sd:?} vs D-subdivision {ds:?}"),
                }
            }
        }
        assert!(
            worst.0 < 1e-3,
            "eta*delta = {c}: worst relative difference {:e} at tau/T1 = {}",
            worst.0,
            worst.1
        );
        println!(
            "eta*delta = {c}: SD (order 1, 200 steps/T1) vs D-subdivision, worst {:.2e} at tau/T1 = {}",
            worst.0, worst.1
        );
    }
}

/// The boundary found on the unit circle is where the dense map's spectral radius crosses 1.
#[test]
fn sd_boundary_is_where_the_spectral_radius_crosses_one() {
    let cfg = SdConfig::new(1, t1() / 40.0);
    let fam = RankOneFamily::oscillator(DELTA, 0.2).unwrap();
    for x in [0.3, 0.75, 1.3, 2.2] {
        let tau = x * t1();
        let crit = fam.sd_critical(tau, &cfg, 10.0 * DELTA).unwrap();
        for b in [crit.pos.unwrap(), crit.neg.unwrap()] {
            let rho = |f: f64| {
                fam.system(f * b, tau)
                    .unwrap()
                    .semi_discretize(&cfg)
                    .unwrap()
                    .spectral_radius()
            };
            let (inside, outside) = (rho(0.99), rho(1.01));
            assert!(
                inside < 1.0 && outside > 1.0,
                "tau/T1 = {x}, b = {b}: rho {inside} / {outside}"
            );
        }
    }
}

#[test]
fn sd_error_converges_at_the_claimed_order() {
    let c = 0.2;
    let fam = RankOneFamily::oscillator(DELTA, c).unwrap();
    for order in 0..=3usize {
        let steps: [f64; 3] = if order == 3 {
            [12.0, 24.0, 48.0]
        } else {
            [25.0, 50.0, 100.0]
        };
        for x in [2.2, 3.0] {
            let tau = x * t1();
            let exact = dsubdivision::critical(DELTA, c, tau, 10.0 * DELTA);
            for side in 0..2 {
                let pick = |k: Critical| if side == 0 { k.pos } else { k.neg };
                let errs: Vec<f64> = steps
                    .iter()
                    .map(|&n| {
                        let k = fam
                            .sd_critical(tau, &SdConfig::new(order, t1() / n), 10.0 * DELTA)
                            .unwrap();
                        rel(pick(k).unwrap(), pick(exact).unwrap())
                    })
                    .collect();
                let (p1, p2) = (
                    observed_order(errs[0], errs[1], 2.0),
                    observed_order(errs[1], errs[2], 2.0),
                );
                let claimed = order as f64 + 1.0;
                println!("order {order}, tau/T1 = {x}, side {side}: errors {errs:?}, observed orders {p1:.2} {p2:.2}");
                assert!(
                    (p2 - claimed).abs() < 0.3,
                    "order {order}: observed {p2} (errors {errs:?}), claimed {claimed}"
                );
                assert!(errs[2] < errs[1] && errs[1] < errs[0]);
            }
        }
    }
}

#[test]
fn spectral_radius_is_exact_for_known_answers() {
    // B = 0: the map is e^{A dt} on x_i; eigenvalues of A: -0.3 +- 2i and -1.
    let a = DMatrix::from_row_slice(3, 3, &[-0.3, 2.0, 0.7, -2.0, -0.3, 0.1, 0.0, 0.0, -1.0]);
    for order in 0..=3 {
        let cfg = SdConfig::new(order, 0.05);
        let sys = DelaySystem::new(a.clone(), DMatrix::zeros(3, 3), 0.37).unwrap();
        let map = sys.semi_discretize(&cfg).unwrap();
        let dt = map.dt();
        assert!(
            rel(map.spectral_radius(), (-0.3 * dt).exp()) < 1e-13,
            "order {order}: {}",
            map.spectral_radius()
        );
        assert!(
            (map.growth_rate() + 0.3).abs() < 1e-11,
            "order {order}: {}",
            map.growth_rate()
        );
    }
    // Delay-free (tau = 0): x' = (A + B) x with A + B upper triangular, eigenvalues 0.4, -0.2, -3.
    let a = DMatrix::from_row_slice(3, 3, &[0.1, 1.0, 2.0, 0.5, -0.4, 1.0, 0.0, 0.0, -2.0]);
    let b = DMatrix::from_row_slice(3, 3, &[0.3, 0.0, -1.0, -0.5, 0.2, 0.0, 0.0, 0.0, -1.0]);
    let map = DelaySystem::new(a, b, 0.0)
        .unwrap()
        .semi_discretize(&SdConfig::new(1, 0.1))
        .unwrap();
    assert!(
        rel(map.spectral_radius(), (0.4f64 * 0.1).exp()) < 1e-13,
        "{}",
        map.spectral_radius()
    );
    assert!((map.growth_rate() - 0.4).abs() < 1e-11);
    // The oscillator without feedback: rate -eta*delta/2, whatever the delay and the order.
    for order in [0, 1, 3] {
        let map = DelaySystem::oscillator(DELTA, 0.3, 0.0, 1.7)
            .unwrap()
            .semi_discretize(&SdConfig::new(order, 0.02))
            .unwrap();
        assert!((map.growth_rate() + 0.15).abs() < 1e-11, "{}", map.growth_rate());
    }
}

#[test]
fn invalid_systems_are_errors() {
    let a = DMatrix::<f64>::identity(2, 2);
    assert!(matches!(
        DelaySystem::new(DMatrix::zeros(2, 3), DMatrix::zeros(2, 2), 1.0),
        Err(DelayError::NotSquare { .. })
    ));
    assert!(matches!(
        DelaySystem::new(a.clone(), DMatrix::zeros(3, 3), 1.0),
        Err(DelayError::DimensionMismatch { .. })
    ));
    assert!(matches!(
        DelaySystem::new(a.clone(), a.clone(), -1.0),
        Err(DelayError::InvalidDelay { .. })
    ));
    assert!(matches!(
        DelaySystem::new(a.clone(), a.clone() * f64::NAN, 1.0),
        Err(DelayError::NonFinite { .. })
    ));
    let sys = DelaySystem::new(a.clone(), a, 1.0).unwrap();
    assert!(matches!(
        sys.semi_discretize(&SdConfig::new(9, 0.1)),
        Err(DelayError::UnsupportedOrder { .. })
    ));
    assert!(matches!(
        sys.semi_discretize(&SdConfig::new(1, 0.0)),
        Err(DelayError::InvalidStep { .. })
    ));
    assert!(matches!(
        sys.semi_discretize(&SdConfig::new(1, 1e-6)),
        Err(DelayError::TooLarge { .. })
    ));
}

/// The paper's chart: four damping values, tau/T1 up to 3, in seconds.
#[test]
fn default_chart_is_fast_and_checked() {
    let spec = ChartSpec::default();
    let chart = Chart::compute(&spec).unwrap();
    for a in &chart.agreement {
        assert_eq!(a.presence_mismatches, 0, "{a:?}");
        assert!(a.max_relative_difference < 1e-3, "{a:?}");
        println!(
            "chart eta*delta = {}: max relative difference {:.2e} at tau/T1 = {} over {} values",
            a.eta_delta, a.max_relative_difference, a.at_tau_over_t1, a.compared
        );
    }
    println!(
        "default chart (61 + 601 delays x 4 damping values): {:.2} s",
        chart.wall_seconds
    );
    assert!(chart.wall_seconds < 60.0, "{} s", chart.wall_seconds);
    let csv = chart.csv();
    assert_eq!(csv.lines().count(), 1 + 4 * 61);
    assert!(csv.starts_with("eta_delta,tau_over_t1,b_crit_pos,b_crit_neg\n0,0,"));
    assert!(csv.contains("\n0.1,0.15,"));
}

#[test]
fn cli_writes_the_files_and_names_bad_flags() {
    let exe = env!("CARGO_BIN_EXE_swimfsi");
    let dir = std::env::temp_dir().join(format!("swimfsi-delay-test-{}", std::process::id()));
    let out = std::process::Command::new(exe)
        .args([
            "stability",
            "--tau-max",
            "1",
            "--tau-step",
            "0.25",
            "--eta-delta",
            "0,0.2",
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let csv = std::fs::read_to_string(dir.join("stability.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().collect();
    assert_eq!(rows[0], "eta_delta,tau_over_t1,b_crit_pos,b_crit_neg");
    assert_eq!(rows.len(), 1 + 2 * 5);
    // Undamped at tau/T1 = 0.5 and 1: the band has closed, both fields empty.
    assert!(rows.contains(&"0,0.5,,") && rows.contains(&"0,1,,"), "{csv}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("chart.json")).unwrap()).unwrap();
    assert_eq!(json["method"]["order"], 1);
    assert_eq!(&std::fs::read(dir.join("chart.png")).unwrap()[..4], b"\x89PNG");
    assert!(std::fs::read_to_string(dir.join("chart.svg")).unwrap().contains("<svg"));
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().starts_with('.'))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
    std::fs::remove_dir_all(&dir).ok();

    for (args, flag, value) in [
        (vec!["--delta", "-1"], "--delta", "-1"),
        (vec!["--eta-delta", "0,-0.1"], "--eta-delta", "-0.1"),
        (vec!["--tau-max", "0"], "--tau-max", "0"),
        (vec!["--tau-max", "1", "--tau-step", "2"], "--tau-step", "2"),
        (vec!["--tau-step", "0"], "--tau-step", "0"),
    ] {
        let out = std::process::Command::new(exe)
            .arg("stability")
            .args(&args)
            .args(["--out", "/nonexistent/never"])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} accepted");
        assert!(err.contains(&format!("{flag} = {value}")), "{args:?}: {err}");
    }
}

/// On a (tau, b) grid of the dense map, the points inside the band (b_crit_neg, b_crit_pos) are stable and
/// those beyond it unstable: the marginal curves bound the only stable region within |b| <= 1.25 delta.
#[test]
fn growth_grid_matches_the_marginal_curves() {
    let taus: Vec<f64> = (1..=24).map(|k| k as f64 * 0.125 - 0.0625).collect();
    let bs: Vec<f64> = (0..41).map(|j| DELTA * 1.25 * (j as f64 / 20.0 - 1.0)).collect();
    let cfg = SdConfig::new(1, t1() / 20.0);
    for c in [0.0, 0.2] {
        let g = swimfsi::delay::growth_grid(DELTA, c, &taus, &bs, &cfg).unwrap();
        let fam = RankOneFamily::oscillator(DELTA, c).unwrap();
        let (mut checked, mut near) = (0, 0);
        for (i, &x) in taus.iter().enumerate() {
            let crit = fam.sd_critical(x * t1(), &cfg, 10.0 * DELTA).unwrap();
            let hi = crit.pos.unwrap_or(0.0);
            let lo = crit.neg.unwrap_or(0.0);
            for (j, &b) in bs.iter().enumerate() {
                if b == 0.0 || (b - hi).abs() < 1e-6 * DELTA || (b - lo).abs() < 1e-6 * DELTA {
                    near += 1;
                    continue;
                }
                let stable = b > lo && b < hi;
                let rho = g.spectral_radius[i][j];
                assert_eq!(
                    rho < 1.0,
                    stable,
                    "eta*delta = {c}, tau/T1 = {x}, b = {b}: rho = {rho}, band ({lo}, {hi})"
                );
                assert_eq!(g.growth_rate[i][j] < 0.0, stable);
                checked += 1;
            }
        }
        println!("growth grid eta*delta = {c}: {checked} points agree with the band, {near} on b = 0 or a boundary");
    }
}

/// Every crossing, not only the nearest: the map's unit-circle crossings match the D-subdivision branches.
#[test]
fn all_crossings_match_the_d_subdivision_branches() {
    let cfg = SdConfig::new(1, t1() / 200.0);
    for (c, x) in [(0.0, 1.3), (0.2, 1.3), (0.2, 2.7), (0.1, 0.6)] {
        let fam = RankOneFamily::oscillator(DELTA, c).unwrap();
        let tau = x * t1();
        let sd = fam.sd_crossings(tau, &cfg, 2.0 * DELTA).unwrap();
        let ds = dsubdivision::crossings(DELTA, c, tau, 2.0 * DELTA);
        // Branches within 0.1% of the limit could fall on either side of it.
        let inside = |v: &Vec<f64>| {
            v.iter()
                .copied()
                .filter(|b| b.abs() < 0.999 * 2.0 * DELTA)
                .collect::<Vec<_>>()
        };
        let (sd, ds) = (inside(&sd), inside(&ds));
        assert_eq!(sd.len(), ds.len(), "eta*delta = {c}, tau/T1 = {x}: {sd:?} vs {ds:?}");
        for (s, d) in sd.iter().zip(&ds) {
            assert!(rel(*s, *d) < 1e-3, "eta*delta = {c}, tau/T1 = {x}: {s} vs {d}");
        }
    }
}

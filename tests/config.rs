//! The case file: every kind of bad input gets a clear error naming the key, and no input panics.

use proptest::prelude::*;
use swimfsi::Case;
use swimfsi::config::{ConfigError, DEFAULT_CASE_TOML};

fn error_of(text: &str) -> String {
    match Case::from_toml_str(text, "test.toml") {
        Ok(_) => panic!("accepted a bad case:\n{text}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn negative_stiffness_names_key_value_rule_and_unit() {
    assert_eq!(
        error_of("[structure]\nbending_stiffness = -3\n"),
        "structure.bending_stiffness = -3: must be > 0 (N m^2)"
    );
}

#[test]
fn unknown_keys_are_rejected_with_their_path() {
    let e = error_of("[structure]\nstiffness = 30\n");
    assert!(e.contains("unknown key `structure.stiffness`"), "{e}");
    assert!(e.contains("bending_stiffness"), "lists the allowed keys: {e}");
    let e = error_of("[solver]\nx = 1\n");
    assert!(e.contains("unknown key `solver`"), "{e}");
}

#[test]
fn wrong_types_name_the_key() {
    let e = error_of("[fluid]\ndensity = \"water\"\n");
    assert!(e.starts_with("test.toml: fluid.density:"), "{e}");
    let e = error_of("[actuation]\nkind = \"cpg\"\n");
    assert!(e.contains("actuation.kind") && e.contains("feedback"), "{e}");
}

#[test]
fn syntax_errors_say_where() {
    let e = error_of("[structure\nlength = 1\n");
    assert!(e.starts_with("test.toml:") && e.contains("line 1"), "{e}");
}

#[test]
fn a_delay_off_the_step_grid_gives_the_two_nearest_valid_values() {
    let e = error_of("[actuation.feedback]\ndelay = 0.5882\n");
    assert!(e.contains("actuation.feedback.delay = 0.5882"), "{e}");
    assert!(e.contains("0.5875 and 0.58875"), "{e}");
}

#[test]
fn a_window_longer_than_the_run_is_refused() {
    let e = error_of("[numerics]\nduration = 10.0\n[analysis]\nwindow_steps = 16384\n");
    assert!(
        e.contains("analysis.window_steps = 16384: must not exceed the run's 8000 steps"),
        "{e}"
    );
}

#[test]
fn stopping_rule_values_are_refused_naming_the_key_the_value_and_what_is_allowed() {
    let e = error_of("[numerics]\nstop = \"forever\"\n");
    for part in ["numerics.stop", "forever", "duration", "quasi-steady"] {
        assert!(e.contains(part), "missing {part} in {e}");
    }
    assert_eq!(
        error_of("[numerics]\nsteady_tolerance = 0\n"),
        "numerics.steady_tolerance = 0: must be in (0, 1) (relative agreement of two analysis windows, dimensionless)"
    );
    let e = error_of("[numerics]\nrest_tolerance = 1.5\n");
    assert!(e.starts_with("numerics.rest_tolerance = 1.5: must be in (0, 1)"), "{e}");
    // Two 2^14-step windows of 1.25 ms are 40.96 s: a 30 s maximum cannot hold them.
    let e = error_of("[numerics]\nstop = \"quasi-steady\"\nduration = 30.0\n");
    assert!(
        e.starts_with("numerics.duration = 30: with numerics.stop = \"quasi-steady\" must hold two analysis windows"),
        "{e}"
    );
    assert!(e.contains("32768 steps") && e.contains("40.96 (s)"), "{e}");
    assert!(Case::from_toml_str("[numerics]\nstop = \"quasi-steady\"\nduration = 40.96\n", "t").is_ok());
}

#[test]
fn out_of_range_values_are_all_reported_together() {
    let e = error_of("[numerics]\ndt = 0\nbossak_alpha = 0.5\n[structure]\nelements = 1\n");
    for key in [
        "numerics.dt = 0",
        "numerics.bossak_alpha = 0.5",
        "structure.elements = 1",
    ] {
        assert!(e.contains(key), "missing {key} in {e}");
    }
}

#[test]
fn non_finite_values_are_refused() {
    let e = error_of("[structure]\nlength = nan\n");
    assert!(
        e.contains("structure.length = nan: must be a finite number > 0 (m)"),
        "{e}"
    );
    let e = error_of("[initial]\nvelocity = inf\n");
    assert!(
        e.contains("initial.velocity = inf: must be a finite number (m/s)"),
        "{e}"
    );
}

#[test]
fn partial_files_take_the_rest_from_the_default() {
    let c = Case::from_toml_str("[structure]\nelements = 40\n", "t").unwrap();
    assert_eq!(c.structure.elements, 40);
    assert_eq!(
        c.structure.bending_stiffness,
        Case::default().structure.bending_stiffness
    );
}

/// Lines of the default case, to mutate into plausible-looking bad cases.
fn default_lines() -> Vec<String> {
    DEFAULT_CASE_TOML.lines().map(str::to_string).collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 50_000, failure_persistence: None, ..ProptestConfig::default() })]

    /// Arbitrary text never panics; it parses or gives an error with a message.
    #[test]
    fn arbitrary_text_never_panics(text in "\\PC{0,200}") {
        if let Err(e) = Case::from_toml_str(&text, "fuzz") {
            prop_assert!(!e.to_string().is_empty());
        }
    }

    /// A valid case with one line replaced by arbitrary text, or one value replaced by an extreme number,
    /// never panics, and a refusal always names a key or a place.
    #[test]
    fn mutated_valid_cases_never_panic(
        line in 0usize..60,
        junk in "[a-z_\\.=\\[\\]\" 0-9eE+-]{0,30}",
        value in prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(-1e308), Just(0.0), Just(-1.0), any::<f64>()],
        replace_value in any::<bool>(),
    ) {
        let mut lines = default_lines();
        let i = line % lines.len();
        if replace_value {
            if let Some((key, _)) = lines[i].split_once('=') {
                lines[i] = format!("{key}= {value:?}");
            }
        } else {
            lines[i] = junk;
        }
        match Case::from_toml_str(&lines.join("\n"), "fuzz") {
            Ok(case) => prop_assert!(case.validate().is_ok()),
            Err(ConfigError::Invalid(v)) => prop_assert!(v.iter().all(|v| v.key.contains('.'))),
            Err(e) => prop_assert!(e.to_string().starts_with("fuzz:")),
        }
    }
}

//! Generated cases and sweep files: no input makes swimfsi panic, and every refusal names a key
//! the input has. 1,000 cases and 1,000 sweep files here; 100,000 of each with
//! `cargo test --release --test noloss_inputs -- --ignored`.

use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use swimfsi::Case;
use swimfsi::sweep::Sweep;

/// Every dotted key of the default case, with the kind of value it holds.
fn keys() -> Vec<(String, &'static str)> {
    fn walk(prefix: &str, t: &toml::Table, out: &mut Vec<(String, &'static str)>) {
        for (k, v) in t {
            let key = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            match v {
                toml::Value::Table(t) => walk(&key, t, out),
                v => out.push((key, v.type_str())),
            }
        }
    }
    let mut out = Vec::new();
    walk("", swimfsi::config::default_table(), &mut out);
    out
}

/// TOML text of a value: the extremes, the edges of the ranges, and values of the wrong type.
fn value() -> impl Strategy<Value = String> {
    prop_oneof![
        prop::sample::select(vec![
            "0",
            "-1",
            "1",
            "2",
            "0.0",
            "-0.0",
            "1e-300",
            "1e300",
            "inf",
            "-inf",
            "nan",
            "0.5",
            "1e-9",
            "3.0e7",
            "true",
            "\"fast\"",
            "\"x\"",
            "[1.0, 2.0]",
            "[]",
            "9223372036854775807",
            "-9223372036854775808",
        ])
        .prop_map(str::to_string),
        any::<f64>().prop_map(|x| format!("{x:?}").replace("NaN", "nan")),
        (1u64..100_000).prop_map(|n| n.to_string()),
        (-10.0f64..10.0).prop_map(|x| format!("{x:?}")),
    ]
}

/// One to four keys of the case (or a misspelt one) set to generated values, as a case file.
fn case_text(keys: Vec<(String, &'static str)>) -> impl Strategy<Value = (String, Vec<String>)> {
    let key = prop_oneof![
        9 => prop::sample::select(keys.into_iter().map(|(k, _)| k).collect::<Vec<_>>()),
        1 => prop::sample::select(vec!["structure.stiff".to_string(), "numerics.dtt".to_string(), "foo".to_string()]),
    ];
    prop::collection::vec((key, value()), 1..5).prop_map(|pairs| {
        let mut text = String::new();
        let mut names = Vec::new();
        for (k, v) in pairs {
            if names.contains(&k) {
                continue;
            }
            text.push_str(&format!("{k} = {v}\n"));
            names.push(k);
        }
        (text, names)
    })
}

/// Whether `message` names one of `keys` (or a prefix of one, the table it is in).
fn names_a_key(message: &str, keys: &[String]) -> bool {
    keys.iter().any(|k| {
        let mut prefix = k.as_str();
        loop {
            if message.contains(prefix) {
                return true;
            }
            match prefix.rsplit_once('.') {
                Some((head, _)) => prefix = head,
                None => return false,
            }
        }
    })
}

/// Runs `cases` inputs of `inputs` (text and the keys it names) through `parse`: a panic fails the test (the
/// runner catches it), and so does a refusal that names no key of the input.
fn check(cases: u32, inputs: impl Strategy<Value = (String, Vec<String>)>, parse: impl Fn(&str) -> Result<(), String>) {
    let mut runner = TestRunner::new(Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    });
    runner
        .run(&inputs, |(text, names)| {
            if let Err(m) = parse(&text) {
                prop_assert!(
                    names_a_key(&m, &names),
                    "refusal names no key of the input:\n{text}\n-> {m}"
                );
            }
            Ok(())
        })
        .unwrap();
}

fn check_cases(cases: u32) {
    check(cases, case_text(keys()), |text| {
        let case = Case::from_toml_str(text, "generated").map_err(|e| e.to_string())?;
        // What a run checks before it starts must not panic either (its refusal names numerics.dt, which
        // the input need not have: not a parse refusal).
        let _ = swimfsi::run::refuse_under_resolved(&case);
        let _ = case.total_steps();
        Ok(())
    });
}

/// Keys a sweep may name: numeric case keys, the pseudo-keys, and a few that are not.
fn sweep_text(keys: Vec<(String, &'static str)>) -> impl Strategy<Value = (String, Vec<String>)> {
    let mut numeric: Vec<String> = keys
        .into_iter()
        .filter(|(_, t)| *t == "float")
        .map(|(k, _)| k)
        .collect();
    numeric.extend([
        swimfsi::sweep::DELAY_OVER_T1.to_string(),
        "structure.elements".to_string(),
        "fluid.kernel".to_string(),
        "no.such".to_string(),
    ]);
    let values = prop::collection::vec(value(), 0..4).prop_map(|v| format!("[{}]", v.join(", ")));
    let parameter = (prop::sample::select(numeric), values);
    (prop::collection::vec(parameter, 0..3), prop::option::of(value())).prop_map(|(parameters, duration)| {
        let mut text = String::from("[sweep]\n");
        let mut names = vec!["sweep".to_string()];
        for (k, v) in parameters {
            text.push_str(&format!("[[sweep.parameter]]\nkey = \"{k}\"\nvalues = {v}\n"));
            names.push(k);
        }
        text.push_str("[case]\nstructure.elements = 4\nnumerics.duration = 0.1\nanalysis.window_steps = 40\n");
        names.extend(["structure.elements", "numerics.duration", "analysis.window_steps"].map(String::from));
        if let Some(d) = duration {
            text.push_str(&format!("numerics.dt = {d}\n"));
            names.push("numerics.dt".into());
        }
        (text, names)
    })
}

fn check_sweeps(cases: u32) {
    check(cases, sweep_text(keys()), |text| {
        let sweep = Sweep::from_toml_str(text, "generated", None).map_err(|e| e.to_string())?;
        for p in sweep.distinct() {
            let _ = swimfsi::run::refuse_under_resolved(&p.case);
        }
        Ok(())
    });
}

#[test]
fn generated_cases_never_panic_and_refusals_name_a_key() {
    check_cases(1_000);
}

#[test]
fn generated_sweep_files_never_panic_and_refusals_name_a_key() {
    check_sweeps(1_000);
}

#[test]
#[ignore = "100,000 cases and sweep files: minutes"]
fn a_hundred_thousand_generated_inputs() {
    check_cases(100_000);
    check_sweeps(100_000);
}

//! The fluid's committed state as plain data (`PanelMethod::state` / `set_state`): taken by a second panel
//! method, the run continues bit for bit; a state that does not fit is refused by name. States are compared
//! through their JSON text, which writes every f64 exactly (serde_json's parser, without its
//! `float_roundtrip` feature, may read one back 1 ulp off, so the states are handed over as values).

use swimfsi::Case;
use swimfsi::fluid::{BodyKinematics, FluidError, PanelMethod};

const NODES: usize = 11;
const DT: f64 = 0.01;

/// A plate moving head first at 0.2 m/s and heaving its tail, at time `t` (s): (x, y, u, v).
fn plate(t: f64) -> [Vec<f64>; 4] {
    let s: Vec<f64> = (0..NODES).map(|i| i as f64 / (NODES - 1) as f64).collect();
    let w = 2.0 * std::f64::consts::PI;
    [
        s.iter().map(|s| s - 0.2 * t).collect(),
        s.iter().map(|s| 0.02 * s * (w * t).sin()).collect(),
        vec![-0.2; NODES],
        s.iter().map(|s| 0.02 * s * w * (w * t).cos()).collect(),
    ]
}

fn step(fluid: &mut PanelMethod, k: usize) -> [u64; 3] {
    let t = k as f64 * DT;
    let [x, y, u, v] = plate(t);
    let body = BodyKinematics {
        x: &x,
        y: &y,
        u: &u,
        v: &v,
    };
    let loads = fluid.solve(t, DT, &body).unwrap();
    let out = [
        loads.force[0].to_bits(),
        loads.force[1].to_bits(),
        loads.power.to_bits(),
    ];
    fluid.reflect_crossings(1);
    fluid.absorb_near_body(0.1, 1);
    fluid.commit();
    out
}

fn started(capacity: usize) -> PanelMethod {
    let mut fluid = PanelMethod::from_case(&Case::default(), NODES, capacity);
    let [x, y, u, v] = plate(0.0);
    fluid
        .start(
            0.0,
            &BodyKinematics {
                x: &x,
                y: &y,
                u: &u,
                v: &v,
            },
        )
        .unwrap();
    fluid
}

#[test]
fn a_state_taken_over_continues_bit_for_bit() {
    let mut a = started(100);
    for k in 1..=20 {
        step(&mut a, k);
    }
    let json = serde_json::to_string(&a.state()).unwrap();
    let _: swimfsi::fluid::FluidState = serde_json::from_str(&json).unwrap();
    let mut b = started(100);
    b.set_state(a.state()).unwrap();
    assert_eq!(serde_json::to_string(&b.state()).unwrap(), json);
    for k in 21..=40 {
        assert_eq!(step(&mut a, k), step(&mut b, k), "loads of step {k}");
    }
    assert_eq!(
        serde_json::to_string(&a.state()).unwrap(),
        serde_json::to_string(&b.state()).unwrap()
    );
}

#[test]
fn a_state_that_does_not_fit_is_refused_by_name() {
    let mut a = started(100);
    for k in 1..=20 {
        step(&mut a, k);
    }
    let mut small = started(10);
    let before = serde_json::to_string(&small.state()).unwrap();
    let message = |e: FluidError| e.to_string();
    let e = small.set_state(a.state()).unwrap_err();
    assert!(
        message(e).contains("fluid.wake.particles.x"),
        "names the wake's particles"
    );
    let mut bad = a.state();
    bad.body.mu1.pop();
    let e = a.set_state(bad).unwrap_err();
    assert!(message(e).contains("fluid.body.mu1"), "names mu1");
    let mut bad = a.state();
    bad.wake.u.pop();
    let e = a.set_state(bad).unwrap_err();
    assert!(message(e).contains("fluid.wake.u "), "names u");
    assert_eq!(
        serde_json::to_string(&small.state()).unwrap(),
        before,
        "a refused state changes nothing"
    );
}

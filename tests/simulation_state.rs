//! The simulation's state as plain data ([`SimulationState`]) through the checkpoint encoding: put back
//! into a fresh simulation it continues bit for bit, and a state that does not fit is refused, naming the
//! field. These live here, not in src/sim.rs, because `checkpoint` sits above `sim` in the module graph.
//!
//! Run: `cargo test --release --test simulation_state`.

use swimfsi::Case;
use swimfsi::actuation::ActuatorState;
use swimfsi::checkpoint;
use swimfsi::sim::{Simulation, SimulationState};

/// The state's bytes: equal bytes are equal states bit for bit, NaN payloads included.
fn bytes(state: &SimulationState) -> Vec<u8> {
    let mut out = Vec::new();
    checkpoint::encode(std::path::Path::new("t.ckpt"), state, 0, 0, &mut out).unwrap();
    out
}

#[test]
fn a_state_put_back_into_a_fresh_simulation_continues_bit_for_bit() {
    let case = Case::default();
    let mut sim = Simulation::new(&case).unwrap();
    for _ in 0..30 {
        sim.step().unwrap();
    }
    let mut buf = Vec::new();
    let path = std::path::Path::new("t.ckpt");
    checkpoint::encode(path, &sim.state(), 5, 30, &mut buf).unwrap();
    let saved: checkpoint::Checkpoint<SimulationState> = checkpoint::decode(path, &buf, 5).unwrap();
    let mut resumed = Simulation::new(&case).unwrap();
    resumed.set_state(saved.state).unwrap();
    assert_eq!(bytes(&resumed.state()), bytes(&sim.state()));
    for _ in 0..20 {
        let (a, b) = (sim.step().unwrap(), resumed.step().unwrap());
        assert_eq!(format!("{a:?}"), format!("{b:?}"));
    }
    assert_eq!(bytes(&resumed.state()), bytes(&sim.state()));
}

#[test]
fn a_state_that_does_not_fit_is_refused_naming_the_field() {
    let case = Case::default();
    let sim = Simulation::new(&case).unwrap();
    let refused = |change: &dyn Fn(&mut SimulationState)| {
        let mut state = sim.state();
        change(&mut state);
        Simulation::new(&case)
            .unwrap()
            .set_state(state)
            .unwrap_err()
            .to_string()
    };
    let e = refused(&|s| s.beam.q = nalgebra::DVector::zeros(3));
    assert!(e.contains("state.q") && e.contains("beam"), "{e}");
    let e = refused(&|s| s.coupler.fluid_fx.push(0.0));
    assert!(e.contains("coupler.fluid_fx"), "{e}");
    let e = refused(&|s| s.coupler.history.acceleration.push(0.0));
    assert!(e.contains("coupler.history.acceleration"), "{e}");
    let e = refused(&|s| s.coupler.secants.residual_differences.push(0.0));
    assert!(e.contains("coupler.secants.residual_differences"), "{e}");
    let e = refused(&|s| s.coupler.secants.age = vec![0; 1000]);
    assert!(e.contains("coupler.secants.age"), "{e}");
    let e = refused(&|s| s.fluid.body.mu1.pop().map(drop).unwrap());
    assert!(e.contains("fluid.body.mu1"), "{e}");
    let e = refused(&|s| s.fluid.wake.particles.y.push(1.0));
    assert!(e.contains("fluid.wake.particles.y"), "{e}");
    let e = refused(&|s| s.actuator = ActuatorState::Stateless);
    assert!(e.contains("actuator") && e.contains("delayed feedback"), "{e}");
    let e = refused(&|s| {
        if let ActuatorState::Feedback(f) = &mut s.actuator {
            f.history.truncate(1);
        }
    });
    assert!(e.contains("actuator.history"), "{e}");
    let e = refused(&|s| s.step = usize::MAX);
    assert!(e.contains("step"), "{e}");
}

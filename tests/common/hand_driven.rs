//! The default swimmer driven by hand (actuate, couple, commit), without the simulation's bookkeeping (health
//! checks, observation, wake settling near the body), so that a test or a benchmark reaches the coupler
//! itself: one step can be solved from the same committed state by several couplers, or the coupled solve
//! timed alone. Shared by `tests/coupling.rs` and `benches/coupled_step.rs` (which includes this file by
//! its path).

use swimfsi::Case;
use swimfsi::actuation::{Actuator, CaseActuator, Shape};
use swimfsi::beam::Beam;
use swimfsi::coupling::{Body, CoupledStep, Coupler};
use swimfsi::fluid::PanelMethod;
use swimfsi::sim::coupling_params;

/// A swimmer's parts, started as [`swimfsi::sim::Simulation::new`] starts them (free head).
pub struct HandDriven {
    pub case: Case,
    pub beam: Beam,
    pub fluid: PanelMethod,
    pub coupler: Coupler,
    pub actuator: CaseActuator,
    pub body: Body,
    /// The active moment of the last actuated step (N m per unit span, a node).
    pub moment: Vec<f64>,
    /// Steps committed.
    pub step: usize,
}

impl HandDriven {
    pub fn new(case: &Case) -> HandDriven {
        let mut beam = Beam::from_case(case).unwrap();
        let nodes = beam.nodes();
        let mut body = Body::with_nodes(nodes);
        body.fill_from(beam.state());
        let mut actuator = CaseActuator::from_case(case, Shape { x: &body.x, y: &body.y });
        let mut moment = vec![0.0; nodes];
        actuator.active_moment(0, 0.0, Shape { x: &body.x, y: &body.y }, &mut moment);
        let mut coupler = Coupler::new(coupling_params(case, true), nodes);
        coupler.start(&mut beam, &body, &moment, None).unwrap();
        body.fill_from(beam.state());
        let mut fluid = PanelMethod::from_case(case, nodes, case.total_steps() + 1);
        fluid.start(0.0, &body.kinematics()).unwrap();
        HandDriven {
            case: case.clone(),
            beam,
            fluid,
            coupler,
            actuator,
            body,
            moment,
            step: 0,
        }
    }

    /// The time after the next step (s), with the active moment of that step in `self.moment`.
    pub fn actuate(&mut self) -> f64 {
        let t_new = (self.step + 1) as f64 * self.case.numerics.dt;
        let shape = Shape {
            x: &self.body.x,
            y: &self.body.y,
        };
        self.actuator
            .active_moment(self.step + 1, t_new, shape, &mut self.moment);
        t_new
    }

    /// One step: actuate, couple, commit the beam and the fluid, record the shape; the coupler's report.
    pub fn advance(&mut self) -> CoupledStep {
        let t_new = self.actuate();
        let dt = self.case.numerics.dt;
        let (beam, fluid, body) = (&mut self.beam, &mut self.fluid, &mut self.body);
        let report = self
            .coupler
            .step(beam, fluid, body, t_new, dt, &self.moment, None)
            .unwrap();
        self.beam.commit();
        self.fluid.commit();
        self.step += 1;
        self.body.fill_from(self.beam.state());
        let shape = Shape {
            x: &self.body.x,
            y: &self.body.y,
        };
        self.actuator.commit(self.step, shape);
        report
    }
}

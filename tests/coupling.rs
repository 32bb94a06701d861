//! The coupling's interface quasi-Newton acceleration: from the same state of the default swimmer,
//! one coupled step solved by the accelerated iterations and by the plain fixed-point loop lands on the same
//! solution, the fixed point computed here by the plain loop at a tolerance 10^5 times tighter, and the
//! accelerated iterations need fewer fluid solves, the fewer with the first guess and differences carried
//! from the steps before; and a tolerance below what the structure resolves is met at
//! its noise floor, while iterations cut short still fail.

mod common;

use common::hand_driven::HandDriven;
use swimfsi::Case;
use swimfsi::beam::Beam;
use swimfsi::coupling::{CoupledStep, Coupler, CouplerState, InterfaceAcceleration, SecantHistory};
use swimfsi::sim::coupling_params;

impl HandDriven {
    /// The next step solved by `coupler` from the committed state (nothing committed): the translational
    /// accelerations it converged to (m/s^2) and its report.
    fn solve_next_with(&mut self, coupler: &mut Coupler, carried: &CouplerState) -> (Vec<f64>, CoupledStep) {
        let t_new = self.actuate();
        let dt = self.case.numerics.dt;
        // From the committed state, not warm from the last coupler's trial.
        self.beam.set_state(self.beam.state().clone()).unwrap();
        self.body.fill_from(self.beam.state());
        coupler.set_state(carried.clone()).unwrap();
        let (beam, fluid, body) = (&mut self.beam, &mut self.fluid, &mut self.body);
        let report = coupler.step(beam, fluid, body, t_new, dt, &self.moment, None).unwrap();
        let a = &self.beam.trial().a;
        let translations = (0..self.beam.nodes()).flat_map(|i| [a[3 * i], a[3 * i + 1]]).collect();
        (translations, report)
    }
}

/// max |a - b| / (max |b| + 1e-6): the coupling's own measure of an acceleration difference.
fn relative_difference(a: &[f64], b: &[f64]) -> f64 {
    let change = a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    let size = b.iter().map(|y| y.abs()).fold(0.0, f64::max);
    change / (size + 1e-6)
}

/// The plain loop at a tolerance 10^5 times tighter than the case's, with iterations to spare: the fixed point
/// the coupled steps are measured against.
fn fixed_point_coupler(case: &Case) -> Coupler {
    let params = coupling_params(case, true);
    let nodes = Beam::from_case(case).unwrap().nodes();
    let tight = swimfsi::coupling::CouplingParams {
        tolerance: 1e-5 * params.tolerance,
        max_iterations: 200,
        ..params
    };
    Coupler::with_acceleration(tight, nodes, InterfaceAcceleration::None)
}

/// From three states of the default swimmer (0.25, 0.5 and 0.75 s: before and after the feedback delay of
/// 0.59 s), the accelerated step agrees with the fixed point within the coupling tolerance, as the plain one
/// does, in fewer iterations (at most two thirds of them over the three). What the coupler carries from step
/// to step besides the fluid loads (the first guess extrapolated from the last two committed steps, the
/// quasi-Newton differences of the last steps) changes the path only: the accelerated step solved from the
/// fluid loads alone lands on the fixed point as well, in more iterations over the three. Why within the tolerance: the stopping test bounds the last
/// change of the iterates; the plain loop contracts at about 0.34 per iteration here, so its distance to the
/// fixed point is about half that change, and the quasi-Newton iterates converge faster than linearly.
#[test]
fn accelerated_coupling_converges_to_the_plain_loops_solution_in_fewer_iterations() {
    let case = Case::default();
    let tolerance = case.numerics.coupling_tolerance;
    let nodes = Beam::from_case(&case).unwrap().nodes();
    let params = coupling_params(&case, true);
    let mut fixed_point = fixed_point_coupler(&case);
    let mut plain = Coupler::with_acceleration(params, nodes, InterfaceAcceleration::None);
    let mut accelerated = Coupler::with_acceleration(params, nodes, InterfaceAcceleration::QuasiNewton);

    let mut swimmer = HandDriven::new(&case);
    // Coupling iterations over the three steps: (plain, quasi-Newton, quasi-Newton from the loads alone).
    let mut totals = (0, 0, 0);
    for stop in [200, 400, 600] {
        while swimmer.step < stop {
            swimmer.advance();
        }
        let carried = swimmer.coupler.state();
        assert!(
            carried.history.known && !carried.secants.age.is_empty(),
            "after {stop} steps the coupler carries a first guess and differences"
        );
        let mut loads_only = carried.clone();
        loads_only.history.known = false;
        loads_only.secants = SecantHistory::default();
        let (exact, exact_report) = swimmer.solve_next_with(&mut fixed_point, &loads_only);
        let (a_plain, plain_report) = swimmer.solve_next_with(&mut plain, &carried);
        let (a_fast, fast_report) = swimmer.solve_next_with(&mut accelerated, &carried);
        let (a_fresh, fresh_report) = swimmer.solve_next_with(&mut accelerated, &loads_only);
        let (e_plain, e_fast, e_fresh) = (
            relative_difference(&a_plain, &exact),
            relative_difference(&a_fast, &exact),
            relative_difference(&a_fresh, &exact),
        );
        eprintln!(
            "step {}: fixed point in {} iterations; plain {} iterations, error {e_plain:.2e}; quasi-Newton {} \
             iterations, error {e_fast:.2e}; from the loads alone {} iterations, error {e_fresh:.2e}",
            stop + 1,
            exact_report.iterations,
            plain_report.iterations,
            fast_report.iterations,
            fresh_report.iterations
        );
        assert!(e_plain <= tolerance, "plain loop {e_plain:e} off the fixed point");
        assert!(e_fast <= tolerance, "accelerated loop {e_fast:e} off the fixed point");
        assert!(
            e_fresh <= tolerance,
            "from the loads alone {e_fresh:e} off the fixed point"
        );
        assert!(
            fast_report.iterations < plain_report.iterations,
            "quasi-Newton {} iterations against the plain loop's {}",
            fast_report.iterations,
            plain_report.iterations
        );
        totals.0 += plain_report.iterations;
        totals.1 += fast_report.iterations;
        totals.2 += fresh_report.iterations;
    }
    assert!(
        3 * totals.1 <= 2 * totals.0,
        "quasi-Newton {} iterations against {}",
        totals.1,
        totals.0
    );
    assert!(
        totals.1 < totals.2,
        "with the carried state {} iterations, from the loads alone {}",
        totals.1,
        totals.2
    );
}

/// A step whose iterations are spent with its change within what the structure resolves is accepted at the
/// structure's noise floor, and that answer is the fixed point's within the default tolerance, as a converged
/// step is. The default coupler on the same step converges without it. The tolerance here is one no residual
/// meets (below zero), so that the iterations are spent whatever the machine's rounding: 1e-15, far below the
/// structural Newton tolerance, was once enough, but on another machine the iteration reached 9.6e-16 in 15
/// iterations and an exact fixed point (residual 0) in 19.
#[test]
fn spent_iterations_within_the_structures_resolution_are_accepted_at_its_noise_floor() {
    let case = Case::default();
    let nodes = Beam::from_case(&case).unwrap().nodes();
    let params = coupling_params(&case, true);
    let mut fixed_point = fixed_point_coupler(&case);
    let too_tight = swimfsi::coupling::CouplingParams {
        tolerance: -1.0,
        max_iterations: 20,
        ..params
    };
    let mut swimmer = HandDriven::new(&case);
    while swimmer.step < 200 {
        swimmer.advance();
    }
    let carried = swimmer.coupler.state();
    let (exact, _) = swimmer.solve_next_with(&mut fixed_point, &carried);
    let (a, report) = swimmer.solve_next_with(&mut Coupler::new(too_tight, nodes), &carried);
    let (_, default_report) = swimmer.solve_next_with(&mut Coupler::new(params, nodes), &carried);
    let error = relative_difference(&a, &exact);
    eprintln!(
        "a tolerance never met: {} iterations, residual {:.2e}, at the noise floor: {}; error {error:.2e}",
        report.iterations, report.residual, report.at_noise_floor
    );
    assert!(report.at_noise_floor && report.iterations == 20);
    assert!(
        error <= params.tolerance,
        "noise-floor answer {error:e} off the fixed point"
    );
    assert!(!default_report.at_noise_floor && default_report.iterations < params.max_iterations);
}

/// The noise floor does not excuse iterations cut short: two iterations leave a change far above what the
/// structure resolves, and the step fails.
#[test]
fn a_step_cut_short_still_fails() {
    let case = Case::default();
    let nodes = Beam::from_case(&case).unwrap().nodes();
    let params = swimfsi::coupling::CouplingParams {
        max_iterations: 2,
        ..coupling_params(&case, true)
    };
    let mut swimmer = HandDriven::new(&case);
    while swimmer.step < 200 {
        swimmer.advance();
    }
    swimmer.actuate();
    let t_new = (swimmer.step + 1) as f64 * case.numerics.dt;
    let (beam, fluid, body) = (&mut swimmer.beam, &mut swimmer.fluid, &mut swimmer.body);
    let result = Coupler::new(params, nodes).step(beam, fluid, body, t_new, case.numerics.dt, &swimmer.moment, None);
    assert!(
        matches!(
            result,
            Err(swimfsi::coupling::CouplingError::NotConverged { iterations: 2, .. })
        ),
        "{result:?}"
    );
}

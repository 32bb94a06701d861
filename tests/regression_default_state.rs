//! Bit-for-bit regression of the default case: the first [`STEPS`] steps of the embedded default swimmer
//! (`Case::default()`, delayed curvature feedback, fast wake summation), hashed over every observation of
//! every step and the final beam state, node positions and velocities and wake particles, against a
//! recorded hash.
//!
//! It fails on any changed bit: a one-ulp change of `initial.curvature`, or the mean velocity of the
//! observations summed in reverse order (which leaves the state alone), each change the hash.
//!
//! Run: `cargo test --release --test regression_default_state` (about 5 s).

use swimfsi::Case;
use swimfsi::sim::{Observation, Simulation};

/// Steps of the pinned run: past the feedback delay of the default case (471 steps), so the delayed
/// curvature moment acts in the last steps, and past `wake.merge_after` (400 steps), so the far-wake
/// merging may act, while the run stays a few seconds long in release.
const STEPS: usize = 600;

/// The FNV-1a hash of the first [`STEPS`] steps of the default case, as computed by [`state_hash`].
///
/// This is a recorded value, not a derived one: the answer of the current defaults and code (within 600
/// steps particles older than `wake.coarsen_after` already lie where the coarsening reaches, 0.01 body
/// lengths of the nodes, so it acts here too), re-recorded each time an intended change moved it (the
/// commits that changed this line say which change and why). Every refactor that claims to keep results bit
/// for bit must reproduce it. A change that is meant to change the answer (a new default, a corrected
/// formula, another order of floating-point evaluation) re-records it: check the new answer by other means
/// (the physics tests, the refcheck against the base outputs where the change is not meant to show there),
/// then print the new hash with `cargo test --release --test regression_default_state -- --nocapture`, paste
/// it here, and say in the commit message why the answer changed.
const RECORDED_HASH: u64 = 0x3b38_a3a8_7a77_a692;

/// FNV-1a, 64 bits, over little-endian 8-byte words: simple, dependency-free and stable across platforms
/// and Rust versions (unlike `std::hash`'s `DefaultHasher`, whose algorithm is unspecified).
struct Fnv1a(u64);

impl Fnv1a {
    const OFFSET_BASIS: u64 = 0xcbf2_9ce4_8422_2325;
    const PRIME: u64 = 0x0000_0100_0000_01b3;

    fn new() -> Self {
        Fnv1a(Self::OFFSET_BASIS)
    }

    fn word(&mut self, w: u64) {
        for byte in w.to_le_bytes() {
            self.0 ^= u64::from(byte);
            self.0 = self.0.wrapping_mul(Self::PRIME);
        }
    }

    /// The bit pattern of `x` (so -0.0 and 0.0, or two NaNs, differ).
    fn float(&mut self, x: f64) {
        self.word(x.to_bits());
    }

    /// The length, then every value: arrays of different lengths never hash alike by concatenation.
    fn floats(&mut self, xs: &[f64]) {
        self.word(xs.len() as u64);
        for &x in xs {
            self.float(x);
        }
    }

    fn observation(&mut self, o: &Observation) {
        self.float(o.t);
        self.floats(&o.centroid);
        self.float(o.v_par);
        self.float(o.v_perp);
        self.float(o.tail_lateral);
        self.float(o.head_curvature);
        self.float(o.tail_curvature);
        self.word(o.coupling_iterations as u64);
    }
}

/// Runs the default case for [`STEPS`] steps and hashes what it observed and where it ended.
fn state_hash() -> u64 {
    let case = Case::default();
    assert!(
        case.total_steps() >= STEPS,
        "the default run is shorter than the pinned one"
    );
    let mut sim = Simulation::new(&case).unwrap();
    let mut h = Fnv1a::new();
    for _ in 0..STEPS {
        let observation = sim.step().unwrap();
        h.observation(&observation);
    }
    assert_eq!(sim.steps(), STEPS);
    let beam = sim.beam().state();
    h.floats(beam.q.as_slice());
    h.floats(beam.v.as_slice());
    h.floats(beam.a.as_slice());
    let (x, y, u, v) = sim.nodes();
    for values in [x, y, u, v] {
        h.floats(values);
    }
    let wake = sim.fluid().wake();
    h.floats(&wake.x);
    h.floats(&wake.y);
    h.floats(&wake.gamma);
    h.0
}

#[test]
fn the_default_case_reproduces_its_recorded_state_bit_for_bit() {
    let hash = state_hash();
    println!("state hash of the default case after {STEPS} steps: {hash:#018x}");
    assert_eq!(
        hash, RECORDED_HASH,
        "the default case's first {STEPS} steps changed: hash {hash:#018x}, recorded {RECORDED_HASH:#018x} \
         (if the change of the answer is intended, re-record as the doc comment of RECORDED_HASH says)"
    );
}

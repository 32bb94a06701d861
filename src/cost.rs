//! What a run costs: the CPU time charged to it ([`run_cpu_time`]) and, when asked
//! (`output.step_cost`), the wall time of each step's phases on that thread ([`StepCost`], filled through
//! [`PhaseTimer`]s that the simulation, the coupler and the fluid hold). Nothing of the physics.
//!
//! A phase timer reads the monotonic clock ([`std::time::Instant`]) at the start and the end of its phase
//! and allocates nothing: 3 timed phases per step and 3 per coupling iteration, about 34 per step of the
//! default case (10.4 iterations). On the development machine (a virtual machine, where a start-stop pair
//! costs 180 ns) that is about 6 us per step, 0.1% of the default case's 7.5 ms step at 2,000 steps;
//! side by side over those 2,000 steps (CPU time, one thread) the difference was within the 15% noise of the
//! shared machine. Switched off a timer costs one branch on an `Option`.

use serde::Serialize;
use std::time::Instant;

/// CPU time of the calling thread (s) since it started, or `None` where the system does not tell.
///
/// Read from the first field of Linux's `/proc/thread-self/schedstat`: the thread's time on a CPU in
/// nanoseconds, user and system together. Nanoseconds, not the clock ticks of `/proc/thread-self/stat`
/// (whose tick rate, `sysconf(_SC_CLK_TCK)`, needs libc, which the library does not depend on); the kernel
/// brings the count up to date at its scheduler ticks, so it lags by at most one tick (a few ms).
pub fn thread_cpu_time() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let nanoseconds: u64 = text.split_whitespace().next()?.parse().ok()?;
    Some(nanoseconds as f64 * 1e-9)
}

/// CPU time (s) charged to a run that steps on the calling thread, as a reading to subtract from a later
/// one; `None` where the system does not tell ([`thread_cpu_time`]).
///
/// The thread's own time, and, when the thread is not one of rayon's workers (a run on a program's main
/// thread, `swimfsi run`), also the time of the global pool's workers ([`rayon::broadcast`] reads each
/// one's own): the run hands them its parallel wake evaluations and waits, so with `RAYON_NUM_THREADS=1`
/// the parallel work is done on the pool's one worker, not on the caller. Not the process's time: a sweep
/// runs several points at once on the workers of its pool, and the process's time would charge each with
/// the others'; there a point is charged its worker's time, the parallel work other workers steal from it
/// is charged to the points they run, and the points' times add up to the sweep's. Work that other users
/// of the global pool give it during a run (two runs on two threads of one program) is charged to both.
pub fn run_cpu_time() -> Option<f64> {
    let own = thread_cpu_time()?;
    if rayon::current_thread_index().is_some() {
        return Some(own);
    }
    let workers: Vec<Option<f64>> = rayon::broadcast(|_| thread_cpu_time());
    workers.into_iter().try_fold(own, |sum, worker| Some(sum + worker?))
}

/// Wall time (s) accumulated over the calls of one phase, when switched on.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PhaseTimer {
    /// The seconds so far; `None` when the timer is off.
    seconds: Option<f64>,
}

impl PhaseTimer {
    /// A timer at zero, on or off.
    pub fn new(on: bool) -> Self {
        PhaseTimer {
            seconds: on.then_some(0.0),
        }
    }

    /// The start of a timed phase: the clock's reading when the timer is on.
    #[inline]
    pub fn start(&self) -> Option<Instant> {
        self.seconds.map(|_| Instant::now())
    }

    /// The end of the phase [`PhaseTimer::start`] began: its wall time is added.
    #[inline]
    pub fn stop(&mut self, started: Option<Instant>) {
        if let (Some(s), Some(t)) = (self.seconds.as_mut(), started) {
            *s += t.elapsed().as_secs_f64();
        }
    }

    /// The seconds accumulated (0 when off).
    pub fn seconds(&self) -> f64 {
        self.seconds.unwrap_or(0.0)
    }

    /// Whether the timer is on.
    pub fn is_on(&self) -> bool {
        self.seconds.is_some()
    }
}

/// Wall time (s) of the phases of the steps measured, on the thread that steps: the time a phase took
/// from its start to its end, not CPU time (with other threads helping, or the thread descheduled on a
/// busy machine, the two differ; with `RAYON_NUM_THREADS=1` on an idle core they agree). The phases follow
/// [`crate::sim::Simulation::step`]; their sum with `other_s` is `step_s`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct StepCost {
    /// Steps measured.
    pub steps: usize,
    /// Whole steps (s).
    pub step_s: f64,
    /// The structure: the beam's Newton solves of the coupling iterations (s).
    pub structure_s: f64,
    /// The trial wake's velocity at the body's collocation points, in the coupling's fluid solves (s).
    pub wake_at_body_s: f64,
    /// The rest of the coupling's fluid solves, the panel system (s): the trial convection of the wake (once
    /// a step), the panel geometry, the shed particle's place, the influence system and its solution, the
    /// strengths and the loads.
    pub panel_system_s: f64,
    /// The wake near the body before the step is accepted: crossings mirrored back, particles absorbed,
    /// crossings checked (s).
    pub wake_near_body_s: f64,
    /// The commit (s): above all the fluid's, the wake's self-evaluation for its next convection with the
    /// body's and the shed particle's velocity at every particle and the far-wake management; and the beam's.
    pub commit_s: f64,
    /// The rest (s): the actuator, the added mass of the step's shape and the coupling's own bookkeeping,
    /// the health checks and the observation.
    pub other_s: f64,
}

impl StepCost {
    /// Each phase per simulated second (s of wall time per s of simulated time) over `simulated_s` (s).
    pub fn per_simulated_second(&self, simulated_s: f64) -> StepCost {
        let r = |s: f64| s / simulated_s;
        StepCost {
            steps: self.steps,
            step_s: r(self.step_s),
            structure_s: r(self.structure_s),
            wake_at_body_s: r(self.wake_at_body_s),
            panel_system_s: r(self.panel_system_s),
            wake_near_body_s: r(self.wake_near_body_s),
            commit_s: r(self.commit_s),
            other_s: r(self.other_s),
        }
    }

    /// The phases with their names, in the order of the step (`other_s` last).
    pub fn phases(&self) -> [(&'static str, f64); 6] {
        [
            ("structure", self.structure_s),
            ("wake at body points", self.wake_at_body_s),
            ("panel system", self.panel_system_s),
            ("wake near body", self.wake_near_body_s),
            ("commit (wake self-evaluation)", self.commit_s),
            ("other", self.other_s),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_timer_that_is_off_stays_at_zero_and_one_that_is_on_counts() {
        let mut off = PhaseTimer::new(false);
        let t = off.start();
        assert!(t.is_none());
        off.stop(t);
        assert_eq!(off.seconds(), 0.0);
        let mut on = PhaseTimer::new(true);
        let t = on.start();
        std::thread::sleep(std::time::Duration::from_millis(20));
        on.stop(t);
        assert!(on.seconds() >= 0.02, "{}", on.seconds());
    }

    #[test]
    fn the_thread_cpu_time_counts_work_and_not_sleep() {
        let Some(before) = thread_cpu_time() else {
            // Not Linux, or no schedstat: the summary says null, nothing to check.
            return;
        };
        std::thread::sleep(std::time::Duration::from_millis(200));
        let slept = thread_cpu_time().unwrap() - before;
        let start = Instant::now();
        let mut x = 1.0f64;
        while start.elapsed().as_secs_f64() < 0.2 {
            x = std::hint::black_box((x * 1.000001).sin() + 1.0);
        }
        let worked = thread_cpu_time().unwrap() - before - slept;
        assert!(slept < 0.05, "slept 0.2 s, charged {slept} s of CPU");
        // On a shared machine the thread may get less than all of the 0.2 s wall; it cannot get more.
        assert!(
            worked > 0.01 && worked < 0.3,
            "worked 0.2 s of wall, charged {worked} s of CPU"
        );
    }

    #[test]
    fn a_run_is_charged_the_work_it_hands_to_the_pool() {
        let Some(before) = run_cpu_time() else { return };
        let own_before = thread_cpu_time().unwrap();
        // Work on a pool worker while this thread waits.
        let start = Instant::now();
        rayon::spawn(move || {
            let mut x = 1.0f64;
            while start.elapsed().as_secs_f64() < 0.2 {
                x = std::hint::black_box((x * 1.000001).sin() + 1.0);
            }
        });
        std::thread::sleep(std::time::Duration::from_millis(300));
        let charged = run_cpu_time().unwrap() - before;
        let own = thread_cpu_time().unwrap() - own_before;
        assert!(own < 0.05, "this thread waited, yet used {own} s");
        assert!(
            charged > 0.01 + own,
            "the pool worked about 0.2 s, the run was charged {charged} s"
        );
    }
}

//! The fluid's committed state as plain data ([`crate::state`]): what [`PanelMethod::state`] hands out and
//! [`PanelMethod::set_state`] puts back, bit for bit. The trial state and the workspaces are not in it: the
//! next solve rebuilds them.

use super::{FluidError, PanelMethod};
use crate::state::{StateMismatch, at_most, copy_at_most, copy_exact};

/// The committed state of a [`PanelMethod`] between two steps: the wake, its last two velocity evaluations
/// (for Adams–Bashforth), the potential-jump history, the bound vortices, the trailing edge, the previous
/// inverse (for the Newton solver), the last shed particle, the step sizes and the wake's counters.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FluidState {
    /// Whether [`PanelMethod::start`] has run.
    pub started: bool,
    /// Time of the committed state (s).
    pub time: f64,
    /// The last accepted step size (s).
    pub dt: f64,
    /// Wake particle x positions (m).
    pub wake_x: Vec<f64>,
    /// Wake particle y positions (m).
    pub wake_y: Vec<f64>,
    /// Wake particle circulations (m^2/s).
    pub wake_gamma: Vec<f64>,
    /// Velocity of each wake particle at the committed time (m/s), x components.
    pub wake_u: Vec<f64>,
    /// See `wake_u`, y components.
    pub wake_v: Vec<f64>,
    /// Velocity of the first `wake_old_count` particles one step earlier (m/s), x components.
    pub wake_u_old: Vec<f64>,
    /// See `wake_u_old`, y components.
    pub wake_v_old: Vec<f64>,
    /// Particles that have a velocity one step earlier (the Adams–Bashforth history).
    pub wake_old_count: usize,
    /// Potential jumps of the last committed step per panel (m^2/s).
    pub mu1: Vec<f64>,
    /// Potential jumps one step earlier (m^2/s).
    pub mu2: Vec<f64>,
    /// How many of `mu1`, `mu2` hold steps (0 to 2).
    pub history: usize,
    /// Trailing-edge position (m).
    pub trailing_edge: [f64; 2],
    /// The particle shed by the last committed step: x (m), y (m), circulation (m^2/s).
    pub shed: [f64; 3],
    /// Bound vortex x positions at the nodes (m).
    pub bound_x: Vec<f64>,
    /// Bound vortex y positions (m).
    pub bound_y: Vec<f64>,
    /// Bound vortex circulations (m^2/s).
    pub bound_gamma: Vec<f64>,
    /// Whether `inverse` holds the previous influence inverse.
    pub have_inverse: bool,
    /// The previous influence inverse, column-major (N + 1)^2 values, the Newton solver's starting guess.
    pub inverse: Vec<f64>,
    /// Solves where Newton did not converge and LU took over, since the start.
    pub newton_fallbacks: usize,
    /// Particles the far-wake management removed, since the start.
    pub far_removed_count: usize,
    /// Their total circulation (m^2/s).
    pub far_removed_circulation: f64,
    /// Wake crossings of the body reflected back, since the start.
    pub reflections: usize,
    /// Particles absorbed into the bound circulation, since the start.
    pub absorbed_count: usize,
    /// Their total circulation (m^2/s).
    pub absorbed_circulation: f64,
}

impl PanelMethod {
    /// The committed state, as plain data.
    pub fn state(&self) -> FluidState {
        FluidState {
            started: self.started,
            time: self.t_c,
            dt: self.dt_c,
            wake_x: self.wake.x.clone(),
            wake_y: self.wake.y.clone(),
            wake_gamma: self.wake.gamma.clone(),
            wake_u: self.wake_u.clone(),
            wake_v: self.wake_v.clone(),
            wake_u_old: self.wake_u_old.clone(),
            wake_v_old: self.wake_v_old.clone(),
            wake_old_count: self.n_old,
            mu1: self.mu1.clone(),
            mu2: self.mu2.clone(),
            history: self.history,
            trailing_edge: self.te_c,
            shed: self.shed_c,
            bound_x: self.bound_x.clone(),
            bound_y: self.bound_y.clone(),
            bound_gamma: self.bound_g.clone(),
            have_inverse: self.have_inverse,
            inverse: self.inv_c.as_slice().to_vec(),
            newton_fallbacks: self.stats.newton_fallbacks,
            far_removed_count: self.far.removed_count(),
            far_removed_circulation: self.far.removed_circulation(),
            reflections: self.reflections,
            absorbed_count: self.absorbed_total.0,
            absorbed_circulation: self.absorbed_total.1,
        }
    }

    /// Puts back what [`PanelMethod::state`] gave, bit for bit; the next solve starts as it would have in the
    /// run that was saved. Refuses arrays that do not fit the body or the wake capacity. Allocates nothing
    /// within the wake capacity. On an error the panel method is in an unspecified state and must be dropped.
    pub fn set_state(&mut self, s: FluidState) -> Result<(), FluidError> {
        let cap = self.capacity;
        let m = s.wake_x.len();
        for (field, values) in [
            ("fluid.wake_y", &s.wake_y),
            ("fluid.wake_gamma", &s.wake_gamma),
            ("fluid.wake_u", &s.wake_u),
            ("fluid.wake_v", &s.wake_v),
        ] {
            if values.len() != m {
                let (found, expected) = (values.len(), m);
                return Err(StateMismatch::Length { field, found, expected }.into());
            }
        }
        copy_at_most("fluid.wake_x", &mut self.wake.x, &s.wake_x, cap)?;
        copy_at_most("fluid.wake_y", &mut self.wake.y, &s.wake_y, cap)?;
        copy_at_most("fluid.wake_gamma", &mut self.wake.gamma, &s.wake_gamma, cap)?;
        copy_at_most("fluid.wake_u", &mut self.wake_u, &s.wake_u, cap)?;
        copy_at_most("fluid.wake_v", &mut self.wake_v, &s.wake_v, cap)?;
        copy_at_most("fluid.wake_u_old", &mut self.wake_u_old, &s.wake_u_old, cap)?;
        copy_at_most("fluid.wake_v_old", &mut self.wake_v_old, &s.wake_v_old, cap)?;
        let old_max = m.min(self.wake_u_old.len()).min(self.wake_v_old.len());
        self.n_old = at_most("fluid.wake_old_count", s.wake_old_count, old_max)?;
        copy_exact("fluid.mu1", &mut self.mu1, &s.mu1)?;
        copy_exact("fluid.mu2", &mut self.mu2, &s.mu2)?;
        self.history = at_most("fluid.history", s.history, 2)?;
        copy_exact("fluid.bound_x", &mut self.bound_x, &s.bound_x)?;
        copy_exact("fluid.bound_y", &mut self.bound_y, &s.bound_y)?;
        copy_exact("fluid.bound_gamma", &mut self.bound_g, &s.bound_gamma)?;
        copy_exact("fluid.inverse", self.inv_c.as_mut_slice(), &s.inverse)?;
        self.started = s.started;
        self.t_c = s.time;
        self.dt_c = s.dt;
        self.te_c = s.trailing_edge;
        self.shed_c = s.shed;
        self.have_inverse = s.have_inverse;
        self.stats.newton_fallbacks = s.newton_fallbacks;
        self.far.set_removed(s.far_removed_count, s.far_removed_circulation);
        self.reflections = s.reflections;
        self.absorbed_total = (s.absorbed_count, s.absorbed_circulation);
        // The frozen mask is a function of the wake and the committed body.
        self.far.flag_frozen(&self.wake, &self.bound_x, &self.bound_y);
        self.trial.clear();
        self.trial_key = None;
        self.solved = None;
        Ok(())
    }
}

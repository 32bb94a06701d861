//! The beam's parameters: geometry, material, Bossak and Newton settings, their validation, and the lumped
//! mass they imply.

use super::element::ElementProps;
use super::{BeamError, DEFAULT_ROTARY_INERTIA};
use nalgebra::DVector;

/// Physical and numerical parameters of a beam (SI units).
#[derive(Debug, Clone, PartialEq)]
pub struct BeamParams {
    /// Length L (m).
    pub length: f64,
    /// Mass per unit length m (kg/m).
    pub mass_per_length: f64,
    /// Bending stiffness EI (N m^2).
    pub bending_stiffness: f64,
    /// Kelvin–Voigt coefficient eta (s).
    pub damping: f64,
    /// Number of elements N (nodes N + 1).
    pub elements: usize,
    /// Axial penalty stiffness EA (N).
    pub axial_stiffness: f64,
    /// Rotary inertia factor c: J = c m L_e^3 lumped at each element end (dimensionless).
    pub rotary_inertia: f64,
    /// Bossak alpha_B, in [-1/3, 0].
    pub bossak_alpha: f64,
    /// Newton tolerance on the scaled residual (dimensionless, see [`StepReport::residual`]).
    ///
    /// [`StepReport::residual`]: super::StepReport::residual
    pub newton_tolerance: f64,
    /// Newton iteration limit per step.
    pub newton_max_iterations: usize,
}

impl BeamParams {
    /// The structural and numerical parameters of a case.
    pub fn from_case(case: &crate::Case) -> BeamParams {
        let s = &case.structure;
        BeamParams {
            length: s.length,
            mass_per_length: s.mass_per_length,
            bending_stiffness: s.bending_stiffness,
            damping: s.damping,
            elements: s.elements,
            axial_stiffness: s.axial_stiffness,
            rotary_inertia: DEFAULT_ROTARY_INERTIA,
            bossak_alpha: case.numerics.bossak_alpha,
            newton_tolerance: case.numerics.newton_tolerance,
            newton_max_iterations: case.numerics.newton_max_iterations,
        }
    }

    /// Number of nodes N + 1.
    pub fn nodes(&self) -> usize {
        self.elements + 1
    }

    /// Element length L / N (m).
    pub fn element_length(&self) -> f64 {
        self.length / self.elements as f64
    }

    /// Checks the ranges (the same rules as the case file).
    pub fn validate(&self) -> Result<(), BeamError> {
        let check = |name: &'static str, value: f64, ok: bool, rule: &'static str| {
            if ok {
                Ok(())
            } else {
                Err(BeamError::InvalidParameter { name, value, rule })
            }
        };
        let pos = |name, value: f64| check(name, value, value.is_finite() && value > 0.0, "must be > 0");
        let nonneg = |name, value: f64| check(name, value, value.is_finite() && value >= 0.0, "must be >= 0");
        pos("length", self.length)?;
        pos("mass_per_length", self.mass_per_length)?;
        pos("bending_stiffness", self.bending_stiffness)?;
        pos("axial_stiffness", self.axial_stiffness)?;
        pos("newton_tolerance", self.newton_tolerance)?;
        nonneg("damping", self.damping)?;
        nonneg("rotary_inertia", self.rotary_inertia)?;
        if self.elements < 2 {
            return Err(BeamError::InvalidParameter {
                name: "elements",
                value: self.elements as f64,
                rule: "must be >= 2",
            });
        }
        if self.newton_max_iterations < 1 {
            return Err(BeamError::InvalidParameter {
                name: "newton_max_iterations",
                value: 0.0,
                rule: "must be >= 1",
            });
        }
        if !(-1.0 / 3.0..=0.0).contains(&self.bossak_alpha) {
            return Err(BeamError::InvalidParameter {
                name: "bossak_alpha",
                value: self.bossak_alpha,
                rule: "must be in [-1/3, 0]",
            });
        }
        Ok(())
    }

    pub(crate) fn element_props(&self) -> ElementProps {
        ElementProps {
            l0: self.element_length(),
            ea: self.axial_stiffness,
            ei: self.bending_stiffness,
            eta: self.damping,
        }
    }

    /// The diagonal of the lumped mass matrix, 3(N+1) entries in DOF order (kg/m for translations,
    /// kg m for rotations).
    pub fn lumped_mass(&self) -> DVector<f64> {
        let n = self.nodes();
        let le = self.element_length();
        let me = self.mass_per_length * le;
        let je = self.rotary_inertia * self.mass_per_length * le.powi(3);
        let mut m = DVector::zeros(3 * n);
        for e in 0..self.elements {
            for node in [e, e + 1] {
                m[3 * node] += 0.5 * me;
                m[3 * node + 1] += 0.5 * me;
                m[3 * node + 2] += je;
            }
        }
        m
    }
}

//! Modal analysis of the beam linearised about the straight state at rest:
//! K phi = omega^2 (M + M_extra) phi, with M the lumped mass and M_extra an optional translational mass (the
//! fluid added mass), for a free-free beam (the swimmer) or one clamped at the head (the heave rig, whose
//! node 0 has x, y and theta held: [`Support::ClampedHead`]).
//!
//! With massless rotations (`rotary_inertia = 0`) the rotational DOFs are condensed statically,
//! K* = K_tt - K_tr K_rr^-1 K_rt, which is exact for the lumped model, and the translational problem is
//! reduced to standard form by the Cholesky factor of the (positive definite) translational mass; with the
//! default lumping (rotary inertia [`super::DEFAULT_ROTARY_INERTIA`]) every DOF keeps its mass and the whole
//! diagonal mass matrix is factored the same way. The three
//! rigid-body modes of the free beam are dropped (a clamped beam has none); the remaining modes are classified
//! as bending or axial by where their strain energy sits (the axial ones come from the in-extensibility
//! penalty), and as rotary when their kinetic energy is mostly in the lumped rotary inertia (high-frequency
//! modes of the discretisation).

use super::{BeamError, BeamParams, BeamState, stiffness_matrix};
use nalgebra::{DMatrix, DVector, SymmetricEigen};

/// What deforms in a mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModeKind {
    /// Mostly bending strain energy: the physical modes of an in-extensible beam.
    Bending,
    /// Mostly axial strain energy: a mode of the penalty stiffness EA.
    Axial,
    /// Mostly rotational kinetic energy: a mode of the lumped rotary inertia, not of the continuum.
    Rotary,
}

/// One flexible mode.
#[derive(Debug, Clone, PartialEq)]
pub struct Mode {
    /// Natural frequency (Hz).
    pub frequency_hz: f64,
    /// Bending or axial.
    pub kind: ModeKind,
    /// Mode shape over all 3(N+1) DOFs, mass-normalised.
    pub shape: DVector<f64>,
}

/// How the beam is held.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Support {
    /// Both ends free (the swimmer): three rigid-body modes, dropped.
    #[default]
    Free,
    /// Node 0 (the head) held in x, y and theta, the tail free (the heave rig's boundary condition: a
    /// cantilever). No rigid-body mode.
    ClampedHead,
}

/// All flexible modes of the straight free-free beam, ascending in frequency. `extra_mass` is a
/// 2(N+1) x 2(N+1) symmetric positive semi-definite translational mass (kg/m) ordered (x0, y0, x1, y1, ...).
pub fn modal_analysis(params: &BeamParams, extra_mass: Option<&DMatrix<f64>>) -> Result<Vec<Mode>, BeamError> {
    modal_analysis_supported(params, extra_mass, Support::Free)
}

/// All flexible modes of the straight beam held as `support` says, ascending in frequency. `extra_mass` is as
/// in [`modal_analysis`] (over all nodes; the rows and columns of a clamped node are ignored). Mode shapes
/// are zero at clamped DOFs.
pub fn modal_analysis_supported(
    params: &BeamParams,
    extra_mass: Option<&DMatrix<f64>>,
    support: Support,
) -> Result<Vec<Mode>, BeamError> {
    params.validate()?;
    let nn = params.nodes();
    let nt = 2 * nn;
    if let Some(m) = extra_mass
        && (m.nrows() != nt || m.ncols() != nt)
    {
        return Err(BeamError::WrongLength {
            what: "extra_mass (rows x cols)",
            expected: nt,
            got: if m.nrows() != nt { m.nrows() } else { m.ncols() },
        });
    }
    let k = stiffness_matrix(params, &BeamState::straight(params).q);
    let mdiag = &params.lumped_mass();
    let fixed_nodes = match support {
        Support::Free => 0,
        Support::ClampedHead => 1,
    };
    // Retained DOFs: translations as (index into the 2(N+1) extra mass, full DOF), rotations as full DOFs.
    let trans: Vec<(usize, usize)> = (2 * fixed_nodes..nt).map(|i| (i, 3 * (i / 2) + i % 2)).collect();
    let rots: Vec<usize> = (fixed_nodes..nn).map(|i| 3 * i + 2).collect();
    let (ntr, nr) = (trans.len(), rots.len());
    let massless_rotations = rots.iter().any(|&d| mdiag[d] == 0.0);

    // Generalised problem in the retained DOFs: all of them, or the translations after condensation.
    let (kr, mr, recover): (DMatrix<f64>, DMatrix<f64>, Option<DMatrix<f64>>) = if massless_rotations {
        let ktt = DMatrix::from_fn(ntr, ntr, |i, j| k[(trans[i].1, trans[j].1)]);
        let ktr = DMatrix::from_fn(ntr, nr, |i, j| k[(trans[i].1, rots[j])]);
        let krr = DMatrix::from_fn(nr, nr, |i, j| k[(rots[i], rots[j])]);
        let chol = krr.cholesky().ok_or(BeamError::SingularMatrix { dof: 2 })?;
        // phi_r = -K_rr^-1 K_rt phi_t
        let g = -chol.solve(&ktr.transpose());
        let ks = &ktt + &ktr * &g;
        let mut mt = DMatrix::from_fn(ntr, ntr, |i, j| if i == j { mdiag[trans[i].1] } else { 0.0 });
        if let Some(m) = extra_mass {
            mt += DMatrix::from_fn(ntr, ntr, |i, j| m[(trans[i].0, trans[j].0)]);
        }
        (ks, mt, Some(g))
    } else {
        let mut dofs: Vec<usize> = trans.iter().map(|t| t.1).chain(rots.iter().copied()).collect();
        dofs.sort_unstable();
        let kk = DMatrix::from_fn(dofs.len(), dofs.len(), |i, j| k[(dofs[i], dofs[j])]);
        let mut m = DMatrix::from_fn(dofs.len(), dofs.len(), |i, j| if i == j { mdiag[dofs[i]] } else { 0.0 });
        if let Some(x) = extra_mass {
            let pos = |d: usize| dofs.binary_search(&d).expect("retained translation");
            for &(ei, di) in &trans {
                for &(ej, dj) in &trans {
                    m[(pos(di), pos(dj))] += x[(ei, ej)];
                }
            }
        }
        (kk, m, None)
    };
    let ks = 0.5 * (&kr + kr.transpose());
    let ms = 0.5 * (&mr + mr.transpose());
    let chol = ms.cholesky().ok_or(BeamError::SingularMatrix { dof: 0 })?;
    let l = chol.l();
    // A = L^-1 K L^-T
    let linv_k = l
        .solve_lower_triangular(&ks)
        .ok_or(BeamError::SingularMatrix { dof: 0 })?;
    let a = l
        .solve_lower_triangular(&linv_k.transpose())
        .ok_or(BeamError::SingularMatrix { dof: 0 })?;
    let a = 0.5 * (&a + a.transpose());
    let eig = SymmetricEigen::new(a);
    let mut order: Vec<usize> = (0..eig.eigenvalues.len()).collect();
    order.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
    // The free beam has exactly three rigid-body modes (two translations, one rotation).
    let rigid = match support {
        Support::Free => 3,
        Support::ClampedHead => 0,
    };

    let lt = l.transpose();
    let props = params.element_props();
    let mut modes = Vec::new();
    for &idx in order.iter().skip(rigid) {
        let w2 = eig.eigenvalues[idx].max(0.0);
        let y = eig.eigenvectors.column(idx).into_owned();
        let phi_r = lt
            .solve_upper_triangular(&y)
            .ok_or(BeamError::SingularMatrix { dof: 0 })?;
        let mut shape = DVector::zeros(3 * nn);
        match &recover {
            Some(g) => {
                let rot = g * &phi_r;
                for (i, t) in trans.iter().enumerate() {
                    shape[t.1] = phi_r[i];
                }
                for (i, &d) in rots.iter().enumerate() {
                    shape[d] = rot[i];
                }
            }
            None => {
                let mut dofs: Vec<usize> = trans.iter().map(|t| t.1).chain(rots.iter().copied()).collect();
                dofs.sort_unstable();
                for (i, &d) in dofs.iter().enumerate() {
                    shape[d] = phi_r[i];
                }
            }
        }
        let total = 0.5 * shape.dot(&(&k * &shape));
        let axial: f64 = (0..params.elements)
            .map(|e| {
                let du = shape[3 * e + 3] - shape[3 * e];
                0.5 * props.ea / props.l0 * du * du
            })
            .sum();
        let rotary: f64 = (0..nn)
            .map(|i| mdiag[3 * i + 2] * shape[3 * i + 2] * shape[3 * i + 2])
            .sum();
        let kinetic: f64 = (0..3 * nn).map(|i| mdiag[i] * shape[i] * shape[i]).sum::<f64>()
            + extra_mass.map_or(0.0, |m| {
                let st = DVector::from_fn(nt, |i, _| shape[3 * (i / 2) + i % 2]);
                st.dot(&(m * &st))
            });
        let kind = if rotary > 0.5 * kinetic {
            ModeKind::Rotary
        } else if axial > 0.5 * total {
            ModeKind::Axial
        } else {
            ModeKind::Bending
        };
        modes.push(Mode {
            frequency_hz: w2.sqrt() / (2.0 * std::f64::consts::PI),
            kind,
            shape,
        });
    }
    Ok(modes)
}

/// Natural frequencies (Hz, ascending) of the flexible bending modes of the straight free-free beam, with an
/// optional extra translational mass (see [`modal_analysis`]). Rigid-body, axial (penalty) and rotary
/// (lumped rotary inertia) modes are dropped.
pub fn natural_frequencies(params: &BeamParams, extra_mass: Option<&DMatrix<f64>>) -> Result<Vec<f64>, BeamError> {
    natural_frequencies_supported(params, extra_mass, Support::Free)
}

/// Natural frequencies (Hz, ascending) of the flexible bending modes of the straight beam held as `support`
/// says (see [`modal_analysis_supported`]).
pub fn natural_frequencies_supported(
    params: &BeamParams,
    extra_mass: Option<&DMatrix<f64>>,
    support: Support,
) -> Result<Vec<f64>, BeamError> {
    Ok(modal_analysis_supported(params, extra_mass, support)?
        .into_iter()
        .filter(|m| m.kind == ModeKind::Bending)
        .map(|m| m.frequency_hz)
        .collect())
}

//! Exact Coulomb friction on one coordinate of a plant written as `M(q) q'' = F(q, q', u)`: the switched
//! system of [`crate::plant::switched_coulomb_step`] for any mass-matrix plant.
//!
//! With the friction `F_c sgn(q_j')` on coordinate j (a generalized force, subtracted from `F_j`):
//! - **sliding** with sign s: `M q'' = F - F_c s e_j`;
//! - **stuck** (`q_j' = 0`, `q_j'' = 0`): the other coordinates move under the constraint, `q''` from `M q'' = F`
//!   with row j replaced by `q_j'' = 0`, and the friction that holds coordinate j is `R = F_j - (M q'')_j`
//!   from row j (stuck while `|R| <= F_c`).
//!
//! A first-order plant (`z' = f(z, u)`) has no generalized coordinate for the friction to act on and is
//! refused. `friction_model = "sampled"` keeps `sgn(q_j')` in the vector field at the RK4 stages (the
//! comparison mode, and what the design's jets see: its derivative is 0).

use crate::error::{EquationsError, InputError};
use std::cell::RefCell;

use super::equations::{CoordinateCoulomb, EquationsPlant, solve_in_place};
use super::smooth_plant::Workspace;
use crate::error::{Error, Result};
use crate::plant::{CoulombContact, CoulombState, FrictionModel, switched_coulomb_step};

impl EquationsPlant {
    /// This plant with Coulomb friction `level sgn(q')` on `coordinate` (a name of the mass-matrix form's
    /// coordinates), integrated as `model` says: the switched system ([`FrictionModel::Switched`], every
    /// stick/slip located within the step) or sgn at the RK4 stages ([`FrictionModel::Sampled`]). For the true
    /// plant: the design's nominal model has none.
    ///
    /// # Errors
    /// [`Error::InvalidEquations`](crate::EquationsError::InvalidEquations) (key `coulomb_friction`) for a first-order plant or a name that is not a
    /// coordinate; [`Error::InvalidParameter`](crate::InputError::InvalidParameter) for a level that is not finite and > 0.
    pub fn with_coulomb_friction(mut self, coordinate: &str, level: f64, model: FrictionModel) -> Result<Self> {
        let Some(nq) = self.coordinate_count() else {
            return Err(Error::Equations(EquationsError::InvalidEquations {
                key: "coulomb_friction".into(),
                message: "needs the mass-matrix form (coordinates, velocities, mass_matrix, forces): a first-order \
                          plant has no generalized coordinate for the friction to act on"
                    .into(),
            }));
        };
        let names = &self.names()[..nq];
        let Some(index) = names.iter().position(|n| n == coordinate) else {
            return Err(Error::Equations(EquationsError::InvalidEquations {
                key: "coulomb_friction".into(),
                message: format!("{coordinate:?} is not a coordinate (the coordinates: {})", names.join(", ")),
            }));
        };
        if !(level.is_finite() && level > 0.0) {
            return Err(Error::Input(InputError::InvalidParameter {
                name: "coulomb_friction level",
                value: level,
                requirement: "must be finite and > 0",
            }));
        }
        self.coulomb = Some(CoordinateCoulomb { coordinate: index, level, switched: model == FrictionModel::Switched });
        Ok(self)
    }

    /// The friction of [`EquationsPlant::with_coulomb_friction`]: its coordinate's name and level.
    pub fn coulomb_friction(&self) -> Option<(&str, f64)> {
        self.coulomb.map(|c| (self.names()[c.coordinate].as_str(), c.level))
    }

    /// One switched step (the event hook of [`crate::system::SmoothPlant::switched_step`]); false without exact
    /// Coulomb friction.
    pub(super) fn coulomb_step(
        &self,
        t_s: f64,
        z: &mut [f64],
        u: &[f64],
        step_s: f64,
        contact: &mut CoulombState,
        workspace: &mut Workspace<f64>,
    ) -> bool {
        let (Some(c), Some(nq)) = (self.coulomb, self.coordinate_count()) else { return false };
        if !c.switched {
            return false;
        }
        let ws = RefCell::new(std::mem::take(workspace));
        let plant = Contact { plant: self, friction: c, nq, ws };
        switched_coulomb_step(&plant, t_s, z, u, step_s, contact);
        *workspace = plant.ws.into_inner();
        true
    }
}

/// An [`EquationsPlant`] with its friction, as the switched system sees it (the simulation's workspace
/// borrowed for the step).
struct Contact<'a> {
    plant: &'a EquationsPlant,
    friction: CoordinateCoulomb,
    nq: usize,
    ws: RefCell<Workspace<f64>>,
}

impl Contact<'_> {
    /// The forces with the disturbance (`ws.values[nq^2 ..][.. nq]`) over the mass matrix (`[.. nq^2]`).
    fn evaluate(&self, t_s: f64, z: &[f64], u: &[f64], ws: &mut Workspace<f64>) -> Result<()> {
        self.plant.evaluate(t_s, z, u, ws)?;
        let nq = self.nq;
        if self.plant.has_disturbance() {
            let rest = &mut ws.values[nq * nq..];
            for i in 0..nq {
                let d = rest[nq + i];
                rest[i] += d;
            }
        }
        Ok(())
    }

    /// While stuck: `q''` (with `q_j'' = 0`) into `ws.variables`-free scratch `qdd`, and the holding force R.
    fn stuck(&self, t_s: f64, z: &[f64], u: &[f64], qdd: &mut [f64]) -> Result<f64> {
        let (nq, j) = (self.nq, self.friction.coordinate);
        let mut ws = self.ws.borrow_mut();
        self.evaluate(t_s, z, u, &mut ws)?;
        let (m, rest) = ws.values.split_at_mut(nq * nq);
        let row: Vec<f64> = m[j * nq..(j + 1) * nq].to_vec();
        let f_j = rest[j];
        // Row j becomes q_j'' = 0.
        for (k, v) in m[j * nq..(j + 1) * nq].iter_mut().enumerate() {
            *v = if k == j { 1.0 } else { 0.0 };
        }
        rest[j] = 0.0;
        solve_in_place(m, &mut rest[..nq], nq, t_s)?;
        qdd.copy_from_slice(&rest[..nq]);
        Ok(f_j - row.iter().zip(qdd.iter()).map(|(a, b)| a * b).sum::<f64>())
    }
}

impl CoulombContact for Contact<'_> {
    fn velocity_index(&self) -> usize {
        self.nq + self.friction.coordinate
    }

    fn coulomb_level_n(&self) -> f64 {
        self.friction.level
    }

    fn sliding_derivative(&self, t_s: f64, z: &[f64], u: &[f64], sign: f64, dz: &mut [f64]) {
        let nq = self.nq;
        let mut ws = self.ws.borrow_mut();
        let result = self.evaluate(t_s, z, u, &mut ws).and_then(|()| {
            let (m, rest) = ws.values.split_at_mut(nq * nq);
            rest[self.friction.coordinate] -= self.friction.level * sign;
            solve_in_place(m, &mut rest[..nq], nq, t_s)?;
            dz[..nq].copy_from_slice(&z[nq..2 * nq]);
            dz[nq..2 * nq].copy_from_slice(&rest[..nq]);
            Ok(())
        });
        if result.is_err() {
            // A singular mass matrix or a non-finite entry: the state becomes NaN, which the closed loop
            // reports (non-finite state) at the next sample.
            dz.fill(f64::NAN);
        }
    }

    fn stuck_derivative(&self, t_s: f64, z: &[f64], u: &[f64], dz: &mut [f64]) {
        let nq = self.nq;
        let (velocities, accelerations) = dz.split_at_mut(nq);
        velocities.copy_from_slice(&z[nq..2 * nq]);
        velocities[self.friction.coordinate] = 0.0;
        if self.stuck(t_s, z, u, &mut accelerations[..nq]).is_err() {
            dz.fill(f64::NAN);
        }
    }

    fn holding_force_n(&self, t_s: f64, z: &[f64], u: &[f64]) -> f64 {
        let mut qdd = vec![0.0; self.nq];
        self.stuck(t_s, z, u, &mut qdd).unwrap_or(f64::NAN)
    }
}

//! The plant kinds a configuration can name, as ONE plant type and ONE model type of the general path:
//! every command runs `GeneralExperiment<TruePlant, NominalModel>`, whatever the kind. A new kind is a
//! variant here (an implementation of [`SmoothPlant`] in the library), never a fork in the commands.

use nmp_ilc::scalar::Scalar;
use nmp_ilc::{
    CartPole, CartPoleModel, CoulombState, EquationsPlant, Error, PeriodicReference, SmoothPlant, Workspace,
};
use num_complex::Complex64;

/// The true (simulated) plant of a setup.
#[derive(Debug, Clone)]
pub enum TruePlant {
    /// The cart-pole of eq. (2) with its disturbance and friction (the paper's presets).
    CartPole(CartPole),
    /// A plant from its equations (`[plant] model = "equations"`; boxed: it is large).
    Equations(Box<EquationsPlant>),
}

/// The nominal model the controller is designed on.
#[derive(Debug, Clone)]
pub enum NominalModel {
    /// The nominal cart-pole in the paper's coordinates (feedback (15), inversion (21), inverse (18)).
    CartPole(Box<CartPoleModel>),
    /// A model from its equations.
    Equations(Box<EquationsPlant>),
}

/// Implements [`SmoothPlant`] for an enum by passing every item to the variant's.
macro_rules! one_of {
    ($name:ident { $($variant:ident),* }) => {
        impl SmoothPlant for $name {
            fn state_dim(&self) -> usize {
                match self { $(Self::$variant(p) => p.state_dim(),)* }
            }
            fn state_names(&self) -> Vec<String> {
                match self { $(Self::$variant(p) => p.state_names(),)* }
            }
            fn input_dim(&self) -> usize {
                match self { $(Self::$variant(p) => p.input_dim(),)* }
            }
            fn output_dim(&self) -> usize {
                match self { $(Self::$variant(p) => p.output_dim(),)* }
            }
            fn input_names(&self) -> Vec<String> {
                match self { $(Self::$variant(p) => p.input_names(),)* }
            }
            fn output_names(&self) -> Vec<String> {
                match self { $(Self::$variant(p) => p.output_names(),)* }
            }
            #[inline(always)]
            fn vector_field<S: Scalar>(
                &self,
                t_s: f64,
                z: &[S],
                u: &[S],
                dz: &mut [S],
                workspace: &mut Workspace<S>,
            ) -> nmp_ilc::Result<()> {
                match self { $(Self::$variant(p) => p.vector_field(t_s, z, u, dz, workspace),)* }
            }
            #[inline(always)]
            fn tracked_output<S: Scalar>(&self, index: usize, z: &[S], workspace: &mut Workspace<S>) -> S {
                match self { $(Self::$variant(p) => p.tracked_output(index, z, workspace),)* }
            }
            #[inline(always)]
            fn excursion(&self, z: &[f64], workspace: &mut Workspace<f64>) -> f64 {
                match self { $(Self::$variant(p) => p.excursion(z, workspace),)* }
            }
            fn excursion_name(&self) -> String {
                match self { $(Self::$variant(p) => p.excursion_name(),)* }
            }
            fn non_finite_entry(&self, t_s: f64, z: &[f64], u: &[f64]) -> Option<Error> {
                match self { $(Self::$variant(p) => p.non_finite_entry(t_s, z, u),)* }
            }
            #[inline(always)]
            fn rate_pairs(&self) -> &[(usize, usize)] {
                match self { $(Self::$variant(p) => p.rate_pairs(),)* }
            }
            #[inline(always)]
            fn switched_step(
                &self,
                t_s: f64,
                z: &mut [f64],
                u: &[f64],
                step_s: f64,
                contact: &mut CoulombState,
                workspace: &mut Workspace<f64>,
            ) -> bool {
                match self { $(Self::$variant(p) => p.switched_step(t_s, z, u, step_s, contact, workspace),)* }
            }
            fn periodic_model_inverse(
                &self,
                equilibrium_state: &[f64],
                output_poles: &[Vec<Complex64>],
                rho: f64,
                reference: &PeriodicReference,
                step_s: f64,
            ) -> Option<nmp_ilc::Result<Vec<f64>>> {
                match self {
                    $(Self::$variant(p) => p.periodic_model_inverse(equilibrium_state, output_poles, rho, reference, step_s),)*
                }
            }
            #[inline(always)]
            fn has_feedback_coordinates(&self) -> bool {
                match self { $(Self::$variant(p) => p.has_feedback_coordinates(),)* }
            }
            #[inline(always)]
            fn feedback_coordinates<S: Scalar>(&self, z: &[S], z_eq: &[f64], out: &mut [S]) {
                match self { $(Self::$variant(p) => p.feedback_coordinates(z, z_eq, out),)* }
            }
        }
    };
}

one_of!(TruePlant { CartPole, Equations });
one_of!(NominalModel { CartPole, Equations });

impl From<CartPole> for TruePlant {
    fn from(plant: CartPole) -> Self {
        Self::CartPole(plant)
    }
}

impl From<EquationsPlant> for TruePlant {
    fn from(plant: EquationsPlant) -> Self {
        Self::Equations(Box::new(plant))
    }
}

impl From<CartPoleModel> for NominalModel {
    fn from(model: CartPoleModel) -> Self {
        Self::CartPole(Box::new(model))
    }
}

impl From<EquationsPlant> for NominalModel {
    fn from(model: EquationsPlant) -> Self {
        Self::Equations(Box::new(model))
    }
}

/// The experiment of any kind, as one type (for what keeps it, such as a campaign's case or `analyze`).
pub type Experiment = nmp_ilc::GeneralExperiment<TruePlant, NominalModel>;

/// Work done on a setup's experiment with its plant and model of their own types (`CartPole` and
/// `CartPoleModel`, or `EquationsPlant`): [`crate::config::Setup::with_experiment`] builds the experiment once
/// and calls [`ExperimentTask::run`], so the simulation is compiled for the kind (no dispatch on the kind in
/// the vector field) and no command forks on it.
pub trait ExperimentTask {
    /// What the task gives.
    type Output;

    /// Does the task on `experiment`.
    ///
    /// # Errors
    /// The task's.
    fn run<P, M>(self, experiment: nmp_ilc::GeneralExperiment<P, M>) -> crate::error::Result<Self::Output>
    where
        P: SmoothPlant + Into<TruePlant> + 'static,
        M: SmoothPlant + Into<NominalModel> + 'static;
}

/// Does `task` on an experiment of the one type with its plant and model taken back to their own types (the
/// simulation compiled for the kind, as [`crate::config::Setup::with_experiment`] does from a setup).
///
/// # Errors
/// The task's.
pub fn on_own_types<T: ExperimentTask>(experiment: Experiment, task: T) -> crate::error::Result<T::Output> {
    let (plant, model, rest) = split(experiment);
    match (plant, model) {
        (TruePlant::CartPole(p), NominalModel::CartPole(m)) => task.run(join(rest, p, *m)),
        (TruePlant::Equations(p), NominalModel::Equations(m)) => task.run(join(rest, *p, *m)),
        (p, m) => task.run(join(rest, p, m)),
    }
}

/// The task that gives the experiment as the one type [`Experiment`].
#[derive(Debug, Clone, Copy)]
pub struct AsOneType;

impl ExperimentTask for AsOneType {
    type Output = Experiment;

    fn run<P, M>(self, experiment: nmp_ilc::GeneralExperiment<P, M>) -> crate::error::Result<Experiment>
    where
        P: SmoothPlant + Into<TruePlant> + 'static,
        M: SmoothPlant + Into<NominalModel> + 'static,
    {
        let (plant, model, rest) = split(experiment);
        Ok(join(rest, plant.into(), model.into()))
    }
}

/// `experiment` taken apart: its plant, its model and the rest (the settings).
fn split<P, M>(experiment: nmp_ilc::GeneralExperiment<P, M>) -> (P, M, nmp_ilc::GeneralExperiment<(), ()>) {
    let (rest, plant, model) = experiment.replace_parts((), ());
    (plant, model, rest)
}

/// The settings `rest` with `plant` and `model`: the inverse of [`split`].
fn join<P, M>(rest: nmp_ilc::GeneralExperiment<(), ()>, plant: P, model: M) -> nmp_ilc::GeneralExperiment<P, M> {
    rest.replace_parts(plant, model).0
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The wrapped cart-pole is the cart-pole: the same vector field, output, names and feedback coordinates.
    #[test]
    fn the_wrapped_plants_are_their_variants() {
        let e = nmp_ilc::CartPoleExperiment::paper();
        let g = AsOneType.run(e.general().unwrap()).unwrap();
        let (plant, model) = (e.true_plant().unwrap(), nmp_ilc::CartPoleModel::new(e.model, 10.0).unwrap());
        let z = [0.1, -0.2, 0.3, 0.4];
        let (mut a, mut b) = ([0.0; 4], [0.0; 4]);
        let mut ws = Workspace::default();
        g.plant.vector_field(0.3, &z, &[0.7], &mut a, &mut ws).unwrap();
        plant.vector_field(0.3, &z, &[0.7], &mut b, &mut ws).unwrap();
        assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits));
        g.model.feedback_coordinates(&z, &[0.0; 4], &mut a);
        model.feedback_coordinates(&z, &[0.0; 4], &mut b);
        assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits));
        assert_eq!(g.model.state_names(), model.state_names());
        assert_eq!(g.model.rate_pairs(), model.rate_pairs());
        assert!(g.model.has_feedback_coordinates());
    }
}

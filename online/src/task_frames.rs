//! The online controller of a task-parameterised model (beyond the paper,
//! its section 5): the frames of the situation, known online (a partner
//! seen by motion capture), give every state's Gaussian in the base frame
//! ([`hsmm::TpGaussian::given`]); the retrieval plans from those, the
//! filter scores each observation in every frame (the density the model
//! was learned with).
use crate::fault::Sample;
use crate::{command_bound, OnlineController, OnlineError, OnlineOptions, OnlineStep};
use duration::DurationModel;
use gauss::{Frame, NbDeriv};
use hsmm::filter::ModelRef;
use hsmm::task_parameters::ProductScratch;
use hsmm::{Model, TpGaussian};
use trajectory::{Retriever, StateScratch};

/// An [`OnlineController`] of a [`TpGaussian`] model and the frames of its
/// situation, which [`Self::set_frames`] changes at any step.
///
/// [`Self::step`] takes the observation in the base frame (`E` values) and
/// projects it into the frames; [`Self::set_frames`] computes the product
/// Gaussians and the retrieval's whitened rows anew, in place, and the next
/// step re-plans from them. Neither allocates after the first step (for
/// `D <= 8`, as the plain controller's bounds), so frames can follow a
/// partner seen by motion capture every control period
/// ([`Frame::set`] moves a frame in place).
pub struct TpController<'m, D: DurationModel> {
    controller: OnlineController<'m, TpGaussian, D>,
    frames: Vec<Frame>,
    projected: Vec<f64>,
    /// The retriever the next frames are written into, then swapped in.
    spare: Retriever,
    product: ProductScratch,
    rows: StateScratch,
    mean: Vec<f64>,
    cov: Vec<f64>,
}

impl<'m, D: DurationModel + Clone> TpController<'m, D>
where
    D::Distribution: Clone,
{
    /// The controller of `model` in the situation `frames`; commands
    /// limited to the [`command_bound`] of its Gaussians there unless
    /// `options` set a limit.
    ///
    /// # Errors
    /// [`OnlineError::Hsmm`] for frames that are not the model's (their
    /// number or dimension) or whose product Gaussians are singular; those
    /// of [`Retriever::new`] and [`OnlineController::new`].
    pub fn from_model(
        model: &'m Model<TpGaussian, D>,
        frames: &[Frame],
        options: OnlineOptions,
    ) -> Result<Self, OnlineError> {
        Self::new(model.hsmm(), model.nb_deriv(), model.dt(), frames, options)
    }

    /// [`Self::from_model`] for a model borrowed or shared by an `Arc`,
    /// sampled with `nb_deriv` blocks `dt` seconds apart.
    ///
    /// # Errors
    /// As [`Self::from_model`].
    pub fn new(
        model: impl Into<ModelRef<'m, TpGaussian, D>>,
        nb_deriv: NbDeriv,
        dt: f64,
        frames: &[Frame],
        mut options: OnlineOptions,
    ) -> Result<Self, OnlineError> {
        let model = model.into();
        let nb_deriv = nb_deriv.get();
        let given = model.given_emissions(frames)?;
        let retriever = Retriever::new(&given, nb_deriv, dt)?;
        options.max_command = options
            .max_command
            .or_else(|| Some(command_bound(&given, nb_deriv, dt)));
        let p = frames.len();
        let (spare, rows) = (retriever.clone(), StateScratch::new(retriever.phi()));
        let controller = OnlineController::observing(model, retriever, options, p)?;
        let e = given[0].dim();
        Ok(TpController {
            controller,
            frames: frames.to_vec(),
            projected: vec![0.0; p * e],
            spare,
            product: ProductScratch::new(e),
            rows,
            mean: vec![0.0; e],
            cov: vec![0.0; e * e],
        })
    }

    /// The situation changed: plans from the next step on follow the
    /// product Gaussians of `frames`, and observations are seen from them.
    ///
    /// # Errors
    /// As [`Self::from_model`]; the controller is then unchanged.
    pub fn set_frames(&mut self, frames: &[Frame]) -> Result<(), OnlineError> {
        let model = self.controller.filter().model();
        for (i, g) in model.emissions().iter().enumerate() {
            g.given_into(frames, &mut self.mean, &mut self.cov, &mut self.product)?;
            self.spare
                .set_state(i, &self.mean, &self.cov, &mut self.rows)?;
        }
        self.controller.swap_retriever(&mut self.spare)?;
        for (f, new) in self.frames.iter_mut().zip(frames) {
            f.copy_from(new).map_err(hsmm::HsmmError::from)?;
        }
        Ok(())
    }

    /// This controller driving `plant` ([`OnlineController::with_plant`]).
    ///
    /// # Errors
    /// As [`OnlineController::with_plant`].
    pub fn with_plant(mut self, plant: lqr::LinearSystem) -> Result<Self, OnlineError> {
        self.controller = self.controller.with_plant(plant)?;
        Ok(self)
    }

    /// [`OnlineController::set_input_range`].
    ///
    /// # Errors
    /// As [`OnlineController::set_input_range`].
    pub fn set_input_range(&mut self, low: &[f64], high: &[f64]) -> Result<(), OnlineError> {
        self.controller.set_input_range(low, high)
    }

    /// [`OnlineController::set_fallback_input`].
    ///
    /// # Errors
    /// As [`OnlineController::set_fallback_input`].
    pub fn set_fallback_input(&mut self, input: &[f64]) -> Result<(), OnlineError> {
        self.controller.set_fallback_input(input)
    }

    /// The frames in use.
    pub fn frames(&self) -> &[Frame] {
        &self.frames
    }

    /// One control period ([`OnlineController::step`]) with an observation
    /// of the base frame (`E` values) or none.
    ///
    /// # Errors
    /// [`OnlineError::Dimension`] for an observation of another size; those
    /// of [`OnlineController::step`].
    pub fn step(
        &mut self,
        observation: Option<&[f64]>,
        input: &[f64],
        plant_state: &[f64],
    ) -> Result<OnlineStep<'_>, OnlineError> {
        let seen = match observation {
            Some(x) => {
                self.project(x)?;
                Some(&self.projected[..])
            }
            None => None,
        };
        self.controller.step(seen, input, plant_state)
    }

    /// One control period with faulty sensors
    /// ([`OnlineController::step_sensed`]), the observation of the base
    /// frame.
    ///
    /// # Errors
    /// As [`OnlineController::step_sensed`].
    pub fn step_sensed(
        &mut self,
        observation: Option<Sample<'_>>,
        input: Sample<'_>,
        plant_state: &[f64],
    ) -> Result<OnlineStep<'_>, OnlineError> {
        let seen = match observation {
            Some(Sample::Fresh(x)) => {
                self.project(x)?;
                Some(Sample::Fresh(&self.projected[..]))
            }
            Some(Sample::Stale(x)) => {
                self.project(x)?;
                Some(Sample::Stale(&self.projected[..]))
            }
            other => other,
        };
        self.controller.step_sensed(seen, input, plant_state)
    }

    /// The plain controller underneath (its plan, gains, state, goal).
    pub fn controller(&self) -> &OnlineController<'m, TpGaussian, D> {
        &self.controller
    }

    /// `x` seen from every frame into `self.projected` (values that are
    /// not finite stay so: the filter refuses them as it would in the base
    /// frame).
    fn project(&mut self, x: &[f64]) -> Result<(), OnlineError> {
        let e = self.projected.len() / self.frames.len();
        if x.len() != e {
            return Err(OnlineError::Dimension {
                step: self.controller.steps(),
                what: "observation",
                expected: e,
                found: x.len(),
            });
        }
        for (f, out) in self.frames.iter().zip(self.projected.chunks_mut(e)) {
            f.to_local(x, out).map_err(hsmm::HsmmError::from)?;
        }
        Ok(())
    }
}

"""Type stubs of the compiled module ``adhsmm._adhsmm`` (re-exported by ``adhsmm``).

Equation numbers are those of Rozo, Silverio, Calinon, Caldwell (2016).
Every array returned is float64 unless said otherwise; every error on bad
input is a ``ValueError`` carrying the CLI's one-line message.
"""

from os import PathLike
from typing import List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

ArrayLike = npt.ArrayLike
Float = npt.NDArray[np.float64]
Path = Union[str, PathLike]

class Model:
    """An ADHSMM as the model file ``adhsmm/1`` holds it: priors, transitions,
    Gaussian emissions over ``zeta = [x, dx, ddx]`` (eq. 12) and durations,
    lognormal or conditioned on an input u by GMR (eq. 5-9).

    A task-parameterised model (``fit(frames=P)``, beyond the paper) holds in
    each state one Gaussian per task frame, in that frame's coordinates; the
    frames of a situation map them into the base frame and multiply them
    into the state's Gaussian. Its functions that need those Gaussians
    (:meth:`reproduce`, :meth:`retrieve`, :meth:`lqr_gains`, :meth:`forward`
    with ``obs``) take ``frames``: an array of ``P (D + D^2)`` columns, for
    each frame ``j`` in turn its origin ``b_j`` (D values) then its matrix
    ``A_j`` row by row (D^2 values), so that a position ``x'`` of frame j is
    ``A_j x' + b_j`` in the base frame (each derivative block is mapped by
    ``A_j`` alone). One row (1-D, or 2-D of one row) holds the frames for
    the whole run; several rows are the frames of the steps, one each.
    :meth:`given` turns it into the plain model of one situation (for
    :class:`Filter` and :class:`OnlineController`)."""

    @property
    def num_states(self) -> int:
        """Number of states K."""
    @property
    def nb_deriv(self) -> int:
        """Derivative blocks per observation: 1 (x), 2 (x, dx) or 3 (x, dx, ddx); eq. (10)-(12)."""
    @property
    def dt(self) -> float:
        """Time step of the demonstrations (s)."""
    @property
    def input_dim(self) -> int:
        """Dimension of the duration input u (0: no input)."""
    @property
    def dim(self) -> int:
        """Position dimension D (of the base frame)."""
    @property
    def emission_dim(self) -> int:
        """Observation dimension E = D * nb_deriv (of the base frame, and of each frame's Gaussian)."""
    @property
    def num_frames(self) -> int:
        """Task frames P of a task-parameterised model (``fit(frames=P)``); 0 for a model without."""
    @property
    def prior(self) -> Float:
        """Initial state probabilities Pi, shape (K,), read-only."""
    @property
    def transition(self) -> Float:
        """Transition matrix a_{i,j}, shape (K, K), read-only (rows sum to 1, or are all 0 for a final state).
        For a model whose transitions read the input (``fit(transition_input_cols=...)``)
        it is their topology; the weights are ``to_json()``'s ``transition_input``."""
    @property
    def means(self) -> Float:
        """Emission means mu_i over [x, dx, ddx] (eq. 12), shape (K, E), read-only;
        for a task-parameterised model each frame's, in its coordinates, (K, P, E)."""
    @property
    def covariances(self) -> Float:
        """Emission covariances Sigma_i (eq. 12), shape (K, E, E), read-only;
        for a task-parameterised model each frame's, (K, P, E, E)."""
    def given(self, frames: ArrayLike) -> Model:
        """The plain model of a situation: each state's Gaussian the product of
        its frames' Gaussians mapped into the base frame by ``frames`` (one
        row, the layout of the class docstring); durations and transitions
        unchanged. For :class:`Filter`, :class:`OnlineController` and every
        function of a plain model."""
    @staticmethod
    def from_json(text: str) -> Model:
        """The model a model file's text holds: the inverse of :meth:`to_json`,
        validated as :func:`load` validates a file. Pickle and ``copy.deepcopy``
        go through it."""
    @staticmethod
    def from_arrays(
        prior: ArrayLike,
        transition: ArrayLike,
        means: ArrayLike,
        covariances: ArrayLike,
        durations: Union[ArrayLike, Sequence[dict]],
        nb_deriv: int,
        dt: float,
    ) -> Model:
        """A model from its parameters (learned elsewhere: pbdlib, hmmlearn),
        validated as a model file is, the message naming the field:
        ``prior`` (K,), ``transition`` (K, K), ``means`` (K, E),
        ``covariances`` (K, E, E), ``durations`` the model file's entries
        (:attr:`duration_models`) or a (K, 2) array of the lognormal
        ``(mu, var)`` of ``log d`` per state, and the sampling ``nb_deriv``
        (E = D * nb_deriv) and ``dt``."""
    @property
    def duration_models(self) -> List[dict]:
        """Every state's duration model as the model file writes it
        (``{"type": "lognormal", "mu", "var"}`` or ``{"type": "gmm",
        "input_dim", "weights", "means", "covs", ...}``)."""
    def __reduce__(self) -> Tuple[object, Tuple[str]]: ...
    @property
    def training(self) -> Optional[dict]:
        """How the model was trained: the model file's ``training`` record
        (``log_likelihood``, ``iterations``, ``converged``, ``parameters``,
        ``states_selection``, ...) as a dict; None for a model not fitted."""
    @property
    def states_selection(self) -> Optional[List[dict]]:
        """How ``fit(states="auto")`` chose K: one record per candidate, in the
        order tried (``states``, ``log_likelihood``, ``parameters``, ``bic``;
        ``error`` for one that could not be fitted); None where K was given."""
    def save(self, path: Path) -> None:
        """Writes the model file: the CLI's ``adhsmm/1`` file, byte for byte."""
    def to_json(self) -> str:
        """The model file's text."""
    def durations(self, u: Optional[ArrayLike] = None) -> Tuple[Float, Float, Float]:
        """Per state, given the input vector ``u`` (None for a model without input):
        the mean and variance of log d by GMR (eq. 5-9) and
        ``dmax = max(1, floor(exp(mu + 2 sqrt(var))))`` (a whole number, as float64);
        each of shape (K,). As ``adhsmm durations``."""
    def forward(
        self,
        obs: Optional[ArrayLike] = None,
        inputs: Optional[ArrayLike] = None,
        steps: Optional[int] = None,
        frames: Optional[ArrayLike] = None,
    ) -> Float:
        """The rescaled forward variable ``h_t = alpha_t / sum_k alpha_{t,k}`` of
        eq. (2)-(3), shape (T, K). ``obs``: (T, E) observations [x, dx, ddx]
        (None: every N = 1); ``inputs``: (T, input_dim), or one row (1-D or
        (1, input_dim)) held for every step. T = rows of obs, else of a
        several-row input, else ``steps``, as ``adhsmm forward``; a forward
        variable that vanishes raises :class:`VanishedError` (a ValueError)
        naming the step and carrying the rows computed before it. A
        task-parameterised model filters ``obs`` with the Gaussians of the
        situation ``frames`` (one row, as :meth:`given`); without ``obs`` it
        needs none."""
    def score(
        self,
        demos: Sequence[ArrayLike],
        input_cols: Optional[Sequence[int]] = None,
        prefix: bool = False,
    ) -> Score:
        """``adhsmm score``: the log-likelihood of demonstrations, each a 2-D
        array as :func:`fit` takes it (the columns ``input_cols`` are the
        input u, all others positions; velocities and accelerations by
        forward differences, so ``nb_deriv - 1`` fewer observations than
        rows): ``ln sum_i alpha_{T-1,i}`` of eq. (3), over the final states
        unless ``prefix`` (a task under way may stop in any state). The score
        of a model's own training data is its fit's log-likelihood. A
        demonstration whose forward variable vanishes scores ``-inf``, and
        its steps before the vanishing are scored as a prefix. For a
        task-parameterised model, the last ``P (D + D^2)`` columns of each
        demonstration are its frames at every step, as :func:`fit` reads them."""
    def decode(
        self,
        demo: ArrayLike,
        input_cols: Optional[Sequence[int]] = None,
        prefix: bool = False,
    ) -> Decoding:
        """``adhsmm decode``: one demonstration, read as :meth:`score` reads it:
        its most likely state sequence (explicit-duration Viterbi: states and
        segments) and the posterior of every state at every step
        (forward-backward). A complete demonstration (``prefix`` False) must
        end in a final state; one whose forward variable vanishes is decoded
        up to there as a prefix."""
    def reproduce(
        self,
        inputs: Optional[ArrayLike] = None,
        steps: Optional[int] = None,
        scale: float = 1.0,
        frames: Optional[ArrayLike] = None,
        *,
        start: Optional[ArrayLike] = None,
        end: Optional[ArrayLike] = None,
    ) -> Tuple[npt.NDArray[np.int64], Float, Float]:
        """``adhsmm reproduce``: the state sequence ``argmax_i h_{t,i}`` of eq. (3)
        without observations (ties to the lower index), run for ``steps``,
        else the rows of a several-row input, else to the task's natural end;
        then its trajectory as :meth:`retrieve`. Returns states (T,) int64,
        reference (T, E), covariance (T, D, D). A task-parameterised model
        needs ``frames``: one row reproduces the plain model of that
        situation (:meth:`given`); one row per step sets the length (a
        ``steps`` or several-row input must agree) and retrieves each step
        with its own frames. ``start`` and ``end`` (positions (D,), beyond
        the conventions; plain models) make the trajectory start and end
        there: each joins eq. (19) as a Gaussian belief of covariance 1e-6
        times its state's position covariance (``adhsmm reproduce --start
        --end``)."""
    def retrieve(
        self, states: ArrayLike, scale: float = 1.0, frames: Optional[ArrayLike] = None
    ) -> Tuple[Float, Float]:
        """The most likely trajectory of a state sequence (0-based, shape (T,)):
        ``x_hat = (Phi' W Phi)^-1 Phi' W mu_s`` (eq. 19) and its covariance
        ``scale * (Phi' W Phi)^-1`` (eq. 20). Returns the reference
        ``zeta_hat_t = [x, dx, ddx]`` (T, E), derivatives not defined at the
        end set to 0, and the position block ``Sigma^x_t`` (T, D, D). A
        task-parameterised model needs ``frames``: one row, or one per state."""
    def lqr_gains(
        self,
        states: ArrayLike,
        r: float,
        scale: float = 1.0,
        frames: Optional[ArrayLike] = None,
    ) -> Float:
        """Infinite-horizon LQR gains ``K_t = (R + B' P_t B)^-1 B' P_t A`` on the
        double integrator, ``Q_t = diag((Sigma^x_t)^-1, 0)``, ``R = r I``
        (eq. 21-22), tracking the retrieved trajectory; shape (T, D, 2D).
        The command is ``nu_t = K_t ([x_hat_t, dx_hat_t] - xi_t)``.
        ``frames`` as for :meth:`retrieve`."""

class Score:
    """The log-likelihood of demonstrations under a model (:meth:`Model.score`);
    ``float(score)`` is the total."""

    @property
    def log_likelihood(self) -> float:
        """The total log-likelihood (``-inf`` where the model cannot produce a demonstration)."""
    @property
    def per_demo(self) -> Float:
        """Each demonstration's log-likelihood, shape (n,)."""
    @property
    def prefix_log_likelihood(self) -> Float:
        """Each demonstration's log-likelihood as a prefix (any last state),
        over the steps before its forward variable vanished; shape (n,)."""
    @property
    def steps(self) -> npt.NDArray[np.int64]:
        """Each demonstration's observations, shape (n,), int64."""
    @property
    def vanished_at(self) -> List[Optional[int]]:
        """Per demonstration, the step where its forward variable vanished, or None."""
    @property
    def observations(self) -> int:
        """The observations scored, N."""
    @property
    def parameters(self) -> int:
        """The model's free parameters p, as ``fit`` counts them for BIC."""
    @property
    def bic(self) -> float:
        """``-2 ln L + p ln N`` (lower is better)."""
    @property
    def aic(self) -> float:
        """``-2 ln L + 2 p`` (lower is better)."""
    def __float__(self) -> float: ...

class Decoding:
    """The decoding of a demonstration (:meth:`Model.decode`)."""

    @property
    def states(self) -> npt.NDArray[np.int64]:
        """The most likely state of every decoded step (explicit-duration Viterbi), shape (T,)."""
    @property
    def segments(self) -> npt.NDArray[np.int64]:
        """The path's segments, rows of (state, first step, duration), shape (n, 3)."""
    @property
    def log_probability(self) -> float:
        """``ln P(states, data)`` of the path."""
    @property
    def posteriors(self) -> Float:
        """``P(s_t = i | data)`` of every decoded step, shape (T, K)."""
    @property
    def log_likelihood(self) -> float:
        """``ln P(data)`` of the decoded steps."""
    @property
    def vanished_at(self) -> Optional[int]:
        """The step where the forward variable vanished (the steps before it
        are decoded as a prefix, the others not), or None."""

class VanishedError(ValueError):
    """The forward variable vanished (every alpha_t is 0): the run outlasted
    every state's dmax, or an observation has zero density under every state."""

    step: int
    """The step where it vanished."""
    h: Float
    """The rows of h computed before it, shape (step, K)."""

class Filter:
    """The online forward filter (eq. 3), one step per call, for a user's own
    robot loop. Memory O(K^2 + sum_i dmax_i), no allocation per step. For a
    task-parameterised model, filter with the model of the situation,
    ``Filter(model.given(frames))``."""

    def __init__(self, model: Model) -> None: ...
    def step(
        self, *, observation: Optional[ArrayLike] = None, input: Optional[ArrayLike] = None
    ) -> Float:
        """Advances one step: ``h_t`` of eq. (3), shape (K,), given the observation
        ``zeta_t`` (E,) (None: every N_{t,i} = 1) and the input ``u_t``
        (input_dim,) (None for a model without input). When every alpha_t is
        0, the last h is returned and :attr:`vanished` is True."""
    @property
    def h(self) -> Float:
        """The last h (the prior before the first step), shape (K,)."""
    @property
    def vanished(self) -> bool:
        """Whether the last step found every alpha_t = 0 (h was kept)."""
    @property
    def clamped(self) -> bool:
        """Whether the last step conditioned a duration on the input clamped to the learned range."""
    @property
    def steps(self) -> int:
        """Number of steps done."""

class OnlineController:
    """The online controller (ours; the paper's 4.2 does not detail one),
    one control period per call: a step of the forward filter (eq. 3, durations conditioned on
    the input), a look-ahead predictor (the filter run ahead without
    observations, input held) giving the next ``ahead`` states, a
    receding-horizon retrieval (eq. 19-20) over the last ``past`` and the
    predicted states (covariance scaled by ``scale``), and the LQR command
    of eq. (21)-(22) on the double integrator with ``R = r I`` (plus the
    feed-forward ``ddx_hat_t`` when ``feedforward`` and nb_deriv = 3). A
    task-parameterised model takes the frames of its situation
    (``frames=``, one row of P (D + D^2) values: each frame's origin b_j,
    then A_j row by row) and new ones at any step (:meth:`set_frames`); its
    observations are in the base frame."""

    def __init__(
        self,
        model: Model,
        r: float,
        past: int = 10,
        ahead: int = 50,
        scale: float = 1.0,
        feedforward: bool = False,
        max_command: Optional[float] = None,
        *,
        plant: Optional[Tuple[ArrayLike, ArrayLike]] = None,
        input_range: Optional[Tuple[ArrayLike, ArrayLike]] = None,
        fallback_input: Optional[ArrayLike] = None,
        input_hold: int = 25,
        frames: Optional[ArrayLike] = None,
        start: Optional[ArrayLike] = None,
        end: Optional[ArrayLike] = None,
    ) -> None:
        """``plant=(A, B)`` drives any linear system ``xi' = A xi + B nu`` whose
        state is whole blocks of D (``[x]``, ``[x, dx]``, ...) instead of the
        double integrator; its commands are then in its own units, limited
        only by ``max_command`` when given. ``input_range=(low, high)``,
        ``fallback_input`` and ``input_hold`` (periods) set the input fault
        policy of :meth:`step_sensed`. ``frames``: the situation of a
        task-parameterised model (required for one, refused otherwise).
        ``start`` and ``end`` (positions (D,), beyond the paper; plain
        models): the plans of the first steps start at ``start`` and the
        goal held from the natural end is ``end``, as
        :meth:`Model.reproduce` does with them."""
    def set_frames(self, frames: ArrayLike) -> None:
        """New frames of a task-parameterised model's situation (one row, as
        ``frames=``; a partner seen by motion capture moved): the next step
        re-plans from their product Gaussians, a goal already held moves
        with them. Refused frames leave the controller unchanged."""
    @property
    def frames(self) -> Optional[Float]:
        """The frames in use (one row, as ``frames=``); None for a plain model."""
    def step(
        self,
        plant_state: ArrayLike,
        *,
        observation: Optional[ArrayLike] = None,
        input: Optional[ArrayLike] = None,
    ) -> Float:
        """One control period: the measured plant state ``xi_t = [x, dx]`` (2D,),
        the observation ``zeta_t`` (E,) or None (every N = 1) and the input
        ``u_t`` (input_dim,) or None give the command
        ``nu_t = K_t ([x_hat_t, dx_hat_t] - xi_t)`` (D,), an acceleration:
        always finite, each entry within ``max_command`` (by default the
        model's bound: 10 times the dead-beat command ``span_x / dt^2 +
        span_dx / dt`` across the region its states cover, means +- 3 sd)."""
    def step_sensed(
        self,
        plant_state: ArrayLike,
        *,
        observation: Optional[ArrayLike] = None,
        input: Optional[ArrayLike] = None,
        observation_stale: bool = False,
        input_stale: bool = False,
        observed: bool = True,
    ) -> Float:
        """One control period with faulty sensors (docs/sensor-faults.md):
        ``observation`` None is a dropped frame (``observed=False``: the
        controller runs without observations, no fault), ``input`` None a
        missing input, ``*_stale`` a reading that repeats an earlier one;
        samples and plant state may hold NaN. The command is always finite
        and within the limit; :attr:`observation_skipped`,
        :attr:`input_use` and :attr:`safe_stop` say what was done."""
    @property
    def covariance(self) -> Float:
        """The position covariance of the last step's reference, (D, D) (eq. 20,
        scaled); Q_t of eq. (22) is its inverse. Shape (0, 0) before the first step."""
    @property
    def gain(self) -> Float:
        """The LQR gain K_t of the last step (eq. 22), shape (m, n): the command
        was K_t (target_t - xi_t)."""
    @property
    def observation_skipped(self) -> bool:
        """Whether the last step ran the filter without its observation."""
    @property
    def input_use(self) -> Optional[str]:
        """The input of the last step: "fresh", "held", "fallback" or "none"
        (a safe stop); None before the first step."""
    @property
    def state(self) -> Optional[int]:
        """The state followed at the last step (None before the first): in a
        left-right model ``s_t = max(s_{t-1}, argmax_i h_t,i)``, else the argmax."""
    @property
    def h(self) -> Float:
        """h_t of the last step (eq. 3), shape (K,); empty before the first."""
    @property
    def reference(self) -> Float:
        """The reference ``zeta_hat_t`` of the last step (E,), from the re-planned window."""
    @property
    def vanished(self) -> bool:
        """Whether every alpha_t was 0 at the last step (the state is held)."""
    @property
    def ended(self) -> bool:
        """Whether the task's natural end has been reached (a final state most
        likely for its median duration): from then on the controller holds the
        goal, the end of the plan over the states so far, at rest."""
    @property
    def finished(self) -> bool:
        """Whether the task is done: ended, and the plant settled at the goal
        (within one standard deviation of it; on the double integrator its
        velocity within one a second). Stepping on holds the goal."""
    @property
    def clamped(self) -> bool:
        """Whether the last step conditioned a duration on the input clamped to the learned range."""
    @property
    def safe_stop(self) -> Optional[str]:
        """Why the last command was a safe stop (on the double integrator
        ``-dx / dt``, at rest one period later; on another plant the zero
        command): ``"command"`` (the LQR command overflowed),
        ``"plant_state"`` (NaN in it), ``"no_input"``, or None."""
    @property
    def command_clipped(self) -> bool:
        """Whether an entry of the last command was clipped to ``max_command``
        (without it, to the model's bound)."""
    @property
    def steps(self) -> int:
        """Number of steps done."""

def fit(
    demos: Sequence[ArrayLike],
    states: Union[int, str],
    nb_deriv: int,
    dt: float,
    input_cols: Optional[Sequence[int]] = None,
    duration_components: int = 1,
    topology: str = "left-right",
    seed: int = 0,
    transition_input_cols: Optional[Sequence[int]] = None,
    frames: int = 0,
    duration_var_max: Optional[float] = None,
) -> Model:
    """``adhsmm fit``: learns a model from demonstrations, each a 2-D array
    (rows = time steps, at ``dt``). The columns ``input_cols`` are the input
    u, all others positions (D of them); velocities and accelerations are
    forward differences (eq. 10-11). Durations: lognormal without input, a
    GMM of ``duration_components`` components over [u, log d] with one
    (eq. 5-9). ``states``: K, or ``"auto"`` (2-12) / ``"auto:MIN-MAX"`` to
    choose K by BIC on the HSMM likelihood: the candidates are
    :attr:`Model.states_selection`, and what the fit says (the table, the
    choice, a warning when it sits at the edge of the range or the EM
    stopped at the work budget) goes to the logger ``"adhsmm"`` of
    :mod:`logging`, not to stderr. ``topology``: "left-right" or "full".
    ``transition_input_cols`` (beyond the paper): the columns that drive the
    transitions, a softmax of them per state (``fit --transition-input``);
    the model's input rows are then ``input_cols`` followed by those of
    them not among ``input_cols``. ``frames`` (beyond the paper): P task
    frames, a task-parameterised model (``fit --frames P``); the last
    ``P (D + D^2)`` columns of each demonstration are then its frames at
    every step (moving frames allowed), frame by frame its origin ``b_j``
    then its matrix ``A_j`` row by row (the CLI's columns ``f{j}_b{k}``,
    ``f{j}_a{r}{c}`` in that order), neither positions nor inputs; every
    state learns one Gaussian per frame in that frame's coordinates.
    ``duration_var_max``: the cap on the variance of log d (``fit
    --duration-var-max``; default min(0.05, 2 K v), v the variance of the
    demonstrations' log-lengths). Same seed, same data: the same model,
    byte for byte."""

def load(path: Path) -> Model:
    """Reads and validates a model file ``adhsmm/1``."""

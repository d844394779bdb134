"""The ADHSMM as an estimator in scikit-learn's idiom: parameters in the
constructor, ``fit`` returning the estimator, learned attributes ending in
``_``, ``get_params`` / ``set_params``, ``score``, ``predict`` and
``sample``. A thin layer over :func:`adhsmm.fit` and :class:`adhsmm.Model`:
the same numbers, the same model file.
"""

from __future__ import annotations

from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from ._adhsmm import Decoding, Model, fit

Columns = Optional[Sequence[Union[int, str]]]


class ADHSMM:
    """An adaptive-duration hidden semi-Markov model fitted to demonstrations.

    ``n_states`` is K (or ``"auto"`` / ``"auto:MIN-MAX"`` to choose it by
    BIC); ``nb_deriv`` and ``dt`` the observations' derivative blocks and
    time step; ``input_cols`` the columns of each demonstration that are the
    input u of the durations, by index or by name (names are looked up in a
    demonstration's ``columns``, as a pandas DataFrame has them, else in
    ``columns``); ``duration_components``, ``topology``, ``seed``,
    ``frames`` (P task frames in each demonstration's last columns, beyond
    the paper: docs/task_parameters.md) and ``duration_var_max`` as
    :func:`adhsmm.fit` takes them.

    >>> import numpy as np, adhsmm
    >>> rng = np.random.default_rng(0)
    >>> demos = [np.repeat([0.0, 1.0, 2.0], 12)[:, None] + 0.05 * rng.standard_normal((36, 1))
    ...          for _ in range(4)]
    >>> est = adhsmm.ADHSMM(n_states=3, nb_deriv=1, dt=0.1).fit(demos)
    >>> est.predict(demos[0]).tolist() == [0] * 12 + [1] * 12 + [2] * 12
    True
    """

    _PARAMS = (
        "n_states",
        "nb_deriv",
        "dt",
        "input_cols",
        "columns",
        "duration_components",
        "topology",
        "seed",
        "frames",
        "duration_var_max",
    )

    def __init__(
        self,
        n_states: Union[int, str] = 6,
        nb_deriv: int = 2,
        dt: float = 1.0,
        input_cols: Columns = None,
        columns: Optional[Sequence[str]] = None,
        duration_components: int = 1,
        topology: str = "left-right",
        seed: int = 0,
        frames: int = 0,
        duration_var_max: Optional[float] = None,
    ) -> None:
        self.n_states = n_states
        self.nb_deriv = nb_deriv
        self.dt = dt
        self.input_cols = input_cols
        self.columns = columns
        self.duration_components = duration_components
        self.topology = topology
        self.seed = seed
        self.frames = frames
        self.duration_var_max = duration_var_max

    # --- scikit-learn's parameter protocol -------------------------------

    def get_params(self, deep: bool = True) -> Dict[str, Any]:
        """The constructor's parameters, by name."""
        return {name: getattr(self, name) for name in self._PARAMS}

    def set_params(self, **params: Any) -> "ADHSMM":
        """Sets constructor parameters by name (a learned model is kept until
        the next :meth:`fit`); an unknown name is a ValueError."""
        for name, value in params.items():
            if name not in self._PARAMS:
                raise ValueError(
                    f"{name}: not a parameter of ADHSMM (one of {', '.join(self._PARAMS)})"
                )
            setattr(self, name, value)
        return self

    def __repr__(self) -> str:
        defaults = ADHSMM()
        changed = [
            f"{k}={v!r}" for k, v in self.get_params().items() if v != getattr(defaults, k)
        ]
        return f"ADHSMM({', '.join(changed)})"

    # --- learning and use --------------------------------------------------

    def _input_indices(self, demo: Any) -> Optional[List[int]]:
        """``input_cols`` as column indices of ``demo``."""
        if self.input_cols is None:
            return None
        names = getattr(demo, "columns", None)
        names = list(names) if names is not None else self.columns
        out = []
        for c in self.input_cols:
            if isinstance(c, str):
                if names is None or c not in list(names):
                    raise ValueError(
                        f"input_cols: {c!r} is not a column name (the demonstrations' "
                        f"columns: {list(names) if names is not None else 'none given'})"
                    )
                out.append(list(names).index(c))
            else:
                out.append(c)
        return out

    @classmethod
    def from_model(cls, model: Model, input_cols: Columns = None) -> "ADHSMM":
        """An estimator around a model already made (loaded, built from
        arrays): its K, ``nb_deriv`` and ``dt``; ``input_cols`` says which
        columns of a demonstration are the input."""
        est = cls(n_states=model.num_states, nb_deriv=model.nb_deriv, dt=model.dt,
                  input_cols=input_cols)
        est._model = model
        return est

    @property
    def model_(self) -> Model:
        """The fitted :class:`adhsmm.Model`."""
        model = self.__dict__.get("_model")
        if model is None:
            raise AttributeError("model_: this ADHSMM is not fitted yet (call fit)")
        return model

    def fit(self, demos: Sequence[Any]) -> "ADHSMM":
        """Learns the model from demonstrations (:func:`adhsmm.fit`), each a
        2-D array (rows = steps at ``dt``); returns the estimator."""
        demos = list(demos)
        cols = self._input_indices(demos[0]) if demos else None
        self._model = fit(
            [np.asarray(d) for d in demos],
            self.n_states,
            self.nb_deriv,
            self.dt,
            input_cols=cols,
            duration_components=self.duration_components,
            topology=self.topology,
            seed=self.seed,
            frames=self.frames,
            duration_var_max=self.duration_var_max,
        )
        # Where the demonstrations start and end, for reproduce(start=, end=).
        if not self.frames and demos:
            positions = [np.delete(np.asarray(d, dtype=float), cols or [], axis=1) for d in demos]
            self.start_ = np.mean([p[0] for p in positions], axis=0)
            self.end_ = np.mean([p[-1] for p in positions], axis=0)
        else:
            self.start_ = self.end_ = None
        return self

    def _score(self, demos: Union[Any, Sequence[Any]], prefix: bool = False):
        """:meth:`Model.score` of demonstrations; one 2-D array is one."""
        demos = _as_list(demos)
        cols = self._input_indices(demos[0])
        return self.model_.score([np.asarray(d) for d in demos], cols, prefix)

    def score(self, demos: Union[Any, Sequence[Any]], prefix: bool = False) -> float:
        """The total log-likelihood of demonstrations (:meth:`Model.score`);
        one 2-D array is one demonstration."""
        return float(self._score(demos, prefix))

    def bic(self, demos: Union[Any, Sequence[Any]]) -> float:
        """``-2 ln L + p ln N`` on demonstrations (lower is better)."""
        return self._score(demos).bic

    def aic(self, demos: Union[Any, Sequence[Any]]) -> float:
        """``-2 ln L + 2 p`` on demonstrations (lower is better)."""
        return self._score(demos).aic

    def decode(self, demo: Any, prefix: bool = False) -> Decoding:
        """The explicit-duration Viterbi path and the state posteriors of a
        demonstration (:meth:`Model.decode`)."""
        return self.model_.decode(np.asarray(demo), self._input_indices(demo), prefix)

    def predict(self, demo: Any) -> np.ndarray:
        """The most likely state of every observation of a demonstration."""
        return self.decode(demo).states

    def predict_proba(self, demo: Any) -> np.ndarray:
        """``P(s_t = i | demo)``, shape (T, K)."""
        return self.decode(demo).posteriors

    def reproduce(
        self,
        inputs: Any = None,
        steps: Optional[int] = None,
        scale: float = 1.0,
        frames: Any = None,
        start: Any = None,
        end: Any = None,
    ):
        """States, reference and covariance without observations
        (:meth:`Model.reproduce`; a task-parameterised model's for ``frames``).
        ``start=est.start_, end=est.end_`` makes the trajectory start and end
        where the demonstrations did on average (``start_``, ``end_``: the
        mean first and last positions of the demonstrations of :meth:`fit`,
        plain models)."""
        return self.model_.reproduce(inputs, steps, scale, frames=frames, start=start, end=end)

    # --- learned parameters ------------------------------------------------

    @property
    def startprob_(self) -> np.ndarray:
        """Initial state probabilities, shape (K,)."""
        return self.model_.prior

    @property
    def transmat_(self) -> np.ndarray:
        """Transitions ``a_ij``, shape (K, K): zero diagonal, a final state's row all 0."""
        return self.model_.transition

    @property
    def means_(self) -> np.ndarray:
        """Emission means over ``[x, dx, ddx]``, shape (K, E)."""
        return self.model_.means

    @property
    def covariances_(self) -> np.ndarray:
        """Emission covariances, shape (K, E, E)."""
        return self.model_.covariances

    @property
    def durations_(self) -> List[dict]:
        """Each state's duration model as the model file writes it."""
        return self.model_.duration_models

    # --- sampling -------------------------------------------------------------

    def sample(
        self,
        n: int = 1,
        inputs: Any = None,
        steps: Optional[int] = None,
        random_state: Union[None, int, np.random.Generator] = None,
    ) -> List[Tuple[np.ndarray, np.ndarray]]:
        """``n`` sequences drawn from the model: per sequence the states (T,)
        and the observations ``zeta_t`` (T, E). A first state from the prior;
        each visit of state i lasts d steps with probability ``N^D_{d,i}``
        (the density of ``log d``, conditioned on the constant input
        ``inputs``, normalised over ``1..dmax_i``: conventions section 2);
        then the next state from row i of the transitions. A sequence ends
        with the visit of a final state (transition row all 0), or after
        ``steps`` steps (needed by a model without a final state)."""
        rng = np.random.default_rng(random_state)
        model = self.model_
        mu, var, dmax = model.durations(inputs)
        prior, trans = model.prior, model.transition
        final = ~trans.any(axis=1)
        if steps is None and not final.any():
            raise ValueError("steps: a model without a final state needs a number of steps")
        weights = []
        for i in range(model.num_states):
            d = np.arange(1, int(dmax[i]) + 1)
            log_w = -0.5 * (np.log(d) - mu[i]) ** 2 / var[i]
            w = np.exp(log_w - log_w.max())
            weights.append(w / w.sum())
        means, covs = model.means, model.covariances
        limit = steps if steps is not None else 10**6
        out = []
        for _ in range(n):
            states: List[int] = []
            i = int(rng.choice(len(prior), p=prior))
            while len(states) < limit:
                d = 1 + int(rng.choice(len(weights[i]), p=weights[i]))
                states.extend([i] * d)
                if final[i]:
                    break
                i = int(rng.choice(len(prior), p=trans[i]))
            states = states[:limit]
            s = np.asarray(states, dtype=np.int64)
            obs = np.empty((len(s), means.shape[1]))
            for k in np.unique(s):
                at = s == k
                obs[at] = rng.multivariate_normal(means[k], covs[k], size=int(at.sum()))
            out.append((s, obs))
        return out


def _as_list(demos: Any) -> List[Any]:
    """One 2-D array as a list of one; a sequence of arrays as a list."""
    if isinstance(demos, np.ndarray) or hasattr(demos, "columns"):
        return [demos]
    return list(demos)


__all__ = ["ADHSMM"]

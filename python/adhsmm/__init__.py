"""The adaptive-duration hidden semi-Markov model (ADHSMM) of Rozo, Silverio,
Calinon and Caldwell (2016), "Learning Controllers for Reactive and Proactive
Behaviors in Human-Robot Collaboration", with numpy arrays in and out.

The functions are those of the ``adhsmm`` command line, on arrays instead of
CSV files: the same numbers to the last bit, the same model file byte for
byte, and the same one-line error messages, raised as ``ValueError``.

- :func:`fit` learns a :class:`Model` from demonstrations (``adhsmm fit``),
  :func:`load` reads a model file, :meth:`Model.save` writes one.
- :meth:`Model.durations` (eq. 5-9), :meth:`Model.forward` (eq. 2-3),
  :meth:`Model.reproduce`, :meth:`Model.retrieve` (eq. 13-20),
  :meth:`Model.lqr_gains` (eq. 21-22).
- :meth:`Model.score` (the log-likelihood of new demonstrations, with BIC
  and AIC: a :class:`Score`) and :meth:`Model.decode` (their most likely
  state sequence and the state posteriors: a :class:`Decoding`).
- Task-parameterised models (beyond the paper): ``fit(..., frames=P)``
  learns one Gaussian per task frame in each state from the frames each
  demonstration carries in its last columns; ``reproduce(frames=...)``,
  ``retrieve``, ``lqr_gains`` and ``forward`` take the frames of a new
  situation, and :meth:`Model.given` makes its plain model.
- A run whose forward variable vanishes says where: :meth:`Model.forward`
  raises :class:`VanishedError` carrying the rows computed before it;
  score and decode return what they computed, with ``vanished_at``.
- :class:`ADHSMM` is the same in scikit-learn's idiom: ``ADHSMM(n_states=6,
  nb_deriv=2, dt=...).fit(demos)``, then ``score``, ``predict``,
  ``decode``, ``reproduce``, ``sample``, ``means_``, ``transmat_``, ...
- :class:`Filter` is the online forward filter, one step of eq. (3) per call;
  :class:`OnlineController` the paper's online controller (section 3.3):
  filter, look-ahead, receding-horizon retrieval and LQR command per step.

Error messages name a value of an array by its index, as numpy does
(``obs[3, 1]``, ``states[7]``), where the CLI names the line of its CSV file.
"""

from ._adhsmm import (
    Decoding,
    Filter,
    Model,
    OnlineController,
    Score,
    VanishedError,
    fit,
    load,
)
from .estimator import ADHSMM

__all__ = [
    "ADHSMM",
    "Decoding",
    "Filter",
    "Model",
    "OnlineController",
    "Score",
    "VanishedError",
    "fit",
    "load",
]

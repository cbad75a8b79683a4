r"""Bayesian online changepoint detection: BOCPD [1]_ and BOCPDMS [2]_, with MAP segmentation [3]_.

Notation: :math:`x_t \in \mathbb{R}^d` the sample at index :math:`t` (``n_features`` = d);
:math:`r_t` the run length (samples of the current segment including :math:`x_t`);
:math:`H` the hazard (:mod:`.hazards`), :math:`\pi^{(r)}` the predictive density of an
observation model (:mod:`.models`) given the run's last :math:`r` samples; :math:`m` a model of
the BOCPDMS universe with prior :math:`q(m)`. The recursion is in :mod:`.recursion`; for a
universe of constant-mean, AR(1) and linear-trend models (``lfd segment --series``) the same
recursion runs with all hypotheses in one set of arrays (:mod:`.fused`).

A changepoint is the index of the first sample of a new segment.

>>> import numpy as np
>>> rng = np.random.default_rng(0)
>>> x = np.r_[rng.normal(0, 0.3, 200), rng.normal(2, 0.3, 200)]
>>> BOCPD(model='normal').fit(x).predict()
[200]

References
----------
.. [1] R. P. Adams and D. J. C. MacKay, "Bayesian online changepoint detection", 2007.
.. [2] J. Knoblauch and T. Damoulas, "Spatio-temporal Bayesian on-line changepoint detection
   with model selection", ICML 2018.
.. [3] P. Fearnhead and Z. Liu, "On-line inference for multiple changepoint problems", 2007.
"""

from lfd_ros.core.bocpd.bocpdms import BOCPDMS, ar_universe
from lfd_ros.core.bocpd.detector import BOCPD, SegmentSpan
from lfd_ros.core.bocpd.hazards import HAZARDS, ConstantHazard, make_hazard
from lfd_ros.core.bocpd.models import MODELS, make_model
from lfd_ros.core.bocpd.recursion import Detection

__all__ = ['BOCPD', 'BOCPDMS', 'HAZARDS', 'MODELS', 'ConstantHazard', 'Detection',
           'SegmentSpan', 'ar_universe', 'make_hazard', 'make_model']

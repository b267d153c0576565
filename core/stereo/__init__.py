"""Stereo matching after Wang & Fischler: certified correspondences, a scene sketch, dense disparity.

The public API, as the CLI (``delineate stereo``) and the HTTP service use it:

* :func:`run_stereo` — match a pair, returning a :class:`StereoResult`
  (``.document()`` is the ``matches.json`` layout);
* :class:`StereoParams` — every option, with the paper's defaults where it gives them (N is "auto");
* :func:`write_disparity`, :func:`write_stereo_overlay` — the disparity
  file and the picture;
* :func:`self_consistency` — the self-consistency test over three or more views;
* :func:`train_overlay`, :func:`load_model` — the scene-sketch classifier.

References
----------
.. [1] SRI report §6 and Appendix 3: J. Z. Wang, M. A. Fischler, "Visual
       similarity, judgmental certainty and stereo correspondence", IUW 1998.
"""

from delineate.core.stereo.api import StereoResult, run_stereo
from delineate.core.stereo.io import read_fundamental, write_disparity
from delineate.core.stereo.overlay import (
    LABEL_COLOURS,
    LABELS,
    OverlayModel,
    load_model,
    scene_sketch,
    train_overlay,
)
from delineate.core.stereo.params import StereoParams
from delineate.core.stereo.picture import write_stereo_overlay
from delineate.core.stereo.sct import self_consistency, transfer

__all__ = [
    "LABELS",
    "LABEL_COLOURS",
    "OverlayModel",
    "StereoParams",
    "StereoResult",
    "load_model",
    "read_fundamental",
    "run_stereo",
    "scene_sketch",
    "self_consistency",
    "train_overlay",
    "transfer",
    "write_disparity",
    "write_stereo_overlay",
]

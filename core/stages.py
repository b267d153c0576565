"""The names of the stages that jobs report progress for (``progress(stage, done, total)``).

The road job, the stereo matcher and the evaluation report their progress
under these names; the CLI shows them as bars and the service as status
messages and shares of its progress bar.
"""

from __future__ import annotations

import enum

__all__ = ["Stage"]


class Stage(enum.StrEnum):
    """A stage of a job, as it is shown to people."""

    #: the learned road detector over the image's tiles (progress counts tiles)
    DETECTION = "road detector tiles"
    #: LD → SF over the image's tiles (progress counts tiles)
    LD_TILES = "LD tiles"
    #: LD → SF at the second resolution (multi-resolution integration)
    LD_TILES_SECOND = "LD tiles (coarse)"
    #: the semantic network linker
    LINKING = "linking"
    #: the high-resolution analysis on a DEM (HRA)
    REFINE_3D = "3-D refinement"
    #: scoring against a reference
    EVALUATION = "evaluation"
    #: stereo matching
    MATCHING = "matching"
    #: writing the job's files
    WRITING = "writing outputs"

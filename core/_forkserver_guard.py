"""Imported first by a forkserver that :func:`delineate.core.parallel.pool_context` starts.

Importing it arms the forkserver's end with its owner
(:func:`delineate.core.parallel.guard_forkserver`); elsewhere it does nothing,
since only such a forkserver finds its owner in the environment.
"""

from delineate.core.parallel import guard_forkserver

guard_forkserver()

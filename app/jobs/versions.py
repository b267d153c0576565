"""Edited versions of a road job's graph, per API key, in the job store.

Version 0 of a graph is the job's own graph (``graph.geojson``: edges and
vertices in one file) and is never stored; every edit adds a row with the
whole edited graph (its GeoJSON) and the edit that made it. Rows belong to
a job *and* an owner: edits made with one API key are invisible to every
other key.

Undo adds a version too (``action = "undo"``) whose graph is that of the
version the undone one was made from. ``previous`` links a version to the
state an undo of it returns to, so successive undos walk back through the
edits; a version whose ``previous`` is NULL has nothing to undo::

    v0 ──add──► v1 ──delete──► v2 ──undo──► v3 (= v1, previous 0) ──undo──► v4 (= v0, previous NULL)
"""

from __future__ import annotations

import json
import time
from contextlib import AbstractContextManager
from dataclasses import dataclass
from typing import Any

from delineate.app.errors import ConflictError

__all__ = ["GRAPH_SCHEMA", "GraphVersion", "GraphVersionStore"]

GRAPH_SCHEMA = """
CREATE TABLE IF NOT EXISTS graph_versions (
    job_id TEXT NOT NULL,
    owner TEXT NOT NULL,
    version INTEGER NOT NULL,
    previous INTEGER,
    action TEXT NOT NULL,
    detail TEXT NOT NULL DEFAULT '{{}}',
    edges INTEGER NOT NULL,
    graph TEXT NOT NULL,
    created DOUBLE PRECISION NOT NULL,
    PRIMARY KEY (job_id, owner, version)
);
"""


@dataclass(frozen=True)
class GraphVersion:
    """One stored version of a job's graph (``graph`` is None in listings)."""

    job_id: str
    owner: str
    version: int
    previous: int | None
    action: str
    detail: dict[str, Any]
    edges: int
    created: float
    graph: str | None = None

    @classmethod
    def from_row(cls, row: Any) -> GraphVersion:
        """A version from a database row (a mapping)."""
        d = dict(row)
        d["detail"] = json.loads(d.get("detail") or "{}")
        return cls(**d)


_LISTED = "job_id, owner, version, previous, action, detail, edges, created"


class GraphVersionStore:
    """The graph-version part of :class:`~delineate.app.jobs.store.JobStore` (mixed into it)."""

    def _tx(self) -> AbstractContextManager[Any]:  # pragma: no cover - the store's
        raise NotImplementedError

    def _lock_graph(self, run: Any, job_id: str, owner: str) -> None:
        """Serialize the edits of one graph (SQLite's BEGIN IMMEDIATE does)."""

    def graph_versions(self, job_id: str, owner: str) -> list[GraphVersion]:
        """Every stored version of the owner's graph of a job, oldest first (without the graphs)."""
        with self._tx() as run:
            rows = run(
                f"SELECT {_LISTED} FROM graph_versions WHERE job_id = ? AND owner = ? ORDER BY version",
                (job_id, owner),
            )
        return [GraphVersion.from_row(r) for r in rows]

    def graph_version(self, job_id: str, owner: str, version: int | None = None) -> GraphVersion | None:
        """A stored version with its graph (the latest when `version` is None); None if there is none."""
        with self._tx() as run:
            if version is None:
                rows = run(
                    "SELECT * FROM graph_versions WHERE job_id = ? AND owner = ? "
                    "ORDER BY version DESC LIMIT 1",
                    (job_id, owner),
                )
            else:
                rows = run(
                    "SELECT * FROM graph_versions WHERE job_id = ? AND owner = ? AND version = ?",
                    (job_id, owner, version),
                )
        return GraphVersion.from_row(rows[0]) if rows else None

    def add_graph_version(
        self,
        job_id: str,
        owner: str,
        *,
        based_on: int,
        previous: int | None,
        action: str,
        detail: dict[str, Any],
        edges: int,
        graph: str,
    ) -> GraphVersion:
        """Store version ``based_on + 1``, made from version `based_on`.

        Raises
        ------
        ConflictError
            The current version is no longer `based_on` (another edit came first).
        """
        with self._tx() as run:
            self._lock_graph(run, job_id, owner)
            current = run(
                "SELECT COALESCE(MAX(version), 0) AS v FROM graph_versions WHERE job_id = ? AND owner = ?",
                (job_id, owner),
            )[0]["v"]
            if int(current) != based_on:
                raise ConflictError(
                    f"the graph is at version {current}, not {based_on}: reload it and edit again"
                )
            rows = run(
                "INSERT INTO graph_versions (job_id, owner, version, previous, action, detail, edges, "
                "graph, created) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?) "
                f"RETURNING {_LISTED}",
                (
                    job_id,
                    owner,
                    based_on + 1,
                    previous,
                    action,
                    json.dumps(detail, separators=(",", ":"), allow_nan=False),
                    edges,
                    graph,
                    time.time(),
                ),
            )
        return GraphVersion.from_row(rows[0])

    def delete_graph_versions(self, job_id: str) -> int:
        """Forget every edited version of a job (all owners); how many there were."""
        with self._tx() as run:
            rows = run("DELETE FROM graph_versions WHERE job_id = ? RETURNING version", (job_id,))
        return len(rows)

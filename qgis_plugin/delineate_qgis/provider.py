"""The "Delineate" Processing provider."""

from __future__ import annotations

import os

from qgis.core import QgsProcessingProvider
from qgis.PyQt.QtGui import QIcon

from .algorithms import ALGORITHMS


class DelineateProvider(QgsProcessingProvider):
    """Extract roads, Evaluate roads, Trace road, Stereo matches."""

    def loadAlgorithms(self) -> None:
        for algorithm in ALGORITHMS:
            self.addAlgorithm(algorithm())

    def id(self) -> str:
        return "delineate"

    def name(self) -> str:
        return "Delineate"

    def longName(self) -> str:
        return "Delineate: roads, their evaluation, tracing and stereo matches"

    def icon(self) -> QIcon:
        path = os.path.join(os.path.dirname(__file__), "icon.svg")
        return QIcon(path) if os.path.exists(path) else QgsProcessingProvider.icon(self)

"""The plugin: registers the Processing provider (in the desktop and in ``qgis_process``)."""

from __future__ import annotations

from qgis.core import QgsApplication

from .provider import DelineateProvider


class DelineatePlugin:
    """Adds the "Delineate" Processing provider; nothing else in the interface."""

    def __init__(self, iface=None) -> None:
        self.iface = iface
        self.provider: DelineateProvider | None = None

    def initProcessing(self) -> None:
        """Register the provider (``qgis_process`` calls only this)."""
        if self.provider is None:
            self.provider = DelineateProvider()
            QgsApplication.processingRegistry().addProvider(self.provider)

    def initGui(self) -> None:
        """Register the provider when the desktop loads the plugin."""
        self.initProcessing()

    def unload(self) -> None:
        """Remove the provider."""
        if self.provider is not None:
            QgsApplication.processingRegistry().removeProvider(self.provider)
            self.provider = None

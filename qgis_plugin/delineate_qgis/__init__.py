"""Delineate's QGIS plugin: a Processing provider whose algorithms run on a Delineate server or locally."""


def classFactory(iface):
    """The plugin instance QGIS asks for."""
    from .plugin import DelineatePlugin

    return DelineatePlugin(iface)

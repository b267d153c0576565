"""Write the plugin's QML styles with QGIS's own API (run with QGIS's Python: ``make qgis-styles``).

The colours are those of the project's pictures and viewer (core/render.py, core/evaluation/overlay.py,
app/viewer/static/viewer.js): edges from red (confidence 0) through yellow to green (1), dubious edges
dashed; vertices by degree (dead end orange, 2 grey, T-junction blue, crossing purple); TP green, FP red,
FN blue.
"""

from __future__ import annotations

import os
import sys

from qgis.core import (
    QgsApplication,
    QgsCategorizedSymbolRenderer,
    QgsLineSymbol,
    QgsMarkerSymbol,
    QgsProperty,
    QgsRendererCategory,
    QgsSingleSymbolRenderer,
    QgsSymbolLayer,
    QgsVectorLayer,
)

CONFIDENCE_COLOUR = (
    'CASE WHEN "confidence" IS NULL THEN color_rgb(119, 119, 119) '
    'WHEN "confidence" < 0.5 THEN color_rgb(220, round(400 * max("confidence", 0)), 0) '
    'ELSE color_rgb(round(220 * (1 - 2 * (min("confidence", 1) - 0.5))), 200, 0) END'
)
DUBIOUS_DASHED = "CASE WHEN \"dubious\" THEN 'dash' ELSE 'solid' END"
DEGREE_COLOURS = {1: "#ff8c00", 2: "#a0a0a0", 3: "#0050c8"}
CROSSING = "#a000a0"
CLASS_COLOURS = {
    "tp": ("#00aa00", "TP: derived, matched"),
    "fp": ("#e10000", "FP: derived, not in reference"),
    "fn": ("#0046e1", "FN: reference, missed"),
}


def edges() -> QgsVectorLayer:
    """Edges: stroke colour by confidence (red → yellow → green), dubious ones dashed."""
    layer = QgsVectorLayer(
        "LineString?crs=EPSG:4326&field=confidence:double&field=dubious:boolean", "edges", "memory"
    )
    symbol = QgsLineSymbol.createSimple({"line_width": "0.8", "capstyle": "round"})
    sl = symbol.symbolLayer(0)
    sl.setDataDefinedProperty(
        QgsSymbolLayer.PropertyStrokeColor, QgsProperty.fromExpression(CONFIDENCE_COLOUR)
    )
    sl.setDataDefinedProperty(QgsSymbolLayer.PropertyStrokeStyle, QgsProperty.fromExpression(DUBIOUS_DASHED))
    layer.setRenderer(QgsSingleSymbolRenderer(symbol))
    return layer


def vertices() -> QgsVectorLayer:
    """Vertices by degree: dead end, 2, T-junction, crossing."""
    layer = QgsVectorLayer("Point?crs=EPSG:4326&field=degree:integer", "vertices", "memory")
    categories = []
    for degree, colour in DEGREE_COLOURS.items():
        symbol = QgsMarkerSymbol.createSimple(
            {
                "name": "circle",
                "color": colour,
                "size": "2",
                "outline_color": "#333333",
                "outline_width": "0.2",
            }
        )
        label = {1: "dead end", 2: "degree 2", 3: "T-junction"}[degree]
        categories.append(QgsRendererCategory(degree, symbol, label))
    other = QgsMarkerSymbol.createSimple(
        {
            "name": "circle",
            "color": CROSSING,
            "size": "2.4",
            "outline_color": "#333333",
            "outline_width": "0.2",
        }
    )
    categories.append(QgsRendererCategory(None, other, "crossing (4 and more)"))
    layer.setRenderer(QgsCategorizedSymbolRenderer("degree", categories))
    return layer


def pieces() -> QgsVectorLayer:
    """Evaluation pieces by class: TP green, FP red, FN blue."""
    layer = QgsVectorLayer("LineString?crs=EPSG:4326&field=class:string", "pieces", "memory")
    categories = [
        QgsRendererCategory(
            cls, QgsLineSymbol.createSimple({"line_color": colour, "line_width": "0.8"}), label
        )
        for cls, (colour, label) in CLASS_COLOURS.items()
    ]
    layer.setRenderer(QgsCategorizedSymbolRenderer("class", categories))
    return layer


def main(outdir: str) -> None:
    """Write edges.qml, vertices.qml and pieces.qml into `outdir`."""
    app = QgsApplication([], False)
    app.initQgis()
    for name, make in (("edges", edges), ("vertices", vertices), ("pieces", pieces)):
        message, ok = make().saveNamedStyle(os.path.join(outdir, f"{name}.qml"))
        if not ok:
            raise SystemExit(f"{name}.qml: {message}")
    app.exitQgis()


if __name__ == "__main__":
    main(
        sys.argv[1]
        if len(sys.argv) > 1
        else os.path.join(os.path.dirname(__file__), "delineate_qgis", "styles")
    )

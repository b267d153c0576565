"""The Processing algorithms: Extract roads, Evaluate roads, Trace road, Stereo matches.

Each runs on a Delineate server (``SERVER``, its API key from a QGIS authentication
configuration, ``AUTHCFG``) or, with no server given, on this machine in a Python that has
the ``delineate`` package (:mod:`.local`). Output layers are made only after the
whole result has arrived, so a failure leaves no partial layer behind; every
failure is one line (a :class:`QgsProcessingException`), never a traceback.
"""

from __future__ import annotations

import json
import os
from typing import Any, ClassVar

from qgis.core import (
    Qgis,
    QgsCoordinateReferenceSystem,
    QgsCoordinateTransform,
    QgsFeature,
    QgsFeatureSink,
    QgsField,
    QgsFields,
    QgsGeometry,
    QgsMessageLog,
    QgsPointXY,
    QgsProcessing,
    QgsProcessingAlgorithm,
    QgsProcessingContext,
    QgsProcessingException,
    QgsProcessingLayerPostProcessorInterface,
    QgsProcessingOutputNumber,
    QgsProcessingParameterAuthConfig,
    QgsProcessingParameterEnum,
    QgsProcessingParameterFeatureSink,
    QgsProcessingParameterFeatureSource,
    QgsProcessingParameterFileDestination,
    QgsProcessingParameterNumber,
    QgsProcessingParameterRasterLayer,
    QgsProcessingParameterString,
    QgsSettings,
    QgsWkbTypes,
)
from qgis.PyQt.QtCore import QCoreApplication, QVariant

from . import layers, local
from .client import Client, DelineateError, api_key_from_authcfg

STYLES = os.path.join(os.path.dirname(__file__), "styles")
WGS84 = QgsCoordinateReferenceSystem("EPSG:4326")
OPERATING_POINTS = ("conservative", "balanced", "complete")
#: the road detectors; the first, auto, is not sent (the server chooses)
DETECTORS = ("auto", "learned", "classic")
#: flips and quarter turns the learned detector is averaged over; the first, 1, is not sent (the default)
VIEWS = (1, 2, 4, 8)
SETTINGS_SERVER = "delineate/server"
LOG_TAG = "Delineate"

#: post-processors handed to QGIS; kept here so that Python does not collect them before QGIS runs them
_KEEP: list[QgsProcessingLayerPostProcessorInterface] = []


def tr(text: str) -> str:
    """Translated text."""
    return QCoreApplication.translate("Delineate", text)


class StyleLayer(QgsProcessingLayerPostProcessorInterface):
    """Applies one of the shipped QML styles to an output layer when QGIS loads it."""

    def __init__(self, qml: str) -> None:
        super().__init__()
        self.qml = qml

    def postProcessLayer(self, layer: Any, context: Any, feedback: Any) -> None:
        """Load the style onto the layer just loaded."""
        message, ok = layer.loadNamedStyle(self.qml)
        if not ok and feedback is not None:
            feedback.reportError(f"style {os.path.basename(self.qml)}: {message}")
        layer.triggerRepaint()


def style_output(context: QgsProcessingContext, dest_id: str, qml: str) -> None:
    """Style `dest_id` with `styles/qml` when it loads on completion (the toolbox, models)."""
    if context.willLoadLayerOnCompletion(dest_id):
        processor = StyleLayer(os.path.join(STYLES, qml))
        _KEEP.append(processor)
        context.layerToLoadOnCompletionDetails(dest_id).setPostProcessor(processor)


class Backend:
    """Where the work runs: a server (`client`), or here (`client` None)."""

    def __init__(self, client: Client | None) -> None:
        self.client = client

    def where(self) -> str:
        return self.client.base if self.client is not None else f"this machine ({local.python()})"

    def describe(self, process: str) -> dict[str, Any]:
        return self.client.describe(process) if self.client is not None else local.describe(process)

    def run(
        self,
        process: str,
        inputs: dict[str, Any],
        files: dict[str, str],
        outputs: tuple[str, ...],
        feedback: Any,
    ) -> dict[str, bytes]:
        sent = ", ".join(f"{name}={value}" for name, value in sorted(inputs.items()))
        feedback.pushInfo(f"{process} on {self.where()}: {sent}; files {', '.join(sorted(files))}")
        if self.client is not None:
            return self.client.run(process, inputs, files, outputs, feedback)
        return local.run(process, inputs, files, outputs, feedback)

    def trace(self, image: str, points: list[list[float]], resolution: float | None) -> dict[str, Any]:
        if self.client is None:
            return local.trace(image, points, resolution)
        body: dict[str, Any] = {"points": points}
        if resolution is not None:
            body["resolution"] = resolution
        try:
            return dict(
                self.client.json("POST", "/v1/trace", {**body, "image": {"href": os.path.abspath(image)}})
            )
        except DelineateError as err:
            if " 403 " not in f" {err} ":
                raise
            return dict(
                self.client.json("POST", "/v1/trace", {**body, "image": {"href": self.client.upload(image)}})
            )


class DelineateAlgorithm(QgsProcessingAlgorithm):
    """What the four algorithms share: the server parameters, errors as one line, the group."""

    SERVER = "SERVER"
    AUTHCFG = "AUTHCFG"
    REPORT = "REPORT"
    _name = ""
    _title = ""
    _help = ""

    def createInstance(self) -> DelineateAlgorithm:
        return type(self)()

    def name(self) -> str:
        return self._name

    def displayName(self) -> str:
        return tr(self._title)

    def shortHelpString(self) -> str:
        return tr(self._help) + tr(
            "<p>Runs on the Delineate server given (its API key from the authentication configuration: the "
            "key as the password of a Basic configuration); with no server, on this machine, in the Python "
            "of the delineate/python setting (or DELINEATE_PYTHON) that has the delineate package. Files the "
            "server cannot read are uploaded.</p>"
        )

    def add_server_parameters(self) -> None:
        default = QgsSettings().value(SETTINGS_SERVER, os.environ.get("DELINEATE_SERVER", "")) or ""
        self.addParameter(
            QgsProcessingParameterString(
                self.SERVER,
                tr("Delineate server URL (empty: run here)"),
                defaultValue=str(default),
                optional=True,
            )
        )
        self.addParameter(
            QgsProcessingParameterAuthConfig(
                self.AUTHCFG, tr("API key (authentication configuration)"), optional=True
            )
        )

    def add_report_parameter(self) -> None:
        """The optional JSON report file (``REPORT``)."""
        self.addParameter(
            QgsProcessingParameterFileDestination(
                self.REPORT, tr("Report (JSON)"), fileFilter="JSON (*.json)", optional=True,
                createByDefault=False,
            )
        )

    def backend(self, parameters: dict[str, Any], context: QgsProcessingContext) -> Backend:
        server = (self.parameterAsString(parameters, self.SERVER, context) or "").strip()
        if not server:
            if not local.available():
                raise DelineateError(
                    f"no Delineate server URL given, and {local.python()} cannot import delineate "
                    "(set DELINEATE_PYTHON or the delineate/python setting to a Python that has it)"
                )
            return Backend(None)
        key = api_key_from_authcfg(self.parameterAsString(parameters, self.AUTHCFG, context) or "")
        return Backend(Client(server, key))

    def processAlgorithm(
        self, parameters: dict[str, Any], context: QgsProcessingContext, feedback: Any
    ) -> dict[str, Any]:
        try:
            return self.work(parameters, context, feedback)
        except DelineateError as err:
            message = " ".join(str(err).split())
            QgsMessageLog.logMessage(f"{self.displayName()}: {message}", LOG_TAG, Qgis.Critical)
            raise QgsProcessingException(message) from None
        except QgsProcessingException:
            raise
        except Exception as err:  # a bug of ours: the traceback to the log, one line to the user
            import traceback

            QgsMessageLog.logMessage(traceback.format_exc(), LOG_TAG, Qgis.Critical)
            raise QgsProcessingException(
                f"{self.displayName()} failed: {type(err).__name__}: {' '.join(str(err).split())} "
                f"(details in the {LOG_TAG} log)"
            ) from None

    def work(
        self, parameters: dict[str, Any], context: QgsProcessingContext, feedback: Any
    ) -> dict[str, Any]:
        raise NotImplementedError

    # ------------------------------------------------------------------ inputs and outputs

    def raster_file(self, parameters: dict[str, Any], name: str, context: QgsProcessingContext) -> str | None:
        layer = self.parameterAsRasterLayer(parameters, name, context)
        if layer is None:
            return None
        path = layer.source().split("|")[0]
        if not os.path.isfile(path):
            raise DelineateError(
                f"{name}: the raster layer {layer.name()!r} is not a file ({layer.source()})"
            )
        return path

    def vector_file(self, parameters: dict[str, Any], name: str, context: QgsProcessingContext) -> str | None:
        """A vector input written to a temporary GeoJSON file (lon/lat), whatever its source."""
        source = self.parameterAsSource(parameters, name, context)
        if source is None:
            return None
        from qgis.core import QgsProcessingUtils

        path = QgsProcessingUtils.generateTempFilename(f"{name.lower()}.geojson")
        transform = QgsCoordinateTransform(source.sourceCrs(), WGS84, context.transformContext())
        names = source.fields().names()
        features = []
        for feature in source.getFeatures():
            geometry = feature.geometry()
            if not geometry.isNull() and source.sourceCrs().isValid():
                geometry.transform(transform)
            features.append(layers.geojson_of(geometry, {n: feature[n] for n in names}))
        try:
            with open(path, "w", encoding="utf-8") as fh:
                json.dump({"type": "FeatureCollection", "features": features}, fh, allow_nan=False)
        except OSError as err:
            raise DelineateError(f"{name}: cannot write {path}: {err.strerror}") from err
        return path

    def sink(
        self,
        parameters: dict[str, Any],
        name: str,
        context: QgsProcessingContext,
        fields: QgsFields,
        wkb_type: int,
        crs: QgsCoordinateReferenceSystem,
        features: list[QgsFeature],
    ) -> str:
        sink, dest_id = self.parameterAsSink(parameters, name, context, fields, wkb_type, crs)
        if sink is None:
            raise DelineateError(f"{name}: cannot create the output layer")
        if features and not sink.addFeatures(features, QgsFeatureSink.FastInsert):
            raise DelineateError(f"{name}: cannot write the features: {sink.lastError()}")
        return str(dest_id)


def _geojson(data: bytes, what: str) -> dict[str, Any]:
    try:
        doc = json.loads(data.decode("utf-8"))
    except ValueError as err:
        raise DelineateError(f"the {what} is not JSON") from err
    if not isinstance(doc, dict):
        raise DelineateError(f"the {what} is not a JSON object")
    return doc


def _choices(schema: dict[str, Any]) -> list[Any]:
    """The enumerated values a JSON schema allows, its alternatives' (oneOf, anyOf) included."""
    found = list(schema.get("enum") or [])
    for key in ("oneOf", "anyOf"):
        for alternative in schema.get(key) or []:
            if isinstance(alternative, dict):
                found += _choices(alternative)
    return found


def _dig(doc: Any, *keys: str) -> float | None:
    for key in keys:
        if not isinstance(doc, dict):
            return None
        doc = doc.get(key)
    return float(doc) if isinstance(doc, (int, float)) and not isinstance(doc, bool) else None


class ExtractRoads(DelineateAlgorithm):
    """The road job: an orthophoto (and DEM/DSM) in, the road graph's edges and vertices out."""

    INPUT, DEM, DSM = "INPUT", "DEM", "DSM"
    RESOLUTION, OPERATING_POINT, DETECTOR, VIEWS = "RESOLUTION", "OPERATING_POINT", "DETECTOR", "VIEWS"
    EDGES, VERTICES = "EDGES", "VERTICES"
    _name, _title = "extractroads", "Extract roads"
    _help = (
        "<p>The road network of an orthophoto as a topological graph: edges (lines with every attribute of "
        "the job's roads output: confidence, dubious, flags, width, ...; lists as comma-separated text) and "
        "vertices (the vertices output, with their degree). "
        "A DEM (and DSM) adds the 3-D refinement. The detector auto leaves its choice to the server; learned "
        "or classic asks for that one. Views above 1 average the learned detector over that many flips and "
        "quarter turns of each tile (8: better evidence, about seven times the detector's time). Progress "
        "follows the job's; cancelling dismisses it.</p>"
    )

    def initAlgorithm(self, config: Any = None) -> None:
        self.addParameter(QgsProcessingParameterRasterLayer(self.INPUT, tr("Orthophoto")))
        self.addParameter(
            QgsProcessingParameterRasterLayer(self.DEM, tr("DEM (3-D refinement)"), optional=True)
        )
        self.addParameter(
            QgsProcessingParameterRasterLayer(self.DSM, tr("DSM (needs the DEM)"), optional=True)
        )
        self.addParameter(
            QgsProcessingParameterNumber(
                self.RESOLUTION,
                tr("Line-finding resolution (m per pixel; empty: the detector's default)"),
                QgsProcessingParameterNumber.Double,
                optional=True,
                minValue=1.0,  # 1–8 m with the learned detector, 2–8 m with the classic one
                maxValue=8.0,
            )
        )
        self.addParameter(
            QgsProcessingParameterEnum(
                self.OPERATING_POINT, tr("Operating point"), options=list(OPERATING_POINTS), defaultValue=1
            )
        )
        self.addParameter(
            QgsProcessingParameterEnum(
                self.DETECTOR,
                tr("Detector (auto: the server's default)"),
                options=list(DETECTORS),
                defaultValue=0,
            )
        )
        self.addParameter(
            QgsProcessingParameterEnum(
                self.VIEWS,
                tr("Learned detector views (flips and quarter turns averaged)"),
                options=[str(v) for v in VIEWS],
                defaultValue=0,
            )
        )
        self.add_server_parameters()
        self.addParameter(
            QgsProcessingParameterFeatureSink(self.EDGES, tr("Road edges"), QgsProcessing.TypeVectorLine)
        )
        self.addParameter(
            QgsProcessingParameterFeatureSink(
                self.VERTICES, tr("Road vertices"), QgsProcessing.TypeVectorPoint
            )
        )
        self.add_report_parameter()
        self.addOutput(QgsProcessingOutputNumber("EDGE_COUNT", tr("Edges")))
        self.addOutput(QgsProcessingOutputNumber("VERTEX_COUNT", tr("Vertices")))

    def work(
        self, parameters: dict[str, Any], context: QgsProcessingContext, feedback: Any
    ) -> dict[str, Any]:
        backend = self.backend(parameters, context)
        files = {"image": self.raster_file(parameters, self.INPUT, context)}
        for key, name in ((self.DEM, "dem"), (self.DSM, "dsm")):
            path = self.raster_file(parameters, key, context)
            if path is not None:
                files[name] = path
        inputs: dict[str, Any] = {
            "operating_point": OPERATING_POINTS[
                self.parameterAsEnum(parameters, self.OPERATING_POINT, context)
            ],
        }
        if parameters.get(self.RESOLUTION) not in (None, ""):  # empty: the server's, by detector
            inputs["resolution"] = self.parameterAsDouble(parameters, self.RESOLUTION, context)
        detector = DETECTORS[self.parameterAsEnum(parameters, self.DETECTOR, context)]
        if detector != DETECTORS[0]:  # auto sends nothing: the server's own default
            declared = backend.describe("road-extraction").get("inputs", {})
            if "detector" not in declared:
                raise DelineateError(
                    f"the road extraction of {backend.where()} has no detector input: choose auto"
                )
            allowed = _choices(declared["detector"].get("schema") or {})
            if allowed and detector not in allowed:
                raise DelineateError(
                    f"the road extraction of {backend.where()} has no detector {detector!r}: it has "
                    f"{', '.join(map(str, allowed))}"
                )
            inputs["detector"] = detector
        views = VIEWS[self.parameterAsEnum(parameters, self.VIEWS, context)]
        if views != VIEWS[0]:  # one view sends nothing: the server's default
            if "views" not in backend.describe("road-extraction").get("inputs", {}):
                raise DelineateError(f"the road extraction of {backend.where()} has no views input: choose 1")
            inputs["views"] = views
        got = backend.run(
            "road-extraction",
            inputs,
            {k: v for k, v in files.items() if v},
            ("roads", "vertices", "report"),
            feedback,
        )
        for name in ("roads", "vertices"):
            if name not in got:
                raise DelineateError(f"the road job has no {name} output")
        edges = _geojson(got["roads"], "road edges").get("features") or []
        vertices = _geojson(got["vertices"], "road vertices").get("features") or []
        edge_fields, vertex_fields = layers.fields_of(edges), layers.fields_of(vertices)
        edge_features = layers.features_of(edges, edge_fields)
        vertex_features = layers.features_of(vertices, vertex_fields)
        if feedback.isCanceled():
            raise DelineateError("cancelled")
        # everything has arrived: only now are the layers made
        out_edges = self.sink(
            parameters,
            self.EDGES,
            context,
            edge_fields,
            layers.wkb_type_of(edges, QgsWkbTypes.LineString),
            WGS84,
            edge_features,
        )
        out_vertices = self.sink(
            parameters,
            self.VERTICES,
            context,
            vertex_fields,
            layers.wkb_type_of(vertices, QgsWkbTypes.Point),
            WGS84,
            vertex_features,
        )
        style_output(context, out_edges, "edges.qml")
        style_output(context, out_vertices, "vertices.qml")
        results: dict[str, Any] = {
            self.EDGES: out_edges,
            self.VERTICES: out_vertices,
            "EDGE_COUNT": len(edges),
            "VERTEX_COUNT": len(vertices),
        }
        report_path = self.parameterAsFileOutput(parameters, self.REPORT, context)
        if report_path and "report" in got:
            with open(report_path, "wb") as fh:
                fh.write(got["report"])
            results[self.REPORT] = report_path
        feedback.pushInfo(f"{len(edges)} edges, {len(vertices)} vertices from {backend.where()}")
        return results


class EvaluateRoads(DelineateAlgorithm):
    """Derived and reference road lines in; the report's figures and the TP/FP/FN pieces out."""

    DERIVED, REFERENCE, DONT_EVALUATE = "DERIVED", "REFERENCE", "DONT_EVALUATE"
    TOLERANCE, APLS_SNAP, PIECES = "TOLERANCE", "APLS_SNAP", "PIECES"
    FIGURES: ClassVar[dict[str, tuple[str, tuple[str, ...]]]] = {
        "COMPLETENESS": ("Completeness", ("completeness",)),
        "CORRECTNESS": ("Correctness", ("correctness",)),
        "QUALITY": ("Quality", ("quality",)),
        "APLS": ("APLS", ("apls", "apls")),
        "JUNCTION_RECALL": ("Junction recall", ("junctions", "recall")),
        "JUNCTION_PRECISION": ("Junction precision", ("junctions", "precision")),
        "OFFSET_RMS_M": ("Centre-line offset RMS (m)", ("centerline_offset_m", "rms")),
    }
    _name, _title = "evaluateroads", "Evaluate roads"
    _help = (
        "<p>Scores derived road lines against reference ones by the buffer method (completeness, "
        "correctness, quality), APLS, junctions and centre-line offset; the matched (TP), false (FP) and "
        "missed (FN) pieces as a layer. Polygons of a don't-evaluate layer are left out on both sides.</p>"
    )

    def initAlgorithm(self, config: Any = None) -> None:
        line = [QgsProcessing.TypeVectorLine]
        self.addParameter(QgsProcessingParameterFeatureSource(self.DERIVED, tr("Derived roads"), line))
        self.addParameter(QgsProcessingParameterFeatureSource(self.REFERENCE, tr("Reference roads"), line))
        self.addParameter(
            QgsProcessingParameterFeatureSource(
                self.DONT_EVALUATE,
                tr("Don't-evaluate regions"),
                [QgsProcessing.TypeVectorPolygon],
                optional=True,
            )
        )
        self.addParameter(
            QgsProcessingParameterNumber(
                self.TOLERANCE,
                tr("Tolerance (m)"),
                QgsProcessingParameterNumber.Double,
                defaultValue=8.0,
                minValue=0.001,
                maxValue=1000.0,
            )
        )
        self.addParameter(
            QgsProcessingParameterNumber(
                self.APLS_SNAP,
                tr("APLS snap distance (m)"),
                QgsProcessingParameterNumber.Double,
                defaultValue=4.0,
                minValue=0.001,
                maxValue=1000.0,
            )
        )
        self.add_server_parameters()
        self.addParameter(
            QgsProcessingParameterFeatureSink(
                self.PIECES, tr("TP/FP/FN pieces"), QgsProcessing.TypeVectorLine
            )
        )
        self.add_report_parameter()
        for key, (title, _) in self.FIGURES.items():
            self.addOutput(QgsProcessingOutputNumber(key, tr(title)))

    def work(
        self, parameters: dict[str, Any], context: QgsProcessingContext, feedback: Any
    ) -> dict[str, Any]:
        backend = self.backend(parameters, context)
        files = {
            "derived": self.vector_file(parameters, self.DERIVED, context),
            "reference": self.vector_file(parameters, self.REFERENCE, context),
        }
        dont = self.vector_file(parameters, self.DONT_EVALUATE, context)
        if dont is not None:
            files["dont_evaluate"] = dont
        inputs = {
            "tolerance": self.parameterAsDouble(parameters, self.TOLERANCE, context),
            "apls_snap": self.parameterAsDouble(parameters, self.APLS_SNAP, context),
        }
        got = backend.run(
            "evaluation", inputs, {k: v for k, v in files.items() if v}, ("report", "pieces"), feedback
        )
        report = _geojson(got.get("report", b"{}"), "evaluation report")
        pieces = _geojson(got["pieces"], "pieces").get("features", []) if "pieces" in got else []
        fields = layers.fields_of(pieces, first=("class", "side", "length_m"))
        out = self.sink(
            parameters,
            self.PIECES,
            context,
            fields,
            layers.wkb_type_of(pieces, QgsWkbTypes.LineString),
            WGS84,
            layers.features_of(pieces, fields),
        )
        style_output(context, out, "pieces.qml")
        results: dict[str, Any] = {self.PIECES: out}
        for key, (title, path) in self.FIGURES.items():
            results[key] = _dig(report, *path)
            if results[key] is not None:
                feedback.pushInfo(f"{title}: {results[key]:.4g}")
        report_path = self.parameterAsFileOutput(parameters, self.REPORT, context)
        if report_path:
            with open(report_path, "wb") as fh:
                fh.write(got.get("report", b"{}"))
            results[self.REPORT] = report_path
        return results


class TraceRoad(DelineateAlgorithm):
    """A raster and the clicked points (in order) in; the traced road out."""

    INPUT, POINTS, RESOLUTION, OUTPUT = "INPUT", "POINTS", "RESOLUTION", "OUTPUT"
    _name, _title = "traceroad", "Trace road"
    _help = (
        "<p>The least-cost road on the image through the points of a point layer, in the order of their "
        "features (the clicks in order): the traced line with its length, cost and support.</p>"
    )

    def initAlgorithm(self, config: Any = None) -> None:
        self.addParameter(QgsProcessingParameterRasterLayer(self.INPUT, tr("Orthophoto")))
        self.addParameter(
            QgsProcessingParameterFeatureSource(
                self.POINTS, tr("Points along the road (in order)"), [QgsProcessing.TypeVectorPoint]
            )
        )
        self.addParameter(
            QgsProcessingParameterNumber(
                self.RESOLUTION,
                tr("Trace resolution (m; empty: the image's)"),
                QgsProcessingParameterNumber.Double,
                optional=True,
                minValue=0.1,
                maxValue=100.0,
            )
        )
        self.add_server_parameters()
        self.addParameter(
            QgsProcessingParameterFeatureSink(self.OUTPUT, tr("Traced road"), QgsProcessing.TypeVectorLine)
        )

    def work(
        self, parameters: dict[str, Any], context: QgsProcessingContext, feedback: Any
    ) -> dict[str, Any]:
        backend = self.backend(parameters, context)
        image = self.raster_file(parameters, self.INPUT, context)
        source = self.parameterAsSource(parameters, self.POINTS, context)
        transform = QgsCoordinateTransform(source.sourceCrs(), WGS84, context.transformContext())
        points: list[list[float]] = []
        for feature in source.getFeatures():
            geometry = feature.geometry()
            if geometry.isNull() or geometry.isEmpty():
                continue
            for vertex in geometry.vertices():
                p = transform.transform(QgsPointXY(vertex.x(), vertex.y()))
                points.append([p.x(), p.y()])
        if len(points) < 2:
            raise DelineateError(f"tracing needs two or more points, the point layer has {len(points)}")
        resolution = parameters.get(self.RESOLUTION)
        resolution = (
            None if resolution in (None, "") else self.parameterAsDouble(parameters, self.RESOLUTION, context)
        )
        assert image is not None
        feature = backend.trace(image, points, resolution)
        fields = layers.fields_of([feature])
        out = self.sink(
            parameters,
            self.OUTPUT,
            context,
            fields,
            layers.wkb_type_of([feature], QgsWkbTypes.LineString),
            WGS84,
            layers.features_of([feature], fields),
        )
        return {self.OUTPUT: out}


class StereoMatches(DelineateAlgorithm):
    """Two rasters in; the certified matches as points at their left position."""

    LEFT, RIGHT, MATCHES, OUTPUT = "LEFT", "RIGHT", "MATCHES", "OUTPUT"
    _name, _title = "stereomatches", "Stereo matches"
    _help = (
        "<p>Certified stereo correspondences between two images. Each match is a point at its left "
        "position (the centre of the left pixel, on the left image's grid), with the left and right pixel "
        "positions, the certainty and the label as attributes.</p>"
    )

    def initAlgorithm(self, config: Any = None) -> None:
        self.addParameter(QgsProcessingParameterRasterLayer(self.LEFT, tr("Left image")))
        self.addParameter(QgsProcessingParameterRasterLayer(self.RIGHT, tr("Right image")))
        self.addParameter(
            QgsProcessingParameterNumber(
                self.MATCHES,
                tr("Matches sought (empty: as many as the pair's size and texture allow)"),
                QgsProcessingParameterNumber.Integer,
                optional=True,
                minValue=1,
                maxValue=100000,
            )
        )
        self.add_server_parameters()
        self.addParameter(
            QgsProcessingParameterFeatureSink(self.OUTPUT, tr("Matches"), QgsProcessing.TypeVectorPoint)
        )

    def work(
        self, parameters: dict[str, Any], context: QgsProcessingContext, feedback: Any
    ) -> dict[str, Any]:
        backend = self.backend(parameters, context)
        left_layer = self.parameterAsRasterLayer(parameters, self.LEFT, context)
        files = {
            "left": self.raster_file(parameters, self.LEFT, context),
            "right": self.raster_file(parameters, self.RIGHT, context),
        }
        inputs: dict[str, Any] = {"dense": False}
        if parameters.get(self.MATCHES) not in (None, ""):  # empty: the server's own default (auto)
            if "matches" not in backend.describe("stereo-matching").get("inputs", {}):
                raise DelineateError(
                    f"the stereo matching of {backend.where()} has no matches input: leave it empty"
                )
            inputs["matches"] = self.parameterAsInt(parameters, self.MATCHES, context)
        got = backend.run(
            "stereo-matching", inputs, {k: v for k, v in files.items() if v}, ("matches",), feedback
        )
        matches = _geojson(got.get("matches", b"{}"), "matches").get("matches") or []
        extent = left_layer.extent()
        xres = extent.width() / left_layer.width()
        yres = extent.height() / left_layer.height()
        fields = QgsFields()
        for name, kind in (
            ("left_x", QVariant.Double),
            ("left_y", QVariant.Double),
            ("right_x", QVariant.Double),
            ("right_y", QVariant.Double),
            ("certainty", QVariant.Double),
            ("label", QVariant.String),
        ):
            fields.append(QgsField(name, kind))
        features = []
        for match in matches:
            (lx, ly), (rx, ry) = match["left"], match["right"]
            feature = QgsFeature(fields)
            feature.setAttributes(
                [float(lx), float(ly), float(rx), float(ry), float(match["certainty"]), match.get("label")]
            )
            feature.setGeometry(
                QgsGeometry.fromPointXY(
                    QgsPointXY(extent.xMinimum() + (lx + 0.5) * xres, extent.yMaximum() - (ly + 0.5) * yres)
                )
            )
            features.append(feature)
        out = self.sink(
            parameters, self.OUTPUT, context, fields, QgsWkbTypes.Point, left_layer.crs(), features
        )
        feedback.pushInfo(f"{len(features)} matches from {backend.where()}")
        return {self.OUTPUT: out}


ALGORITHMS = (ExtractRoads, EvaluateRoads, TraceRoad, StereoMatches)

/* Delineate viewer: editing a road job's graph with the service's editing API.
 *
 * Tools: add a road traced between two clicked points (a), delete an edge by clicking it (d),
 * join two vertices (j), move a vertex (m: the vertex, then its place), split an edge where it
 * is clicked (s: a new vertex there), follow a road from a click towards a second click
 * (f: POST /v1/follow, added as a road), undo (u or Ctrl+Z), the next dubious edge (n),
 * cancel (Esc). Each edit
 * is a new version of the caller's graph (POST /jobs/{id}/graph/edits, /graph/undo, made on the
 * version shown: base_version); the layer is redrawn from the answer and, when the job had a
 * reference, the scores are computed again (POST /jobs/{id}/graph/evaluate).
 * The section stays hidden on a server without the editing API (its OpenAPI document has no
 * /jobs/{jobId}/graph). Tests read document.body.dataset.graphVersion and window.delineate.editor.
 */
(function () {
  "use strict";

  const viewer = window.delineate;
  const $ = (id) => document.getElementById(id);
  const HINTS = {
    idle: "a: add a road · d: delete an edge · j: join · m: move a vertex · s: split an edge · " +
          "f: follow a road · u: undo · n: next dubious",
    add: "Click the two ends of the road to add (it is traced on the image). Esc cancels.",
    delete: "Click an edge to delete it. Esc cancels.",
    join: "Click two vertices to join them. Esc cancels.",
    move: "Click a vertex, then where it should be. Esc cancels.",
    split: "Click an edge where it should be split (a new vertex there). Esc cancels.",
    follow: "Click a point on a road, then a point ahead along it. Esc cancels.",
  };
  const TOOLS = [["add", "edit-add"], ["delete", "edit-delete"], ["join", "edit-join"], ["move", "edit-move"],
                 ["split", "edit-split"], ["follow", "edit-follow"]];
  const MAX_POINTS = 200;  // of an added road (the API's limit)
  const editor = { available: null, job: null, version: null, mode: "idle", points: [], marks: null,
                   dubious: [], next: 0, busy: false, hasReference: false };

  async function editingAvailable() {
    if (editor.available === null) {
      try {
        const doc = await (await fetch("openapi.json")).json();
        editor.available = Boolean(doc.paths && doc.paths["/jobs/{jobId}/graph/edits"]);
      } catch (err) {
        editor.available = false;
      }
    }
    return editor.available;
  }

  function say(text, isError) {
    $("edit-state").textContent = text;
    $("edit-state").className = isError ? "error" : "muted";
  }

  // ------------------------------------------------------------------ modes and pending clicks

  function clearMarks() {
    if (editor.marks) viewer.map.removeLayer(editor.marks);
    editor.marks = null;
    editor.points = [];
  }

  function setMode(mode) {
    clearMarks();
    editor.mode = editor.mode === mode ? "idle" : mode;  // the same key again leaves the tool
    for (const [name, id] of TOOLS) {
      if ($(id)) $(id).classList.toggle("active", editor.mode === name);
    }
    viewer.map.getContainer().style.cursor = editor.mode === "idle" ? "" : "crosshair";
    document.body.dataset.editMode = editor.mode;
    say(HINTS[editor.mode]);
  }

  function mark(latlng) {
    if (!editor.marks) editor.marks = L.layerGroup().addTo(viewer.map);
    L.circleMarker(latlng, { radius: 6, color: "#000", weight: 2, fillColor: "#ffd54f", fillOpacity: 1 })
      .addTo(editor.marks);
    if (editor.points.length > 1) {
      L.polyline(editor.points.map(([lon, lat]) => [lat, lon]), { color: "#ffd54f", dashArray: "4 4" })
        .addTo(editor.marks);
    }
  }

  // ------------------------------------------------------------------ talking to the API

  async function send(path, body) {
    const response = await viewer.api(`jobs/${editor.job}/graph/${path}`, {
      method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body) });
    return response.json();
  }

  async function edit(body, what) {
    if (editor.busy) return;
    editor.busy = true;
    say(`${what}…`);
    try {
      const done = await send(body === null ? "undo" : "edits",
                              Object.assign({ base_version: editor.version }, body || {}));
      show(done.version, done.graph);
      say(`${what}: version ${done.version}. ${HINTS[editor.mode]}`);
      evaluate();
    } catch (err) {
      say(`${what} failed: ${err.message}`, true);
      if (err.status === 409) await reload();  // the graph moved on (another tab?): show where it is
    } finally {
      editor.busy = false;
      clearMarks();
    }
  }

  async function evaluate() {
    if (!editor.hasReference) return;
    const scores = $("edit-scores");
    scores.innerHTML = '<p class="muted">evaluating…</p>';
    try {
      const report = await send("evaluate", {});
      if (report.graph_version !== editor.version) return;  // an older answer
      scores.innerHTML = `<h3>Scores of version ${report.graph_version}</h3>${viewer.scoresTable(report)}`;
      scores.dataset.version = String(report.graph_version);
    } catch (err) {
      scores.innerHTML = `<p class="error">evaluation failed: ${viewer.esc(err.message)}</p>`;
    }
  }

  async function reload() {
    const response = await viewer.api(`jobs/${editor.job}/graph`);
    show(Number(response.headers.get("X-Graph-Version")), await response.json());
  }

  // ------------------------------------------------------------------ drawing a version

  function show(version, graph) {
    const layer = viewer.view.layers["Road graph"];
    layer.clearLayers();
    layer.addData(graph);
    editor.version = version;
    listDubious(graph);
    viewer.downloads = { geojson: `jobs/${editor.job}/graph?f=geojson`, gpkg: `jobs/${editor.job}/graph?f=gpkg` };
    $("edit-version").textContent = `version ${version}`;
    document.body.dataset.graphVersion = String(version);
  }

  function edgeLayer(edgeId) {
    return viewer.view.layers["Road graph"].getLayers().find(
      (l) => l.feature.properties.kind === "road" && l.feature.properties.edge_id === edgeId);
  }

  function listDubious(graph) {
    editor.dubious = graph.features.filter((f) => f.properties.kind === "road" && f.properties.dubious)
      .sort((a, b) => (a.properties.confidence || 0) - (b.properties.confidence || 0));
    editor.next = 0;
    const list = $("dubious");
    list.innerHTML = "";
    editor.dubious.forEach((f, i) => {
      const li = document.createElement("li");
      const p = f.properties;
      li.dataset.edgeId = String(p.edge_id);
      li.textContent = `edge ${p.edge_id} (${Number(p.confidence || 0).toFixed(2)}): ${(p.flags || []).join(", ")}`;
      li.addEventListener("click", () => review(i));
      list.appendChild(li);
    });
    if (!editor.dubious.length) list.innerHTML = '<li class="muted">none</li>';
  }

  /** Zoom to the i-th dubious edge and make it stand out. */
  function review(i) {
    if (!editor.dubious.length) return;
    const k = ((i % editor.dubious.length) + editor.dubious.length) % editor.dubious.length;
    editor.next = k + 1;
    const edgeId = editor.dubious[k].properties.edge_id;
    const layer = edgeLayer(edgeId);
    for (const li of $("dubious").children) li.classList.toggle("current", li.dataset.edgeId === String(edgeId));
    if (!layer) return;
    viewer.map.fitBounds(layer.getBounds().pad(1.5), { maxZoom: 18 });
    layer.setStyle({ weight: 8 });
    layer.bringToFront();
    setTimeout(() => { if (viewer.view.layers["Road graph"].hasLayer(layer)) layer.setStyle({ weight: 3 }); },
               1500);
    document.body.dataset.reviewing = String(edgeId);
  }

  // ------------------------------------------------------------------ clicks and keys

  /** A click of the add tool: one end of the road (on a vertex: exactly there). */
  function addPoint(latlng) {
    if (editor.busy) return;
    editor.points.push([latlng.lng, latlng.lat]);
    mark(latlng);
    if (editor.points.length === 2) {
      edit({ action: "add_edge", points: editor.points, trace: true }, "adding a road");
    } else {
      say("Now click the other end of the road. Esc cancels.");
    }
  }

  /** The follow tool: a seed, then a point ahead; the road found is added as an edge. */
  async function followPoint(latlng) {
    if (editor.busy) return;
    editor.points.push([latlng.lng, latlng.lat]);
    mark(latlng);
    if (editor.points.length < 2) { say("Now click a point ahead along the road. Esc cancels."); return; }
    const [seed, towards] = editor.points;
    let line;
    try {
      say("following the road…");
      line = await (await viewer.api("v1/follow", {
        method: "POST", headers: { "Content-Type": "application/json" },
        body: JSON.stringify({ job: editor.job, seed, towards }) })).json();
    } catch (err) {
      say(`following failed: ${err.message}`, true);
      clearMarks();
      return;
    }
    const coords = line.geometry.coordinates.map((c) => [c[0], c[1]]);
    const step = Math.max(1, Math.ceil(coords.length / MAX_POINTS));
    const points = coords.filter((c, i) => i % step === 0 || i === coords.length - 1);
    if (points.length < 2) { say("no road found there", true); clearMarks(); return; }
    await edit({ action: "add_edge", points, trace: false },
               `adding the followed road (${Math.round(line.properties.length_m || 0)} m)`);
  }

  viewer.map.on("click", (ev) => {
    if (editor.mode === "add") addPoint(ev.latlng);
    else if (editor.mode === "follow") followPoint(ev.latlng);
    else if (editor.mode === "move" && editor.points.length === 1) {
      const vertex = editor.points[0];
      edit({ action: "move_vertex", vertex_id: vertex, to: [ev.latlng.lng, ev.latlng.lat] },
           `moving vertex ${vertex}`);
    }
  });

  viewer.onFeatureClick = (feature, layer, ev) => {
    const p = feature.properties || {};
    if (editor.mode === "add") {
      addPoint(p.kind === "vertex" ? layer.getLatLng() : ev.latlng);
      return true;
    }
    if (editor.mode === "delete" && p.kind === "road") {
      edit({ action: "delete_edge", edge_id: p.edge_id }, `deleting edge ${p.edge_id}`);
      return true;
    }
    if (editor.mode === "split" && p.kind === "road") {
      edit({ action: "split_edge", edge_id: p.edge_id, at: [ev.latlng.lng, ev.latlng.lat] },
           `splitting edge ${p.edge_id}`);
      return true;
    }
    if (editor.mode === "follow") {
      followPoint(ev.latlng);
      return true;
    }
    if (editor.mode === "move" && p.kind === "vertex" && editor.points.length === 0) {
      editor.points.push(p.vertex_id);
      mark(layer.getLatLng());
      say(`vertex ${p.vertex_id}: now click where it should be. Esc cancels.`);
      return true;
    }
    if (editor.mode === "move" && editor.points.length === 1) return false;  // the map click moves it
    if (editor.mode === "join" && p.kind === "vertex") {
      editor.points.push(p.vertex_id);
      if (editor.points.length === 2) {
        const [a, b] = editor.points;
        edit({ action: "join", a, b, trace: true }, `joining vertices ${a} and ${b}`);
      } else {
        say(`vertex ${p.vertex_id}: now click the other vertex. Esc cancels.`);
      }
      return true;
    }
    return editor.mode !== "idle";  // a click in a tool does not reach the map
  };

  document.addEventListener("keydown", (ev) => {
    if (!editor.job || $("edit-section").hidden) return;
    if (ev.target.closest && ev.target.closest("input, select, textarea")) return;
    const key = ev.key.toLowerCase();
    if ((ev.ctrlKey || ev.metaKey) && key === "z") { ev.preventDefault(); edit(null, "undoing"); return; }
    if (ev.ctrlKey || ev.metaKey || ev.altKey) return;
    const actions = { a: () => setMode("add"), d: () => setMode("delete"), j: () => setMode("join"),
                      m: () => setMode("move"), s: () => setMode("split"), f: () => setMode("follow"),
                      u: () => edit(null, "undoing"), n: () => review(editor.next),
                      escape: () => { editor.mode = "idle"; setMode("idle"); } };
    if (actions[key]) { ev.preventDefault(); actions[key](); }
  });

  $("edit-add").addEventListener("click", () => setMode("add"));
  $("edit-delete").addEventListener("click", () => setMode("delete"));
  $("edit-join").addEventListener("click", () => setMode("join"));
  $("edit-move").addEventListener("click", () => setMode("move"));
  $("edit-split").addEventListener("click", () => setMode("split"));
  $("edit-follow").addEventListener("click", () => setMode("follow"));
  $("edit-undo").addEventListener("click", () => edit(null, "undoing"));
  $("edit-next").addEventListener("click", () => review(editor.next));
  $("edit-evaluate").addEventListener("click", () => evaluate());

  // ------------------------------------------------------------------ a job is opened

  viewer.onJobLoaded = async (jobId, roads, report) => {
    editor.job = null;
    clearMarks();
    $("edit-section").hidden = true;
    $("edit-scores").innerHTML = "";
    if (!(await editingAvailable())) return;
    editor.job = jobId;
    editor.hasReference = Boolean(report && report.evaluation);
    $("edit-evaluate").disabled = !editor.hasReference;
    await reload();
    $("edit-section").hidden = false;
    editor.mode = "idle";
    setMode("idle");
    if (editor.version > 0) evaluate();  // an edited graph: its own scores
  };

  viewer.editor = Object.assign(editor, { setMode, review, reload });
})();

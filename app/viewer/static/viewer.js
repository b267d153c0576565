/* Delineate viewer: the caller's jobs, a road job on its orthophoto, the report, downloads, submission.
 *
 * Everything goes through the service's own API (relative URLs, so the page works behind a prefix),
 * with the API key from localStorage in the X-API-Key header, as every other client sends it.
 * Pictures and downloads are fetched with the key and handed to Leaflet / the browser as blob URLs.
 * Tests read window.delineate (the map, its layers) and document.body.dataset (started, ready).
 */
(function () {
  "use strict";

  const KEY_STORE = "delineate.apiKey";
  const POLL_MS = 1000;
  const FINISHED = ["successful", "failed", "dismissed"];
  const $ = (id) => document.getElementById(id);
  const ESCAPES = { "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;" };
  /** Text made safe to put into HTML (tooltips, tables). */
  const esc = (text) => String(text).replace(/[&<>"']/g, (c) => ESCAPES[c]);

  const viewer = {};
  const state = { key: localStorage.getItem(KEY_STORE) || "", jobs: new Map(), current: null,
                  polling: null, blobs: [] };

  // ------------------------------------------------------------------ the API

  class ApiError extends Error {
    constructor(status, detail) { super(detail); this.status = status; }
  }

  async function api(path, options) {
    const opts = Object.assign({}, options || {});
    opts.headers = Object.assign({}, opts.headers || {});
    if (state.key) opts.headers["X-API-Key"] = state.key;
    const response = await fetch(path, opts);
    if (!response.ok) {
      let detail = response.statusText;
      try { detail = (await response.json()).detail || detail; } catch (err) { /* not JSON */ }
      throw new ApiError(response.status, detail);
    }
    return response;
  }

  async function getJSON(path) { return (await api(path)).json(); }

  async function blobURL(path) {
    const url = URL.createObjectURL(await (await api(path)).blob());
    state.blobs.push(url);
    return url;
  }

  // ------------------------------------------------------------------ colours (as the PNG pictures)

  function confidenceColour(c) {
    const v = Math.min(1, Math.max(0, Number(c) || 0));
    if (v < 0.5) return `rgb(220,${Math.round(400 * v)},0)`;
    return `rgb(${Math.round(220 * (1 - 2 * (v - 0.5)))},200,0)`;
  }
  const DEGREE_COLOURS = { 1: "#ff8c00", 2: "#a0a0a0", 3: "#0050c8", 4: "#a000a0" };
  const degreeColour = (d) => DEGREE_COLOURS[Math.min(4, Math.max(1, d || 1))];
  const CLASS_COLOURS = { tp: "#00aa00", fp: "#e10000", fn: "#0046e1" };

  // ------------------------------------------------------------------ the map

  const map = L.map("map", { zoomSnap: 0.25 }).setView([20, 0], 2);
  L.control.scale({ imperial: false }).addTo(map);
  const legend = L.control({ position: "bottomright" });
  legend.onAdd = function () {
    const div = L.DomUtil.create("div", "legend");
    div.innerHTML = [
      `<i style="color:${confidenceColour(1)}"></i>confident edge`,
      `<i style="color:${confidenceColour(0.3)}"></i>weak edge`,
      `<i class="dash" style="color:#777"></i>dubious`,
      `<i class="dot" style="background:${DEGREE_COLOURS[1]}"></i>dead end`,
      `<i class="dot" style="background:${DEGREE_COLOURS[3]}"></i>T-junction`,
      `<i class="dot" style="background:${DEGREE_COLOURS[4]}"></i>crossing`,
      `<i style="color:${CLASS_COLOURS.tp}"></i>TP <i style="color:${CLASS_COLOURS.fp}"></i>FP ` +
        `<i style="color:${CLASS_COLOURS.fn}"></i>FN`,
    ].join("<br>");
    return div;
  };
  legend.addTo(map);

  const view = { layers: {}, control: null };

  function edgeStyle(feature) {
    const p = feature.properties || {};
    if (p.kind === "vertex") {  // the style option reaches the circle markers too
      return { color: "#282828", weight: 1, fillOpacity: 1, fillColor: degreeColour(p.degree), dashArray: null };
    }
    return { color: confidenceColour(p.confidence), weight: 3, opacity: 0.95,
             dashArray: p.dubious ? "7 6" : null };
  }

  function vertexMarker(feature, latlng) {
    return L.circleMarker(latlng, { radius: 4, color: "#282828", weight: 1, fillOpacity: 1,
                                    fillColor: degreeColour((feature.properties || {}).degree) });
  }

  function describe(p) {
    if (p.kind === "vertex") return `vertex ${p.vertex_id}, degree ${p.degree}`;
    const flags = (p.flags || []).join(", ");
    const conf = p.confidence === undefined || p.confidence === null ? "" : `, confidence ${p.confidence}`;
    return `edge ${p.edge_id}${conf}, ${Math.round(p.length_m || 0)} m${flags ? " — " + flags : ""}`;
  }

  /** The road graph as a Leaflet layer (one layer per feature); used again by the editor. */
  function graphLayer(geojson) {
    return L.geoJSON(geojson, {
      style: edgeStyle,
      pointToLayer: vertexMarker,
      onEachFeature: (feature, layer) => {
        layer.bindTooltip(esc(describe(feature.properties || {})), { sticky: true });
        layer.on("click", (ev) => {
          if (viewer.onFeatureClick && viewer.onFeatureClick(feature, layer, ev)) L.DomEvent.stop(ev);
        });
      },
    });
  }

  function linesLayer(geojson, colour, weight) {
    return L.geoJSON(geojson, { style: () => ({ color: colour, weight: weight, opacity: 0.9 }),
                                pointToLayer: (f, latlng) => L.circleMarker(latlng, { radius: 2 }) });
  }

  function clearJob() {
    for (const layer of Object.values(view.layers)) map.removeLayer(layer);
    if (view.control) map.removeControl(view.control);
    view.layers = {};
    view.control = null;
    for (const url of state.blobs) URL.revokeObjectURL(url);
    state.blobs = [];
  }

  function bboxBounds(bbox) { return L.latLngBounds([[bbox[1], bbox[0]], [bbox[3], bbox[2]]]); }

  /** Open a finished road job: its pictures, layers, report and downloads. */
  async function loadJob(jobId) {
    document.body.dataset.ready = "";
    viewer.ready = false;
    const [products, roads, report] = await Promise.all([
      getJSON(`jobs/${jobId}/products`).then((d) => d.products),
      getJSON(`jobs/${jobId}/graph`),  // the topological graph: edges and vertices
      getJSON(`jobs/${jobId}/results/report`).catch(() => null),
    ]);
    clearJob();
    state.current = jobId;
    const layers = {};
    let bounds = null;
    // the orthophoto as the user knows it (in colour), the grey band the road job saw, the MASK
    const pictures = { image: "Orthophoto", panchromatic: "Panchromatic (LD input)", mask: "MASK" };
    for (const [name, title] of Object.entries(pictures)) {
      if (!products[name]) continue;
      bounds = bounds || bboxBounds(products[name].bbox);
      const opts = name === "mask" ? { opacity: 0.9 } : { opacity: 1 };
      layers[title] = L.imageOverlay(
        await blobURL(`jobs/${jobId}/products/${name}`), bboxBounds(products[name].bbox), opts);
    }
    if (products.segs) layers["Road-segs"] = linesLayer(await getJSON(products.segs.href), "#00a0ff", 2);
    layers["Road graph"] = graphLayer(roads);
    if (products.reference) {
      layers.Reference = linesLayer(await getJSON(products.reference.href), "#6a1b9a", 2);
    }
    if (products.evaluation) {
      const pieces = await getJSON(products.evaluation.href);
      for (const cls of ["tp", "fp", "fn"]) {
        const only = { type: "FeatureCollection",
                       features: pieces.features.filter((f) => f.properties.class === cls) };
        layers[cls.toUpperCase()] = linesLayer(only, CLASS_COLOURS[cls], 4);
      }
    }
    const shownAtFirst = ["Orthophoto", "Road graph"];
    for (const [name, layer] of Object.entries(layers)) if (shownAtFirst.includes(name)) layer.addTo(map);
    view.layers = layers;
    view.control = L.control.layers(null, layers, { collapsed: false }).addTo(map);
    if (!bounds && layers["Road graph"].getLayers().length) bounds = layers["Road graph"].getBounds();
    if (bounds) map.fitBounds(bounds);
    viewer.downloads = { geojson: `jobs/${jobId}/graph?f=geojson`,
                      gpkg: products.gpkg ? `jobs/${jobId}/products/gpkg` : null };
    $("download-gpkg").disabled = !products.gpkg;
    $("job-title").textContent = jobId.slice(0, 8);
    $("job-section").hidden = false;
    $("report-section").hidden = false;
    renderReport(report);
    markCurrent();
    if (viewer.onJobLoaded) await viewer.onJobLoaded(jobId, roads, report);
    viewer.ready = true;
    document.body.dataset.ready = jobId;
  }

  // ------------------------------------------------------------------ the report

  const fmt = (v, digits) => (v === null || v === undefined ? "n/a"
    : typeof v === "number" ? (Number.isInteger(v) ? v.toLocaleString("en") : v.toFixed(digits)) : String(v));

  function rows(obj, digits, unit) {
    return Object.entries(obj || {}).map(([k, v]) =>
      `<tr><td>${esc(k.replace(/_/g, " "))}</td><td class="num">${esc(fmt(v, digits))}${unit || ""}</td></tr>`)
      .join("");
  }

  /** The scores table (also used by the editor after a re-evaluation). */
  function scoresTable(ev) {
    if (!ev) return '<p class="muted">No reference: no scores.</p>';
    const apls = ev.apls && typeof ev.apls === "object" ? ev.apls.apls : ev.apls;
    return `<table class="report scores">${rows({ completeness: ev.completeness, correctness: ev.correctness,
      quality: ev.quality, APLS: apls }, 3)}</table>`;
  }

  function renderReport(report) {
    const el = $("report");
    if (!report) { el.innerHTML = '<p class="muted">No report.</p>'; return; }
    el.innerHTML = `<h3>Scores of the job</h3>${scoresTable(report.evaluation)}` +
      `<h3>Counts per stage</h3><table class="report counts">${rows(report.counts, 0)}</table>` +
      `<h3>Timings</h3><table class="report timings">${rows(report.timings_s, 2, " s")}</table>`;
  }

  // ------------------------------------------------------------------ the job list

  function jobItem(job) {
    let li = state.jobs.get(job.jobID);
    if (!li) {
      li = document.createElement("li");
      li.dataset.jobId = job.jobID;
      li.innerHTML = '<div class="job-head"><span class="job-id"></span><span class="job-process"></span>' +
        '<span class="job-status"></span></div><progress max="100" value="0"></progress>' +
        '<div class="job-message muted"></div>';
      li.addEventListener("click", () => {
        if (li.classList.contains("openable")) loadJob(li.dataset.jobId).catch(showError("jobs-state"));
      });
      state.jobs.set(job.jobID, li);
    }
    const progress = job.status === "successful" ? 100 : job.progress || 0;
    li.querySelector(".job-id").textContent = job.jobID.slice(0, 8);
    li.querySelector(".job-process").textContent = job.processID;
    const status = li.querySelector(".job-status");
    status.textContent = `${job.status} ${progress} %`;
    status.className = `job-status status-${job.status}`;
    li.querySelector("progress").value = progress;
    li.dataset.status = job.status;
    li.dataset.progress = String(progress);
    li.querySelector(".job-message").textContent = job.message || "";
    li.classList.toggle("openable", job.status === "successful" && job.processID === "road-extraction");
    return li;
  }

  function markCurrent() {
    for (const [id, li] of state.jobs) li.classList.toggle("current", id === state.current);
  }

  async function refreshJobs() {
    const doc = await getJSON("jobs?limit=50");
    const list = $("jobs");
    const seen = new Set();
    doc.jobs.forEach((job, i) => {
      const li = jobItem(job);
      seen.add(job.jobID);
      if (list.children[i] !== li) list.insertBefore(li, list.children[i] || null);
    });
    for (const [id, li] of state.jobs) if (!seen.has(id)) { li.remove(); state.jobs.delete(id); }
    markCurrent();
    $("jobs-state").textContent = doc.jobs.length ? "" : "No jobs yet.";
    $("key-state").textContent = state.key ? "key in use" : "";
    $("key-state").className = "muted";
    document.body.dataset.started = "1";
    return doc.jobs.some((j) => !FINISHED.includes(j.status));
  }

  function poll() {
    clearTimeout(state.polling);
    refreshJobs().then(
      () => { state.polling = setTimeout(poll, POLL_MS); },
      (err) => {
        if (err.status === 401) {
          $("key-state").textContent = "an API key is needed";
          $("key-state").className = "error";
          $("api-key").focus();
          return; // wait for a key
        }
        $("jobs-state").textContent = `cannot list the jobs: ${err.message}`;
        state.polling = setTimeout(poll, 5 * POLL_MS);
      });
  }

  function showError(where) {
    return (err) => { $(where).textContent = String(err.message || err); $(where).className = "error"; };
  }

  // ------------------------------------------------------------------ key, submission, downloads

  $("api-key").value = state.key;
  $("key-form").addEventListener("submit", (ev) => {
    ev.preventDefault();
    state.key = $("api-key").value.trim();
    if (state.key) localStorage.setItem(KEY_STORE, state.key); else localStorage.removeItem(KEY_STORE);
    for (const li of state.jobs.values()) li.remove();
    state.jobs.clear();
    clearJob();
    for (const id of ["job-section", "edit-section", "report-section"]) $(id).hidden = true;
    poll();
  });

  async function upload(file) {
    const body = new FormData();
    body.append("file", file, file.name);
    return (await api("uploads", { method: "POST", body })).json();
  }

  $("submit-form").addEventListener("submit", async (ev) => {
    ev.preventDefault();
    const stateEl = $("submit-state");
    stateEl.className = "muted";
    $("submit-button").disabled = true;
    try {
      stateEl.textContent = "uploading the image…";
      const inputs = { image: { href: (await upload($("submit-image").files[0])).href },
                       resolution: Number($("submit-resolution").value),
                       operating_point: $("submit-operating-point").value };
      const ref = $("submit-reference").files[0];
      if (ref) {
        stateEl.textContent = "uploading the reference…";
        inputs.reference = { href: (await upload(ref)).href };
      }
      const job = await (await api("processes/road-extraction/execution", {
        method: "POST", headers: { "Content-Type": "application/json", Prefer: "respond-async" },
        body: JSON.stringify({ inputs }) })).json();
      stateEl.textContent = `job ${job.jobID.slice(0, 8)} submitted`;
      stateEl.dataset.jobId = job.jobID;
      $("submit-form").reset();
      poll();
    } catch (err) {
      showError("submit-state")(err);
    } finally {
      $("submit-button").disabled = false;
    }
  });

  async function download(path, name) {
    const a = document.createElement("a");
    a.href = await blobURL(path);
    a.download = name;
    document.body.appendChild(a);
    a.click();
    a.remove();
  }
  $("download-geojson").addEventListener("click", () =>
    download(viewer.downloads.geojson, `roads-${state.current.slice(0, 8)}.geojson`).catch(showError("jobs-state")));
  $("download-gpkg").addEventListener("click", () =>
    download(viewer.downloads.gpkg, `roads-${state.current.slice(0, 8)}.gpkg`).catch(showError("jobs-state")));

  // ------------------------------------------------------------------ for the editor and the tests

  Object.assign(viewer, { api, getJSON, esc, map, view, state, loadJob, graphLayer, scoresTable, ready: false,
                          downloads: null, onFeatureClick: null, onJobLoaded: null, ApiError });
  window.delineate = viewer;
  poll();
})();

// grainfrac dashboard. Plain JavaScript, no dependencies: reads this server's /api/v1, polls
// every 2 s, and draws every chart as SVG. Views: the sweep list (/) and one sweep
// (/sweeps/{id}).
"use strict";

(function () {
  const POLL_MS = 2000;
  const SVG = "http://www.w3.org/2000/svg";
  const STATES = ["succeeded", "running", "queued", "failed", "cancelled"];
  const KINDS = ["intraphase", "homophase", "interphase"];
  const MODES = ["mode_i", "mode_ii", "mixed"];
  const MODE_LABEL = { mode_i: "mode I", mode_ii: "mode II", mixed: "mixed" };
  // Kind = mineral hue, mode = shade (dark I, mid II, light mixed).
  const CRACK_COLOURS = {
    intraphase: ["#1f4a73", "#4f7fae", "#9dbbd8"],
    homophase: ["#8a5f12", "#c48a22", "#e8c47c"],
    interphase: ["#6e1f2b", "#a8434f", "#dc9aa2"],
  };
  // Distinguishable, calm series colours for curves and point groups.
  const SERIES = ["#2f5d8a", "#9b3441", "#3a7d5c", "#c48a22", "#6a4c93", "#1b8a8f", "#8c6d46",
    "#d0603a", "#4a4e69", "#7a9a3a"];

  // Errors the page hit, for the banner and for tests.
  window.grainfracErrors = [];
  window.addEventListener("error", (e) => noteError(String(e.message || e)));
  window.addEventListener("unhandledrejection", (e) => noteError(String(e.reason)));

  function noteError(msg) {
    window.grainfracErrors.push(msg);
    showBanner("Dashboard error: " + msg);
  }

  // ---------- small DOM and SVG builders ----------
  function h(tag, attrs, ...kids) {
    const e = document.createElement(tag);
    setAttrs(e, attrs);
    for (const k of kids.flat()) if (k != null) e.append(k instanceof Node ? k : String(k));
    return e;
  }
  function s(tag, attrs, ...kids) {
    const e = document.createElementNS(SVG, tag);
    setAttrs(e, attrs);
    for (const k of kids.flat()) if (k != null) e.append(k instanceof Node ? k : String(k));
    return e;
  }
  function setAttrs(e, attrs) {
    for (const [k, v] of Object.entries(attrs || {})) {
      if (v == null || v === false) continue;
      if (k.startsWith("on") && typeof v === "function") e.addEventListener(k.slice(2), v);
      else if (k === "text") e.textContent = v;
      else e.setAttribute(k, v);
    }
  }
  function showBanner(text, extra) {
    const b = document.getElementById("banner");
    b.replaceChildren(text, extra || "");
    b.hidden = false;
  }
  function hideBanner() {
    const b = document.getElementById("banner");
    if (!window.grainfracErrors.length) b.hidden = true;
  }

  // ---------- API ----------
  class AuthNeeded extends Error {}
  async function api(path, method) {
    const headers = {};
    const token = localStorage.getItem("grainfrac.token");
    if (token) headers.Authorization = "Bearer " + token;
    const init = { headers, cache: "no-store" };
    if (method && method !== "GET") {
      init.method = method;
      headers["Content-Type"] = "application/json";
      init.body = "{}";
    }
    const r = await fetch("/api/v1" + path, init);
    if (r.status === 401) throw new AuthNeeded();
    if (!r.ok) {
      let msg = r.status + " " + r.statusText;
      try { msg = (await r.json()).error.message; } catch (_) { /* not JSON */ }
      const err = new Error(msg);
      err.status = r.status;
      throw err;
    }
    return r.json();
  }
  function askToken() {
    const input = h("input", { type: "password", placeholder: "submitter token", size: 28 });
    const form = h("form", {}, input, h("button", { type: "submit" }, "Use token"));
    form.addEventListener("submit", (e) => {
      e.preventDefault();
      localStorage.setItem("grainfrac.token", input.value.trim());
      location.reload();
    });
    showBanner("This server needs the submitter token to show sweeps.", form);
  }
  function setLive(ok) {
    const l = document.getElementById("live");
    l.classList.toggle("stale", !ok);
    l.textContent = ok ? "live" : "server unreachable";
  }

  // ---------- formatting ----------
  const UNITS = [["_j_m2", "J/m²"], ["_kg_m3", "kg/m³"], ["_m_s", "m/s"], ["_mpa", "MPa"],
    ["_gpa", "GPa"], ["_mm", "mm"], ["_deg", "°"], ["_s", "s"]];
  // "boundaries.interphase.tensile_strength_mpa" → words "interphase tensile strength", unit "MPa".
  function paramName(path) {
    const parts = path.split(".");
    let last = parts[parts.length - 1];
    let unit = "";
    for (const [suffix, u] of UNITS) {
      if (last.endsWith(suffix)) { last = last.slice(0, -suffix.length); unit = u; break; }
    }
    const words = (parts.length > 1 ? parts[parts.length - 2] + " " : "") + last.replace(/_/g, " ");
    return { words, unit };
  }
  // "boundaries.interphase.tensile_strength_mpa" → "interphase tensile strength (MPa)".
  function axisLabel(path) {
    if (!path) return "realization";
    const { words, unit } = paramName(path);
    return unit ? `${words} (${unit})` : words;
  }
  // Every swept parameter of a point: "interphase tensile strength 4 MPa, interphase cohesion 15 MPa".
  function paramText(params, axes) {
    if (!axes.length) return "the only point";
    return axes.map((path) => {
      const { words, unit } = paramName(path);
      const v = params[path];
      const value = typeof v === "number" ? fmt(v) : String(v);
      return `${words} ${value}${unit ? (unit === "°" ? unit : " " + unit) : ""}`;
    }).join(", ");
  }

  // Small samples: a point's 95 % CI and Weibull modulus are drawn but marked as not
  // meaningful where the server says so (`ci95_meaningful`, `weibull.meaningful` of /stats);
  // the thresholds named in the notes are the server's too (`min_n` of /stats: 5 and 10).
  // No copy of them lives here (server/dashboard/README.md).
  function minN() {
    return view.stats.min_n;
  }
  function nNote(n, small, min) {
    return small ? `n = ${n}, fewer than ${min}: not meaningful` : `n = ${n}`;
  }
  function fmt(v, digits) {
    if (v == null || !isFinite(v)) return "–";
    const a = Math.abs(v);
    if (digits != null) return v.toFixed(digits);
    if (a !== 0 && (a >= 1e5 || a < 1e-3)) return v.toExponential(2);
    return String(+v.toPrecision(4));
  }
  function fmtEta(s) {
    if (s == null) return "unknown";
    if (s === 0) return "done";
    if (s < 90) return Math.round(s) + " s";
    if (s < 5400) return Math.round(s / 60) + " min";
    if (s < 172800) return (s / 3600).toFixed(1) + " h";
    return (s / 86400).toFixed(1) + " d";
  }
  function fmtTime(iso) {
    const d = new Date(iso);
    if (isNaN(d)) return iso;
    return d.toISOString().replace("T", " ").slice(0, 16) + " UTC";
  }
  function sweepState(st) {
    const c = st.counts;
    if (st.cancelled) return "cancelled";
    if (c.queued + c.running > 0) return c.succeeded + c.failed > 0 || c.running ? "running" : "queued";
    if (c.failed > 0) return "failed";
    return "finished";
  }
  const STATE_TEXT = { running: "running", queued: "waiting for workers", finished: "finished",
    failed: "finished with failures", cancelled: "cancelled" };

  // ---------- progress bar ----------
  function progressBar(st) {
    const total = Math.max(1, st.jobs);
    const bar = h("div", { class: "progress", role: "img", "data-jobs": st.jobs,
      "aria-label": STATES.map((k) => `${st.counts[k]} ${k}`).join(", ") });
    for (const k of STATES) {
      const n = st.counts[k];
      if (!n) continue;
      bar.append(h("div", { class: "seg " + k, "data-state": k, "data-count": n,
        title: `${n} ${k}`, style: `width:${(100 * n / total).toFixed(3)}%` }));
    }
    const legend = h("div", { class: "counts" },
      STATES.map((k) => h("span", { "data-state": k },
        h("span", { class: "dot seg " + k }), `${st.counts[k]} ${k}`)));
    return h("div", {}, bar, legend);
  }

  // ---------- chart frame ----------
  function niceTicks(lo, hi, count) {
    if (!(hi > lo)) { const d = Math.abs(lo) * 0.1 || 1; lo -= d; hi += d; }
    const raw = (hi - lo) / count;
    const mag = Math.pow(10, Math.floor(Math.log10(raw)));
    const step = [1, 2, 2.5, 5, 10].map((m) => m * mag).find((x) => x >= raw) || 10 * mag;
    const ticks = [];
    for (let t = Math.ceil(lo / step - 1e-9) * step; t <= hi + step * 1e-9; t += step) {
      ticks.push(+t.toPrecision(12));
    }
    return { lo: Math.min(lo, ticks[0]), hi: Math.max(hi, ticks[ticks.length - 1]), ticks };
  }
  function extent(values, pad) {
    const v = values.filter((x) => x != null && isFinite(x));
    if (!v.length) return [0, 1];
    let lo = Math.min(...v), hi = Math.max(...v);
    const d = (hi - lo) * (pad || 0);
    return [lo - d, hi + d];
  }
  // An SVG chart with linear axes, grid, tick labels and axis titles, drawn at `o.width` user
  // units, which callers set to the card's width in CSS pixels (chartWidth), so text keeps its
  // size on any screen. `cats`: category labels for a categorical x axis (x values are then
  // indices). The x scale is on the <svg> as data attributes: data-x-lo/-hi (values) map to
  // data-px-lo/-hi (user units); each x tick carries its value in data-value.
  let clipCount = 0;
  function frame(o) {
    const W = Math.round(o.width || 600), H = o.height || 320;
    const m = { l: 62, r: o.right || 16, t: o.top || 14, b: 46 };
    const plotW = W - m.l - m.r;
    const xs = o.cats ? { lo: -0.5, hi: o.cats.length - 0.5, ticks: o.cats.map((_, i) => i) }
      : niceTicks(o.x[0], o.x[1], Math.max(2, Math.min(8, Math.floor(plotW / 90))));
    const ys = niceTicks(o.y[0], o.y[1], H < 260 ? 4 : 5);
    const px = (v) => m.l + (v - xs.lo) / (xs.hi - xs.lo) * plotW;
    const py = (v) => H - m.b - (v - ys.lo) / (ys.hi - ys.lo) * (H - m.t - m.b);
    const svg = s("svg", { class: "chart", viewBox: `0 0 ${W} ${H}`, role: "img",
      "aria-label": o.title || "", "data-x-lo": xs.lo, "data-x-hi": xs.hi,
      "data-px-lo": px(xs.lo), "data-px-hi": px(xs.hi) });
    const g = s("g", { class: "tick" });
    for (const t of ys.ticks) {
      g.append(s("line", { class: "gridline", x1: m.l, x2: W - m.r, y1: py(t), y2: py(t) }));
      g.append(s("text", { x: m.l - 6, y: py(t) + 4, "text-anchor": "end" }, fmt(t)));
    }
    // Category labels that would overlap are thinned to every k-th (the tick stays).
    const labels = o.cats ? o.cats : xs.ticks.map((t) => fmt(t));
    const longest = Math.max(1, ...labels.map((l) => String(l).length));
    const every = o.cats ? Math.max(1, Math.ceil((longest * 6.6 + 10) / (plotW / Math.max(1, o.cats.length)))) : 1;
    xs.ticks.forEach((t, i) => {
      g.append(s("line", { class: "axis xtick", "data-value": t, x1: px(t), x2: px(t), y1: H - m.b, y2: H - m.b + 4 }));
      if (i % every === 0) {
        g.append(s("text", { x: px(t), y: H - m.b + 16, "text-anchor": "middle" }, labels[i]));
      }
    });
    svg.append(g);
    svg.append(s("line", { class: "axis", x1: m.l, x2: W - m.r, y1: H - m.b, y2: H - m.b }));
    svg.append(s("line", { class: "axis", x1: m.l, x2: m.l, y1: m.t, y2: H - m.b }));
    svg.append(s("text", { x: (m.l + W - m.r) / 2, y: H - 8, "text-anchor": "middle",
      class: "xlabel" }, o.xlabel));
    svg.append(s("text", { x: 14, y: (m.t + H - m.b) / 2, "text-anchor": "middle",
      transform: `rotate(-90 14 ${(m.t + H - m.b) / 2})`, class: "ylabel" }, o.ylabel));
    // Marks and lines stay inside the axes (a whisker of a two-sample CI may not).
    const clip = "clip" + (++clipCount);
    svg.append(s("defs", {}, s("clipPath", { id: clip },
      s("rect", { x: m.l, y: m.t - 6, width: W - m.l - m.r + 6, height: H - m.t - m.b + 6 }))));
    const plot = s("g", { class: "plot", "clip-path": `url(#${clip})` });
    svg.append(plot);
    return { svg, plot, px, py, W, H, m };
  }
  // The width a chart in card `el` is drawn at: the card body's width in CSS pixels.
  function chartWidth(el) {
    const w = el.querySelector(".body").clientWidth;
    return Math.max(300, Math.floor(w || 600));
  }
  function card(title, id, wide) {
    return h("section", { class: "card" + (wide ? " wide" : ""), id },
      h("h2", {}, title), h("div", { class: "body" }));
  }
  function fill(cardEl, ...nodes) {
    cardEl.querySelector(".body").replaceChildren(...nodes.filter((n) => n != null));
  }
  function emptyNote(text) { return h("div", { class: "empty" }, text); }

  // ---------- sweep list ----------
  async function listView(app) {
    const sweeps = await api("/sweeps");
    const table = h("table", { class: "sweeps", id: "sweep-list" },
      h("thead", {}, h("tr", {}, h("th", {}, "Sweep"), h("th", {}, "State"),
        h("th", {}, "Progress"), h("th", { class: "num" }, "Points"),
        h("th", { class: "num" }, "Jobs"), h("th", { class: "num" }, "ETA"), h("th", {}, "Created"))),
      h("tbody", {}, sweeps.map((st) => {
        const state = sweepState(st);
        return h("tr", { class: "sweep-row", "data-sweep": st.id },
          h("td", {}, h("a", { href: `/sweeps/${st.id}` }, st.name),
            h("div", { class: "note" }, "#" + st.id)),
          h("td", {}, h("span", { class: "badge " + state }, STATE_TEXT[state])),
          h("td", {}, progressBar(st)),
          h("td", { class: "num" }, st.points), h("td", { class: "num" }, st.jobs),
          h("td", { class: "num eta" }, st.cancelled ? "–" : fmtEta(st.eta_s)),
          h("td", {}, fmtTime(st.created_at)));
      })));
    const body = sweeps.length ? table : emptyNote("No sweeps yet. Submit one with POST /api/v1/sweeps.");
    app.replaceChildren(h("h1", {}, "Sweeps"), body);
  }

  // ---------- sweep page ----------
  // `cursor`: the largest result `seq` fetched so far (rows are fetched with ?since=cursor and
  // appended); `specimen`: the job whose picture the Specimen card shows.
  const view = { id: null, key: null, curves: new Map(), results: [], cursor: 0, stats: null,
    status: null, specimen: null, cancelAsk: false, cancelError: "", sort: { key: "job", dir: 1 },
    tableAll: false };

  function sweepSkeleton(app) {
    app.replaceChildren(
      h("div", { class: "head", id: "sweep-head" }),
      h("div", { id: "failures" }),
      h("div", { class: "grid" },
        card("Peak strength of every realization", "scatter-card", true),
        card("Distribution of peak strength", "hist-card"),
        card("Weibull plot of peak strength", "weibull-card"),
        card("Crack composition per point", "cracks-card", true),
        card("Crack fractions at a crack state", "crack-state-card", true),
        card("Young's modulus", "e-card"),
        card("Poisson's ratio", "nu-card"),
        card("Stress–strain curves", "curves-card"),
        card("Specimen", "specimen-card"),
        card("Realizations", "realizations-card", true)));
    showSpecimen(null);
    fill(document.getElementById("curves-card"), emptyNote("Click a point in the strength chart to add its stress–strain curve."));
  }

  async function sweepView(app, id) {
    if (view.id !== id) {
      Object.assign(view, { id, key: null, curves: new Map(), results: [], cursor: 0, stats: null,
        specimen: null, cancelAsk: false, cancelError: "", sort: { key: "job", dir: 1 }, tableAll: false,
        crackState: "peak" });
      sweepSkeleton(app);
    }
    const st = await api(`/sweeps/${id}`);
    view.status = st;
    renderHead(st);
    // Results and statistics only change when a job does.
    const key = STATES.map((k) => st.counts[k]).join("/") + "@" + st.updated_at;
    if (key === view.key) return;
    // A big sweep is redrawn at most every 10 s while it runs.
    const now = Date.now();
    if (view.results.length > 5000 && now - (view.fetchedAt || 0) < 10000 && view.key) return;
    view.fetchedAt = now;
    // Only the rows stored since the last fetch: `seq` grows in storage order, so rows of jobs
    // that finish late are not missed.
    const [fresh, stats, failed] = await Promise.all([
      api(`/sweeps/${id}/results?format=json&since=${view.cursor}`), api(`/sweeps/${id}/stats`),
      st.counts.failed ? api(`/sweeps/${id}/jobs?state=failed`) : Promise.resolve([])]);
    if (view.id !== id) return;
    view.key = key;
    for (const r of fresh) {
      view.results.push(r);
      view.cursor = Math.max(view.cursor, r.seq);
    }
    view.stats = stats;
    renderFailures(failed);
    renderCharts();
  }

  function renderHead(st) {
    const state = sweepState(st);
    const head = document.getElementById("sweep-head");
    const base = `/api/v1/sweeps/${st.id}`;
    const open = !st.cancelled && st.counts.queued + st.counts.running > 0;
    // The cancel controls are redrawn only when their own state changes (not with every ETA),
    // so a button is never replaced under a click.
    const cancelSig = [open, view.cancelAsk, view.cancelError].join("|");
    let cancel = document.getElementById("cancel-box");
    if (!cancel || cancel.dataset.sig !== cancelSig) {
      cancel = open ? cancelControls(st) : h("div", { id: "cancel-box", hidden: true });
      cancel.dataset.sig = cancelSig;
    }
    const sig = JSON.stringify(st);
    if (head.dataset.sig === sig && cancel.isConnected) return;
    head.dataset.sig = sig;
    head.replaceChildren(...[
      h("h1", {}, st.name, h("span", { class: "badge " + state, id: "sweep-state" }, STATE_TEXT[state])),
      h("div", { class: "meta" },
        h("span", {}, "sweep ", h("b", {}, "#" + st.id)),
        h("span", {}, h("b", {}, st.points), " points × ", h("b", {}, st.jobs / Math.max(1, st.points)),
          " realizations = ", h("b", {}, st.jobs), " jobs"),
        h("span", {}, "ETA ", h("b", { id: "eta" }, st.cancelled ? "–" : fmtEta(st.eta_s))),
        h("span", {}, "created ", h("b", {}, fmtTime(st.created_at))),
        h("span", {}, "updated ", h("b", {}, fmtTime(st.updated_at)))),
      h("div", { id: "sweep-progress" }, progressBar(st)),
      h("div", { class: "meta downloads" }, "Download:",
        h("a", { href: `${base}/results?format=csv`, download: `sweep-${st.id}-results.csv` }, "results CSV"),
        h("a", { href: `${base}/results?format=json`, download: `sweep-${st.id}-results.json` }, "results JSON"),
        h("a", { href: `${base}/stats`, download: `sweep-${st.id}-stats.json` }, "statistics JSON")),
      cancel,
      st.cancelled ? h("p", { class: "note", id: "cancelled-note" },
        "This sweep was cancelled: results stored before the cancel are shown; no more will arrive.") : null,
    ].filter((n) => n != null));
  }

  // "Cancel sweep…", then a confirmation naming what happens; POST /sweeps/{id}/cancel with
  // the submitter token when one is kept.
  function cancelControls(st) {
    const box = h("div", { class: "cancel", id: "cancel-box" });
    const redraw = () => renderHead(view.status);
    if (!view.cancelAsk) {
      box.append(h("button", { type: "button", class: "danger", id: "cancel-sweep",
        onclick: () => { view.cancelAsk = true; view.cancelError = ""; redraw(); } }, "Cancel sweep…"));
    } else {
      box.append(
        h("span", {}, "Cancel this sweep? Its queued jobs are cancelled now, running ones stop at " +
          "their next heartbeat; stored results stay."),
        h("button", { type: "button", class: "danger", id: "cancel-confirm", onclick: async () => {
          try {
            view.status = await api(`/sweeps/${st.id}/cancel`, "POST");
            view.cancelAsk = false;
            view.key = null;
          } catch (e) {
            if (e instanceof AuthNeeded) { askToken(); view.cancelError = "the server wants the submitter token"; }
            else view.cancelError = e.message;
          }
          redraw();
        } }, "Yes, cancel the sweep"),
        h("button", { type: "button", id: "cancel-keep",
          onclick: () => { view.cancelAsk = false; redraw(); } }, "Keep it running"));
    }
    if (view.cancelError) box.append(h("span", { class: "err", id: "cancel-error" }, "Cancel failed: " + view.cancelError));
    return box;
  }

  function renderFailures(failed) {
    const box = document.getElementById("failures");
    if (!failed.length) { box.replaceChildren(); return; }
    box.replaceChildren(h("section", { class: "card", style: "margin-bottom:14px" },
      h("h2", {}, `${failed.length} failed job${failed.length > 1 ? "s" : ""}`),
      h("table", { class: "failures", id: "failed-jobs" },
        h("thead", {}, h("tr", {}, h("th", {}, "job"), h("th", {}, "point"),
          h("th", {}, "realization"), h("th", {}, "attempts"), h("th", {}, "worker"), h("th", {}, "last error"))),
        h("tbody", {}, failed.slice(0, 50).map((j) => h("tr", {},
          h("td", {}, j.job), h("td", {}, j.point), h("td", {}, j.realization),
          h("td", {}, `${j.attempt}/${j.max_attempts}`), h("td", {}, j.worker || "–"),
          h("td", { class: "err" }, j.last_error || "–"))))),
      failed.length > 50 ? h("p", { class: "note" }, `first 50 of ${failed.length} shown`) : null));
  }

  // The x coordinate of a point's parameters: the first axis (numeric, or categories).
  function xAxis(stats) {
    const path = stats.axes[0];
    const vals = stats.points.map((p) => (path ? p.params[path] : 0));
    const numeric = vals.every((v) => typeof v === "number");
    if (!path) return { path, label: "point", cats: ["all"], of: () => 0 };
    if (numeric) return { path, label: axisLabel(path), of: (params) => params[path] };
    const cats = [...new Set(vals.map(String))];
    return { path, label: axisLabel(path), cats, of: (params) => cats.indexOf(String(params[path])) };
  }
  // A second axis, if any, colours the marks.
  function colourAxis(stats) {
    const path = stats.axes[1];
    if (!path) return null;
    const vals = [...new Set(stats.points.map((p) => String(p.params[path])))];
    return { path, label: axisLabel(path), vals,
      colour: (params) => SERIES[vals.indexOf(String(params[path])) % SERIES.length] };
  }

  function renderCharts() {
    const { results, stats } = view;
    scatterChart(results, stats);
    histogramChart(results);
    weibullChart(results, stats);
    cracksChart(stats);
    crackStateTable(stats);
    propertyChart("e-card", results, stats, "youngs_modulus_gpa", "Young's modulus E (GPa)");
    propertyChart("nu-card", results, stats, "poisson_ratio", "Poisson's ratio ν (–)");
    realizationsTable(results, stats);
  }

  // One colour per point, shared by the strength chart, E, ν and the Weibull plot: the second
  // axis's value when there is one (the Weibull plot then tells the first axis's values apart
  // by shape), else the point's place along the first axis.
  const SHAPES = ["circle", "square", "triangle", "diamond", "down"];
  function pointStyle(stats) {
    const xa = xAxis(stats), ca = colourAxis(stats);
    const xsUnique = [...new Set(stats.points.map((p) => xa.of(p.params)))].sort((a, b) => a - b);
    const xIndex = (params) => xsUnique.indexOf(xa.of(params));
    return {
      colour: (params) => (ca ? ca.colour(params) : SERIES[xIndex(params) % SERIES.length]),
      shape: (params) => (ca ? SHAPES[xIndex(params) % SHAPES.length] : "circle"),
    };
  }
  function marker(shape, x, y, r, attrs) {
    if (shape === "circle") return s("circle", { cx: x, cy: y, r, ...attrs });
    if (shape === "square") {
      return s("rect", { x: x - 0.9 * r, y: y - 0.9 * r, width: 1.8 * r, height: 1.8 * r, ...attrs });
    }
    const pts = shape === "triangle" ? [[0, -1.25], [1.1, 0.8], [-1.1, 0.8]]
      : shape === "down" ? [[0, 1.25], [1.1, -0.8], [-1.1, -0.8]]
        : [[0, -1.3], [1.1, 0], [0, 1.3], [-1.1, 0]];
    return s("polygon", { points: pts.map(([a, b]) => `${x + a * r},${y + b * r}`).join(" "), ...attrs });
  }
  // A legend swatch: a marker, a mean box, or a whisker (dashed when `dash`).
  function swatch(kind, colour, dash) {
    const svg = s("svg", { class: "swatch", width: 14, height: 14, viewBox: "0 0 14 14", "aria-hidden": "true" });
    if (kind === "mean") {
      svg.append(s("rect", { x: 3, y: 3, width: 8, height: 8, fill: "none", stroke: colour, "stroke-width": 2 }));
    } else if (kind === "whisker") {
      svg.append(s("line", { x1: 7, x2: 7, y1: 1, y2: 13, stroke: colour, "stroke-width": 1.6,
        "stroke-dasharray": dash || null }));
    } else {
      svg.append(marker(kind, 7, 7, 4.5, { fill: colour }));
    }
    return svg;
  }

  // Horizontal offsets (job → offset) of each point's realizations, symmetric about the
  // point's x: the k-th of its m stored realizations (by index) at (k/(m−1) − ½)·width, so the
  // offsets of a point average 0 and a lone realization sits on x.
  function spreadOffsets(results, width) {
    const byPoint = new Map();
    for (const r of results) {
      if (!byPoint.has(r.point)) byPoint.set(r.point, []);
      byPoint.get(r.point).push(r);
    }
    const off = new Map();
    for (const rows of byPoint.values()) {
      rows.sort((a, b) => a.realization - b.realization);
      const m = rows.length;
      rows.forEach((r, k) => off.set(r.job, m > 1 ? (k / (m - 1) - 0.5) * width : 0));
    }
    return off;
  }
  function spacing(xs) {
    const u = [...new Set(xs)].sort((a, b) => a - b);
    let d = Infinity;
    for (let i = 1; i < u.length; i++) d = Math.min(d, u[i] - u[i - 1]);
    return isFinite(d) ? d : 1;
  }

  // A point's mean ± 95 % CI at its true x (`xv`, the axis value; `x`, its user-unit place):
  // a hollow box (the realization under it stays visible and clickable) and a whisker,
  // dashed and labelled with n where the server flags the CI as not meaningful.
  function meanMark(f, p, desc, xv, x, colour, unit, side) {
    const small = !desc.ci95_meaningful;
    const g = s("g", { class: "mean" + (small ? " small-n" : ""), "data-point": p.point, "data-n": p.n });
    const ci = desc.ci95;
    const what = `mean ${fmt(desc.mean)}${unit}, 95 % CI ` +
      (ci ? `${fmt(ci[0])}–${fmt(ci[1])}${unit}` : "needs n ≥ 2") + ` (${nNote(p.n, small, minN().ci95)})`;
    if (ci) {
      const dash = small ? "3 3" : null;
      for (const [stroke, width] of [["#fff", 4], [colour, 1.6]]) {
        g.append(s("line", { class: stroke === "#fff" ? "halo" : "ci" + (small ? " small-n" : ""),
          x1: x, x2: x, y1: f.py(ci[0]), y2: f.py(ci[1]), stroke, "stroke-width": width,
          "stroke-dasharray": dash, "stroke-opacity": small && stroke !== "#fff" ? 0.7 : null }));
        for (const y of ci) {
          g.append(s("line", { x1: x - 4, x2: x + 4, y1: f.py(y), y2: f.py(y), stroke, "stroke-width": width,
            "stroke-opacity": small && stroke !== "#fff" ? 0.7 : null }));
        }
      }
    }
    g.append(s("rect", { x: x - 4, y: f.py(desc.mean) - 4, width: 8, height: 8, fill: "none",
      stroke: "#fff", "stroke-width": 4 }));
    g.append(s("rect", { class: "mean-mark", "data-point": p.point, "data-x-value": xv, "data-n": p.n,
      "data-mean": desc.mean, x: x - 4, y: f.py(desc.mean) - 4, width: 8, height: 8, fill: "none",
      stroke: colour, "stroke-width": 2 }, s("title", {}, what)));
    if (small) {
      g.append(s("text", { class: "n-label", x: side < 0 ? x - 7 : x + 7, y: f.py(desc.mean) + 4, "font-size": 11,
        "text-anchor": side < 0 ? "end" : "start", fill: "#9b3441" }, `n=${p.n}`));
    }
    return g;
  }

  function scatterChart(results, stats) {
    const el = document.getElementById("scatter-card");
    if (!results.length) {
      fill(el, emptyNote("No results yet: marks appear here as workers post realizations."));
      return;
    }
    const xa = xAxis(stats), ca = colourAxis(stats), ps = pointStyle(stats);
    // The axis spans every point of the sweep, done or not, so it stays put as results arrive.
    const xs = stats.points.map((p) => xa.of(p.params));
    const d = xa.cats ? 1 : spacing(xs);
    const off = spreadOffsets(results, 0.5 * d);
    const xr = xa.cats ? null : extent(xs.concat(xs.map((x) => x - d / 2), xs.map((x) => x + d / 2)));
    const ys = results.map((r) => r.peak_stress_mpa)
      .concat(stats.points.flatMap((p) => p.peak_stress_mpa.ci95 || []));
    const W = chartWidth(el);
    const f = frame({ width: W, height: W < 900 ? 320 : 380, x: xr, y: extent(ys, 0.08), cats: xa.cats,
      xlabel: xa.label, ylabel: "peak stress (MPa)", title: "peak stress of every realization" });
    const marks = s("g", { class: "marks" });
    for (const r of results) {
      const x = f.px(xa.of(r.params) + off.get(r.job));
      const picked = view.curves.has(r.job);
      marks.append(s("circle", { class: "result-mark" + (picked ? " picked" : ""), "data-job": r.job,
        "data-point": r.point, cx: x, cy: f.py(r.peak_stress_mpa), r: 4.2,
        fill: ps.colour(r.params), "fill-opacity": 0.72,
        onclick: () => toggleCurve(r) },
      s("title", {}, `job ${r.job}, realization ${r.realization}: ${fmt(r.peak_stress_mpa)} MPa (click for its curve and specimen)`)));
    }
    marks.querySelectorAll(".result-mark").forEach(markPicked);
    f.plot.append(marks);
    // Mean ± 95 % CI of each point, at the point's own x.
    const means = s("g", { class: "means" });
    for (const p of stats.points) {
      const ds = p.peak_stress_mpa;
      if (ds.mean == null) continue;
      const xv = xa.of(p.params);
      // With a colour axis, the n labels of the groups alternate sides of the shared x.
      const side = ca && ca.vals.indexOf(String(p.params[ca.path])) % 2 ? -1 : 1;
      means.append(meanMark(f, p, ds, xv, f.px(xv), ca ? ca.colour(p.params) : "#1f2328", " MPa", side));
    }
    f.plot.append(means);
    const legend = h("div", { class: "chart-legend", id: "scatter-legend" },
      h("span", { class: "key" }, swatch("circle", "#8a8f98"), ` one realization (${results.length} shown)`),
      h("span", { class: "key" }, swatch("mean", "#1f2328"), swatch("whisker", "#1f2328"),
        " mean ± 95 % CI of the point, at its value"),
      h("span", { class: "key" }, swatch("whisker", "#1f2328", "3 3"),
        ` dashed, with n: fewer than ${minN().ci95} realizations, CI not meaningful`),
      ca ? h("span", { class: "key colour-key" }, h("b", { id: "colour-axis-title" }, ca.label + ":"),
        ca.vals.map((v, i) => h("span", { class: "key" }, swatch("circle", SERIES[i % SERIES.length]), " " + v)))
        : h("span", { class: "key muted" }, "colours: one per point, as in the Weibull plot"));
    fill(el, legend, f.svg, h("p", { class: "note" },
      "Each dot is one realization (Voronoi seed), spread symmetrically about its point's value; " +
      "click one to overlay its stress–strain curve below and show its specimen picture."));
  }

  function histogramChart(results) {
    const el = document.getElementById("hist-card");
    const v = results.map((r) => r.peak_stress_mpa).filter(isFinite);
    if (!v.length) { fill(el, emptyNote("No results yet.")); return; }
    const bins = Math.max(4, Math.min(30, Math.ceil(Math.sqrt(v.length) * 1.5)));
    let [lo, hi] = extent(v);
    if (hi === lo) { lo -= 1; hi += 1; }
    const w = (hi - lo) / bins;
    const counts = new Array(bins).fill(0);
    for (const x of v) counts[Math.min(bins - 1, Math.floor((x - lo) / w))]++;
    const f = frame({ width: chartWidth(el), x: [lo, hi], y: [0, 1.05 * Math.max(...counts)], xlabel: "peak stress (MPa)",
      ylabel: "realizations", title: "histogram of peak stress" });
    counts.forEach((c, i) => {
      if (!c) return;
      f.plot.append(s("rect", { class: "bar", x: f.px(lo + i * w) + 0.5, width: Math.max(1, f.px(lo + (i + 1) * w) - f.px(lo + i * w) - 1),
        y: f.py(c), height: f.py(0) - f.py(c), fill: "#7d9aa8" }, s("title", {}, `${fmt(lo + i * w)}–${fmt(lo + (i + 1) * w)} MPa: ${c}`)));
    });
    fill(el, f.svg, h("p", { class: "note" }, `${v.length} realization${v.length === 1 ? "" : "s"} over all points, ${bins} bins.`));
  }

  // Weibull probability plot: ln σ against ln(−ln(1 − F)) with median ranks F = (i − 0.3)/(n + 0.4)
  // (Bernard's approximation), one series per point in the strength chart's colour, and the
  // server's maximum-likelihood fit as a line of slope m through ln(scale). The legend names
  // every swept parameter of the point, m and its n; where the server flags the fit as not
  // meaningful (`weibull.meaningful`) it is dotted and its m marked.
  const WEIBULL_SERIES = 12;
  function weibullChart(results, stats) {
    const el = document.getElementById("weibull-card");
    const byPoint = new Map();
    for (const r of results) {
      if (!(r.peak_stress_mpa > 0)) continue;
      if (!byPoint.has(r.point)) byPoint.set(r.point, []);
      byPoint.get(r.point).push(r.peak_stress_mpa);
    }
    const eligible = stats.points.filter((p) => (byPoint.get(p.point) || []).length >= 2);
    const series = eligible.slice(0, WEIBULL_SERIES);
    if (!series.length) { fill(el, emptyNote("Needs at least two realizations of one point.")); return; }
    const ps = pointStyle(stats);
    const pts = series.map((p) => {
      const v = byPoint.get(p.point).slice().sort((a, b) => a - b);
      const n = v.length;
      return v.map((x, i) => [Math.log(x), Math.log(-Math.log(1 - (i + 1 - 0.3) / (n + 0.4)))]);
    });
    const all = pts.flat();
    const f = frame({ width: chartWidth(el), x: extent(all.map((q) => q[0]), 0.05), y: extent(all.map((q) => q[1]), 0.05),
      xlabel: "ln(peak stress / 1 MPa)", ylabel: "ln(−ln(1 − F))", title: "Weibull plot" });
    const legend = h("ul", { class: "series-legend", id: "weibull-legend" });
    series.forEach((p, k) => {
      const c = ps.colour(p.params), shape = ps.shape(p.params);
      const w = p.weibull;
      const small = w ? !w.meaningful : p.n < minN().weibull;
      const g = s("g", { class: "wseries" + (small ? " small-n" : ""), "data-point": p.point });
      if (w && w.modulus > 0 && w.scale_mpa > 0) {
        const xs = pts[k].map((q) => q[0]);
        const [a, b] = [Math.min(...xs), Math.max(...xs)];
        const y = (x) => w.modulus * (x - Math.log(w.scale_mpa));
        g.append(s("line", { class: "fit", x1: f.px(a), x2: f.px(b), y1: f.py(y(a)), y2: f.py(y(b)), stroke: c,
          "stroke-width": 1.3, "stroke-dasharray": small ? "1.5 3" : "5 3", "stroke-opacity": small ? 0.6 : 1 }));
      }
      for (const q of pts[k]) g.append(marker(shape, f.px(q[0]), f.py(q[1]), 3.2, { fill: c, class: "wdot" }));
      f.plot.append(g);
      const fit = w ? `m = ${fmt(w.modulus, 1)} (${nNote(w.n, small, minN().weibull)})` : `no fit (n = ${p.n})`;
      legend.append(h("li", { class: small ? "small-n" : null, "data-point": p.point, "data-colour": c, "data-n": p.n },
        swatch(shape, c), h("span", { class: "params" }, paramText(p.params, stats.axes)), ": ",
        h("span", { class: "fit" }, fit)));
    });
    if (eligible.length > series.length) {
      legend.append(h("li", { class: "muted" }, `${eligible.length - series.length} more points not drawn`));
    }
    fill(el, f.svg, legend, h("p", { class: "note" },
      "Dots: median ranks per point; dashed: the server's maximum-likelihood fit (m = Weibull modulus). " +
      `Dotted fit and red n: fewer than ${minN().weibull} realizations, m is not meaningful.`));
  }

  function cracksChart(stats) {
    const el = document.getElementById("cracks-card");
    const pts = stats.points.filter((p) => p.n > 0);
    if (!pts.length) { fill(el, emptyNote("No results yet.")); return; }
    const per = (p, k, m) => p.cracks[k][m] / p.n;
    const totals = pts.map((p) => KINDS.reduce((a, k) => a + MODES.reduce((b, m) => b + per(p, k, m), 0), 0));
    const xa = xAxis(stats), ca = colourAxis(stats);
    const cats = pts.map((p) => (xa.path ? fmt(p.params[xa.path]) : "all") +
      (ca ? " / " + p.params[ca.path] : ""));
    const f = frame({ width: chartWidth(el), height: 320, cats, y: [0, 1.05 * Math.max(1, ...totals)],
      xlabel: xa.label + (ca ? " / " + ca.label : ""), ylabel: "broken joints per realization",
      title: "crack composition", right: 120 });
    const bw = Math.min(60, 0.7 * (f.px(1) - f.px(0)));
    pts.forEach((p, i) => {
      let acc = 0;
      const g = s("g", { class: "crack-bar", "data-point": p.point });
      for (const k of KINDS) {
        MODES.forEach((m, j) => {
          const v = per(p, k, m);
          if (v <= 0) return;
          g.append(s("rect", { x: f.px(i) - bw / 2, width: bw, y: f.py(acc + v), height: f.py(acc) - f.py(acc + v),
            fill: CRACK_COLOURS[k][j], stroke: "#fff", "stroke-width": 0.6 },
          s("title", {}, `${k} ${MODE_LABEL[m]}: ${fmt(v)} per realization (${fmt(100 * v / totals[i], 1)} %)`)));
          acc += v;
        });
      }
      f.plot.append(g);
    });
    const legend = s("g", { class: "legend" });
    KINDS.forEach((k, a) => {
      legend.append(s("text", { x: f.W - 108, y: 24 + 62 * a, "font-weight": 600 }, k));
      MODES.forEach((m, j) => {
        const y = 32 + 62 * a + 15 * j;
        legend.append(s("rect", { x: f.W - 108, y, width: 11, height: 11, fill: CRACK_COLOURS[k][j] }));
        legend.append(s("text", { x: f.W - 92, y: y + 10 }, MODE_LABEL[m]));
      });
    });
    f.svg.append(legend);
    fill(el, f.svg, h("p", { class: "note" },
      "Bars: broken cohesive joints per realization, by boundary kind (intraphase = inside a grain, " +
      "homophase = between grains of one mineral, interphase = between minerals) and failure mode."));
  }

  // ---------- crack fractions at a crack state ----------
  // Per point, the mean ± 95 % CI of the per-realization fractions of the joints by kind and
  // mode and of the connected cracks by Kranz type, at the state the selector picks (CI, CD,
  // the peak or the stop), as `/stats` gives them (`crack_states.<state>`).
  const CRACK_STATES = [["crack_initiation", "CI: crack initiation"], ["crack_damage", "CD: crack damage"],
    ["peak", "peak"], ["stop", "stop"]];
  const KRANZ = ["grain_boundary", "intragranular", "intergranular", "transgranular"];
  const FRACTION_GROUPS = [["kind_fractions", KINDS], ["mode_fractions", MODES], ["kranz_fractions", KRANZ]];
  function crackStateTable(stats) {
    const el = document.getElementById("crack-state-card");
    const pts = stats.points.filter((p) => p.n > 0);
    if (!pts.length) { fill(el, emptyNote("No results yet.")); return; }
    const state = view.crackState;
    const select = h("select", { id: "crack-state", "aria-label": "crack state", onchange: (e) => {
      view.crackState = e.target.value;
      crackStateTable(view.stats);
    } }, CRACK_STATES.map(([k, label]) => h("option", { value: k }, label)));
    select.value = state;
    const xa = xAxis(stats), ca = colourAxis(stats);
    const label = (p) => (xa.path ? fmt(p.params[xa.path]) : "all") + (ca ? " / " + p.params[ca.path] : "");
    const pct = (m) => {
      if (!m || m.mean == null) return "–";
      const half = m.ci95 ? ` ± ${fmt(100 * (m.ci95[1] - m.ci95[0]) / 2, 1)}` : "";
      return `${fmt(100 * m.mean, 1)}${half}` + (m.ci95 && !m.ci95_meaningful ? ` (n=${m.n})` : "");
    };
    const head = h("tr", {}, h("th", {}, xa.label), h("th", { class: "num" }, "n"),
      h("th", { class: "num" }, "stress / peak"),
      ...FRACTION_GROUPS.flatMap(([, keys]) => keys.map((k) => h("th", { class: "num" }, (MODE_LABEL[k] || k.replace("_", " ")) + " (%)"))));
    const rows = pts.map((p) => {
      const st = p.crack_states ? p.crack_states[state] : null;
      const ratio = st ? st.stress_ratio : null;
      return h("tr", { "data-point": p.point }, h("td", {}, label(p)),
        h("td", { class: "num", "data-metric": "n" }, st ? st.n : 0),
        h("td", { class: "num", "data-metric": "stress_ratio" },
          ratio && ratio.mean != null ? fmt(ratio.mean, 3) : "–"),
        ...FRACTION_GROUPS.flatMap(([group, keys]) => keys.map((k) => {
          const m = st ? st[group][k] : null;
          return h("td", { class: "num", "data-metric": `${group}.${k}`,
            "data-mean": m && m.mean != null ? m.mean : null }, pct(m));
        })));
    });
    fill(el, h("label", { class: "note" }, "crack state ", select),
      h("div", { class: "table-wrap" }, h("table", { class: "realizations", id: "crack-state-table" },
        h("thead", {}, head), h("tbody", {}, rows))),
      h("p", { class: "note" }, "Mean ± 95 % CI over the realizations of each point, in %: each realization's " +
        "broken joints by boundary kind and by mode (by dissipated energy), and its connected cracks by Kranz " +
        "type, at the chosen state. A realization without that state, or without joints (cracks) there, does " +
        "not count for its fractions; n is the realizations with the state."));
  }

  function propertyChart(id, results, stats, field, ylabel) {
    const el = document.getElementById(id);
    if (!results.length) { fill(el, emptyNote("No results yet.")); return; }
    const xa = xAxis(stats), ca = colourAxis(stats), ps = pointStyle(stats);
    const xs = stats.points.map((p) => xa.of(p.params));
    const d = xa.cats ? 1 : spacing(xs);
    const off = spreadOffsets(results, 0.5 * d);
    const xr = xa.cats ? null : extent(xs.concat(xs.map((x) => x - d / 2), xs.map((x) => x + d / 2)));
    const key = field === "poisson_ratio" ? "poisson_ratio" : "youngs_modulus_gpa";
    const unit = field === "poisson_ratio" ? "" : " GPa";
    // E and ν are null where the test does not measure them (a Brazilian disc): no mark.
    results = results.filter((r) => typeof r[field] === "number");
    if (!results.length) { fill(el, emptyNote("Not measured by this test.")); return; }
    const ys = results.map((r) => r[field]).concat(stats.points.flatMap((p) => p[key].ci95 || []));
    const f = frame({ width: chartWidth(el), x: xr, y: extent(ys, 0.1), cats: xa.cats, xlabel: xa.label, ylabel, title: ylabel });
    for (const r of results) {
      f.plot.append(s("circle", { class: "value-mark", "data-job": r.job, cx: f.px(xa.of(r.params) + off.get(r.job)),
        cy: f.py(r[field]), r: 2.8, fill: ps.colour(r.params), "fill-opacity": 0.55 }));
    }
    // Mean line across points (first axis order) with 95 % CI whiskers, at each point's x.
    const groups = ca ? ca.vals : [null];
    groups.forEach((gv, gi) => {
      const pts = stats.points.filter((p) => p[key].mean != null && (gv == null || String(p.params[ca.path]) === gv))
        .sort((a, b) => xa.of(a.params) - xa.of(b.params));
      const colour = ca ? SERIES[gi % SERIES.length] : "#1f2328";
      if (pts.length > 1) {
        f.plot.append(s("polyline", { fill: "none", stroke: colour, "stroke-width": 1.4,
          points: pts.map((p) => `${f.px(xa.of(p.params))},${f.py(p[key].mean)}`).join(" ") }));
      }
      for (const p of pts) {
        const xv = xa.of(p.params);
        f.plot.append(meanMark(f, p, p[key], xv, f.px(xv), colour, unit, gi % 2 ? -1 : 1));
      }
    });
    fill(el, f.svg, h("p", { class: "note" }, "Small dots: realizations; boxes and line: mean ± 95 % CI per point " +
      `(dashed, with n: fewer than ${minN().ci95}, not meaningful).`));
  }

  // ---------- realizations table ----------
  // Every stored realization, sortable by any column (click a heading; again to reverse).
  // Energy balance: |external − Σ others| / max(…) of the run's summary, as `energy_balance_error`
  // of a results row when the server sends it.
  const TABLE_ROWS = 200;
  function tableColumns(stats) {
    const num = (v) => fmt(v);
    return [
      { key: "job", label: "job", get: (r) => r.job },
      { key: "point", label: "point", get: (r) => r.point },
      ...stats.axes.map((path) => ({ key: "param:" + path, label: axisLabel(path), get: (r) => r.params[path] })),
      { key: "realization", label: "realiz.", get: (r) => r.realization },
      { key: "peak", label: "peak (MPa)", get: (r) => r.peak_stress_mpa },
      { key: "e", label: "E (GPa)", get: (r) => r.youngs_modulus_gpa },
      { key: "nu", label: "ν", get: (r) => r.poisson_ratio, show: (v) => fmt(v, 3) },
      { key: "strain", label: "strain at peak (%)", get: (r) => 100 * r.strain_at_peak, show: (v) => fmt(v, 3) },
      { key: "ci", label: "CI (MPa)", get: (r) => r.crack_initiation_mpa },
      { key: "cd", label: "CD (MPa)", get: (r) => r.crack_damage_mpa },
      { key: "cracks", label: "cracks", get: (r) => r.cracks.total },
      { key: "stop", label: "stop reason", text: true, get: (r) => r.stopped_because },
      { key: "energy", label: "energy balance (%)",
        get: (r) => (typeof r.energy_balance_error === "number" ? 100 * r.energy_balance_error : null),
        show: (v) => fmt(v, 2) },
      { key: "wall", label: "wall (s)", get: (r) => r.wall_s, show: (v) => fmt(v, 1) },
      { key: "worker", label: "worker", text: true, get: (r) => r.worker },
    ].map((c) => ({ show: num, ...c }));
  }
  // Ascending, missing values last whichever the direction.
  function compareValues(a, b, dir) {
    const none = (v) => v == null || (typeof v === "number" && !isFinite(v));
    if (none(a) || none(b)) return none(a) === none(b) ? 0 : none(a) ? 1 : -1;
    if (typeof a === "number" && typeof b === "number") return dir * (a - b);
    return dir * String(a).localeCompare(String(b));
  }
  function realizationsTable(results, stats) {
    const el = document.getElementById("realizations-card");
    if (!results.length) { fill(el, emptyNote("No results yet.")); return; }
    const cols = tableColumns(stats);
    const col = cols.find((c) => c.key === view.sort.key) || cols[0];
    const dir = view.sort.dir;
    const rows = results.slice().sort((a, b) => compareValues(col.get(a), col.get(b), dir) || a.job - b.job);
    const shown = view.tableAll ? rows : rows.slice(0, TABLE_ROWS);
    const thead = h("thead", {}, h("tr", {}, cols.map((c) => {
      const sorted = c.key === col.key;
      return h("th", { class: c.text ? null : "num", "data-key": c.key,
        "aria-sort": sorted ? (dir > 0 ? "ascending" : "descending") : "none" },
      h("button", { type: "button", class: "sort", title: "sort by " + c.label, onclick: () => {
        view.sort = { key: c.key, dir: sorted ? -dir : 1 };
        realizationsTable(view.results, view.stats);
      } }, c.label, sorted ? (dir > 0 ? " ▲" : " ▼") : ""));
    })));
    const tbody = h("tbody", {}, shown.map((r) => h("tr", { "data-job": r.job,
      class: view.curves.has(r.job) ? "picked" : null }, cols.map((c) => {
      const v = c.get(r);
      const text = v == null ? "–" : typeof v === "number" ? c.show(v) : String(v);
      return h("td", { class: c.text ? null : "num", "data-key": c.key,
        "data-value": typeof v === "number" ? v : v == null ? null : String(v) },
      c.key === "job" ? h("button", { type: "button", class: "link", title: "show its curve and specimen",
        onclick: () => toggleCurve(r) }, text) : text);
    }))));
    const noEnergy = results.every((r) => typeof r.energy_balance_error !== "number");
    fill(el,
      h("div", { class: "table-wrap" }, h("table", { class: "realizations", id: "realizations" }, thead, tbody)),
      rows.length > shown.length ? h("button", { type: "button", id: "table-all",
        onclick: () => { view.tableAll = true; realizationsTable(view.results, view.stats); } },
      `Show all ${rows.length} rows (${shown.length} shown)`) : null,
      stopReasons(stats),
      h("p", { class: "note" }, "Click a heading to sort (again to reverse); a job number shows its curve and specimen. " +
        "Strain in % as in cracks.svg. CI and CD: crack initiation and damage stresses." +
        (noEnergy ? " Energy balance: this server's results rows do not carry it yet." : "")));
  }

  // How many realizations stopped for each reason, over all points (`stop_reasons` of /stats).
  function stopReasons(stats) {
    const counts = {};
    for (const p of stats.points) {
      for (const [k, n] of Object.entries(p.stop_reasons || {})) counts[k] = (counts[k] || 0) + n;
    }
    const keys = Object.keys(counts).sort((a, b) => counts[b] - counts[a] || a.localeCompare(b));
    if (!keys.length) return null;
    return h("p", { class: "note", id: "stop-reasons" }, "Stop reasons: ",
      ...keys.flatMap((k, i) => [i ? ", " : "", h("span", { "data-reason": k, "data-count": counts[k] }, `${k} ${counts[k]}`)]));
  }

  // ---------- specimen picture ----------
  // The picture of realization `r` (a result row), or the hint when `r` is null. Without a
  // token the <img> loads the endpoint itself; behind a token (an <img> cannot send one) the
  // picture is fetched with it and shown from a blob URL.
  async function showSpecimen(r) {
    const el = document.getElementById("specimen-card");
    if (el.dataset.blob) { URL.revokeObjectURL(el.dataset.blob); delete el.dataset.blob; }
    view.specimen = r ? r.job : null;
    if (!r) {
      fill(el, emptyNote("Click a point in the strength chart to see that realization's specimen: " +
        "grains coloured by mineral, cracks coloured by boundary kind and dashed by mode."));
      return;
    }
    const path = `/sweeps/${view.id}/jobs/${r.job}/specimen.svg`;
    const xa = view.stats ? xAxis(view.stats) : null;
    const ca = view.stats ? colourAxis(view.stats) : null;
    const params = [xa, ca].filter((a) => a && a.path)
      .map((a) => `${a.label} = ${typeof r.params[a.path] === "number" ? fmt(r.params[a.path]) : r.params[a.path]}`);
    const what = `job ${r.job}, point ${r.point}${params.length ? " (" + params.join(", ") + ")" : ""}, ` +
      `realization ${r.realization}`;
    const caption = h("figcaption", { id: "specimen-caption" },
      h("b", {}, `Job ${r.job}`), ` · point ${r.point}`, params.length ? ` (${params.join(", ")})` : "",
      ` · realization ${r.realization} · peak ${fmt(r.peak_stress_mpa)} MPa · ${r.cracks.total} cracks`);
    const missing = (e) => {
      if (view.specimen !== r.job) return;
      fill(el, h("p", { class: e.status === 404 ? "empty" : "empty err", id: "no-specimen" },
        e.status === 404
          ? `No picture for this realization (${what}): its worker posted none.`
          : `The picture of ${what} could not be loaded: ${e.message}`));
    };
    let src = "/api/v1" + path;
    const token = localStorage.getItem("grainfrac.token");
    if (token) {
      try {
        src = URL.createObjectURL(await fetchBlob(path, token));
      } catch (e) { missing(e); return; }
      if (view.specimen !== r.job) { URL.revokeObjectURL(src); return; }
      el.dataset.blob = src;
    }
    const img = h("img", { id: "specimen-img", class: "specimen", src, "data-job": r.job,
      alt: `Specimen of ${what}: grains coloured by mineral, cracks by boundary kind and mode` });
    // Only the status says why an <img> failed: ask the endpoint itself.
    img.addEventListener("error", () => {
      fetchBlob(path, token).then(() => missing(new Error("not an image the browser can draw")), missing);
    });
    fill(el, h("figure", { class: "specimen" }, h("a", { href: token ? src : "/api/v1" + path,
      target: "_blank", rel: "noopener", title: "open the picture on its own" }, img), caption));
  }
  async function fetchBlob(path, token) {
    const r = await fetch("/api/v1" + path,
      { headers: token ? { Authorization: "Bearer " + token } : {} });
    if (!r.ok) {
      let msg = r.status + " " + r.statusText;
      try { msg = (await r.json()).error.message; } catch (_) { /* not JSON */ }
      const err = new Error(msg);
      err.status = r.status;
      throw err;
    }
    return r.blob();
  }

  // ---------- curves ----------
  // Clicking a mark adds its curve and shows its specimen; clicking it again removes the curve
  // (and, if it was showing, the picture falls back to the last curve still shown).
  async function toggleCurve(r) {
    if (view.curves.has(r.job)) {
      view.curves.delete(r.job);
      if (view.specimen === r.job) {
        const rest = [...view.curves.values()];
        showSpecimen(rest.length ? rest[rest.length - 1].row : null);
      }
    } else {
      showSpecimen(r);
      const colour = SERIES[[...Array(SERIES.length).keys()].find((i) =>
        ![...view.curves.values()].some((c) => c.colour === SERIES[i])) ?? view.curves.size % SERIES.length];
      view.curves.set(r.job, { row: r, colour, data: null, error: null });
      try {
        view.curves.get(r.job).data = await api(`/sweeps/${view.id}/jobs/${r.job}/curve?format=json`);
      } catch (e) {
        if (view.curves.has(r.job)) view.curves.get(r.job).error = e.message;
      }
    }
    document.querySelectorAll("#scatter-card .result-mark").forEach(markPicked);
    document.querySelectorAll("#realizations tbody tr").forEach((tr) =>
      tr.classList.toggle("picked", view.curves.has(+tr.dataset.job)));
    curvesChart();
  }

  // A mark whose curve is shown is ringed in its curve's colour.
  function markPicked(m) {
    const c = view.curves.get(+m.getAttribute("data-job"));
    m.classList.toggle("picked", !!c);
    if (c) m.setAttribute("stroke", c.colour); else m.removeAttribute("stroke");
  }

  // Where a curve's peak, CI and CD fall, as cracks.svg marks them: the peak is the curve's
  // highest sample; CI and CD where the rising curve first reaches them. The summary measures
  // them on the same stress as its peak (the deviator in biaxial: σ₁ less the confinement), so
  // they are placed at the curve's offset from that peak.
  function curveMarks(row, pts) {
    if (!pts.length) return null;
    let pk = 0;
    pts.forEach(([, y], i) => { if (y > pts[pk][1]) pk = i; });
    let offset = pts[pk][1] - row.peak_stress_mpa;
    if (!isFinite(offset)) offset = 0;
    const reach = (v) => {
      if (v == null || !isFinite(v)) return null;
      for (let i = 0; i <= pk; i++) if (pts[i][1] >= v + offset) return i;
      return null;
    };
    return { peak: pk, ci: reach(row.crack_initiation_mpa), cd: reach(row.crack_damage_mpa) };
  }

  function curvesChart() {
    const el = document.getElementById("curves-card");
    const list = [...view.curves.entries()];
    if (!list.length) { fill(el, emptyNote("Click a point in the strength chart to add its stress–strain curve.")); return; }
    const ok = list.filter(([, c]) => c.data && c.data.axial_strain && c.data.axial_stress_mpa);
    const xs = ok.flatMap(([, c]) => c.data.axial_strain), ys = ok.flatMap(([, c]) => c.data.axial_stress_mpa);
    // Strain in %, the unit of cracks.svg.
    const f = frame({ width: chartWidth(el), x: extent(xs.map((x) => x * 100)), y: extent(ys.concat([0])),
      xlabel: "axial strain (%)", ylabel: "axial stress (MPa)", title: "stress–strain curves" });
    for (const [job, c] of ok) {
      const r = c.row;
      const pts = c.data.axial_strain.map((x, i) => [x, c.data.axial_stress_mpa[i]])
        .filter(([x, y]) => x != null && y != null && isFinite(x) && isFinite(y));
      f.plot.append(s("polyline", { class: "curve", "data-job": job, fill: "none", stroke: c.colour,
        "stroke-width": 1.8, points: pts.map(([x, y]) => `${f.px(x * 100)},${f.py(y)}`).join(" ") }));
      const mk = curveMarks(r, pts);
      if (!mk) continue;
      for (const [name, i, v, dash] of [["ci", mk.ci, r.crack_initiation_mpa, "6 3"], ["cd", mk.cd, r.crack_damage_mpa, "2 2"]]) {
        if (i == null) continue;
        const x = f.px(100 * pts[i][0]);
        f.plot.append(s("line", { class: name + "-mark", "data-job": job, "data-strain-pct": 100 * pts[i][0],
          "data-stress": v, x1: x, x2: x, y1: f.m.t, y2: f.H - f.m.b, stroke: c.colour, "stroke-width": 1.2,
          "stroke-dasharray": dash },
        s("title", {}, `job ${job}: ${name.toUpperCase()} ${fmt(v)} MPa, first reached at ${fmt(100 * pts[i][0], 3)} % strain`)));
      }
      const [px, py] = pts[mk.peak];
      f.plot.append(s("circle", { class: "peak-mark", "data-job": job, "data-strain-pct": 100 * px,
        "data-stress": py, cx: f.px(100 * px), cy: f.py(py), r: 4.5, fill: c.colour, stroke: "#fff", "stroke-width": 1.5 },
      s("title", {}, `job ${job}: peak ${fmt(r.peak_stress_mpa)} MPa at ${fmt(100 * px, 3)} % strain`)));
    }
    const xa = view.stats ? xAxis(view.stats) : null;
    const chips = h("div", { class: "curve-list" }, list.map(([job, c]) => {
      const r = c.row;
      const marks = `peak ${fmt(r.peak_stress_mpa)} · CI ${fmt(r.crack_initiation_mpa)} · CD ${fmt(r.crack_damage_mpa)} MPa`;
      return h("button", { style: `border-color:${c.colour};color:${c.colour}`, title: "remove", "data-job": job,
        onclick: () => toggleCurve(r) },
      `job ${job}` + (xa && xa.path ? ` (${fmt(r.params[xa.path])})` : "") + ` r${r.realization} · ` +
        (c.error ? c.error : c.data ? marks : "loading") + " ×");
    }));
    const key = h("div", { class: "chart-legend" },
      h("span", { class: "key" }, swatch("circle", "#1f2328"), " peak"),
      h("span", { class: "key" }, swatch("whisker", "#1f2328", "6 3"), " CI: crack initiation"),
      h("span", { class: "key" }, swatch("whisker", "#1f2328", "2 2"), " CD: crack damage"));
    fill(el, f.svg, key, chips);
  }

  // ---------- router and polling ----------
  async function tick() {
    const app = document.getElementById("app");
    const m = location.pathname.match(/^\/sweeps\/(\d+)\/?$/);
    try {
      if (m) await sweepView(app, +m[1]);
      else await listView(app);
      setLive(true);
      hideBanner();
    } catch (e) {
      if (e instanceof AuthNeeded) { askToken(); return false; }
      if (e.status === 404) {
        app.replaceChildren(h("h1", {}, "Not found"), h("p", {}, e.message, " ", h("a", { href: "/" }, "All sweeps")));
        return false;
      }
      if (e instanceof TypeError) setLive(false); else noteError(e.message);
    }
    return true;
  }
  async function loop() {
    if (await tick()) setTimeout(loop, POLL_MS);
  }
  // Charts are drawn at their card's width: redraw them when the window's width changes.
  let drawnWidth = window.innerWidth, resizeTimer = null;
  window.addEventListener("resize", () => {
    if (window.innerWidth === drawnWidth) return;
    drawnWidth = window.innerWidth;
    clearTimeout(resizeTimer);
    resizeTimer = setTimeout(() => {
      if (!view.stats || !document.getElementById("scatter-card")) return;
      renderCharts();
      curvesChart();
    }, 100);
  });
  loop();
})();

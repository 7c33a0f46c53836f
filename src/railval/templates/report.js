// railval's run report: the plots, drawn with BokehJS (inlined above) from the data
// embedded in #report-data. Lines are at display resolution (see the page's note); the
// run's bag holds the full-resolution signals.
"use strict";
(function () {
  const DATA = JSON.parse(document.getElementById("report-data").textContent);
  const plt = Bokeh.Plotting;
  const SIM = "#1f4e9c";   // simulated: dark blue, solid
  const MEAS = "#e07b00";  // measured: orange, dashed
  const LIMIT = "#b00020";
  const SIGNAL_COLOURS = ["#1f4e9c", "#e07b00", "#2a9d4b", "#8e44ad", "#6d6d6d", "#c2185b"];
  const TOOLS = "pan,box_zoom,wheel_zoom,reset,save";
  const GAP = -32768;
  const state = { section: null, quantity: null, zone: "all", allSignals: false, diag: null };
  const PRINT = new URLSearchParams(location.hash.replace(/^#/, "")).get("print") === "1";

  function decode(t) {
    if (!t) { return null; }
    const bytes = Uint8Array.from(atob(t.d), function (c) { return c.charCodeAt(0); });
    const view = new DataView(bytes.buffer);
    const x = new Float64Array(t.n), y = new Float64Array(t.n);
    for (let i = 0; i < t.n; i++) {
      const code = view.getInt16(2 * i, true);
      x[i] = t.x0 + i * t.dx;
      y[i] = code === GAP ? NaN : t.o + t.s * code;
    }
    return { x: Array.from(x), y: Array.from(y) };
  }

  function fmt(v, digits) {
    if (v === null || v === undefined || !isFinite(v)) { return "not finite"; }
    return Number(v).toPrecision(digits || 4);
  }

  function span(p, value, colour, dash) {
    if (value === null || value === undefined || !isFinite(value)) { return; }
    p.add_layout(new Bokeh.Span({ location: value, dimension: "width", line_color: colour,
                                  line_dash: dash, line_width: 1.5 }));
  }

  function figure(attrs) {
    // print mode: fixed sizes, no toolbar (many plots on one page: no layout listens
    // to the page's size)
    const base = PRINT ? { tools: "", height: 200, width: 480, sizing_mode: "fixed", toolbar_location: null }
      : { tools: TOOLS, height: 230, sizing_mode: "stretch_width", toolbar_location: "above" };
    const merged = Object.assign({}, base, attrs);
    if (PRINT) { merged.sizing_mode = "fixed"; merged.width = merged.width > 480 ? merged.width : 480; delete merged.tools; merged.toolbar_location = null; }
    return plt.figure(merged);
  }

  function lines(p, sim, meas, suffixSim, suffixMeas) {
    const s = decode(sim), m = decode(meas);
    if (s) { p.line(s.x, s.y, { line_color: SIM, line_width: 1.6, legend_label: "simulated" + (suffixSim || "") }); }
    if (m) { p.line(m.x, m.y, { line_color: MEAS, line_width: 1.6, line_dash: "dashed", legend_label: "measured" + (suffixMeas || "") }); }
    if (s || m) { p.legend.location = "top_left"; p.legend.click_policy = "hide"; p.legend.label_text_font_size = "9pt"; }
  }

  function show(el, item) {
    el.innerHTML = "";
    return plt.show(item, el);
  }

  // ---- the Method 2 chart -----------------------------------------------------------
  function drawNormalised() {
    const q = DATA.quantities;
    const cap = DATA.cap;
    const symbols = q.map(function (r) { return r.symbol; });
    const src = new Bokeh.ColumnDataSource({ data: {
      q: symbols,
      mean: q.map(function (r) { return r.normalised_mean === null ? cap : Math.min(Math.abs(r.normalised_mean), cap); }),
      std: q.map(function (r) { return r.normalised_std === null ? cap : Math.min(r.normalised_std, cap); }),
    } });
    const p = figure({ x_range: symbols, height: 300, y_axis_label: "normalised value [-]",
                       title: "Normalised mean and standard deviation per quantity (validated: all <= 1)" });
    p.vbar({ x: { field: "q", transform: new Bokeh.Dodge({ value: -0.18, range: p.x_range }) },
             top: { field: "mean" }, width: 0.34, source: src, fill_color: SIM, line_color: SIM,
             legend_label: "|mean| / limit" });
    p.vbar({ x: { field: "q", transform: new Bokeh.Dodge({ value: 0.18, range: p.x_range }) },
             top: { field: "std" }, width: 0.34, source: src, fill_color: MEAS, line_color: MEAS,
             legend_label: "std / limit" });
    span(p, 1.0, LIMIT, "solid");
    p.xaxis.major_label_orientation = 0.6;
    p.legend.location = "top_right";
    return show(document.getElementById("normalised-plot"), p);
  }

  // ---- the section workbench ----------------------------------------------------------
  function sectionsOfZone() {
    return DATA.sections.filter(function (s) {
      return state.zone === "all" || String(s.zone) === state.zone;
    });
  }

  function fillSections() {
    const select = document.getElementById("section-select");
    select.innerHTML = "";
    sectionsOfZone().forEach(function (s) {
      const o = document.createElement("option");
      o.value = s.id;
      o.textContent = s.id + " (zone " + s.zone + ")" + (s.failed ? ": failed" : (DATA.display[s.id] ? "" : ": no signals"));
      select.appendChild(o);
    });
    if (!sectionsOfZone().some(function (s) { return s.id === state.section; })) {
      const first = sectionsOfZone()[0];
      state.section = first ? first.id : null;
    }
    select.value = state.section;
  }

  function quantityOf(id) {
    return DATA.quantities.find(function (q) { return q.quantity === id; });
  }

  function valueOf(section, quantity, signal) {
    const key = section + "|" + quantity + "|" + signal;
    return DATA.values[key] || null;
  }

  function drawSection() {
    return drawSectionInto(document.getElementById("section-plots"), document.getElementById("section-note"));
  }

  function drawSectionInto(el, note) {
    const sec = DATA.sections.find(function (s) { return s.id === state.section; });
    const shown = DATA.display[state.section];
    document.body.dataset.drawnSection = "";
    if (!sec || !shown) {
      el.innerHTML = "";
      note.textContent = sec && sec.failed ? "Section " + sec.id + " could not be simulated: " + sec.failed
        : "No signals archived for this section" + (sec && sec.missing ? ": " + sec.missing : ".");
      document.body.dataset.drawnSection = state.section || "";
      return Promise.resolve();
    }
    const q = quantityOf(state.quantity);
    if (!q) { state.allSignals = true; }  // no quantity scored: every signal as recorded
    const signals = state.allSignals ? Object.keys(shown.signals) : DATA.quantity_signals[state.quantity] || [];
    note.textContent = "Section " + sec.id + ", zone " + sec.zone + ", " + sec.speed_kmh + " km/h, " +
      sec.length_m + " m. Simulated: dark blue, solid; measured: orange, dashed. " +
      (state.allSignals ? "The signals over the section (time from the section start). " : "Left: the signals over the section (time from the section start). ") +
      (state.allSignals ? "" : "Right: as " + q.symbol + " evaluates them (after filter" + (q.sliding_mean ? " and " + q.sliding_mean : "") +
      ", against distance), the characteristic values as horizontal lines (" + q.statistic + ").");
    const rows = [];
    let xRange = null;
    signals.forEach(function (sid) {
      const sig = shown.signals[sid];
      if (!sig) { return; }
      const left = figure({ title: sid + " [" + sig.unit + "]", x_axis_label: "time from the section start [s]",
                            x_range: xRange || undefined });
      xRange = xRange || left.x_range;
      lines(left, sig.sim, sig.meas);
      const row = [left];
      if (!state.allSignals) {
        const proc = (shown.processed[state.quantity] || {})[sid];
        const value = valueOf(sec.id, state.quantity, sid);
        const right = figure({ title: q.symbol + " of " + sid + " [" + q.unit + "]", x_axis_label: "distance from the section start [m]" });
        if (proc) {
          lines(right, proc.sim, proc.meas,
                value ? ": " + fmt(value[0]) : "", value ? ": " + fmt(value[1]) : "");
          if (value) { span(right, value[0], SIM, "solid"); span(right, value[1], MEAS, "dashed"); }
        }
        row.push(right);
      }
      rows.push(row);
    });
    if (rows.length === 0) {
      el.innerHTML = "";
      note.textContent += " (no signal of this quantity in this section's zone)";
      document.body.dataset.drawnSection = sec.id;
      return Promise.resolve();
    }
    const mode = PRINT ? { toolbar_location: null } : { sizing_mode: "stretch_width" };
    const grid = state.allSignals ? plt.gridplot(rows.map(function (r) { return r[0]; }), Object.assign({ ncols: 2 }, mode))
      : plt.gridplot(rows, mode);
    return show(el, grid).then(function () { document.body.dataset.drawnSection = sec.id; });
  }

  // ---- diagnosis --------------------------------------------------------------------
  function table(el, head, rows, onclick) {
    const t = document.createElement("table");
    const h = t.createTHead().insertRow();
    head.forEach(function (c) { const th = document.createElement("th"); th.textContent = c; h.appendChild(th); });
    const b = t.createTBody();
    rows.forEach(function (r, i) {
      const tr = b.insertRow();
      r.forEach(function (c) { tr.insertCell().textContent = c; });
      if (onclick) { tr.classList.add("link"); tr.onclick = function () { onclick(i); }; }
    });
    el.innerHTML = "";
    el.appendChild(t);
  }

  function drawDiagnosis() {
    return drawDiagnosisInto(state.diag, null);
  }

  function drawDiagnosisInto(quantity, box) {
    const d = DATA.diagnosis.find(function (x) { return x.quantity === quantity; });
    const part = function (id, cls) { return box ? box.querySelector("." + cls) : document.getElementById(id); };
    const el = part("diagnosis-plots", "p-diff");
    document.body.dataset.drawnDiagnosis = "";
    if (!d) { el.innerHTML = ""; return Promise.resolve(); }
    const unit = d.unit && d.unit !== "1" && d.unit !== "-" ? " [" + d.unit + "]" : "";
    const order = DATA.sections.map(function (s) { return s.id; }).filter(function (id) {
      return d.differences.some(function (r) { return r.section === id; });
    });
    const diff = figure({ x_range: order, height: 300, title: "Set of differences simulation − measurement" + unit + " per section and signal",
                          y_axis_label: "difference" + unit });
    const bySignal = {};
    d.differences.forEach(function (r) { (bySignal[r.signal] = bySignal[r.signal] || []).push(r); });
    Object.keys(bySignal).forEach(function (sig, i) {
      const rs = bySignal[sig];
      diff.scatter(rs.map(function (r) { return r.section; }), rs.map(function (r) { return r.difference; }),
                   { size: 8, marker: ["circle", "square", "triangle", "diamond"][i % 4], fill_color: SIGNAL_COLOURS[i % 6],
                     line_color: SIGNAL_COLOURS[i % 6], legend_label: sig });
    });
    const mean = d.mean;
    if (mean !== null && mean !== undefined && order.length) {
      diff.line(order, order.map(function () { return mean; }), { line_color: "#222", line_width: 1.5, legend_label: "mean" });
      [1, -1].forEach(function (sign, i) {
        const opts = { line_color: LIMIT, line_dash: "dashed", line_width: 1.2 };
        if (i === 0) { opts.legend_label = "± limit of the mean"; }
        diff.line(order, order.map(function () { return sign * d.limit_mean; }), opts);
      });
    }
    diff.xaxis.major_label_orientation = 0.8;
    diff.legend.location = "top_left";
    diff.legend.orientation = "horizontal";
    diff.legend.background_fill_alpha = 0.7;
    diff.legend.click_policy = "hide";
    const sc = figure({ height: 320, title: "Simulated against measured characteristic values" + unit,
                        x_axis_label: "measured" + unit, y_axis_label: "simulated" + unit, sizing_mode: "fixed", width: 420 });
    const all = d.differences.map(function (r) { return r.measured; }).concat(d.differences.map(function (r) { return r.simulated; }));
    if (all.length) {
      const lo = Math.min.apply(null, all), hi = Math.max.apply(null, all);
      sc.line([lo, hi], [lo, hi], { line_color: "#222", line_dash: "dotted", legend_label: "equality" });
    }
    Object.keys(bySignal).forEach(function (sig, i) {
      const rs = bySignal[sig];
      sc.scatter(rs.map(function (r) { return r.measured; }), rs.map(function (r) { return r.simulated; }),
                 { size: 7, marker: ["circle", "square", "triangle", "diamond"][i % 4], fill_color: SIGNAL_COLOURS[i % 6], line_color: SIGNAL_COLOURS[i % 6] });
    });
    sc.legend.location = "top_left";
    const top = d.influence.slice(0, 10);
    const infl = figure({ x_range: top.map(function (r) { return r.section; }), height: 320, width: 520, sizing_mode: "fixed",
                          title: "Change of the normalised values with the section left out", y_axis_label: "change [-]" });
    const src = new Bokeh.ColumnDataSource({ data: { s: top.map(function (r) { return r.section; }),
      m: top.map(function (r) { return r.change_mean === null ? 0 : r.change_mean; }),
      sd: top.map(function (r) { return r.change_std === null ? 0 : r.change_std; }) } });
    infl.vbar({ x: { field: "s", transform: new Bokeh.Dodge({ value: -0.18, range: infl.x_range }) }, top: { field: "m" }, width: 0.34,
                source: src, fill_color: SIM, line_color: SIM, legend_label: "|mean| / limit" });
    infl.vbar({ x: { field: "s", transform: new Bokeh.Dodge({ value: 0.18, range: infl.x_range }) }, top: { field: "sd" }, width: 0.34,
                source: src, fill_color: MEAS, line_color: MEAS, legend_label: "std / limit" });
    infl.xaxis.major_label_orientation = 0.8;
    infl.legend.location = "bottom_right";
    table(part("influence-table", "p-itab"),
          ["section", "zone", "values", "|mean| / limit without", "std / limit without", "change mean", "change std"],
          d.influence.slice(0, 10).map(function (r) {
            return [r.section, r.zone, r.values, fmt(r.normalised_mean, 3), fmt(r.normalised_std, 3), fmt(r.change_mean, 2), fmt(r.change_std, 2)];
          }),
          function (i) { selectSection(d.influence[i].section, d.quantity); });
    const groupRows = function (gs) {
      return gs.map(function (g) { return [g.key, g.n, fmt(g.mean, 3), fmt(g.std, 3), fmt(g.normalised_mean, 3), fmt(g.normalised_std, 3)]; });
    };
    const head = ["", "n", "mean" + unit, "std" + unit, "|mean| / limit", "std / limit"];
    table(part("zone-table", "p-ztab"), ["zone"].concat(head.slice(1)), groupRows(d.by_zone));
    table(part("signal-table", "p-stab"), ["signal"].concat(head.slice(1)), groupRows(d.by_signal));
    part("diagnosis-note", "note").textContent = d.symbol + ": |mean| / limit " + fmt(d.normalised_mean, 3) +
      ", std / limit " + fmt(d.normalised_std, 3) + " over " + d.n + " values. " +
      (d.warnings && d.warnings.length ? d.warnings.join(" ") + " " : "") +
      "Click a row of the influence table to see that section's signals.";
    return Promise.all([show(el, diff), show(part("scatter-plot", "p-scatter"), sc),
                        show(part("influence-plot", "p-infl"), infl)])
      .then(function () { document.body.dataset.drawnDiagnosis = d.quantity; });
  }

  // ---- robustness box plots -----------------------------------------------------------
  function drawBoxes() {
    const el = document.getElementById("box-plot");
    if (!el || !DATA.boxes) { return Promise.resolve(); }
    const b = DATA.boxes;
    const plots = ["mean", "std"].map(function (stat) {
      const rows = b.quantities;
      const x = rows.map(function (r) { return r.symbol; });
      const get = function (k) { return rows.map(function (r) { return Math.min(r[stat][k], DATA.cap); }); };
      const p = figure({ x_range: x, height: 300, title: "normalised " + stat + " over the " + b.label,
                         y_axis_label: stat === "mean" ? "|mean| / limit" : "std / limit" });
      p.segment({ x0: x, y0: get("whisker_low"), x1: x, y1: get("q1"), line_color: "#444" });
      p.segment({ x0: x, y0: get("q3"), x1: x, y1: get("whisker_high"), line_color: "#444" });
      p.vbar({ x: x, bottom: get("q1"), top: get("q3"), width: 0.6, fill_color: stat === "mean" ? SIM : MEAS, fill_alpha: 0.5, line_color: "#444" });
      p.rect({ x: x, y: get("median"), width: 0.6, height: 0.002, line_color: "#000", line_width: 2 });
      span(p, 1.0, LIMIT, "solid");
      p.xaxis.major_label_orientation = 0.8;
      return p;
    });
    return show(el, plt.gridplot([plots], { sizing_mode: "stretch_width" }));
  }

  // ---- print mode (#print=1): every quantity's diagnosis and every section -----------
  // A drawn section becomes pictures of its canvases and its Bokeh view is removed:
  // hundreds of live views make each further one slower (the layout of all of them).
  function freeze(el) {
    const canvases = [];
    const walk = function (node) {
      if (node.tagName === "CANVAS") { canvases.push(node); }
      if (node.shadowRoot) { walk(node.shadowRoot); }
      Array.from(node.children || []).forEach(walk);
    };
    walk(el);
    // a plot's layers (primary, overlays) share a parent: composed into one picture
    const groups = new Map();
    canvases.filter(function (c) { return c.width > 50 && c.height > 50; }).forEach(function (c) {
      const key = c.parentNode;
      if (!groups.has(key)) { groups.set(key, []); }
      groups.get(key).push(c);
    });
    const pictures = Array.from(groups.values()).map(function (layers) {
      const out = document.createElement("canvas");
      out.width = layers[0].width; out.height = layers[0].height;
      const ctx = out.getContext("2d");
      ctx.fillStyle = "#fff"; ctx.fillRect(0, 0, out.width, out.height);
      layers.forEach(function (layer) { ctx.drawImage(layer, 0, 0); });
      const img = document.createElement("img");
      img.src = out.toDataURL("image/png");
      img.style.width = (out.width / (window.devicePixelRatio || 1)) + "px";
      return img;
    });
    const views = Bokeh.index ? Object.values(Bokeh.index) : [];
    views.forEach(function (v) { if (el.contains(v.el) || (v.el && v.el.parentNode === el)) { v.remove(); } });
    el.innerHTML = "";
    el.classList.add("frozen");
    pictures.forEach(function (img) { el.appendChild(img); });
  }

  function printAll() {
    document.body.classList.add("print-mode");
    const diagEl = document.getElementById("diagnosis-print");
    const secEl = document.getElementById("section-print");
    let chain = Promise.resolve();
    const pause = function () { return new Promise(function (r) { setTimeout(r, 0); }); };
    DATA.diagnosis.forEach(function (d) {
      chain = chain.then(pause).then(function () {
        const box = document.createElement("div");
        box.className = "print-block";
        box.innerHTML = "<h3>" + d.symbol + "</h3><p class='note'></p><div class='p-diff'></div>" +
          "<div class='columns'><div class='p-scatter'></div><div class='p-infl'></div></div>" +
          "<div class='columns'><div class='p-itab'></div><div><div class='p-ztab'></div><div class='p-stab'></div></div></div>";
        diagEl.appendChild(box);
        return drawDiagnosisInto(d.quantity, box);
      });
    });
    // a task of its own per block: the browser lays out and paints between them
    DATA.sections.forEach(function (sec) {
      chain = chain.then(pause).then(function () {
        const box = document.createElement("div");
        box.className = "print-block";
        box.innerHTML = "<h3>Section " + sec.id + "</h3><p class='note'></p><div class='p-sec'></div>";
        secEl.appendChild(box);
        state.section = sec.id; state.allSignals = true;
        const target = box.querySelector(".p-sec");
        return drawSectionInto(target, box.querySelector(".note")).then(function () {
          return freeze(target);
        });
      });
    });
    return chain;
  }

  // ---- wiring -------------------------------------------------------------------------
  function selectSection(section, quantity) {
    state.zone = "all";
    document.getElementById("zone-select").value = "all";
    state.section = section;
    if (quantity) { state.quantity = quantity; document.getElementById("quantity-select").value = quantity; }
    fillSections();
    document.getElementById("signals").scrollIntoView();
    return drawSection();
  }
  window.railvalReport = {
    selectSection: selectSection,
    selectQuantity: function (q) { state.quantity = q; document.getElementById("quantity-select").value = q; return drawSection(); },
    selectDiagnosis: function (q) { state.diag = q; document.getElementById("diagnosis-select").value = q; return drawDiagnosis(); },
  };

  function init() {
    const worst = DATA.quantities.slice().sort(function (a, b) {
      const w = function (r) { return Math.max(r.normalised_mean === null ? Infinity : Math.abs(r.normalised_mean), r.normalised_std === null ? Infinity : r.normalised_std); };
      return w(b) - w(a);
    })[0];
    state.quantity = state.diag = worst ? worst.quantity : null;
    const hash = new URLSearchParams(location.hash.replace(/^#/, ""));
    const quantities = document.getElementById("quantity-select");
    const diag = document.getElementById("diagnosis-select");
    DATA.quantities.forEach(function (q) {
      [quantities, diag].forEach(function (sel) {
        const o = document.createElement("option"); o.value = q.quantity; o.textContent = q.label; sel.appendChild(o);
      });
    });
    if (hash.get("quantity")) { state.quantity = state.diag = hash.get("quantity"); }
    quantities.value = state.quantity; diag.value = state.diag;
    const first = DATA.sections.find(function (s) { return DATA.display[s.id]; }) || DATA.sections[0];
    state.section = hash.get("section") || (first ? first.id : null);
    fillSections();
    document.getElementById("zone-select").onchange = function (e) { state.zone = e.target.value; fillSections(); drawSection(); };
    document.getElementById("section-select").onchange = function (e) { state.section = e.target.value; drawSection(); };
    quantities.onchange = function (e) { state.quantity = e.target.value; drawSection(); };
    document.getElementById("all-signals").onchange = function (e) { state.allSignals = e.target.checked; drawSection(); };
    diag.onchange = function (e) { state.diag = e.target.value; drawDiagnosis(); };
    const drawn = hash.get("print") ? [drawNormalised(), printAll(), drawBoxes()]
      : [drawNormalised(), drawSection(), drawDiagnosis(), drawBoxes()];
    Promise.all(drawn).then(function () {
      document.body.dataset.ready = "yes";
    }, function (err) {
      document.body.dataset.ready = "error";
      console.error(err);
    });
  }
  init();
})();

"use strict";
// lightcheck lab: the page talks to its server over one websocket (docs/lab.md).
(function () {
  const params = new URLSearchParams(location.search);
  const token = params.get("token") || document.body.dataset.token;
  const $ = (sel) => document.querySelector(sel);
  const controlsRoot = $("#controls");
  let socket = null;
  let current = {};     // key -> value, as the server last said
  let eyeTarget = null; // camera.target, for the orbit

  function show(text) {
    const box = $("#message");
    box.textContent = text;
    box.hidden = !text;
  }

  function send(obj) {
    if (socket && socket.readyState === WebSocket.OPEN) socket.send(JSON.stringify(obj));
  }

  function set(key, value) {
    show("");
    const changes = {};
    changes[key] = value;
    send({op: "set", changes: changes});
  }

  function fmt(v) {
    if (v === null || v === undefined) return "–";
    if (typeof v !== "number") return String(v);
    return Math.abs(v) >= 100 ? v.toFixed(1) : v.toPrecision(4);
  }

  // -- controls, built from the server's description (the scene schema as data) ----------
  function control(c) {
    const row = document.createElement("div");
    row.className = "control" + (c.group ? " group-" + c.group : "");
    const name = document.createElement("span");
    name.className = "name";
    name.textContent = c.label;
    if (c.help) name.title = c.help;
    row.appendChild(name);
    let el;
    if (c.kind === "select") {
      el = document.createElement("select");
      for (const o of c.options) {
        const opt = document.createElement("option");
        opt.value = o; opt.textContent = o;
        el.appendChild(opt);
      }
      el.addEventListener("change", () => set(c.key, el.value));
      row.appendChild(el);
    } else if (c.kind === "bool") {
      el = document.createElement("input");
      el.type = "checkbox";
      el.addEventListener("change", () => set(c.key, el.checked));
      row.appendChild(el);
    } else if (c.kind === "number") {
      el = document.createElement("input");
      el.type = "range";
      el.min = c.min; el.max = c.max; el.step = c.step;
      const box = document.createElement("input");
      box.type = "number"; box.step = "any"; box.dataset.for = c.key;
      el.addEventListener("input", () => { box.value = el.value; set(c.key, parseFloat(el.value)); });
      box.addEventListener("change", () => { el.value = box.value; set(c.key, parseFloat(box.value)); });
      row.appendChild(el); row.appendChild(box);
    } else if (c.kind === "vec3") {
      el = document.createElement("span");
      for (let i = 0; i < 3; i++) {
        const box = document.createElement("input");
        box.type = "number"; box.step = "any"; box.dataset.index = i;
        box.addEventListener("change", () => {
          const v = Array.from(el.querySelectorAll("input")).map((b) => parseFloat(b.value));
          set(c.key, v);
        });
        el.appendChild(box);
      }
      row.appendChild(el);
    } else {
      return null;
    }
    el.dataset.key = c.key;
    el.dataset.kind = c.kind;
    return row;
  }

  function fieldset(title, list) {
    const fs = document.createElement("fieldset");
    const lg = document.createElement("legend");
    lg.textContent = title;
    fs.appendChild(lg);
    for (const c of list) {
      const row = control(c);
      if (row) fs.appendChild(row);
    }
    controlsRoot.appendChild(fs);
    return fs;
  }

  function orbit(fs) {
    // azimuth / elevation about camera.target; the eye is sent as camera.eye
    const row = document.createElement("div");
    row.className = "control";
    row.dataset.orbit = "camera.eye";
    row.innerHTML = '<span class="name">orbit</span>' +
      '<label>azimuth <input type="range" min="-180" max="180" step="1" data-orbit="azimuth"></label>' +
      '<label>elevation <input type="range" min="-85" max="85" step="1" data-orbit="elevation"></label>';
    fs.insertBefore(row, fs.children[1]);
    const az = row.querySelector('[data-orbit="azimuth"]');
    const el = row.querySelector('[data-orbit="elevation"]');
    const move = () => {
      const eye = current["camera.eye"], t = current["camera.target"];
      if (!eye || !t) return;
      const d = [eye[0] - t[0], eye[1] - t[1], eye[2] - t[2]];
      const r = Math.hypot(d[0], d[1], d[2]);
      const a = parseFloat(az.value) * Math.PI / 180, e = parseFloat(el.value) * Math.PI / 180;
      set("camera.eye", [t[0] + r * Math.cos(e) * Math.sin(a), t[1] + r * Math.sin(e),
                         t[2] + r * Math.cos(e) * Math.cos(a)]);
    };
    az.addEventListener("input", move);
    el.addEventListener("input", move);
    eyeTarget = {az: az, el: el};
  }

  function build(c) {
    controlsRoot.textContent = "";
    fieldset("[local] preset and switches", c.local);
    for (const [name, list] of Object.entries(c.materials)) fieldset("material " + name, list);
    c.lights.forEach((l, i) => fieldset("light " + i + " (" + l.type + ")", l.controls));
    fieldset("ambient", c.ambient);
    orbit(fieldset("camera", c.camera));
  }

  function applyValues(values, all) {
    current = values;
    const focused = document.activeElement;
    for (const [key, value] of Object.entries(values)) {
      const el = controlsRoot.querySelector('[data-key="' + CSS.escape(key) + '"]');
      if (!el || (!all && el === focused)) continue;
      const kind = el.dataset.kind;
      if (kind === "bool") el.checked = !!value;
      else if (kind === "vec3") el.querySelectorAll("input").forEach((b, i) => {
        if (all || b !== focused) b.value = value[i];
      });
      else el.value = value;
      if (kind === "number") {
        const box = controlsRoot.querySelector('[data-for="' + CSS.escape(key) + '"]');
        if (box && (all || box !== focused)) box.value = value;
      }
    }
    const eye = values["camera.eye"], t = values["camera.target"];
    if (eyeTarget && eye && t && document.activeElement !== eyeTarget.az && document.activeElement !== eyeTarget.el) {
      const d = [eye[0] - t[0], eye[1] - t[1], eye[2] - t[2]];
      const r = Math.hypot(d[0], d[1], d[2]) || 1;
      eyeTarget.az.value = Math.atan2(d[0], d[2]) * 180 / Math.PI;
      eyeTarget.el.value = Math.asin(Math.max(-1, Math.min(1, d[1] / r))) * 180 / Math.PI;
    }
  }

  // -- messages from the server -----------------------------------------------------------
  const handlers = {
    hello(m) {
      $("#title").textContent = "— " + m.title;
      $("#glsl-figure").hidden = !m.glsl;
      build(m.controls);
      const v = {};
      const walk = (list) => list.forEach((c) => { v[c.key] = c.value; });
      walk(m.controls.local); Object.values(m.controls.materials).forEach(walk);
      m.controls.lights.forEach((l) => walk(l.controls)); walk(m.controls.ambient); walk(m.controls.camera);
      applyValues(v, true);
      if (!m.save_to) $("#save").disabled = true;
      document.body.dataset.gen = m.gen;
    },
    values(m) { document.body.dataset.gen = m.gen; applyValues(m.values, !!m.revert); },
    image(m) {
      const img = document.querySelector('[data-image="' + m.image + '"]');
      if (img) { img.src = m.src; img.dataset.gen = m.gen; }
    },
    figures(m) {
      for (const [k, v] of Object.entries(m.figures)) {
        const td = document.querySelector('[data-figure="' + k + '"]');
        if (td) { td.textContent = fmt(v); td.dataset.gen = m.gen; td.dataset.value = v === null ? "" : v; }
      }
      if (!m.final) {
        const td = document.querySelector('[data-figure="hdr_flip"]');
        td.textContent = "…"; td.dataset.gen = "";
      }
      $("#coverage").textContent = "(" + (100 * m.coverage).toFixed(1) + "% of the frame)";
      const ul = $("#thresholds");
      ul.textContent = "";
      for (const t of m.thresholds) {
        const li = document.createElement("li");
        li.textContent = t.text;
        li.className = t.passed ? "pass" : "fail";
        ul.appendChild(li);
      }
      if (m.errormap) {
        const img = document.querySelector('[data-image="errormap"]');
        img.src = m.errormap; img.dataset.gen = m.gen;
      }
      document.body.dataset.figuresGen = m.gen;
    },
    reference(m) {
      const s = $("#reference-state");
      s.dataset.reference = m.done ? "done" : "refining";
      s.textContent = m.monte_carlo ? "(pass " + m.passes + ", " + m.spp + " spp" + (m.done ? ", done" : "") + ")"
        : "(delta lights: exact up to antialiasing)";
      const td = document.querySelector('[data-figure="noise"]');
      if (!m.monte_carlo) td.textContent = "none (no Monte Carlo)";
      else if (m.noise !== null) { td.textContent = fmt(m.noise) + " at " + m.spp + " spp"; td.dataset.value = m.noise; }
      else if (m.passes === 1) { td.textContent = "…"; td.dataset.value = ""; }
    },
    ladder(m) {
      const pre = $("#ladder-table");
      if (m.lines === null) { $("#ladder-state").textContent = "measuring… (the images wait for it)"; return; }
      $("#ladder-state").textContent = "";
      pre.textContent = m.lines.join("\n");
      pre.hidden = false;
      pre.dataset.gen = m.gen;
    },
    error(m) { show(m.message); $("#ladder-state").textContent = ""; },
    saved(m) { $("#saved").textContent = "saved to " + m.path; $("#saved").dataset.path = m.path; },
  };

  function connect() {
    const url = (location.protocol === "https:" ? "wss://" : "ws://") + location.host + "/ws?token=" +
      encodeURIComponent(token);
    socket = new WebSocket(url);
    socket.addEventListener("open", () => { $("#status").textContent = "live"; $("#status").dataset.status = "live"; });
    socket.addEventListener("close", () => { $("#status").textContent = "disconnected (is lightcheck lab still running?)"; $("#status").dataset.status = "closed"; });
    socket.addEventListener("message", (ev) => {
      const m = JSON.parse(ev.data);
      const h = handlers[m.type];
      if (h) h(m);
    });
  }

  $("#exposure").addEventListener("input", (ev) => {
    $("#exposure-value").textContent = ev.target.value;
    send({op: "exposure", value: parseFloat(ev.target.value)});
  });
  $("#save").addEventListener("click", () => send({op: "save"}));
  $("#ladder").addEventListener("click", () => send({op: "ladder"}));
  connect();
})();

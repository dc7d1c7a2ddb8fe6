/* lightcheck report: the HDR viewer of each card, the rung strips, and a self-check.
 *
 * The viewer (templates/viewer.html.j2) shows a local image against the reference from their
 * LINEAR pixels: each is a script beside the page (report/hdr.py) that calls
 *   lcHdr(key, width, height, base64 PNG)
 * with float16 words split into a high-byte half (top) and a low-byte half (bottom) of an
 * 8-bit RGB PNG. The page decodes that PNG from a Blob (never from a file:// URL, which
 * would taint the canvas), rebuilds the float16 values, and draws
 *   display = sRGB_OETF(clip(linear * 2^stops, 0, 1))
 * into a canvas, the same pipeline as the PNGs at 0 stops (metrics.to_srgb).
 *
 * The self-check: on "load", every <img> must be complete with a natural width, and no script
 * error or console.error may have happened; the result is written into #lc-status as data
 * attributes (data-images, data-broken, data-errors), and data-errors is kept up to date.
 */
(function () {
  "use strict";
  var errors = [];
  function publishErrors() {
    var status = document.getElementById("lc-status");
    if (status) { status.setAttribute("data-errors", JSON.stringify(errors)); }
  }
  window.addEventListener("error", function (e) {
    var t = e.target;
    if (t && t !== window && t.tagName) {
      errors.push("failed to load <" + t.tagName.toLowerCase() + "> " + (t.getAttribute("src") || ""));
    } else {
      errors.push(String(e.message || "script error") + (e.lineno ? " (line " + e.lineno + ")" : ""));
    }
    publishErrors();
  }, true);
  window.addEventListener("unhandledrejection", function (e) {
    errors.push("unhandled rejection: " + String(e.reason));
    publishErrors();
  });
  var consoleError = console.error;
  console.error = function () {
    errors.push("console.error: " + Array.prototype.join.call(arguments, " "));
    publishErrors();
    return consoleError.apply(console, arguments);
  };

  /* ---- linear pixels: loading and decoding ------------------------------------------------ */

  var HALF = null;  /* float16 word -> value, all 65536 of them */
  function halfTable() {
    if (HALF) { return HALF; }
    HALF = new Float32Array(65536);
    for (var u = 0; u < 65536; u++) {
      var sign = (u & 0x8000) ? -1 : 1, e = (u >> 10) & 31, m = u & 1023;
      HALF[u] = e === 0 ? sign * m * Math.pow(2, -24)
              : e === 31 ? (m ? NaN : sign * Infinity)
              : sign * (1 + m / 1024) * Math.pow(2, e - 15);
    }
    return HALF;
  }

  var waiting = {};  /* key -> resolve, while its script loads */
  var loads = {};    /* key -> Promise of {w, h, lin} */

  window.lcHdr = function (key, w, h, b64) {
    var resolve = waiting[key];
    delete waiting[key];
    if (resolve) { resolve({w: w, h: h, b64: b64}); }
  };

  function pngPixels(b64, w, h2) {
    var bin = atob(b64), bytes = new Uint8Array(bin.length);
    for (var i = 0; i < bin.length; i++) { bytes[i] = bin.charCodeAt(i); }
    var canvas = document.createElement("canvas");
    canvas.width = w; canvas.height = h2;
    var ctx = canvas.getContext("2d", {willReadFrequently: true});
    function read(source) {
      ctx.drawImage(source, 0, 0);
      return ctx.getImageData(0, 0, w, h2).data;
    }
    if (window.createImageBitmap) {
      var blob = new Blob([bytes], {type: "image/png"});
      return createImageBitmap(blob, {premultiplyAlpha: "none", colorSpaceConversion: "none"})
        .then(read);
    }
    return new Promise(function (resolve, reject) {  /* older browsers: a data: URL taints nothing */
      var img = new Image();
      img.onload = function () { resolve(read(img)); };
      img.onerror = function () { reject(new Error("could not decode linear pixels")); };
      img.src = "data:image/png;base64," + b64;
    });
  }

  function decode(rec) {
    return pngPixels(rec.b64, rec.w, 2 * rec.h).then(function (px) {
      var table = halfTable(), n = rec.w * rec.h, lin = new Float32Array(3 * n), low = 4 * n;
      for (var i = 0; i < n; i++) {
        for (var c = 0; c < 3; c++) {
          lin[3 * i + c] = table[(px[4 * i + c] << 8) | px[low + 4 * i + c]];
        }
      }
      return {w: rec.w, h: rec.h, lin: lin};
    });
  }

  function load(key) {
    if (!loads[key]) {
      loads[key] = new Promise(function (resolve, reject) {
        waiting[key] = resolve;
        var s = document.createElement("script");
        s.src = key;
        s.onload = function () {
          if (waiting[key]) { delete waiting[key]; reject(new Error(key + " did not call lcHdr")); }
        };
        s.onerror = function () { delete waiting[key]; reject(new Error("could not load " + key)); };
        document.head.appendChild(s);
      }).then(decode);
    }
    return loads[key];
  }

  /* ---- tone mapping ---------------------------------------------------------------------- */

  function encode(v) {  /* linear -> 8-bit sRGB, clipped (metrics.to_srgb, then x 255, rounded) */
    if (!(v > 0)) { return 0; }
    if (v >= 1) { return 255; }
    return Math.round(255 * (v <= 0.0031308 ? 12.92 * v : 1.055 * Math.pow(v, 1 / 2.4) - 0.055));
  }

  function toneMap(img, stops, ctx) {
    var out = ctx.createImageData(img.w, img.h), d = out.data, lin = img.lin, scale = Math.pow(2, stops);
    for (var i = 0, j = 0; i < lin.length; i += 3, j += 4) {
      d[j] = encode(lin[i] * scale); d[j + 1] = encode(lin[i + 1] * scale);
      d[j + 2] = encode(lin[i + 2] * scale); d[j + 3] = 255;
    }
    return out;
  }

  function fmt(v) {
    if (v === 0) { return "0"; }
    return Math.abs(v) >= 1e4 || Math.abs(v) < 1e-3 ? v.toExponential(3) : v.toPrecision(4);
  }

  /* ---- one viewer -------------------------------------------------------------------------- */

  function Viewer(fig) {
    var self = this;
    this.fig = fig;
    this.w = +fig.getAttribute("data-w");
    this.h = +fig.getAttribute("data-h");
    this.stops = 0;
    this.zoom = "fit";
    this.a = null; this.b = null;  /* decoded {w, h, lin} */
    this.keyA = fig.getAttribute("data-hdr-a");
    this.flip = fig.querySelector(".flip");
    this.canvasA = this.flip.querySelector("canvas.a");
    this.canvasB = this.flip.querySelector("canvas.b");
    this.canvasSide = fig.querySelector(".side canvas.b");
    this.stages = fig.querySelectorAll(".stage");
    this.slider = fig.querySelector("input.exp");
    this.expValue = fig.querySelector(".exp-value");
    this.state = fig.querySelector(".viewer-state");
    this.readout = fig.querySelector(".readout");
    this.started = false;

    /* the flip: hovering shows the other image; a click swaps them and decides until the
       pointer leaves; "hover flips" off leaves clicks alone */
    this.hover = false; this.showRef = false; this.clickLock = false; this.hoverOn = true;
    this.flip.addEventListener("mouseenter", function () { self.hover = true; self.update(); });
    this.flip.addEventListener("mouseleave", function () {
      self.hover = false; self.clickLock = false; self.update();
    });
    this.flip.addEventListener("click", function () { self.toggle(); });
    this.flip.addEventListener("keydown", function (e) {
      if (e.key === " " || e.key === "Enter") { e.preventDefault(); self.toggle(); }
    });
    this.slider.addEventListener("input", function () { self.setStops(+self.slider.value); });
    fig.querySelector(".exp-reset").addEventListener("click", function () { self.setStops(0); });
    fig.querySelector(".hover-on").addEventListener("change", function (e) {
      self.hoverOn = e.target.checked;
      self.update();
    });
    var zb = fig.querySelectorAll("[data-zoom]");
    for (var i = 0; i < zb.length; i++) {
      zb[i].addEventListener("click", function (e) { self.setZoom(e.currentTarget.getAttribute("data-zoom")); });
    }
    /* "fit" says its magnification, and a zoom no larger than fit is disabled (at 96x72 in a
       570 px pane, fit is 5.9x: 4x would be smaller than fit); again when the pane resizes */
    this.fitButton = fig.querySelector("[data-zoom='fit']");
    this.fitZooms();
    if (window.ResizeObserver) {
      new ResizeObserver(function () { self.fitZooms(); }).observe(this.stages[0]);
    }
    for (var k = 0; k < this.stages.length; k++) {
      (function (stage) {
        stage.addEventListener("mousemove", function (e) { self.read(e); });
        stage.addEventListener("scroll", function () { self.syncScroll(stage); });
      })(this.stages[k]);
    }
  }

  Viewer.prototype.toggle = function () {
    this.showRef = !this.showRef;
    this.clickLock = true;
    this.update();
  };

  Viewer.prototype.update = function () {
    var showingB = this.showRef !== (this.hover && this.hoverOn && !this.clickLock);
    this.fig.classList.toggle("showing-b", showingB);
    this.flip.setAttribute("aria-pressed", this.showRef ? "true" : "false");
  };

  Viewer.prototype.start = function () {
    if (this.started) { return; }
    this.started = true;
    var self = this;
    Promise.all([load(this.keyA), load(this.fig.getAttribute("data-hdr-b"))]).then(function (both) {
      self.a = both[0]; self.b = both[1];
      var imgs = self.fig.querySelectorAll(".stage img");
      for (var i = 0; i < imgs.length; i++) { imgs[i].hidden = true; }
      var canvases = self.fig.querySelectorAll(".stage canvas");
      for (var j = 0; j < canvases.length; j++) { canvases[j].hidden = false; }
      self.draw();
      self.state.textContent = "linear pixels, tone-mapped here";
      self.fig.setAttribute("data-ready", "true");
    }).catch(function (err) {
      self.state.textContent = "showing the sRGB PNGs: " + err.message;
      console.error("lightcheck viewer: " + err.message);
    });
  };

  Viewer.prototype.draw = function () {
    if (!this.a || !this.b) { return; }
    var ctx = this.canvasA.getContext("2d");
    ctx.putImageData(toneMap(this.a, this.stops, ctx), 0, 0);
    var ref = toneMap(this.b, this.stops, ctx);
    this.canvasB.getContext("2d").putImageData(ref, 0, 0);
    this.canvasSide.getContext("2d").putImageData(ref, 0, 0);
    this.fig.setAttribute("data-stops", String(this.stops));
  };

  Viewer.prototype.setStops = function (stops) {
    this.stops = stops;
    this.slider.value = String(stops);
    this.expValue.textContent = (stops >= 0 ? "+" : "") + stops.toFixed(2);
    this.draw();
  };

  Viewer.prototype.setZoom = function (zoom) {
    this.zoom = zoom;
    var buttons = this.fig.querySelectorAll("[data-zoom]");
    for (var i = 0; i < buttons.length; i++) {
      buttons[i].classList.toggle("on", buttons[i].getAttribute("data-zoom") === zoom);
    }
    var fit = zoom === "fit", w = fit ? "" : (this.w * +zoom) + "px", h = fit ? "" : (this.h * +zoom) + "px";
    var boxes = this.fig.querySelectorAll(".flip, .side");
    for (var j = 0; j < boxes.length; j++) { boxes[j].classList.toggle("zoomed", !fit); }
    var sized = this.fig.querySelectorAll(".flip, .stage canvas, .stage img");
    for (var k = 0; k < sized.length; k++) { sized[k].style.width = w; sized[k].style.height = h; }
    this.fig.setAttribute("data-zoom", zoom);
  };

  /* The magnification "fit" shows the image at: the pane's width over the image's. */
  Viewer.prototype.fitScale = function () {
    var pane = this.stages[0].parentElement;
    return pane.clientWidth > 0 ? pane.clientWidth / this.w : 0;
  };

  Viewer.prototype.fitZooms = function () {
    var scale = this.fitScale();
    if (!(scale > 0)) { return; }
    var shown = scale >= 10 ? scale.toFixed(0) : scale.toFixed(1);
    this.fitButton.textContent = "fit (" + shown + "\u00d7)";
    this.fig.setAttribute("data-fit-scale", scale.toFixed(3));
    var buttons = this.fig.querySelectorAll("[data-zoom]");
    for (var i = 0; i < buttons.length; i++) {
      var z = buttons[i].getAttribute("data-zoom");
      if (z === "fit") { continue; }
      var smaller = +z <= scale;
      buttons[i].disabled = smaller;
      buttons[i].title = smaller ? "no larger than fit (" + shown + "\u00d7)" : "image pixels as " + z + "\u00d7" + z + " screen pixels";
    }
  };

  Viewer.prototype.syncScroll = function (from) {
    for (var i = 0; i < this.stages.length; i++) {
      var s = this.stages[i];
      if (s !== from && (s.scrollLeft !== from.scrollLeft || s.scrollTop !== from.scrollTop)) {
        s.scrollLeft = from.scrollLeft; s.scrollTop = from.scrollTop;
      }
    }
  };

  Viewer.prototype.read = function (e) {
    if (!this.a || !this.b) { return; }
    var target = e.target.tagName === "CANVAS" ? e.target : null;
    if (!target) { return; }
    var r = target.getBoundingClientRect();
    var x = Math.floor((e.clientX - r.left) / r.width * this.w);
    var y = Math.floor((e.clientY - r.top) / r.height * this.h);
    if (x < 0 || y < 0 || x >= this.w || y >= this.h) { return; }
    var i = 3 * (y * this.w + x), a = this.a.lin, b = this.b.lin;
    var va = [a[i], a[i + 1], a[i + 2]], vb = [b[i], b[i + 1], b[i + 2]];
    var name = this.fig.getAttribute("data-name-a");
    this.readout.textContent = "pixel (" + x + ", " + y + "), linear RGB \u2014 " + name + ": " +
      va.map(fmt).join("  ") + "   reference: " + vb.map(fmt).join("  ");
    this.readout.setAttribute("data-x", String(x));
    this.readout.setAttribute("data-y", String(y));
    this.readout.setAttribute("data-a", JSON.stringify(va));
    this.readout.setAttribute("data-b", JSON.stringify(vb));
  };

  /* Show another local image (a rung) against the same reference. */
  Viewer.prototype.showA = function (key, name) {
    var self = this;
    this.start();
    return load(key).then(function (img) {
      return Promise.all([load(self.fig.getAttribute("data-hdr-b"))]).then(function () {
        self.keyA = key;
        self.a = img;
        self.fig.setAttribute("data-hdr-a", key);
        self.fig.setAttribute("data-name-a", name);
        self.fig.querySelector(".lbl-a").textContent = name;
        self.fig.querySelector(".caption-a").textContent = name === "local model" ? "Local model" : "Rung: " + name;
        var fallback = self.flip.querySelector("img.a");
        if (fallback) { fallback.alt = name; }
        self.draw();
      });
    }).catch(function (err) { console.error("lightcheck viewer: " + err.message); });
  };

  /* ---- wiring ------------------------------------------------------------------------------ */

  var viewers = {};
  window.lcViewers = viewers;  /* for the browser tests and the curious */

  document.addEventListener("DOMContentLoaded", function () {
    var figs = document.querySelectorAll("figure.viewer");
    var observer = window.IntersectionObserver ? new IntersectionObserver(function (entries) {
      entries.forEach(function (en) {
        if (en.isIntersecting) { viewers[en.target.id].start(); observer.unobserve(en.target); }
      });
    }, {rootMargin: "600px 0px"}) : null;
    for (var i = 0; i < figs.length; i++) {
      viewers[figs[i].id] = new Viewer(figs[i]);
      if (observer) { observer.observe(figs[i]); } else { viewers[figs[i].id].start(); }
    }
    var thumbs = document.querySelectorAll(".thumb[data-viewer]");
    for (var j = 0; j < thumbs.length; j++) {
      thumbs[j].addEventListener("click", function (e) {
        var t = e.currentTarget, id = t.getAttribute("data-viewer"), v = viewers[id];
        if (!v) { return; }
        var same = document.querySelectorAll('.thumb[data-viewer="' + id + '"]');
        for (var k = 0; k < same.length; k++) { same[k].classList.toggle("on", same[k] === t); }
        v.showA(t.getAttribute("data-hdr"), t.getAttribute("data-name"));
        var r = v.fig.getBoundingClientRect();
        if (r.top < 0 || r.bottom > window.innerHeight) { v.fig.scrollIntoView({block: "nearest"}); }
      });
    }
  });

  window.addEventListener("load", function () {
    var images = document.images, broken = [];
    for (var i = 0; i < images.length; i++) {
      var img = images[i];
      if (!(img.complete && img.naturalWidth > 0)) { broken.push(img.getAttribute("src")); }
    }
    var status = document.getElementById("lc-status");
    if (status) {
      status.setAttribute("data-images", String(images.length));
      status.setAttribute("data-broken", JSON.stringify(broken));
      publishErrors();
      status.setAttribute("data-loaded", "true");
    }
  });
})();

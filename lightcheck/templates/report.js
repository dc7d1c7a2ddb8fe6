/* lightcheck report: the local/reference flip, and a self-check the browser test reads back.
 *
 * The self-check: on "load", every <img> must be complete with a natural width,
 * and no script error or console.error may have happened; the result is written
 * into #lc-status as data attributes (data-images, data-broken, data-errors).
 */
(function () {
  "use strict";
  var errors = [];
  window.addEventListener("error", function (e) {
    var t = e.target;
    if (t && t !== window && t.tagName) {
      errors.push("failed to load <" + t.tagName.toLowerCase() + "> " + (t.getAttribute("src") || ""));
    } else {
      errors.push(String(e.message || "script error") + (e.lineno ? " (line " + e.lineno + ")" : ""));
    }
  }, true);
  window.addEventListener("unhandledrejection", function (e) {
    errors.push("unhandled rejection: " + String(e.reason));
  });
  var consoleError = console.error;
  console.error = function () {
    errors.push("console.error: " + Array.prototype.join.call(arguments, " "));
    return consoleError.apply(console, arguments);
  };

  function toggle(flip) {
    flip.classList.toggle("show-ref");
    flip.classList.add("nohover");  /* the click decides until the pointer leaves */
    flip.setAttribute("aria-pressed", flip.classList.contains("show-ref") ? "true" : "false");
  }

  document.addEventListener("DOMContentLoaded", function () {
    var flips = document.querySelectorAll(".flip");
    for (var i = 0; i < flips.length; i++) {
      (function (flip) {
        flip.addEventListener("click", function () { toggle(flip); });
        flip.addEventListener("mouseleave", function () { flip.classList.remove("nohover"); });
        flip.addEventListener("keydown", function (e) {
          if (e.key === " " || e.key === "Enter") { e.preventDefault(); toggle(flip); }
        });
      })(flips[i]);
    }
  });

  window.addEventListener("load", function () {
    var images = document.images, broken = [];
    for (var i = 0; i < images.length; i++) {
      var img = images[i];
      if (!(img.complete && img.naturalWidth > 0)) { broken.push(img.getAttribute("src")); }
    }
    var status = document.getElementById("lc-status");
    var flip = document.querySelector(".flip");
    if (status && flip && window.location.hash === "#lc-selftest") {
      /* the browser test: does a click show the reference, and a second the local model? */
      var b = flip.querySelector("img.b"), seen = [getComputedStyle(b).opacity];
      flip.click(); seen.push(getComputedStyle(b).opacity);
      flip.click(); seen.push(getComputedStyle(b).opacity);
      flip.classList.remove("nohover");
      status.setAttribute("data-flip", seen.join(","));
    }
    if (status) {
      status.setAttribute("data-images", String(images.length));
      status.setAttribute("data-broken", JSON.stringify(broken));
      status.setAttribute("data-errors", JSON.stringify(errors));
      status.setAttribute("data-loaded", "true");
    }
  });
})();

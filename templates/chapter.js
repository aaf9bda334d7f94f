// The chapter page is complete without this script. It adds a copy button on each code
// panel and a toggle between the light and the dark colour scheme (remembered in
// localStorage; without a choice the page follows the system's), marks the section in view
// in the table of contents, and takes ← and → to the previous and the next chapter. (What a chapter's own sections need is in its assets/chapter.js, which the page
// loads after this file.)
(function () {
  "use strict";

  // ---- copy buttons -------------------------------------------------------------------

  function copyText(text) {
    if (navigator.clipboard && window.isSecureContext) {
      return navigator.clipboard.writeText(text);
    }
    // Fallback for pages opened without a secure context.
    return new Promise(function (resolve, reject) {
      var area = document.createElement("textarea");
      area.value = text;
      area.setAttribute("readonly", "");
      area.style.position = "fixed";
      area.style.opacity = "0";
      document.body.appendChild(area);
      area.select();
      var ok = false;
      try { ok = document.execCommand("copy"); } catch (e) { ok = false; }
      document.body.removeChild(area);
      if (ok) { resolve(); } else { reject(new Error("copy failed")); }
    });
  }

  function addButton(panel) {
    var code = panel.querySelector("pre code");
    var head = panel.querySelector(".panel-head");
    if (!code || !head) { return; }
    var button = document.createElement("button");
    button.type = "button";
    button.className = "copy";
    button.textContent = "Copy";
    var region = panel.getAttribute("data-region") || "";
    button.setAttribute("aria-label", "Copy region " + region + " to the clipboard");
    button.addEventListener("click", function () {
      copyText(code.textContent).then(function () {
        button.textContent = "Copied";
      }, function () {
        button.textContent = "Copy failed";
      }).then(function () {
        window.setTimeout(function () { button.textContent = "Copy"; }, 1500);
      });
    });
    head.appendChild(button);
  }

  document.querySelectorAll("figure.panel").forEach(addButton);

  // ---- the colour scheme ---------------------------------------------------------------

  var THEME_KEY = "chapterkit-theme";
  var root = document.documentElement;
  function stored() {
    try { return window.localStorage.getItem(THEME_KEY); } catch (e) { return null; }
  }
  function current() {
    var theme = root.getAttribute("data-theme");
    if (theme === "dark" || theme === "light") { return theme; }
    var dark = window.matchMedia && window.matchMedia("(prefers-color-scheme: dark)").matches;
    return dark ? "dark" : "light";
  }
  var choice = stored();
  if (choice === "dark" || choice === "light") { root.setAttribute("data-theme", choice); }
  var bar = document.querySelector(".topbar");
  if (bar) {
    var toggle = document.createElement("button");
    toggle.type = "button";
    toggle.className = "theme-toggle";
    var label = function () {
      var dark = current() === "dark";
      toggle.textContent = dark ? "☀ Light" : "☾ Dark";
      toggle.setAttribute("aria-label", dark ? "Switch to the light colour scheme" : "Switch to the dark colour scheme");
    };
    toggle.addEventListener("click", function () {
      var next = current() === "dark" ? "light" : "dark";
      root.setAttribute("data-theme", next);
      try { window.localStorage.setItem(THEME_KEY, next); } catch (e) { /* not kept */ }
      label();
    });
    label();
    bar.appendChild(toggle);
  }

  // ---- an entry of a section a script shows (a live demo) shows with it -----------------

  document.querySelectorAll("nav.toc li[data-shown-with]").forEach(function (li) {
    var heading = document.getElementById(li.getAttribute("data-shown-with"));
    var section = heading && heading.closest("[hidden]");
    if (!heading) { return; }
    if (!section) { li.hidden = false; return; }
    new MutationObserver(function (_, observer) {
      if (!heading.closest("[hidden]")) { li.hidden = false; observer.disconnect(); }
    }).observe(section, { attributes: true, attributeFilter: ["hidden"] });
  });

  // ---- the table of contents marks the section in view ---------------------------------

  var toc = document.querySelector("nav.toc");
  if (toc && "IntersectionObserver" in window) {
    var links = [];
    toc.querySelectorAll("a[href^='#']").forEach(function (a) {
      var target = document.getElementById(decodeURIComponent(a.getAttribute("href").slice(1)));
      if (target) { links.push({ a: a, target: target }); }
    });
    var marked = null;
    var mark = function () {
      // The last heading above the top third of the screen is the section being read.
      var line = window.innerHeight / 3;
      var current = null;
      links.forEach(function (l) { if (l.target.getBoundingClientRect().top <= line) { current = l; } });
      if (current === marked) { return; }
      if (marked) { marked.a.removeAttribute("aria-current"); }
      marked = current;
      if (marked) {
        marked.a.setAttribute("aria-current", "true");
        // Keep the marked entry in view in a rail that scrolls.
        if (toc.scrollHeight > toc.clientHeight) {
          var box = marked.a.getBoundingClientRect();
          var rail = toc.getBoundingClientRect();
          if (box.top < rail.top || box.bottom > rail.bottom) { toc.scrollTop += box.top - rail.top - rail.height / 2; }
        }
      }
    };
    var observer = new IntersectionObserver(mark, { rootMargin: "0px 0px -66% 0px" });
    links.forEach(function (l) { observer.observe(l.target); });
    mark();
  }

  // ---- previous and next chapter by keyboard (← and →), as the links rel=prev/next --

  document.addEventListener("keydown", function (event) {
    if (event.defaultPrevented || event.altKey || event.ctrlKey || event.metaKey || event.shiftKey) { return; }
    if (event.key !== "ArrowLeft" && event.key !== "ArrowRight") { return; }
    var target = event.target;
    if (target && target.closest && target.closest("input, textarea, select, button, [contenteditable], [role=slider], canvas, .seed-picker")) { return; }
    var link = document.querySelector(event.key === "ArrowLeft" ? "a[rel=prev]" : "a[rel=next]");
    if (link) { window.location.href = link.href; }
  });
})();

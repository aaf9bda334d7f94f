// Search the course's headings. The pages are complete without this script: without it
// there is simply no search box. The index of every heading of every chapter is
// search-index.js, written when the course is rendered (window.CHAPTERKIT_SEARCH:
// [{c: chapter title, t: heading text, u: URL from the site's root}]).
(function () {
  "use strict";
  var entries = window.CHAPTERKIT_SEARCH;
  var script = document.querySelector("script[data-search-root]");
  if (!Array.isArray(entries) || !script) { return; }
  var root = script.getAttribute("data-search-root") || "";

  var form = document.createElement("form");
  form.className = "search";
  form.setAttribute("role", "search");
  var label = document.createElement("label");
  label.textContent = "Search the course ";
  var input = document.createElement("input");
  input.type = "search";
  input.name = "q";
  input.autocomplete = "off";
  label.appendChild(input);
  var results = document.createElement("ul");
  results.className = "search-results";
  results.setAttribute("aria-live", "polite");
  form.appendChild(label);
  form.appendChild(results);
  form.addEventListener("submit", function (event) {
    event.preventDefault();
    var first = results.querySelector("a");
    if (first) { window.location.href = first.href; }
  });

  function show() {
    var words = input.value.toLowerCase().split(/\s+/).filter(Boolean);
    results.textContent = "";
    if (words.length === 0) { return; }
    var shown = 0;
    for (var i = 0; i < entries.length && shown < 20; i++) {
      var e = entries[i];
      var text = (e.t + " " + e.c).toLowerCase();
      if (!words.every(function (w) { return text.indexOf(w) !== -1; })) { continue; }
      var li = document.createElement("li");
      var a = document.createElement("a");
      a.href = root + e.u;
      a.textContent = e.t;
      var where = document.createElement("span");
      where.className = "search-chapter";
      where.textContent = " · " + e.c;
      li.appendChild(a);
      li.appendChild(where);
      results.appendChild(li);
      shown++;
    }
    if (shown === 0) {
      var none = document.createElement("li");
      none.textContent = "No heading matches.";
      results.appendChild(none);
    }
  }
  input.addEventListener("input", show);

  var main = document.querySelector("main");
  if (main && main.parentNode) { main.parentNode.insertBefore(form, main); }
})();

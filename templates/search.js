// Search the course's text. The pages are complete without this script: without it there
// is simply no search box. The index is search-index.js, written when the course is
// rendered (window.CHAPTERKIT_SEARCH: [{c: chapter title, t: heading text, u: URL from
// the site's root, x: the text under the heading}], a script so that it loads from
// file:// too). The box sits in the bar above the page; "/" or Ctrl-K goes to it.
(function () {
  "use strict";
  var entries = window.CHAPTERKIT_SEARCH;
  var script = document.querySelector("script[data-search-root]");
  if (!Array.isArray(entries) || !script) { return; }
  var root = script.getAttribute("data-search-root") || "";
  var MAX = 12;

  var form = document.createElement("form");
  form.className = "search";
  form.setAttribute("role", "search");
  var label = document.createElement("label");
  label.className = "search-label";
  label.textContent = "Search the course";
  label.htmlFor = "search-input";
  var input = document.createElement("input");
  input.type = "search";
  input.name = "q";
  input.id = "search-input";
  input.autocomplete = "off";
  input.placeholder = "Search the course (press /)";
  input.setAttribute("aria-keyshortcuts", "/ Control+K");
  var results = document.createElement("ul");
  results.className = "search-results";
  results.id = "search-results";
  results.setAttribute("aria-live", "polite");
  results.hidden = true;
  input.setAttribute("aria-controls", results.id);
  form.appendChild(label);
  form.appendChild(input);
  form.appendChild(results);
  form.addEventListener("submit", function (event) {
    event.preventDefault();
    var first = results.querySelector("a");
    if (first) { window.location.href = first.href; }
  });

  var lower = entries.map(function (e) {
    return { t: e.t.toLowerCase(), c: e.c.toLowerCase(), x: (e.x || "").toLowerCase() };
  });

  function count(text, word) {
    var n = 0;
    for (var at = text.indexOf(word); at !== -1 && n < 10; at = text.indexOf(word, at + word.length)) { n++; }
    return n;
  }

  // Heading words count most, then the chapter's title, then each use in the text.
  function score(i, words) {
    var e = lower[i];
    var total = 0;
    for (var k = 0; k < words.length; k++) {
      var w = words[k];
      var inHeading = e.t.indexOf(w) !== -1;
      var inChapter = e.c.indexOf(w) !== -1;
      var inText = count(e.x, w);
      if (!inHeading && !inChapter && inText === 0) { return 0; }
      total += (inHeading ? 10 : 0) + (inChapter ? 3 : 0) + inText;
    }
    return total;
  }

  // The text around the first word found, with every word marked.
  function snippet(text, words) {
    var low = text.toLowerCase();
    var at = -1;
    for (var k = 0; k < words.length && at === -1; k++) { at = low.indexOf(words[k]); }
    var span = document.createElement("span");
    span.className = "search-snippet";
    if (at === -1) {
      span.textContent = text.length > 140 ? text.slice(0, 140) + "…" : text;
      return span;
    }
    var from = Math.max(0, at - 50);
    var to = Math.min(text.length, at + 110);
    var part = (from > 0 ? "…" : "") + text.slice(from, to) + (to < text.length ? "…" : "");
    var partLow = part.toLowerCase();
    var pos = 0;
    while (pos < part.length) {
      var next = -1;
      var len = 0;
      for (var j = 0; j < words.length; j++) {
        var found = partLow.indexOf(words[j], pos);
        if (found !== -1 && (next === -1 || found < next)) { next = found; len = words[j].length; }
      }
      if (next === -1) { span.appendChild(document.createTextNode(part.slice(pos))); break; }
      span.appendChild(document.createTextNode(part.slice(pos, next)));
      var mark = document.createElement("mark");
      mark.textContent = part.slice(next, next + len);
      span.appendChild(mark);
      pos = next + len;
    }
    return span;
  }

  function show() {
    var words = input.value.toLowerCase().split(/\s+/).filter(Boolean);
    results.textContent = "";
    results.hidden = words.length === 0;
    if (words.length === 0) { return; }
    var hits = [];
    for (var i = 0; i < entries.length; i++) {
      var s = score(i, words);
      if (s > 0) { hits.push({ i: i, s: s }); }
    }
    // Best first; the course's order among equals.
    hits.sort(function (a, b) { return b.s - a.s || a.i - b.i; });
    hits.slice(0, MAX).forEach(function (hit) {
      var e = entries[hit.i];
      var li = document.createElement("li");
      var a = document.createElement("a");
      a.href = root + e.u;
      a.textContent = e.t;
      var where = document.createElement("span");
      where.className = "search-chapter";
      where.textContent = e.t === e.c ? " · chapter" : " · " + e.c;
      li.appendChild(a);
      li.appendChild(where);
      if (e.x) { li.appendChild(snippet(e.x, words)); }
      results.appendChild(li);
    });
    if (hits.length === 0) {
      var none = document.createElement("li");
      none.textContent = "Nothing in the course matches.";
      results.appendChild(none);
    } else if (hits.length > MAX) {
      var more = document.createElement("li");
      more.className = "search-more";
      more.textContent = (hits.length - MAX) + " more: add a word to narrow it.";
      results.appendChild(more);
    }
  }
  input.addEventListener("input", show);
  input.addEventListener("keydown", function (event) {
    if (event.key === "Escape") {
      input.value = "";
      show();
      input.blur();
    } else if (event.key === "ArrowDown") {
      var first = results.querySelector("a");
      if (first) { event.preventDefault(); first.focus(); }
    }
  });
  results.addEventListener("keydown", function (event) {
    var links = Array.prototype.slice.call(results.querySelectorAll("a"));
    var at = links.indexOf(document.activeElement);
    if (at === -1) { return; }
    if (event.key === "ArrowDown" && at + 1 < links.length) { event.preventDefault(); links[at + 1].focus(); }
    if (event.key === "ArrowUp") { event.preventDefault(); (at > 0 ? links[at - 1] : input).focus(); }
    if (event.key === "Escape") { input.focus(); }
  });

  // "/" (or Ctrl-K, ⌘-K) from anywhere but a text field goes to the search box.
  document.addEventListener("keydown", function (event) {
    var target = event.target;
    var typing = target && target.closest && target.closest("input, textarea, select, [contenteditable]");
    var slash = event.key === "/" && !typing && !event.ctrlKey && !event.metaKey && !event.altKey;
    var ctrlK = (event.ctrlKey || event.metaKey) && (event.key === "k" || event.key === "K");
    if (slash || ctrlK) {
      event.preventDefault();
      input.focus();
      input.select();
    }
  });

  var bar = document.querySelector(".topbar");
  if (bar) {
    form.classList.add("search-in-bar");
    var toggle = bar.querySelector(".theme-toggle");
    bar.insertBefore(form, toggle);
  } else {
    var main = document.querySelector("main");
    if (main && main.parentNode) { main.parentNode.insertBefore(form, main); }
  }
})();

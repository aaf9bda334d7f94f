// Chapter 4.2's own script, for the sections of its templates/; the page is complete
// without it. It adds:
// - the seed picker of the recovery chart (hidden without JS, where the default seed's
//   chart and the table of every seed are shown instead);
// - the prediction forms of the exercises: a prediction is committed (and kept in
//   localStorage) before the answer can be opened. Without JS the answer is a plain
//   <details> element.
// The built-in page loads it after the tool's chapter.js (the copy buttons).
(function () {
  "use strict";

  // ---- seed picker --------------------------------------------------------------------

  function setUpSeedPicker(figure) {
    var picker = figure.querySelector(".seed-picker");
    if (!picker) { return; }
    // Each seed's chart and readout, and its sentence of the caption.
    var views = figure.querySelectorAll(".seed-view, .seed-caption");
    function show(seed) {
      views.forEach(function (view) {
        view.hidden = view.getAttribute("data-seed") !== seed;
      });
    }
    picker.addEventListener("change", function (event) {
      if (event.target && event.target.name === "seed") { show(event.target.value); }
    });
    picker.hidden = false;
  }

  document.querySelectorAll("figure.recovery").forEach(setUpSeedPicker);

  // ---- predictions --------------------------------------------------------------------

  // localStorage can be missing or refuse (private windows, file: URLs in some browsers);
  // the page then still works, it just forgets the prediction on reload.
  function load(key) {
    try { return window.localStorage.getItem(key); } catch (e) { return null; }
  }
  function save(key, value) {
    try { window.localStorage.setItem(key, value); } catch (e) { /* not kept */ }
  }

  function setUpExercise(exercise) {
    var form = exercise.querySelector("form.prediction");
    var answer = exercise.querySelector("details.answer");
    if (!form || !answer) { return; }
    var key = "chapterkit:" + location.pathname + ":" + exercise.getAttribute("data-exercise");
    var status = form.querySelector(".committed");
    var verdict = exercise.getAttribute("data-verdict");

    function current() {
      var checked = form.querySelector("input[type=radio]:checked");
      if (checked) { return checked.value; }
      var text = form.querySelector("textarea");
      return text ? text.value.trim() : "";
    }

    function commit(prediction) {
      var message = "Your prediction: " + prediction + ".";
      if (verdict) {
        message += prediction === verdict
          ? " It matches the measured data."
          : " The measured data says: " + verdict + ". Read the answer to see why.";
      }
      status.textContent = message;
      // Committed is committed: the prediction stays as it was made.
      form.querySelectorAll("input, textarea, button").forEach(function (el) { el.disabled = true; });
      var summary = answer.querySelector("summary");
      if (summary) { summary.textContent = "The answer"; }
      answer.hidden = false;
    }

    form.addEventListener("submit", function (event) {
      event.preventDefault();
      var prediction = current();
      if (!prediction) {
        status.textContent = "Write down a prediction first.";
        return;
      }
      save(key, prediction);
      commit(prediction);
      answer.open = true;
    });

    var stored = load(key);
    form.hidden = false;
    if (stored) {
      var radio = Array.prototype.find.call(
        form.querySelectorAll("input[type=radio]"),
        function (r) { return r.value === stored; });
      if (radio) { radio.checked = true; }
      var text = form.querySelector("textarea");
      if (text) { text.value = stored; }
      commit(stored);
    } else {
      answer.hidden = true;
    }
  }

  document.querySelectorAll("article.exercise").forEach(setUpExercise);
})();

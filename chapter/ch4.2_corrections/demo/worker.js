// "Retrain" off the page's thread: a Web Worker that runs the demo's module (the same
// glue, see glue.js) to make BC's demos again, fine-tune BC on them plus the reader's
// corrections with the chapter's trainer, and evaluate BC and the result on fixed far test
// starts. page.js starts it from a Blob of this function's source (so it also works from
// file://), or runs the same function on the page's thread where workers are not allowed.
// Messages in: {type: "prepare", wasm, bc, seed, rMax, demos, starts}, then any number of
// {type: "retrain", pairs, steps, lr, round}; out: {type: "progress", phase, done, total},
// {type: "prepared", bc, frames, ms}, {type: "retrained", outcomes, params, rows, ms},
// {type: "error", message}.
(function trainer(global) {
  "use strict";

  const MAX_STEPS = 300;
  // Steps between progress messages.
  const CHUNK = 5;

  function worker(port) {
    let api = null;
    let bc = null;
    let bcData = null;
    let starts = [];

    // Each start's outcome for the policy of `pane`, in start order.
    function evaluate(pane, phase) {
      const outcomes = [];
      for (const start of starts) {
        pane.resetSeed(start);
        outcomes.push(pane.runPolicy(MAX_STEPS) === api.SUCCEEDED);
        port.postMessage({ type: "progress", phase, done: outcomes.length, total: starts.length });
      }
      return outcomes;
    }

    async function prepare(m) {
      const t = performance.now();
      api = await global.chapterDemo.instantiate(m.wasm);
      bc = new api.Pane();
      bc.loadPolicy(m.bc);
      starts = m.starts;
      port.postMessage({ type: "progress", phase: "demos", done: 0, total: 1 });
      bcData = new api.Data();
      const frames = bcData.pushBcDemos(m.seed, m.rMax, m.demos);
      const outcomes = evaluate(bc, "bc");
      port.postMessage({ type: "prepared", bc: outcomes, starts, frames, ms: performance.now() - t });
    }

    function retrain(m) {
      const t = performance.now();
      const data = bcData.clone();
      const rows = data.extend(m.pairs);
      const tuner = new api.Tuner(bc, data, { steps: m.steps, lr: m.lr, seed: m.shuffle, round: m.round });
      while (tuner.taken() < m.steps) {
        tuner.step(CHUNK);
        port.postMessage({ type: "progress", phase: "train", done: tuner.taken(), total: m.steps });
      }
      const trainMs = performance.now() - t;
      const yours = new api.Pane();
      tuner.loadInto(yours);
      const outcomes = evaluate(yours, "yours");
      const params = yours.policyParams();
      tuner.free();
      data.free();
      yours.free();
      port.postMessage({ type: "retrained", outcomes, params, rows, trainMs, ms: performance.now() - t });
    }

    return async (m) => {
      try {
        if (m.type === "prepare") await prepare(m);
        else if (m.type === "retrain") retrain(m);
        else throw new Error(`unknown message ${m.type}`);
      } catch (error) {
        port.postMessage({ type: "error", message: error.message });
      }
    };
  }

  // `script`: this file's own source, for the Blob a worker runs.
  global.chapterDemoWorker = { worker, script: trainer };
})(globalThis);

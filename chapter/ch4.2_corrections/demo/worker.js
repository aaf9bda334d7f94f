// "Retrain" off the page's thread: a Web Worker that runs the demo's module (the same
// glue, see glue.js) to make BC's demos again, fine-tune BC on them plus the reader's
// corrections with the chapter's trainer, and evaluate a policy on far test starts.
// page.js starts two from a Blob of this function's source (so they also work from
// file://), or runs the same function on the page's thread where workers are not allowed.
// Messages in, each answered in turn:
//   {type: "prepare", wasm, bc, seed, rMax, demos}   -> {type: "prepared", frames}
//     (the module, BC's weights, and BC's demos made again unless demos is 0);
//   {type: "train", pairs, steps, lr, shuffle, round, phase} -> {type: "trained", params, rows, trainMs}
//     (BC fine-tuned on its demos plus the pairs, 12 floats each);
//   {type: "evaluate", params, starts, phase}         -> {type: "evaluated", outcomes}
//     (BC's network, with `params` when given, alone from each start);
// with {type: "progress", phase, done, total} on the way and {type: "error", message}.
(function trainer(global) {
  "use strict";

  const MAX_STEPS = 300;
  // Adam steps between progress messages.
  const CHUNK = 5;

  function worker(port) {
    let api = null;
    let bcBytes = null;
    let bc = null;
    let bcData = null;

    async function prepare(m) {
      api = await global.chapterDemo.instantiate(m.wasm);
      bcBytes = m.bc;
      bc = new api.Pane();
      bc.loadPolicy(bcBytes);
      let frames = 0;
      if (m.demos) {
        port.postMessage({ type: "progress", phase: "demos", done: 0, total: 1 });
        bcData = new api.Data();
        frames = bcData.pushBcDemos(m.seed, m.rMax, m.demos);
      }
      port.postMessage({ type: "prepared", frames });
    }

    function train(m) {
      const t = performance.now();
      if (!bcData) throw new Error("this worker keeps no demos to train on");
      const data = bcData.clone();
      const rows = data.extend(m.pairs);
      const tuner = new api.Tuner(bc, data, { steps: m.steps, lr: m.lr, seed: m.shuffle, round: m.round });
      while (tuner.taken() < m.steps) {
        tuner.step(CHUNK);
        port.postMessage({ type: "progress", phase: m.phase, done: tuner.taken(), total: m.steps });
      }
      const yours = new api.Pane();
      tuner.loadInto(yours);
      const params = yours.policyParams();
      tuner.free();
      data.free();
      yours.free();
      port.postMessage({ type: "trained", params, rows, trainMs: performance.now() - t });
    }

    function evaluate(m) {
      const pane = new api.Pane();
      pane.loadPolicy(bcBytes);
      if (m.params) pane.setParams(m.params, "evaluated");
      const outcomes = [];
      for (const start of m.starts) {
        pane.resetSeed(start);
        outcomes.push(pane.runPolicy(MAX_STEPS) === api.SUCCEEDED);
        port.postMessage({ type: "progress", phase: m.phase, done: outcomes.length, total: m.starts.length });
      }
      pane.free();
      port.postMessage({ type: "evaluated", outcomes });
    }

    return async (m) => {
      try {
        if (m.type === "prepare") await prepare(m);
        else if (m.type === "train") train(m);
        else if (m.type === "evaluate") evaluate(m);
        else throw new Error(`unknown message ${m.type}`);
      } catch (error) {
        port.postMessage({ type: "error", message: error.message });
      }
    };
  }

  // `script`: this file's own source, for the Blob a worker runs.
  global.chapterDemoWorker = { worker, script: trainer };
})(globalThis);

// The demo's figures outside a browser, in Node's V8 (the engine Chromium runs the page
// with): the module's and the weights' sizes, the time to decode and instantiate the module
// from its base64 script (what the page does before its first frame), and the compute time
// of one rollout of both policies from a far start where both run all 300 steps (the worst
// case). Run: node chapter/ch4.2_corrections/demo/tests/figures.js [WEIGHTS_DIR]
// (default: the chapter's measured/). tests/browser/demo.test.js measures the same in
// headless Chromium.
"use strict";
const fs = require("node:fs");
const path = require("node:path");
const { performance } = require("node:perf_hooks");

require("../glue.js");
const demo = globalThis.chapterDemo;
const demoDir = path.join(__dirname, "..");
const provenance = JSON.parse(fs.readFileSync(path.join(demoDir, "provenance.json"), "utf8"));
const weightsDir = process.argv[2] || path.join(demoDir, "..", "measured");
const R_MAX = 0.13; // the artifact's --r-max default, the dashed circle
const TEST_STARTS = 2 ** 41; // the artifact's development split (DEV_STARTS), its test split until the fresh one

async function main() {
  const out = {};
  out.wasm_bytes = fs.statSync(path.join(demoDir, provenance.wasm)).size;
  out.script_bytes = fs.statSync(path.join(demoDir, provenance.script)).size;
  const weights = {};
  for (const [name, file] of [["bc", "bc.safetensors"], ["selected", "policy.safetensors"]]) {
    weights[name] = fs.readFileSync(path.join(weightsDir, file));
    out[`${name}_weights_bytes`] = weights[name].length;
  }
  // Decode + instantiate + load both policies, as the page does before its first frame.
  const t0 = performance.now();
  require(path.join(demoDir, provenance.script));
  const api = await demo.instantiate(demo.decodeBase64(globalThis.chapterDemoWasm));
  const panes = ["bc", "selected"].map((name) => {
    const pane = new api.Pane();
    pane.loadPolicy(weights[name]);
    return pane;
  });
  out.decode_instantiate_load_ms = +(performance.now() - t0).toFixed(1);
  // The first far test start from which both policies fail (300 steps each).
  let start = null;
  for (let i = 0; i < 200 && start === null; i++) {
    const seed = TEST_STARTS + Math.floor(i / 10) * 1000 + (i % 10);
    panes[0].resetSeed(seed);
    const s = panes[0].state();
    if (Math.hypot(s.block.x, s.block.y) <= R_MAX) continue;
    const steps = panes.map((p) => (p.resetSeed(seed), p.runPolicy(300), p.state().steps));
    if (steps.every((n) => n === 300)) start = seed;
  }
  out.start_seed = start;
  const times = [];
  for (let rep = 0; rep < 7; rep++) {
    panes.forEach((p) => p.resetSeed(start));
    const t = performance.now();
    panes.forEach((p) => p.runPolicy(300));
    times.push(performance.now() - t);
  }
  times.sort((a, b) => a - b);
  out.rollout_both_300_steps_ms_median_of_7 = +times[3].toFixed(1);
  out.rollout_both_300_steps_ms_min = +times[0].toFixed(1);
  console.log(JSON.stringify(out, null, 1));
}
main();

// The wasm side of the demo's parity test (run with `node --test`, no npm packages):
// the committed module must reproduce what the native build computed (tests/expected.rs
// writes parity/*.json): (a) the expert's episodes end in the same f32 bits; (b) BC's and
// the selected policy's outcomes on the default seed's 200 development starts agree on at least
// 97% of starts, and the wasm success rate lies inside the native rate's 95% Wilson
// interval.
"use strict";
const { test } = require("node:test");
const assert = require("node:assert/strict");
const fs = require("node:fs");
const path = require("node:path");

require("../glue.js");
const demo = globalThis.chapterDemo;

const demoDir = path.join(__dirname, "..");
const provenance = JSON.parse(fs.readFileSync(path.join(demoDir, "provenance.json"), "utf8"));
const wasm = fs.readFileSync(path.join(demoDir, provenance.wasm));
const parityDir = process.env.CHAPTERKIT_DEMO_PARITY || path.join(demoDir, "parity");
const weightsDir = process.env.CHAPTERKIT_DEMO_WEIGHTS || path.join(demoDir, "..", "measured");

function wilson(k, n, z = 1.959963985) {
  const p = k / n;
  const denom = 1 + (z * z) / n;
  const centre = (p + (z * z) / (2 * n)) / denom;
  const half = (z * Math.sqrt((p * (1 - p)) / n + (z * z) / (4 * n * n))) / denom;
  return [Math.max(0, centre - half), Math.min(1, centre + half)];
}

test("the sibling script carries the committed module", () => {
  delete globalThis.chapterDemoWasm;
  require(path.join(demoDir, provenance.script));
  const decoded = demo.decodeBase64(globalThis.chapterDemoWasm);
  assert.ok(Buffer.from(decoded).equals(wasm), `${provenance.script} is not ${provenance.wasm}`);
});

test("expert episodes end in the native build's bits", async (t) => {
  const expected = JSON.parse(fs.readFileSync(path.join(parityDir, "expert.json"), "utf8"));
  const api = await demo.instantiate(wasm);
  const pane = new api.Pane();
  let same = 0;
  for (const episode of expected.episodes) {
    pane.resetSeed(episode.start);
    pane.runExpert(1000);
    const bits = pane.stateBits();
    assert.deepEqual(bits, episode.state_bits, `start ${episode.start}`);
    same++;
  }
  t.diagnostic(`${same}/${expected.episodes.length} expert episodes bit-identical`);
  assert.equal(same, 20);
});

test("policies agree with the native evaluation", async (t) => {
  const file = path.join(parityDir, "policies.json");
  const kept = ["bc.safetensors", "policy.safetensors"].filter((f) =>
    fs.existsSync(path.join(weightsDir, f)),
  );
  if (!fs.existsSync(file)) {
    // Only acceptable while no weights are kept at all (tests/expected.rs checks the same).
    assert.equal(kept.length, 0, `${file} is missing; run cargo xtask build-demo`);
    t.skip(`no policy weights in ${weightsDir} yet`);
    return;
  }
  const expected = JSON.parse(fs.readFileSync(file, "utf8"));
  const api = await demo.instantiate(wasm);
  const { first, suites, episodes } = expected.starts;
  const starts = [];
  for (let s = 0; s < suites; s++) for (let e = 0; e < episodes; e++) starts.push(first + s * 1000 + e);
  for (const name of ["bc", "selected"]) {
    const native = expected[name];
    const pane = new api.Pane();
    const round = pane.loadPolicy(fs.readFileSync(path.join(weightsDir, native.file)));
    let agree = 0;
    let k = 0;
    let sameSteps = 0;
    const finals = require("node:crypto").createHash("sha256");
    starts.forEach((start, i) => {
      pane.resetSeed(start);
      const success = pane.runPolicy(1000) === api.SUCCEEDED ? 1 : 0;
      k += success;
      if (success === native.success[i]) agree++;
      if (pane.state().steps === native.steps[i]) sameSteps++;
      const bits = pane.stateBits().map((h) => parseInt(h, 16));
      finals.update(Buffer.from(new Uint32Array(bits).buffer));
    });
    const n = starts.length;
    const [lo, hi] = wilson(native.k, n);
    t.diagnostic(
      `${name} (${round}): wasm ${k}/${n}, native ${native.k}/${n} (95% Wilson [${lo.toFixed(3)}, ${hi.toFixed(3)}]); ` +
        `outcomes agree on ${agree}/${n}, step counts on ${sameSteps}/${n}; the ${n} final states ` +
        (finals.digest("hex") === native.final_states_sha256 ? "are bit-identical" : "differ in their bits"),
    );
    assert.ok(agree / n >= 0.97, `${name}: outcomes agree on only ${agree}/${n}`);
    assert.ok(k / n >= lo && k / n <= hi, `${name}: wasm rate ${k}/${n} outside [${lo}, ${hi}]`);
    pane.free();
  }
});

test("the trainer fine-tunes to the native build's bits, and BC's demos are made again alike", async (t) => {
  const file = path.join(parityDir, "trainer.json");
  const bcFile = path.join(weightsDir, "bc.safetensors");
  if (!fs.existsSync(bcFile)) {
    t.skip(`no BC weights in ${weightsDir} yet`);
    return;
  }
  assert.ok(fs.existsSync(file), `${file} is missing; run cargo xtask build-demo`);
  const expected = JSON.parse(fs.readFileSync(file, "utf8"));
  const record = JSON.parse(fs.readFileSync(path.join(weightsDir, "seed0.json"), "utf8")).metrics;
  const config = record.config;
  const api = await demo.instantiate(wasm);
  const bc = new api.Pane();
  bc.loadPolicy(fs.readFileSync(bcFile));
  // All of BC's demos: as many frames as the artifact trained BC on.
  const all = new api.Data();
  assert.equal(all.pushBcDemos(config.seed, config.r_max, config.bc_demos), record.rounds[0].frames);
  all.free();
  const data = new api.Data();
  assert.equal(data.pushBcDemos(config.seed, config.r_max, expected.demos), expected.rows);
  const tuner = new api.Tuner(bc, data, { steps: expected.steps, lr: expected.lr, seed: expected.shuffle_seed, round: "tuned" });
  const f32hex = (x) => new Uint32Array(new Float32Array([x]).buffer)[0].toString(16).padStart(8, "0");
  const losses = [];
  for (let i = 0; i < expected.steps; i++) losses.push(f32hex(tuner.step(1)));
  assert.ok(Number.isNaN(tuner.step(1)), "the tuner took more steps than asked for");
  const tuned = new api.Pane();
  tuner.loadInto(tuned);
  const params = tuned.policyParams();
  const sha = require("node:crypto").createHash("sha256").update(Buffer.from(params.buffer)).digest("hex");
  assert.deepEqual(losses, expected.losses);
  assert.equal(params.length, expected.params);
  assert.equal(sha, expected.params_sha256, "the fine-tuned weights differ from the native build's");
  t.diagnostic(`${expected.steps} Adam steps on ${expected.rows} rows: losses and all ${params.length} weights bit-identical`);
});

// The page's (and the parity test's) few lines of glue to the demo's WebAssembly module:
// plain exports of numbers and pointers (see src/lib.rs), no generated bindings.
// A classic script: it defines globalThis.chapterDemo, so it also works from file://.
(function glue(global) {
  "use strict";

  const RUNNING = 0;
  const FAILED = 1;
  const SUCCEEDED = 2;
  const NO_POLICY = -1;
  const STATE_LEN = 10;
  const OBS_DIM = 10;
  const ACT_DIM = 2;
  const PAIR_LEN = OBS_DIM + ACT_DIM;
  const OVER = -2;

  function decodeBase64(text) {
    const binary = atob(text);
    const bytes = new Uint8Array(binary.length);
    for (let i = 0; i < binary.length; i++) bytes[i] = binary.charCodeAt(i);
    return bytes;
  }

  async function instantiate(bytes) {
    const { instance } = await WebAssembly.instantiate(bytes, {});
    const x = instance.exports;
    const decoder = new TextDecoder();

    // One pane: an environment, the expert and optionally a policy.
    class Pane {
      constructor() {
        this.ptr = x.demo_new();
      }
      message() {
        const at = x.demo_message(this.ptr);
        const len = x.demo_message_len(this.ptr);
        return decoder.decode(new Uint8Array(x.memory.buffer, at, len));
      }
      // Loads the bytes of a policy's safetensors file; returns its round's name.
      loadPolicy(weights) {
        const at = x.demo_alloc(weights.length);
        new Uint8Array(x.memory.buffer, at, weights.length).set(weights);
        const failed = x.demo_load_policy(this.ptr, at, weights.length);
        x.demo_dealloc(at, weights.length);
        const message = this.message();
        if (failed) throw new Error(message);
        return message;
      }
      // A start state, clamped to a valid one (a block across a wall is moved back in).
      reset(blockX, blockY, yaw, pusherX, pusherY) {
        x.demo_reset(this.ptr, blockX, blockY, yaw, pusherX, pusherY);
      }
      // The start state of an environment seed, as the chapter's evaluation draws it.
      resetSeed(seed) {
        x.demo_reset_seed(this.ptr, BigInt(seed));
      }
      stepExpert() {
        return x.demo_step_expert(this.ptr);
      }
      stepPolicy() {
        return x.demo_step_policy(this.ptr);
      }
      runPolicy(maxSteps) {
        return x.demo_run_policy(this.ptr, maxSteps);
      }
      runExpert(maxSteps) {
        return x.demo_run_expert(this.ptr, maxSteps);
      }
      // A copy of the state: pusher, block pose, steps, success, done, errors.
      state() {
        const s = new Float32Array(x.memory.buffer, x.demo_state(this.ptr), STATE_LEN);
        return {
          pusher: [s[0], s[1]],
          block: { x: s[2], y: s[3], yaw: s[4] },
          steps: s[5],
          success: s[6] === 1,
          done: s[7] === 1,
          posErr: s[8],
          angErr: s[9],
        };
      }
      // The state's raw f32 bits, as hex (what the parity test compares).
      stateBits() {
        const bits = new Uint32Array(x.memory.buffer, x.demo_state(this.ptr), STATE_LEN);
        return Array.from(bits, (b) => b.toString(16).padStart(8, "0"));
      }
      // The T-block's 8 corners at a pose, as [[x, y], ...] (the environment's geometry).
      outline(bx, by, yaw) {
        const f = new Float32Array(x.memory.buffer, x.demo_outline(this.ptr, bx, by, yaw), 16);
        const out = [];
        for (let i = 0; i < 8; i++) out.push([f[2 * i], f[2 * i + 1]]);
        return out;
      }
      // The current observation (10 floats).
      obs() {
        return Array.from(new Float32Array(x.memory.buffer, x.demo_obs(this.ptr), OBS_DIM));
      }
      // The expert's label for the current state; asking moves the expert on, so ask once
      // per state.
      expertLabel() {
        return Array.from(new Float32Array(x.memory.buffer, x.demo_expert_label(this.ptr), ACT_DIM));
      }
      // The policy's action for the current state, without stepping (null with no policy).
      policyAction() {
        const at = x.demo_policy_action(this.ptr);
        return at ? Array.from(new Float32Array(x.memory.buffer, at, ACT_DIM)) : null;
      }
      // One control step with the action given (clipped to [-1, 1] m/s per axis): the
      // outcome and the (observation, action) pair to record, 12 floats; null when the
      // episode was already over.
      stepAction(ax, ay) {
        const outcome = x.demo_step_action(this.ptr, ax, ay);
        if (outcome === OVER) return null;
        const pair = new Float32Array(x.memory.buffer, x.demo_pair(this.ptr), PAIR_LEN).slice();
        return { outcome, pair };
      }
      // The policy's parameters, flattened (w0, b0, w1, ...), as a Float32Array.
      policyParams() {
        const len = 1 << 20;
        const at = x.demo_alloc(4 * len);
        const n = x.demo_policy_params(this.ptr, at, len);
        const out = new Float32Array(x.memory.buffer, at, n).slice();
        x.demo_dealloc(at, 4 * len);
        return out;
      }
      // Replaces the policy's parameters (a Float32Array from policyParams) and names it.
      setParams(params, name) {
        const bytes = new TextEncoder().encode(name);
        const at = x.demo_alloc(params.byteLength);
        new Float32Array(x.memory.buffer, at, params.length).set(params);
        const nameAt = x.demo_alloc(bytes.length || 1);
        new Uint8Array(x.memory.buffer, nameAt, bytes.length).set(bytes);
        const failed = x.demo_set_params(this.ptr, at, params.length, nameAt, bytes.length);
        x.demo_dealloc(at, params.byteLength);
        x.demo_dealloc(nameAt, bytes.length || 1);
        if (failed) throw new Error(this.message());
      }
      free() {
        x.demo_free(this.ptr);
        this.ptr = 0;
      }
    }

    // A data set of (observation, action) pairs inside the module.
    class Data {
      constructor() {
        this.ptr = x.data_new();
      }
      // Appends BC's demos for the artifact's seed, made again as dagger.rs collects them.
      pushBcDemos(seed, rMax, demos) {
        return x.data_push_bc_demos(this.ptr, BigInt(seed), rMax, demos);
      }
      // Appends pairs: a Float32Array of 12 floats per pair.
      extend(pairs) {
        const n = pairs.length / PAIR_LEN;
        if (!n) return this.length();
        const at = x.demo_alloc(pairs.byteLength);
        new Float32Array(x.memory.buffer, at, pairs.length).set(pairs);
        const len = x.data_extend(this.ptr, at, n);
        x.demo_dealloc(at, pairs.byteLength);
        return len;
      }
      length() {
        return x.data_len(this.ptr);
      }
      clone() {
        const copy = Object.create(Data.prototype);
        copy.ptr = x.data_clone(this.ptr);
        return copy;
      }
      free() {
        x.data_free(this.ptr);
        this.ptr = 0;
      }
    }

    // Fine-tunes the policy of a pane on a data set, a few Adam steps per call.
    class Tuner {
      constructor(from, data, { steps, lr, seed, round }) {
        const name = new TextEncoder().encode(round);
        const at = x.demo_alloc(name.length || 1);
        new Uint8Array(x.memory.buffer, at, name.length).set(name);
        this.ptr = x.tuner_new(from.ptr, data.ptr, steps, lr, BigInt(seed), at, name.length);
        x.demo_dealloc(at, name.length || 1);
        if (!this.ptr) throw new Error(from.message());
        this.steps = steps;
      }
      // Up to k Adam steps; the last batch's loss (NaN when none was left).
      step(k) {
        return x.tuner_step(this.ptr, k);
      }
      taken() {
        return x.tuner_taken(this.ptr);
      }
      loadInto(pane) {
        x.tuner_load_into(this.ptr, pane.ptr);
      }
      free() {
        x.tuner_free(this.ptr);
        this.ptr = 0;
      }
    }

    // The distance from the goal of the block in a start seed's start state.
    const startRadius = (seed) => x.demo_start_radius(BigInt(seed));
    return { Pane, Data, Tuner, startRadius, RUNNING, FAILED, SUCCEEDED, NO_POLICY };
  }

  // `glue`: this script's own source, for a Web Worker to run the same glue.
  global.chapterDemo = { instantiate, decodeBase64, glue, RUNNING, FAILED, SUCCEEDED, NO_POLICY };
})(globalThis);

// The page's (and the parity test's) few lines of glue to the demo's WebAssembly module:
// plain exports of numbers and pointers (see src/lib.rs), no generated bindings.
// A classic script: it defines globalThis.chapterDemo, so it also works from file://.
(function (global) {
  "use strict";

  const RUNNING = 0;
  const FAILED = 1;
  const SUCCEEDED = 2;
  const NO_POLICY = -1;
  const STATE_LEN = 10;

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
      free() {
        x.demo_free(this.ptr);
        this.ptr = 0;
      }
    }
    return { Pane, RUNNING, FAILED, SUCCEEDED, NO_POLICY };
  }

  global.chapterDemo = { instantiate, decodeBase64, RUNNING, FAILED, SUCCEEDED, NO_POLICY };
})(globalThis);

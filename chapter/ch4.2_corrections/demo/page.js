// The live demo on the chapter's page: BC and the selected DAgger round run side by side,
// in the chapter's own Rust environment and network compiled to WebAssembly, from a start
// the reader sets by dragging (or turning) the block. Without JavaScript, or without the
// module, the section stays hidden and the poster below tells the story.
//
// The module and the weights are files beside the page (the section's data-module and
// data-weights-* attributes), loaded as classic scripts once the page has loaded, so the
// prose paints first and the page still works from file:// (no fetch).
(function () {
  "use strict";

  const section = document.getElementById("live-demo");
  const api = globalThis.chapterDemo;
  if (!section || !api || !section.dataset.module) return;

  const SVG = "http://www.w3.org/2000/svg";
  const CONTROL_HZ = 10; // the environment's control rate (10 physics steps of 0.01 s)
  const MAX_STEPS = 300;
  const WALL = 0.39;
  const PUSHER_R = 0.015;
  const rMax = Number(section.dataset.rMax);
  const stepBy = { move: 0.01, turn: Math.PI / 24 };
  const CONTROL_DT = 1 / CONTROL_HZ;
  // Retraining: the artifact's seed and BC's demos (the section's data), the fine-tuning's
  // steps and starting learning rate (chosen on the validation split with the native
  // stand-in, demo/examples/stand_in.rs, whose defaults they are), and how many far test
  // starts grade it.
  const SEED = Number(section.dataset.seed);
  const BC_DEMOS = Number(section.dataset.bcDemos);
  const TUNE_STEPS = 150;
  const LR = 1e-3;
  const EVAL_STARTS = 50;
  const TEST_STARTS = 3 * 2 ** 40;
  // Holding the pusher: a press within GRAB_R (m) of it; the arrow keys drive it at
  // KEY_SPEED (m/s).
  const GRAB_R = 0.05;
  const KEY_SPEED = 0.3;
  const ARROWS = { ArrowLeft: [-1, 0], ArrowRight: [1, 0], ArrowUp: [0, 1], ArrowDown: [0, -1] };

  const $ = (sel) => section.querySelector(sel);
  const status = $(".demo-status");

  // A classic script beside the page, added once the page has loaded.
  function loadScript(url) {
    return new Promise((resolve, reject) => {
      const script = document.createElement("script");
      script.src = url;
      script.onload = resolve;
      script.onerror = () => reject(new Error(`${url} did not load`));
      document.head.appendChild(script);
    });
  }

  // A file `link_base64` placed beside the page: its script sets chapterFiles[url].
  async function linkedBytes(url) {
    if (!url) return null;
    await loadScript(url);
    const text = (globalThis.chapterFiles || {})[url];
    if (typeof text !== "string") throw new Error(`${url} did not define its file`);
    return api.decodeBase64(text);
  }

  const loadedWeights = {};
  const weights = (name) => loadedWeights[name] || null;

  const pageLoaded = new Promise((resolve) => {
    if (document.readyState === "complete") resolve();
    else window.addEventListener("load", () => resolve(), { once: true });
  });

  function el(name, attrs, parent) {
    const node = document.createElementNS(SVG, name);
    for (const [k, v] of Object.entries(attrs)) node.setAttribute(k, v);
    if (parent) parent.appendChild(node);
    return node;
  }

  // The chapter's Wilson score interval (plumbing::stats::wilson) at 95%.
  const Z95 = 1.959963985;
  function wilson(k, n) {
    const p = k / n;
    const denom = 1 + (Z95 * Z95) / n;
    const centre = (p + (Z95 * Z95) / (2 * n)) / denom;
    const half = (Z95 * Math.sqrt((p * (1 - p)) / n + (Z95 * Z95) / (4 * n * n))) / denom;
    return [Math.max(0, centre - half), Math.min(1, centre + half)];
  }
  const pct = (x) => `${Math.round(100 * x)}%`;
  // Newcombe's interval for pa - pb from the two Wilson intervals (plumbing::stats::newcombe).
  function newcombe(ka, na, kb, nb) {
    const [pa, pb] = [ka / na, kb / nb];
    const [[la, ua], [lb, ub]] = [wilson(ka, na), wilson(kb, nb)];
    const d = pa - pb;
    return [d - Math.sqrt((pa - la) ** 2 + (ub - pb) ** 2), d + Math.sqrt((ua - pa) ** 2 + (pb - lb) ** 2)];
  }

  const points = (corners) => corners.map(([x, y]) => `${x.toFixed(4)},${(-y).toFixed(4)}`).join(" ");

  // One pane's drawing: table, goal, the BC demos' start circle, block and pusher.
  function drawing(svg, goal) {
    el("rect", { x: -WALL - 0.02, y: -WALL - 0.02, width: 2 * WALL + 0.04, height: 2 * WALL + 0.04, fill: "#bbbbbb" }, svg);
    el("rect", { x: -WALL, y: -WALL, width: 2 * WALL, height: 2 * WALL, fill: "#f7f7f7" }, svg);
    el("circle", { cx: 0, cy: 0, r: rMax, fill: "none", stroke: "#222", "stroke-width": 0.0025, "stroke-dasharray": "0.01 0.01", opacity: 0.6 }, svg);
    el("polygon", { points: points(goal), fill: "none", stroke: "#228833", "stroke-width": 0.005, "stroke-dasharray": "0.015 0.0075" }, svg);
    const trail = el("polyline", { points: "", fill: "none", stroke: "#ee6677", "stroke-width": 0.003, opacity: 0.5 }, svg);
    const block = el("polygon", { fill: "#4477aa", stroke: "#222", "stroke-width": 0.0025, class: "demo-block" }, svg);
    const pusher = el("circle", { r: PUSHER_R, fill: "#ee6677", stroke: "#222", "stroke-width": 0.0025 }, svg);
    return { trail, block, pusher };
  }

  async function main() {
    await pageLoaded;
    const t0 = performance.now();
    // The module and the weights download side by side.
    const figs = [...section.querySelectorAll(".demo-pane:not([data-policy=yours])")];
    const attr = (name) => section.dataset[`weights${name[0].toUpperCase()}${name.slice(1)}`];
    const loading = figs.map((fig) => linkedBytes(attr(fig.dataset.policy)));
    await loadScript(section.dataset.module);
    if (!globalThis.chapterDemoWasm) throw new Error("the module's script defined no module");
    const mod = await api.instantiate(api.decodeBase64(globalThis.chapterDemoWasm));
    const loaded = await Promise.all(loading);
    figs.forEach((fig, i) => {
      loadedWeights[fig.dataset.policy] = loaded[i];
    });
    const shapes = new mod.Pane(); // a pane for geometry and sampling starts only
    const goal = shapes.outline(0, 0, 0);
    // Every pane of the row; the reader's ("yours") starts as a copy of BC and shows once
    // "Retrain" has made it theirs. `shown()`: the panes that run.
    const panes = [];
    const shown = () => panes.filter((p) => !p.fig.hidden);
    for (const fig of section.querySelectorAll(".demo-pane")) {
      const pane = new mod.Pane();
      const bytes = weights(fig.dataset.policy) || (fig.dataset.policy === "yours" ? weights("bc") : null);
      if (!bytes) {
        status.textContent = "The policies' weights are not measured yet: run cargo xtask measure.";
        return;
      }
      const name = pane.loadPolicy(bytes);
      fig.querySelector(".demo-round").textContent = name;
      const svg = fig.querySelector("svg");
      const tally = { k: 0, n: 0 };
      panes.push({ pane, fig, svg, name, tally, view: drawing(svg, goal), trail: [], result: mod.RUNNING });
    }

    // The start state the reader sets; every pane starts from it. `counts`: it is a random
    // far start not yet run, whose outcomes go into the tally.
    let start = { x: 0.2, y: 0.05, yaw: 1.0, px: -0.2, py: -0.2 };
    let counts = false;

    // The running tally of random far starts: k of n for each policy, with the Wilson
    // interval the chapter reports its rates with.
    const tallyText = $(".demo-tally");
    function showTally() {
      const counted = shown().filter((p) => p.tally.n > 0);
      tallyText.hidden = counted.length === 0;
      tallyText.textContent = `Your random far starts so far: ${counted
        .map((p) => {
          const { k, n } = p.tally;
          const [lo, hi] = wilson(k, n);
          return `${p.name} succeeded on ${k} of ${n} (${pct(k / n)}; 95% interval ${pct(lo)} to ${pct(hi)})`;
        })
        .join(", ")}.`;
      section.dataset.tally = JSON.stringify(counted.map((p) => ({ policy: p.fig.dataset.policy, ...p.tally })));
    }
    let timer = null;
    let speed = 1;

    function draw(p) {
      const s = p.pane.state();
      p.view.block.setAttribute("points", points(shapes.outline(s.block.x, s.block.y, s.block.yaw)));
      p.view.pusher.setAttribute("cx", s.pusher[0].toFixed(4));
      p.view.pusher.setAttribute("cy", (-s.pusher[1]).toFixed(4));
      p.view.trail.setAttribute("points", p.trail.join(" "));
      const verdict = p.fig.querySelector(".demo-verdict");
      p.fig.querySelector(".demo-steps").textContent = String(s.steps);
      if (p.result === mod.SUCCEEDED) {
        verdict.textContent = `success in ${s.steps} steps`;
        verdict.className = "demo-verdict success";
      } else if (p.result === mod.FAILED) {
        verdict.textContent = `failure: not on the goal after ${MAX_STEPS} steps`;
        verdict.className = "demo-verdict failure";
      } else {
        verdict.textContent = s.steps ? "running" : "ready";
        verdict.className = "demo-verdict";
      }
      p.fig.dataset.result = p.result === mod.SUCCEEDED ? "success" : p.result === mod.FAILED ? "failure" : "";
    }

    function place() {
      stop();
      for (const p of panes) {
        p.pane.reset(start.x, start.y, start.yaw, start.px, start.py);
        p.result = mod.RUNNING;
        p.trail = [];
      }
      // The environment clamps a start into the walls; keep what it made of ours.
      const s = panes[0].pane.state();
      start = { x: s.block.x, y: s.block.y, yaw: s.block.yaw, px: s.pusher[0], py: s.pusher[1] };
      const far = Math.hypot(start.x, start.y) > rMax;
      $(".demo-where").textContent = far
        ? "Far start: outside the circle, where no BC demo began."
        : "Near start: inside the circle, where BC's demos began.";
      shown().forEach(draw);
    }

    function tick() {
      let live = 0;
      for (const p of shown()) {
        if (p.result !== mod.RUNNING) continue;
        p.result = p.pane.stepPolicy();
        const s = p.pane.state();
        p.trail.push(`${s.pusher[0].toFixed(4)},${(-s.pusher[1]).toFixed(4)}`);
        if (p.result === mod.RUNNING) live++;
        draw(p);
      }
      if (!live) {
        stop();
        status.textContent = shown()
          .map((p) => `${p.fig.querySelector(".demo-round").textContent}: ${p.fig.querySelector(".demo-verdict").textContent}`)
          .join("; ");
        if (counts) {
          // Each random far start counts once, however often it is replayed.
          counts = false;
          for (const p of shown()) {
            p.tally.n += 1;
            if (p.result === mod.SUCCEEDED) p.tally.k += 1;
          }
          showTally();
        }
        section.dataset.state = "done";
      }
    }

    function run() {
      stop();
      if (shown().some((p) => p.pane.state().steps > 0)) place();
      section.dataset.state = "running";
      status.textContent = "Running both policies from the same start…";
      timer = setInterval(tick, 1000 / (CONTROL_HZ * speed));
    }

    function stop() {
      if (timer !== null) clearInterval(timer);
      timer = null;
    }

    function randomFar() {
      // Start states drawn as the chapter's evaluation draws them, kept when far.
      for (let i = 0; i < 1000; i++) {
        shapes.resetSeed(Math.floor(Math.random() * 2 ** 32));
        const s = shapes.state();
        if (Math.hypot(s.block.x, s.block.y) > rMax) {
          start = { x: s.block.x, y: s.block.y, yaw: s.block.yaw, px: s.pusher[0], py: s.pusher[1] };
          break;
        }
      }
      place();
      counts = true;
    }

    // A start the reader set by hand is theirs to explore: it is left out of the tally.
    function edited() {
      counts = false;
      place();
    }

    // Dragging the block (pointer and touch) on either pane. The page keeps scrolling
    // everywhere else: a finger or the wheel over a pane scrolls it, unless the gesture
    // began on the block (a drag), and the wheel turns the block only during a drag.
    let drag = null;
    function world(svg, event) {
      const pt = new DOMPoint(event.clientX, event.clientY).matrixTransform(svg.getScreenCTM().inverse());
      return [pt.x, -pt.y];
    }
    for (const p of panes) {
      p.svg.addEventListener("pointerdown", (event) => {
        if (event.target !== p.view.block) return;
        const [x, y] = world(p.svg, event);
        drag = { svg: p.svg, dx: start.x - x, dy: start.y - y };
        p.svg.setPointerCapture(event.pointerId);
        event.preventDefault();
      });
      p.svg.addEventListener("pointermove", (event) => {
        if (!drag || drag.svg !== p.svg) return;
        const [x, y] = world(p.svg, event);
        start.x = x + drag.dx;
        start.y = y + drag.dy;
        edited();
      });
      const end = () => {
        drag = null;
      };
      p.svg.addEventListener("pointerup", end);
      p.svg.addEventListener("pointercancel", end);
      // A touch that starts on the block is a drag, not a scroll (touch-action cannot say
      // so for one shape of an SVG); any other touch is left to the browser.
      p.svg.addEventListener("touchstart", (event) => {
        if (event.target === p.view.block) event.preventDefault();
      }, { passive: false });
      p.svg.addEventListener("wheel", (event) => {
        if (!drag) return;
        event.preventDefault();
        start.yaw += Math.sign(event.deltaY) * stepBy.turn;
        edited();
      }, { passive: false });
      p.svg.addEventListener("keydown", (event) => {
        const moves = { ArrowLeft: [-1, 0], ArrowRight: [1, 0], ArrowUp: [0, 1], ArrowDown: [0, -1] };
        if (moves[event.key]) {
          start.x += moves[event.key][0] * stepBy.move;
          start.y += moves[event.key][1] * stepBy.move;
        } else if (event.key === "q" || event.key === "[") {
          start.yaw += stepBy.turn;
        } else if (event.key === "e" || event.key === "]") {
          start.yaw -= stepBy.turn;
        } else if (event.key === "Enter" || event.key === " ") {
          run();
          event.preventDefault();
          return;
        } else {
          return;
        }
        event.preventDefault();
        edited();
      });
    }

    // "Correct it yourself": human-gated DAgger. The current policy (BC, until "Retrain"
    // makes one of the reader's) drives from a far practice start; while the reader holds
    // the pusher (pointer, finger, or arrow keys on the focused pane) their motion is the
    // action, and each such control step is recorded as an (observation, action) pair, as
    // dagger.rs records the expert's labels. On release the policy drives again.
    const coachFig = $(".demo-coach-pane");
    const coach = coachFig && {
      fig: coachFig,
      svg: coachFig.querySelector("svg"),
      pane: new mod.Pane(),
      trail: [],
      result: mod.RUNNING,
      started: false,
      timer: null,
      manual: false,
      hold: null, // the pointer's target, in table coordinates, while the pusher is held
      keys: new Set(),
      chunks: [], // the reader's pairs, 12 floats each
      corrected: 0,
      episodes: 0,
      index: 0, // the next practice start
      driver: weights("bc") ? "BC" : "",
      yours: null, // the reader's retrained parameters
    };
    if (coach) {
      coach.view = drawing(coach.svg, goal);
      coach.grab = el("circle", { r: GRAB_R, fill: "#ee6677", opacity: 0.12, class: "demo-grab" }, coach.svg);
      coach.pane.loadPolicy(weights("bc"));
      coachFig.querySelector(".demo-coach-driver").textContent = coach.driver;
    }
    const hud = $(".demo-hud");
    const progress = $(".demo-progress");
    const progressLabel = $(".demo-progress-label");
    const result = $(".demo-result");
    const retrainButton = $(".demo-retrain");
    let training = false; // a retrain is under way

    // The practice starts, the same for every reader: the first far start at or after
    // 2^39 + 1000 i (tune::practice_start; below every held-out split).
    function practiceStart(i) {
      let seed = 2 ** 39 + 1000 * i;
      while (mod.startRadius(seed) <= rMax) seed++;
      return seed;
    }

    function coachDraw() {
      const s = coach.pane.state();
      coach.view.block.setAttribute("points", points(shapes.outline(s.block.x, s.block.y, s.block.yaw)));
      for (const node of [coach.view.pusher, coach.grab]) {
        node.setAttribute("cx", s.pusher[0].toFixed(4));
        node.setAttribute("cy", (-s.pusher[1]).toFixed(4));
      }
      coach.view.trail.setAttribute("points", coach.trail.join(" "));
      coach.fig.querySelector(".demo-coach-steps").textContent = String(s.steps);
      const verdict = coach.fig.querySelector(".demo-coach-verdict");
      const held = coach.hold || coach.keys.size;
      verdict.textContent = coach.result === mod.SUCCEEDED ? `success in ${s.steps} steps`
        : coach.result === mod.FAILED ? `failure after ${MAX_STEPS} steps`
        : !coach.started ? "ready" : held ? "you drive" : `${coach.driver} drives`;
      coach.fig.dataset.driving = held ? "reader" : "policy";
      hud.textContent = `Frames corrected: ${coach.corrected} · episodes done: ${coach.episodes}`;
      section.dataset.coach = JSON.stringify({ corrected: coach.corrected, episodes: coach.episodes, steps: s.steps, running: coach.started && coach.result === mod.RUNNING });
    }

    // The reader's action: the pusher's velocity towards the held pointer (reaching it in
    // one control step), or the arrow keys' direction at KEY_SPEED; clipped by the module.
    function readerAction() {
      const s = coach.pane.state();
      if (coach.hold) {
        return [(coach.hold[0] - s.pusher[0]) / CONTROL_DT, (coach.hold[1] - s.pusher[1]) / CONTROL_DT];
      }
      const a = [0, 0];
      for (const key of coach.keys) {
        const [dx, dy] = ARROWS[key];
        a[0] += dx * KEY_SPEED;
        a[1] += dy * KEY_SPEED;
      }
      return a;
    }

    function coachTick() {
      if (!coach.started || coach.result !== mod.RUNNING) return;
      if (coach.hold || coach.keys.size) {
        const [ax, ay] = readerAction();
        const step = coach.pane.stepAction(ax, ay);
        if (step) {
          coach.chunks.push(step.pair);
          coach.corrected++;
          coach.result = step.outcome;
          if (!training) retrainButton.disabled = false;
        }
      } else {
        coach.result = coach.pane.stepPolicy();
      }
      const s = coach.pane.state();
      coach.trail.push(`${s.pusher[0].toFixed(4)},${(-s.pusher[1]).toFixed(4)}`);
      if (coach.result !== mod.RUNNING) {
        coachStop();
        coach.episodes++;
      }
      coachDraw();
    }

    function coachStop() {
      if (coach.timer !== null) clearInterval(coach.timer);
      coach.timer = null;
    }

    function coachStart() {
      coachStop();
      coach.pane.resetSeed(practiceStart(coach.index++));
      coach.result = mod.RUNNING;
      coach.trail = [];
      coach.started = true;
      if (!coach.manual) coach.timer = setInterval(coachTick, 1000 / (CONTROL_HZ * speed));
      coachDraw();
      prepare();
    }

    function coachWorld(event) {
      return world(coach.svg, event);
    }
    const nearPusher = ([x, y]) => {
      const s = coach.pane.state();
      return Math.hypot(x - s.pusher[0], y - s.pusher[1]) <= GRAB_R;
    };
    if (coach) {
      coach.svg.addEventListener("pointerdown", (event) => {
        const at = coachWorld(event);
        if (!coach.started || !nearPusher(at)) return;
        coach.hold = at;
        coach.svg.setPointerCapture(event.pointerId);
        event.preventDefault();
        coachDraw();
      });
      coach.svg.addEventListener("pointermove", (event) => {
        if (coach.hold) coach.hold = coachWorld(event);
      });
      const release = () => {
        coach.hold = null;
        coachDraw();
      };
      coach.svg.addEventListener("pointerup", release);
      coach.svg.addEventListener("pointercancel", release);
      // A touch on the pusher holds it; any other touch scrolls the page.
      coach.svg.addEventListener("touchstart", (event) => {
        const touch = event.touches[0];
        if (coach.started && touch && nearPusher(coachWorld(touch))) event.preventDefault();
      }, { passive: false });
      coach.svg.addEventListener("keydown", (event) => {
        if (!ARROWS[event.key] || !coach.started) return;
        coach.keys.add(event.key);
        event.preventDefault();
        coachDraw();
      });
      coach.svg.addEventListener("keyup", (event) => {
        if (coach.keys.delete(event.key)) coachDraw();
      });
      coach.svg.addEventListener("blur", () => {
        coach.keys.clear();
        coachDraw();
      });
      $(".demo-coach-start").addEventListener("click", coachStart);
      $(".demo-coach-forget").addEventListener("click", () => {
        coach.chunks = [];
        coach.corrected = 0;
        coach.episodes = 0;
        retrainButton.disabled = true;
        coachDraw();
      });
      retrainButton.addEventListener("click", retrain);
      coachDraw();
    }

    // Two Web Workers (see worker.js), each with BC's demos: the first fine-tunes on them
    // and the reader's pairs, the second (while the reader corrects) on them alone, the
    // control; both evaluate, each half of the far test starts, so two cores grade in half
    // the time.
    // Where a worker cannot start (a browser that refuses workers from a Blob), the same
    // code runs on the page's thread.
    const workers = [];
    let prepared = null;

    function startWorker() {
      const script = globalThis.chapterDemoWorker;
      if (!script) throw new Error("the page has no trainer script (demo/worker.js)");
      const w = { reply: () => {}, last: null, at: null, mode: "worker" };
      const deliver = (m) => w.reply(m);
      const onPage = () => {
        const handle = script.worker({ postMessage: (m) => setTimeout(() => deliver(m)) });
        w.mode = "page";
        w.post = (m) => setTimeout(() => handle(m));
        if (w.last) w.post(w.last[0]);
      };
      let worker;
      try {
        const source = `(${api.glue})(self);\n(${script.script})(self);\n` +
          "const handle = self.chapterDemoWorker.worker(self);\nself.onmessage = (e) => handle(e.data);\n";
        worker = new Worker(URL.createObjectURL(new Blob([source], { type: "text/javascript" })));
      } catch (error) {
        onPage();
        return w;
      }
      let heard = false;
      worker.onmessage = (e) => {
        heard = true;
        deliver(e.data);
      };
      // A worker that never started: the page's thread instead, with the same message.
      worker.onerror = (e) => {
        if (!heard) {
          e.preventDefault();
          worker.terminate();
          onPage();
        } else {
          deliver({ type: "error", message: e.message || "the trainer stopped" });
        }
      };
      w.post = (m, transfer) => {
        w.last = [m];
        worker.postMessage(m, transfer || []);
      };
      return w;
    }

    // One request to a worker: the reply of type `want`; its progress is shown meanwhile.
    function request(w, m, want, transfer) {
      return new Promise((resolve, reject) => {
        w.reply = (r) => {
          if (r.type === "progress") {
            w.at = r;
            showProgress(r.phase);
          } else if (r.type === want) resolve(r);
          else if (r.type === "error") reject(new Error(r.message));
        };
        w.post(m, transfer);
      });
    }

    // Each start's outcome for a policy (BC's, or BC's network with `params`), the starts
    // split between the workers; in start order.
    async function evaluateSplit(params, starts, phase) {
      const half = Math.ceil(starts.length / workers.length);
      const parts = workers.map((w, i) =>
        request(w, { type: "evaluate", params, starts: starts.slice(i * half, (i + 1) * half), phase }, "evaluated"));
      return (await Promise.all(parts)).flatMap((r) => r.outcomes);
    }

    // BC's demos and BC's outcomes on the fixed far test starts, made once, in the
    // workers, while the reader corrects.
    function prepare() {
      if (prepared) return prepared;
      const t = performance.now();
      const first = { type: "prepare", wasm: api.decodeBase64(globalThis.chapterDemoWasm), bc: weights("bc"), seed: SEED, rMax, demos: BC_DEMOS };
      prepared = (async () => {
        workers.push(startWorker(), startWorker());
        const [trainer] = await Promise.all(workers.map((w) => request(w, first, "prepared")));
        const starts = farTestStarts();
        const bc = await evaluateSplit(null, starts, "bc");
        // The control: BC fine-tuned the same way on its own demos alone, so the page can
        // tell what the reader's pairs add from what the extra training does by itself.
        const control = await request(workers[1], { ...TUNING, pairs: new Float32Array(0), phase: "control" }, "trained");
        const controlOutcomes = await evaluateSplit(control.params, starts, "control");
        section.dataset.trainer = workers.every((w) => w.mode === "worker") ? "worker" : "page";
        return { bc, control: controlOutcomes, starts, frames: trainer.frames, ms: performance.now() - t };
      })();
      prepared.then(() => {
        progress.hidden = true;
        progressLabel.textContent = "";
      }).catch((error) => {
        result.textContent = `Retraining is not available: ${error.message}`;
      });
      return prepared;
    }

    const TUNING = { type: "train", steps: TUNE_STEPS, lr: LR, shuffle: 1, round: "yours" };
    const PHASES = {
      demos: "making BC's demos again", bc: "evaluating BC", control: "BC fine-tuned without your pairs",
      train: "training", yours: "evaluating yours",
    };
    function showProgress(phase) {
      const now = workers.map((w) => w.at).filter((at) => at && at.phase === phase);
      progress.hidden = false;
      progress.max = now.reduce((sum, at) => sum + at.total, 0);
      progress.value = now.reduce((sum, at) => sum + at.done, 0);
      progressLabel.textContent = `${PHASES[phase] || phase}: ${progress.value} of ${progress.max}`;
    }

    // The chapter's test split (dagger.rs: TEST_STARTS + suite * 1000 + episode, 10 episodes
    // a suite), its first EVAL_STARTS far starts: fixed, so every retrain is graded alike.
    function farTestStarts() {
      const out = [];
      for (let suite = 0; out.length < EVAL_STARTS; suite++) {
        for (let e = 0; e < 10 && out.length < EVAL_STARTS; e++) {
          const seed = TEST_STARTS + suite * 1000 + e;
          if (mod.startRadius(seed) > rMax) out.push(seed);
        }
      }
      return out;
    }

    async function retrain() {
      training = true;
      retrainButton.disabled = true;
      const t = performance.now();
      try {
        const bc = await prepare();
        const corrections = coach.chunks.length;
        const pairs = new Float32Array(12 * corrections);
        coach.chunks.forEach((pair, i) => pairs.set(pair, 12 * i));
        const message = { ...TUNING, pairs, phase: "train" };
        const trained = await request(workers[0], message, "trained", [pairs.buffer]);
        const outcomes = await evaluateSplit(trained.params, bc.starts, "yours");
        const ms = performance.now() - t;
        progress.hidden = true;
        progressLabel.textContent = "";
        showResult(bc, { ...trained, outcomes }, ms, corrections);
        useYours(trained.params);
      } catch (error) {
        result.textContent = `Retraining failed: ${error.message}`;
      } finally {
        training = false;
        retrainButton.disabled = coach.corrected === 0;
      }
    }

    function showResult(bc, m, ms, corrections) {
      const n = m.outcomes.length;
      const count = (outcomes) => outcomes.filter(Boolean).length;
      const [kb, kc, ky] = [count(bc.bc), count(bc.control), count(m.outcomes)];
      const wins = m.outcomes.filter((o, i) => o && !bc.bc[i]).length;
      const losses = m.outcomes.filter((o, i) => !o && bc.bc[i]).length;
      const [bl, bh] = wilson(kb, n);
      const [cl, ch] = wilson(kc, n);
      const [yl, yh] = wilson(ky, n);
      const [gl, gh] = newcombe(ky, n, kb, n);
      const [ql, qh] = newcombe(ky, n, kc, n);
      const signed = (x) => `${x >= 0 ? "+" : "−"}${Math.abs(Math.round(100 * x))}`;
      const rate = (k, lo, hi) => `${k} (${pct(k / n)}; 95% interval ${pct(lo)} to ${pct(hi)})`;
      result.textContent = `On ${n} far test starts, BC succeeded on ${rate(kb, bl, bh)} and yours on ${rate(ky, yl, yh)}: ` +
        `a gain of ${signed((ky - kb) / n)} points, 95% interval ${signed(gl)} to ${signed(gh)} ` +
        `(${wins} starts only yours solved, ${losses} only BC). BC fine-tuned the same way without your pairs ` +
        `succeeded on ${rate(kc, cl, ch)}; yours against it: ${signed((ky - kc) / n)} points, ${signed(ql)} to ${signed(qh)}. ` +
        `Yours: BC fine-tuned for ${TUNE_STEPS} Adam steps on ${m.rows} pairs (BC's ${bc.frames} demo frames and your ` +
        `${corrections} corrections from ${coach.episodes} episodes); retrained and evaluated in ${(ms / 1000).toFixed(1)} s.`;
      section.dataset.retrain = JSON.stringify({
        n, starts: bc.starts, bc_outcomes: bc.bc, control_outcomes: bc.control, yours_outcomes: m.outcomes,
        bc_k: kb, control_k: kc, yours_k: ky, bc_wilson: [bl, bh], control_wilson: [cl, ch], yours_wilson: [yl, yh],
        gain: (ky - kb) / n, gain_ci: [gl, gh], gain_vs_control: (ky - kc) / n, gain_vs_control_ci: [ql, qh], wins, losses,
        rows: m.rows, bc_frames: bc.frames, corrections, episodes: coach.episodes, steps: TUNE_STEPS,
        retrain_and_evaluate_ms: ms, train_ms: m.trainMs, prepare_ms: bc.ms, trainer: section.dataset.trainer,
      });
    }

    // The reader's policy: it drives the next corrections, and runs in the row beside BC's
    // and the selected round's.
    function useYours(params) {
      coach.yours = params;
      coach.pane.setParams(params, "yours");
      coach.driver = "yours";
      coachDraw();
      const p = panes.find((q) => q.fig.dataset.policy === "yours");
      if (!p) return;
      p.pane.setParams(params, "yours");
      p.fig.hidden = false;
      p.tally = { k: 0, n: 0 };
      place();
    }

    // For tests: drive the correction pane one control step at a time (a stand-in reader
    // can then look at each state before it acts), and peek at the expert and the policy.
    section.chapterDemoCoach = {
      manual(on) {
        coach.manual = on;
        coachStop();
      },
      tick: () => coachTick(),
      peek() {
        const s = coach.pane.state();
        return { label: coach.pane.expertLabel(), policy: coach.pane.policyAction(), pusher: s.pusher, result: coach.result };
      },
      // The screen point (CSS pixels) of a table point of the correction pane.
      screen([x, y]) {
        const pt = new DOMPoint(x, -y).matrixTransform(coach.svg.getScreenCTM());
        return [pt.x, pt.y];
      },
    };

    $(".demo-random").addEventListener("click", randomFar);
    $(".demo-run").addEventListener("click", run);
    $(".demo-reset").addEventListener("click", () => {
      place();
      section.dataset.state = "ready";
      status.textContent = "";
    });
    $(".demo-turn-left").addEventListener("click", () => {
      start.yaw += stepBy.turn;
      edited();
    });
    $(".demo-turn-right").addEventListener("click", () => {
      start.yaw -= stepBy.turn;
      edited();
    });
    $(".demo-speed").addEventListener("change", (event) => {
      speed = Number(event.target.value) || 1;
      if (timer !== null) {
        clearInterval(timer);
        timer = setInterval(tick, 1000 / (CONTROL_HZ * speed));
      }
    });

    // For measurement: one rollout of every policy from the current start, with no
    // drawing; returns the compute time in milliseconds.
    section.chapterDemoTime = () => {
      const fresh = panes.filter((p) => p.fig.dataset.policy !== "yours").map((p) => {
        const pane = new mod.Pane();
        pane.loadPolicy(weights(p.fig.dataset.policy));
        pane.reset(start.x, start.y, start.yaw, start.px, start.py);
        return pane;
      });
      const t = performance.now();
      const steps = fresh.map((pane) => (pane.runPolicy(MAX_STEPS), pane.state().steps));
      const ms = performance.now() - t;
      fresh.forEach((pane) => pane.free());
      return { ms, steps };
    };

    randomFar();
    section.hidden = false;
    section.dataset.state = "ready";
    requestAnimationFrame(() => {
      section.dataset.readyMs = (performance.now()).toFixed(1);
      section.dataset.setupMs = (performance.now() - t0).toFixed(1);
    });
  }

  main().catch((error) => {
    status.textContent = `The live demo could not start: ${error.message}`;
    section.hidden = false;
  });
})();

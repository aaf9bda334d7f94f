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
    await loadScript(section.dataset.module);
    if (!globalThis.chapterDemoWasm) throw new Error("the module's script defined no module");
    const mod = await api.instantiate(api.decodeBase64(globalThis.chapterDemoWasm));
    for (const fig of section.querySelectorAll(".demo-pane")) {
      const name = fig.dataset.policy;
      loadedWeights[name] = await linkedBytes(section.dataset[`weights${name[0].toUpperCase()}${name.slice(1)}`]);
    }
    const shapes = new mod.Pane(); // a pane for geometry and sampling starts only
    const goal = shapes.outline(0, 0, 0);
    const panes = [];
    for (const fig of section.querySelectorAll(".demo-pane")) {
      const pane = new mod.Pane();
      const bytes = weights(fig.dataset.policy);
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
      const n = panes[0].tally.n;
      tallyText.hidden = n === 0;
      tallyText.textContent = `Your random far starts so far: ${panes
        .map((p) => {
          const { k } = p.tally;
          const [lo, hi] = wilson(k, n);
          return `${p.name} succeeded on ${k} of ${n} (${pct(k / n)}; 95% interval ${pct(lo)} to ${pct(hi)})`;
        })
        .join(", ")}.`;
      section.dataset.tally = JSON.stringify(panes.map((p) => ({ policy: p.fig.dataset.policy, ...p.tally })));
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
      panes.forEach(draw);
    }

    function tick() {
      let live = 0;
      for (const p of panes) {
        if (p.result !== mod.RUNNING) continue;
        p.result = p.pane.stepPolicy();
        const s = p.pane.state();
        p.trail.push(`${s.pusher[0].toFixed(4)},${(-s.pusher[1]).toFixed(4)}`);
        if (p.result === mod.RUNNING) live++;
        draw(p);
      }
      if (!live) {
        stop();
        status.textContent = panes
          .map((p) => `${p.fig.querySelector(".demo-round").textContent}: ${p.fig.querySelector(".demo-verdict").textContent}`)
          .join("; ");
        if (counts) {
          // Each random far start counts once, however often it is replayed.
          counts = false;
          for (const p of panes) {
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
      if (panes.some((p) => p.pane.state().steps > 0)) place();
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
      const fresh = panes.map((p) => {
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

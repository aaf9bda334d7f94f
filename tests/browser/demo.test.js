// The live demo on the real chapter's page (templates/demo.html, demo/page.js) in headless
// Chromium: drag the block to a far start (mouse, keyboard, and a finger on a touch screen),
// run BC and the selected round to their verdicts, with no console error, at desktop and
// phone width; with JS off the demo stays hidden and the poster shows. Also reports the
// demo's figures (time to the first interactive frame, compute time of one 300-step
// rollout of both policies) as test diagnostics and in target/demo-figures.json.
//
// Run after `cargo xtask render-chapter` (see page.test.js): node --test tests/browser/

"use strict";

const { test } = require("node:test");
const assert = require("node:assert/strict");
const fs = require("node:fs");
const path = require("node:path");
const support = require("./support");

const TARGET = path.join(support.REPO, "target");
const CHAPTER = "site/ch4.2-corrections/index.html";

const site = support.serveRendered(TARGET, [CHAPTER]);

async function ready(page) {
  await page.waitForSelector("#live-demo[data-state=ready]", { state: "visible", timeout: 20000 });
}

/// Where a drag of the first pane's block to a far start begins and ends, in CSS pixels:
/// from inside the block to 80% of the way from the table's centre to its upper-left corner.
async function farDrag(page) {
  await page.locator("#live-demo .demo-pane[data-policy=bc] svg").scrollIntoViewIfNeeded();
  // The bar's centre (midway between the outline's corners 0 and 6) is inside the block.
  const from = await page.evaluate(() => {
    const block = document.querySelector("#live-demo .demo-pane[data-policy=bc] .demo-block");
    const corners = block.getAttribute("points").split(" ").map((p) => p.split(",").map(Number));
    const point = new DOMPoint((corners[0][0] + corners[6][0]) / 2, (corners[0][1] + corners[6][1]) / 2);
    const screen = point.matrixTransform(block.ownerSVGElement.getScreenCTM());
    return [screen.x, screen.y];
  });
  const svg = await page.locator("#live-demo .demo-pane[data-policy=bc] svg").boundingBox();
  return { from, to: [svg.x + svg.width * 0.18, svg.y + svg.height * 0.18] };
}

/// Drags the first pane's block to a far start with a finger: real touch events, which the
/// browser turns into the pointer events the demo listens to.
async function touchDragFar(page, context) {
  const { from, to } = await farDrag(page);
  const cdp = await context.newCDPSession(page);
  const touch = (type, [x, y]) => cdp.send("Input.dispatchTouchEvent", {
    type,
    touchPoints: type === "touchEnd" ? [] : [{ x, y, id: 1 }],
  });
  await touch("touchStart", from);
  for (let i = 1; i <= 10; i++) {
    await touch("touchMove", [from[0] + ((to[0] - from[0]) * i) / 10, from[1] + ((to[1] - from[1]) * i) / 10]);
  }
  await touch("touchEnd", to);
}

/// Drags the first pane's block to a far start (towards the upper-left corner).
async function dragFar(page) {
  const { from, to } = await farDrag(page);
  await page.mouse.move(from[0], from[1]);
  await page.mouse.down();
  for (let i = 1; i <= 10; i++) {
    await page.mouse.move(from[0] + ((to[0] - from[0]) * i) / 10, from[1] + ((to[1] - from[1]) * i) / 10);
  }
  await page.mouse.up();
}

async function runToVerdicts(page) {
  await page.selectOption("#live-demo .demo-speed", "10");
  await page.click("#live-demo .demo-run");
  await page.waitForSelector("#live-demo[data-state=done]", { timeout: 60000 });
  return page.$$eval("#live-demo .demo-pane:not([hidden])", (panes) =>
    panes.map((p) => ({ policy: p.dataset.policy, result: p.dataset.result, verdict: p.querySelector(".demo-verdict").textContent })),
  );
}

for (const width of [1100, 390]) {
  test(`JS on, width ${width}: drag to a far start, both policies run to a verdict, no console error`, async (t) => {
    const { context, page, problems } = await support.open(site.browser, site.base + CHAPTER, { width });
    try {
      await ready(page);
      await dragFar(page);
      const where = await page.textContent("#live-demo .demo-where");
      assert.match(where, /^Far start/, where);
      const results = await runToVerdicts(page);
      for (const r of results) {
        assert.ok(["success", "failure"].includes(r.result), JSON.stringify(r));
        assert.match(r.verdict, /^(success in \d+ steps|failure: )/);
      }
      t.diagnostic(JSON.stringify(results));
      const wide = await page.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
      assert.ok(wide <= 0, `the page is ${wide}px wider than the ${width}px screen`);
      // Keyboard: the pane takes focus, an arrow key moves the start, Enter runs.
      await page.focus("#live-demo .demo-pane[data-policy=selected] svg");
      await page.click("#live-demo .demo-reset");
      await page.focus("#live-demo .demo-pane[data-policy=selected] svg");
      await page.keyboard.press("ArrowRight");
      await page.keyboard.press("Enter");
      await page.waitForSelector("#live-demo[data-state=done]", { timeout: 60000 });
      assert.deepEqual(problems, []);
    } finally {
      await context.close();
    }
  });
}

test("touch, phone width: the buttons turn the block, a finger drags it to a far start", async () => {
  const { context, page, problems } = await support.open(site.browser, site.base + CHAPTER, { width: 390, touch: true });
  try {
    await ready(page);
    const points = () => page.getAttribute("#live-demo .demo-pane[data-policy=bc] .demo-block", "points");
    const unturned = await points();
    await page.tap("#live-demo .demo-turn-left");
    assert.notEqual(await points(), unturned, "the turn button did not turn the block");
    const undragged = await points();
    await touchDragFar(page, context);
    assert.notEqual(await points(), undragged, "the finger did not move the block");
    const where = await page.textContent("#live-demo .demo-where");
    assert.match(where, /^Far start/, where);
    // A finger lifts and comes back: Chromium's gesture detector takes a tap a few
    // milliseconds after a drag for part of the same gesture, and makes no click of it.
    await new Promise((resolve) => setTimeout(resolve, 800));
    await page.selectOption("#live-demo .demo-speed", "10");
    await page.tap("#live-demo .demo-run");
    await page.waitForSelector("#live-demo[data-state=done]", { timeout: 60000 });
    assert.deepEqual(problems, []);
  } finally {
    await context.close();
  }
});

/// A point over the first pane's table, in CSS pixels, on neither the block nor the pusher:
/// where a finger or the wheel should scroll the page.
async function paneBackground(page) {
  return page.evaluate(() => {
    const svg = document.querySelector("#live-demo .demo-pane[data-policy=bc] svg");
    svg.scrollIntoView({ block: "center" });
    const box = svg.getBoundingClientRect();
    for (const [fx, fy] of [[0.9, 0.9], [0.1, 0.9], [0.9, 0.1], [0.1, 0.1], [0.5, 0.9], [0.9, 0.5]]) {
      const [x, y] = [box.x + box.width * fx, box.y + box.height * fy];
      const hit = document.elementFromPoint(x, y);
      if (hit && svg.contains(hit) && !hit.classList.contains("demo-block") && hit.getAttribute("r") === null) return [x, y];
    }
    throw new Error("no point of the pane is clear of the block and the pusher");
  });
}

/// Waits up to `ms` for window.scrollY to differ from `from`; returns it.
async function scrolledFrom(page, from, ms = 3000) {
  const until = Date.now() + ms;
  let now = from;
  while (Date.now() < until) {
    now = await page.evaluate(() => window.scrollY);
    if (now !== from) return now;
    await new Promise((resolve) => setTimeout(resolve, 50));
  }
  return now;
}

for (const width of [1280, 390]) {
  test(`width ${width}: the wheel and a finger swipe over a pane scroll the page, and leave the start alone`, async () => {
    const { context, page, problems } = await support.open(site.browser, site.base + CHAPTER, { width, touch: true });
    try {
      await ready(page);
      const block = () => page.getAttribute("#live-demo .demo-pane[data-policy=bc] .demo-block", "points");
      const before = await block();
      const [x, y] = await paneBackground(page);
      const wheelFrom = await page.evaluate(() => window.scrollY);
      await page.mouse.move(x, y);
      await page.mouse.wheel(0, 240);
      const wheelTo = await scrolledFrom(page, wheelFrom);
      assert.ok(wheelTo > wheelFrom, `the wheel over a pane scrolled the page ${wheelTo - wheelFrom}px`);
      const [sx, sy] = await paneBackground(page);
      const swipeFrom = await page.evaluate(() => window.scrollY);
      const cdp = await context.newCDPSession(page);
      const touch = (type, py) => cdp.send("Input.dispatchTouchEvent", {
        type,
        touchPoints: type === "touchEnd" ? [] : [{ x: sx, y: py, id: 1 }],
      });
      await touch("touchStart", sy);
      for (let i = 1; i <= 10; i++) await touch("touchMove", sy - 20 * i);
      await touch("touchEnd", sy - 200);
      const swipeTo = await scrolledFrom(page, swipeFrom);
      assert.ok(swipeTo > swipeFrom, `a finger swipe over a pane scrolled the page ${swipeTo - swipeFrom}px`);
      assert.equal(await block(), before, "scrolling over a pane moved the block");
      assert.deepEqual(problems, []);
    } finally {
      await context.close();
    }
  });
}

test("legend, words that follow the layout, and a tally of random far starts with its interval", async () => {
  const { context, page, problems } = await support.open(site.browser, site.base + CHAPTER, { width: 390 });
  try {
    await ready(page);
    const legend = await page.$$eval("#live-demo .demo-legend li", (items) => items.map((li) => li.innerText));
    assert.equal(legend.length, 4, JSON.stringify(legend));
    assert.ok(legend.some((text) => /BC's demos began/.test(text)), JSON.stringify(legend));
    const words = await page.innerText("#live-demo");
    assert.doesNotMatch(words, /\b(left|right)\b/i, "the demo's words name a side the phone's layout does not have");
    const captions = await page.$$eval("#live-demo .demo-round", (els) => els.map((e) => e.textContent));
    for (const caption of captions) assert.ok(words.includes(`captioned ${caption}`), `no pane is named by its caption ${caption}`);
    assert.equal(await page.isVisible("#live-demo .demo-tally"), false, "a tally before any run");
    await page.selectOption("#live-demo .demo-speed", "10");
    for (let run = 1; run <= 3; run++) {
      if (run > 1) await page.click("#live-demo .demo-random");
      await page.click("#live-demo .demo-run");
      await page.waitForSelector("#live-demo[data-state=done]", { timeout: 60000 });
      // A replay of the same start counts once.
      await page.click("#live-demo .demo-run");
      await page.waitForSelector("#live-demo[data-state=done]", { timeout: 60000 });
    }
    // A start the reader moved is theirs: it is not tallied.
    await page.click("#live-demo .demo-turn-left");
    await page.click("#live-demo .demo-run");
    await page.waitForSelector("#live-demo[data-state=done]", { timeout: 60000 });
    const tally = JSON.parse(await page.getAttribute("#live-demo", "data-tally"));
    const results = await page.$$eval("#live-demo .demo-pane:not([hidden])", (panes) => panes.map((p) => p.dataset.result));
    assert.equal(tally.length, 2);
    for (const t of tally) assert.equal(t.n, 3, JSON.stringify(tally));
    const text = await page.textContent("#live-demo .demo-tally");
    for (const t of tally) assert.ok(text.includes(`${t.k} of 3`), text);
    assert.match(text, /95% interval \d+% to \d+%/);
    assert.ok(results.every((r) => r === "success" || r === "failure"));
    assert.deepEqual(problems, []);
  } finally {
    await context.close();
  }
});

test("the page is small and loads the module and weights after it, also from file://", async (t) => {
  const html = path.join(TARGET, CHAPTER);
  const bytes = fs.statSync(html).size;
  const text = fs.readFileSync(html, "utf8");
  // No long run of base64 is left inline: the module and weights are files beside the page.
  const longest = Math.max(0, ...(text.match(/[A-Za-z0-9+/=]{2000,}/g) || []).map((m) => m.length));
  t.diagnostic(JSON.stringify({ html_bytes: bytes, longest_base64_run: longest }));
  assert.ok(bytes <= 400 * 1024, `the chapter's HTML is ${bytes} bytes, more than 400 KB`);
  assert.equal(longest, 0, "a base64 blob is still inline in the page");
  const { context, page, problems } = await support.open(site.browser, "file://" + html);
  try {
    await ready(page);
    const scripts = await page.$$eval("script[src]", (els) => els.map((e) => e.getAttribute("src")));
    assert.ok(scripts.some((src) => /^files\/dagger_demo-[0-9a-f]{16}\.js$/.test(src)), JSON.stringify(scripts));
    // Correcting with the keys, and retraining in a Web Worker, work from file:// too.
    await page.evaluate(() => document.getElementById("live-demo").chapterDemoCoach.manual(true));
    await page.click("#live-demo .demo-coach-start");
    await page.focus("#live-demo .demo-coach-pane svg");
    await page.keyboard.down("ArrowUp");
    await page.evaluate(() => document.getElementById("live-demo").chapterDemoCoach.tick());
    await page.keyboard.up("ArrowUp");
    await page.evaluate(() => document.getElementById("live-demo").chapterDemoCoach.tick());
    const hud = JSON.parse(await page.getAttribute("#live-demo", "data-coach"));
    assert.deepEqual([hud.corrected, hud.steps], [1, 2], "a held arrow key drove one step, then the policy");
    await page.click("#live-demo .demo-retrain");
    await page.waitForSelector("#live-demo[data-retrain]", { state: "attached", timeout: 180000 });
    const r = JSON.parse(await page.getAttribute("#live-demo", "data-retrain"));
    assert.equal(r.trainer, "worker");
    assert.equal(r.corrections, 1);
    assert.deepEqual(problems, []);
  } finally {
    await context.close();
  }
});

test("phone: a finger on the pusher takes it over without scrolling; elsewhere it scrolls", async () => {
  const { context, page, problems } = await support.open(site.browser, site.base + CHAPTER, { width: 390, touch: true });
  try {
    await ready(page);
    const c = (f, arg) => page.evaluate(f, arg);
    await c(() => document.getElementById("live-demo").chapterDemoCoach.manual(true));
    await page.locator("#live-demo .demo-coach-start").scrollIntoViewIfNeeded();
    await page.tap("#live-demo .demo-coach-start");
    await c(() => document.querySelector("#live-demo .demo-coach-pane svg").scrollIntoView({ block: "center" }));
    const seen = await c(() => document.getElementById("live-demo").chapterDemoCoach.peek());
    const [from, to] = await c(([p]) => {
      const coach = document.getElementById("live-demo").chapterDemoCoach;
      return [coach.screen(p), coach.screen([p[0] + 0.03, p[1]])];
    }, [seen.pusher]);
    const cdp = await context.newCDPSession(page);
    const touch = (type, [x, y]) => cdp.send("Input.dispatchTouchEvent", {
      type,
      touchPoints: type === "touchEnd" ? [] : [{ x, y, id: 1 }],
    });
    const y0 = await c(() => window.scrollY);
    await touch("touchStart", from);
    for (let i = 1; i <= 5; i++) await touch("touchMove", [from[0] + ((to[0] - from[0]) * i) / 5, from[1] - 8 * i]);
    await c(() => document.getElementById("live-demo").chapterDemoCoach.tick());
    await touch("touchEnd", to);
    assert.equal(await c(() => window.scrollY), y0, "holding the pusher scrolled the page");
    const hud = JSON.parse(await page.getAttribute("#live-demo", "data-coach"));
    assert.equal(hud.corrected, 1, "the finger on the pusher did not drive it");
    // A swipe that starts away from the pusher scrolls the page.
    const box = await page.locator("#live-demo .demo-coach-pane svg").boundingBox();
    const far = [box.x + box.width * 0.5, box.y + box.height * 0.5];
    const p = seen.pusher;
    const start = Math.hypot(p[0], p[1]) < 0.15 ? [box.x + box.width * 0.08, box.y + box.height * 0.92] : far;
    await touch("touchStart", start);
    for (let i = 1; i <= 10; i++) await touch("touchMove", [start[0], start[1] - 20 * i]);
    await touch("touchEnd", [start[0], start[1] - 200]);
    assert.ok((await scrolledFrom(page, y0)) > y0, "a swipe over the correction pane did not scroll");
    assert.deepEqual(problems, []);
  } finally {
    await context.close();
  }
});

/// The stand-in reader's threshold (m/s, either axis): it takes over whenever the policy's
/// action and the scripted expert's differ by more than this; and how many episodes it plays.
const STAND_IN_THRESHOLD = 0.1;
const STAND_IN_EPISODES = 10;

test("correct it yourself, then retrain: a scripted stand-in reader, end to end", async (t) => {
  const { context, page, problems } = await support.open(site.browser, site.base + CHAPTER, { width: 1280 });
  try {
    await ready(page);
    await page.locator("#live-demo .demo-coach-pane svg").scrollIntoViewIfNeeded();
    await page.evaluate(() => document.getElementById("live-demo").chapterDemoCoach.manual(true));
    const coach = (f) => page.evaluate(f);
    let corrected = 0;
    for (let episode = 0; episode < STAND_IN_EPISODES; episode++) {
      await page.click("#live-demo .demo-coach-start");
      let seen = await coach(() => document.getElementById("live-demo").chapterDemoCoach.peek());
      let holding = false;
      while (seen.result === 0) {
        const off = Math.max(Math.abs(seen.policy[0] - seen.label[0]), Math.abs(seen.policy[1] - seen.label[1])) > STAND_IN_THRESHOLD;
        if (off) {
          // Hold the pusher and move the pointer to where the expert's action takes it in
          // one control step (the page's action is the pointer's offset over that step).
          const [from, to] = await page.evaluate(([pusher, label]) => {
            const c = document.getElementById("live-demo").chapterDemoCoach;
            return [c.screen(pusher), c.screen([pusher[0] + label[0] * 0.1, pusher[1] + label[1] * 0.1])];
          }, [seen.pusher, seen.label]);
          if (!holding) {
            await page.mouse.move(from[0], from[1]);
            await page.mouse.down();
            holding = true;
          }
          await page.mouse.move(to[0], to[1]);
          corrected++;
        } else if (holding) {
          await page.mouse.up();
          holding = false;
        }
        seen = await coach(() => {
          const c = document.getElementById("live-demo").chapterDemoCoach;
          c.tick();
          return c.peek();
        });
      }
      if (holding) await page.mouse.up();
    }
    const hud = JSON.parse(await page.getAttribute("#live-demo", "data-coach"));
    assert.equal(hud.episodes, STAND_IN_EPISODES);
    assert.equal(hud.corrected, corrected, "every step the stand-in drove was recorded as a pair");
    assert.match(await page.textContent("#live-demo .demo-hud"), new RegExp(`Frames corrected: ${corrected} · episodes done: ${STAND_IN_EPISODES}`));
    await page.click("#live-demo .demo-retrain");
    await page.waitForSelector("#live-demo[data-retrain]", { state: "attached", timeout: 180000 });
    const r = JSON.parse(await page.getAttribute("#live-demo", "data-retrain"));
    // BC's outcomes in the page are the artifact's own on the same test starts (its record).
    const record = JSON.parse(fs.readFileSync(path.join(support.REPO, "chapter/ch4.2_corrections/measured/seed0.json"), "utf8")).metrics;
    const first = 3 * 2 ** 40;
    const native = r.starts.map((s) => record.rounds[0].test_outcomes[Math.floor((s - first) / 1000) * 10 + ((s - first) % 1000)] === "1");
    assert.deepEqual(r.bc_outcomes, native, "BC's outcomes in the page differ from the artifact's record");
    assert.equal(r.trainer, "worker", "retraining did not run in a Web Worker");
    assert.equal(r.corrections, corrected);
    assert.equal(r.rows, r.bc_frames + corrected);
    assert.equal(r.bc_frames, record.rounds[0].frames);
    assert.ok(r.n >= 50 && r.n <= 100, `${r.n} far test starts`);
    assert.ok(r.gain_ci[0] <= r.gain && r.gain <= r.gain_ci[1]);
    assert.equal(r.control_outcomes.length, r.n);
    assert.match(await page.textContent("#live-demo .demo-result"), /far test starts/);
    // The reader's policy runs in the row beside BC's and the selected round's.
    assert.equal(await page.isVisible("#live-demo .demo-pane[data-policy=yours]"), true);
    const results = await runToVerdicts(page);
    assert.equal(results.length, 3, JSON.stringify(results));
    const figures = {
      episodes: hud.episodes, frames_corrected: corrected, threshold: STAND_IN_THRESHOLD,
      far_test_starts: r.n, bc_k: r.bc_k, yours_k: r.yours_k, bc_wilson: r.bc_wilson, yours_wilson: r.yours_wilson,
      gain: r.gain, gain_ci: r.gain_ci, control_k: r.control_k, control_wilson: r.control_wilson,
      gain_vs_control: r.gain_vs_control, gain_vs_control_ci: r.gain_vs_control_ci, wins: r.wins, losses: r.losses, rows: r.rows, adam_steps: r.steps,
      retrain_and_evaluate_ms: r.retrain_and_evaluate_ms, train_ms: r.train_ms, prepare_ms: r.prepare_ms,
    };
    t.diagnostic(JSON.stringify(figures));
    fs.writeFileSync(path.join(TARGET, "demo-retrain-figures.json"), JSON.stringify(figures, null, 1) + "\n");
    assert.deepEqual(problems, []);
  } finally {
    await context.close();
  }
});

/// Paint times of the page under a slow phone profile (Lighthouse's slow 4G: 150 ms round
/// trip, 1.6 Mbit/s down, 750 kbit/s up; the CPU 4x slower): first contentful paint, and when
/// the demo became ready. Figures, not assertions.
async function slowPhoneFigures(url) {
  const { context, page } = await support.open(site.browser, "about:blank", { width: 390, touch: true });
  try {
    const cdp = await context.newCDPSession(page);
    await cdp.send("Network.enable");
    await cdp.send("Network.emulateNetworkConditions", {
      offline: false, latency: 150, downloadThroughput: (1.6e6 / 8) * 0.9, uploadThroughput: (750e3 / 8) * 0.9,
    });
    await cdp.send("Emulation.setCPUThrottlingRate", { rate: 4 });
    await page.goto(url, { waitUntil: "load", timeout: 120000 });
    const loadMs = await page.evaluate(() => performance.getEntriesByType("navigation")[0].loadEventStart);
    await page.waitForSelector("#live-demo[data-state=ready]", { state: "visible", timeout: 120000 });
    return await page.evaluate((load) => ({
      first_contentful_paint_ms: performance.getEntriesByName("first-contentful-paint")[0].startTime,
      load_event_ms: load,
      demo_ready_ms: Number(document.getElementById("live-demo").dataset.readyMs),
    }), loadMs);
  } finally {
    await context.close();
  }
}

test("the prose paints and the page loads without waiting for the module", async (t) => {
  const { context, page, problems } = await support.open(site.browser, "about:blank", { width: 390 });
  try {
    // Hold the module's script back: the page must load, and its prose paint, without it.
    let release;
    const held = new Promise((resolve) => { release = resolve; });
    await page.route("**/files/dagger_demo-*.js", async (route) => {
      await held;
      await route.continue();
    });
    await page.goto(site.base + CHAPTER, { waitUntil: "load" });
    const painted = await page.evaluate(() => performance.getEntriesByName("first-contentful-paint").length);
    assert.equal(painted, 1, "nothing was painted before the module arrived");
    assert.equal(await page.isVisible("text=Why behaviour cloning dies of covariate shift"), true);
    assert.equal(await page.isVisible("#live-demo"), false, "the demo showed before its module arrived");
    release();
    await ready(page);
    assert.deepEqual(problems, []);
  } finally {
    await context.close();
  }
  const figures = await slowPhoneFigures(site.base + CHAPTER);
  t.diagnostic(JSON.stringify(figures));
  fs.writeFileSync(path.join(TARGET, "demo-load-figures.json"), JSON.stringify(figures, null, 1) + "\n");
});

test("JS off: the demo stays hidden and the poster shows", async () => {
  const { context, page, problems } = await support.open(site.browser, site.base + CHAPTER, { js: false });
  try {
    assert.equal(await page.isVisible("#live-demo"), false);
    assert.equal(await page.isVisible("#the-task svg"), true);
    assert.deepEqual(problems, []);
  } finally {
    await context.close();
  }
});

test("figures: first interactive frame and one 300-step rollout of both policies", async (t) => {
  const { context, page, problems } = await support.open(site.browser, site.base + CHAPTER);
  try {
    await ready(page);
    const readyMs = Number(await page.getAttribute("#live-demo", "data-ready-ms"));
    const setupMs = Number(await page.getAttribute("#live-demo", "data-setup-ms"));
    // A far start from which both run the full 300 steps is the worst case: find one.
    const runs = await page.evaluate(() => {
      const section = document.getElementById("live-demo");
      const out = [];
      for (let i = 0; i < 5; i++) out.push(section.chapterDemoTime());
      return out;
    });
    const ms = runs.map((r) => r.ms).sort((a, b) => a - b);
    const figures = {
      ready_ms_since_navigation: readyMs,
      setup_ms_after_script_start: setupMs,
      rollout_both_ms_median_of_5: ms[2],
      rollout_steps: runs[0].steps,
    };
    t.diagnostic(JSON.stringify(figures));
    fs.writeFileSync(path.join(TARGET, "demo-figures.json"), JSON.stringify(figures, null, 1) + "\n");
    // The time is a figure (written above; target 500 ms on a quiet machine), not an
    // assertion: a busy machine makes it slower without anything being wrong. What must
    // hold is that both policies ran their rollouts.
    assert.ok(runs.every((r) => r.ms > 0 && r.steps.length === 2), JSON.stringify(runs));
    assert.deepEqual(problems, []);
  } finally {
    await context.close();
  }
});

test("the contents never point into the hidden demo: its entries are hidden with JS off and show when the demo does", async () => {
  for (const js of [false, true]) {
    const { context, page } = await support.open(site.browser, site.base + CHAPTER, { js, width: 1280 });
    if (js) { await ready(page); }
    const intoHidden = await page.evaluate(() => [...document.querySelectorAll("nav.toc a[href^='#']")]
      .filter((a) => a.getClientRects().length > 0)
      .filter((a) => {
        const target = document.getElementById(decodeURIComponent(a.getAttribute("href").slice(1)));
        return !target || target.closest("[hidden]") !== null;
      })
      .map((a) => a.textContent.trim()));
    assert.deepEqual(intoHidden, [], `JS ${js ? "on" : "off"}: visible contents entries into hidden content`);
    const demoEntry = await page.evaluate(() => {
      const li = document.querySelector("nav.toc li[data-shown-with='live-demo-title']");
      return li && !li.hidden;
    });
    assert.equal(demoEntry, js, `JS ${js ? "on" : "off"}: the demo's entry shows exactly when the demo does`);
    await context.close();
  }
});

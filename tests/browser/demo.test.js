// The live demo on the real chapter's page (templates/demo.html, demo/page.js) in headless
// Chromium: drag the block to a far start (mouse, keyboard, and a finger on a touch screen),
// run BC and the selected round to their verdicts, with no console error, at desktop and
// phone width; with JS off the demo stays hidden and the poster shows. Also reports the
// demo's figures (time to the first interactive frame, compute time of one 300-step
// rollout of both policies) as test diagnostics and in target/demo-figures.json.
//
// Run after `cargo xtask render-chapter` (see page.test.js): node --test tests/browser/

"use strict";

const { test, before, after } = require("node:test");
const assert = require("node:assert/strict");
const fs = require("node:fs");
const path = require("node:path");
const support = require("./support");

const TARGET = path.join(support.REPO, "target");
const CHAPTER = "site/ch4.2-corrections/index.html";

let server;
let base;
let browser;

before(async () => {
  assert.ok(fs.existsSync(path.join(TARGET, CHAPTER)), `target/${CHAPTER} does not exist: run cargo xtask render-chapter`);
  ({ server, base } = await support.serveStatic(TARGET));
  browser = await support.launch();
});

after(async () => {
  if (browser) await browser.close();
  if (server) await new Promise((resolve) => server.close(resolve));
});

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
  return page.$$eval("#live-demo .demo-pane", (panes) =>
    panes.map((p) => ({ policy: p.dataset.policy, result: p.dataset.result, verdict: p.querySelector(".demo-verdict").textContent })),
  );
}

for (const width of [1100, 390]) {
  test(`JS on, width ${width}: drag to a far start, both policies run to a verdict, no console error`, async (t) => {
    const { context, page, problems } = await support.open(browser, base + CHAPTER, { width });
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
  const { context, page, problems } = await support.open(browser, base + CHAPTER, { width: 390, touch: true });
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

test("JS off: the demo stays hidden and the poster shows", async () => {
  const { context, page, problems } = await support.open(browser, base + CHAPTER, { js: false });
  try {
    assert.equal(await page.isVisible("#live-demo"), false);
    assert.equal(await page.isVisible("#the-task svg"), true);
    assert.deepEqual(problems, []);
  } finally {
    await context.close();
  }
});

test("figures: first interactive frame and one 300-step rollout of both policies", async (t) => {
  const { context, page, problems } = await support.open(browser, base + CHAPTER);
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

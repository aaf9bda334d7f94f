// Charts and tables on phones (390×844 and 375×667, touch) and a desktop (1280×800), in Chromium: the
// boxes of every label of every seed's chart, as laid out, cover no point, whisker or other
// label; the chart fits the screen, and no text on the page renders under 12 px; every
// seed's chart has the same y scale and its caption speaks of that seed; the per-seed table
// fits the screen. On the page fixture (three seeds, rendered into
// target/browser-fixture/site) and the real chapter (target/site). Screenshots go to
// target/browser-screenshots/.

"use strict";

const { test } = require("node:test");
const assert = require("node:assert/strict");
const fs = require("node:fs");
const path = require("node:path");
const support = require("./support");

const TARGET = path.join(support.REPO, "target");
const SHOTS = path.join(TARGET, "browser-screenshots");
fs.mkdirSync(SHOTS, { recursive: true });
const PAGES = {
  fixture: "browser-fixture/site/ch-page/index.html",
  chapter: "site/ch4.2-corrections/index.html",
};
const SCREENS = {
  phone: { width: 390, height: 844, touch: true },
  "small phone": { width: 375, height: 667, touch: true },
  desktop: { width: 1280, height: 800, touch: false },
};

const site = support.serveRendered(TARGET, Object.values(PAGES));

async function openAt(rel, screen, options = {}) {
  const opened = await support.open(site.browser, site.base + rel, { width: screen.width, touch: screen.touch, ...options });
  await opened.page.setViewportSize({ width: screen.width, height: screen.height });
  return opened;
}

/// What the shown chart of `root` (a locator of the element holding one chart) lays out:
/// the boxes of its labels and of its points' marks, in CSS pixels of the page, with the
/// size each label renders at.
function layout(root) {
  return root.evaluate((el) => {
    const svg = [...el.querySelectorAll("svg.chart")].find((s) => s.getClientRects().length > 0);
    if (!svg) { return null; }
    const box = (e) => { const r = e.getBoundingClientRect(); return { x0: r.left, y0: r.top, x1: r.right, y1: r.bottom }; };
    const scale = svg.getScreenCTM().a;
    const texts = [...svg.querySelectorAll("text")].filter((t) => t.textContent.trim()).map((t) => ({
      text: t.textContent.trim(),
      px: parseFloat(getComputedStyle(t).fontSize) * scale,
      ...box(t),
    }));
    const marks = [...svg.querySelectorAll("g.point circle, g.point line, g.legend circle")].map((m) => ({
      mark: `${m.tagName} of ${(m.closest("g.point") || m.parentElement).getAttribute("data-label") || "legend"}`,
      ...box(m),
    }));
    const ticks = [...svg.querySelectorAll("g.axis > text[text-anchor=end]")].map((t) => `${t.textContent}@${Math.round(t.getBoundingClientRect().top - svg.getBoundingClientRect().top)}`);
    const dotted = svg.querySelector('g.reference line[stroke-dasharray="2 3"]') !== null;
    const selected = svg.querySelector("g.point.selected circle");
    return { svg: box(svg), scale, texts, marks, ticks, dotted, selected: selected && box(selected), cls: svg.getAttribute("class") };
  });
}

/// Pairs of boxes that overlap by more than `slack` px each way.
function overlaps(a, b, slack = 0.5) {
  return Math.min(a.x1, b.x1) - Math.max(a.x0, b.x0) > slack && Math.min(a.y1, b.y1) - Math.max(a.y0, b.y0) > slack;
}

/// Every problem of a chart's layout: labels that cover each other or a mark, labels under
/// 12 px, a chart wider than the screen.
function problemsOf(chart, width, where) {
  const found = [];
  const { texts, marks } = chart;
  for (let i = 0; i < texts.length; i++) {
    if (texts[i].px < 11.95) { found.push(`${where}: "${texts[i].text}" renders at ${texts[i].px.toFixed(1)} px`); }
    for (let j = i + 1; j < texts.length; j++) {
      if (overlaps(texts[i], texts[j])) { found.push(`${where}: "${texts[i].text}" overlaps "${texts[j].text}"`); }
    }
    for (const m of marks) {
      if (overlaps(texts[i], m)) { found.push(`${where}: "${texts[i].text}" covers the ${m.mark}`); }
    }
  }
  if (chart.svg.x0 < 0 || chart.svg.x1 > width + 0.5) { found.push(`${where}: the chart spans ${chart.svg.x0}–${chart.svg.x1} px of a ${width} px screen`); }
  if (chart.selected && (chart.selected.x0 < chart.svg.x0 || chart.selected.x1 > Math.min(chart.svg.x1, width))) {
    found.push(`${where}: the selected point is clipped`);
  }
  return found;
}

for (const [pageName, rel] of Object.entries(PAGES)) {
  for (const [screenName, screen] of Object.entries(SCREENS)) {
    test(`${pageName}, ${screenName}: every seed's chart fits, its labels cover nothing, one scale, its own caption`, async () => {
      const { context, page, problems } = await openAt(rel, screen);
      const seeds = await page.locator(".seed-view").evaluateAll((vs) => vs.map((v) => v.getAttribute("data-seed")));
      if (seeds.length === 0) { await context.close(); return; }
      const found = [];
      const scales = new Set();
      for (const seed of seeds) {
        if (seeds.length > 1) { await page.locator(`.seed-picker input[value="${seed}"]`).check(); }
        const view = page.locator(`.seed-view[data-seed="${seed}"]`);
        assert.ok(await view.isVisible(), `seed ${seed}'s chart is shown`);
        const chart = await layout(view);
        assert.ok(chart, `seed ${seed}: a chart is laid out`);
        assert.ok(chart.texts.length > 10 && chart.marks.length >= 4 * 3, `seed ${seed}: its labels and marks are measured`);
        assert.match(chart.cls, screenName === "desktop" ? /chart-wide/ : /chart-narrow/, "the layout for the screen");
        found.push(...problemsOf(chart, screen.width, `${pageName} seed ${seed}`));
        scales.add(chart.ticks.join(" "));
        // The caption speaks of this seed, and of a dotted ceiling only where one is drawn.
        const captions = page.locator("figure.recovery figcaption .seed-caption:visible");
        assert.equal(await captions.count(), 1, "one seed's caption is shown");
        const caption = await captions.innerText();
        assert.match(caption, new RegExp(`seed ${seed}\\b`));
        assert.equal(/dotted line/.test(caption), chart.dotted, `seed ${seed}: the caption's dotted line (${caption}) and the chart's agree`);
        await view.screenshot({ path: path.join(SHOTS, `charts-${pageName}-${screenName}-seed${seed}.png`) });
      }
      assert.equal(scales.size, 1, `every seed's chart has the same y axis: ${[...scales].join(" | ")}`);
      // The small multiples: their words at 12 px or more, covering none of their marks.
      const smalls = page.locator("ul.small-multiples > li");
      for (let i = 0; i < await smalls.count(); i++) {
        const chart = await layout(smalls.nth(i));
        found.push(...problemsOf(chart, screen.width, `${pageName} small multiple ${i}`));
      }
      const smallTicks = await page.locator("ul.small-multiples svg").evaluateAll((svgs) => svgs.map((s) => [...s.querySelectorAll("text[text-anchor=end]")].map((t) => t.textContent).join(" ")));
      assert.equal(new Set(smallTicks).size, 1, `the small multiples share a scale: ${smallTicks.join(" | ")}`);
      assert.deepEqual(found, []);
      assert.deepEqual(problems, []);
      await context.close();
    });

    test(`${pageName}, ${screenName}: no text under 12 px, and nothing scrolls sideways`, async () => {
      for (const js of [true, false]) {
        const { context, page, problems } = await openAt(rel, screen, { js });
        const small = await support.smallTexts(page);
        assert.deepEqual(small, [], `js ${js}: text under 12 px`);
        const overflow = await page.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
        assert.ok(overflow <= 0, `js ${js}: the page scrolls sideways by ${overflow} px`);
        // The per-seed table and the chart fit: nothing inside them scrolls sideways.
        const scrolled = await page.evaluate(() => [...document.querySelectorAll(".table-scroll, .chart-fit, table.seeds")]
          .filter((e) => e.getClientRects().length > 0 && (e.scrollWidth > e.clientWidth + 1 || e.getBoundingClientRect().right > window.innerWidth + 0.5))
          .map((e) => `${e.className || e.tagName}: ${e.scrollWidth} px in ${e.clientWidth}`));
        assert.deepEqual(scrolled, [], `js ${js}: wider than the screen`);
        if (await page.locator("table.seeds").count()) {
          await page.locator("table.seeds").scrollIntoViewIfNeeded();
          await page.screenshot({ path: path.join(SHOTS, `charts-${pageName}-${screenName}-${js ? "js" : "nojs"}-table.png`) });
        }
        assert.deepEqual(problems, []);
        await context.close();
      }
    });
  }
}

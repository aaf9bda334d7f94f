// The chapter page in a real browser: Debian's Chromium, headless, driven by playwright-core
// (which never downloads a browser of its own).
//
// Run after rendering (`.ci/run` does all of it):
//   cargo xtask render-chapter                         # the real chapter -> target/site/
//   (a copy of tests/fixtures/page rendered into target/browser-fixture/site/)
//   npm ci --prefix tests/browser && node --test tests/browser/
//
// Pages are served from target/ by a static server on 127.0.0.1 (an ephemeral port).
// Full-page screenshots go to target/browser-screenshots/.

"use strict";

const { test } = require("node:test");
const assert = require("node:assert/strict");
const fs = require("node:fs");
const path = require("node:path");
const support = require("./support");

const TARGET = path.join(support.REPO, "target");
const SHOTS = path.join(TARGET, "browser-screenshots");
fs.mkdirSync(SHOTS, { recursive: true });

// The pages under test, relative to target/.
const FIXTURE = "browser-fixture/site/ch-page/index.html";
const CHAPTER = "site/ch4.2-corrections/index.html";

const site = support.serveRendered(TARGET, [FIXTURE, CHAPTER]);

/// Open `rel` (under target/) with JS on or off at `width`.
function open(rel, options) {
  return support.open(site.browser, site.base + rel, options);
}

async function shot(page, name) {
  const file = path.join(SHOTS, `${name}.png`);
  await page.screenshot({ path: file, fullPage: true });
  return file;
}

/// The plotted values and the readout of the seed view now shown.
async function shownChart(page) {
  const views = page.locator(".seed-view:visible");
  assert.equal(await views.count(), 1, "exactly one seed's chart is shown");
  const view = views.first();
  const box = await view.locator("svg.chart-intervals:visible").boundingBox();
  assert.ok(box && box.width > 200 && box.height > 100, `the chart is drawn (${JSON.stringify(box)})`);
  return {
    seed: await view.getAttribute("data-seed"),
    rates: await view.locator("svg.chart-intervals:visible g.point").evaluateAll(
      (gs) => gs.map((g) => g.getAttribute("data-rate"))),
    readout: (await view.locator(".readout").innerText()).trim(),
  };
}

test("JS on: picking another seed changes the plotted values and the readout", async () => {
  const { context, page, problems } = await open(FIXTURE);
  const picker = page.locator(".seed-picker");
  assert.ok(await picker.isVisible(), "the seed picker is shown with JS");
  const first = await shownChart(page);
  assert.equal(first.seed, "0");
  assert.match(first.readout, /^Seed 0\./);

  await page.locator('.seed-picker input[value="1"]').click();
  const second = await shownChart(page);
  assert.equal(second.seed, "1");
  assert.notDeepEqual(second.rates, first.rates, "seed 1 plots other values");
  assert.notEqual(second.readout, first.readout);
  assert.match(second.readout, /^Seed 1\./);

  // Keyboard: the picker is a radio group; the arrow key moves to the next seed.
  await page.locator('.seed-picker input[value="1"]').focus();
  await page.keyboard.press("ArrowRight");
  const third = await shownChart(page);
  assert.equal(third.seed, "2");
  assert.notDeepEqual(third.rates, second.rates);

  await page.locator('.seed-picker input[value="0"]').click();
  await shot(page, "fixture-js-desktop");
  assert.deepEqual(problems, []);
  await context.close();
});

test("JS on: an answer opens only after a prediction is committed, and the prediction is kept", async () => {
  const { context, page, problems } = await open(FIXTURE);
  const ex = page.locator("#ex1_predict");
  const answer = ex.locator("details.answer");
  assert.ok(await ex.locator("form.prediction").isVisible(), "the prediction form is shown with JS");
  assert.equal(await answer.isVisible(), false, "the answer waits for a prediction");

  await ex.locator("button[type=submit]").click();
  assert.match(await ex.locator(".committed").innerText(), /Write down a prediction first/);
  assert.equal(await answer.isVisible(), false);

  await ex.locator('input[value="recovers"]').check();
  await ex.locator("button[type=submit]").click();
  assert.ok(await answer.isVisible(), "the answer is there after committing");
  assert.ok(await answer.evaluate((d) => d.open), "and open");
  assert.match(await ex.locator(".committed").innerText(), /recovers\. It matches the measured data/);
  assert.match(await answer.innerText(), /The data says: RECOVERS/i);
  assert.ok(await ex.locator('input[value="worse"]').isDisabled(), "a committed prediction stays");
  assert.equal(await answer.locator("summary").innerText(), "The answer");

  await page.reload({ waitUntil: "load" });
  assert.ok(await page.locator("#ex1_predict details.answer").isVisible(), "kept across a reload");
  assert.ok(await page.locator('#ex1_predict input[value="recovers"]').isChecked());
  // The other exercise still waits.
  assert.equal(await page.locator("#ex2_investigate details.answer").isVisible(), false);
  assert.deepEqual(problems, []);
  await context.close();
});

test("JS off: poster, the default seed's chart, all numbers and the tables are there; no dead controls", async () => {
  const { context, page, problems } = await open(FIXTURE, { js: false });
  assert.equal(await page.locator(".seed-picker").isVisible(), false, "no seed picker without JS");
  const chart = await shownChart(page);
  assert.equal(chart.seed, "0");
  assert.equal(chart.rates.length, 5);
  assert.match(chart.readout, /BC succeeds on 10 of 200/);
  assert.ok(await page.locator("#the-task svg").isVisible(), "the poster");
  for (const selector of ["table.seeds", "table.wallclock", "pre.printout", "ul.provenance", "ul.small-multiples"]) {
    assert.ok(await page.locator(selector).isVisible(), `${selector} is shown`);
  }
  assert.equal(await page.locator("ul.small-multiples svg").count(), 3, "every seed's small multiple");
  assert.match(await page.locator("table.wallclock").innerText(), /not yet measured/);
  // Exercises: no form, but the answer is a working <details>.
  assert.equal(await page.locator("form.prediction:visible").count(), 0);
  const answer = page.locator("#ex1_predict details.answer");
  assert.ok(await answer.isVisible());
  await answer.locator("summary").click();
  assert.ok(await answer.evaluate((d) => d.open));
  await shot(page, "fixture-nojs-desktop");
  assert.deepEqual(problems, []);
  await context.close();
});

test("phone width: nothing is wider than the screen", async () => {
  for (const js of [true, false]) {
    const { context, page, problems } = await open(FIXTURE, { js, width: 375 });
    const overflow = await page.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
    assert.ok(overflow <= 0, `the page scrolls sideways by ${overflow}px (js ${js})`);
    await shot(page, `fixture-${js ? "js" : "nojs"}-phone`);
    assert.deepEqual(problems, []);
    await context.close();
  }
});

test("the real chapter loads clean with JS on and off", async () => {
  for (const js of [true, false]) {
    const { context, page, problems } = await open(CHAPTER, { js });
    assert.match(await page.locator("h1").innerText(), /Corrections: Human-in-the-Loop Data/);
    assert.ok(await page.locator("#see-it-work").isVisible());
    assert.ok(await page.locator("figure.panel").first().isVisible(), "code panels");
    if (await page.locator("#the-task svg").count()) {
      assert.ok(await page.locator("#the-task svg").isVisible(), "the poster");
    }
    const seeds = await page.locator(".seed-view").count();
    if (seeds > 0) {
      assert.equal((await shownChart(page)).seed, await page.locator("figure.recovery").getAttribute("data-default-seed"));
    }
    if (js && seeds > 1) {
      const before = await shownChart(page);
      await page.locator(".seed-picker input:not(:checked)").first().click();
      assert.notDeepEqual((await shownChart(page)).rates, before.rates);
    }
    await shot(page, `chapter-${js ? "js" : "nojs"}-desktop`);
    assert.deepEqual(problems, []);
    await context.close();
  }
});

test("the real course on one page: the chapter with its charts, no scripts, loads clean", async () => {
  const { context, page, problems } = await open("site/print.html", { width: 1280 });
  assert.equal(await page.locator("article.print-chapter").count(), 1);
  assert.match(await page.locator("article.print-chapter h1").innerText(), /Corrections: Human-in-the-Loop Data/);
  assert.ok(await page.locator("article.print-chapter svg.chart-intervals:visible").count() >= 1, "the default seed's chart");
  assert.equal(await page.locator("script").count(), 0);
  await page.emulateMedia({ media: "print" });
  await page.pdf({ path: path.join(SHOTS, "chapter-print.pdf"), format: "A4" });
  assert.deepEqual(problems, []);
  await context.close();
});

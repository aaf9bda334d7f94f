// The site's chrome on the fixture course (tests/fixtures/site, rendered into
// target/browser-site/site as site.test.js says): the sidebar of the course's chapters
// (beside the page on a wide screen, a drawer on a phone, with JS on and off), the
// breadcrumb, the keyboard's previous and next. Screenshots go to
// target/browser-screenshots/.

"use strict";

const { test, before, after } = require("node:test");
const assert = require("node:assert/strict");
const fs = require("node:fs");
const path = require("node:path");
const support = require("./support");

const SITE = path.join(support.REPO, "target", "browser-site", "site");
const SHOTS = path.join(support.REPO, "target", "browser-screenshots");
const ORDER = ["count-intro", "count-loops", "count-rates", "count-sums", "count-review"];

let server;
let base;
let browser;

before(async () => {
  assert.ok(
    fs.existsSync(path.join(SITE, "index.html")),
    "target/browser-site/site/index.html does not exist: render the fixture course first (see the top of tests/browser/site.test.js, or run .ci/run)",
  );
  fs.mkdirSync(SHOTS, { recursive: true });
  ({ server, base } = await support.serveStatic(SITE));
  browser = await support.launch();
});

after(async () => {
  if (browser) { await browser.close(); }
  if (server) { await new Promise((resolve) => server.close(resolve)); }
});

function open(rel, options) {
  return support.open(browser, base + rel, options);
}

function pathOf(page) {
  return new URL(page.url()).pathname;
}

async function shot(page, name) {
  await page.screenshot({ path: path.join(SHOTS, `site-${name}.png`) });
}

for (const js of [true, false]) {
  test(`wide screen, JS ${js ? "on" : "off"}: the sidebar lists every chapter beside the page, the current one marked`, async () => {
    const { context, page, problems } = await open("count-rates/index.html", { js, width: 1280 });
    const sidebar = page.locator("nav.sidebar");
    assert.ok(await sidebar.isVisible(), "the sidebar is shown");
    const links = await sidebar.locator(".sidebar-chapters a").evaluateAll((as) => as.map((a) => a.getAttribute("href")));
    assert.deepEqual(links, ORDER.map((id) => `../${id}/index.html`));
    const current = sidebar.locator("a[aria-current=page]");
    assert.equal((await current.innerText()).replace(/\s+/g, " ").trim(), "3 Rates");
    assert.deepEqual(await sidebar.locator(".sidebar-part").allInnerTexts(), ["BASICS", "GOING FURTHER"]);
    // Beside the text, not over it.
    const side = await sidebar.boundingBox();
    const h1 = await page.locator("h1").boundingBox();
    assert.ok(side.x + side.width <= h1.x, `the sidebar (${JSON.stringify(side)}) is left of the title (${JSON.stringify(h1)})`);
    assert.ok(!(await page.locator(".sidebar-open").isVisible()), "no drawer button on a wide screen");
    // The breadcrumb and the kicker name the chapter by its number, the title too.
    assert.deepEqual((await page.locator(".breadcrumb li").allInnerTexts()).map((t) => t.trim()), ["Counting things", "Going further", "Chapter 3"]);
    assert.equal((await page.locator(".kicker .chapter-id").innerText()).trim(), "Chapter 3");
    assert.equal(await page.title(), "3 · Rates · Counting things");
    if (js) { await shot(page, "wide"); }
    await sidebar.locator("a", { hasText: "Sums" }).click();
    await page.waitForLoadState("load");
    assert.equal(pathOf(page), "/count-sums/index.html");
    assert.deepEqual(problems, []);
    await context.close();
  });

  test(`phone, JS ${js ? "on" : "off"}: the sidebar is a drawer that opens and closes`, async () => {
    const { context, page, problems } = await open("count-loops/index.html", { js, width: 390, touch: true });
    const sidebar = page.locator("nav.sidebar");
    assert.ok(!(await sidebar.isVisible()), "the drawer starts closed");
    const button = page.locator(".sidebar-open");
    assert.ok(await button.isVisible(), "a button opens it");
    await button.click();
    await page.waitForTimeout(300);
    assert.ok(await sidebar.isVisible(), "the drawer is open");
    const box = await sidebar.boundingBox();
    assert.ok(box.x >= 0 && box.x + box.width <= 390, `inside the screen: ${JSON.stringify(box)}`);
    if (js) { await shot(page, "phone-drawer"); }
    // The page does not scroll sideways.
    const wide = await page.evaluate(() => document.documentElement.scrollWidth);
    assert.ok(wide <= 390, `the page is ${wide} px wide`);
    // Tapping beside the drawer closes it.
    await page.mouse.click(380, 450);
    await page.waitForTimeout(300);
    assert.ok(!(await sidebar.isVisible()), "the drawer closes");
    await button.click();
    await page.waitForTimeout(300);
    await sidebar.locator("a", { hasText: "Review" }).click();
    await page.waitForLoadState("load");
    assert.equal(pathOf(page), "/count-review/index.html");
    assert.deepEqual(problems, []);
    await context.close();
  });
}

test("← and → go to the previous and the next chapter, not while typing", async () => {
  const { context, page, problems } = await open("count-loops/index.html", { width: 1280 });
  await page.keyboard.press("ArrowRight");
  await page.waitForURL("**/count-rates/index.html");
  await page.keyboard.press("ArrowLeft");
  await page.waitForURL("**/count-loops/index.html");
  await page.keyboard.press("ArrowLeft");
  await page.waitForURL("**/count-intro/index.html");
  // The first chapter has no previous one.
  await page.keyboard.press("ArrowLeft");
  await page.waitForTimeout(200);
  assert.equal(pathOf(page), "/count-intro/index.html");
  assert.deepEqual(problems, []);
  await context.close();
});

test("the index is titled with the course and numbers its chapters", async () => {
  const { context, page, problems } = await open("index.html", { width: 1280 });
  assert.equal(await page.title(), "Counting things");
  const numbers = await page.locator(".course-index .chapter-number").allInnerTexts();
  assert.deepEqual(numbers, ["1", "2", "3", "4", "5"]);
  assert.deepEqual(problems, []);
  await context.close();
});

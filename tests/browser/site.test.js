// The course as a site in a real browser: Debian's Chromium, headless, driven by
// playwright-core. The five-chapter fixture course (tests/fixtures/site) is rendered into
// target/browser-site/site first (`.ci/run` does it):
//   cp -R tests/fixtures/site target/browser-site/tree
//   cargo xtask render-chapter --root target/browser-site/tree --out target/browser-site/site
//   node --test tests/browser/
//
// Pages are served from target/browser-site/site by a static server on 127.0.0.1.

"use strict";

const { test, before, after } = require("node:test");
const assert = require("node:assert/strict");
const fs = require("node:fs");
const path = require("node:path");
const support = require("./support");

const SITE = path.join(support.REPO, "target", "browser-site", "site");
const ORDER = ["count-intro", "count-loops", "count-rates", "count-sums", "count-review"];

let server;
let base;
let browser;

before(async () => {
  assert.ok(
    fs.existsSync(path.join(SITE, "index.html")),
    "target/browser-site/site/index.html does not exist: render the fixture course first (see the top of tests/browser/site.test.js, or run .ci/run)",
  );
  ({ server, base } = await support.serveStatic(SITE));
  browser = await support.launch();
});

after(async () => {
  if (browser) { await browser.close(); }
  if (server) { await new Promise((resolve) => server.close(resolve)); }
});

/// Open `rel` (under the site) with JS on or off.
function open(rel, options) {
  return support.open(browser, base + rel, options);
}

function pathOf(page) {
  return new URL(page.url()).pathname;
}

test("index → chapter → next → previous, and back to the index", async () => {
  const { context, page, problems } = await open("index.html");
  const links = await page.locator(".course-index a").evaluateAll((as) => as.map((a) => a.getAttribute("href")));
  assert.deepEqual(links, ORDER.map((id) => `${id}/index.html`), "the index lists every chapter in order");
  await page.locator(".course-index a", { hasText: "Counting with loops" }).click();
  await page.waitForLoadState("load");
  assert.equal(pathOf(page), "/count-loops/index.html");
  await page.locator(".course-nav-next").first().click();
  await page.waitForLoadState("load");
  assert.equal(pathOf(page), "/count-rates/index.html");
  assert.equal((await page.locator("h1").innerText()).trim(), "Rates");
  await page.locator(".course-nav-prev").first().click();
  await page.waitForLoadState("load");
  assert.equal(pathOf(page), "/count-loops/index.html");
  await page.locator(".course-nav-index").first().click();
  await page.waitForLoadState("load");
  assert.equal(pathOf(page), "/index.html");
  assert.deepEqual(problems, []);
  await context.close();
});

test("search finds a heading of another chapter and jumps there", async () => {
  const { context, page, problems } = await open("count-intro/index.html");
  const input = page.locator("form.search input[type=search]");
  assert.ok(await input.isVisible(), "a search box with JS");
  await input.fill("counts rates");
  const hit = page.locator(".search-results a", { hasText: "From counts to rates" });
  assert.equal(await hit.count(), 1, "the heading is found");
  await hit.click();
  await page.waitForLoadState("load");
  assert.equal(pathOf(page), "/count-rates/index.html");
  assert.equal(new URL(page.url()).hash, "#from-counts-to-rates");
  assert.ok(await page.locator("h2#from-counts-to-rates").isVisible());
  assert.deepEqual(problems, []);
  await context.close();
});

test("formulas are MathML and the image loads", async () => {
  const rates = await open("count-rates/index.html");
  const inline = rates.page.locator("article math").first();
  const box = await inline.boundingBox();
  assert.ok(box && box.width > 10 && box.height > 5, `the formula is laid out (${JSON.stringify(box)})`);
  assert.equal(await rates.page.locator("article math mfrac").count(), 1);
  assert.deepEqual(rates.problems, []);
  await rates.context.close();

  const intro = await open("count-intro/index.html");
  const width = await intro.page.locator("article img").evaluate((img) => img.complete ? img.naturalWidth : 0);
  assert.ok(width > 0, "the image from assets/ is loaded");
  assert.ok(await intro.page.locator("article pre code.language-python span").count() > 0, "the fenced Python block is highlighted");
  assert.deepEqual(intro.problems, []);
  await intro.context.close();
});

test("JS off: every page still reads, with its links and formulas, and no search box", async () => {
  for (const rel of ["index.html", ...ORDER.map((id) => `${id}/index.html`)]) {
    const { context, page, problems } = await open(rel, { js: false });
    assert.equal(await page.locator("form.search").count(), 0, `${rel}: no search box without JS`);
    if (rel === "index.html") {
      assert.equal(await page.locator(".course-index a").count(), ORDER.length);
    } else {
      assert.ok((await page.locator("h1").innerText()).trim().length > 0, `${rel}: a title`);
      assert.ok(await page.locator(".course-nav-index").first().isVisible(), `${rel}: the way back`);
      assert.ok((await page.locator("article.prose").innerText()).length > 20, `${rel}: the prose`);
    }
    if (rel.startsWith("count-rates")) {
      assert.ok(await page.locator("article math").count() >= 2, "formulas without JS");
    }
    assert.deepEqual(problems, [], rel);
    await context.close();
  }
});

test("the course on one page: linked from the index and the sidebar, every chapter in order, anchors that resolve, page breaks in print", async () => {
  const { context, page, problems } = await open("index.html", { width: 1280 });
  await page.locator(".print-link a").click();
  await page.waitForLoadState("load");
  assert.equal(pathOf(page), "/print.html");
  const ids = await page.locator("article.print-chapter").evaluateAll((as) => as.map((a) => a.id));
  assert.deepEqual(ids, ORDER, "every chapter, in the course's order");
  const titles = await page.locator("article.print-chapter > header h1").allInnerTexts();
  assert.equal(titles.length, ORDER.length);
  assert.ok(titles.includes("Rates"), `the chapters' titles: ${titles}`);
  // Each chapter's text, its formulas and its image, from the site's root.
  for (const id of ORDER) {
    assert.ok((await page.locator(`#${id} .prose`).innerText()).length > 20, `${id}'s text`);
  }
  assert.ok(await page.locator("#count-rates math").count() >= 2, "the formulas");
  const width = await page.locator("#count-intro img").evaluate((img) => img.complete ? img.naturalWidth : 0);
  assert.ok(width > 0, "the image from the chapter's assets/ loads");
  // Ids are unique, and every link within the page lands on an element of it.
  const dangling = await page.evaluate(() => {
    const seen = new Set();
    const twice = [...document.querySelectorAll("[id]")].map((e) => e.id).filter((id) => seen.has(id) || !seen.add(id));
    const missing = [...document.querySelectorAll("a[href^='#']")].map((a) => a.getAttribute("href").slice(1)).filter((id) => !document.getElementById(decodeURIComponent(id)));
    return { twice, missing };
  });
  assert.deepEqual(dangling, { twice: [], missing: [] });
  assert.equal(await page.locator("script").count(), 0, "a static page");
  // A link to another chapter's heading goes to it on this page.
  const link = page.locator("#count-intro .prose a[href^='#count-rates']").first();
  assert.equal(await link.getAttribute("href"), "#count-rates--from-counts-to-rates");
  await link.click();
  assert.equal(new URL(page.url()).hash, "#count-rates--from-counts-to-rates");
  // In print: no chrome, each chapter from a new page.
  await page.emulateMedia({ media: "print" });
  assert.equal(await page.locator(".topbar").isVisible(), false, "no bar in print");
  assert.equal(await page.locator("nav.toc").isVisible(), false, "no table of contents in print");
  const breaks = await page.locator("article.print-chapter").evaluateAll((as) => as.map((a) => getComputedStyle(a).breakBefore));
  assert.deepEqual(breaks, ["auto", ...ORDER.slice(1).map(() => "page")]);
  const pdf = await page.pdf({ format: "A4" });
  const pages = (pdf.toString("latin1").match(/\/Type\s*\/Page[^s]/g) || []).length;
  assert.ok(pages >= ORDER.length, `one page or more per chapter: ${pages}`);
  fs.mkdirSync(path.join(support.REPO, "target", "browser-screenshots"), { recursive: true });
  fs.writeFileSync(path.join(support.REPO, "target", "browser-screenshots", "site-print.pdf"), pdf);
  assert.deepEqual(problems, []);
  await context.close();

  // The sidebar of every chapter links it too.
  const chapter = await open("count-loops/index.html", { width: 1280 });
  await chapter.page.locator(".sidebar-print a").click();
  await chapter.page.waitForLoadState("load");
  assert.equal(pathOf(chapter.page), "/print.html");
  assert.deepEqual(chapter.problems, []);
  await chapter.context.close();
});

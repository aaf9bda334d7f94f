// What the browser tests share: Debian's Chromium, headless, launched by playwright-core
// (which never downloads a browser of its own), a static server on 127.0.0.1, and pages
// opened with every console error, page error, failed request and HTTP error collected.

"use strict";

const assert = require("node:assert/strict");
const fs = require("node:fs");
const http = require("node:http");
const path = require("node:path");
const { chromium } = require("playwright-core");

const REPO = path.resolve(__dirname, "..", "..");
const CHROMIUM = process.env.CHROMIUM || "/usr/bin/chromium";
// Without the background-networking flags Chromium keeps dialling out, which the machine's
// closed network refuses.
const ARGS = [
  "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
  "--disable-background-networking", "--disable-component-update", "--disable-sync",
];
const TYPES = {
  ".html": "text/html; charset=utf-8",
  ".css": "text/css; charset=utf-8",
  ".js": "text/javascript; charset=utf-8",
  ".svg": "image/svg+xml",
  ".png": "image/png",
};

/// Launch headless Chromium.
async function launch() {
  assert.ok(fs.existsSync(CHROMIUM), `${CHROMIUM} is missing: apt-get install -y chromium`);
  return chromium.launch({ executablePath: CHROMIUM, args: ARGS });
}

/// Serve the files under `root` on 127.0.0.1 (an ephemeral port): `{ server, base }`.
async function serveStatic(root) {
  const server = http.createServer((req, res) => {
    const url = new URL(req.url, "http://127.0.0.1");
    const file = path.normalize(path.join(root, decodeURIComponent(url.pathname)));
    if (!file.startsWith(root + path.sep) || !fs.existsSync(file) || !fs.statSync(file).isFile()) {
      res.writeHead(404, { "content-type": "text/plain" });
      res.end("not found");
      return;
    }
    res.writeHead(200, { "content-type": TYPES[path.extname(file)] || "application/octet-stream" });
    fs.createReadStream(file).pipe(res);
  });
  await new Promise((resolve) => server.listen(0, "127.0.0.1", resolve));
  return { server, base: `http://127.0.0.1:${server.address().port}/` };
}

/// For one test file: before its tests, check that each of `pages` (paths under `target`)
/// was rendered, serve `target` and launch Chromium; after them, stop both. The returned
/// object's `base` and `browser` are set once the tests run.
function serveRendered(target, pages) {
  const { before, after } = require("node:test");
  const site = { base: undefined, browser: undefined, server: undefined };
  before(async () => {
    for (const page of pages) {
      assert.ok(
        fs.existsSync(path.join(target, page)),
        `target/${page} does not exist: render it first (see the top of tests/browser/page.test.js, or run .ci/run)`,
      );
    }
    ({ server: site.server, base: site.base } = await serveStatic(target));
    site.browser = await launch();
  });
  after(async () => {
    if (site.browser) { await site.browser.close(); }
    if (site.server) { await new Promise((resolve) => site.server.close(resolve)); }
  });
  return site;
}

/// Open `url` with JS on or off at `width` (as a phone with a touch screen when `touch`),
/// in the `colorScheme` the reader's system prefers (`light` or `dark`);
/// collect every problem while it loads.
async function open(browser, url, { js = true, width = 1100, touch = false, colorScheme = "light" } = {}) {
  const context = await browser.newContext({
    javaScriptEnabled: js,
    colorScheme,
    viewport: { width, height: 900 },
    deviceScaleFactor: 1,
    hasTouch: touch,
    isMobile: touch,
  });
  const page = await context.newPage();
  const problems = [];
  page.on("console", (msg) => { if (msg.type() === "error") { problems.push(`console: ${msg.text()}`); } });
  page.on("pageerror", (err) => problems.push(`page error: ${err.message}`));
  page.on("requestfailed", (req) => problems.push(`request failed: ${req.url()}`));
  page.on("response", (res) => { if (res.status() >= 400) { problems.push(`HTTP ${res.status()}: ${res.url()}`); } });
  await page.goto(url, { waitUntil: "load" });
  return { context, page, problems };
}

/// Every text of `page` shown under 12 px (HTML text by its computed size; SVG text by its
/// size times the picture's scale), as "element: text at N px".
function smallTexts(page) {
  return page.evaluate(() => {
    const out = [];
    const walker = document.createTreeWalker(document.body, NodeFilter.SHOW_TEXT);
    for (let node = walker.nextNode(); node; node = walker.nextNode()) {
      const el = node.parentElement;
      if (!node.textContent.trim() || !el || el.closest("script, style, title, desc, [hidden]") || el.getClientRects().length === 0) { continue; }
      const style = getComputedStyle(el);
      if (style.visibility === "hidden" || el.closest(".skip-link, .search-label")) { continue; }
      const svg = el.closest("svg");
      const px = parseFloat(style.fontSize) * (svg && svg.getScreenCTM() ? svg.getScreenCTM().a : 1);
      if (px < 11.95) { out.push(`${el.tagName.toLowerCase()}.${el.getAttribute("class") || ""}: "${node.textContent.trim().slice(0, 30)}" at ${px.toFixed(2)} px`); }
    }
    return [...new Set(out)];
  });
}

module.exports = { REPO, launch, serveStatic, serveRendered, open, smallTexts };

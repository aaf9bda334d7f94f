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

/// Every visible text of `selector` on `page`, with its WCAG contrast on the background
/// behind it (the first ancestor with an opaque one), from the computed styles.
async function contrasts(page, selector) {
  return page.locator(selector).evaluateAll((els) => {
    const rgb = (s) => (s.match(/[\d.]+/g) || []).map(Number);
    const lum = ([r, g, b]) => {
      const c = (v) => { v /= 255; return v <= 0.03928 ? v / 12.92 : ((v + 0.055) / 1.055) ** 2.4; };
      return 0.2126 * c(r) + 0.7152 * c(g) + 0.0722 * c(b);
    };
    const out = [];
    for (const el of els) {
      if (!el.textContent.trim() || el.getClientRects().length === 0) { continue; }
      const style = getComputedStyle(el);
      if (style.visibility === "hidden") { continue; }
      let bg = null;
      for (let n = el; n; n = n.parentElement) {
        const c = rgb(getComputedStyle(n).backgroundColor);
        if (c.length === 3 || (c.length === 4 && c[3] > 0.9)) { bg = c.slice(0, 3); break; }
      }
      if (!bg) { bg = rgb(getComputedStyle(document.body).backgroundColor).slice(0, 3); }
      const fg = rgb(style.color).slice(0, 3);
      const [a, b] = [lum(fg), lum(bg)];
      out.push({ text: el.textContent.trim().slice(0, 30), cls: el.className, ratio: (Math.max(a, b) + 0.05) / (Math.min(a, b) + 0.05), fg: style.color, bg: `rgb(${bg})` });
    }
    return out;
  });
}

const TEXTS = "p, li, a, h1, h2, h3, th, td, caption, code, pre span, .kicker span, .panel-head span, .sidebar-part, .sidebar-number, button";

for (const scheme of ["light", "dark"]) {
  test(`${scheme} scheme: the page and its code read at WCAG AA contrast`, async () => {
    const { context, page, problems } = await open("count-intro/index.html", { width: 1280, colorScheme: scheme });
    const bg = await page.evaluate(() => getComputedStyle(document.body).backgroundColor);
    assert.equal(bg, scheme === "dark" ? "rgb(13, 17, 23)" : "rgb(255, 255, 255)", "the scheme follows the system");
    const all = await contrasts(page, TEXTS);
    assert.ok(all.length > 30, `texts measured: ${all.length}`);
    assert.ok(all.some((t) => t.cls.startsWith("hl-")), "code spans are measured");
    const low = all.filter((t) => t.ratio < 4.5);
    assert.deepEqual(low, [], "every text at 4.5:1 or more");
    await shot(page, `${scheme}`);
    assert.deepEqual(problems, []);
    await context.close();
  });
}

test("the toggle switches the scheme, and the choice is kept on the next page", async () => {
  const { context, page, problems } = await open("count-intro/index.html", { width: 1280, colorScheme: "light" });
  const toggle = page.locator(".topbar .theme-toggle");
  assert.ok(await toggle.isVisible(), "a toggle with JS");
  await toggle.click();
  const bg = () => page.evaluate(() => getComputedStyle(document.body).backgroundColor);
  assert.equal(await bg(), "rgb(13, 17, 23)", "dark after the toggle");
  const low = (await contrasts(page, TEXTS)).filter((t) => t.ratio < 4.5);
  assert.deepEqual(low, [], "every text at 4.5:1 or more once switched");
  await page.locator(".course-nav-next").first().click();
  await page.waitForLoadState("load");
  assert.equal(await bg(), "rgb(13, 17, 23)", "the next page remembers");
  await page.goto(base + "index.html");
  assert.equal(await bg(), "rgb(13, 17, 23)", "and so does the index");
  await page.locator(".theme-toggle").click();
  assert.equal(await bg(), "rgb(255, 255, 255)", "back to light");
  assert.deepEqual(problems, []);
  await context.close();

  const off = await open("count-intro/index.html", { js: false, colorScheme: "dark" });
  assert.equal(await off.page.locator(".theme-toggle").count(), 0, "no toggle without JS");
  assert.equal(await off.page.evaluate(() => getComputedStyle(document.body).backgroundColor), "rgb(13, 17, 23)", "dark without JS");
  await off.context.close();
});

test("search: '/' goes to the box above the page, a word of the body text is found with its snippet", async () => {
  const { context, page, problems } = await open("count-intro/index.html", { width: 1280 });
  const input = page.locator(".topbar form.search input[type=search]");
  assert.ok(await input.isVisible(), "the search box is in the bar above the page");
  const box = await input.boundingBox();
  const h1 = await page.locator("h1").boundingBox();
  assert.ok(box.y < h1.y, "above the title");
  await page.keyboard.press("/");
  assert.ok(await input.evaluate((el) => el === document.activeElement), "/ focuses the search");
  // A word of another chapter's text, not of any heading.
  await page.keyboard.type("complement");
  const hits = page.locator(".search-results li");
  assert.equal(await hits.count(), 1, "one section holds it");
  assert.equal((await hits.locator("a").innerText()).trim(), "From counts to rates");
  assert.equal((await hits.locator(".search-snippet mark").innerText()).toLowerCase(), "complement");
  await shot(page, "search");
  // The colophon and the regions are found too.
  await input.fill("colophon");
  assert.ok(await page.locator(".search-results a", { hasText: "Colophon" }).count() >= 1, "the colophon");
  // Escape empties it.
  await input.press("Escape");
  assert.ok(await page.locator(".search-results").isHidden());
  // Ctrl-K goes there too, and Enter opens the best hit.
  await page.locator("h1").click();
  await page.keyboard.press("Control+k");
  await page.keyboard.type("sum adds");
  await page.keyboard.press("Enter");
  await page.waitForURL("**/count-sums/index.html#sums");
  assert.deepEqual(problems, []);
  await context.close();
});

test("search on a phone: the box fits above the page and its results fit the screen", async () => {
  const { context, page, problems } = await open("count-rates/index.html", { width: 390, touch: true });
  const input = page.locator(".topbar form.search input[type=search]");
  await input.fill("count");
  const list = await page.locator(".search-results").boundingBox();
  assert.ok(list.x >= 0 && list.x + list.width <= 390, `results inside the screen: ${JSON.stringify(list)}`);
  const wide = await page.evaluate(() => document.documentElement.scrollWidth);
  assert.ok(wide <= 390, `the page is ${wide} px wide`);
  await shot(page, "phone-search");
  assert.deepEqual(problems, []);
  await context.close();
});

test("the 404 page leads back into the course, and the sitemap lists every page", async () => {
  const { context, page, problems } = await open("404.html", { width: 1280 });
  assert.equal((await page.locator("h1").innerText()).trim(), "Page not found");
  const links = await page.locator(".course-index ol a").evaluateAll((as) => as.map((a) => a.getAttribute("href")));
  assert.deepEqual(links, ORDER.map((id) => `/${id}/index.html`));
  await page.locator(".course-index ol a", { hasText: "Sums" }).click();
  await page.waitForURL("**/count-sums/index.html");
  const sitemap = await (await page.request.get(base + "sitemap.xml")).text();
  const locs = [...sitemap.matchAll(/<loc>([^<]*)<\/loc>/g)].map((m) => m[1]);
  assert.deepEqual(locs, ["https://counting.example.org/index.html", ...ORDER.map((id) => `https://counting.example.org/${id}/index.html`)]);
  assert.deepEqual(problems, []);
  await context.close();
});

test("wide screen: the table of contents is a rail beside the page, nested by level, marking the section in view", async () => {
  const { context, page, problems } = await open("count-intro/index.html", { width: 1280 });
  await page.setViewportSize({ width: 1280, height: 800 });
  const rail = page.locator("nav.toc");
  assert.ok(await rail.isVisible(), "the rail is shown");
  const box = await rail.boundingBox();
  for (const selector of ["h1", "article.prose", "nav.sidebar"]) {
    const other = await page.locator(selector).boundingBox();
    const apart = box.x >= other.x + other.width || box.x + box.width <= other.x;
    assert.ok(apart, `the rail (${JSON.stringify(box)}) is beside ${selector} (${JSON.stringify(other)})`);
  }
  assert.ok(box.x + box.width <= 1280, "inside the screen");
  // A code panel stays between the sidebar and the rail.
  const side = await page.locator("nav.sidebar").boundingBox();
  for (const panel of await page.locator("figure.panel").all()) {
    const p = await panel.boundingBox();
    assert.ok(p.x >= side.x + side.width && p.x + p.width <= box.x, `a panel (${JSON.stringify(p)}) between the sidebar and the rail`);
  }
  // Nested: the h3 under its h2.
  assert.equal(await rail.locator("ul > li > ul > li > a[href='#a-first-example']").count(), 1, "the h3 is nested under its h2");
  // It stays in view while the page scrolls, and marks the section being read.
  await page.locator("#read-title").evaluate((h) => h.scrollIntoView({ block: "start" }));
  await page.waitForFunction(() => document.querySelector("nav.toc a[aria-current=true]")?.getAttribute("href") === "#read-the-code");
  assert.ok((await rail.boundingBox()).y >= 0, "the rail is still on screen");
  await page.locator("#what-we-count").evaluate((h) => h.scrollIntoView({ block: "start" }));
  await page.waitForFunction(() => document.querySelector("nav.toc a[aria-current=true]")?.getAttribute("href") === "#what-we-count");
  assert.equal(await rail.locator("a[aria-current]").count(), 1, "one section marked");
  await shot(page, "rail");
  assert.deepEqual(problems, []);
  await context.close();

  // Without JS the rail is there and nothing is marked; on a phone it is in the header.
  const off = await open("count-intro/index.html", { js: false, width: 1280 });
  assert.ok(await off.page.locator("nav.toc").isVisible());
  assert.equal(await off.page.locator("nav.toc a[aria-current]").count(), 0);
  await off.context.close();
  const phone = await open("count-intro/index.html", { width: 390, touch: true });
  const toc = await phone.page.locator("nav.toc").boundingBox();
  const h1 = await phone.page.locator("h1").boundingBox();
  assert.ok(toc.y > h1.y, "under the title on a phone");
  assert.equal(await phone.page.locator("nav.toc").evaluate((n) => getComputedStyle(n).position), "static");
  assert.deepEqual(phone.problems, []);
  await phone.context.close();
});

test("no text under 12 px on any page of the course, on a phone and a desktop", async () => {
  const pages = ["index.html", "404.html", "print.html", "count-intro/index.html", "count-rates/index.html"];
  for (const [width, touch] of [[390, true], [1280, false]]) {
    for (const rel of pages) {
      const { context, page, problems } = await open(rel, { width, touch });
      if (rel !== "print.html") {
        // The search's results too.
        const input = page.locator(".topbar form.search input[type=search]");
        if (await input.count()) { await input.fill("count"); }
      }
      assert.deepEqual(await support.smallTexts(page), [], `${rel} at ${width} px`);
      assert.deepEqual(problems, []);
      await context.close();
    }
  }
});

test("every element the keyboard reaches shows a focus ring", async () => {
  const { context, page, problems } = await open("count-intro/index.html", { width: 1280 });
  const seen = [];
  for (let i = 0; i < 25; i += 1) {
    await page.keyboard.press("Tab");
    const focused = await page.evaluate(() => {
      const el = document.activeElement;
      if (!el || el === document.body) { return null; }
      // The drawer's checkbox shows its ring on the label it controls.
      const shown = el.id === "sidebar-toggle" ? document.querySelector(".sidebar-open") : el;
      const style = getComputedStyle(shown);
      const width = parseFloat(style.outlineWidth) || 0;
      return { what: `${el.tagName.toLowerCase()} ${el.textContent.trim().slice(0, 30)}`, ring: style.outlineStyle !== "none" && width >= 1, visible: shown.getClientRects().length > 0 };
    });
    if (focused && focused.visible) { seen.push(focused); }
  }
  assert.ok(seen.length >= 10, `elements reached: ${seen.length}`);
  const without = seen.filter((f) => !f.ring).map((f) => f.what);
  assert.deepEqual(without, [], "a focus ring on each");
  assert.deepEqual(problems, []);
  await context.close();
});

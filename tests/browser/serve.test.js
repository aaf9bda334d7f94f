// `cargo xtask serve` in a real browser: serve a copy of the fixture course, open a
// chapter, edit its prose, and the open page shows the edit without being touched.
//
// Needs the xtask binary (debug/xtask of cargo's target directory, `CARGO_TARGET_DIR` when
// it is set, built by `cargo test`; or set XTASK) and
// Debian's Chromium; `.ci/run` runs it after the workspace tests.

"use strict";

const { test, before, after } = require("node:test");
const assert = require("node:assert/strict");
const fs = require("node:fs");
const path = require("node:path");
const { spawn } = require("node:child_process");
const support = require("./support");

const REPO = support.REPO;
// Where cargo builds: CARGO_TARGET_DIR (relative to the repository, where .ci/run runs
// cargo) when it is set.
const CARGO_TARGET = process.env.CARGO_TARGET_DIR
  ? path.resolve(REPO, process.env.CARGO_TARGET_DIR)
  : path.join(REPO, "target");
const XTASK = process.env.XTASK || path.join(CARGO_TARGET, "debug", "xtask");
const TREE = path.join(REPO, "target", "browser-serve", "tree");

let server;
let base;
let browser;

before(async () => {
  assert.ok(fs.existsSync(XTASK), `${XTASK} is missing: run \`cargo build -p chapterkit\` (or set XTASK)`);
  fs.rmSync(path.dirname(TREE), { recursive: true, force: true });
  fs.mkdirSync(path.dirname(TREE), { recursive: true });
  fs.cpSync(path.join(REPO, "tests", "fixtures", "site"), TREE, { recursive: true });
  server = spawn(XTASK, ["serve", "--root", TREE, "--port", "0", "--out", path.join(TREE, "site")], {
    stdio: ["ignore", "pipe", "pipe"],
  });
  let stderr = "";
  server.stderr.on("data", (d) => { stderr += d; });
  base = await new Promise((resolve, reject) => {
    let out = "";
    const timer = setTimeout(() => reject(new Error(`serve did not start: ${out}${stderr}`)), 120000);
    server.stdout.on("data", (d) => {
      out += d;
      const m = out.match(/serving (http:\/\/127\.0\.0\.1:\d+\/)/);
      if (m) { clearTimeout(timer); resolve(m[1]); }
    });
    server.on("exit", (code) => reject(new Error(`serve exited with ${code}: ${out}${stderr}`)));
  });
  browser = await support.launch();
});

after(async () => {
  if (browser) { await browser.close(); }
  if (server) { server.kill(); }
});

test("serve: editing the prose updates the open page", async () => {
  const context = await browser.newContext();
  const page = await context.newPage();
  const problems = [];
  page.on("pageerror", (err) => problems.push(`page error: ${err.message}`));
  await page.goto(base + "count-loops/index.html", { waitUntil: "load" });
  assert.equal(await page.locator("h2#loops").count(), 1);
  const prose = path.join(TREE, "chapter", "02-loops", "prose", "chapter.md");
  const text = fs.readFileSync(prose, "utf8");
  fs.writeFileSync(prose, text.replace("## Loops", "## Loops, edited while served"));
  // The page reloads itself once the chapter is re-rendered.
  await page.waitForSelector("h2#loops-edited-while-served", { timeout: 60000 });
  assert.equal(new URL(page.url()).pathname, "/count-loops/index.html");
  // A broken link is shown on the page instead of stopping the server.
  fs.writeFileSync(prose, text.replace("@/count-intro#what-we-count", "@/count-intro#nowhere"));
  await page.waitForSelector("aside.serve-findings", { timeout: 60000 });
  assert.match(await page.locator("aside.serve-findings").innerText(), /link-broken/);
  assert.deepEqual(problems, []);
  await context.close();
});

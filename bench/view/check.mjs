// Opens DIR/index.html (`tmpd bench view DIR`) in headless Chromium (Debian's /usr/bin/chromium),
// times the load, clicks to the first failed step and checks what the page draws there; writes a
// screenshot.
//
//   cd bench/view && npm install && node check.mjs ../../docs/results/lifelong ../../docs/results-page.png
import { chromium } from "playwright-core";
import { statSync } from "node:fs";
import { resolve } from "node:path";

const dir = resolve(process.argv[2] ?? "../../docs/results/lifelong");
const shot = resolve(process.argv[3] ?? "results-page.png");
const page_file = `${dir}/index.html`;
const fail = (msg) => { console.error("FAIL: " + msg); process.exit(1); };

const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM ?? "/usr/bin/chromium",
  args: ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"],
});
const page = await browser.newPage({ viewport: { width: 1400, height: 1000 } });
const t0 = Date.now();
await page.goto("file://" + page_file, { waitUntil: "load" });
await page.waitForSelector("#scene .obstacle");
const load_ms = Date.now() - t0;

// The first trial is drawn: as many obstacles as its scene has.
const first = await page.evaluate(() => ({
  drawn: document.querySelectorAll("#scene .obstacle").length,
  want: DATA.scenes[+document.getElementById("trial").value].obstacles.length,
  failed: DATA.runs.reduce((n, r) => n + r.steps.filter((s) => s.failed).length, 0),
}));
if (first.drawn !== first.want) fail(`drew ${first.drawn} obstacles of ${first.want}`);

// The filter lists the failed steps; a click goes to the first.
await page.check("#onlyfailed");
const items = await page.locator("#failed li").count();
if (items !== first.failed) fail(`the filter lists ${items} failed steps of ${first.failed}`);
if (items === 0) fail("no failed step in this run to click to");
const item = page.locator("#failed li").first();
const target = await item.evaluate((li) => ({ trial: +li.dataset.trial, planner: li.dataset.planner, step: +li.dataset.step }));
await item.click();
const shown = await page.evaluate(() => ({
  trial: +document.getElementById("trial").value,
  planner: document.getElementById("planner").value,
  step: +document.getElementById("step").value,
  failed: document.getElementById("verdict").dataset.failed,
  verdict: document.getElementById("verdict").innerText,
  taut: document.querySelectorAll("#taut").length,
  history: document.querySelectorAll("#scene .history").length,
}));
if (shown.trial !== target.trial || shown.planner !== target.planner || shown.step !== target.step)
  fail(`clicked ${JSON.stringify(target)}, shows ${JSON.stringify(shown)}`);
if (shown.failed !== "true" || !/not reached|tangled|collides/.test(shown.verdict)) fail(`the verdict does not say why: ${shown.verdict}`);
if (shown.taut !== 1 || shown.history !== shown.step) fail(`drawn: taut ${shown.taut}, history ${shown.history} at step ${shown.step}`);
await page.screenshot({ path: shot });
await browser.close();
console.log(JSON.stringify({ page: page_file, size_mb: +(statSync(page_file).size / 1e6).toFixed(2), load_ms,
  failed_steps: items, clicked: target, verdict: shown.verdict.split("\n").slice(0, 3), screenshot: shot }, null, 1));

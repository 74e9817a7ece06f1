// Benchmark (not a test): how long a replay page takes to open in headless Chromium, by Chromium's own
// clock (the Navigation Timing entry and the page's "replay-ready" performance mark, both from the start of
// navigation). Usage: node tests/browser/bench-open.mjs PAGE.html [RUNS=5]
import { chromium } from "playwright-core";
import { pathToFileURL } from "node:url";
import { resolve } from "node:path";
import { statSync } from "node:fs";

const [file, runsArg] = process.argv.slice(2);
if (!file) {
  console.error("usage: node tests/browser/bench-open.mjs PAGE.html [RUNS=5]");
  process.exit(2);
}
const runs = Number(runsArg || 5);
const args = ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--disable-background-networking",
  "--disable-component-update", "--disable-sync", "--no-first-run"];
const browser = await chromium.launch({ executablePath: process.env.CHROMIUM || "/usr/bin/chromium", args });
const ctx = await browser.newContext({ viewport: { width: 900, height: 1000 }, offline: true });
const out = [];
for (let i = 0; i < runs; i++) {
  const page = await ctx.newPage();
  await page.goto(pathToFileURL(resolve(file)).href + "#t=6");
  await page.waitForFunction(() => document.body.dataset.ready === "1", null, { timeout: 30000 });
  await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
  out.push(await page.evaluate(() => {
    const nav = performance.getEntriesByType("navigation")[0];
    const ready = performance.getEntriesByName("replay-ready")[0];
    return { ready: ready.startTime, load: nav.loadEventEnd, dcl: nav.domContentLoadedEventEnd };
  }));
  await page.close();
}
await browser.close();
const med = (k) => out.map((o) => o[k]).sort((a, b) => a - b)[Math.floor(out.length / 2)];
console.log(`${file}: ${statSync(file).size} bytes; ${runs} opens; median ms from navigation start: ` +
  `DOMContentLoaded ${med("dcl").toFixed(0)}, page ready (scene and plots built, first frame drawn) ${med("ready").toFixed(0)}, load event ${med("load").toFixed(0)}`);
console.log("each open (ready ms): " + out.map((o) => o.ready.toFixed(0)).join(", "));

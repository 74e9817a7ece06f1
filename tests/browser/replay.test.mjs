// Headless-Chromium tests of the replay page and of the figure, run by `node --test tests/browser` (test.sh).
// Debian's chromium (scripts/setup installs it) is driven by playwright-core; nothing is downloaded.
//
// The page under test is made here: `optimizer simulate --params docs/experiment/best.json --engine tree
// --replay ... --csv ...` (the OPTIMIZER and FMU environment variables name the binary and the FMU; test.sh
// sets them). The CSV is the simulation's own record of every 1 ms step, the page's golden reference.
import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import { execFileSync } from "node:child_process";
import { mkdtempSync, readFileSync, statSync, rmSync } from "node:fs";
import { tmpdir } from "node:os";
import { join, resolve, dirname } from "node:path";
import { fileURLToPath, pathToFileURL } from "node:url";
import { chromium } from "playwright-core";

const ROOT = resolve(dirname(fileURLToPath(import.meta.url)), "../..");
const OPTIMIZER = process.env.OPTIMIZER || join(ROOT, "target/debug/optimizer");
const FMU = process.env.FMU || join(ROOT, "target/fmu/cpg.fmu");
import { CHROMIUM, CHROMIUM_ARGS } from "./chromium.mjs";

let dir, page_url, stdout, csvRows, browser, context;
const requests = [];

before(async () => {
  dir = mkdtempSync(join(tmpdir(), "gaitfmu-replay-"));
  const html = join(dir, "best.html");
  stdout = execFileSync(OPTIMIZER, [
    "simulate", "--fmu", FMU, "--params", join(ROOT, "docs/experiment/best.json"), "--engine", "tree",
    "--replay", html, "--csv", join(dir, "best.csv"),
  ], { encoding: "utf8", stdio: ["ignore", "pipe", "pipe"] });
  const lines = readFileSync(join(dir, "best.csv"), "utf8").trim().split("\n").filter((l) => !l.startsWith("#"));
  const head = lines[0].split(",");
  csvRows = lines.slice(1).map((l) => Object.fromEntries(l.split(",").map((v, i) => [head[i], +v])));
  page_url = pathToFileURL(html).href;
  // playwright's own user-data dir is fresh per launch.
  browser = await chromium.launch({ executablePath: CHROMIUM, args: CHROMIUM_ARGS, headless: true });
  context = await browser.newContext({ viewport: { width: 900, height: 1000 }, offline: true });
  // Every request the pages make: anything but file:, data: or blob: would be a request to a host.
  context.on("request", (r) => requests.push(r.url()));
});

after(async () => {
  await browser?.close();
  if (dir) rmSync(dir, { recursive: true, force: true });
});

async function open(hash) {
  const page = await context.newPage();
  const errors = [];
  page.on("console", (m) => { if (m.type() === "error") errors.push(m.text()); });
  page.on("pageerror", (e) => errors.push(String(e)));
  await page.goto(page_url + hash);
  await page.waitForFunction(() => document.body.dataset.ready === "1", null, { timeout: 20000 });
  // Two animation frames so the WebGL canvas has been drawn.
  await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
  return { page, errors };
}

// Mean and variance of the grey levels of a PNG, decoded by the browser itself in a blank page.
async function pixelStats(png) {
  const p = await context.newPage();
  const r = await p.evaluate(async (b64) => {
    const img = new Image();
    img.src = "data:image/png;base64," + b64;
    await img.decode();
    const c = document.createElement("canvas");
    c.width = img.width;
    c.height = img.height;
    const g = c.getContext("2d");
    g.drawImage(img, 0, 0);
    const d = g.getImageData(0, 0, c.width, c.height).data;
    let s = 0, s2 = 0;
    const n = d.length / 4;
    for (let i = 0; i < d.length; i += 4) {
      const v = 0.299 * d[i] + 0.587 * d[i + 1] + 0.114 * d[i + 2];
      s += v; s2 += v * v;
    }
    return { mean: s / n, variance: s2 / n - (s / n) ** 2, n };
  }, png.toString("base64"));
  await p.close();
  return r;
}

function duty(name) {
  const m = /duty factor \(paw contact\) FL ([\d.]+)\s+FR ([\d.]+)\s+HL ([\d.]+)\s+HR ([\d.]+)/.exec(stdout);
  assert.ok(m, "simulate printed no duty factors:\n" + stdout);
  return m.slice(1).map(Number);
}

test("the page is small enough and opens from file:// with no console error and no request to a host", async () => {
  const size = statSync(new URL(page_url)).size;
  assert.ok(size < 3e6, `page is ${size} bytes`);
  const { page, errors } = await open("#t=6");
  assert.deepEqual(errors, []);
  const info = await page.evaluate(() => ({ frames: gaitReplay.frames, duration: gaitReplay.duration, three: gaitReplay.three }));
  assert.equal(info.frames, 1200); // 12 s at 10 ms
  assert.ok(Math.abs(info.duration - 11.99) < 1e-4, String(info.duration));
  assert.equal(info.three, "187");
  await page.close();
  const remote = requests.filter((u) => !/^(file|data|blob):/.test(u));
  assert.deepEqual(remote, [], "requests to hosts");
});

test("the 3D view is drawn, and the robot moves in the direction of travel between #t=0 and #t=6", async () => {
  const a = await open("#t=0");
  const b = await open("#t=6");
  const view = async (p) => p.locator("#view canvas").screenshot();
  const [s0, s6] = [await view(a.page), await view(b.page)];
  const blank = await context.newPage();
  await blank.setViewportSize({ width: 860, height: 420 });
  await blank.setContent("<body style='margin:0;background:#eef1f5'></body>");
  const sBlank = await pixelStats(await blank.screenshot());
  await blank.close();
  const st0 = await pixelStats(s0), st6 = await pixelStats(s6);
  // Blank: variance 0; the scene (ground, grid, labels, robot) is far above it.
  assert.ok(sBlank.variance < 1, JSON.stringify(sBlank));
  assert.ok(st0.variance > 50 && st6.variance > 50, JSON.stringify([st0, st6]));
  assert.ok(!s0.equals(s6), "screenshots at t=0 and t=6 are identical");
  // The trunk's projection on screen: the default camera looks from the robot's right, so walking +x is
  // moving right on the screen.
  const p0 = await a.page.evaluate(() => gaitReplay.trunkScreen());
  const p6 = await b.page.evaluate(() => gaitReplay.trunkScreen());
  const f6 = await b.page.evaluate(() => gaitReplay.frameAt(6));
  assert.ok(f6.trunk[0] > 0.3, "the gait walks forward: " + f6.trunk[0]);
  assert.ok(p6[0] - p0[0] > 50, `trunk on screen ${p0} -> ${p6}`);
  assert.deepEqual([...a.errors, ...b.errors], []);
  await a.page.close();
  await b.page.close();
});

test("#t=6 opens paused at 6 s", async () => {
  const { page } = await open("#t=6");
  const r1 = await page.evaluate(() => [document.body.dataset.frame, document.getElementById("readout").textContent, document.getElementById("play").textContent]);
  await page.waitForTimeout(300);
  const r2 = await page.evaluate(() => document.body.dataset.frame);
  assert.equal(r1[0], "600");
  assert.match(r1[1], /^t = 6\.00 s/);
  assert.equal(r1[2], "Play");
  assert.equal(r2, "600", "the page kept playing");
  await page.close();
});

test("the gait diagram has four rows whose stance shares match the measured duty factors within 0.02", async () => {
  const { page } = await open("#t=0");
  const rows = await page.evaluate(() =>
    [...document.querySelectorAll("#gait-diagram g.gait-row")].map((g) => {
      const x0 = +g.dataset.x0, x1 = +g.dataset.x1;
      const w = [...g.querySelectorAll("rect.stance.measured")].reduce((s, r) => s + r.width.baseVal.value, 0);
      return { leg: g.dataset.leg, share: w / (x1 - x0) };
    }));
  assert.deepEqual(rows.map((r) => r.leg), ["FL", "FR", "HL", "HR"]);
  const d = duty();
  rows.forEach((r, i) => assert.ok(Math.abs(r.share - d[i]) <= 0.02, `${r.leg}: diagram ${r.share} vs duty ${d[i]}`));
  // And the CPG's commanded stance rows are there, with its duty factor 0.75.
  const cmd = await page.evaluate(() => [...document.querySelectorAll("#gait-diagram g.gait-cmd-row")].map((g) =>
    [...g.querySelectorAll("rect")].reduce((s, r) => s + r.width.baseVal.value, 0) / (+g.dataset.x1 - +g.dataset.x0)));
  assert.equal(cmd.length, 4);
  cmd.forEach((c, i) => assert.ok(Math.abs(c - 0.75) < 0.03, `commanded stance share ${i}: ${c}`));
  await page.close();
});

test("golden data: the page's trunk pose at t = 6 s equals the simulation's own within 1e-6", async () => {
  const { page } = await open("#t=6");
  const f = await page.evaluate(() => gaitReplay.frameAt(6));
  const row = csvRows.find((r) => Math.abs(r.time - 6) < 1e-9);
  assert.ok(row, "no CSV row at 6 s");
  assert.ok(Math.abs(f.time - 6) < 1e-6);
  const rad = Math.PI / 180;
  const want = [row.trunk_x, row.trunk_y, row.trunk_z, row.roll * rad, row.pitch * rad, row.yaw * rad];
  // The CSV has positions in m with 6 decimals (rounding <= 5e-7 m) and angles in deg with 4 (<= 8.7e-7 rad);
  // the page float32 (<= 6e-8 here).
  f.trunk.forEach((v, i) => assert.ok(Math.abs(v - want[i]) < 1e-6, `trunk[${i}] ${v} vs ${want[i]}`));
  // The trunk link's pose (from Plant::link_poses) is the same trunk position.
  for (let i = 0; i < 3; i++) assert.ok(Math.abs(f.trunkLink[i] - want[i]) < 1e-6, `link ${i}`);
  await page.close();
});

test("the figure (docs/experiment/fitness.svg): two panels, linear axes, the best curve spans >= 1/3 of its panel", async () => {
  const page = await context.newPage();
  const errors = [];
  page.on("pageerror", (e) => errors.push(String(e)));
  await page.goto(pathToFileURL(join(ROOT, "docs/experiment/fitness.svg")).href);
  const panels = await page.evaluate(() => [...document.querySelectorAll("g.panel")].map((g) => {
    const box = (e) => { const b = e.getBBox(); return { y: b.y, height: b.height }; };
    const area = box(g.querySelector("rect.plot-area"));
    const best = box(g.querySelector("path.best"));
    const ticks = [...g.querySelectorAll("g.y-tick")].map((t) => ({ v: +t.dataset.value, y: +t.dataset.y }));
    const xt = [...g.querySelectorAll("g.x-tick")].map((t) => +t.dataset.value);
    return { method: g.dataset.method, area, best, ticks, xt, scale: g.dataset.yScale };
  }));
  assert.deepEqual(panels.map((p) => p.method).sort(), ["repair", "tournament"]);
  for (const p of panels) {
    assert.equal(p.scale, "linear");
    assert.ok(p.ticks.length >= 3, JSON.stringify(p.ticks));
    // Linear: equal value steps are equal pixel steps.
    const dv = p.ticks[1].v - p.ticks[0].v, dy = p.ticks[1].y - p.ticks[0].y;
    for (let i = 2; i < p.ticks.length; i++) {
      assert.ok(Math.abs((p.ticks[i].v - p.ticks[i - 1].v) - dv) < 1e-9 * Math.abs(dv) + 1e-12);
      assert.ok(Math.abs((p.ticks[i].y - p.ticks[i - 1].y) - dy) < 0.01);
    }
    assert.ok(p.xt.every((v) => Number.isInteger(v)), "integer generation ticks");
    assert.ok(p.best.height >= p.area.height / 3, `${p.method}: best curve ${p.best.height} of ${p.area.height}`);
  }
  assert.deepEqual(errors, []);
  await page.close();
});

test("the results page docs/experiment/index.html: tables, the figure and each method's replay", async () => {
  const page = await context.newPage();
  const errors = [];
  page.on("console", (m) => { if (m.type() === "error") errors.push(m.text()); });
  page.on("pageerror", (e) => errors.push(String(e)));
  await page.goto(pathToFileURL(join(ROOT, "docs/experiment/index.html")).href);
  const r = await page.evaluate(() => ({
    tables: document.querySelectorAll("table").length,
    panels: document.querySelectorAll("svg g.panel").length,
    frames: [...document.querySelectorAll("iframe")].map((f) => f.getAttribute("src")),
  }));
  assert.ok(r.tables >= 3, JSON.stringify(r));
  assert.equal(r.panels, 2);
  assert.deepEqual(r.frames.sort(), ["best-repair.html", "best-tournament.html"]);
  assert.deepEqual(errors, []);
  await page.close();
});

// Headless-Chromium test of the replay page of a commanded gait (issue 21): the active gait over time above
// the gait diagram, the transition moment, and the curved path in the top view. The page is made here by
// `optimizer simulate --drive 0.2:0.8@5 --turn 1 --duration 8 --replay ...` on the tree engine: the crawl
// turns left for 5 s, then the drive's threshold switches it to a trot.
import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import { execFileSync } from "node:child_process";
import { mkdtempSync, rmSync } from "node:fs";
import { tmpdir } from "node:os";
import { join, resolve, dirname } from "node:path";
import { fileURLToPath, pathToFileURL } from "node:url";
import { chromium } from "playwright-core";
import { CHROMIUM, CHROMIUM_ARGS } from "./chromium.mjs";

const ROOT = resolve(dirname(fileURLToPath(import.meta.url)), "../..");
const OPTIMIZER = process.env.OPTIMIZER || join(ROOT, "target/debug/optimizer");
const FMU = process.env.FMU || join(ROOT, "target/fmu/cpg.fmu");

let dir, pageUrl, browser;

before(async () => {
  dir = mkdtempSync(join(tmpdir(), "gaitfmu-gaits-"));
  const html = join(dir, "turn.html");
  execFileSync(OPTIMIZER, [
    "simulate", "--fmu", FMU, "--engine", "tree", "--duration", "8",
    "--drive", "0.2:0.8@5", "--turn", "1", "--replay", html,
  ], { stdio: ["ignore", "pipe", "pipe"] });
  pageUrl = pathToFileURL(html).href;
  browser = await chromium.launch({ executablePath: CHROMIUM, args: CHROMIUM_ARGS, headless: true });
});

after(async () => {
  await browser?.close();
  if (dir) rmSync(dir, { recursive: true, force: true });
});

test("the active gait, its transition and the curved path are drawn", async () => {
  const context = await browser.newContext({ viewport: { width: 900, height: 1000 }, offline: true });
  const page = await context.newPage();
  const errors = [];
  page.on("console", (m) => { if (m.type() === "error") errors.push(m.text()); });
  page.on("pageerror", (e) => errors.push(String(e)));
  await page.goto(pageUrl);
  await page.waitForFunction(() => document.body.dataset.ready === "1", null, { timeout: 20000 });
  const got = await page.evaluate(() => {
    const timeline = document.getElementById("gait-timeline");
    const diagram = document.getElementById("gait-diagram");
    const segs = [...timeline.querySelectorAll(".gait-seg")].map((g) => ({
      gait: g.dataset.gait, start: +g.dataset.start, end: +g.dataset.end,
      width: +g.querySelector("rect").getAttribute("width"),
    }));
    const marks = [...document.querySelectorAll(".gait-transition")].map((l) => ({
      time: +l.dataset.time, inDiagram: diagram.contains(l), x: +l.getAttribute("x1"),
    }));
    // The CoM path of the top view, as drawn (screen y is down).
    const d = document.querySelector("#top-view path").getAttribute("d");
    const pts = d.split(/[ML]/).filter((s) => s).map((s) => s.trim().split(" ").map(Number));
    return {
      above: !!(timeline.compareDocumentPosition(diagram) & Node.DOCUMENT_POSITION_FOLLOWING),
      segs, marks, pts,
    };
  });
  assert.deepEqual(errors, []);
  assert.ok(got.above, "the active-gait row is above the gait diagram");
  assert.deepEqual(got.segs.map((s) => s.gait), ["walk", "trot"]);
  assert.ok(Math.abs(got.segs[1].start - 5) < 0.01, JSON.stringify(got.segs));
  assert.ok(got.segs.every((s) => s.width > 50), JSON.stringify(got.segs));
  // One transition, marked in the active-gait row and through the diagram, at the same x.
  assert.equal(got.marks.length, 2, JSON.stringify(got.marks));
  assert.deepEqual(got.marks.map((m) => m.inDiagram), [false, true]);
  assert.ok(got.marks.every((m) => Math.abs(m.time - 5) < 0.01 && Math.abs(m.x - got.marks[0].x) < 1e-6));
  // The path turns left: the direction of travel over the last two seconds of the walk (3-5 s) is turned
  // from that of its first two (0-2 s, about one stride each) by more than 10 degrees, counterclockwise seen
  // from above (clockwise on the screen, whose y points down).
  const at = (t) => got.pts[Math.round(t * 100)];
  const dir = (a, b) => Math.atan2(-(at(b)[1] - at(a)[1]), at(b)[0] - at(a)[0]);
  const turned = ((dir(3, 5) - dir(0, 2)) * 180) / Math.PI;
  assert.ok(turned > 10, `turned ${turned.toFixed(1)} deg`);
  await context.close();
});

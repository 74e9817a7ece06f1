// The replay page: the recorded frames of one co-simulation (embedded as JSON + base64 float32 arrays by
// gaitopt/src/report/replay.rs) shown as a 3D view (three.js), a gait diagram and time plots, all on one
// time cursor. No network: three.js is inlined before this script as the global GAITFMU_THREE.
"use strict";
(function () {
  const T = window.GAITFMU_THREE;
  const D = JSON.parse(document.getElementById("replay-data").textContent);
  const LEGS = ["FL", "FR", "HL", "HR"];
  const DEG = 180 / Math.PI;

  // ---- data --------------------------------------------------------------------------------------------
  function f32(b64) {
    const bin = atob(b64);
    const bytes = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
    return new Float32Array(bytes.buffer);
  }
  function u8(b64) {
    const bin = atob(b64);
    const out = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) out[i] = bin.charCodeAt(i);
    return out;
  }
  const F = D.frames;
  const n = F.count;
  const nl = D.links.length;
  const time = f32(F.time);
  const poses = f32(F.link_poses); // n * nl * 7: x y z qx qy qz qw
  const targets = f32(F.targets); // n * 8: hip FL..HR, knee FL..HR (rad)
  const angles = f32(F.angles); // n * 8
  const contact = u8(F.contact); // n * 4
  const stance = F.stance ? u8(F.stance) : null; // n * 4, the CPG's commanded stance
  const trunk = f32(F.trunk); // n * 6: x y z roll pitch yaw
  const com = f32(F.com); // n * 3
  const paws = f32(F.paws); // n * 12
  const dtFrame = n > 1 ? time[1] - time[0] : 0.01;
  const tEnd = n > 0 ? time[n - 1] : 0;
  function frameIndex(t) {
    if (!(t >= 0)) return 0;
    return Math.max(0, Math.min(n - 1, Math.round(t / dtFrame)));
  }

  // ---- header --------------------------------------------------------------------------------------------
  const H = D.header;
  document.getElementById("title").textContent = H.title;
  document.getElementById("subtitle").textContent = H.subtitle;
  function fillTable(id, rows) {
    const tb = document.getElementById(id);
    for (const [k, v] of rows) {
      const tr = document.createElement("tr");
      const a = document.createElement("th");
      a.textContent = k;
      const b = document.createElement("td");
      b.textContent = v;
      tr.append(a, b);
      tb.append(tr);
    }
  }
  fillTable("params", H.parameters.map((p) => [p.name + (p.unit ? " (" + p.unit + ")" : ""), p.value.toFixed(4)]));
  const M = H.metrics;
  fillTable("metrics", [
    ["fitness", M.fitness.toFixed(4)],
    ["velocity", M.velocity.toFixed(4) + " m/s"],
    ["vibration", M.vibration.toFixed(4) + " g"],
    ["WSM mean / min", M.wsm_mean.toFixed(1) + " / " + M.wsm_min.toFixed(1) + " mm"],
    ["static margin mean / min", M.static_margin_mean.toFixed(1) + " / " + M.static_margin_min.toFixed(1) + " mm"],
    ["duty factor FL FR HL HR", M.duty_factor.map((d) => d.toFixed(3)).join("  ")],
    ["fall", M.fall ? "yes, at " + M.fall.time.toFixed(2) + " s (" + M.fall.reason + ")" : "no"],
  ]);

  // ---- 3D view -------------------------------------------------------------------------------------------
  const view = document.getElementById("view");
  const renderer = new T.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(Math.min(window.devicePixelRatio || 1, 2));
  view.append(renderer.domElement);
  const scene = new T.Scene();
  scene.background = new T.Color(0xeef1f5);
  const camera = new T.PerspectiveCamera(40, 1, 0.01, 50);
  camera.up.set(0, 0, 1);
  scene.add(new T.HemisphereLight(0xffffff, 0x8090a0, 1.6));
  const sun = new T.DirectionalLight(0xffffff, 1.4);
  sun.position.set(1, -2, 3);
  scene.add(sun);

  // Ground: a plane with a 0.1 m grid (1 m lines darker) and distance marks along the direction of travel.
  const xs = [];
  for (let i = 0; i < n; i++) xs.push(trunk[6 * i]);
  const xMin = Math.floor(Math.min(0, ...xs) - 0.5), xMax = Math.ceil(Math.max(0, ...xs) + 0.5);
  const ground = new T.Mesh(new T.PlaneGeometry(xMax - xMin, 2), new T.MeshStandardMaterial({ color: 0xdde3ea }));
  ground.position.set((xMin + xMax) / 2, 0, -0.0005);
  scene.add(ground);
  function gridLines(step, color, z) {
    const pts = [];
    for (let x = xMin; x <= xMax + 1e-9; x += step) pts.push(x, -1, z, x, 1, z);
    for (let y = -1; y <= 1 + 1e-9; y += step) pts.push(xMin, y, z, xMax, y, z);
    const g = new T.BufferGeometry();
    g.setAttribute("position", new T.Float32BufferAttribute(pts, 3));
    const mat = new T.LineBasicMaterial({ color });
    const lines = new T.Group();
    for (let i = 0; i < pts.length; i += 6) {
      const s = new T.BufferGeometry();
      s.setAttribute("position", new T.Float32BufferAttribute(pts.slice(i, i + 6), 3));
      lines.add(new T.Line(s, mat));
    }
    return lines;
  }
  scene.add(gridLines(0.1, 0xc3cbd5, 0.0));
  scene.add(gridLines(1.0, 0x8894a3, 0.0002));
  function label(text, x, y) {
    const c = document.createElement("canvas");
    c.width = 128;
    c.height = 48;
    const g = c.getContext("2d");
    g.fillStyle = "#334";
    g.font = "bold 30px sans-serif";
    g.textAlign = "center";
    g.fillText(text, 64, 34);
    const s = new T.Sprite(new T.SpriteMaterial({ map: new T.CanvasTexture(c), depthTest: false }));
    s.scale.set(0.12, 0.045, 1);
    s.position.set(x, y, 0.005);
    scene.add(s);
  }
  for (let x = xMin; x <= xMax + 1e-9; x += 0.25) {
    const r = Math.round(x * 100) / 100;
    label(r + " m", r, -0.14);
  }

  // The robot: one group per URDF link, posed from the recorded link poses; geometry from the URDF.
  const matBody = new T.MeshStandardMaterial({ color: 0xb8bec8, metalness: 0.1, roughness: 0.6 });
  const matLeg = new T.MeshStandardMaterial({ color: 0x59616e, roughness: 0.5 });
  const matPaw = new T.MeshStandardMaterial({ color: 0x2a2f38, roughness: 0.4 });
  const linkGroups = D.links.map((l) => {
    const g = new T.Group();
    g.name = l.name;
    for (const s of l.shapes) {
      let mesh;
      if (s.type === "box") mesh = new T.Mesh(new T.BoxGeometry(s.size[0], s.size[1], s.size[2]), matBody);
      else if (s.type === "sphere") mesh = new T.Mesh(new T.SphereGeometry(s.radius, 24, 16), matPaw);
      else if (s.type === "cylinder") {
        mesh = new T.Mesh(new T.CylinderGeometry(s.radius, s.radius, s.length, 16), matLeg);
        mesh.rotation.x = Math.PI / 2; // three's cylinders are along y, URDF's along z
      } else continue;
      const holder = new T.Group();
      holder.position.set(s.xyz[0], s.xyz[1], s.xyz[2]);
      holder.rotation.set(s.rpy[0], s.rpy[1], s.rpy[2], "ZYX");
      holder.add(mesh);
      g.add(holder);
    }
    // Leg links: a rod from the link origin to each point it carries (next joint, paw centre).
    for (const b of l.bones) {
      const a = new T.Vector3(0, 0, 0), c = new T.Vector3(b[0], b[1], b[2]);
      const len = c.length();
      if (len < 1e-6) continue;
      const rod = new T.Mesh(new T.CylinderGeometry(0.009, 0.009, len, 12), matLeg);
      rod.position.copy(a.clone().add(c).multiplyScalar(0.5));
      rod.quaternion.setFromUnitVectors(new T.Vector3(0, 1, 0), c.clone().normalize());
      g.add(rod);
      const knob = new T.Mesh(new T.SphereGeometry(0.011, 12, 8), matLeg);
      g.add(knob);
    }
    scene.add(g);
    return g;
  });
  // CoM projection, support polygon, contact markers.
  const comMark = new T.Mesh(new T.CircleGeometry(0.008, 20), new T.MeshBasicMaterial({ color: 0xd62728 }));
  scene.add(comMark);
  const polyGeom = new T.BufferGeometry();
  polyGeom.setAttribute("position", new T.Float32BufferAttribute(new Array(12).fill(0), 3));
  const poly = new T.LineLoop(polyGeom, new T.LineBasicMaterial({ color: 0x1f77b4 }));
  scene.add(poly);
  const contactMarks = LEGS.map(() => {
    const m = new T.Mesh(new T.CircleGeometry(0.02, 24), new T.MeshBasicMaterial({ color: 0x2ca02c, transparent: true, opacity: 0.55 }));
    scene.add(m);
    return m;
  });

  const controls = new T.OrbitControls(camera, renderer.domElement);
  controls.enableDamping = false;
  const follow = document.getElementById("follow");
  let lastTrunk = null;
  // The default camera sees the whole walk from the robot's right, a little from the front and above, so
  // the robot crosses the view left to right; "follow" keeps it in the middle instead.
  const x0Walk = Math.min(...xs), x1Walk = Math.max(...xs);
  const span = Math.max(0.4, x1Walk - x0Walk + 0.35);
  controls.target.set((x0Walk + x1Walk) / 2, 0, 0.06);
  camera.position.set(controls.target.x + 0.12 * span, -0.78 * span - 0.05, 0.3 * span + 0.08);
  controls.update();

  // Support polygon of the paws in contact, in the order FL, FR, HR, HL (a convex loop for a crawl).
  const LOOP = [0, 1, 3, 2];
  function poseScene(i) {
    for (let k = 0; k < nl; k++) {
      const o = (i * nl + k) * 7;
      linkGroups[k].position.set(poses[o], poses[o + 1], poses[o + 2]);
      linkGroups[k].quaternion.set(poses[o + 3], poses[o + 4], poses[o + 5], poses[o + 6]);
    }
    comMark.position.set(com[3 * i], com[3 * i + 1], 0.001);
    const arr = polyGeom.attributes.position.array;
    let m = 0;
    for (const leg of LOOP) {
      if (!contact[4 * i + leg]) continue;
      arr[3 * m] = paws[12 * i + 3 * leg];
      arr[3 * m + 1] = paws[12 * i + 3 * leg + 1];
      arr[3 * m + 2] = 0.001;
      m++;
    }
    polyGeom.setDrawRange(0, m);
    polyGeom.attributes.position.needsUpdate = true;
    for (let leg = 0; leg < 4; leg++) {
      const c = contactMarks[leg];
      c.visible = !!contact[4 * i + leg];
      c.position.set(paws[12 * i + 3 * leg], paws[12 * i + 3 * leg + 1], 0.0008);
    }
    const tp = new T.Vector3(trunk[6 * i], trunk[6 * i + 1], trunk[6 * i + 2]);
    if (follow.checked) {
      if (lastTrunk) {
        const d = tp.clone().sub(lastTrunk);
        d.z = 0;
        camera.position.add(d);
        controls.target.add(d);
      } else {
        const off = camera.position.clone().sub(controls.target);
        controls.target.set(tp.x, tp.y, 0.1);
        camera.position.copy(controls.target).add(off);
      }
      controls.update();
    }
    lastTrunk = tp;
  }
  function resize() {
    const w = view.clientWidth, h = view.clientHeight;
    renderer.setSize(w, h, true);
    camera.aspect = w / h;
    camera.updateProjectionMatrix();
  }
  window.addEventListener("resize", () => {
    resize();
    dirty = true;
  });

  // ---- plots (plain SVG) ---------------------------------------------------------------------------------
  const SVG = "http://www.w3.org/2000/svg";
  function el(tag, attrs, parent) {
    const e = document.createElementNS(SVG, tag);
    for (const k in attrs) e.setAttribute(k, attrs[k]);
    if (parent) parent.append(e);
    return e;
  }
  const cursors = [];
  // A time plot: series [{y: i => value, color, dash, label}], y range from the data.
  function timePlot(container, title, unit, series, opts) {
    opts = opts || {};
    const W = opts.width || 420, Hh = opts.height || 150, L = 46, R = 8, Tp = 20, B = 22;
    const svg = el("svg", { viewBox: `0 0 ${W} ${Hh}`, class: "plot", width: W, height: Hh }, container);
    let lo = Infinity, hi = -Infinity;
    for (const s of series) for (let i = 0; i < n; i++) { const v = s.y(i); if (v < lo) lo = v; if (v > hi) hi = v; }
    if (!(hi > lo)) { lo -= 1; hi += 1; }
    const pad = 0.06 * (hi - lo); lo -= pad; hi += pad;
    const X = (t) => L + (W - L - R) * (t / Math.max(tEnd, 1e-9));
    const Y = (v) => Tp + (Hh - Tp - B) * (1 - (v - lo) / (hi - lo));
    el("text", { x: L, y: 13, class: "ptitle" }, svg).textContent = title + (unit ? " (" + unit + ")" : "");
    el("rect", { x: L, y: Tp, width: W - L - R, height: Hh - Tp - B, class: "frame" }, svg);
    const step = niceStep(hi - lo, 4);
    for (let v = Math.ceil(lo / step) * step; v <= hi; v += step) {
      el("line", { x1: L, x2: W - R, y1: Y(v), y2: Y(v), class: "gridl" }, svg);
      el("text", { x: L - 4, y: Y(v) + 3, class: "tick", "text-anchor": "end" }, svg).textContent = fmtTick(v, step);
    }
    timeTicks(svg, X, Hh - B, Tp);
    for (const s of series) {
      let d = "";
      for (let i = 0; i < n; i++) d += (i ? "L" : "M") + X(time[i]).toFixed(1) + " " + Y(s.y(i)).toFixed(1);
      el("path", { d, fill: "none", stroke: s.color, "stroke-width": s.width || 1.3, "stroke-dasharray": s.dash || "" }, svg);
    }
    // Legend on the title row, right-aligned.
    let lx = W - R;
    for (const s of series.slice().reverse()) {
      if (!s.label) continue;
      const t = el("text", { x: 0, y: 13, class: "legend" }, svg);
      t.textContent = s.label;
      lx -= 17 + (t.getComputedTextLength() || 6.5 * s.label.length);
      t.setAttribute("x", lx + 17);
      el("line", { x1: lx, x2: lx + 14, y1: 9, y2: 9, stroke: s.color, "stroke-width": 2, "stroke-dasharray": s.dash || "" }, svg);
      lx -= 12;
    }
    addCursor(svg, X, Tp, Hh - B);
    return svg;
  }
  function niceStep(range, count) {
    const raw = range / count, p = Math.pow(10, Math.floor(Math.log10(raw)));
    for (const m of [1, 2, 2.5, 5, 10]) if (m * p >= raw) return m * p;
    return 10 * p;
  }
  function fmtTick(v, step) {
    const dec = Math.max(0, -Math.floor(Math.log10(step) + 1e-9));
    return (Math.abs(v) < step / 1e6 ? 0 : v).toFixed(dec);
  }
  function timeTicks(svg, X, yAxis, yTop) {
    const step = tEnd > 6 ? 1 : tEnd > 2 ? 0.5 : 0.1;
    for (let t = 0; t <= tEnd + 1e-9; t += step) {
      el("line", { x1: X(t), x2: X(t), y1: yTop, y2: yAxis, class: "gridl" }, svg);
      el("text", { x: X(t), y: yAxis + 13, class: "tick", "text-anchor": "middle" }, svg).textContent = +t.toFixed(1) + (t === 0 ? " s" : "");
    }
  }
  function addCursor(svg, X, y1, y2) {
    const c = el("line", { x1: X(0), x2: X(0), y1, y2, class: "cursor" }, svg);
    cursors.push({ line: c, X });
    svg.addEventListener("click", (ev) => {
      const r = svg.getBoundingClientRect();
      const vb = svg.viewBox.baseVal;
      const x = ((ev.clientX - r.left) / r.width) * vb.width;
      const L = X(0), Rr = X(tEnd);
      if (x >= L && x <= Rr) seek(((x - L) / (Rr - L)) * tEnd, true);
    });
  }

  // Active gait: the CPG's gait_active over time as coloured segments above the gait diagram, and the
  // transition moments (the commanded switches) as dashed lines through both.
  const gaits = D.gaits || { segments: [], transitions: [] };
  const GAIT_COLORS = { walk: "#4c78a8", trot: "#f58518", pace: "#54a24b", bound: "#b279a2" };
  (function gaitTimeline() {
    if (!gaits.segments.length) return;
    const box = document.getElementById("gait");
    const W = 860, L = 46, R = 8, H = 44;
    const svg = el("svg", { viewBox: `0 0 ${W} ${H}`, class: "plot", width: W, height: H, id: "gait-timeline" }, box);
    const X = (t) => L + (W - L - R) * (Math.min(t, tEnd) / Math.max(tEnd, 1e-9));
    el("text", { x: L, y: 14, class: "ptitle" }, svg).textContent =
      "Active gait (the CPG's gait_active)" + (gaits.transitions.length ? "; dashed lines: transitions" : "");
    for (const s of gaits.segments) {
      const end = s === gaits.segments[gaits.segments.length - 1] ? tEnd + dtFrame : s.end;
      const g = el("g", { class: "gait-seg", "data-gait": s.gait, "data-start": s.start, "data-end": s.end }, svg);
      el("rect", { x: X(s.start), y: 22, width: Math.max(0, X(end) - X(s.start)), height: 16, fill: GAIT_COLORS[s.gait] || "#888" }, g);
      el("text", { x: X(s.start) + 4, y: 34, class: "gait-name" }, g).textContent = s.gait;
    }
    for (const tr of gaits.transitions) {
      const line = el("line", { x1: X(tr.time), x2: X(tr.time), y1: 18, y2: H, class: "gait-transition", "data-time": tr.time }, svg);
      el("title", {}, line).textContent = `${tr.time.toFixed(2)} s: ${tr.from} -> ${tr.to}`;
    }
    addCursor(svg, X, 18, H);
  })();

  // Gait diagram: per leg a row of stance bars from the measured paw contacts, and under it a thin row of
  // the CPG's commanded stance (the FMU's stance_XX outputs).
  (function gaitDiagram() {
    const box = document.getElementById("gait");
    const W = 860, rowH = 26, L = 46, R = 8, Tp = 22, B = 22;
    const Hh = Tp + 4 * rowH + B;
    const svg = el("svg", { viewBox: `0 0 ${W} ${Hh}`, class: "plot", width: W, height: Hh, id: "gait-diagram" }, box);
    const X = (t) => L + (W - L - R) * (t / Math.max(tEnd, 1e-9));
    el("text", { x: L, y: 14, class: "ptitle" }, svg).textContent =
      "Gait diagram: stance (paw on the ground) per leg" + (stance ? "; thin bars: the CPG's commanded stance" : "");
    timeTicks(svg, X, Tp + 4 * rowH, Tp);
    LEGS.forEach((leg, k) => {
      const y0 = Tp + k * rowH;
      el("text", { x: L - 6, y: y0 + 15, class: "tick", "text-anchor": "end" }, svg).textContent = leg;
      const measured = el("g", { class: "gait-row", "data-leg": leg, "data-x0": X(0), "data-x1": X(tEnd + dtFrame) }, svg);
      bars(measured, (i) => contact[4 * i + k], y0 + 3, 14, "stance measured", X);
      if (stance) {
        const cmd = el("g", { class: "gait-cmd-row", "data-leg": leg, "data-x0": X(0), "data-x1": X(tEnd + dtFrame) }, svg);
        bars(cmd, (i) => stance[4 * i + k], y0 + 19, 4, "stance commanded", X);
      }
    });
    for (const tr of gaits.transitions) {
      el("line", { x1: X(tr.time), x2: X(tr.time), y1: Tp, y2: Tp + 4 * rowH, class: "gait-transition", "data-time": tr.time }, svg);
    }
    addCursor(svg, X, Tp, Tp + 4 * rowH);
  })();
  // Bars over the frames where on(i) holds; frame i covers [t_i, t_i + dt).
  function bars(g, on, y, h, cls, X) {
    let start = -1;
    for (let i = 0; i <= n; i++) {
      const v = i < n && on(i);
      if (v && start < 0) start = i;
      if (!v && start >= 0) {
        const x0 = X(time[start]), x1 = X(time[start] + (i - start) * dtFrame);
        el("rect", { x: x0, y, width: Math.max(0, x1 - x0), height: h, class: cls }, g);
        start = -1;
      }
    }
  }

  const COLORS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd"];
  const joints = document.getElementById("joints");
  LEGS.forEach((leg, k) => {
    for (const [j, name] of [[0, "hip J1"], [1, "knee J3"]]) {
      const idx = 4 * j + k;
      timePlot(joints, leg + " " + name, "deg", [
        { y: (i) => targets[8 * i + idx] * DEG, color: "#888", dash: "4 3", label: "set point" },
        { y: (i) => angles[8 * i + idx] * DEG, color: COLORS[k], label: "measured" },
      ], { width: 420, height: 130 });
    }
  });
  const trunkBox = document.getElementById("trunk");
  timePlot(trunkBox, "Trunk height", "m", [{ y: (i) => trunk[6 * i + 2], color: "#1f77b4" }]);
  timePlot(trunkBox, "Trunk roll and pitch", "deg", [
    { y: (i) => trunk[6 * i + 3] * DEG, color: "#d62728", label: "roll" },
    { y: (i) => trunk[6 * i + 4] * DEG, color: "#2ca02c", label: "pitch (nose down +)" },
  ]);

  // Top view: the CoM's ground projection over the whole run, the support polygon (paws in contact) and
  // the four-paw polygon now, as WSM and the static margin measure them.
  const topPolys = [];
  (function topView() {
    const box = document.getElementById("top");
    const W = 860, Hh = 230;
    const svg = el("svg", { viewBox: `0 0 ${W} ${Hh}`, class: "plot", width: W, height: Hh, id: "top-view" }, box);
    let x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity;
    for (let i = 0; i < n; i++) for (let leg = 0; leg < 4; leg++) {
      const px = paws[12 * i + 3 * leg], py = paws[12 * i + 3 * leg + 1];
      x0 = Math.min(x0, px); x1 = Math.max(x1, px); y0 = Math.min(y0, py); y1 = Math.max(y1, py);
    }
    if (!(x1 > x0)) { x0 = -0.1; x1 = 0.1; y0 = -0.1; y1 = 0.1; }
    const s = Math.min((W - 60) / (x1 - x0 + 0.04), (Hh - 40) / (y1 - y0 + 0.04));
    const X = (x) => 40 + (x - x0 + 0.02) * s, Y = (y) => Hh - 20 - (y - y0 + 0.02) * s;
    el("text", { x: 40, y: 14, class: "ptitle" }, svg).textContent =
      "Top view: CoM path (red), support polygon of the paws in contact now (blue), all four paws (grey dashed)";
    for (let x = Math.ceil(x0 * 10) / 10; x <= x1 + 0.02; x += 0.1) {
      el("line", { x1: X(x), x2: X(x), y1: 20, y2: Hh - 20, class: "gridl" }, svg);
      el("text", { x: X(x), y: Hh - 6, class: "tick", "text-anchor": "middle" }, svg).textContent = x.toFixed(1) + " m";
    }
    let d = "";
    for (let i = 0; i < n; i++) d += (i ? "L" : "M") + X(com[3 * i]).toFixed(1) + " " + Y(com[3 * i + 1]).toFixed(1);
    el("path", { d, fill: "none", stroke: "#d62728", "stroke-width": 1 }, svg);
    const all = el("polygon", { class: "poly-all" }, svg);
    const sup = el("polygon", { class: "poly-support" }, svg);
    const dot = el("circle", { r: 4, fill: "#d62728" }, svg);
    topPolys.push({ all, sup, dot, X, Y });
  })();
  function updateTop(i) {
    for (const p of topPolys) {
      const pt = (leg) => p.X(paws[12 * i + 3 * leg]).toFixed(1) + "," + p.Y(paws[12 * i + 3 * leg + 1]).toFixed(1);
      p.all.setAttribute("points", LOOP.map(pt).join(" "));
      p.sup.setAttribute("points", LOOP.filter((leg) => contact[4 * i + leg]).map(pt).join(" "));
      p.dot.setAttribute("cx", p.X(com[3 * i]));
      p.dot.setAttribute("cy", p.Y(com[3 * i + 1]));
    }
  }

  // ---- time, playback, URL fragment ----------------------------------------------------------------------
  const slider = document.getElementById("slider");
  slider.max = tEnd;
  slider.step = dtFrame;
  const readout = document.getElementById("readout");
  const playBtn = document.getElementById("play");
  const speedSel = document.getElementById("speed");
  let t = 0, playing = false, dirty = true, lastWall = null;
  function seek(to, pause) {
    t = Math.max(0, Math.min(tEnd, to));
    if (pause) setPlaying(false);
    dirty = true;
  }
  function setPlaying(p) {
    playing = p;
    playBtn.textContent = p ? "Pause" : "Play";
    lastWall = null;
  }
  playBtn.addEventListener("click", () => {
    if (!playing && t >= tEnd) t = 0;
    setPlaying(!playing);
  });
  slider.addEventListener("input", () => seek(+slider.value, true));
  follow.addEventListener("change", () => { lastTrunk = null; dirty = true; });
  controls.addEventListener("change", () => { dirty = true; });
  function fromHash() {
    const m = /(?:^#|&)t=([0-9.]+)/.exec(location.hash);
    if (m) { seek(parseFloat(m[1]), true); return true; }
    return false;
  }
  window.addEventListener("hashchange", fromHash);
  let shown = -1;
  function draw() {
    const i = frameIndex(t);
    if (i !== shown || dirty) {
      poseScene(i);
      updateTop(i);
      for (const c of cursors) { const x = c.X(time[i]); c.line.setAttribute("x1", x); c.line.setAttribute("x2", x); }
      slider.value = time[i];
      readout.textContent = "t = " + time[i].toFixed(2) + " s / " + tEnd.toFixed(2) + " s";
      renderer.render(scene, camera);
      shown = i;
      dirty = false;
      document.body.dataset.frame = String(i);
    }
  }
  function loop(now) {
    if (playing) {
      if (lastWall !== null) t += ((now - lastWall) / 1000) * parseFloat(speedSel.value);
      lastWall = now;
      if (t >= tEnd) { t = tEnd; setPlaying(false); }
    }
    draw();
    requestAnimationFrame(loop);
  }
  resize();
  const paused = fromHash();
  setPlaying(!paused);
  draw();
  requestAnimationFrame(loop);

  // For tests and for people at the console: the recorded frame at time t, and a way to show a time.
  window.gaitReplay = {
    frames: n,
    duration: tEnd,
    three: T.REVISION,
    frameAt(tq) {
      const i = frameIndex(tq), o = i * nl;
      const tr = D.links.findIndex((l) => l.name === "trunk");
      return {
        time: time[i],
        trunk: Array.from(trunk.subarray(6 * i, 6 * i + 6)),
        trunkLink: Array.from(poses.subarray((o + tr) * 7, (o + tr) * 7 + 7)),
        contact: Array.from(contact.subarray(4 * i, 4 * i + 4)),
      };
    },
    show(tq) { seek(tq, true); draw(); },
    trunkScreen() {
      const i = frameIndex(t);
      const v = new T.Vector3(trunk[6 * i], trunk[6 * i + 1], trunk[6 * i + 2]).project(camera);
      return [(v.x + 1) / 2 * view.clientWidth, (1 - v.y) / 2 * view.clientHeight];
    },
  };
  performance.mark("replay-ready");
  document.body.dataset.ready = "1";
})();

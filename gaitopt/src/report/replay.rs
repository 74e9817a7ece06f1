//! The replay page: one self-contained HTML file showing a simulated gait (the ERS-7 in 3D with three.js,
//! the gait diagram, joint, trunk and stability plots on one time cursor), written from the same frames the
//! master's observer hands `simulate --csv`.
//!
//! [`ReplayRecorder`] is the observer: every [`FRAME_INTERVAL`] of simulated time it copies the link poses
//! ([`plant::Plant::link_poses`]), joint set points and angles, paw contacts and positions, the CPG's
//! commanded stance, the CoM and the trunk pose into buffers reserved up front (no allocation in the loop).
//! [`ReplayRecorder::html`] then writes the page: the robot's geometry from its URDF once, the frames as
//! base64 little-endian float32 arrays, the header (parameters, metrics), three.js (vendored, see
//! `gaitopt/web/`) and the page's script inline. No server, no network; it opens from `file://`.
//!
//! [`replay_page`] re-simulates a chromosome on the in-process co-simulation with a recorder observing;
//! [`replay_header`] makes the header of a page from what a simulation measured.

use std::path::Path;

use anyhow::{Context, Result};
use base64::Engine as _;
use cosim::Frame;
use plant::metrics::GaitMetrics;
use plant::model::RobotSpec;
use plant::{LinkPose, PlantError};
use serde_json::{Value, json};
use urdf::Geometry;

use crate::evaluate::{GaitEvaluator, Scene};
use crate::gait::Fitness;
use crate::report::gait_timeline::{GaitNames, GaitTimeline};

use plant::model::urdf_rs as urdf;

/// Simulated time between two recorded frames (s).
pub const FRAME_INTERVAL: f64 = 0.01;

const TEMPLATE: &str = include_str!("replay/page.html");
const APP_JS: &str = include_str!("replay/app.js");
/// three.js 0.187.0 and its OrbitControls as one classic script (built by `npm run build` in
/// `gaitopt/web/`; MIT licence in `gaitopt/web/vendor/THREE-LICENSE`).
const THREE_JS: &str = include_str!("../../web/vendor/three-bundle.js");
const THREE_LICENSE_NOTE: &str = "/* three.js 0.187.0, https://threejs.org, (c) 2010-2025 three.js authors, MIT licence (gaitopt/web/vendor/THREE-LICENSE) */\n";

/// What the page's header says about the gait.
#[derive(Debug, Clone)]
pub struct ReplayHeader {
    /// Page title, e.g. "Best gait: tournament run 11".
    pub title: String,
    /// One line under it: FMU, engine, duration, where the gait comes from.
    pub subtitle: String,
    /// The gait's parameters (name, value, unit).
    pub parameters: Vec<(String, f64, String)>,
    /// Its metrics.
    pub metrics: GaitMetrics,
    /// Its fitness.
    pub fitness: f64,
    /// The names of the gaits the CPG reports (for the active-gait row).
    pub gait_names: GaitNames,
}

/// Records frames every [`FRAME_INTERVAL`] from the master's observer (see [`ReplayRecorder::observe`]).
pub struct ReplayRecorder {
    stride: u64,
    dt: f64,
    geometry: Value,
    scratch: Vec<LinkPose>,
    time: Vec<f32>,
    poses: Vec<f32>,
    targets: Vec<f32>,
    angles: Vec<f32>,
    contact: Vec<u8>,
    stance: Vec<u8>,
    has_stance: bool,
    trunk: Vec<f32>,
    com: Vec<f32>,
    paws: Vec<f32>,
    /// The gaits the CPG reported, from every frame (not only the recorded ones).
    gaits: GaitTimeline,
    error: Option<PlantError>,
}

impl ReplayRecorder {
    /// A recorder for a plant of robot `spec` stepping `dt` seconds, reserving room for `duration` seconds.
    pub fn new(spec: &RobotSpec, dt: f64, duration: f64) -> ReplayRecorder {
        let links = spec.robot.links.len();
        let stride = ((FRAME_INTERVAL / dt).round() as u64).max(1);
        let frames = (duration / (stride as f64 * dt)).ceil().max(0.0) as usize + 2;
        ReplayRecorder {
            stride,
            dt,
            geometry: geometry(spec),
            scratch: vec![LinkPose::default(); links],
            time: Vec::with_capacity(frames),
            poses: Vec::with_capacity(frames * links * 7),
            targets: Vec::with_capacity(frames * 8),
            angles: Vec::with_capacity(frames * 8),
            contact: Vec::with_capacity(frames * 4),
            stance: Vec::with_capacity(frames * 4),
            has_stance: true,
            trunk: Vec::with_capacity(frames * 6),
            com: Vec::with_capacity(frames * 3),
            paws: Vec::with_capacity(frames * 12),
            gaits: GaitTimeline::default(),
            error: None,
        }
    }

    /// The observer: call it with every frame of the co-simulation; it keeps one every 10 ms.
    pub fn observe(&mut self, f: &Frame) {
        self.gaits.observe(f);
        let k = (f.time / self.dt).round() as u64;
        if !k.is_multiple_of(self.stride) || self.error.is_some() {
            return;
        }
        if let Err(e) = f.plant.link_poses(&mut self.scratch) {
            self.error = Some(e);
            return;
        }
        self.time.push(f.time as f32);
        for p in &self.scratch {
            self.poses
                .extend(p.position.iter().chain(&p.rotation).map(|v| *v as f32));
        }
        for (out, j) in [(&mut self.targets, f.targets), (&mut self.angles, f.angles)] {
            out.extend(j.hip.iter().chain(&j.knee).map(|v| *v as f32));
        }
        let s = f.sensors;
        self.contact.extend(s.paw_contact.iter().map(|c| *c as u8));
        match f.stance {
            Some(st) => self.stance.extend(st.iter().map(|c| *c as u8)),
            None => self.has_stance = false,
        }
        self.trunk.extend(
            s.trunk_position
                .iter()
                .chain(&s.orientation)
                .map(|v| *v as f32),
        );
        self.com.extend(s.com.iter().map(|v| *v as f32));
        self.paws
            .extend(s.paw_position.iter().flatten().map(|v| *v as f32));
    }

    /// Frames recorded so far.
    pub fn frames(&self) -> usize {
        self.time.len()
    }

    /// The trunk pose of frame `i` as stored in the page: x, y, z (m), roll, pitch, yaw (rad).
    pub fn trunk(&self, i: usize) -> Option<[f32; 6]> {
        self.trunk.get(6 * i..6 * i + 6)?.try_into().ok()
    }

    /// The page as a string.
    pub fn html(&self, header: &ReplayHeader) -> Result<String> {
        if let Some(e) = &self.error {
            anyhow::bail!("recording the replay frames failed: {e}");
        }
        let b64 = |bytes: &[u8]| base64::engine::general_purpose::STANDARD.encode(bytes);
        let f32s = |v: &[f32]| b64(&v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>());
        let m = &header.metrics;
        let num = |x: f64| if x.is_finite() { json!(x) } else { Value::Null };
        let data = json!({
            "format": 1,
            "header": {
                "title": header.title,
                "subtitle": header.subtitle,
                "parameters": header.parameters.iter().map(|(n, v, u)| json!({"name": n, "value": v, "unit": u})).collect::<Vec<_>>(),
                "metrics": {
                    "fitness": num(header.fitness),
                    "velocity": num(m.velocity),
                    "vibration": num(m.vibration),
                    "wsm_mean": num(m.wsm_mean),
                    "wsm_min": num(m.wsm_min),
                    "static_margin_mean": num(m.static_margin_mean),
                    "static_margin_min": num(m.static_margin_min),
                    "duty_factor": m.duty_factor,
                    "duration": m.duration,
                    "fall": m.fall.map(|f| json!({"time": f.time, "reason": format!("{:?}", f.reason)})),
                },
            },
            "gaits": self.gaits_json(&header.gait_names),
            "links": self.geometry,
            "frames": {
                "count": self.time.len(),
                "interval": self.stride as f64 * self.dt,
                "time": f32s(&self.time),
                "link_poses": f32s(&self.poses),
                "targets": f32s(&self.targets),
                "angles": f32s(&self.angles),
                "contact": b64(&self.contact),
                "stance": if self.has_stance && !self.stance.is_empty() { json!(b64(&self.stance)) } else { Value::Null },
                "trunk": f32s(&self.trunk),
                "com": f32s(&self.com),
                "paws": f32s(&self.paws),
            },
        });
        // Nothing in the JSON may close the script element it sits in.
        let data = serde_json::to_string(&data)?
            .replace("</", "<\\/")
            .replace("<!--", "<\\!--");
        let title = html_escape(&header.title);
        let mut out = String::with_capacity(
            TEMPLATE.len() + THREE_JS.len() + APP_JS.len() + data.len() + 256,
        );
        let mut rest = TEMPLATE;
        for (key, value) in [
            ("{{TITLE}}", title.as_str()),
            ("{{DATA}}", data.as_str()),
            ("{{THREE}}", THREE_JS),
            ("{{APP}}", APP_JS),
        ] {
            let (before, after) = rest
                .split_once(key)
                .with_context(|| format!("the replay page template lacks {key}"))?;
            out.push_str(before);
            if key == "{{THREE}}" {
                out.push_str(THREE_LICENSE_NOTE);
            }
            out.push_str(value);
            rest = after;
        }
        out.push_str(rest);
        Ok(out)
    }

    /// The active gait over time for the page: its segments and its switches, by name (`null` if the CPG
    /// reported no gait).
    fn gaits_json(&self, names: &GaitNames) -> Value {
        if self.gaits.is_empty() {
            return Value::Null;
        }
        json!({
            "segments": self.gaits.segments().iter().map(|&(start, end, g)| {
                json!({"start": start, "end": end, "gait": names.name(g)})
            }).collect::<Vec<_>>(),
            "transitions": self.gaits.transitions().iter().map(|&(time, from, to)| {
                json!({"time": time, "from": names.name(from), "to": names.name(to)})
            }).collect::<Vec<_>>(),
        })
    }

    /// Writes the page to `path`.
    pub fn write_html(&self, path: &Path, header: &ReplayHeader) -> Result<()> {
        let html = self.html(header)?;
        std::fs::write(path, html).with_context(|| format!("writing {}", path.display()))
    }
}

fn html_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The robot's geometry, once: per URDF link its shapes (visual, else collision: box, sphere, cylinder) in the
/// link frame, and its "bones": the points it carries (child joint origins, the paw centre), drawn as rods.
fn geometry(spec: &RobotSpec) -> Value {
    let robot = &spec.robot;
    let links: Vec<Value> = robot
        .links
        .iter()
        .map(|l| {
            let shapes_of = |items: Vec<(&urdf::Pose, &Geometry)>| -> Vec<Value> {
                items
                    .into_iter()
                    .filter_map(|(o, g)| {
                        let (xyz, rpy) = (o.xyz.0, o.rpy.0);
                        match g {
                            Geometry::Box { size } => {
                                Some(json!({"type": "box", "size": size.0, "xyz": xyz, "rpy": rpy}))
                            }
                            Geometry::Sphere { radius } => {
                                Some(json!({"type": "sphere", "radius": radius, "xyz": xyz, "rpy": rpy}))
                            }
                            Geometry::Cylinder { radius, length } => Some(
                                json!({"type": "cylinder", "radius": radius, "length": length, "xyz": xyz, "rpy": rpy}),
                            ),
                            _ => None,
                        }
                    })
                    .collect()
            };
            let mut shapes = shapes_of(l.visual.iter().map(|v| (&v.origin, &v.geometry)).collect());
            if shapes.is_empty() {
                shapes = shapes_of(
                    l.collision
                        .iter()
                        .map(|c| (&c.origin, &c.geometry))
                        .collect(),
                );
            }
            let mut bones: Vec<[f64; 3]> = robot
                .joints
                .iter()
                .filter(|j| j.parent.link == l.name && l.name != plant::model::TRUNK_LINK)
                .map(|j| j.origin.xyz.0)
                .collect();
            bones.extend(spec.paws.iter().filter(|p| p.link == l.name).map(|p| p.center));
            json!({"name": l.name, "shapes": shapes, "bones": bones})
        })
        .collect();
    Value::Array(links)
}

/// Re-simulates chromosome `x` on `ev` with a [`ReplayRecorder`] observing and returns its page, headed by
/// `title` and `subtitle` (see [`replay_header`]; the fitness by `fitness`); `None` if `ev`'s frames cannot
/// be observed (it has no [`GaitEvaluator::scene`]).
pub fn replay_page(
    ev: &dyn GaitEvaluator,
    fitness: &Fitness,
    x: &[f64],
    title: &str,
    subtitle: &str,
) -> Result<Option<String>> {
    let Some(scene) = ev.scene() else {
        return Ok(None);
    };
    let mut rec = ReplayRecorder::new(&scene.robot, scene.dt, ev.duration());
    let metrics = ev.simulate_observed(x, &mut |f| rec.observe(f))?;
    let fitness = fitness.of_metrics(&metrics, ev.duration());
    let header = replay_header(ev, &scene, x, &metrics, fitness, title, subtitle);
    rec.html(&header).map(Some)
}

/// The header of a replay page for chromosome `x` of `ev` (whose frames show `scene`) with measured
/// `metrics` and their `fitness`: the title and subtitle as given, the parameters with their FMU units.
pub fn replay_header(
    ev: &dyn GaitEvaluator,
    scene: &Scene,
    x: &[f64],
    metrics: &GaitMetrics,
    fitness: f64,
    title: &str,
    subtitle: &str,
) -> ReplayHeader {
    ReplayHeader {
        title: title.to_string(),
        subtitle: subtitle.to_string(),
        parameters: ev
            .parameter_specs()
            .iter()
            .zip(x)
            .zip(&scene.units)
            .map(|((p, v), unit)| (p.name.clone(), *v, unit.clone()))
            .collect(),
        metrics: *metrics,
        fitness,
        gait_names: scene.gait_names.clone(),
    }
}

//! `fitness.svg`, the paper's Figure 2, written as SVG text: the layout (`Layout`, one fitness range for
//! all panels), then per method a panel (`Panel`) with its axes, its series (best, mean, min/max bars,
//! feasible share) and its legend.

use std::fmt::Write as _;
use std::path::Path;

use crate::method::Method;
use anyhow::{Context, Result};

use super::{GenerationRow, RunSummary};

/// Per generation of one method: each run's best, population mean (feasible members) and feasible share.
struct GenerationStats {
    best: Vec<f64>,
    mean: Vec<f64>,
    feasible: Vec<f64>,
}

/// One method's runs, per generation.
struct MethodStats {
    method: Method,
    runs: usize,
    per_gen: Vec<GenerationStats>,
}

fn avg(v: &[f64]) -> Option<f64> {
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

/// A "nice" tick step (1, 2, 2.5 or 5 x 10^k) giving about `count` ticks over `range`.
fn nice_step(range: f64, count: f64) -> f64 {
    let raw = (range / count).max(1e-12);
    let p = 10f64.powf(raw.log10().floor());
    for m in [1.0, 2.0, 2.5, 5.0, 10.0] {
        if m * p >= raw {
            return m * p;
        }
    }
    10.0 * p
}

/// A number with a fixed count of decimals, formatted in place.
struct SvgFixed(f64, usize);

impl std::fmt::Display for SvgFixed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:.*}", self.1, self.0)
    }
}

fn svg_num(x: f64) -> String {
    format!("{x:.2}")
}

/// `fitness.svg`, the paper's Figure 2: one panel per method with, per generation, the best fitness averaged
/// over the runs (solid), min/max bars of the runs' best (only with two or more runs), and the mean fitness
/// of the feasible population averaged over the runs (dashed); under each a small panel with the feasible
/// share. Linear axes; the fitness axis is fitted to the best curve and its bars, so the mean, which fallen
/// gaits' penalties (20 and more) push far above, is clipped at the top, and the panel says so.
pub fn fitness_svg(path: &Path, runs: &[RunSummary]) -> Result<()> {
    std::fs::write(path, fitness_svg_text(runs))
        .with_context(|| format!("writing {}", path.display()))
}

/// The text of [`fitness_svg`]: the panels in [`Method::ALL`]'s order (tournament, repair).
pub fn fitness_svg_text(runs: &[RunSummary]) -> String {
    let stats = method_stats(runs);
    let layout = Layout::new(&stats, runs);
    let mut s = String::new();
    layout.open(&mut s);
    for (k, m) in stats.iter().enumerate() {
        let panel = Panel::new(&layout, k, m);
        panel.open(&mut s);
        panel.fitness_axis(&mut s);
        panel.generation_axis(&mut s);
        panel.series(&mut s);
        panel.legend(&mut s);
        panel.clip_note(&mut s);
        panel.feasible_share(&mut s);
        panel.close(&mut s);
    }
    layout.close(&mut s);
    s
}

/// Each method's runs, per generation, in [`Method::ALL`]'s order.
fn method_stats(runs: &[RunSummary]) -> Vec<MethodStats> {
    let generations = runs.iter().map(|r| r.rows.len()).max().unwrap_or(0);
    Method::ALL
        .into_iter()
        .filter(|&m| runs.iter().any(|r| r.method == m))
        .map(|method| {
            let of: Vec<&RunSummary> = runs.iter().filter(|r| r.method == method).collect();
            let per_gen = (0..generations)
                .map(|g| {
                    let rows: Vec<&GenerationRow> =
                        of.iter().filter_map(|r| r.rows.get(g)).collect();
                    GenerationStats {
                        best: rows.iter().filter_map(|r| r.best).collect(),
                        mean: rows.iter().filter_map(|r| r.mean).collect(),
                        feasible: rows.iter().map(|r| r.feasible_share).collect(),
                    }
                })
                .collect();
            MethodStats {
                method,
                runs: of.len(),
                per_gen,
            }
        })
        .collect()
}

/// Panel width, left and right margins, gap between panels (px).
const PANEL_WIDTH: f64 = 470.0;
const MARGIN_LEFT: f64 = 62.0;
const MARGIN_RIGHT: f64 = 16.0;
const PANEL_GAP: f64 = 70.0;
/// Title band, fitness plot, gap, feasible-share plot, generation label band (px), top to bottom.
const TOP: f64 = 70.0;
const MAIN_HEIGHT: f64 = 330.0;
const MID: f64 = 52.0;
const SHARE_HEIGHT: f64 = 90.0;
const BOTTOM: f64 = 46.0;
/// Series colours, one per panel.
const COLORS: [&str; 3] = ["#c62828", "#1e5ac8", "#1e963c"];

/// The whole figure's size and the axes every panel shares.
struct Layout {
    width: f64,
    height: f64,
    /// The fitness axis (one range for all panels, so they compare) and its tick step.
    y_lo: f64,
    y_hi: f64,
    step: f64,
    /// The last generation on the axis, and the generation tick step.
    gmax: f64,
    gstep: f64,
}

impl Layout {
    fn new(stats: &[MethodStats], runs: &[RunSummary]) -> Layout {
        // One fitness range for all panels (so they compare), fitted to the best curves and their bars.
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for v in stats.iter().flat_map(|m| &m.per_gen).flat_map(|g| &g.best) {
            lo = lo.min(*v);
            hi = hi.max(*v);
        }
        if !(lo.is_finite() && hi.is_finite()) {
            (lo, hi) = (0.0, 1.0);
        }
        if hi - lo < 1e-9 {
            (lo, hi) = (
                lo - 0.05 * lo.abs().max(1e-3),
                hi + 0.05 * hi.abs().max(1e-3),
            );
        }
        let step = nice_step(hi - lo, 5.0);
        let n_panels = stats.len().max(1) as f64;
        let generations = runs.iter().map(|r| r.rows.len()).max().unwrap_or(0);
        let gmax = (generations.max(2) - 1) as f64;
        Layout {
            width: MARGIN_LEFT
                + n_panels * PANEL_WIDTH
                + (n_panels - 1.0) * PANEL_GAP
                + MARGIN_RIGHT,
            height: TOP + MAIN_HEIGHT + MID + SHARE_HEIGHT + BOTTOM,
            y_lo: (lo / step).floor() * step,
            y_hi: (hi / step).ceil() * step,
            step,
            gmax,
            gstep: nice_step(gmax, 10.0).max(1.0).round(),
        }
    }

    /// The SVG element, the background and the figure's title.
    fn open(&self, s: &mut String) {
        let _ = write!(
            s,
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\" font-family=\"DejaVu Sans, sans-serif\" font-size=\"12\">\n\
             <rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n\
             <text x=\"{cx}\" y=\"24\" text-anchor=\"middle\" font-size=\"17\" font-weight=\"bold\">Fitness per generation (lower is better)</text>\n",
            w = svg_num(self.width),
            h = svg_num(self.height),
            cx = svg_num(self.width / 2.0)
        );
    }

    /// The fitness axis label and the end of the SVG.
    fn close(&self, s: &mut String) {
        let _ = write!(
            s,
            "<text transform=\"translate(16 {}) rotate(-90)\" text-anchor=\"middle\">fitness</text>\n</svg>\n",
            svg_num(TOP + MAIN_HEIGHT / 2.0)
        );
    }
}

/// One method's panel: where it sits and how its values map to pixels.
struct Panel<'a> {
    layout: &'a Layout,
    stats: &'a MethodStats,
    /// Left edge (px).
    x0: f64,
    color: &'static str,
    /// Id of the clip path of the fitness plot.
    clip: String,
}

impl<'a> Panel<'a> {
    fn new(layout: &'a Layout, k: usize, stats: &'a MethodStats) -> Panel<'a> {
        Panel {
            layout,
            stats,
            x0: MARGIN_LEFT + k as f64 * (PANEL_WIDTH + PANEL_GAP),
            color: COLORS[k % COLORS.len()],
            clip: format!("clip-{k}"),
        }
    }

    /// Generation `g` to x (px).
    fn x(&self, g: f64) -> f64 {
        self.x0 + PANEL_WIDTH * g / self.layout.gmax
    }

    /// Fitness `v` to y (px) in the fitness plot.
    fn y(&self, v: f64) -> f64 {
        let l = self.layout;
        TOP + MAIN_HEIGHT * (1.0 - (v - l.y_lo) / (l.y_hi - l.y_lo))
    }

    /// Feasible share `v` (0..1) to y (px) in the share plot.
    fn ys(&self, v: f64) -> f64 {
        TOP + MAIN_HEIGHT + MID + SHARE_HEIGHT * (1.0 - v)
    }

    fn several_runs(&self) -> bool {
        self.stats.runs >= 2
    }

    /// The panel's group, its clip path, title and frame.
    fn open(&self, s: &mut String) {
        let (method, n_runs, clip) = (self.stats.method.name(), self.stats.runs, &self.clip);
        let _ = write!(
            s,
            "<g class=\"panel\" data-method=\"{method}\" data-y-scale=\"linear\" data-runs=\"{n_runs}\">\n\
             <clipPath id=\"{clip}\"><rect x=\"{x0}\" y=\"{t}\" width=\"{pw}\" height=\"{mh}\"/></clipPath>\n\
             <text x=\"{cx}\" y=\"{ty}\" text-anchor=\"middle\" font-size=\"14\" font-weight=\"bold\">{method} ({n_runs} run{pl})</text>\n\
             <rect class=\"plot-area\" x=\"{x0}\" y=\"{t}\" width=\"{pw}\" height=\"{mh}\" fill=\"none\" stroke=\"#555\"/>\n",
            x0 = svg_num(self.x0),
            t = svg_num(TOP),
            pw = PANEL_WIDTH,
            mh = svg_num(MAIN_HEIGHT),
            cx = svg_num(self.x0 + PANEL_WIDTH / 2.0),
            ty = svg_num(TOP - 10.0),
            pl = if n_runs == 1 { "" } else { "s" },
        );
    }

    /// Fitness ticks and grid lines.
    fn fitness_axis(&self, s: &mut String) {
        let (y_lo, y_hi, step) = (self.layout.y_lo, self.layout.y_hi, self.layout.step);
        let mut v = y_lo;
        let mut i = 0;
        while v <= y_hi + 1e-9 * step {
            let yy = self.y(v);
            let dec = (-(step.log10().floor())).max(0.0) as usize;
            let _ = writeln!(
                s,
                "<g class=\"y-tick\" data-value=\"{v}\" data-y=\"{yy:.3}\"><line x1=\"{a}\" x2=\"{b}\" y1=\"{yy:.3}\" y2=\"{yy:.3}\" stroke=\"#e4e4e4\"/><text x=\"{tx}\" y=\"{yt}\" text-anchor=\"end\">{label}</text></g>",
                a = svg_num(self.x0),
                b = svg_num(self.x0 + PANEL_WIDTH),
                tx = svg_num(self.x0 - 5.0),
                yt = svg_num(yy + 4.0),
                label = SvgFixed(v, dec),
            );
            i += 1;
            v = y_lo + i as f64 * step;
        }
    }

    /// Generation ticks (integers) and grid lines, on the fitness and the share plot.
    fn generation_axis(&self, s: &mut String) {
        let mut g = 0.0;
        while g <= self.layout.gmax + 1e-9 {
            let xx = self.x(g);
            let _ = writeln!(
                s,
                "<g class=\"x-tick\" data-value=\"{g}\"><line x1=\"{xx:.2}\" x2=\"{xx:.2}\" y1=\"{a}\" y2=\"{b}\" stroke=\"#e4e4e4\"/><line x1=\"{xx:.2}\" x2=\"{xx:.2}\" y1=\"{c1}\" y2=\"{c2}\" stroke=\"#e4e4e4\"/><text x=\"{xx:.2}\" y=\"{ty}\" text-anchor=\"middle\">{g}</text></g>",
                a = svg_num(TOP),
                b = svg_num(TOP + MAIN_HEIGHT),
                c1 = svg_num(self.ys(1.0)),
                c2 = svg_num(self.ys(0.0)),
                ty = svg_num(self.ys(0.0) + 16.0),
            );
            g += self.layout.gstep;
        }
    }

    /// The path through `vals` of every generation that has one, with `y` to pixels.
    fn path(
        &self,
        vals: impl Fn(&GenerationStats) -> Option<f64>,
        y: impl Fn(f64) -> f64,
    ) -> String {
        let mut d = String::new();
        for (g, st) in self.stats.per_gen.iter().enumerate() {
            if let Some(v) = vals(st) {
                let _ = write!(
                    d,
                    "{}{:.2} {:.2}",
                    if d.is_empty() { "M" } else { " L" },
                    self.x(g as f64),
                    y(v)
                );
            }
        }
        d
    }

    /// The fitness series: min/max bars of the runs' best (with two or more runs), the mean of the
    /// feasible population (dashed, clipped) and the best (solid).
    fn series(&self, s: &mut String) {
        let (c, clip) = (self.color, &self.clip);
        if self.several_runs() {
            let _ = write!(
                s,
                "<g class=\"minmax\" stroke=\"{c}\" stroke-opacity=\"0.45\" clip-path=\"url(#{clip})\">"
            );
            for (g, st) in self.stats.per_gen.iter().enumerate() {
                if st.best.len() < 2 {
                    continue;
                }
                let a = st.best.iter().cloned().fold(f64::INFINITY, f64::min);
                let b = st.best.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
                let xx = self.x(g as f64);
                let (ya, yb) = (self.y(a), self.y(b));
                let _ = write!(
                    s,
                    "<line x1=\"{xx:.2}\" x2=\"{xx:.2}\" y1=\"{ya:.2}\" y2=\"{yb:.2}\"/><line x1=\"{:.2}\" x2=\"{:.2}\" y1=\"{ya:.2}\" y2=\"{ya:.2}\"/><line x1=\"{:.2}\" x2=\"{:.2}\" y1=\"{yb:.2}\" y2=\"{yb:.2}\"/>",
                    xx - 2.5,
                    xx + 2.5,
                    xx - 2.5,
                    xx + 2.5,
                );
            }
            s.push_str("</g>\n");
        }
        let mean_d = self.path(|st| avg(&st.mean), |v| self.y(v));
        let _ = writeln!(
            s,
            "<path class=\"mean\" d=\"{mean_d}\" fill=\"none\" stroke=\"{c}\" stroke-width=\"1.5\" stroke-dasharray=\"6 4\" clip-path=\"url(#{clip})\"/>"
        );
        let best_d = self.path(|st| avg(&st.best), |v| self.y(v));
        let _ = writeln!(
            s,
            "<path class=\"best\" d=\"{best_d}\" fill=\"none\" stroke=\"{c}\" stroke-width=\"2.2\"/>"
        );
    }

    /// The legend box at the top right of the fitness plot.
    fn legend(&self, s: &mut String) {
        let c = self.color;
        let lx = self.x0 + PANEL_WIDTH - 236.0;
        let ly = TOP + 16.0;
        let bars = if self.several_runs() {
            format!(
                "<line x1=\"{a}\" x2=\"{a}\" y1=\"{b1}\" y2=\"{b2}\" stroke=\"{c}\" stroke-opacity=\"0.6\"/><text x=\"{tx}\" y=\"{t4}\">min / max of the runs' best</text>",
                a = svg_num(lx + 11.0),
                b1 = svg_num(ly + 30.0),
                b2 = svg_num(ly + 42.0),
                tx = svg_num(lx + 28.0),
                t4 = svg_num(ly + 40.0)
            )
        } else {
            String::new()
        };
        let _ = writeln!(
            s,
            "<g class=\"legend\"><rect x=\"{bx}\" y=\"{by}\" width=\"230\" height=\"{bh}\" fill=\"white\" fill-opacity=\"0.85\" stroke=\"#999\"/>\
             <line x1=\"{lx}\" x2=\"{lx2}\" y1=\"{ly}\" y2=\"{ly}\" stroke=\"{c}\" stroke-width=\"2.2\"/><text x=\"{tx}\" y=\"{ly4}\">best (mean of the runs)</text>\
             <line x1=\"{lx}\" x2=\"{lx2}\" y1=\"{ly2}\" y2=\"{ly2}\" stroke=\"{c}\" stroke-width=\"1.5\" stroke-dasharray=\"6 4\"/><text x=\"{tx}\" y=\"{ly24}\">mean of the feasible population</text>{bars}</g>",
            bx = svg_num(lx - 6.0),
            by = svg_num(ly - 12.0),
            bh = if self.several_runs() { 58 } else { 40 },
            lx = svg_num(lx),
            lx2 = svg_num(lx + 22.0),
            tx = svg_num(lx + 28.0),
            ly = svg_num(ly),
            ly4 = svg_num(ly + 4.0),
            ly2 = svg_num(ly + 18.0),
            ly24 = svg_num(ly + 22.0),
        );
    }

    /// What the clipping hides: a note when the mean is above the fitness axis in some generations.
    fn clip_note(&self, s: &mut String) {
        let per_gen = &self.stats.per_gen;
        let above: Vec<f64> = per_gen
            .iter()
            .filter_map(|st| avg(&st.mean))
            .filter(|v| *v > self.layout.y_hi)
            .collect();
        if above.is_empty() {
            return;
        }
        let n_mean = per_gen.iter().filter(|st| !st.mean.is_empty()).count();
        let _ = writeln!(
            s,
            "<text class=\"clip-note\" x=\"{}\" y=\"{}\" font-size=\"11\" fill=\"#444\">mean above the axis in {} of {} generations (up to {:.1}: fallen gaits score 20+)</text>",
            svg_num(self.x0 + 4.0),
            svg_num(TOP + MAIN_HEIGHT - 6.0),
            above.len(),
            n_mean,
            above.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
        );
    }

    /// The feasible-share plot under the fitness plot.
    fn feasible_share(&self, s: &mut String) {
        let share_d = self.path(|st| avg(&st.feasible), |v| self.ys(v));
        let _ = writeln!(
            s,
            "<g class=\"share-panel\"><rect x=\"{x0}\" y=\"{sy}\" width=\"{pw}\" height=\"{sh}\" fill=\"none\" stroke=\"#555\"/>\
             <text x=\"{x0}\" y=\"{sty}\" font-size=\"12\">feasible share of the population (mean of the runs)</text>\
             <text x=\"{tx}\" y=\"{t1}\" text-anchor=\"end\">100 %</text><text x=\"{tx}\" y=\"{t5}\" text-anchor=\"end\">50 %</text><text x=\"{tx}\" y=\"{t0}\" text-anchor=\"end\">0 %</text>\
             <line x1=\"{x0}\" x2=\"{x1}\" y1=\"{m}\" y2=\"{m}\" stroke=\"#e4e4e4\"/>\
             <path class=\"feasible\" d=\"{share_d}\" fill=\"none\" stroke=\"{c}\" stroke-width=\"1.8\"/></g>",
            x0 = svg_num(self.x0),
            x1 = svg_num(self.x0 + PANEL_WIDTH),
            sy = svg_num(self.ys(1.0)),
            pw = PANEL_WIDTH,
            sh = svg_num(SHARE_HEIGHT),
            sty = svg_num(self.ys(1.0) - 6.0),
            tx = svg_num(self.x0 - 5.0),
            t1 = svg_num(self.ys(1.0) + 4.0),
            t5 = svg_num(self.ys(0.5) + 4.0),
            t0 = svg_num(self.ys(0.0) + 4.0),
            m = svg_num(self.ys(0.5)),
            c = self.color,
        );
    }

    /// The generation label and the end of the panel's group.
    fn close(&self, s: &mut String) {
        let _ = write!(
            s,
            "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">generation</text>\n</g>\n",
            svg_num(self.x0 + PANEL_WIDTH / 2.0),
            svg_num(self.layout.height - 8.0)
        );
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::run;
    use super::*;

    #[test]
    fn figure_one_panel_per_method_and_no_minmax_claim_for_one_run() {
        let two = fitness_svg_text(&[
            run("tournament", 0, 0.2),
            run("tournament", 1, 0.4),
            run("repair", 0, 0.3),
        ]);
        assert_eq!(two.matches("<g class=\"panel\"").count(), 2);
        assert!(two.contains("data-method=\"tournament\" data-y-scale=\"linear\" data-runs=\"2\""));
        // Two tournament runs: bars and their legend; one repair run: neither.
        let (t, r) = two.split_at(two.find("data-method=\"repair\"").unwrap());
        assert!(t.contains("class=\"minmax\"") && t.contains("min / max of the runs' best"));
        assert!(
            !r.contains("class=\"minmax\"") && !r.contains("min / max"),
            "{r}"
        );
        // The axis is fitted to the best values (0.2 .. 0.6 here) and the means (0.7 .. 0.9) are clipped.
        assert!(two.contains("class=\"y-tick\" data-value=\"0.2\""), "{two}");
        assert!(
            two.contains("mean above the axis in 3 of 3 generations (up to 0.8"),
            "{two}"
        );
        let one = fitness_svg_text(&[run("repair", 0, 0.3)]);
        assert_eq!(one.matches("<g class=\"panel\"").count(), 1);
        assert!(!one.contains("minmax") && one.contains("repair (1 run)"));
    }
}

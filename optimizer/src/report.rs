//! Results in the paper's form: `generations.csv`, `summary.md` (Tables 2 and 3) and `fitness.svg` (Figure 2).

use anyhow::{Context, Result};
use plotters::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A fall as people read it: "fell at 0.78 s: pitch 46.3 deg (limit 40 deg)".
pub fn fall_text(fall: &sim::metrics::Fall, limits: &sim::metrics::FallDetector) -> String {
    use sim::metrics::FallReason;
    let what = match fall.reason {
        FallReason::TrunkTooLow(z) => format!(
            "trunk {z:.3} m above the ground (limit {} m)",
            limits.min_trunk_height
        ),
        FallReason::Roll(r) => format!(
            "roll {:.1} deg (limit {} deg)",
            r.to_degrees(),
            limits.max_roll.to_degrees().round()
        ),
        FallReason::Pitch(p) => format!(
            "pitch {:.1} deg (limit {} deg)",
            p.to_degrees(),
            limits.max_pitch.to_degrees().round()
        ),
    };
    format!("fell at {:.2} s: {what}", fall.time)
}

/// The gait metrics a report shows for a chromosome.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GaitSummary {
    /// Forward velocity (m/s).
    pub velocity: f64,
    /// Vibration (g).
    pub vibration: f64,
    /// Mean wide stability margin (mm).
    pub wsm: f64,
    /// Mean classic static margin (mm).
    pub static_margin: f64,
    /// Fitness (lower is better).
    pub fitness: f64,
    /// Whether the robot fell.
    pub fell: bool,
}

/// One row of `generations.csv`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GenerationRow {
    /// Run index, 0-based in the checkpoint; `generations.csv` shows it counted from 1, like every output.
    pub run: usize,
    /// `tournament` or `repair`.
    pub method: String,
    /// Generation (0 = initial population).
    pub generation: usize,
    /// Best fitness in the population (empty if nothing feasible).
    pub best: Option<f64>,
    /// Mean fitness of the feasible members.
    pub mean: Option<f64>,
    /// Worst fitness of the feasible members.
    pub worst: Option<f64>,
    /// Share of feasible members.
    pub feasible_share: f64,
    /// Simulations run in this run so far.
    pub simulations: u64,
    /// Wall time of this run so far (s).
    pub wall_time_s: f64,
}

/// Everything known about one finished (or partial) run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    /// Run index.
    pub run: usize,
    /// `tournament` or `repair`.
    pub method: String,
    /// Per-generation rows.
    pub rows: Vec<GenerationRow>,
    /// Best chromosome (parameter name, value).
    pub best_params: Option<Vec<(String, f64)>>,
    /// Its metrics.
    pub best: Option<GaitSummary>,
    /// Its metrics re-simulated on the session's check engine (the other physics engine), if any.
    #[serde(default)]
    pub best_check: Option<GaitSummary>,
}

impl RunSummary {
    /// Best fitness at the end of the run.
    pub fn final_best(&self) -> Option<f64> {
        self.best.map(|b| b.fitness)
    }

    /// Wall time of the run (s).
    pub fn wall_time(&self) -> f64 {
        self.rows.last().map(|r| r.wall_time_s).unwrap_or(0.0)
    }
}

/// Writes `generations.csv` (runs numbered from 1).
pub fn write_generations_csv(path: &Path, runs: &[RunSummary]) -> Result<()> {
    let mut w =
        csv::Writer::from_path(path).with_context(|| format!("creating {}", path.display()))?;
    for run in runs {
        for row in &run.rows {
            // Runs are numbered from 1 in every file and message (the index stays 0-based inside).
            w.serialize(GenerationRow {
                run: row.run + 1,
                ..row.clone()
            })?;
        }
    }
    w.flush()?;
    Ok(())
}

fn mean_sd(xs: &[f64]) -> (f64, f64) {
    if xs.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let m = xs.iter().sum::<f64>() / xs.len() as f64;
    let var = if xs.len() > 1 {
        xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (xs.len() - 1) as f64
    } else {
        0.0
    };
    (m, var.sqrt())
}

fn fmt(x: f64, digits: usize) -> String {
    if x.is_finite() {
        format!("{x:.digits$}")
    } else {
        "-".into()
    }
}

fn pct(new: f64, old: f64) -> String {
    if old.abs() > 1e-12 {
        format!("{:+.2} %", 100.0 * (new - old) / old.abs())
    } else {
        "-".into()
    }
}

/// The engines of a session for the cross-check table of `summary.md`: the one optimized on, the one each best
/// gait is re-simulated on, and the hand-tuned gait on the latter.
pub struct EngineCheck<'a> {
    /// Name of the engine the session optimized on (e.g. `tree`).
    pub engine: &'a str,
    /// Name of the check engine (e.g. `rapier`).
    pub check: &'a str,
    /// The hand-tuned gait on the check engine (with a seed gait).
    pub hand_tuned: Option<&'a GaitSummary>,
}

/// `summary.md`: the paper's Table 2 (fitness and time per method) and Table 3 (metrics of the best gait per
/// method), and, when the GA was seeded with the hand-tuned gait, the improvement over it; with `check`, every best
/// gait (and the hand-tuned one) on both engines.
pub fn summary_markdown(
    runs: &[RunSummary],
    hand_tuned: Option<&GaitSummary>,
    header: &str,
    check: Option<&EngineCheck>,
) -> String {
    let mut methods: Vec<&str> = runs.iter().map(|r| r.method.as_str()).collect();
    methods.dedup();
    methods.sort();
    methods.dedup();
    let mut s = String::new();
    s.push_str("# Gait optimization summary\n\n");
    s.push_str(header);
    s.push_str("\n\n## Table 2: fitness of the best gait and time per run\n\n");
    s.push_str("| method | runs | fitness best | mean | SD | time best (s) | mean (s) | SD (s) | mean (h) |\n");
    s.push_str("|---|---|---|---|---|---|---|---|---|\n");
    for m in &methods {
        let of: Vec<&RunSummary> = runs.iter().filter(|r| r.method == *m).collect();
        let fits: Vec<f64> = of.iter().filter_map(|r| r.final_best()).collect();
        let times: Vec<f64> = of.iter().map(|r| r.wall_time()).collect();
        let (fm, fsd) = mean_sd(&fits);
        let (tm, tsd) = mean_sd(&times);
        let fbest = fits.iter().cloned().fold(f64::INFINITY, f64::min);
        let tbest = times.iter().cloned().fold(f64::INFINITY, f64::min);
        s.push_str(&format!(
            "| {m} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
            of.len(),
            fmt(fbest, 4),
            fmt(fm, 4),
            fmt(fsd, 4),
            fmt(tbest, 1),
            fmt(tm, 1),
            fmt(tsd, 1),
            fmt(tm / 3600.0, 4)
        ));
    }
    s.push_str(
        "\nPaper (Table 2): tournament 0.2088 / 0.2817 / 0.0743, 0.0704 h / 0.9721 h / 0.4367 h; ",
    );
    s.push_str("repair 0.2727 / 0.2973 / 0.0212, 3.5350 h / 4.0843 h / 2.0975 h.\n");
    s.push_str("\n## Table 3: the best gait of each method\n\n");
    s.push_str(
        "| method | vibration (g) | velocity (m/s) | WSM (mm) | static margin (mm) | fitness |\n",
    );
    s.push_str("|---|---|---|---|---|---|\n");
    let mut bests = vec![];
    for m in &methods {
        let best = runs
            .iter()
            .filter(|r| r.method == *m)
            .filter_map(|r| r.best.map(|b| (b, r)))
            .min_by(|a, b| a.0.fitness.total_cmp(&b.0.fitness));
        if let Some((b, r)) = best {
            s.push_str(&format!(
                "| {m} | {} | {} | {} | {} | {} |\n",
                fmt(b.vibration, 4),
                fmt(b.velocity, 4),
                fmt(b.wsm, 3),
                fmt(b.static_margin, 3),
                fmt(b.fitness, 4)
            ));
            bests.push((m.to_string(), b, r));
        }
    }
    s.push_str("\nPaper (Table 3): tournament 0.0425 g, 0.0804 m/s, 23.288 mm, 0.2088; ");
    s.push_str("repair 0.0233 g, 0.0500 m/s, 31.253 mm, 0.2727.\n");
    if let Some(h) = hand_tuned {
        s.push_str("\n## Against the hand-tuned gait (the FMU's start values, seeded into the first population)\n\n");
        s.push_str("| gait | vibration (g) | velocity (m/s) | WSM (mm) | static margin (mm) | fitness | velocity change | WSM change | vibration change |\n");
        s.push_str("|---|---|---|---|---|---|---|---|---|\n");
        s.push_str(&format!(
            "| hand-tuned | {} | {} | {} | {} | {} | | | |\n",
            fmt(h.vibration, 4),
            fmt(h.velocity, 4),
            fmt(h.wsm, 3),
            fmt(h.static_margin, 3),
            fmt(h.fitness, 4)
        ));
        for (m, b, _) in &bests {
            s.push_str(&format!(
                "| best {m} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
                fmt(b.vibration, 4),
                fmt(b.velocity, 4),
                fmt(b.wsm, 3),
                fmt(b.static_margin, 3),
                fmt(b.fitness, 4),
                pct(b.velocity, h.velocity),
                pct(b.wsm, h.wsm),
                pct(b.vibration, h.vibration)
            ));
        }
        s.push_str("\nPaper: velocity +40.58 %, WSM +74.44 %, vibration -46.46 %.\n");
    }
    if let Some(c) = check {
        s.push_str(&format!(
            "\n## On both engines: optimized on {}, re-simulated on {}\n\n",
            c.engine, c.check
        ));
        s.push_str(
            "A gait that only works on one engine shows here. Static margin: paws in contact only.\n\n",
        );
        s.push_str("| gait | engine | vibration (g) | velocity (m/s) | WSM (mm) | static margin (mm) | fitness | fell |\n");
        s.push_str("|---|---|---|---|---|---|---|---|\n");
        let mut row = |name: &str, engine: &str, g: Option<&GaitSummary>| match g {
            Some(b) => s.push_str(&format!(
                "| {name} | {engine} | {} | {} | {} | {} | {} | {} |\n",
                fmt(b.vibration, 4),
                fmt(b.velocity, 4),
                fmt(b.wsm, 3),
                fmt(b.static_margin, 3),
                fmt(b.fitness, 4),
                if b.fell { "yes" } else { "no" }
            )),
            None => s.push_str(&format!(
                "| {name} | {engine} | | | | | not simulated | |\n"
            )),
        };
        if let Some(h) = hand_tuned {
            row("hand-tuned", c.engine, Some(h));
            row("hand-tuned", c.check, c.hand_tuned);
        }
        for (m, b, r) in &bests {
            let name = format!("best {m}");
            row(&name, c.engine, Some(b));
            row(&name, c.check, r.best_check.as_ref());
        }
    }
    s.push_str("\n## Best parameters\n\n");
    for (m, _, r) in &bests {
        if let Some(p) = &r.best_params {
            let list: Vec<String> = p.iter().map(|(k, v)| format!("{k} = {v:.4}")).collect();
            s.push_str(&format!("- {m} (run {}): {}\n", r.run + 1, list.join(", ")));
        }
    }
    s
}

/// `fitness.svg`: per method, the best and the mean fitness per generation averaged over the runs, with bars
/// from the minimum to the maximum over the runs (the paper's Figure 2).
pub fn fitness_svg(path: &Path, runs: &[RunSummary]) -> Result<()> {
    let mut methods: Vec<&str> = runs.iter().map(|r| r.method.as_str()).collect();
    methods.sort();
    methods.dedup();
    let generations = runs.iter().map(|r| r.rows.len()).max().unwrap_or(0);
    // series[method] = per generation (best values over runs, mean values over runs)
    let mut series = vec![];
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for m in &methods {
        let mut per_gen = vec![];
        for g in 0..generations {
            let best: Vec<f64> = runs
                .iter()
                .filter(|r| r.method == *m)
                .filter_map(|r| r.rows.get(g).and_then(|row| row.best))
                .collect();
            let mean: Vec<f64> = runs
                .iter()
                .filter(|r| r.method == *m)
                .filter_map(|r| r.rows.get(g).and_then(|row| row.mean))
                .collect();
            for v in best.iter().chain(mean.iter()) {
                lo = lo.min(*v);
                hi = hi.max(*v);
            }
            per_gen.push((best, mean));
        }
        series.push((m.to_string(), per_gen));
    }
    if !(lo.is_finite() && lo > 0.0) {
        lo = 0.1;
        hi = 1.0;
    }
    // Fitness is positive; fallen gaits score ~20x the good ones, so a log axis keeps both readable.
    let (lo, hi) = (lo / 1.1, (hi * 1.1).max(lo * 1.5));
    let root = SVGBackend::new(path, (900, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| anyhow::anyhow!("{e}"))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "Fitness per generation (best and mean, min/max over runs)",
            ("sans-serif", 20),
        )
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0f64..(generations.max(2) - 1) as f64, (lo..hi).log_scale())
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    chart
        .configure_mesh()
        .x_desc("generation")
        .y_desc("fitness (lower is better, log scale)")
        .draw()
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let colors = [
        RGBColor(200, 40, 40),
        RGBColor(30, 90, 200),
        RGBColor(30, 150, 60),
    ];
    for (i, (m, per_gen)) in series.iter().enumerate() {
        let c = colors[i % colors.len()];
        let avg = |v: &Vec<f64>| (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64);
        let best_line: Vec<(f64, f64)> = per_gen
            .iter()
            .enumerate()
            .filter_map(|(g, (b, _))| avg(b).map(|y| (g as f64, y)))
            .collect();
        let mean_line: Vec<(f64, f64)> = per_gen
            .iter()
            .enumerate()
            .filter_map(|(g, (_, mm))| avg(mm).map(|y| (g as f64, y)))
            .collect();
        chart
            .draw_series(LineSeries::new(best_line, c.stroke_width(2)))
            .map_err(|e| anyhow::anyhow!("{e}"))?
            .label(format!("{m}: best"))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
        chart
            .draw_series(LineSeries::new(mean_line, c.mix(0.5).stroke_width(1)))
            .map_err(|e| anyhow::anyhow!("{e}"))?
            .label(format!("{m}: mean"))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.mix(0.5)));
        let bars = per_gen.iter().enumerate().filter_map(|(g, (b, _))| {
            if b.len() < 2 {
                return None;
            }
            let lo = b.iter().cloned().fold(f64::INFINITY, f64::min);
            let hi = b.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            Some(PathElement::new(
                vec![(g as f64, lo), (g as f64, hi)],
                c.mix(0.6).stroke_width(1),
            ))
        });
        chart
            .draw_series(bars)
            .map_err(|e| anyhow::anyhow!("{e}"))?;
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    root.present().map_err(|e| anyhow::anyhow!("{e}"))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(method: &str, run: usize, fit: f64) -> RunSummary {
        RunSummary {
            run,
            method: method.into(),
            rows: (0..3)
                .map(|g| GenerationRow {
                    run,
                    method: method.into(),
                    generation: g,
                    best: Some(fit + (2 - g) as f64 * 0.1),
                    mean: Some(fit + 0.5),
                    worst: Some(fit + 1.0),
                    feasible_share: 0.5,
                    simulations: 10 * (g as u64 + 1),
                    wall_time_s: 2.0 * (g as f64 + 1.0),
                })
                .collect(),
            best_params: Some(vec![("muFL".into(), 100.0)]),
            best: Some(GaitSummary {
                velocity: 0.05,
                vibration: 0.03,
                wsm: 20.0,
                static_margin: 10.0,
                fitness: fit,
                fell: false,
            }),
            best_check: None,
        }
    }

    #[test]
    fn falls_read_as_sentences() {
        use sim::metrics::{Fall, FallDetector, FallReason};
        let d = FallDetector::default();
        let f = |reason, time| fall_text(&Fall { reason, time }, &d);
        assert_eq!(
            f(FallReason::Pitch(46.3f64.to_radians()), 0.78),
            "fell at 0.78 s: pitch 46.3 deg (limit 40 deg)"
        );
        assert_eq!(
            f(FallReason::Roll(-0.75), 3.3),
            "fell at 3.30 s: roll -43.0 deg (limit 40 deg)"
        );
        assert_eq!(
            f(FallReason::TrunkTooLow(0.0612), 10.02),
            "fell at 10.02 s: trunk 0.061 m above the ground (limit 0.07 m)"
        );
    }

    #[test]
    fn table2_statistics() {
        let runs = vec![
            run("tournament", 0, 0.2),
            run("tournament", 1, 0.4),
            run("repair", 0, 0.3),
        ];
        let md = summary_markdown(&runs, None, "", None);
        // mean 0.3, SD of (0.2, 0.4) = 0.1414
        assert!(
            md.contains("| tournament | 2 | 0.2000 | 0.3000 | 0.1414 | 6.0 | 6.0 | 0.0 |"),
            "{md}"
        );
        assert!(
            md.contains("| repair | 1 | 0.3000 | 0.3000 | 0.0000 |"),
            "{md}"
        );
    }

    #[test]
    fn improvement_over_hand_tuned() {
        let runs = vec![run("tournament", 0, 0.2)];
        let hand = GaitSummary {
            velocity: 0.04,
            vibration: 0.06,
            wsm: 10.0,
            static_margin: 5.0,
            fitness: 0.5,
            fell: false,
        };
        let md = summary_markdown(&runs, Some(&hand), "", None);
        assert!(
            md.contains("+25.00 %") && md.contains("+100.00 %") && md.contains("-50.00 %"),
            "{md}"
        );
        assert!(!md.contains("On both engines"));
    }

    #[test]
    fn both_engines_table_has_a_row_per_engine() {
        let mut best = run("tournament", 0, 0.2);
        best.best_check = Some(GaitSummary {
            velocity: 0.045,
            vibration: 0.035,
            wsm: 19.0,
            static_margin: -2.5,
            fitness: 0.25,
            fell: false,
        });
        let runs = vec![best, run("repair", 0, 0.3)];
        let hand = GaitSummary {
            velocity: 0.04,
            vibration: 0.06,
            wsm: 10.0,
            static_margin: 5.0,
            fitness: 0.5,
            fell: false,
        };
        let check = EngineCheck {
            engine: "tree",
            check: "rapier",
            hand_tuned: None,
        };
        let md = summary_markdown(&runs, Some(&hand), "", Some(&check));
        assert!(
            md.contains("optimized on tree, re-simulated on rapier"),
            "{md}"
        );
        assert!(
            md.contains(
                "| best tournament | tree | 0.0300 | 0.0500 | 20.000 | 10.000 | 0.2000 | no |"
            ),
            "{md}"
        );
        assert!(
            md.contains(
                "| best tournament | rapier | 0.0350 | 0.0450 | 19.000 | -2.500 | 0.2500 | no |"
            ),
            "{md}"
        );
        assert!(
            md.contains("| best repair | rapier | | | | | not simulated | |"),
            "{md}"
        );
        assert!(
            md.contains("| hand-tuned | rapier | | | | | not simulated | |"),
            "{md}"
        );
    }

    #[test]
    fn svg_and_csv_are_written() {
        let dir = tempfile::tempdir().unwrap();
        let runs = vec![run("tournament", 0, 0.2), run("tournament", 1, 0.4)];
        fitness_svg(&dir.path().join("f.svg"), &runs).unwrap();
        let svg = std::fs::read_to_string(dir.path().join("f.svg")).unwrap();
        assert!(svg.contains("<svg") && svg.contains("tournament: best"));
        write_generations_csv(&dir.path().join("g.csv"), &runs).unwrap();
        let csv = std::fs::read_to_string(dir.path().join("g.csv")).unwrap();
        assert_eq!(csv.lines().count(), 7);
        assert!(csv.starts_with(
            "run,method,generation,best,mean,worst,feasible_share,simulations,wall_time_s"
        ));
    }
}

//! `summary.md`: the paper's Tables 2 and 3, the comparison with the hand-tuned gait, the cross-check on
//! both engines, and the best parameters.

use crate::method::Method;

use super::{GaitSummary, RunSummary};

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

/// The metric columns every table of a gait shares: vibration, velocity, WSM, static margin, fitness.
fn metric_cells(g: &GaitSummary) -> String {
    format!(
        "{} | {} | {} | {} | {}",
        fmt(g.vibration, 4),
        fmt(g.velocity, 4),
        fmt(g.wsm, 3),
        fmt(g.static_margin, 3),
        fmt(g.fitness, 4)
    )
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
/// gait (and the hand-tuned one) on both engines. Methods are listed in [`Method`]'s order (repair,
/// tournament).
pub fn summary_markdown(
    runs: &[RunSummary],
    hand_tuned: Option<&GaitSummary>,
    header: &str,
    check: Option<&EngineCheck>,
) -> String {
    let mut methods: Vec<Method> = runs.iter().map(|r| r.method).collect();
    methods.sort();
    methods.dedup();
    let bests = best_of_each(runs, &methods);
    let mut s = String::new();
    s.push_str("# Gait optimization summary\n\n");
    s.push_str(header);
    table2(&mut s, runs, &methods);
    table3(&mut s, &bests);
    if let Some(h) = hand_tuned {
        against_hand_tuned(&mut s, h, &bests);
    }
    if let Some(c) = check {
        on_both_engines(&mut s, c, hand_tuned, &bests);
    }
    best_parameters(&mut s, &bests);
    s
}

/// The best run of a method and its metrics.
type Best<'a> = (Method, GaitSummary, &'a RunSummary);

/// The best run of each of `methods` (that has one), in that order.
fn best_of_each<'a>(runs: &'a [RunSummary], methods: &[Method]) -> Vec<Best<'a>> {
    methods
        .iter()
        .filter_map(|&m| {
            runs.iter()
                .filter(|r| r.method == m)
                .filter_map(|r| r.best.map(|b| (m, b, r)))
                .min_by(|a, b| a.1.fitness.total_cmp(&b.1.fitness))
        })
        .collect()
}

/// Table 2: per method the runs' best fitness and their wall times.
fn table2(s: &mut String, runs: &[RunSummary], methods: &[Method]) {
    s.push_str("\n\n## Table 2: fitness of the best gait and time per run\n\n");
    s.push_str("| method | runs | fitness best | mean | SD | time best (s) | mean (s) | SD (s) | mean (h) |\n");
    s.push_str("|---|---|---|---|---|---|---|---|---|\n");
    for &m in methods {
        let of: Vec<&RunSummary> = runs.iter().filter(|r| r.method == m).collect();
        let fits: Vec<f64> = of.iter().filter_map(|r| r.final_best()).collect();
        let times: Vec<f64> = of.iter().map(|r| r.wall_time()).collect();
        let (fm, fsd) = mean_sd(&fits);
        let (tm, tsd) = mean_sd(&times);
        let fbest = fits.iter().cloned().fold(f64::INFINITY, f64::min);
        let tbest = times.iter().cloned().fold(f64::INFINITY, f64::min);
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
            m.name(),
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
}

/// Table 3: the metrics of each method's best gait.
fn table3(s: &mut String, bests: &[Best]) {
    s.push_str("\n## Table 3: the best gait of each method\n\n");
    s.push_str(
        "| method | vibration (g) | velocity (m/s) | WSM (mm) | static margin (mm) | fitness |\n",
    );
    s.push_str("|---|---|---|---|---|---|\n");
    for (m, b, _) in bests {
        s.push_str(&format!("| {} | {} |\n", m.name(), metric_cells(b)));
    }
    s.push_str("\nPaper (Table 3): tournament 0.0425 g, 0.0804 m/s, 23.288 mm, 0.2088; ");
    s.push_str("repair 0.0233 g, 0.0500 m/s, 31.253 mm, 0.2727.\n");
}

/// The best gaits against the hand-tuned one `h`, in per cent.
fn against_hand_tuned(s: &mut String, h: &GaitSummary, bests: &[Best]) {
    s.push_str("\n## Against the hand-tuned gait (the FMU's start values, seeded into the first population)\n\n");
    s.push_str("| gait | vibration (g) | velocity (m/s) | WSM (mm) | static margin (mm) | fitness | velocity change | WSM change | vibration change |\n");
    s.push_str("|---|---|---|---|---|---|---|---|---|\n");
    s.push_str(&format!("| hand-tuned | {} | | | |\n", metric_cells(h)));
    for (m, b, _) in bests {
        s.push_str(&format!(
            "| best {} | {} | {} | {} | {} |\n",
            m.name(),
            metric_cells(b),
            pct(b.velocity, h.velocity),
            pct(b.wsm, h.wsm),
            pct(b.vibration, h.vibration)
        ));
    }
    s.push_str("\nPaper: velocity +40.58 %, WSM +74.44 %, vibration -46.46 %.\n");
}

/// Every best gait (and the hand-tuned one) on the engine optimized on and on the check engine.
fn on_both_engines(
    s: &mut String,
    c: &EngineCheck,
    hand_tuned: Option<&GaitSummary>,
    bests: &[Best],
) {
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
            "| {name} | {engine} | {} | {} |\n",
            metric_cells(b),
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
    for (m, b, r) in bests {
        let name = format!("best {}", m.name());
        row(&name, c.engine, Some(b));
        row(&name, c.check, r.best_check.as_ref());
    }
}

/// The parameters of each method's best gait (4 decimals; `optimizer replay` reads them back).
fn best_parameters(s: &mut String, bests: &[Best]) {
    s.push_str("\n## Best parameters\n\n");
    for (m, _, r) in bests {
        if let Some(p) = &r.best_params {
            let list: Vec<String> = p.iter().map(|(k, v)| format!("{k} = {v:.4}")).collect();
            s.push_str(&format!(
                "- {} (run {}): {}\n",
                m.name(),
                r.run + 1,
                list.join(", ")
            ));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::run;
    use super::*;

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
}

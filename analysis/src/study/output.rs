//! What a study writes: `study.json` (every summary and test), `trials.csv` and `curves.csv`
//! (one row per trial, and per trial and window, for pandas, polars or R), `study.md` (the
//! tables as Markdown, as printed), and the figures.

use super::analysis::{ClaimReport, ConditionReport, PointReport, StudyReport};
use super::stats::Summary;
use super::{PointTrials, StudyPlan};
use crate::experiment::ExperimentError;
use crate::plots;
use std::path::{Path, PathBuf};

/// The claims drawn in the sweep figure, with the effect's caption.
const SWEPT_EFFECTS: [(&str, &str); 2] = [
    ("human-feedback-helps", "fixed+human − fixed, last-5k MAE (rad)"),
    ("human-learns", "human − still arm, last-5k MAE (rad)"),
];

/// Writes every output of a study into `out` and returns the files written.
pub fn write(
    out: &Path,
    report: &StudyReport,
    trials: &[PointTrials],
) -> Result<Vec<PathBuf>, ExperimentError> {
    let io = |path: &Path, what| {
        let path = path.to_path_buf();
        move |source| ExperimentError::Io { path, what, source }
    };
    std::fs::create_dir_all(out).map_err(io(out, "cannot create"))?;
    let mut written = Vec::new();
    let json = out.join("study.json");
    let mut text = serde_json::to_string_pretty(report).expect("plain data serializes");
    text.push('\n');
    acrl_shared::storage::write_atomic(&json, text.as_bytes()).map_err(io(&json, "cannot write"))?;
    written.push(json);
    for (name, f) in [("trials.csv", trials_csv as CsvWriter), ("curves.csv", curves_csv)] {
        let path = out.join(name);
        let csv_err = |e: csv::Error| ExperimentError::Io {
            path: path.clone(),
            what: "cannot write",
            source: e.into(),
        };
        let mut w = csv::Writer::from_path(&path).map_err(csv_err)?;
        f(&mut w, &report.sweep_keys, trials).map_err(csv_err)?;
        w.flush().map_err(io(&path, "cannot write"))?;
        written.push(path);
    }
    let md = out.join("study.md");
    std::fs::write(&md, markdown(report)).map_err(io(&md, "cannot write"))?;
    written.push(md);
    let plot = |path: PathBuf, r: Result<(), plots::PlotError>| r.map(|()| path);
    if let Some(first) = report.points.first() {
        let path = out.join("figure3.png");
        let title = format!("Mean absolute angle error, {} steps per trial ({})", report.steps, first.label);
        written.push(plot(
            path.clone(),
            plots::figure3(&path, &title, &bars(first), "95% confidence interval"),
        )?);
        let path = out.join("learning_curves.png");
        let title = format!("Learning curves, mean and 95% confidence band ({})", first.label);
        written.push(plot(path.clone(), plots::learning_curves(&path, &title, &bands(first)))?);
    }
    if !report.sweep_keys.is_empty() {
        let path = out.join("sweep.png");
        let (panels, cols) = sweep_panels(report);
        let title = "Effects over the sweep, pooled over the blocks, with 95% confidence intervals";
        written.push(plot(path.clone(), plots::sweep_effects(&path, title, &panels, cols))?);
    }
    Ok(written)
}

type CsvWriter = fn(&mut csv::Writer<std::fs::File>, &[String], &[PointTrials]) -> Result<(), csv::Error>;

/// The point's index and its value of every swept key (empty where the point leaves it).
fn point_fields(p: usize, keys: &[String], trials: &PointTrials) -> Vec<String> {
    let values = keys.iter().map(|k| trials.point.value(k).unwrap_or("").to_string());
    std::iter::once(p.to_string()).chain(values).collect()
}

fn header(keys: &[String], rest: &[&str]) -> Vec<String> {
    let fixed = ["point"].into_iter().map(String::from);
    fixed.chain(keys.iter().cloned()).chain(rest.iter().map(|s| s.to_string())).collect()
}

fn trials_csv(
    w: &mut csv::Writer<std::fs::File>,
    keys: &[String],
    points: &[PointTrials],
) -> Result<(), csv::Error> {
    let rest = [
        "condition",
        "block",
        "seed",
        "mae_all",
        "mae_last10k",
        "mae_last5k",
        "convergence_step",
        "presses_positive",
        "presses_negative",
        "reward_size",
        "learner_digest",
    ];
    // With several joints, each joint's MAEs after the arm's.
    let joints = points.first().map_or(&[][..], |p| &p.joints[..]);
    let mut head = header(keys, &rest);
    head.extend(joints.iter().flat_map(|n| [format!("mae_all_{n}"), format!("mae_last5k_{n}")]));
    w.write_record(head)?;
    for (p, trials) in points.iter().enumerate() {
        for t in &trials.trials {
            let mut row = point_fields(p, keys, trials);
            row.extend([
                t.condition.name(),
                t.block.to_string(),
                t.seed.to_string(),
                t.mae.mae_all.to_string(),
                t.mae.mae_last10k.to_string(),
                t.mae.mae_last5k.to_string(),
                t.convergence_step.to_string(),
                t.presses.map_or(String::new(), |p| p.positive.to_string()),
                t.presses.map_or(String::new(), |p| p.negative.to_string()),
                t.reward_size.map_or(String::new(), |r| r.to_string()),
                t.learner_digest.clone().unwrap_or_default(),
            ]);
            row.extend(t.joint_maes.iter().flat_map(|m| [m.mae_all.to_string(), m.mae_last5k.to_string()]));
            w.write_record(row)?;
        }
    }
    Ok(())
}

fn curves_csv(
    w: &mut csv::Writer<std::fs::File>,
    keys: &[String],
    points: &[PointTrials],
) -> Result<(), csv::Error> {
    w.write_record(header(keys, &["condition", "block", "seed", "window_end_step", "mae"]))?;
    for (p, trials) in points.iter().enumerate() {
        for t in &trials.trials {
            for (i, mae) in t.curve.iter().enumerate() {
                let mut row = point_fields(p, keys, trials);
                let end = (i as u64 + 1) * super::curve::WINDOW;
                row.extend([
                    t.condition.name(),
                    t.block.to_string(),
                    t.seed.to_string(),
                    end.to_string(),
                    mae.to_string(),
                ]);
                w.write_record(row)?;
            }
        }
    }
    Ok(())
}

fn bars(p: &PointReport) -> Vec<plots::Bars> {
    p.conditions
        .iter()
        .map(|c| {
            let s = [c.mae_all, c.mae_last10k, c.mae_last5k];
            plots::Bars {
                label: format!("{} (n = {})", c.condition, c.mae_all.n),
                mean: s.map(|s| s.mean),
                low: s.map(|s| s.ci95[0]),
                high: s.map(|s| s.ci95[1]),
            }
        })
        .collect()
}

fn bands(p: &PointReport) -> Vec<plots::Band> {
    p.conditions
        .iter()
        .map(|c| {
            let w = c.curve.window_steps as f64;
            plots::Band {
                label: format!("{} (n = {})", c.condition, c.mae_all.n),
                x: (0..c.curve.mean.len()).map(|i| (i as f64 + 0.5) * w).collect(),
                mean: c.curve.mean.clone(),
                low: c.curve.low.clone(),
                high: c.curve.high.clone(),
                dashed: c.floor,
            }
        })
        .collect()
}

/// One panel per swept key and effect, a row per key, and the number of effects (columns).
fn sweep_panels(report: &StudyReport) -> (Vec<plots::SweepPanel>, usize) {
    let effects: Vec<(&str, &str)> = SWEPT_EFFECTS
        .into_iter()
        .filter(|(id, _)| report.points.iter().any(|p| p.claim(id).is_some()))
        .collect();
    let mut panels = Vec::new();
    for key in &report.sweep_keys {
        for &(id, caption) in &effects {
            let points = report
                .points
                .iter()
                .filter_map(|p| {
                    let value = p.values.iter().find(|(k, _)| k == key)?.1.clone();
                    let others: Vec<String> =
                        p.values.iter().filter(|(k, _)| k != key).map(|(k, v)| format!("{k}={v}")).collect();
                    let c = &p.claim(id)?.pooled;
                    Some(plots::Effect { value, series: others.join(", "), diff: c.diff, ci95: c.ci95 })
                })
                .collect();
            panels.push(plots::SweepPanel { key: key.clone(), effect: caption.to_string(), points });
        }
    }
    (panels, effects.len())
}

/// Every table of the report, as Markdown.
pub fn markdown(report: &StudyReport) -> String {
    let seeds: Vec<String> = report.blocks.iter().map(|[a, b]| format!("{a}-{b}")).collect();
    let mut s = format!(
        "{} trial(s) per condition in each of {} seed block(s) ({}), {} steps per trial; \
         a claim holds where it does at p < {} in every block.\n",
        report.trials_per_block,
        report.blocks.len(),
        seeds.join(", "),
        report.steps,
        report.alpha
    );
    let [c0, c1] = report.calibration_block;
    if report.points.len() > 1 {
        s += &format!("\n{}", sweep_table(report));
    }
    for p in &report.points {
        if report.points.len() > 1 {
            s += &format!("\n### {}\n", p.label);
        }
        s += &format!("\n{}\n{}", conditions_table(&p.conditions), claims_table(&p.claims, report));
        if !p.joints.is_empty() {
            s += &format!(
                "\nEach joint's MAE (the table above is the arm's: the mean over the joints):\n\n{}",
                joints_table(p)
            );
        }
        if !p.matched_scales.is_empty() {
            let scales: Vec<String> = p
                .matched_scales
                .iter()
                .map(|m| {
                    format!(
                        "{} x {:.4} (mean |r| {:.4} against {:.4})",
                        m.control, m.fixed_scale, m.reward_size, m.fixed_reward_size
                    )
                })
                .collect();
            s += &format!(
                "\nMatched controls, the fixed reward times the ratio of mean reward sizes on seeds {c0}-{c1}: {}.\n",
                scales.join("; ")
            );
        }
    }
    s
}

fn cell(x: Summary, digits: usize) -> String {
    if x.n > 1 {
        format!("{:.d$} [{:.d$}, {:.d$}]", x.mean, x.ci95[0], x.ci95[1], d = digits)
    } else {
        format!("{:.d$}", x.mean, d = digits)
    }
}

/// The Figure 3 table with its intervals, the convergence steps and the presses.
pub fn conditions_table(conditions: &[ConditionReport]) -> String {
    let mut s = String::from(
        "| Condition | Trials | MAE all (rad) | MAE last 10k | MAE last 5k | Trial settled after (steps) | Mean curve settled after | Presses per trial | Mean reward size |\n\
         |---|---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for c in conditions {
        let presses = c.presses.map_or("–".into(), |p| cell(p, 0));
        let size = c.reward_size.map_or("–".into(), |r| format!("{:.4}", r.mean));
        s += &format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
            c.condition,
            c.mae_all.n,
            cell(c.mae_all, 4),
            cell(c.mae_last10k, 4),
            cell(c.mae_last5k, 4),
            cell(c.convergence_step, 0),
            c.mean_curve_convergence_step,
            presses,
            size
        );
    }
    s
}

/// Each joint's MAE over all ticks and the last 5k, per condition.
pub fn joints_table(p: &PointReport) -> String {
    let mut s = String::from("| Condition |");
    let mut rule = String::from("|---|");
    for name in &p.joints {
        s += &format!(" {name}: MAE all | {name}: last 5k |");
        rule += "---:|---:|";
    }
    s += &format!("\n{rule}\n");
    for c in &p.conditions {
        s += &format!("| {} |", c.condition);
        for j in &c.joints {
            s += &format!(" {} | {} |", cell(j.mae_all, 4), cell(j.mae_last5k, 4));
        }
        s += "\n";
    }
    s
}

fn p_value(p: f64) -> String {
    if p < 1e-3 { format!("{p:.0e}") } else { format!("{p:.3}") }
}

/// The verdict table: each claim with its pooled effect, its p-value per block and its verdict.
pub fn claims_table(claims: &[ClaimReport], report: &StudyReport) -> String {
    let firsts: Vec<String> = report.blocks.iter().map(|[a, _]| a.to_string()).collect();
    let mut s = format!(
        "| Claim | Source | Test | Difference, pooled [95% CI] | Cohen's d | p per block (seeds from {}) | Verdict |\n\
         |---|---|---|---:|---:|---:|---|\n",
        firsts.join(", ")
    );
    for c in claims {
        let digits = if c.test.starts_with("last-5k") { 4 } else { 0 };
        let ps: Vec<String> = c.blocks.iter().map(|b| p_value(b.test.p)).collect();
        s += &format!(
            "| {} | {} | {} | {:.d$} [{:.d$}, {:.d$}] | {:.2} | {} | **{}** |\n",
            c.claim,
            c.source,
            c.test,
            c.pooled.diff,
            c.pooled.ci95[0],
            c.pooled.ci95[1],
            c.pooled.d,
            ps.join(", "),
            c.verdict.name(),
            d = digits
        );
    }
    s
}

/// Per sweep point, the two swept effects with their verdicts.
fn sweep_table(report: &StudyReport) -> String {
    let mut s = String::from("| Point |");
    let mut rule = String::from("|---|");
    for (_, caption) in SWEPT_EFFECTS {
        s += &format!(" {caption} [95% CI] | verdict |");
        rule += "---:|---|";
    }
    s += &format!("\n{rule}\n");
    for p in &report.points {
        s += &format!("| {} |", p.label);
        for (id, _) in SWEPT_EFFECTS {
            s += &match p.claim(id) {
                Some(c) => format!(
                    " {:.4} [{:.4}, {:.4}] | {} |",
                    c.pooled.diff,
                    c.pooled.ci95[0],
                    c.pooled.ci95[1],
                    c.verdict.name()
                ),
                None => " – | – |".into(),
            };
        }
        s.push('\n');
    }
    s
}

/// A plan's one-line description, for the log.
pub fn describe(plan: &StudyPlan, points: usize) -> String {
    let all = plan.all_conditions();
    let controls = all.iter().filter(|c| matches!(c, super::Condition::Matched(_))).count();
    format!(
        "acrl study ({} design): {} point(s) x {} condition(s) + {} matched control(s) + {} floors x {} block(s) x {} trial(s) x {} steps, {} worker(s)",
        plan.design.name(),
        points,
        plan.conditions.len(),
        controls,
        super::floors::Floor::ALL.len(),
        plan.blocks,
        plan.trials,
        plan.steps,
        plan.jobs
    )
}

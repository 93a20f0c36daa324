//! `docs/metrics.md`: every metric of the descriptor table, with what planning and
//! execution mean, made from the table itself so the documented metrics are the ones the
//! files carry.

use super::metric::{Better, Fold, Level, Metrics};

/// The definitions of the two levels, as every output counts them (the code's own words
/// are in `experiment/record.rs`).
const ACCOUNTING: &str = "\
## Planning and execution

- **Planning** is the paper's simulated level. On a static map it is the route the planner \
learned (its greedy roll-out after learning). On a map with dynamic obstacles it is the walk \
on the grid among the patrols, the planner deciding online at every cell. Planning succeeds \
(`planning_success`, Eq. 6) when that route or walk reaches the goal with no collision; its \
path (`path_length`, `turns`) is the route or the walk, and a collision ends the walk at the \
collision cell.
- **Execution** is the paper's real-world level: the robot drives the route the planner \
*learned*, with the planner online (DOQL distorts and optimises around the live patrols; QL \
and A* follow their table and wait). It runs whenever the learned route reaches the goal, \
whatever the grid walk met; a learned route that does not reach the goal is executed as a \
failure (`no plan`), so execution rates are over every run. Execution succeeds \
(`execution_success`) when the robot reaches the target area with no collision within the \
time limit.
- So on a dynamic map a run can fail at planning (its walk met a patrol) and succeed at \
execution (the robot, avoiding the patrols, got through): the levels measure different \
things and neither is conditioned on the other.
- `paths.csv` draws them apart: `learned` (the route driven), `walked` (the grid walk, \
dynamic maps only) and `travelled` (the robot's trajectory).

";

/// The Markdown of `docs/metrics.md`.
pub fn reference(metrics: Metrics) -> String {
    let mut out = String::from(
        "# Metrics\n\n\
         Generated from the metric descriptors in the code\n\
         (`crates/engine/src/experiment/metrics/descriptor.rs`; `cargo test --lib metrics_doc`\n\
         checks this file, `AMRLAB_BLESS=1 cargo test --lib metrics_doc` rewrites it). Every\n\
         metric is a `results.csv` column per run; one with a summary is also a key of\n\
         `results.json`'s `planners[].planning` or `.execution`, a table of `--format table`,\n\
         a `[paper]` key, and, where marked, a bar figure of `amrlab plot`.\n\n",
    );
    out.push_str(ACCOUNTING);
    out.push_str(
        "## Summaries\n\n\
         A rate is the share of the level's runs whose value is not 0: every run at planning\n\
         level, every executed run (which is every run) at execution level. A statistic is\n\
         {`n` (runs with a value), `mean`, `std` (sample, n - 1), `min`, `max`} over the runs\n\
         its *over* column names. Improvement % = (baseline - reference) / baseline x 100 in\n\
         each baseline's row where lower is better (the paper's form), and the reference's\n\
         gain the other way round where higher is better. A value no run measured is `null`,\n\
         an empty field, `n/a`.\n\n",
    );
    for level in Level::ALL {
        out.push_str(&format!(
            "## {}\n\n\
             | column | summary key | unit | over | better | improvement % | figure | meaning |\n\
             | --- | --- | --- | --- | --- | --- | --- | --- |\n",
            match level {
                Level::Planning => "Planning level",
                Level::Execution => "Execution level (experiments with `[execution]`)",
            }
        ));
        for m in metrics.iter().filter(|m| m.level == level) {
            let (key, over) = match m.fold {
                Fold::Rate => (format!("`{}`", m.key), "all runs".to_string()),
                Fold::Stat(_) => (
                    format!("`{}`", m.key),
                    m.over_text().unwrap_or("runs with a value").to_string(),
                ),
                Fold::PerRun => ("(per run only)".into(), String::new()),
            };
            let better = match m.better {
                Better::Lower => "lower",
                Better::Higher => "higher",
                Better::Neither => "",
            };
            let yes = |b: bool| if b { "yes" } else { "" };
            let dynamic = if m.dynamic_only {
                " Shown on maps with dynamic obstacles."
            } else {
                ""
            };
            out.push_str(&format!(
                "| `{}` | {key} | {} | {over} | {better} | {} | {} | {}.{dynamic} |\n",
                m.column,
                m.unit,
                yes(m.improvement),
                if m.figure {
                    m.figure_stem()
                } else {
                    String::new()
                },
                m.doc,
            ));
        }
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::metrics::METRICS;

    #[test]
    fn metrics_doc_is_up_to_date() {
        crate::assert_generated_doc("docs/metrics.md", &reference(METRICS), "metrics_doc");
    }
}

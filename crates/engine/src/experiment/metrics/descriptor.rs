//! The metric descriptors: every per-run value of the results, described once. The CSV
//! writer, the tables, `results.json`'s summaries, the `[paper]` keys, the bar figures and
//! `docs/metrics.md` all read [`METRICS`]; none of them names a metric of its own.

use super::metric::{Fold, Kind, Level, Metric, Metrics, Over};

fn flag(b: bool) -> Option<f64> {
    Some(f64::from(u8::from(b)))
}

fn count(n: impl Into<f64>) -> Option<f64> {
    Some(n.into())
}

use Fold::{PerRun, Rate, Stat};
use Kind::{Count, Flag, Real};
use Level::{Execution, Planning};
use Over::{All, Drove, Successful};

pub const PLANNING_SUCCESS: Metric = Metric::new(Planning, "planning_success", Flag, Rate, |r| {
    flag(r.planning.success)
})
.key("success_rate")
.label("Success rate", "successful runs / runs, Eq. 6")
.doc(
    "reached the goal with no collision (Eq. 6): the learned route on a static map, \
     the grid walk among the patrols on a dynamic one",
)
.higher_better()
.decimals(2)
.figure()
.paper_tables(11, 18);

pub const PATH_LENGTH: Metric = Metric::new(Planning, "path_length", Real, Stat(Successful), |r| {
    r.planning.path_length
})
.label("Path length", "cells")
.doc(
    "Eq. 5 over the planning path (1 a straight move, sqrt 2 a diagonal one): the \
     learned route, or on a dynamic map the walk",
)
.lower_better()
.improvement()
.decimals(3)
.figure()
.paper_tables(9, 16);

pub const PLANNING_TIME: Metric = Metric::new(Planning, "planning_time_s", Real, Stat(All), |r| {
    Some(r.planning.planning_time_s)
})
.label("Planning time", "CPU s of learning")
.doc("CPU time of learning")
.lower_better()
.improvement()
.decimals(3)
.shown_in("CPU ms of learning", 1e3)
.figure()
.paper_tables(7, 14);

pub const DECISION_TIME: Metric = Metric::new(Planning, "decision_time_s", Real, Stat(All), |r| {
    r.planning.decision_time_s
})
.label(
    "Online decision time",
    "CPU s per decision among the patrols",
)
.doc(
    "mean CPU time of one online decision of the grid walk among the patrols \
     (dynamic maps; the paper's Table 14 does not say whether it times this or \
     learning)",
)
.lower_better()
.improvement()
.decimals(2)
.shown_in("CPU µs per decision among the patrols", 1e6)
.dynamic_only()
.figure()
.paper_tables(14, 14);

pub const EPISODES: Metric = Metric::new(Planning, "episodes", Count, Stat(All), |r| {
    count(r.planning.episodes)
})
.label("Episodes", "learning episodes")
.doc("learning episodes (0 for A*)")
.lower_better()
.improvement()
.decimals(1)
.figure();

pub const TURNS: Metric = Metric::new(Planning, "turns", Count, Stat(Successful), |r| {
    r.planning.turns.map(f64::from)
})
.label("Turns", "direction changes")
.doc("direction changes along the planning path")
.lower_better()
.improvement()
.decimals(1)
.figure();

pub const PLANNING_COLLISIONS: Metric =
    Metric::new(Planning, "planning_collisions", Count, Rate, |r| {
        count(r.planning.collisions)
    })
    .key("collision_rate")
    .label("Collision rate", "runs whose walk met a patrol / runs")
    .doc(
        "collisions of the grid walk with a patrol (0 or 1: a collision ends the walk); \
     the rate is the runs with one / runs",
    )
    .lower_better()
    .decimals(2)
    .dynamic_only();

pub const EXECUTION_SUCCESS: Metric =
    Metric::new(Execution, "execution_success", Flag, Rate, |r| {
        flag(r.execution.as_ref()?.success)
    })
    .key("success_rate")
    .label("Success rate", "target reached, no collision; of all runs")
    .doc(
        "the robot reached the target area with no collision within the time limit, \
     driving the learned route; a learned route that does not reach the goal is a \
     failed execution (`no plan`)",
    )
    .higher_better()
    .decimals(2)
    .figure()
    .paper_tables(10, 17);

pub const TIME_TAKEN: Metric =
    Metric::new(Execution, "time_taken_s", Real, Stat(Successful), |r| {
        r.execution.as_ref()?.time_taken_s
    })
    .label("Time taken", "s")
    .doc("backend clock (simulated seconds) from the first observation to the end")
    .lower_better()
    .improvement()
    .decimals(3)
    .figure()
    .paper_tables(6, 13);

pub const DISTANCE: Metric = Metric::new(Execution, "distance_m", Real, Stat(Successful), |r| {
    r.execution.as_ref()?.distance_m
})
.label("Distance travelled", "m")
.doc("Eq. 5 over the robot's observed positions")
.lower_better()
.improvement()
.decimals(4)
.figure();

pub const DISTANCE_PX: Metric =
    Metric::new(Execution, "distance_px", Real, Stat(Successful), |r| {
        r.execution.as_ref()?.distance_px
    })
    .label("Distance travelled", "image px, the paper's units")
    .doc("the same in image pixels (the paper's units, Tables 8 and 15)")
    .lower_better()
    .improvement()
    .decimals(1)
    .paper_tables(8, 15);

pub const MEAN_DEVIATION: Metric =
    Metric::new(Execution, "mean_deviation_m", Real, Stat(Drove), |r| {
        r.execution.as_ref()?.mean_deviation_m
    })
    .label("Mean deviation from the learned route", "m")
    .doc("distance from the robot to the learned route's polyline, mean over ticks")
    .decimals(1)
    .shown_in("mm", 1e3)
    .figure();

pub const MAX_DEVIATION: Metric =
    Metric::new(Execution, "max_deviation_m", Real, Stat(Drove), |r| {
        r.execution.as_ref()?.max_deviation_m
    })
    .label("Max deviation from the learned route", "m")
    .doc("the same, the largest over ticks")
    .decimals(1)
    .shown_in("mm", 1e3);

pub const MIN_CLEARANCE: Metric =
    Metric::new(Execution, "min_clearance_m", Real, Stat(Drove), |r| {
        r.execution.as_ref()?.min_clearance_m
    })
    .label("Minimum clearance to a dynamic obstacle", "m, disc to disc")
    .decimals(1)
    .shown_in("mm, disc to disc", 1e3)
    .doc(
        "smallest gap between the robot's disc and a patrol's (negative: they \
     overlapped); none without patrols",
    )
    .higher_better()
    .dynamic_only();

pub const EXECUTION_COLLISIONS: Metric =
    Metric::new(Execution, "execution_collisions", Count, Rate, |r| {
        count(r.execution.as_ref()?.collisions.len() as f64)
    })
    .key("collision_rate")
    .label("Collision rate", "executions with a collision / runs")
    .doc(
        "collisions of the robot (0 or 1: a collision ends the execution); the rate is \
     the runs with one / runs",
    )
    .lower_better()
    .decimals(2);

pub const TICKS: Metric = Metric::new(Execution, "ticks", Count, PerRun, |r| {
    count(r.execution.as_ref()?.ticks as f64)
})
.doc("control ticks run");

pub const AVOID_TICKS: Metric = Metric::new(Execution, "avoid_ticks", Count, PerRun, |r| {
    count(r.execution.as_ref()?.avoid_ticks as f64)
})
.doc("ticks in which the collision cone steered (turned or slowed)");

pub const DECISIONS_NORMAL: Metric =
    Metric::new(Execution, "decisions_normal", Count, PerRun, |r| {
        count(r.execution.as_ref()?.decisions.normal)
    })
    .doc("the planner's online decisions in its normal mode");

pub const DECISIONS_ESCAPE: Metric =
    Metric::new(Execution, "decisions_escape", Count, PerRun, |r| {
        count(r.execution.as_ref()?.decisions.escape)
    })
    .doc("the planner's online decisions in its escape mode");

pub const DECISIONS_DISTORTION: Metric =
    Metric::new(Execution, "decisions_distortion", Count, PerRun, |r| {
        count(r.execution.as_ref()?.decisions.distortion)
    })
    .doc("the planner's online decisions in DOQL's distortion mode");

pub const DECISIONS_OPTIMIZATION: Metric =
    Metric::new(Execution, "decisions_optimization", Count, PerRun, |r| {
        count(r.execution.as_ref()?.decisions.optimization)
    })
    .doc("the planner's online decisions in DOQL's optimization mode");

pub const DECISIONS_WAIT: Metric = Metric::new(Execution, "decisions_wait", Count, PerRun, |r| {
    count(r.execution.as_ref()?.decisions.wait)
})
.doc("the planner's online decisions to wait");

pub const EXECUTION_DECISION_WALL_TIME: Metric = Metric::new(
    Execution,
    "execution_decision_wall_time_s",
    Real,
    PerRun,
    |r| r.execution.as_ref()?.decision_wall_time_s,
)
.key("decision_wall_time_s")
.doc("wall-clock seconds the planner's online decisions took in all, while the robot drove");

pub const EXECUTION_WALL_TIME: Metric =
    Metric::new(Execution, "execution_wall_time_s", Real, PerRun, |r| {
        r.execution.as_ref()?.wall_time_s
    })
    .key("wall_time_s")
    .doc("wall-clock seconds the execution took (simulated / wall = the speed-up)");

/// Every metric, planning then execution. The order is the order of the `results.csv`
/// columns, of the tables (a level's rates in one table, at its first rate) and of the
/// summaries in `results.json` (a level's rates first).
pub const METRICS: Metrics = &[
    &PLANNING_SUCCESS,
    &PATH_LENGTH,
    &PLANNING_TIME,
    &DECISION_TIME,
    &EPISODES,
    &TURNS,
    &PLANNING_COLLISIONS,
    &EXECUTION_SUCCESS,
    &TIME_TAKEN,
    &DISTANCE,
    &DISTANCE_PX,
    &MEAN_DEVIATION,
    &MAX_DEVIATION,
    &MIN_CLEARANCE,
    &EXECUTION_COLLISIONS,
    &TICKS,
    &AVOID_TICKS,
    &DECISIONS_NORMAL,
    &DECISIONS_ESCAPE,
    &DECISIONS_DISTORTION,
    &DECISIONS_OPTIMIZATION,
    &DECISIONS_WAIT,
    &EXECUTION_DECISION_WALL_TIME,
    &EXECUTION_WALL_TIME,
];

impl Metric {
    /// The file stem of its bar figure: `bars-<key>`, with the level in front when the
    /// other level has a metric of the same key (`bars-execution_success_rate`).
    pub fn figure_stem(&self) -> String {
        let shared = METRICS
            .iter()
            .any(|m| m.level != self.level && m.key == self.key && m.level == Level::Planning);
        if shared {
            format!("bars-{}_{}", self.level.as_str(), self.key)
        } else {
            format!("bars-{}", self.key)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::metrics::metric::{Better, find};

    #[test]
    fn the_descriptors_are_consistent() {
        for (i, m) in METRICS.iter().enumerate() {
            let later = &METRICS[i + 1..];
            assert!(!later.iter().any(|o| o.column == m.column), "{}", m.column);
            let same_key = |o: &&&Metric| o.level == m.level && o.key == m.key;
            assert!(
                !m.summarised()
                    || !later
                        .iter()
                        .filter(|o| o.summarised())
                        .any(|o| same_key(&o)),
                "two summaries named {} at {:?}",
                m.key,
                m.level
            );
            assert!(
                !(m.improvement && m.better == Better::Neither),
                "{}",
                m.column
            );
            assert!(m.fold != Fold::Rate || m.kind != Kind::Real, "{}", m.column);
            assert!(!m.figure || m.summarised(), "{}", m.column);
            assert!(!m.doc.is_empty(), "{} has no doc line", m.column);
        }
        // A level's metrics stand together, planning first: the CSV's layout.
        let first_exec = METRICS.iter().position(|m| m.level == Level::Execution);
        assert!(
            METRICS[first_exec.unwrap()..]
                .iter()
                .all(|m| m.level == Level::Execution)
        );
    }

    #[test]
    fn titles_say_which_runs_a_statistic_is_over() {
        assert_eq!(PATH_LENGTH.unit_text(), "cells, successful runs");
        assert_eq!(TIME_TAKEN.unit_text(), "s, successful executions");
        assert_eq!(MEAN_DEVIATION.unit_text(), "m, executions that drove");
        assert_eq!(PLANNING_TIME.unit_text(), "CPU s of learning");
        assert_eq!(
            EXECUTION_SUCCESS.figure_stem(),
            "bars-execution_success_rate"
        );
        assert_eq!(PLANNING_SUCCESS.figure_stem(), "bars-success_rate");
        assert_eq!(
            find(METRICS, Level::Execution, "decision_time_s"),
            None,
            "per run only"
        );
    }
}

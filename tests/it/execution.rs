//! The execution level through the runner: planner rows in any order give each planner
//! the same results; every run is executed; a planner kind and a local controller kind of
//! this test crate run through the registries without touching experiment/, tui/ or cli/;
//! a cancelled run returns what finished.

use amrlab_engine::Rng;
use amrlab_engine::exec::{ExecutionOutcome, FailureReason};
use amrlab_engine::experiment::metrics::descriptor;
use amrlab_engine::experiment::report::json;
use amrlab_engine::experiment::results::Results;
use amrlab_engine::experiment::runner::{Quiet, RunOptions, run};
use amrlab_engine::experiment::spec;
use amrlab_engine::grid::Cell;
use amrlab_engine::plan::registry::kind;
use amrlab_engine::plan::{Episode, GridWorld, Plan, Planner, PlannerParams};
use serde_json::Value;
use std::ops::ControlFlow;
use std::path::Path;

fn opts() -> RunOptions {
    RunOptions {
        threads: 2,
        ..RunOptions::default()
    }
}

/// `value` with every key containing "time" removed (CPU and wall timings).
fn without_times(value: &Value) -> Value {
    match value {
        Value::Object(m) => Value::Object(
            m.iter()
                .filter(|(k, _)| !k.contains("time"))
                .map(|(k, v)| (k.clone(), without_times(v)))
                .collect(),
        ),
        Value::Array(a) => Value::Array(a.iter().map(without_times).collect()),
        other => other.clone(),
    }
}

fn planner_json(res: &Results, name: &str) -> Value {
    let all: Value = serde_json::from_str(&json::to_string(res)).expect("JSON");
    let p = all["planners"]
        .as_array()
        .expect("planners")
        .iter()
        .find(|p| p["name"] == name)
        .expect("the planner")
        .clone();
    without_times(&p)
}

#[test]
fn swapping_planner_rows_changes_no_planners_results() {
    let file = Path::new("experiments/paper-dynamic.toml");
    let text = std::fs::read_to_string(file).expect("paper-dynamic");
    let ql = "[[planner]]\nname = \"QL\"\nkind = \"ql\"\n\n";
    let doql = "[[planner]]\nname = \"DOQL\"\nkind = \"doql\"\n\n";
    assert!(
        text.contains(&format!("{ql}{doql}")),
        "the rows as expected"
    );
    let swapped = text.replace(&format!("{ql}{doql}"), &format!("{doql}{ql}"));
    let mut a = spec::parse(file, &text).expect("parses");
    let mut b = spec::parse(file, &swapped).expect("parses swapped");
    a.runs = 4;
    b.runs = 4;
    assert_eq!(b.planners[0].name, "DOQL");
    let (ra, rb) = (run(&a, &opts(), &Quiet), run(&b, &opts(), &Quiet));
    for name in ["QL", "DOQL"] {
        assert_eq!(planner_json(&ra, name), planner_json(&rb, name), "{name}");
    }
    // The rows differ by what the planners do online, not by their streams alone.
    let modes = |res: &Results, name: &str| -> u32 {
        res.planners
            .iter()
            .find(|p| p.name == name)
            .map(|p| {
                p.runs
                    .iter()
                    .map(|r| r.execution.as_ref().expect("executed").decisions.distortion)
                    .sum()
            })
            .expect("planner")
    };
    assert_eq!(modes(&ra, "QL"), 0);
    assert!(modes(&ra, "DOQL") > 0, "DOQL never distorted");
}

/// The execution record of every run of `name`, timings removed.
fn executions(res: &Results, name: &str) -> Vec<Value> {
    planner_json(res, name)["runs"]
        .as_array()
        .expect("runs")
        .iter()
        .map(|r| r["execution"].clone())
        .collect()
}

#[test]
fn doql_without_its_distortion_drives_differently() {
    // The ablation of DOQL's distortion mode: kappa = 0 leaves the learned values as
    // they are, so the same runs must drive other ways (or the mode did nothing).
    let file = Path::new("experiments/paper-dynamic.toml");
    let text = std::fs::read_to_string(file).expect("paper-dynamic");
    let doql = "[[planner]]\nname = \"DOQL\"\nkind = \"doql\"\n";
    assert!(text.contains(doql), "the DOQL row as expected");
    let flat = text.replace(doql, &format!("{doql}kappa = 0.0\n"));
    let mut a = spec::parse(file, &text).expect("parses");
    let mut b = spec::parse(file, &flat).expect("parses without distortion");
    a.runs = 4;
    b.runs = 4;
    let (ra, rb) = (run(&a, &opts(), &Quiet), run(&b, &opts(), &Quiet));
    let (with, without) = (executions(&ra, "DOQL"), executions(&rb, "DOQL"));
    assert_eq!(with.len(), 4);
    let changed = with.iter().zip(&without).filter(|(x, y)| x != y).count();
    assert!(changed > 0, "kappa = 0 changed no execution");
    // QL's rows saw no change at all: nothing but DOQL's parameter moved.
    assert_eq!(executions(&ra, "QL"), executions(&rb, "QL"));
}

#[test]
fn every_run_is_executed_and_a_run_without_a_plan_fails_as_no_plan() {
    // QL with too few episodes fails to plan in some runs.
    let file = Path::new("experiments/paper-static.toml");
    let text = std::fs::read_to_string(file).expect("paper-static");
    let text = text.replacen("kind = \"ql\"\n", "kind = \"ql\"\nmax_episodes = 40\n", 1);
    let mut exp = spec::parse(file, &text).expect("parses");
    exp.runs = 6;
    let res = run(&exp, &opts(), &Quiet);
    let ql = &res.planners[0];
    assert_eq!(ql.name, "QL");
    let failed = ql.runs.iter().filter(|r| !r.planning.success).count();
    assert!(failed > 0, "QL planned every run with 40 episodes");
    let execution = ql.execution.as_ref().expect("executed");
    assert_eq!(execution.executed, 6);
    assert_eq!(execution.drove as usize, 6 - failed);
    for r in ql.runs.iter().filter(|r| !r.planning.success) {
        let why = r
            .execution
            .as_ref()
            .unwrap()
            .failure
            .as_ref()
            .unwrap()
            .to_string();
        assert!(why.starts_with("no plan: "), "{why}");
    }
    let ok = ql
        .runs
        .iter()
        .filter(|r| r.execution.as_ref().unwrap().success)
        .count();
    let rate = ql.mean(&descriptor::EXECUTION_SUCCESS);
    assert!((rate - ok as f64 / 6.0).abs() < 1e-12);
}

/// A planner of this crate: straight toward the goal along the row, then the column.
#[derive(Debug, Clone, PartialEq, Default, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
struct LParams {
    column_first: bool,
}

struct LPlanner(LParams);

impl Planner for LPlanner {
    fn learn(
        &mut self,
        w: &GridWorld,
        _: &mut Rng,
        _: &mut dyn FnMut(Episode) -> ControlFlow<()>,
    ) -> Plan {
        let (s, g) = (w.start, w.goal);
        let step = |a: i32, b: i32| if b >= a { 1 } else { -1 };
        let mut path = vec![s];
        let mut c = s;
        let mut column = self.0.column_first;
        for _ in 0..2 {
            if column {
                while c.y != g.y {
                    c = Cell::new(c.x, c.y + step(c.y, g.y));
                    path.push(c);
                }
            } else {
                while c.x != g.x {
                    c = Cell::new(c.x + step(c.x, g.x), c.y);
                    path.push(c);
                }
            }
            column = !column;
        }
        let success = c == g && path.iter().all(|&p| w.grid.is_free(p));
        Plan {
            path,
            success,
            episodes: 0,
            failure: (!success).then(|| "the L route crosses an obstacle".into()),
        }
    }
}

impl PlannerParams for LParams {
    fn build(&self, _trace: bool) -> Box<dyn Planner> {
        Box::new(LPlanner(self.clone()))
    }
}

#[test]
fn a_planner_of_another_crate_runs_through_the_registry() {
    let registry = amrlab_engine::experiment::kinds::Kinds::builtin()
        .with_planner(kind::<LParams>("lroute", "L", "row then column, or back"));
    let dir = std::env::temp_dir().join(format!("amrlab-registry-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("open.map"), "type octile\nheight 8\nwidth 12\nmap\n............\n............\n............\n............\n............\n............\n............\n............\n").unwrap();
    let toml = "name = \"l\"\nmap = \"open.map\"\nstart = [1, 1]\ngoal = [10, 6]\nruns = 2\n\n\
                [[planner]]\nkind = \"lroute\"\ncolumn_first = true\n\n\
                [[planner]]\nkind = \"astar\"\n\n[execution]\n";
    let file = dir.join("l.toml");
    let exp = spec::parse_with(&registry, &file, toml).expect("the registry knows lroute");
    assert_eq!(exp.planners[0].name, "L");
    let res = run(&exp, &opts(), &Quiet);
    let l = &res.planners[0];
    assert_eq!(l.kind, "lroute");
    assert_eq!(l.params["column_first"], true);
    assert_eq!(l.mean(&descriptor::PLANNING_SUCCESS), 1.0);
    assert!(l.runs.iter().all(|r| r.execution.as_ref().unwrap().success));
    // The built-in loader does not know it, and says what it knows.
    let err = spec::parse(&file, toml).unwrap_err().to_string();
    assert!(err.contains("unknown planner kind `lroute`"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_cancelled_run_returns_what_finished() {
    let mut exp = spec::load(Path::new("experiments/paper-static.toml")).expect("loads");
    exp.runs = 3;
    let o = RunOptions {
        threads: 1,
        ..RunOptions::default()
    };
    o.cancel.cancel();
    let res = run(&exp, &o, &Quiet);
    assert!(!res.complete);
    assert_eq!(res.records().count(), 0);
}

#[test]
fn recovery_replans_where_waiting_would_never_end() {
    // A car stands in the near door of two for good: waiting for it never ends; the
    // bounded wait replans round by the other door.
    let text = "name = \"stand\"\nmap = \"../../maps/generalisation/dyn-two-doors-21x13.map\"\n\
                start = [1, 5]\ngoal = [19, 5]\nruns = 2\n\
                [[planner]]\nkind = \"astar\"\n\
                [[dynamic_obstacle]]\npath = [[10, 2]]\nspeed = 0\n\
                [execution]\ntime_limit_s = 40\n";
    let file = Path::new("experiments/generalisation/stand.toml");
    let with = spec::parse(file, text).expect("loads");
    let without = spec::parse(
        file,
        &format!("{text}[execution.recovery]\nmax_wait_s = 0\nbackoff_cells = 0\n"),
    )
    .expect("loads");
    let outcomes = |exp: &amrlab_engine::experiment::spec::Experiment| -> Vec<ExecutionOutcome> {
        run(exp, &opts(), &Quiet)
            .planners
            .iter()
            .flat_map(|p| p.runs.iter().map(|r| r.execution.clone().unwrap()))
            .collect()
    };
    for e in outcomes(&without) {
        assert_eq!(e.failure, Some(FailureReason::TimeLimit), "{:?}", e.failure);
        assert_eq!((e.recovery.replans, e.recovery.backoffs), (0, 0));
    }
    for e in outcomes(&with) {
        assert!(e.success, "{:?}", e.failure);
        assert!(
            e.recovery.waits >= 1 && e.recovery.replans >= 1,
            "{:?}",
            e.recovery
        );
    }
    // Every transition reaches the ticks (the trace's `recovery_event`, the console's
    // log), each with its reason, as many as the counts say.
    let ticks = Ticks::default();
    let o = RunOptions {
        tick_events: true,
        ..opts()
    };
    let res = run(&with, &o, &ticks);
    let events = ticks.0.into_inner().unwrap();
    let e = res.planners[0].runs[0].execution.clone().unwrap();
    let of_run_1: Vec<String> = events
        .iter()
        .filter(|(run, _)| *run == 1)
        .map(|(_, t)| t.clone())
        .collect();
    let waits = of_run_1
        .iter()
        .filter(|t| t.starts_with("follow->wait: "))
        .count();
    let replans = of_run_1.iter().filter(|t| t.contains("replan")).count();
    assert_eq!(
        (waits as u32, replans as u32),
        (e.recovery.waits, e.recovery.replans),
        "{of_run_1:?}"
    );
}

/// The recovery transitions of every tick, as text, by run.
#[derive(Default)]
struct Ticks(std::sync::Mutex<Vec<(u32, String)>>);

impl amrlab_engine::experiment::events::Observer for Ticks {
    fn on_event(&self, event: amrlab_engine::experiment::events::RunEvent) {
        if let amrlab_engine::experiment::events::RunEvent::Tick { run, tick, .. } = event {
            let mut all = self.0.lock().unwrap();
            all.extend(tick.recovery_events.iter().map(|e| (run, e.to_string())));
        }
    }
}

/// A controller of this crate: the built-in `cone` with its wheel commands scaled, and
/// every command counted (so the test sees that this kind, not the default, drove).
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
struct GentleParams {
    scale: f64,
}

impl Default for GentleParams {
    fn default() -> Self {
        GentleParams { scale: 1.0 }
    }
}

static GENTLE_COMMANDS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

struct Gentle {
    inner: Box<dyn amrlab_engine::control::LocalController>,
    scale: f64,
}

impl amrlab_engine::control::LocalController for Gentle {
    fn command(
        &mut self,
        input: &amrlab_engine::control::ControlInput<'_>,
    ) -> amrlab_engine::control::ControlOutput {
        GENTLE_COMMANDS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let mut out = self.inner.command(input);
        out.left = (f64::from(out.left) * self.scale).round() as i16;
        out.right = (f64::from(out.right) * self.scale).round() as i16;
        out
    }
}

impl amrlab_engine::control::registry::ControllerParams for GentleParams {
    fn build(
        &self,
        setup: &amrlab_engine::control::ControllerSetup,
    ) -> Box<dyn amrlab_engine::control::LocalController> {
        let inner = amrlab_engine::control::cone::ConeParams::default().build(setup);
        Box::new(Gentle {
            inner,
            scale: self.scale,
        })
    }
}

#[test]
fn a_controller_of_another_crate_runs_through_the_registry() {
    use amrlab_engine::control::registry::kind as controller_kind;
    let kinds =
        amrlab_engine::experiment::kinds::Kinds::builtin().with_controller(controller_kind::<
            GentleParams,
        >(
            "gentle",
            "the cone, slower",
        ));
    let file = Path::new("experiments/paper-static.toml");
    let base = std::fs::read_to_string(file)
        .unwrap()
        .replace("runs = 30", "runs = 1");
    let with = |scale: f64| {
        let text = format!("{base}\n[execution.controller]\nkind = \"gentle\"\nscale = {scale}\n");
        spec::parse_with(&kinds, file, &text).expect("the kinds know gentle")
    };
    let time = |exp: &spec::Experiment| -> Vec<Option<f64>> {
        run(exp, &opts(), &Quiet)
            .records()
            .map(|r| r.execution.as_ref().unwrap().time_taken_s)
            .collect()
    };
    let before = GENTLE_COMMANDS.load(std::sync::atomic::Ordering::Relaxed);
    let full = time(&with(1.0));
    assert!(GENTLE_COMMANDS.load(std::sync::atomic::Ordering::Relaxed) > before);
    // Its parameter is read: slower wheels take longer on every run.
    let slow = time(&with(0.7));
    for (f, s) in full.iter().zip(&slow) {
        assert!(s.unwrap() > f.unwrap(), "{f:?} vs {s:?}");
    }
    // The built-in loader does not know it, and says what it knows.
    let text = format!("{base}\n[execution.controller]\nkind = \"gentle\"\n");
    let err = spec::parse(file, &text).unwrap_err().to_string();
    assert!(err.contains("gentle") && err.contains("cone"), "{err}");
}

#[test]
fn each_patrol_is_driven_by_its_own_cars_drive_train() {
    // Cars 1 and 2 (the first two patrols) identified slower than the others: the same
    // speed in metres per second takes a larger motor command on them.
    let text = r#"
name = "cars"
map = "../maps/dynamic-37x29.map"
start = [2, 14]
goal = [34, 14]
runs = 1
[[planner]]
name = "A*"
kind = "astar"
[[dynamic_obstacle]]
path = [[14, 4], [14, 24]]
speed = 0.5
[[dynamic_obstacle]]
path = [[24, 4], [24, 24]]
[[dynamic_obstacle]]
path = [[24, 4], [24, 24]]
[execution]
[[robot.car_drive]]
car = 1
max_speed_mps = 0.8
[[robot.car_drive]]
car = 2
max_speed_mps = 0.8
"#;
    let exp = spec::parse(Path::new("experiments/cars.toml"), text).expect("parses");
    let params = exp.execution.clone().expect("[execution]");
    let lines = exp.patrol_lines(&params);
    let base = exp.robot.drive_of(0);
    assert_eq!(lines[0].drive.max_speed_mps, 0.8);
    // `speed` is in the AMR's cruise speeds: the same m/s whatever the car.
    assert!((lines[0].speed_mps - 0.5 * params.amr_speed_mps(&base)).abs() < 1e-12);
    assert!(
        lines[0].drive.command_for_speed(lines[0].speed_mps)
            > base.command_for_speed(lines[0].speed_mps)
    );
    // Without `speed`: Table 4's motor 70 of the cars' drive train, the same m/s on
    // every car, each commanded by its own (the slower car at a larger command).
    assert_eq!(lines[1].speed_mps, lines[2].speed_mps, "{lines:?}");
    assert!((lines[1].speed_mps - base.wheel_speed_mps(70)).abs() < 1e-12);
    assert!(
        lines[1].drive.command_for_speed(lines[1].speed_mps)
            > lines[2].drive.command_for_speed(lines[2].speed_mps)
    );
}

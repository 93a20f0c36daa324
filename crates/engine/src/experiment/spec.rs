//! Experiment definitions: the TOML schema, its validation, and the checked [`Experiment`].
//!
//! Every fault names the file, line and column, the field, what was found and what to do.
//! Relative paths (the map) are resolved against the experiment file's folder.

use super::kinds::Kinds;
use super::paper::PaperFile;
use crate::control::registry::ControllerConfig;
use crate::exec::{ExecutionParams, RobotSpec, TrackingSpec};
use crate::grid::{Cell, CornerRule, Grid, read_map};
use crate::plan::GridWorld;
use crate::plan::astar::AStar;
use crate::plan::dynamic::DynamicObstacle;
use crate::plan::registry::{PlannerConfig, Registry};
use crate::ranges::excerpt;
use serde::Deserialize;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use toml::Spanned;

/// A bad experiment file (or a file it names). Shown as `file:line:col: field `f`: message`,
/// or `file: message` when no place in the file is at fault (it cannot be read).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}{}: {}{message}", file.display(), if *line > 0 { format!(":{line}:{column}") } else { String::new() }, field.as_ref().map(|f| format!("field `{f}`: ")).unwrap_or_default())]
pub struct SpecError {
    pub file: PathBuf,
    /// 1-based; 0 when the file could not be read at all.
    pub line: usize,
    pub column: usize,
    pub field: Option<String>,
    pub message: String,
}

/// The file as written. Unknown keys are refused everywhere.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ExperimentFile {
    name: String,
    #[serde(default)]
    description: String,
    map: Spanned<String>,
    start: Spanned<Vec<i64>>,
    goal: Spanned<Vec<i64>>,
    #[serde(default = "default_seed")]
    seed: u64,
    #[serde(default = "default_runs")]
    runs: Spanned<u32>,
    #[serde(default = "default_cell_size")]
    cell_size_m: Spanned<f64>,
    #[serde(default)]
    corner_rule: CornerRule,
    #[serde(default)]
    inflate_cells: usize,
    reference: Option<Spanned<String>>,
    #[serde(rename = "planner")]
    planners: Spanned<Vec<Spanned<PlannerEntry>>>,
    #[serde(rename = "dynamic_obstacle", default)]
    dynamic_obstacles: Vec<Spanned<DynamicObstacle>>,
    /// Present = execute every plan on robots (seed sec. 4.4-4.5).
    execution: Option<Spanned<ExecutionParams>>,
    robot: Option<Spanned<RobotSpec>>,
    tracking: Option<Spanned<TrackingSpec>>,
    /// The paper's reported values, shown beside ours (`experiment::paper`).
    paper: Option<Spanned<PaperFile>>,
    /// A sweep over seeds and parameters (`experiment::sweep`).
    sweep: Option<Spanned<toml::Table>>,
}

fn default_seed() -> u64 {
    1
}
fn default_runs() -> Spanned<u32> {
    Spanned::new(0..0, 10)
}
fn default_cell_size() -> Spanned<f64> {
    Spanned::new(0..0, 0.05)
}

#[derive(Debug, Deserialize)]
struct PlannerEntry {
    name: Option<String>,
    kind: Spanned<String>,
    /// The kind's own parameters, checked against that kind's schema below.
    #[serde(flatten)]
    params: toml::Table,
}

pub use super::definition::{Experiment, PlannerSpec};

/// SHA-256 of `bytes` as lower-case hex (the results record the experiment's and the map's,
/// so a results file names exactly what produced it).
pub(crate) fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// Messages quote the input, never more than this of it.
const MAX_MESSAGE_CHARS: usize = 400;

/// 1-based line and column of a byte offset.
pub(crate) fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

struct Ctx<'a> {
    file: &'a Path,
    text: &'a str,
}

impl Ctx<'_> {
    fn at(&self, span: Range<usize>, field: &str, message: impl Into<String>) -> SpecError {
        let (line, column) = line_col(self.text, span.start);
        SpecError {
            file: self.file.to_path_buf(),
            line,
            column,
            field: Some(field.to_string()),
            message: excerpt(&message.into(), MAX_MESSAGE_CHARS),
        }
    }

    /// serde's `unknown field `x`` messages carry no span once buffered; find the key
    /// inside the table's span so the user is sent to the right line.
    fn key_span(&self, within: &Range<usize>, message: &str) -> Range<usize> {
        let key = message.split('`').nth(1);
        if let Some(key) = key {
            // The span of an array-of-tables entry may cover only its header: search on
            // to the next table header.
            let rest = &self.text[within.start..];
            let end = rest
                .match_indices("\n[")
                .map(|(i, _)| i)
                .find(|&i| i >= within.len())
                .unwrap_or(rest.len());
            let hay = &rest[..end];
            let mut from = 0;
            while let Some(i) = hay[from..].find(key) {
                let at = from + i;
                let line_start = hay[..at].rfind('\n').map_or(0, |n| n + 1);
                if hay[line_start..at].trim().is_empty() {
                    return within.start + at..within.start + at + key.len();
                }
                from = at + key.len();
            }
        }
        within.clone()
    }
}

fn cell_of(ctx: &Ctx, v: &Spanned<Vec<i64>>, field: &str, grid: &Grid) -> Result<Cell, SpecError> {
    let &[x, y] = v.get_ref().as_slice() else {
        return Err(ctx.at(
            v.span(),
            field,
            format!(
                "expected a cell as [x, y], found {} numbers",
                v.get_ref().len()
            ),
        ));
    };
    let (w, h) = (grid.width() as i64, grid.height() as i64);
    if !(0..w).contains(&x) || !(0..h).contains(&y) {
        return Err(ctx.at(
            v.span(),
            field,
            format!(
                "[{x}, {y}] is off the {w}x{h} map; use x in 0..={} and y in 0..={}",
                w - 1,
                h - 1
            ),
        ));
    }
    let c = Cell::new(x as i32, y as i32);
    if grid.is_blocked(c) {
        return Err(ctx.at(
            v.span(),
            field,
            format!("[{x}, {y}] is an obstacle on the map; pick a free cell (`amrlab map show` draws the map)"),
        ));
    }
    Ok(c)
}

/// A planner's kind and parameters from its table, through the registry. A type error
/// does not say which key it is about, so the first key that fails on its own is named.
fn planner_config(
    ctx: &Ctx,
    registry: &Registry,
    entry: &Spanned<PlannerEntry>,
) -> Result<(Arc<dyn PlannerConfig>, &'static str), SpecError> {
    let e = entry.get_ref();
    let kind_name = e.kind.get_ref().as_str();
    let Some(kind) = registry.get(kind_name) else {
        let known: Vec<&str> = registry.kinds().map(|k| k.kind()).collect();
        return Err(ctx.at(
            e.kind.span(),
            "planner.kind",
            super::suggest::unknown_kind("planner", kind_name, &known),
        ));
    };
    kind.configure(e.params.clone())
        .map(|c| (c, kind.default_name()))
        .map_err(|msg| super::suggest::reword(&msg))
        .map_err(|msg| {
            let culprit = e.params.iter().find(|(k, v)| {
                let one = toml::Table::from_iter([((*k).clone(), (*v).clone())]);
                kind.configure(one).is_err()
            });
            let (field, msg) = match culprit {
                Some((k, _)) if !msg.contains('`') => {
                    (format!("planner.{k}"), format!("`{k}`: {msg}"))
                }
                _ => (format!("planner.{kind_name}"), msg),
            };
            ctx.at(ctx.key_span(&entry.span(), &msg), &field, msg)
        })
}

/// The key of a `key = value` line (1-based), for errors that point at a value.
fn key_on_line(text: &str, line: usize) -> Option<String> {
    let l = text.lines().nth(line.checked_sub(1)?)?;
    let (k, _) = l.split_once('=')?;
    let k = k.trim().trim_matches('"');
    (!k.is_empty() && !k.starts_with('[')).then(|| k.to_string())
}

/// Read and check an experiment file, with amrlab's own planner and controller kinds.
pub fn load(file: &Path) -> Result<Experiment, SpecError> {
    load_with(&Kinds::builtin(), file)
}

/// [`load`] with the planner and controller kinds of `kinds`.
pub fn load_with(kinds: &Kinds, file: &Path) -> Result<Experiment, SpecError> {
    let text = crate::files::read_text(file, crate::files::MAX_TEXT_BYTES).map_err(|e| {
        let (line, column) = crate::files::NotText::place(&e).unwrap_or((0, 0));
        SpecError {
            file: file.to_path_buf(),
            line,
            column,
            field: None,
            message: format!("cannot read the experiment file: {e}"),
        }
    })?;
    parse_with(kinds, file, &text)
}

/// Check the text of an experiment file; `file` names it in errors and anchors relative paths.
pub fn parse(file: &Path, text: &str) -> Result<Experiment, SpecError> {
    parse_with(&Kinds::builtin(), file, text)
}

/// [`parse`] with the planner and controller kinds of `kinds`.
pub fn parse_with(kinds: &Kinds, file: &Path, text: &str) -> Result<Experiment, SpecError> {
    let registry = &kinds.planners;
    let ctx = Ctx { file, text };
    let raw: ExperimentFile = toml::from_str(text).map_err(|e| {
        let span = e.span().unwrap_or(0..0);
        let msg = e.message().to_string();
        let field = msg
            .split('`')
            .nth(1)
            .filter(|_| msg.starts_with("unknown field") || msg.starts_with("missing field"))
            .map(str::to_string);
        let (line, column) = line_col(text, span.start);
        let field = field.or_else(|| key_on_line(text, line));
        SpecError {
            file: file.to_path_buf(),
            line,
            column,
            field,
            message: excerpt(
                &match super::suggest::reword(&msg) {
                    m if m.contains("did you mean") => format!("{m} (or remove it)"),
                    m if msg.starts_with("unknown field") => {
                        format!("{m}; remove it or fix its spelling")
                    }
                    m => m,
                },
                MAX_MESSAGE_CHARS,
            ),
        }
    })?;
    super::bounds::check(text, kinds).map_err(|e| ctx.at(e.span, &e.field, e.message))?;

    if raw.name.trim().is_empty() {
        return Err(ctx.at(0..0, "name", "the experiment needs a non-empty name"));
    }
    // `runs`, `cell_size_m` and every other number were checked against their ranges.
    let runs = *raw.runs.get_ref();
    let cell = *raw.cell_size_m.get_ref();

    let dir = file.parent().unwrap_or_else(|| Path::new("."));
    let map_path = dir.join(raw.map.get_ref());
    let grid = read_map(&map_path)
        .map_err(|e| {
            let loc = if e.line > 0 {
                format!("{}:{}:{}: ", map_path.display(), e.line, e.column)
            } else {
                format!("{}: ", map_path.display())
            };
            ctx.at(raw.map.span(), "map", format!("{loc}{}", e.message))
        })?
        .with_corner_rule(raw.corner_rule)
        .inflated(raw.inflate_cells);
    let map_sha256 = std::fs::read(&map_path)
        .map(|bytes| sha256_hex(&bytes))
        .map_err(|e| {
            ctx.at(
                raw.map.span(),
                "map",
                format!("{}: cannot read: {e}", map_path.display()),
            )
        })?;

    let start = cell_of(&ctx, &raw.start, "start", &grid)?;
    let goal = cell_of(&ctx, &raw.goal, "goal", &grid)?;
    if start == goal {
        return Err(ctx.at(
            raw.goal.span(),
            "goal",
            "the goal is the start cell; move one of them",
        ));
    }
    let world = GridWorld::new(grid, start, goal);
    let optimal_length = AStar::new(world.grid.len())
        .distance(&world.transitions, &world.grid, start, goal)
        .ok_or_else(|| {
            ctx.at(
                raw.goal.span(),
                "goal",
                format!("the goal {goal} cannot be reached from the start {start} on this map (checked with A*)"),
            )
        })?;

    if raw.planners.get_ref().is_empty() {
        return Err(ctx.at(
            raw.planners.span(),
            "planner",
            "list at least one [[planner]]",
        ));
    }
    let mut planners: Vec<PlannerSpec> = Vec::new();
    for entry in raw.planners.get_ref() {
        let (config, default_name) = planner_config(&ctx, registry, entry)?;
        let name = entry
            .get_ref()
            .name
            .clone()
            .unwrap_or_else(|| default_name.to_string());
        if planners.iter().any(|p| p.name == name) {
            return Err(ctx.at(
                entry.span(),
                "planner.name",
                format!("two planners are named `{name}`; give each a unique `name`"),
            ));
        }
        planners.push(PlannerSpec { name, config });
    }
    let reference = match &raw.reference {
        None => planners.len() - 1,
        Some(r) => planners
            .iter()
            .position(|p| &p.name == r.get_ref())
            .ok_or_else(|| {
                let names: Vec<&str> = planners.iter().map(|p| p.name.as_str()).collect();
                ctx.at(
                    r.span(),
                    "reference",
                    format!(
                        "no planner is named `{}`; expected one of {}",
                        r.get_ref(),
                        names.join(", ")
                    ),
                )
            })?,
    };

    let execution_span = raw.execution.as_ref().map(Spanned::span);
    let execution = raw.execution.map(Spanned::into_inner);
    let controller = controller_config(&ctx, kinds, execution.as_ref())?;

    let names: Vec<&str> = planners.iter().map(|p| p.name.as_str()).collect();
    let paper = match raw.paper {
        Some(p) => Some(
            p.into_inner()
                .check(&names)
                .map_err(|f| ctx.at(f.span, &f.field, f.message))?,
        ),
        None => None,
    };

    let robot = raw.robot.map(Spanned::into_inner).unwrap_or_default();
    // A patrol without a `speed` drives at Table 4's motor initial (`[execution.patrol]`).
    let patrol_speed = execution
        .as_ref()
        .unwrap_or(&ExecutionParams::default())
        .default_patrol_cells_per_step(robot.drive());
    let mut obstacles = Vec::new();
    for (i, o) in raw.dynamic_obstacles.iter().enumerate() {
        o.get_ref().validate(&world.grid).map_err(|why| {
            ctx.at(
                o.span(),
                "dynamic_obstacle",
                format!("obstacle {}: {why}", i + 1),
            )
        })?;
        if o.get_ref().track().contains(&start)
            && !o.get_ref().random_phase
            && o.get_ref().cell_at(0) == start
        {
            return Err(ctx.at(
                o.span(),
                "dynamic_obstacle",
                format!("obstacle {} starts on the robot's start cell", i + 1),
            ));
        }
        let mut o = o.get_ref().clone();
        o.speed.get_or_insert(patrol_speed);
        obstacles.push(o);
    }
    let tracking = match raw.tracking {
        Some(t) => {
            let span = t.span();
            let t = t
                .into_inner()
                .resolve(dir, 1 + obstacles.len())
                .map_err(|why| ctx.at(span.clone(), "tracking", why))?;
            if t.is_camera() && robot.is_sim() {
                return Err(ctx.at(
                    span,
                    "tracking",
                    "source = \"camera\" drives real (or emulated) cars: it needs \
                     [robot] backend = \"microbit\"",
                ));
            }
            t
        }
        None => TrackingSpec::default(),
    };

    let sweep = match raw.sweep {
        Some(t) => {
            let span = t.span();
            super::sweep_table::SweepTable::parse(t.into_inner())
                .map_err(|(field, why): (String, String)| ctx.at(span, &field, why))?
        }
        None => super::sweep_table::SweepTable::default(),
    };

    let spans = BudgetSpans {
        map: raw.map.span(),
        execution: execution_span,
        planners: raw.planners.get_ref().iter().map(Spanned::span).collect(),
    };
    let exp = Experiment {
        name: raw.name,
        description: raw.description,
        file: file.to_path_buf(),
        source: Arc::from(text),
        sha256: sha256_hex(text.as_bytes()),
        map_file: raw.map.get_ref().clone(),
        map_path,
        map_sha256,
        world,
        seed: raw.seed,
        runs,
        cell_size_m: cell,
        planners,
        reference,
        optimal_length,
        obstacles,
        execution,
        controller,
        robot,
        tracking,
        paper,
        sweep,
    };
    // One job at a time: over budget even so, no --threads can help; `amrlab run`
    // checks again with its own thread count.
    super::budget::check(&exp, 1).map_err(|e| {
        let span = match (e.field, e.planner) {
            (f, Some(i)) if f.starts_with("planner") => spans.planners[i].clone(),
            (f, _) if f.starts_with("execution") => {
                spans.execution.clone().unwrap_or_else(|| spans.map.clone())
            }
            _ => spans.map.clone(),
        };
        ctx.at(span, e.field, e.message)
    })?;
    Ok(exp)
}

/// The local controller of `[execution.controller]` through the controller registry (the
/// default kind without the table).
fn controller_config(
    ctx: &Ctx,
    kinds: &Kinds,
    execution: Option<&crate::exec::ExecutionParams>,
) -> Result<Arc<dyn ControllerConfig>, SpecError> {
    let table = execution.map(|e| e.controller.clone()).unwrap_or_default();
    let span = || {
        let at = ctx.text.find("[execution.controller]").unwrap_or(0);
        at..at + "[execution.controller]".len()
    };
    let Some(kind) = kinds.controllers.get(&table.kind) else {
        let known: Vec<&str> = kinds.controllers.kinds().map(|k| k.kind()).collect();
        return Err(ctx.at(
            span(),
            "execution.controller.kind",
            super::suggest::unknown_kind("controller", &table.kind, &known),
        ));
    };
    kind.configure(table.params.clone()).map_err(|msg| {
        let msg = if msg.starts_with("unknown field") {
            format!("{msg}; remove it or fix its spelling")
        } else {
            msg
        };
        ctx.at(ctx.key_span(&span(), &msg), "execution.controller", msg)
    })
}

/// Where the budget's faults point.
struct BudgetSpans {
    map: Range<usize>,
    execution: Option<Range<usize>>,
    planners: Vec<Range<usize>>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_and_column() {
        let t = "a\nbc\nd";
        assert_eq!(line_col(t, 0), (1, 1));
        assert_eq!(line_col(t, 3), (2, 2));
        assert_eq!(line_col(t, 5), (3, 1));
    }
}

//! Per-step traces of the planners, for the console to draw: which mode
//! each step ran in, what DOQL distorted, where DMMTQL's virtual target was, what the
//! optimization mode chose. Built only when a caller asks for one, so the hot loops carry
//! no cost otherwise.

use crate::grid::Cell;

/// The decision mode of one step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// Plain choice: QL's greedy table, DMMTQL's behaviour policy, DOQL's normal mode.
    Normal,
    /// DMMTQL: the visit penalty of the modified Q-function changed the choice (the
    /// robot turned away from cells it had already visited in the episode).
    Escape,
    /// DOQL with a dynamic obstacle detected: choice on the distorted overlay.
    Distortion,
    /// DOQL's optimization mode (PSO over the heading) out of a local minimum.
    Optimization,
    /// The robot stayed in its cell: its move was refused (occupied now) or no move was safe.
    Wait,
}

impl Mode {
    pub fn as_str(self) -> &'static str {
        match self {
            Mode::Normal => "normal",
            Mode::Escape => "escape",
            Mode::Distortion => "distortion",
            Mode::Optimization => "optimization",
            Mode::Wait => "wait",
        }
    }
}

/// What DOQL's optimization mode found at one step.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct OptimisationNote {
    /// Best heading found by PSO, radians from +x toward +y (the grid's y grows downward).
    pub heading_rad: f64,
    /// Its fitness (lower is better).
    pub fitness: f64,
    /// The cell the heading snapped to (the robot's cell when it had to wait).
    pub chosen: Cell,
    /// Obstacles whose collision cone held the best heading.
    pub cones: u32,
}

/// One step of a trace.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TraceStep {
    /// Step number: 0 is the start. For learning traces, the step within the episode.
    pub t: u32,
    /// The robot's cell at `t`, before it moves.
    pub cell: Cell,
    pub mode: Mode,
    /// Cells whose values the distortion lowered or made infeasible at this step (DOQL).
    pub distorted: Vec<Cell>,
    /// The target the distance metric aimed at (DMMTQL: the goal while exploring, the
    /// virtual target on the route).
    pub virtual_target: Option<Cell>,
    pub optimisation: Option<OptimisationNote>,
    /// The move the learned table gives here, undistorted (DOQL: what QL would do), when
    /// the planner knows it; differing from where it went, the decision changed the route.
    pub table_step: Option<Cell>,
    /// Dynamic obstacles' cells at `t` (empty in learning traces).
    pub obstacles: Vec<Cell>,
}

impl TraceStep {
    pub fn new(t: u32, cell: Cell, mode: Mode) -> Self {
        TraceStep {
            t,
            cell,
            mode,
            distorted: Vec::new(),
            virtual_target: None,
            optimisation: None,
            table_step: None,
            obstacles: Vec::new(),
        }
    }
}

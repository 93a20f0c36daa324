//! The kinds an experiment file can name: planners (`[[planner]] kind`) and local
//! controllers (`[execution.controller] kind`), amrlab's own or a library user's.

use crate::control::registry::{ControllerKind, Registry as Controllers};
use crate::plan::registry::{PlannerKind, Registry as Planners};

/// The registries one loader reads experiment files with.
pub struct Kinds {
    pub planners: Planners,
    pub controllers: Controllers,
}

impl Kinds {
    /// amrlab's own planners and controllers.
    pub fn builtin() -> Kinds {
        Kinds {
            planners: Planners::builtin(),
            controllers: Controllers::builtin(),
        }
    }

    /// With one more planner kind.
    pub fn with_planner(mut self, k: impl PlannerKind + 'static) -> Kinds {
        self.planners = self.planners.with(k);
        self
    }

    /// With one more controller kind.
    pub fn with_controller(mut self, k: impl ControllerKind + 'static) -> Kinds {
        self.controllers = self.controllers.with(k);
        self
    }
}

//! The planner kinds an experiment file can name (`[[planner]] kind = "..."`), in one list.
//! The experiment spec and `amrlab scen` both look kinds up here, so adding a planner is
//! its own file (a parameters type implementing [`PlannerParams`]) plus one line in
//! [`Registry::builtin`]. A library user can add kinds of their own with
//! [`Registry::with`] and load experiments that use them:
//!
//! ```
//! use amrlab_engine::grid::Cell;
//! use amrlab_engine::plan::registry::{Registry, kind};
//! use amrlab_engine::plan::{Episode, GridWorld, Plan, Planner, PlannerParams};
//! use std::ops::ControlFlow;
//!
//! /// A planner that goes straight east (a toy).
//! #[derive(Debug, Clone, PartialEq, Default, serde::Deserialize, serde::Serialize)]
//! #[serde(deny_unknown_fields, default)]
//! struct EastParams { stride: u32 }
//! struct East;
//! impl Planner for East {
//!     fn learn(&mut self, w: &GridWorld, _: &mut amrlab_engine::Rng,
//!              _: &mut dyn FnMut(Episode) -> ControlFlow<()>) -> Plan {
//!         let path: Vec<Cell> = (w.start.x..=w.goal.x).map(|x| Cell::new(x, w.start.y)).collect();
//!         Plan { success: path.last() == Some(&w.goal), path, episodes: 0, failure: None }
//!     }
//! }
//! impl PlannerParams for EastParams {
//!     fn build(&self, _trace: bool) -> Box<dyn Planner> { Box::new(East) }
//! }
//! let reg = Registry::builtin().with(kind::<EastParams>("east", "East", "straight east"));
//! assert!(reg.get("east").is_some() && reg.get("ql").is_some());
//! let cfg = reg.get("east").unwrap().configure(toml::toml! { stride = 2 }).unwrap();
//! assert_eq!(cfg.params()["stride"], 2);
//! ```

use super::astar::AStarParams;
use super::dmmtql::DmmtqlParams;
use super::doql::DoqlParams;
use super::ql::QlParams;
use super::{Planner, PlannerParams};
use crate::ranges::RangeTable;
use std::fmt::Debug;
use std::marker::PhantomData;
use std::sync::Arc;

/// One kind of planner: its names and how to read its parameters.
pub trait PlannerKind: Send + Sync {
    /// The `kind` of experiment files (`"ql"`).
    fn kind(&self) -> &'static str;
    /// The name a planner of this kind gets when its table has none (`"QL"`).
    fn default_name(&self) -> &'static str;
    /// One line for help texts.
    fn about(&self) -> &'static str;
    /// The kind's parameters from its table (without `kind` and `name`); the error is the
    /// deserialiser's message.
    fn configure(&self, params: toml::Table) -> Result<Arc<dyn PlannerConfig>, String>;
    /// The valid range of each numeric key of the kind's table.
    fn ranges(&self) -> &'static RangeTable;
}

/// A planner kind with its parameters resolved.
pub trait PlannerConfig: Send + Sync + Debug {
    fn kind(&self) -> &'static str;
    /// A fresh planner for one run.
    fn build(&self, trace: bool) -> Box<dyn Planner>;
    /// Every parameter with its defaults filled in, for results files.
    fn params(&self) -> serde_json::Value;
}

/// The [`PlannerKind`] of a parameters type; see [`kind`].
pub struct Kind<P> {
    kind: &'static str,
    default_name: &'static str,
    about: &'static str,
    params: PhantomData<fn() -> P>,
}

/// The kind `kind` (default planner name `default_name`) whose parameters are `P`.
pub const fn kind<P: PlannerParams>(
    kind: &'static str,
    default_name: &'static str,
    about: &'static str,
) -> Kind<P> {
    Kind {
        kind,
        default_name,
        about,
        params: PhantomData,
    }
}

#[derive(Debug)]
struct Config<P> {
    kind: &'static str,
    params: P,
}

impl<P: PlannerParams> PlannerConfig for Config<P> {
    fn kind(&self) -> &'static str {
        self.kind
    }
    fn build(&self, trace: bool) -> Box<dyn Planner> {
        self.params.build(trace)
    }
    fn params(&self) -> serde_json::Value {
        serde_json::to_value(&self.params).unwrap_or(serde_json::Value::Null)
    }
}

impl<P: PlannerParams> PlannerKind for Kind<P> {
    fn kind(&self) -> &'static str {
        self.kind
    }
    fn default_name(&self) -> &'static str {
        self.default_name
    }
    fn about(&self) -> &'static str {
        self.about
    }
    fn configure(&self, params: toml::Table) -> Result<Arc<dyn PlannerConfig>, String> {
        let params =
            P::deserialize(toml::Value::Table(params)).map_err(|e| e.message().to_string())?;
        Ok(Arc::new(Config {
            kind: self.kind,
            params,
        }))
    }
    fn ranges(&self) -> &'static RangeTable {
        P::ranges()
    }
}

/// The planner kinds known to a loader.
pub struct Registry {
    kinds: Vec<Box<dyn PlannerKind>>,
}

impl Registry {
    /// amrlab's own planners.
    pub fn builtin() -> Registry {
        Registry { kinds: Vec::new() }
            .with(kind::<QlParams>(
                "ql",
                "QL",
                "Q-learning (paper sec. 3.2, Eq. 1 and 4)",
            ))
            .with(kind::<DmmtqlParams>(
                "dmmtql",
                "DMMTQL",
                "distance metric and moving target Q-learning (paper sec. 3.3)",
            ))
            .with(kind::<DoqlParams>(
                "doql",
                "DOQL",
                "distortion and optimization Q-learning (paper sec. 3.4)",
            ))
            .with(kind::<AStarParams>(
                "astar",
                "A*",
                "A*, the optimal reference",
            ))
    }

    /// This registry with `kind` added (or replacing a kind of the same name).
    pub fn with(mut self, kind: impl PlannerKind + 'static) -> Registry {
        self.kinds.retain(|k| k.kind() != kind.kind());
        self.kinds.push(Box::new(kind));
        self
    }

    pub fn get(&self, kind: &str) -> Option<&dyn PlannerKind> {
        self.kinds.iter().find(|k| k.kind() == kind).map(|k| &**k)
    }

    /// The kinds, in registration order.
    pub fn kinds(&self) -> impl Iterator<Item = &dyn PlannerKind> {
        self.kinds.iter().map(|k| &**k)
    }
}

impl Default for Registry {
    fn default() -> Self {
        Registry::builtin()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_kinds_resolve_defaults_and_refuse_unknown_keys() {
        let reg = Registry::builtin();
        let names: Vec<&str> = reg.kinds().map(|k| k.kind()).collect();
        assert_eq!(names, ["ql", "dmmtql", "doql", "astar"]);
        let ql = reg
            .get("ql")
            .unwrap()
            .configure(toml::Table::new())
            .unwrap();
        assert_eq!(ql.params()["alpha"], 0.1);
        let err = reg
            .get("astar")
            .unwrap()
            .configure(toml::toml! { alpha = 1 })
            .unwrap_err();
        assert!(err.contains("unknown field `alpha`"), "{err}");
        assert!(reg.get("nope").is_none());
    }
}

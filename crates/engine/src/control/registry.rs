//! The local controller kinds an experiment can name (`[execution.controller] kind =
//! "..."`), in one list, as the planners have theirs (`plan::registry`). Adding a
//! controller is its own file (a parameters type implementing [`ControllerParams`]) plus
//! one line in [`Registry::builtin`]; a library user adds kinds of their own with
//! [`Registry::with`]:
//!
//! ```
//! use amrlab_engine::control::registry::{ControllerParams, Registry, kind};
//! use amrlab_engine::control::{ControlInput, ControlMode, ControlOutput, ControllerSetup, LocalController};
//!
//! /// A controller that always stands still (a toy).
//! #[derive(Debug, Clone, PartialEq, Default, serde::Deserialize, serde::Serialize)]
//! #[serde(deny_unknown_fields, default)]
//! struct StandParams { patience_s: f64 }
//! struct Stand;
//! impl LocalController for Stand {
//!     fn command(&mut self, _: &ControlInput<'_>) -> ControlOutput {
//!         ControlOutput { left: 0, right: 0, mode: ControlMode::Hold, measured: None, obstacle: None }
//!     }
//! }
//! impl ControllerParams for StandParams {
//!     fn build(&self, _: &ControllerSetup) -> Box<dyn LocalController> { Box::new(Stand) }
//! }
//! let reg = Registry::builtin().with(kind::<StandParams>("stand", "never moves"));
//! assert!(reg.get("stand").is_some() && reg.get("cone").is_some());
//! let cfg = reg.get("stand").unwrap().configure(toml::toml! { patience_s = 2.0 }).unwrap();
//! assert_eq!(cfg.params()["patience_s"], 2.0);
//!
//! // An experiment file names it once the loader knows it.
//! use amrlab_engine::experiment::{kinds::Kinds, spec};
//! let kinds = Kinds::builtin().with_controller(kind::<StandParams>("stand", "never moves"));
//! let file = std::path::Path::new("../../experiments/fig1.toml");
//! let text = std::fs::read_to_string(file).unwrap()
//!     + "[execution.controller]\nkind = \"stand\"\npatience_s = 1.5\n";
//! let exp = spec::parse_with(&kinds, file, &text).unwrap();
//! assert_eq!(exp.controller.kind(), "stand");
//! assert!(spec::parse(file, &text).is_err(), "the builtin loader knows no `stand`");
//! ```

pub use super::ControllerParams;
use super::cone::ConeParams;
use super::dwa::DwaParams;
use super::{ControllerSetup, LocalController};
use crate::ranges::RangeTable;
use std::fmt::Debug;
use std::marker::PhantomData;
use std::sync::Arc;

/// One kind of controller: its name and how to read its parameters.
pub trait ControllerKind: Send + Sync {
    /// The `kind` of experiment files (`"cone"`).
    fn kind(&self) -> &'static str;
    /// One line for help texts.
    fn about(&self) -> &'static str;
    /// The kind's parameters from its table (without `kind`); the error is the
    /// deserialiser's message.
    fn configure(&self, params: toml::Table) -> Result<Arc<dyn ControllerConfig>, String>;
    fn ranges(&self) -> &'static RangeTable;
}

/// A controller kind with its parameters resolved.
pub trait ControllerConfig: Send + Sync + Debug {
    fn kind(&self) -> &'static str;
    fn build(&self, setup: &ControllerSetup) -> Box<dyn LocalController>;
    /// Every parameter with its defaults filled in, for results files.
    fn params(&self) -> serde_json::Value;
}

/// The [`ControllerKind`] of a parameters type; see [`kind`].
pub struct Kind<P> {
    kind: &'static str,
    about: &'static str,
    params: PhantomData<fn() -> P>,
}

/// The kind `kind` whose parameters are `P`.
pub const fn kind<P: ControllerParams>(kind: &'static str, about: &'static str) -> Kind<P> {
    Kind {
        kind,
        about,
        params: PhantomData,
    }
}

#[derive(Debug)]
struct Config<P> {
    kind: &'static str,
    params: P,
}

impl<P: ControllerParams> ControllerConfig for Config<P> {
    fn kind(&self) -> &'static str {
        self.kind
    }
    fn build(&self, setup: &ControllerSetup) -> Box<dyn LocalController> {
        self.params.build(setup)
    }
    fn params(&self) -> serde_json::Value {
        serde_json::to_value(&self.params).unwrap_or(serde_json::Value::Null)
    }
}

impl<P: ControllerParams> ControllerKind for Kind<P> {
    fn kind(&self) -> &'static str {
        self.kind
    }
    fn about(&self) -> &'static str {
        self.about
    }
    fn configure(&self, params: toml::Table) -> Result<Arc<dyn ControllerConfig>, String> {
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

/// The controller kinds known to a loader.
pub struct Registry {
    kinds: Vec<Box<dyn ControllerKind>>,
}

impl Registry {
    /// amrlab's own controllers.
    pub fn builtin() -> Registry {
        Registry { kinds: Vec::new() }
            .with(kind::<ConeParams>(
                "cone",
                "the seed's collision cone (sec. 4.5, Eq. 15-21) over the PID line follower",
            ))
            .with(kind::<DwaParams>(
                "dwa",
                "a dynamic window: sampled arcs scored by named weights",
            ))
    }

    /// With one more kind (replacing a kind of the same name).
    pub fn with(mut self, k: impl ControllerKind + 'static) -> Registry {
        self.kinds.retain(|o| o.kind() != k.kind());
        self.kinds.push(Box::new(k));
        self
    }

    pub fn get(&self, kind: &str) -> Option<&dyn ControllerKind> {
        self.kinds
            .iter()
            .find(|k| k.kind() == kind)
            .map(|k| k.as_ref())
    }

    pub fn kinds(&self) -> impl Iterator<Item = &dyn ControllerKind> {
        self.kinds.iter().map(|k| k.as_ref())
    }

    /// The default kind: the seed's.
    pub const DEFAULT: &'static str = "cone";
}

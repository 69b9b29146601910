//! The perception handler chain (thesis 3.2.2, 3.2.3, 4.3): processors that turn
//! the newest [`SensorFrame`] into STM objects, run by the executive every tick.
//!
//! Handlers that read the sensors come first ([`SelfPerceptor`],
//! [`LocationPerceptor`], [`IVTPerceptor`]); handlers that refine what is already
//! in STM follow ([`RelativePositionPerceptor`]); an export handler
//! ([`PlannerExport`]) at the end tells the executive that STM is ready to publish.
//! Which handlers run, in which order, comes from the scenario's
//! `perception_handlers` list ([`PerceptionChain::from_names`]); each can be
//! disabled or slowed to every N ticks (thesis 3.2.3: "perception handlers can be
//! temporarily disabled or slowed down").
//!
//! Every key a handler writes is in `docs/stm-keys.md`.
//!
//! Handlers run inside the 30 Hz loop: [`PerceptionHandler::perceive`] must not
//! allocate, block or log, and does bounded work (proportional to the detections
//! and STM objects, both capped).

use core::any::Any;

use spoac_ipc_schema::{SensorFrame, keys};
use spoac_memory::{Stm, StmError};

mod door;
mod export;
mod ivt;
mod location;
mod relative;
mod self_perceptor;

pub use door::DoorPerceptor;
pub use export::{ExportSink, PlannerExport};
pub use ivt::{IVTPerceptor, MIN_CONFIDENCE};
pub use location::LocationPerceptor;
pub use relative::{RelativePositionPerceptor, STACK_TOLERANCE_M};
pub use self_perceptor::SelfPerceptor;

/// How many of [`keys::HANDLERS`] are the thesis's (the first ones):
/// [`PerceptionChain::thesis`] chains them.
pub const THESIS_HANDLERS: usize = 5;

/// Handlers one chain holds.
pub const MAX_HANDLERS: usize = 8;

/// Names [`PerceptionChain::from_names`] knows, in thesis order: the registry's
/// [`keys::HANDLERS`] (a test checks that each one builds).
pub const HANDLER_NAMES: [&str; 6] = keys::HANDLERS;

/// The thesis's name of the export handler (section 5.3), accepted as an alias of
/// `PlannerExport`.
pub const PLAN_NETWORK_ALIAS: &str = keys::PLAN_NETWORK_ALIAS;

/// A perception handler: one processor of the chain.
pub trait PerceptionHandler: Any + Send {
    /// The handler's name in scenarios (`IVTPerceptor`).
    fn name(&self) -> &'static str;

    /// Called once before the first tick (e.g. to enter the robot's own hands).
    /// May allocate.
    fn start(&mut self, _stm: &mut Stm, _now_ns: u64) -> Result<(), StmError> {
        Ok(())
    }

    /// Processes one frame into STM. Must not allocate.
    fn perceive(&mut self, frame: &SensorFrame, stm: &mut Stm, now_ns: u64) -> Result<(), StmError>;
}

/// A handler failed on a tick (e.g. STM is full). `Copy`: reporting it allocates nothing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("perception handler {handler}: {error}")]
pub struct HandlerError {
    /// The handler's name.
    pub handler: &'static str,
    /// What STM refused.
    pub error: StmError,
}

/// A chain could not be built or configured. Cold path.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum ChainError {
    /// A handler name that is not known.
    #[error(
        "unknown perception handler {name:?} (entry {index} of the list): expected one of {}",
        keys::HANDLERS.join(", ")
    )]
    UnknownHandler {
        /// The name.
        name: String,
        /// Its 1-based position in the list.
        index: usize,
    },
    /// A `:option` after a name that is not `off` or `every=N` (N ≥ 1).
    #[error(
        "perception handler entry {index} ({entry:?}): bad option {option:?}, expected `off` or `every=N` with N ≥ 1"
    )]
    BadOption {
        /// The whole entry.
        entry: String,
        /// Its 1-based position.
        index: usize,
        /// The option.
        option: String,
    },
    /// The same handler twice.
    #[error("perception handler {name} is listed twice (entry {index})")]
    Duplicate {
        /// The name.
        name: String,
        /// 1-based position of the second one.
        index: usize,
    },
    /// More handlers than [`MAX_HANDLERS`].
    #[error("a perception chain holds at most {capacity} handlers")]
    TooManyHandlers {
        /// The capacity.
        capacity: usize,
    },
    /// A name that is not in this chain.
    #[error("perception handler {name:?} is not in the chain")]
    NotInChain {
        /// The name.
        name: String,
    },
    /// A period of 0 ticks.
    #[error("perception handler {name}: the period must be at least 1 tick")]
    ZeroPeriod {
        /// The name.
        name: String,
    },
}

struct Slot {
    handler: Box<dyn PerceptionHandler>,
    enabled: bool,
    every_n_ticks: u32,
    runs: u64,
}

/// An ordered chain of at most [`MAX_HANDLERS`] handlers.
pub struct PerceptionChain {
    slots: Vec<Slot>,
    ticks: u64,
    errors: u64,
}

impl core::fmt::Debug for PerceptionChain {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let mut list = f.debug_list();
        for slot in &self.slots {
            list.entry(&(slot.handler.name(), slot.enabled, slot.every_n_ticks, slot.runs));
        }
        list.finish()
    }
}

impl Default for PerceptionChain {
    fn default() -> Self {
        PerceptionChain::new()
    }
}

impl PerceptionChain {
    /// An empty chain (capacity for [`MAX_HANDLERS`] allocated now).
    pub fn new() -> PerceptionChain {
        PerceptionChain { slots: Vec::with_capacity(MAX_HANDLERS), ticks: 0, errors: 0 }
    }

    /// The five handlers of the thesis's `make-drink` scenario, in order.
    pub fn thesis() -> PerceptionChain {
        PerceptionChain::from_names(&keys::HANDLERS[..THESIS_HANDLERS]).expect("the registered names are built in")
    }

    /// A built-in handler by name (`PlanNetworkPerceptionHandler` is `PlannerExport`).
    pub fn builtin(name: &str) -> Option<Box<dyn PerceptionHandler>> {
        Some(match name {
            SelfPerceptor::NAME => Box::new(SelfPerceptor::new()),
            LocationPerceptor::NAME => Box::new(LocationPerceptor::new()),
            IVTPerceptor::NAME => Box::new(IVTPerceptor::new()),
            RelativePositionPerceptor::NAME => Box::new(RelativePositionPerceptor::new()),
            PlannerExport::NAME | PLAN_NETWORK_ALIAS => Box::new(PlannerExport::new()),
            DoorPerceptor::NAME => Box::new(DoorPerceptor::new()),
            _ => return None,
        })
    }

    /// Builds the chain from a scenario's handler list. Each entry is a name,
    /// optionally followed by `:off` (in the chain but disabled) or `:every=N` (runs
    /// every N-th tick): `["SelfPerceptor", "IVTPerceptor:every=3"]`.
    pub fn from_names<S: AsRef<str>>(names: &[S]) -> Result<PerceptionChain, ChainError> {
        let mut chain = PerceptionChain::new();
        for (i, entry) in names.iter().enumerate() {
            let index = i + 1;
            let entry = entry.as_ref().trim();
            let (name, option) = match entry.split_once(':') {
                Some((name, option)) => (name.trim(), Some(option.trim())),
                None => (entry, None),
            };
            let handler = PerceptionChain::builtin(name)
                .ok_or_else(|| ChainError::UnknownHandler { name: name.to_owned(), index })?;
            if chain.position(handler.name()).is_some() {
                return Err(ChainError::Duplicate { name: handler.name().to_owned(), index });
            }
            let (enabled, every_n_ticks) = match option {
                None => (true, 1),
                Some("off") => (false, 1),
                Some(option) => match option.strip_prefix("every=").and_then(|n| n.parse::<u32>().ok()) {
                    Some(n) if n >= 1 => (true, n),
                    _ => {
                        return Err(ChainError::BadOption {
                            entry: entry.to_owned(),
                            index,
                            option: option.to_owned(),
                        });
                    }
                },
            };
            chain.push(handler)?;
            let slot = chain.slots.last_mut().expect("just pushed");
            slot.enabled = enabled;
            slot.every_n_ticks = every_n_ticks;
        }
        Ok(chain)
    }

    /// Appends a handler (built-in or the caller's own).
    pub fn push(&mut self, handler: Box<dyn PerceptionHandler>) -> Result<(), ChainError> {
        if self.slots.len() == MAX_HANDLERS {
            return Err(ChainError::TooManyHandlers { capacity: MAX_HANDLERS });
        }
        self.slots.push(Slot { handler, enabled: true, every_n_ticks: 1, runs: 0 });
        Ok(())
    }

    fn position(&self, name: &str) -> Option<usize> {
        self.slots.iter().position(|s| s.handler.name() == name)
    }

    fn slot_mut(&mut self, name: &str) -> Result<&mut Slot, ChainError> {
        let canonical = if name == PLAN_NETWORK_ALIAS { PlannerExport::NAME } else { name };
        let index = self.position(canonical).ok_or_else(|| ChainError::NotInChain { name: name.to_owned() })?;
        Ok(&mut self.slots[index])
    }

    /// Enables or disables a handler.
    pub fn set_enabled(&mut self, name: &str, enabled: bool) -> Result<(), ChainError> {
        self.slot_mut(name)?.enabled = enabled;
        Ok(())
    }

    /// Runs a handler only every `every_n_ticks` ticks (1 = every tick).
    pub fn set_period(&mut self, name: &str, every_n_ticks: u32) -> Result<(), ChainError> {
        if every_n_ticks == 0 {
            return Err(ChainError::ZeroPeriod { name: name.to_owned() });
        }
        self.slot_mut(name)?.every_n_ticks = every_n_ticks;
        Ok(())
    }

    /// Whether `name` is in the chain and enabled.
    pub fn is_enabled(&self, name: &str) -> bool {
        self.position(name).is_some_and(|i| self.slots[i].enabled)
    }

    /// The handler names in order.
    pub fn names(&self) -> impl Iterator<Item = &'static str> + '_ {
        self.slots.iter().map(|s| s.handler.name())
    }

    /// How often the handler `name` has run.
    pub fn runs(&self, name: &str) -> Option<u64> {
        self.position(name).map(|i| self.slots[i].runs)
    }

    /// Handler errors since the chain was built.
    pub fn error_count(&self) -> u64 {
        self.errors
    }

    /// The first handler of type `T`, e.g. `chain.handler_mut::<PlannerExport>()`.
    pub fn handler_mut<T: PerceptionHandler>(&mut self) -> Option<&mut T> {
        self.slots.iter_mut().find_map(|s| (s.handler.as_mut() as &mut dyn Any).downcast_mut::<T>())
    }

    /// Whether an enabled [`PlannerExport`] ran since the last call: the executive
    /// publishes its STM snapshot when this is true.
    pub fn take_export_request(&mut self) -> bool {
        self.handler_mut::<PlannerExport>().is_some_and(PlannerExport::take_request)
    }

    /// Runs every handler's start-up hook, in order; the first error is returned
    /// after all have run.
    pub fn start(&mut self, stm: &mut Stm, now_ns: u64) -> Result<(), HandlerError> {
        let mut first = None;
        for slot in &mut self.slots {
            if let Err(error) = slot.handler.start(stm, now_ns) {
                self.errors += 1;
                first.get_or_insert(HandlerError { handler: slot.handler.name(), error });
            }
        }
        first.map_or(Ok(()), Err)
    }

    /// Runs the handlers due this tick, in order. A failing handler does not stop
    /// the others; the first error is returned. Allocation-free.
    pub fn perceive(&mut self, frame: &SensorFrame, stm: &mut Stm, now_ns: u64) -> Result<(), HandlerError> {
        let tick = self.ticks;
        self.ticks += 1;
        let mut first = None;
        for slot in &mut self.slots {
            if !slot.enabled || !tick.is_multiple_of(u64::from(slot.every_n_ticks)) {
                continue;
            }
            slot.runs += 1;
            if let Err(error) = slot.handler.perceive(frame, stm, now_ns) {
                self.errors += 1;
                first.get_or_insert(HandlerError { handler: slot.handler.name(), error });
            }
        }
        first.map_or(Ok(()), Err)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_names_and_bad_options_are_named() {
        let err = PerceptionChain::from_names(&["SelfPerceptor", "XRayPerceptor"]).unwrap_err();
        assert_eq!(err, ChainError::UnknownHandler { name: "XRayPerceptor".into(), index: 2 });
        assert!(err.to_string().contains("XRayPerceptor") && err.to_string().contains("entry 2"));
        let err = PerceptionChain::from_names(&["IVTPerceptor:every=0"]).unwrap_err();
        assert!(matches!(err, ChainError::BadOption { index: 1, .. }), "{err}");
        let err = PerceptionChain::from_names(&["IVTPerceptor:sometimes"]).unwrap_err();
        assert!(err.to_string().contains("sometimes"), "{err}");
        let err = PerceptionChain::from_names(&["IVTPerceptor", "IVTPerceptor"]).unwrap_err();
        assert!(matches!(err, ChainError::Duplicate { index: 2, .. }), "{err}");
    }

    #[test]
    fn options_and_the_thesis_alias() {
        let chain =
            PerceptionChain::from_names(&["SelfPerceptor:off", "IVTPerceptor:every=3", PLAN_NETWORK_ALIAS]).unwrap();
        assert_eq!(chain.names().collect::<Vec<_>>(), ["SelfPerceptor", "IVTPerceptor", "PlannerExport"]);
        assert!(!chain.is_enabled("SelfPerceptor"));
        assert!(chain.is_enabled("IVTPerceptor"));
    }

    #[test]
    fn every_registered_handler_builds_and_an_unknown_one_is_refused() {
        for name in keys::HANDLERS {
            let chain = PerceptionChain::from_names(&[name]).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(chain.names().collect::<Vec<_>>(), [name]);
            assert!(chain.is_enabled(name));
        }
        let all = PerceptionChain::from_names(&keys::HANDLERS).unwrap();
        assert_eq!(all.names().collect::<Vec<_>>(), keys::HANDLERS);
        assert_eq!(HANDLER_NAMES, keys::HANDLERS);
        let alias = PerceptionChain::from_names(&[keys::PLAN_NETWORK_ALIAS]).unwrap();
        assert_eq!(alias.names().collect::<Vec<_>>(), [PlannerExport::NAME]);

        let err = PerceptionChain::from_names(&["MindReader"]).unwrap_err();
        assert_eq!(err, ChainError::UnknownHandler { name: "MindReader".into(), index: 1 });
        for name in keys::HANDLERS {
            assert!(err.to_string().contains(name), "{err} lists {name}");
        }
        assert!(PerceptionChain::builtin("selfperceptor").is_none(), "names are case-sensitive");
    }

    #[test]
    fn each_handler_carries_its_thesis_name() {
        assert_eq!(SelfPerceptor::new().name(), "SelfPerceptor");
        assert_eq!(LocationPerceptor::new().name(), "LocationPerceptor");
        assert_eq!(IVTPerceptor::new().name(), "IVTPerceptor");
        assert_eq!(RelativePositionPerceptor::new().name(), "RelativePositionPerceptor");
        assert_eq!(PlannerExport::new().name(), "PlannerExport");
        assert_eq!(PLAN_NETWORK_ALIAS, "PlanNetworkPerceptionHandler");
    }

    #[test]
    fn at_most_max_handlers() {
        let mut chain = PerceptionChain::new();
        for _ in 0..MAX_HANDLERS {
            chain.push(Box::new(PlannerExport::new())).unwrap();
        }
        assert_eq!(
            chain.push(Box::new(PlannerExport::new())),
            Err(ChainError::TooManyHandlers { capacity: MAX_HANDLERS })
        );
    }
}

//! `PlannerExport` (the thesis's `PlanNetworkPerceptionHandler`, 5.3): the export
//! processor at the end of the chain (3.2.2).

use spoac_ipc_schema::{SensorFrame, keys};
use spoac_memory::{Stm, StmError};

use super::PerceptionHandler;

/// A callback the export handler calls with the STM after the chain ran. It runs in
/// the executive's loop: it must not allocate or block.
pub type ExportSink = Box<dyn FnMut(&Stm, u64) + Send>;

/// Does no perception of its own. Each time it runs it raises a flag that the
/// executive takes with [`PerceptionChain::take_export_request`](super::PerceptionChain::take_export_request)
/// to publish its STM snapshot to the planner's execution monitor, and calls the
/// optional [`ExportSink`]. Slowing it (`PlannerExport:every=N`) slows the planner's
/// updates without touching perception. Filtering what the planner sees is the
/// scenario's predicate list's job, not this handler's.
#[derive(Default)]
pub struct PlannerExport {
    pending: bool,
    exports: u64,
    sink: Option<ExportSink>,
}

impl core::fmt::Debug for PlannerExport {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct(Self::NAME)
            .field("pending", &self.pending)
            .field("exports", &self.exports)
            .field("sink", &self.sink.is_some())
            .finish()
    }
}

impl PlannerExport {
    /// The handler's name in scenarios (the thesis's is
    /// [`PLAN_NETWORK_ALIAS`](keys::PLAN_NETWORK_ALIAS)).
    pub const NAME: &'static str = keys::HANDLERS[4];

    /// A handler without a sink.
    pub fn new() -> PlannerExport {
        PlannerExport::default()
    }

    /// Installs (or replaces) the sink; returns the previous one.
    pub fn set_sink(&mut self, sink: ExportSink) -> Option<ExportSink> {
        self.sink.replace(sink)
    }

    /// Whether it ran since the last call (and clears the flag).
    pub fn take_request(&mut self) -> bool {
        core::mem::take(&mut self.pending)
    }

    /// How often it ran.
    pub fn exports(&self) -> u64 {
        self.exports
    }
}

impl PerceptionHandler for PlannerExport {
    fn name(&self) -> &'static str {
        Self::NAME
    }

    fn perceive(&mut self, _frame: &SensorFrame, stm: &mut Stm, now_ns: u64) -> Result<(), StmError> {
        self.pending = true;
        self.exports += 1;
        if let Some(sink) = self.sink.as_mut() {
            sink(stm, now_ns);
        }
        Ok(())
    }
}

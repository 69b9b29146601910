//! Named capacities of every fixed-size container in the contracts, and the error
//! returned when one would be exceeded. Nothing in SPOAC grows past these numbers;
//! a full container is an error the caller sees, never a silent truncation.

/// Longest name (object id, property key, OAC name, colour…) in bytes of UTF-8.
pub const NAME_CAPACITY: usize = 31;
/// Longest free text (a PKS goal, a scenario name with bindings) in bytes of UTF-8.
pub const TEXT_CAPACITY: usize = 1024;
/// Objects one STM (and one `StmSnapshot`) holds.
pub const STM_MAX_OBJECTS: usize = 64;
/// Properties one STM object holds.
pub const STM_MAX_PROPERTIES: usize = 32;
/// Parameter objects of one OAC instance.
pub const OAC_MAX_PARAMS: usize = 8;
/// OACs waiting in the executive's queue.
pub const OAC_QUEUE_CAPACITY: usize = 32;
/// Camera detections in one `SensorFrame`.
pub const MAX_DETECTIONS: usize = 32;
/// Doors (hinged appliance fronts) reported in one `SensorFrame`.
pub const MAX_DOORS: usize = 4;
/// Hands of the robot (right = 0, left = 1).
pub const HAND_COUNT: usize = 2;
/// Configuration entries in one `ActionConfigResponse`.
pub const CONFIG_CAPACITY: usize = 16;
/// Sub-OACs a super-OAC configuration can name.
pub const SUB_OAC_CAPACITY: usize = 8;
/// Objects carried inside an `ActionConfigRequest`: every parameter plus `self`.
pub const CONFIG_REQUEST_OBJECTS: usize = OAC_MAX_PARAMS + 1;
/// Planned actions a `PlannerInfoResponse` lists.
pub const PLAN_LIST_CAPACITY: usize = 32;

/// A fixed-capacity container or string would have to grow.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum CapacityError {
    /// A name is longer than [`NAME_CAPACITY`] bytes.
    #[error("name of {len} bytes exceeds the capacity of {capacity} bytes")]
    NameTooLong {
        /// Length of the rejected name in bytes.
        len: usize,
        /// The capacity ([`NAME_CAPACITY`]).
        capacity: usize,
    },
    /// A text is longer than [`TEXT_CAPACITY`] bytes.
    #[error("text of {len} bytes exceeds the capacity of {capacity} bytes")]
    TextTooLong {
        /// Length of the rejected text in bytes.
        len: usize,
        /// The capacity ([`TEXT_CAPACITY`]).
        capacity: usize,
    },
    /// A fixed-size list (objects, properties, parameters, detections…) is full.
    #[error("{what} is full: capacity {capacity}")]
    Full {
        /// Which list: "STM objects", "object properties", "OAC parameters", …
        what: &'static str,
        /// Its capacity.
        capacity: usize,
    },
}

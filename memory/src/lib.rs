//! # spoac-memory
//!
//! Short-term memory ([`Stm`]): the fixed-capacity object store that perception
//! handlers and skills write and the executive publishes as `StmSnapshot`s.
//! Long-term memory (the JSON library of OACs and scenarios) is added by the LTM
//! work (issue 4).

#![warn(missing_docs)]

mod stm;

pub use stm::{DECAY_TABLE_CAPACITY, DecayTable, SELF_ID, Stm, StmError};

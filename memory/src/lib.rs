//! # spoac-memory
//!
//! The memories of the SPOAC executive (thesis 4.3, 4.4):
//!
//! * **Short-term memory** ([`Stm`]): the fixed-capacity object store that
//!   perception handlers and skills write and the executive publishes as
//!   `StmSnapshot`s. Stamped writes, decay horizons per key ([`DecayTable`]),
//!   allocation-free after [`Stm::new`].
//! * **Long-term memory** ([`Library`]): one JSON document per OAC and per
//!   scenario (format: `library/README.md`), checked as a whole on
//!   [`Library::load`] — every problem is reported with file, line and column
//!   ([`Report`]) and every good document still loads. Queries: getScenario
//!   ([`Library::scenario`]), getAction ([`Library::action`]) and getActionConfig
//!   ([`Library::action_config`], `match` rules compiled at load time, no
//!   allocation per query).
//! * Every name a document uses (actions, perception handlers, activity
//!   controllers, action-configuration keys with the kind and symbols each takes)
//!   is checked against the shared registry `spoac_ipc_schema::keys`
//!   ([`KNOWN_ACTIONS`], [`ACTION_CONFIG_KEYS`]); memory keeps no list of its own.
//! * The ARMAR-III library of thesis section 5 ships in `library/`
//!   ([`default_library_dir`], overridable with `SPOAC_LIBRARY`).
//!
//! The crate makes no IPC calls: the `spoac ltm` process that serves the library
//! is a role of `spoac-roles`.
//!
//! ```
//! use core::mem::MaybeUninit;
//! use spoac_ipc_schema::keys::{self, ids};
//! use spoac_ipc_schema::{ActionConfigRequest, ConfigStatus, Name, OacInstance, Value};
//! use spoac_memory::{BUILTIN_LIBRARY_DIR, Library};
//!
//! let library = Library::load(BUILTIN_LIBRARY_DIR)?.into_clean().expect("the shipped library is clean");
//! assert!(library.action("grasp").unwrap().plannable);
//!
//! let oac = OacInstance::new(1, "grasp", &["burti1", ids::STOVE, ids::RIGHT_HAND])?;
//! let mut request = ActionConfigRequest::new_boxed(7, oac);
//! request.push_object(Name::new("burti1")?)?.set(Name::new(keys::IVT_NAME)?, Value::Symbol(Name::new("burti")?), 0, 0)?;
//! let mut slot = MaybeUninit::uninit();
//! let response = library.action_config(&request, &mut slot);
//! assert_eq!((response.status, response.action.as_str()), (ConfigStatus::Matched, "BoxGrasp"));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![warn(missing_docs)]

mod ltm;

mod stm;

pub use ltm::{
    ACTION_CONFIG_KEYS, BUILTIN_LIBRARY_DIR, ConfigKeySpec, DocKind, KNOWN_ACTIONS, KNOWN_ACTIVITY_CONTROLLERS,
    KNOWN_PERCEPTION_HANDLERS, LIBRARY_ENV, Library, LibraryError, Loaded, Pos, Problem, ProblemKind, Report,
    SUPER_OAC_ACTION, decay_table, default_library_dir,
};
pub use stm::{DECAY_TABLE_CAPACITY, DecayTable, Stm, StmError};

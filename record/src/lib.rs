//! # spoac-record
//!
//! Recording, inspecting and replaying what a SPOAC group did.
//!
//! * [`recorder`] — the recorder role ([`Recorder`], `spoac record`): a
//!   subscriber on every service of a group that writes an MCAP file ([`writer`]):
//!   each hot-path payload as its exact bytes under its versioned type name, the
//!   simulator's ground truth once a second, the scenario in use, its own counts of
//!   what it missed, and Foxglove's well-known channels derived from them
//!   ([`foxglove`]).
//! * [`reader`] — [`Recording::open`] reads a file back, up to its last complete
//!   chunk when the recorder was killed, and refuses a file of another schema.
//! * [`inspect`] — channels, counts, duration, losses and the task timeline.
//! * [`replay`] — publishes a recording into a fresh group with its recorded
//!   spacing, and re-runs today's planner on a recording's inputs to compare its
//!   decisions with the recorded ones.
//!
//! ```no_run
//! use spoac_record::{Recording, inspect::inspect};
//!
//! let recording = Recording::open("run.mcap".as_ref())?;
//! println!("{}", inspect(&recording)?);
//! # Ok::<(), spoac_record::ReadError>(())
//! ```

#![warn(missing_docs)]

mod ask;
pub mod background;
pub mod channels;
pub mod foxglove;
pub mod inspect;
pub mod reader;
pub mod recorder;
pub mod replay;
mod write_loop;
pub mod writer;

pub use background::Background;
pub use reader::{End, Message, ReadError, Recording};
pub use recorder::{Destination, Recorder, RecorderError, RecorderOptions, RecorderSummary, ViewOptions, Viewer};

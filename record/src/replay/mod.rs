//! Feeding a recording back: into a live group ([`publish()`]), or into today's
//! planner to compare its decisions with the recorded ones ([`decide()`]).

pub mod decide;
pub mod publish;

pub use decide::{DecideError, DecideReport, decide};
pub use publish::{PublishError, Published, Rate, parse_topics, publish};

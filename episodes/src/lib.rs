//! # spoac-episodes
//!
//! The episodic memory of the thesis's outlook: every OAC instance that ended,
//! with what the robot knew when it started, kept in an SQLite file (through
//! `rusqlite`, SQLite bundled) that any SQLite tool can open; and the
//! statistics that make the *M* of an OAC's triple (id, T, M) — "a statistical
//! measure of the OAC's success in the past".
//!
//! * [`Episode`]: one row (`episodes` table; `docs/episodes.md` documents the
//!   columns).
//! * [`EpisodeStore`]: the file, its versioned schema ([`SCHEMA_VERSION`],
//!   [`MIGRATIONS`]) and its queries.
//! * [`EpisodeBuilder`]: turns configuration requests and `cea/events` into
//!   episodes (pure: no IPC; the LTM role feeds it).
//! * [`EpisodeWriter`]: commits episodes from a thread of its own, bounded, so
//!   that a locked or damaged file never stops the process that records.
//! * [`Stats`] / [`StatsBuilder`]: success rates with Wilson intervals,
//!   durations, failure reasons, problematic transitions; [`Reliability`]: the
//!   per OAC × object class × hand estimates the planner turns into costs.
//!
//! ```
//! use spoac_episodes::{Episode, EpisodeStore, Filter, Outcome, StatsBuilder};
//!
//! let dir = std::env::temp_dir().join(format!("episodes-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir).unwrap();
//! let mut store = EpisodeStore::open(&dir.join("doc.sqlite")).unwrap();
//! let mut slipped = Episode::new("kitchen@1", 7, "grasp", &["cup", "Sideboard", "leftHand"], 40, Outcome::Failed);
//! slipped.hand = Some("leftHand".into());
//! store.insert(&[slipped]).unwrap();
//! let mut stats = StatsBuilder::default();
//! store.for_each(&Filter::default(), None, |e| stats.add(&e)).unwrap();
//! assert_eq!(stats.finish().groups[0].successes, 0);
//! # std::fs::remove_dir_all(&dir).unwrap();
//! ```
#![warn(missing_docs)]

mod builder;
mod episode;
mod stats;
mod store;
mod writer;

pub use builder::{EpisodeBuilder, MAX_OPEN};
pub use episode::{Episode, Outcome};
pub use stats::{
    Estimate, GroupKey, GroupStats, MAX_RULE_INDEX, MIN_TRANSITION_ATTEMPTS, NOT_THE_OACS_FAULT, PRIOR_WEIGHT,
    Reliability, ReliabilityRow, RuleRecord, Stats, StatsBuilder, TOP_REASONS, Transition, Z_95, is_attempt,
    wilson_interval,
};
pub use store::{APPLICATION_ID, DEFAULT_BUSY_TIMEOUT, EpisodeError, EpisodeStore, Filter, MIGRATIONS, SCHEMA_VERSION};
pub use writer::{BATCH_MAX, COMMIT_INTERVAL, EPISODE_BUFFER, EpisodeWriter, RETRY_INTERVAL, WriterStats};

/// Reads every episode matching `filter` and computes their [`Stats`].
pub fn stats(store: &EpisodeStore, filter: &Filter) -> Result<Stats, EpisodeError> {
    let mut builder = StatsBuilder::default();
    store.for_each(filter, None, |e| builder.add(&e))?;
    Ok(builder.finish())
}

/// Ticks of expected time to success per unit of step penalty (1/3 s at 30 Hz).
pub const PENALTY_TICKS: f64 = 10.0;

/// The planner's penalty of a step with `estimate`: its expected ticks until it
/// has succeeded ([`Estimate::expected_ticks_to_success`]) in units of
/// [`PENALTY_TICKS`]. A slow step and an unreliable one both cost more.
pub fn step_penalty(estimate: &Estimate) -> u32 {
    // An OAC that never got to start has no duration: count one unit a try, so
    // that its failures still cost.
    let floored = Estimate { ticks: estimate.ticks.max(PENALTY_TICKS), ..*estimate };
    let units = floored.expected_ticks_to_success() / PENALTY_TICKS;
    if units.is_finite() { units.round().clamp(0.0, u32::MAX as f64) as u32 } else { u32::MAX }
}

/// Reads every episode into a [`Reliability`] table (what the LTM serves).
pub fn reliability(store: &EpisodeStore) -> Result<Reliability, EpisodeError> {
    Ok(counts(store)?.0)
}

/// Reads every episode once into both tables the LTM keeps: the planner's
/// [`Reliability`] and the rules' [`RuleRecord`].
pub fn counts(store: &EpisodeStore) -> Result<(Reliability, RuleRecord), EpisodeError> {
    let mut table = Reliability::default();
    let mut rules = RuleRecord::default();
    store.for_each(&Filter::default(), None, |e| {
        table.add(&e);
        rules.add(&e);
    })?;
    Ok((table, rules))
}

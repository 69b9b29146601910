//! The planner's hash maps and sets.
//!
//! FxHash (rustc-hash) in the library: keys are small integers and vectors of
//! them from our own parser, so a keyed hash against flooding buys nothing, and
//! grounding a kitchen task spent a sixth of its time in SipHash. FxHash has
//! no random keys, so every map iterates alike in every run; a result taken
//! from that order would still change whenever the hash does. In this crate's
//! own unit tests every map gets random keys (std's `RandomState`) instead, so
//! such a dependence shows as two runs that differ
//! (`grounding_orders_operators_alike_every_time`).

/// The hasher of [`Map`] and [`Set`].
#[cfg(not(test))]
pub(crate) type Hasher = rustc_hash::FxBuildHasher;
/// The hasher of [`Map`] and [`Set`]: random keys per map in unit tests.
#[cfg(test)]
pub(crate) type Hasher = std::collections::hash_map::RandomState;

/// A hash map with the planner's [`Hasher`].
pub(crate) type Map<K, V> = std::collections::HashMap<K, V, Hasher>;
/// A hash set with the planner's [`Hasher`].
pub(crate) type Set<K> = std::collections::HashSet<K, Hasher>;

//! Statistics of the episodes: the thesis's *M*, "a statistical measure of the
//! OAC's success in the past".
//!
//! * [`Stats`]: per OAC × configuration rule × object class × hand, the success
//!   rate with a 95 % Wilson score interval, the mean and p90 duration in ticks
//!   and the most common failure reasons; and the *problematic transitions*,
//!   pairs `A → B` after which `B` fails more often than `A` or `B` does alone.
//! * [`Reliability`]: what the planner asks for: per OAC × object class × hand,
//!   a success probability and an expected duration that shrink towards the
//!   OAC's own average when there are few episodes.
//!
//! A stopped episode (reset, stopAction, a veto) says nothing about whether the
//! OAC works: it counts as an episode but not as an attempt.

use std::collections::{BTreeMap, HashMap};

use serde::{Deserialize, Serialize};

use crate::episode::{Episode, Outcome};

/// z for a two-sided 95 % interval.
pub const Z_95: f64 = 1.959_963_984_540_054;
/// Failure reasons listed per group.
pub const TOP_REASONS: usize = 3;
/// Fewest attempts after a predecessor before a transition can be problematic.
pub const MIN_TRANSITION_ATTEMPTS: u64 = 5;

/// The 95 % Wilson score interval of `successes` out of `attempts` (`(0, 1)`
/// when there are no attempts).
pub fn wilson_interval(successes: u64, attempts: u64) -> (f64, f64) {
    if attempts == 0 {
        return (0.0, 1.0);
    }
    let n = attempts as f64;
    let p = successes as f64 / n;
    let z2 = Z_95 * Z_95;
    let centre = (p + z2 / (2.0 * n)) / (1.0 + z2 / n);
    let half = Z_95 * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt() / (1.0 + z2 / n);
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

/// The key of a [`GroupStats`].
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct GroupKey {
    /// OAC name.
    pub oac: String,
    /// Configuration rule index, `None` = the default.
    pub rule: Option<u16>,
    /// Object class, if the OAC had an object.
    pub object_class: Option<String>,
    /// Hand, if any.
    pub hand: Option<String>,
}

impl core::fmt::Display for GroupKey {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let rule = self.rule.map_or_else(|| "default".to_owned(), |r| format!("rule {r}"));
        write!(
            f,
            "{} [{rule}, {}, {}]",
            self.oac,
            self.object_class.as_deref().unwrap_or("-"),
            self.hand.as_deref().unwrap_or("-")
        )
    }
}

/// The statistics of one OAC × rule × class × hand.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroupStats {
    /// What the group is.
    #[serde(flatten)]
    pub key: GroupKey,
    /// Episodes, stopped ones included.
    pub episodes: u64,
    /// Finished plus failed.
    pub attempts: u64,
    /// Finished.
    pub successes: u64,
    /// Stopped from outside.
    pub stopped: u64,
    /// successes ÷ attempts (0 without attempts).
    pub success_rate: f64,
    /// 95 % Wilson interval of the success rate.
    pub success_interval: (f64, f64),
    /// Mean ticks from start to end of the attempts that started.
    pub mean_ticks: f64,
    /// 90th percentile of the same.
    pub p90_ticks: u64,
    /// The most common failure reasons with their counts, most common first.
    pub failure_reasons: Vec<(String, u64)>,
}

/// A pair `before → after` in which `after` fails more often than either OAC alone.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Transition {
    /// The OAC that ended first.
    pub before: String,
    /// The OAC that followed it.
    pub after: String,
    /// Attempts of `after` right after `before`.
    pub attempts: u64,
    /// Failures among them.
    pub failures: u64,
    /// failures ÷ attempts.
    pub failure_rate: f64,
    /// 95 % Wilson interval of that rate.
    pub failure_interval: (f64, f64),
    /// `before`'s failure rate over all its attempts.
    pub before_failure_rate: f64,
    /// `after`'s failure rate over all its attempts.
    pub after_failure_rate: f64,
}

/// Everything `spoac episodes stats` prints.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Stats {
    /// Episodes read.
    pub episodes: u64,
    /// Per OAC × rule × class × hand, by OAC name then key.
    pub groups: Vec<GroupStats>,
    /// Problematic transitions, worst first.
    pub problematic_transitions: Vec<Transition>,
}

#[derive(Default)]
struct Tally {
    episodes: u64,
    attempts: u64,
    successes: u64,
    stopped: u64,
    durations: Vec<u64>,
    reasons: HashMap<String, u64>,
}

#[derive(Default, Clone, Copy)]
struct Rate {
    attempts: u64,
    failures: u64,
}

impl Rate {
    fn add(&mut self, failed: bool) {
        self.attempts += 1;
        self.failures += u64::from(failed);
    }

    fn rate(self) -> f64 {
        if self.attempts == 0 { 0.0 } else { self.failures as f64 / self.attempts as f64 }
    }
}

/// Builds [`Stats`] from episodes fed one at a time (oldest first).
#[derive(Default)]
pub struct StatsBuilder {
    episodes: u64,
    groups: BTreeMap<GroupKey, Tally>,
    per_oac: HashMap<String, Rate>,
    pairs: HashMap<(String, String), Rate>,
}

impl core::fmt::Debug for StatsBuilder {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("StatsBuilder").field("episodes", &self.episodes).field("groups", &self.groups.len()).finish()
    }
}

impl StatsBuilder {
    /// Adds one episode.
    pub fn add(&mut self, episode: &Episode) {
        self.episodes += 1;
        let key = GroupKey {
            oac: episode.oac.clone(),
            rule: episode.rule,
            object_class: episode.object_class.clone(),
            hand: episode.hand.clone(),
        };
        let tally = self.groups.entry(key).or_default();
        tally.episodes += 1;
        if episode.outcome == Outcome::Stopped {
            tally.stopped += 1;
            return;
        }
        let failed = episode.outcome == Outcome::Failed;
        tally.attempts += 1;
        tally.successes += u64::from(!failed);
        if episode.start_tick.is_some() {
            tally.durations.push(episode.duration_ticks());
        }
        if failed {
            *tally.reasons.entry(episode.reason.clone().unwrap_or_else(|| "unknown".to_owned())).or_default() += 1;
        }
        self.per_oac.entry(episode.oac.clone()).or_default().add(failed);
        if let Some(before) = &episode.previous_oac {
            self.pairs.entry((before.clone(), episode.oac.clone())).or_default().add(failed);
        }
    }

    /// The statistics of everything added.
    pub fn finish(self) -> Stats {
        let groups = self
            .groups
            .into_iter()
            .map(|(key, mut t)| {
                t.durations.sort_unstable();
                let mean_ticks = if t.durations.is_empty() {
                    0.0
                } else {
                    t.durations.iter().sum::<u64>() as f64 / t.durations.len() as f64
                };
                let p90_ticks = percentile(&t.durations, 0.9);
                let mut reasons: Vec<(String, u64)> = t.reasons.into_iter().collect();
                reasons.sort_by(|a, b| b.1.cmp(&a.1).then_with(|| a.0.cmp(&b.0)));
                reasons.truncate(TOP_REASONS);
                GroupStats {
                    key,
                    episodes: t.episodes,
                    attempts: t.attempts,
                    successes: t.successes,
                    stopped: t.stopped,
                    success_rate: if t.attempts == 0 { 0.0 } else { t.successes as f64 / t.attempts as f64 },
                    success_interval: wilson_interval(t.successes, t.attempts),
                    mean_ticks,
                    p90_ticks,
                    failure_reasons: reasons,
                }
            })
            .collect();
        let mut problematic: Vec<Transition> = self
            .pairs
            .into_iter()
            .filter(|(_, rate)| rate.attempts >= MIN_TRANSITION_ATTEMPTS)
            .filter_map(|((before, after), rate)| {
                let before_rate = self.per_oac.get(&before).copied().unwrap_or_default().rate();
                let after_rate = self.per_oac.get(&after).copied().unwrap_or_default().rate();
                let interval = wilson_interval(rate.failures, rate.attempts);
                // Problematic only when even the low end of the pair's failure
                // rate is above both OACs' own rates.
                (interval.0 > before_rate.max(after_rate)).then(|| Transition {
                    before,
                    after,
                    attempts: rate.attempts,
                    failures: rate.failures,
                    failure_rate: rate.rate(),
                    failure_interval: interval,
                    before_failure_rate: before_rate,
                    after_failure_rate: after_rate,
                })
            })
            .collect();
        problematic.sort_by(|a, b| {
            b.failure_rate
                .total_cmp(&a.failure_rate)
                .then_with(|| a.before.cmp(&b.before))
                .then_with(|| a.after.cmp(&b.after))
        });
        Stats { episodes: self.episodes, groups, problematic_transitions: problematic }
    }
}

/// Nearest-rank percentile of sorted values (0 when empty).
fn percentile(sorted: &[u64], q: f64) -> u64 {
    if sorted.is_empty() {
        return 0;
    }
    let rank = (q * sorted.len() as f64).ceil() as usize;
    sorted[rank.clamp(1, sorted.len()) - 1]
}

/// Weight, in episodes, of the OAC's own average in a [`Reliability`]
/// estimate: with `n` attempts of one class × hand the estimate is
/// `(successes + PRIOR_WEIGHT · p_oac) / (n + PRIOR_WEIGHT)`.
pub const PRIOR_WEIGHT: f64 = 2.0;

pub use spoac_ipc_schema::docs::ReliabilityRow;

/// What the planner's step costs come from: counts per OAC × class × hand,
/// kept up to date as episodes end.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Reliability {
    rows: HashMap<(String, Option<String>, Option<String>), ReliabilityRow>,
}

/// One estimate of [`Reliability::estimate`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// Probability that one attempt succeeds.
    pub success: f64,
    /// Expected ticks of one attempt.
    pub ticks: f64,
    /// Attempts of exactly this class × hand behind it.
    pub attempts: u64,
}

impl Estimate {
    /// Expected ticks until it has succeeded (attempts repeated until one works).
    pub fn expected_ticks_to_success(&self) -> f64 {
        self.ticks / self.success.max(1e-3)
    }
}

/// Failure reasons that say nothing about the OAC itself (a process was
/// starved or gone, the queue was full): [`Reliability`] leaves these out.
pub const NOT_THE_OACS_FAULT: [&str; 3] = ["ltm-timeout", "sensors-lost", "queue-full"];

/// Whether `episode` says something about its OAC: stopped episodes are no
/// attempts, and failures for [`NOT_THE_OACS_FAULT`] reasons are not the OAC's.
pub fn is_attempt(episode: &Episode) -> bool {
    match episode.outcome {
        Outcome::Stopped => false,
        Outcome::Failed => !episode.reason.as_deref().is_some_and(|r| NOT_THE_OACS_FAULT.contains(&r)),
        Outcome::Finished => true,
    }
}

/// Highest `match` rule index [`RuleRecord`] counts (a library's OACs have a
/// handful; a hand-edited file cannot make it grow without bound).
pub const MAX_RULE_INDEX: u16 = 255;

/// How often each LTM `match` rule of each OAC has worked: what the LTM ranks
/// rules by where several hold ([`RuleRecord::score`]).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RuleRecord {
    /// Per OAC, per rule index: (attempts, successes).
    rows: HashMap<String, Vec<(u64, u64)>>,
}

impl RuleRecord {
    /// Counts an episode configured by a rule ([`is_attempt`]s only); returns whether it counted.
    pub fn add(&mut self, episode: &Episode) -> bool {
        let Some(rule) = episode.rule.filter(|r| *r <= MAX_RULE_INDEX) else { return false };
        if !is_attempt(episode) {
            return false;
        }
        let rules = self.rows.entry(episode.oac.clone()).or_default();
        if rules.len() <= rule as usize {
            rules.resize(rule as usize + 1, (0, 0));
        }
        let (attempts, successes) = &mut rules[rule as usize];
        *attempts += 1;
        *successes += u64::from(episode.outcome == Outcome::Finished);
        true
    }

    /// The rule's success probability, from one success and one failure on:
    /// `(successes + 1) / (attempts + 2)`, so a rule never tried scores 0.5.
    pub fn score(&self, oac: &str, rule: usize) -> f64 {
        let (attempts, successes) = self.rows.get(oac).and_then(|rules| rules.get(rule)).copied().unwrap_or((0, 0));
        (successes as f64 + 1.0) / (attempts as f64 + 2.0)
    }
}

impl Reliability {
    /// Counts the episode if it [`is_attempt`]; returns whether it counted.
    pub fn add(&mut self, episode: &Episode) -> bool {
        if !is_attempt(episode) {
            return false;
        }
        let key = (episode.oac.clone(), episode.object_class.clone(), episode.hand.clone());
        let row = self.rows.entry(key).or_insert_with(|| ReliabilityRow {
            oac: episode.oac.clone(),
            object_class: episode.object_class.clone(),
            hand: episode.hand.clone(),
            attempts: 0,
            successes: 0,
            ticks: 0,
            timed: 0,
        });
        row.attempts += 1;
        row.successes += u64::from(episode.outcome == Outcome::Finished);
        if episode.start_tick.is_some() {
            row.ticks += episode.duration_ticks();
            row.timed += 1;
        }
        true
    }

    /// Adds counted rows (what the LTM sent).
    pub fn from_rows(rows: impl IntoIterator<Item = ReliabilityRow>) -> Reliability {
        let mut out = Reliability::default();
        for row in rows {
            let key = (row.oac.clone(), row.object_class.clone(), row.hand.clone());
            let entry = out.rows.entry(key).or_insert_with(|| ReliabilityRow {
                attempts: 0,
                successes: 0,
                ticks: 0,
                timed: 0,
                ..row.clone()
            });
            entry.attempts += row.attempts;
            entry.successes += row.successes;
            entry.ticks += row.ticks;
            entry.timed += row.timed;
        }
        out
    }

    /// Every row, sorted by OAC, class, hand.
    pub fn rows(&self) -> Vec<ReliabilityRow> {
        let mut rows: Vec<ReliabilityRow> = self.rows.values().cloned().collect();
        rows.sort_by(|a, b| (&a.oac, &a.object_class, &a.hand).cmp(&(&b.oac, &b.object_class, &b.hand)));
        rows
    }

    /// Whether nothing is counted.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// The estimate for `oac` with an object of `class` in `hand`; `None` when
    /// the OAC has no attempts at all (nothing is known: every choice is equal).
    ///
    /// The OAC's own average over every class and hand, itself starting from
    /// one success and one failure, is the prior; [`PRIOR_WEIGHT`] says how many
    /// episodes it weighs.
    pub fn estimate(&self, oac: &str, class: Option<&str>, hand: Option<&str>) -> Option<Estimate> {
        let (mut attempts, mut successes, mut ticks, mut timed) = (0u64, 0u64, 0u64, 0u64);
        let mut exact = None;
        for row in self.rows.values().filter(|r| r.oac == oac) {
            attempts += row.attempts;
            successes += row.successes;
            ticks += row.ticks;
            timed += row.timed;
            if row.object_class.as_deref() == class && row.hand.as_deref() == hand {
                exact = Some(row);
            }
        }
        if attempts == 0 {
            return None;
        }
        let prior_success = (successes as f64 + 1.0) / (attempts as f64 + 2.0);
        let prior_ticks = if timed == 0 { 0.0 } else { ticks as f64 / timed as f64 };
        let Some(row) = exact else {
            return Some(Estimate { success: prior_success, ticks: prior_ticks, attempts: 0 });
        };
        let success = (row.successes as f64 + PRIOR_WEIGHT * prior_success) / (row.attempts as f64 + PRIOR_WEIGHT);
        let ticks = (row.ticks as f64 + PRIOR_WEIGHT * prior_ticks) / (row.timed as f64 + PRIOR_WEIGHT);
        Some(Estimate { success, ticks, attempts: row.attempts })
    }
}

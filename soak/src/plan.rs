//! The soak's fault plan: which faults happen when, from `--faults PLAN` and the seed.
//!
//! ```text
//! plan  := 'none' | entry (',' entry)*
//! entry := 'every=' dur                 random faults, this far apart on average (exponential gaps)
//!        | 'kinds=' kind ('+' kind)*    the kinds the random faults cycle through (default: all but stall)
//!        | 'warmup=' dur                no random fault before this time of the run (default 30s)
//!        | kind '@' dur                 one fault at this time of the run
//! kind  := 'noise' | 'dropout' | 'slip' | 'move' | 'hide'        in the world (via sim/control)
//!        | 'kill:' role | 'stop:' role                           kill -9, or SIGSTOP … SIGCONT
//!        | 'stall'                                               a CPU hog on every core
//! role  := 'planner' | 'ltm' | 'sim'
//! dur   := number ('ms' | 's' | 'm')
//! ```
//!
//! Random faults cycle through a seeded shuffle of the kinds (every kind once per
//! cycle, so a run of `n × kinds` faults injects each kind `n` times). A fault's
//! parameters — which object, how long, how strong — are drawn when it is injected,
//! from the seed and the fault's index ([`FaultParams`]), because they depend on the
//! kitchen of the task running then. Example: `every=45s,kinds=slip+move+kill:planner,stall@10m`.
//! Errors name the 1-based character column of the offending token.

use core::fmt;
use std::time::Duration;

use spoac_ipc_schema::Role;
use spoac_sim::SplitMix64;

/// Most faults one plan may hold (a bound on memory and on the report's length).
pub const MAX_PLANNED_FAULTS: usize = 10_000;
/// Shortest allowed `every=` (a fault needs time to take effect and be recovered from).
pub const MIN_FAULT_GAP: Duration = Duration::from_secs(5);
/// Default `warmup=`.
pub const DEFAULT_WARMUP: Duration = Duration::from_secs(30);

/// A process the soak may kill or stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Target {
    /// `spoac planner`.
    Planner,
    /// `spoac ltm`.
    Ltm,
    /// `spoac sim`.
    Sim,
}

impl Target {
    /// The process name in the group (`planner`).
    pub const fn name(self) -> &'static str {
        match self {
            Target::Planner => Role::Planner.as_str(),
            Target::Ltm => Role::Ltm.as_str(),
            Target::Sim => Role::Sim.as_str(),
        }
    }

    fn parse(text: &str) -> Option<Target> {
        [Target::Planner, Target::Ltm, Target::Sim].into_iter().find(|t| t.name() == text)
    }
}

/// What goes wrong.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum FaultKind {
    /// A burst of detection noise.
    Noise,
    /// A burst of detection dropouts.
    Dropout,
    /// A grasp slips (the held object now, or the next grasp).
    Slip,
    /// A person moves an object to another workspace.
    Move,
    /// An object is hidden from the camera for a while.
    Hide,
    /// kill -9 of a process (the supervisor restarts it).
    Kill(Target),
    /// SIGSTOP of a process, SIGCONT a few seconds later.
    Stop(Target),
    /// Busy threads on every core for a few seconds (an injected CPU stall).
    Stall,
}

impl FaultKind {
    /// Every kind, in the order the default plan cycles through a shuffle of (stall excluded).
    pub const DEFAULT_KINDS: [FaultKind; 11] = [
        FaultKind::Noise,
        FaultKind::Dropout,
        FaultKind::Slip,
        FaultKind::Move,
        FaultKind::Hide,
        FaultKind::Kill(Target::Planner),
        FaultKind::Kill(Target::Ltm),
        FaultKind::Kill(Target::Sim),
        FaultKind::Stop(Target::Planner),
        FaultKind::Stop(Target::Ltm),
        FaultKind::Stop(Target::Sim),
    ];

    /// Whether the fault is applied in the simulated world (needs the sim up).
    pub const fn in_world(self) -> bool {
        matches!(self, FaultKind::Noise | FaultKind::Dropout | FaultKind::Slip | FaultKind::Move | FaultKind::Hide)
    }

    /// The process the fault hits, if any.
    pub const fn target(self) -> Option<Target> {
        match self {
            FaultKind::Kill(t) | FaultKind::Stop(t) => Some(t),
            _ => None,
        }
    }
}

impl fmt::Display for FaultKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FaultKind::Noise => f.write_str("noise"),
            FaultKind::Dropout => f.write_str("dropout"),
            FaultKind::Slip => f.write_str("slip"),
            FaultKind::Move => f.write_str("move"),
            FaultKind::Hide => f.write_str("hide"),
            FaultKind::Kill(t) => write!(f, "kill:{}", t.name()),
            FaultKind::Stop(t) => write!(f, "stop:{}", t.name()),
            FaultKind::Stall => f.write_str("stall"),
        }
    }
}

/// One fault of the plan.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PlannedFault {
    /// When, from the start of the run.
    pub at: Duration,
    /// What.
    pub kind: FaultKind,
    /// Index in the plan (seeds its parameters).
    pub index: usize,
}

/// The parsed `--faults` spec, before it is laid out over a run.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FaultPlanSpec {
    /// Mean gap of the random faults; `None`: no random faults.
    pub every: Option<Duration>,
    /// Kinds of the random faults.
    pub kinds: Vec<FaultKind>,
    /// No random fault before this.
    pub warmup: Duration,
    /// Faults at fixed times.
    pub fixed: Vec<(Duration, FaultKind)>,
}

/// A `--faults` spec could not be parsed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("--faults column {column} (in `{entry}`): {message}")]
pub struct FaultPlanError {
    /// 1-based character column of the offending token.
    pub column: usize,
    /// The entry (between commas), trimmed.
    pub entry: String,
    /// What is wrong and what was expected.
    pub message: String,
}

const KIND_NAMES: &str = "noise, dropout, slip, move, hide, kill:planner|ltm|sim, stop:planner|ltm|sim or stall";

impl FaultPlanSpec {
    /// Parses a spec (see the module docs). `none` and the empty spec mean no faults.
    pub fn parse(spec: &str) -> Result<FaultPlanSpec, FaultPlanError> {
        let mut plan = FaultPlanSpec {
            every: None,
            kinds: FaultKind::DEFAULT_KINDS.to_vec(),
            warmup: DEFAULT_WARMUP,
            fixed: Vec::new(),
        };
        if spec.trim().is_empty() || spec.trim() == "none" {
            return Ok(plan);
        }
        let column = |byte: usize| spec[..byte.min(spec.len())].chars().count() + 1;
        let mut seen_keys: Vec<&str> = Vec::new();
        let mut offset = 0;
        for raw in spec.split(',') {
            let lead = raw.len() - raw.trim_start().len();
            let start = offset + lead;
            offset += raw.len() + 1;
            let entry = raw.trim();
            let err = |at: usize, message: String| FaultPlanError {
                column: column(start + at),
                entry: entry.to_owned(),
                message,
            };
            if entry.is_empty() {
                return Err(err(0, "empty entry (two commas in a row, or a trailing comma)".into()));
            }
            if entry == "none" {
                return Err(err(0, "`none` stands alone".into()));
            }
            if let Some((key, value)) = entry.split_once('=') {
                if seen_keys.contains(&key) {
                    return Err(err(0, format!("`{key}=` is given twice")));
                }
                let value_at = key.len() + 1;
                match key {
                    "every" => {
                        let gap = duration(value).ok_or_else(|| err(value_at, bad_duration(value)))?;
                        if gap < MIN_FAULT_GAP {
                            return Err(err(
                                value_at,
                                format!("`every={value}` is shorter than the minimum gap of 5s"),
                            ));
                        }
                        plan.every = Some(gap);
                    }
                    "warmup" => plan.warmup = duration(value).ok_or_else(|| err(value_at, bad_duration(value)))?,
                    "kinds" => {
                        let mut kinds = Vec::new();
                        let mut at = value_at;
                        for name in value.split('+') {
                            let kind = kind(name).ok_or_else(|| err(at, unknown_kind(name)))?;
                            if kinds.contains(&kind) {
                                return Err(err(at, format!("kind `{name}` is listed twice")));
                            }
                            kinds.push(kind);
                            at += name.len() + 1;
                        }
                        plan.kinds = kinds;
                    }
                    other => {
                        return Err(err(
                            0,
                            format!(
                                "unknown setting `{other}=`: expected every=, kinds=, warmup= or a fault kind@time"
                            ),
                        ));
                    }
                }
                seen_keys.push(key);
                continue;
            }
            let Some(at_sign) = entry.find('@') else {
                return Err(err(entry.len(), format!("missing `@time` after `{entry}` (e.g. `{entry}@90s`)")));
            };
            let (name, when) = (&entry[..at_sign], &entry[at_sign + 1..]);
            let kind = kind(name).ok_or_else(|| err(0, unknown_kind(name)))?;
            let at = duration(when).ok_or_else(|| err(at_sign + 1, bad_duration(when)))?;
            plan.fixed.push((at, kind));
        }
        Ok(plan)
    }

    /// Lays the plan out over a run of `run_length`: the fixed faults plus random
    /// ones from `seed`, in time order, at most [`MAX_PLANNED_FAULTS`].
    pub fn schedule(&self, seed: u64, run_length: Duration) -> Vec<PlannedFault> {
        let mut faults: Vec<(Duration, FaultKind)> =
            self.fixed.iter().filter(|(at, _)| *at < run_length).copied().collect();
        if let (Some(every), false) = (self.every, self.kinds.is_empty()) {
            let mut rng = SplitMix64::stream(seed, 0xFA17);
            let mut cycle: Vec<FaultKind> = Vec::new();
            let mut t = self.warmup;
            loop {
                // Exponential gaps, clamped to [every/4, 3·every] so that a run of any
                // length sees faults and none come in a burst.
                let u = 1.0 - f64::from(rng.unit());
                let gap = (-u.ln()).clamp(0.25, 3.0) * every.as_secs_f64();
                t += Duration::from_secs_f64(gap);
                if t >= run_length || faults.len() >= MAX_PLANNED_FAULTS {
                    break;
                }
                if cycle.is_empty() {
                    cycle = self.kinds.clone();
                    shuffle(&mut cycle, &mut rng);
                }
                faults.push((t, cycle.remove(0)));
            }
        }
        faults.sort_by_key(|(at, _)| *at);
        faults.truncate(MAX_PLANNED_FAULTS);
        faults.into_iter().enumerate().map(|(index, (at, kind))| PlannedFault { at, kind, index }).collect()
    }
}

fn shuffle<T>(items: &mut [T], rng: &mut SplitMix64) {
    for i in (1..items.len()).rev() {
        let j = (rng.next_u64() % (i as u64 + 1)) as usize;
        items.swap(i, j);
    }
}

fn bad_duration(text: &str) -> String {
    format!("bad duration `{text}`: expected a number with unit ms, s or m, e.g. `500ms`, `90s`, `10m`")
}

fn unknown_kind(text: &str) -> String {
    format!("unknown fault kind `{text}`: expected {KIND_NAMES}")
}

fn kind(text: &str) -> Option<FaultKind> {
    match text {
        "noise" => Some(FaultKind::Noise),
        "dropout" => Some(FaultKind::Dropout),
        "slip" => Some(FaultKind::Slip),
        "move" => Some(FaultKind::Move),
        "hide" => Some(FaultKind::Hide),
        "stall" => Some(FaultKind::Stall),
        _ => {
            let (what, role) = text.split_once(':')?;
            let target = Target::parse(role)?;
            match what {
                "kill" => Some(FaultKind::Kill(target)),
                "stop" => Some(FaultKind::Stop(target)),
                _ => None,
            }
        }
    }
}

/// Parses `90s`, `500ms`, `10m`, `1.5s` (at most 100 days).
pub fn duration(text: &str) -> Option<Duration> {
    let (number, scale) = if let Some(n) = text.strip_suffix("ms") {
        (n, 1e-3)
    } else if let Some(n) = text.strip_suffix('s') {
        (n, 1.0)
    } else if let Some(n) = text.strip_suffix('m') {
        (n, 60.0)
    } else if let Some(n) = text.strip_suffix('h') {
        (n, 3600.0)
    } else {
        return None;
    };
    let value = number.parse::<f64>().ok().filter(|v| v.is_finite() && *v >= 0.0)? * scale;
    (value <= 100.0 * 86_400.0).then(|| Duration::from_secs_f64(value))
}

/// The parameters of one injected fault, drawn from the seed and its index.
#[derive(Debug, Clone)]
pub struct FaultParams {
    rng: SplitMix64,
}

impl FaultParams {
    /// The draws for fault `index` of a run with `seed`.
    pub fn new(seed: u64, index: usize) -> FaultParams {
        FaultParams { rng: SplitMix64::stream(seed ^ 0xF4_0000, index as u64) }
    }

    /// Uniform in `[lo, hi)`.
    pub fn between(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.rng.unit()
    }

    /// A duration uniform in `[lo, hi)` seconds.
    pub fn seconds(&mut self, lo: f32, hi: f32) -> Duration {
        Duration::from_secs_f32(self.between(lo, hi))
    }

    /// One of `items` (`None` when empty).
    pub fn pick<'a, T>(&mut self, items: &'a [T]) -> Option<&'a T> {
        if items.is_empty() {
            return None;
        }
        items.get((self.rng.next_u64() % items.len() as u64) as usize)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(secs: u64) -> Duration {
        Duration::from_secs(secs)
    }

    #[test]
    fn none_and_empty_mean_no_faults() {
        for spec in ["", "  ", "none"] {
            let plan = FaultPlanSpec::parse(spec).unwrap();
            assert!(plan.schedule(1, s(3600)).is_empty(), "{spec}");
        }
    }

    #[test]
    fn fixed_faults_come_in_time_order_and_beyond_the_run_are_dropped() {
        let plan = FaultPlanSpec::parse("kill:planner@90s, noise@500ms,stop:sim@2m,stall@1h").unwrap();
        let faults = plan.schedule(0, s(600));
        let got: Vec<(Duration, String)> = faults.iter().map(|f| (f.at, f.kind.to_string())).collect();
        assert_eq!(
            got,
            vec![
                (Duration::from_millis(500), "noise".to_owned()),
                (s(90), "kill:planner".to_owned()),
                (s(120), "stop:sim".to_owned()),
            ]
        );
        assert_eq!(faults.iter().map(|f| f.index).collect::<Vec<_>>(), [0, 1, 2]);
    }

    #[test]
    fn random_faults_are_seeded_and_cycle_through_every_kind() {
        let plan = FaultPlanSpec::parse("every=20s").unwrap();
        let a = plan.schedule(7, s(3600));
        assert_eq!(a, plan.schedule(7, s(3600)));
        assert_ne!(a, plan.schedule(8, s(3600)));
        assert!(a.first().unwrap().at >= DEFAULT_WARMUP + s(5));
        assert!(a.windows(2).all(|w| w[1].at - w[0].at >= s(5) && w[1].at - w[0].at <= s(60)));
        // Each full cycle holds every default kind once.
        let kinds = FaultKind::DEFAULT_KINDS.len();
        for cycle in a.chunks_exact(kinds) {
            let mut seen: Vec<FaultKind> = cycle.iter().map(|f| f.kind).collect();
            seen.sort();
            let mut all = FaultKind::DEFAULT_KINDS.to_vec();
            all.sort();
            assert_eq!(seen, all);
        }
        assert!(a.iter().all(|f| f.kind != FaultKind::Stall), "stall only when asked for");
        // About one fault per 20 s over the hour after the warm-up.
        assert!((120..240).contains(&a.len()), "{}", a.len());
    }

    #[test]
    fn kinds_and_warmup_narrow_the_random_faults() {
        let plan = FaultPlanSpec::parse("every=10s,kinds=slip+kill:ltm+stall,warmup=2m,hide@5s").unwrap();
        let faults = plan.schedule(3, s(600));
        assert_eq!(faults[0].kind, FaultKind::Hide);
        assert!(faults[1..].iter().all(|f| f.at >= s(120)));
        assert!(
            faults[1..]
                .iter()
                .all(|f| matches!(f.kind, FaultKind::Slip | FaultKind::Kill(Target::Ltm) | FaultKind::Stall))
        );
        assert!(FaultKind::Kill(Target::Ltm).target() == Some(Target::Ltm) && FaultKind::Move.in_world());
    }

    #[test]
    fn malformed_plans_name_the_column_and_the_problem() {
        let cases: &[(&str, usize, &str)] = &[
            ("every=", 7, "bad duration ``"),
            ("every=20", 7, "bad duration `20`"),
            ("every=2s", 7, "shorter than the minimum gap"),
            ("every=-5s", 7, "bad duration"),
            ("every=20s,every=30s", 11, "`every=` is given twice"),
            ("kinds=slip+jump", 12, "unknown fault kind `jump`"),
            ("kinds=slip+slip", 12, "listed twice"),
            ("kinds=", 7, "unknown fault kind ``"),
            ("often=20s", 1, "unknown setting `often=`"),
            ("kill:planner", 13, "missing `@time`"),
            ("kill:executive@10s", 1, "unknown fault kind `kill:executive`"),
            ("stop@10s", 1, "unknown fault kind `stop`"),
            ("slip@soon", 6, "bad duration `soon`"),
            ("slip@10s,,hide@20s", 10, "empty entry"),
            ("slip@10s,", 10, "empty entry"),
            ("slip@10s,none", 10, "stands alone"),
            ("warmup=1y", 8, "bad duration `1y`"),
            ("hide@1s, müll@2s", 10, "unknown fault kind `müll`"),
            ("move@1s,hide@ä", 14, "bad duration `ä`"),
        ];
        for (spec, column, message) in cases {
            let err = FaultPlanSpec::parse(spec).expect_err(spec);
            assert_eq!(err.column, *column, "{spec}: {err}");
            assert!(err.message.contains(message), "{spec}: {err}");
        }
    }

    #[test]
    fn durations_take_units() {
        assert_eq!(duration("1.5s"), Some(Duration::from_millis(1500)));
        assert_eq!(duration("10m"), Some(s(600)));
        assert_eq!(duration("1h"), Some(s(3600)));
        assert_eq!(duration("250ms"), Some(Duration::from_millis(250)));
        for bad in ["", "s", "10", "ten s", "NaNs", "infs", "1e12s"] {
            assert_eq!(duration(bad), None, "{bad}");
        }
    }

    #[test]
    fn fault_parameters_are_seeded_per_fault() {
        let mut a = FaultParams::new(1, 4);
        let mut b = FaultParams::new(1, 4);
        let mut c = FaultParams::new(1, 5);
        let (x, y, z) = (a.between(0.0, 1.0), b.between(0.0, 1.0), c.between(0.0, 1.0));
        assert_eq!(x, y);
        assert_ne!(x, z);
        assert!(a.pick::<u8>(&[]).is_none());
        assert_eq!(a.pick(&[3]), Some(&3));
        let d = a.seconds(2.0, 3.0);
        assert!(d >= s(2) && d < s(3));
    }
}

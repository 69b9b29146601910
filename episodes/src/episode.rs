//! One row of the episodic memory: an OAC instance that ended.

use serde::{Deserialize, Serialize};

/// How an OAC instance ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Outcome {
    /// It reached its goal as far as the robot could tell (`actionFinished`, succeeded).
    Finished,
    /// It detected that it could not reach its goal (`actionFinished`, failed).
    Failed,
    /// It was stopped from outside (`actionStopped`: stopAction, reset, a veto).
    Stopped,
}

impl Outcome {
    /// The name stored in the database (`finished`, `failed`, `stopped`).
    pub const fn as_str(self) -> &'static str {
        match self {
            Outcome::Finished => "finished",
            Outcome::Failed => "failed",
            Outcome::Stopped => "stopped",
        }
    }

    /// Reads a stored name back.
    pub fn parse(text: &str) -> Option<Outcome> {
        match text {
            "finished" => Some(Outcome::Finished),
            "failed" => Some(Outcome::Failed),
            "stopped" => Some(Outcome::Stopped),
            _ => None,
        }
    }
}

impl core::fmt::Display for Outcome {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// An OAC instance that ended, with what the robot knew when it started.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Episode {
    /// The run it belongs to (one LTM process's life: `group@start-time`).
    pub run: String,
    /// The run's task number (1 for the first goal the planner was given), if any.
    pub task: Option<u32>,
    /// The goal of that task as the planner printed it.
    pub goal: Option<String>,
    /// The instance id the executive knew it by.
    pub instance_id: u64,
    /// The OAC's name in long-term memory (`grasp`).
    pub oac: String,
    /// Its parameters in order (`cup`, `Sideboard`, `leftHand`).
    pub params: Vec<String>,
    /// The executive action (skill) it was configured to run (`Grasp`), if configured.
    pub action: Option<String>,
    /// Index of the LTM `match` rule that configured it; `None` = the OAC's default.
    pub rule: Option<u16>,
    /// The hand it used: a hand parameter, or the hand holding its object.
    pub hand: Option<String>,
    /// Its first parameter that short-term memory knew as an object.
    pub object: Option<String>,
    /// That object's recognised class (`ivt.name`: `cup`).
    pub object_class: Option<String>,
    /// That object's detected extent (m).
    pub object_size: Option<[f32; 3]>,
    /// That object's location (`objLocation`: `Sideboard`).
    pub object_location: Option<String>,
    /// Executive tick of `actionStarted` (`None`: it ended before it started,
    /// e.g. refused for an unknown object or vetoed).
    pub start_tick: Option<u64>,
    /// Executive tick of its end.
    pub end_tick: u64,
    /// How it ended.
    pub outcome: Outcome,
    /// Why it failed or was stopped (`object-slipped`), kebab-case.
    pub reason: Option<String>,
    /// The OAC that ended before it in the same run.
    pub previous_oac: Option<String>,
    /// How that one ended.
    pub previous_outcome: Option<Outcome>,
}

impl Episode {
    /// Ticks from start to end (0 when it never started).
    pub fn duration_ticks(&self) -> u64 {
        self.start_tick.map_or(0, |start| self.end_tick.saturating_sub(start))
    }

    /// The OAC as the planner prints it: `grasp(cup, Sideboard, leftHand)`.
    pub fn call(&self) -> String {
        format!("{}({})", self.oac, self.params.join(", "))
    }

    /// An episode with only the fields every row has (tests and tools fill the rest).
    pub fn new(run: &str, instance_id: u64, oac: &str, params: &[&str], end_tick: u64, outcome: Outcome) -> Episode {
        Episode {
            run: run.to_owned(),
            task: None,
            goal: None,
            instance_id,
            oac: oac.to_owned(),
            params: params.iter().map(|p| (*p).to_owned()).collect(),
            action: None,
            rule: None,
            hand: None,
            object: None,
            object_class: None,
            object_size: None,
            object_location: None,
            start_tick: None,
            end_tick,
            outcome,
            reason: None,
            previous_oac: None,
            previous_outcome: None,
        }
    }
}

//! The digest of a run's decision stream: every CEA event and command and every
//! planner event, without wall-clock stamps or search times, so that two runs
//! can be compared at a glance (`spoac run --format json` → `"digest"`).
//!
//! Each stream is hashed on its own, in its publisher's order (the order across
//! streams depends on when a reader looked, not on what was decided). The hash is
//! 64-bit FNV-1a over one canonical line per message: ten lines of code, stable
//! across Rust versions and platforms, and this is a fingerprint, not a
//! security property, so no hashing crate is pulled in for it (the LTM's
//! library digest uses the same function).

use serde_json::{Value as Json, json};
use spoac_ipc_schema::{CeaCommand, CeaEvent, CeaEventKind, PlannerEvent};

use spoac_ipc_schema::library::{fnv1a, fnv1a_start};

/// One stream's running hash and count.
#[derive(Debug, Clone, Copy)]
struct Stream {
    hash: u64,
    count: u64,
}

impl Stream {
    const EMPTY: Stream = Stream { hash: fnv1a_start(), count: 0 };

    fn add(&mut self, line: &str) {
        self.hash = fnv1a(self.hash, line.as_bytes());
        self.hash = fnv1a(self.hash, b"\n");
        self.count += 1;
    }
}

/// The decision stream's digest, fed message by message.
#[derive(Debug, Clone)]
pub struct Digest {
    cea_events: Stream,
    cea_commands: Stream,
    planner_events: Stream,
    /// `cea/events` sequence numbers that were skipped (a reader too slow).
    gaps: u64,
    last_event_sequence: Option<u64>,
}

impl Default for Digest {
    fn default() -> Self {
        Digest {
            cea_events: Stream::EMPTY,
            cea_commands: Stream::EMPTY,
            planner_events: Stream::EMPTY,
            gaps: 0,
            last_event_sequence: None,
        }
    }
}

impl Digest {
    /// An executive event. `QueueEmpty` (published when the queue becomes
    /// empty) is counted as a gap check only: it says nothing was decided.
    pub fn cea_event(&mut self, event: &CeaEvent) {
        if let Some(last) = self.last_event_sequence
            && event.sequence > last + 1
        {
            self.gaps += event.sequence - last - 1;
        }
        self.last_event_sequence = Some(event.sequence);
        if event.kind == CeaEventKind::QueueEmpty {
            return;
        }
        self.cea_events.add(&format!(
            "{} {:?} {} {:?} {:?} queue={} {}",
            event.tick, event.kind, event.action, event.outcome, event.reason, event.queue_len, event.detail
        ));
    }

    /// A command to the executive.
    pub fn cea_command(&mut self, command: &CeaCommand) {
        self.cea_commands.add(&format!("{} {:?} {}", command.sequence, command.kind, command.action));
    }

    /// A planner event (its wall-clock stamp and search time left out).
    pub fn planner_event(&mut self, event: &PlannerEvent) {
        self.planner_events.add(&format!(
            "{} {:?} step={} length={} replans={} {} {}",
            event.sequence, event.kind, event.step_index, event.plan_length, event.replans, event.action, event.text
        ));
    }

    /// The combined digest, hex.
    pub fn hex(&self) -> String {
        let mut hash = fnv1a_start();
        for stream in [self.cea_events, self.cea_commands, self.planner_events] {
            hash = fnv1a(hash, &stream.hash.to_le_bytes());
            hash = fnv1a(hash, &stream.count.to_le_bytes());
        }
        format!("{hash:016x}")
    }

    /// `{"decisions": hex, "cea_events": n, …, "complete": bool}`.
    pub fn to_json(&self) -> Json {
        json!({
            "decisions": self.hex(),
            "cea_events": self.cea_events.count,
            "cea_commands": self.cea_commands.count,
            "planner_events": self.planner_events.count,
            "complete": self.gaps == 0,
            "events_missed": self.gaps,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use spoac_ipc_schema::{CeaCommandKind, OacInstance};

    #[test]
    fn the_digest_follows_what_was_decided_not_when() {
        let grasp = OacInstance::new(7, "grasp", &["cup1"]).unwrap();
        let command = CeaCommand::with_action(1, CeaCommandKind::StartAction, grasp);
        let mut a = Digest::default();
        let mut b = Digest::default();
        a.cea_command(&command);
        b.cea_command(&command);
        assert_eq!(a.hex(), b.hex());
        let other =
            CeaCommand::with_action(1, CeaCommandKind::StartAction, OacInstance::new(8, "grasp", &["cup1"]).unwrap());
        let mut c = Digest::default();
        c.cea_command(&other);
        assert_ne!(a.hex(), c.hex(), "another instance is another decision");
        let mut d = Digest::default();
        d.cea_command(&command);
        d.cea_command(&command);
        assert_ne!(a.hex(), d.hex(), "a repeated command is one more decision");
    }
}

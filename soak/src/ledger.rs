//! The OAC ledger: proves from the executive's event stream (and the commands seen
//! on `cea/commands`) that every OAC instance was executed once and ended once.
//!
//! Each instance id has *lives*: a life begins when the OAC is queued (or first
//! seen starting) and ends with its `actionFinished` or `actionStopped`. Breaks:
//! * **duplicate start** — a second `actionStarted` in one life;
//! * **duplicate end** — a second end event for a life that already ended, or an
//!   end of an id never seen (with no gap in the event sequence to explain it);
//! * **duplicate instance** — an id queued again while its life is still open
//!   (two OACs share an id at once), or queued again after it ended within one
//!   planner process (a planner never re-sends an id: that is an OAC executed twice);
//! * **lost** — a started OAC still open when the executive reports `resetted`
//!   (a reset aborts everything it runs with an `actionStopped` first), or at the
//!   end of the run; and a start/inject command seen on `cea/commands` that the
//!   executive never queued, rejected or refused within [`COMMAND_ACK_TIMEOUT`]
//!   (excused when the process that sent it was killed right after);
//! * **event gap** — a jump in the event sequence numbers: events were lost in
//!   transport or dropped by the executive, so the ledger cannot prove the rest.
//!
//! Reported, not breaks: ids queued again after a planner restart (its counter
//! starts over — each life still ran once) and queued OACs that a reset cleared
//! without an event.
//!
//! The books open at the first `resetted` the ledger sees (the soak resets the
//! executive before its first task; what ran before the soak subscribed cannot be
//! judged), or when [`Ledger::open_books`] says so, and close at the reset after
//! [`Ledger::close_at_next_reset`] (what the
//! controllers start after the last reset runs on while the group is stopped).

use std::collections::HashMap;
use std::time::Duration;

use spoac_executive::EXECUTIVE_INSTANCE_BASE;
use spoac_ipc_schema::{CeaCommand, CeaCommandKind, CeaEvent, CeaEventKind, OacInstance};

/// How long a start/inject command may go without the executive's answer.
pub const COMMAND_ACK_TIMEOUT: Duration = Duration::from_secs(10);
/// Most instance ids remembered (older ended lives are forgotten first).
pub const MAX_TRACKED_INSTANCES: usize = 100_000;
/// Most break descriptions kept for the report (counts go on).
pub const MAX_BREAK_DETAILS: usize = 50;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Stage {
    Queued,
    Starting,
    Started,
    Ended,
}

#[derive(Debug, Clone)]
struct Life {
    action: String,
    stage: Stage,
    started: bool,
    planner_epoch: u32,
    ended_at: u64,
}

/// Counts of the ledger.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct LedgerCounts {
    /// `actionStarted` events.
    pub started: u64,
    /// `actionFinished` events.
    pub finished: u64,
    /// `actionStopped` events.
    pub stopped: u64,
    /// Start/inject commands seen on `cea/commands`.
    pub commands_seen: u64,
    /// Second start in one life.
    pub duplicate_starts: u64,
    /// Second end, or end of an unknown id.
    pub duplicate_ends: u64,
    /// Id queued while open, or again within one planner process.
    pub duplicate_instances: u64,
    /// Started and never ended.
    pub lost: u64,
    /// Commands never answered by the executive.
    pub lost_commands: u64,
    /// Commands unanswered because their sender was killed (excused).
    pub excused_lost_commands: u64,
    /// Event sequence numbers skipped.
    pub event_gap: u64,
    /// Ids reused after a planner restart (reported, not a break).
    pub reused_after_restart: u64,
    /// Queued or configuring OACs a reset cleared without an event (reported).
    pub cleared_by_reset: u64,
    /// Ends of OACs that began before books opened by [`Ledger::open_books`]
    /// (the stream began after event 0; reported, not a break).
    pub began_before_books: u64,
}

impl LedgerCounts {
    /// Breaks of the "every OAC once" invariant.
    pub fn breaks(&self) -> u64 {
        self.duplicate_starts + self.duplicate_ends + self.duplicate_instances + self.lost + self.lost_commands
    }
}

/// The ledger. Feed it every event and command in arrival order.
#[derive(Debug, Default)]
pub struct Ledger {
    lives: HashMap<u64, Life>,
    pending_commands: HashMap<u64, (Duration, String)>,
    last_sequence: Option<u64>,
    planner_epoch: u32,
    counter: u64,
    open: bool,
    /// Opened by [`Ledger::open_books`]: the first event's sequence tells
    /// whether the stream missed the executive's first events.
    opened_mid_stream: bool,
    missed_the_beginning: bool,
    closing: bool,
    closed: bool,
    /// Counts so far.
    pub counts: LedgerCounts,
    /// The first breaks, described.
    pub details: Vec<String>,
}

fn describe(action: &OacInstance) -> String {
    action.to_string()
}

impl Ledger {
    /// An empty ledger.
    pub fn new() -> Ledger {
        Ledger::default()
    }

    fn note(&mut self, text: String) {
        if self.details.len() < MAX_BREAK_DETAILS {
            self.details.push(text);
        }
    }

    /// Open the books now instead of at the first `resetted`: for a stream that
    /// begins while the executive is idle (a recorder started before the
    /// group's first task), so that every OAC the stream shows is judged.
    /// An end of an OAC the ledger never saw is then excused only when the
    /// stream began after the executive's first event, and counted in
    /// [`LedgerCounts::began_before_books`].
    pub fn open_books(&mut self) {
        self.open = true;
        self.opened_mid_stream = self.last_sequence.is_none();
    }

    /// Close the books at the next `resetted` event: nothing after it is judged.
    pub fn close_at_next_reset(&mut self) {
        self.closing = true;
    }

    /// Whether the books were closed by [`Ledger::close_at_next_reset`].
    pub fn closed(&self) -> bool {
        self.closed
    }

    /// The planner was restarted: its instance counter starts over.
    pub fn planner_restarted(&mut self) {
        self.planner_epoch += 1;
    }

    /// A command seen on `cea/commands` at `now` (the soak's time since its start).
    /// One whose OAC the executive's events already named was answered: a
    /// reader of both topics (a recorder) can take the executive's answer
    /// before the command it answers.
    pub fn command(&mut self, command: &CeaCommand, now: Duration) {
        if self.open
            && !self.closed
            && matches!(command.kind, CeaCommandKind::StartAction | CeaCommandKind::InjectAction)
            && !command.action.is_none()
            && !self.lives.contains_key(&command.action.instance_id)
        {
            self.counts.commands_seen += 1;
            self.pending_commands.insert(command.action.instance_id, (now, describe(&command.action)));
        }
    }

    /// Commands still unanswered after [`COMMAND_ACK_TIMEOUT`] at `now` are lost,
    /// unless `excused(sent_at)` says their sender was killed right after.
    pub fn expire_commands(&mut self, now: Duration, excused: impl Fn(Duration) -> bool) {
        let expired: Vec<u64> = self
            .pending_commands
            .iter()
            .filter(|(_, (at, _))| now.saturating_sub(*at) > COMMAND_ACK_TIMEOUT)
            .map(|(id, _)| *id)
            .collect();
        for id in expired {
            let Some((at, action)) = self.pending_commands.remove(&id) else { continue };
            if excused(at) {
                self.counts.excused_lost_commands += 1;
            } else {
                self.counts.lost_commands += 1;
                self.note(format!("command to start {action} was never queued, rejected or refused by the executive"));
            }
        }
    }

    /// One event of `cea/events`.
    pub fn event(&mut self, event: &CeaEvent) {
        if let Some(last) = self.last_sequence
            && event.sequence > last + 1
        {
            let skipped = event.sequence - last - 1;
            self.counts.event_gap += skipped;
            self.note(format!("{skipped} executive event(s) missing before sequence {}", event.sequence));
        }
        if self.opened_mid_stream && self.last_sequence.is_none() {
            self.missed_the_beginning = event.sequence > 0;
        }
        if self.last_sequence.is_none_or(|last| event.sequence > last) {
            self.last_sequence = Some(event.sequence);
        }
        if self.closed {
            return;
        }
        if !self.open {
            if event.kind == CeaEventKind::Resetted {
                self.open = true;
                self.pending_commands.clear();
            }
            return;
        }
        self.counter += 1;
        let id = event.action.instance_id;
        match event.kind {
            CeaEventKind::ActionQueued => {
                self.pending_commands.remove(&id);
                self.queued(id, &event.action);
            }
            CeaEventKind::QueueFull | CeaEventKind::CommandRejected => {
                self.pending_commands.remove(&id);
            }
            CeaEventKind::ActionStarting => {
                self.pending_commands.remove(&id);
                let open = self.lives.get(&id).is_some_and(|l| l.stage != Stage::Ended);
                if !open {
                    // A controller's replacement starts without being queued.
                    self.queued(id, &event.action);
                }
                if let Some(life) = self.lives.get_mut(&id)
                    && life.stage == Stage::Queued
                {
                    life.stage = Stage::Starting;
                }
            }
            CeaEventKind::ActionStarted => {
                self.counts.started += 1;
                let open = self.lives.get(&id).is_some_and(|l| l.stage != Stage::Ended);
                if !open {
                    self.queued(id, &event.action);
                }
                let duplicate = self.lives.get(&id).is_some_and(|l| l.started);
                if duplicate {
                    self.counts.duplicate_starts += 1;
                    self.note(format!("{} started twice (event {})", describe(&event.action), event.sequence));
                } else if let Some(life) = self.lives.get_mut(&id) {
                    life.started = true;
                    life.stage = Stage::Started;
                }
            }
            CeaEventKind::ActionFinished | CeaEventKind::ActionStopped => {
                if event.kind == CeaEventKind::ActionFinished {
                    self.counts.finished += 1;
                } else {
                    self.counts.stopped += 1;
                }
                let counter = self.counter;
                match self.lives.get_mut(&id) {
                    Some(life) if life.stage != Stage::Ended => {
                        life.stage = Stage::Ended;
                        life.ended_at = counter;
                    }
                    Some(_) => {
                        self.counts.duplicate_ends += 1;
                        self.note(format!("{} ended twice (event {})", describe(&event.action), event.sequence));
                    }
                    None if self.counts.event_gap > 0 => {}
                    None if self.missed_the_beginning => self.counts.began_before_books += 1,
                    None => {
                        self.counts.duplicate_ends += 1;
                        self.note(format!(
                            "{} ended but was never queued or started (event {})",
                            describe(&event.action),
                            event.sequence
                        ));
                    }
                }
            }
            CeaEventKind::Resetted => {
                self.close_all("the executive's reset");
                if self.closing {
                    self.closed = true;
                    self.pending_commands.clear();
                }
            }
            _ => {}
        }
        self.bound();
    }

    fn queued(&mut self, id: u64, action: &OacInstance) {
        let epoch = self.planner_epoch;
        let counter = self.counter;
        match self.lives.get(&id) {
            Some(life) if life.stage != Stage::Ended => {
                self.counts.duplicate_instances += 1;
                let text = format!("{} queued while instance {id} ({}) is still open", describe(action), life.action);
                self.note(text);
                return;
            }
            Some(life) if id < EXECUTIVE_INSTANCE_BASE && life.planner_epoch != epoch => {
                self.counts.reused_after_restart += 1;
            }
            Some(life) => {
                self.counts.duplicate_instances += 1;
                let text =
                    format!("{} queued again after it ended ({}): executed twice", describe(action), life.action);
                self.note(text);
            }
            None => {}
        }
        self.lives.insert(
            id,
            Life {
                action: describe(action),
                stage: Stage::Queued,
                started: false,
                planner_epoch: epoch,
                ended_at: counter,
            },
        );
    }

    /// Every open life must be closed now (at a reset, at the end of the run):
    /// started ones are lost, queued ones were cleared without an event.
    pub fn close_all(&mut self, when: &str) {
        let counter = self.counter;
        let mut lost = Vec::new();
        for life in self.lives.values_mut() {
            match life.stage {
                Stage::Ended => {}
                Stage::Started => {
                    lost.push(life.action.clone());
                    life.stage = Stage::Ended;
                    life.ended_at = counter;
                }
                Stage::Queued | Stage::Starting => {
                    self.counts.cleared_by_reset += 1;
                    life.stage = Stage::Ended;
                    life.ended_at = counter;
                }
            }
        }
        for action in lost {
            self.counts.lost += 1;
            self.note(format!("{action} started but never ended before {when}"));
        }
    }

    fn bound(&mut self) {
        if self.lives.len() <= MAX_TRACKED_INSTANCES {
            return;
        }
        // Forget the oldest ended half: they cannot break anything any more except a
        // reuse that long after, which the bound trades away.
        let mut ended: Vec<(u64, u64)> =
            self.lives.iter().filter(|(_, l)| l.stage == Stage::Ended).map(|(id, l)| (l.ended_at, *id)).collect();
        ended.sort_unstable();
        for (_, id) in ended.iter().take(ended.len() / 2) {
            self.lives.remove(id);
        }
    }
}

#[cfg(test)]
mod tests {
    use spoac_ipc_schema::{ActionOutcome, FailureReason, Name};

    use super::*;

    const P: u64 = 1 << 40;

    struct Stream {
        sequence: u64,
        ledger: Ledger,
    }

    impl Stream {
        fn new() -> Stream {
            let mut stream = Stream { sequence: 0, ledger: Ledger::new() };
            stream.send(CeaEventKind::Resetted, 0);
            stream
        }
        fn send(&mut self, kind: CeaEventKind, id: u64) {
            self.sequence = self.sequence.wrapping_add(1);
            let mut action = OacInstance::new(id, "grasp", &["cup1", "Stove", "leftHand"]).unwrap();
            if id == 0 {
                action = OacInstance::NONE;
            }
            let outcome = match kind {
                CeaEventKind::ActionFinished => ActionOutcome::Succeeded,
                CeaEventKind::ActionStopped => ActionOutcome::Stopped,
                _ => ActionOutcome::None,
            };
            self.ledger.event(&CeaEvent {
                sequence: self.sequence,
                tick: self.sequence,
                timestamp_ns: 0,
                kind,
                outcome,
                reason: FailureReason::None,
                queue_len: 0,
                action,
                detail: Name::EMPTY,
            });
        }
        fn run(&mut self, id: u64) {
            for kind in [
                CeaEventKind::ActionQueued,
                CeaEventKind::ActionStarting,
                CeaEventKind::ActionStarted,
                CeaEventKind::ActionFinished,
            ] {
                self.send(kind, id);
            }
        }
    }

    use CeaEventKind::*;

    #[test]
    fn a_clean_run_breaks_nothing() {
        let mut s = Stream::new();
        s.run(P + 1);
        s.run(P + 2);
        // Vetoed at starting, stopped from the queue, failed in configuration: all end once.
        s.send(ActionQueued, P + 3);
        s.send(ActionStarting, P + 3);
        s.send(ActionStopped, P + 3);
        s.send(ActionQueued, P + 4);
        s.send(ActionStopped, P + 4);
        s.send(ActionQueued, P + 5);
        s.send(ActionStarting, P + 5);
        s.send(ActionFinished, P + 5);
        // A controller injected something first: starting twice is fine.
        s.send(ActionQueued, P + 6);
        s.send(ActionStarting, P + 6);
        s.send(ActionStarting, P + 6);
        s.send(ActionStarted, P + 6);
        s.send(ActionStopped, P + 6);
        s.send(Resetted, 0);
        s.ledger.close_all("the end");
        assert_eq!(s.ledger.counts.breaks(), 0, "{:?}", s.ledger.details);
        assert_eq!((s.ledger.counts.started, s.ledger.counts.finished, s.ledger.counts.stopped), (3, 3, 3));
    }

    #[test]
    fn a_started_oac_that_never_ends_before_a_reset_is_lost() {
        let mut s = Stream::new();
        s.send(ActionQueued, P + 1);
        s.send(ActionStarted, P + 1);
        s.send(ActionQueued, P + 2);
        s.send(Resetted, 0);
        assert_eq!(s.ledger.counts.lost, 1);
        assert_eq!(s.ledger.counts.cleared_by_reset, 1, "the queued one is reported, not a break");
        assert!(s.ledger.details[0].contains("never ended before the executive's reset"));
    }

    #[test]
    fn double_starts_ends_and_instances_are_breaks() {
        let mut s = Stream::new();
        s.send(ActionQueued, P + 1);
        s.send(ActionStarted, P + 1);
        s.send(ActionStarted, P + 1);
        assert_eq!(s.ledger.counts.duplicate_starts, 1);
        s.send(ActionFinished, P + 1);
        s.send(ActionStopped, P + 1);
        assert_eq!(s.ledger.counts.duplicate_ends, 1);
        s.send(ActionFinished, P + 99);
        assert_eq!(s.ledger.counts.duplicate_ends, 2, "end of an id never seen");
        s.send(ActionQueued, P + 1);
        assert_eq!(s.ledger.counts.duplicate_instances, 1, "same planner re-sent an ended id");
        s.send(ActionQueued, P + 1);
        assert_eq!(s.ledger.counts.duplicate_instances, 2, "queued while open");
        assert!(s.ledger.counts.breaks() >= 4);
    }

    #[test]
    fn ids_reused_after_a_planner_restart_are_reported_not_broken() {
        let mut s = Stream::new();
        s.run(P + 1);
        s.ledger.planner_restarted();
        s.run(P + 1);
        assert_eq!(s.ledger.counts.breaks(), 0, "{:?}", s.ledger.details);
        assert_eq!(s.ledger.counts.reused_after_restart, 1);
        // Executive-assigned ids never repeat, restart or not.
        s.run(EXECUTIVE_INSTANCE_BASE + 1);
        s.ledger.planner_restarted();
        s.run(EXECUTIVE_INSTANCE_BASE + 1);
        assert_eq!(s.ledger.counts.duplicate_instances, 1);
    }

    #[test]
    fn the_books_open_at_the_first_reset_and_close_at_the_last() {
        let mut s = Stream { sequence: 0, ledger: Ledger::new() };
        // Before the soak's first reset: an OAC whose start it did not see.
        s.send(ActionStarted, EXECUTIVE_INSTANCE_BASE);
        s.send(ActionStopped, EXECUTIVE_INSTANCE_BASE);
        s.send(Resetted, 0);
        s.run(P + 1);
        s.ledger.close_at_next_reset();
        s.send(ActionQueued, P + 2);
        s.send(ActionStarted, P + 2);
        s.send(ActionStopped, P + 2);
        s.send(Resetted, 0);
        assert!(s.ledger.closed());
        // A controller starts something after the last reset: not judged.
        s.send(ActionQueued, EXECUTIVE_INSTANCE_BASE + 1);
        s.send(ActionStarted, EXECUTIVE_INSTANCE_BASE + 1);
        s.ledger.close_all("the end");
        assert_eq!(s.ledger.counts.breaks(), 0, "{:?}", s.ledger.details);
        assert_eq!(s.ledger.counts.started, 2);
    }

    #[test]
    fn books_opened_on_a_stream_excuse_only_what_began_before_it() {
        // The stream begins with the executive's first event: nothing is excused.
        let mut whole = Stream { sequence: 0, ledger: Ledger::new() };
        whole.ledger.open_books();
        whole.sequence = u64::MAX; // the next event is number 0
        whole.send(ActionFinished, EXECUTIVE_INSTANCE_BASE);
        assert_eq!(whole.ledger.counts.duplicate_ends, 1, "an end never started, from event 0 on");
        // The stream begins at event 7: the OAC that ends first began before it.
        let mut late = Stream { sequence: 6, ledger: Ledger::new() };
        late.ledger.open_books();
        late.send(ActionFinished, EXECUTIVE_INSTANCE_BASE);
        late.run(P + 1);
        late.send(ActionStarted, P + 2);
        late.send(ActionStarted, P + 2);
        late.send(ActionFinished, P + 2);
        late.ledger.close_all("the end");
        assert_eq!(late.ledger.counts.began_before_books, 1);
        assert_eq!(late.ledger.counts.duplicate_starts, 1, "what it saw is judged: {:?}", late.ledger.details);
        assert_eq!((late.ledger.counts.started, late.ledger.counts.breaks()), (3, 1));
    }

    #[test]
    fn sequence_gaps_are_counted() {
        let mut s = Stream::new();
        s.run(P + 1);
        s.sequence += 3;
        s.run(P + 2);
        assert_eq!(s.ledger.counts.event_gap, 3);
        assert!(s.ledger.details[0].contains("3 executive event(s) missing"));
    }

    #[test]
    fn commands_the_executive_never_answers_are_lost_unless_excused() {
        let mut ledger = Ledger::new();
        let t0 = Duration::from_secs(7);
        let start = |id| {
            CeaCommand::with_action(id, CeaCommandKind::StartAction, OacInstance::new(id, "move", &["A", "B"]).unwrap())
        };
        ledger.command(&start(P + 1), t0);
        ledger.command(&start(P + 2), t0);
        ledger.command(&start(P + 3), t0);
        ledger.command(&CeaCommand::simple(9, CeaCommandKind::Reset), t0);
        let mut stream = Stream { sequence: 0, ledger };
        assert_eq!(stream.ledger.counts.commands_seen, 0, "the books are not open before the first reset");
        stream.send(Resetted, 0);
        for id in [P + 1, P + 2, P + 3] {
            stream.ledger.command(&start(id), t0);
        }
        stream.send(ActionQueued, P + 1);
        stream.ledger.expire_commands(t0 + Duration::from_secs(1), |_| false);
        assert_eq!(stream.ledger.counts.lost_commands, 0, "not yet");
        let later = t0 + COMMAND_ACK_TIMEOUT + Duration::from_secs(1);
        let excused_once = std::cell::Cell::new(true);
        stream.ledger.expire_commands(later, |_| excused_once.replace(false));
        let counts = stream.ledger.counts;
        assert_eq!(counts.commands_seen, 3);
        assert_eq!((counts.lost_commands, counts.excused_lost_commands), (1, 1));
    }

    #[test]
    fn a_command_read_after_the_executive_answered_it_is_not_lost() {
        let start = |id| {
            CeaCommand::with_action(id, CeaCommandKind::StartAction, OacInstance::new(id, "move", &["A", "B"]).unwrap())
        };
        let mut s = Stream::new();
        s.send(ActionQueued, P + 1);
        s.ledger.command(&start(P + 1), Duration::ZERO);
        s.send(ActionStarted, P + 1);
        s.send(ActionFinished, P + 1);
        s.ledger.command(&start(P + 2), Duration::ZERO);
        s.ledger.expire_commands(COMMAND_ACK_TIMEOUT * 2, |_| false);
        assert_eq!(s.ledger.counts.lost_commands, 1, "only the one never answered: {:?}", s.ledger.details);
        assert!(s.ledger.details[0].contains(&format!("#{}", P + 2)), "{:?}", s.ledger.details);
    }
}

//! Fault injection: what can go wrong in the kitchen, and when.
//!
//! A [`Fault`] is applied at once with [`World::inject`](crate::World::inject); a
//! [`FaultSchedule`] applies faults at given ticks while the world steps. The
//! schedule parses from the short spec that `spoac sim --faults` takes:
//!
//! ```text
//! spec   := entry (',' entry)*
//! entry  := fault '@' time ('-' time)?
//! time   := number ('s' | 'ms' | 't')          seconds, milliseconds or 30 Hz ticks
//! fault  := 'slip' (':' hand)?                  the held object falls out now
//!         | 'slip' (':' hand)? ':after=' N      the next grasp slips N ticks after closing
//!         | 'move:' object ':' workspace        a person carries it to that workspace
//!         | 'hide:' object                      the camera stops seeing it
//!         | 'block-door' (':' angle_rad)?       the fridge door cannot open past the angle
//!         | 'noise:' sigma_m                    detection noise σ (m) from now on
//!         | 'dropout:' probability              each visible object is missed with this probability
//!         | 'confuse:' probability              a detection names another object of its class
//!         | 'weak-grip' (':' hand)? ':' class ':' probability
//!                                               each grasp of that class by that hand slips
//!                                               with this probability
//! hand   := 'right' | 'left'
//! ```
//!
//! A range `@a-b` ends the fault at `b` (hide, block-door, slip after N, weak-grip;
//! noise, dropout and confusion return to the world's configured values); instant
//! faults (slip, move) take a single time. Example:
//! `slip@20s,move:cup1:Sideboard@40s,hide:applejuice@10s-15s,block-door@0s`.
//! Errors name the column (1-based, in characters) of the offending token.
//!
//! `weak-grip:left:cup:0.8@0s` makes four in five of the left hand's grasps of a
//! cup slip from 0 s on (`@0s-600s`: until 600 s); without a hand
//! (`weak-grip:cup:0.8`) it applies to both hands. The word after `weak-grip` is
//! a hand when it is `left` or `right`, so a class cannot be named either. At most
//! [`MAX_WEAK_GRIPS`] weak grips (distinct hand and class) are in force at once;
//! the world refuses a schedule that would need more
//! ([`WorldError::TooManyWeakGrips`](crate::WorldError::TooManyWeakGrips)).

use core::fmt;
use core::str::FromStr;

use spoac_ipc_schema::keys::TICK_HZ;
use spoac_ipc_schema::{LEFT_HAND, NAME_CAPACITY, Name, RIGHT_HAND};

use spoac_perception::kitchen::Workspace;

/// Angle (rad) a blocked door stops at unless the spec says otherwise.
pub const DEFAULT_BLOCKED_DOOR_ANGLE: f32 = 0.1;

/// Most [`Fault::WeakGrip`]s (distinct hand and class) in force at once.
pub const MAX_WEAK_GRIPS: usize = 8;

/// One thing that goes wrong.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Fault {
    /// The object held in `hand` (`None`: in every hand) falls out now.
    Slip {
        /// [`RIGHT_HAND`], [`LEFT_HAND`] or every hand.
        hand: Option<usize>,
    },
    /// The next grasp of `hand` (`None`: of either hand) slips `ticks` after the
    /// fingers close on the object.
    SlipAfter {
        /// Which hand.
        hand: Option<usize>,
        /// Ticks between closing and slipping.
        ticks: u32,
    },
    /// Cancels a pending [`Fault::SlipAfter`].
    CancelSlip {
        /// Which hand.
        hand: Option<usize>,
    },
    /// A person takes the object (out of a hand, if held) and puts it on the
    /// surface of workspace `to`.
    MoveObject {
        /// Object id.
        object: Name,
        /// Destination (must have a surface: not `DeliverNode`).
        to: Workspace,
    },
    /// The camera stops recognising the object.
    Hide {
        /// Object id.
        object: Name,
    },
    /// Ends a [`Fault::Hide`].
    Show {
        /// Object id.
        object: Name,
    },
    /// The fridge door cannot open beyond `max_angle_rad`.
    BlockDoor {
        /// Largest angle (rad).
        max_angle_rad: f32,
    },
    /// Ends a [`Fault::BlockDoor`].
    UnblockDoor,
    /// Detection noise becomes `sigma_m` (a flickering lamp, a smeared lens).
    Noise {
        /// Standard deviation (m) of each detected point's axes, at least 0.
        sigma_m: f32,
    },
    /// Ends a [`Fault::Noise`]: back to the configured noise.
    EndNoise,
    /// Each visible object is missed with `probability` per frame.
    Dropout {
        /// 0 to 1.
        probability: f32,
    },
    /// Ends a [`Fault::Dropout`]: back to the configured dropout.
    EndDropout,
    /// Each detection names another object of its class (cup2 for cup1) with
    /// `probability` per frame: identity confusion.
    Confuse {
        /// 0 to 1.
        probability: f32,
    },
    /// Ends a [`Fault::Confuse`]: back to the configured confusion.
    EndConfuse,
    /// From now on, each time the fingers of `hand` (`None`: of either hand)
    /// close on an object of class `class`, the object slips out of the hand with
    /// `probability` (a seeded draw), a few ticks after closing
    /// ([`WEAK_GRIP_SLIP_TICKS`](crate::WEAK_GRIP_SLIP_TICKS)): the grasp fails as
    /// it lifts. A weak grip for the same hand and class replaces this one.
    WeakGrip {
        /// [`RIGHT_HAND`], [`LEFT_HAND`] or either hand.
        hand: Option<usize>,
        /// Object class (`cup`, `applejuice`).
        class: Name,
        /// 0 to 1.
        probability: f32,
    },
    /// Ends the [`Fault::WeakGrip`] of exactly this hand (or either hand) and class.
    EndWeakGrip {
        /// Which hand, as the weak grip named it.
        hand: Option<usize>,
        /// Object class.
        class: Name,
    },
}

impl fmt::Display for Fault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let hand = |h: &Option<usize>| match h {
            Some(RIGHT_HAND) => ":right",
            Some(_) => ":left",
            None => "",
        };
        match self {
            Fault::Slip { hand: h } => write!(f, "slip{}", hand(h)),
            Fault::SlipAfter { hand: h, ticks } => write!(f, "slip{}:after={ticks}", hand(h)),
            Fault::CancelSlip { hand: h } => write!(f, "cancel-slip{}", hand(h)),
            Fault::MoveObject { object, to } => write!(f, "move:{object}:{to}"),
            Fault::Hide { object } => write!(f, "hide:{object}"),
            Fault::Show { object } => write!(f, "show:{object}"),
            Fault::BlockDoor { max_angle_rad } => write!(f, "block-door:{max_angle_rad}"),
            Fault::UnblockDoor => f.write_str("unblock-door"),
            Fault::Noise { sigma_m } => write!(f, "noise:{sigma_m}"),
            Fault::EndNoise => f.write_str("end-noise"),
            Fault::Dropout { probability } => write!(f, "dropout:{probability}"),
            Fault::EndDropout => f.write_str("end-dropout"),
            Fault::Confuse { probability } => write!(f, "confuse:{probability}"),
            Fault::EndConfuse => f.write_str("end-confuse"),
            Fault::WeakGrip { hand: h, class, probability } => write!(f, "weak-grip{}:{class}:{probability}", hand(h)),
            Fault::EndWeakGrip { hand: h, class } => write!(f, "end-weak-grip{}:{class}", hand(h)),
        }
    }
}

/// A fault due at a tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScheduledFault {
    /// Tick (30 Hz, from 0) at which it applies, before that tick's motion.
    pub tick: u64,
    /// The fault.
    pub fault: Fault,
}

/// Faults in tick order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FaultSchedule {
    entries: Vec<ScheduledFault>,
}

impl FaultSchedule {
    /// No faults.
    pub fn new() -> FaultSchedule {
        FaultSchedule::default()
    }

    /// Adds `fault` at `tick` (kept in tick order; same-tick faults in insertion order).
    pub fn at(mut self, tick: u64, fault: Fault) -> FaultSchedule {
        self.push(tick, fault);
        self
    }

    /// Adds `fault` at `tick`.
    pub fn push(&mut self, tick: u64, fault: Fault) {
        let index = self.entries.partition_point(|e| e.tick <= tick);
        self.entries.insert(index, ScheduledFault { tick, fault });
    }

    /// The entries in tick order.
    pub fn entries(&self) -> &[ScheduledFault] {
        &self.entries
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// This schedule with every entry `ticks` later (a spec relative to "now"
    /// applied to a world that has already run `ticks`).
    pub fn shifted(&self, ticks: u64) -> FaultSchedule {
        let entries =
            self.entries.iter().map(|e| ScheduledFault { tick: e.tick.saturating_add(ticks), ..*e }).collect();
        FaultSchedule { entries }
    }

    /// Adds every entry of `other` (same-tick entries of `other` after ours).
    pub fn merge(&mut self, other: &FaultSchedule) {
        for entry in &other.entries {
            self.push(entry.tick, entry.fault);
        }
    }

    /// Parses a spec (see the module docs). The empty spec is the empty schedule.
    pub fn parse(spec: &str) -> Result<FaultSchedule, FaultSpecError> {
        let mut schedule = FaultSchedule::new();
        if spec.trim().is_empty() {
            return Ok(schedule);
        }
        let mut offset = 0;
        for raw in spec.split(',') {
            let entry = Entry { spec, raw, start: offset };
            offset += raw.len() + 1;
            entry.parse_into(&mut schedule)?;
        }
        Ok(schedule)
    }
}

impl FromStr for FaultSchedule {
    type Err = FaultSpecError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        FaultSchedule::parse(s)
    }
}

/// A fault spec could not be parsed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("fault spec column {column} (in `{entry}`): {kind}")]
pub struct FaultSpecError {
    /// 1-based character column of the offending token in the whole spec.
    pub column: usize,
    /// The entry (between commas) it is in, trimmed.
    pub entry: String,
    /// What is wrong.
    pub kind: FaultSpecErrorKind,
}

/// What is wrong with a fault spec entry.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FaultSpecErrorKind {
    /// Nothing between two commas.
    #[error("empty entry (two commas in a row, or a trailing comma)")]
    EmptyEntry,
    /// No `@time`.
    #[error("missing `@time` (e.g. `@20s`)")]
    MissingTime,
    /// A time that is not a number with a unit.
    #[error("bad time `{text}`: expected a number with unit s, ms or t (ticks), e.g. `20s`, `500ms`, `90t`")]
    BadTime {
        /// The text.
        text: String,
    },
    /// A range whose end is not after its start.
    #[error("the range ends at tick {end}, not after its start at tick {start}")]
    EmptyRange {
        /// Start tick.
        start: u64,
        /// End tick.
        end: u64,
    },
    /// A range on a fault that happens at an instant.
    #[error(
        "`{fault}` happens at an instant and takes no range; ranges are for hide, block-door, noise, dropout, confuse, \
         weak-grip and slip:after=N"
    )]
    RangeNotAllowed {
        /// The fault name.
        fault: &'static str,
    },
    /// The fault name is unknown.
    #[error("unknown fault `{name}`: expected slip, move, hide, block-door, noise, dropout, confuse or weak-grip")]
    UnknownFault {
        /// The name.
        name: String,
    },
    /// An argument is missing.
    #[error("`{fault}` needs {what}")]
    MissingArgument {
        /// The fault name.
        fault: &'static str,
        /// What is missing (`an object id`).
        what: &'static str,
    },
    /// An extra or unknown argument.
    #[error("unexpected argument `{text}` for `{fault}`")]
    UnexpectedArgument {
        /// The fault name.
        fault: &'static str,
        /// The argument.
        text: String,
    },
    /// A workspace name that is not on the map.
    #[error("unknown workspace `{name}`: expected Sideboard, Stove or Fridge")]
    UnknownWorkspace {
        /// The name.
        name: String,
    },
    /// `DeliverNode` has no surface to put things on.
    #[error("`{name}` has no surface to put an object on: expected Sideboard, Stove or Fridge")]
    NoSurface {
        /// The name.
        name: String,
    },
    /// A number that does not parse or is out of range.
    #[error("bad number `{text}`: expected {expected}")]
    BadNumber {
        /// The text.
        text: String,
        /// What was expected.
        expected: &'static str,
    },
    /// An object id or class longer than the name capacity.
    #[error("name `{text}` is longer than {NAME_CAPACITY} bytes")]
    NameTooLong {
        /// The id or class.
        text: String,
    },
    /// A word where a hand belongs that is not one.
    #[error("unknown hand `{name}`: expected left or right")]
    UnknownHand {
        /// The word.
        name: String,
    },
}

/// When an entry's fault applies, in ticks.
#[derive(Debug, Clone, Copy)]
struct When {
    start: u64,
    /// The end of a range `@start-end`.
    end: Option<u64>,
    /// Byte offset of the time in the entry's raw text.
    at: usize,
}

struct Entry<'a> {
    spec: &'a str,
    raw: &'a str,
    /// Byte offset of `raw` in `spec`.
    start: usize,
}

impl Entry<'_> {
    /// An error at byte `at` of `raw`.
    fn error(&self, at: usize, kind: FaultSpecErrorKind) -> FaultSpecError {
        let byte = (self.start + at).min(self.spec.len());
        let column = self.spec[..byte].chars().count() + 1;
        FaultSpecError { column, entry: self.raw.trim().to_owned(), kind }
    }

    fn parse_into(&self, schedule: &mut FaultSchedule) -> Result<(), FaultSpecError> {
        let lead = self.raw.len() - self.raw.trim_start().len();
        let body = self.raw.trim();
        if body.is_empty() {
            return Err(self.error(lead, FaultSpecErrorKind::EmptyEntry));
        }
        let Some(at) = body.find('@') else {
            return Err(self.error(lead + body.len(), FaultSpecErrorKind::MissingTime));
        };
        let (fault_text, when_text) = (&body[..at], &body[at + 1..]);
        let when = self.when(when_text, lead + at + 1)?;
        let mut args = Args { entry: self, text: fault_text, base: lead, pos: 0 };
        let (name, name_at) = args.next().unwrap_or(("", lead));
        match name {
            "slip" => self.slip(&mut args, when, schedule),
            "move" => self.move_object(&mut args, when, schedule),
            "hide" => {
                let object = args.object("hide")?;
                args.finish("hide")?;
                schedule.push(when.start, Fault::Hide { object });
                if let Some(end) = when.end {
                    schedule.push(end, Fault::Show { object });
                }
                Ok(())
            }
            "block-door" => self.block_door(&mut args, when, schedule),
            "noise" | "dropout" | "confuse" => self.sensor_level(&mut args, name, when, schedule),
            "weak-grip" => self.weak_grip(&mut args, when, schedule),
            other => Err(self.error(name_at, FaultSpecErrorKind::UnknownFault { name: other.to_owned() })),
        }
    }

    /// Parses the `@time` or `@start-end` part, which begins at byte `at` of `raw`.
    fn when(&self, text: &str, at: usize) -> Result<When, FaultSpecError> {
        match text.find('-') {
            Some(dash) => {
                let start = self.time(&text[..dash], at)?;
                let end = self.time(&text[dash + 1..], at + dash + 1)?;
                if end <= start {
                    return Err(self.error(at + dash + 1, FaultSpecErrorKind::EmptyRange { start, end }));
                }
                Ok(When { start, end: Some(end), at })
            }
            None => Ok(When { start: self.time(text, at)?, end: None, at }),
        }
    }

    /// The error for a range on a fault that happens at an instant.
    fn range_error(&self, when: When, fault: &'static str) -> FaultSpecError {
        self.error(when.at, FaultSpecErrorKind::RangeNotAllowed { fault })
    }

    /// `slip`, `slip:right`, `slip:left:after=N`: now, or armed for the next grasp.
    fn slip(&self, args: &mut Args<'_, '_>, when: When, schedule: &mut FaultSchedule) -> Result<(), FaultSpecError> {
        let mut hand = None;
        let mut after = None;
        while let Some((arg, arg_at)) = args.next() {
            if let Some(n) = arg.strip_prefix("after=") {
                let ticks = n.parse::<u32>().map_err(|_| {
                    self.error(
                        arg_at + "after=".len(),
                        FaultSpecErrorKind::BadNumber { text: n.to_owned(), expected: "a whole number of ticks" },
                    )
                })?;
                after = Some(ticks);
            } else if hand.is_none() && after.is_none() && (arg == "right" || arg == "left") {
                hand = Some(if arg == "right" { RIGHT_HAND } else { LEFT_HAND });
            } else {
                return Err(
                    self.error(arg_at, FaultSpecErrorKind::UnexpectedArgument { fault: "slip", text: arg.to_owned() })
                );
            }
        }
        match after {
            Some(ticks) => {
                schedule.push(when.start, Fault::SlipAfter { hand, ticks });
                if let Some(end) = when.end {
                    schedule.push(end, Fault::CancelSlip { hand });
                }
            }
            None if when.end.is_some() => return Err(self.range_error(when, "slip")),
            None => schedule.push(when.start, Fault::Slip { hand }),
        }
        Ok(())
    }

    /// `move:object:workspace`, at an instant.
    fn move_object(
        &self,
        args: &mut Args<'_, '_>,
        when: When,
        schedule: &mut FaultSchedule,
    ) -> Result<(), FaultSpecError> {
        let object = args.object("move")?;
        let Some((place, place_at)) = args.next() else {
            return Err(self.error(
                args.end(),
                FaultSpecErrorKind::MissingArgument { fault: "move", what: "a destination workspace" },
            ));
        };
        let to = match Workspace::from_id(place) {
            Some(Workspace::DeliverNode) => {
                return Err(self.error(place_at, FaultSpecErrorKind::NoSurface { name: place.to_owned() }));
            }
            Some(w) => w,
            None => {
                return Err(self.error(place_at, FaultSpecErrorKind::UnknownWorkspace { name: place.to_owned() }));
            }
        };
        args.finish("move")?;
        if when.end.is_some() {
            return Err(self.range_error(when, "move"));
        }
        schedule.push(when.start, Fault::MoveObject { object, to });
        Ok(())
    }

    /// `block-door` or `block-door:angle_rad`.
    fn block_door(
        &self,
        args: &mut Args<'_, '_>,
        when: When,
        schedule: &mut FaultSchedule,
    ) -> Result<(), FaultSpecError> {
        let max_angle_rad = match args.next() {
            Some((text, text_at)) => match text.parse::<f32>() {
                Ok(a) if a.is_finite() && a >= 0.0 => a,
                _ => {
                    return Err(self.error(
                        text_at,
                        FaultSpecErrorKind::BadNumber {
                            text: text.to_owned(),
                            expected: "an angle in rad, at least 0",
                        },
                    ));
                }
            },
            None => DEFAULT_BLOCKED_DOOR_ANGLE,
        };
        args.finish("block-door")?;
        schedule.push(when.start, Fault::BlockDoor { max_angle_rad });
        if let Some(end) = when.end {
            schedule.push(end, Fault::UnblockDoor);
        }
        Ok(())
    }

    /// `noise:sigma_m`, `dropout:probability` or `confuse:probability`.
    fn sensor_level(
        &self,
        args: &mut Args<'_, '_>,
        name: &str,
        when: When,
        schedule: &mut FaultSchedule,
    ) -> Result<(), FaultSpecError> {
        let noise = name == "noise";
        let fault_name = match name {
            "noise" => "noise",
            "dropout" => "dropout",
            _ => "confuse",
        };
        let Some((text, text_at)) = args.next() else {
            let what = if noise { "a standard deviation in m" } else { "a probability" };
            return Err(self.error(args.end(), FaultSpecErrorKind::MissingArgument { fault: fault_name, what }));
        };
        let value = text.parse::<f32>().ok().filter(|v| v.is_finite() && *v >= 0.0 && (noise || *v <= 1.0));
        let Some(value) = value else {
            let expected = if noise { "a standard deviation in m, at least 0" } else { "a probability, 0 to 1" };
            return Err(self.error(text_at, FaultSpecErrorKind::BadNumber { text: text.to_owned(), expected }));
        };
        args.finish(fault_name)?;
        let (set, end_fault) = match fault_name {
            "noise" => (Fault::Noise { sigma_m: value }, Fault::EndNoise),
            "dropout" => (Fault::Dropout { probability: value }, Fault::EndDropout),
            _ => (Fault::Confuse { probability: value }, Fault::EndConfuse),
        };
        schedule.push(when.start, set);
        if let Some(end) = when.end {
            schedule.push(end, end_fault);
        }
        Ok(())
    }

    /// `weak-grip:hand:class:probability` or `weak-grip:class:probability`.
    fn weak_grip(
        &self,
        args: &mut Args<'_, '_>,
        when: When,
        schedule: &mut FaultSchedule,
    ) -> Result<(), FaultSpecError> {
        const FAULT: &str = "weak-grip";
        let hand_of = |word: &str| match word {
            "right" => Some(RIGHT_HAND),
            "left" => Some(LEFT_HAND),
            _ => None,
        };
        let is_number = |word: &str| word.parse::<f32>().is_ok();
        let missing =
            |at: usize, what: &'static str| self.error(at, FaultSpecErrorKind::MissingArgument { fault: FAULT, what });
        let mut words = [("", 0); 3];
        let mut count = 0;
        while count < words.len() {
            let Some(word) = args.next() else { break };
            words[count] = word;
            count += 1;
        }
        let end = args.end();
        // Which words are the hand, the class and the probability.
        let (hand, (class, class_at), (text, text_at)) = match (count, hand_of(words[0].0)) {
            (0, _) | (1, Some(_)) => return Err(missing(end, "an object class")),
            (1, None) if is_number(words[0].0) => return Err(missing(words[0].1, "an object class")),
            (1, None) => return Err(missing(end, "a probability")),
            (2, Some(_)) if is_number(words[1].0) => return Err(missing(words[1].1, "an object class")),
            (2, Some(_)) => return Err(missing(end, "a probability")),
            (2, None) => (None, words[0], words[1]),
            (_, Some(hand)) => (Some(hand), words[1], words[2]),
            // `class:probability:extra` rather than a misspelt hand.
            (_, None) if is_number(words[1].0) && !is_number(words[0].0) => {
                let (extra, extra_at) = words[2];
                return Err(self
                    .error(extra_at, FaultSpecErrorKind::UnexpectedArgument { fault: FAULT, text: extra.to_owned() }));
            }
            (_, None) => {
                let (word, at) = words[0];
                return Err(self.error(at, FaultSpecErrorKind::UnknownHand { name: word.to_owned() }));
            }
        };
        if class.is_empty() || is_number(class) {
            return Err(missing(class_at, "an object class"));
        }
        let class = Name::new(class)
            .map_err(|_| self.error(class_at, FaultSpecErrorKind::NameTooLong { text: class.to_owned() }))?;
        let Some(probability) = text.parse::<f32>().ok().filter(|p| (0.0..=1.0).contains(p)) else {
            return Err(self.error(
                text_at,
                FaultSpecErrorKind::BadNumber { text: text.to_owned(), expected: "a probability, 0 to 1" },
            ));
        };
        args.finish(FAULT)?;
        schedule.push(when.start, Fault::WeakGrip { hand, class, probability });
        if let Some(end) = when.end {
            schedule.push(end, Fault::EndWeakGrip { hand, class });
        }
        Ok(())
    }

    /// Parses a time at byte `at` of `raw` into a tick.
    fn time(&self, text: &str, at: usize) -> Result<u64, FaultSpecError> {
        let bad = || self.error(at, FaultSpecErrorKind::BadTime { text: text.to_owned() });
        let (number, ticks_per_unit) = if let Some(n) = text.strip_suffix("ms") {
            (n, f64::from(TICK_HZ) / 1000.0)
        } else if let Some(n) = text.strip_suffix('s') {
            (n, f64::from(TICK_HZ))
        } else if let Some(n) = text.strip_suffix('t') {
            let ticks = n.parse::<u64>().map_err(|_| bad())?;
            return Ok(ticks);
        } else {
            return Err(bad());
        };
        let value = number.parse::<f64>().map_err(|_| bad())?;
        if !value.is_finite() || !(0.0..=1e9).contains(&value) {
            return Err(bad());
        }
        Ok((value * ticks_per_unit).round() as u64)
    }
}

/// The `:`-separated words of a fault, with their byte offsets in the entry.
struct Args<'a, 'e> {
    entry: &'e Entry<'a>,
    text: &'a str,
    base: usize,
    pos: usize,
}

impl<'a> Args<'a, '_> {
    /// Byte offset just past the fault's words, where a missing argument belongs.
    fn end(&self) -> usize {
        self.base + self.text.len()
    }

    fn next(&mut self) -> Option<(&'a str, usize)> {
        if self.pos > self.text.len() {
            return None;
        }
        let rest = &self.text[self.pos..];
        let at = self.base + self.pos;
        let word = match rest.find(':') {
            Some(i) => {
                self.pos += i + 1;
                &rest[..i]
            }
            None => {
                self.pos = self.text.len() + 1;
                rest
            }
        };
        Some((word, at))
    }

    fn object(&mut self, fault: &'static str) -> Result<Name, FaultSpecError> {
        match self.next() {
            Some((id, at)) if !id.is_empty() => {
                Name::new(id).map_err(|_| self.entry.error(at, FaultSpecErrorKind::NameTooLong { text: id.to_owned() }))
            }
            other => {
                let at = other.map_or(self.end(), |(_, at)| at);
                Err(self.entry.error(at, FaultSpecErrorKind::MissingArgument { fault, what: "an object id" }))
            }
        }
    }

    fn finish(&mut self, fault: &'static str) -> Result<(), FaultSpecError> {
        match self.next() {
            Some((text, at)) => {
                Err(self.entry.error(at, FaultSpecErrorKind::UnexpectedArgument { fault, text: text.to_owned() }))
            }
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn name(s: &str) -> Name {
        Name::new(s).unwrap()
    }

    #[test]
    fn the_example_spec_parses_into_ticks() {
        let schedule =
            FaultSchedule::parse("slip@20s,move:cup1:Sideboard@40s,hide:applejuice@10s-15s,block-door@0s").unwrap();
        let entries: Vec<(u64, Fault)> = schedule.entries().iter().map(|e| (e.tick, e.fault)).collect();
        assert_eq!(
            entries,
            vec![
                (0, Fault::BlockDoor { max_angle_rad: DEFAULT_BLOCKED_DOOR_ANGLE }),
                (300, Fault::Hide { object: name("applejuice") }),
                (450, Fault::Show { object: name("applejuice") }),
                (600, Fault::Slip { hand: None }),
                (1200, Fault::MoveObject { object: name("cup1"), to: Workspace::Sideboard }),
            ]
        );
    }

    #[test]
    fn units_hands_and_options() {
        let schedule =
            FaultSchedule::parse(" slip:right@500ms , slip:left:after=45@2s-4s, block-door:0.3@90t ").unwrap();
        let entries: Vec<(u64, Fault)> = schedule.entries().iter().map(|e| (e.tick, e.fault)).collect();
        assert_eq!(
            entries,
            vec![
                (15, Fault::Slip { hand: Some(RIGHT_HAND) }),
                (60, Fault::SlipAfter { hand: Some(LEFT_HAND), ticks: 45 }),
                (90, Fault::BlockDoor { max_angle_rad: 0.3 }),
                (120, Fault::CancelSlip { hand: Some(LEFT_HAND) }),
            ]
        );
        assert!(FaultSchedule::parse("").unwrap().is_empty());
        assert!(FaultSchedule::parse("   ").unwrap().is_empty());
    }

    fn error(spec: &str) -> FaultSpecError {
        FaultSchedule::parse(spec).expect_err(spec)
    }

    #[test]
    fn malformed_specs_name_the_column_and_the_problem() {
        let cases: &[(&str, usize, &str)] = &[
            ("slip", 5, "missing `@time`"),
            ("slip@20", 6, "bad time `20`"),
            ("slip@abcs", 6, "bad time `abcs`"),
            ("slip@-3s", 6, "bad time"),
            ("slip@20s,,hide:cup1@1s", 10, "empty entry"),
            ("slip@20s,", 10, "empty entry"),
            ("slip@1s,jump@2s", 9, "unknown fault `jump`"),
            ("move:cup1:Kitchen@40s", 11, "unknown workspace `Kitchen`"),
            ("move:cup1:DeliverNode@40s", 11, "no surface"),
            ("move:cup1@40s", 10, "needs a destination workspace"),
            ("move@40s", 5, "needs an object id"),
            ("hide:@1s", 6, "needs an object id"),
            ("hide:cup1:extra@1s", 11, "unexpected argument `extra`"),
            ("slip:middle@1s", 6, "unexpected argument `middle`"),
            ("slip:after=x@1s", 12, "bad number `x`"),
            ("slip@1s-2s", 6, "happens at an instant"),
            ("move:cup1:Stove@1s-2s", 17, "happens at an instant"),
            ("hide:cup1@5s-2s", 14, "not after its start"),
            ("block-door:wide@0s", 12, "bad number `wide`"),
            ("hide:a_name_that_is_far_too_long_for_stm@1s", 6, "longer than 31 bytes"),
            ("noise@1s", 6, "`noise` needs a standard deviation"),
            ("noise:-0.1@1s", 7, "bad number `-0.1`"),
            ("noise:NaN@1s", 7, "bad number `NaN`"),
            ("noise:0.01:x@1s", 12, "unexpected argument `x`"),
            ("dropout:1.5@1s", 9, "bad number `1.5`: expected a probability"),
            ("dropout:@1s", 9, "bad number ``"),
            ("dropout@1s", 8, "`dropout` needs a probability"),
            ("confuse:1.5@1s", 9, "bad number `1.5`: expected a probability"),
            ("confuse@1s", 8, "`confuse` needs a probability"),
            ("confuse:0.2:x@1s", 13, "unexpected argument `x`"),
        ];
        for (spec, column, message) in cases {
            let err = error(spec);
            assert_eq!(err.column, *column, "{spec}: {err}");
            assert!(err.to_string().contains(message), "{spec}: {err}");
        }
    }

    #[test]
    fn each_fault_s_arguments_and_range_are_checked_where_they_stand() {
        let cases: &[(&str, usize, &str)] = &[
            ("hide:cup1@1s-2x", 14, "bad time `2x`"),
            ("noise:0.01@1s-1s", 15, "not after its start"),
            ("slip:right:left@1s", 12, "unexpected argument `left`"),
            ("slip:after=3:right@1s", 14, "unexpected argument `right`"),
            ("move:cup1:Stove:x@1s", 17, "unexpected argument `x`"),
            ("block-door:0.1:x@1s", 16, "unexpected argument `x`"),
            ("block-door:-1@0s", 12, "bad number `-1`: expected an angle in rad"),
            ("dropout:0.5:x@1s", 13, "unexpected argument `x`"),
            ("@1s", 1, "unknown fault ``"),
        ];
        for (spec, column, message) in cases {
            let err = error(spec);
            assert_eq!(err.column, *column, "{spec}: {err}");
            assert!(err.to_string().contains(message), "{spec}: {err}");
        }
        let schedule = FaultSchedule::parse("block-door:0.4@1s-2s,slip:after=3@0s-1s").unwrap();
        let entries: Vec<(u64, Fault)> = schedule.entries().iter().map(|e| (e.tick, e.fault)).collect();
        assert_eq!(
            entries,
            vec![
                (0, Fault::SlipAfter { hand: None, ticks: 3 }),
                (30, Fault::BlockDoor { max_angle_rad: 0.4 }),
                (30, Fault::CancelSlip { hand: None }),
                (60, Fault::UnblockDoor),
            ]
        );
    }

    #[test]
    fn noise_and_dropout_hold_for_their_range() {
        let schedule = FaultSchedule::parse("noise:0.02@1s-2s,dropout:0.5@3s,dropout:0@90t").unwrap();
        let entries: Vec<(u64, Fault)> = schedule.entries().iter().map(|e| (e.tick, e.fault)).collect();
        assert_eq!(
            entries,
            vec![
                (30, Fault::Noise { sigma_m: 0.02 }),
                (60, Fault::EndNoise),
                (90, Fault::Dropout { probability: 0.5 }),
                (90, Fault::Dropout { probability: 0.0 }),
            ]
        );
        assert_eq!(Fault::Noise { sigma_m: 0.02 }.to_string(), "noise:0.02");
        let confusion = FaultSchedule::parse("confuse:0.25@1s-2s").unwrap();
        let entries: Vec<(u64, Fault)> = confusion.entries().iter().map(|e| (e.tick, e.fault)).collect();
        assert_eq!(entries, vec![(30, Fault::Confuse { probability: 0.25 }), (60, Fault::EndConfuse)]);
        assert_eq!(Fault::Confuse { probability: 0.25 }.to_string(), "confuse:0.25");
    }

    #[test]
    fn a_schedule_shifts_and_merges_in_tick_order() {
        let mut base = FaultSchedule::parse("hide:cup1@1s-3s").unwrap();
        let later = FaultSchedule::parse("slip@0s,move:cup1:Stove@2s").unwrap().shifted(30);
        base.merge(&later);
        let ticks: Vec<(u64, String)> = base.entries().iter().map(|e| (e.tick, e.fault.to_string())).collect();
        assert_eq!(
            ticks,
            vec![
                (30, "hide:cup1".to_owned()),
                (30, "slip".to_owned()),
                (90, "show:cup1".to_owned()),
                (90, "move:cup1:Stove".to_owned()),
            ]
        );
    }

    #[test]
    fn columns_count_characters_in_the_whole_spec() {
        let err = error("hide:cup1@1s, move:cup1:Küche@2s");
        assert_eq!(err.column, 25);
        assert_eq!(err.entry, "move:cup1:Küche@2s");
        let err = error("hide:cup1@1s,hide:ä@1s,jump@1s");
        assert_eq!(err.column, 24);
    }
}

//! Randomised make-drink variants for soak tests: which objects exist (one or two
//! cups, the apple juice or not), where they stand on their workspaces, whether the
//! cups are stacked, whether the robot starts with a cup in a hand, and where it
//! starts. [`Variant::random`] draws one from a seed; its text form (`Display`,
//! [`Variant::parse`]) is what `spoac sim --layout` and the sim's reset request
//! take, so any task of a soak run can be replayed on its own.
//!
//! ```text
//! spec := item (',' item)*
//! item := 'cups=' ('1' | '2')          cup1 (blue) on the Stove; cup2 (red) as well
//!       | 'stacked'                    cup2 stands on cup1 (needs cups=2)
//!       | 'cup2=' workspace            where cup2 stands when not stacked: Stove or Sideboard
//!       | 'juice=' ('yes' | 'no')      the apple juice on the fridge shelf (one cup needs it)
//!       | 'hold=' cup ':' hand         the robot starts with the cup in that hand
//!       | 'at=' workspace              the robot starts there: Sideboard, Stove or Fridge
//!       | 'jitter=' metres             seeded displacement on the surfaces, 0 to 0.08
//!       | 'seed=' number               seed of the displacement
//!       | 'door=' ('closed' | 'partial' | 'open')   the fridge door at the start: shut, open
//!                                      by `PARTIAL_OPEN_RAD` + 0.1 or by `COMPLETE_OPEN_RAD` + 0.1
//! ```
//!
//! Defaults: `cups=1,juice=yes,at=Sideboard,jitter=0,seed=0,door=closed`, cup2 on the Stove.
//! Example: `cups=2,stacked,juice=no,at=Stove,jitter=0.05,seed=7`. Errors name the
//! 1-based character column of the offending item.
//!
//! The task of a variant ([`Variant::task`]) is the scenario goal template that
//! brings every cup (and the juice, with the fridge closed) to the Sideboard.

use core::fmt;

use spoac_ipc_schema::{LEFT_HAND, RIGHT_HAND};

use crate::layout::{Layout, Placement, applejuice, cup1, cup2};
use crate::rng::SplitMix64;
use spoac_perception::kitchen::{Surface, Workspace};

/// Largest jitter (m) a variant may ask for: keeps two cups on one counter apart
/// ([`SECOND_CUP_OFFSET_M`] − 2 × jitter > a cup's diameter).
pub const MAX_VARIANT_JITTER_M: f32 = 0.08;
/// Jitter (m) of [`Variant::random`].
pub const RANDOM_JITTER_M: f32 = 0.05;
/// How far (m, along x) cup2 stands from cup1's place point on the Stove.
pub const SECOND_CUP_OFFSET_M: f32 = 0.25;
/// How far (m, along x) cup2 stands from the Sideboard's place point, clear of the
/// spots where the hands put things down.
pub const SIDEBOARD_CUP_OFFSET_M: f32 = 0.4;

/// One of the two cups.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cup {
    /// `cup1`, blue.
    Cup1,
    /// `cup2`, red.
    Cup2,
}

impl Cup {
    /// The object id.
    pub const fn id(self) -> &'static str {
        match self {
            Cup::Cup1 => "cup1",
            Cup::Cup2 => "cup2",
        }
    }
}

/// A make-drink variant. Build one with [`Variant::random`], [`Variant::parse`]
/// or by hand, then check it with [`Variant::validate`] (parse does).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Variant {
    /// 1 or 2.
    pub cups: u8,
    /// cup2 on cup1 (with 2 cups).
    pub stacked: bool,
    /// Where cup2 stands when not stacked and not held: Stove or Sideboard.
    pub cup2_at: Workspace,
    /// The apple juice is in the fridge.
    pub juice: bool,
    /// A cup the robot starts with, and the hand ([`RIGHT_HAND`] or [`LEFT_HAND`]).
    pub hold: Option<(Cup, usize)>,
    /// Where the robot starts.
    pub robot_at: Workspace,
    /// Seeded displacement (m) of the objects on their surfaces.
    pub jitter_m: f32,
    /// Seed of the displacement.
    pub seed: u64,
    /// How the fridge door stands at the start.
    pub door: DoorStart,
}

/// How a variant's fridge door stands at the start.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DoorStart {
    /// Shut (the thesis's kitchen).
    #[default]
    Closed,
    /// Open a little past partially (`PARTIAL_OPEN_RAD` + 0.1 rad).
    Partial,
    /// Open a little past completely (`COMPLETE_OPEN_RAD` + 0.1 rad).
    Open,
}

impl DoorStart {
    /// The spec word.
    pub const fn word(self) -> &'static str {
        match self {
            DoorStart::Closed => "closed",
            DoorStart::Partial => "partial",
            DoorStart::Open => "open",
        }
    }

    /// The door's opening (rad).
    pub fn angle_rad(self) -> f32 {
        use spoac_perception::kitchen::{COMPLETE_OPEN_RAD, PARTIAL_OPEN_RAD};
        match self {
            DoorStart::Closed => 0.0,
            DoorStart::Partial => PARTIAL_OPEN_RAD + 0.1,
            DoorStart::Open => COMPLETE_OPEN_RAD + 0.1,
        }
    }
}

impl Default for Variant {
    /// make-drink as in the thesis: cup1 on the Stove, the juice in the fridge,
    /// the robot at the Sideboard.
    fn default() -> Self {
        Variant {
            cups: 1,
            stacked: false,
            cup2_at: Workspace::Stove,
            juice: true,
            hold: None,
            robot_at: Workspace::Sideboard,
            jitter_m: 0.0,
            seed: 0,
            door: DoorStart::Closed,
        }
    }
}

/// What the robot is asked to do in a variant: a goal template of the `make-drink`
/// scenario with its placeholders bound, and how to check it in the world.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct VariantTask {
    /// Template name (`make-drink`, `bring-two-cups`, `make-drink-two-cups`).
    pub goal: &'static str,
    /// Placeholder → object (`CUP` → `cup1`).
    pub bindings: Vec<(&'static str, &'static str)>,
    /// Objects that must stand on the Sideboard in the world.
    pub on_sideboard: Vec<&'static str>,
    /// The fridge door must be closed in the world.
    pub fridge_closed: bool,
}

/// A variant spec could not be parsed, or describes an impossible kitchen.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("variant spec column {column}: {kind}")]
pub struct VariantSpecError {
    /// 1-based character column of the offending item (1 for the whole spec).
    pub column: usize,
    /// What is wrong.
    pub kind: VariantSpecErrorKind,
}

/// What is wrong with a variant spec.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum VariantSpecErrorKind {
    /// Nothing between two commas.
    #[error("empty item (two commas in a row, or a trailing comma)")]
    EmptyItem,
    /// The key is not one of the grammar's.
    #[error("unknown item `{key}`: expected cups=, stacked, cup2=, juice=, hold=, at=, jitter=, seed= or door=")]
    UnknownKey {
        /// The key.
        key: String,
    },
    /// The same key twice.
    #[error("`{key}` is given twice")]
    Duplicate {
        /// The key.
        key: String,
    },
    /// A value that does not parse or is out of range.
    #[error("bad value `{text}` for `{key}`: expected {expected}")]
    BadValue {
        /// The key.
        key: &'static str,
        /// The value.
        text: String,
        /// What was expected.
        expected: &'static str,
    },
    /// Items that contradict each other.
    #[error("{0}")]
    Conflict(&'static str),
}

impl Variant {
    /// A variant drawn from `seed`: one cup (60 %) or two (40 %, stacked in 40 % of
    /// those, the juice in half of those); in 30 % the robot starts with an
    /// unstacked cup in a random hand; the robot starts at the Sideboard (70 %) or
    /// the Stove; cup2, when free, on the Stove (60 %) or the Sideboard; every
    /// object displaced by up to [`RANDOM_JITTER_M`].
    pub fn random(seed: u64) -> Variant {
        let mut rng = SplitMix64::stream(seed, 0x5A41);
        let cups = if rng.chance(0.4) { 2 } else { 1 };
        let stacked = cups == 2 && rng.chance(0.4);
        let juice = cups == 1 || rng.chance(0.5);
        let cup2_at = if cups == 2 && !stacked && rng.chance(0.4) { Workspace::Sideboard } else { Workspace::Stove };
        let hold = if !stacked && rng.chance(0.3) {
            let cup = if cups == 2 && rng.chance(0.5) { Cup::Cup2 } else { Cup::Cup1 };
            let hand = if rng.chance(0.5) { RIGHT_HAND } else { LEFT_HAND };
            Some((cup, hand))
        } else {
            None
        };
        let robot_at = if rng.chance(0.7) { Workspace::Sideboard } else { Workspace::Stove };
        Variant {
            cups,
            stacked,
            cup2_at,
            juice,
            hold,
            robot_at,
            jitter_m: RANDOM_JITTER_M,
            seed: rng.next_u64() % 1_000_000,
            // The soak's robot knows the fridge is shut (the thesis's kitchen):
            // a door left open is a variant of its own, asked for by `door=`.
            door: DoorStart::Closed,
        }
    }

    /// Checks that the variant describes a possible kitchen with a task.
    pub fn validate(&self) -> Result<(), VariantSpecErrorKind> {
        use VariantSpecErrorKind::Conflict;
        if !(1..=2).contains(&self.cups) {
            return Err(Conflict("a variant has 1 or 2 cups"));
        }
        if self.stacked && self.cups != 2 {
            return Err(Conflict("`stacked` needs cups=2"));
        }
        if self.cups == 1 && !self.juice {
            return Err(Conflict("a one-cup variant needs the juice (its task is make-drink)"));
        }
        match self.hold {
            Some((Cup::Cup2, _)) if self.cups != 2 => return Err(Conflict("hold=cup2 needs cups=2")),
            Some(_) if self.stacked => return Err(Conflict("a stacked cup cannot start in a hand")),
            Some((_, hand)) if hand != RIGHT_HAND && hand != LEFT_HAND => {
                return Err(Conflict("the hand is right or left"));
            }
            _ => {}
        }
        if !matches!(self.cup2_at, Workspace::Stove | Workspace::Sideboard) {
            return Err(Conflict("cup2 stands on the Stove or the Sideboard"));
        }
        if self.robot_at == Workspace::DeliverNode {
            return Err(Conflict("the robot starts at the Sideboard, the Stove or the Fridge"));
        }
        if !(self.jitter_m.is_finite() && (0.0..=MAX_VARIANT_JITTER_M).contains(&self.jitter_m)) {
            return Err(Conflict("jitter is 0 to 0.08 m"));
        }
        Ok(())
    }

    /// The kitchen of this variant (objects in the order cup1, cup2, applejuice).
    pub fn layout(&self) -> Layout {
        let held = |cup: Cup| self.hold.and_then(|(c, hand)| (c == cup).then_some(hand));
        let on = |surface: Surface, dx: f32| {
            let [x, y, _] = surface.place_point();
            Placement::OnSurface { surface, x: x + dx, y }
        };
        let mut objects = Vec::with_capacity(3);
        objects.push(cup1(match held(Cup::Cup1) {
            Some(hand) => Placement::InHand(hand),
            None => on(Surface::Stove, 0.0),
        }));
        if self.cups == 2 {
            // Alternate sides by seed so that both reach directions are exercised.
            let side = if self.seed.is_multiple_of(2) { 1.0 } else { -1.0 };
            let placement = match held(Cup::Cup2) {
                Some(hand) => Placement::InHand(hand),
                None if self.stacked => Placement::OnTopOf(0),
                None if self.cup2_at == Workspace::Sideboard => on(Surface::Sideboard, side * SIDEBOARD_CUP_OFFSET_M),
                None => on(Surface::Stove, side * SECOND_CUP_OFFSET_M),
            };
            objects.push(cup2(placement));
        }
        if self.juice {
            objects.push(applejuice());
        }
        let layout = Layout {
            name: "variant",
            robot_pose: self.robot_at.standing_pose(),
            objects,
            door_rad: self.door.angle_rad(),
        };
        if self.jitter_m > 0.0 { layout.jittered(self.seed, self.jitter_m) } else { layout }
    }

    /// The task: bring every cup (and the juice, closing the fridge) to the Sideboard.
    pub fn task(&self) -> VariantTask {
        let (goal, bindings, on_sideboard): (_, Vec<_>, Vec<_>) = match (self.cups, self.juice) {
            (2, true) => (
                "make-drink-two-cups",
                vec![("CUP", "cup1"), ("CUP2", "cup2"), ("JUICE", "applejuice")],
                vec!["cup1", "cup2", "applejuice"],
            ),
            (2, false) => ("bring-two-cups", vec![("CUP", "cup1"), ("CUP2", "cup2")], vec!["cup1", "cup2"]),
            _ => ("make-drink", vec![("CUP", "cup1"), ("JUICE", "applejuice")], vec!["cup1", "applejuice"]),
        };
        VariantTask { goal, bindings, on_sideboard, fridge_closed: self.juice }
    }

    /// The object ids of the layout.
    pub fn object_ids(&self) -> Vec<&'static str> {
        let mut ids = vec!["cup1"];
        if self.cups == 2 {
            ids.push("cup2");
        }
        if self.juice {
            ids.push("applejuice");
        }
        ids
    }

    /// Parses a spec (see the module docs); the empty spec is the default variant.
    pub fn parse(spec: &str) -> Result<Variant, VariantSpecError> {
        let mut variant = Variant::default();
        let mut seen: Vec<&str> = Vec::new();
        let mut cup2_given = false;
        let mut offset = 0;
        let column = |byte: usize| spec[..byte.min(spec.len())].chars().count() + 1;
        if spec.trim().is_empty() {
            return Ok(variant);
        }
        for raw in spec.split(',') {
            let start = offset + (raw.len() - raw.trim_start().len());
            offset += raw.len() + 1;
            let item = raw.trim();
            let err = |kind| VariantSpecError { column: column(start), kind };
            if item.is_empty() {
                return Err(err(VariantSpecErrorKind::EmptyItem));
            }
            let (key, value) = match item.split_once('=') {
                Some((k, v)) => (k.trim(), Some(v.trim())),
                None => (item, None),
            };
            if seen.contains(&key) {
                return Err(err(VariantSpecErrorKind::Duplicate { key: key.to_owned() }));
            }
            let bad = |key: &'static str, expected: &'static str| {
                err(VariantSpecErrorKind::BadValue { key, text: value.unwrap_or("").to_owned(), expected })
            };
            match (key, value) {
                ("stacked", None) => variant.stacked = true,
                ("cups", Some(v)) => {
                    variant.cups = match v {
                        "1" => 1,
                        "2" => 2,
                        _ => return Err(bad("cups", "1 or 2")),
                    }
                }
                ("cup2", Some(v)) => {
                    variant.cup2_at = match Workspace::from_id(v) {
                        Some(w @ (Workspace::Stove | Workspace::Sideboard)) => w,
                        _ => return Err(bad("cup2", "Stove or Sideboard")),
                    };
                    cup2_given = true;
                }
                ("juice", Some(v)) => {
                    variant.juice = match v {
                        "yes" => true,
                        "no" => false,
                        _ => return Err(bad("juice", "yes or no")),
                    }
                }
                ("hold", Some(v)) => {
                    let expected = "cup1 or cup2, then :right or :left (hold=cup1:right)";
                    let (cup, hand) = v.split_once(':').ok_or_else(|| bad("hold", expected))?;
                    let cup = match cup {
                        "cup1" => Cup::Cup1,
                        "cup2" => Cup::Cup2,
                        _ => return Err(bad("hold", expected)),
                    };
                    let hand = match hand {
                        "right" => RIGHT_HAND,
                        "left" => LEFT_HAND,
                        _ => return Err(bad("hold", expected)),
                    };
                    variant.hold = Some((cup, hand));
                }
                ("at", Some(v)) => {
                    variant.robot_at = match Workspace::from_id(v) {
                        Some(w) if w != Workspace::DeliverNode => w,
                        _ => return Err(bad("at", "Sideboard, Stove or Fridge")),
                    }
                }
                ("jitter", Some(v)) => {
                    variant.jitter_m = match v.parse::<f32>() {
                        Ok(j) if j.is_finite() && (0.0..=MAX_VARIANT_JITTER_M).contains(&j) => j,
                        _ => return Err(bad("jitter", "metres, 0 to 0.08")),
                    }
                }
                ("seed", Some(v)) => {
                    variant.seed = v.parse::<u64>().map_err(|_| bad("seed", "a whole number"))?;
                }
                ("door", Some(v)) => {
                    variant.door = [DoorStart::Closed, DoorStart::Partial, DoorStart::Open]
                        .into_iter()
                        .find(|d| d.word() == v)
                        .ok_or_else(|| bad("door", "closed, partial or open"))?;
                }
                ("stacked", Some(_)) => return Err(bad("stacked", "no value (`stacked` alone)")),
                ("cups" | "cup2" | "juice" | "hold" | "at" | "jitter" | "seed" | "door", None) => {
                    return Err(err(VariantSpecErrorKind::BadValue {
                        key: known_key(key),
                        text: String::new(),
                        expected: "`key=value`",
                    }));
                }
                (other, _) => return Err(err(VariantSpecErrorKind::UnknownKey { key: other.to_owned() })),
            }
            seen.push(key);
        }
        let whole = |kind| VariantSpecError { column: 1, kind };
        if cup2_given && (variant.cups != 2 || variant.stacked) {
            return Err(whole(VariantSpecErrorKind::Conflict("cup2= needs cups=2 and no `stacked`")));
        }
        variant.validate().map_err(whole)?;
        Ok(variant)
    }
}

fn known_key(key: &str) -> &'static str {
    ["cups", "cup2", "juice", "hold", "at", "jitter", "seed", "door"].into_iter().find(|k| *k == key).unwrap_or("item")
}

impl fmt::Display for Variant {
    /// The spec that parses back into this variant.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "cups={}", self.cups)?;
        if self.stacked {
            f.write_str(",stacked")?;
        } else if self.cups == 2 {
            write!(f, ",cup2={}", self.cup2_at)?;
        }
        write!(f, ",juice={}", if self.juice { "yes" } else { "no" })?;
        if let Some((cup, hand)) = self.hold {
            write!(f, ",hold={}:{}", cup.id(), if hand == RIGHT_HAND { "right" } else { "left" })?;
        }
        write!(f, ",at={},jitter={},seed={}", self.robot_at, self.jitter_m, self.seed)?;
        if self.door != DoorStart::Closed {
            write!(f, ",door={}", self.door.word())?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::{World, WorldConfig};

    #[test]
    fn random_variants_are_seeded_valid_and_round_trip_through_their_spec() {
        assert_eq!(Variant::random(5), Variant::random(5));
        let variants: Vec<Variant> = (0..200).map(Variant::random).collect();
        for v in &variants {
            v.validate().unwrap_or_else(|e| panic!("{v}: {e}"));
            assert_eq!(Variant::parse(&v.to_string()).unwrap(), *v, "{v}");
        }
        // Every dimension varies over 200 seeds.
        assert!(variants.iter().any(|v| v.cups == 1) && variants.iter().any(|v| v.cups == 2));
        assert!(variants.iter().any(|v| v.stacked));
        assert!(variants.iter().any(|v| !v.juice));
        assert!(variants.iter().any(|v| v.hold.is_some_and(|(_, h)| h == LEFT_HAND)));
        assert!(variants.iter().any(|v| v.hold.is_some_and(|(c, _)| c == Cup::Cup2)));
        assert!(variants.iter().any(|v| v.robot_at == Workspace::Stove));
        assert!(variants.iter().any(|v| v.cups == 2 && !v.stacked && v.cup2_at == Workspace::Sideboard));
    }

    /// A door left open stays where it was left: its motor holds it there,
    /// and the frame reports that angle.
    #[test]
    fn a_door_left_open_stands_open_in_the_world() {
        for door in [DoorStart::Closed, DoorStart::Partial, DoorStart::Open] {
            let variant = Variant { door, ..Variant::default() };
            let mut world = World::new(WorldConfig::with_layout(variant.layout())).unwrap();
            for _ in 0..60 {
                world.step(&spoac_ipc_schema::MotorCommand::HOLD);
            }
            let angle = world.fridge_door_angle();
            assert!((angle - door.angle_rad()).abs() < 0.02, "{door:?}: {angle}");
        }
    }

    #[test]
    fn every_random_variant_builds_a_world_that_matches_it() {
        for seed in 0..40 {
            let variant = Variant::random(seed);
            let world = World::new(WorldConfig::with_layout(variant.layout())).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(world.object_ids().collect::<Vec<_>>(), variant.object_ids(), "{variant}");
            assert_eq!(world.robot_location(), Some(variant.robot_at), "{variant}");
            match variant.hold {
                Some((cup, hand)) => assert_eq!(world.held_by(hand), Some(cup.id()), "{variant}"),
                None => assert_eq!((world.held_by(RIGHT_HAND), world.held_by(LEFT_HAND)), (None, None)),
            }
            if variant.stacked {
                assert_eq!(world.object_on_top_of("cup2"), Some("cup1"), "{variant}");
            }
            for id in variant.object_ids() {
                let held = variant.hold.is_some_and(|(c, _)| c.id() == id);
                if !held {
                    assert!(world.object_on(id).is_some_and(|s| s != Surface::Floor), "{variant}: {id} stands");
                }
            }
        }
    }

    #[test]
    fn the_task_names_every_object_that_must_reach_the_sideboard() {
        let one = Variant::default().task();
        assert_eq!(
            (one.goal, one.on_sideboard.clone(), one.fridge_closed),
            ("make-drink", vec!["cup1", "applejuice"], true)
        );
        let two = Variant::parse("cups=2,stacked,juice=no").unwrap().task();
        assert_eq!(two.goal, "bring-two-cups");
        assert_eq!(two.bindings, vec![("CUP", "cup1"), ("CUP2", "cup2")]);
        assert!(!two.fridge_closed);
        assert_eq!(Variant::parse("cups=2").unwrap().task().goal, "make-drink-two-cups");
    }

    #[test]
    fn a_full_spec_parses() {
        let v =
            Variant::parse(" cups=2 , cup2=sideboard,juice=no,hold=cup2:left,at=Fridge,jitter=0.03,seed=11,door=open")
                .unwrap();
        assert_eq!(
            v,
            Variant {
                cups: 2,
                stacked: false,
                cup2_at: Workspace::Sideboard,
                juice: false,
                hold: Some((Cup::Cup2, LEFT_HAND)),
                robot_at: Workspace::Fridge,
                jitter_m: 0.03,
                seed: 11,
                door: DoorStart::Open,
            }
        );
        assert_eq!(Variant::parse(&v.to_string()).unwrap(), v, "{v}");
        assert_eq!(Variant::parse("").unwrap(), Variant::default());
    }

    #[test]
    fn malformed_specs_name_the_column_and_the_problem() {
        let cases: &[(&str, usize, &str)] = &[
            ("cups=3", 1, "bad value `3` for `cups`: expected 1 or 2"),
            ("cups=2,,stacked", 8, "empty item"),
            ("cups=2,", 8, "empty item"),
            ("cups=2, colour=red", 9, "unknown item `colour`"),
            ("cups=2,cups=1", 8, "`cups` is given twice"),
            ("stacked=yes", 1, "no value"),
            ("cups", 1, "`key=value`"),
            ("juice=maybe", 1, "expected yes or no"),
            ("hold=cup1", 1, "hold=cup1:right"),
            ("hold=cup3:left", 1, "hold=cup1:right"),
            ("hold=cup1:middle", 1, "hold=cup1:right"),
            ("at=DeliverNode", 1, "Sideboard, Stove or Fridge"),
            ("at=Kitchen", 1, "Sideboard, Stove or Fridge"),
            ("jitter=0.5", 1, "metres, 0 to 0.08"),
            ("jitter=-0.01", 1, "metres, 0 to 0.08"),
            ("seed=x", 1, "a whole number"),
            ("door=ajar", 1, "bad value `ajar` for `door`: expected closed, partial or open"),
            ("cups=1,door", 8, "`key=value`"),
            ("cup2=Fridge", 1, "Stove or Sideboard"),
            ("stacked", 1, "`stacked` needs cups=2"),
            ("juice=no", 1, "needs the juice"),
            ("hold=cup2:left", 1, "hold=cup2 needs cups=2"),
            ("cups=2,stacked,hold=cup1:right", 1, "cannot start in a hand"),
            ("cups=2,stacked,cup2=Stove", 1, "cup2= needs cups=2 and no `stacked`"),
            ("cups=1,cup2=Stove", 1, "cup2= needs cups=2"),
            ("cups=2,ä", 8, "unknown item `ä`"),
        ];
        for (spec, column, message) in cases {
            let err = Variant::parse(spec).expect_err(spec);
            assert_eq!(err.column, *column, "{spec}: {err}");
            assert!(err.to_string().contains(message), "{spec}: {err}");
        }
    }
}

//! `spoac run`'s check of a goal in the simulated world: every conjunct of the
//! PKS goal against the sim's ground truth ([`GroundTruth::fact`]), so that
//! "achieved in the simulated world" never rests on the planner's word.
//!
//! * `K(p)` holds when `p` holds in the world, `K(!p)` when it does not;
//! * `!K(p)` ("not known") is checked as `p` false in the world — what a goal
//!   such as `!K(objOpen(Fridge))` means for the kitchen (the door is shut);
//! * `K(robotLocation = l)` compares the workspace the base stands at.
//!
//! A conjunct the world cannot judge (a disjunction, a quantifier, `Kw`/`Kv`, a
//! predicate the sim does not model) is listed as not checked, never counted
//! as holding.

use spoac_planner::pks::{Atom, Formula, Lit, ParseError, Term, parse_formula};
use spoac_sim::{GroundTruth, WorldFact};

/// The verdict on each conjunct of a goal.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct WorldCheck {
    /// Conjuncts that hold in the world.
    pub held: Vec<String>,
    /// Conjuncts that do not, each with why.
    pub problems: Vec<String>,
    /// Conjuncts the world cannot judge, each with why.
    pub unchecked: Vec<String>,
}

impl WorldCheck {
    /// The verdict as JSON (`spoac run --format json` → `"world_check"`).
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({ "held": self.held, "problems": self.problems, "unchecked": self.unchecked })
    }
}

/// Checks each top-level conjunct of `goal` (PKS text) against `truth`.
pub fn check_goal(truth: &GroundTruth, goal: &str) -> Result<WorldCheck, ParseError> {
    let formula = parse_formula(goal)?;
    let mut conjuncts = Vec::new();
    flatten(&formula, &mut conjuncts);
    let mut check = WorldCheck::default();
    for conjunct in conjuncts {
        let text = conjunct.to_string();
        match judge(truth, conjunct) {
            WorldFact::Holds => check.held.push(text),
            WorldFact::Fails(why) => check.problems.push(why),
            WorldFact::Unknown(why) => check.unchecked.push(format!("{text} ({why})")),
        }
    }
    Ok(check)
}

fn flatten<'a>(formula: &'a Formula, out: &mut Vec<&'a Formula>) {
    match formula {
        Formula::True => {}
        Formula::And(parts) => parts.iter().for_each(|part| flatten(part, out)),
        other => out.push(other),
    }
}

fn judge(truth: &GroundTruth, conjunct: &Formula) -> WorldFact {
    let not = |fact: WorldFact, text: String| match fact {
        WorldFact::Holds => WorldFact::Fails(format!("{text} holds in the world")),
        WorldFact::Fails(_) => WorldFact::Holds,
        unknown @ WorldFact::Unknown(_) => unknown,
    };
    match conjunct {
        Formula::K(Lit::Pos(atom)) => fact(truth, atom),
        Formula::K(Lit::Neg(atom)) | Formula::NotK(Lit::Pos(atom)) => not(fact(truth, atom), atom.to_string()),
        Formula::K(Lit::Eq(Term::Name(function), Term::Name(value))) => truth.fact(function, &[value]),
        _ => WorldFact::Unknown("the world check judges only K(p), K(!p), !K(p) and K(f = v)".to_owned()),
    }
}

fn fact(truth: &GroundTruth, atom: &Atom) -> WorldFact {
    let mut args = Vec::with_capacity(atom.args.len());
    for arg in &atom.args {
        match arg {
            Term::Name(name) => args.push(name.as_str()),
            other => return WorldFact::Unknown(format!("{other} is not an object")),
        }
    }
    truth.fact(&atom.pred, &args)
}

#[cfg(test)]
mod tests {
    use super::*;

    impl WorldCheck {
        fn all_hold(&self) -> bool {
            self.problems.is_empty() && self.unchecked.is_empty()
        }
    }
    use spoac_sim::{HandTruth, ObjectTruth};

    fn kitchen(cup_at: &str, door: f32) -> GroundTruth {
        let object = |id: &str, at: &str| ObjectTruth {
            id: id.into(),
            position: Some([0.0; 3]),
            surface: Some(at.into()),
            workspace: Some(at.into()),
            on_top_of: None,
            held_by: None,
            handed_over: false,
            hidden: false,
        };
        GroundTruth {
            tick: 0,
            time_s: 0.0,
            seed: 0,
            layout: "make-drink".into(),
            base_pose: [0.0; 3],
            robot_location: Some("Sideboard".into()),
            fridge_door_angle: door,
            fridge_door_blocked: false,
            hands: ["rightHand", "leftHand"]
                .map(|id| HandTruth { id: id.into(), position: [0.0; 3], grip: "open".into(), holding: None })
                .to_vec(),
            objects: vec![object("cup1", cup_at), object("applejuice", "Sideboard")],
        }
    }

    const MAKE_DRINK: &str = "K(objLocation(cup1, Sideboard)) & K(objLocation(applejuice, Sideboard)) & \
                              !K(objOpen(Fridge)) & !K(objPartialOpen(Fridge))";

    #[test]
    fn every_conjunct_of_the_make_drink_goal_is_judged_in_the_world() {
        let done = check_goal(&kitchen("Sideboard", 0.0), MAKE_DRINK).unwrap();
        assert!(done.all_hold(), "{done:?}");
        assert_eq!(done.held.len(), 4);

        let cup_left = check_goal(&kitchen("Stove", 0.0), MAKE_DRINK).unwrap();
        assert_eq!(cup_left.problems, ["cup1 is at Stove in the world, not at Sideboard"]);
        let ajar = check_goal(&kitchen("Sideboard", 0.5), MAKE_DRINK).unwrap();
        assert_eq!(ajar.problems, ["objPartialOpen(Fridge) holds in the world"]);
    }

    #[test]
    fn hands_hand_overs_and_the_robot_are_checked_too() {
        let mut world = kitchen("Sideboard", 0.0);
        world.objects[0].handed_over = true;
        world.objects[1].held_by = Some("leftHand".into());
        world.hands[1].holding = Some("applejuice".into());
        let goal = "K(handedOver(cup1)) & K(inHand(applejuice, leftHand)) & K(handEmpty(rightHand)) & \
                    K(robotLocation = Sideboard) & K(!handEmpty(leftHand))";
        let check = check_goal(&world, goal).unwrap();
        assert!(check.all_hold(), "{check:?}");
        let wrong = check_goal(&world, "K(inHand(applejuice, rightHand)) & K(robotLocation = Stove)").unwrap();
        assert_eq!(wrong.problems.len(), 2, "{wrong:?}");
    }

    #[test]
    fn what_the_world_cannot_judge_is_listed_not_taken_as_holding() {
        let world = kitchen("Sideboard", 0.0);
        let goal = "K(objLocation(cup1, Sideboard)) & (K(objLocation(applejuice, Sideboard)) | K(handedOver(cup1))) \
                    & K(objColour(cup1, red)) & Kw(objOpen(Fridge))";
        let check = check_goal(&world, goal).unwrap();
        assert_eq!(check.held, ["K(objLocation(cup1, Sideboard))"]);
        assert_eq!(check.unchecked.len(), 3, "{check:?}");
        assert!(check.unchecked[1].contains("objColour"), "{check:?}");
        assert!(!check.all_hold());
    }

    #[test]
    fn a_goal_that_does_not_parse_is_an_error() {
        assert!(check_goal(&kitchen("Sideboard", 0.0), "K(objLocation(cup1, Sideboard)").is_err());
    }
}

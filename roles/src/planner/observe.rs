//! What the planner knows: the scenario's planning symbols ([`Symbols`]) and the
//! observed knowledge a snapshot of the executive's STM gives ([`observe`]).

use std::collections::{BTreeMap, BTreeSet};

use spoac_ipc_schema::call::{CallError, parse_call};
use spoac_ipc_schema::docs::ScenarioDefinition;
use spoac_ipc_schema::keys::{self, ids};
use spoac_ipc_schema::{StmSnapshot, Value};
use spoac_planner::pks::KnowledgeState;

/// The scenario's planning symbols.
#[derive(Debug, Clone, Default)]
pub struct Symbols {
    pub(super) predicates: BTreeMap<String, u8>,
    pub(super) functions: BTreeMap<String, u8>,
    pub(super) background: Vec<DefaultFact>,
    /// Background facts a failure contradicted ([`PlannerCore`](super::PlannerCore)
    /// retracts a default the robot did not find true); they no longer apply until
    /// the next goal.
    pub(super) defeated: Vec<bool>,
    /// The 1-ary predicates some OAC senses (`add(Kw, p)`): perception's
    /// `Bool(false)` of them is the knowledge `K(!p)` a contingent plan
    /// branches on. For every other predicate `false` stays "not known true",
    /// as the thesis domain's `!K(p)` preconditions read it.
    pub(super) sensed: BTreeSet<String>,
}

/// A scenario's background fact: what the robot assumes until perception says
/// otherwise (`objLocation(applejuice, Fridge)`, or `!objOpen(Fridge)`: the
/// fridge is shut).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DefaultFact {
    /// Predicate name.
    pub predicate: String,
    /// Arguments.
    pub args: Vec<String>,
    /// `false` for a fact written `!p(a)`: assumed known false.
    pub holds: bool,
}

impl DefaultFact {
    /// Parses `p(a, b)` or `!p(a, b)`.
    pub fn parse(fact: &str) -> Result<DefaultFact, CallError> {
        let trimmed = fact.trim_start();
        let (holds, rest, skipped) = match trimmed.strip_prefix('!') {
            Some(rest) => (false, rest, fact.len() - rest.len()),
            None => (true, trimmed, fact.len() - trimmed.len()),
        };
        let (predicate, args) = parse_fact(rest).map_err(|mut e| {
            // Columns count in the text as written.
            e.column += fact[..skipped].chars().count();
            e
        })?;
        Ok(DefaultFact { predicate, args, holds })
    }
}

impl Symbols {
    /// From a scenario. A background fact that is not a call `p(a, b)` or
    /// `!p(a, b)` is left out (the LTM loader refuses such a library; this is
    /// for hand-made scenarios).
    pub fn of(scenario: &ScenarioDefinition) -> Symbols {
        let background: Vec<_> = scenario
            .background
            .iter()
            .filter_map(|fact| {
                DefaultFact::parse(fact)
                    .inspect_err(|e| tracing::warn!(scenario = %scenario.name, "background fact left out: {e}"))
                    .ok()
            })
            .collect();
        Symbols {
            predicates: scenario.predicates.iter().map(|s| (s.name.clone(), s.arity)).collect(),
            functions: scenario.functions.iter().map(|s| (s.name.clone(), s.arity)).collect(),
            defeated: vec![false; background.len()],
            background,
            sensed: BTreeSet::new(),
        }
    }

    /// The same symbols, knowing which predicates `domain`'s actions sense
    /// (their `Bool(false)` is observed as known false).
    pub fn sensing(mut self, domain: &spoac_planner::pks::Domain) -> Symbols {
        self.sensed = domain.sensed_predicates().into_iter().map(str::to_owned).collect();
        self
    }

    /// Every background fact applies again (a new goal, a reset).
    pub fn restore_background(&mut self) {
        self.defeated.iter_mut().for_each(|d| *d = false);
    }

    /// Predicate and function names (what the monitor compares).
    pub fn names(&self) -> Vec<&str> {
        self.predicates.keys().chain(self.functions.keys()).map(String::as_str).collect()
    }

    /// The background facts, parsed.
    pub fn background(&self) -> &[DefaultFact] {
        &self.background
    }
}

/// A fact given as unknown names no background fact of the scenario, or is not
/// a fact at all.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum UnknownFactError {
    /// Not `p(a, b)` (or `!p(a, b)`).
    #[error("unknown fact {0}")]
    Malformed(CallError),
    /// The scenario assumes nothing of it.
    #[error("unknown fact {fact:?}: scenario {scenario} assumes nothing of it (its background facts: {defaults})")]
    NotAssumed {
        /// The fact as given.
        fact: String,
        /// The scenario.
        scenario: String,
        /// The scenario's background facts, comma-separated.
        defaults: String,
    },
}

/// `scenario` without the background facts of `unknown`: what the operator says
/// the robot cannot assume (`objOpen(Fridge)`: someone may have left the fridge
/// open). Each entry names a background fact by predicate and arguments, of
/// either sign (`!objOpen(Fridge)` works too); one the scenario does not assume
/// is refused, and the scenario is returned unchanged only when all are known.
pub fn forget_defaults(
    mut scenario: ScenarioDefinition,
    unknown: &[String],
) -> Result<ScenarioDefinition, UnknownFactError> {
    let same = |a: &DefaultFact, b: &DefaultFact| a.predicate == b.predicate && a.args == b.args;
    let mut forgotten = vec![false; scenario.background.len()];
    for fact in unknown {
        let wanted = DefaultFact::parse(fact).map_err(UnknownFactError::Malformed)?;
        let mut found = false;
        for (index, background) in scenario.background.iter().enumerate() {
            if DefaultFact::parse(background).is_ok_and(|b| same(&b, &wanted)) {
                forgotten[index] = true;
                found = true;
            }
        }
        if !found {
            return Err(UnknownFactError::NotAssumed {
                fact: fact.clone(),
                scenario: scenario.name.clone(),
                defaults: scenario.background.join(", "),
            });
        }
    }
    let mut index = 0;
    scenario.background.retain(|_| {
        index += 1;
        !forgotten[index - 1]
    });
    Ok(scenario)
}

/// A ground fact `name(a, b)` as its predicate and arguments.
pub fn parse_fact(fact: &str) -> Result<(String, Vec<String>), CallError> {
    let call = parse_call(fact)?;
    Ok((call.name.to_owned(), call.arg_texts().map(str::to_owned).collect()))
}

/// The observed knowledge in a snapshot: the scenario's predicates (1-ary from
/// `Bool(true)`, and `Bool(false)` as known false for a predicate an OAC senses;
/// 2-ary from references) and functions (0-ary on `self`), only
/// while fresh, every object id as a constant, and the background facts whose
/// predicate perception says nothing about for their first argument, as long as
/// the camera has never seen that argument (`ivt.seen`).
pub fn observe(snapshot: &StmSnapshot, symbols: &Symbols) -> KnowledgeState {
    observe_with_defaults(snapshot, symbols).0
}

/// [`observe`], and which background facts (indices into the scenario's list) it
/// filled in because perception said nothing.
pub fn observe_with_defaults(snapshot: &StmSnapshot, symbols: &Symbols) -> (KnowledgeState, Vec<usize>) {
    let now = snapshot.timestamp_ns;
    let mut state = KnowledgeState::new();
    for name in symbols.functions.keys() {
        state.declare_function(name);
    }
    for object in snapshot.objects() {
        let id = object.id().as_str();
        if id != ids::SELF {
            state.add_constant(id);
        }
        for property in object.properties() {
            if !property.is_fresh(now) {
                continue;
            }
            let key = property.key.as_str();
            if let Some(&arity) = symbols.predicates.get(key) {
                match (arity, property.value) {
                    (1, Value::Bool(true)) => state.set_fact(key, &[id], true),
                    (1, Value::Bool(false)) if symbols.sensed.contains(key) => state.set_fact(key, &[id], false),
                    (2, Value::Ref(target)) => {
                        state.add_constant(target.as_str());
                        state.set_fact(key, &[id, target.as_str()], true);
                    }
                    _ => {}
                }
            } else if let Some(&arity) = symbols.functions.get(key)
                && let (0, Value::Ref(value) | Value::Symbol(value)) = (arity, property.value)
            {
                state.add_constant(value.as_str());
                state.set_function(key, &[], value.as_str());
            }
        }
    }
    let mut applied = Vec::new();
    for (index, DefaultFact { predicate, args, holds }) in symbols.background.iter().enumerate() {
        let Some(first) = args.first() else { continue };
        if symbols.defeated.get(index).copied().unwrap_or(false) {
            continue;
        }
        let object = snapshot.object(first);
        let perceived = object.and_then(|o| o.get(predicate)).is_some_and(|p| p.is_fresh(now));
        // A default stands in for what the robot has not seen. Once the camera
        // has seen the object itself, perception speaks for it, also by what it
        // no longer says: a carton seen on the floor has no location, and the
        // default must not put it back in the fridge.
        let seen = object.is_some_and(|o| o.get(keys::IVT_SEEN).is_some());
        if !perceived && !seen {
            for arg in args {
                state.add_constant(arg);
            }
            let args: Vec<&str> = args.iter().map(String::as_str).collect();
            state.set_fact(predicate, &args, *holds);
            applied.push(index);
        }
    }
    (state, applied)
}

#[cfg(test)]
mod tests {
    use spoac_ipc_schema::docs::{ScenarioDefinition, SymbolArity};

    use super::*;

    fn scenario(background: &[&str]) -> ScenarioDefinition {
        ScenarioDefinition {
            name: "t".into(),
            activity_controllers: vec![],
            perception_handlers: vec![],
            predicates: vec![SymbolArity { name: "objLocation".into(), arity: 2 }],
            functions: vec![],
            oacs: vec![],
            goals: vec![],
            update_rules: vec![],
            decay_horizons: vec![],
            background: background.iter().map(|f| (*f).to_owned()).collect(),
        }
    }

    #[test]
    fn a_fact_given_as_unknown_drops_its_default_of_either_sign_and_nothing_else() {
        let background = ["objLocation(applejuice, Fridge)", "!objOpen(Fridge)"];
        let unknown = |facts: &[&str]| {
            let facts: Vec<String> = facts.iter().map(|f| (*f).to_owned()).collect();
            forget_defaults(scenario(&background), &facts).map(|s| s.background)
        };
        assert_eq!(unknown(&["objOpen(Fridge)"]).unwrap(), ["objLocation(applejuice, Fridge)"]);
        assert_eq!(unknown(&[" !objOpen( Fridge )"]).unwrap(), ["objLocation(applejuice, Fridge)"]);
        assert_eq!(unknown(&[]).unwrap(), background);
        assert!(unknown(&["objOpen(Fridge)", "objLocation(applejuice, Fridge)"]).unwrap().is_empty());
        // Another door, a fact of another arity, a typo: refused, naming what it assumes.
        for wrong in ["objOpen(Stove)", "objOpen(Fridge, Stove)", "objOpn(Fridge)"] {
            let error = unknown(&[wrong]).unwrap_err();
            assert_eq!(
                error.to_string(),
                format!(
                    "unknown fact {wrong:?}: scenario t assumes nothing of it (its background facts: \
                     objLocation(applejuice, Fridge), !objOpen(Fridge))"
                )
            );
        }
        match unknown(&["objOpen(Fridge"]).unwrap_err() {
            UnknownFactError::Malformed(e) => assert_eq!(e.column, 15, "{e}"),
            other => panic!("{other}"),
        }
    }

    #[test]
    fn a_background_fact_parses_into_its_predicate_and_arguments() {
        assert_eq!(
            parse_fact(" objLocation( applejuice ,Fridge ) ").unwrap(),
            ("objLocation".to_owned(), vec!["applejuice".to_owned(), "Fridge".to_owned()])
        );
        assert_eq!(parse_fact("handEmpty()").unwrap(), ("handEmpty".to_owned(), vec![]));
    }

    #[test]
    fn malformed_background_facts_name_the_column_and_are_left_out() {
        for (fact, column) in [("objLocation", 12), ("objLocation(cup1,,Fridge)", 18), ("objLocation(cup1) x", 19)] {
            assert_eq!(parse_fact(fact).unwrap_err().column, column, "{fact}");
        }
        let symbols = Symbols::of(&scenario(&["objLocation(applejuice, Fridge)", "objLocation(cup1,", "x y(z)"]));
        assert_eq!(symbols.background().len(), 1);
        assert_eq!(symbols.background()[0].args, ["applejuice", "Fridge"]);
        assert_eq!(symbols.defeated.len(), 1);
        for (fact, column) in [("!", 2), (" !!objOpen(Fridge)", 3), ("!objOpen(Fridge", 16)] {
            assert_eq!(DefaultFact::parse(fact).unwrap_err().column, column, "{fact}");
        }
    }

    /// `!p(a)` assumes `p(a)` known false until perception says something of
    /// `p` for `a`; then what perception says stands.
    #[test]
    fn a_negative_background_fact_is_known_false_until_perception_speaks() {
        let mut with = scenario(&["!objOpen(Fridge)"]);
        with.predicates.push(SymbolArity { name: "objOpen".into(), arity: 1 });
        let symbols = Symbols::of(&with);
        assert_eq!(
            symbols.background(),
            [DefaultFact { predicate: "objOpen".into(), args: vec!["Fridge".into()], holds: false }]
        );
        let name = |s: &str| spoac_ipc_schema::Name::new(s).unwrap();
        let mut snapshot = StmSnapshot::new_boxed();
        snapshot.timestamp_ns = 10_000_000_000;
        let (state, applied) = observe_with_defaults(&snapshot, &symbols);
        assert_eq!((state.fact("objOpen", &["Fridge"]), applied), (Some(false), vec![0]));
        // The camera saw it open: that stands, and the default is not applied.
        let fridge = snapshot.push_object(name("Fridge")).unwrap();
        fridge.set(name("objOpen"), Value::Bool(true), 9_000_000_000, 0).unwrap();
        let (state, applied) = observe_with_defaults(&snapshot, &symbols);
        assert_eq!((state.fact("objOpen", &["Fridge"]), applied), (Some(true), vec![]));
        // Control: the same text without `!` assumes it open.
        let positive = Symbols::of(&ScenarioDefinition { background: vec!["objOpen(Fridge)".into()], ..with });
        assert_eq!(observe(&StmSnapshot::new_boxed(), &positive).fact("objOpen", &["Fridge"]), Some(true));
    }

    #[test]
    fn false_is_known_false_only_for_a_predicate_an_oac_senses() {
        let mut with = scenario(&[]);
        with.predicates.push(SymbolArity { name: "objOpen".into(), arity: 1 });
        with.predicates.push(SymbolArity { name: "handEmpty".into(), arity: 1 });
        let domain =
            spoac_planner::pks::parse_domain("action look(?d)\npre: K(isLocation(?d))\neff: add(Kw, objOpen(?d))")
                .unwrap();
        let name = |s: &str| spoac_ipc_schema::Name::new(s).unwrap();
        let mut snapshot = StmSnapshot::new_boxed();
        snapshot.timestamp_ns = 10_000_000_000;
        let fridge = snapshot.push_object(name("Fridge")).unwrap();
        fridge.set(name("objOpen"), Value::Bool(false), 9_000_000_000, 0).unwrap();
        fridge.set(name("handEmpty"), Value::Bool(false), 9_000_000_000, 0).unwrap();
        let sensing = Symbols::of(&with).sensing(&domain);
        assert_eq!(observe(&snapshot, &sensing).fact("objOpen", &["Fridge"]), Some(false));
        assert_eq!(observe(&snapshot, &sensing).fact("handEmpty", &["Fridge"]), None, "not sensed: not known true");
        // Control: without the domain's sensing, false says nothing.
        assert_eq!(observe(&snapshot, &Symbols::of(&with)).fact("objOpen", &["Fridge"]), None);
    }

    #[test]
    fn a_default_stands_only_until_the_camera_has_seen_the_object() {
        let symbols = Symbols::of(&scenario(&["objLocation(applejuice, Fridge)"]));
        let name = |s: &str| spoac_ipc_schema::Name::new(s).unwrap();
        let mut snapshot = StmSnapshot::new_boxed();
        snapshot.timestamp_ns = 10_000_000_000;
        // Never seen: the scenario's default says where it is.
        let (state, applied) = observe_with_defaults(&snapshot, &symbols);
        assert_eq!(state.fact("objLocation", &["applejuice", "Fridge"]), Some(true));
        assert_eq!(applied, [0]);
        // Seen in the fridge: perception says so itself.
        let juice = snapshot.push_object(name("applejuice")).unwrap();
        juice.set(name(keys::IVT_SEEN), Value::Bool(true), 9_000_000_000, 1000).unwrap();
        juice.set(name(keys::OBJ_LOCATION), Value::Ref(name("Fridge")), 9_000_000_000, 0).unwrap();
        let (state, applied) = observe_with_defaults(&snapshot, &symbols);
        assert_eq!(state.fact("objLocation", &["applejuice", "Fridge"]), Some(true));
        assert!(applied.is_empty());
        // Seen on the floor (the perceptor removed its location), a while ago:
        // the default does not put it back in the fridge.
        snapshot.object_mut("applejuice").unwrap().remove(keys::OBJ_LOCATION);
        let (state, applied) = observe_with_defaults(&snapshot, &symbols);
        assert_ne!(state.fact("objLocation", &["applejuice", "Fridge"]), Some(true));
        assert!(applied.is_empty());
        // Control: the same STM without the sighting takes the default again.
        snapshot.object_mut("applejuice").unwrap().remove(keys::IVT_SEEN);
        assert_eq!(observe(&snapshot, &symbols).fact("objLocation", &["applejuice", "Fridge"]), Some(true));
    }
}

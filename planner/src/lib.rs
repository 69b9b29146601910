//! # spoac-planner
//!
//! A knowledge-level task planner in the spirit of PKS (Petrick & Bacchus) for
//! the SPOAC stack, with a PDDL front end and a plan validator.
//!
//! * [`pks`]: the PKS notation of the thesis — [`pks::parse_formula`],
//!   [`pks::parse_effects`] (errors with line:column), `Display` printing that
//!   parses back, the [`pks::KnowledgeState`] (Kf, Kw, Kv, Kx, LCW) with
//!   open-world query evaluation, [`pks::Domain`] built from action text or a
//!   domain file, and [`pks::plan`], [`pks::replay`],
//!   [`pks::check_preconditions`], [`pks::apply_step_to`];
//!   [`pks::plan_with_penalties`] prefers, among the shortest plans, those
//!   whose steps have the least penalty (e.g. from an episodic memory).
//! * [`pddl`]: STRIPS, typing with hierarchies, negative preconditions,
//!   equality, `forall`/`exists`, `when`, action costs; [`pddl::plan`] and
//!   [`pddl::validate`] (names the first failing precondition or unmet goal).
//! * Search ([`SearchConfig`]): optimal A* with LM-cut (h^max on tiny
//!   tasks), or satisficing lazy greedy best-first search with FF and
//!   preferred operators; sensing (`add(Kw, p)`, `add(Kv, f)`) effects and
//!   initial `Kw` facts give branching plans via AND-OR search, every branch
//!   as short as what is known there allows. Every run is bounded by time, node and memory limits and
//!   returns a [`PlanOutcome`]: solved, unsolvable, or limit reached.
//! * [`parse_plan`] reads a plan back (PKS form `name(a, b)` or PDDL form
//!   `(name a b)`, errors with line:column); [`monitor`] holds the execution
//!   monitor's policies for comparing predicted and observed states.
//!
//! ## For the planner process and the execution monitor
//!
//! 1. Build a [`pks::Domain`] from OAC strings: [`pks::ActionDef::parse`]`(name,
//!    params, precondition_text, effect_text)` and [`pks::Domain::add_action`]
//!    (or [`pks::parse_domain`] for a whole file). Update rules go in
//!    [`pks::Domain::rules`].
//! 2. Fill a [`pks::KnowledgeState`] from short-term memory:
//!    `set_fact(pred, args, true/false)`, `set_function(name, args, value)`,
//!    `add_kw`, `add_kv`, `add_exclusive`, `set_closed_world`, `add_constant`.
//! 3. Parse the goal ([`pks::substitute_placeholders`] for `$CUP`, then
//!    [`pks::parse_formula`]) and call [`pks::plan`] with a [`SearchConfig`]
//!    (or [`pks::plan_with_penalties`] with a [`pks::StepPenalty`] per ground
//!    step, e.g. a closure `|action, args| …`).
//! 4. Monitor: [`pks::replay`] returns the predicted state after every step;
//!    [`pks::check_preconditions`] tells whether a step's preconditions hold in
//!    an observed state (naming the first failing literal);
//!    [`pks::apply_step_to`] predicts one step; [`pks::KnowledgeState::holds`]
//!    evaluates any query.
//!
//! Internally both front ends compile to one lifted task (PKS knowledge becomes
//! plain atoms: `K(p)`, `K(!p)`, `Kw(p)`, function values), which is grounded by
//! relaxed reachability into bitset states.
//!
//! ```
//! use spoac_planner::pks::{ActionDef, Domain, KnowledgeState, parse_formula, plan};
//! use spoac_planner::{PlanOutcome, SearchConfig};
//!
//! let mut domain = Domain::new("doors");
//! domain.add_action(
//!     ActionDef::parse("open", &["d"], "K(isDoor(?d)) & !K(open(?d))", "add(Kf, open(?d))").unwrap(),
//! );
//! let mut state = KnowledgeState::new();
//! state.set_fact("isDoor", &["fridge"], true);
//! let goal = parse_formula("K(open(fridge))").unwrap();
//! match plan(&domain, &state, &goal, &SearchConfig::default()).unwrap() {
//!     PlanOutcome::Solved { plan, .. } => assert_eq!(plan.steps[0].to_string(), "open(fridge)"),
//!     other => panic!("{other:?}"),
//! }
//! ```
#![warn(missing_docs)]

mod ground;
mod hash;
mod ir;
pub mod monitor;
pub mod pddl;
pub mod pks;
mod plan;
mod search;
mod validate;

pub use ground::GroundError;
pub use plan::{Plan, PlanBranch, PlanOutcome, PlanParseError, PlanStep, SensedFact, parse_plan};
pub use search::{Limit, SearchConfig, SearchMode, SearchStats};
pub use validate::ValidationError;

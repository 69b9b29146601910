//! `spoac planner`: the planner and plan execution monitor role
//! ([`spoac_roles::planner`]).

use std::process::ExitCode;
use std::time::Duration;

use spoac_planner::SearchConfig;
use spoac_planner::monitor::Policy;
use spoac_roles::planner::{PlannerOptions, PlannerRole};

/// Arguments of `spoac planner`.
#[derive(Debug, clap::Args)]
pub struct PlannerArgs {
    #[command(flatten)]
    group: super::GroupArg,
    #[command(flatten)]
    clock: super::ClockArg,
    /// Scenario to load from long-term memory.
    #[arg(long, default_value = "make-drink")]
    scenario: String,
    /// Monitor policy: equal, subset-observed, subset-predicted, preconds-true,
    /// any-equal, any-unequal, always-equal, always-unequal.
    #[arg(long, default_value = "preconds-true")]
    policy: String,
    /// Greedy best-first search instead of optimal A*.
    #[arg(long)]
    satisficing: bool,
    /// Time limit of one planning run, seconds.
    #[arg(long, default_value_t = 10.0)]
    time_limit_s: f64,
    /// Seconds to wait for `spoac ltm` at start.
    #[arg(long, default_value_t = 10.0)]
    ltm_timeout_s: f64,
    /// Step costs: `episodes` (the default) prefers, among the shortest plans, the
    /// steps that have worked best in the LTM's episodic memory (when it keeps
    /// one: `spoac ltm --episodes`); `off` costs every step the same.
    #[arg(long, value_enum, default_value_t = StepCostsArg::Episodes)]
    step_costs: StepCostsArg,
    /// The LTM on this host is a replica (`spoac ltm --replica`, launch/offboard.toml):
    /// take goals only once the robot's `ltm/about` (brought by `spoac link`)
    /// says it serves the same library, waiting for it as long as it takes; stop
    /// when it names another.
    #[arg(long)]
    ltm_replica: bool,
    /// A background fact of the scenario the robot may not assume (repeatable),
    /// e.g. `objOpen(Fridge)`: someone may have left the fridge open, so a plan
    /// looks at the door first and branches on what it finds.
    #[arg(long = "unknown", value_name = "FACT")]
    unknown: Vec<String>,
}

/// `--step-costs`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum StepCostsArg {
    /// From the episodic memory.
    Episodes,
    /// Every step costs the same.
    Off,
}

/// Runs `spoac planner`.
pub fn run(args: PlannerArgs) -> anyhow::Result<ExitCode> {
    let policy = Policy::parse(&args.policy)?;
    let mut search = if args.satisficing { SearchConfig::satisficing() } else { SearchConfig::default() };
    search.time_limit = Some(Duration::from_secs_f64(args.time_limit_s));
    let options = PlannerOptions {
        scenario: args.scenario,
        policy,
        search,
        ltm_timeout: Duration::from_secs_f64(args.ltm_timeout_s),
        clock: args.clock.clock,
        step_costs: args.step_costs == StepCostsArg::Episodes,
        ltm_replica: args.ltm_replica,
        unknown: args.unknown,
    };
    spoac_roles::run::<PlannerRole>(&args.group.group, options)?;
    Ok(ExitCode::SUCCESS)
}

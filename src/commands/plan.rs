//! `spoac plan`: offline planning with the `spoac-planner` library.
//!
//! Prints the plan one step a line (PDDL form `(name arg …)` for PDDL input so
//! external validators read it; the thesis form `name(a, b)` for PKS input),
//! then `;` comment lines with length, cost and search statistics.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::Context;
use spoac_planner::pddl::{self, PddlTask};
use spoac_planner::pks;
use spoac_planner::{Plan, PlanOutcome, SearchConfig, SearchMode, SearchStats};

/// Exit code: a plan was found (and, with `--validate`, is valid).
pub const EXIT_SOLVED: u8 = 0;
/// Exit code: bad input (unreadable or malformed files, bad arguments).
pub const EXIT_BAD_INPUT: u8 = 2;
/// Exit code: the task is unsolvable.
pub const EXIT_UNSOLVABLE: u8 = 3;
/// Exit code: a time, node or memory limit stopped the search.
pub const EXIT_LIMIT: u8 = 4;
/// Exit code: `--validate` rejected the plan (a planner bug).
pub const EXIT_INVALID_PLAN: u8 = 5;

/// Arguments of `spoac plan`.
#[derive(Debug, clap::Args)]
#[command(after_help = "Exit codes: 0 plan found (and valid with --validate), 2 bad input, \
                        3 unsolvable, 4 time/node/memory limit reached, 5 plan rejected by --validate.\n\
                        Example: spoac plan --pks planner/fixtures/armar3/domain.pks \
                        planner/fixtures/armar3/task-cup1-applejuice.pks --optimal")]
pub struct PlanArgs {
    /// PDDL domain file (with --pks: a PKS domain file).
    pub domain: PathBuf,
    /// PDDL problem file (with --pks: a PKS task file).
    pub problem: PathBuf,
    /// Cost-optimal search (A* with LM-cut; h^max on tasks of at most 128
    /// operators) instead of greedy best-first with FF.
    #[arg(long)]
    pub optimal: bool,
    /// After the first (greedy) plan, improve it with weighted A* restarts
    /// (w = 5, 3, 2, 1) until the time limit, and print the best plan found.
    #[arg(long, conflicts_with = "optimal")]
    pub anytime: bool,
    /// Read a PKS domain and task file (format in `spoac_planner::pks`) instead of PDDL.
    #[arg(long)]
    pub pks: bool,
    /// Replay the plan with the built-in validator and report the result.
    #[arg(long)]
    pub validate: bool,
    /// Wall-clock limit in seconds (grounding plus search).
    #[arg(long, value_name = "SECONDS", default_value_t = 60.0)]
    pub time_limit: f64,
    /// Maximum number of stored states.
    #[arg(long, value_name = "N")]
    pub node_limit: Option<u64>,
    /// Approximate memory limit of the search in MiB.
    #[arg(long, value_name = "MB", default_value_t = 4096)]
    pub memory_limit_mb: u64,
}

/// Runs `spoac plan`.
pub fn run(args: PlanArgs) -> anyhow::Result<ExitCode> {
    if !(args.time_limit.is_finite() && args.time_limit > 0.0) {
        anyhow::bail!("--time-limit must be a positive number of seconds");
    }
    let config = SearchConfig {
        mode: match (args.optimal, args.anytime) {
            (true, _) => SearchMode::Optimal,
            (false, true) => SearchMode::Anytime,
            (false, false) => SearchMode::Satisficing,
        },
        time_limit: Some(Duration::from_secs_f64(args.time_limit)),
        node_limit: args.node_limit,
        memory_limit_bytes: Some(args.memory_limit_mb.saturating_mul(1 << 20)),
    };
    let started = Instant::now();
    if args.pks { run_pks(&args, &config, started) } else { run_pddl(&args, &config, started) }
}

fn read(path: &PathBuf) -> anyhow::Result<String> {
    std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))
}

fn run_pddl(args: &PlanArgs, config: &SearchConfig, started: Instant) -> anyhow::Result<ExitCode> {
    let task = PddlTask::from_files(&args.domain, &args.problem)?;
    let outcome = pddl::plan(&task, config).context("grounding failed")?;
    let validation = match (&outcome, args.validate) {
        (PlanOutcome::Solved { plan, .. }, true) => Some(
            pddl::validate(&task, &plan.steps).map(|cost| format!("valid, cost {cost}")).map_err(|e| e.to_string()),
        ),
        _ => None,
    };
    Ok(report(&outcome, validation, started, |plan| {
        plan.steps.iter().map(|s| s.to_pddl()).collect::<Vec<_>>().join("\n")
    }))
}

fn run_pks(args: &PlanArgs, config: &SearchConfig, started: Instant) -> anyhow::Result<ExitCode> {
    let domain = pks::parse_domain(&read(&args.domain)?).with_context(|| format!("{}", args.domain.display()))?;
    let task = pks::parse_task(&read(&args.problem)?).with_context(|| format!("{}", args.problem.display()))?;
    let outcome = pks::plan(&domain, &task.state, &task.goal, config)?;
    let validation = match (&outcome, args.validate) {
        (PlanOutcome::Solved { plan, .. }, true) => Some(
            pks::replay(&domain, &task.state, &task.goal, plan)
                .map(|_| "valid (every branch reaches the goal)".to_string())
                .map_err(|e| e.to_string()),
        ),
        _ => None,
    };
    Ok(report(&outcome, validation, started, |plan| plan.to_string().trim_end().to_string()))
}

fn stats_lines(stats: &SearchStats, started: Instant) -> String {
    format!(
        "; atoms = {}, operators = {}\n; expanded = {}, generated = {}, evaluated = {}\n\
         ; grounding time = {:.3} s, search time = {:.3} s, total time = {:.3} s, search memory = {:.1} MiB",
        stats.atoms,
        stats.operators,
        stats.expanded,
        stats.generated,
        stats.evaluated,
        stats.grounding_time.as_secs_f64(),
        stats.search_time.as_secs_f64(),
        started.elapsed().as_secs_f64(),
        stats.memory_bytes as f64 / (1 << 20) as f64,
    )
}

fn report(
    outcome: &PlanOutcome,
    validation: Option<Result<String, String>>,
    started: Instant,
    print_plan: impl Fn(&Plan) -> String,
) -> ExitCode {
    let mut out = String::new();
    let mut line = |text: &str| {
        out.push_str(text);
        out.push('\n');
    };
    let code = match outcome {
        PlanOutcome::Solved { plan, cost, stats } => {
            let text = print_plan(plan);
            if !text.is_empty() {
                line(&text);
            }
            line(&format!(
                "; branches = {}, leaves = {}, longest = {}, shortest = {}, steps = {}",
                plan.branches(),
                plan.leaves(),
                plan.depth(),
                plan.shortest(),
                plan.total_steps()
            ));
            line(&format!("; cost = {cost}"));
            if !stats.plan_costs.is_empty() {
                let costs: Vec<String> = stats.plan_costs.iter().map(ToString::to_string).collect();
                let last = if stats.proved_best { "the last proved optimal" } else { "stopped by the limits" };
                line(&format!("; anytime: plans of cost {} ({last})", costs.join(", ")));
            }
            line(&stats_lines(stats, started));
            match validation {
                Some(Ok(msg)) => {
                    line(&format!("; validation: {msg}"));
                    ExitCode::from(EXIT_SOLVED)
                }
                Some(Err(msg)) => {
                    line(&format!("; validation: INVALID: {msg}"));
                    eprintln!("spoac: the plan is invalid: {msg}");
                    ExitCode::from(EXIT_INVALID_PLAN)
                }
                None => ExitCode::from(EXIT_SOLVED),
            }
        }
        PlanOutcome::Unsolvable { stats } => {
            line("; unsolvable");
            line(&stats_lines(stats, started));
            ExitCode::from(EXIT_UNSOLVABLE)
        }
        PlanOutcome::LimitReached { limit, stats } => {
            line(&format!("; {limit} reached"));
            line(&stats_lines(stats, started));
            ExitCode::from(EXIT_LIMIT)
        }
        other => {
            line(&format!("; {other:?}"));
            ExitCode::from(EXIT_BAD_INPUT)
        }
    };
    write_stdout(&out);
    code
}

/// Writes the report; a reader that has gone (`spoac plan … | head -1`) is not
/// an error: the exit code still says what the planner found.
fn write_stdout(text: &str) {
    use std::io::Write;
    let mut stdout = std::io::stdout().lock();
    match stdout.write_all(text.as_bytes()).and_then(|()| stdout.flush()) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => {}
        Err(e) => eprintln!("spoac: cannot write the plan to stdout: {e}"),
    }
}

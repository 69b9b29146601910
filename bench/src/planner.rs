//! Planner timing, repeated for percentiles: the make-drink tasks of thesis
//! section 5.4 (`planner/fixtures/armar3/`) in optimal mode against satisficing
//! search on the same task in the same run, and a few instances of the shared IPC
//! set. Parsing is excluded; compiling, grounding and search are included.
//! Optionally (`fd`), the Fast Downward comparison of `scripts/planner-vs-fd.py`
//! runs as well and its summary goes into the report (it needs a Python venv and
//! a release build, so it is never the default).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use spoac_planner::pddl::{self, PddlTask};
use spoac_planner::pks;
use spoac_planner::{PlanOutcome, SearchConfig, SearchMode};

use crate::BenchError;
use crate::stats::Latency;

/// The make-drink tasks and their optimal plan lengths.
pub const MAKE_DRINK_TASKS: [(&str, usize); 4] = [
    ("task-cup1-applejuice.pks", 11),
    ("task-holding-cup1.pks", 9),
    ("task-stacked-cups.pks", 6),
    ("task-combined.pks", 14),
];

/// IPC instances timed in process: (domain folder, problem, mode).
pub const IPC_INSTANCES: [(&str, &str, SearchMode); 6] = [
    ("gripper", "prob01.pddl", SearchMode::Optimal),
    ("blocks", "probBLOCKS-6-0.pddl", SearchMode::Optimal),
    ("logistics00", "probLOGISTICS-6-0.pddl", SearchMode::Satisficing),
    ("depot", "p03.pddl", SearchMode::Satisficing),
    ("elevators-sat08-strips", "p05.pddl", SearchMode::Satisficing),
    ("satellite", "p05-pfile5.pddl", SearchMode::Satisficing),
];

/// The fixtures shipped with the planner crate.
pub fn default_fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../planner/fixtures/armar3")
}

/// `shared/benchmarks/pddl` beside the repository (as CI lays it out); `None`
/// when it is not there.
pub fn default_ipc_dir() -> Option<PathBuf> {
    let beside = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/benchmarks/pddl");
    beside.is_dir().then_some(beside)
}

/// The opt-in Fast Downward comparison.
#[derive(Debug, Clone)]
pub struct FdConfig {
    /// `scripts/planner-vs-fd.py`.
    pub script: PathBuf,
    /// Seconds per instance.
    pub time_limit_s: f64,
    /// Comma-separated domain folders (empty = all).
    pub domains: String,
}

/// What to run.
#[derive(Debug, Clone)]
pub struct PlannerConfig {
    /// Folder with `domain.pks` and the task files.
    pub fixtures: PathBuf,
    /// The IPC set, if available.
    pub ipc_dir: Option<PathBuf>,
    /// Runs per make-drink task and mode.
    pub runs: usize,
    /// Runs per IPC instance.
    pub ipc_runs: usize,
    /// The Fast Downward comparison, when asked for.
    pub fd: Option<FdConfig>,
}

/// One task in one mode.
#[derive(Debug, Clone)]
pub struct TaskTiming {
    /// Task name.
    pub task: String,
    /// Optimal or satisficing.
    pub mode: SearchMode,
    /// Steps of the plan found.
    pub plan_length: usize,
    /// Time per run (compile + ground + search).
    pub latency: Latency,
}

/// The Fast Downward comparison's outcome.
#[derive(Debug, Clone)]
pub struct FdResult {
    /// The command run.
    pub command: String,
    /// Whether it exited successfully.
    pub success: bool,
    /// Its summary table (everything after the per-instance lines).
    pub summary: String,
}

/// A planner run.
#[derive(Debug, Clone)]
pub struct PlannerResults {
    /// (optimal, satisficing) per make-drink task.
    pub make_drink: Vec<(TaskTiming, TaskTiming)>,
    /// IPC instances.
    pub ipc: Vec<TaskTiming>,
    /// Why IPC instances are missing, if they are.
    pub ipc_note: Option<String>,
    /// The Fast Downward comparison.
    pub fd: Option<FdResult>,
    /// Runs per make-drink task and mode.
    pub runs: usize,
}

fn failed(what: String, message: String) -> BenchError {
    BenchError::Failed { what, message }
}

/// Plans once untimed (there must be a plan; it warms caches), then `runs` times
/// timed: the plan's length and the times. Errors say they were `what`.
fn time_runs<E: std::fmt::Display>(
    what: &str,
    runs: usize,
    mut plan: impl FnMut() -> Result<PlanOutcome, E>,
) -> Result<(usize, Latency), BenchError> {
    let mut plan = || plan().map_err(|e| failed(what.to_owned(), e.to_string()));
    let outcome = plan()?;
    let length = outcome
        .plan()
        .map(|p| p.steps.len())
        .ok_or_else(|| failed(what.to_owned(), format!("no plan: {outcome:?}")))?;
    let mut latency = Latency::new();
    for _ in 0..runs {
        let start = Instant::now();
        let outcome = plan()?;
        latency.record(start.elapsed().as_nanos() as u64);
        std::hint::black_box(outcome);
    }
    Ok((length, latency))
}

/// Runs the planner benchmark.
pub fn run(config: &PlannerConfig) -> Result<PlannerResults, BenchError> {
    let read = |name: &str| {
        let path = config.fixtures.join(name);
        std::fs::read_to_string(&path)
            .map_err(|source| BenchError::Io { what: format!("reading {}", path.display()), source })
    };
    let domain = pks::parse_domain(&read("domain.pks")?)
        .map_err(|e| failed(format!("{}", config.fixtures.join("domain.pks").display()), e.to_string()))?;
    let mut make_drink = Vec::new();
    for (file, optimal_length) in MAKE_DRINK_TASKS {
        let task = pks::parse_task(&read(file)?)
            .map_err(|e| failed(format!("{}", config.fixtures.join(file).display()), e.to_string()))?;
        let name = file.trim_end_matches(".pks").to_owned();
        let timing = |mode: SearchMode| -> Result<TaskTiming, BenchError> {
            let search = SearchConfig { mode, ..SearchConfig::default() };
            let (plan_length, latency) = time_runs(&format!("planning {name} ({mode:?})"), config.runs, || {
                pks::plan(&domain, &task.state, &task.goal, &search)
            })?;
            Ok(TaskTiming { task: name.clone(), mode, plan_length, latency })
        };
        let optimal = timing(SearchMode::Optimal)?;
        if optimal.plan_length != optimal_length {
            return Err(failed(
                format!("planning {name}"),
                format!("optimal plan has {} steps, expected {optimal_length}", optimal.plan_length),
            ));
        }
        let satisficing = timing(SearchMode::Satisficing)?;
        make_drink.push((optimal, satisficing));
    }
    let mut ipc = Vec::new();
    let mut ipc_note = None;
    match &config.ipc_dir {
        None => ipc_note = Some("IPC set not found (shared/benchmarks/pddl beside the repository)".to_owned()),
        Some(root) => {
            for (dom, prob, mode) in IPC_INSTANCES {
                let (domain_file, problem_file) = (root.join(dom).join("domain.pddl"), root.join(dom).join(prob));
                if !problem_file.exists() {
                    ipc_note = Some(format!("{} is missing", problem_file.display()));
                    continue;
                }
                let task = PddlTask::from_files(&domain_file, &problem_file)
                    .map_err(|e| failed(format!("parsing {}", problem_file.display()), e.to_string()))?;
                let search = SearchConfig { mode, ..SearchConfig::default() };
                let (plan_length, latency) =
                    time_runs(&format!("planning {dom}/{prob}"), config.ipc_runs, || pddl::plan(&task, &search))?;
                ipc.push(TaskTiming {
                    task: format!("{dom}/{}", prob.trim_end_matches(".pddl")),
                    mode,
                    plan_length,
                    latency,
                });
            }
        }
    }
    let fd = match &config.fd {
        None => None,
        Some(fd) => Some(run_fd(fd, config.ipc_dir.as_deref())?),
    };
    Ok(PlannerResults { make_drink, ipc, ipc_note, fd, runs: config.runs })
}

fn run_fd(fd: &FdConfig, ipc_dir: Option<&Path>) -> Result<FdResult, BenchError> {
    let mut command = Command::new("python3");
    command.arg(&fd.script).args(["--skip-build", "--time-limit", &fd.time_limit_s.to_string()]);
    if !fd.domains.is_empty() {
        command.args(["--domains", &fd.domains]);
    }
    if let Some(dir) = ipc_dir {
        command.arg("--bench-dir").arg(dir);
    }
    let shown = format!("{command:?}");
    let output = command.output().map_err(|source| BenchError::Io { what: format!("running {shown}"), source })?;
    let stdout = String::from_utf8_lossy(&output.stdout);
    // The per-instance lines come first, the summary after the first empty line.
    let summary = stdout.split_once("\n\n").map_or(stdout.as_ref(), |(_, rest)| rest).trim().to_owned();
    let summary = if output.status.success() {
        summary
    } else {
        format!("{summary}\n{}", String::from_utf8_lossy(&output.stderr).trim())
    };
    Ok(FdResult { command: shown, success: output.status.success(), summary })
}

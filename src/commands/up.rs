//! `spoac up [FILE]`: starts a process group from a launch file (default: the
//! shipped `launch/default.toml`) and supervises it — in the foreground until
//! Ctrl-C or `spoac down`, or in the background with `--detach`.
//!
//! Nothing starts unless the whole launch file is valid, including each process's
//! arguments as its role's command line parses them. Exit 0 after a clean stop,
//! 1 when the group did not start or left stale shared memory, 2 on a bad file.

use std::io::Write as _;
use std::os::unix::process::CommandExt as _;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context as _, bail};
use clap::Parser as _;
use serde_json::json;

use spoac_group::{
    GroupStatus, LaunchError, LaunchErrors, LaunchSpec, RunDir, StopMethod, StopReport, Supervisor, SupervisorOptions,
    log_tail,
};

/// The stop report a supervisor leaves for `spoac down` (beside the state file).
pub const LAST_STOP_FILE: &str = "last-stop.json";

/// Arguments of `spoac up`.
#[derive(Debug, clap::Args)]
pub struct UpArgs {
    /// Launch file (default: the shipped launch/default.toml).
    pub file: Option<PathBuf>,
    /// Run the group under this name instead of the launch file's `[group] name`.
    #[arg(long, env = "SPOAC_GROUP")]
    pub group: Option<String>,
    /// Start the group and return; the supervisor stays in the background.
    #[arg(long)]
    pub detach: bool,
    /// (internal) Be the detached supervisor that `--detach` starts.
    #[arg(long, hide = true)]
    pub supervise: bool,
}

/// Loads, checks and names the group of a launch file: every problem, or the spec.
pub fn prepare(file: Option<&Path>, group: Option<&str>) -> Result<LaunchSpec, LaunchErrors> {
    let spec = match file {
        Some(path) => LaunchSpec::load(path)?,
        None => LaunchSpec::shipped_default(),
    };
    let mut errors = check_processes(&spec);
    let spec = match group {
        Some(group) => match spec.clone().with_group(group) {
            Ok(spec) => spec,
            Err(e) => {
                errors.push(LaunchError {
                    file: PathBuf::from("--group"),
                    pos: Default::default(),
                    key: "group".into(),
                    message: e.to_string(),
                });
                spec
            }
        },
        None => spec,
    };
    errors.sort_by_key(|e| (e.pos.line, e.pos.col));
    if errors.is_empty() { Ok(spec) } else { Err(LaunchErrors(errors)) }
}

/// What only the rest of `spoac` knows: each process's command line as its role
/// parses it (clap), and whether the LTM library has the scenario.
fn check_processes(spec: &LaunchSpec) -> Vec<LaunchError> {
    let mut errors = Vec::new();
    for (index, process) in spec.processes.iter().enumerate() {
        let argv =
            std::iter::once("spoac".to_owned()).chain(process.command_args(&spec.group, &spec.scenario, spec.clock));
        if let Err(error) = crate::cli::Cli::try_parse_from(argv) {
            let rendered = error.render().to_string();
            let first = rendered.lines().next().unwrap_or("").trim_start_matches("error: ").to_owned();
            errors.push(LaunchError {
                file: spec.origin.clone(),
                pos: process.args_pos,
                key: format!("process[{}].args", index + 1),
                message: format!("spoac {} does not accept these arguments: {first}", process.role),
            });
        }
    }
    // The LTM serves the default library unless it is told otherwise.
    let ltm_library = spec.processes.iter().any(|p| p.args.iter().any(|a| a.starts_with("--library")));
    if !ltm_library {
        let dir = spoac_memory::default_library_dir();
        if let Ok(loaded) = spoac_memory::Library::load(&dir)
            && loaded.library.scenario(&spec.scenario).is_none()
        {
            let known: Vec<String> = loaded.library.scenario_names().map(|s| s.to_string()).collect();
            errors.push(LaunchError {
                file: spec.origin.clone(),
                pos: spec.scenario_pos,
                key: "group.scenario".into(),
                message: format!(
                    "scenario {:?} is not in the library {} (it has {})",
                    spec.scenario,
                    dir.display(),
                    known.join(", ")
                ),
            });
        }
    }
    errors
}

/// Runs `spoac up`.
pub fn run(args: UpArgs) -> anyhow::Result<ExitCode> {
    let spec = match prepare(args.file.as_deref(), args.group.as_deref()) {
        Ok(spec) => spec,
        Err(errors) => {
            eprintln!("{errors}");
            eprintln!("spoac up: nothing started: the launch file has {} problem(s)", errors.0.len());
            return Ok(ExitCode::from(2));
        }
    };
    if args.detach && !args.supervise {
        return detach(&spec, args.file.as_deref());
    }
    spoac_ipc_schema::shutdown::install().context("installing the SIGINT/SIGTERM handlers")?;
    let mut options = SupervisorOptions::for_group(&spec.group)?;
    options.launch_file = args.file.as_ref().map(|f| std::fs::canonicalize(f).unwrap_or_else(|_| f.clone()));
    let run_dir = options.run_dir.clone();
    let _ = std::fs::remove_file(run_dir.root.join(LAST_STOP_FILE));
    let group = spec.group.clone();
    let supervisor = match Supervisor::start(spec, options) {
        Ok(supervisor) => supervisor,
        Err(error) => {
            eprintln!("spoac up: group {group} did not start: {error}");
            return Ok(ExitCode::from(1));
        }
    };
    let status = supervisor.status();
    println!("group {group} up (supervisor pid {}, run directory {})", status.supervisor_pid, run_dir.root.display());
    print_processes(&status);
    println!("ready: `spoac goal --group {group} …` gives it a task; `spoac down --group {group}` stops it");
    let _ = std::io::stdout().flush();
    let mut shown = status.events.back().map_or(0, |e| e.unix_ms);
    while !spoac_ipc_schema::shutdown::requested() {
        std::thread::sleep(Duration::from_millis(100));
        let status = supervisor.status();
        for event in status.events.iter().filter(|e| e.unix_ms > shown) {
            println!("[supervisor] {}: {}", event.process, event.detail);
        }
        shown = status.events.back().map_or(shown, |e| e.unix_ms.max(shown));
        let _ = std::io::stdout().flush();
    }
    println!("stopping group {group} …");
    let report = supervisor.stop();
    print_stop_report(&report);
    let record = stop_report_json(&group, &report);
    let _ = std::fs::write(run_dir.root.join(LAST_STOP_FILE), format!("{record:#}\n"));
    Ok(if report.stale.is_empty() { ExitCode::SUCCESS } else { ExitCode::from(1) })
}

/// `--detach`: start this binary again as the group's supervisor in a new session,
/// wait until it has started every process (or failed), and return.
fn detach(spec: &LaunchSpec, file: Option<&Path>) -> anyhow::Result<ExitCode> {
    let run_dir = RunDir::for_group(&spec.group);
    if run_dir.supervisor_alive() {
        let pid = run_dir.read_state().ok().flatten().map_or(0, |s| s.supervisor_pid);
        bail!(
            "group {} is already up (supervisor pid {pid}); `spoac down --group {}` stops it",
            spec.group,
            spec.group
        );
    }
    run_dir.create().with_context(|| format!("create {}", run_dir.root.display()))?;
    let _ = std::fs::remove_file(run_dir.state_path());
    let log = std::fs::File::create(run_dir.supervisor_log())
        .with_context(|| format!("create {}", run_dir.supervisor_log().display()))?;
    let exe = std::env::current_exe().context("locate the spoac binary")?;
    let mut command = Command::new(exe);
    command.arg("up");
    if let Some(file) = file {
        command.arg(std::fs::canonicalize(file).unwrap_or_else(|_| file.to_owned()));
    }
    command
        .args(["--group", &spec.group, "--supervise"])
        .stdin(Stdio::null())
        .stdout(Stdio::from(log.try_clone()?))
        .stderr(Stdio::from(log));
    // SAFETY: setsid is async-signal-safe; it makes the supervisor a session leader
    // without a terminal, so closing the terminal does not stop the group.
    unsafe {
        command.pre_exec(|| {
            if libc::setsid() < 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
    let mut child = command.spawn().context("start the detached supervisor")?;
    let limit: Duration = spec.processes.iter().map(|p| p.ready_timeout).sum::<Duration>() + Duration::from_secs(30);
    let deadline = Instant::now() + limit;
    loop {
        if let Some(status) = child.try_wait()? {
            eprintln!("spoac up: the supervisor of group {} exited ({status}):", spec.group);
            eprintln!("{}", log_tail(&run_dir.supervisor_log(), 40));
            return Ok(ExitCode::from(1));
        }
        if let Ok(Some(state)) = run_dir.read_state()
            && state.phase == spoac_group::GroupPhase::Running
            && state.supervisor_pid == child.id()
        {
            println!(
                "group {} up in the background (supervisor pid {}, run directory {})",
                spec.group,
                child.id(),
                run_dir.root.display()
            );
            print_processes(&state);
            println!("`spoac status --group {0}`, `spoac logs --group {0}`, `spoac down --group {0}`", spec.group);
            return Ok(ExitCode::SUCCESS);
        }
        if Instant::now() >= deadline {
            let _ = child.kill();
            bail!("the supervisor of group {} did not report the group up within {limit:?}", spec.group);
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// The process table of a status (text).
pub fn print_processes(status: &GroupStatus) {
    println!("  {:<12} {:<10} {:>8}  {:<9} {:>8}  LAST EXIT", "PROCESS", "ROLE", "PID", "STATE", "RESTARTS");
    for p in &status.processes {
        println!(
            "  {:<12} {:<10} {:>8}  {:<9} {:>8}  {}",
            p.name,
            p.role.as_str(),
            p.pid.map_or("-".to_owned(), |pid| pid.to_string()),
            p.state.as_str(),
            p.restarts,
            p.last_exit.map_or("-".to_owned(), |e| e.to_string())
        );
    }
}

fn print_stop_report(report: &StopReport) {
    for p in &report.processes {
        let how = match p.method {
            StopMethod::NotRunning => "was not running".to_owned(),
            StopMethod::Request => format!("stopped on request in {:.2} s", p.took.as_secs_f64()),
            StopMethod::Terminate => format!("needed SIGTERM ({:.2} s)", p.took.as_secs_f64()),
            StopMethod::Kill => format!("needed SIGKILL ({:.2} s)", p.took.as_secs_f64()),
        };
        println!("  {:<12} {how}{}", p.name, p.exit.map(|e| format!(", {e}")).unwrap_or_default());
    }
    if report.stale.is_empty() {
        println!("no iceoryx2 resources of the group left in /dev/shm or /tmp/iceoryx2");
    } else {
        println!("{} stale iceoryx2 resource(s) of the group remain:", report.stale.len());
        for resource in &report.stale {
            println!("  {} ({})", resource.path.display(), resource.kind);
        }
    }
}

/// The stop report as JSON (written for `spoac down`).
pub fn stop_report_json(group: &str, report: &StopReport) -> serde_json::Value {
    json!({
        "group": group,
        "processes": report.processes.iter().map(|p| json!({
            "name": p.name,
            "method": p.method,
            "exit": p.exit.map(|e| e.to_string()),
            "took_s": p.took.as_secs_f64(),
        })).collect::<Vec<_>>(),
        "cleaned_nodes": report.cleaned_nodes,
        "stale": report.stale.iter().map(|r| json!({ "path": r.path, "kind": r.kind })).collect::<Vec<_>>(),
    })
}

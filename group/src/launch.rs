//! Launch files: the TOML description of a process group, parsed into a
//! [`LaunchSpec`] and checked completely before anything is started.
//!
//! ```toml
//! [group]
//! name = "default"            # the group prefix of every service (spoac/<name>/…)
//! scenario = "make-drink"     # given to the roles that take --scenario
//! clock = "wall"              # wall | virtual: given as --clock to sim, executive, planner
//! stop_grace_s = 3.0          # stop request (SIGINT) → SIGTERM
//! term_grace_s = 2.0          # SIGTERM → SIGKILL
//!
//! [defaults]                  # restart policy of every process unless it says otherwise
//! restart = "on-failure"      # never | on-failure | always
//! max_restarts = 5            # … within restart_window_s, then the supervisor gives up
//! restart_window_s = 60.0
//! backoff_s = 0.5             # first delay; doubles with each restart in the window
//! backoff_max_s = 8.0
//! ready_timeout_s = 30.0
//!
//! [[process]]
//! name = "ltm"                # unique; names the log file and `spoac logs ltm`
//! role = "ltm"                # ltm | sim | executive | planner
//! args = []                   # extra arguments of `spoac <role>`
//! ready = "ltm ready"         # a stdout line that says the process serves: the
//!                             # role's ready line when it is `<role> ready`, else
//!                             # any line containing the text
//! ```
//!
//! Processes start in file order, each once the one before is ready, and stop in
//! reverse order. Every problem is reported at once, each as
//! `file:line:col: key: message`; a file with any problem yields no spec.

use std::fmt;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::time::Duration;

use spoac_ipc_schema::{ClockKind, Role};
use toml::Spanned;
use toml::de::{DeTable, DeValue};

/// Most processes one launch file may name.
pub const MAX_PROCESSES: usize = 16;
/// Most extra arguments of one process.
pub const MAX_ARGS: usize = 64;
/// Longest process name (it names a log file).
pub const PROCESS_NAME_CAPACITY: usize = 32;
/// Largest launch file read.
pub const LAUNCH_FILE_MAX_BYTES: u64 = 1 << 20;
/// Highest `max_restarts` accepted.
pub const MAX_RESTARTS_LIMIT: u32 = 10_000;
/// Longest duration accepted for any `*_s` key (one day).
pub const MAX_DURATION_S: f64 = 86_400.0;

/// The launch file shipped with SPOAC: the make-drink kitchen with its four roles.
pub const SHIPPED_DEFAULT: &str = include_str!("../../launch/default.toml");
/// Where [`SHIPPED_DEFAULT`] lives in the source tree (for messages and `spoac validate`).
pub const SHIPPED_DEFAULT_PATH: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../launch/default.toml");

/// The roles a launch file may start (`spoac <role> --group G …`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GroupRole {
    /// Long-term memory.
    Ltm,
    /// The simulated kitchen.
    Sim,
    /// The Central Executive Agent.
    Executive,
    /// The planner and plan execution monitor.
    Planner,
    /// The recorder (`spoac record`): every service into an MCAP file.
    Record,
    /// The link to the group's other host (`spoac link`).
    Link,
}

impl GroupRole {
    /// Every role, in the order a group usually starts them (a recorder first, so
    /// that it sees the group from its first message).
    pub const ALL: [GroupRole; 6] =
        [GroupRole::Record, GroupRole::Ltm, GroupRole::Sim, GroupRole::Executive, GroupRole::Planner, GroupRole::Link];
    /// The four roles of a robot's group, without which it does no task.
    pub const ROBOT: [GroupRole; 4] = [GroupRole::Ltm, GroupRole::Sim, GroupRole::Executive, GroupRole::Planner];

    /// The subcommand name (`executive`).
    pub const fn as_str(self) -> &'static str {
        match self {
            GroupRole::Ltm => Role::Ltm.as_str(),
            GroupRole::Sim => Role::Sim.as_str(),
            GroupRole::Executive => Role::Executive.as_str(),
            GroupRole::Planner => Role::Planner.as_str(),
            GroupRole::Record => Role::Recorder.as_str(),
            GroupRole::Link => Role::Link.as_str(),
        }
    }

    /// The role named `name`, if any.
    pub fn parse(name: &str) -> Option<GroupRole> {
        GroupRole::ALL.into_iter().find(|r| r.as_str() == name)
    }

    /// Whether `spoac <role>` takes `--scenario` (the launch file's scenario goes there).
    pub const fn takes_scenario(self) -> bool {
        matches!(self, GroupRole::Executive | GroupRole::Planner)
    }

    /// Whether `spoac <role>` keeps time and takes `--clock` (the launch file's clock goes there).
    pub const fn takes_clock(self) -> bool {
        matches!(self, GroupRole::Sim | GroupRole::Executive | GroupRole::Planner | GroupRole::Record)
    }
}

impl fmt::Display for GroupRole {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// When the supervisor restarts a process that exited.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RestartPolicy {
    /// Never: an exit is final.
    Never,
    /// After a non-zero exit code or a death by signal.
    OnFailure,
    /// After any exit, also a clean one.
    Always,
}

impl RestartPolicy {
    /// The launch-file spelling.
    pub const fn as_str(self) -> &'static str {
        match self {
            RestartPolicy::Never => "never",
            RestartPolicy::OnFailure => "on-failure",
            RestartPolicy::Always => "always",
        }
    }

    fn parse(text: &str) -> Option<RestartPolicy> {
        [RestartPolicy::Never, RestartPolicy::OnFailure, RestartPolicy::Always].into_iter().find(|p| p.as_str() == text)
    }
}

/// How one process is restarted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RestartSpec {
    /// When.
    pub policy: RestartPolicy,
    /// Restarts allowed within [`window`](Self::window); one more and the supervisor gives up.
    pub max_restarts: u32,
    /// The sliding window restarts are counted in.
    pub window: Duration,
    /// Delay before the first restart in the window; it doubles with each further one.
    pub backoff: Duration,
    /// Longest delay.
    pub backoff_max: Duration,
}

impl RestartSpec {
    /// The delay before a restart when `restarts_in_window` restarts already happened
    /// within the window: `backoff · 2^restarts_in_window`, at most `backoff_max`.
    pub fn delay(&self, restarts_in_window: u32) -> Duration {
        let factor = 2u32.saturating_pow(restarts_in_window.min(30));
        self.backoff.saturating_mul(factor).min(self.backoff_max)
    }

    /// Whether an exit with `success` is restarted under this policy.
    pub fn restarts_after(&self, success: bool) -> bool {
        match self.policy {
            RestartPolicy::Never => false,
            RestartPolicy::OnFailure => !success,
            RestartPolicy::Always => true,
        }
    }
}

impl Default for RestartSpec {
    fn default() -> Self {
        RestartSpec {
            policy: RestartPolicy::OnFailure,
            max_restarts: 5,
            window: Duration::from_secs(60),
            backoff: Duration::from_millis(500),
            backoff_max: Duration::from_secs(8),
        }
    }
}

/// A place in a launch file (1-based line and column).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SourcePos {
    /// Line, from 1.
    pub line: usize,
    /// Column in characters, from 1.
    pub col: usize,
}

/// One process of a group.
#[derive(Debug, Clone, PartialEq)]
pub struct ProcessSpec {
    /// Unique name in the group (log file, `spoac logs NAME`, fault injection).
    pub name: String,
    /// Which `spoac` subcommand runs it.
    pub role: GroupRole,
    /// Extra arguments after `spoac <role> --group G [--scenario S]`.
    pub args: Vec<String>,
    /// A stdout line containing this text says the process is ready; `None` = ready once spawned.
    pub ready: Option<String>,
    /// How long the process may take to say it is ready.
    pub ready_timeout: Duration,
    /// Restart policy.
    pub restart: RestartSpec,
    /// Where `args` is written (for errors about them found later, e.g. by clap).
    pub args_pos: SourcePos,
}

impl ProcessSpec {
    /// The arguments after the binary: `<role> --group G [--scenario S] [--clock C] args…`.
    pub fn command_args(&self, group: &str, scenario: &str, clock: ClockKind) -> Vec<String> {
        let mut argv = vec![self.role.as_str().to_owned(), "--group".to_owned(), group.to_owned()];
        if self.role.takes_scenario() {
            argv.extend(["--scenario".to_owned(), scenario.to_owned()]);
        }
        if self.role.takes_clock() {
            argv.extend(["--clock".to_owned(), clock.to_string()]);
        }
        argv.extend(self.args.iter().cloned());
        argv
    }
}

/// A whole group, as a launch file describes it.
#[derive(Debug, Clone, PartialEq)]
pub struct LaunchSpec {
    /// The file it came from (`<shipped default>` for [`SHIPPED_DEFAULT`]).
    pub origin: PathBuf,
    /// Process group.
    pub group: String,
    /// Scenario given to executive and planner.
    pub scenario: String,
    /// Where the scenario is named (for errors found later, e.g. not in the library).
    pub scenario_pos: SourcePos,
    /// The group's clock: every role that keeps time gets it.
    pub clock: ClockKind,
    /// Wait after the stop request (SIGINT) before SIGTERM.
    pub stop_grace: Duration,
    /// Wait after SIGTERM before SIGKILL.
    pub term_grace: Duration,
    /// The processes, in start order.
    pub processes: Vec<ProcessSpec>,
}

impl LaunchSpec {
    /// Parses and checks `source`; `origin` names the file in error messages.
    pub fn parse(source: &str, origin: &Path) -> Result<LaunchSpec, LaunchErrors> {
        let mut checker = Checker { source, origin, errors: Vec::new() };
        let spec = checker.document();
        if checker.errors.is_empty() {
            spec.ok_or_else(|| LaunchErrors(Vec::new()))
        } else {
            let mut errors = checker.errors;
            errors.sort_by_key(|e| (e.pos.line, e.pos.col));
            Err(LaunchErrors(errors))
        }
    }

    /// Reads and parses the launch file at `path`.
    pub fn load(path: &Path) -> Result<LaunchSpec, LaunchErrors> {
        let whole_file = |message: String| {
            LaunchErrors(vec![LaunchError {
                file: path.to_owned(),
                pos: SourcePos { line: 1, col: 1 },
                key: String::new(),
                message,
            }])
        };
        let size = std::fs::metadata(path).map_err(|e| whole_file(format!("cannot read the launch file: {e}")))?.len();
        if size > LAUNCH_FILE_MAX_BYTES {
            return Err(whole_file(format!(
                "the file has {size} bytes; a launch file has at most {LAUNCH_FILE_MAX_BYTES}"
            )));
        }
        let source =
            std::fs::read_to_string(path).map_err(|e| whole_file(format!("cannot read the launch file: {e}")))?;
        LaunchSpec::parse(&source, path)
    }

    /// The shipped default group ([`SHIPPED_DEFAULT`]).
    pub fn shipped_default() -> LaunchSpec {
        LaunchSpec::parse(SHIPPED_DEFAULT, Path::new(SHIPPED_DEFAULT_PATH))
            .expect("the shipped launch file is checked by a unit test")
    }

    /// The process named `name`.
    pub fn process(&self, name: &str) -> Option<&ProcessSpec> {
        self.processes.iter().find(|p| p.name == name)
    }

    /// The same group under another name (tests and soak runs use unique groups).
    pub fn with_group(mut self, group: &str) -> Result<LaunchSpec, spoac_ipc_schema::TransportError> {
        spoac_ipc_schema::validate_group(group)?;
        self.group = group.to_owned();
        Ok(self)
    }
}

/// One problem in a launch file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LaunchError {
    /// The file.
    pub file: PathBuf,
    /// Where.
    pub pos: SourcePos,
    /// The key concerned, dotted (`process[2].restart`); empty for syntax errors.
    pub key: String,
    /// What is wrong and what was expected.
    pub message: String,
}

impl fmt::Display for LaunchError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}:{}: ", self.file.display(), self.pos.line, self.pos.col)?;
        if !self.key.is_empty() {
            write!(f, "{}: ", self.key)?;
        }
        f.write_str(&self.message)
    }
}

/// Every problem found in a launch file, in file order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LaunchErrors(pub Vec<LaunchError>);

impl fmt::Display for LaunchErrors {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, error) in self.0.iter().enumerate() {
            if i > 0 {
                writeln!(f)?;
            }
            write!(f, "{error}")?;
        }
        Ok(())
    }
}

impl std::error::Error for LaunchErrors {}

/// 1-based line and column (in characters) of byte `offset` in `source`.
pub fn position(source: &str, offset: usize) -> SourcePos {
    let offset = offset.min(source.len());
    let mut end = offset;
    while !source.is_char_boundary(end) {
        end -= 1;
    }
    let before = &source[..end];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    SourcePos { line, col: before[line_start..].chars().count() + 1 }
}

const GROUP_KEYS: [&str; 5] = ["name", "scenario", "clock", "stop_grace_s", "term_grace_s"];
const RESTART_KEYS: [&str; 6] =
    ["restart", "max_restarts", "restart_window_s", "backoff_s", "backoff_max_s", "ready_timeout_s"];
const PROCESS_KEYS: [&str; 4] = ["name", "role", "args", "ready"];
const TOP_KEYS: [&str; 3] = ["group", "defaults", "process"];

struct Checker<'a> {
    source: &'a str,
    origin: &'a Path,
    errors: Vec<LaunchError>,
}

type Table<'i> = DeTable<'i>;

impl Checker<'_> {
    fn error(&mut self, span: Range<usize>, key: &str, message: impl Into<String>) {
        self.errors.push(LaunchError {
            file: self.origin.to_owned(),
            pos: position(self.source, span.start),
            key: key.to_owned(),
            message: message.into(),
        });
    }

    fn document(&mut self) -> Option<LaunchSpec> {
        let root = match DeTable::parse(self.source) {
            Ok(root) => root,
            Err(e) => {
                let span = e.span().unwrap_or(0..0);
                let message = e.message().trim().to_owned();
                self.error(span, "", format!("TOML syntax: {message}"));
                return None;
            }
        };
        let root_span = root.span();
        let root = root.into_inner();
        self.unknown_keys(&root, "", &TOP_KEYS);

        let group_span = root.get("group").map(|v| v.span()).unwrap_or(root_span.clone());
        let group_table = self.table(&root, "group", "group", true);
        let (mut group, mut scenario) = (None, None);
        let mut clock = ClockKind::Wall;
        let (mut stop_grace, mut term_grace) = (Duration::from_secs(3), Duration::from_secs(2));
        if let Some(table) = group_table {
            self.unknown_keys(table, "group", &GROUP_KEYS);
            group = self.string(table, "name", "group.name", true);
            for required in ["name", "scenario"] {
                if !table.contains_key(required) {
                    self.error(group_span.clone(), &format!("group.{required}"), format!("missing key `{required}`"));
                }
            }
            if let Some((name, span)) = &group
                && let Err(e) = spoac_ipc_schema::validate_group(name)
            {
                self.error(span.clone(), "group.name", e.to_string());
            }
            scenario = self.string(table, "scenario", "group.scenario", true);
            if let Some((text, span)) = &scenario
                && text.is_empty()
            {
                self.error(span.clone(), "group.scenario", "the scenario name is empty");
            }
            if let Some((text, span)) = self.string(table, "clock", "group.clock", false) {
                match text.parse::<ClockKind>() {
                    Ok(kind) => clock = kind,
                    Err(e) => self.error(span, "group.clock", e.to_string()),
                }
            }
            stop_grace = self.duration(table, "stop_grace_s", "group.stop_grace_s").unwrap_or(stop_grace);
            term_grace = self.duration(table, "term_grace_s", "group.term_grace_s").unwrap_or(term_grace);
        } else if !root.contains_key("group") {
            self.error(root_span.clone(), "group", "missing [group] table (with name and scenario)");
        }

        let mut defaults = RestartSpec::default();
        let mut default_ready_timeout = Duration::from_secs(30);
        if let Some(table) = self.table(&root, "defaults", "defaults", false) {
            self.unknown_keys(table, "defaults", &RESTART_KEYS);
            defaults = self.restart_spec(table, "defaults", defaults);
            default_ready_timeout =
                self.duration(table, "ready_timeout_s", "defaults.ready_timeout_s").unwrap_or(default_ready_timeout);
        }

        let mut processes = Vec::new();
        let mut names: Vec<(usize, String, Range<usize>)> = Vec::new();
        match root.get("process") {
            None => self.error(root_span, "process", "no [[process]] tables: a group needs at least one process"),
            Some(value) => match value.get_ref() {
                DeValue::Array(items) => {
                    if items.len() > MAX_PROCESSES {
                        self.error(
                            value.span(),
                            "process",
                            format!("{} processes; a group has at most {MAX_PROCESSES}", items.len()),
                        );
                    }
                    if items.is_empty() {
                        self.error(value.span(), "process", "no processes: a group needs at least one");
                    }
                    for (index, item) in items.iter().enumerate().take(MAX_PROCESSES) {
                        let key = format!("process[{}]", index + 1);
                        match item.get_ref() {
                            DeValue::Table(table) => {
                                if let Some(name) = table.get("name")
                                    && let Some(text) = name.get_ref().as_str()
                                {
                                    names.push((index, text.to_owned(), name.span()));
                                }
                                if let Some(process) =
                                    self.process(table, item.span(), &key, defaults, default_ready_timeout)
                                {
                                    processes.push(process);
                                }
                            }
                            other => self.error(
                                item.span(),
                                &key,
                                format!("expected a table ([[process]]), found {}", other.type_str()),
                            ),
                        }
                    }
                }
                other => self.error(
                    value.span(),
                    "process",
                    format!("expected an array of tables ([[process]]), found {}", other.type_str()),
                ),
            },
        }
        self.duplicates(&names);

        Some(LaunchSpec {
            origin: self.origin.to_owned(),
            group: group?.0,
            scenario_pos: scenario.as_ref().map(|(_, span)| position(self.source, span.start)).unwrap_or_default(),
            scenario: scenario?.0,
            clock,
            stop_grace,
            term_grace,
            processes: processes.into_iter().map(|(p, _)| p).collect(),
        })
    }

    fn duplicates(&mut self, names: &[(usize, String, Range<usize>)]) {
        for (i, (index, name, span)) in names.iter().enumerate() {
            if let Some((_, _, first)) = names[..i].iter().find(|(_, n, _)| n == name) {
                let first = position(self.source, first.start);
                self.error(
                    span.clone(),
                    &format!("process[{}].name", index + 1),
                    format!(
                        "duplicate process name {name:?} (first used at line {}); names must be unique",
                        first.line
                    ),
                );
            }
        }
    }

    fn process(
        &mut self,
        table: &Table<'_>,
        span: Range<usize>,
        key: &str,
        defaults: RestartSpec,
        default_ready_timeout: Duration,
    ) -> Option<(ProcessSpec, Range<usize>)> {
        let allowed: Vec<&str> = PROCESS_KEYS.iter().chain(RESTART_KEYS.iter()).copied().collect();
        self.unknown_keys(table, key, &allowed);
        let name = self.string(table, "name", &format!("{key}.name"), true);
        if name.is_none() && !table.contains_key("name") {
            self.error(span.clone(), &format!("{key}.name"), "missing key `name`");
        }
        if let Some((name, span)) = &name
            && (name.is_empty()
                || name.len() > PROCESS_NAME_CAPACITY
                || !name.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_'))
        {
            self.error(
                span.clone(),
                &format!("{key}.name"),
                format!("invalid process name {name:?}: 1 to {PROCESS_NAME_CAPACITY} letters, digits, '-' or '_'"),
            );
        }
        let role_key = format!("{key}.role");
        let role = match self.string(table, "role", &role_key, true) {
            Some((text, span)) => match GroupRole::parse(&text) {
                Some(role) => Some(role),
                None => {
                    let known: Vec<&str> = GroupRole::ALL.iter().map(|r| r.as_str()).collect();
                    self.error(span, &role_key, format!("unknown role {text:?}; expected one of {}", known.join(", ")));
                    None
                }
            },
            None => {
                if !table.contains_key("role") {
                    self.error(span.clone(), &role_key, "missing key `role`");
                }
                None
            }
        };
        let args_key = format!("{key}.args");
        let mut args = Vec::new();
        let mut args_pos = position(self.source, span.start);
        if let Some((_, value)) = table.get_key_value("args") {
            args_pos = position(self.source, value.span().start);
            match value.get_ref() {
                DeValue::Array(items) => {
                    if items.len() > MAX_ARGS {
                        self.error(value.span(), &args_key, format!("{} arguments; at most {MAX_ARGS}", items.len()));
                    }
                    for (i, item) in items.iter().enumerate() {
                        match item.get_ref() {
                            DeValue::String(text) => args.push(text.to_string()),
                            other => self.error(
                                item.span(),
                                &format!("{args_key}[{}]", i + 1),
                                format!("expected a string, found {}", other.type_str()),
                            ),
                        }
                    }
                }
                other => self.error(
                    value.span(),
                    &args_key,
                    format!("expected an array of strings, found {}", other.type_str()),
                ),
            }
        }
        if let Some(role) = role {
            for (i, arg) in args.iter().enumerate() {
                let flag = arg.split('=').next().unwrap_or(arg);
                let reserved = flag == "--group"
                    || (role.takes_scenario() && flag == "--scenario")
                    || (role.takes_clock() && flag == "--clock");
                if reserved {
                    let span = table
                        .get("args")
                        .and_then(|v| v.get_ref().as_array().and_then(|a| a.get(i)).map(|item| item.span()))
                        .unwrap_or(span.clone());
                    self.error(
                        span,
                        &format!("{args_key}[{}]", i + 1),
                        format!("{flag} is set by the launch file's [group] table; remove it from args"),
                    );
                }
            }
        }
        let ready = self.string(table, "ready", &format!("{key}.ready"), false).map(|(text, span)| {
            if text.trim().is_empty() {
                self.error(span, &format!("{key}.ready"), "the ready line is empty; leave `ready` out instead");
            }
            text
        });
        let restart = self.restart_spec(table, key, defaults);
        let ready_timeout =
            self.duration(table, "ready_timeout_s", &format!("{key}.ready_timeout_s")).unwrap_or(default_ready_timeout);
        let (name, _) = name?;
        Some((ProcessSpec { name, role: role?, args, ready, ready_timeout, restart, args_pos }, span))
    }

    fn restart_spec(&mut self, table: &Table<'_>, prefix: &str, mut spec: RestartSpec) -> RestartSpec {
        let dotted = |key: &str| format!("{prefix}.{key}");
        if let Some((text, span)) = self.string(table, "restart", &dotted("restart"), false) {
            match RestartPolicy::parse(&text) {
                Some(policy) => spec.policy = policy,
                None => self.error(
                    span,
                    &dotted("restart"),
                    format!("unknown restart policy {text:?}; expected never, on-failure or always"),
                ),
            }
        }
        if let Some(value) = table.get("max_restarts") {
            match value.get_ref().as_integer().and_then(|i| i.as_str().parse::<i64>().ok()) {
                Some(n) if (0..=i64::from(MAX_RESTARTS_LIMIT)).contains(&n) => spec.max_restarts = n as u32,
                Some(n) => self.error(
                    value.span(),
                    &dotted("max_restarts"),
                    format!("{n} is out of range; expected 0 to {MAX_RESTARTS_LIMIT}"),
                ),
                None => self.error(
                    value.span(),
                    &dotted("max_restarts"),
                    format!("expected a whole number, found {}", value.get_ref().type_str()),
                ),
            }
        }
        if let Some(window) = self.duration(table, "restart_window_s", &dotted("restart_window_s")) {
            spec.window = window;
        }
        if let Some(backoff) = self.duration(table, "backoff_s", &dotted("backoff_s")) {
            spec.backoff = backoff;
        }
        if let Some(backoff_max) = self.duration(table, "backoff_max_s", &dotted("backoff_max_s")) {
            spec.backoff_max = backoff_max;
        }
        if spec.backoff_max < spec.backoff {
            let span = table.get("backoff_max_s").or_else(|| table.get("backoff_s")).map(|v| v.span());
            if let Some(span) = span {
                self.error(
                    span,
                    &dotted("backoff_max_s"),
                    format!(
                        "backoff_max_s ({} s) is shorter than backoff_s ({} s)",
                        spec.backoff_max.as_secs_f64(),
                        spec.backoff.as_secs_f64()
                    ),
                );
            }
        }
        spec
    }

    fn unknown_keys(&mut self, table: &Table<'_>, prefix: &str, allowed: &[&str]) {
        for key in table.keys() {
            if !allowed.contains(&key.get_ref().as_ref()) {
                let dotted =
                    if prefix.is_empty() { key.get_ref().to_string() } else { format!("{prefix}.{}", key.get_ref()) };
                self.error(
                    key.span(),
                    &dotted,
                    format!("unknown key `{}`; expected one of {}", key.get_ref(), allowed.join(", ")),
                );
            }
        }
    }

    fn table<'t, 'i>(&mut self, root: &'t Table<'i>, name: &str, key: &str, _required: bool) -> Option<&'t Table<'i>> {
        let value = root.get(name)?;
        match value.get_ref() {
            DeValue::Table(table) => Some(table),
            other => {
                self.error(value.span(), key, format!("expected a table ([{name}]), found {}", other.type_str()));
                None
            }
        }
    }

    fn string(&mut self, table: &Table<'_>, name: &str, key: &str, required: bool) -> Option<(String, Range<usize>)> {
        let Some(value) = table.get(name) else {
            if required {
                // The caller reports a missing key where it knows the table's span.
                let _ = key;
            }
            return None;
        };
        match value.get_ref() {
            DeValue::String(text) => Some((text.to_string(), value.span())),
            other => {
                self.error(value.span(), key, format!("expected a string, found {}", other.type_str()));
                None
            }
        }
    }

    fn duration(&mut self, table: &Table<'_>, name: &str, key: &str) -> Option<Duration> {
        let value: &Spanned<DeValue<'_>> = table.get(name)?;
        let seconds = match value.get_ref() {
            DeValue::Float(f) => f.as_str().replace('_', "").parse::<f64>().ok(),
            DeValue::Integer(i) => i.as_str().replace('_', "").parse::<i64>().ok().map(|i| i as f64),
            _ => None,
        };
        match seconds {
            Some(s) if s.is_finite() && (0.0..=MAX_DURATION_S).contains(&s) => Some(Duration::from_secs_f64(s)),
            Some(s) => {
                self.error(value.span(), key, format!("{s} s is out of range; expected 0 to {MAX_DURATION_S} seconds"));
                None
            }
            None => {
                self.error(
                    value.span(),
                    key,
                    format!("expected a number of seconds, found {}", value.get_ref().type_str()),
                );
                None
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(source: &str) -> Result<LaunchSpec, LaunchErrors> {
        LaunchSpec::parse(source, Path::new("bad.toml"))
    }

    fn errors(source: &str) -> Vec<String> {
        parse(source).expect_err("the launch file should be rejected").0.iter().map(|e| e.to_string()).collect()
    }

    const MINIMAL: &str =
        "[group]\nname = \"g\"\nscenario = \"make-drink\"\n\n[[process]]\nname = \"ltm\"\nrole = \"ltm\"\n";

    #[test]
    fn the_group_clock_goes_to_every_role_that_keeps_time() {
        let source = "[group]\nname = \"g\"\nscenario = \"s\"\nclock = \"virtual\"\n\n[[process]]\nname = \"ltm\"\nrole = \"ltm\"\n\n[[process]]\nname = \"sim\"\nrole = \"sim\"\n";
        let spec = parse(source).unwrap();
        assert_eq!(spec.clock, ClockKind::Virtual);
        let sim = spec.process("sim").unwrap().command_args("g", "s", spec.clock);
        assert_eq!(sim, ["sim", "--group", "g", "--clock", "virtual"]);
        let ltm = spec.process("ltm").unwrap().command_args("g", "s", spec.clock);
        assert!(!ltm.contains(&"--clock".to_owned()), "{ltm:?}");
        assert_eq!(parse(MINIMAL).unwrap().clock, ClockKind::Wall, "wall unless the file says otherwise");
    }

    #[test]
    fn an_unknown_clock_and_a_process_with_a_clock_of_its_own_are_refused_where_they_are() {
        let source = "[group]\nname = \"g\"\nscenario = \"s\"\nclock = \"sim-time\"\n[[process]]\nname = \"sim\"\nrole = \"sim\"\n";
        let errors = errors(source);
        assert_eq!(
            errors,
            ["bad.toml:4:9: group.clock: unknown clock \"sim-time\": the clocks are \"wall\" and \"virtual\""]
        );
        // A launch file that mixes clocks: the group's, and one process's own.
        let source = "[group]\nname = \"g\"\nscenario = \"s\"\nclock = \"virtual\"\n[[process]]\nname = \"exec\"\nrole = \"executive\"\nargs = [\"--clock\", \"wall\"]\n";
        let errors = super::tests::errors(source);
        assert_eq!(errors.len(), 1, "{errors:?}");
        assert!(
            errors[0]
                .starts_with("bad.toml:8:9: process[1].args[1]: --clock is set by the launch file's [group] table"),
            "{errors:?}"
        );
    }

    #[test]
    fn the_shipped_launch_file_is_valid_and_starts_all_four_roles() {
        let spec = LaunchSpec::shipped_default();
        assert_eq!(spec.group, "default");
        assert_eq!(spec.scenario, "make-drink");
        let roles: Vec<GroupRole> = spec.processes.iter().map(|p| p.role).collect();
        assert_eq!(roles, GroupRole::ROBOT);
        let planner = spec.process("planner").unwrap();
        assert_eq!(
            planner.command_args("g", "make-drink", ClockKind::Wall)[..5],
            ["planner", "--group", "g", "--scenario", "make-drink"]
        );
        let sim = spec.process("sim").unwrap();
        assert!(!sim.command_args("g", "s", ClockKind::Wall).contains(&"--scenario".to_owned()));
    }

    #[test]
    fn a_minimal_file_gets_the_default_restart_policy() {
        let spec = parse(MINIMAL).unwrap();
        assert_eq!(spec.processes[0].restart, RestartSpec::default());
        assert_eq!(spec.processes[0].ready, None);
        assert_eq!(spec.stop_grace, Duration::from_secs(3));
    }

    #[test]
    fn per_process_keys_override_the_defaults() {
        let source = format!(
            "{MINIMAL}restart = \"always\"\nmax_restarts = 2\nbackoff_s = 0.1\nbackoff_max_s = 0.3\n\n[defaults]\nrestart = \"never\"\nrestart_window_s = 10\n"
        );
        let spec = parse(&source).unwrap();
        let restart = spec.processes[0].restart;
        assert_eq!(restart.policy, RestartPolicy::Always);
        assert_eq!(restart.max_restarts, 2);
        assert_eq!(restart.window, Duration::from_secs(10));
        assert_eq!(restart.delay(0), Duration::from_millis(100));
        assert_eq!(restart.delay(1), Duration::from_millis(200));
        assert_eq!(restart.delay(5), Duration::from_millis(300));
    }

    #[test]
    fn unknown_keys_are_named_with_their_position() {
        let source = "[group]\nname = \"g\"\nscenario = \"s\"\ncolour = \"red\"\n\n[[process]]\nname = \"ltm\"\nrole = \"ltm\"\nrestrat = \"always\"\n";
        let errors = errors(source);
        assert_eq!(errors.len(), 2, "{errors:#?}");
        assert!(errors[0].starts_with("bad.toml:4:1: group.colour: unknown key `colour`"), "{}", errors[0]);
        assert!(errors[1].starts_with("bad.toml:9:1: process[1].restrat: unknown key `restrat`"), "{}", errors[1]);
        assert!(errors[1].contains("restart"), "the message lists the allowed keys: {}", errors[1]);
    }

    #[test]
    fn an_unknown_role_and_a_bad_policy_are_reported_together() {
        let source = "[group]\nname = \"g\"\nscenario = \"s\"\n[[process]]\nname = \"x\"\nrole = \"planer\"\nrestart = \"sometimes\"\n";
        let errors = errors(source);
        assert_eq!(errors.len(), 2, "{errors:#?}");
        assert!(errors[0].starts_with("bad.toml:6:8: process[1].role: unknown role \"planer\""), "{}", errors[0]);
        assert!(errors[0].contains("ltm, sim, executive, planner"), "{}", errors[0]);
        assert!(
            errors[1].starts_with("bad.toml:7:11: process[1].restart: unknown restart policy \"sometimes\""),
            "{}",
            errors[1]
        );
    }

    #[test]
    fn duplicate_process_names_point_at_the_second_one() {
        let source = format!("{MINIMAL}\n[[process]]\nname = \"ltm\"\nrole = \"sim\"\n");
        let errors = errors(&source);
        assert_eq!(errors.len(), 1, "{errors:#?}");
        assert!(
            errors[0].starts_with("bad.toml:10:8: process[2].name: duplicate process name \"ltm\""),
            "{}",
            errors[0]
        );
        assert!(errors[0].contains("line 6"), "{}", errors[0]);
    }

    #[test]
    fn syntax_errors_carry_a_position() {
        let errors = errors("[group]\nname = \"g\nscenario = \"s\"\n");
        assert_eq!(errors.len(), 1);
        assert!(errors[0].starts_with("bad.toml:2:"), "{}", errors[0]);
        assert!(errors[0].contains("TOML syntax"), "{}", errors[0]);
        // A duplicate key is a TOML error too.
        let errors = super::tests::errors("[group]\nname = \"g\"\nname = \"h\"\nscenario = \"s\"\n");
        assert!(errors[0].starts_with("bad.toml:3:"), "{}", errors[0]);
    }

    #[test]
    fn wrong_types_and_ranges_are_explained() {
        let source = "[group]\nname = 7\nscenario = \"s\"\nstop_grace_s = -1\n[[process]]\nname = \"ltm\"\nrole = \"ltm\"\nargs = \"--seed 3\"\nmax_restarts = 2.5\n";
        let errors = errors(source);
        assert_eq!(errors.len(), 4, "{errors:#?}");
        assert!(errors[0].contains("group.name: expected a string, found integer"), "{}", errors[0]);
        assert!(errors[1].contains("group.stop_grace_s: -1 s is out of range"), "{}", errors[1]);
        assert!(errors[2].contains("process[1].args: expected an array of strings, found string"), "{}", errors[2]);
        assert!(errors[3].contains("process[1].max_restarts: expected a whole number, found float"), "{}", errors[3]);
    }

    #[test]
    fn missing_pieces_are_named() {
        let errors = errors("[group]\nname = \"g\"\n");
        assert!(errors.iter().any(|e| e.contains("process: no [[process]] tables")), "{errors:#?}");
        let errors = super::tests::errors("[[process]]\nname = \"a\"\n");
        assert!(errors.iter().any(|e| e.contains("group: missing [group] table")), "{errors:#?}");
        assert!(errors.iter().any(|e| e.contains("process[1].role: missing key `role`")), "{errors:#?}");
        let errors = super::tests::errors("[group]\nscenario = \"s\"\n[[process]]\nname = \"a\"\nrole = \"ltm\"\n");
        assert!(errors.iter().any(|e| e.contains("group.name: missing key")), "{errors:#?}");
    }

    #[test]
    fn reserved_and_invalid_values_are_refused() {
        let source = "[group]\nname = \"has space\"\nscenario = \"s\"\n[[process]]\nname = \"a/b\"\nrole = \"planner\"\nargs = [\"--policy\", \"equal\", \"--scenario=x\", 3]\nbackoff_s = 2\nbackoff_max_s = 1\n";
        let errors = errors(source);
        assert!(errors.iter().any(|e| e.contains("group.name: invalid process-group name")), "{errors:#?}");
        assert!(errors.iter().any(|e| e.contains("process[1].name: invalid process name \"a/b\"")), "{errors:#?}");
        assert!(
            errors
                .iter()
                .any(|e| e.starts_with("bad.toml:7:30: process[1].args[3]: --scenario is set by the launch file")),
            "{errors:#?}"
        );
        assert!(
            errors.iter().any(|e| e.contains("process[1].args[4]: expected a string, found integer")),
            "{errors:#?}"
        );
        assert!(
            errors.iter().any(|e| e.contains("backoff_max_s (1 s) is shorter than backoff_s (2 s)")),
            "{errors:#?}"
        );
    }

    #[test]
    fn positions_count_characters_not_bytes() {
        assert_eq!(position("ab\ncd", 4), SourcePos { line: 2, col: 2 });
        assert_eq!(position("\"ä\" = 1", 5), SourcePos { line: 1, col: 5 });
        assert_eq!(position("", 10), SourcePos { line: 1, col: 1 });
    }

    #[test]
    fn garbage_never_panics() {
        for source in [
            "",
            "\u{0}",
            "[[process]]\n[[process]]\n",
            "process = 3",
            "group = []",
            "[group]\nname=\"g\"\nscenario=\"s\"\nprocess=[1,2]",
            "[[group]]",
        ] {
            assert!(parse(source).is_err(), "{source:?} was accepted");
        }
    }
}

//! `spoac goal`: give the running group a goal from the scenario's templates —
//! `--cup cup1 --juice applejuice`, or a short text standing in for speech
//! ("bring cup1 and applejuice to the sideboard").

use std::process::ExitCode;
use std::time::Duration;

use anyhow::{Context, bail};
use spoac_executive::EXECUTIVE_INSTANCE_BASE;
use spoac_ipc_schema::docs::{GoalTemplate, ScenarioDefinition, SimRequest, SimResponse};
use spoac_ipc_schema::{
    CeaEventKind, PlanCommand, PlanCommandKind, PlannerEventKind, Role, Transport, monotonic_ns, services,
};
use spoac_planner::pks::substitute_placeholders;
use spoac_roles::sim::SimControl;

/// Arguments of `spoac goal`.
#[derive(Debug, clap::Args)]
pub struct GoalArgs {
    #[command(flatten)]
    pub group: super::GroupArg,
    /// Scenario whose goal templates to use.
    #[arg(long, default_value = "make-drink")]
    pub scenario: String,
    /// Goal template name (default: the scenario's first).
    #[arg(long)]
    pub goal: Option<String>,
    /// Object for `$CUP`.
    #[arg(long)]
    pub cup: Option<String>,
    /// Object for `$JUICE`.
    #[arg(long)]
    pub juice: Option<String>,
    /// Other placeholders as NAME=object (repeatable).
    #[arg(long = "bind", value_name = "NAME=OBJECT")]
    pub bind: Vec<String>,
    /// A spoken-style command instead of flags, e.g. "bring cup1 and applejuice to the sideboard".
    #[arg(long)]
    pub text: Option<String>,
    /// A goal formula of its own instead of a template, e.g.
    /// "K(objLocation(cup1, Stove))"; a malformed one is refused here, with where.
    #[arg(long, conflicts_with_all = ["goal", "cup", "juice", "bind", "text"])]
    pub formula: Option<String>,
    /// Wait until the planner says the goal is reached (or unreachable), then
    /// check it in the simulated world when a sim runs on this host; exit 0 only
    /// when it holds there (on two hosts: run it on the robot's).
    #[arg(long)]
    pub wait: bool,
    /// How long `--wait` waits, in seconds.
    #[arg(long, default_value_t = 300.0, requires = "wait")]
    pub timeout_s: f64,
    /// Only set the goal; do not start planning.
    #[arg(long)]
    pub no_start: bool,
}

/// Fetches a scenario from `spoac ltm`.
pub fn fetch_scenario(transport: &Transport, scenario: &str, timeout: Duration) -> anyhow::Result<ScenarioDefinition> {
    Ok(spoac_ipc_schema::ltm_client::get_scenario(transport, scenario, timeout)?)
}

/// Placeholders of a template in order of appearance (`$CUP`, `$JUICE`).
fn placeholders(template: &GoalTemplate) -> Vec<String> {
    let mut found = Vec::new();
    let text = &template.formula;
    let mut rest = text.as_str();
    while let Some(i) = rest.find('$') {
        let name: String = rest[i + 1..].chars().take_while(|c| c.is_ascii_alphanumeric() || *c == '_').collect();
        if !name.is_empty() && !found.contains(&name) {
            found.push(name.clone());
        }
        rest = &rest[i + 1 + name.len()..];
    }
    found
}

/// Objects named in a spoken-style command: "bring A and B to the sideboard" → [A, B].
pub fn objects_in_text(text: &str) -> anyhow::Result<Vec<String>> {
    let words: Vec<&str> = text.split_whitespace().collect();
    let Some(start) = words.iter().position(|w| w.eq_ignore_ascii_case("bring")) else {
        bail!("cannot understand {text:?}: expected \"bring <object> and <object> to the sideboard\"");
    };
    let end = words.iter().position(|w| w.eq_ignore_ascii_case("to")).unwrap_or(words.len());
    let objects: Vec<String> = words[start + 1..end]
        .iter()
        .filter(|w| !w.eq_ignore_ascii_case("and") && !w.eq_ignore_ascii_case("the"))
        .map(|w| w.trim_matches(|c: char| !c.is_alphanumeric()).to_owned())
        .filter(|w| !w.is_empty())
        .collect();
    if objects.is_empty() {
        bail!("cannot understand {text:?}: no object after \"bring\"");
    }
    Ok(objects)
}

/// The goal formula for `args` from the scenario's templates.
pub fn goal_formula(scenario: &ScenarioDefinition, args: &GoalArgs) -> anyhow::Result<String> {
    if let Some(formula) = &args.formula {
        spoac_planner::pks::parse_formula(formula).with_context(|| format!("--formula {formula:?}"))?;
        return Ok(formula.clone());
    }
    let template = match &args.goal {
        Some(name) => scenario
            .goals
            .iter()
            .find(|g| &g.name == name)
            .with_context(|| format!("scenario {} has no goal {name:?}", scenario.name))?,
        None => scenario.goals.first().with_context(|| format!("scenario {} has no goals", scenario.name))?,
    };
    let names = placeholders(template);
    let mut bindings: Vec<(String, String)> = Vec::new();
    if let Some(text) = &args.text {
        let objects = objects_in_text(text)?;
        if objects.len() != names.len() {
            bail!(
                "goal {} needs {} objects ({}), {:?} names {}",
                template.name,
                names.len(),
                names.join(", "),
                text,
                objects.len()
            );
        }
        bindings.extend(names.iter().cloned().zip(objects));
    }
    if let Some(cup) = &args.cup {
        bindings.push(("CUP".into(), cup.clone()));
    }
    if let Some(juice) = &args.juice {
        bindings.push(("JUICE".into(), juice.clone()));
    }
    for bind in &args.bind {
        let (name, object) = bind.split_once('=').with_context(|| format!("--bind {bind:?}: expected NAME=OBJECT"))?;
        bindings.push((name.trim_start_matches('$').to_owned(), object.to_owned()));
    }
    for name in &names {
        if !bindings.iter().any(|(n, _)| n == name) {
            bail!(
                "goal {} needs ${name}: give it with --{} or --bind {name}=OBJECT",
                template.name,
                name.to_lowercase()
            );
        }
    }
    let borrowed: Vec<(&str, &str)> = bindings.iter().map(|(n, o)| (n.as_str(), o.as_str())).collect();
    Ok(substitute_placeholders(&template.formula, &borrowed)?)
}

/// How long [`send_goal`] waits for the planner's acknowledgement before it
/// sends the goal again.
pub const GOAL_RESEND: Duration = Duration::from_secs(1);

/// Sends setGoal (and startPlan) to the group's planner and waits until the
/// planner acknowledges the goal on `plan/events`, sending both again every
/// [`GOAL_RESEND`] until it does: with the planner on another host, a goal sent
/// before the link has bridged `plan/commands` is lost (the service keeps no
/// history). The commands carry this sender's own sequence numbers, so the
/// planner takes a repeat once. The publisher stays alive until then:
/// iceoryx2 discards the samples of a dropped publisher that a subscriber has
/// not taken yet, so a fire-and-forget send can be lost.
pub fn send_goal(transport: &Transport, formula: &str, start: bool, timeout: Duration) -> anyhow::Result<()> {
    let events = transport.subscriber(&services::PLAN_EVENTS)?;
    let publisher = transport.publisher(&services::PLAN_COMMANDS)?;
    // Numbered apart from any other sender's: the clock's nanoseconds, odd.
    let sequence = monotonic_ns() | 1;
    let set_goal = PlanCommand::with_text(sequence, PlanCommandKind::SetGoal, formula)?;
    let started = std::time::Instant::now();
    let deadline = started + timeout;
    let mut sends = 0u32;
    loop {
        if started.elapsed() >= GOAL_RESEND * sends {
            publisher.publish(set_goal)?;
            if start {
                publisher.publish(PlanCommand::simple(sequence + 1, PlanCommandKind::StartPlan))?;
            }
            if sends == 1 {
                eprintln!(
                    "spoac goal: no acknowledgement from the planner within {GOAL_RESEND:?}; sending the goal again until {timeout:?} have passed"
                );
            }
            sends += 1;
        }
        while let Some(event) = events.receive()? {
            if event.kind == spoac_ipc_schema::PlannerEventKind::GoalSet && event.text.as_str() == formula {
                // Give startPlan the same chance to be taken before the publisher goes.
                std::thread::sleep(Duration::from_millis(200));
                return Ok(());
            }
        }
        if std::time::Instant::now() >= deadline {
            bail!(
                "the planner of group {:?} did not acknowledge the goal within {timeout:?}, sent {sends} time(s) (is it running?)",
                transport.group()
            );
        }
        events.wait(Duration::from_millis(50))?;
    }
}

/// Runs `spoac goal`.
pub fn run(args: GoalArgs) -> anyhow::Result<ExitCode> {
    let transport = Transport::open(&args.group.group, Role::Cli)?;
    let scenario = fetch_scenario(&transport, &args.scenario, Duration::from_secs(5))?;
    let formula = goal_formula(&scenario, &args)?;
    // Subscribed before the goal goes, so that no event of it is missed; the
    // executive's too, when it runs on this host, for the first OAC's start.
    let events = transport.subscriber(&services::PLAN_EVENTS)?;
    let executive = transport.subscriber(&services::CEA_EVENTS)?;
    let sent_ns = monotonic_ns();
    send_goal(&transport, &formula, !args.no_start, Duration::from_secs(10))?;
    println!("goal sent to group {}: {formula}", args.group.group);
    if !args.wait {
        return Ok(ExitCode::SUCCESS);
    }
    let timeout = Duration::from_secs_f64(args.timeout_s);
    let deadline = std::time::Instant::now() + timeout;
    // Unreachable is not the end: the robot explores or waits for what it
    // does not know yet (as under `spoac run`).
    let mut unreachable = None;
    let mut first_started = false;
    loop {
        // The planner's first OAC (ids below the executive's own), timed on
        // this host's clock from the goal's sending: with the planner on
        // another host, the link's two crossings are in it.
        while !first_started && let Some(event) = executive.receive()? {
            if event.kind == CeaEventKind::ActionStarted && event.action.instance_id < EXECUTIVE_INSTANCE_BASE {
                first_started = true;
                let ms = event.timestamp_ns.saturating_sub(sent_ns) as f64 / 1e6;
                println!("the first OAC of the plan started {ms:.1} ms after the goal was sent: {}", event.action);
            }
        }
        match events.receive()? {
            Some(event) if event.kind == PlannerEventKind::GoalReached => break,
            Some(event) if event.kind == PlannerEventKind::GoalUnreachable => {
                if unreachable.is_none() {
                    println!("goal not reachable yet; the robot explores or waits: {}", event.text.as_str());
                }
                unreachable = Some(event.text.as_str().to_owned());
            }
            Some(_) => {}
            None if std::time::Instant::now() >= deadline => {
                println!("the planner did not reach the goal within {timeout:?}");
                if let Some(why) = unreachable {
                    println!("its last word: {why}");
                }
                return Ok(ExitCode::from(1));
            }
            None => {
                events.wait(Duration::from_millis(100))?;
            }
        }
    }
    println!("the planner reached the goal");
    // Let the last motor commands settle, as `spoac run` does.
    std::thread::sleep(Duration::from_millis(300));
    let sim = SimControl::open(&transport)?;
    if sim.servers() == 0 {
        println!("no sim answers sim/control on this host: the goal was not checked in the world");
        return Ok(ExitCode::SUCCESS);
    }
    let truth = match sim.ask(&SimRequest::Truth, Duration::from_secs(10))? {
        SimResponse::Truth { json, .. } => serde_json::from_str::<spoac_sim::GroundTruth>(&json)
            .with_context(|| format!("the sim's ground truth {json:?}"))?,
        other => bail!("the sim answered Truth with {other:?}"),
    };
    let world = super::world_check::check_goal(&truth, &formula)?;
    for unchecked in &world.unchecked {
        println!("not checked in the world: {unchecked}");
    }
    if world.problems.is_empty() {
        println!("achieved in the simulated world: {} conjunct(s) hold", world.held.len());
        Ok(ExitCode::SUCCESS)
    } else {
        println!("the planner believes the goal holds, but {}", world.problems.join("; "));
        Ok(ExitCode::from(1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `spoac goal ARGS` as the command line parses it.
    fn parsed(args: &[&str]) -> Result<GoalArgs, clap::Error> {
        #[derive(clap::Parser)]
        struct Goal {
            #[command(flatten)]
            args: GoalArgs,
        }
        <Goal as clap::Parser>::try_parse_from(std::iter::once("goal").chain(args.iter().copied())).map(|g| g.args)
    }

    #[test]
    fn a_formula_of_its_own_is_checked_and_excludes_the_templates_flags() {
        let library = spoac_memory::Library::load(spoac_memory::default_library_dir()).unwrap().into_clean().unwrap();
        let scenario = library.scenario("make-drink").unwrap().clone();
        let own = parsed(&["--formula", "K(objLocation(cup1, Stove))"]).unwrap();
        assert_eq!(goal_formula(&scenario, &own).unwrap(), "K(objLocation(cup1, Stove))");

        let malformed = parsed(&["--formula", "K(objLocation(cup1, Stove)"]).unwrap();
        let error = format!("{:#}", goal_formula(&scenario, &malformed).unwrap_err());
        assert!(error.starts_with("--formula \"K(objLocation(cup1, Stove)\": 1:"), "where: {error}");
        let empty = parsed(&["--formula", ""]).unwrap();
        assert!(format!("{:#}", goal_formula(&scenario, &empty).unwrap_err()).contains("1:1"));

        for other in [["--cup", "cup1"], ["--goal", "make-drink"], ["--text", "bring cup1 to the sideboard"]] {
            let mut args = vec!["--formula", "K(objLocation(cup1, Stove))"];
            args.extend(other);
            let error = parsed(&args).err().unwrap_or_else(|| panic!("{other:?} with --formula was taken"));
            assert_eq!(error.kind(), clap::error::ErrorKind::ArgumentConflict, "{other:?}");
        }
    }

    #[test]
    fn spoken_commands_name_their_objects() {
        assert_eq!(objects_in_text("bring cup1 and applejuice to the sideboard").unwrap(), ["cup1", "applejuice"]);
        assert_eq!(objects_in_text("Bring cup2, and applejuice to the Sideboard.").unwrap(), ["cup2", "applejuice"]);
        assert!(objects_in_text("make me a drink").unwrap_err().to_string().contains("bring"));
        assert!(objects_in_text("bring to the sideboard").is_err());
    }
}

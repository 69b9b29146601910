//! `spoac tell FACT…`: tell the running executive facts nothing it senses can say,
//! as the operator would — which object a closed hand holds after someone put it
//! there: `spoac tell 'inHand(cup1, rightHand)' '!handEmpty(rightHand)'
//! 'isObject(cup1)'`. Each fact goes out as an `assume` command on `cea/commands`;
//! the command waits until the executive's STM snapshot shows every fact, or
//! fails naming the one the executive refused.

use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use spoac_executive::assume::{Assumption, parse_assumption};
use spoac_ipc_schema::{CeaEventKind, Role, StmSnapshot, Transport, services};

/// Arguments of `spoac tell`.
#[derive(Debug, clap::Args)]
pub struct TellArgs {
    #[command(flatten)]
    pub group: super::GroupArg,
    /// Facts: `p(x)`, `!p(x)` or `p(x, y)` (the `--assume` syntax of `spoac executive`).
    #[arg(required = true, value_name = "FACT")]
    pub facts: Vec<String>,
    /// How long to wait for the executive to show the facts.
    #[arg(long, default_value = "5s", value_parser = super::soak::parse_duration)]
    pub timeout: Duration,
}

/// Whether `snapshot` holds `fact` as told.
pub fn snapshot_shows(snapshot: &StmSnapshot, fact: &Assumption) -> bool {
    snapshot.object(fact.object.as_str()).and_then(|o| o.get(fact.key.as_str())).is_some_and(|p| p.value == fact.value)
}

/// Runs `spoac tell`.
pub fn run(args: TellArgs) -> anyhow::Result<ExitCode> {
    // Every fact is checked before anything is sent.
    let facts: Vec<Assumption> =
        args.facts.iter().map(|text| parse_assumption(text)).collect::<Result<_, _>>().context("nothing was sent")?;
    let transport = Transport::open(&args.group.group, Role::Cli)?;
    let snapshots = transport.subscriber(&services::CEA_SNAPSHOT)?;
    let events = transport.subscriber(&services::CEA_EVENTS)?;
    let publisher = transport.publisher(&services::CEA_COMMANDS)?;
    let base = spoac_ipc_schema::monotonic_ns();
    let mut commands = Vec::with_capacity(facts.len());
    for (i, fact) in facts.iter().enumerate() {
        let command = fact.command(base + i as u64)?;
        publisher.publish(command)?;
        commands.push(command);
    }
    let deadline = Instant::now() + args.timeout;
    loop {
        while let Some(event) = events.receive()? {
            if event.kind == CeaEventKind::CommandRejected
                && let Some(i) = commands.iter().position(|c| c.action == event.action)
            {
                bail!("the executive refused {:?}: STM cannot hold it ({})", args.facts[i], event.reason);
            }
        }
        if let Some(snapshot) = snapshots.latest()?
            && facts.iter().all(|fact| snapshot_shows(&snapshot, fact))
        {
            println!("told group {}: {}", args.group.group, args.facts.join(", "));
            return Ok(ExitCode::SUCCESS);
        }
        if Instant::now() >= deadline {
            bail!(
                "the executive of group {:?} did not show the facts within {:?} (is it running?)",
                args.group.group,
                args.timeout
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

//! `spoac ltm`: the long-term-memory role. Loads the library (refusing to start
//! when it has problems), then serves it until SIGINT/SIGTERM
//! ([`spoac_roles::ltm`]).

use std::io::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context as _;

/// Arguments of `spoac ltm`.
#[derive(Debug, clap::Args)]
pub struct LtmArgs {
    #[command(flatten)]
    group: super::GroupArg,
    /// Library directory (default: the shipped library, or `$SPOAC_LIBRARY`).
    #[arg(long)]
    library: Option<PathBuf>,
}

/// Runs `spoac ltm`. Prints one `ltm ready: …` line on stdout once it serves.
pub fn run(args: LtmArgs) -> anyhow::Result<ExitCode> {
    let dir = args.library.unwrap_or_else(spoac_memory::default_library_dir);
    let loaded =
        spoac_memory::Library::load(&dir).with_context(|| format!("loading the LTM library {}", dir.display()))?;
    let library = match loaded.into_clean() {
        Ok(library) => library,
        Err(report) => {
            eprintln!("{report}");
            eprintln!("spoac ltm: not starting: the library has problems (see above; `spoac validate` checks it)");
            return Ok(ExitCode::from(1));
        }
    };
    let stop = spoac_roles::ltm::install_stop_signals()?;
    let transport = spoac_ipc_schema::Transport::open(&args.group.group, spoac_ipc_schema::Role::Ltm)
        .context("opening the iceoryx2 node of the LTM")?;
    let servers = spoac_roles::ltm::LtmServers::open(&transport)?;
    let stats = spoac_roles::ltm::serve_on(&library, &servers, stop, || {
        let oacs = library.oac_names().count();
        let scenarios = library.scenario_names().count();
        println!(
            "ltm ready: group {}, library {} ({oacs} OACs, {scenarios} scenario(s))",
            args.group.group,
            dir.display()
        );
        let _ = std::io::stdout().flush();
    })?;
    tracing::info!(
        queries = stats.queries,
        action_configs = stats.action_configs,
        failed_responses = stats.failed_responses,
        "ltm stopped"
    );
    Ok(ExitCode::SUCCESS)
}

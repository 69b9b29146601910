//! `spoac ltm`: the long-term-memory role ([`spoac_roles::ltm`]). Refuses to
//! start when the library has problems (exit status 1, the report on stderr).

use std::path::PathBuf;
use std::process::ExitCode;

use spoac_roles::ltm::{LtmError, LtmOptions, LtmRole};

/// Arguments of `spoac ltm`.
#[derive(Debug, clap::Args)]
pub struct LtmArgs {
    #[command(flatten)]
    group: super::GroupArg,
    /// Library directory (default: the shipped library, or `$SPOAC_LIBRARY`).
    #[arg(long)]
    library: Option<PathBuf>,
    /// Episode file (SQLite): record every OAC that ends and serve its
    /// statistics to the planner. Created if missing; a file that cannot be
    /// written is reported and never stops the LTM.
    #[arg(long, value_name = "FILE")]
    episodes: Option<PathBuf>,
    /// The run's name in the episode file (default: `<group>@<unix ms>.<pid>`).
    #[arg(long, requires = "episodes")]
    run: Option<String>,
    /// An LTM replica on an offboard planner's host (launch/offboard.toml): it
    /// serves the library there but does not publish `ltm/about`, which on that
    /// host is the robot's LTM's, mirrored by `spoac link`; the planner checks
    /// that the two digests agree.
    #[arg(long)]
    replica: bool,
}

/// Runs `spoac ltm`. Prints one `ltm ready: …` line on stdout once it serves.
pub fn run(args: LtmArgs) -> anyhow::Result<ExitCode> {
    match spoac_roles::run::<LtmRole>(
        &args.group.group,
        LtmOptions { library: args.library, episodes: args.episodes, run: args.run, replica: args.replica },
    ) {
        Ok(_) => Ok(ExitCode::SUCCESS),
        Err(error) => match error.role_error() {
            Some(LtmError::Problems { report }) => {
                eprintln!("{report}");
                eprintln!("spoac ltm: not starting: the library has problems (see above; `spoac validate` checks it)");
                Ok(ExitCode::from(1))
            }
            _ => Err(error.into()),
        },
    }
}

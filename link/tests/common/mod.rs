//! What the link's integration tests share: the two binaries, and the two hosts.

use std::path::PathBuf;

use spoac_link::netns::Hosts;

/// `spoac-link` and `spoac`, built side by side in the target directory.
pub fn binaries() -> (PathBuf, PathBuf) {
    let link = PathBuf::from(env!("CARGO_BIN_EXE_spoac-link"));
    let spoac = link.with_file_name("spoac");
    assert!(
        spoac.is_file(),
        "{} is missing: these tests run spoac too; build it with `cargo build` \
         (or run `cargo test --workspace`, which builds both)",
        spoac.display()
    );
    (link, spoac)
}

/// The two hosts, tagged `tag`; `None`, saying that `what` skipped and why,
/// where network namespaces cannot be made (not root).
#[allow(dead_code, reason = "unreachable.rs needs no namespaces")]
pub fn hosts(tag: &str, what: &str) -> Option<Hosts> {
    match Hosts::make(tag) {
        Ok(hosts) => Some(hosts),
        Err(why) => {
            eprintln!("SKIPPED: {what} needs network namespaces (run it as root): {why}");
            None
        }
    }
}

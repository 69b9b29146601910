//! `spoac-link`'s command line: bad input is a clear error naming what was
//! wrong, and the link does not start.

use std::process::Command;

fn link(args: &[&str]) -> (bool, String) {
    let output = Command::new(env!("CARGO_BIN_EXE_spoac-link")).args(args).output().expect("spoac-link runs");
    (output.status.success(), String::from_utf8_lossy(&output.stderr).into_owned())
}

#[test]
fn a_malformed_endpoint_is_refused_with_what_is_wrong() {
    let (ok, said) = link(&["--group", "g", "--connect", "tcp/10.0.0.1"]);
    assert!(!ok);
    assert!(said.contains("link endpoint \"tcp/10.0.0.1\": no port"), "{said}");
    let (ok, said) = link(&["--group", "g", "--listen", "udp/0.0.0.0:7447"]);
    assert!(!ok);
    assert!(said.contains("protocol \"udp\" is not supported"), "{said}");
}

#[test]
fn a_link_listens_or_connects_but_not_both_and_not_neither() {
    let (ok, said) = link(&["--group", "g"]);
    assert!(!ok && said.contains("--listen") && said.contains("--connect"), "{said}");
    let (ok, said) = link(&["--group", "g", "--listen", "tcp/0.0.0.0:7447", "--connect", "tcp/10.0.0.1:7447"]);
    assert!(!ok && said.contains("cannot be used with"), "{said}");
}

#[test]
fn a_service_the_link_cannot_carry_is_named() {
    let (ok, said) = link(&["--group", "g", "--listen", "tcp/0.0.0.0:7447", "--services", "cea/snapshot,ltm/query"]);
    assert!(!ok);
    assert!(said.contains("\"ltm/query\" is not one a link carries"), "{said}");
    let (ok, said) = link(&["--group", "g", "--listen", "tcp/0.0.0.0:7447", "--services", "cea/snapshots"]);
    assert!(!ok);
    assert!(said.contains("\"cea/snapshots\" is not a service of a SPOAC group"), "{said}");
}

#[test]
fn a_bad_group_name_is_refused_before_any_session() {
    let (ok, said) = link(&["--group", "no spaces", "--listen", "tcp/127.0.0.1:7447"]);
    assert!(!ok);
    assert!(said.contains("invalid process-group name"), "{said}");
}

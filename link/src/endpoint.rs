//! Where a link listens or what it connects to: `tcp/HOST:PORT`, in the form
//! Zenoh's endpoints take, checked here so that a typo is an error that names
//! the endpoint and what is wrong with it, before any session is opened.

use core::fmt;
use core::str::FromStr;

/// A link's side of the connection.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Endpoint {
    /// Wait for the other host here (`--listen tcp/0.0.0.0:7447`).
    Listen(Locator),
    /// Connect to the other host there (`--connect tcp/10.0.0.1:7447`); retried
    /// in the background while the peer is not reachable.
    Connect(Locator),
}

impl Endpoint {
    /// The locator either way.
    pub fn locator(&self) -> &Locator {
        match self {
            Endpoint::Listen(locator) | Endpoint::Connect(locator) => locator,
        }
    }
}

impl fmt::Display for Endpoint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Endpoint::Listen(locator) => write!(f, "listening on {locator}"),
            Endpoint::Connect(locator) => write!(f, "connecting to {locator}"),
        }
    }
}

/// `tcp/HOST:PORT`: a host name or an IPv4 address, or an IPv6 address in
/// brackets, and a port from 1 to 65535.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Locator {
    host: String,
    port: u16,
}

impl Locator {
    /// The host part.
    pub fn host(&self) -> &str {
        &self.host
    }

    /// The port.
    pub fn port(&self) -> u16 {
        self.port
    }
}

impl fmt::Display for Locator {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "tcp/{}:{}", self.host, self.port)
    }
}

/// A malformed endpoint: what was given and what is wrong with it.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("link endpoint {given:?}: {problem}; expected tcp/HOST:PORT, e.g. tcp/192.168.1.20:7447")]
pub struct EndpointError {
    /// The text given.
    pub given: String,
    /// What is wrong with it.
    pub problem: String,
}

impl FromStr for Locator {
    type Err = EndpointError;

    fn from_str(given: &str) -> Result<Locator, EndpointError> {
        let error = |problem: String| EndpointError { given: given.to_owned(), problem };
        let Some((protocol, address)) = given.split_once('/') else {
            return Err(error("no protocol (the part before '/')".to_owned()));
        };
        if protocol != "tcp" {
            return Err(error(format!("protocol {protocol:?} is not supported (only tcp)")));
        }
        let Some((host, port)) = address.rsplit_once(':') else {
            return Err(error("no port (the part after the last ':')".to_owned()));
        };
        let port = match port.parse::<u16>() {
            Ok(0) | Err(_) => return Err(error(format!("port {port:?} is not a number from 1 to 65535"))),
            Ok(port) => port,
        };
        let valid_host = if let Some(inner) = host.strip_prefix('[') {
            inner.strip_suffix(']').is_some_and(|ip| ip.parse::<std::net::Ipv6Addr>().is_ok())
        } else {
            !host.is_empty()
                && host.len() <= 253
                && host.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'.' || b == b'-')
                && !host.starts_with(['-', '.'])
        };
        if !valid_host {
            return Err(error(format!(
                "host {host:?} is neither a host name, an IPv4 address nor an IPv6 address in brackets"
            )));
        }
        Ok(Locator { host: host.to_owned(), port })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn problem(given: &str) -> String {
        match given.parse::<Locator>() {
            Ok(locator) => panic!("{given:?} parsed as {locator}"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn well_formed_locators_parse_and_print_as_given() {
        for given in ["tcp/10.77.0.1:7447", "tcp/robot-pc.local:7447", "tcp/[::1]:7447", "tcp/0.0.0.0:1"] {
            let locator: Locator = given.parse().unwrap();
            assert_eq!(locator.to_string(), given);
        }
        let locator: Locator = "tcp/10.77.0.1:7447".parse().unwrap();
        assert_eq!((locator.host(), locator.port()), ("10.77.0.1", 7447));
    }

    #[test]
    fn a_malformed_locator_says_what_is_wrong_and_what_was_given() {
        let cases = [
            ("10.0.0.1:7447", "no protocol"),
            ("udp/10.0.0.1:7447", "protocol \"udp\" is not supported"),
            ("tcp/10.0.0.1", "no port"),
            ("tcp/10.0.0.1:http", "port \"http\" is not a number"),
            ("tcp/10.0.0.1:0", "port \"0\" is not a number"),
            ("tcp/10.0.0.1:70000", "port \"70000\""),
            ("tcp/:7447", "host \"\""),
            ("tcp/[::1:7447", "host \"[::1\""),
            ("tcp/[zz]:7447", "host \"[zz]\""),
            ("tcp/robot pc:7447", "host \"robot pc\""),
        ];
        for (given, expected) in cases {
            let message = problem(given);
            assert!(message.contains(expected), "{given:?}: {message}");
            assert!(message.starts_with(&format!("link endpoint {given:?}: ")), "{message}");
            assert!(message.ends_with("expected tcp/HOST:PORT, e.g. tcp/192.168.1.20:7447"), "{message}");
        }
    }
}

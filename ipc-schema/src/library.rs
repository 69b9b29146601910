//! Which library an LTM serves: a content digest of its OACs and scenarios, so
//! that an LTM replica on another host can be checked against the robot's.
//!
//! The digest is 64-bit FNV-1a over each OAC's and each scenario's postcard
//! encoding, in name order: the same library loaded from files that differ only
//! in layout, key order or whitespace has the same digest, and any change to a
//! definition changes it. It catches a replica that serves another library by
//! mistake; it is a fingerprint, not a security property (no hashing crate is
//! pulled in for ten lines).

use iceoryx2::prelude::ZeroCopySend;

use crate::docs::{ActionDefinition, ScenarioDefinition};

const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
const FNV_PRIME: u64 = 0x0100_0000_01b3;

/// 64-bit FNV-1a of `bytes`, continued from `hash` (start from [`fnv1a_start`]).
pub fn fnv1a(mut hash: u64, bytes: &[u8]) -> u64 {
    for byte in bytes {
        hash ^= u64::from(*byte);
        hash = hash.wrapping_mul(FNV_PRIME);
    }
    hash
}

/// The FNV-1a offset basis: the hash of nothing.
pub const fn fnv1a_start() -> u64 {
    FNV_OFFSET
}

/// The digest of a library: its OACs and scenarios, each list in name order.
pub fn library_digest<'a>(
    oacs: impl IntoIterator<Item = &'a ActionDefinition>,
    scenarios: impl IntoIterator<Item = &'a ScenarioDefinition>,
) -> u64 {
    let mut hash = fnv1a_start();
    let mut add = |kind: &[u8], bytes: Vec<u8>| {
        hash = fnv1a(hash, kind);
        hash = fnv1a(hash, &(bytes.len() as u64).to_le_bytes());
        hash = fnv1a(hash, &bytes);
    };
    for oac in oacs {
        // Encoding a plain struct of strings, numbers and vectors cannot fail.
        add(b"oac", postcard::to_allocvec(oac).unwrap_or_default());
    }
    for scenario in scenarios {
        add(b"scenario", postcard::to_allocvec(scenario).unwrap_or_default());
    }
    hash
}

/// What library the group's LTM serves, on
/// [`LTM_ABOUT`](crate::services::LTM_ABOUT).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend, serde::Serialize, serde::Deserialize)]
#[repr(C)]
#[type_name("spoac.v1.LtmAbout")]
pub struct LtmAbout {
    /// [`library_digest`] of the library.
    pub digest: u64,
    /// OACs in it.
    pub oacs: u32,
    /// Scenarios in it.
    pub scenarios: u32,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a_matches_the_published_test_vectors() {
        assert_eq!(fnv1a(fnv1a_start(), b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a(fnv1a_start(), b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(fnv1a(fnv1a_start(), b"foobar"), 0x8594_4171_f739_67e8);
    }
}

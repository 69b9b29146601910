//! What a host's link (`spoac link`) says about itself on
//! [`LINK_STATUS`](crate::services::LINK_STATUS), once a second: whether the
//! other host is connected and, for each service it carries, how many samples
//! it saw from this host's publishers and from the other host's, and when the
//! newest from the other host arrived (this host's monotonic clock), and
//! whether the other host offers it with another payload type.

use iceoryx2::prelude::ZeroCopySend;

use crate::Name;

/// Services one [`LinkStatus`] describes (every cross-host service fits).
pub const LINK_MAX_SERVICES: usize = 12;

/// One service a link carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v1.LinkService")]
pub struct LinkService {
    /// The path under the group (`cea/snapshot`).
    pub path: Name,
    /// Samples seen from this host's publishers.
    pub local_samples: u64,
    /// Samples seen from the other host's (the link's own publisher here).
    pub remote_samples: u64,
    /// When the newest of the other host's arrived (`monotonic_ns`); 0: never.
    pub newest_remote_ns: u64,
    /// 1 when the tunnel has a bridge for the service and its wake event.
    pub bridged: u32,
    /// 1 when the other host offers the service with another payload type
    /// (another schema version): no sample of it crosses. (0 and unnamed
    /// before this field; the layout is the same.)
    pub disputed: u32,
}

impl LinkService {
    /// A service with nothing seen yet.
    pub fn new(path: Name) -> LinkService {
        LinkService { path, local_samples: 0, remote_samples: 0, newest_remote_ns: 0, bridged: 0, disputed: 0 }
    }
}

/// A link's state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v1.LinkStatus")]
pub struct LinkStatus {
    /// Increments with every sample.
    pub sequence: u64,
    /// When it was published (`monotonic_ns`).
    pub timestamp_ns: u64,
    /// Zenoh sessions to the other host open now.
    pub peers: u32,
    /// Services in `services`.
    pub count: u32,
    /// The first `count` are the services carried.
    pub services: [LinkService; LINK_MAX_SERVICES],
}

impl LinkStatus {
    /// The services carried.
    pub fn services(&self) -> &[LinkService] {
        &self.services[..(self.count as usize).min(LINK_MAX_SERVICES)]
    }
}
const _: () = assert!(crate::services::CROSS_HOST_PATHS.len() <= LINK_MAX_SERVICES);

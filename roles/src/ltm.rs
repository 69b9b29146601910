//! The `spoac ltm` role: serves a loaded [`Library`] on the group's `ltm/query`
//! (postcard bytes: getScenario, getAction, …) and `ltm/action-config` (fixed
//! size: getActionConfig, answered in place) services.
//!
//! [`LtmRole::open`] loads the library and refuses to start when it has problems
//! ([`LtmError::Problems`] carries the report). Serving sleeps on an iceoryx2
//! waitset over both servers' wake-up listeners and wakes when a client notifies
//! (or every [`IDLE_WAKE`] to look at the stop flag); it never spins.
//!
//! With an episode file (`--episodes FILE`) the LTM is also the robot's
//! episodic memory ([`spoac_episodes`]): it pairs the configuration requests it
//! answers with the executive's `cea/events` (and the planner's `plan/events`
//! for the task) into episodes, hands them to a writer thread, and answers
//! `getReliability` from the counts of every episode in the file. A file that
//! cannot be written never stops the LTM: the loss is counted and reported.

use core::sync::atomic::{AtomicBool, Ordering};
use core::time::Duration;
use std::path::PathBuf;

use spoac_episodes::{EpisodeBuilder, EpisodeStore, EpisodeWriter, Reliability, RuleRecord, WriterStats};
use spoac_ipc_schema::docs::{self, LtmRequest, LtmResponse};
use spoac_ipc_schema::iceoryx2::prelude::{CallbackProgression, SignalHandlingMode, WaitSetBuilder};
use spoac_ipc_schema::iceoryx2::waitset::{WaitSet, WaitSetAttachmentError, WaitSetCreateError, WaitSetRunError};
use spoac_ipc_schema::services::{self, CEA_EVENTS, LTM_ACTION_CONFIG, LTM_QUERY, PLAN_EVENTS};
use spoac_ipc_schema::{
    ActionConfigRequest, ActionConfigResponse, CeaEvent, InPlace, Ipc, LtmAbout, PlannerEvent, PortError, RpcServer,
    TopicPublisher, TopicSubscriber, Transport, TransportError, respond_bytes, respond_in_place,
};
use spoac_memory::{Library, LibraryError, Report};

use crate::role::Role;

/// Longest sleep between two looks at the stop flag when no request comes.
pub const IDLE_WAKE: Duration = Duration::from_millis(100);

/// How often the LTM says again on `ltm/about` what library it serves. History
/// reaches a late subscriber on this host, but not across a link: a planner's
/// host that connects later gets the next sample.
pub const ABOUT_PERIOD: Duration = Duration::from_secs(1);

/// What `spoac ltm` was asked to serve.
#[derive(Debug, Clone, Default)]
pub struct LtmOptions {
    /// Library directory; `None` = [`spoac_memory::default_library_dir`].
    pub library: Option<PathBuf>,
    /// Episode file to record into and serve statistics from; `None` = no episodic memory.
    pub episodes: Option<PathBuf>,
    /// The run's name in the episode file; `None` = `<group>@<unix ms>.<pid>`.
    pub run: Option<String>,
    /// A replica on a planner's host: serves the library but does not publish
    /// `ltm/about`, which there carries the robot's LTM's digest (`spoac link`).
    pub replica: bool,
}

/// Counters of a service run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ServiceStats {
    /// `ltm/query` requests answered.
    pub queries: u64,
    /// `ltm/action-config` requests answered.
    pub action_configs: u64,
    /// Responses that could not be delivered (the client left, no loan available).
    pub failed_responses: u64,
    /// Times the loop woke up.
    pub wakeups: u64,
    /// Episodes that ended (recorded or lost).
    pub episodes: u64,
    /// Episodes committed to the episode file.
    pub episodes_committed: u64,
    /// Episodes lost (the writer's buffer was full, or the file failed to the end).
    pub episodes_lost: u64,
    /// `cea/events` the LTM missed (gaps in their sequence numbers).
    pub events_missed: u64,
}

impl core::fmt::Display for ServiceStats {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "{} queries, {} action configurations, {} failed responses, {} wake-ups",
            self.queries, self.action_configs, self.failed_responses, self.wakeups
        )?;
        if self.episodes > 0 || self.episodes_lost > 0 {
            write!(
                f,
                "; {} episodes, {} committed, {} lost, {} executive events missed",
                self.episodes, self.episodes_committed, self.episodes_lost, self.events_missed
            )?;
        }
        Ok(())
    }
}

/// The LTM could not start or its ports failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LtmError {
    /// The library directory could not be read.
    #[error("cannot load the LTM library {}", dir.display())]
    Load {
        /// The directory.
        dir: PathBuf,
        /// What went wrong.
        #[source]
        source: LibraryError,
    },
    /// The library has problems; the report lists them (`spoac validate` checks it).
    #[error("the LTM library {} has problems:\n{report}", report.dir.display())]
    Problems {
        /// Every problem found.
        report: Box<Report>,
    },
    /// Opening a server failed (schema mismatch, a second LTM).
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// Receiving a request failed.
    #[error("receiving from {service} failed")]
    Receive {
        /// The full service name.
        service: String,
        /// The port error.
        #[source]
        source: PortError,
    },
    /// The waitset could not be created.
    #[error("cannot create the waitset")]
    WaitSetCreate(#[source] WaitSetCreateError),
    /// A server's listener could not be attached to the waitset.
    #[error("cannot attach {service} to the waitset")]
    WaitSetAttach {
        /// The full service name.
        service: String,
        /// iceoryx2's error.
        #[source]
        source: WaitSetAttachmentError,
    },
    /// Waiting on the waitset failed.
    #[error("waiting on the waitset failed")]
    WaitSetRun(#[source] WaitSetRunError),
    /// The first `ltm/about` sample could not be published.
    #[error("cannot publish what library this is on ltm/about")]
    About {
        /// The port error.
        #[source]
        source: PortError,
    },
    /// The episode writer's thread could not be started.
    #[error("cannot start the episode writer for {}", path.display())]
    EpisodeWriter {
        /// The episode file.
        path: PathBuf,
        /// The thread spawn error.
        #[source]
        source: std::io::Error,
    },
}

/// The two servers of the LTM role.
pub struct LtmServers {
    query: RpcServer<[u8], [u8]>,
    config: RpcServer<ActionConfigRequest, ActionConfigResponse>,
}

impl core::fmt::Debug for LtmServers {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("LtmServers")
            .field("query", &self.query.service())
            .field("config", &self.config.service())
            .finish()
    }
}

impl LtmServers {
    /// Opens `ltm/query` and `ltm/action-config` on `transport`.
    pub fn open(transport: &Transport) -> Result<LtmServers, LtmError> {
        Ok(LtmServers { query: transport.byte_server(&LTM_QUERY)?, config: transport.server(&LTM_ACTION_CONFIG)? })
    }

    /// Answers every request waiting on both servers; returns how many.
    pub fn serve_pending(
        &self,
        library: &Library,
        mut memory: Option<&mut EpisodeMemory>,
        stats: &mut ServiceStats,
    ) -> Result<usize, LtmError> {
        let mut served = 0;
        loop {
            let mut progress = false;
            let received = self
                .query
                .receive_bytes()
                .map_err(|source| LtmError::Receive { service: self.query.service().to_owned(), source })?;
            if let Some(request) = received {
                let answer = match (&memory, docs::decode::<LtmRequest>(request.payload())) {
                    (Some(memory), Ok(LtmRequest::GetReliability)) => {
                        docs::encode(&memory.answer_reliability()).unwrap_or_default()
                    }
                    _ => library.answer_bytes(request.payload()),
                };
                match respond_bytes(&request, &answer) {
                    Ok(()) => stats.queries += 1,
                    Err(_) => stats.failed_responses += 1,
                }
                served += 1;
                progress = true;
            }
            let received = self
                .config
                .receive()
                .map_err(|source| LtmError::Receive { service: self.config.service().to_owned(), source })?;
            if let Some(request) = received {
                // The answer the executive waits for goes first; the episodic
                // memory takes a copy of it afterwards.
                let mut answered: Option<ActionConfigResponse> = None;
                let sent = respond_in_place(&request, |slot| {
                    match memory.as_deref() {
                        // Where several rules hold, the one that has worked best.
                        Some(memory) => {
                            library.action_config_ranked(request.payload(), slot, &|oac, rule| {
                                memory.rules.score(oac, rule)
                            });
                        }
                        None => {
                            library.action_config(request.payload(), slot);
                        }
                    }
                    if memory.is_some() {
                        // SAFETY: `action_config` wrote the whole response.
                        answered = Some(unsafe { *slot.assume_init_ref() });
                    }
                    // SAFETY: `action_config` writes the whole response into `slot`.
                    unsafe { InPlace::written() }
                });
                if let (Some(memory), Some(response)) = (memory.as_deref_mut(), answered.as_ref()) {
                    memory.builder.on_config(request.payload(), response);
                }
                match sent {
                    Ok(()) => stats.action_configs += 1,
                    Err(_) => stats.failed_responses += 1,
                }
                served += 1;
                progress = true;
            }
            if !progress {
                return Ok(served);
            }
        }
    }

    /// Drops the wake-ups received so far (before serving, so that a request that
    /// arrives while serving wakes the next wait).
    fn clear_wakeups(&self) {
        let _ = self.query.listener().try_wait(|_| {});
        let _ = self.config.listener().try_wait(|_| {});
    }
}

/// The LTM's episodic memory: the builder, the writer and the counts it serves.
pub struct EpisodeMemory {
    path: PathBuf,
    builder: EpisodeBuilder,
    writer: EpisodeWriter,
    reliability: Reliability,
    rules: RuleRecord,
    cea_events: TopicSubscriber<CeaEvent>,
    plan_events: TopicSubscriber<PlannerEvent>,
    /// Episodes in the file when it was opened, or why it could not be.
    opened: Result<u64, String>,
    ended: u64,
}

impl core::fmt::Debug for EpisodeMemory {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("EpisodeMemory")
            .field("path", &self.path)
            .field("run", &self.builder.run())
            .finish_non_exhaustive()
    }
}

impl EpisodeMemory {
    /// Opens the episode file (or keeps trying, if it cannot) and subscribes to
    /// the executive's and the planner's events.
    pub fn open(path: &std::path::Path, run: &str, transport: &Transport) -> Result<EpisodeMemory, LtmError> {
        let cea_events = transport.subscriber(&CEA_EVENTS)?;
        let plan_events = transport.subscriber(&PLAN_EVENTS)?;
        let (store, (reliability, rules), opened) = match EpisodeStore::open(path) {
            Ok(store) => {
                let count = store.count(&spoac_episodes::Filter::default()).unwrap_or(0);
                // A row that does not read back (a hand-edited file) costs the
                // planner its history, not the file its new episodes.
                let tables = spoac_episodes::counts(&store).unwrap_or_else(|e| {
                    tracing::warn!("ltm: {e}; the planner and the rules start without the file's counts");
                    Default::default()
                });
                (Some(store), tables, Ok(count))
            }
            Err(e) => {
                tracing::warn!("ltm: {e}; episodes are kept in memory and counted as lost when the buffer fills");
                (None, Default::default(), Err(e.to_string()))
            }
        };
        let writer = EpisodeWriter::start(path, store)
            .map_err(|source| LtmError::EpisodeWriter { path: path.to_path_buf(), source })?;
        Ok(EpisodeMemory {
            path: path.to_path_buf(),
            builder: EpisodeBuilder::new(run),
            writer,
            reliability,
            rules,
            cea_events,
            plan_events,
            opened,
            ended: 0,
        })
    }

    /// Reads every event waiting; records the episodes they end.
    pub fn take_events(&mut self) {
        while let Ok(Some(event)) = self.plan_events.receive() {
            self.builder.on_planner_event(&event);
        }
        while let Ok(Some(event)) = self.cea_events.receive() {
            if let Some(episode) = self.builder.on_event(&event) {
                self.ended += 1;
                self.reliability.add(&episode);
                self.rules.add(&episode);
                self.writer.record(episode);
            }
        }
    }

    fn answer_reliability(&self) -> LtmResponse {
        LtmResponse::Reliability { recording: true, rows: self.reliability.rows() }
    }

    /// What the ready line says about the file.
    pub fn describe(&self) -> String {
        match &self.opened {
            Ok(count) => format!(
                "episodes {} ({count} stored, schema v{}, run {})",
                self.path.display(),
                spoac_episodes::SCHEMA_VERSION,
                self.builder.run()
            ),
            Err(e) => format!("episodes NOT WRITTEN YET ({e})"),
        }
    }

    /// Stops the writer after it committed what it could.
    pub fn finish(self, stats: &mut ServiceStats) -> WriterStats {
        let written = self.writer.finish();
        stats.episodes = self.ended;
        stats.episodes_committed = written.committed;
        stats.episodes_lost = written.lost;
        stats.events_missed = self.builder.events_missed();
        written
    }
}

/// The `spoac ltm` process: a clean library on its two servers.
pub struct LtmRole {
    library: Library,
    dir: PathBuf,
    group: String,
    servers: LtmServers,
    waitset: WaitSet<Ipc>,
    memory: Option<EpisodeMemory>,
    /// What library this is; published on `ltm/about` unless a replica.
    about: LtmAbout,
    /// `ltm/about` (history 1); `None` for a replica.
    about_publisher: Option<TopicPublisher<LtmAbout>>,
}

impl core::fmt::Debug for LtmRole {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("LtmRole").field("dir", &self.dir).field("servers", &self.servers).finish_non_exhaustive()
    }
}

impl LtmRole {
    /// Loads the library `options` name; refuses one with problems.
    pub fn load(options: &LtmOptions) -> Result<(PathBuf, Library), LtmError> {
        let dir = options.library.clone().unwrap_or_else(spoac_memory::default_library_dir);
        let loaded = Library::load(&dir).map_err(|source| LtmError::Load { dir: dir.clone(), source })?;
        let library = loaded.into_clean().map_err(|report| LtmError::Problems { report: Box::new(report) })?;
        Ok((dir, library))
    }

    /// The library served.
    pub fn library(&self) -> &Library {
        &self.library
    }
}

impl Role for LtmRole {
    const NAME: &'static str = "ltm";
    const TRANSPORT: spoac_ipc_schema::Role = spoac_ipc_schema::Role::Ltm;
    type Options = LtmOptions;
    type Summary = ServiceStats;
    type Error = LtmError;

    fn open(options: LtmOptions, transport: &Transport) -> Result<LtmRole, LtmError> {
        let (dir, library) = LtmRole::load(&options)?;
        let servers = LtmServers::open(transport)?;
        let waitset = WaitSetBuilder::new()
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<Ipc>()
            .map_err(LtmError::WaitSetCreate)?;
        let memory = match &options.episodes {
            Some(path) => {
                let run = options.run.clone().unwrap_or_else(|| default_run(transport.group()));
                Some(EpisodeMemory::open(path, &run, transport)?)
            }
            None => None,
        };
        let about = library.about();
        let about_publisher = if options.replica {
            None
        } else {
            let publisher = transport.publisher(&services::LTM_ABOUT)?;
            // History 1 keeps it for planners that start later on this host;
            // `serve` says it again every ABOUT_PERIOD for the other host's.
            publisher.publish(about).map_err(|source| LtmError::About { source })?;
            Some(publisher)
        };
        Ok(LtmRole {
            library,
            dir,
            group: transport.group().to_owned(),
            servers,
            waitset,
            memory,
            about,
            about_publisher,
        })
    }

    fn ready_detail(&self) -> String {
        let oacs = self.library.oac_names().count();
        let scenarios = self.library.scenario_names().count();
        let episodes = self.memory.as_ref().map(|m| format!(", {}", m.describe())).unwrap_or_default();
        let replica = if self.about_publisher.is_none() { ", a replica" } else { "" };
        format!(
            "group {}, library {} ({oacs} OACs, {scenarios} scenario(s), digest {:016x}){replica}{episodes}",
            self.group,
            self.dir.display(),
            self.about.digest
        )
    }

    fn serve(mut self, stop: &AtomicBool) -> Result<ServiceStats, LtmError> {
        let LtmRole { library, servers, waitset, memory, about_publisher, about, .. } = &mut self;
        let self_about = *about;
        let _query_guard = waitset
            .attach_notification(servers.query.listener())
            .map_err(|source| LtmError::WaitSetAttach { service: servers.query.service().to_owned(), source })?;
        let _config_guard = waitset
            .attach_notification(servers.config.listener())
            .map_err(|source| LtmError::WaitSetAttach { service: servers.config.service().to_owned(), source })?;
        let mut stats = ServiceStats::default();
        let mut next_about = std::time::Instant::now() + ABOUT_PERIOD;
        while !stop.load(Ordering::SeqCst) {
            servers.clear_wakeups();
            // Events first: a configuration answered now belongs to an OAC that
            // has not ended yet.
            if let Some(memory) = memory.as_mut() {
                memory.take_events();
            }
            servers.serve_pending(library, memory.as_mut(), &mut stats)?;
            // A subscriber that came since gets the history sample now, and
            // every ABOUT_PERIOD the sample again (for the other host's).
            if let Some(about) = about_publisher {
                let sent = if std::time::Instant::now() >= next_about {
                    next_about += ABOUT_PERIOD;
                    about.publish(self_about).map(|_| ())
                } else {
                    about.update_connections()
                };
                if let Err(e) = sent {
                    tracing::warn!("ltm: ltm/about: {e}");
                }
            }
            // Returns on a wake-up, after IDLE_WAKE, or when a signal interrupts it.
            waitset
                .wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, IDLE_WAKE)
                .map_err(LtmError::WaitSetRun)?;
            stats.wakeups += 1;
        }
        if let Some(mut memory) = memory.take() {
            memory.take_events();
            let written = memory.finish(&mut stats);
            tracing::info!("ltm: {written}");
        }
        Ok(stats)
    }
}

/// `<group>@<unix ms>.<pid>`: one LTM life.
fn default_run(group: &str) -> String {
    let since_epoch = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap_or_default();
    format!("{group}@{}.{}", since_epoch.as_millis(), std::process::id())
}

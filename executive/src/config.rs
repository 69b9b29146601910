//! Configuration sources for the executive: building a getActionConfig request
//! from STM, and [`LocalLtm`], long-term memory in the same process (tests,
//! deterministic in-process runs). The process uses the I/O thread's source,
//! which sends the same requests to `spoac ltm` over iceoryx2.

use core::mem::MaybeUninit;

use spoac_ipc_schema::keys::ids;
use spoac_ipc_schema::{ActionConfigRequest, ActionConfigResponse, OacInstance, StmSnapshot};
use spoac_memory::{Library, Stm};
use spoac_perception::PerceptionChain;

use crate::cea::{ConfigSource, Perception};
use crate::handoff::as_uninit;

/// Answers a [`LocalLtm`] keeps before the executive polls them.
pub const LOCAL_LTM_PENDING: usize = 4;

/// Writes the parameter objects' and `self`'s STM data into a request. Objects
/// that are not in STM are left out (the LTM's rules then do not match them).
pub fn fill_request(request: &mut ActionConfigRequest, oac: &OacInstance, stm: &Stm) {
    for param in oac.params() {
        push_object(request, stm, param.as_str());
    }
    push_object(request, stm, ids::SELF);
}

fn push_object(request: &mut ActionConfigRequest, stm: &Stm, id: &str) {
    if request.object(id).is_some() {
        return; // the same object twice among the parameters
    }
    if let Some(object) = stm.object(id)
        && let Ok(slot) = request.push_object(*object.id())
    {
        *slot = *object;
    }
}

/// [`fill_request`] from a published snapshot instead of the live STM (the I/O
/// thread fetching a commanded OAC's configuration ahead of the loop).
pub fn fill_request_from_snapshot(request: &mut ActionConfigRequest, oac: &OacInstance, snapshot: &StmSnapshot) {
    let mut push = |id: &str| {
        if request.object(id).is_some() {
            return;
        }
        if let Some(object) = snapshot.object(id)
            && let Ok(slot) = request.push_object(*object.id())
        {
            *slot = *object;
        }
    };
    for param in oac.params() {
        push(param.as_str());
    }
    push(ids::SELF);
}

/// Long-term memory in the executive's own process: answers each request at once
/// (the executive still only sees the answer when it polls).
pub struct LocalLtm {
    library: Library,
    request: Box<ActionConfigRequest>,
    answers: [Option<ActionConfigResponse>; LOCAL_LTM_PENDING],
    /// Requests to ignore (simulates an LTM that does not answer); for tests.
    pub silent: bool,
    /// Hold the answers back and say so (a stopped LTM process whose requests the
    /// I/O thread sends again when it is back); for tests.
    pub gone: bool,
    held: [Option<ActionConfigResponse>; LOCAL_LTM_PENDING],
}

impl core::fmt::Debug for LocalLtm {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("LocalLtm").field("library", &self.library.dir()).finish()
    }
}

impl LocalLtm {
    /// Serves `library`.
    pub fn new(library: Library) -> LocalLtm {
        LocalLtm {
            library,
            request: ActionConfigRequest::new_boxed(0, OacInstance::NONE),
            answers: [None; LOCAL_LTM_PENDING],
            silent: false,
            gone: false,
            held: [None; LOCAL_LTM_PENDING],
        }
    }

    /// The library.
    pub fn library(&self) -> &Library {
        &self.library
    }
}

impl ConfigSource for LocalLtm {
    fn request(&mut self, request_id: u64, oac: &OacInstance, stm: &Stm, _now_ns: u64) -> bool {
        let free = (0..LOCAL_LTM_PENDING).find(|&i| self.answers[i].is_none() && self.held[i].is_none());
        let Some(index) = free else {
            return false;
        };
        if self.silent {
            return true;
        }
        // Reuse the boxed request: re-initialise it in place.
        let request = ActionConfigRequest::init(as_uninit(&mut self.request), request_id, *oac);
        fill_request(request, oac, stm);
        let mut answer = MaybeUninit::uninit();
        let answer = *self.library.action_config(request, &mut answer);
        if self.gone {
            self.held[index] = Some(answer);
        } else {
            self.answers[index] = Some(answer);
        }
        true
    }

    fn poll(&mut self) -> Option<ActionConfigResponse> {
        if !self.gone {
            for (held, answer) in self.held.iter_mut().zip(self.answers.iter_mut()) {
                if held.is_some() && answer.is_none() {
                    *answer = held.take();
                }
            }
        }
        self.answers.iter_mut().find(|a| a.is_some()).and_then(Option::take)
    }

    fn absent(&self) -> bool {
        self.gone
    }
}

impl Perception for PerceptionChain {
    fn start(&mut self, stm: &mut Stm, now_ns: u64) {
        // Failures are counted by the chain (`errors`) and show up in STM as missing facts.
        let _ = PerceptionChain::start(self, stm, now_ns);
    }

    fn perceive(&mut self, frame: &spoac_ipc_schema::SensorFrame, stm: &mut Stm, now_ns: u64) {
        let _ = PerceptionChain::perceive(self, frame, stm, now_ns);
    }
}

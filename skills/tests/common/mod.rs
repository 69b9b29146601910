//! The in-process harness of the World tests: the simulated kitchen
//! (`spoac_sim::World`), the thesis's perception handler chain into an STM
//! with the `make-drink` decay horizons, the shipped ARMAR-III long-term memory for
//! each OAC's action and configuration, and a skill ticked in between — per tick:
//! sense → handler chain → skill tick → world step, as the executive's loop does.

#![allow(dead_code)] // each test file uses part of the harness

use core::mem::MaybeUninit;

use spoac_ipc_schema::alloc_audit::thread_allocations;
use spoac_ipc_schema::keys::ids;
use spoac_ipc_schema::{
    ActionConfigRequest, ActionConfigResponse, ActionOutcome, ConfigStatus, FailureReason, MotorCommand, Name,
    OacInstance, SensorFrame,
};
use spoac_memory::{BUILTIN_LIBRARY_DIR, Library, Stm, decay_table};
use spoac_perception::PerceptionChain;
use spoac_sim::{FaultSchedule, Layout, World, WorldConfig};
use spoac_skills::{Action, ActionContext, Skill, Status};

/// How an OAC ended in the harness.
#[derive(Debug, Clone, Copy, PartialEq)]
#[allow(clippy::large_enum_variant)] // test code; Status carries an OacInstance
pub enum Outcome {
    /// `start` refused it.
    Refused(FailureReason),
    /// Ran and ended with this status (`Succeeded` or `Failed`).
    Ended(Status),
    /// Still running after the tick budget: a hang, reported loudly by the tests.
    Hung,
}

/// Kitchen + perception + LTM + the skill being run.
pub struct Kitchen {
    pub world: World,
    pub chain: PerceptionChain,
    pub stm: Stm,
    pub frame: SensorFrame,
    pub motor: MotorCommand,
    pub library: Library,
    next_instance: u64,
    /// Ticks run so far by [`Kitchen::run`].
    pub ticks: u64,
    /// Heap allocations made inside the skills' `start`, `tick` and hooks (counted
    /// when the test binary installs `CountingAllocator`; zero otherwise).
    pub skill_allocations: u64,
    /// Skill calls measured.
    pub skill_calls: u64,
}

impl Kitchen {
    /// The preset layout, no faults, seed 1.
    pub fn preset(name: &str) -> Kitchen {
        Kitchen::with(Layout::preset(name).unwrap(), "")
    }

    /// A layout with a fault spec (`spoac sim --faults` syntax, "" for none).
    pub fn with(layout: Layout, faults: &str) -> Kitchen {
        let faults = if faults.is_empty() { FaultSchedule::new() } else { FaultSchedule::parse(faults).unwrap() };
        let world = World::new(WorldConfig { seed: 1, faults, ..WorldConfig::with_layout(layout) }).unwrap();
        let library = Library::load(BUILTIN_LIBRARY_DIR).unwrap().into_clean().expect("shipped library is clean");
        let decay = decay_table(library.scenario("make-drink").unwrap()).unwrap();
        let mut kitchen = Kitchen {
            world,
            chain: PerceptionChain::thesis(),
            stm: Stm::new(decay),
            frame: SensorFrame::EMPTY,
            motor: MotorCommand::HOLD,
            library,
            next_instance: 1,
            ticks: 0,
            skill_allocations: 0,
            skill_calls: 0,
        };
        let now = kitchen.world.time_ns();
        kitchen.chain.start(&mut kitchen.stm, now).unwrap();
        kitchen.sense();
        kitchen
    }

    /// Sense and run the handler chain into STM (the first half of a tick).
    pub fn sense(&mut self) {
        self.world.sense(&mut self.frame);
        let now = self.world.time_ns();
        self.chain.perceive(&self.frame, &mut self.stm, now).unwrap();
    }

    /// One whole tick with `skill`: tick it, step the world with the command, sense.
    pub fn tick(&mut self, skill: &mut Skill) -> Status {
        let now_ns = self.world.time_ns();
        let mut ctx = ActionContext {
            stm: &mut self.stm,
            sensors: &self.frame,
            motor: &mut self.motor,
            now_ns,
            tick: self.world.tick(),
        };
        let before = thread_allocations();
        let status = skill.tick(&mut ctx);
        self.skill_allocations += thread_allocations() - before;
        self.skill_calls += 1;
        self.motor.tick = self.world.tick();
        self.world.step(&self.motor);
        self.sense();
        self.ticks += 1;
        status
    }

    /// Steps the world `n` ticks under the current (hold) command.
    pub fn idle(&mut self, n: u32) {
        for _ in 0..n {
            self.world.step(&self.motor);
            self.sense();
        }
    }

    /// An OAC instance with a fresh id.
    pub fn oac(&mut self, name: &str, params: &[&str]) -> OacInstance {
        self.next_instance += 1;
        OacInstance::new(self.next_instance, name, params).unwrap()
    }

    /// getActionConfig from the shipped library, with the parameter objects' and
    /// `self`'s STM data in the request, as the executive sends it.
    pub fn config(&self, oac: &OacInstance) -> ActionConfigResponse {
        let mut request = ActionConfigRequest::new_boxed(oac.instance_id, *oac);
        let self_id = Name::new(ids::SELF).unwrap();
        for id in oac.params().iter().chain(core::iter::once(&self_id)) {
            if let Some(object) = self.stm.object(id.as_str())
                && request.object(id.as_str()).is_none()
            {
                *request.push_object(*id).unwrap() = *object;
            }
        }
        let mut slot = MaybeUninit::uninit();
        let response = *self.library.action_config(&request, &mut slot);
        assert!(
            matches!(response.status, ConfigStatus::Matched | ConfigStatus::Default),
            "LTM cannot configure {oac}: {:?}",
            response.status
        );
        response
    }

    /// Runs an OAC to its end like the executive: configuration from LTM, the skill
    /// by its action name, ticks until it ends; a yielded sub-OAC runs first and is
    /// reported back. At most `max_ticks` ticks in all.
    pub fn run(&mut self, name: &str, params: &[&str], max_ticks: u32) -> Outcome {
        let oac = self.oac(name, params);
        self.run_instance(&oac, max_ticks)
    }

    /// Configures and starts the skill of an OAC, for a test that ticks it itself.
    pub fn start(&mut self, name: &str, params: &[&str]) -> Result<Skill, FailureReason> {
        let oac = self.oac(name, params);
        self.start_instance(&oac)
    }

    fn start_instance(&mut self, oac: &OacInstance) -> Result<Skill, FailureReason> {
        let config = self.config(oac);
        let mut skill = Skill::for_action(config.action.as_str())
            .unwrap_or_else(|| panic!("no skill for action {} of {oac}", config.action));
        let now_ns = self.world.time_ns();
        let mut ctx = ActionContext {
            stm: &mut self.stm,
            sensors: &self.frame,
            motor: &mut self.motor,
            now_ns,
            tick: self.world.tick(),
        };
        let before = thread_allocations();
        let started = skill.start(oac, &config, &mut ctx);
        self.skill_allocations += thread_allocations() - before;
        self.skill_calls += 1;
        started?;
        Ok(skill)
    }

    /// Ticks a started skill until `until(&skill)` holds; panics if it ends first
    /// or `max_ticks` pass.
    pub fn tick_until(&mut self, skill: &mut Skill, max_ticks: u32, until: impl Fn(&Skill) -> bool) {
        for _ in 0..max_ticks {
            if until(skill) {
                return;
            }
            let status = self.tick(skill);
            assert_eq!(status, Status::Running, "ended before the awaited state");
        }
        panic!("awaited state not reached in {max_ticks} ticks");
    }

    /// Ticks a started skill to its end (no yields expected).
    pub fn finish(&mut self, skill: &mut Skill, max_ticks: u32) -> Outcome {
        for _ in 0..max_ticks {
            match self.tick(skill) {
                Status::Running => {}
                ended => return Outcome::Ended(ended),
            }
        }
        Outcome::Hung
    }

    fn run_instance(&mut self, oac: &OacInstance, max_ticks: u32) -> Outcome {
        let mut skill = match self.start_instance(oac) {
            Ok(skill) => skill,
            Err(reason) => return Outcome::Refused(reason),
        };
        let deadline = self.ticks + u64::from(max_ticks);
        while self.ticks < deadline {
            match self.tick(&mut skill) {
                Status::Running => {}
                Status::Yield(sub) => {
                    let budget = (deadline - self.ticks) as u32;
                    let (outcome, reason) = match self.run_instance(&sub, budget) {
                        Outcome::Ended(Status::Succeeded) => (ActionOutcome::Succeeded, FailureReason::None),
                        Outcome::Ended(Status::Failed(r)) | Outcome::Refused(r) => (ActionOutcome::Failed, r),
                        Outcome::Hung => return Outcome::Hung,
                        Outcome::Ended(other) => panic!("sub-OAC {sub} ended with {other:?}"),
                    };
                    if outcome != ActionOutcome::Succeeded {
                        eprintln!("sub-OAC {sub} of {oac} failed: {reason}");
                    }
                    let before = thread_allocations();
                    skill.sub_oac_finished(outcome, reason);
                    self.skill_allocations += thread_allocations() - before;
                }
                ended => return Outcome::Ended(ended),
            }
        }
        Outcome::Hung
    }

    /// Runs an OAC and asserts it succeeds.
    pub fn must(&mut self, name: &str, params: &[&str]) {
        let outcome = self.run(name, params, 3000);
        assert_eq!(
            outcome,
            Outcome::Ended(Status::Succeeded),
            "{name}{params:?} at tick {}: door {:.2}, hands {:?}",
            self.world.tick(),
            self.world.fridge_door_angle(),
            self.frame.hands
        );
    }

    /// Calls `pause`, then `resume`, on a started skill, measuring both.
    pub fn pause_and_resume(&mut self, skill: &mut Skill) {
        let now_ns = self.world.time_ns();
        let mut ctx = ActionContext {
            stm: &mut self.stm,
            sensors: &self.frame,
            motor: &mut self.motor,
            now_ns,
            tick: self.world.tick(),
        };
        let before = thread_allocations();
        skill.pause(&mut ctx);
        skill.resume(&mut ctx);
        self.skill_allocations += thread_allocations() - before;
        self.skill_calls += 2;
    }

    /// Calls `abort` on a started skill, measured.
    pub fn abort(&mut self, skill: &mut Skill) {
        let now_ns = self.world.time_ns();
        let mut ctx = ActionContext {
            stm: &mut self.stm,
            sensors: &self.frame,
            motor: &mut self.motor,
            now_ns,
            tick: self.world.tick(),
        };
        let before = thread_allocations();
        skill.abort(&mut ctx);
        self.skill_allocations += thread_allocations() - before;
        self.skill_calls += 1;
    }

    /// Whether STM has `key` = `Bool(true)` on `id`.
    pub fn believes(&self, id: &str, key: &str) -> bool {
        self.stm.bool(id, key) == Some(true)
    }

    /// `key` on `id` as a reference name.
    pub fn reference(&self, id: &str, key: &str) -> Option<String> {
        self.stm.reference(id, key).map(|n| n.as_str().to_owned())
    }
}

/// Shorthand for the expected ending.
pub fn succeeded() -> Outcome {
    Outcome::Ended(Status::Succeeded)
}

/// Shorthand for a detected failure.
pub fn failed(reason: FailureReason) -> Outcome {
    Outcome::Ended(Status::Failed(reason))
}

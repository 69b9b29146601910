//! Short-term memory (thesis 4.3): the executive's model of the world, a fixed set
//! of objects with key → value properties, written by perception handlers and
//! skills and read by everyone.
//!
//! Every write stamps the property with the writer's time and gives it the decay
//! horizon of its key (see [`DecayTable`]); a fact that is not re-perceived within
//! its horizon reads as unknown through [`Stm::fresh_value`] and is exported as
//! stale to the planner. The store never grows: all storage is allocated by
//! [`Stm::new`], and every later operation (including writing a snapshot) is
//! allocation-free.

use core::mem::MaybeUninit;

use spoac_ipc_schema::{CapacityError, Name, StmObject, StmSnapshot, Value};

/// Keys whose decay horizon can be configured.
pub const DECAY_TABLE_CAPACITY: usize = 32;

/// A short-term-memory operation failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum StmError {
    /// A capacity (objects, properties, name length) would be exceeded.
    #[error(transparent)]
    Capacity(#[from] CapacityError),
    /// No object of that id.
    #[error("no STM object {0}")]
    UnknownObject(Name),
}

/// Decay horizon per property key, in ms (0 = never decays). Keys not in the table
/// get the default horizon.
#[derive(Debug, Clone)]
pub struct DecayTable {
    default_ms: u32,
    entries: [(Name, u32); DECAY_TABLE_CAPACITY],
    len: usize,
}

impl DecayTable {
    /// A table where every key has `default_ms`.
    pub const fn new(default_ms: u32) -> DecayTable {
        DecayTable { default_ms, entries: [(Name::EMPTY, 0); DECAY_TABLE_CAPACITY], len: 0 }
    }

    /// Sets the horizon of `key`; fails past [`DECAY_TABLE_CAPACITY`] keys.
    pub fn set(&mut self, key: &str, horizon_ms: u32) -> Result<(), CapacityError> {
        let key = Name::new(key)?;
        if let Some(entry) = self.entries[..self.len].iter_mut().find(|(k, _)| *k == key) {
            entry.1 = horizon_ms;
            return Ok(());
        }
        if self.len == DECAY_TABLE_CAPACITY {
            return Err(CapacityError::Full { what: "decay table", capacity: DECAY_TABLE_CAPACITY });
        }
        self.entries[self.len] = (key, horizon_ms);
        self.len += 1;
        Ok(())
    }

    /// The horizon of `key`.
    pub fn horizon_ms(&self, key: &Name) -> u32 {
        self.entries[..self.len].iter().find(|(k, _)| k == key).map_or(self.default_ms, |(_, h)| *h)
    }
}

impl Default for DecayTable {
    /// Nothing decays.
    fn default() -> Self {
        DecayTable::new(0)
    }
}

/// The short-term memory: at most [`STM_MAX_OBJECTS`](spoac_ipc_schema::STM_MAX_OBJECTS) objects.
///
/// Storage is an [`StmSnapshot`] on the heap, allocated once; objects keep their
/// insertion order, and removing one moves the later ones down.
pub struct Stm {
    store: Box<StmSnapshot>,
    decay: DecayTable,
}

impl core::fmt::Debug for Stm {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Stm").field("objects", &self.store.objects()).finish()
    }
}

impl Stm {
    /// An empty STM with the given decay horizons. Allocates its storage (180 KiB).
    pub fn new(decay: DecayTable) -> Stm {
        Stm { store: StmSnapshot::new_boxed(), decay }
    }

    /// The decay table.
    pub fn decay(&self) -> &DecayTable {
        &self.decay
    }

    /// Replaces the decay table (scenario set-up).
    pub fn set_decay(&mut self, decay: DecayTable) {
        self.decay = decay;
    }

    /// All objects in insertion order.
    pub fn objects(&self) -> &[StmObject] {
        self.store.objects()
    }

    /// The object with `id`.
    pub fn object(&self, id: &str) -> Option<&StmObject> {
        self.store.object(id)
    }

    /// The object with `id`, mutable (writes through it are not stamped: prefer [`Stm::set`]).
    pub fn object_mut(&mut self, id: &str) -> Option<&mut StmObject> {
        self.store.object_mut(id)
    }

    /// Whether an object with `id` exists.
    pub fn contains(&self, id: &str) -> bool {
        self.object(id).is_some()
    }

    /// The object with `id`, created empty when missing; fails when the STM is full
    /// or the id is too long.
    pub fn ensure_object(&mut self, id: &str) -> Result<&mut StmObject, StmError> {
        if let Some(index) = self.store.objects().iter().position(|o| *o.id() == id) {
            return Ok(&mut self.store.objects_mut()[index]);
        }
        let name = Name::new(id)?;
        Ok(self.store.push_object(name)?)
    }

    /// Sets `key` = `value` on object `id` (created when missing), stamped `now_ns`
    /// with the key's decay horizon.
    pub fn set(&mut self, id: &str, key: &str, value: Value, now_ns: u64) -> Result<(), StmError> {
        let key = Name::new(key)?;
        let horizon_ms = self.decay.horizon_ms(&key);
        self.ensure_object(id)?.set(key, value, now_ns, horizon_ms)?;
        Ok(())
    }

    /// Removes `key` from object `id`; returns whether it was there.
    pub fn unset(&mut self, id: &str, key: &str) -> bool {
        self.object_mut(id).is_some_and(|o| o.remove(key))
    }

    /// The value of `key` on `id`, however old.
    pub fn value(&self, id: &str, key: &str) -> Option<Value> {
        self.object(id)?.value(key)
    }

    /// The value of `key` on `id` if it is within its decay horizon at `now_ns`.
    pub fn fresh_value(&self, id: &str, key: &str, now_ns: u64) -> Option<Value> {
        let property = self.object(id)?.get(key)?;
        property.is_fresh(now_ns).then_some(property.value)
    }

    /// `key` on `id` as a bool (`None` when missing or not a bool).
    pub fn bool(&self, id: &str, key: &str) -> Option<bool> {
        match self.value(id, key)? {
            Value::Bool(b) => Some(b),
            _ => None,
        }
    }

    /// `key` on `id` as a float.
    pub fn float(&self, id: &str, key: &str) -> Option<f64> {
        match self.value(id, key)? {
            Value::Float(x) => Some(x),
            Value::Int(i) => Some(i as f64),
            _ => None,
        }
    }

    /// `key` on `id` as a 3-vector.
    pub fn vec3(&self, id: &str, key: &str) -> Option<[f32; 3]> {
        match self.value(id, key)? {
            Value::Vec3(v) => Some(v),
            _ => None,
        }
    }

    /// `key` on `id` as an object reference or symbol.
    pub fn reference(&self, id: &str, key: &str) -> Option<Name> {
        match self.value(id, key)? {
            Value::Ref(n) | Value::Symbol(n) => Some(n),
            _ => None,
        }
    }

    /// Removes object `id`; returns whether it was there.
    pub fn remove_object(&mut self, id: &str) -> bool {
        self.store.remove_object(id)
    }

    /// Removes every object (reset).
    pub fn clear(&mut self) {
        self.store.clear_objects();
    }

    /// Writes the STM into a loaned snapshot in place: header, then the used objects.
    /// Allocation-free; cost proportional to what the STM holds.
    pub fn write_snapshot(&self, slot: &mut MaybeUninit<StmSnapshot>, sequence: u64, tick: u64, now_ns: u64) {
        let snapshot = StmSnapshot::init(slot);
        snapshot.sequence = sequence;
        snapshot.tick = tick;
        snapshot.timestamp_ns = now_ns;
        for object in self.store.objects() {
            // Cannot fail: the snapshot has the same capacity as the STM.
            if let Ok(target) = snapshot.push_object(*object.id()) {
                *target = *object;
            }
        }
    }

    /// Replaces the STM's content with a snapshot's (e.g. a restarted process
    /// recovering the executive's state). Allocation-free.
    pub fn load_snapshot(&mut self, snapshot: &StmSnapshot) {
        self.store.clear_objects();
        for object in snapshot.objects() {
            if let Ok(target) = self.store.push_object(*object.id()) {
                *target = *object;
            }
        }
    }

    /// The STM as a snapshot (sequence, tick and timestamp are zero).
    pub fn as_snapshot(&self) -> &StmSnapshot {
        &self.store
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use spoac_ipc_schema::keys::ids;

    #[test]
    fn writes_are_stamped_and_decay_makes_them_stale() {
        let mut decay = DecayTable::new(0);
        decay.set("objLocation", 2_000).unwrap();
        let mut stm = Stm::new(decay);
        stm.set("cup1", "isObject", Value::Bool(true), 1_000_000_000).unwrap();
        stm.set("cup1", "objLocation", Value::Ref(Name::new("Stove").unwrap()), 1_000_000_000).unwrap();
        let later = 4_000_000_000;
        assert_eq!(stm.fresh_value("cup1", "isObject", later), Some(Value::Bool(true)));
        assert_eq!(stm.fresh_value("cup1", "objLocation", later), None, "decayed after 2 s");
        assert!(stm.value("cup1", "objLocation").is_some(), "still stored, only stale");
    }

    #[test]
    fn sixty_fifth_object_is_an_error_and_nothing_is_lost() {
        let mut stm = Stm::new(DecayTable::default());
        for i in 0..spoac_ipc_schema::STM_MAX_OBJECTS {
            stm.set(&format!("o{i}"), "isObject", Value::Bool(true), 0).unwrap();
        }
        let err = stm.set("o64", "isObject", Value::Bool(true), 0).unwrap_err();
        assert!(matches!(err, StmError::Capacity(CapacityError::Full { what: "STM objects", .. })));
        assert_eq!(stm.objects().len(), 64);
        assert!(stm.contains("o0") && stm.contains("o63"));
    }

    #[test]
    fn thirty_third_property_is_an_error_and_overwriting_still_works() {
        let mut stm = Stm::new(DecayTable::default());
        for i in 0..spoac_ipc_schema::STM_MAX_PROPERTIES {
            stm.set("cup1", &format!("k{i}"), Value::Int(i as i64), 0).unwrap();
        }
        let err = stm.set("cup1", "one-too-many", Value::Bool(true), 0).unwrap_err();
        assert!(matches!(err, StmError::Capacity(CapacityError::Full { what: "object properties", .. })));
        stm.set("cup1", "k3", Value::Int(33), 1).unwrap();
        assert_eq!(stm.value("cup1", "k3"), Some(Value::Int(33)));
        assert_eq!(stm.object("cup1").unwrap().properties().len(), spoac_ipc_schema::STM_MAX_PROPERTIES);
    }

    #[test]
    fn names_over_31_bytes_are_rejected_without_creating_anything() {
        let mut stm = Stm::new(DecayTable::default());
        let long = "x".repeat(32);
        assert!(matches!(
            stm.set(&long, "k", Value::Int(0), 0),
            Err(StmError::Capacity(CapacityError::NameTooLong { .. }))
        ));
        assert!(matches!(stm.set("cup1", &long, Value::Int(0), 0), Err(StmError::Capacity(_))));
        assert!(stm.objects().is_empty(), "a bad key is rejected before the object is created");
    }

    #[test]
    fn decay_table_overflow_is_an_error_and_keeps_the_entries() {
        let mut table = DecayTable::new(7);
        for i in 0..DECAY_TABLE_CAPACITY {
            table.set(&format!("k{i}"), i as u32).unwrap();
        }
        assert!(matches!(table.set("extra", 1), Err(CapacityError::Full { what: "decay table", .. })));
        table.set("k2", 99).unwrap();
        assert_eq!(table.horizon_ms(&Name::new("k2").unwrap()), 99);
        assert_eq!(table.horizon_ms(&Name::new("extra").unwrap()), 7, "unknown keys get the default");
    }

    #[test]
    fn remove_object_keeps_the_others_in_order() {
        let mut stm = Stm::new(DecayTable::default());
        for id in ["a", "b", "c"] {
            stm.set(id, "k", Value::Int(1), 0).unwrap();
        }
        assert!(stm.remove_object("b"));
        let ids: Vec<&str> = stm.objects().iter().map(|o| o.id().as_str()).collect();
        assert_eq!(ids, ["a", "c"]);
        assert!(!stm.remove_object("b"));
    }

    #[test]
    fn snapshot_round_trip_preserves_every_property() {
        let mut stm = Stm::new(DecayTable::default());
        stm.set(ids::SELF, "robotLocation", Value::Ref(Name::new("Sideboard").unwrap()), 5).unwrap();
        stm.set("cup1", "ivt.world_point", Value::Vec3([1.0, 2.0, 0.9]), 6).unwrap();
        let mut slot = Box::<StmSnapshot>::new_uninit();
        stm.write_snapshot(&mut slot, 3, 4, 7);
        // SAFETY: write_snapshot initialises the snapshot.
        let snapshot = unsafe { slot.assume_init() };
        assert_eq!((snapshot.sequence, snapshot.tick, snapshot.timestamp_ns), (3, 4, 7));
        let mut copy = Stm::new(DecayTable::default());
        copy.load_snapshot(&snapshot);
        assert_eq!(copy.objects(), stm.objects());
    }
}

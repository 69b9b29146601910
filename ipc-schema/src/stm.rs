//! The short-term-memory snapshot that the executive publishes every tick, and the
//! object/property/value types it is made of.
//!
//! Only the used part of a snapshot is ever written: the object and property arrays
//! are `MaybeUninit` slots behind a count, so writing a snapshot in place costs what
//! it holds, not its capacity, and nothing here allocates.

use core::fmt;
use core::mem::MaybeUninit;

use iceoryx2::prelude::ZeroCopySend;

use crate::capacity::{CapacityError, STM_MAX_OBJECTS, STM_MAX_PROPERTIES};
use crate::name::Name;

/// The value of one STM property.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v1.Value")]
pub enum Value {
    /// A flag, exposed to the planner as a predicate (`isObject(cup1)`).
    Bool(bool),
    /// An integer.
    Int(i64),
    /// A real number (SI units unless the key says otherwise).
    Float(f64),
    /// A symbolic constant (`ivt.color` = `blue`).
    Symbol(Name),
    /// A reference to another STM object by id (`objLocation` = `Stove`), exposed to
    /// the planner as a binary predicate or as a function value.
    Ref(Name),
    /// A point or extent in metres, world frame.
    Vec3([f32; 3]),
}

/// One key → value pair of an STM object with the time it was last perceived.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v1.Property")]
pub struct Property {
    /// The key (`isObject`, `ivt.world_point`, `objLocation`).
    pub key: Name,
    /// The value.
    pub value: Value,
    /// Monotonic time (ns) of the last write by a perception handler or skill.
    pub stamp_ns: u64,
    /// How long the fact stays valid without being re-perceived, in ms; 0 = forever.
    pub horizon_ms: u32,
}

impl Property {
    /// True when the property was perceived within its decay horizon at `now_ns`.
    pub fn is_fresh(&self, now_ns: u64) -> bool {
        self.horizon_ms == 0 || now_ns.saturating_sub(self.stamp_ns) <= u64::from(self.horizon_ms) * 1_000_000
    }
}

/// An object of short-term memory: an id and up to [`STM_MAX_PROPERTIES`] properties.
#[derive(Clone, Copy, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v1.StmObject")]
pub struct StmObject {
    id: Name,
    property_count: u32,
    properties: [MaybeUninit<Property>; STM_MAX_PROPERTIES],
}

impl StmObject {
    /// Initialises an object in place (id, no properties) without touching the
    /// property slots.
    pub fn init(slot: &mut MaybeUninit<StmObject>, id: Name) -> &mut StmObject {
        let ptr = slot.as_mut_ptr();
        // SAFETY: we write the two initialised fields; the property slots are
        // MaybeUninit and need no initialisation.
        unsafe {
            core::ptr::addr_of_mut!((*ptr).id).write(id);
            core::ptr::addr_of_mut!((*ptr).property_count).write(0);
            &mut *ptr
        }
    }

    /// A new object on the stack (2.8 KiB); prefer [`StmObject::init`] in place.
    pub fn new(id: Name) -> StmObject {
        let mut slot = MaybeUninit::uninit();
        StmObject::init(&mut slot, id);
        // SAFETY: id and count are written, the rest is MaybeUninit.
        unsafe { slot.assume_init() }
    }

    /// The object's id.
    pub fn id(&self) -> &Name {
        &self.id
    }

    /// The properties that are set, in insertion order.
    pub fn properties(&self) -> &[Property] {
        let count = (self.property_count as usize).min(STM_MAX_PROPERTIES);
        // SAFETY: the first `property_count` slots are initialised by `set`; the
        // count is clamped so a corrupt peer cannot make us read past the array.
        unsafe { core::slice::from_raw_parts(self.properties.as_ptr().cast::<Property>(), count) }
    }

    /// The property with `key`, fresh or not.
    pub fn get(&self, key: &str) -> Option<&Property> {
        self.properties().iter().find(|p| p.key == key)
    }

    /// The value of `key`, fresh or not.
    pub fn value(&self, key: &str) -> Option<Value> {
        self.get(key).map(|p| p.value)
    }

    /// Sets `key` (replacing its value and stamp) or appends it; fails when the
    /// object already has [`STM_MAX_PROPERTIES`] other properties.
    pub fn set(&mut self, key: Name, value: Value, stamp_ns: u64, horizon_ms: u32) -> Result<(), CapacityError> {
        let property = Property { key, value, stamp_ns, horizon_ms };
        let count = (self.property_count as usize).min(STM_MAX_PROPERTIES);
        for slot in &mut self.properties[..count] {
            // SAFETY: slots below count are initialised.
            let existing = unsafe { slot.assume_init_mut() };
            if existing.key == key {
                *existing = property;
                return Ok(());
            }
        }
        if count == STM_MAX_PROPERTIES {
            return Err(CapacityError::Full { what: "object properties", capacity: STM_MAX_PROPERTIES });
        }
        self.properties[count].write(property);
        self.property_count = count as u32 + 1;
        Ok(())
    }

    /// Removes `key`; returns whether it was there. Keeps the order of the others.
    pub fn remove(&mut self, key: &str) -> bool {
        let count = (self.property_count as usize).min(STM_MAX_PROPERTIES);
        let Some(index) = self.properties().iter().position(|p| p.key == key) else {
            return false;
        };
        self.properties.copy_within(index + 1..count, index);
        self.property_count = count as u32 - 1;
        true
    }

    /// Removes every property.
    pub fn clear(&mut self) {
        self.property_count = 0;
    }
}

impl fmt::Debug for StmObject {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("StmObject").field("id", &self.id).field("properties", &self.properties()).finish()
    }
}

impl PartialEq for StmObject {
    fn eq(&self, other: &Self) -> bool {
        self.id == other.id && self.properties() == other.properties()
    }
}

/// Slot bookkeeping shared by every fixed array of objects in the contracts.
pub(crate) fn objects_of(slots: &[MaybeUninit<StmObject>], count: u32) -> &[StmObject] {
    let count = (count as usize).min(slots.len());
    // SAFETY: the first `count` slots are initialised by `push_object`; clamped.
    unsafe { core::slice::from_raw_parts(slots.as_ptr().cast::<StmObject>(), count) }
}

pub(crate) fn objects_of_mut(slots: &mut [MaybeUninit<StmObject>], count: u32) -> &mut [StmObject] {
    let count = (count as usize).min(slots.len());
    // SAFETY: as in `objects_of`.
    unsafe { core::slice::from_raw_parts_mut(slots.as_mut_ptr().cast::<StmObject>(), count) }
}

pub(crate) fn push_object<'a>(
    slots: &'a mut [MaybeUninit<StmObject>],
    count: &mut u32,
    id: Name,
    what: &'static str,
) -> Result<&'a mut StmObject, CapacityError> {
    let used = (*count as usize).min(slots.len());
    if used == slots.len() {
        return Err(CapacityError::Full { what, capacity: slots.len() });
    }
    *count = used as u32 + 1;
    Ok(StmObject::init(&mut slots[used], id))
}

/// The executive's short-term memory at one tick, published on `cea/snapshot`.
#[derive(Clone, Copy, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v1.StmSnapshot")]
pub struct StmSnapshot {
    /// Increments with every published snapshot.
    pub sequence: u64,
    /// The executive tick that produced it.
    pub tick: u64,
    /// Monotonic time (ns) of the tick; compare with [`Property::stamp_ns`].
    pub timestamp_ns: u64,
    object_count: u32,
    objects: [MaybeUninit<StmObject>; STM_MAX_OBJECTS],
}

const _: () = assert!(core::mem::align_of::<StmSnapshot>() == 8);
const _: () = assert!(core::mem::size_of::<Property>() == 88);
const _: () = assert!(core::mem::size_of::<StmObject>() == 32 + 8 + STM_MAX_PROPERTIES * 88);
const _: () = assert!(core::mem::size_of::<StmSnapshot>() == 32 + STM_MAX_OBJECTS * core::mem::size_of::<StmObject>());

impl StmSnapshot {
    /// Initialises a snapshot in place (header zeroed, no objects) without touching
    /// the object slots: the way to fill a loaned shared-memory sample.
    pub fn init(slot: &mut MaybeUninit<StmSnapshot>) -> &mut StmSnapshot {
        let ptr = slot.as_mut_ptr();
        // SAFETY: every non-MaybeUninit field is written before the reference is made.
        unsafe {
            core::ptr::addr_of_mut!((*ptr).sequence).write(0);
            core::ptr::addr_of_mut!((*ptr).tick).write(0);
            core::ptr::addr_of_mut!((*ptr).timestamp_ns).write(0);
            core::ptr::addr_of_mut!((*ptr).object_count).write(0);
            &mut *ptr
        }
    }

    /// An empty snapshot on the heap (for tests and non-real-time code; 180 KiB).
    pub fn new_boxed() -> Box<StmSnapshot> {
        let mut boxed = Box::<StmSnapshot>::new_uninit();
        StmSnapshot::init(&mut boxed);
        // SAFETY: `init` wrote every field that is not MaybeUninit.
        unsafe { boxed.assume_init() }
    }

    /// The objects, in insertion order.
    pub fn objects(&self) -> &[StmObject] {
        objects_of(&self.objects, self.object_count)
    }

    /// The objects, mutable.
    pub fn objects_mut(&mut self) -> &mut [StmObject] {
        objects_of_mut(&mut self.objects, self.object_count)
    }

    /// The object with `id`.
    pub fn object(&self, id: &str) -> Option<&StmObject> {
        self.objects().iter().find(|o| o.id == id)
    }

    /// The object with `id`, mutable.
    pub fn object_mut(&mut self, id: &str) -> Option<&mut StmObject> {
        self.objects_mut().iter_mut().find(|o| o.id == id)
    }

    /// Appends an object; fails when [`STM_MAX_OBJECTS`] are there. Does not check
    /// for a duplicate id (the STM does that).
    pub fn push_object(&mut self, id: Name) -> Result<&mut StmObject, CapacityError> {
        push_object(&mut self.objects, &mut self.object_count, id, "STM objects")
    }

    /// Removes the object with `id`, keeping the order of the others; returns
    /// whether it was there.
    pub fn remove_object(&mut self, id: &str) -> bool {
        let count = self.objects().len();
        let Some(index) = self.objects().iter().position(|o| o.id == id) else {
            return false;
        };
        self.objects.copy_within(index + 1..count, index);
        self.object_count = count as u32 - 1;
        true
    }

    /// Removes every object.
    pub fn clear_objects(&mut self) {
        self.object_count = 0;
    }
}

impl fmt::Debug for StmSnapshot {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("StmSnapshot")
            .field("sequence", &self.sequence)
            .field("tick", &self.tick)
            .field("timestamp_ns", &self.timestamp_ns)
            .field("objects", &self.objects())
            .finish()
    }
}

impl PartialEq for StmSnapshot {
    fn eq(&self, other: &Self) -> bool {
        self.sequence == other.sequence
            && self.tick == other.tick
            && self.timestamp_ns == other.timestamp_ns
            && self.objects() == other.objects()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn name(s: &str) -> Name {
        Name::new(s).unwrap()
    }

    #[test]
    fn sixty_fifth_object_is_rejected_and_the_first_64_are_kept() {
        let mut snapshot = StmSnapshot::new_boxed();
        for i in 0..STM_MAX_OBJECTS {
            snapshot.push_object(name(&format!("obj{i}"))).unwrap();
        }
        let err = snapshot.push_object(name("one-too-many")).unwrap_err();
        assert_eq!(err, CapacityError::Full { what: "STM objects", capacity: 64 });
        assert_eq!(snapshot.objects().len(), 64);
        assert_eq!(snapshot.objects()[63].id(), &name("obj63"));
    }

    #[test]
    fn thirty_third_property_is_rejected_but_overwriting_a_key_works() {
        let mut object = StmObject::new(name("cup1"));
        for i in 0..STM_MAX_PROPERTIES {
            object.set(name(&format!("k{i}")), Value::Int(i as i64), 1, 0).unwrap();
        }
        assert!(matches!(
            object.set(name("extra"), Value::Bool(true), 1, 0),
            Err(CapacityError::Full { what: "object properties", capacity: 32 })
        ));
        object.set(name("k5"), Value::Bool(true), 2, 0).unwrap();
        assert_eq!(object.value("k5"), Some(Value::Bool(true)));
        assert_eq!(object.properties().len(), STM_MAX_PROPERTIES);
    }

    #[test]
    fn remove_keeps_order_of_the_rest() {
        let mut object = StmObject::new(name("cup1"));
        for key in ["a", "b", "c"] {
            object.set(name(key), Value::Bool(true), 0, 0).unwrap();
        }
        assert!(object.remove("b"));
        assert!(!object.remove("b"));
        let keys: Vec<&str> = object.properties().iter().map(|p| p.key.as_str()).collect();
        assert_eq!(keys, ["a", "c"]);
    }

    #[test]
    fn decay_horizon_makes_a_property_stale() {
        let property = Property {
            key: name("objLocation"),
            value: Value::Ref(name("Stove")),
            stamp_ns: 1_000_000_000,
            horizon_ms: 500,
        };
        assert!(property.is_fresh(1_400_000_000));
        assert!(!property.is_fresh(1_600_000_000));
        let forever = Property { horizon_ms: 0, ..property };
        assert!(forever.is_fresh(u64::MAX));
    }

    #[test]
    fn corrupt_counts_from_a_peer_are_clamped() {
        let mut snapshot = StmSnapshot::new_boxed();
        for i in 0..STM_MAX_OBJECTS {
            snapshot.push_object(name(&format!("obj{i}"))).unwrap();
        }
        snapshot.object_count = 10_000; // as if a peer wrote garbage
        assert_eq!(snapshot.objects().len(), STM_MAX_OBJECTS);
    }
}

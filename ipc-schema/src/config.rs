//! `ltm/action-config`: getActionConfig (thesis 4.6.6) as fixed-size request and
//! response, because the executive asks it from its 30 Hz loop. The request carries
//! the parameter objects' (and `self`'s) STM data, so the long-term memory can run
//! its `match` rules without asking back.

use core::fmt;
use core::mem::MaybeUninit;

use iceoryx2::prelude::ZeroCopySend;

use crate::capacity::{CONFIG_CAPACITY, CONFIG_REQUEST_OBJECTS, CapacityError, SUB_OAC_CAPACITY};
use crate::name::Name;
use crate::oac::OacInstance;
use crate::stm::{StmObject, Value, objects_of, push_object};

/// getActionConfig request.
#[derive(Clone, Copy, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v1.ActionConfigRequest")]
pub struct ActionConfigRequest {
    /// Chosen by the executive; echoed in the response.
    pub request_id: u64,
    /// The OAC instance to configure.
    pub oac: OacInstance,
    object_count: u32,
    objects: [MaybeUninit<StmObject>; CONFIG_REQUEST_OBJECTS],
}

impl ActionConfigRequest {
    /// Initialises a request in place (no objects yet).
    pub fn init(slot: &mut MaybeUninit<ActionConfigRequest>, request_id: u64, oac: OacInstance) -> &mut Self {
        let ptr = slot.as_mut_ptr();
        // SAFETY: every non-MaybeUninit field is written.
        unsafe {
            core::ptr::addr_of_mut!((*ptr).request_id).write(request_id);
            core::ptr::addr_of_mut!((*ptr).oac).write(oac);
            core::ptr::addr_of_mut!((*ptr).object_count).write(0);
            &mut *ptr
        }
    }

    /// A request on the heap (tests and tools).
    pub fn new_boxed(request_id: u64, oac: OacInstance) -> Box<Self> {
        let mut boxed = Box::<Self>::new_uninit();
        Self::init(&mut boxed, request_id, oac);
        // SAFETY: `init` wrote every field that is not MaybeUninit.
        unsafe { boxed.assume_init() }
    }

    /// Adds the data of one parameter object or of `self`; fails past
    /// [`CONFIG_REQUEST_OBJECTS`].
    pub fn push_object(&mut self, id: Name) -> Result<&mut StmObject, CapacityError> {
        push_object(&mut self.objects, &mut self.object_count, id, "config request objects")
    }

    /// The objects carried.
    pub fn objects(&self) -> &[StmObject] {
        objects_of(&self.objects, self.object_count)
    }

    /// The object with `id`.
    pub fn object(&self, id: &str) -> Option<&StmObject> {
        self.objects().iter().find(|o| o.id() == id)
    }
}

impl fmt::Debug for ActionConfigRequest {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("ActionConfigRequest")
            .field("request_id", &self.request_id)
            .field("oac", &self.oac)
            .field("objects", &self.objects())
            .finish()
    }
}

/// Result of a getActionConfig request.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v1.ConfigStatus")]
pub enum ConfigStatus {
    /// A `match` rule applied (`matched_rule` says which).
    Matched = 0,
    /// No rule applied; the OAC's default action and configuration.
    Default = 1,
    /// LTM has no OAC of that name.
    UnknownOac = 2,
    /// The instance's parameter count differs from the OAC's `params`.
    WrongArity = 3,
    /// The configuration does not fit the fixed-size response.
    TooLarge = 4,
}

/// One configuration value (`mode` = `partial`).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v1.ConfigEntry")]
pub struct ConfigEntry {
    /// Key.
    pub key: Name,
    /// Value.
    pub value: Value,
}

/// getActionConfig response: the action to run and its configuration.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v1.ActionConfigResponse")]
pub struct ActionConfigResponse {
    /// Echo of the request's id.
    pub request_id: u64,
    /// Outcome of the lookup.
    pub status: ConfigStatus,
    /// Index of the `match` rule that applied, or -1.
    pub matched_rule: i16,
    /// The executive action (skill) to instantiate: `Grasp`, `BoxGrasp`, `SuperOAC`.
    pub action: Name,
    config_count: u32,
    config: [ConfigEntry; CONFIG_CAPACITY],
    sub_oac_count: u32,
    sub_oacs: [OacInstance; SUB_OAC_CAPACITY],
}

const NO_ENTRY: ConfigEntry = ConfigEntry { key: Name::EMPTY, value: Value::Bool(false) };

impl ActionConfigResponse {
    /// A response with a status and nothing else.
    pub const fn empty(request_id: u64, status: ConfigStatus) -> ActionConfigResponse {
        ActionConfigResponse {
            request_id,
            status,
            matched_rule: -1,
            action: Name::EMPTY,
            config_count: 0,
            config: [NO_ENTRY; CONFIG_CAPACITY],
            sub_oac_count: 0,
            sub_oacs: [OacInstance::NONE; SUB_OAC_CAPACITY],
        }
    }

    /// The configuration entries.
    pub fn config(&self) -> &[ConfigEntry] {
        &self.config[..(self.config_count as usize).min(CONFIG_CAPACITY)]
    }

    /// The value of configuration `key`.
    pub fn config_value(&self, key: &str) -> Option<Value> {
        self.config().iter().find(|e| e.key == key).map(|e| e.value)
    }

    /// Adds a configuration entry; fails past [`CONFIG_CAPACITY`].
    pub fn push_config(&mut self, key: Name, value: Value) -> Result<(), CapacityError> {
        let count = self.config().len();
        if count == CONFIG_CAPACITY {
            return Err(CapacityError::Full { what: "configuration entries", capacity: CONFIG_CAPACITY });
        }
        self.config[count] = ConfigEntry { key, value };
        self.config_count = count as u32 + 1;
        Ok(())
    }

    /// The sub-OACs of a super-OAC, with the parent's objects substituted.
    pub fn sub_oacs(&self) -> &[OacInstance] {
        &self.sub_oacs[..(self.sub_oac_count as usize).min(SUB_OAC_CAPACITY)]
    }

    /// Adds a sub-OAC; fails past [`SUB_OAC_CAPACITY`].
    pub fn push_sub_oac(&mut self, oac: OacInstance) -> Result<(), CapacityError> {
        let count = self.sub_oacs().len();
        if count == SUB_OAC_CAPACITY {
            return Err(CapacityError::Full { what: "sub-OACs", capacity: SUB_OAC_CAPACITY });
        }
        self.sub_oacs[count] = oac;
        self.sub_oac_count = count as u32 + 1;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tenth_object_in_a_config_request_is_rejected() {
        let oac = OacInstance::new(1, "grasp", &["cup1", "Stove", "rightHand"]).unwrap();
        let mut request = ActionConfigRequest::new_boxed(9, oac);
        for i in 0..CONFIG_REQUEST_OBJECTS {
            request.push_object(Name::new(&format!("o{i}")).unwrap()).unwrap();
        }
        assert!(request.push_object(Name::new("self").unwrap()).is_err());
        assert_eq!(request.objects().len(), 9);
    }

    #[test]
    fn seventeenth_config_entry_is_rejected() {
        let mut response = ActionConfigResponse::empty(1, ConfigStatus::Default);
        for i in 0..CONFIG_CAPACITY {
            response.push_config(Name::new(&format!("k{i}")).unwrap(), Value::Int(i as i64)).unwrap();
        }
        assert!(response.push_config(Name::new("x").unwrap(), Value::Int(0)).is_err());
        assert_eq!(response.config_value("k3"), Some(Value::Int(3)));
    }
}

//! The robot boundary: what the robot (or `spoac sim`) senses each tick
//! ([`SensorFrame`] on `robot/sensors`) and what the executive commands
//! ([`MotorCommand`] on `robot/commands`). World frame as in `docs/stm-keys.md`: x right,
//! y forward (from the operator toward the counters), z up; head tilt positive downward;
//! metres and radians.

use core::fmt;

use iceoryx2::prelude::ZeroCopySend;

use crate::capacity::{CapacityError, HAND_COUNT, MAX_DETECTIONS, MAX_DOORS};
use crate::name::Name;

/// Index of the right hand in the hand arrays.
pub const RIGHT_HAND: usize = 0;
/// Index of the left hand in the hand arrays.
pub const LEFT_HAND: usize = 1;

/// What the hand's fingers are doing, from joint encoders (ARMAR-III has no tactile
/// sensing: a hand "holding" means the fingers stopped before closing fully).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v1.GripState")]
pub enum GripState {
    /// Fingers open.
    Open = 0,
    /// Fingers moving.
    Moving = 1,
    /// Fingers closed on nothing.
    ClosedEmpty = 2,
    /// Fingers stopped on something.
    ClosedOnObject = 3,
}

/// One hand's sensed state.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v1.HandState")]
pub struct HandState {
    /// Tool-centre-point position (world).
    pub position: [f32; 3],
    /// Fingers.
    pub grip: GripState,
    /// The arm is still moving toward its target.
    pub moving: bool,
    /// External force at the wrist (N), e.g. an operator pulling a held object.
    pub wrist_force_n: f32,
}

/// The mobile base's sensed state.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v1.BaseState")]
pub struct BaseState {
    /// x, y (m) and heading (rad).
    pub pose: [f32; 3],
    /// The base is moving.
    pub moving: bool,
}

/// A hinged door's sensed state.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v1.DoorState")]
pub struct DoorState {
    /// The appliance (`Fridge`).
    pub name: Name,
    /// Opening angle (rad), 0 = closed.
    pub angle_rad: f32,
    /// Handle position (world).
    pub handle: [f32; 3],
}

/// One object the head camera recognised (IVT-style).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v1.Detection")]
pub struct Detection {
    /// Recognised instance id (`cup1`) — IVT's object database name plus instance.
    pub id: Name,
    /// Object class (`cup`, `burti`).
    pub class: Name,
    /// Colour (`blue`).
    pub colour: Name,
    /// Centre point (world, noisy).
    pub world_point: [f32; 3],
    /// Bounding-box extent (m).
    pub size: [f32; 3],
    /// Recognition confidence 0..1.
    pub confidence: f32,
}

/// Everything sensed in one tick, on `robot/sensors` (history 1).
#[derive(Clone, Copy, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v1.SensorFrame")]
pub struct SensorFrame {
    /// Increments each frame.
    pub sequence: u64,
    /// Simulation or robot time (ns).
    pub time_ns: u64,
    /// Base.
    pub base: BaseState,
    /// Hands, indexed by [`RIGHT_HAND`] and [`LEFT_HAND`].
    pub hands: [HandState; HAND_COUNT],
    /// Head pan and tilt (rad).
    pub head: [f32; 2],
    /// The head is still moving.
    pub head_moving: bool,
    door_count: u32,
    doors: [DoorState; MAX_DOORS],
    detection_count: u32,
    detections: [Detection; MAX_DETECTIONS],
}

const NO_DOOR: DoorState = DoorState { name: Name::EMPTY, angle_rad: 0.0, handle: [0.0; 3] };
const NO_DETECTION: Detection = Detection {
    id: Name::EMPTY,
    class: Name::EMPTY,
    colour: Name::EMPTY,
    world_point: [0.0; 3],
    size: [0.0; 3],
    confidence: 0.0,
};
const IDLE_HAND: HandState = HandState { position: [0.0; 3], grip: GripState::Open, moving: false, wrist_force_n: 0.0 };

impl SensorFrame {
    /// A frame with nothing sensed.
    pub const EMPTY: SensorFrame = SensorFrame {
        sequence: 0,
        time_ns: 0,
        base: BaseState { pose: [0.0; 3], moving: false },
        hands: [IDLE_HAND; HAND_COUNT],
        head: [0.0; 2],
        head_moving: false,
        door_count: 0,
        doors: [NO_DOOR; MAX_DOORS],
        detection_count: 0,
        detections: [NO_DETECTION; MAX_DETECTIONS],
    };

    /// The doors.
    pub fn doors(&self) -> &[DoorState] {
        &self.doors[..(self.door_count as usize).min(MAX_DOORS)]
    }

    /// The door of `name`.
    pub fn door(&self, name: &str) -> Option<&DoorState> {
        self.doors().iter().find(|d| d.name == name)
    }

    /// Adds a door; fails past [`MAX_DOORS`].
    pub fn push_door(&mut self, door: DoorState) -> Result<(), CapacityError> {
        let count = self.doors().len();
        if count == MAX_DOORS {
            return Err(CapacityError::Full { what: "doors", capacity: MAX_DOORS });
        }
        self.doors[count] = door;
        self.door_count = count as u32 + 1;
        Ok(())
    }

    /// The camera detections of this frame.
    pub fn detections(&self) -> &[Detection] {
        &self.detections[..(self.detection_count as usize).min(MAX_DETECTIONS)]
    }

    /// Adds a detection; fails past [`MAX_DETECTIONS`].
    pub fn push_detection(&mut self, detection: Detection) -> Result<(), CapacityError> {
        let count = self.detections().len();
        if count == MAX_DETECTIONS {
            return Err(CapacityError::Full { what: "detections", capacity: MAX_DETECTIONS });
        }
        self.detections[count] = detection;
        self.detection_count = count as u32 + 1;
        Ok(())
    }

    /// Removes every door and detection.
    pub fn clear_lists(&mut self) {
        self.door_count = 0;
        self.detection_count = 0;
    }
}

impl Default for SensorFrame {
    fn default() -> Self {
        SensorFrame::EMPTY
    }
}

impl fmt::Debug for SensorFrame {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("SensorFrame")
            .field("sequence", &self.sequence)
            .field("time_ns", &self.time_ns)
            .field("base", &self.base)
            .field("hands", &self.hands)
            .field("head", &self.head)
            .field("doors", &self.doors())
            .field("detections", &self.detections())
            .finish()
    }
}

/// How the base moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v1.BaseMode")]
pub enum BaseMode {
    /// Stand still.
    Hold = 0,
    /// Drive to `target` (x, y, heading).
    GoTo = 1,
}

/// Base command.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v1.BaseCommand")]
pub struct BaseCommand {
    /// Mode.
    pub mode: BaseMode,
    /// Goal pose for GoTo.
    pub target: [f32; 3],
    /// Speed limit (m/s).
    pub max_speed: f32,
}

/// How an arm moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v1.ArmMode")]
pub enum ArmMode {
    /// Keep the current pose.
    Hold = 0,
    /// Move the hand toward `target` (world).
    Reach = 1,
    /// Return to the rest pose beside the body.
    Rest = 2,
}

/// Finger command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v1.GripCommand")]
pub enum GripCommand {
    /// Keep the fingers as they are.
    Keep = 0,
    /// Open the fingers.
    Open = 1,
    /// Close the fingers.
    Close = 2,
}

/// One arm and hand's command.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v1.HandCommand")]
pub struct HandCommand {
    /// Arm mode.
    pub mode: ArmMode,
    /// Fingers.
    pub grip: GripCommand,
    /// Reach target (world).
    pub target: [f32; 3],
    /// Hand speed limit (m/s).
    pub max_speed: f32,
}

/// Everything commanded in one tick, on `robot/commands`.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v1.MotorCommand")]
pub struct MotorCommand {
    /// Increments each command.
    pub sequence: u64,
    /// The executive tick.
    pub tick: u64,
    /// Base.
    pub base: BaseCommand,
    /// Arms, indexed by [`RIGHT_HAND`] and [`LEFT_HAND`].
    pub hands: [HandCommand; HAND_COUNT],
    /// Head pan and tilt targets (rad).
    pub head: [f32; 2],
}

impl MotorCommand {
    /// Hold everything where it is: the safe command.
    pub const HOLD: MotorCommand = MotorCommand {
        sequence: 0,
        tick: 0,
        base: BaseCommand { mode: BaseMode::Hold, target: [0.0; 3], max_speed: 0.0 },
        hands: [HandCommand { mode: ArmMode::Hold, grip: GripCommand::Keep, target: [0.0; 3], max_speed: 0.0 };
            HAND_COUNT],
        head: [0.0; 2],
    };
}

impl Default for MotorCommand {
    fn default() -> Self {
        MotorCommand::HOLD
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thirty_third_detection_is_rejected() {
        let mut frame = SensorFrame::EMPTY;
        for _ in 0..MAX_DETECTIONS {
            frame.push_detection(NO_DETECTION).unwrap();
        }
        assert_eq!(
            frame.push_detection(NO_DETECTION),
            Err(CapacityError::Full { what: "detections", capacity: MAX_DETECTIONS })
        );
        assert_eq!(frame.detections().len(), MAX_DETECTIONS);
    }
}

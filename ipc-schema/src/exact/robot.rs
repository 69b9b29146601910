//! The robot boundary: [`SensorFrame`] (`robot/sensors`) and [`MotorCommand`]
//! (`robot/commands`), with their parts.

use core::mem::offset_of;

use super::common::NAME;
use super::layout::{Prim, Shape, Ty, field, shape, tags};
use super::{Fault, Part, Reader, Writer, exact_bytes_by_value};
use crate::capacity::{HAND_COUNT, MAX_DETECTIONS, MAX_DOORS};
use crate::name::Name;
use crate::robot::{
    ArmMode, BaseCommand, BaseMode, BaseState, Detection, DoorState, GripCommand, GripState, HandCommand, HandState,
    MotorCommand, SensorFrame,
};

tags!(GRIP_STATE, grip_state, GripState { Open, Moving, ClosedEmpty, ClosedOnObject });
tags!(BASE_MODE, base_mode, BaseMode { Hold, GoTo });
tags!(ARM_MODE, arm_mode, ArmMode { Hold, Reach, Rest });
tags!(GRIP_COMMAND, grip_command, GripCommand { Keep, Open, Close });

/// [`SensorFrame`]'s fields (the counts and lists are private there) in their order.
#[allow(dead_code)] // A layout mirror: only its offsets are used, it is never built.
#[repr(C)]
struct FrameFields {
    sequence: u64,
    time_ns: u64,
    base: BaseState,
    hands: [HandState; HAND_COUNT],
    head: [f32; 2],
    head_moving: bool,
    door_count: u32,
    doors: [DoorState; MAX_DOORS],
    detection_count: u32,
    detections: [Detection; MAX_DETECTIONS],
}
const _: () = assert!(
    size_of::<FrameFields>() == size_of::<SensorFrame>() && align_of::<FrameFields>() == align_of::<SensorFrame>()
);

const F32: Ty = Ty::Prim(Prim::F32);
const VEC3: Ty = Ty::Array(3, &F32);
const BOOL: Ty = Ty::Prim(Prim::Bool);

const HAND_STATE_SHAPE: Shape = shape!(
    HandState,
    "HandState",
    [
        field!(HandState, position, VEC3),
        field!(HandState, grip, Ty::Enum(&GRIP_STATE)),
        field!(HandState, moving, BOOL),
        field!(HandState, wrist_force_n, F32),
    ]
);

const BASE_STATE_SHAPE: Shape =
    shape!(BaseState, "BaseState", [field!(BaseState, pose, VEC3), field!(BaseState, moving, BOOL),]);

const DOOR_SHAPE: Shape = shape!(
    DoorState,
    "DoorState",
    [field!(DoorState, name, NAME), field!(DoorState, angle_rad, F32), field!(DoorState, handle, VEC3),]
);

const DETECTION_SHAPE: Shape = shape!(
    Detection,
    "Detection",
    [
        field!(Detection, id, NAME),
        field!(Detection, class, NAME),
        field!(Detection, colour, NAME),
        field!(Detection, world_point, VEC3),
        field!(Detection, size, VEC3),
        field!(Detection, confidence, F32),
    ]
);

const FRAME_SHAPE: Shape = shape!(
    SensorFrame,
    "SensorFrame",
    [
        field!(SensorFrame, sequence, Ty::Prim(Prim::U64)),
        field!(SensorFrame, time_ns, Ty::Prim(Prim::U64)),
        field!(SensorFrame, base, Ty::Struct(&BASE_STATE_SHAPE)),
        field!(SensorFrame, hands, Ty::Array(HAND_COUNT, &Ty::Struct(&HAND_STATE_SHAPE))),
        field!(SensorFrame, head, Ty::Array(2, &F32)),
        field!(SensorFrame, head_moving, BOOL),
        field!(FrameFields, door_count, Ty::Count { prim: Prim::U32, capacity: MAX_DOORS, of: "doors" }),
        field!(FrameFields, doors, Ty::Array(MAX_DOORS, &Ty::Struct(&DOOR_SHAPE))),
        field!(FrameFields, detection_count, Ty::Count { prim: Prim::U32, capacity: MAX_DETECTIONS, of: "detections" }),
        field!(FrameFields, detections, Ty::Array(MAX_DETECTIONS, &Ty::Struct(&DETECTION_SHAPE))),
    ]
);

const BASE_COMMAND_SHAPE: Shape = shape!(
    BaseCommand,
    "BaseCommand",
    [
        field!(BaseCommand, mode, Ty::Enum(&BASE_MODE)),
        field!(BaseCommand, target, VEC3),
        field!(BaseCommand, max_speed, F32),
    ]
);

const HAND_COMMAND_SHAPE: Shape = shape!(
    HandCommand,
    "HandCommand",
    [
        field!(HandCommand, mode, Ty::Enum(&ARM_MODE)),
        field!(HandCommand, grip, Ty::Enum(&GRIP_COMMAND)),
        field!(HandCommand, target, VEC3),
        field!(HandCommand, max_speed, F32),
    ]
);

const MOTOR_SHAPE: Shape = shape!(
    MotorCommand,
    "MotorCommand",
    [
        field!(MotorCommand, sequence, Ty::Prim(Prim::U64)),
        field!(MotorCommand, tick, Ty::Prim(Prim::U64)),
        field!(MotorCommand, base, Ty::Struct(&BASE_COMMAND_SHAPE)),
        field!(MotorCommand, hands, Ty::Array(HAND_COUNT, &Ty::Struct(&HAND_COMMAND_SHAPE))),
        field!(MotorCommand, head, Ty::Array(2, &F32)),
    ]
);

impl Part for HandState {
    const SHAPE: &'static Shape = &HAND_STATE_SHAPE;

    fn write(&self, w: &mut Writer<'_>, at: usize) {
        w.f32s(at + offset_of!(HandState, position), &self.position);
        w.u32(at + offset_of!(HandState, grip), self.grip as u32);
        w.bool(at + offset_of!(HandState, moving), self.moving);
        w.f32(at + offset_of!(HandState, wrist_force_n), self.wrist_force_n);
    }

    fn read(r: &Reader<'_>, at: usize) -> Result<HandState, Fault> {
        Ok(HandState {
            position: r.f32s(at + offset_of!(HandState, position)),
            grip: r.tag(at + offset_of!(HandState, grip), &GRIP_STATE, grip_state)?,
            moving: r.bool(at + offset_of!(HandState, moving))?,
            wrist_force_n: r.f32(at + offset_of!(HandState, wrist_force_n)),
        })
    }
}

impl Part for BaseState {
    const SHAPE: &'static Shape = &BASE_STATE_SHAPE;

    fn write(&self, w: &mut Writer<'_>, at: usize) {
        w.f32s(at + offset_of!(BaseState, pose), &self.pose);
        w.bool(at + offset_of!(BaseState, moving), self.moving);
    }

    fn read(r: &Reader<'_>, at: usize) -> Result<BaseState, Fault> {
        Ok(BaseState {
            pose: r.f32s(at + offset_of!(BaseState, pose)),
            moving: r.bool(at + offset_of!(BaseState, moving))?,
        })
    }
}

impl Part for DoorState {
    const SHAPE: &'static Shape = &DOOR_SHAPE;

    fn write(&self, w: &mut Writer<'_>, at: usize) {
        self.name.write(w, at + offset_of!(DoorState, name));
        w.f32(at + offset_of!(DoorState, angle_rad), self.angle_rad);
        w.f32s(at + offset_of!(DoorState, handle), &self.handle);
    }

    fn read(r: &Reader<'_>, at: usize) -> Result<DoorState, Fault> {
        Ok(DoorState {
            name: Name::read(r, at + offset_of!(DoorState, name))?,
            angle_rad: r.f32(at + offset_of!(DoorState, angle_rad)),
            handle: r.f32s(at + offset_of!(DoorState, handle)),
        })
    }
}

impl Part for Detection {
    const SHAPE: &'static Shape = &DETECTION_SHAPE;

    fn write(&self, w: &mut Writer<'_>, at: usize) {
        self.id.write(w, at + offset_of!(Detection, id));
        self.class.write(w, at + offset_of!(Detection, class));
        self.colour.write(w, at + offset_of!(Detection, colour));
        w.f32s(at + offset_of!(Detection, world_point), &self.world_point);
        w.f32s(at + offset_of!(Detection, size), &self.size);
        w.f32(at + offset_of!(Detection, confidence), self.confidence);
    }

    fn read(r: &Reader<'_>, at: usize) -> Result<Detection, Fault> {
        Ok(Detection {
            id: Name::read(r, at + offset_of!(Detection, id))?,
            class: Name::read(r, at + offset_of!(Detection, class))?,
            colour: Name::read(r, at + offset_of!(Detection, colour))?,
            world_point: r.f32s(at + offset_of!(Detection, world_point)),
            size: r.f32s(at + offset_of!(Detection, size)),
            confidence: r.f32(at + offset_of!(Detection, confidence)),
        })
    }
}

impl Part for SensorFrame {
    const SHAPE: &'static Shape = &FRAME_SHAPE;

    fn write(&self, w: &mut Writer<'_>, at: usize) {
        w.u64(at + offset_of!(SensorFrame, sequence), self.sequence);
        w.u64(at + offset_of!(SensorFrame, time_ns), self.time_ns);
        self.base.write(w, at + offset_of!(SensorFrame, base));
        for (i, hand) in self.hands.iter().enumerate() {
            hand.write(w, at + offset_of!(SensorFrame, hands) + i * size_of::<HandState>());
        }
        w.f32s(at + offset_of!(SensorFrame, head), &self.head);
        w.bool(at + offset_of!(SensorFrame, head_moving), self.head_moving);
        let doors = self.doors();
        w.count(at + offset_of!(FrameFields, door_count), doors.len());
        for (i, door) in doors.iter().enumerate() {
            door.write(w, at + offset_of!(FrameFields, doors) + i * size_of::<DoorState>());
        }
        let detections = self.detections();
        w.count(at + offset_of!(FrameFields, detection_count), detections.len());
        for (i, detection) in detections.iter().enumerate() {
            detection.write(w, at + offset_of!(FrameFields, detections) + i * size_of::<Detection>());
        }
    }

    fn read(r: &Reader<'_>, at: usize) -> Result<SensorFrame, Fault> {
        let mut frame = SensorFrame::EMPTY;
        frame.sequence = r.u64(at + offset_of!(SensorFrame, sequence));
        frame.time_ns = r.u64(at + offset_of!(SensorFrame, time_ns));
        frame.base = BaseState::read(r, at + offset_of!(SensorFrame, base))?;
        for (i, hand) in frame.hands.iter_mut().enumerate() {
            *hand = HandState::read(r, at + offset_of!(SensorFrame, hands) + i * size_of::<HandState>())?;
        }
        frame.head = r.f32s(at + offset_of!(SensorFrame, head));
        frame.head_moving = r.bool(at + offset_of!(SensorFrame, head_moving))?;
        let doors_at = at + offset_of!(FrameFields, door_count);
        let door_count = r.count(doors_at, MAX_DOORS)?;
        for i in 0..door_count {
            let door = DoorState::read(r, at + offset_of!(FrameFields, doors) + i * size_of::<DoorState>())?;
            frame.push_door(door).map_err(|_| Fault::over_capacity(doors_at, door_count, MAX_DOORS))?;
        }
        let detections_at = at + offset_of!(FrameFields, detection_count);
        let detection_count = r.count(detections_at, MAX_DETECTIONS)?;
        for i in 0..detection_count {
            let at = at + offset_of!(FrameFields, detections) + i * size_of::<Detection>();
            frame
                .push_detection(Detection::read(r, at)?)
                .map_err(|_| Fault::over_capacity(detections_at, detection_count, MAX_DETECTIONS))?;
        }
        Ok(frame)
    }
}
exact_bytes_by_value!(SensorFrame, "spoac.v1.SensorFrame");

impl Part for BaseCommand {
    const SHAPE: &'static Shape = &BASE_COMMAND_SHAPE;

    fn write(&self, w: &mut Writer<'_>, at: usize) {
        w.u32(at + offset_of!(BaseCommand, mode), self.mode as u32);
        w.f32s(at + offset_of!(BaseCommand, target), &self.target);
        w.f32(at + offset_of!(BaseCommand, max_speed), self.max_speed);
    }

    fn read(r: &Reader<'_>, at: usize) -> Result<BaseCommand, Fault> {
        Ok(BaseCommand {
            mode: r.tag(at + offset_of!(BaseCommand, mode), &BASE_MODE, base_mode)?,
            target: r.f32s(at + offset_of!(BaseCommand, target)),
            max_speed: r.f32(at + offset_of!(BaseCommand, max_speed)),
        })
    }
}

impl Part for HandCommand {
    const SHAPE: &'static Shape = &HAND_COMMAND_SHAPE;

    fn write(&self, w: &mut Writer<'_>, at: usize) {
        w.u32(at + offset_of!(HandCommand, mode), self.mode as u32);
        w.u32(at + offset_of!(HandCommand, grip), self.grip as u32);
        w.f32s(at + offset_of!(HandCommand, target), &self.target);
        w.f32(at + offset_of!(HandCommand, max_speed), self.max_speed);
    }

    fn read(r: &Reader<'_>, at: usize) -> Result<HandCommand, Fault> {
        Ok(HandCommand {
            mode: r.tag(at + offset_of!(HandCommand, mode), &ARM_MODE, arm_mode)?,
            grip: r.tag(at + offset_of!(HandCommand, grip), &GRIP_COMMAND, grip_command)?,
            target: r.f32s(at + offset_of!(HandCommand, target)),
            max_speed: r.f32(at + offset_of!(HandCommand, max_speed)),
        })
    }
}

impl Part for MotorCommand {
    const SHAPE: &'static Shape = &MOTOR_SHAPE;

    fn write(&self, w: &mut Writer<'_>, at: usize) {
        w.u64(at + offset_of!(MotorCommand, sequence), self.sequence);
        w.u64(at + offset_of!(MotorCommand, tick), self.tick);
        self.base.write(w, at + offset_of!(MotorCommand, base));
        for (i, hand) in self.hands.iter().enumerate() {
            hand.write(w, at + offset_of!(MotorCommand, hands) + i * size_of::<HandCommand>());
        }
        w.f32s(at + offset_of!(MotorCommand, head), &self.head);
    }

    fn read(r: &Reader<'_>, at: usize) -> Result<MotorCommand, Fault> {
        let mut command = MotorCommand::HOLD;
        command.sequence = r.u64(at + offset_of!(MotorCommand, sequence));
        command.tick = r.u64(at + offset_of!(MotorCommand, tick));
        command.base = BaseCommand::read(r, at + offset_of!(MotorCommand, base))?;
        for (i, hand) in command.hands.iter_mut().enumerate() {
            *hand = HandCommand::read(r, at + offset_of!(MotorCommand, hands) + i * size_of::<HandCommand>())?;
        }
        command.head = r.f32s(at + offset_of!(MotorCommand, head));
        Ok(command)
    }
}
exact_bytes_by_value!(MotorCommand, "spoac.v1.MotorCommand");

//! Initial layouts of the simulated kitchen: which objects exist, where they start
//! and where the robot stands. The named presets match the tasks of thesis
//! section 5.4; [`Layout::jittered`] is the seeded randomisation hook for soak tests.

use core::fmt;

use spoac_ipc_schema::{Name, RIGHT_HAND};

use crate::rng::SplitMix64;
use crate::variant::{Variant, VariantSpecError};
use spoac_perception::kitchen::{Surface, Workspace};

/// Most objects one layout can hold (the world preallocates for this many).
pub const MAX_OBJECTS: usize = 16;

/// Names of the presets, in the order `spoac sim --help` lists them.
pub const PRESET_NAMES: [&str; 4] = ["make-drink", "holding-cup", "stacked", "combined"];

/// Where an object starts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Placement {
    /// Standing on a surface with its centre above `(x, y)`.
    OnSurface {
        /// The surface.
        surface: Surface,
        /// x of the centre (m).
        x: f32,
        /// y of the centre (m).
        y: f32,
    },
    /// Standing centred on another object of the layout (index into
    /// [`Layout::objects`], which must come earlier).
    OnTopOf(usize),
    /// Held in a hand ([`RIGHT_HAND`] or [`LEFT_HAND`](spoac_ipc_schema::LEFT_HAND)).
    InHand(usize),
}

/// One object of a layout.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObjectSpec {
    /// Instance id, also the camera's detection id (`cup1`).
    pub id: Name,
    /// Recognised class (`cup`, `applejuice`).
    pub class: Name,
    /// Colour (`blue`).
    pub colour: Name,
    /// Bounding-box extent x, y, z (m).
    pub size: [f32; 3],
    /// Mass (kg).
    pub mass_kg: f32,
    /// Shape for the physics.
    pub shape: Shape,
    /// Start.
    pub placement: Placement,
}

/// Collision shape of an object.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shape {
    /// Upright cylinder (cups); diameter = size x.
    Cylinder,
    /// Box (cartons).
    Box,
}

/// A layout: objects and the robot's start.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    /// Preset name or a caller's label.
    pub name: &'static str,
    /// Base start pose x, y, heading.
    pub robot_pose: [f32; 3],
    /// Objects, at most [`MAX_OBJECTS`].
    pub objects: Vec<ObjectSpec>,
    /// How far the fridge door stands open at the start (rad; 0 = closed, at
    /// most `DOOR_MAX_ANGLE`): someone may have left it open.
    pub door_rad: f32,
}

/// A layout name is not a preset, or a variant spec is malformed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum LayoutError {
    /// Unknown preset name.
    #[error(
        "unknown layout {name:?}: expected one of make-drink, holding-cup, stacked, combined, \
         or a variant spec such as `cups=2,stacked`"
    )]
    UnknownPreset {
        /// What was asked for.
        name: String,
    },
    /// A variant spec ([`Variant::parse`]) that does not parse.
    #[error("layout {spec:?}: {error}")]
    BadVariant {
        /// The spec.
        spec: String,
        /// What is wrong.
        error: VariantSpecError,
    },
}

/// The blue cup of the thesis (`cup1`).
pub fn cup1(placement: Placement) -> ObjectSpec {
    cup("cup1", "blue", placement)
}

/// A second cup (`cup2`, red) for the stacking tasks.
pub fn cup2(placement: Placement) -> ObjectSpec {
    cup("cup2", "red", placement)
}

fn cup(id: &'static str, colour: &'static str, placement: Placement) -> ObjectSpec {
    ObjectSpec {
        id: Name::from_static(id),
        class: Name::from_static("cup"),
        colour: Name::from_static(colour),
        size: [0.08, 0.08, 0.10],
        mass_kg: 0.25,
        shape: Shape::Cylinder,
        placement,
    }
}

/// The apple-juice carton (`applejuice`) on the fridge shelf.
pub fn applejuice() -> ObjectSpec {
    let [x, y, _] = Surface::FridgeShelf.place_point();
    ObjectSpec {
        id: Name::from_static("applejuice"),
        class: Name::from_static("applejuice"),
        colour: Name::from_static("yellow"),
        size: [0.07, 0.07, 0.20],
        mass_kg: 1.0,
        shape: Shape::Box,
        placement: Placement::OnSurface { surface: Surface::FridgeShelf, x, y },
    }
}

fn on_stove() -> Placement {
    let [x, y, _] = Surface::Stove.place_point();
    Placement::OnSurface { surface: Surface::Stove, x, y }
}

impl Layout {
    /// A preset by name: `make-drink` (robot at the Sideboard, cup1 on the Stove,
    /// applejuice in the closed fridge), `holding-cup` (the same with cup1 already in
    /// the right hand), `stacked` (cup2 on cup1 on the Stove), `combined` (stacked
    /// cups and the applejuice).
    pub fn preset(name: &str) -> Result<Layout, LayoutError> {
        let robot_pose = Workspace::Sideboard.standing_pose();
        let (name, objects) = match name {
            "make-drink" => ("make-drink", vec![cup1(on_stove()), applejuice()]),
            "holding-cup" => ("holding-cup", vec![cup1(Placement::InHand(RIGHT_HAND)), applejuice()]),
            "stacked" => ("stacked", vec![cup1(on_stove()), cup2(Placement::OnTopOf(0))]),
            "combined" => ("combined", vec![cup1(on_stove()), cup2(Placement::OnTopOf(0)), applejuice()]),
            other => return Err(LayoutError::UnknownPreset { name: other.to_owned() }),
        };
        Ok(Layout { name, robot_pose, objects, door_rad: 0.0 })
    }

    /// A preset name, or a variant spec ([`Variant::parse`]: any text with `=` or
    /// `,`, e.g. `cups=2,stacked,seed=4`).
    pub fn from_spec(spec: &str) -> Result<Layout, LayoutError> {
        if spec.contains('=') || spec.contains(',') {
            let variant =
                Variant::parse(spec).map_err(|error| LayoutError::BadVariant { spec: spec.to_owned(), error })?;
            Ok(variant.layout())
        } else {
            Layout::preset(spec.trim())
        }
    }

    /// `make-drink`.
    pub fn make_drink() -> Layout {
        Layout::preset("make-drink").expect("preset exists")
    }

    /// This layout with every object standing on a surface moved by up to
    /// `amount_m` in x and y (uniform, from `seed`), kept on its surface. Objects on
    /// top of others and in hands move with what carries them.
    pub fn jittered(&self, seed: u64, amount_m: f32) -> Layout {
        let mut rng = SplitMix64::stream(seed, 0x4A17);
        let mut layout = self.clone();
        for object in &mut layout.objects {
            if let Placement::OnSurface { surface, x, y } = &mut object.placement {
                let margin = object.size[0].max(object.size[1]) / 2.0 + 0.01;
                let [x0, x1, y0, y1] = surface.footprint();
                *x = (*x + rng.symmetric(amount_m)).clamp(x0 + margin, x1 - margin);
                *y = (*y + rng.symmetric(amount_m)).clamp(y0 + margin, y1 - margin);
            }
        }
        layout
    }
}

impl fmt::Display for Layout {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} (", self.name)?;
        for (i, object) in self.objects.iter().enumerate() {
            if i > 0 {
                f.write_str(", ")?;
            }
            write!(f, "{}", object.id)?;
        }
        f.write_str(")")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_preset_exists_and_unknown_names_are_rejected() {
        for name in PRESET_NAMES {
            assert_eq!(Layout::preset(name).unwrap().name, name);
        }
        let err = Layout::preset("breakfast").unwrap_err();
        assert!(err.to_string().contains("breakfast") && err.to_string().contains("make-drink"));
    }

    #[test]
    fn specs_are_presets_or_variants() {
        assert_eq!(Layout::from_spec("stacked").unwrap(), Layout::preset("stacked").unwrap());
        let variant = Layout::from_spec("cups=2,stacked").unwrap();
        assert_eq!(variant.name, "variant");
        assert_eq!(variant.objects.len(), 3);
        let err = Layout::from_spec("cups=2,stacked,colour=red").unwrap_err();
        assert!(err.to_string().contains("column 16") && err.to_string().contains("colour"), "{err}");
        assert!(Layout::from_spec("breakfast").unwrap_err().to_string().contains("variant spec"));
    }

    #[test]
    fn jitter_is_seeded_and_stays_on_the_surface() {
        let base = Layout::make_drink();
        let a = base.jittered(3, 0.05);
        assert_eq!(a, base.jittered(3, 0.05));
        assert_ne!(a, base.jittered(4, 0.05));
        for object in &a.objects {
            if let Placement::OnSurface { surface, x, y } = object.placement {
                assert!(surface.contains_xy(x, y, 0.0));
            }
        }
    }
}

//! Layout tables: for each type, every field's name, offset, size and type. The
//! schema text of a recording is rendered from them, and a decode error names its
//! field by looking its offset up in them. Offsets and sizes come from
//! `offset_of!` and `size_of` through [`field!`](super::layout::field), so a table
//! cannot name a field at an offset the compiler does not put it.

use core::fmt::Write as _;

/// A primitive field, little-endian.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Prim {
    U8,
    U16,
    U32,
    U64,
    I64,
    F32,
    F64,
    Bool,
}

impl Prim {
    pub(crate) const fn size(self) -> usize {
        match self {
            Prim::U8 | Prim::Bool => 1,
            Prim::U16 => 2,
            Prim::U32 | Prim::F32 => 4,
            Prim::U64 | Prim::I64 | Prim::F64 => 8,
        }
    }

    const fn name(self) -> &'static str {
        match self {
            Prim::U8 => "u8",
            Prim::U16 => "u16",
            Prim::U32 => "u32",
            Prim::U64 => "u64",
            Prim::I64 => "i64",
            Prim::F32 => "f32 (IEEE 754 bits)",
            Prim::F64 => "f64 (IEEE 754 bits)",
            Prim::Bool => "bool (one byte, 0 or 1)",
        }
    }
}

/// A `#[repr(C)]` enum's tags (a `u32` in memory).
#[derive(Debug)]
pub(crate) struct EnumDesc {
    pub(crate) name: &'static str,
    pub(crate) variants: &'static [(&'static str, u32)],
}

/// One member of a tagged union (the payload of a data-carrying enum).
#[derive(Debug)]
pub(crate) struct Variant {
    pub(crate) name: &'static str,
    pub(crate) ty: Ty,
}

/// The type of a field.
#[derive(Debug)]
pub(crate) enum Ty {
    Prim(Prim),
    /// How many slots of the array `of` are used (or a name's length in bytes).
    Count {
        prim: Prim,
        capacity: usize,
        of: &'static str,
    },
    Enum(&'static EnumDesc),
    Struct(&'static Shape),
    Array(usize, &'static Ty),
    /// The payload of a data-carrying enum: which member is live is said by `tag`.
    Union {
        tag: &'static str,
        size: usize,
        variants: &'static [Variant],
    },
}

impl Ty {
    pub(crate) const fn size(&self) -> usize {
        match self {
            Ty::Prim(prim) | Ty::Count { prim, .. } => prim.size(),
            Ty::Enum(_) => 4,
            Ty::Struct(shape) => shape.size,
            Ty::Array(len, elem) => *len * elem.size(),
            Ty::Union { size, .. } => *size,
        }
    }

    fn describe(&self) -> String {
        match self {
            Ty::Prim(prim) => prim.name().to_owned(),
            Ty::Count { prim, capacity, of } => format!("{}: used length of `{of}`, at most {capacity}", prim.name()),
            Ty::Enum(desc) => format!("enum {} (u32 tag)", desc.name),
            Ty::Struct(shape) => format!("struct {}", shape.name),
            Ty::Array(len, elem) => format!("[{}; {len}], stride {}", elem.describe(), elem.size()),
            Ty::Union { tag, variants, .. } => {
                let members: Vec<String> =
                    variants.iter().map(|v| format!("{}: {}", v.name, v.ty.describe())).collect();
                format!("union chosen by `{tag}`, each member at its start, rest zero: {}", members.join(" | "))
            }
        }
    }
}

/// One field of a struct.
#[derive(Debug)]
pub(crate) struct Field {
    pub(crate) name: &'static str,
    pub(crate) offset: usize,
    /// `size_of` the field's Rust type; a test checks that `ty` has the same size.
    pub(crate) size: usize,
    pub(crate) ty: Ty,
}

/// A struct: its size and alignment (of the real type) and its fields in order.
#[derive(Debug)]
pub(crate) struct Shape {
    pub(crate) name: &'static str,
    pub(crate) size: usize,
    pub(crate) align: usize,
    pub(crate) fields: &'static [Field],
}

/// `size_of` the field that `project` reaches (never called: only its type counts).
pub(crate) const fn size_of_field<S, F>(_project: fn(&S) -> &F) -> usize {
    core::mem::size_of::<F>()
}

/// A [`Field`] of `$owner` named after the Rust field, at its compiler offset.
macro_rules! field {
    ($owner:ty, $field:ident, $ty:expr) => {
        $crate::exact::layout::Field {
            name: stringify!($field),
            offset: core::mem::offset_of!($owner, $field),
            size: $crate::exact::layout::size_of_field::<$owner, _>(|s| &s.$field),
            ty: $ty,
        }
    };
}
pub(crate) use field;

/// The [`Shape`] of `$ty` (size and alignment of the real type) with `$fields`.
macro_rules! shape {
    ($ty:ty, $name:literal, [$($field:expr),+ $(,)?]) => {
        $crate::exact::layout::Shape {
            name: $name,
            size: core::mem::size_of::<$ty>(),
            align: core::mem::align_of::<$ty>(),
            fields: &[$($field),+],
        }
    };
}
pub(crate) use shape;

/// The [`EnumDesc`] `$desc` of a fieldless `#[repr(C)]` enum and `$known`, the
/// function from a tag to the variant. The match below fails the build when the
/// enum gains a variant the list does not have, so a tag can never be unknown to
/// the reader of the build that wrote it.
macro_rules! tags {
    ($desc:ident, $known:ident, $ty:ident { $($variant:ident),+ $(,)? }) => {
        pub(crate) const $desc: $crate::exact::layout::EnumDesc = $crate::exact::layout::EnumDesc {
            name: stringify!($ty),
            variants: &[$((stringify!($variant), $ty::$variant as u32)),+],
        };

        pub(crate) fn $known(tag: u32) -> Option<$ty> {
            $(if tag == $ty::$variant as u32 {
                return Some($ty::$variant);
            })+
            None
        }

        const _: () = assert!(core::mem::size_of::<$ty>() == 4 && core::mem::align_of::<$ty>() == 4);
        const _: fn($ty) = |value| match value {
            $($ty::$variant => ()),+
        };
    };
}
pub(crate) use tags;

/// The schema text of `top`: a header with the conventions, then every struct and
/// enum it contains, each once.
pub(crate) fn render(schema: &str, top: &Shape) -> String {
    let mut shapes = Vec::new();
    let mut enums = Vec::new();
    collect(top, &mut shapes, &mut enums);
    let mut out = String::new();
    let _ = writeln!(out, "{schema}: the exact bytes of struct {}, {} bytes, align {}", top.name, top.size, top.align);
    out.push_str(
        "Layout: #[repr(C)] of this build, little-endian; integers as two's complement, floats as IEEE 754 bits.\n\
         A bool is one byte, 0 or 1; an enum is a u32 tag from its list below; a name or text is\n\
         its length in bytes, then that many bytes of UTF-8.\n\
         Padding, array slots past their used length, bytes of a name or text past its length\n\
         and union bytes past the live member are zero.\n",
    );
    for shape in shapes {
        let _ = writeln!(out, "\nstruct {} (size {}, align {})", shape.name, shape.size, shape.align);
        let _ = writeln!(out, "  {:>6}  {:>6}  {:<20}  type", "offset", "size", "field");
        let mut end = 0;
        for field in shape.fields {
            if field.offset > end {
                let _ = writeln!(out, "  {end:>6}  {:>6}  {:<20}  zero", field.offset - end, "(padding)");
            }
            let _ =
                writeln!(out, "  {:>6}  {:>6}  {:<20}  {}", field.offset, field.size, field.name, field.ty.describe());
            end = field.offset + field.size;
        }
        if shape.size > end {
            let _ = writeln!(out, "  {end:>6}  {:>6}  {:<20}  zero", shape.size - end, "(padding)");
        }
    }
    for desc in enums {
        let tags: Vec<String> = desc.variants.iter().map(|(name, tag)| format!("{name} = {tag}")).collect();
        let _ = writeln!(out, "\nenum {} (u32 tag): {}", desc.name, tags.join(", "));
    }
    out
}

fn collect<'a>(shape: &'a Shape, shapes: &mut Vec<&'a Shape>, enums: &mut Vec<&'a EnumDesc>) {
    if shapes.iter().any(|s| core::ptr::eq(*s, shape) || s.name == shape.name) {
        return;
    }
    shapes.push(shape);
    for field in shape.fields {
        collect_ty(&field.ty, shapes, enums);
    }
}

fn collect_ty<'a>(ty: &'a Ty, shapes: &mut Vec<&'a Shape>, enums: &mut Vec<&'a EnumDesc>) {
    match ty {
        Ty::Prim(_) | Ty::Count { .. } => {}
        Ty::Enum(desc) => {
            if !enums.iter().any(|e| e.name == desc.name) {
                enums.push(desc);
            }
        }
        Ty::Struct(shape) => collect(shape, shapes, enums),
        Ty::Array(_, elem) => collect_ty(elem, shapes, enums),
        Ty::Union { variants, .. } => variants.iter().for_each(|v| collect_ty(&v.ty, shapes, enums)),
    }
}

/// The path of the field that holds byte `offset` of `shape`
/// (`objects[3].properties[2].value.tag`, `(padding)` between fields).
pub(crate) fn path_at(shape: &Shape, offset: usize) -> String {
    let mut path = String::new();
    walk_shape(shape, offset, &mut path);
    path
}

fn walk_shape(shape: &Shape, rel: usize, path: &mut String) {
    if !path.is_empty() {
        path.push('.');
    }
    match shape.fields.iter().find(|f| (f.offset..f.offset + f.size).contains(&rel)) {
        Some(field) => {
            path.push_str(field.name);
            walk_ty(&field.ty, rel - field.offset, path);
        }
        None => path.push_str("(padding)"),
    }
}

fn walk_ty(ty: &Ty, rel: usize, path: &mut String) {
    match ty {
        Ty::Struct(shape) => walk_shape(shape, rel, path),
        Ty::Array(_, elem) => {
            let stride = elem.size();
            let _ = write!(path, "[{}]", rel / stride);
            walk_ty(elem, rel % stride, path);
        }
        Ty::Prim(_) | Ty::Count { .. } | Ty::Enum(_) | Ty::Union { .. } => {}
    }
}

/// Every shape reachable from `shape` (itself first), for the table checks in tests.
#[cfg(test)]
pub(crate) fn reachable(shape: &'static Shape) -> Vec<&'static Shape> {
    fn visit(shape: &'static Shape, out: &mut Vec<&'static Shape>) {
        if out.iter().any(|s| s.name == shape.name) {
            return;
        }
        out.push(shape);
        for field in shape.fields {
            visit_ty(&field.ty, out);
        }
    }
    fn visit_ty(ty: &'static Ty, out: &mut Vec<&'static Shape>) {
        match ty {
            Ty::Struct(shape) => visit(shape, out),
            Ty::Array(_, elem) => visit_ty(elem, out),
            Ty::Union { variants, .. } => variants.iter().for_each(|v| visit_ty(&v.ty, out)),
            Ty::Prim(_) | Ty::Count { .. } | Ty::Enum(_) => {}
        }
    }
    let mut out = Vec::new();
    visit(shape, &mut out);
    out
}

/// The offset of the field at `path` (`objects[3].properties[2].value.tag`): the
/// inverse of [`path_at`], so that tests name the bytes they corrupt by field.
#[cfg(test)]
pub(crate) fn offset_of_path(shape: &Shape, path: &str) -> Option<usize> {
    let mut shape = shape;
    let mut offset = 0;
    let mut segments = path.split('.').peekable();
    while let Some(segment) = segments.next() {
        let (name, indices) = match segment.find('[') {
            Some(open) => (&segment[..open], &segment[open..]),
            None => (segment, ""),
        };
        let field = shape.fields.iter().find(|f| f.name == name)?;
        offset += field.offset;
        let mut ty = &field.ty;
        for index in indices.split(']').filter(|s| !s.is_empty()) {
            let index: usize = index.strip_prefix('[')?.parse().ok()?;
            let Ty::Array(len, elem) = ty else { return None };
            if index >= *len {
                return None;
            }
            offset += index * elem.size();
            ty = elem;
        }
        if segments.peek().is_some() {
            let Ty::Struct(inner) = ty else { return None };
            shape = inner;
        }
    }
    Some(offset)
}

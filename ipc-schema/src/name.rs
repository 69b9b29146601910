//! Fixed-capacity strings that can live in shared memory: [`Name`] for identifiers
//! and [`Text`] for longer free text such as a PKS goal.

use core::fmt;

use iceoryx2::prelude::ZeroCopySend;

use crate::capacity::{CapacityError, NAME_CAPACITY, TEXT_CAPACITY};

/// An identifier of at most [`NAME_CAPACITY`] bytes of UTF-8 (object id, property
/// key, OAC or action name, colour). 32 bytes in memory.
#[derive(Clone, Copy, PartialEq, Eq, Hash, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v1.Name")]
pub struct Name {
    len: u8,
    bytes: [u8; NAME_CAPACITY],
}

const _: () = assert!(core::mem::size_of::<Name>() == 32);
const _: () = assert!(core::mem::align_of::<Name>() == 1);

impl Name {
    /// The empty name.
    pub const EMPTY: Name = Name { len: 0, bytes: [0; NAME_CAPACITY] };

    /// Copies `s` into a name; fails when it is longer than [`NAME_CAPACITY`] bytes.
    pub const fn new(s: &str) -> Result<Name, CapacityError> {
        let src = s.as_bytes();
        if src.len() > NAME_CAPACITY {
            return Err(CapacityError::NameTooLong { len: src.len(), capacity: NAME_CAPACITY });
        }
        let mut bytes = [0u8; NAME_CAPACITY];
        let mut i = 0;
        while i < src.len() {
            bytes[i] = src[i];
            i += 1;
        }
        Ok(Name { len: src.len() as u8, bytes })
    }

    /// Like [`Name::new`] for names known at compile time; fails the build when too long.
    pub const fn from_static(s: &'static str) -> Name {
        match Name::new(s) {
            Ok(name) => name,
            Err(_) => panic!("static name exceeds NAME_CAPACITY"),
        }
    }

    /// The name as text. Bytes from a peer that are not UTF-8 read as `"\u{fffd}"`.
    pub fn as_str(&self) -> &str {
        let len = (self.len as usize).min(NAME_CAPACITY);
        core::str::from_utf8(&self.bytes[..len]).unwrap_or("\u{fffd}")
    }

    /// True for the empty name.
    pub const fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Length in bytes.
    pub const fn len(&self) -> usize {
        self.len as usize
    }
}

impl Default for Name {
    fn default() -> Self {
        Name::EMPTY
    }
}

impl fmt::Debug for Name {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(self.as_str(), f)
    }
}

impl fmt::Display for Name {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl PartialEq<str> for Name {
    fn eq(&self, other: &str) -> bool {
        self.as_str() == other
    }
}

impl PartialEq<&str> for Name {
    fn eq(&self, other: &&str) -> bool {
        self.as_str() == *other
    }
}

impl TryFrom<&str> for Name {
    type Error = CapacityError;
    fn try_from(s: &str) -> Result<Self, Self::Error> {
        Name::new(s)
    }
}

/// Free text of at most [`TEXT_CAPACITY`] bytes of UTF-8 (a PKS goal, a reason).
#[derive(Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v1.Text")]
pub struct Text {
    len: u16,
    bytes: [u8; TEXT_CAPACITY],
}

const _: () = assert!(core::mem::size_of::<Text>() == TEXT_CAPACITY + 2);

impl Text {
    /// The empty text.
    pub const EMPTY: Text = Text { len: 0, bytes: [0; TEXT_CAPACITY] };

    /// Copies `s`; fails when it is longer than [`TEXT_CAPACITY`] bytes.
    pub fn new(s: &str) -> Result<Text, CapacityError> {
        let mut text = Text::EMPTY;
        text.set(s)?;
        Ok(text)
    }

    /// Replaces the content in place; on error the old content is kept.
    pub fn set(&mut self, s: &str) -> Result<(), CapacityError> {
        let src = s.as_bytes();
        if src.len() > TEXT_CAPACITY {
            return Err(CapacityError::TextTooLong { len: src.len(), capacity: TEXT_CAPACITY });
        }
        self.bytes[..src.len()].copy_from_slice(src);
        self.len = src.len() as u16;
        Ok(())
    }

    /// Replaces the content with as much of `s` as fits, cut at a character
    /// boundary; returns whether it was cut.
    pub fn set_truncated(&mut self, s: &str) -> bool {
        let mut cut = s.len().min(TEXT_CAPACITY);
        while !s.is_char_boundary(cut) {
            cut -= 1;
        }
        // Cannot fail: `cut` is within the capacity.
        let _ = self.set(&s[..cut]);
        cut < s.len()
    }

    /// The text. Bytes from a peer that are not UTF-8 read as `"\u{fffd}"`.
    pub fn as_str(&self) -> &str {
        let len = (self.len as usize).min(TEXT_CAPACITY);
        core::str::from_utf8(&self.bytes[..len]).unwrap_or("\u{fffd}")
    }

    /// True for the empty text.
    pub const fn is_empty(&self) -> bool {
        self.len == 0
    }
}

impl Default for Text {
    fn default() -> Self {
        Text::EMPTY
    }
}

impl fmt::Debug for Text {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(self.as_str(), f)
    }
}

impl fmt::Display for Text {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn name_of_31_bytes_fits_and_32_bytes_is_rejected() {
        let fits = "a".repeat(NAME_CAPACITY);
        assert_eq!(Name::new(&fits).unwrap().as_str(), fits);
        let too_long = "a".repeat(NAME_CAPACITY + 1);
        assert_eq!(Name::new(&too_long), Err(CapacityError::NameTooLong { len: 32, capacity: 31 }));
    }

    #[test]
    fn multibyte_names_count_bytes_not_chars() {
        // 16 two-byte characters = 32 bytes: one byte over.
        assert!(Name::new(&"ü".repeat(16)).is_err());
        assert_eq!(Name::new(&"ü".repeat(15)).unwrap().len(), 30);
    }

    #[test]
    fn text_overflow_keeps_old_content() {
        let mut text = Text::new("K(objOpen(Fridge))").unwrap();
        let err = text.set(&"x".repeat(TEXT_CAPACITY + 1)).unwrap_err();
        assert!(matches!(err, CapacityError::TextTooLong { len: 1025, .. }));
        assert_eq!(text.as_str(), "K(objOpen(Fridge))");
    }

    #[test]
    fn truncating_set_cuts_at_a_character_boundary() {
        let mut text = Text::EMPTY;
        let long = format!("{}ü", "x".repeat(TEXT_CAPACITY - 1)); // the 2-byte ü straddles the end
        assert!(text.set_truncated(&long));
        assert_eq!(text.as_str(), "x".repeat(TEXT_CAPACITY - 1));
        assert!(!text.set_truncated("short"));
        assert_eq!(text.as_str(), "short");
    }

    #[test]
    fn corrupted_length_from_a_peer_is_clamped() {
        let mut name = Name::new("cup1").unwrap();
        name.len = 200; // as if a peer wrote garbage
        assert_eq!(name.as_str().len(), NAME_CAPACITY);
    }
}

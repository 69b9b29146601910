//! A fixed-capacity vector of `Copy` values for per-tick buffers: pushes past the
//! capacity return the value back instead of growing.

/// At most `N` values, stored inline.
#[derive(Debug, Clone, Copy)]
pub struct FixedVec<T: Copy, const N: usize> {
    items: [Option<T>; N],
    len: usize,
}

impl<T: Copy, const N: usize> Default for FixedVec<T, N> {
    fn default() -> Self {
        FixedVec { items: [None; N], len: 0 }
    }
}

impl<T: Copy, const N: usize> FixedVec<T, N> {
    /// Appends; gives the value back when full.
    pub fn push(&mut self, value: T) -> Result<(), T> {
        if self.len == N {
            return Err(value);
        }
        self.items[self.len] = Some(value);
        self.len += 1;
        Ok(())
    }

    /// Number of values.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Removes everything.
    pub fn clear(&mut self) {
        self.len = 0;
    }

    /// The value at `index`.
    pub fn get(&self, index: usize) -> Option<&T> {
        self.items[..self.len].get(index).and_then(Option::as_ref)
    }

    /// The values in push order.
    pub fn iter(&self) -> impl Iterator<Item = &T> + '_ {
        self.items[..self.len].iter().filter_map(Option::as_ref)
    }

    /// Whether any value satisfies `f`.
    pub fn contains_by(&self, f: impl Fn(&T) -> bool) -> bool {
        self.iter().any(f)
    }
}

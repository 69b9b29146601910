//! The set of visited states: an open-addressing hash table over one arena.

/// Open-addressing hash set of states stored contiguously in one arena.
pub(crate) struct StateRegistry {
    words: usize,
    arena: Vec<u64>,
    table: Vec<u32>,
    len: usize,
}

fn hash_state(s: &[u64]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &w in s {
        h = (h ^ w).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        h ^= h >> 29;
    }
    h
}

impl StateRegistry {
    pub fn new(words: usize) -> Self {
        StateRegistry { words, arena: Vec::new(), table: vec![u32::MAX; 1024], len: 0 }
    }

    pub fn get(&self, id: u32) -> &[u64] {
        &self.arena[id as usize * self.words..(id as usize + 1) * self.words]
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn bytes(&self) -> u64 {
        (self.arena.capacity() * 8 + self.table.len() * 4) as u64
    }

    /// Returns (id, newly inserted).
    pub fn insert(&mut self, s: &[u64]) -> (u32, bool) {
        if (self.len + 1) * 10 > self.table.len() * 7 {
            self.grow();
        }
        let mask = self.table.len() - 1;
        let mut i = hash_state(s) as usize & mask;
        loop {
            let slot = self.table[i];
            if slot == u32::MAX {
                let id = self.len as u32;
                self.arena.extend_from_slice(s);
                self.table[i] = id;
                self.len += 1;
                return (id, true);
            }
            if self.get(slot) == s {
                return (slot, false);
            }
            i = (i + 1) & mask;
        }
    }

    fn grow(&mut self) {
        let new_len = self.table.len() * 2;
        let mut table = vec![u32::MAX; new_len];
        let mask = new_len - 1;
        for id in 0..self.len as u32 {
            let mut i = hash_state(self.get(id)) as usize & mask;
            while table[i] != u32::MAX {
                i = (i + 1) & mask;
            }
            table[i] = id;
        }
        self.table = table;
    }
}

//! The OAC queue (thesis 4.5, figure 4): a bounded double-ended queue of OAC
//! instances. `startAction` appends, `injectAction` and yields put in front.
//! A full queue refuses the OAC (the caller reports a `QueueFull` event); it never
//! grows and never drops silently.

use spoac_ipc_schema::{OAC_QUEUE_CAPACITY, OacInstance};

/// The queue is full; the OAC was not accepted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("OAC queue is full ({OAC_QUEUE_CAPACITY} entries); {0} was not accepted")]
pub struct QueueFull(pub OacInstance);

/// A ring buffer of at most [`OAC_QUEUE_CAPACITY`] OAC instances.
#[derive(Debug, Clone)]
pub struct OacQueue {
    slots: [OacInstance; OAC_QUEUE_CAPACITY],
    head: usize,
    len: usize,
}

impl Default for OacQueue {
    fn default() -> Self {
        OacQueue { slots: [OacInstance::NONE; OAC_QUEUE_CAPACITY], head: 0, len: 0 }
    }
}

impl OacQueue {
    /// Number of queued OACs.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when nothing is queued.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// True when another OAC would be refused.
    pub fn is_full(&self) -> bool {
        self.len == OAC_QUEUE_CAPACITY
    }

    fn index(&self, i: usize) -> usize {
        (self.head + i) % OAC_QUEUE_CAPACITY
    }

    /// Appends (startAction).
    // The refused OAC comes back in the error so the caller can report it (a
    // `QueueFull` event names it) without a copy kept aside; boxing it would
    // allocate in the loop, and the error is as large as the OAC by design.
    #[allow(clippy::result_large_err)]
    pub fn push_back(&mut self, oac: OacInstance) -> Result<(), QueueFull> {
        if self.is_full() {
            return Err(QueueFull(oac));
        }
        let tail = self.index(self.len);
        self.slots[tail] = oac;
        self.len += 1;
        Ok(())
    }

    /// Puts in front (injectAction, yield).
    // The refused OAC comes back in the error so the caller can report it (a
    // `QueueFull` event names it) without a copy kept aside; boxing it would
    // allocate in the loop, and the error is as large as the OAC by design.
    #[allow(clippy::result_large_err)]
    pub fn push_front(&mut self, oac: OacInstance) -> Result<(), QueueFull> {
        if self.is_full() {
            return Err(QueueFull(oac));
        }
        self.head = (self.head + OAC_QUEUE_CAPACITY - 1) % OAC_QUEUE_CAPACITY;
        self.slots[self.head] = oac;
        self.len += 1;
        Ok(())
    }

    /// The front OAC.
    pub fn front(&self) -> Option<&OacInstance> {
        (self.len > 0).then(|| &self.slots[self.head])
    }

    /// Takes the front OAC.
    pub fn pop_front(&mut self) -> Option<OacInstance> {
        if self.len == 0 {
            return None;
        }
        let oac = self.slots[self.head];
        self.head = self.index(1);
        self.len -= 1;
        Some(oac)
    }

    /// Removes the OAC with `instance_id`; returns it.
    pub fn remove(&mut self, instance_id: u64) -> Option<OacInstance> {
        let position = self.iter().position(|o| o.instance_id == instance_id)?;
        let removed = self.slots[self.index(position)];
        for i in position..self.len - 1 {
            let (to, from) = (self.index(i), self.index(i + 1));
            self.slots[to] = self.slots[from];
        }
        self.len -= 1;
        Some(removed)
    }

    /// Whether an OAC with `instance_id` is queued.
    pub fn contains(&self, instance_id: u64) -> bool {
        self.iter().any(|o| o.instance_id == instance_id)
    }

    /// Removes everything.
    pub fn clear(&mut self) {
        self.head = 0;
        self.len = 0;
    }

    /// Front to back.
    pub fn iter(&self) -> impl Iterator<Item = &OacInstance> + '_ {
        (0..self.len).map(move |i| &self.slots[self.index(i)])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn oac(id: u64) -> OacInstance {
        OacInstance::new(id, "look-around", &[]).unwrap()
    }

    fn ids(queue: &OacQueue) -> Vec<u64> {
        queue.iter().map(|o| o.instance_id).collect()
    }

    #[test]
    fn start_appends_and_inject_goes_in_front() {
        let mut queue = OacQueue::default();
        queue.push_back(oac(1)).unwrap();
        queue.push_back(oac(2)).unwrap();
        queue.push_front(oac(3)).unwrap();
        assert_eq!(ids(&queue), [3, 1, 2]);
        assert_eq!(queue.pop_front().unwrap().instance_id, 3);
        assert_eq!(ids(&queue), [1, 2]);
    }

    #[test]
    fn full_queue_refuses_and_keeps_what_it_has() {
        let mut queue = OacQueue::default();
        for id in 0..OAC_QUEUE_CAPACITY as u64 {
            queue.push_back(oac(id)).unwrap();
        }
        assert_eq!(queue.push_back(oac(99)), Err(QueueFull(oac(99))));
        assert_eq!(queue.push_front(oac(98)), Err(QueueFull(oac(98))));
        assert_eq!(queue.len(), OAC_QUEUE_CAPACITY);
        assert_eq!(queue.front().unwrap().instance_id, 0);
    }

    #[test]
    fn remove_from_the_middle_across_the_wrap() {
        let mut queue = OacQueue::default();
        for id in 0..5 {
            queue.push_front(oac(id)).unwrap(); // head wraps below zero
        }
        assert_eq!(ids(&queue), [4, 3, 2, 1, 0]);
        assert_eq!(queue.remove(2).unwrap().instance_id, 2);
        assert_eq!(ids(&queue), [4, 3, 1, 0]);
        assert!(queue.remove(2).is_none());
        assert!(!queue.contains(2) && queue.contains(4));
    }
}

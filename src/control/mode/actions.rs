//! A fixed-capacity, allocation-free list of the actions of one step.

use super::types::Action;

/// Capacity of [`Actions`]. The longest step (a hazard halting a teaching session: publish the
/// hazard, stop the base, stop recording, play a sound, publish the mode change) needs 5; the
/// tests check every step stays within this.
pub const MAX_ACTIONS: usize = 8;

/// The actions of one step, in the order the shell should carry them out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Actions {
    items: [Option<Action>; MAX_ACTIONS],
    len: usize,
}

impl Default for Actions {
    fn default() -> Self {
        Self::new()
    }
}

impl Actions {
    pub const fn new() -> Self {
        Self {
            items: [None; MAX_ACTIONS],
            len: 0,
        }
    }

    /// Appends an action. Past the capacity the action is dropped — never a panic on the control
    /// path in a release build; debug builds (the tests) assert, and the tests show no step comes
    /// near the capacity.
    pub(crate) fn push(&mut self, a: Action) {
        if let Some(slot) = self.items.get_mut(self.len) {
            *slot = Some(a);
            self.len += 1;
        } else {
            debug_assert!(
                false,
                "mode machine step produced more than {MAX_ACTIONS} actions"
            );
        }
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    pub fn iter(&self) -> impl Iterator<Item = Action> + '_ {
        self.items[..self.len].iter().flatten().copied()
    }

    /// True if an action equal to `a` is in the list.
    pub fn contains(&self, a: &Action) -> bool {
        self.iter().any(|x| x == *a)
    }

    /// The reply of this step, if the event was a command.
    pub fn reply(&self) -> Option<super::types::Reply> {
        self.iter().find_map(|a| match a {
            Action::Reply(r) => Some(r),
            _ => None,
        })
    }
}

impl<'a> IntoIterator for &'a Actions {
    type Item = Action;
    type IntoIter = std::iter::Copied<std::iter::Flatten<std::slice::Iter<'a, Option<Action>>>>;

    fn into_iter(self) -> Self::IntoIter {
        self.items[..self.len].iter().flatten().copied()
    }
}

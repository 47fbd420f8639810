//! The set of blocked cells, as a bit set sized once for the grid.

use crate::control::geometry::Cell;

/// Blocked cells of an `nx × ny` grid. Allocated once at construction; inserting, removing and
/// testing never allocate.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BlockedSet {
    nx: u16,
    ny: u16,
    words: Vec<u64>,
    count: usize,
}

impl BlockedSet {
    pub fn new(nx: u16, ny: u16) -> Self {
        let cells = usize::from(nx) * usize::from(ny);
        Self {
            nx,
            ny,
            words: vec![0; cells.div_ceil(64)],
            count: 0,
        }
    }

    pub fn in_grid(&self, c: Cell) -> bool {
        c.col < self.nx && c.row < self.ny
    }

    fn slot(&self, c: Cell) -> Option<(usize, u64)> {
        self.in_grid(c).then(|| {
            let i = usize::from(c.row) * usize::from(self.nx) + usize::from(c.col);
            (i / 64, 1u64 << (i % 64))
        })
    }

    pub fn contains(&self, c: Cell) -> bool {
        self.slot(c)
            .and_then(|(w, m)| self.words.get(w).map(|word| word & m != 0))
            .unwrap_or(false)
    }

    /// Adds an in-grid cell; returns whether it was newly added (cells outside are ignored).
    pub fn insert(&mut self, c: Cell) -> bool {
        let Some((w, m)) = self.slot(c) else {
            return false;
        };
        let Some(word) = self.words.get_mut(w) else {
            return false;
        };
        let new = *word & m == 0;
        *word |= m;
        self.count += usize::from(new);
        new
    }

    /// Removes a cell; returns whether it was there.
    pub fn remove(&mut self, c: Cell) -> bool {
        let Some((w, m)) = self.slot(c) else {
            return false;
        };
        let Some(word) = self.words.get_mut(w) else {
            return false;
        };
        let was = *word & m != 0;
        *word &= !m;
        self.count -= usize::from(was);
        was
    }

    pub fn len(&self) -> usize {
        self.count
    }

    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// The blocked cells in row-major order.
    pub fn iter(&self) -> impl Iterator<Item = Cell> + '_ {
        let nx = self.nx;
        (0..self.ny)
            .flat_map(move |r| (0..nx).map(move |c| Cell::new(c, r)))
            .filter(|c| self.contains(*c))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn insert_remove_iterate() {
        let mut s = BlockedSet::new(10, 9);
        assert!(s.insert(Cell::new(9, 8)));
        assert!(!s.insert(Cell::new(9, 8)));
        assert!(s.insert(Cell::new(0, 0)));
        assert!(!s.insert(Cell::new(10, 0)), "outside is ignored");
        assert_eq!(s.len(), 2);
        assert_eq!(
            s.iter().collect::<Vec<_>>(),
            vec![Cell::new(0, 0), Cell::new(9, 8)]
        );
        assert!(s.remove(Cell::new(0, 0)));
        assert!(!s.remove(Cell::new(0, 0)));
        assert!(!s.contains(Cell::new(0, 0)));
        assert!(s.contains(Cell::new(9, 8)));
        assert_eq!(s.len(), 1);
    }
}

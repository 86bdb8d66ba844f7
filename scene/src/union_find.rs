//! Disjoint sets over `u32` ids ([`DisjointSets`]), each set's root its lowest id: smooth normals, the Htex weld
//! and corner fans and the raster's closed-solid test group vertices and halfedges with it.
//!
//! ```
//! use shadel_scene::union_find::DisjointSets;
//! let mut sets = DisjointSets::new(5);
//! sets.union(3, 1);
//! sets.union(4, 3);
//! assert_eq!((sets.find(4), sets.find(2)), (1, 2));
//! ```

/// Union-find with path halving; the root of a set is its lowest id, so roots do not depend on
/// the order of the unions.
#[derive(Clone, Debug)]
pub struct DisjointSets {
    parent: Vec<u32>,
}

impl DisjointSets {
    /// `n` singletons, ids `0..n`.
    pub fn new(n: usize) -> Self {
        DisjointSets { parent: (0..n as u32).collect() }
    }

    /// The root (lowest id) of `x`'s set.
    pub fn find(&mut self, mut x: u32) -> u32 {
        let p = &mut self.parent;
        while p[x as usize] != x {
            p[x as usize] = p[p[x as usize] as usize];
            x = p[x as usize];
        }
        x
    }

    /// Joins the sets of `a` and `b`.
    pub fn union(&mut self, a: u32, b: u32) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra != rb {
            self.parent[ra.max(rb) as usize] = ra.min(rb);
        }
    }
}

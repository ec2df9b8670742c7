//! An R-tree (the `rstar` crate) over a polygon's edges, for the map checks that ask which edges
//! come near a point or a segment: O(log n + k) per query, k the edges whose bounding boxes
//! meet the query's. Each query counts the edges it tests, so a caller can bound the total work
//! on maps built to make k large (long edges whose boxes all overlap).

use std::cell::Cell;

use rstar::{RTree, RTreeObject, AABB};

use super::{point_segment_distance, Vec2};

#[derive(Debug, Clone, Copy)]
struct IndexedEdge {
    a: Vec2,
    b: Vec2,
}

impl RTreeObject for IndexedEdge {
    type Envelope = AABB<[f32; 2]>;

    fn envelope(&self) -> Self::Envelope {
        AABB::from_corners([self.a.x, self.a.y], [self.b.x, self.b.y])
    }
}

/// The edges of a closed polygon in an R-tree, bulk-loaded in O(n log n).
#[derive(Debug)]
pub struct EdgeIndex {
    tree: RTree<IndexedEdge>,
    tests: Cell<u64>,
}

impl EdgeIndex {
    /// Indexes the edges of the closed polygon `poly` (edge `i` from vertex `i` to `i + 1`).
    pub fn new(poly: &[Vec2]) -> EdgeIndex {
        let n = poly.len();
        let edges = (0..n).map(|i| IndexedEdge { a: poly[i], b: poly[(i + 1) % n] }).collect();
        EdgeIndex { tree: RTree::bulk_load(edges), tests: Cell::new(0) }
    }

    /// How many edges the queries so far have tested.
    pub fn tests(&self) -> u64 {
        self.tests.get()
    }

    /// Whether some edge whose box meets the box `lo..hi` satisfies `hit(a, b)`.
    fn any_near(&self, lo: Vec2, hi: Vec2, mut hit: impl FnMut(Vec2, Vec2) -> bool) -> bool {
        let query = AABB::from_corners([lo.x, lo.y], [hi.x, hi.y]);
        self.tree.locate_in_envelope_intersecting(query).any(|e| {
            self.tests.set(self.tests.get() + 1);
            hit(e.a, e.b)
        })
    }

    /// Whether some edge satisfies `accept(d)` for its distance `d` from `p`, looking only at the
    /// edges within `reach` of `p` (an `accept` that holds beyond `reach` is not asked).
    pub fn any_distance(&self, p: Vec2, reach: f32, mut accept: impl FnMut(f32) -> bool) -> bool {
        // Widened by a part in 10⁶ so that f32 rounding of the box never drops an edge at `reach`.
        let r = reach.max(0.0) * (1.0 + 1e-6) + 1e-6;
        let d = Vec2::new(r, r);
        self.any_near(p - d, p + d, |a, b| accept(point_segment_distance(p, a, b)))
    }

    /// Whether the segment `ab` properly crosses an edge ([`super::segment_crosses_segment`]:
    /// crossings within `tol` of either segment's end are ignored).
    pub fn crosses(&self, a: Vec2, b: Vec2, tol: f32) -> bool {
        let pad = Vec2::new(tol, tol);
        let lo = Vec2::new(a.x.min(b.x), a.y.min(b.y)) - pad;
        let hi = Vec2::new(a.x.max(b.x), a.y.max(b.y)) + pad;
        self.any_near(lo, hi, |c, d| super::segment_crosses_segment(a, b, c, d, tol))
    }
}

//! Plane sweeps over a polygon's edges, in O(n log n) whatever the polygon: whether it is simple
//! ([`polygon_crossing`], Shamos–Hoey), and on which side of it many points lie
//! ([`points_in_simple_polygon`]).
//!
//! Both sweep a line across the plane in lexicographic (x, then y) order, which tilts it by an
//! infinitesimal angle so that vertical edges need no special case, and keep the edges it
//! crosses in a `BTreeSet` ordered bottom to top. Every predicate is Shewchuk's exact
//! orientation test (the `robust` crate) on the f32 coordinates widened to f64, so the answers
//! are exact: no tolerance, no rounding, whatever the input.
//!
//! Why hand-written: the sweeps of `geo` (the well-kept crate for polygon validity) test every
//! pair of x-overlapping edges, which is quadratic on the inputs this module exists for (a
//! boundary that crosses itself thousands of times), and `geo`'s validation enumerates every
//! self-intersection before answering.

use std::cmp::Ordering;
use std::collections::BTreeSet;

use super::Vec2;

type P = [f64; 2];

fn widen(p: Vec2) -> P {
    [f64::from(p.x), f64::from(p.y)]
}

/// Lexicographic order of points: the sweep's order.
fn lex(a: P, b: P) -> Ordering {
    a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1]))
}

/// Exact orientation: > 0 when `c` is left of (above) the directed line `a → b`, 0 on it.
fn orient(a: P, b: P, c: P) -> f64 {
    let k = |p: P| robust::Coord { x: p[0], y: p[1] };
    robust::orient2d(k(a), k(b), k(c))
}

/// Whether `p`, collinear with `a` and `b`, lies on the closed segment `ab`.
fn within(a: P, b: P, p: P) -> bool {
    p[0] >= a[0].min(b[0]) && p[0] <= a[0].max(b[0]) && p[1] >= a[1].min(b[1]) && p[1] <= a[1].max(b[1])
}

/// Whether the closed segments `ab` and `cd` share a point (touching included), exactly.
pub fn segments_intersect_exact(a: Vec2, b: Vec2, c: Vec2, d: Vec2) -> bool {
    closed_intersect(widen(a), widen(b), widen(c), widen(d))
}

fn closed_intersect(a: P, b: P, c: P, d: P) -> bool {
    let (o1, o2, o3, o4) = (orient(a, b, c), orient(a, b, d), orient(c, d, a), orient(c, d, b));
    let opposite = |x: f64, y: f64| (x > 0.0 && y < 0.0) || (x < 0.0 && y > 0.0);
    if opposite(o1, o2) && opposite(o3, o4) {
        return true;
    }
    (o1 == 0.0 && within(a, b, c)) || (o2 == 0.0 && within(a, b, d)) || (o3 == 0.0 && within(c, d, a)) || (o4 == 0.0 && within(c, d, b))
}

/// An edge as the sweep sees it: its endpoints in sweep order (`left` first) and its index.
#[derive(Debug, Clone, Copy)]
struct Edge {
    left: P,
    right: P,
    index: usize,
}

impl Edge {
    fn new(a: P, b: P, index: usize) -> Edge {
        if lex(a, b) == Ordering::Greater {
            Edge { left: b, right: a, index }
        } else {
            Edge { left: a, right: b, index }
        }
    }

    /// A zero-length probe at `q`, ordered after every edge through `q`.
    fn probe(q: P) -> Edge {
        Edge { left: q, right: q, index: usize::MAX }
    }
}

/// Where `t` lies relative to `s`, for `t.left` within `s`'s sweep span: by the side of `s` that
/// `t` starts on, then (when it starts on `s`) by the side its other end lies on, then by index
/// (collinear edges, which the sweep reports as intersecting anyway).
fn relative(s: &Edge, t: &Edge) -> Ordering {
    let side = orient(s.left, s.right, t.left);
    let side = if side == 0.0 { orient(s.left, s.right, t.right) } else { side };
    if side > 0.0 {
        Ordering::Less
    } else if side < 0.0 {
        Ordering::Greater
    } else {
        s.index.cmp(&t.index)
    }
}

impl Ord for Edge {
    /// Bottom to top along the sweep line. Consistent for edges that overlap in the sweep and
    /// do not cross, which is all the set ever holds before a sweep stops at a crossing.
    fn cmp(&self, other: &Edge) -> Ordering {
        if self.index == other.index {
            Ordering::Equal
        } else if lex(self.left, other.left) != Ordering::Greater {
            relative(self, other)
        } else {
            relative(other, self).reverse()
        }
    }
}

impl PartialOrd for Edge {
    fn partial_cmp(&self, other: &Edge) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl PartialEq for Edge {
    fn eq(&self, other: &Edge) -> bool {
        self.index == other.index
    }
}

impl Eq for Edge {}

/// Why a closed polygon is not simple. Each names a pair of non-adjacent edges `i < j` that
/// share a point (edge `i` runs from vertex `i` to `i + 1`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Crossing {
    /// Non-adjacent edges that share a point.
    Edges(usize, usize),
    /// Vertex `vertex` and the next one are the same point: the edges either side of that
    /// zero-length edge touch.
    RepeatedVertex {
        /// The first of the two equal vertices.
        vertex: usize,
        /// The edges either side.
        edges: (usize, usize),
    },
    /// The polygon folds back on itself at `vertex` (its two edges overlap along a line), so
    /// the edge after the fold starts on the edge before it, or the other way round.
    Fold {
        /// The vertex it folds at.
        vertex: usize,
        /// The touching edges.
        edges: (usize, usize),
    },
}

impl Crossing {
    /// The pair of non-adjacent edges that intersect, `i < j`.
    pub fn edges(self) -> (usize, usize) {
        match self {
            Crossing::Edges(i, j) => (i, j),
            Crossing::RepeatedVertex { edges, .. } | Crossing::Fold { edges, .. } => edges,
        }
    }
}

/// Why the closed polygon `poly` is not simple, or `None` when it is: no two non-adjacent edges
/// share a point, touching included, and no edge has zero length or folds back onto the next
/// one. Polygons of three vertices or fewer have no non-adjacent edges, so they are simple here
/// (their area tells degenerate ones apart).
///
/// Shamos–Hoey: O(n log n) time and O(n) memory for any input, the many-crossings case included,
/// since the sweep stops at the first crossing it meets (some crossing, not the lowest-index one).
pub fn polygon_crossing(poly: &[Vec2]) -> Option<Crossing> {
    let n = poly.len();
    if n <= 3 {
        return None;
    }
    let pts: Vec<P> = poly.iter().map(|&p| widen(p)).collect();
    let at = |i: usize| pts[i % n];
    // Degenerate edges first: the sweep's order assumes edges of positive length that meet
    // their neighbours only at the shared vertex.
    let pair = |i: usize, j: usize| (i.min(j), i.max(j));
    for i in 0..n {
        if lex(at(i), at(i + 1)) == Ordering::Equal {
            return Some(Crossing::RepeatedVertex { vertex: i, edges: pair((i + n - 1) % n, (i + 1) % n) });
        }
    }
    for i in 0..n {
        let (a, b, c) = (at(i), at(i + 1), at(i + 2));
        let back = (a[0] - b[0]) * (c[0] - b[0]) + (a[1] - b[1]) * (c[1] - b[1]) > 0.0;
        if orient(a, b, c) == 0.0 && back {
            // Folding at b means c lies on edge i (edge i + 2 starts there) or a on edge i + 1
            // (edge i − 1 ends there).
            let edges = if within(a, b, c) { pair(i, (i + 2) % n) } else { pair((i + n - 1) % n, (i + 1) % n) };
            return Some(Crossing::Fold { vertex: (i + 1) % n, edges });
        }
    }
    let edges: Vec<Edge> = (0..n).map(|i| Edge::new(at(i), at(i + 1), i)).collect();
    let adjacent = |i: usize, j: usize| (i + 1) % n == j || (j + 1) % n == i;
    let conflict = |s: &Edge, t: &Edge| {
        (!adjacent(s.index, t.index) && closed_intersect(s.left, s.right, t.left, t.right))
            .then(|| Crossing::Edges(s.index.min(t.index), s.index.max(t.index)))
    };
    // Insertions before removals at the same point, so edges that only touch there still meet.
    let mut events: Vec<(P, bool, usize)> = edges.iter().flat_map(|e| [(e.left, false, e.index), (e.right, true, e.index)]).collect();
    events.sort_by(|a, b| lex(a.0, b.0).then(a.1.cmp(&b.1)));
    let mut active: BTreeSet<Edge> = BTreeSet::new();
    for (_, remove, index) in events {
        let e = edges[index];
        let below = active.range(..e).next_back().copied();
        let above = active.range(e..).find(|a| a.index != e.index).copied();
        if remove {
            active.remove(&e);
            if let (Some(b), Some(a)) = (below, above) {
                if let Some(c) = conflict(&b, &a) {
                    return Some(c);
                }
            }
        } else {
            active.insert(e);
            for other in below.iter().chain(above.iter()) {
                if let Some(c) = conflict(other, &e) {
                    return Some(c);
                }
            }
        }
    }
    None
}

/// Where a point lies relative to a simple polygon.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// Strictly inside.
    Inside,
    /// On an edge or a vertex.
    OnBoundary,
    /// Strictly outside.
    Outside,
}

/// The side of the *simple* polygon `poly` (either orientation) that each of `points` lies on,
/// exactly, in one sweep: O((n + m) log n) for n vertices and m points. The answer for a polygon
/// that is not simple ([`polygon_crossing`]) is unspecified (but never a panic).
///
/// A point is inside when the edge just below it on the sweep line has the interior above it.
pub fn points_in_simple_polygon(poly: &[Vec2], points: &[Vec2]) -> Vec<Side> {
    let n = poly.len();
    let mut sides = vec![Side::Outside; points.len()];
    if n < 3 {
        return sides;
    }
    let pts: Vec<P> = poly.iter().map(|&p| widen(p)).collect();
    let ccw = super::signed_area(poly) > 0.0;
    let edges: Vec<Edge> = (0..n).map(|i| Edge::new(pts[i], pts[(i + 1) % n], i)).collect();
    // Interior above the edge: a counter-clockwise edge running in sweep order, or a clockwise
    // one running against it.
    let interior_above = |e: &Edge| (lex(pts[e.index], pts[(e.index + 1) % n]) == Ordering::Less) == ccw;
    // Event kinds in order at one point: insert (0), query (1), remove (2).
    let mut events: Vec<(P, u8, usize)> = edges.iter().flat_map(|e| [(e.left, 0, e.index), (e.right, 2, e.index)]).collect();
    events.extend(points.iter().enumerate().map(|(k, &q)| (widen(q), 1, k)));
    events.sort_by(|a, b| lex(a.0, b.0).then(a.1.cmp(&b.1)));
    let mut active: BTreeSet<Edge> = BTreeSet::new();
    for (q, kind, index) in events {
        match kind {
            0 => {
                active.insert(edges[index]);
            }
            2 => {
                active.remove(&edges[index]);
            }
            _ => {
                if q.iter().any(|v| !v.is_finite()) {
                    continue;
                }
                sides[index] = match active.range(..Edge::probe(q)).next_back() {
                    Some(e) if orient(e.left, e.right, q) == 0.0 => Side::OnBoundary,
                    Some(e) if interior_above(e) => Side::Inside,
                    _ => Side::Outside,
                };
            }
        }
    }
    sides
}

#[cfg(test)]
mod tests {
    use super::*;

    fn poly(points: &[(f32, f32)]) -> Vec<Vec2> {
        points.iter().map(|&p| p.into()).collect()
    }

    #[test]
    fn a_square_is_simple_and_a_bow_tie_is_not() {
        assert_eq!(polygon_crossing(&poly(&[(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)])), None);
        assert_eq!(polygon_crossing(&poly(&[(0.0, 0.0), (1.0, 1.0), (1.0, 0.0), (0.0, 1.0)])), Some(Crossing::Edges(0, 2)));
    }

    #[test]
    fn degenerate_polygons_are_named() {
        let repeated = poly(&[(0.0, 0.0), (1.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]);
        assert_eq!(polygon_crossing(&repeated), Some(Crossing::RepeatedVertex { vertex: 1, edges: (0, 2) }));
        // (2, 0) → (1, 0): edge 1 folds back over edge 0, and edge 2 starts on edge 0.
        let fold = poly(&[(0.0, 0.0), (2.0, 0.0), (1.0, 0.0), (1.0, 1.0)]);
        assert_eq!(polygon_crossing(&fold), Some(Crossing::Fold { vertex: 1, edges: (0, 2) }));
        assert!(segments_intersect_exact(fold[0], fold[1], fold[2], fold[3]));
        // A collinear run is simple.
        let run: Vec<Vec2> = (0..10).map(|i| Vec2::new(i as f32, 0.0)).chain([Vec2::new(9.0, 1.0), Vec2::new(0.0, 1.0)]).collect();
        assert_eq!(polygon_crossing(&run), None);
    }

    #[test]
    fn point_location_is_exact_on_vertices_edges_and_vertical_edges() {
        let square = poly(&[(0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0)]);
        let queries = poly(&[(1.0, 1.0), (0.0, 1.0), (2.0, 2.0), (3.0, 1.0), (-1.0, 1.0), (1.0, 2.5), (1.0, -0.1), (2.0, 1.0)]);
        let expected = [
            Side::Inside,
            Side::OnBoundary,
            Side::OnBoundary,
            Side::Outside,
            Side::Outside,
            Side::Outside,
            Side::Outside,
            Side::OnBoundary,
        ];
        assert_eq!(points_in_simple_polygon(&square, &queries), expected);
        let mut clockwise = square.clone();
        clockwise.reverse();
        assert_eq!(points_in_simple_polygon(&clockwise, &queries), expected);
    }
}

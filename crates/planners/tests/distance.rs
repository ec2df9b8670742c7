//! The geodesic distance field: closed forms on maps whose grid distance is known, and A* on
//! random grids.

use navsim::Vec2;
use planners::astar::octile;
use planners::distance::DistanceField;
use planners::{astar, Cell, Error, OccupancyGrid};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const RES: f32 = 0.05;

fn centre(grid: &OccupancyGrid, x: usize, y: usize) -> Vec2 {
    grid.cell_center(Cell::new(x, y))
}

#[test]
fn an_empty_room_gives_the_octile_distance_everywhere() {
    let grid = OccupancyGrid::from_cells(30, 20, RES, Vec2::new(-1.0, 0.5), vec![false; 600]).unwrap();
    let goal = Cell::new(7, 12);
    let field = DistanceField::from_goal(&grid, centre(&grid, goal.x, goal.y)).unwrap();
    assert_eq!(field.reachable_cells(), 600);
    for y in 0..20 {
        for x in 0..30 {
            let want = (octile(Cell::new(x, y), goal) * RES as f64) as f32;
            let got = field.distance(&grid, centre(&grid, x, y)).unwrap();
            assert!((got - want).abs() < 1e-5, "cell ({x}, {y}): {got} vs {want}");
        }
    }
}

#[test]
fn a_wall_with_one_gap_forces_the_detour_through_it() {
    // A wall at column 10 with a gap at row 3; the goal is right of it. Left of the wall every
    // cell must go to the cell before the gap, through it (orthogonally: no corner cutting), then
    // on: d = octile(p, a) + 2 + octile(b, goal), a and b the cells either side of the gap.
    let (w, h) = (21, 15);
    let mut cells = vec![false; w * h];
    for y in 0..h {
        cells[y * w + 10] = y != 3;
    }
    let grid = OccupancyGrid::from_cells(w, h, RES, Vec2::new(0.0, 0.0), cells).unwrap();
    let goal = Cell::new(16, 11);
    let field = DistanceField::from_goal(&grid, centre(&grid, goal.x, goal.y)).unwrap();
    let (a, b) = (Cell::new(9, 3), Cell::new(11, 3));
    for y in 0..h {
        for x in 0..10 {
            let want = ((octile(Cell::new(x, y), a) + 2.0 + octile(b, goal)) * RES as f64) as f32;
            let got = field.cell_distance(Cell::new(x, y));
            assert!((got - want).abs() < 1e-5, "cell ({x}, {y}): {got} vs {want}");
        }
        for x in 11..w {
            let want = (octile(Cell::new(x, y), goal) * RES as f64) as f32;
            assert!((field.cell_distance(Cell::new(x, y)) - want).abs() < 1e-5);
        }
        if y != 3 {
            assert!(field.cell_distance(Cell::new(10, y)).is_infinite(), "the wall has no distance");
        }
    }
}

#[test]
fn the_field_is_the_astar_cost_from_every_cell_of_random_grids() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for case in 0..40 {
        let (w, h) = (rng.random_range(2..30), rng.random_range(2..30));
        let density = rng.random_range(0.0..0.4);
        let cells: Vec<bool> = (0..w * h).map(|_| rng.random::<f64>() < density).collect();
        let grid = OccupancyGrid::from_cells(w, h, RES, Vec2::new(-1.0, 2.0), cells).unwrap();
        let free: Vec<Cell> = (0..h).flat_map(|y| (0..w).map(move |x| Cell::new(x, y))).filter(|&c| !grid.is_occupied(c)).collect();
        if free.is_empty() {
            continue;
        }
        let goal = free[rng.random_range(0..free.len())];
        let field = DistanceField::from_goal(&grid, grid.cell_center(goal)).unwrap();
        let mut reachable = 0;
        for &c in &free {
            let d = field.cell_distance(c);
            match astar(&grid, c, goal) {
                Ok(path) => {
                    reachable += 1;
                    assert!((d as f64 - path.cost * RES as f64).abs() < 1e-4, "case {case}, cell {c:?}: {d} vs {}", path.cost);
                }
                Err(Error::Unreachable { .. }) => assert!(d.is_infinite(), "case {case}: {c:?} is unreachable, field says {d}"),
                Err(e) => panic!("case {case}: {e}"),
            }
        }
        assert_eq!(field.reachable_cells(), reachable, "case {case}");
    }
}

#[test]
fn points_in_the_inflation_band_snap_to_the_nearest_free_cell() {
    let (w, h) = (10, 10);
    let mut cells = vec![false; w * h];
    cells[5 * w + 5] = true;
    let grid = OccupancyGrid::from_cells(w, h, RES, Vec2::new(0.0, 0.0), cells).unwrap();
    let field = DistanceField::from_goal(&grid, centre(&grid, 1, 1)).unwrap();
    let inside = centre(&grid, 5, 5);
    let d = field.distance(&grid, inside).unwrap();
    // The nearest free cell is an orthogonal neighbour, one cell side away.
    let neighbour = [(4, 5), (6, 5), (5, 4), (5, 6)].iter().map(|&(x, y)| field.cell_distance(Cell::new(x, y))).fold(f32::MAX, f32::min);
    assert!(d >= neighbour && d <= neighbour + RES + 1e-6, "{d} vs {neighbour}");
    assert!(field.distance(&grid, Vec2::new(-1.0, 0.2)).is_none(), "outside the grid");
    assert!(matches!(DistanceField::from_goal(&grid, Vec2::new(9.0, 9.0)), Err(Error::OutOfGrid { what: "goal", .. })));
    let walled = OccupancyGrid::from_cells(3, 3, RES, Vec2::new(0.0, 0.0), vec![true; 9]).unwrap();
    assert!(matches!(DistanceField::from_goal(&walled, Vec2::new(0.07, 0.07)), Err(Error::GoalBlocked { .. })));
}

//! Figures of maps, trajectories and scans (PNG or SVG), and animated GIFs of episodes.
//!
//! Every file is written atomically ([`crate::atomic_file`]): drawn to a temporary file in the
//! same directory, fsynced, then renamed, so an interrupted run never leaves a half-written figure.
//!
//! Needs the `render` feature (on by default), which brings in plotters.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::error::{Error, Result};
use crate::geometry::{Pose, StaticShape, Vec2};
use crate::laser::LaserConfig;
use crate::map::{Map, MovingShape};

static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// Registers the embedded DejaVu Sans as plotters' `sans-serif` font (idempotent). Call it before
/// drawing text with plotters yourself; this module's functions call it.
pub fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        for style in [FontStyle::Normal, FontStyle::Bold, FontStyle::Italic, FontStyle::Oblique] {
            // The font is embedded and known to be valid.
            let _ = plotters::style::register_font("sans-serif", style, FONT);
        }
    });
}

fn render_err(file: &Path, e: impl std::fmt::Display) -> Error {
    Error::Render { file: file.to_path_buf(), message: e.to_string() }
}

/// Renders into a temporary file with `draw`, then fsyncs and renames it to `path`.
fn write_atomically(path: &Path, draw: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    crate::atomic_file::write_via_path(path, draw, |e| render_err(path, e))
}

/// A path of poses to draw, with a label for the legend (a figure's trajectory; not to be
/// confused with a recorded episode).
#[derive(Debug, Clone)]
pub struct PoseTrack {
    /// Poses in order.
    pub poses: Vec<Pose>,
    /// Legend label.
    pub label: String,
    /// RGB colour.
    pub color: (u8, u8, u8),
}

/// A scan to draw as rays from a pose.
#[derive(Debug, Clone)]
pub struct ScanDrawing {
    /// Where the laser was.
    pub pose: Pose,
    /// Ranges (m).
    pub ranges: Vec<f32>,
    /// Laser that produced them.
    pub laser: LaserConfig,
}

/// A figure of a map with optional start, goal, trajectories, scan and moving obstacles.
#[derive(Debug, Clone)]
pub struct MapFigure<'a> {
    map: &'a Map,
    title: Option<String>,
    start: Option<Pose>,
    goal: Option<Vec2>,
    goal_radius: f32,
    robot_radius: f32,
    trajectories: Vec<PoseTrack>,
    scan: Option<ScanDrawing>,
    robot: Option<Pose>,
    movers_time: Option<f32>,
    width: u32,
}

/// Colours used in every figure.
pub mod palette {
    /// Obstacles.
    pub const OBSTACLE: (u8, u8, u8) = (90, 90, 100);
    /// Moving obstacles.
    pub const MOVER: (u8, u8, u8) = (220, 120, 20);
    /// Start.
    pub const START: (u8, u8, u8) = (30, 120, 220);
    /// Goal.
    pub const GOAL: (u8, u8, u8) = (20, 160, 60);
    /// Laser rays.
    pub const LASER: (u8, u8, u8) = (230, 60, 60);
    /// A sequence of distinguishable trajectory colours.
    pub const SERIES: [(u8, u8, u8); 6] = [(31, 119, 180), (214, 39, 40), (44, 160, 44), (148, 103, 189), (255, 127, 14), (23, 190, 207)];
}

// Layout of map figures, in pixels (PAD in metres around the map).
const MARGIN: u32 = 10;
const LEFT: u32 = 40;
const BOTTOM: u32 = 35;
const CAPTION: u32 = 26;
const PAD: f32 = 0.25;

fn rgb(c: (u8, u8, u8)) -> RGBColor {
    RGBColor(c.0, c.1, c.2)
}

fn disc(center: Vec2, radius: f32, n: usize) -> Vec<(f32, f32)> {
    (0..n)
        .map(|i| {
            let a = std::f32::consts::TAU * i as f32 / n as f32;
            (center.x + radius * a.cos(), center.y + radius * a.sin())
        })
        .collect()
}

impl<'a> MapFigure<'a> {
    /// A figure of `map` showing its fixed task (if any).
    pub fn new(map: &'a Map) -> MapFigure<'a> {
        let (start, goal) = match map.task() {
            crate::map::TaskSpec::Fixed { start, goal, .. } => {
                (Some(Pose::new(start.x, start.y, start.heading_deg.to_radians())), Some(Vec2::new(goal.x, goal.y)))
            }
            crate::map::TaskSpec::Random { .. } => (None, None),
        };
        let env_defaults = crate::EnvConfig::for_map(map);
        MapFigure {
            map,
            title: None,
            start,
            goal,
            goal_radius: env_defaults.goal_radius,
            robot_radius: env_defaults.robot.radius,
            trajectories: Vec::new(),
            scan: None,
            robot: None,
            movers_time: Some(0.0),
            width: 800,
        }
    }
    /// Title above the plot.
    pub fn title(mut self, title: impl Into<String>) -> Self {
        self.title = Some(title.into());
        self
    }
    /// Start pose marker.
    pub fn start(mut self, start: Pose) -> Self {
        self.start = Some(start);
        self
    }
    /// Goal marker.
    pub fn goal(mut self, goal: Vec2) -> Self {
        self.goal = Some(goal);
        self
    }
    /// Adds a trajectory.
    pub fn trajectory(mut self, poses: &[Pose], label: impl Into<String>) -> Self {
        let color = palette::SERIES[self.trajectories.len() % palette::SERIES.len()];
        self.trajectories.push(PoseTrack { poses: poses.to_vec(), label: label.into(), color });
        self
    }
    /// Draws the robot at `pose`.
    pub fn robot(mut self, pose: Pose) -> Self {
        self.robot = Some(pose);
        self
    }
    /// Draws a scan.
    pub fn scan(mut self, pose: Pose, ranges: &[f32], laser: &LaserConfig) -> Self {
        self.scan = Some(ScanDrawing { pose, ranges: ranges.to_vec(), laser: laser.clone() });
        self
    }
    /// Draws moving obstacles where they are at time `t` (`None` hides them; default t = 0).
    pub fn movers_at(mut self, t: Option<f32>) -> Self {
        self.movers_time = t;
        self
    }
    /// Image width in pixels (height follows the map's aspect ratio).
    pub fn width(mut self, width: u32) -> Self {
        self.width = width;
        self
    }

    fn size(&self) -> (u32, u32) {
        // Equal metres per pixel on both axes: circles must look round.
        let (lo, hi) = self.map.bounds();
        let plot_w = self.width.saturating_sub(LEFT + 2 * MARGIN) as f32;
        let plot_h = plot_w * (hi.y - lo.y + 2.0 * PAD) / (hi.x - lo.x + 2.0 * PAD);
        let top = if self.title.is_some() { CAPTION } else { 0 };
        (self.width, plot_h as u32 + BOTTOM + 2 * MARGIN + top)
    }

    /// Writes the figure; the format follows the extension (`.png` or `.svg`).
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let size = self.size();
        match path.extension().and_then(|e| e.to_str()) {
            Some("svg") => write_atomically(path, |tmp| {
                let root = SVGBackend::new(tmp, size).into_drawing_area();
                self.draw(&root, path)?;
                root.present().map_err(|e| render_err(path, e))
            }),
            Some("png") => write_atomically(path, |tmp| {
                let root = BitMapBackend::new(tmp, size).into_drawing_area();
                self.draw(&root, path)?;
                root.present().map_err(|e| render_err(path, e))
            }),
            _ => Err(render_err(path, "unsupported extension (use .png or .svg)")),
        }
    }

    /// The figure as an RGB image in memory: `(width, height, pixels)`, row-major, 3 bytes a pixel
    /// (what a Gymnasium `render_mode="rgb_array"` returns).
    pub fn to_rgb(&self) -> Result<(u32, u32, Vec<u8>)> {
        let (w, h) = self.size();
        let mut pixels = vec![0u8; w as usize * h as usize * 3];
        {
            let root = BitMapBackend::with_buffer(&mut pixels, (w, h)).into_drawing_area();
            let here = Path::new("<memory>");
            self.draw(&root, here)?;
            root.present().map_err(|e| render_err(here, e))?;
        }
        Ok((w, h, pixels))
    }

    /// Draws the figure onto any plotters drawing area (`file` is only used in errors).
    pub fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, file: &Path) -> Result<()> {
        register_font();
        let e = |err: DrawingAreaErrorKind<DB::ErrorType>| render_err(file, err);
        root.fill(&WHITE).map_err(e)?;
        let (lo, hi) = self.map.bounds();
        let mut builder = ChartBuilder::on(root);
        builder.margin(MARGIN).x_label_area_size(BOTTOM).y_label_area_size(LEFT);
        if let Some(title) = &self.title {
            builder.caption(title, ("sans-serif", 16));
        }
        let mut chart = builder.build_cartesian_2d((lo.x - PAD)..(hi.x + PAD), (lo.y - PAD)..(hi.y + PAD)).map_err(e)?;
        chart
            .configure_mesh()
            .x_desc("x (m)")
            .y_desc("y (m)")
            .light_line_style(RGBColor(235, 235, 235))
            .label_style(("sans-serif", 12))
            .draw()
            .map_err(e)?;

        // Outside the boundary is solid; the free space is white.
        let mut outline: Vec<(f32, f32)> = self.map.boundary().iter().map(|p| (p.x, p.y)).collect();
        outline.push(outline[0]);
        chart.draw_series(std::iter::once(PathElement::new(outline, rgb(palette::OBSTACLE).stroke_width(3)))).map_err(e)?;
        for obstacle in &self.map.spec().obstacles {
            let pts = match obstacle.shape() {
                StaticShape::Polygon(p) => p.iter().map(|v| (v.x, v.y)).collect(),
                StaticShape::Circle { center, radius } => disc(center, radius, 48),
            };
            chart.draw_series(std::iter::once(Polygon::new(pts, rgb(palette::OBSTACLE).filled()))).map_err(e)?;
        }
        if let Some(t) = self.movers_time {
            for spec in &self.map.spec().moving_obstacles {
                let mover = spec.mover();
                let mut path: Vec<(f32, f32)> = spec.path.clone();
                if spec.mode == crate::map::PathMode::Loop {
                    path.push(path[0]);
                }
                chart.draw_series(std::iter::once(PathElement::new(path, rgb(palette::MOVER).mix(0.5).stroke_width(1)))).map_err(e)?;
                let c = mover.position_at(t);
                let pts = match mover.shape() {
                    MovingShape::Circle { radius } => disc(c, *radius, 32),
                    MovingShape::Box { half_extents, rotation_deg } => {
                        crate::geometry::box_corners(c, Vec2::from(*half_extents), rotation_deg.to_radians())
                            .iter()
                            .map(|v| (v.x, v.y))
                            .collect()
                    }
                };
                chart.draw_series(std::iter::once(Polygon::new(pts, rgb(palette::MOVER).mix(0.85).filled()))).map_err(e)?;
            }
        }
        if let Some(scan) = &self.scan {
            let rays = scan.laser.beam_angles().into_iter().zip(&scan.ranges).map(|(a, &r)| {
                let d = scan.pose.theta + a;
                PathElement::new(
                    vec![(scan.pose.x, scan.pose.y), (scan.pose.x + r * d.cos(), scan.pose.y + r * d.sin())],
                    rgb(palette::LASER).mix(0.35),
                )
            });
            chart.draw_series(rays).map_err(e)?;
        }
        for traj in &self.trajectories {
            let pts: Vec<(f32, f32)> = traj.poses.iter().map(|p| (p.x, p.y)).collect();
            chart
                .draw_series(std::iter::once(PathElement::new(pts, rgb(traj.color).stroke_width(2))))
                .map_err(e)?
                .label(traj.label.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], rgb(traj.color).stroke_width(2)));
        }
        let r = self.robot_radius;
        if let Some(goal) = self.goal {
            chart
                .draw_series(std::iter::once(Polygon::new(disc(goal, self.goal_radius, 48), rgb(palette::GOAL).mix(0.25).filled())))
                .map_err(e)?;
            chart.draw_series(std::iter::once(Cross::new((goal.x, goal.y), 6, rgb(palette::GOAL).stroke_width(2)))).map_err(e)?;
        }
        let mut draw_robot = |pose: Pose, color: (u8, u8, u8)| -> Result<()> {
            chart.draw_series(std::iter::once(Polygon::new(disc(pose.position(), r, 24), rgb(color).filled()))).map_err(e)?;
            let tip = (pose.x + 2.0 * r * pose.theta.cos(), pose.y + 2.0 * r * pose.theta.sin());
            chart.draw_series(std::iter::once(PathElement::new(vec![(pose.x, pose.y), tip], BLACK.stroke_width(2)))).map_err(e)?;
            Ok(())
        };
        if let Some(start) = self.start {
            draw_robot(start, palette::START)?;
        }
        if let Some(robot) = self.robot {
            draw_robot(robot, (40, 40, 40))?;
        }
        if !self.trajectories.is_empty() {
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperLeft)
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .label_font(("sans-serif", 13))
                .draw()
                .map_err(e)?;
        }
        Ok(())
    }
}

/// One frame of an episode animation.
#[derive(Debug, Clone)]
pub struct Frame {
    /// Robot pose.
    pub pose: Pose,
    /// Scan at this pose.
    pub scan: Vec<f32>,
    /// Simulated time (s) since the episode started.
    pub time: f32,
    /// The clock that places the moving obstacles ([`crate::Env::obstacle_clock`]).
    pub obstacle_clock: f32,
}

/// Writes an animated GIF of an episode: map, moving obstacles, the path so far, robot and scan.
pub fn episode_gif(path: impl AsRef<Path>, map: &Map, laser: &LaserConfig, frames: &[Frame], frame_ms: u32, title: &str) -> Result<()> {
    let path = path.as_ref();
    if frames.is_empty() {
        return Err(render_err(path, "no frames"));
    }
    let base = MapFigure::new(map).width(480).title(title);
    let size = base.size();
    write_atomically(path, |tmp| {
        let root = BitMapBackend::gif(tmp, size, frame_ms).map_err(|e| render_err(path, e))?.into_drawing_area();
        let mut so_far = Vec::with_capacity(frames.len());
        for frame in frames {
            so_far.push(frame.pose);
            let fig = base
                .clone()
                .trajectory(&so_far, format!("t = {:.1} s", frame.time))
                .robot(frame.pose)
                .scan(frame.pose, &frame.scan, laser)
                .movers_at(Some(frame.obstacle_clock));
            fig.draw(&root, path)?;
            root.present().map_err(|e| render_err(path, e))?;
        }
        Ok(())
    })
}

//! The paper's four figures as pure functions of plain data: no learning happens
//! here, each function draws what it is given into one PNG.
//!
//! - [`fig1_convergence`]: flat vs hierarchical convergence (paper Fig. 1).
//! - [`fig2_paths`]: blocks, path set, switching and final path in 2D (paper Fig. 2).
//! - [`fig3_q_field`]: the Gaussian Q value function as a surface and a heat map (Fig. 3).
//! - [`fig4_3d`]: 3D obstacles and paths, one panel per obstacle count (Fig. 4).
//!
//! Non-finite values are skipped (a gap in a curve, a grey cell in a heat map, a
//! missing quad in a surface). Empty series draw empty axes; only inputs that leave
//! nothing to lay out (no panels, no cells, a size that does not match) are errors.

use hgq_core::stats::median_sorted;
use hgq_core::{Block, BlockGrid, Cell, Grid, Point};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;
use thiserror::Error;

/// Errors from drawing a figure.
#[derive(Debug, Error)]
pub enum PlotError {
    /// The input cannot be laid out (no panels, no cells, a size mismatch...).
    #[error("{figure}: {reason}")]
    Input {
        figure: &'static str,
        reason: String,
    },
    /// The drawing backend failed (e.g. the output directory does not exist).
    #[error("drawing failed: {0}")]
    Draw(String),
}

impl<E: std::error::Error + Send + Sync> From<DrawingAreaErrorKind<E>> for PlotError {
    fn from(e: DrawingAreaErrorKind<E>) -> Self {
        PlotError::Draw(e.to_string())
    }
}

fn input(figure: &'static str, reason: impl Into<String>) -> PlotError {
    PlotError::Input {
        figure,
        reason: reason.into(),
    }
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;
type Chart2<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

const FONT: &str = "sans-serif";

/// Matplotlib's tab10, for the path set.
const TAB10: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];
const FLAT_COLOR: RGBColor = RGBColor(214, 39, 40);
const HIER_COLOR: RGBColor = RGBColor(31, 119, 180);
const OBSTACLE: RGBColor = RGBColor(150, 150, 150);
const NEW_OBSTACLE: RGBColor = RGBColor(20, 20, 20);
const START_COLOR: RGBColor = RGBColor(0, 150, 0);
const GOAL_COLOR: RGBColor = RGBColor(200, 0, 160);
/// Paper 2.e: the followed paths are yellow, green, cyan, ... and the final one red.
const FOLLOWED: [RGBColor; 3] = [
    RGBColor(235, 200, 0),
    RGBColor(0, 170, 0),
    RGBColor(0, 200, 220),
];
const FINAL_COLOR: RGBColor = RGBColor(230, 0, 0);

fn centered(size: u32) -> TextStyle<'static> {
    TextStyle::from((FONT, size).into_font()).pos(Pos::new(HPos::Center, VPos::Center))
}

fn finite_minmax(v: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    v.into_iter()
        .filter(|x| x.is_finite())
        .fold(None, |acc, x| {
            Some(match acc {
                None => (x, x),
                Some((lo, hi)) => (lo.min(x), hi.max(x)),
            })
        })
}

fn finite_point(p: &Point) -> bool {
    p.iter().all(|v| v.is_finite())
}

/// Splits a polyline at non-finite points into drawable runs.
fn runs<T: Copy>(
    points: impl IntoIterator<Item = (T, f64)>,
    y_ok: impl Fn(&T) -> bool,
) -> Vec<Vec<(T, f64)>> {
    let mut out: Vec<Vec<(T, f64)>> = vec![];
    let mut cur = vec![];
    for (x, y) in points {
        if y.is_finite() && y_ok(&x) {
            cur.push((x, y));
        } else if !cur.is_empty() {
            out.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

fn format_steps(x: f64) -> String {
    if x >= 1e6 {
        format!("{}M", trim(x / 1e6))
    } else if x >= 1e3 {
        format!("{}k", trim(x / 1e3))
    } else {
        trim(x)
    }
}

fn trim(x: f64) -> String {
    let s = format!("{x:.1}");
    s.strip_suffix(".0").map(str::to_string).unwrap_or(s)
}

// ---------------------------------------------------------------- Fig. 1

/// The per-step median over seeds: each seed's value at step `x` is its last sample
/// at or before `x`; a seed without a path yet (no sample, or NaN) counts as an
/// infinitely long path, so the median exists once at least half the seeds have one.
fn median_curve(curves: &[Vec<(u64, f64)>]) -> Vec<(f64, f64)> {
    let sorted: Vec<Vec<(u64, f64)>> = curves
        .iter()
        .map(|c| {
            let mut c = c.clone();
            c.sort_by_key(|p| p.0);
            c
        })
        .collect();
    let mut xs: Vec<u64> = sorted.iter().flatten().map(|p| p.0).collect();
    xs.sort_unstable();
    xs.dedup();
    let mut vals = Vec::with_capacity(sorted.len());
    xs.iter()
        .map(|&x| {
            vals.clear();
            for c in &sorted {
                let k = c.partition_point(|p| p.0 <= x);
                let v = if k == 0 { f64::NAN } else { c[k - 1].1 };
                vals.push(if v.is_finite() { v } else { f64::INFINITY });
            }
            vals.sort_by(f64::total_cmp);
            let m = median_sorted(&vals);
            (x.max(1) as f64, if m.is_finite() { m } else { f64::NAN })
        })
        .collect()
}

/// Paper Fig. 1: greedy path length (m; NaN = no path yet) against environment
/// steps for every seed of the flat and the hierarchical learner (faint), the
/// median per learner (bold) and the optimum (dashed). Steps are on a log axis
/// (step 0 is drawn at 1).
pub fn fig1_convergence(
    out: &Path,
    flat: &[Vec<(u64, f64)>],
    hier: &[Vec<(u64, f64)>],
    optimum: f64,
) -> Result<(), PlotError> {
    let root = BitMapBackend::new(out, (1200, 800)).into_drawing_area();
    root.fill(&WHITE)?;

    let all = || flat.iter().chain(hier).flatten();
    let (x0, x1) = match finite_minmax(all().map(|p| p.0.max(1) as f64)) {
        Some((a, b)) if b > a => (a, b * 1.15),
        Some((a, _)) => (a / 2.0, a * 2.0),
        None => (1.0, 10.0),
    };
    let (y0, y1) = match finite_minmax(all().map(|p| p.1).chain([optimum])) {
        Some((a, b)) if b > a => {
            let pad = 0.06 * (b - a);
            ((a - pad).max(0.0), b + pad)
        }
        Some((a, _)) => ((a - 1.0).max(0.0), a + 1.0),
        None => (0.0, 1.0),
    };

    let seeds = if flat.len() == hier.len() {
        format!("{} seeds", flat.len())
    } else {
        format!("{} flat / {} hierarchical seeds", flat.len(), hier.len())
    };
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!("Fig. 1  Convergence: flat vs hierarchical Q-learning ({seeds})"),
            (FONT, 26),
        )
        .margin(20)
        .margin_bottom(40)
        .x_label_area_size(55)
        .y_label_area_size(75)
        .build_cartesian_2d((x0..x1).log_scale(), y0..y1)?;
    chart
        .configure_mesh()
        .x_desc("environment steps (log scale)")
        .y_desc("greedy path length (m)")
        .x_label_formatter(&|x| format_steps(*x))
        .y_label_formatter(&|y| trim(*y))
        .label_style((FONT, 16))
        .axis_desc_style((FONT, 18))
        .light_line_style(RGBColor(240, 240, 240))
        .draw()?;

    for (curves, color) in [(flat, FLAT_COLOR), (hier, HIER_COLOR)] {
        let faint = color.mix(0.35).stroke_width(1);
        for c in curves {
            let mut c = c.clone();
            c.sort_by_key(|p| p.0);
            for run in runs(c.iter().map(|p| (p.0.max(1) as f64, p.1)), |_| true) {
                if run.len() == 1 {
                    chart.draw_series(std::iter::once(Circle::new(run[0], 2, faint.filled())))?;
                } else {
                    chart.draw_series(LineSeries::new(run, faint))?;
                }
            }
        }
    }
    if optimum.is_finite() {
        chart
            .draw_series(DashedLineSeries::new(
                vec![(x0, optimum), (x1, optimum)],
                10,
                6,
                BLACK.stroke_width(2),
            ))?
            .label(format!("optimum ({} m)", trim(optimum)))
            .legend(|(x, y)| {
                plotters::element::DashedPathElement::new(
                    vec![(x, y), (x + 24, y)],
                    6,
                    4,
                    BLACK.stroke_width(2),
                )
            });
    }
    for (curves, color, name) in [
        (flat, FLAT_COLOR, "flat Q-learning"),
        (hier, HIER_COLOR, "hierarchical"),
    ] {
        let bold = color.stroke_width(4);
        for run in runs(median_curve(curves), |_| true) {
            if run.len() == 1 {
                chart.draw_series(std::iter::once(Circle::new(run[0], 4, bold.filled())))?;
            } else {
                chart.draw_series(LineSeries::new(run, bold))?;
            }
        }
        chart
            .draw_series(LineSeries::new(std::iter::empty(), bold))?
            .label(format!("{name} (median of {})", curves.len()))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], bold));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .label_font((FONT, 18))
        .draw()?;
    let note = if all().next().is_none() {
        "no data"
    } else {
        "faint: one seed each; bold: median over seeds (drawn once half the seeds have a path)"
    };
    let (w, h) = root.dim_in_pixel();
    root.draw(&Text::new(
        note,
        (w as i32 / 2, h as i32 - 22),
        centered(15).color(&RGBColor(90, 90, 90)),
    ))?;
    root.present()?;
    Ok(())
}

// ---------------------------------------------------------------- Fig. 2

/// What Fig. 2 shows (paper section 4): the blocks and the route of the upper
/// level, the lower level's path set, the noisy actual run with its path switches
/// and the final followed path.
#[derive(Debug, Clone)]
pub struct Fig2Data {
    pub grid: Grid,
    pub blocks: BlockGrid,
    /// Obstacle cells known at plan time.
    pub obstacles: Vec<Cell>,
    /// Obstacles that appear during the mission.
    pub new_obstacles: Vec<Point>,
    /// The upper level's route of blocks, start block first.
    pub route: Vec<Block>,
    pub start: Point,
    pub goal: Point,
    /// The K paths of the path set.
    pub path_set: Vec<Vec<Point>>,
    /// The noisy actual trajectory.
    pub actual: Vec<Point>,
    /// The successive followed paths, one per switch; the last is the final one.
    pub followed: Vec<Vec<Point>>,
    /// Where each switch happened.
    pub switches: Vec<Point>,
}

/// A 2D map chart over `[0, sx] x [0, sy]` metres with equal aspect ratio.
fn map_chart<'a, 'b>(area: &'a Area<'b>, sx: f64, sy: f64) -> Result<Chart2<'a, 'b>, PlotError> {
    const YLAB: u32 = 58;
    const XLAB: u32 = 46;
    const M: u32 = 10;
    let (w, h) = area.dim_in_pixel();
    let pw = w.saturating_sub(YLAB + 2 * M) as f64;
    let ph = h.saturating_sub(XLAB + 2 * M) as f64;
    let s = (pw / sx).min(ph / sy);
    let ex = ((pw - s * sx) / 2.0).max(0.0) as u32;
    let ey = ((ph - s * sy) / 2.0).max(0.0) as u32;
    let mut chart = ChartBuilder::on(area)
        .margin_left(M + ex)
        .margin_right(M + ex)
        .margin_top(M + ey)
        .margin_bottom(M + ey)
        .x_label_area_size(XLAB)
        .y_label_area_size(YLAB)
        .build_cartesian_2d(0.0..sx, 0.0..sy)?;
    chart
        .configure_mesh()
        .x_desc("x (m)")
        .y_desc("y (m)")
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 15))
        .x_label_formatter(&|x| trim(*x))
        .y_label_formatter(&|y| trim(*y))
        .bold_line_style(RGBColor(225, 225, 225))
        .light_line_style(TRANSPARENT)
        .draw()?;
    Ok(chart)
}

fn cell_rect(g: &Grid, c: Cell) -> [(f64, f64); 2] {
    let r = g.resolution;
    [
        (c.x as f64 * r, c.y as f64 * r),
        (
            ((c.x + 1) as f64 * r).min(g.size[0]),
            ((c.y + 1) as f64 * r).min(g.size[1]),
        ),
    ]
}

fn draw_cells(
    chart: &mut Chart2,
    g: &Grid,
    cells: impl IntoIterator<Item = Cell>,
    color: RGBColor,
) -> Result<(), PlotError> {
    chart.draw_series(
        cells
            .into_iter()
            .filter(|c| g.contains(*c))
            .map(|c| Rectangle::new(cell_rect(g, c), color.filled())),
    )?;
    Ok(())
}

fn draw_new_obstacles(chart: &mut Chart2, d: &Fig2Data) -> Result<(), PlotError> {
    let cells: Vec<Cell> = d
        .new_obstacles
        .iter()
        .filter_map(|p| d.grid.cell_of(p))
        .collect();
    draw_cells(chart, &d.grid, cells.iter().copied(), NEW_OBSTACLE)?;
    chart.draw_series(
        d.new_obstacles
            .iter()
            .filter(|p| finite_point(p))
            .map(|p| Cross::new((p.x, p.y), 5, RGBColor(255, 120, 0).stroke_width(2))),
    )?;
    Ok(())
}

fn xy(points: &[Point]) -> Vec<(f64, f64)> {
    points
        .iter()
        .filter(|p| finite_point(p))
        .map(|p| (p.x, p.y))
        .collect()
}

fn draw_path(chart: &mut Chart2, path: &[Point], style: ShapeStyle) -> Result<(), PlotError> {
    chart.draw_series(LineSeries::new(xy(path), style))?;
    Ok(())
}

fn draw_start_goal(chart: &mut Chart2, start: &Point, goal: &Point) -> Result<(), PlotError> {
    if finite_point(start) {
        chart.draw_series([
            Circle::new((start.x, start.y), 7, START_COLOR.filled()),
            Circle::new((start.x, start.y), 7, BLACK.stroke_width(1)),
        ])?;
    }
    if finite_point(goal) {
        chart.draw_series(std::iter::once(Text::new(
            "★",
            (goal.x, goal.y),
            centered(26).color(&GOAL_COLOR),
        )))?;
    }
    Ok(())
}

fn legend<'a, 'b: 'a>(
    chart: &mut Chart2<'a, 'b>,
    pos: SeriesLabelPosition,
) -> Result<(), PlotError> {
    chart
        .configure_series_labels()
        .position(pos)
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(120, 120, 120))
        .label_font((FONT, 13))
        .margin(6)
        .draw()?;
    Ok(())
}

/// The map corner with the fewest drawn points, for a legend box that hides little.
fn emptiest_corner(d: &Fig2Data, paths: &[&[Point]]) -> SeriesLabelPosition {
    let (sx, sy) = (d.grid.size[0], d.grid.size[1]);
    let mut pts: Vec<(f64, f64)> = paths.iter().flat_map(|p| xy(p)).collect();
    pts.extend(xy(&d.new_obstacles));
    pts.extend(xy(&[d.start, d.goal]));
    let r = d.grid.resolution;
    pts.extend(
        d.obstacles
            .iter()
            .map(|c| ((c.x as f64 + 0.5) * r, (c.y as f64 + 0.5) * r)),
    );
    // Preference on ties: lower right, upper left, lower left, upper right.
    [
        (SeriesLabelPosition::LowerRight, true, false),
        (SeriesLabelPosition::UpperLeft, false, true),
        (SeriesLabelPosition::LowerLeft, false, false),
        (SeriesLabelPosition::UpperRight, true, true),
    ]
    .into_iter()
    .min_by_key(|(_, right, upper)| {
        pts.iter()
            .filter(|(x, y)| {
                let inx = if *right {
                    *x > 0.55 * sx
                } else {
                    *x < 0.45 * sx
                };
                let iny = if *upper {
                    *y > 0.55 * sy
                } else {
                    *y < 0.45 * sy
                };
                inx && iny
            })
            .count()
    })
    .map(|c| c.0)
    .unwrap_or(SeriesLabelPosition::LowerRight)
}

fn line_legend(c: RGBColor, w: u32) -> impl Fn((i32, i32)) -> PathElement<(i32, i32)> {
    move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(w))
}

/// (a) the upper level: blocks, the route's blocks shaded, "o" start and "*" goal block.
fn fig2_blocks(area: &Area, d: &Fig2Data) -> Result<(), PlotError> {
    let (sx, sy) = (d.grid.size[0], d.grid.size[1]);
    let bg = &d.blocks;
    let title = format!(
        "(a) upper level: {} x {} blocks, route of {}",
        bg.counts[0],
        bg.counts[1],
        d.route.len()
    );
    let area = area.titled(&title, (FONT, 19))?;
    let mut chart = map_chart(&area, sx, sy)?;
    let g = &bg.grid;
    let block_rect = |b: Block| {
        let (lo, hi) = bg.cell_range(b);
        let (a, z) = (cell_rect(g, lo), cell_rect(g, hi));
        [a[0], z[1]]
    };
    chart.draw_series(
        d.route
            .iter()
            .filter(|b| bg.contains(**b))
            .map(|b| Rectangle::new(block_rect(*b), RGBColor(198, 219, 239).filled())),
    )?;
    draw_cells(&mut chart, &d.grid, d.obstacles.iter().copied(), OBSTACLE)?;
    // Faint cell grid, then block borders.
    let r = g.resolution;
    let faint = RGBColor(0, 0, 0).mix(0.08);
    chart.draw_series((1..g.shape[0]).map(|i| {
        let x = i as f64 * r;
        PathElement::new(vec![(x, 0.0), (x, sy)], faint)
    }))?;
    chart.draw_series((1..g.shape[1]).map(|j| {
        let y = j as f64 * r;
        PathElement::new(vec![(0.0, y), (sx, y)], faint)
    }))?;
    chart.draw_series(
        bg.blocks()
            .filter(|b| b.z == 0)
            .map(|b| Rectangle::new(block_rect(b), BLACK.stroke_width(2))),
    )?;
    let centres: Vec<(f64, f64)> = d
        .route
        .iter()
        .filter(|b| bg.contains(**b))
        .map(|b| {
            let c = bg.center(*b);
            (c.x, c.y)
        })
        .collect();
    let route_style = RGBColor(8, 69, 148).stroke_width(3);
    chart.draw_series(LineSeries::new(centres.clone(), route_style))?;
    chart.draw_series(
        centres
            .iter()
            .map(|p| Circle::new(*p, 4, route_style.filled())),
    )?;
    let mark = |p: &Point| {
        bg.block_of_point(p).map(|b| {
            let c = bg.center(b);
            (c.x, c.y)
        })
    };
    let off = 0.18 * (sx / bg.counts[0] as f64).min(sy / bg.counts[1] as f64);
    if let Some((x, y)) = mark(&d.start) {
        chart.draw_series(std::iter::once(Text::new(
            "o",
            (x - off, y + off),
            centered(44),
        )))?;
    }
    if let Some((x, y)) = mark(&d.goal) {
        chart.draw_series(std::iter::once(Text::new(
            "*",
            (x + off, y + off),
            centered(52),
        )))?;
    }
    Ok(())
}

/// (b) the lower level's path set over the known obstacles.
fn fig2_path_set(area: &Area, d: &Fig2Data) -> Result<(), PlotError> {
    let (sx, sy) = (d.grid.size[0], d.grid.size[1]);
    let title = format!("(b) lower level: path set of {} paths", d.path_set.len());
    let area = area.titled(&title, (FONT, 19))?;
    let mut chart = map_chart(&area, sx, sy)?;
    draw_cells(&mut chart, &d.grid, d.obstacles.iter().copied(), OBSTACLE)?;
    // Later paths are drawn thinner so that shared segments show every colour.
    let k = d.path_set.len();
    for (i, p) in d.path_set.iter().enumerate() {
        let w = 2 + 2 * (k - i).min(5) as u32 / 2;
        let c = TAB10[i % TAB10.len()];
        let drawn = chart.draw_series(LineSeries::new(xy(p), c.stroke_width(w)))?;
        // The legend lists at most 10 paths (colours repeat beyond that anyway).
        if i < TAB10.len() {
            drawn
                .label(format!(
                    "path {}: {} m",
                    i + 1,
                    trim(hgq_core::world::polyline_length(p))
                ))
                .legend(line_legend(c, 3));
        }
    }
    draw_start_goal(&mut chart, &d.start, &d.goal)?;
    if k > 0 {
        let paths: Vec<&[Point]> = d.path_set.iter().map(|p| p.as_slice()).collect();
        legend(&mut chart, emptiest_corner(d, &paths))?;
    }
    Ok(())
}

/// (c) the noisy actual run, the new obstacles, the switch points and the
/// successive followed paths (yellow, green, cyan, ..., the final one red).
fn fig2_actual(area: &Area, d: &Fig2Data) -> Result<(), PlotError> {
    let (sx, sy) = (d.grid.size[0], d.grid.size[1]);
    let title = format!(
        "(c) actual run: {} new obstacles, {} switches",
        d.new_obstacles.len(),
        d.switches.len()
    );
    let area = area.titled(&title, (FONT, 19))?;
    let mut chart = map_chart(&area, sx, sy)?;
    draw_cells(&mut chart, &d.grid, d.obstacles.iter().copied(), OBSTACLE)?;
    draw_new_obstacles(&mut chart, d)?;
    draw_run(
        &mut chart,
        d,
        &[],
        ["actual (noisy)", "switch", "new obstacle"],
    )?;
    draw_start_goal(&mut chart, &d.start, &d.goal)?;
    let mut paths: Vec<&[Point]> = d.followed.iter().map(|p| p.as_slice()).collect();
    paths.push(&d.actual);
    legend(&mut chart, emptiest_corner(d, &paths))?;
    Ok(())
}

/// What (c) draws of a run on `chart`: the followed paths in order (the last red),
/// `truth` when given, `d.actual`, the numbered switch points and the new
/// obstacles' legend entry; `labels`: the track, the switch and the new obstacles.
fn draw_run(
    chart: &mut Chart2,
    d: &Fig2Data,
    truth: &[Point],
    labels: [&'static str; 3],
) -> Result<(), PlotError> {
    let n = d.followed.len();
    for (i, p) in d.followed.iter().enumerate() {
        let (c, name) = if i + 1 == n {
            (FINAL_COLOR, "final followed path".to_string())
        } else {
            (
                FOLLOWED[i % FOLLOWED.len()],
                format!("followed path {}", i + 1),
            )
        };
        chart
            .draw_series(LineSeries::new(xy(p), c.stroke_width(4)))?
            .label(name)
            .legend(line_legend(c, 4));
    }
    if !truth.is_empty() {
        chart
            .draw_series(LineSeries::new(xy(truth), TRUTH_COLOR.stroke_width(2)))?
            .label("true track")
            .legend(line_legend(TRUTH_COLOR, 2));
    }
    chart
        .draw_series(LineSeries::new(xy(&d.actual), BLACK.stroke_width(1)))?
        .label(labels[0])
        .legend(line_legend(BLACK, 1));
    let sw: Vec<(f64, f64)> = xy(&d.switches);
    chart
        .draw_series(
            sw.iter()
                .map(|p| TriangleMarker::new(*p, 9, RGBColor(120, 0, 200).filled())),
        )?
        .label(labels[1])
        .legend(|(x, y)| TriangleMarker::new((x + 9, y), 6, RGBColor(120, 0, 200).filled()));
    chart.draw_series(sw.iter().enumerate().map(|(i, p)| {
        Text::new(
            format!("{}", i + 1),
            (p.0 - 0.9, p.1 + 0.9),
            TextStyle::from((FONT, 17).into_font().style(FontStyle::Bold))
                .color(&RGBColor(120, 0, 200)),
        )
    }))?;
    if !d.new_obstacles.is_empty() {
        chart
            .draw_series(std::iter::empty::<Rectangle<(f64, f64)>>())?
            .label(labels[2])
            .legend(|(x, y)| {
                Rectangle::new([(x + 4, y - 5), (x + 14, y + 5)], NEW_OBSTACLE.filled())
            });
    }
    Ok(())
}

/// (d) the final followed path with every obstacle.
fn fig2_final(area: &Area, d: &Fig2Data) -> Result<(), PlotError> {
    let (sx, sy) = (d.grid.size[0], d.grid.size[1]);
    let title = match d.followed.last() {
        Some(p) => format!(
            "(d) final followed path ({} m), {} known + {} new obstacles",
            trim(hgq_core::world::polyline_length(p)),
            d.obstacles.len(),
            d.new_obstacles.len()
        ),
        None => "(d) final path: none".to_string(),
    };
    let area = area.titled(&title, (FONT, 19))?;
    let mut chart = map_chart(&area, sx, sy)?;
    draw_cells(&mut chart, &d.grid, d.obstacles.iter().copied(), OBSTACLE)?;
    draw_new_obstacles(&mut chart, d)?;
    if let Some(p) = d.followed.last() {
        draw_path(&mut chart, p, FINAL_COLOR.stroke_width(4))?;
    }
    draw_start_goal(&mut chart, &d.start, &d.goal)?;
    Ok(())
}

/// Paper Fig. 2 as a 2 x 2 panel grid: (a) blocks and route, (b) path set,
/// (c) actual run with switches, (d) final path. Equal aspect, metres; only x and y
/// are drawn (a 3D grid is seen from above).
pub fn fig2_paths(out: &Path, d: &Fig2Data) -> Result<(), PlotError> {
    let (sx, sy) = (d.grid.size[0], d.grid.size[1]);
    if !(sx.is_finite() && sx > 0.0 && sy.is_finite() && sy > 0.0) {
        return Err(input(
            "fig2",
            format!("map size must be positive, got {sx} x {sy}"),
        ));
    }
    let root = BitMapBackend::new(out, (1200, 1200)).into_drawing_area();
    root.fill(&WHITE)?;
    let body = root.titled("Fig. 2  Hierarchical Gaussian Q-learning in 2D", (FONT, 26))?;
    let panels = body.split_evenly((2, 2));
    fig2_blocks(&panels[0], d)?;
    fig2_path_set(&panels[1], d)?;
    fig2_actual(&panels[2], d)?;
    fig2_final(&panels[3], d)?;
    root.present()?;
    Ok(())
}

// ---------------------------------------------------------------- Fig. 3

/// Diverging blue-white-red colour for `t` in [-1, 1].
fn diverging(t: f64) -> RGBColor {
    let t = t.clamp(-1.0, 1.0);
    let (end, w) = if t >= 0.0 {
        ((178.0, 24.0, 43.0), t)
    } else {
        ((33.0, 102.0, 172.0), -t)
    };
    let mix = |e: f64| (247.0 + (e - 247.0) * w).round() as u8;
    RGBColor(mix(end.0), mix(end.1), mix(end.2))
}

/// Paper Fig. 3: the Q value function Q(x, y) on an `nx` x `ny` grid of
/// `resolution`-metre cells (`values[y * nx + x]`, at cell centres) as a 3D surface
/// and a heat map side by side, with the goal marked. Colours are symmetric about
/// zero: red positive (the goal's peak), blue negative (obstacles).
pub fn fig3_q_field(
    out: &Path,
    nx: usize,
    ny: usize,
    resolution: f64,
    values: &[f64],
    goal: Point,
) -> Result<(), PlotError> {
    if nx == 0 || ny == 0 {
        return Err(input(
            "fig3",
            format!("the field has no cells ({nx} x {ny})"),
        ));
    }
    if values.len() != nx * ny {
        return Err(input(
            "fig3",
            format!(
                "expected {nx} x {ny} = {} values, got {}",
                nx * ny,
                values.len()
            ),
        ));
    }
    if !(resolution.is_finite() && resolution > 0.0) {
        return Err(input(
            "fig3",
            format!("resolution must be positive, got {resolution}"),
        ));
    }
    let (sx, sy) = (nx as f64 * resolution, ny as f64 * resolution);
    let (vmin, vmax) = finite_minmax(values.iter().copied()).unwrap_or((-1.0, 1.0));
    let lim = {
        let l = vmin.abs().max(vmax.abs());
        if l > 0.0 {
            l
        } else {
            1.0
        }
    };
    let (zlo, zhi) = (vmin.min(0.0), vmax.max(0.0));
    let (zlo, zhi) = if zhi > zlo { (zlo, zhi) } else { (-1.0, 1.0) };
    let at = |x: usize, y: usize| values[y * nx + x];
    let cx = |x: usize| (x as f64 + 0.5) * resolution;
    // The chart's third axis runs along -y so that the view is not mirrored.
    let cy = |y: usize| sy - (y as f64 + 0.5) * resolution;
    let yf = move |z: &f64| trim(sy - *z);

    let root = BitMapBackend::new(out, (1500, 700)).into_drawing_area();
    root.fill(&WHITE)?;
    let body = root.titled("Fig. 3  Gaussian Q value function Q(x, y)", (FONT, 26))?;
    let (left, right) = body.split_horizontally(780);

    // 3D surface: chart axes (x, Q, y), Q vertical.
    let mut chart =
        ChartBuilder::on(&left)
            .margin(20)
            .build_cartesian_3d(0.0..sx, zlo..zhi, 0.0..sy)?;
    chart.with_projection(|mut p| {
        // Seen from the (0, 0) corner: the goal peak at the back, dips in front.
        p.yaw = -0.8;
        p.pitch = 0.45;
        p.scale = 0.85;
        p.into_matrix()
    });
    chart
        .configure_axes()
        .label_style((FONT, 13))
        .light_grid_style(RGBColor(235, 235, 235))
        .max_light_lines(2)
        .x_formatter(&|x| trim(*x))
        .z_formatter(&yf)
        .y_formatter(&|y| trim(*y))
        .draw()?;
    let mut quads = vec![];
    for j in 0..ny.saturating_sub(1) {
        for i in 0..nx.saturating_sub(1) {
            let v = [at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)];
            if v.iter().all(|v| v.is_finite()) {
                let mean = v.iter().sum::<f64>() / 4.0;
                let depth = chart.as_coord_spec().projected_depth(
                    &((cx(i) + cx(i + 1)) / 2.0),
                    &mean,
                    &((cy(j) + cy(j + 1)) / 2.0),
                );
                quads.push((depth, i, j, v, mean));
            }
        }
    }
    // Far quads first (a larger projected depth is farther away).
    quads.sort_by_key(|q| std::cmp::Reverse(q.0));
    for (_, i, j, v, mean) in quads {
        let corners = vec![
            (cx(i), v[0], cy(j)),
            (cx(i + 1), v[1], cy(j)),
            (cx(i + 1), v[2], cy(j + 1)),
            (cx(i), v[3], cy(j + 1)),
        ];
        let mut outline = corners.clone();
        outline.push(corners[0]);
        chart.draw_series([
            Polygon::new(corners, diverging(mean / lim).filled()).into_dyn(),
            PathElement::new(outline, BLACK.mix(0.25)).into_dyn(),
        ])?;
    }
    if nx == 1 || ny == 1 {
        chart.draw_series((0..ny).flat_map(|j| {
            (0..nx)
                .filter(move |&i| at(i, j).is_finite())
                .map(move |i| {
                    Circle::new(
                        (cx(i), at(i, j), cy(j)),
                        3,
                        diverging(at(i, j) / lim).filled(),
                    )
                })
        }))?;
    }
    let goal_cell = (goal.x / resolution, goal.y / resolution);
    let goal_q = if goal_cell.0 >= 0.0 && goal_cell.1 >= 0.0 {
        let (i, j) = (goal_cell.0 as usize, goal_cell.1 as usize);
        (i < nx && j < ny)
            .then(|| at(i, j))
            .filter(|v| v.is_finite())
    } else {
        None
    };
    if let Some(q) = goal_q {
        chart.draw_series(std::iter::once(Text::new(
            format!("goal ({}, {})", trim(goal.x), trim(goal.y)),
            (goal.x, q + 0.06 * (zhi - zlo), sy - goal.y),
            centered(16),
        )))?;
    }
    let lab = centered(16).color(&RGBColor(60, 60, 60));
    chart.draw_series([
        Text::new("x (m)", (sx * 0.5, zlo, sy * 1.17), lab.clone()),
        Text::new("y (m)", (-0.17 * sx, zlo, sy * 0.5), lab.clone()),
        Text::new("Q", (0.0, zhi + 0.08 * (zhi - zlo), 0.0), lab),
    ])?;

    // Heat map with a colour bar.
    let (heat, bar) = right.split_horizontally(610);
    let heat = heat.titled("heat map (cell centres)", (FONT, 18))?;
    let mut chart = map_chart(&heat, sx, sy)?;
    chart.draw_series((0..ny).flat_map(|j| {
        (0..nx).map(move |i| {
            let v = at(i, j);
            let c = if v.is_finite() {
                diverging(v / lim)
            } else {
                RGBColor(200, 200, 200)
            };
            let (x0, y0) = (i as f64 * resolution, j as f64 * resolution);
            Rectangle::new([(x0, y0), (x0 + resolution, y0 + resolution)], c.filled())
        })
    }))?;
    if finite_point(&goal) {
        chart.draw_series([
            Circle::new((goal.x, goal.y), 9, BLACK.stroke_width(2)),
            Circle::new((goal.x, goal.y), 2, BLACK.filled()),
        ])?;
    }
    let bar = bar.margin(60, 66, 6, 10);
    let mut cb = ChartBuilder::on(&bar)
        .y_label_area_size(0)
        .right_y_label_area_size(50)
        .build_cartesian_2d(0.0..1.0, -lim..lim)?;
    cb.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_labels(7)
        .y_label_formatter(&|y| trim(*y))
        .label_style((FONT, 13))
        .draw()?;
    let steps = 100;
    cb.draw_series((0..steps).map(|k| {
        let a = -lim + 2.0 * lim * k as f64 / steps as f64;
        let b = a + 2.0 * lim / steps as f64;
        Rectangle::new(
            [(0.0, a), (1.0, b)],
            diverging((a + b) / 2.0 / lim).filled(),
        )
    }))?;
    cb.draw_series(std::iter::once(Rectangle::new(
        [(0.0, -lim), (1.0, lim)],
        BLACK.stroke_width(1),
    )))?;
    root.present()?;
    Ok(())
}

// ---------------------------------------------------------------- Fig. 4

/// One panel of Fig. 4: a 3D map of `size` metres with its obstacle points (cell
/// centres), the planned path or `None` when the goal is unreachable.
#[derive(Debug, Clone)]
pub struct Fig4Panel {
    pub title: String,
    pub size: [f64; 3],
    pub obstacles: Vec<Point>,
    pub path: Option<Vec<Point>>,
    pub start: Point,
    pub goal: Point,
}

fn fig4_panel(area: &Area, p: &Fig4Panel) -> Result<(), PlotError> {
    let [sx, sy, sz] = p.size;
    let title = match &p.path {
        Some(path) => format!(
            "{}: path {} m",
            p.title,
            trim(hgq_core::world::polyline_length(path))
        ),
        None if p.title.to_lowercase().contains("unreachable") => p.title.clone(),
        None => format!("{}: goal unreachable", p.title),
    };
    let area = area.titled(&title, (FONT, 20))?;
    // Chart axes (x, z, sy - y): z is vertical, and y is flipped so that the view
    // is not mirrored.
    let m = |q: &Point| (q.x, q.z, sy - q.y);
    let yf = move |z: &f64| trim(sy - *z);
    let mut chart =
        ChartBuilder::on(&area)
            .margin(25)
            .build_cartesian_3d(0.0..sx, 0.0..sz, 0.0..sy)?;
    chart.with_projection(|mut pb| {
        // Seen from the (x max, y 0) corner, so that a start-to-goal diagonal
        // crosses the panel instead of pointing at the viewer.
        pb.yaw = 0.75;
        pb.pitch = 0.4;
        pb.scale = 0.8;
        pb.into_matrix()
    });
    chart
        .configure_axes()
        .label_style((FONT, 13))
        .light_grid_style(RGBColor(238, 238, 238))
        .max_light_lines(1)
        .x_formatter(&|x| trim(*x))
        .y_formatter(&|x| trim(*x))
        .z_formatter(&yf)
        .draw()?;
    let obs = RGBColor(60, 60, 60).mix(0.22).filled();
    chart.draw_series(
        p.obstacles
            .iter()
            .filter(|o| finite_point(o))
            .map(|o| Circle::new(m(o), 3, obs)),
    )?;
    if let Some(path) = &p.path {
        let pts: Vec<(f64, f64, f64)> = path.iter().filter(|q| finite_point(q)).map(m).collect();
        chart.draw_series(LineSeries::new(pts, FINAL_COLOR.stroke_width(4)))?;
    }
    if finite_point(&p.start) {
        chart.draw_series([
            Circle::new(m(&p.start), 8, START_COLOR.filled()),
            Circle::new(m(&p.start), 8, BLACK.stroke_width(1)),
        ])?;
    }
    if finite_point(&p.goal) {
        chart.draw_series(std::iter::once(Text::new(
            "★",
            m(&p.goal),
            centered(28).color(&GOAL_COLOR),
        )))?;
    }
    let lab = centered(15).color(&RGBColor(60, 60, 60));
    chart.draw_series([
        Text::new("x (m)", (sx * 0.5, 0.0, sy * 1.17), lab.clone()),
        Text::new("y (m)", (sx * 1.17, 0.0, sy * 0.5), lab.clone()),
        Text::new("z (m)", (0.0, sz * 1.1, sy), lab),
    ])?;
    Ok(())
}

/// Paper Fig. 4: 3D scatter of obstacle cells (small, semi-transparent) with the
/// path as a thick red line, one panel per entry (e.g. 300 and 800 obstacles),
/// side by side (up to 3 per row). z is drawn vertical.
pub fn fig4_3d(out: &Path, panels: &[Fig4Panel]) -> Result<(), PlotError> {
    if panels.is_empty() {
        return Err(input("fig4", "no panels to draw"));
    }
    for (i, p) in panels.iter().enumerate() {
        if !p.size.iter().all(|s| s.is_finite() && *s > 0.0) {
            return Err(input(
                "fig4",
                format!(
                    "panel {i} ({}): size must be positive, got {:?}",
                    p.title, p.size
                ),
            ));
        }
    }
    let cols = panels.len().min(3);
    let rows = panels.len().div_ceil(cols);
    let (w, h) = (650 * cols as u32, 640 * rows as u32 + 40);
    let root = BitMapBackend::new(out, (w, h)).into_drawing_area();
    root.fill(&WHITE)?;
    let body = root.titled("Fig. 4  Path planning in 3D", (FONT, 26))?;
    let areas = body.split_evenly((rows, cols));
    for (a, p) in areas.iter().zip(panels) {
        fig4_panel(a, p)?;
    }
    root.present()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn tmp(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("hgq_plots_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir.join(name)
    }

    /// The PNG decodes, has the expected size and is not blank: a good share of
    /// its pixels are not white.
    fn check_png(path: &Path, min_inked: f64) {
        let bytes = std::fs::read(path).unwrap();
        assert!(bytes.starts_with(&[0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a]));
        let img = image::load_from_memory(&bytes).unwrap().to_rgb8();
        let inked = img.pixels().filter(|p| p.0 != [255, 255, 255]).count();
        let share = inked as f64 / (img.width() * img.height()) as f64;
        assert!(
            share > min_inked,
            "{}: only {share:.4} of the pixels are inked",
            path.display()
        );
    }

    fn p(x: f64, y: f64) -> Point {
        Point::new(x, y, 0.0)
    }

    /// Greedy path lengths that drop in jumps as learning goes on, with a per-seed
    /// speed, NaN before the first path and a short relapse for some seeds.
    fn curve(seed: u64, scale: f64) -> Vec<(u64, f64)> {
        let speed = scale * (0.5 + 0.17 * seed as f64);
        (0..40)
            .map(|k| {
                let steps = (100.0 * 1.25f64.powi(k)) as u64;
                let t = steps as f64 / speed;
                let jitter = ((seed * 31 + k as u64) as f64 * 0.77).sin();
                let v = if t < 1.0 || (seed.is_multiple_of(3) && k == 22) {
                    f64::NAN
                } else {
                    21.2 + 2.0 * ((30.0 / t + 3.0 * jitter / t.sqrt()).max(0.0) / 2.0).floor()
                };
                (steps, v)
            })
            .collect()
    }

    type Curves = Vec<Vec<(u64, f64)>>;

    fn sample_fig1() -> (Curves, Curves) {
        let flat = (0..8).map(|s| curve(s, 3000.0)).collect();
        let hier = (0..8).map(|s| curve(s, 1000.0)).collect();
        (flat, hier)
    }

    /// A shortest 4-connected path on a 20 x 20 map avoiding `blocked`; `seed`
    /// shuffles the neighbour order so that different seeds give different paths.
    fn bfs(blocked: &[Cell], from: Cell, to: Cell, seed: usize) -> Vec<Cell> {
        let n = 20i32;
        let idx = |c: Cell| (c.y * n + c.x) as usize;
        let mut prev = vec![usize::MAX; (n * n) as usize];
        let mut queue = std::collections::VecDeque::from([from]);
        prev[idx(from)] = idx(from);
        let dirs = [(1, 0), (0, 1), (-1, 0), (0, -1)];
        let mut k = seed;
        while let Some(c) = queue.pop_front() {
            if c == to {
                break;
            }
            k = k
                .wrapping_mul(2654435761)
                .wrapping_add(c.x as usize * 7 + c.y as usize);
            for d in 0..4 {
                let (dx, dy) = dirs[(d + k % 4) % 4];
                let m = Cell::new2(c.x + dx, c.y + dy);
                if m.x < 0 || m.y < 0 || m.x >= n || m.y >= n || blocked.contains(&m) {
                    continue;
                }
                if prev[idx(m)] == usize::MAX {
                    prev[idx(m)] = idx(c);
                    queue.push_back(m);
                }
            }
        }
        let mut out = vec![to];
        let mut i = idx(to);
        while prev[i] != i {
            i = prev[i];
            out.push(Cell::new2(i as i32 % n, i as i32 / n));
        }
        out.reverse();
        out
    }

    fn centres(cells: &[Cell]) -> Vec<Point> {
        cells
            .iter()
            .map(|c| p(c.x as f64 + 0.5, c.y as f64 + 0.5))
            .collect()
    }

    /// A 20 x 20 map, 3 x 3 blocks, 10 paths and a run with three new obstacles,
    /// each placed on the path being followed.
    fn sample_fig2() -> Fig2Data {
        let grid = Grid::cells2(20, 20);
        let blocks = BlockGrid::new(&grid, &[3, 3]).unwrap();
        let mut obstacles = vec![];
        for y in 2..9 {
            obstacles.push(Cell::new2(10, y));
        }
        for x in 3..8 {
            obstacles.push(Cell::new2(x, 12));
        }
        for x in 12..17 {
            obstacles.push(Cell::new2(x, 11));
        }
        obstacles.extend([
            Cell::new2(5, 5),
            Cell::new2(14, 15),
            Cell::new2(16, 9),
            Cell::new2(3, 8),
        ]);
        let (s, g) = (Cell::new2(1, 1), Cell::new2(15, 15));
        let path_set: Vec<Vec<Point>> = (0..10)
            .map(|k| centres(&bfs(&obstacles, s, g, k)))
            .collect();
        let mut blocked = obstacles.clone();
        let mut followed = vec![];
        let mut new_obstacles = vec![];
        let mut switches = vec![];
        let mut actual_cells = vec![];
        let mut from = s;
        for (k, frac) in [(0usize, 0.3), (3, 0.45), (6, 0.6), (8, 1.0)] {
            let path = bfs(&blocked, from, g, k);
            followed.push(centres(&path));
            if frac >= 1.0 {
                actual_cells.extend(path);
                break;
            }
            let cut = ((path.len() as f64 * frac) as usize).max(2);
            let hit = path[cut];
            actual_cells.extend(&path[..cut]);
            blocked.push(hit);
            new_obstacles.push(p(hit.x as f64 + 0.5, hit.y as f64 + 0.5));
            switches.push(p(
                path[cut - 1].x as f64 + 0.5,
                path[cut - 1].y as f64 + 0.5,
            ));
            from = path[cut - 1];
        }
        let actual: Vec<Point> = centres(&actual_cells)
            .iter()
            .enumerate()
            .map(|(i, q)| {
                q + Point::new(
                    (i as f64 * 1.7).sin() * 0.25,
                    (i as f64 * 2.3).cos() * 0.25,
                    0.0,
                )
            })
            .collect();
        Fig2Data {
            grid,
            blocks,
            obstacles,
            new_obstacles,
            route: vec![
                Block::new(0, 0, 0),
                Block::new(1, 0, 0),
                Block::new(1, 1, 0),
                Block::new(2, 1, 0),
                Block::new(2, 2, 0),
            ],
            start: p(1.5, 1.5),
            goal: p(15.5, 15.5),
            path_set,
            actual,
            followed,
            switches,
        }
    }

    fn sample_fig3() -> (usize, usize, Vec<f64>) {
        let (nx, ny) = (20, 20);
        let mut v = vec![0.0; nx * ny];
        let obs = [(10.0, 5.0), (5.0, 12.0), (14.0, 9.0)];
        for y in 0..ny {
            for x in 0..nx {
                let (fx, fy) = (x as f64 + 0.5, y as f64 + 0.5);
                let g = |cx: f64, cy: f64, s2: f64| {
                    (-((fx - cx).powi(2) + (fy - cy).powi(2)) / (2.0 * s2)).exp()
                };
                let mut q = 100.0 * g(15.5, 15.5, 6.0) + 30.0 * g(15.5, 15.5, 60.0);
                for (ox, oy) in obs {
                    q -= 80.0 * g(ox + 0.5, oy + 0.5, 1.5);
                }
                v[y * nx + x] = q;
            }
        }
        v[3] = f64::NAN;
        (nx, ny, v)
    }

    fn sample_fig4() -> Vec<Fig4Panel> {
        let mut rng = 12345u64;
        let mut next = move || {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            rng
        };
        let mut panels = vec![];
        for (n, reach) in [(300usize, true), (800, false)] {
            let mut cells: Vec<usize> = (0..1000).collect();
            for i in (1..cells.len()).rev() {
                cells.swap(i, (next() % (i as u64 + 1)) as usize);
            }
            let obstacles = cells
                .iter()
                .filter(|&&c| c != 0 && c != 999)
                .take(n)
                .map(|&c| {
                    Point::new(
                        (c % 10) as f64 + 0.5,
                        ((c / 10) % 10) as f64 + 0.5,
                        (c / 100) as f64 + 0.5,
                    )
                })
                .collect();
            // A staircase from (0.5, 0.5, 0.5) to (9.5, 9.5, 9.5), one axis at a time.
            let path = reach.then(|| {
                let mut q = [0usize; 3];
                let mut pts = vec![Point::new(0.5, 0.5, 0.5)];
                for k in 0..27 {
                    q[[0, 1, 2, 1, 0, 2][k % 6]] += 1;
                    pts.push(Point::new(
                        q[0] as f64 + 0.5,
                        q[1] as f64 + 0.5,
                        q[2] as f64 + 0.5,
                    ));
                }
                pts
            });
            panels.push(Fig4Panel {
                title: format!("{n} obstacles"),
                size: [10.0, 10.0, 10.0],
                obstacles,
                path,
                start: Point::new(0.5, 0.5, 0.5),
                goal: Point::new(9.5, 9.5, 9.5),
            });
        }
        panels
    }

    #[test]
    fn fig1_draws_and_tolerates_empty() {
        let (flat, hier) = sample_fig1();
        let out = tmp("fig1.png");
        fig1_convergence(&out, &flat, &hier, 21.2).unwrap();
        check_png(&out, 0.02);
        let out = tmp("fig1_empty.png");
        fig1_convergence(&out, &[], &[], f64::NAN).unwrap();
        check_png(&out, 0.002);
        fig1_convergence(&tmp("fig1_nan.png"), &[vec![(0, f64::NAN)]], &[vec![]], 5.0).unwrap();
    }

    #[test]
    fn median_counts_missing_paths_as_infinite() {
        let m = median_curve(&[vec![(10, 5.0)], vec![(20, 3.0)], vec![(30, f64::NAN)]]);
        assert_eq!(m.len(), 3);
        assert!(m[0].1.is_nan()); // one of three seeds has a path
        assert_eq!(m[1], (20.0, 5.0)); // {5, 3, inf}
        assert_eq!(m[2], (30.0, 5.0));
        assert!(median_curve(&[]).is_empty());
    }

    #[test]
    fn replay_draws_both_path_sets_and_rejects_a_bad_map() {
        let d = sample_fig2();
        let replayed: Vec<Vec<Point>> = d.path_set.iter().take(2).cloned().collect();
        let m = ReplayMap {
            d: d.clone(),
            replayed,
            title: "replay".into(),
        };
        let out = tmp("replay.png");
        replay_paths(&out, &m).unwrap();
        check_png(&out, 0.05);
        let img = image::open(&out).unwrap().to_rgb8();
        let has = |c: RGBColor| img.pixels().any(|p| p.0 == [c.0, c.1, c.2]);
        assert!(has(RECORDED_COLOR) && has(REPLAYED_COLOR));
        let mut bad = m;
        bad.d.grid.size[0] = f64::NAN;
        assert!(matches!(
            replay_paths(&tmp("replay_bad.png"), &bad),
            Err(PlotError::Input { .. })
        ));
    }

    #[test]
    fn fig2_draws_and_tolerates_empty() {
        let d = sample_fig2();
        let out = tmp("fig2.png");
        fig2_paths(&out, &d).unwrap();
        check_png(&out, 0.05);
        let empty = Fig2Data {
            obstacles: vec![],
            new_obstacles: vec![],
            route: vec![],
            path_set: vec![],
            actual: vec![],
            followed: vec![],
            switches: vec![],
            ..d
        };
        fig2_paths(&tmp("fig2_empty.png"), &empty).unwrap();
    }

    #[test]
    fn fig3_draws_and_rejects_bad_shapes() {
        let (nx, ny, v) = sample_fig3();
        let out = tmp("fig3.png");
        fig3_q_field(&out, nx, ny, 1.0, &v, p(15.5, 15.5)).unwrap();
        check_png(&out, 0.1);
        assert!(matches!(
            fig3_q_field(&tmp("x.png"), 0, 0, 1.0, &[], p(0.0, 0.0)),
            Err(PlotError::Input { .. })
        ));
        assert!(fig3_q_field(&tmp("x.png"), 2, 2, 1.0, &[1.0], p(0.0, 0.0)).is_err());
        fig3_q_field(
            &tmp("fig3_flat.png"),
            3,
            1,
            1.0,
            &[f64::NAN; 3],
            p(0.5, 0.5),
        )
        .unwrap();
        fig3_q_field(
            &tmp("fig3_zero.png"),
            2,
            2,
            0.5,
            &[0.0; 4],
            p(f64::NAN, 0.0),
        )
        .unwrap();
    }

    #[test]
    fn fig4_draws_and_rejects_no_panels() {
        let out = tmp("fig4.png");
        fig4_3d(&out, &sample_fig4()).unwrap();
        check_png(&out, 0.05);
        assert!(matches!(
            fig4_3d(&tmp("x.png"), &[]),
            Err(PlotError::Input { .. })
        ));
        let lone = Fig4Panel {
            title: "empty".into(),
            size: [10.0, 10.0, 10.0],
            obstacles: vec![],
            path: Some(vec![]),
            start: Point::new(f64::NAN, 0.0, 0.0),
            goal: Point::new(9.5, 9.5, 9.5),
        };
        fig4_3d(&tmp("fig4_empty.png"), &[lone]).unwrap();
    }

    #[test]
    fn missing_directory_is_an_error_not_a_panic() {
        let out = std::env::temp_dir()
            .join("hgq_plots_no_such_dir_xyz")
            .join("f.png");
        assert!(matches!(
            fig1_convergence(&out, &[], &[], 1.0),
            Err(PlotError::Draw(_))
        ));
    }
}

// ---------------------------------------------------------------- hgq report

/// What `hgq report` draws on the map, like Fig. 2 (c) of a recorded run.
#[derive(Debug, Clone)]
pub struct ReportMap {
    /// The chart, start and goal; `d.followed`, `d.switches` and `d.new_obstacles`
    /// as recorded, `d.actual` the estimated track (`/hgq/estimate`).
    pub d: Fig2Data,
    /// Mission time (s) each new obstacle was first confirmed, as `d.new_obstacles`.
    pub confirmed_s: Vec<f64>,
    /// The true track (`/auv/ground_truth`), empty when not recorded.
    pub truth: Vec<Point>,
    pub title: String,
}

const TRUTH_COLOR: RGBColor = RGBColor(0, 90, 200);

/// The recorded mission on its chart (1000 x 1000): charted obstacles, new ones
/// with the time they were confirmed, the followed paths in order (the last red),
/// switch points numbered, the estimated and the true track.
pub fn report_mission(out: &Path, m: &ReportMap) -> Result<(), PlotError> {
    let d = &m.d;
    recorded_chart(out, "report", &m.title, d, |chart| {
        chart.draw_series(
            d.new_obstacles
                .iter()
                .zip(&m.confirmed_s)
                .filter(|(p, _)| finite_point(p))
                .map(|(p, t)| {
                    Text::new(
                        format!("{t:.0} s"),
                        (p.x + 0.6 * d.grid.resolution, p.y - 0.2 * d.grid.resolution),
                        (FONT, 13).into_font().color(&RGBColor(200, 80, 0)),
                    )
                }),
        )?;
        draw_run(
            chart,
            d,
            &m.truth,
            [
                "estimated track",
                "path change",
                "new obstacle (confirmed at)",
            ],
        )?;
        draw_start_goal(chart, &d.start, &d.goal)?;
        let mut paths: Vec<&[Point]> = d.followed.iter().map(|p| p.as_slice()).collect();
        paths.push(&d.actual);
        paths.push(&m.truth);
        Ok(paths)
    })
}

/// A recorded run's map figure (1000 x 1000) at `out`: `title`, the chart's
/// cells and the new obstacles of `d`, then what `draw` adds, and the legend in
/// the corner where the paths `draw` returns leave most room; `figure` names it
/// in errors.
fn recorded_chart<'p>(
    out: &Path,
    figure: &'static str,
    title: &str,
    d: &Fig2Data,
    draw: impl FnOnce(&mut Chart2) -> Result<Vec<&'p [Point]>, PlotError>,
) -> Result<(), PlotError> {
    let (sx, sy) = (d.grid.size[0], d.grid.size[1]);
    if !(sx.is_finite() && sx > 0.0 && sy.is_finite() && sy > 0.0) {
        return Err(input(
            figure,
            format!("map size must be positive, got {sx} x {sy}"),
        ));
    }
    let root = BitMapBackend::new(out, (1000, 1000)).into_drawing_area();
    root.fill(&WHITE)?;
    let area = root.titled(title, (FONT, 20))?;
    let mut chart = map_chart(&area, sx, sy)?;
    draw_cells(&mut chart, &d.grid, d.obstacles.iter().copied(), OBSTACLE)?;
    draw_new_obstacles(&mut chart, d)?;
    let paths = draw(&mut chart)?;
    legend(&mut chart, emptiest_corner(d, &paths))?;
    root.present()?;
    Ok(())
}

/// One panel of [`report_series`]: named curves of (time s, value).
#[derive(Debug, Clone)]
pub struct SeriesPanel {
    pub title: String,
    pub y_desc: String,
    pub curves: Vec<(String, Vec<(f64, f64)>)>,
}

/// Panels stacked vertically (1000 x 300 each), a shared time axis range.
pub fn report_series(out: &Path, panels: &[SeriesPanel]) -> Result<(), PlotError> {
    if panels.is_empty() {
        return Err(input("report", "no panels"));
    }
    let all = || panels.iter().flat_map(|p| &p.curves).flat_map(|c| &c.1);
    let (t0, t1) = match finite_minmax(all().map(|p| p.0)) {
        Some((a, b)) if b > a => (a, b),
        Some((a, _)) => (a, a + 1.0),
        None => (0.0, 1.0),
    };
    let root = BitMapBackend::new(out, (1000, 300 * panels.len() as u32)).into_drawing_area();
    root.fill(&WHITE)?;
    let areas = root.split_evenly((panels.len(), 1));
    for (area, p) in areas.iter().zip(panels) {
        let (y0, y1) = match finite_minmax(p.curves.iter().flat_map(|c| &c.1).map(|v| v.1)) {
            Some((a, b)) if b > a => (a.min(0.0), b + 0.08 * (b - a.min(0.0))),
            Some((a, _)) => (a.min(0.0), a.max(0.0) + 1.0),
            None => (0.0, 1.0),
        };
        let mut chart = ChartBuilder::on(area)
            .caption(&p.title, (FONT, 17))
            .margin(10)
            .x_label_area_size(36)
            .y_label_area_size(60)
            .build_cartesian_2d(t0..t1, y0..y1)?;
        chart
            .configure_mesh()
            .x_desc("mission time (s)")
            .y_desc(p.y_desc.as_str())
            .label_style((FONT, 13))
            .axis_desc_style((FONT, 14))
            .bold_line_style(RGBColor(225, 225, 225))
            .light_line_style(TRANSPARENT)
            .draw()?;
        for (i, (name, pts)) in p.curves.iter().enumerate() {
            let c = TAB10[i % TAB10.len()];
            let mut cur: Vec<(f64, f64)> = Vec::new();
            let mut first = true;
            // A gap at every non-finite value.
            for seg in pts.split(|q| !(q.0.is_finite() && q.1.is_finite())) {
                cur.clear();
                cur.extend_from_slice(seg);
                let s = chart.draw_series(LineSeries::new(cur.clone(), c.stroke_width(2)))?;
                if first {
                    s.label(name.as_str()).legend(line_legend(c, 2));
                    first = false;
                }
            }
        }
        if p.curves.len() > 1 {
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.85))
                .border_style(RGBColor(120, 120, 120))
                .label_font((FONT, 13))
                .draw()?;
        }
    }
    root.present()?;
    Ok(())
}

// ---------------------------------------------------------------- hgq replay

/// What `hgq replay --out` draws: the recorded followed paths against the ones
/// the replay computed (with `--params`, the mission re-planned).
#[derive(Debug, Clone)]
pub struct ReplayMap {
    /// The chart, start and goal; `d.followed` the recorded paths in order,
    /// `d.new_obstacles` the last recorded obstacle set.
    pub d: Fig2Data,
    /// The replayed paths in order.
    pub replayed: Vec<Vec<Point>>,
    pub title: String,
}

const REPLAYED_COLOR: RGBColor = RGBColor(230, 0, 0);
const RECORDED_COLOR: RGBColor = RGBColor(70, 130, 230);

/// Recorded paths thick and blue, replayed ones thin and red on top (1000 x 1000):
/// where they agree the red runs inside the blue.
pub fn replay_paths(out: &Path, m: &ReplayMap) -> Result<(), PlotError> {
    let d = &m.d;
    recorded_chart(out, "replay", &m.title, d, |chart| {
        for (i, p) in d.followed.iter().enumerate() {
            let s = chart.draw_series(LineSeries::new(xy(p), RECORDED_COLOR.stroke_width(7)))?;
            if i == 0 {
                s.label(format!("recorded followed paths ({})", d.followed.len()))
                    .legend(line_legend(RECORDED_COLOR, 7));
            }
        }
        for (i, p) in m.replayed.iter().enumerate() {
            let s = chart.draw_series(LineSeries::new(xy(p), REPLAYED_COLOR.stroke_width(2)))?;
            if i == 0 {
                s.label(format!("replayed ({})", m.replayed.len()))
                    .legend(line_legend(REPLAYED_COLOR, 2));
            }
        }
        draw_start_goal(chart, &d.start, &d.goal)?;
        let mut paths: Vec<&[Point]> = d.followed.iter().map(|p| p.as_slice()).collect();
        paths.extend(m.replayed.iter().map(|p| p.as_slice()));
        Ok(paths)
    })
}

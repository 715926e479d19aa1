//! Validating the geometry of a scenario file: vectors of `dims` entries and
//! obstacle entries (`cell`, `circle`, `box`) on the map.

use crate::error::SiteError;
use crate::file::{RawBox, RawCircle, RawShape};
use hgq_core::{Cell, Grid, Point, Shape};

/// A point of `dims` finite entries (z = 0 in 2D), or an error naming `key`.
pub fn vector(key: &str, v: &[f64], dims: usize) -> Result<Point, SiteError> {
    if v.len() != dims {
        return Err(SiteError::invalid(
            key,
            format!("expected {dims} entries, got {}", v.len()),
        ));
    }
    if let Some(x) = v.iter().find(|x| !x.is_finite()) {
        return Err(SiteError::invalid(key, format!("must be finite, got {x}")));
    }
    Ok(Point::new(v[0], v[1], if dims == 3 { v[2] } else { 0.0 }))
}

/// The obstacle entry `raw` (exactly one of `cell`, `circle`, `box`) on `grid`;
/// errors name `key` (`obstacles[1].box`). The shape must cover at least one cell
/// centre. Its trigger (`at_s`, `near_m`) is not looked at here.
pub fn shape(key: &str, raw: &RawShape, grid: &Grid) -> Result<Shape, SiteError> {
    let s = match (&raw.cell, &raw.circle, &raw.box_) {
        (Some(c), None, None) => cell(&format!("{key}.cell"), c, grid)?,
        (None, Some(c), None) => circle(key, c, grid.dims)?,
        (None, None, Some(b)) => cuboid(key, b, grid.dims)?,
        _ => {
            let n = raw.cell.is_some() as usize
                + raw.circle.is_some() as usize
                + raw.box_.is_some() as usize;
            return Err(SiteError::invalid(
                key,
                format!("expected exactly one of cell, circle, box; got {n}"),
            ));
        }
    };
    if s.cells(grid).is_empty() {
        return Err(SiteError::invalid(
            key,
            "covers no cell centre of the map (a cell is an obstacle when its centre lies inside)",
        ));
    }
    Ok(s)
}

/// `cell: [i, j(, k)]`, indices inside the grid; errors name `key` (`...cell`).
fn cell(key: &str, c: &[i64], grid: &Grid) -> Result<Shape, SiteError> {
    let dims = grid.dims;
    if c.len() != dims {
        return Err(SiteError::invalid(
            key,
            format!("expected {dims} entries, got {}", c.len()),
        ));
    }
    let mut idx = [0i32; 3];
    for i in 0..dims {
        if c[i] < 0 || c[i] >= grid.shape[i] as i64 {
            return Err(SiteError::invalid(
                key,
                format!(
                    "{c:?} is outside the grid of {:?} cells",
                    &grid.shape[..dims]
                ),
            ));
        }
        idx[i] = c[i] as i32;
    }
    Ok(Shape::Cell(Cell::new(idx[0], idx[1], idx[2])))
}

/// `circle: {center, radius}` of the entry `key`.
fn circle(key: &str, c: &RawCircle, dims: usize) -> Result<Shape, SiteError> {
    let center = vector(&format!("{key}.circle.center"), &c.center, dims)?;
    if !(c.radius.is_finite() && c.radius > 0.0) {
        return Err(SiteError::invalid(
            format!("{key}.circle.radius"),
            format!("must be positive and finite, got {}", c.radius),
        ));
    }
    Ok(Shape::Sphere {
        center,
        radius: c.radius,
    })
}

/// `box: {min, max}` of the entry `key`.
fn cuboid(key: &str, b: &RawBox, dims: usize) -> Result<Shape, SiteError> {
    let min = vector(&format!("{key}.box.min"), &b.min, dims)?;
    let max = vector(&format!("{key}.box.max"), &b.max, dims)?;
    if let Some(i) = (0..dims).find(|i| min[*i] > max[*i]) {
        return Err(SiteError::invalid(
            format!("{key}.box"),
            format!("min must not exceed max on axis {i}"),
        ));
    }
    Ok(Shape::Box { min, max })
}

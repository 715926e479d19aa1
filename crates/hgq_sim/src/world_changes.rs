//! What the true world gained since t = 0 (the dynamic obstacles released and the
//! cells spawned), so that a restarted node of the simulation starts from the
//! world the others hold instead of the scenario's at t = 0: auv_sim latches its
//! [`crate::TrueWorld::changes`] on `sim/world_changes`, and a restarted
//! obstacle_sensor takes them in ([`crate::TrueWorld::take_changes`]) before it
//! runs its schedule, so it does not release an obstacle a second time (its
//! timeline starts again at its start), nor lack one released by the vehicle's
//! nearness while it was down, nor the obstacles spawned meanwhile.
//!
//! The sim time and the release rule alone would do for timed obstacles
//! (`at_s`: released iff the time has come) but not for those released by the
//! vehicle's nearness (`near_m`: they depend on where the vehicle went), nor for
//! spawned ones; so the record is explicit.
//!
//! As a point cloud (rows of [`FIELDS`]): one row per released obstacle, the
//! centre of its first cell and its index in the file's `dynamic_obstacles`
//! (so a record of another scenario is told apart), and one row per spawned
//! cell, its centre and the index -1.

use hgq_core::{Cell, Grid};

/// The row fields: a cell centre (m) and the obstacle's index (-1: spawned).
pub const FIELDS: [&str; 4] = ["x", "y", "z", "index"];

/// The index of a spawned cell's row.
pub const SPAWNED: f32 = -1.0;

/// The released dynamic obstacles and the spawned cells of a true world.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct WorldChanges {
    /// Indices (file order) of the dynamic obstacles released.
    pub released: Vec<usize>,
    /// Cells spawned (those that became obstacles by a spawn).
    pub spawned: Vec<Cell>,
}

/// What [`crate::TrueWorld::take_changes`] added.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Taken {
    /// Dynamic obstacles marked released that were pending here.
    pub released: usize,
    /// Spawned cells that were not obstacles here.
    pub spawned: usize,
}

/// Why a record was refused (none of it is taken).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ChangesError {
    /// A row that is not finite, or an index that is not a whole number >= -1.
    #[error("world changes row {row}: {values:?} is not a cell centre and an index")]
    Row {
        /// The row.
        row: usize,
        /// Its values.
        values: Vec<f32>,
    },
    /// A point outside the map.
    #[error("world changes row {row}: ({x}, {y}, {z}) is outside the map")]
    OutsideMap {
        /// The row.
        row: usize,
        /// Its point.
        x: f32,
        /// Its point.
        y: f32,
        /// Its point.
        z: f32,
    },
    /// A released obstacle this scenario does not have, or not at that cell:
    /// the record of another scenario.
    #[error("world changes row {row}: no dynamic obstacle {index} with cell {cell:?} in this scenario (another scenario's record?)")]
    NotThisScenario {
        /// The row.
        row: usize,
        /// The index given.
        index: usize,
        /// The cell given.
        cell: Cell,
    },
}

impl WorldChanges {
    /// Whether nothing changed.
    pub fn is_empty(&self) -> bool {
        self.released.is_empty() && self.spawned.is_empty()
    }

    /// The rows ([`FIELDS`]) on `grid`; `first_cell` gives a released
    /// obstacle's first cell.
    pub fn to_rows(
        &self,
        grid: &Grid,
        first_cell: impl Fn(usize) -> Option<Cell>,
    ) -> Vec<Vec<f32>> {
        let row = |c: Cell, index: f32| {
            let p = grid.center(c);
            vec![p.x as f32, p.y as f32, p.z as f32, index]
        };
        let mut out: Vec<Vec<f32>> = self
            .released
            .iter()
            .filter_map(|&i| first_cell(i).map(|c| row(c, i as f32)))
            .collect();
        out.extend(self.spawned.iter().map(|&c| row(c, SPAWNED)));
        out
    }

    /// A record from its rows on `grid`: every point must be finite and in the
    /// map, every index a whole number >= -1, and each released obstacle's
    /// cell one of its cells (`cells_of`: the cells of obstacle `i`, `None`
    /// when there is none). Duplicates are kept once.
    pub fn from_rows<'a>(
        rows: &[Vec<f32>],
        grid: &Grid,
        cells_of: impl Fn(usize) -> Option<&'a [Cell]>,
    ) -> Result<WorldChanges, ChangesError> {
        let mut out = WorldChanges::default();
        for (i, r) in rows.iter().enumerate() {
            let bad = || ChangesError::Row {
                row: i,
                values: r.clone(),
            };
            if r.len() != FIELDS.len() || !r.iter().all(|v| v.is_finite()) {
                return Err(bad());
            }
            let (x, y, z, index) = (r[0], r[1], r[2], r[3]);
            if index < SPAWNED || index.fract() != 0.0 {
                return Err(bad());
            }
            let z = if grid.dims == 2 { 0.0 } else { z };
            let p = hgq_core::Point::new(x as f64, y as f64, z as f64);
            let Some(cell) = grid.cell_of(&p) else {
                return Err(ChangesError::OutsideMap { row: i, x, y, z });
            };
            if index == SPAWNED {
                if !out.spawned.contains(&cell) {
                    out.spawned.push(cell);
                }
                continue;
            }
            let index = index as usize;
            if !cells_of(index).is_some_and(|cs| cs.contains(&cell)) {
                return Err(ChangesError::NotThisScenario {
                    row: i,
                    index,
                    cell,
                });
            }
            if !out.released.contains(&index) {
                out.released.push(index);
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Scenario, TrueWorld};
    use hgq_core::Point;

    /// 10 x 10 m: a timed obstacle at 2 s, one released within 2 m of the
    /// vehicle, one timed at 100 s.
    fn scenario() -> Scenario {
        Scenario::from_yaml_str(
            "name: t\ndims: 2\nsize: [10.0, 10.0]\nresolution: 1.0\nblocks: [2, 2]\n\
             start: [0.5, 0.5]\ngoal: [9.5, 9.5]\n\
             dynamic_obstacles:\n\
             - {at_s: 2.0, box: {min: [8.0, 0.0], max: [9.0, 1.0]}}\n\
             - {near_m: 2.0, box: {min: [5.0, 5.0], max: [7.0, 6.0]}}\n\
             - {at_s: 100.0, box: {min: [0.0, 8.0], max: [1.0, 9.0]}}\n",
        )
        .unwrap()
    }

    #[test]
    fn a_restarted_node_takes_the_world_and_releases_nothing_twice() {
        let s = scenario();
        // The running simulator: the timed obstacle at 2 s, the near one when the
        // vehicle passes (4, 5.5), then back at the start; one spawn.
        let mut sim = TrueWorld::new(&s);
        assert_eq!(sim.poll(2.5, &Point::new(0.5, 0.5, 0.0)).len(), 1);
        assert_eq!(sim.poll(10.0, &Point::new(4.0, 5.5, 0.0)).len(), 2);
        sim.spawn(&Point::new(2.5, 7.5, 0.0), 0.0).unwrap();
        let changes = sim.changes();
        assert_eq!(changes.released, vec![0, 1]);
        assert_eq!(changes.spawned, vec![Cell::new(2, 7, 0)]);
        // Through the rows, as the topic carries it.
        let rows = changes.to_rows(&sim.world().grid, |i| sim.dynamic_cells(i).map(|c| c[0]));
        assert_eq!(rows.len(), 3);
        let back =
            WorldChanges::from_rows(&rows, &sim.world().grid, |i| sim.dynamic_cells(i)).unwrap();
        assert_eq!(back, changes);

        // A restarted sensor, the vehicle far from the near obstacle, at 20 s.
        let mut sensor = TrueWorld::new(&s);
        assert_eq!(
            sensor.take_changes(&back),
            Taken {
                released: 2,
                spawned: 1
            }
        );
        assert_eq!(sensor.world(), sim.world());
        assert_eq!(sensor.pending(), 1);
        // Its own schedule releases nothing of that again.
        assert!(sensor.poll(20.0, &Point::new(0.5, 0.5, 0.0)).is_empty());
        assert!(sensor.poll(21.0, &Point::new(4.0, 5.5, 0.0)).is_empty());
        // Taking it again, or an older record, changes nothing.
        assert_eq!(sensor.take_changes(&back), Taken::default());
        assert_eq!(
            sensor.take_changes(&WorldChanges::default()),
            Taken::default()
        );
        // The one still pending is released once, at its time.
        assert_eq!(sensor.poll(100.0, &Point::new(0.5, 0.5, 0.0)).len(), 1);
        assert_eq!(sensor.pending(), 0);
        assert!(sensor.poll(101.0, &Point::new(0.5, 0.5, 0.0)).is_empty());
    }

    #[test]
    fn a_record_of_another_scenario_or_a_bad_row_is_refused() {
        let s = scenario();
        let w = TrueWorld::new(&s);
        let g = &w.world().grid;
        let cells = |i| w.dynamic_cells(i);
        // Obstacle 0 is cell (8, 0), not (3, 3); there is no obstacle 7.
        for (row, want) in [
            (vec![3.5, 3.5, 0.0, 0.0], "NotThisScenario"),
            (vec![8.5, 0.5, 0.0, 7.0], "NotThisScenario"),
            (vec![8.5, 0.5, 0.0, 0.5], "Row"),
            (vec![8.5, 0.5, 0.0, -2.0], "Row"),
            (vec![f32::NAN, 0.5, 0.0, 0.0], "Row"),
            (vec![18.5, 0.5, 0.0, -1.0], "OutsideMap"),
            (vec![8.5, 0.5, 0.0], "Row"),
        ] {
            let e = WorldChanges::from_rows(std::slice::from_ref(&row), g, cells).unwrap_err();
            assert!(format!("{e:?}").starts_with(want), "{row:?}: {e:?}");
        }
        let ok = WorldChanges::from_rows(
            &[
                vec![8.5, 0.5, 0.0, 0.0],
                vec![8.5, 0.5, 0.0, 0.0],
                vec![2.5, 7.5, 0.0, -1.0],
            ],
            g,
            cells,
        )
        .unwrap();
        assert_eq!(ok.released, vec![0]);
        assert_eq!(ok.spawned, vec![Cell::new(2, 7, 0)]);
    }
}

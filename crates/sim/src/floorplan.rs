//! What stops the robot: the room's walls and the footprints of the boxes it
//! cannot pass under, read from the world description.

use cataglyph_render::World;

use super::SimRobotError;

/// A box's footprint on the floor: an oriented rectangle.
#[derive(Debug, Clone)]
struct Footprint {
    name: String,
    center: [f64; 2],
    cos: f64,
    sin: f64,
    half: [f64; 2],
}

impl Footprint {
    /// Signed distance from (x, y) to the rectangle: negative inside.
    fn distance(&self, x: f64, y: f64) -> f64 {
        let (dx, dy) = (x - self.center[0], y - self.center[1]);
        let lx = (self.cos * dx + self.sin * dy).abs() - self.half[0];
        let ly = (-self.sin * dx + self.cos * dy).abs() - self.half[1];
        if lx <= 0.0 && ly <= 0.0 {
            lx.max(ly)
        } else {
            lx.max(0.0).hypot(ly.max(0.0))
        }
    }

    /// Distance along the ray from (x, y) in direction (dx, dy) (a unit
    /// vector) to the rectangle's boundary, when the ray meets it; zero from
    /// inside.
    fn ray(&self, x: f64, y: f64, dx: f64, dy: f64) -> Option<f64> {
        // In the rectangle's own frame: the slabs of both axes.
        let (px, py) = (x - self.center[0], y - self.center[1]);
        let o = [
            self.cos * px + self.sin * py,
            -self.sin * px + self.cos * py,
        ];
        let d = [
            self.cos * dx + self.sin * dy,
            -self.sin * dx + self.cos * dy,
        ];
        let (mut near, mut far) = (f64::NEG_INFINITY, f64::INFINITY);
        for k in 0..2 {
            if d[k].abs() < 1e-12 {
                if o[k].abs() > self.half[k] {
                    return None;
                }
                continue;
            }
            let a = (-self.half[k] - o[k]) / d[k];
            let b = (self.half[k] - o[k]) / d[k];
            near = near.max(a.min(b));
            far = far.min(a.max(b));
        }
        (near <= far && far >= 0.0).then_some(near.max(0.0))
    }
}

/// The free floor of a world: inside the room, outside every box whose
/// underside is lower than the robot is tall.
#[derive(Debug, Clone)]
pub struct Floorplan {
    width: f64,
    length: f64,
    obstacles: Vec<Footprint>,
}

impl Floorplan {
    /// The floor plan of `world` for a robot `height` metres tall (body and
    /// camera mast): boxes whose underside is at or above `height` are
    /// overhead and let it pass.
    pub fn from_world(world: &World, height: f64) -> Result<Self, SimRobotError> {
        world.validate()?;
        if !(height.is_finite() && height > 0.0) {
            return Err(SimRobotError::Config(format!(
                "robot height {height} m must be positive"
            )));
        }
        let obstacles = world
            .boxes
            .iter()
            .filter(|b| b.z < height)
            .map(|b| {
                let yaw = b.yaw_deg.to_radians();
                Footprint {
                    name: b.name.clone(),
                    center: b.center,
                    cos: yaw.cos(),
                    sin: yaw.sin(),
                    half: [b.size[0] / 2.0, b.size[1] / 2.0],
                }
            })
            .collect();
        Ok(Self {
            width: world.room.width,
            length: world.room.length,
            obstacles,
        })
    }

    /// Distance from (x, y) to the nearest wall or obstacle, metres; zero or
    /// less outside the room or inside a box.
    pub fn clearance(&self, x: f64, y: f64) -> f64 {
        self.nearest(x, y).0
    }

    /// The nearest wall or obstacle to (x, y): its distance and its name
    /// ("south wall", a box's name).
    pub fn nearest(&self, x: f64, y: f64) -> (f64, &str) {
        let walls = [
            (y, "south wall"),
            (self.width - x, "east wall"),
            (self.length - y, "north wall"),
            (x, "west wall"),
        ];
        walls
            .into_iter()
            .chain(
                self.obstacles
                    .iter()
                    .map(|o| (o.distance(x, y), o.name.as_str())),
            )
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .unwrap_or((f64::INFINITY, "nothing"))
    }

    /// How far the ray from (x, y) at `angle` (radians, counter-clockwise
    /// from +x) runs before it meets a wall or an obstacle, metres: zero
    /// from outside the room or inside a box.
    pub fn ray(&self, x: f64, y: f64, angle: f64) -> f64 {
        if !(0.0..=self.width).contains(&x) || !(0.0..=self.length).contains(&y) {
            return 0.0;
        }
        let (dy, dx) = angle.sin_cos();
        // From inside the room the ray leaves through the wall it heads for.
        let wall = |o: f64, d: f64, size: f64| {
            if d > 1e-12 {
                (size - o) / d
            } else if d < -1e-12 {
                -o / d
            } else {
                f64::INFINITY
            }
        };
        let walls = wall(x, dx, self.width).min(wall(y, dy, self.length));
        self.obstacles
            .iter()
            .filter_map(|o| o.ray(x, y, dx, dy))
            .fold(walls, f64::min)
    }

    /// Where a disc of `radius` metres fits on this floor, sampled on a
    /// square grid of `cell` metres (coarser where the room would need more
    /// than [`FreeSpace::MAX_CELLS`] cells), split into the regions the disc
    /// can move between without touching a wall or an obstacle.
    pub fn free_space(&self, radius: f64, cell: f64) -> Result<FreeSpace, SimRobotError> {
        if !(radius.is_finite() && radius >= 0.0 && cell.is_finite() && cell > 0.0) {
            return Err(SimRobotError::Config(format!(
                "free space of a disc of radius {radius} m on cells of {cell} m: the radius must be at least 0 and the cell positive"
            )));
        }
        let area = self.width * self.length;
        let cell = cell.max((area / FreeSpace::MAX_CELLS as f64).sqrt());
        let nx = ((self.width / cell).ceil() as usize).max(1);
        let ny = ((self.length / cell).ceil() as usize).max(1);
        let centre = |k: usize| (k as f64 + 0.5) * cell;
        let mut region: Vec<u32> = (0..nx * ny)
            .map(|k| {
                let fits = self.clearance(centre(k % nx), centre(k / nx)) >= radius;
                if fits {
                    UNLABELLED
                } else {
                    BLOCKED
                }
            })
            .collect();
        // Flood fill, four neighbours: the disc slides between adjacent
        // cells where it fits at both.
        let mut next = 0u32;
        let mut stack = Vec::new();
        for seed in 0..region.len() {
            if region[seed] != UNLABELLED {
                continue;
            }
            region[seed] = next;
            stack.push(seed);
            while let Some(k) = stack.pop() {
                let (i, j) = (k % nx, k / nx);
                let around = [
                    (i > 0).then(|| k - 1),
                    (i + 1 < nx).then(|| k + 1),
                    (j > 0).then(|| k - nx),
                    (j + 1 < ny).then(|| k + nx),
                ];
                for n in around.into_iter().flatten() {
                    if region[n] == UNLABELLED {
                        region[n] = next;
                        stack.push(n);
                    }
                }
            }
            next += 1;
        }
        Ok(FreeSpace {
            cell,
            nx,
            ny,
            region,
        })
    }
}

/// A cell where the disc does not fit.
const BLOCKED: u32 = u32::MAX;
/// A cell where it fits, not yet given its region.
const UNLABELLED: u32 = u32::MAX - 1;

/// Where a disc fits on a floor ([`Floorplan::free_space`]): a grid of
/// cells, each in a region of the cells the disc can slide between, or
/// blocked.
#[derive(Debug, Clone)]
pub struct FreeSpace {
    cell: f64,
    nx: usize,
    ny: usize,
    region: Vec<u32>,
}

impl FreeSpace {
    /// The most cells a free space is sampled on: a larger room gets
    /// coarser cells.
    pub const MAX_CELLS: usize = 4_000_000;

    /// The side of a cell, metres.
    pub fn cell(&self) -> f64 {
        self.cell
    }

    /// The region of the free cell nearest (x, y), among the cells whose
    /// centres lie within `reach` metres of it (and the cell under it);
    /// `None` where the disc fits at none of them.
    pub fn region_near(&self, x: f64, y: f64, reach: f64) -> Option<u32> {
        if !(x.is_finite() && y.is_finite()) {
            return None;
        }
        let reach = if reach.is_finite() {
            reach.max(0.0)
        } else {
            0.0
        };
        let index = |v: f64, n: usize| ((v / self.cell).floor().max(0.0) as usize).min(n - 1);
        let span = (reach / self.cell).ceil() as usize + 1;
        let (ci, cj) = (index(x, self.nx), index(y, self.ny));
        let mut best: Option<(f64, u32)> = None;
        for j in cj.saturating_sub(span)..(cj + span + 1).min(self.ny) {
            for i in ci.saturating_sub(span)..(ci + span + 1).min(self.nx) {
                let r = self.region[j * self.nx + i];
                if r == BLOCKED {
                    continue;
                }
                let d = ((i as f64 + 0.5) * self.cell - x).hypot((j as f64 + 0.5) * self.cell - y);
                let under = i == ci && j == cj;
                if (under || d <= reach) && best.is_none_or(|(b, _)| d < b) {
                    best = Some((d, r));
                }
            }
        }
        best.map(|(_, r)| r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cataglyph_render::presets;
    use cataglyph_render::world::{Block, Surface};

    #[test]
    fn clearance_of_the_robot_lab() {
        let world = presets::load("robot-lab").unwrap();
        let plan = Floorplan::from_world(&world, 1.2).unwrap();
        // 0.3 m from the west wall, far from every desk.
        assert!((plan.clearance(0.3, 10.6) - 0.3).abs() < 1e-12);
        // desk 1: centre (1.0, 1.5), 1.4 x 0.8; 0.5 m beyond its +x side
        assert!((plan.clearance(2.2, 1.5) - 0.5).abs() < 1e-12);
        assert_eq!(plan.nearest(2.2, 1.5).1, "desk 1");
        // inside the desk, and outside the room
        assert!(plan.clearance(1.0, 1.5) < 0.0);
        assert!(plan.clearance(-0.1, 5.0) < 0.0);
        // the column (7.8, 5.6), 0.4 x 0.4: a corner 0.3, 0.4 away
        let d = plan.clearance(7.8 + 0.2 + 0.3, 5.6 + 0.2 + 0.4);
        assert!((d - 0.5).abs() < 1e-12, "{d}");
    }

    #[test]
    fn rays_meet_the_walls_and_the_boxes() {
        let world = presets::load("robot-lab").unwrap();
        let plan = Floorplan::from_world(&world, 1.2).unwrap();
        // West from 0.3 m off the west wall; north to the north wall.
        assert!((plan.ray(0.3, 10.6, std::f64::consts::PI) - 0.3).abs() < 1e-12);
        let north = plan.ray(0.3, 10.6, std::f64::consts::FRAC_PI_2);
        assert!((north - (world.room.length - 10.6)).abs() < 1e-12);
        // East from 0.5 m beyond desk 1's +x side, looking back west at it.
        assert!((plan.ray(2.2, 1.5, std::f64::consts::PI) - 0.5).abs() < 1e-12);
        // Inside a desk, or outside the room: nothing to run.
        assert_eq!(plan.ray(1.0, 1.5, 0.0), 0.0);
        assert_eq!(plan.ray(-0.1, 5.0, 0.0), 0.0);
        // A ray's length never exceeds what the clearance allows at its end.
        for k in 0..72 {
            let a = (k as f64 * 5.0).to_radians();
            let r = plan.ray(5.0, 3.0, a);
            let (x, y) = (5.0 + r * a.cos(), 3.0 + r * a.sin());
            assert!(plan.clearance(x, y).abs() < 1e-9, "{k}: {r}");
            // and everything before its end is free
            let h = r * 0.5;
            assert!(plan.clearance(5.0 + h * a.cos(), 3.0 + h * a.sin()) > 0.0);
        }
    }

    #[test]
    fn rotated_and_overhead_boxes() {
        let mut world = presets::load("square-room").unwrap();
        let grey = Surface::Color { color: 0.5 };
        let mut b = Block {
            name: "diamond".into(),
            center: [2.0, 1.7],
            size: [1.0, 1.0, 1.0],
            z: 0.0,
            yaw_deg: 45.0,
            sides: grey.clone(),
            top: grey,
            faces: Default::default(),
        };
        world.boxes = vec![b.clone()];
        let plan = Floorplan::from_world(&world, 1.0).unwrap();
        // the corner of the diamond points along +x at 0.5 * sqrt(2)
        let corner = 2.0 + 0.5 * 2f64.sqrt();
        assert!((plan.clearance(corner + 0.1, 1.7) - 0.1).abs() < 1e-9);
        // raised above the robot: no longer an obstacle
        b.z = 1.5;
        world.boxes = vec![b];
        let plan = Floorplan::from_world(&world, 1.0).unwrap();
        assert!(plan.clearance(2.0, 1.7) > 1.0);
        assert!(Floorplan::from_world(&world, f64::NAN).is_err());
    }

    /// Two boxes across the square room with a gap between them: a disc
    /// passes the gap only when it is narrower than the gap, and the cells
    /// on either side are one region or two accordingly.
    #[test]
    fn free_space_splits_where_a_gap_is_narrower_than_the_disc() {
        let mut world = presets::load("square-room").unwrap();
        let (w, l) = (world.room.width, world.room.length);
        let grey = Surface::Color { color: 0.5 };
        let wall = |name: &str, y0: f64, y1: f64| Block {
            name: name.into(),
            center: [w / 2.0, (y0 + y1) / 2.0],
            size: [0.2, y1 - y0, 1.0],
            z: 0.0,
            yaw_deg: 0.0,
            sides: grey.clone(),
            top: grey.clone(),
            faces: Default::default(),
        };
        // A 0.5 m gap in a partition across the room.
        let gap = (l / 2.0 - 0.25, l / 2.0 + 0.25);
        world.boxes = vec![wall("below", 0.0, gap.0), wall("above", gap.1, l)];
        let plan = Floorplan::from_world(&world, 1.0).unwrap();
        let (west, east) = ((w / 4.0, l / 2.0), (3.0 * w / 4.0, l / 2.0));
        for (radius, apart) in [(0.2, false), (0.3, true)] {
            let free = plan.free_space(radius, 0.02).unwrap();
            let a = free.region_near(west.0, west.1, 0.0).unwrap();
            let b = free.region_near(east.0, east.1, 0.0).unwrap();
            assert_eq!(a != b, apart, "radius {radius}");
        }
        // Inside a box the disc does not fit; within reach of free cells it
        // does, and the nearest decides.
        let free = plan.free_space(0.2, 0.02).unwrap();
        assert_eq!(free.region_near(w / 2.0, 0.5, 0.0), None);
        assert_eq!(
            free.region_near(w / 2.0 - 0.05, 0.5, 0.3),
            free.region_near(west.0, 0.5, 0.0)
        );
        assert_eq!(free.region_near(w / 2.0 - 0.05, 0.5, 0.2), None);
        assert_eq!(free.region_near(f64::NAN, 1.0, 1.0), None);
        // Bad settings are errors; a huge cell count is coarsened.
        assert!(plan.free_space(-0.1, 0.02).is_err());
        assert!(plan.free_space(0.2, 0.0).is_err());
        assert!(plan.free_space(0.2, f64::NAN).is_err());
        let coarse = plan.free_space(0.2, 1e-6).unwrap();
        assert!(coarse.cell() >= (w * l / FreeSpace::MAX_CELLS as f64).sqrt());
    }
}

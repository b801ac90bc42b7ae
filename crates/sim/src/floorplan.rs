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
}

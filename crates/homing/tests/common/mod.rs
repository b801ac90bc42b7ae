//! The point world of the homing tests: landmarks on the walls of a square
//! room.

use nalgebra::Vector2;

/// The room's side, metres.
pub const SIDE: f64 = 10.0;

/// A point on the walls, `t` in [0, 4) going round the room.
pub fn on_wall(t: f64) -> Vector2<f64> {
    let (side, f) = (t.floor(), (t - t.floor()) * SIDE);
    match side as u8 {
        0 => Vector2::new(f, 0.0),
        1 => Vector2::new(SIDE, f),
        2 => Vector2::new(SIDE - f, SIDE),
        _ => Vector2::new(0.0, SIDE - f),
    }
}

//! The worlds shipped with Cataglyph, modelled on the rooms of the paper, and
//! lighting variants of `vardy-lab` like the sets of Vardy's database.
//!
//! | name | room | like |
//! |---|---|---|
//! | `square-room` | 4.0 x 3.4 m | the paper's square room |
//! | `robot-lab` | 10.5 x 11.2 m, desks along one half | the paper's robotics laboratory |
//! | `corridor` | 2.2 x 22.5 m | the paper's corridor |
//! | `vardy-lab` | 5.4 x 7.2 m, room for a 10 x 17 grid at 0.3 m | Vardy's lab set `original` |
//! | `vardy-lab-dim` | the same, light at 55 % | Vardy's dimmed sets |
//! | `vardy-lab-bright` | the same, light at 140 % | brighter days |
//! | `vardy-lab-side` | the same, most light from the east | `doorlit` / `winlit` |
//! | `vardy-lab-object` | the same with a cabinet added | `arboreal` / `screen` (an added object) |
//!
//! Their textures are the photographs bundled with the crate (`textures/`, see
//! [`super::bundled`]).

use super::world::{Block, Lighting, Surface, World, WorldError};

/// The names of the presets.
pub const NAMES: &[&str] = &[
    "square-room",
    "robot-lab",
    "corridor",
    "vardy-lab",
    "vardy-lab-dim",
    "vardy-lab-bright",
    "vardy-lab-side",
    "vardy-lab-object",
];

/// Where the `vardy-lab` grid starts so that 10 x 17 places at 0.3 m sit clear
/// of its furniture: x from 1.35 to 4.05 m, y from 1.2 to 6.0 m.
pub const VARDY_GRID_ORIGIN: [f64; 2] = [1.35, 1.2];

/// A preset by name.
pub fn load(name: &str) -> Result<World, WorldError> {
    let json = |text: &str| World::from_json(text, name);
    let vardy = || json(include_str!("../worlds/vardy-lab.json"));
    let variant = |suffix: &str, change: &dyn Fn(&mut World)| -> Result<World, WorldError> {
        let mut w = vardy()?;
        w.name = format!("vardy-lab-{suffix}");
        change(&mut w);
        Ok(w)
    };
    match name {
        "square-room" => json(include_str!("../worlds/square-room.json")),
        "robot-lab" => json(include_str!("../worlds/robot-lab.json")),
        "corridor" => json(include_str!("../worlds/corridor.json")),
        "vardy-lab" => vardy(),
        "vardy-lab-dim" => variant("dim", &|w| w.lighting.brightness = 0.55),
        "vardy-lab-bright" => variant("bright", &|w| w.lighting.brightness = 1.4),
        "vardy-lab-side" => variant("side", &|w| {
            w.lighting = Lighting {
                brightness: 0.9,
                directional: 0.7,
                azimuth_deg: 0.0,
                elevation_deg: 15.0,
            }
        }),
        "vardy-lab-object" => variant("object", &|w| {
            w.boxes.push(Block {
                name: "added cabinet".into(),
                center: [0.6, 6.4],
                size: [0.8, 0.6, 1.7],
                z: 0.0,
                yaw_deg: 20.0,
                sides: Surface::Texture {
                    texture: "rocket.jpg".into(),
                    scale: 1.2,
                    offset: None,
                },
                top: Surface::Color { color: 0.3 },
                faces: Default::default(),
            })
        }),
        other => Err(WorldError::Unknown {
            name: other.to_string(),
            presets: NAMES,
        }),
    }
}

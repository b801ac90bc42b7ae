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
//! | `plain-room` | 6.0 x 5.0 m, plain walls and floor, one poster, a low crate | a room with little to see |
//! | `tiled-hall` | 8.0 x 4.0 m, walls and floor of one texture repeated every 0.4 to 0.6 m, three equal shelves | windows, tiles, shelves |
//! | `box-yard` | 6.0 x 6.0 m, four blocks between the places of a 1 m grid, 0.3 to 0.6 m from them | places next to boxes |
//! | `office` | 7.0 x 5.5 m, twelve pieces of furniture from a 0.3 m crate to a 1.9 m shelf | a cluttered office |
//! | `<name>-changed` (each of the four) | boxes moved, a box dropped on a leg, (`plain-room`) a door closed, the light changed | the world after the map was made |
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
    "plain-room",
    "plain-room-changed",
    "tiled-hall",
    "tiled-hall-changed",
    "box-yard",
    "box-yard-changed",
    "office",
    "office-changed",
];

/// Where the `vardy-lab` grid starts so that 10 x 17 places at 0.3 m sit clear
/// of its furniture: x from 1.35 to 4.05 m, y from 1.2 to 6.0 m.
pub const VARDY_GRID_ORIGIN: [f64; 2] = [1.35, 1.2];

/// The `-changed` variant of `base`, the world after its map was made: the
/// boxes named in `moves` moved to new centres, a box dropped at `dropped`
/// (on a leg of the world's grid), then `more` (the light, a door).
fn changed(
    mut base: World,
    moves: &[(&str, [f64; 2])],
    dropped: [f64; 2],
    more: &dyn Fn(&mut World),
) -> Result<World, WorldError> {
    base.name = format!("{}-changed", base.name);
    for (name, centre) in moves {
        let b = base
            .boxes
            .iter_mut()
            .find(|b| b.name == *name)
            .unwrap_or_else(|| panic!("the preset has a box '{name}'"));
        b.center = *centre;
    }
    base.boxes.push(Block {
        name: "dropped box".into(),
        center: dropped,
        size: [0.4, 0.4, 0.45],
        z: 0.0,
        yaw_deg: 10.0,
        sides: Surface::Texture {
            texture: "box.png".into(),
            scale: 0.5,
            offset: None,
        },
        top: Surface::Color { color: 0.55 },
        faces: Default::default(),
    });
    more(&mut base);
    base.validate()?;
    Ok(base)
}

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
        "plain-room" => json(include_str!("../worlds/plain-room.json")),
        "tiled-hall" => json(include_str!("../worlds/tiled-hall.json")),
        "box-yard" => json(include_str!("../worlds/box-yard.json")),
        "office" => json(include_str!("../worlds/office.json")),
        "plain-room-changed" => changed(
            json(include_str!("../worlds/plain-room.json"))?,
            &[("crate", [2.5, 2.5])],
            [3.5, 1.0],
            &|w| {
                // The open doorway is closed.
                if let Some(d) = w.boxes.iter_mut().find(|b| b.name == "doorway") {
                    d.sides = Surface::Color { color: 0.55 };
                }
                w.lighting.brightness = 0.8;
            },
        ),
        "tiled-hall-changed" => changed(
            json(include_str!("../worlds/tiled-hall.json"))?,
            &[("bench", [2.5, 3.7])],
            [4.5, 2.0],
            &|w| w.lighting.brightness = 0.8,
        ),
        "box-yard-changed" => changed(
            json(include_str!("../worlds/box-yard.json"))?,
            &[("block d", [4.5, 3.5])],
            [3.0, 1.5],
            &|w| {
                w.lighting.directional = 0.6;
                w.lighting.azimuth_deg = 270.0;
            },
        ),
        "office-changed" => changed(
            json(include_str!("../worlds/office.json"))?,
            &[("chair 1", [1.6, 1.3]), ("bin", [2.6, 1.2])],
            [4.0, 2.5],
            &|w| w.lighting.brightness = 0.7,
        ),
        other => Err(WorldError::Unknown {
            name: other.to_string(),
            presets: NAMES,
        }),
    }
}

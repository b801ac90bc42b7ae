//! The world description: a room, its surfaces, the boxes inside, the light.
//! Read from JSON; lengths in metres, angles in degrees (a file people write).

use serde::{Deserialize, Serialize};

/// How a surface looks: a tiled photograph, or a flat grey.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged, deny_unknown_fields)]
pub enum Surface {
    /// An image file tiled over the surface.
    Texture {
        /// Image file: relative to the world file's folder, or to the data
        /// folder's `textures/`.
        texture: String,
        /// Width of one tile on the surface, metres (its height follows the
        /// image's aspect).
        scale: f64,
        /// Where the first tile starts, metres along (u, v); drawn from the world's
        /// seed when absent, so that two walls with one texture differ.
        #[serde(default)]
        offset: Option<[f64; 2]>,
    },
    /// A uniform grey, 0 (black) to 1 (white).
    Color {
        /// Grey level.
        color: f64,
    },
}

/// The size of the room: x from 0 to `width`, y from 0 to `length`, z from 0 to `height`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoomSize {
    /// Extent along x, metres.
    pub width: f64,
    /// Extent along y, metres.
    pub length: f64,
    /// Floor to ceiling, metres.
    pub height: f64,
}

/// The four walls (south: y = 0, east: x = width, north: y = length, west: x = 0).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Walls {
    /// The wall along y = 0.
    pub south: Surface,
    /// The wall along x = width.
    pub east: Surface,
    /// The wall along y = length.
    pub north: Surface,
    /// The wall along x = 0.
    pub west: Surface,
}

/// Per-face surfaces of a box, in its own frame (front is +x before the yaw);
/// each falls back to the box's `sides` (vertical faces) or `top`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct BoxFaces {
    /// The +x face.
    #[serde(default)]
    pub front: Option<Surface>,
    /// The -x face.
    #[serde(default)]
    pub back: Option<Surface>,
    /// The +y face.
    #[serde(default)]
    pub left: Option<Surface>,
    /// The -y face.
    #[serde(default)]
    pub right: Option<Surface>,
    /// The underside.
    #[serde(default)]
    pub bottom: Option<Surface>,
}

/// A box standing in the room: a desk, a cabinet, a column.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Block {
    /// A name for messages.
    pub name: String,
    /// Centre of the footprint (x, y), metres.
    pub center: [f64; 2],
    /// Size along its own x, y and z, metres.
    pub size: [f64; 3],
    /// Height of its underside above the floor, metres.
    #[serde(default)]
    pub z: f64,
    /// Rotation about the vertical, degrees counter-clockwise.
    #[serde(default)]
    pub yaw_deg: f64,
    /// The four vertical faces.
    pub sides: Surface,
    /// The top face.
    pub top: Surface,
    /// Per-face overrides.
    #[serde(default)]
    pub faces: BoxFaces,
}

/// The light: every surface's grey is multiplied by
/// `brightness * ((1 - directional) + directional * max(0, n . l))`,
/// n the surface normal, l the direction towards the light.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Lighting {
    /// Global factor (1 as photographed).
    pub brightness: f64,
    /// Share of the light that comes from one direction, 0..1.
    pub directional: f64,
    /// Azimuth of the light, degrees counter-clockwise from x.
    pub azimuth_deg: f64,
    /// Elevation of the light, degrees.
    pub elevation_deg: f64,
}

impl Default for Lighting {
    fn default() -> Self {
        Self {
            brightness: 1.0,
            directional: 0.25,
            azimuth_deg: 30.0,
            elevation_deg: 50.0,
        }
    }
}

/// A world to render.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct World {
    /// Its name.
    pub name: String,
    /// The room.
    pub room: RoomSize,
    /// The four walls.
    pub walls: Walls,
    /// The floor.
    pub floor: Surface,
    /// The ceiling.
    pub ceiling: Surface,
    /// Boxes inside the room.
    #[serde(default)]
    pub boxes: Vec<Block>,
    /// The light.
    #[serde(default)]
    pub lighting: Lighting,
    /// Seed of the texture offsets that are not given.
    #[serde(default)]
    pub seed: u64,
}

/// A world description that cannot be rendered.
#[derive(Debug, thiserror::Error)]
pub enum WorldError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// The JSON does not describe a world.
    #[error("{path}: not a world description: {message}")]
    Json {
        /// The file.
        path: String,
        /// What is wrong.
        message: String,
    },
    /// A number is out of range.
    #[error("world '{world}': {message}")]
    Invalid {
        /// The world's name.
        world: String,
        /// What is wrong.
        message: String,
    },
    /// A texture file is missing or unreadable.
    #[error("world '{world}': texture '{texture}': {message}")]
    Texture {
        /// The world's name.
        world: String,
        /// The texture as named in the world.
        texture: String,
        /// What is wrong (the folders searched, or the decoder's error).
        message: String,
    },
    /// No preset of that name.
    #[error("unknown world '{name}': not a preset ({presets}) and not a file", presets = presets.join(", "))]
    Unknown {
        /// The name asked for.
        name: String,
        /// The presets there are.
        presets: &'static [&'static str],
    },
}

impl World {
    /// Parses a world from JSON text; `origin` names it in errors.
    pub fn from_json(text: &str, origin: &str) -> Result<Self, WorldError> {
        let w: World = serde_json::from_str(text).map_err(|e| WorldError::Json {
            path: origin.to_string(),
            message: e.to_string(),
        })?;
        w.validate()?;
        Ok(w)
    }

    /// Checks sizes, fractions and surfaces.
    pub fn validate(&self) -> Result<(), WorldError> {
        let bad = |message: String| {
            Err(WorldError::Invalid {
                world: self.name.clone(),
                message,
            })
        };
        let RoomSize {
            width,
            length,
            height,
        } = self.room;
        if ![width, length, height]
            .iter()
            .all(|v| v.is_finite() && *v > 0.0)
        {
            return bad(format!(
                "room size {width} x {length} x {height} must be positive"
            ));
        }
        let l = &self.lighting;
        if !(l.brightness.is_finite() && l.brightness >= 0.0) {
            return bad(format!("brightness {} must be zero or more", l.brightness));
        }
        if !(0.0..=1.0).contains(&l.directional) {
            return bad(format!(
                "directional light share {} must be within 0..1",
                l.directional
            ));
        }
        if !(l.azimuth_deg.is_finite() && l.elevation_deg.is_finite()) {
            return bad("light direction is not a number".into());
        }
        for s in self.surfaces() {
            match s {
                Surface::Texture { scale, offset, .. } => {
                    if !(scale.is_finite() && *scale > 0.0) {
                        return bad(format!("texture scale {scale} must be positive"));
                    }
                    if offset.is_some_and(|o| !o.iter().all(|v| v.is_finite())) {
                        return bad("texture offset is not a number".into());
                    }
                }
                Surface::Color { color } => {
                    if !(0.0..=1.0).contains(color) {
                        return bad(format!("grey level {color} must be within 0..1"));
                    }
                }
            }
        }
        for b in &self.boxes {
            let ok = b.size.iter().all(|v| v.is_finite() && *v > 0.0)
                && b.center.iter().all(|v| v.is_finite())
                && b.z.is_finite()
                && b.z >= 0.0
                && b.yaw_deg.is_finite();
            if !ok {
                return bad(format!(
                    "box '{}': size must be positive, position and yaw numbers",
                    b.name
                ));
            }
        }
        Ok(())
    }

    /// Every surface of the world, in a fixed order.
    pub fn surfaces(&self) -> impl Iterator<Item = &Surface> {
        let w = &self.walls;
        [
            &w.south,
            &w.east,
            &w.north,
            &w.west,
            &self.floor,
            &self.ceiling,
        ]
        .into_iter()
        .chain(self.boxes.iter().flat_map(|b| {
            [&b.sides, &b.top].into_iter().chain(
                [
                    &b.faces.front,
                    &b.faces.back,
                    &b.faces.left,
                    &b.faces.right,
                    &b.faces.bottom,
                ]
                .into_iter()
                .flatten(),
            )
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str = r#"{
        "name": "t", "room": {"width": 3, "length": 2, "height": 2.5},
        "walls": {"south": {"color": 0.2}, "east": {"color": 0.4}, "north": {"color": 0.6}, "west": {"texture": "brick.png", "scale": 1.0}},
        "floor": {"color": 0.1}, "ceiling": {"color": 0.9},
        "boxes": [{"name": "desk", "center": [1, 1], "size": [1, 0.5, 0.7], "sides": {"color": 0.3}, "top": {"color": 0.5}}]
    }"#;

    #[test]
    fn parses_and_defaults() {
        let w = World::from_json(MINIMAL, "min.json").unwrap();
        assert_eq!(w.lighting, Lighting::default());
        assert_eq!(w.boxes[0].z, 0.0);
        assert_eq!(w.surfaces().count(), 8);
    }

    #[test]
    fn errors_name_the_problem() {
        let cases = [
            (
                MINIMAL.replace("\"width\": 3", "\"width\": -3"),
                "room size",
            ),
            (
                MINIMAL.replace("\"color\": 0.2", "\"color\": 2"),
                "grey level",
            ),
            (MINIMAL.replace("\"scale\": 1.0", "\"scale\": 0"), "scale"),
            (
                MINIMAL.replace("\"size\": [1, 0.5, 0.7]", "\"size\": [1, 0, 0.7]"),
                "desk",
            ),
            (MINIMAL.replace("\"floor\"", "\"flor\""), "not a world"),
            ("{".to_string(), "not a world"),
        ];
        for (text, word) in cases {
            let e = World::from_json(&text, "w.json").unwrap_err().to_string();
            assert!(e.contains(word), "{e} should mention {word}");
        }
    }
}

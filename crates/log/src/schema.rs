//! Foxglove's well-known message types, as serde types with their JSON
//! schemas (the `jsonschema` schema encoding, messages `json`-encoded; bytes
//! are base64 strings, times `{sec, nsec}`).

use serde::Serialize;

/// A message schema: its name (Foxglove's panels choose by it) and its JSON
/// schema.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Schema {
    /// E.g. `foxglove.PoseInFrame`.
    pub name: &'static str,
    /// The JSON schema, as text.
    pub json: &'static str,
}

impl Schema {
    /// The schema encoding of every schema here: `jsonschema`.
    pub const ENCODING: &'static str = "jsonschema";
}

/// The JSON schema fragment of a `{sec, nsec}` time.
macro_rules! time {
    () => {
        r#"{"type":"object","title":"time","properties":{"sec":{"type":"integer","minimum":0},"nsec":{"type":"integer","minimum":0,"maximum":999999999}}}"#
    };
}
macro_rules! vector3 {
    () => {
        r#"{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}}"#
    };
}
macro_rules! quaternion {
    () => {
        r#"{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"},"w":{"type":"number"}}}"#
    };
}
macro_rules! pose {
    () => {
        concat!(
            r#"{"type":"object","properties":{"position":"#,
            vector3!(),
            r#","orientation":"#,
            quaternion!(),
            "}}"
        )
    };
}
macro_rules! color {
    () => {
        r#"{"type":"object","properties":{"r":{"type":"number"},"g":{"type":"number"},"b":{"type":"number"},"a":{"type":"number"}}}"#
    };
}
macro_rules! point2 {
    () => {
        r#"{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"}}}"#
    };
}

/// `foxglove.CompressedImage`: an image in PNG or JPEG.
pub const COMPRESSED_IMAGE: Schema = Schema {
    name: "foxglove.CompressedImage",
    json: concat!(
        r#"{"title":"foxglove.CompressedImage","type":"object","properties":{"timestamp":"#,
        time!(),
        r#","frame_id":{"type":"string"},"data":{"type":"string","contentEncoding":"base64"},"format":{"type":"string"}}}"#
    ),
};

/// `foxglove.ImageAnnotations`: points, circles and texts on an image.
pub const IMAGE_ANNOTATIONS: Schema = Schema {
    name: "foxglove.ImageAnnotations",
    json: concat!(
        r#"{"title":"foxglove.ImageAnnotations","type":"object","properties":{"circles":{"type":"array","items":{"type":"object","properties":{"timestamp":"#,
        time!(),
        r#","position":"#,
        point2!(),
        r#","diameter":{"type":"number"},"thickness":{"type":"number"},"fill_color":"#,
        color!(),
        r#","outline_color":"#,
        color!(),
        r#"}}},"points":{"type":"array","items":{"type":"object","properties":{"timestamp":"#,
        time!(),
        r#","type":{"type":"integer","oneOf":[{"const":0,"title":"UNKNOWN"},{"const":1,"title":"POINTS"},{"const":2,"title":"LINE_LOOP"},{"const":3,"title":"LINE_STRIP"},{"const":4,"title":"LINE_LIST"}]},"points":{"type":"array","items":"#,
        point2!(),
        r#"},"outline_color":"#,
        color!(),
        r#","outline_colors":{"type":"array","items":"#,
        color!(),
        r#"},"fill_color":"#,
        color!(),
        r#","thickness":{"type":"number"}}}},"texts":{"type":"array","items":{"type":"object","properties":{"timestamp":"#,
        time!(),
        r#","position":"#,
        point2!(),
        r#","text":{"type":"string"},"font_size":{"type":"number"},"text_color":"#,
        color!(),
        r#","background_color":"#,
        color!(),
        r#"}}}}}"#
    ),
};

/// `foxglove.FrameTransform`: where a child frame is in its parent.
pub const FRAME_TRANSFORM: Schema = Schema {
    name: "foxglove.FrameTransform",
    json: concat!(
        r#"{"title":"foxglove.FrameTransform","type":"object","properties":{"timestamp":"#,
        time!(),
        r#","parent_frame_id":{"type":"string"},"child_frame_id":{"type":"string"},"translation":"#,
        vector3!(),
        r#","rotation":"#,
        quaternion!(),
        "}}"
    ),
};

/// `foxglove.PoseInFrame`: a pose in a named frame.
pub const POSE_IN_FRAME: Schema = Schema {
    name: "foxglove.PoseInFrame",
    json: concat!(
        r#"{"title":"foxglove.PoseInFrame","type":"object","properties":{"timestamp":"#,
        time!(),
        r#","frame_id":{"type":"string"},"pose":"#,
        pose!(),
        "}}"
    ),
};

/// `foxglove.SceneUpdate`: entities of the 3D panel (arrows, spheres, lines,
/// texts) added, replaced or deleted.
pub const SCENE_UPDATE: Schema = Schema {
    name: "foxglove.SceneUpdate",
    json: concat!(
        r#"{"title":"foxglove.SceneUpdate","type":"object","properties":{"deletions":{"type":"array","items":{"type":"object","properties":{"timestamp":"#,
        time!(),
        r#","type":{"type":"integer","oneOf":[{"const":0,"title":"MATCHING_ID"},{"const":1,"title":"ALL"}]},"id":{"type":"string"}}}},"entities":{"type":"array","items":{"type":"object","properties":{"timestamp":"#,
        time!(),
        r#","frame_id":{"type":"string"},"id":{"type":"string"},"lifetime":"#,
        time!(),
        r#","frame_locked":{"type":"boolean"},"metadata":{"type":"array","items":{"type":"object","properties":{"key":{"type":"string"},"value":{"type":"string"}}}},"arrows":{"type":"array","items":{"type":"object","properties":{"pose":"#,
        pose!(),
        r#","shaft_length":{"type":"number"},"shaft_diameter":{"type":"number"},"head_length":{"type":"number"},"head_diameter":{"type":"number"},"color":"#,
        color!(),
        r#"}}},"cubes":{"type":"array"},"spheres":{"type":"array","items":{"type":"object","properties":{"pose":"#,
        pose!(),
        r#","size":"#,
        vector3!(),
        r#","color":"#,
        color!(),
        r#"}}},"cylinders":{"type":"array"},"lines":{"type":"array","items":{"type":"object","properties":{"type":{"type":"integer","oneOf":[{"const":0,"title":"LINE_STRIP"},{"const":1,"title":"LINE_LOOP"},{"const":2,"title":"LINE_LIST"}]},"pose":"#,
        pose!(),
        r#","thickness":{"type":"number"},"scale_invariant":{"type":"boolean"},"points":{"type":"array","items":"#,
        vector3!(),
        r#"},"color":"#,
        color!(),
        r#","colors":{"type":"array","items":"#,
        color!(),
        r#"},"indices":{"type":"array","items":{"type":"integer"}}}}},"triangles":{"type":"array"},"texts":{"type":"array","items":{"type":"object","properties":{"pose":"#,
        pose!(),
        r#","billboard":{"type":"boolean"},"font_size":{"type":"number"},"scale_invariant":{"type":"boolean"},"color":"#,
        color!(),
        r#","text":{"type":"string"}}}},"models":{"type":"array"}}}}}}"#
    ),
};

/// `foxglove.Log`: a line of text with a level.
pub const LOG: Schema = Schema {
    name: "foxglove.Log",
    json: concat!(
        r#"{"title":"foxglove.Log","type":"object","properties":{"timestamp":"#,
        time!(),
        r#","level":{"type":"integer","oneOf":[{"const":0,"title":"UNKNOWN"},{"const":1,"title":"DEBUG"},{"const":2,"title":"INFO"},{"const":3,"title":"WARNING"},{"const":4,"title":"ERROR"},{"const":5,"title":"FATAL"}]},"message":{"type":"string"},"name":{"type":"string"},"file":{"type":"string"},"line":{"type":"integer","minimum":0}}}"#
    ),
};

/// Every Foxglove schema here.
pub const FOXGLOVE: [Schema; 6] = [
    COMPRESSED_IMAGE,
    IMAGE_ANNOTATIONS,
    FRAME_TRANSFORM,
    POSE_IN_FRAME,
    SCENE_UPDATE,
    LOG,
];

/// A `{sec, nsec}` time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, serde::Deserialize)]
pub struct Timestamp {
    /// Whole seconds.
    pub sec: u32,
    /// Nanoseconds, below 10^9.
    pub nsec: u32,
}

impl Timestamp {
    /// The time `ns` nanoseconds after the epoch (saturating after 2106).
    pub fn from_nanos(ns: u64) -> Self {
        Self {
            sec: u32::try_from(ns / 1_000_000_000).unwrap_or(u32::MAX),
            nsec: (ns % 1_000_000_000) as u32,
        }
    }

    /// Nanoseconds since the epoch.
    pub fn nanos(self) -> u64 {
        u64::from(self.sec) * 1_000_000_000 + u64::from(self.nsec)
    }
}

/// A point or vector in 3D, metres.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, serde::Deserialize)]
pub struct Vector3 {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

/// A rotation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

impl Quaternion {
    /// A turn of `yaw` radians counter-clockwise about z.
    pub fn yaw(yaw: f64) -> Self {
        let (s, c) = (yaw / 2.0).sin_cos();
        Self {
            x: 0.0,
            y: 0.0,
            z: s,
            w: c,
        }
    }

    /// The turn about z of a rotation about z.
    pub fn to_yaw(self) -> f64 {
        2.0 * self.z.atan2(self.w)
    }
}

/// A position and orientation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct Pose {
    /// Position, metres.
    pub position: Vector3,
    /// Orientation.
    pub orientation: Quaternion,
}

impl Pose {
    /// The floor pose at `(x, y)` facing `yaw` radians counter-clockwise from x.
    pub fn planar(x: f64, y: f64, yaw: f64) -> Self {
        Self {
            position: Vector3 { x, y, z: 0.0 },
            orientation: Quaternion::yaw(yaw),
        }
    }
}

/// A colour, each part in `[0, 1]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct Color {
    /// Red.
    pub r: f64,
    /// Green.
    pub g: f64,
    /// Blue.
    pub b: f64,
    /// Opacity.
    pub a: f64,
}

impl Color {
    /// An opaque colour.
    pub const fn rgb(r: f64, g: f64, b: f64) -> Self {
        Self { r, g, b, a: 1.0 }
    }
}

/// A point on an image, pixels.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct Point2 {
    /// Column.
    pub x: f64,
    /// Row.
    pub y: f64,
}

/// `foxglove.CompressedImage`.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct CompressedImage {
    /// When it was taken.
    pub timestamp: Timestamp,
    /// The camera's frame.
    pub frame_id: String,
    /// The encoded image, base64 in JSON.
    #[serde(with = "base64_bytes")]
    pub data: Vec<u8>,
    /// `png` or `jpeg`.
    pub format: String,
}

/// `foxglove.ImageAnnotations`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, serde::Deserialize)]
pub struct ImageAnnotations {
    /// Circles.
    pub circles: Vec<CircleAnnotation>,
    /// Point sets.
    pub points: Vec<PointsAnnotation>,
    /// Texts.
    pub texts: Vec<TextAnnotation>,
}

/// A circle on an image.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct CircleAnnotation {
    /// The image's time.
    pub timestamp: Timestamp,
    /// Its centre.
    pub position: Point2,
    /// Diameter, pixels.
    pub diameter: f64,
    /// Outline thickness, pixels.
    pub thickness: f64,
    /// Fill.
    pub fill_color: Color,
    /// Outline.
    pub outline_color: Color,
}

/// `type` of a [`PointsAnnotation`]: separate points.
pub const POINTS: u8 = 1;

/// Points on an image.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct PointsAnnotation {
    /// The image's time.
    pub timestamp: Timestamp,
    /// How the points are drawn ([`POINTS`]).
    #[serde(rename = "type")]
    pub kind: u8,
    /// The points.
    pub points: Vec<Point2>,
    /// Their colour.
    pub outline_color: Color,
    /// A colour per point (empty: `outline_color` for all).
    pub outline_colors: Vec<Color>,
    /// Fill.
    pub fill_color: Color,
    /// Size, pixels.
    pub thickness: f64,
}

/// A text on an image.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct TextAnnotation {
    /// The image's time.
    pub timestamp: Timestamp,
    /// Its bottom-left corner.
    pub position: Point2,
    /// The text.
    pub text: String,
    /// Size, pixels.
    pub font_size: f64,
    /// Its colour.
    pub text_color: Color,
    /// Behind it.
    pub background_color: Color,
}

/// `foxglove.FrameTransform`.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct FrameTransform {
    /// When.
    pub timestamp: Timestamp,
    /// The parent frame.
    pub parent_frame_id: String,
    /// The child frame.
    pub child_frame_id: String,
    /// The child's origin in the parent.
    pub translation: Vector3,
    /// The child's orientation in the parent.
    pub rotation: Quaternion,
}

/// `foxglove.PoseInFrame`.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct PoseInFrame {
    /// When.
    pub timestamp: Timestamp,
    /// The frame.
    pub frame_id: String,
    /// The pose.
    pub pose: Pose,
}

/// `foxglove.SceneUpdate`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, serde::Deserialize)]
pub struct SceneUpdate {
    /// Entities removed.
    pub deletions: Vec<SceneEntityDeletion>,
    /// Entities added or replaced (by id).
    pub entities: Vec<SceneEntity>,
}

/// An entity removed from the scene.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct SceneEntityDeletion {
    /// When.
    pub timestamp: Timestamp,
    /// 0: the entity `id`; 1: all.
    #[serde(rename = "type")]
    pub kind: u8,
    /// The entity.
    pub id: String,
}

/// Nothing of a kind of primitive this project does not draw (cubes,
/// cylinders, triangles, models): an empty list.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, serde::Deserialize)]
pub struct NoPrimitives([(); 0]);

/// An entity of the 3D scene.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct SceneEntity {
    /// When.
    pub timestamp: Timestamp,
    /// Its frame.
    pub frame_id: String,
    /// Its id: a later entity of the same id replaces it.
    pub id: String,
    /// How long it shows (0: until replaced).
    pub lifetime: Timestamp,
    /// Whether it moves with its frame.
    pub frame_locked: bool,
    /// Key-value pairs.
    pub metadata: Vec<KeyValuePair>,
    /// Arrows.
    pub arrows: Vec<ArrowPrimitive>,
    /// None.
    pub cubes: NoPrimitives,
    /// Spheres.
    pub spheres: Vec<SpherePrimitive>,
    /// None.
    pub cylinders: NoPrimitives,
    /// Lines.
    pub lines: Vec<LinePrimitive>,
    /// None.
    pub triangles: NoPrimitives,
    /// Texts.
    pub texts: Vec<TextPrimitive>,
    /// None.
    pub models: NoPrimitives,
}

impl SceneEntity {
    /// An empty entity `id` in `frame_id` at `time`, shown until replaced.
    pub fn new(time: u64, frame_id: &str, id: &str) -> Self {
        Self {
            timestamp: Timestamp::from_nanos(time),
            frame_id: frame_id.into(),
            id: id.into(),
            lifetime: Timestamp::default(),
            frame_locked: false,
            metadata: Vec::new(),
            arrows: Vec::new(),
            cubes: NoPrimitives::default(),
            spheres: Vec::new(),
            cylinders: NoPrimitives::default(),
            lines: Vec::new(),
            triangles: NoPrimitives::default(),
            texts: Vec::new(),
            models: NoPrimitives::default(),
        }
    }
}

/// A key and a value.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, serde::Deserialize)]
pub struct KeyValuePair {
    /// Key.
    pub key: String,
    /// Value.
    pub value: String,
}

/// An arrow from its pose's origin along its x axis.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct ArrowPrimitive {
    /// Where it starts, pointing along x.
    pub pose: Pose,
    /// Shaft length, metres.
    pub shaft_length: f64,
    /// Shaft diameter, metres.
    pub shaft_diameter: f64,
    /// Head length, metres.
    pub head_length: f64,
    /// Head diameter, metres.
    pub head_diameter: f64,
    /// Colour.
    pub color: Color,
}

/// A sphere.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct SpherePrimitive {
    /// Its centre.
    pub pose: Pose,
    /// Its size along each axis, metres.
    pub size: Vector3,
    /// Colour.
    pub color: Color,
}

/// `type` of a [`LinePrimitive`]: a connected strip.
pub const LINE_STRIP: u8 = 0;
/// `type` of a [`LinePrimitive`]: pairs of points.
pub const LINE_LIST: u8 = 2;

/// A line through points.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct LinePrimitive {
    /// [`LINE_STRIP`] or [`LINE_LIST`].
    #[serde(rename = "type")]
    pub kind: u8,
    /// The frame of its points.
    pub pose: Pose,
    /// Thickness, metres (pixels when `scale_invariant`).
    pub thickness: f64,
    /// Whether `thickness` is pixels.
    pub scale_invariant: bool,
    /// The points.
    pub points: Vec<Vector3>,
    /// Colour.
    pub color: Color,
    /// A colour per point (empty: `color`).
    pub colors: Vec<Color>,
    /// The points' order (empty: as listed).
    pub indices: Vec<u32>,
}

/// A text in the scene.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct TextPrimitive {
    /// Where.
    pub pose: Pose,
    /// Whether it faces the camera.
    pub billboard: bool,
    /// Size.
    pub font_size: f64,
    /// Whether `font_size` is pixels.
    pub scale_invariant: bool,
    /// Colour.
    pub color: Color,
    /// The text.
    pub text: String,
}

/// Levels of a [`Log`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Level {
    /// Debug.
    Debug = 1,
    /// Information.
    Info = 2,
    /// Warning.
    Warning = 3,
    /// Error.
    Error = 4,
}

/// `foxglove.Log`.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct Log {
    /// When.
    pub timestamp: Timestamp,
    /// A [`Level`] as its number.
    pub level: u8,
    /// The text.
    pub message: String,
    /// Who logged it.
    pub name: String,
    /// Source file (empty).
    pub file: String,
    /// Source line (0).
    pub line: u32,
}

impl Log {
    /// A line from `name` at `level`.
    pub fn new(time: u64, level: Level, name: &str, message: impl Into<String>) -> Self {
        Self {
            timestamp: Timestamp::from_nanos(time),
            level: level as u8,
            message: message.into(),
            name: name.into(),
            file: String::new(),
            line: 0,
        }
    }
}

/// Bytes as a base64 string, the JSON encoding of Foxglove's `bytes`.
mod base64_bytes {
    use base64::Engine;
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(bytes: &[u8], s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&base64::engine::general_purpose::STANDARD.encode(bytes))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<u8>, D::Error> {
        let text = String::deserialize(d)?;
        base64::engine::general_purpose::STANDARD
            .decode(text.as_bytes())
            .map_err(serde::de::Error::custom)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_schema_is_json_of_an_object_titled_by_its_name() {
        for s in FOXGLOVE {
            let v: serde_json::Value = serde_json::from_str(s.json).expect(s.name);
            assert_eq!(v["title"], s.name);
            assert_eq!(v["type"], "object");
        }
    }

    /// Every field a message serialises is declared in its schema, with the
    /// schema's JSON type (so that Foxglove's panels read what is written).
    #[test]
    fn messages_have_the_fields_of_their_schemas() {
        fn check(value: &serde_json::Value, schema: &serde_json::Value, at: &str) {
            match value {
                serde_json::Value::Object(map) => {
                    let props = &schema["properties"];
                    for (k, v) in map {
                        let s = &props[k];
                        assert!(!s.is_null(), "{at}.{k} is not in the schema");
                        check(v, s, &format!("{at}.{k}"));
                    }
                }
                serde_json::Value::Array(items) => {
                    assert_eq!(schema["type"], "array", "{at}");
                    for v in items {
                        check(v, &schema["items"], at);
                    }
                }
                serde_json::Value::Number(n) => {
                    let t = schema["type"].as_str().unwrap_or_default();
                    assert!(
                        t == "number" || (t == "integer" && n.is_u64()),
                        "{at}: {n} for {t}"
                    );
                }
                serde_json::Value::String(_) => assert_eq!(schema["type"], "string", "{at}"),
                serde_json::Value::Bool(_) => assert_eq!(schema["type"], "boolean", "{at}"),
                serde_json::Value::Null => panic!("{at} is null"),
            }
        }
        let t = Timestamp::from_nanos(1_500_000_000);
        let red = Color::rgb(1.0, 0.0, 0.0);
        let mut entity = SceneEntity::new(5, "map", "e");
        entity.arrows.push(ArrowPrimitive {
            pose: Pose::planar(1.0, 2.0, 0.5),
            shaft_length: 1.0,
            shaft_diameter: 0.1,
            head_length: 0.2,
            head_diameter: 0.2,
            color: red,
        });
        entity.spheres.push(SpherePrimitive {
            pose: Pose::planar(0.0, 0.0, 0.0),
            size: Vector3 {
                x: 0.1,
                y: 0.1,
                z: 0.1,
            },
            color: red,
        });
        entity.lines.push(LinePrimitive {
            kind: LINE_STRIP,
            pose: Pose::planar(0.0, 0.0, 0.0),
            thickness: 2.0,
            scale_invariant: true,
            points: vec![Vector3::default()],
            color: red,
            colors: vec![red],
            indices: vec![0],
        });
        entity.texts.push(TextPrimitive {
            pose: Pose::planar(0.0, 0.0, 0.0),
            billboard: true,
            font_size: 12.0,
            scale_invariant: true,
            color: red,
            text: "a".into(),
        });
        entity.metadata.push(KeyValuePair {
            key: "k".into(),
            value: "v".into(),
        });
        let samples: Vec<(Schema, serde_json::Value)> = vec![
            (
                COMPRESSED_IMAGE,
                serde_json::to_value(CompressedImage {
                    timestamp: t,
                    frame_id: "f".into(),
                    data: vec![1, 2, 3],
                    format: "png".into(),
                })
                .unwrap(),
            ),
            (
                IMAGE_ANNOTATIONS,
                serde_json::to_value(ImageAnnotations {
                    circles: vec![CircleAnnotation {
                        timestamp: t,
                        position: Point2 { x: 1.0, y: 2.0 },
                        diameter: 3.0,
                        thickness: 1.0,
                        fill_color: red,
                        outline_color: red,
                    }],
                    points: vec![PointsAnnotation {
                        timestamp: t,
                        kind: POINTS,
                        points: vec![Point2 { x: 1.0, y: 2.0 }],
                        outline_color: red,
                        outline_colors: vec![red],
                        fill_color: red,
                        thickness: 4.0,
                    }],
                    texts: vec![TextAnnotation {
                        timestamp: t,
                        position: Point2 { x: 1.0, y: 2.0 },
                        text: "x".into(),
                        font_size: 12.0,
                        text_color: red,
                        background_color: red,
                    }],
                })
                .unwrap(),
            ),
            (
                FRAME_TRANSFORM,
                serde_json::to_value(FrameTransform {
                    timestamp: t,
                    parent_frame_id: "map".into(),
                    child_frame_id: "base".into(),
                    translation: Vector3::default(),
                    rotation: Quaternion::yaw(1.0),
                })
                .unwrap(),
            ),
            (
                POSE_IN_FRAME,
                serde_json::to_value(PoseInFrame {
                    timestamp: t,
                    frame_id: "map".into(),
                    pose: Pose::planar(1.0, 2.0, 3.0),
                })
                .unwrap(),
            ),
            (
                SCENE_UPDATE,
                serde_json::to_value(SceneUpdate {
                    deletions: vec![SceneEntityDeletion {
                        timestamp: t,
                        kind: 0,
                        id: "e".into(),
                    }],
                    entities: vec![entity],
                })
                .unwrap(),
            ),
            (
                LOG,
                serde_json::to_value(Log::new(7, Level::Warning, "nav", "hello")).unwrap(),
            ),
        ];
        for (schema, value) in samples {
            let s: serde_json::Value = serde_json::from_str(schema.json).unwrap();
            check(&value, &s, schema.name);
        }
    }

    #[test]
    fn times_and_yaws_round_trip() {
        for ns in [
            0u64,
            1,
            999_999_999,
            1_000_000_000,
            1_765_000_000_123_456_789,
        ] {
            assert_eq!(Timestamp::from_nanos(ns).nanos(), ns);
        }
        for yaw in [-3.0, -1.0, 0.0, 0.5, 3.0] {
            assert!((Quaternion::yaw(yaw).to_yaw() - yaw).abs() < 1e-12);
        }
    }

    #[test]
    fn image_bytes_are_base64_in_json() {
        let image = CompressedImage {
            timestamp: Timestamp::default(),
            frame_id: String::new(),
            data: vec![0, 255, 7],
            format: "png".into(),
        };
        let text = serde_json::to_string(&image).unwrap();
        assert!(text.contains(r#""data":"AP8H""#), "{text}");
        let back: CompressedImage = serde_json::from_str(&text).unwrap();
        assert_eq!(back, image);
    }
}

//! A world made ready to render: textures loaded, shading per face worked out,
//! and the ray caster that finds what a ray from the camera hits first.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::texture::Texture;
use super::world::{Block, Surface, World, WorldError};
use super::PoseError;

/// Where textures are looked for, in order: folders, then (where enabled) the
/// photographs bundled with the crate.
#[derive(Debug, Clone, Default)]
pub struct TextureSearch {
    /// Folders tried in order.
    pub dirs: Vec<PathBuf>,
    /// Whether the bundled textures are tried after the folders.
    pub bundled: bool,
}

/// Where a texture was found.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
enum TextureSource {
    File(PathBuf),
    /// An index into [`super::bundled::TEXTURES`].
    Bundled(usize),
}

impl TextureSearch {
    /// The usual search: the world file's folder (if any), then the `textures/`
    /// folder of `$CATAGLYPH_DATA` when that is set (an override), then the
    /// textures bundled with the crate.
    pub fn standard(world_dir: Option<&Path>) -> Self {
        let mut dirs: Vec<PathBuf> = world_dir.map(Path::to_path_buf).into_iter().collect();
        if let Some(d) = std::env::var_os(cataglyph_core::data::DATA_ENV) {
            dirs.push(PathBuf::from(d).join("textures"));
        }
        Self {
            dirs,
            bundled: true,
        }
    }

    fn find(&self, name: &str) -> Option<TextureSource> {
        let p = Path::new(name);
        if p.is_absolute() {
            return p.is_file().then(|| TextureSource::File(p.to_path_buf()));
        }
        if let Some(f) = self.dirs.iter().map(|d| d.join(p)).find(|c| c.is_file()) {
            return Some(TextureSource::File(f));
        }
        if !self.bundled {
            return None;
        }
        super::bundled::index(name).map(TextureSource::Bundled)
    }

    /// Where `find` looked, in one line.
    fn places(&self) -> String {
        let mut places: Vec<String> = self.dirs.iter().map(|d| d.display().to_string()).collect();
        if self.bundled {
            let names: Vec<&str> = super::bundled::TEXTURES.iter().map(|(n, _)| *n).collect();
            places.push(format!("the bundled textures ({})", names.join(", ")));
        }
        if places.is_empty() {
            "nowhere".into()
        } else {
            places.join(", ")
        }
    }
}

/// How one face looks once loaded: grey or texture, and its light factor.
#[derive(Debug, Clone)]
pub(crate) struct Material {
    albedo: Albedo,
    shade: f32,
}

#[derive(Debug, Clone)]
enum Albedo {
    Flat(f32),
    Texture {
        texture: Arc<Texture>,
        texels_per_metre: f64,
        offset: [f64; 2],
    },
}

impl Material {
    /// The grey seen at surface coordinates (u, v) metres, for a footprint of
    /// `footprint` metres.
    #[inline]
    pub(crate) fn grey(&self, u: f64, v: f64, footprint: f64) -> f32 {
        let a = match &self.albedo {
            Albedo::Flat(g) => *g,
            Albedo::Texture {
                texture,
                texels_per_metre: k,
                offset,
            } => {
                // v grows upwards on walls; image rows grow downwards.
                texture.sample((u + offset[0]) * k, (offset[1] - v) * k, footprint * k)
            }
        };
        a * self.shade
    }
}

/// What a ray hits.
pub(crate) struct Hit<'a> {
    /// Distance along the ray in units of the ray's direction vector.
    pub t: f64,
    pub material: &'a Material,
    /// Surface coordinates, metres.
    pub u: f64,
    pub v: f64,
    /// The surface's unit normal.
    pub normal: Vector3<f64>,
}

#[derive(Debug, Clone)]
struct SceneBox {
    name: String,
    center: [f64; 2],
    cos: f64,
    sin: f64,
    half: [f64; 2],
    z0: f64,
    z1: f64,
    /// front (+x), back (-x), left (+y), right (-y), top, bottom.
    faces: [Material; 6],
}

/// A slab test in progress: the ray's entry and exit distances over the axes
/// tried so far, and the axis it enters by.
#[derive(Debug, Clone, Copy)]
struct Slab {
    near: f64,
    far: f64,
    entry: usize,
}

impl Slab {
    /// Before any axis: the whole line.
    const FULL: Slab = Slab {
        near: f64::NEG_INFINITY,
        far: f64::INFINITY,
        entry: 0,
    };

    /// Clips to `lo..hi` along axis `k` (ray origin `o`, direction `d` on that
    /// axis); `None` when the ray misses.
    #[inline]
    fn axis(&mut self, k: usize, o: f64, d: f64, lo: f64, hi: f64) -> Option<()> {
        if d == 0.0 {
            return (lo..=hi).contains(&o).then_some(());
        }
        let inv = 1.0 / d;
        let (mut t0, mut t1) = ((lo - o) * inv, (hi - o) * inv);
        if t0 > t1 {
            std::mem::swap(&mut t0, &mut t1);
        }
        if t0 > self.near {
            self.near = t0;
            self.entry = k;
        }
        self.far = self.far.min(t1);
        (self.near <= self.far).then_some(())
    }
}

/// A ray against one box after the horizontal axes of the slab test.
#[derive(Debug, Clone, Copy)]
pub(crate) struct BoxRay {
    index: usize,
    /// The ray's origin in the box's frame.
    ol: Vector3<f64>,
    /// The ray's horizontal direction in the box's frame.
    dl: [f64; 2],
    slab: Slab,
}

/// What all rays from one origin with the same horizontal direction share (a
/// column of a cylindrical panorama): the nearest wall along that direction
/// and the boxes the ray's shadow on the floor crosses. Their vertical
/// direction then only finishes each test.
#[derive(Debug, Clone)]
pub(crate) struct Fan {
    wall: (f64, usize),
    boxes: Vec<BoxRay>,
}

impl SceneBox {
    fn to_local(&self, p: &Vector3<f64>) -> Vector3<f64> {
        let (dx, dy) = (p.x - self.center[0], p.y - self.center[1]);
        Vector3::new(
            self.cos * dx + self.sin * dy,
            -self.sin * dx + self.cos * dy,
            p.z,
        )
    }

    fn contains(&self, p: &Vector3<f64>) -> bool {
        let l = self.to_local(p);
        l.x.abs() < self.half[0] && l.y.abs() < self.half[1] && l.z > self.z0 && l.z < self.z1
    }

    /// The slab test on the two horizontal axes, in the box's frame: what all
    /// rays with the horizontal direction (`dx`, `dy`) from `o` share. `None`
    /// when the ray's shadow on the floor misses the box.
    #[inline]
    fn horizontal(&self, index: usize, o: &Vector3<f64>, dx: f64, dy: f64) -> Option<BoxRay> {
        let ol = self.to_local(o);
        let dl = [
            self.cos * dx + self.sin * dy,
            -self.sin * dx + self.cos * dy,
        ];
        let mut slab = Slab::FULL;
        slab.axis(0, ol.x, dl[0], -self.half[0], self.half[0])?;
        slab.axis(1, ol.y, dl[1], -self.half[1], self.half[1])?;
        Some(BoxRay {
            index,
            ol,
            dl,
            slab,
        })
    }

    /// Completes the slab test of `ray` with its vertical direction `dz`: the
    /// distance to the entry face (from outside only), the face and its (u, v).
    #[inline]
    fn enter(&self, ray: &BoxRay, dz: f64) -> Option<(f64, usize, f64, f64)> {
        let mut slab = ray.slab;
        slab.axis(2, ray.ol.z, dz, self.z0, self.z1)?;
        let t = slab.near;
        if t <= 1e-9 {
            return None;
        }
        let ol = &ray.ol;
        let (px, py, pz) = (ol.x + ray.dl[0] * t, ol.y + ray.dl[1] * t, ol.z + dz * t);
        let downwards = [ray.dl[0], ray.dl[1], dz][slab.entry] < 0.0;
        // Face index and its (u, v): u runs along the face, v upwards (or along y
        // on the top and bottom).
        let (face, u, v) = match (slab.entry, downwards) {
            (0, true) => (0, py + self.half[1], pz - self.z0),
            (0, false) => (1, self.half[1] - py, pz - self.z0),
            (1, true) => (2, self.half[0] - px, pz - self.z0),
            (1, false) => (3, px + self.half[0], pz - self.z0),
            (_, true) => (4, px + self.half[0], py + self.half[1]),
            (_, false) => (5, px + self.half[0], py + self.half[1]),
        };
        Some((t, face, u, v))
    }

    fn normal(&self, face: usize) -> Vector3<f64> {
        let (c, s) = (self.cos, self.sin);
        match face {
            0 => Vector3::new(c, s, 0.0),
            1 => Vector3::new(-c, -s, 0.0),
            2 => Vector3::new(-s, c, 0.0),
            3 => Vector3::new(s, -c, 0.0),
            4 => Vector3::z(),
            _ => -Vector3::z(),
        }
    }
}

/// A world ready to render.
#[derive(Debug, Clone)]
pub struct Scene {
    /// The world's name.
    pub name: String,
    size: [f64; 3],
    /// south, east, north, west, floor, ceiling.
    planes: [Material; 6],
    boxes: Vec<SceneBox>,
}

const PLANE_NORMALS: [[f64; 3]; 6] = [
    [0.0, 1.0, 0.0],
    [-1.0, 0.0, 0.0],
    [0.0, -1.0, 0.0],
    [1.0, 0.0, 0.0],
    [0.0, 0.0, 1.0],
    [0.0, 0.0, -1.0],
];

impl Scene {
    /// Loads the textures of `world` (each file once) and prepares its faces.
    pub fn new(world: &World, search: &TextureSearch) -> Result<Self, WorldError> {
        world.validate()?;
        let mut cache: HashMap<TextureSource, Arc<Texture>> = HashMap::new();
        let mut rng = ChaCha8Rng::seed_from_u64(world.seed);
        let l = &world.lighting;
        let (az, el) = (l.azimuth_deg.to_radians(), l.elevation_deg.to_radians());
        let light = Vector3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
        let shade = |n: &Vector3<f64>| {
            (l.brightness * ((1.0 - l.directional) + l.directional * n.dot(&light).max(0.0))) as f32
        };
        let mut material = |s: &Surface, normal: Vector3<f64>| -> Result<Material, WorldError> {
            let albedo = match s {
                Surface::Color { color } => Albedo::Flat(*color as f32),
                Surface::Texture {
                    texture,
                    scale,
                    offset,
                } => {
                    let tex_err = |message: String| WorldError::Texture {
                        world: world.name.clone(),
                        texture: texture.clone(),
                        message,
                    };
                    let source = search.find(texture).ok_or_else(|| {
                        tex_err(format!(
                            "not found (looked in: {}; $CATAGLYPH_DATA/textures is looked in \
                             first when that is set)",
                            search.places()
                        ))
                    })?;
                    let tex = match cache.get(&source) {
                        Some(t) => t.clone(),
                        None => {
                            let loaded = match &source {
                                TextureSource::File(path) => Texture::load(path)
                                    .map_err(|e| tex_err(format!("{}: {e}", path.display()))),
                                TextureSource::Bundled(i) => {
                                    let (name, bytes) = super::bundled::TEXTURES[*i];
                                    Texture::decode(bytes)
                                        .map_err(|e| tex_err(format!("bundled {name}: {e}")))
                                }
                            };
                            let t = Arc::new(loaded?);
                            cache.insert(source, t.clone());
                            t
                        }
                    };
                    // Drawn even when given, so one face's offset never shifts another's.
                    let drawn = [rng.gen_range(0.0..*scale), rng.gen_range(0.0..*scale)];
                    Albedo::Texture {
                        texels_per_metre: tex.size().0 as f64 / scale,
                        texture: tex,
                        offset: offset.unwrap_or(drawn),
                    }
                }
            };
            Ok(Material {
                albedo,
                shade: shade(&normal),
            })
        };
        let w = &world.walls;
        let plane_surfaces = [
            &w.south,
            &w.east,
            &w.north,
            &w.west,
            &world.floor,
            &world.ceiling,
        ];
        let mut planes = Vec::with_capacity(6);
        for (s, n) in plane_surfaces.into_iter().zip(PLANE_NORMALS) {
            planes.push(material(s, Vector3::from(n))?);
        }
        let mut boxes = Vec::with_capacity(world.boxes.len());
        for b in &world.boxes {
            boxes.push(scene_box(b, &mut material)?);
        }
        let r = world.room;
        Ok(Self {
            name: world.name.clone(),
            size: [r.width, r.length, r.height],
            planes: planes.try_into().expect("six planes"),
            boxes,
        })
    }

    /// Room size (width, length, height), metres.
    pub fn size(&self) -> [f64; 3] {
        self.size
    }

    /// Whether a camera at `p` is inside the room and outside every box; the
    /// error says where it is instead.
    pub fn check_eye(&self, p: &Vector3<f64>) -> Result<(), PoseError> {
        let [w, l, h] = self.size;
        if !(p.x > 0.0 && p.x < w && p.y > 0.0 && p.y < l && p.z > 0.0 && p.z < h) {
            return Err(PoseError::OutsideRoom {
                eye: [p.x, p.y, p.z],
                room: self.name.clone(),
                size: self.size,
            });
        }
        if let Some(b) = self.boxes.iter().find(|b| b.contains(p)) {
            return Err(PoseError::InsideBox {
                eye: [p.x, p.y, p.z],
                name: b.name.clone(),
            });
        }
        Ok(())
    }

    /// The horizontal part of the rays from `o` with horizontal direction
    /// (`dx`, `dy`): see [`Fan`].
    pub(crate) fn fan(&self, o: &Vector3<f64>, dx: f64, dy: f64) -> Fan {
        Fan {
            wall: self.wall(o, dx, dy),
            boxes: self
                .boxes
                .iter()
                .enumerate()
                .filter_map(|(i, b)| b.horizontal(i, o, dx, dy))
                .collect(),
        }
    }

    /// The nearest of the walls along the horizontal direction (`dx`, `dy`)
    /// from `o`: distance and plane (`usize::MAX` for a vertical ray).
    #[inline]
    fn wall(&self, o: &Vector3<f64>, dx: f64, dy: f64) -> (f64, usize) {
        let mut best = (f64::INFINITY, usize::MAX);
        plane_axis(&mut best, dx, o.x, self.size[0], 1, 3);
        plane_axis(&mut best, dy, o.y, self.size[1], 2, 0);
        best
    }

    /// The first surface hit by the ray `o + t d` (t > 0); `o` inside the room.
    /// `fan`, when given, is [`Scene::fan`] of `o` and `d`'s horizontal part.
    #[inline]
    pub(crate) fn trace(
        &self,
        o: &Vector3<f64>,
        d: &Vector3<f64>,
        fan: Option<&Fan>,
    ) -> Option<Hit<'_>> {
        let mut plane = match fan {
            Some(f) => f.wall,
            None => self.wall(o, d.x, d.y),
        };
        plane_axis(&mut plane, d.z, o.z, self.size[2], 5, 4);
        let (mut best_t, best_plane) = plane;
        if best_plane == usize::MAX {
            return None;
        }
        let mut best_box = None;
        let mut try_box = |b: &SceneBox, ray: &BoxRay| {
            if let Some((t, face, u, v)) = b.enter(ray, d.z) {
                if t < best_t {
                    best_t = t;
                    best_box = Some((ray.index, face, u, v));
                }
            }
        };
        match fan {
            Some(f) => {
                for ray in &f.boxes {
                    try_box(&self.boxes[ray.index], ray);
                }
            }
            None => {
                for (i, b) in self.boxes.iter().enumerate() {
                    if let Some(ray) = b.horizontal(i, o, d.x, d.y) {
                        try_box(b, &ray);
                    }
                }
            }
        }
        if let Some((i, face, u, v)) = best_box {
            let b = &self.boxes[i];
            return Some(Hit {
                t: best_t,
                material: &b.faces[face],
                u,
                v,
                normal: b.normal(face),
            });
        }
        let [w, l, _] = self.size;
        let p = o + d * best_t;
        let (u, v) = match best_plane {
            0 => (p.x, p.z),
            1 => (p.y, p.z),
            2 => (w - p.x, p.z),
            3 => (l - p.y, p.z),
            _ => (p.x, p.y),
        };
        Some(Hit {
            t: best_t,
            material: &self.planes[best_plane],
            u,
            v,
            normal: Vector3::from(PLANE_NORMALS[best_plane]),
        })
    }
}

/// One axis of the room's planes: a ray from `o` with direction `d` on it meets
/// the plane at `hi` (index `plane_hi`) or at 0 (`plane_lo`); keeps the nearer
/// of that and `best`.
#[inline]
fn plane_axis(best: &mut (f64, usize), d: f64, o: f64, hi: f64, plane_hi: usize, plane_lo: usize) {
    let (t, plane) = if d > 0.0 {
        ((hi - o) / d, plane_hi)
    } else if d < 0.0 {
        (-o / d, plane_lo)
    } else {
        return;
    };
    if t < best.0 {
        *best = (t, plane);
    }
}

fn scene_box(
    b: &Block,
    material: &mut impl FnMut(&Surface, Vector3<f64>) -> Result<Material, WorldError>,
) -> Result<SceneBox, WorldError> {
    let yaw = b.yaw_deg.to_radians();
    let mut sb = SceneBox {
        name: b.name.clone(),
        center: b.center,
        cos: yaw.cos(),
        sin: yaw.sin(),
        half: [b.size[0] / 2.0, b.size[1] / 2.0],
        z0: b.z,
        z1: b.z + b.size[2],
        faces: std::array::from_fn(|_| Material {
            albedo: Albedo::Flat(0.0),
            shade: 0.0,
        }),
    };
    let f = &b.faces;
    let surfaces = [
        f.front.as_ref().unwrap_or(&b.sides),
        f.back.as_ref().unwrap_or(&b.sides),
        f.left.as_ref().unwrap_or(&b.sides),
        f.right.as_ref().unwrap_or(&b.sides),
        &b.top,
        f.bottom.as_ref().unwrap_or(&b.sides),
    ];
    for (k, s) in surfaces.into_iter().enumerate() {
        sb.faces[k] = material(s, sb.normal(k))?;
    }
    Ok(sb)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn lab() -> &'static Scene {
        static LAB: std::sync::OnceLock<Scene> = std::sync::OnceLock::new();
        LAB.get_or_init(|| {
            let world = crate::presets::load("robot-lab").expect("preset");
            Scene::new(&world, &TextureSearch::standard(None)).expect("textures")
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// A panorama column's shared part ([`Scene::fan`]) changes nothing: every
        /// ray of the column hits what the ray traced on its own hits, to the bit.
        #[test]
        fn a_fan_traces_exactly_as_single_rays(
            x in 0.05f64..10.45,
            y in 0.05f64..11.15,
            z in 0.1f64..2.9,
            azimuth in -3.2f64..3.2,
            slopes in proptest::collection::vec(-4.0f64..4.0, 1..40),
        ) {
            let scene = lab();
            let eye = Vector3::new(x, y, z);
            prop_assume!(scene.check_eye(&eye).is_ok());
            let (s, c) = azimuth.sin_cos();
            let fan = scene.fan(&eye, c, s);
            for dz in slopes {
                let d = Vector3::new(c, s, dz);
                let summary = |h: Option<Hit<'_>>| {
                    h.map(|h| (h.t, h.u, h.v, h.normal, std::ptr::from_ref(h.material)))
                };
                prop_assert_eq!(summary(scene.trace(&eye, &d, Some(&fan))), summary(scene.trace(&eye, &d, None)));
            }
        }
    }
}
